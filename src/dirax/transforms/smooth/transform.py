"""The smoothing transform: a graph -> the graph of its Gaussian-convolved approximation (ch. 5).

An IR -> IR pass (`compile.TRANSFORMS["smooth"]`; `dirax.smooth` is the user-facing entry).
The sampling axes are independent Gaussian inputs, X_a ~ N(x_a, σ_a²) with x_a the sample's
coordinate (σ = 0.5 px for shaders); parameters, constants, RANDOM and INPUT leaves are exact.
One forward sweep over `graph.nodes` gives every node a `Stat` (mean, variance); the output
graph's outputs are the means of the original outputs (optionally also their variances).

Each node gets a rule (`NodeRule`): "gaussian" (adaptive Gaussian, §2.1), "dorn" (§2.2),
"none" (the op on the means), "mc" with n in {2, 4, 8, 16, 32} samples (§2.3) or "convolve"
(adaptive Gaussian with the exact Gaussian rows of floor, fract and mod), and a ρ mode
("zero", "constant", "affine") for its binary moments. The default rule applies to every node;
`rules` overrides it per node id or per Op. A node that depends on no random input is computed
exactly whatever its rule. An op with no closed-form rule (rules.NO_RULE) is sampled by MC and
a `SmoothingFallbackWarning` names it.

Two more rules are not approximations of the node but statements about it, for values whose
statistics the program knows better than the sweep (the rendering harness of `dirax.scenes`):
"linear" gives a node the mean f(x) (its exact value at the sample) and the linearised
variance Σ_a (∂f/∂x_a)² σ_a² (forward-mode derivatives, `tangents`), whatever computes it (a
ray intersection, say); "exact" gives its exact value with variance 0 (a geometry hit mask
that must not be smoothed). Nodes read only by such nodes get no statistics at all
(`needed_nodes`), so their rules do not matter and they never reach the output graph.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

from dirax.errors import SmoothingError, warn_user
from dirax.ir.graph import Graph
from dirax.ir.node import GraphBuilder, Node
from dirax.ir.ops import DType, Op
from dirax.ir.regions import without_loops
from dirax.ir.verify import verify
from dirax.transforms.smooth.context import SmoothContext, Stat
from dirax.transforms.smooth.mc import Sampler, mc_groups
from dirax.transforms.smooth.ranges import value_ranges
from dirax.transforms.smooth.rules import NO_RULE, RULE_TABLES

RULES = ("gaussian", "dorn", "none", "mc", "convolve")
CLOSED_FORM = ("gaussian", "convolve", "dorn")  # rule families that sample NO_RULE ops by MC
FIXED_RULES = ("linear", "exact")  # statements about a node, not approximations to tune
MC_SAMPLES = (2, 4, 8, 16, 32)
RHO_MODES = ("zero", "constant", "affine")


class SmoothingFallbackWarning(UserWarning):
    """Some ops have no smoothing rule and are sampled by Monte Carlo instead."""


@dataclass(frozen=True)
class NodeRule:
    """The rule of one node: its family, MC sample count and ρ mode."""

    rule: str = "gaussian"
    samples: int = 8
    rho: str = "zero"

    def __post_init__(self):
        if self.rule not in RULES + FIXED_RULES:
            raise SmoothingError(
                f"unknown smoothing rule {self.rule!r}; choose one of {RULES + FIXED_RULES}"
            )
        if self.samples not in MC_SAMPLES:
            raise SmoothingError(f"MC sample counts are {MC_SAMPLES}, got {self.samples!r}")
        if self.rho not in RHO_MODES:
            raise SmoothingError(f"unknown rho mode {self.rho!r}; choose one of {RHO_MODES}")


def parse_rule(spec, default: NodeRule) -> NodeRule:
    """A NodeRule from "gaussian", "dorn", "none", "mc", "mc:16" or "convolve" (or a NodeRule)."""
    if isinstance(spec, NodeRule):
        return spec
    if not isinstance(spec, str):
        raise SmoothingError(
            f"a smoothing rule is a name such as 'gaussian' or 'mc:8', got {spec!r}"
        )
    name, _, count = spec.partition(":")
    samples = default.samples
    if count:
        if not count.isdigit():
            raise SmoothingError(f"bad MC sample count in rule {spec!r}; write e.g. 'mc:16'")
        samples = int(count)
        if name != "mc":
            raise SmoothingError(f"only the 'mc' rule takes a sample count, got {spec!r}")
    return NodeRule(name, samples, default.rho)


@dataclass(frozen=True)
class SmoothOptions:
    """What to smooth and how. `rules` maps node ids (of the traced graph) or Ops to rules."""

    sigma: float | tuple[float, ...] = 0.5
    rule: str | NodeRule = "gaussian"
    samples: int = 8
    rho: str = "zero"
    rules: Mapping = field(default_factory=dict)
    # the constant-ρ mode's measured ρ per node id (`dirax.smoothing.constant_rho`)
    rho_table: Mapping[int, float] | None = None
    with_variance: bool = False  # add an output "<name>.var" per output


def check_sigma(sigma, n_axes: int) -> tuple[float, ...]:
    """σ per axis: one positive number for all axes, or one number >= 0 per axis (not all 0)."""

    def number(v) -> bool:
        return isinstance(v, numbers.Real) and not isinstance(v, bool) and v == v

    if number(sigma):
        if not 0 < float(sigma) < float("inf"):
            raise SmoothingError(f"sigma must be a positive number of axis units, got {sigma!r}")
        return (float(sigma),) * n_axes
    sigmas = tuple(sigma) if isinstance(sigma, tuple | list) else None
    if sigmas is None or len(sigmas) != n_axes or not all(number(s) for s in sigmas):
        raise SmoothingError(f"sigma is a number or one number per axis ({n_axes}), got {sigma!r}")
    if any(s < 0 or s == float("inf") for s in sigmas) or not any(s > 0 for s in sigmas):
        raise SmoothingError(f"per-axis sigmas must be >= 0, finite and not all 0, got {sigma!r}")
    return tuple(float(s) for s in sigmas)


def _node_rules(graph: Graph, options: SmoothOptions, default: NodeRule) -> dict[int, NodeRule]:
    by_id = {n.id: n for n in graph.nodes}
    chosen: dict[int, NodeRule] = {}
    per_op: dict[Op, NodeRule] = {}
    missing = []
    for key, spec in options.rules.items():
        rule = parse_rule(spec, default)
        if isinstance(key, Op):
            per_op[key] = rule
            continue
        node_id = key.id if isinstance(key, Node) else key
        if isinstance(node_id, bool) or not isinstance(node_id, int) or node_id not in by_id:
            missing.append(key)
            continue
        if not by_id[node_id].src:
            raise SmoothingError(f"node {by_id[node_id]!r} is a leaf; leaves take no rule")
        chosen[node_id] = rule
    if missing:
        raise SmoothingError(
            f"graph {graph.name!r} has no node {', '.join(map(repr, missing))}; name nodes by "
            "their id in dx.compile_graph(program) (or by Op)"
        )
    return {n.id: chosen.get(n.id, per_op.get(n.op, default)) for n in graph.nodes if n.src}


def _random_axes(graph: Graph, sigmas) -> dict[int, frozenset]:
    """node id -> the axes with σ > 0 that the node depends on (empty: the node is exact)."""
    out: dict[int, frozenset] = {}
    empty: frozenset = frozenset()
    for n in graph.nodes:
        if n.op is Op.AXIS:
            out[n.id] = frozenset({n.arg}) if sigmas[n.arg] > 0 else empty
        else:
            out[n.id] = empty.union(*(out[s.id] for s in n.src))
    return out


def _leaf_stat(ctx: SmoothContext, node: Node) -> Stat:
    if node.op is Op.CONST:
        return ctx.exact(ctx.b.const(node.arg))
    leaf = ctx.b.leaf(node.op, node.arg, node.loc)
    if node.op is Op.AXIS and ctx.sigmas[node.arg] > 0:
        return Stat(leaf, ctx.const(ctx.sigmas[node.arg] ** 2))
    return ctx.exact(leaf)


def smooth_transform(graph: Graph, options: SmoothOptions = SmoothOptions()) -> Graph:
    """The graph of `graph` convolved with a Gaussian of std `options.sigma` along its axes."""
    sigmas = check_sigma(options.sigma, len(graph.axes))
    if options.samples not in MC_SAMPLES:
        raise SmoothingError(f"MC sample counts are {MC_SAMPLES}, got {options.samples!r}")
    default = parse_rule(options.rule, NodeRule(samples=options.samples, rho=options.rho))
    rules = _node_rules(graph, options, default)
    if options.rho_table is None and any(r.rho == "constant" for r in rules.values()):
        raise SmoothingError(
            "the constant-rho mode needs rho measured by sampling the program: use dx.smooth "
            "(it runs that pass per render), or pass rho_table=constant_rho(graph, dims, params)"
        )
    random_axes = _random_axes(graph, sigmas)
    needed = needed_nodes(graph, rules)
    _warn_fallbacks(graph, rules, random_axes, default, needed)

    def is_mc(n: Node) -> bool:
        if not n.src or n.op is Op.NEIGHBOR or not random_axes[n.id] or n.id not in needed:
            return False
        r = rules[n.id].rule
        return r == "mc" or (n.op in NO_RULE and r in CLOSED_FORM)

    groups = mc_groups(graph.nodes, is_mc)
    ctx = SmoothContext(
        GraphBuilder(),
        graph,
        sigmas,
        random_axes,
        dict(options.rho_table or {}),
        ranges=value_ranges(graph),
    )
    sampler = Sampler(ctx)
    for node in graph.nodes:
        if node.id not in needed:
            continue
        if not node.src:
            stat = _leaf_stat(ctx, node)
        elif node.op is Op.NEIGHBOR:
            stat = _neighbor(ctx, node)
        elif rules[node.id].rule in FIXED_RULES:  # (its sources may have no statistics)
            stat = _fixed(ctx, node, rules[node.id].rule)
        elif not random_axes[node.id]:
            stat = _exact_node(ctx, node)
        elif node.id in groups:
            root = groups[node.id]
            n = rules[root].samples if rules[root].rule == "mc" else default.samples
            stat = sampler.sample(node, root, groups, n)
        else:
            rule = rules[node.id]
            srcs = [ctx.stats[s.id] for s in node.src]
            stat = _within_range(
                ctx, node, RULE_TABLES[rule.rule][node.op](ctx, node, srcs, rule.rho)
            )
        ctx.stats[node.id] = stat
    return verify(_output_graph(ctx, graph, options.with_variance))


def needed_nodes(graph: Graph, rules: Mapping[int, NodeRule]) -> frozenset[int]:
    """Ids of the nodes whose statistics the outputs depend on: everything above the outputs
    except what only "linear" and "exact" nodes read (those use plain values and derivatives).
    Only these nodes' rules matter (a tuner searches over them)."""
    needed = {o.id for o in graph.outputs}
    for n in reversed(graph.nodes):
        fixed = n.src and n.op is not Op.NEIGHBOR and rules[n.id].rule in FIXED_RULES
        if n.id not in needed or fixed:
            continue
        needed.update(s.id for s in n.src)
    return frozenset(needed)


