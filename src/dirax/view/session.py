"""What `dirax view` edits: one program, its current parameter values and where they are saved.

Sits between the command line and the HTTP server (`dirax.view.server`): a SOURCE is resolved
to (program, params) as `dirax export` does (`dirax.loader.load_source`), the GLSL comes
from `dirax.export` (the es300 flavour, one uniform per parameter), and a save writes
params.json atomically (`dirax.optimize.report.write_json`), with the pruned components under
"$removed" as the fit wrote them.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from dirax.backends.glsl_shader import ANIMATE, FULLSCREEN_CORNERS, FULLSCREEN_VERTEX, slots
from dirax.compile import compile_graph
from dirax.dsl.params import resolve
from dirax.errors import DiraxError, ParamError
from dirax.view.values import parse_values

if TYPE_CHECKING:
    from dirax.program import Program


def _finite(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None  # JSON has no infinity


def _slider_range(spec, value: np.ndarray, init: dict) -> list[list[float]]:
    """Per component, the slider's [lo, hi]: the declared range where finite, else the
    program's init range, else the value +- max(1, |value|)."""
    guess = init.get(spec.name)
    out = []
    for i, (lo, hi) in enumerate(zip(spec.lo, spec.hi, strict=True)):
        v = float(value[i])
        if guess is not None:  # (lo, hi), each a number or one per component
            g_lo, g_hi = (
                float(np.broadcast_to(np.asarray(b, np.float64), (spec.size,))[i]) for b in guess
            )
        else:
            g_lo, g_hi = v - max(1.0, abs(v)), v + max(1.0, abs(v))
        g_lo, g_hi = min(g_lo, v), max(g_hi, v)
        out.append([lo if math.isfinite(lo) else g_lo, hi if math.isfinite(hi) else g_hi])
    return out


def _as_json(spec, value) -> float | list[float]:
    floats = [float(v) for v in np.asarray(value, np.float64).reshape(-1)]
    return floats if spec.is_vector else floats[0]


@dataclass
class ViewSession:
    """The program shown by the page, its current values (name -> float64 array, every
    declared parameter) and the params.json the page saves to."""

    program: Program
    values: dict[str, np.ndarray]
    save_path: Path
    origin: str | None = None
    glsl: str = ""
    uniforms: list = field(default_factory=list)  # glsl_shader.Slot of each parameter uniform
    dirac: dict = field(default_factory=dict)  # name -> indices of the components moving edges
    lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    @classmethod
    def load(cls, source: str, program_spec: str | None = None, save: str | None = None):
        """SOURCE as `dirax export` reads it; `save` defaults to the fit folder's params.json,
        else ./params.json."""
        from dirax.export import export_glsl
        from dirax.loader import load_source

        program, params, origin = load_source(source, program_spec)
        if len(program.axes) != 2:
            raise DiraxError(
                f"dirax view draws images over two axes; {program.name!r} has {program.axes}"
            )
        try:
            values = resolve(program.params, params, program.name)
            glsl = export_glsl(program, values, flavour="es300")
        except ParamError as error:
            raise ParamError(f"{origin}: {error}" if origin else str(error)) from None
        if glsl.count(ANIMATE) != 1:
            raise DiraxError("the exported GLSL has no animate() function the page can edit")
        if save is not None:
            path = Path(save)
        elif Path(source).is_dir():
            path = Path(source) / "params.json"
        else:
            path = Path("params.json")
        if not path.parent.is_dir():
            raise DiraxError(
                f"--save: the folder {str(path.parent)!r} of {str(path)!r} does not exist; "
                f"create it first (mkdir -p {path.parent}) or pick another --save path"
            )
        dirac = {p["name"]: p["dirac"] for p in program.info()["params"]}
        return cls(program, values, path, origin, glsl, slots(compile_graph(program)), dirac)

    def size(self) -> tuple[int, int]:
        from dirax.shaders import default_size

        width, height = default_size(self.program)
        return (width, height)

    def current(self) -> dict:
        """The current values as params.json writes them: a number or a list per name."""
        with self.lock:
            return {s.name: _as_json(s, self.values[s.name]) for s in self.program.params}

    def shader_document(self) -> dict:
        """The JSON of GET /shader: the es300 GLSL, its parameter uniforms and the layout."""
        width, height = self.size()
        init = self.program.init_ranges
        with self.lock:
            values = dict(self.values)
        params = []
        for slot in self.uniforms:
            spec = slot.spec
            params.append(
                {
                    "name": spec.name,
                    "uniform": slot.name,
                    "size": spec.size,
                    "vector": spec.is_vector,
                    "value": _as_json(spec, values[spec.name]),
                    "lo": [_finite(v) for v in spec.lo],
                    "hi": [_finite(v) for v in spec.hi],
                    "range": _slider_range(spec, values[spec.name], init),
                    "dirac": self.dirac.get(spec.name, []),
                }
            )
        return {
            "name": self.program.name,
            "source": self.origin,
            "save_to": str(self.save_path),
            "removed": sorted(self.program.removed),
            "width": width,
            "height": height,
            "glsl": self.glsl,
            "animate": ANIMATE,
            "vertex": FULLSCREEN_VERTEX,
            "corners": list(FULLSCREEN_CORNERS),
            "params": params,
        }

    def save(self, body: bytes) -> dict:
        """Check the values in a POST body (`parse_values`; raises RejectedValues), take them
        and write every parameter to `save_path` atomically. Returns the JSON answer."""
        from dirax.optimize.report import params_document, write_json

        posted = parse_values(body, self.program.params)
        with self.lock:
            values = dict(self.values)
            values.update({k: np.asarray(v, np.float64) for k, v in posted.items()})
            doc = {s.name: _as_json(s, values[s.name]) for s in self.program.params}
            try:
                write_json(self.save_path, params_document(doc, self.program.removed))
            except OSError as error:
                raise DiraxError(f"cannot write {str(self.save_path)!r}: {error}") from None
            self.values = values
        return {"ok": True, "saved": str(self.save_path), "names": sorted(posted)}
