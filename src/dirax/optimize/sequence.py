"""`fit_sequence`: fit the `rope` shader to a sequence of animation keyframes (§3.4.2).

An application on top of `dx.fit` (optimize.session) and the `rope` shader family; `dirax
fit-sequence` is its command line and `optimize.animate` renders the result in between.

Keyframes are fitted in order, each initialised from the previous result:

1. A new rope enters at the first keyframe, or when a fill colour appears that no rope has
   (`rope_init.fill_colors`); it gets `first_segments` segments laid along that colour's
   pixels (`rope_init`: the automatic stand-in for the dissertation's two clicks).
2. Otherwise the rope grows by one segment. `candidates` random segments are appended to the
   tail of each rope (length, turn, control and depth drawn around the tail's direction) and
   their L2 error with the new target compared with not adding (the previous result, which
   subdividing its last segment leaves unchanged). If no candidate beats not adding, the last
   segment is subdivided (de Casteljau at t = 1/2); otherwise the `keep` best candidates of
   the best rope initialise the restarts.
   Once a rope has been fitted, its look (the widths, the edge colour, its fill colour) is
   held (`hold_style`): later keyframes fit geometry and depth only.
3. After the last keyframe, a depth-only fit (a program whose only parameters are the joint
   and control depths, the rest frozen at the fitted values) searches the over/under order,
   from the fitted depths and from random ones; it is kept if it lowers the error.
4. The depths are passed back along each rope (`rope_layout.pass_depths`) to every earlier
   keyframe, whose pictures are rendered again.

Writes `keyframe_XX/{params.json,result.png,compare.png}`, `strip.png` (targets above,
results below) and `sequence.json` (the keyframes: target, segments, edit, parameters,
lineage, errors) into `out`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from dirax.dsl.functions import vec2, vec3, vec4
from dirax.errors import FitError
from dirax.optimize import rope_init, rope_layout, rundir
from dirax.optimize.images import read_image, resize, save_png
from dirax.optimize.report import compare_image, params_document, write_json
from dirax.optimize.session import fit
from dirax.program import Program
from dirax.random_variables import SCALE_SUFFIX
from dirax.shaders.rope import depth_names, make_rope, names

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp")
MAX_WIDTH = 240  # default fit width: CPU-sized
FIT_OPTIONS = {"schedule": "cosine", "alternations": 2, "stall_stages": 10**6}
NOISE = {"point": 0.02, "depth": 0.3, "width": 0.02}  # initial noise scales (random variables)
SEQUENCE_FILE = "sequence.json"
STYLE = ("width", "edge", "edge_color")


@dataclass
class Keyframe:
    """One fitted keyframe; `params` are JSON-ready, `lineage[r]` the joints' u of rope r."""

    index: int
    source: str
    counts: tuple[int, ...]
    edit: dict
    params: dict
    lineage: list[list[float]]
    mse: float
    seconds: float
    target: np.ndarray = field(repr=False)
    initial: np.ndarray = field(repr=False)
    image: np.ndarray = field(repr=False)
    init: dict = field(default_factory=dict, repr=False)  # the first restart's start
    mse_before_depths: float | None = None

    @property
    def psnr(self) -> float:
        return math.inf if self.mse <= 0 else 10.0 * math.log10(1.0 / self.mse)

    def to_json(self) -> dict:
        return {
            "index": self.index,
            "target": self.source,
            "segments": list(self.counts),
            "edit": self.edit,
            "mse": self.mse,
            "psnr_db": self.psnr if math.isfinite(self.psnr) else None,
            "mse_before_depth_pass": self.mse_before_depths,
            "seconds": self.seconds,
            "lineage": self.lineage,
            "params": self.params,
        }


