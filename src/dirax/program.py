"""`@dx.program` and the `Program` a user calls: render, vjp, info, derive, without.

Sits on top of the pipeline: it asks the compile path (`dirax.compile`) for the IR and runs it
there, which keeps the lowered function for the next render. Tracing itself lives in
`dsl.program`; gradient methods in `gradients`.
"""

from __future__ import annotations

import dataclasses
from functools import cached_property
from typing import Protocol

import numpy as np

from dirax import compile as pipeline
from dirax import gradients
from dirax.analysis import analyze, dirac_params
from dirax.compile import CompileOptions, compile_graph
from dirax.dsl.params import Param, resolve
from dirax.dsl.program import ProgramDef, checked_size
from dirax.errors import DiraxError, ParamError, check_seed
from dirax.ir.graph import Graph, ParamSpec
from dirax.transforms.perforate import Perforate
from dirax.transforms.random_variables import RandomVariables
from dirax.transforms.resample import Resample


class Step(Protocol):
    """A pass a derived program applies to its trace, and the parameters it adds."""

    @property
    def params(self) -> tuple[ParamSpec, ...]: ...  # read-only: a frozen dataclass field will do

    def apply(self, graph: Graph) -> Graph: ...


def _grid_shape(program: ProgramDef, width, height, shape) -> tuple[int, ...]:
    dims = _requested_dims(program, width, height, shape)
    return _checked(program, dims)


def _requested_dims(program: ProgramDef, width, height, shape) -> tuple:
    if shape is not None:
        dims = tuple(shape)
    elif len(program.axes) == 2:
        if width is None or height is None:
            raise DiraxError(f"render {program.name!r} with width= and height= (in pixels)")
        dims = (width, height)
    elif len(program.axes) == 1 and width is not None:
        dims = (width,)
    else:
        raise DiraxError(
            f"program {program.name!r} has axes {program.axes}; give shape= with one size per axis"
        )
    return dims


def _checked(program: ProgramDef, dims: tuple) -> tuple[int, ...]:
    if len(dims) != len(program.axes):
        raise DiraxError(f"shape {dims} needs one size per axis {program.axes}")
    for d in dims:
        if isinstance(d, bool) or not isinstance(d, int | np.integer) or d < 1:
            raise DiraxError(f"grid sizes must be positive integers, got {dims}")
    return tuple(int(d) for d in dims)


def render_estimate(program, options: CompileOptions, dtype=None):
    """The memory `evaluate_fields` takes at its peak (`backends.memory.MemoryEstimate`): the
    evaluation and, for a vector program, its fields stacked into one (..., C) array."""
    estimate = pipeline.memory_estimate(program, options, dtype=dtype)
    assert options.shape is not None, "a render estimate needs the grid shape in its options"
    if program.output_size:
        itemsize = np.dtype(np.float32 if dtype is None else dtype).itemsize
        samples = int(np.prod(options.shape))
        estimate = estimate.plus("the stacked image", samples * program.output_size * itemsize)
    return estimate


def evaluate_fields(
    program, options: CompileOptions, values, seed, check, dtype, max_memory=None
) -> np.ndarray:
    """Run `program` compiled under `options` (backend, grid shape) and stack its field outputs
    as an image: the one evaluation path of programs and of the objects built from them
    (smoothed programs). A request whose `render_estimate` exceeds `max_memory` (bytes or
    '30G'; None: the memory this machine has available) is refused before it runs."""
    seed = check_seed(seed)
    assert options.shape is not None, "evaluate_fields needs the grid shape in its options"
    pipeline.check_memory(
        render_estimate(program, options, dtype),
        max_memory,
        f"evaluating {program.name!r} over {' x '.join(map(str, options.shape))} samples "
        f"on the {options.backend} backend",
        "Render a smaller size.",
    )
    result = pipeline.evaluate(program, options, values, seed=seed, check=check, dtype=dtype)
    return stack_channels(result.fields, program.output_size)


def stack_channels(fields: list[np.ndarray], channels: int) -> np.ndarray:
    """Output fields -> (..., C) array for vector programs, the one field for scalar ones."""
    return fields[0] if channels == 0 else np.stack(fields, axis=-1)