def axis_dependence(graph: Graph, sigma=0.5) -> dict[int, frozenset]:
    """node id -> the sampling axes with σ > 0 that the node depends on (empty: exact)."""
    return _random_axes(graph, check_sigma(sigma, len(graph.axes)))


def tunable_nodes(graph: Graph, fixed: Mapping[int, str], sigma=0.5) -> tuple[int, ...]:
    """Ids of the nodes whose rule changes the smoothed result: inner nodes that depend on an
    axis with σ > 0 and whose statistics the outputs read, other than the `fixed` ones (node
    id -> "linear" / "exact"). A rule search (spec §4) assigns rules to these only."""
    random_axes = axis_dependence(graph, sigma)
    rules = {n.id: NodeRule(fixed.get(n.id, "gaussian")) for n in graph.nodes if n.src}
    needed = needed_nodes(graph, rules)
    return tuple(
        n.id
        for n in graph.nodes
        if n.src
        and n.op is not Op.NEIGHBOR
        and n.id in needed
        and n.id not in fixed
        and random_axes[n.id]
    )


# A value known to lie in [lo, hi] has its mean in [lo, hi] and its variance at most
# ((hi - lo) / 2)^2. The rules of min, max and powers can leave those bounds in float32 where
# a heavy-tailed operand (a high power) makes them cancel large terms: clamp them back. (Only
# these ops, so that the smoothed graphs of other programs do not grow.)
BOUNDED_OPS = frozenset({Op.MIN, Op.MAX, Op.POW})