@dataclass
class SequenceResult:
    keyframes: list[Keyframe]
    size: tuple[int, int]
    depth_pass: dict
    wall_seconds: float
    settings: dict
    files: dict = field(default_factory=dict)

    def program(self, k: int) -> Program:
        return make_rope(self.keyframes[k].counts)

    def summary(self) -> dict:
        return {
            "shader": "rope",
            "layout_size": [480, 480],
            "size": list(self.size),
            "wall_seconds": self.wall_seconds,
            "settings": self.settings,
            "depth_pass": self.depth_pass,
            "keyframes": [k.to_json() for k in self.keyframes],
        }


def load_targets(targets) -> list[tuple[str, np.ndarray]]:
    """A folder of keyframe images (sorted by name) or a list of paths/arrays -> [(name,
    (H, W, 3) array)]; every keyframe must have the same size."""
    if isinstance(targets, (str, Path)):
        folder = Path(targets)
        if not folder.is_dir():
            raise FitError(f"the keyframe folder {str(folder)!r} does not exist")
        files = sorted(p for p in folder.iterdir() if p.is_file() and not p.name.startswith("."))
        images = [p for p in files if p.suffix.lower() in IMAGE_SUFFIXES]
        if not images:
            found = ", ".join(p.name for p in files[:8]) or "nothing"
            raise FitError(
                f"no keyframe images (PNG, JPEG, ...) in {str(folder)!r}; it holds: {found}"
            )
        targets = images
    frames = []
    for k, item in enumerate(targets):
        if isinstance(item, (str, Path)):
            frames.append((str(item), read_image(item)))
        else:
            image = np.asarray(item, dtype=np.float32)
            image = np.repeat(image[..., None], 3, axis=-1) if image.ndim == 2 else image
            if image.ndim != 3 or image.shape[-1] < 3 or min(image.shape[:2]) < 2:
                raise FitError(f"keyframe {k}: an array must be (H, W, 3), got {image.shape}")
            frames.append((f"<array {k}>", image[..., :3]))
    if not frames:
        raise FitError("fit_sequence needs at least one keyframe")
    shape = frames[0][1].shape[:2]
    for name, image in frames[1:]:
        if image.shape[:2] != shape:
            raise FitError(
                f"keyframes differ in size: {frames[0][0]} is {shape[1]}x{shape[0]} but {name} "
                f"is {image.shape[1]}x{image.shape[0]}; give keyframes of one size"
            )
    return frames


_VECTORS = {2: vec2, 3: vec3, 4: vec4}  # a frozen vector parameter by its size


def only(program: Program, values: dict, free) -> Program:
    """`program` with every parameter but `free` frozen at `values`: a smaller search space
    (the depth-only pass, and later keyframes with the rope's look held)."""
    free = list(free)
    specs = {s.name: s for s in program.params}
    frozen = {}
    for name, spec in specs.items():
        if name not in free:
            v = [float(c) for c in np.atleast_1d(values[name])]
            frozen[name] = _VECTORS[len(v)](*v) if spec.is_vector else v[0]
    declarations = {}  # the free ones as declared (range, init, scale), defaulting to `values`
    for name in free:
        default = tuple(float(c) for c in np.atleast_1d(values[name]))
        declarations[name] = replace(program.declarations[name], default=default)
    fn = program.fn

    def view(x, y, p):
        return fn(x, y, SimpleNamespace(**frozen, **{n: getattr(p, n) for n in free}))

    return Program(
        view, declarations, program.axes, f"{program.name}_only", size=program.default_size
    )


def with_noise(params: dict, counts, depth_scale=None) -> dict:
    """An init dict with the noise scales of the random variables set (NOISE)."""
    out = dict(params)
    for r, n in enumerate(counts):
        kinds = names(r, n)
        for key in kinds["points"] + kinds["controls"]:
            out[key + SCALE_SUFFIX] = [NOISE["point"]] * 2
        for key in kinds["depths"] + kinds["control_depths"]:
            out[key + SCALE_SUFFIX] = NOISE["depth"] if depth_scale is None else depth_scale
    out["width" + SCALE_SUFFIX] = out["edge" + SCALE_SUFFIX] = NOISE["width"]
    return out


def _arrays(params: dict) -> dict:
    return {k: np.asarray(v, dtype=np.float64) for k, v in params.items()}


