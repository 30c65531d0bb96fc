"""`dx.smooth(program)`: a program's bandlimited version, rendered like any program.

Sits on top of the pipeline, beside `program.py`: it asks the compile path (`dirax.compile`)
for the program under the smoothing transform (`transforms.smooth`) with the user's options,
and runs it there (graph and lowered function kept per program and options). One sample per
pixel gives the program convolved with a Gaussian of std `sigma` (pixels) along its axes,
approximately (spec ch. 5).

The constant-ρ mode (§2.1.4, Eq. 5.12) needs a sampling pass before the transform: the
original program is evaluated on a 64 x 64 grid spread uniformly over the requested image
(or signal) and the correlation of the operands of every binary node is measured there. That
pass depends on the grid size and the parameters, so it runs per render (and is cached).

A program may state rules for some of its own nodes in a `smooth_rules` attribute (node id ->
rule name, usually "linear" or "exact", see `transforms.smooth.transform`): the scenes of
`dirax.scenes` mark their geometric features as linearised and their hit mask as exact.
Those rules are part of the program, so they win over the caller's `rule` and `rules`
(`program_rules=False` drops them, e.g. to smooth a scene's silhouettes as well).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from dirax.backends.grid import Grid
from dirax.backends.numpy_ref import evaluate_region
from dirax.compile import CompileOptions, compile_graph
from dirax.dsl.params import resolve
from dirax.errors import DiraxError, SmoothingError
from dirax.ir.graph import Graph, copy_into
from dirax.ir.node import GraphBuilder
from dirax.ir.ops import BINARY, COMPARISON, DType, Op
from dirax.ir.verify import verify
from dirax.program import Program, evaluate_fields
from dirax.transforms.smooth import SmoothOptions
from dirax.transforms.smooth import tunable_nodes as transform_tunable_nodes
from dirax.transforms.smooth.transform import NodeRule, parse_rule

RHO_SAMPLES_PER_AXIS = 64  # the constant-ρ pass samples 64^k points over the domain


class SmoothedProgram:
    """A program's smoothed version: `render` like `Program.render`, one sample per pixel."""

    def __init__(self, program: Program, options: SmoothOptions):
        self.program = program
        self.options = options
        self.name = f"{program.name}.smooth"
        self.axes = program.axes
        self.params = program.params
        self.output_size = program.output_size
        self._rho_tables: dict[tuple, dict[int, float]] = {}  # per grid size and parameters
        self._needs_rho_pass = self._uses_constant_rho()
        if not self._needs_rho_pass:  # bad options fail (and fallbacks warn) here
            compile_graph(program, options=self.compile_options(), replay_warnings=True)

    def _uses_constant_rho(self) -> bool:
        default = parse_rule(self.options.rule, NodeRule(rho=self.options.rho))
        if default.rho == "constant":
            return True
        return any(parse_rule(r, default).rho == "constant" for r in self.options.rules.values())

    def compile_options(self, dims=None, params=None) -> CompileOptions:
        """What the compile path builds: the smoothing transform with these options (for the
        constant-ρ mode: with the ρ measured over this grid at these parameters)."""
        if not self._needs_rho_pass:
            return CompileOptions(transform="smooth", smoothing=self.options)
        if dims is None:
            raise DiraxError("the constant-rho mode needs the grid size: use render() or pass dims")
        values = resolve(self.params, params, self.program.name)
        key = (tuple(dims), tuple((k, tuple(np.ravel(v))) for k, v in sorted(values.items())))
        fresh = key not in self._rho_tables
        if fresh:
            self._rho_tables[key] = constant_rho(compile_graph(self.program), tuple(dims), values)
        smoothing = replace(self.options, rho_table=self._rho_tables[key])
        options = CompileOptions(transform="smooth", smoothing=smoothing)
        if fresh:  # a new graph to this object: its fallbacks warn, as a new transform did
            compile_graph(self.program, options=options, replay_warnings=True)
        return options

    def graph(self, dims=None, params=None) -> Graph:
        """The smoothed IR (for the constant-ρ mode: the one for this grid and parameters)."""
        return compile_graph(self.program, options=self.compile_options(dims, params))

    def evaluate(
        self, shape, params=None, backend="jax", seed=0, check=False, dtype=None, max_memory=None
    ):
        options = replace(self.compile_options(shape, params), backend=backend, shape=tuple(shape))
        values = resolve(self.params, params, self.program.name)
        return evaluate_fields(self.program, options, values, seed, check, dtype, max_memory)

    def render(
        self,
        width=None,
        height=None,
        params=None,
        *,
        shape=None,
        backend="jax",
        seed=0,
        check=False,
        dtype=None,
        max_memory=None,
    ) -> np.ndarray:
        """The bandlimited image, laid out like `Program.render` ((H, W) or (H, W, C)).

        `seed` picks the per-pixel random numbers of MC-smoothed nodes (same seed, same image);
        `max_memory` as for `Program.render`.
        """
        dims = self.program.grid_dims(width, height, shape)
        return self.evaluate(dims, params, backend, seed, check, dtype, max_memory)

    def __repr__(self) -> str:
        o = self.options
        return f"SmoothedProgram({self.program.name!r}, sigma={o.sigma}, rule={o.rule!r})"


