"""Edits of rope parameters between keyframes: subdivide, append, pass depths back.

Pure NumPy on parameter dicts of `dirax.shaders.rope` programs (`counts` = segments per rope),
shared by the sequence fit (`optimize.sequence`, which grows the rope keyframe by keyframe) and
the animation export (`optimize.animate`, which needs two keyframes with the same layout).

Each rope also carries its *lineage*: the position u of every joint along the rope of the last
keyframe, so that depths found at the end can be passed back. A rope starts with joints at
u = 0..N; appending a segment adds u_N + 1; subdividing the last segment at t = 1/2 inserts
the midpoint of its u-interval (de Casteljau's split is exact, so a segment's t is affine in u).
"""

from __future__ import annotations

import numpy as np

from dirax.shaders.rope import names


def _vec(params, name) -> np.ndarray:
    return np.asarray(params[name], dtype=np.float64)


def _bezier(a, c, b, t):
    s = 1.0 - t
    return s * s * a + 2.0 * s * t * c + t * t * b


def to_json(params: dict) -> dict:
    """Arrays -> floats and lists (what params.json holds)."""
    out = {}
    for key, value in params.items():
        array = np.asarray(value, dtype=np.float64)
        out[key] = float(array) if array.ndim == 0 else [float(v) for v in array]
    return out


def _renumber(params, rope, old_n, new_rope) -> dict:
    """`params` with rope `rope`'s per-segment entries replaced by `new_rope` (points,
    controls, depths, control_depths lists for its new segment count)."""
    out = {k: v for k, v in params.items() if k not in sum(names(rope, old_n).values(), [])}
    kinds = names(rope, len(new_rope["controls"]))
    for kind in ("points", "controls", "depths", "control_depths"):
        out.update(zip(kinds[kind], new_rope[kind], strict=True))
    out[kinds["color"][0]] = params[names(rope, old_n)["color"][0]]
    return out


def rope_lists(params, rope, n) -> dict:
    """Rope `rope`'s points, controls, depths and control depths as lists of arrays/floats."""
    kinds = names(rope, n)
    return {
        "points": [_vec(params, k) for k in kinds["points"]],
        "controls": [_vec(params, k) for k in kinds["controls"]],
        "depths": [float(params[k]) for k in kinds["depths"]],
        "control_depths": [float(params[k]) for k in kinds["control_depths"]],
    }


def subdivide_last(params, counts, rope) -> tuple[dict, tuple[int, ...]]:
    """Split rope `rope`'s last segment at t = 1/2 (exactly the same curve and depth)."""
    n = counts[rope]
    r = rope_lists(params, rope, n)
    a, c, b = r["points"][-2], r["controls"][-1], r["points"][-1]
    za, zc, zb = r["depths"][-2], r["control_depths"][-1], r["depths"][-1]
    mid, zmid = _bezier(a, c, b, 0.5), _bezier(za, zc, zb, 0.5)
    r["points"] = r["points"][:-1] + [mid, b]
    r["controls"] = r["controls"][:-1] + [(a + c) / 2, (c + b) / 2]
    r["depths"] = r["depths"][:-1] + [zmid, zb]
    r["control_depths"] = r["control_depths"][:-1] + [(za + zc) / 2, (zc + zb) / 2]
    return _renumber(params, rope, n, r), _bumped(counts, rope)


def append(params, counts, rope, joint=None, control=None, depth=None, control_depth=None):
    """Add a segment at rope `rope`'s tail: from its last joint through `control` to `joint`
    (default: a degenerate segment, the tail point repeated, so the picture is unchanged)."""
    n = counts[rope]
    r = rope_lists(params, rope, n)
    tail, z_tail = r["points"][-1], r["depths"][-1]
    joint = tail.copy() if joint is None else np.asarray(joint, dtype=np.float64)
    control = (tail + joint) / 2 if control is None else np.asarray(control, dtype=np.float64)
    depth = z_tail if depth is None else float(depth)
    control_depth = (z_tail + depth) / 2 if control_depth is None else float(control_depth)
    r["points"].append(joint)
    r["controls"].append(control)
    r["depths"].append(depth)
    r["control_depths"].append(control_depth)
    return _renumber(params, rope, n, r), _bumped(counts, rope)


def _bumped(counts, rope) -> tuple[int, ...]:
    return tuple(n + (i == rope) for i, n in enumerate(counts))


def grow_lineage(u: list[float], edit: str) -> list[float]:
    """A rope's joint positions after `edit` ('append' or 'subdivide')."""
    if edit == "append":
        return [*u, u[-1] + 1.0]
    if edit == "subdivide":
        return [*u[:-1], (u[-2] + u[-1]) / 2, u[-1]]
    raise ValueError(edit)


def depth_at(params, rope, n, u_joints, u) -> float:
    """The depth of rope `rope` (lineage `u_joints`) at position u along it."""
    r = rope_lists(params, rope, n)
    k = int(np.clip(np.searchsorted(u_joints, u, side="right") - 1, 0, n - 1))
    t = (u - u_joints[k]) / (u_joints[k + 1] - u_joints[k])
    return float(
        _bezier(r["depths"][k], r["control_depths"][k], r["depths"][k + 1], np.clip(t, 0.0, 1.0))
    )


def pass_depths(final, final_counts, final_u, params, counts, u) -> dict:
    """`params` (an earlier keyframe: `counts`, lineages `u`) with the depths of `final`
    (the last keyframe) taken over along each rope: joints read the final depth at their u,
    controls make each segment's depth meet it at the middle of the segment."""
    out = dict(params)
    for rope, n in enumerate(counts):
        if rope >= len(final_counts):
            continue
        kinds = names(rope, n)
        uj = u[rope]

        def z(v, rope=rope):
            return depth_at(final, rope, final_counts[rope], final_u[rope], v)

        for k in range(n + 1):
            out[kinds["depths"][k]] = z(uj[k])
        for k in range(n):
            mid = z((uj[k] + uj[k + 1]) / 2)
            ends = out[kinds["depths"][k]] + out[kinds["depths"][k + 1]]
            out[kinds["control_depths"][k]] = 2.0 * mid - ends / 2.0
    return out


def apply_edit(params, counts, edit: dict) -> tuple[dict, tuple[int, ...]]:
    """`params` moved to the layout of the next keyframe without changing the picture:
    edit = {'kind': 'append' | 'subdivide', 'rope': r} (a degenerate or exactly split segment)
    or {'kind': 'new_rope', ...} (nothing to do here: the new rope is not drawn yet)."""
    kind = edit["kind"]
    if kind == "append":
        return append(params, counts, edit["rope"])
    if kind == "subdivide":
        return subdivide_last(params, counts, edit["rope"])
    raise ValueError(f"no layout edit for {kind!r}")