def _next_layout(f, source, target, params, counts, lineage, first_segments):
    """Step 1: (edit, params, counts, lineage) with a new rope per fill colour that no rope
    has (all of them at the first keyframe), or None when there is none."""
    known = [params[names(r, n)["color"][0]] for r, n in enumerate(counts)]
    new = [c for c in rope_init.fill_colors(target) if rope_init.is_new_color(c, known)]
    if not new:
        if f == 0:
            raise FitError(f"{source}: no rope found (no coloured stroke on a light background)")
        return None
    params = dict(params)
    if f == 0:
        w, e, edge_color = rope_init.stroke_widths(target)
        params |= {"width": math.sqrt(w), "edge": math.sqrt(e), "edge_color": edge_color}
    widths = (float(params["width"]) ** 2, float(params["edge"]) ** 2)
    added = []
    for color in new:
        added.append(len(counts))
        params |= rope_init.initial_rope(target, len(counts), first_segments, color, widths)
        counts, lineage = (*counts, first_segments), [*lineage, [*range(first_segments + 1)]]
    return {"kind": "first" if f == 0 else "new_rope", "ropes": added}, params, counts, lineage


def _held(counts, edit) -> list[str]:
    """The style parameters held at their fitted values: the widths, the edge colour and the
    fill colours, once the rope(s) they belong to have been fitted."""
    if edit["kind"] == "first":
        return []
    fresh = edit.get("ropes", []) if edit["kind"] == "new_rope" else []
    colors = [names(r, n)["color"][0] for r, n in enumerate(counts) if r not in fresh]
    return [*STYLE, *colors]


@dataclass(frozen=True)
class SequenceOptions:
    """What `fit_sequence` is asked beside the keyframes (its keywords, same defaults);
    `config_options` holds the other keyword options, which go to `dx.fit` over
    FIT_OPTIONS."""

    out: object
    size: tuple[int, int] | None = None
    restarts: int = 4
    iters: int = 300
    seed: int = 0
    progress: bool = True
    first_segments: int = 3
    candidates: int = 64
    keep: int = 5
    depth_iters: int | None = None
    hold_style: bool = True
    config_options: dict = field(default_factory=dict)

    def settings(self) -> dict:
        """The settings recorded in sequence.json."""
        settings = {
            "restarts": self.restarts,
            "iters": self.iters,
            "seed": self.seed,
            "first_segments": self.first_segments,
            "hold_style": self.hold_style,
        }
        return settings | {
            "candidates": self.candidates,
            "keep": self.keep,
            **FIT_OPTIONS,
            **self.config_options,
        }

    def fit_keywords(self) -> dict:
        """The keywords every `dx.fit` of the sequence gets."""
        return {**FIT_OPTIONS, **self.config_options, "prune": False, "progress": self.progress}


def fit_sequence(
    targets,
    *,
    out,
    size=None,
    restarts: int = 4,
    iters: int = 300,
    seed: int = 0,
    progress: bool = True,
    first_segments: int = 3,
    candidates: int = 64,
    keep: int = 5,
    depth_iters: int | None = None,
    hold_style: bool = True,
    **options,
) -> SequenceResult:
    """Fit rope keyframes in order (module docstring). `targets`: a folder or a list of
    images; `size`: fit size (default: the keyframes', at most 240 wide); `restarts`/`iters`
    per keyframe; `depth_iters` for the depth pass (default `iters`); `hold_style` keeps the
    widths and colours of the keyframe where a rope entered; other options go to `dx.fit`
    (FitConfig), over FIT_OPTIONS."""
    request = SequenceOptions(
        out=out,
        size=size,
        restarts=restarts,
        iters=iters,
        seed=seed,
        progress=progress,
        first_segments=first_segments,
        candidates=candidates,
        keep=keep,
        depth_iters=depth_iters,
        hold_style=hold_style,
        config_options=options,
    )
    return fit_sequence_with(targets, request)


