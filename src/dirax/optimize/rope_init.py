"""Initialisations read off a target image for the rope sequence fit (§3.4.2): fill colours,
stroke and edge widths, a new rope's centre line (the automatic stand-in for the dissertation's
two clicks), and the append-or-subdivide decision with its sampled candidate segments.

Used by `optimize.sequence` on top of the `rope` shader. The target is an (H, W, 3) array at
the fit size; everything returned is in the shader's layout (480x480) coordinates.

- Pixels are background (every channel > 0.85), edge (every channel < 0.3) or fill (the
  rest). Fill pixels whose 4 neighbours all have nearly the same colour (so not antialiased
  blends) are grouped greedily by colour: a colour is a group of at least 0.3% of the image.
- A rope's centre line: the largest connected region of its fill colour; its two ends are
  found by a double sweep of geodesic distances (the pixel farthest from anywhere, then the
  one farthest from it), which works for a rope that does not yet cross itself (a first
  keyframe). The rope starts at the end nearer to the image border (a rope entering from
  off-frame), the left one on a tie; this is the direction the dissertation's click gave.
  Joints and controls are placed at equal geodesic steps, each the mean of the pixels at that
  distance (a cross-section), controls so that each segment passes the middle one.
- Growing a rope (`grow`): candidate segments at each rope's tail, two in three ending on a
  rope pixel of the target that the current picture leaves white (within 4 segment lengths;
  half of them among the farthest fifth of such pixels), one in three anywhere
  around the tail's direction; the control continues the tail's tangent, or makes the
  segment pass another such pixel, or is the chord's middle jittered; L2 against the target
  decides (see `optimize.sequence`).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from dirax.errors import FitError
from dirax.optimize import rope_layout
from dirax.optimize.space import resampled
from dirax.shaders.rope import MARGIN, SIZE, make_rope, names

WHITE, DARK = 0.85, 0.3
SAME_COLOR = 0.08  # max per-channel difference to a neighbour for a "clean" fill pixel
MERGE = 0.2  # fill colours closer than this (max channel difference) are one colour
MIN_SHARE = 0.003  # a colour must cover this share of the image


def _scale(shape) -> tuple[float, float]:
    h, w = shape[:2]
    return SIZE[0] / w, SIZE[1] / h


def classify(target: np.ndarray):
    """(fill mask of clean pixels, edge mask, background mask)."""
    background = np.all(target > WHITE, axis=-1)
    edge = np.all(target < DARK, axis=-1)
    fill = ~background & ~edge
    clean = fill.copy()
    for axis in (0, 1):
        for shift in (1, -1):
            other = np.roll(target, shift, axis=axis)
            clean &= np.all(np.abs(other - target) < SAME_COLOR, axis=-1)
    return clean, edge, background


def fill_colors(target: np.ndarray) -> list[np.ndarray]:
    """The fill colours of the ropes in `target`, most frequent first."""
    clean, _, _ = classify(target)
    pixels = target[clean]
    if not len(pixels):
        return []
    bins = np.round(pixels * 8).astype(int)
    keys, inverse, counts = np.unique(bins, axis=0, return_inverse=True, return_counts=True)
    groups: list[list] = []  # [centre, count, members]
    for k in np.argsort(-counts):
        centre = pixels[inverse.reshape(-1) == k].mean(axis=0)
        for g in groups:
            if np.max(np.abs(g[0] - centre)) < MERGE:
                g[1] += counts[k]
                g[2].append(k)
                break
        else:
            groups.append([centre, counts[k], [k]])
    out = []
    for _, count, members in groups:
        if count >= MIN_SHARE * clean.size:
            out.append(np.median(pixels[np.isin(inverse.reshape(-1), members)], axis=0))
    return out


def color_mask(target: np.ndarray, color) -> np.ndarray:
    """Pixels of `target` whose colour is within MERGE of `color` (max channel difference)."""
    return np.max(np.abs(target - np.asarray(color)[None, None]), axis=-1) < MERGE


def is_new_color(color, known, tolerance=MERGE) -> bool:
    return all(np.max(np.abs(np.asarray(color) - np.asarray(k))) >= tolerance for k in known)


def stroke_widths(target: np.ndarray) -> tuple[float, float, np.ndarray]:
    """(stroke width w, edge width e, edge colour) in layout pixels, from the areas of the
    rope (non-background) and of its dark band over the length of the fill's centre line."""
    clean, edge, background = classify(target)
    sx, _ = _scale(target.shape)
    length = 0.0
    labels, n = ndimage.label(clean)  # clean fill: no thin lines of antialiased blends
    for k in range(1, n + 1):
        region = labels == k
        if region.sum() > MIN_SHARE * region.size:
            length += _geodesic_length(region)
    if length <= 0:
        raise FitError("the target shows no rope: no coloured stroke on a light background")
    w = float((~background).sum() / length) * sx
    e = float(edge.sum() / (2 * length)) * sx
    color = np.median(target[edge], axis=0) if edge.any() else np.zeros(3)
    return w, max(e, 0.5), color