def declared_rules(program) -> dict[int, str]:
    """The rules `program` states for its own nodes (its `smooth_rules`), {} if none."""
    declared = program.smooth_rules
    if not hasattr(declared, "items"):
        raise SmoothingError(
            f"program {program.name!r} has smooth_rules {declared!r}; it must map node ids "
            "to rule names"
        )
    return dict(declared)


def tunable_nodes(program, sigma=0.5) -> tuple[int, ...]:
    """Ids (in `dx.compile_graph(program)`) of the nodes whose smoothing rule matters: those
    that depend on a smoothed axis and feed the output's statistics, without the program's own
    `smooth_rules` (nor the nodes only those read). The nodes a rule search should tune."""
    if not isinstance(program, Program):
        raise SmoothingError(f"tunable_nodes takes a dirax program, got {type(program).__name__}")
    fixed = declared_rules(program)
    return transform_tunable_nodes(compile_graph(program), fixed, sigma)


def smooth(
    program,
    sigma=0.5,
    rule="gaussian",
    rules=None,
    *,
    samples=8,
    rho="zero",
    program_rules: bool = True,
):
    """`program` convolved with a Gaussian of std `sigma` along its axes (antialiasing).

    rule: "gaussian" (adaptive Gaussian, the default), "dorn", "none", "mc" or "mc:n" with
    n in {2, 4, 8, 16, 32}; `rules` overrides it per node (keys: node ids of
    `dx.compile_graph(program)`, or Ops) with the same names. `rho` is the correlation mode of
    binary nodes: "zero", "constant" (measured by sampling the program) or "affine"
    (from derivatives along the axes). The program's own `smooth_rules` (a scene's
    linearised features and exact hit mask) override `rule` and `rules` unless
    `program_rules=False`. Returns a `SmoothedProgram`; call `.render(w, h)`.
    """
    if not isinstance(program, Program):
        raise SmoothingError(f"dx.smooth takes a dirax program, got {type(program).__name__}")
    if rules is not None and not hasattr(rules, "items"):
        raise SmoothingError(f"rules maps node ids (or Ops) to rule names, got {rules!r}")
    merged = dict(rules or {})
    if program_rules:
        merged.update(declared_rules(program))
    options = SmoothOptions(sigma=sigma, rule=rule, samples=samples, rho=rho, rules=merged)
    return SmoothedProgram(program, options)


def constant_rho(graph: Graph, dims: tuple[int, ...], params: dict) -> dict[int, float]:
    """Eq. 5.12: per binary node, the sample correlation of its two operands over a grid of
    RHO_SAMPLES_PER_AXIS points per axis spread uniformly over the domain [0, dims)."""
    n = RHO_SAMPLES_PER_AXIS
    b = GraphBuilder()

    def spread(node):  # sample i of the small grid sits at coordinate (i + 0.5) dims / n
        if node.op is not Op.AXIS:
            return None
        return b.node(Op.MUL, b.leaf(Op.AXIS, node.arg), b.const(dims[node.arg] / n))

    new = copy_into(b, graph, spread)
    pairs = [
        node
        for node in graph.nodes
        if (node.op in BINARY or node.op in COMPARISON)
        and all(s.dtype is DType.FLOAT for s in node.src)
        and node.src[0] is not node.src[1]
    ]
    if not pairs:
        return {}
    wanted = sorted({s.id for node in pairs for s in node.src})
    probe = verify(
        Graph(
            "rho_probe",
            tuple(new[i] for i in wanted),
            graph.axes,
            graph.params,
            inputs=graph.inputs,
        )
    )
    flat = {k: np.asarray(v, dtype=np.float64).reshape(-1) for k, v in params.items()}
    outs, _ = evaluate_region(probe, Grid((n,) * len(graph.axes)), flat, dtype=np.float64)
    values = {i: np.ravel(v) for i, v in zip(wanted, outs, strict=True)}
    table = {}
    with np.errstate(all="ignore"):
        for node in pairs:
            a, c = values[node.src[0].id], values[node.src[1].id]
            ok = np.isfinite(a) & np.isfinite(c)
            a, c = a[ok] - np.mean(a[ok]), c[ok] - np.mean(c[ok])
            den = np.sqrt(np.sum(a * a) * np.sum(c * c))
            table[node.id] = float(np.clip(np.sum(a * c) / den, -1.0, 1.0)) if den > 0 else 0.0
    return table