def fit_sequence_with(targets, options: SequenceOptions) -> SequenceResult:
    """`fit_sequence` with its keywords gathered in `options`: steps 1-4, then the files."""
    start = time.perf_counter()
    frames = load_targets(targets)
    size = _fit_size(frames[0][1].shape, options.size)
    images = [resize(image, size, name) for name, image in frames]
    if options.first_segments < 1 or options.candidates < 1 or options.keep < 1:
        raise FitError("first_segments, candidates and keep must be positive integers")
    rng = np.random.default_rng(options.seed)
    fit_options = options.fit_keywords()
    log = _logger(options.progress)
    keyframes = _fit_keyframes(frames, images, size, rng, options, fit_options, log)
    depth_iters = options.depth_iters or options.iters
    depth_pass = _depth_pass(
        keyframes[-1], size, options.restarts, depth_iters, options.seed, rng, fit_options, log
    )
    _pass_back(keyframes, size)
    wall = time.perf_counter() - start
    result = SequenceResult(keyframes, size, depth_pass, wall, options.settings())
    result.files = write_sequence(options.out, result)
    return result


def _fit_size(shape, size) -> tuple[int, int]:
    """The fit size: `size`, or the keyframes' (`shape`) at most MAX_WIDTH wide."""
    h0, w0 = shape[:2]
    if size is None:
        size = (w0, h0) if w0 <= MAX_WIDTH else (MAX_WIDTH, max(2, round(h0 * MAX_WIDTH / w0)))
    width, height = size
    return (int(width), int(height))


def _logger(progress: bool):
    def log(message):
        if progress:
            print(f"dirax fit-sequence: {message}", flush=True)

    return log


def _fit_keyframes(frames, images, size, rng, options, fit_options, log) -> list[Keyframe]:
    """Steps 1-2 over the keyframes in order, each fit started from the previous result."""
    params: dict = {}  # the rope's fitted parameters so far, name -> value
    counts: tuple[int, ...] = ()
    lineage: list[list[float]] = []
    keyframes: list[Keyframe] = []
    for f, ((source, _), target) in enumerate(zip(frames, images, strict=True)):
        tick = time.perf_counter()
        rope = (params, counts, lineage)
        edit, params, counts, lineage, inits = _edit(
            f, source, target, rope, size, rng, options, log
        )
        held = _held(counts, edit) if options.hold_style else []
        result = _fit_keyframe(f, target, counts, inits, held, size, options, fit_options)
        params = {k: params[k] for k in held} | _arrays(result.params)
        keyframes.append(
            Keyframe(
                f,
                source,
                counts,
                edit,
                rope_layout.to_json(params),
                [list(u) for u in lineage],
                result.mse,
                time.perf_counter() - tick,
                target,
                result.initial,
                result.image,
                rope_layout.to_json(inits[0]),
            )  # fmt: skip
        )
        log(f"keyframe {f}: {counts} segments, PSNR {keyframes[-1].psnr:.2f} dB")
    return keyframes


def _edit(f, source, target, rope, size, rng, options: SequenceOptions, log):
    """Step 1 or 2 at keyframe f for `rope` = (params, counts, lineage) fitted so far:
    (edit, params, counts, lineage, init dicts)."""
    params, counts, lineage = rope
    layout = _next_layout(f, source, target, params, counts, lineage, options.first_segments)
    if layout is not None:
        edit, params, counts, lineage = layout
        log(f"keyframe {f}: new rope(s) {edit['ropes']} of {options.first_segments} segments")
        return edit, params, counts, lineage, [params]
    # no new colour: grow a rope by a segment
    edit, counts, inits, decision = rope_init.grow(
        params, counts, target, size, rng, options.candidates, options.keep
    )
    lineage = [*lineage]
    lineage[edit["rope"]] = rope_layout.grow_lineage(lineage[edit["rope"]], edit["kind"])
    edit |= decision
    log(
        f"keyframe {f}: {edit['kind']} rope {edit['rope']} (mse not adding "
        f"{decision['not_adding_mse']:.4g}, best appended "
        f"{decision['best_append_mse']:.4g})"
    )
    return edit, params, counts, lineage, inits


