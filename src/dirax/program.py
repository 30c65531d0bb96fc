"""`@dx.program` and the `Program` a user calls: render, vjp, info, without.

Sits on top of the pipeline: it asks the compile path (`dirax.compile`) for the IR and runs it
there, which keeps the lowered function for the next render. Tracing itself lives in
`dsl.program`; gradient methods in `gradients`.
"""

from __future__ import annotations

import numpy as np

from dirax import compile as pipeline
from dirax import gradients
from dirax.analysis import analyze, dirac_params
from dirax.compile import CompileOptions, compile_graph
from dirax.dsl.params import Param, resolve
from dirax.dsl.program import ProgramDef
from dirax.errors import DiraxError, ParamError, check_seed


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


def evaluate_fields(program, options: CompileOptions, values, seed, check, dtype) -> np.ndarray:
    """Run `program` compiled under `options` (backend, grid shape) and stack its field outputs
    as an image: the one evaluation path of programs and of the objects built from them
    (smoothed programs)."""
    seed = check_seed(seed)
    result = pipeline.evaluate(program, options, values, seed=seed, check=check, dtype=dtype)
    return stack_channels(result.fields, program.output_size)


def stack_channels(fields: list[np.ndarray], channels: int) -> np.ndarray:
    """Output fields -> (..., C) array for vector programs, the one field for scalar ones."""
    return fields[0] if channels == 0 else np.stack(fields, axis=-1)


# attributes a shader may attach to its program; `without` copies them to the reduced program
_CARRIED_ATTRIBUTES = ("default_size", "init_ranges", "param_scales")


class Program(ProgramDef):
    """A traced-on-demand dirax program. Create one with the `@dx.program(...)` decorator."""

    def without(self, names) -> Program:
        """A new program with the components `names` (one name or several) removed as well.

        Components are declared with `dx.eliminate_if_unused`; a removed one takes its fallback,
        so its nodes leave the graph. Parameters stay declared (the removed ones go unused).
        """
        names = frozenset((names,) if isinstance(names, str) else names)
        known = self.components
        unknown = sorted((n for n in names if n not in known), key=repr)
        if unknown:
            listing = ", ".join(known) if known else "none (it never calls dx.eliminate_if_unused)"
            raise ParamError(
                f"program {self.name!r} has no component {', '.join(map(repr, unknown))}; "
                f"its components are: {listing}"
            )
        declarations = {s.name: Param(s.default, s.lo, s.hi, s.is_vector) for s in self.params}
        out = Program(self.fn, declarations, self.axes, self.name, removed=self.removed | names)
        for attr in _CARRIED_ATTRIBUTES:
            if hasattr(self, attr):
                setattr(out, attr, getattr(self, attr))
        return out

    def evaluate(self, shape, params=None, backend="jax", seed=0, check=False, dtype=None):
        """The output over a grid of `shape` samples (axis order), laid out last axis first."""
        values = resolve(self.params, params, self.name)
        options = CompileOptions(backend=backend, shape=tuple(shape))
        return evaluate_fields(self, options, values, seed, check, dtype)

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
    ) -> np.ndarray:
        """The image: (H, W) for a scalar program, (H, W, C) for a vector one.

        Pixel (i, j) is evaluated at x = j + 0.5, y = i + 0.5 (pixel centres, pixel units, y
        growing downwards). `params` maps names to values; names left out take defaults.
        """
        dims = _grid_shape(self, width, height, shape)
        return self.evaluate(dims, params, backend, seed, check, dtype)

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
    ) -> np.ndarray:
        """Per-pixel d pixel / d `name`: (H, W, C), (H, W) for scalar programs, and a trailing
        axis of the parameter's size for vector parameters. Methods: adelta, ad, fd."""
        dims = _grid_shape(self, width, height, shape)
        return gradients.gradient_map(self, params, name, dims, method, backend, seed, step)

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


def program(params: dict[str, Param] | None = None, axes=("x", "y"), name: str | None = None):
    """Declare a dirax program: `@dx.program(params={...}, axes=("x", "y"))` over `fn(x, y, p)`.

    The function receives one traced value per axis and `p`, whose attributes are the
    parameters (scalars, or vectors for tuple defaults). It returns a scalar or a vec2/3/4.
    """
    if callable(params) and not isinstance(params, dict):
        return Program(params, None, tuple(axes), params.__name__)  # bare @dx.program

    def decorate(fn) -> Program:
        return Program(fn, params, tuple(axes), name or fn.__name__)

    return decorate