class Program(ProgramDef):
    """A traced-on-demand dirax program. Create one with the `@dx.program(...)` decorator.

    A program derived from another (`derive`: resampled, with random variables, with
    components removed) keeps its function and declarations and records the IR passes it
    applies to the trace (`passes`); derived programs with the same removed components share
    one trace.
    """

    def __init__(
        self,
        fn,
        params: dict[str, Param] | None,
        axes: tuple[str, ...],
        name: str,
        removed=frozenset(),
        *,
        size=None,
        raymarch_params=(),
        passes: tuple[Step, ...] = (),
    ):
        super().__init__(
            fn, params, axes, name, removed, size=size, raymarch_params=raymarch_params
        )
        self.passes = tuple(passes)
        self.params = (*self.params, *(spec for step in self.passes for spec in step.params))
        # whose trace the passes start from: a program with the declared parameters only
        self.trace_owner: Program = (
            Program(fn, params, axes, name, removed, size=size, raymarch_params=raymarch_params)
            if self.passes
            else self
        )

    @cached_property
    def graph(self) -> Graph:
        """The trace after this program's passes (the trace itself for a declared program)."""
        graph = self.trace_owner.traced
        for step in self.passes:
            graph = step.apply(graph)
        return graph if graph.name == self.name else dataclasses.replace(graph, name=self.name)

    @property
    def noisy(self) -> dict[str, tuple[int, ...]]:
        """The parameter components that random variables perturb, by name ({} if none)."""
        out: dict[str, tuple[int, ...]] = {}
        for step in self.passes:
            if isinstance(step, RandomVariables):
                out.update(step.noisy)
        return out

    def derive(
        self, *, removed=(), size=None, random_variables=None, keep_iterations=None
    ) -> Program:
        """A new program: this one with the components `removed` removed as well (re-traced),
        then drawn over its layout on a grid of `size` = (width, height) samples (the
        `transforms.resample` pass; this program itself when the size is its own), then with
        the `random_variables` pass (a `transforms.random_variables.RandomVariables`; the name
        gains "+rv"). Declarations, layout and earlier passes carry over. `keep_iterations`
        = N perforates every loop to its first N iterations first (`transforms.perforate`;
        the name gains "+keepN"; refused when its graph is built if there is no loop)."""
        out = self
        if removed:
            out = out._without_components(removed)
        if keep_iterations is not None:
            out = out._with_step(
                Perforate(int(keep_iterations)), name=f"{out.name}+keep{keep_iterations}"
            )
        if size is not None:
            out = out._resampled(tuple(size))
        if random_variables is not None:
            out = out._with_step(random_variables, name=f"{out.name}+rv")
        return out

    def without(self, names) -> Program:
        """A new program with the components `names` (one name or several) removed as well.

        Components are declared with `dx.eliminate_if_unused`; a removed one takes its fallback,
        so its nodes leave the graph. Parameters stay declared (the removed ones go unused).
        """
        return self.derive(removed=(names,) if isinstance(names, str) else names)

    def _without_components(self, names) -> Program:
        names = frozenset(names)
        known = self.components
        unknown = sorted((n for n in names if n not in known), key=repr)
        if unknown:
            listing = ", ".join(known) if known else "none (it never calls dx.eliminate_if_unused)"
            raise ParamError(
                f"program {self.name!r} has no component {', '.join(map(repr, unknown))}; "
                f"its components are: {listing}"
            )
        # a new trace (removal is a choice made while tracing), the same passes on top of it
        source = self.trace_owner._copy(removed=self.removed | names)
        return self._copy(removed=source.removed, trace_owner=source) if self.passes else source

    def _resampled(self, size: tuple[int, int]) -> Program:
        if len(self.axes) != 2:
            raise DiraxError(f"program {self.name!r} has axes {self.axes}; resampling needs x, y")
        (w0, h0), (width, height) = self.default_size, checked_size(size, self.name)
        if (w0, h0) == (width, height):
            return self
        return self._with_step(Resample((w0 / width, h0 / height)), size=(width, height))

    def _with_step(self, step: Step, name=None, size=None) -> Program:
        passes = (*self.passes, step)
        return self._copy(name=name, size=size, passes=passes, trace_owner=self.trace_owner)

    def _copy(self, *, removed=None, name=None, size=None, passes=None, trace_owner=None):
        """A Program like this one with the changes given; its own trace unless
        `trace_owner` (a program without passes) lends one."""
        out = Program(
            self.fn,
            self.declarations,
            self.axes,
            name or self.name,
            self.removed if removed is None else removed,
            size=size or self.size,
            raymarch_params=self.raymarch_params,
            passes=self.passes if passes is None else passes,
        )
        if trace_owner is not None:
            out.trace_owner = trace_owner
        return out

    def evaluate(
        self, shape, params=None, backend="jax", seed=0, check=False, dtype=None, max_memory=None
    ):
        """The output over a grid of `shape` samples (axis order), laid out last axis first;
        refused (MemoryLimitError) when its estimate exceeds `max_memory` (see render)."""
        values = resolve(self.params, params, self.name)
        options = CompileOptions(backend=backend, shape=tuple(shape))
        return evaluate_fields(self, options, values, seed, check, dtype, max_memory)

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
        """The image: (H, W) for a scalar program, (H, W, C) for a vector one.

        Pixel (i, j) is evaluated at x = j + 0.5, y = i + 0.5 (pixel centres, pixel units, y
        growing downwards). `params` maps names to values; names left out take defaults.
        A size whose memory estimate (`render_estimate`) exceeds `max_memory` (bytes or a
        size such as '30G'; None: the memory this machine has available now) raises
        MemoryLimitError before anything is allocated.
        """
        dims = _grid_shape(self, width, height, shape)
        return self.evaluate(dims, params, backend, seed, check, dtype, max_memory)

    def grid_dims(self, width=None, height=None, shape=None) -> tuple[int, ...]:
        """The grid size in axis order from width/height (2D) or shape=, checked."""
        return _grid_shape(self, width, height, shape)

    def grid_shape_of(self, array: np.ndarray) -> tuple[int, ...]:
        """The grid size (axis order) implied by an output-shaped array such as a cotangent."""
        array = np.asarray(array)
        k = len(self.axes)
        expected_ndim = k + (1 if self.output_size else 0)
        if array.ndim != expected_ndim or (
            self.output_size and array.shape[-1] != self.output_size
        ):
            want = "(H, W)" if k == 2 else f"{k} grid dims"
            want += f" + ({self.output_size},)" if self.output_size else ""
            raise ParamError(
                f"program {self.name!r} outputs "
                f"{f'a vec{self.output_size}' if self.output_size else 'a scalar'} per sample, "
                f"so the cotangent must have shape {want}; got {array.shape}"
            )
        return tuple(reversed(array.shape[:k]))

    def vjp(self, params, cotangent, method="ad", backend="jax", seed=0, **options):
        """d<cotangent, output>/d params: a dict name -> array of that parameter's shape.

        The grid size comes from the cotangent's shape. `method` picks the gradient
        ("ad", "fd"; see `dirax.gradients.METHODS`).
        """
        return gradients.vjp(
            self, params, cotangent, method=method, backend=backend, seed=seed, **options
        )

    def gradient_map(
        self,
        params,
        name,
        width=None,
        height=None,
        method="adelta",
        *,
        shape=None,
        backend="jax",
        seed=0,
        step=1e-3,
        assignment=gradients.MAP_ASSIGNMENT,
    ) -> np.ndarray:
        """Per-pixel d pixel / d `name`: (H, W, C), (H, W) for scalar programs, and a trailing
        axis of the parameter's size for vector parameters. Methods: adelta, ad, fd.
        `assignment` (adelta): "root" puts each edge's jump in the pixels it crosses,
        "average" half in each sample beside it (the dissertation's rule)."""
        dims = _grid_shape(self, width, height, shape)
        return gradients.gradient_map(
            self, params, name, dims, method, backend, seed, step, assignment
        )

    def info(self) -> dict:
        """Sizes, parameters and which of them are Dirac (move a discontinuity)."""
        graph = compile_graph(self)
        dep = analyze(graph)
        dirac = dirac_params(graph, dep)
        ops: dict[str, int] = {}
        for n in graph.nodes:
            ops[n.op.name.lower()] = ops.get(n.op.name.lower(), 0) + 1
        return {
            "name": self.name,
            "axes": self.axes,
            "channels": self.output_size,
            "nodes": len(graph.nodes),
            "ops": dict(sorted(ops.items())),
            "params": [
                {
                    "name": p.name,
                    "shape": p.shape,
                    "default": p.default if p.is_vector else p.default[0],
                    "range": (p.lo if p.is_vector else p.lo[0], p.hi if p.is_vector else p.hi[0]),
                    "dirac": [i for i in range(p.size) if (p.name, i) in dirac],
                }
                for p in self.params
            ],
            "dirac_params": sorted({name for name, _ in dirac}),
            "output_continuous": [not dep.discontinuous[o.id] for o in graph.outputs],
        }


def program(
    params: dict[str, Param] | None = None,
    axes=("x", "y"),
    name: str | None = None,
    *,
    size=None,
    raymarch_params=(),
):
    """Declare a dirax program: `@dx.program(params={...}, axes=("x", "y"))` over `fn(x, y, p)`.

    The function receives one traced value per axis and `p`, whose attributes are the
    parameters (scalars, or vectors for tuple defaults). It returns a scalar or a vec2/3/4.
    `size=(width, height)` declares the layout its defaults are drawn for (else
    `DEFAULT_SIZE`); `raymarch_params` names the parameters a `dx.raymarch` loop depends on,
    which random variables leave alone.
    """
    if callable(params) and not isinstance(params, dict):
        return Program(params, None, tuple(axes), params.__name__)  # bare @dx.program

    def decorate(fn) -> Program:
        return Program(
            fn,
            params,
            tuple(axes),
            name or fn.__name__,
            size=size,
            raymarch_params=raymarch_params,
        )

    return decorate