def _within_range(ctx: SmoothContext, node: Node, stat: Stat) -> Stat:
    lo, hi = ctx.ranges.get(node.id, (-math.inf, math.inf))
    known = math.isfinite(lo) and math.isfinite(hi) and hi - lo < 1e18
    if node.op not in BOUNDED_OPS or stat.is_bool or stat.value is not None or not known:
        return stat
    mean = ctx.minimum(ctx.maximum(stat.mean, ctx.const(lo)), ctx.const(hi))
    var = ctx.minimum(stat.var, ctx.const(((hi - lo) / 2.0) ** 2))
    return Stat(mean, var, stat.is_bool, stat.value)


# "exact": the value at the sample, variance 0. "linear": mean f(x), σ² = Σ_a (∂f/∂x_a)² σ_a²
# (first order in the axes: exact for affine f, the spec's feature linearisation, §5.1)
def _fixed(ctx: SmoothContext, node: Node, rule: str) -> Stat:
    tangents = ctx.tangents()
    value = tangents.value(node)
    if rule == "exact" or node.dtype is DType.BOOL:
        return ctx.exact(value)
    var = ctx.const(0.0)
    for axis, sigma in enumerate(ctx.sigmas):
        if sigma > 0.0 and axis in ctx.axes_of[node.id]:
            slope = tangents.of(node, axis)
            var = ctx.add(var, ctx.mul(ctx.const(sigma * sigma), ctx.sq(slope)))
    return Stat(value, var, False, value if ctx.is_zero(var) else None)


