"""Which pixel a half kernel's jump goes to: the dissertation's averaging or root weighting.

Part of the Aδ transform (issue 21). Every edge between a sample c and its neighbour n = c + o
(one step along the sampling axis a) is seen twice: by c's half kernel towards n and by n's
half kernel towards c. Each computes the whole jump term J = jump · ∂g/∂θ / |g_n - g_c|
(Eq. 2.11) and the two halves of a sample are averaged with weight 1/2 (§2.5), so

- "average" (the dissertation's rule): c and n each keep J/2, wherever between them the edge
  lies. Summed over the image this is exact to first order, but half of every edge's
  derivative sits in a pixel that the edge does not touch.
- "root": the term goes to the pixels the edge crosses. Along the segment c -> n the
  condition g is linear to first order, so its secant root lies at the fraction

      tau = |g_c| / (|g_c| + |g_n|) = |g_c| / |g_n - g_c|      (g_c, g_n of opposite sign)

  of the way. Sample c's pixel box reaches half way to n, so with no other information the
  jump belongs to c iff tau < 1/2, i.e. iff |g_c| < |g_n|. With two sampling axes the edge is
  not a point but a line through the root with slope s = |∂g/∂b| / |∂g/∂a| against the
  other axis b: inside c's row (b in [-1/2, 1/2] around c) it is the segment
  {tau + s·beta : beta in [-1/2, 1/2]} along a, of which the part before 1/2 lies in c's box:

      F_c = clamp((1/2 - tau) / s + 1/2, 0, 1),   F_n = 1 - F_c,

  which is F_c = clamp((|g_n| - |g_c|) / D + 1/2, 0, 1) with D = 2 |g_n - g_c| s = 2 |∂g/∂b|
  (pixel units). c's half kernel keeps 2 F_c J (the averaging halves it again), so
  c and n together keep J: the image sum is the average rule's. For a straight edge and a
  constant ∂g/∂θ this is exact per pixel: the row's Dirac mass (∂g/∂θ / |∇g|) · (edge length
  in the row) is split in proportion to the edge length in each box. The segment never
  reaches the sample before c (tau >= 0 and s <= 1; s is clamped to 1, the axis choice keeps
  the axis along which g changes most), so each sample needs only its own two half kernels.
  ∂g/∂b is the central difference along b, averaged over c and n; c and n compute the same D
  and opposite numerators, so F_c + F_n = 1 up to one rounding.

With one sampling axis (audio) s = 0; with three or more the slope is not used either (s = 0,
the nearest-sample rule). Edges whose g is not available (a hit against a hit in a ray-marching
loop) keep the averaging (F = 1/2).
"""

from __future__ import annotations

from dirax.ir.node import Node
from dirax.ir.ops import Op

ASSIGNMENTS = ("average", "root")
SPREAD_FLOOR = 1e-12  # D below this: the edge is parallel to the other axis (s = 0)


def check_assignment(assignment: str) -> str:
    if assignment not in ASSIGNMENTS:
        raise ValueError(f"assignment is 'average' or 'root', got {assignment!r}")
    return assignment


def share(ctx, numerator: Node, spread: Node) -> Node:
    """2 F with F = clamp(numerator / spread + 1/2, 0, 1): this half kernel's factor on its
    jump term (2 F_c above; numerator = |g_n| - |g_c|, spread = D)."""
    b = ctx.b
    safe = b.node(Op.MAX, spread, ctx.const(SPREAD_FLOOR))
    fraction = ctx.add(ctx.div(numerator, safe), ctx.const(0.5))
    fraction = b.node(Op.MIN, b.node(Op.MAX, fraction, ctx.const(0.0)), ctx.const(1.0))
    return ctx.mul(ctx.const(2.0), fraction)


def other_axis(ctx) -> int | None:
    """The sampling axis b across which an edge is a line (two axes only), else None."""
    n_axes = len(ctx.graph.axes)
    return 1 - ctx.axis if n_axes == 2 else None


def across(ctx, here: Node) -> Node:
    """4 |∂g/∂b| in pixel units for the field `here` (g at c): the central differences along
    b at c and at n, summed (the same number in c's and in n's half kernel)."""
    b = ctx.b
    axis = other_axis(ctx)
    assert axis is not None, "across() needs a second sampling axis"
    central = ctx.sub(
        b.node(Op.NEIGHBOR, here, arg=(axis, 1)), b.node(Op.NEIGHBOR, here, arg=(axis, -1))
    )
    there = b.node(Op.NEIGHBOR, central, arg=(ctx.axis, ctx.offset))
    return b.node(Op.ABS, ctx.add(central, there))


def comparison_share(ctx, g_now: Node, g_nb: Node, size: Node, varies_across: bool) -> Node:
    """2 F_c for a clause g = a - b that flipped between c and n (|g_n - g_c| = size);
    `varies_across`: whether g depends on the other sampling axis at all."""
    b = ctx.b
    numerator = ctx.sub(b.node(Op.ABS, g_nb), b.node(Op.ABS, g_now))
    if not varies_across or other_axis(ctx) is None:
        return share(ctx, numerator, ctx.const(0.0))
    # D = 2 |∂g/∂b| = |sum of the two central differences| / 2, at most 2 size (s <= 1)
    spread = ctx.mul(ctx.const(0.5), across(ctx, g_now))
    spread = b.node(Op.MIN, spread, ctx.mul(ctx.const(2.0), size))
    return share(ctx, numerator, spread)


def silhouette_share(ctx, miss_gap: Node, slope_a: Node, slope_b: Node | None, c_hits: Node):
    """2 F_c for a ray-marched silhouette between c and n, from the ray that misses.

    Its closest approach m = min_t f(o + t d) is a smooth function of the pixel position whose
    zero set is the silhouette, and (envelope theorem) its derivative along a is ∂f/∂x_a at
    fixed t, D0. So the silhouette lies q = m / |D0| pixels from the missing sample (Newton's
    step; clamped to [0, 1]): tau = q when c misses, 1 - q when c hits. The slope against b is
    s = |∂f/∂x_b| / |∂f/∂x_a| at the same site (at most 1), and F_c = clamp((1/2 - tau)/s + 1/2).
    """
    b = ctx.b
    tiny = ctx.const(SPREAD_FLOOR)
    along = b.node(Op.MAX, b.node(Op.ABS, slope_a), tiny)
    q = b.node(Op.MIN, ctx.div(b.node(Op.ABS, miss_gap), along), ctx.const(1.0))
    from_miss = ctx.sub(ctx.const(0.5), q)  # 1/2 - tau when c is the missing sample
    numerator = ctx.where(c_hits, ctx.neg(from_miss), from_miss)
    if slope_b is None:
        return share(ctx, numerator, ctx.const(0.0))
    s = b.node(Op.MIN, ctx.div(b.node(Op.ABS, slope_b), along), ctx.const(1.0))
    return share(ctx, numerator, s)


__all__ = [
    "ASSIGNMENTS",
    "across",
    "check_assignment",
    "comparison_share",
    "other_axis",
    "share",
    "silhouette_share",
]