def _graph(mask: np.ndarray):
    """The 8-neighbour pixel graph of `mask` (edge weights 1 and sqrt 2), and pixel coords."""
    index = -np.ones(mask.shape, dtype=np.int64)
    ys, xs = np.nonzero(mask)
    index[ys, xs] = np.arange(len(ys))
    rows, cols, weights = [], [], []
    h, w = mask.shape
    for dy, dx, weight in ((0, 1, 1.0), (1, 0, 1.0), (1, 1, 2**0.5), (1, -1, 2**0.5)):
        y2, x2 = ys + dy, xs + dx
        ok = (y2 >= 0) & (y2 < h) & (x2 >= 0) & (x2 < w)
        ok[ok] &= mask[y2[ok], x2[ok]]
        rows.append(index[ys[ok], xs[ok]])
        cols.append(index[y2[ok], x2[ok]])
        weights.append(np.full(int(ok.sum()), weight))
    n = len(ys)
    graph = coo_matrix(
        (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)
    )
    return graph.tocsr(), ys, xs


def _ends(mask):
    graph, ys, xs = _graph(mask)
    d0 = dijkstra(graph, directed=False, indices=0)
    a = int(np.argmax(np.where(np.isfinite(d0), d0, -1)))
    da = dijkstra(graph, directed=False, indices=a)
    b = int(np.argmax(np.where(np.isfinite(da), da, -1)))
    return graph, ys, xs, a, b, da


def _geodesic_length(mask) -> float:
    *_, b, da = _ends(mask)
    return float(da[b])


def largest_region(mask: np.ndarray) -> np.ndarray:
    labels, n = ndimage.label(mask, structure=np.ones((3, 3)))
    if n == 0:
        raise FitError("no pixels of the rope's colour in the target")
    sizes = ndimage.sum(mask, labels, index=range(1, n + 1))
    return labels == 1 + int(np.argmax(sizes))


def _border_of(xs, ys, w, h):
    return np.minimum(np.minimum(xs, ys), np.minimum(w - 1 - xs, h - 1 - ys))


def centre_line(mask: np.ndarray, n_segments: int, fill_half_width: float):
    """(points, controls) in layout pixels of a rope with `n_segments` segments along the
    region `mask` (see the module docstring); `fill_half_width` in fit pixels."""
    graph, ys, xs, a, b, da = _ends(mask)
    h, w = mask.shape

    def border(k):
        return _border_of(xs[k], ys[k], w, h)

    if (border(b), xs[b]) < (border(a), xs[a]):  # start at the end nearer a border
        a, b = b, a
    sources: np.ndarray | list[int]  # the nodes dijkstra measures from
    if border(a) <= 2:  # entering from off-frame: measure from the whole border crossing
        sources = np.flatnonzero(
            (_border_of(xs, ys, w, h) <= 1) & (np.hypot(xs - xs[a], ys - ys[a]) < h / 4)
        )
    else:
        sources = [a]
    da = dijkstra(graph, directed=False, indices=sources, min_only=True)
    total = float(da[b])
    start = 0.0 if border(a) <= 2 else min(fill_half_width, total / 4)
    end = total if border(b) <= 2 else max(total - fill_half_width, 3 * total / 4)
    sx, sy = _scale(mask.shape)

    def at(s):
        near = np.abs(da - s) <= 1.0
        if not near.any():
            near = np.abs(da - s) <= np.min(np.abs(da - s)) + 1e-9
        return np.array([(xs[near].mean() + 0.5) * sx, (ys[near].mean() + 0.5) * sy])

    steps = np.linspace(start, end, 2 * n_segments + 1)
    samples = [at(s) for s in steps]
    points = samples[::2]
    controls = [2 * samples[2 * k + 1] - (points[k] + points[k + 1]) / 2 for k in range(n_segments)]
    return points, controls


def initial_rope(target, rope: int, n_segments: int, color, widths) -> dict:
    """Parameters of rope `rope` with `n_segments` segments laid along the pixels of `color`
    in `target`, at depth 0."""
    w, e = widths[0], widths[1]
    sx, _ = _scale(target.shape)
    region = largest_region(color_mask(target, color) & ~classify(target)[2])
    points, controls = centre_line(region, n_segments, max(w / 2 - e, 1.0) / sx)
    kinds = names(rope, n_segments)
    lo, hi = -200.0, SIZE[0] + 200.0
    out = {k: np.clip(p, lo, hi) for k, p in zip(kinds["points"], points, strict=True)}
    out.update({k: np.clip(c, lo, hi) for k, c in zip(kinds["controls"], controls, strict=True)})
    out.update({k: 0.0 for k in kinds["depths"] + kinds["control_depths"]})
    out[kinds["color"][0]] = np.asarray(color, dtype=np.float64)
    return out