def _warn_fallbacks(graph: Graph, rules, random_axes, default: NodeRule, needed) -> None:
    """Name, once, the ops that have no closed-form rule and are sampled by MC instead."""
    names = {
        n.op.name.lower()
        for n in graph.nodes
        if n.op in NO_RULE
        and n.id in needed
        and random_axes[n.id]
        and rules[n.id].rule in CLOSED_FORM
    }
    if names:
        warn_user(
            f"no smoothing rule for {', '.join(sorted(names))} in {graph.name!r}: those nodes "
            f"are sampled by Monte Carlo ({default.samples} samples) instead",
            SmoothingFallbackWarning,
        )


# the statistics at the neighbouring sample: the mean, variance (and exact value) shifted
def _neighbor(ctx: SmoothContext, node: Node) -> Stat:
    s, b = ctx.stats[node.src[0].id], ctx.b
    value = None if s.value is None else b.node(Op.NEIGHBOR, s.value, arg=node.arg)
    mean, var = (b.node(Op.NEIGHBOR, v, arg=node.arg) for v in (s.mean, s.var))
    return Stat(mean, var, s.is_bool, value)


def _exact_node(ctx: SmoothContext, node: Node) -> Stat:
    srcs = [ctx.crisp(ctx.stats[s.id]) for s in node.src]
    return ctx.exact(ctx.b.node(node.op, *srcs, arg=node.arg, loc=node.loc))


def _output_graph(ctx: SmoothContext, graph: Graph, with_variance: bool) -> Graph:
    outputs = [ctx.stats[o.id].mean for o in graph.outputs]
    names = list(graph.output_names)
    if with_variance:
        outputs += [ctx.stats[o.id].var for o in graph.outputs]
        names += [f"{name}.var" for name in graph.output_names]
    record = replace(without_loops(graph.record), smoothed=True)  # loops smoothed unrolled
    return Graph(
        f"{graph.name}.smooth",
        tuple(outputs),
        graph.axes,
        graph.params,
        tuple(names),
        inputs=graph.inputs,
        record=record,
    )