def _fit_keyframe(f, target, counts, inits, held, size, options: SequenceOptions, fit_options):
    """The fit of keyframe f from `inits` (noise scales added), the `held` look frozen."""
    program = make_rope(counts)
    if held:
        free = [p.name for p in program.params if p.name not in held]
        program = only(program, inits[0], free)
        inits = [{k: v for k, v in i.items() if k not in held} for i in inits]
    return fit(
        program,
        target,
        size=size,
        restarts=options.restarts,
        iters=options.iters,
        seed=options.seed + f,
        init=[with_noise(i, counts) for i in inits],
        **fit_options,
    )


def _depth_pass(last: Keyframe, size, restarts, iters, seed, rng, fit_options, log) -> dict:
    """Step 3: fit only the depths of the last keyframe; keep them if the error drops."""
    counts, params = last.counts, _arrays(last.params)
    free = depth_names(counts)
    program = only(make_rope(counts), params, free)
    starts = [{k: params[k] for k in free}]
    starts += [{k: rng.uniform(-1.0, 1.0) for k in free} for _ in range(restarts - 1)]
    starts = [with_noise(s, counts, depth_scale=1.0) for s in starts]
    result = fit(
        program,
        last.target,
        size=size,
        restarts=restarts,
        iters=iters,
        seed=seed + 10_000,
        init=starts,
        **fit_options,
    )
    kept = result.mse < last.mse
    record = {"mse_before": last.mse, "mse_after": result.mse, "kept": bool(kept)}
    if kept:
        params |= _arrays(result.params)
        last.params, last.image, last.mse_before_depths = (
            rope_layout.to_json(params),
            result.image,
            last.mse,
        )
        last.mse = result.mse
    log(
        f"depth pass: mse {record['mse_before']:.4g} -> {record['mse_after']:.4g} "
        f"({'kept' if kept else 'rejected'})"
    )
    return record


def _pass_back(keyframes: list[Keyframe], size) -> None:
    """Step 4: the last keyframe's depths along each rope into every earlier keyframe."""
    last = keyframes[-1]
    final = _arrays(last.params)
    for kf in keyframes[:-1]:
        new = rope_layout.pass_depths(
            final, last.counts, last.lineage, _arrays(kf.params), kf.counts, kf.lineage
        )
        kf.params = rope_layout.to_json(new)
        kf.image = rope_init.render(kf.counts, new, size, supersample=4)
        kf.mse_before_depths, kf.mse = kf.mse, rope_init.mse(kf.image, kf.target)


def write_sequence(out_dir, result: SequenceResult) -> dict:
    """keyframe_XX/{params.json,result.png,compare.png}, strip.png and sequence.json."""
    out = Path(out_dir)
    rundir.before_write(out)  # a --force claim on `out`: the earlier run goes now
    out.mkdir(parents=True, exist_ok=True)
    files = {}
    for kf in result.keyframes:
        folder = out / f"keyframe_{kf.index:02d}"
        folder.mkdir(exist_ok=True)
        write_json(folder / "params.json", params_document(kf.params))
        save_png(folder / "result.png", kf.image)
        save_png(folder / "compare.png", compare_image(kf.target, kf.initial, kf.image))
        files[f"keyframe_{kf.index:02d}"] = folder
    gutter = np.ones((result.keyframes[0].target.shape[0], 4, 3), dtype=np.float32)
    rows = []
    for which in ("target", "image"):
        parts = []
        for kf in result.keyframes:
            parts += [getattr(kf, which), gutter]
        rows.append(np.concatenate(parts[:-1], axis=1))
    strip = np.concatenate([rows[0], np.ones((4, rows[0].shape[1], 3)), rows[1]], axis=0)
    save_png(out / "strip.png", strip)
    write_json(out / SEQUENCE_FILE, result.summary())
    files["strip.png"], files[SEQUENCE_FILE] = out / "strip.png", out / SEQUENCE_FILE
    return files