def render(counts, params, size, supersample=1) -> np.ndarray:
    """Rope `counts` with `params` at `size`, k x k samples per pixel averaged (NumPy)."""
    w, h = size
    k = supersample
    view = resampled(make_rope(counts), (w * k, h * k))
    image = np.asarray(view.render(w * k, h * k, params, backend="numpy"))
    return image.reshape(h, k, w, k, -1).mean(axis=(1, 3)) if k > 1 else image


def mse(a, b) -> float:
    """Mean squared difference of two images."""
    return float(np.mean((np.asarray(a, np.float64) - np.asarray(b, np.float64)) ** 2))


def append_candidates(params, counts, target, size, rng, count) -> list[tuple]:
    """`count` random segments appended at the tail of each rope: [(mse, rope, params,
    counts)] sorted by their error against `target`."""
    out = []
    w, h = size
    missing = ~np.all(target > WHITE, axis=-1) & np.all(
        render(counts, params, size) > WHITE, axis=-1
    )  # rope in the target, background in the current picture
    ys, xs = np.nonzero(missing)
    unexplained = np.stack([(xs + 0.5) * 480.0 / w, (ys + 0.5) * 480.0 / h], axis=-1)
    for rope, n in enumerate(counts):
        r = rope_layout.rope_lists(params, rope, n)
        pts, tail = r["points"], r["points"][-1]
        lengths = [np.linalg.norm(b - a) for a, b in zip(pts[:-1], pts[1:], strict=True)]
        typical = float(np.clip(np.mean(lengths), 40.0, 200.0))
        tangent = tail - r["controls"][-1]
        if np.linalg.norm(tangent) < 1e-6:
            tangent = tail - pts[-2]
        tangent = tangent / max(np.linalg.norm(tangent), 1e-6)
        distance = np.linalg.norm(unexplained - tail, axis=-1)
        inside = distance < 4.0 * typical
        near, dist = unexplained[inside], distance[inside]
        far = near[dist >= np.quantile(dist, 0.8)] if len(near) else near
        for i in range(count):
            if len(near) and i % 3:  # two in three end on a rope pixel not yet explained,
                pool = far if i % 3 == 2 else near  # half of them among the farthest ones
                joint = pool[rng.integers(len(pool))]
                length = max(float(np.linalg.norm(joint - tail)), 1.0)
            else:  # one in three anywhere around the tail's direction
                length = typical * rng.uniform(0.5, 1.5)
                turn = rng.uniform(-0.75 * np.pi, 0.75 * np.pi)
                c, s = np.cos(turn), np.sin(turn)
                direction = np.array(
                    [c * tangent[0] - s * tangent[1], s * tangent[0] + c * tangent[1]]
                )
                joint = tail + length * direction
            kind = rng.integers(3)
            if kind == 0:  # tangent-continuous at the tail
                control = tail + tangent * length * rng.uniform(0.3, 1.5)
            elif kind == 1 and len(near):  # through a second unexplained pixel at t = 1/2
                control = 2 * near[rng.integers(len(near))] - (tail + joint) / 2
            else:
                control = (tail + joint) / 2 + 0.4 * length * rng.normal(size=2)
            control = np.clip(control, -MARGIN, SIZE[0] + MARGIN)
            z = float(np.clip(r["depths"][-1] + rng.uniform(-1.0, 1.0), -2.0, 2.0))
            zc = float(np.clip((r["depths"][-1] + z) / 2 + rng.uniform(-0.3, 0.3), -2.0, 2.0))
            grown, grown_counts = rope_layout.append(params, counts, rope, joint, control, z, zc)
            error = mse(render(grown_counts, grown, size), target)
            out.append((error, rope, grown, grown_counts))
    out.sort(key=lambda c: c[0])
    return out


def grow(params, counts, target, size, rng, candidates, keep):
    """Decide between appending and subdividing (module docstring, step 2): (edit, counts,
    init dicts, decision record)."""
    not_adding = mse(render(counts, params, size), target)
    sampled = append_candidates(params, counts, target, size, rng, candidates)
    decision = {"not_adding_mse": not_adding, "best_append_mse": sampled[0][0]}
    if sampled[0][0] < not_adding:
        rope = sampled[0][1]
        best = [c for c in sampled if c[1] == rope][:keep]
        decision["kept"] = len(best)
        return {"kind": "append", "rope": rope}, best[0][3], [c[2] for c in best], decision
    # subdivide the rope that explains its colour worst (the only one, for a single rope)
    errors = []
    image = render(counts, params, size)
    for rope in range(len(counts)):
        mask = color_mask(target, params[names(rope, counts[rope])["color"][0]])
        errors.append(mse(image[mask], target[mask]) * mask.sum() if mask.any() else 0.0)
    rope = int(np.argmax(errors))
    split, split_counts = rope_layout.subdivide_last(params, counts, rope)
    return {"kind": "subdivide", "rope": rope}, split_counts, [split], decision
