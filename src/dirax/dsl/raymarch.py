"""`dx.raymarch`: the RaymarchingLoop primitive of dissertation §3.1, traced into plain IR.

The user gives a signed distance function `sdf` (a Python function of a vec3 position returning
a distance, or a (distance, label) pair; it may close over parameters and use dx.min / dx.max /
dx.abs for CSG), a ray origin o and a direction d per sample. Tracing:

1. the SDF body is traced once on placeholder positions (INPUT leaves that never reach the
   program), with its gradient in the position (`transforms.ad.node_vjp`) and its "flipped"
   twin f1, in which the min/max node with the closest decision |a - b| (ties: the one nearer
   the leaves) and every min/max that chose the same operand take their other operand
   (§3.1.4.3: O(n) in the number of min/max nodes);
2. the sphere-tracing loop is unrolled at trace time: `steps` times p = o + t d,
   t <- min(t + f(p), t_max), tracking the t of the closest approach |f|, then a few Newton
   steps on f = 0 from there (`_refine`); the march hits where that distance is below
   1e-6 t (the dissertation's test, with its 4e-4 tightened: see HIT_RATIO). A NaN
   distance anywhere along the march (it makes t NaN from there on), or a zero-length
   direction, makes the sample invalid: it renders as a miss;
3. the body is instantiated again at the final position p = o + t d: the normal (the SDF's
   gradient there), the label, and, for the gradient, f0, f1, their derivatives in t and in the
   sampling axes with t fixed, and the decision of every min/max.

With gradient="implicit" (the default) the loop is recorded as an `ir.regions.MarchLoop` in the
program's graph record: the ad and adelta transforms then never differentiate the iterations (the
implicit-function-theorem rule, transforms.raymarch and transforms.adelta.raymarch). With
gradient="unrolled" no record is written, so every transform differentiates the unrolled loop
with its general rules (for comparison; a long tape).
"""

from __future__ import annotations

from dataclasses import dataclass

from dirax.dsl import functions as fn
from dirax.dsl.trace import active_trace, trace_error
from dirax.dsl.values import Expr, Vec, as_node, is_number, trace_of
from dirax.errors import TraceError
from dirax.ir.graph import topo_order
from dirax.ir.node import GraphBuilder, Node
from dirax.ir.ops import DType, Op
from dirax.ir.regions import MarchLoop
from dirax.transforms.ad import node_vjp

GRADIENTS = ("implicit", "unrolled")
# hit where the closest distance < HIT_RATIO * t. The dissertation's code uses 4e-4, which
# widened a sphere's silhouette by ~0.08 px at 128x128; after the Newton refinement
# (`_refine`) hits converge to rounding level, so the test can be tight: 1e-6 t moves the
# silhouette by 1e-6 t / (world size of a pixel at t), 1e-4 px for a 1-unit-per-pixel camera
# at t = 100, and stays well above float32 rounding of f (~1e-7 t).
HIT_RATIO = 1e-6
NEWTON_STEPS = 3
NEWTON_MIN_SLOPE = 1e-6  # |df/dt| below this: a sphere step instead of Newton's
FAR = 1e30  # "no approach yet"


class RaymarchError(TraceError):
    """A `dx.raymarch` call that cannot be traced: a bad SDF, step count, ray or option."""


def _fail(message: str) -> RaymarchError:
    return RaymarchError(str(trace_error(message)))


def substitute(b: GraphBuilder, order, roots, mapping: dict[int, Node]) -> list[Node]:
    """`roots` rebuilt with the nodes of `mapping` (id -> node) replaced; `order` is a topological
    order covering the roots. Nodes that do not depend on a replaced node are kept as they are."""
    new = dict(mapping)
    for node in order:
        if node.id in new or not node.src:
            continue
        src = [new.get(s.id, s) for s in node.src]
        if any(a is not s for a, s in zip(src, node.src, strict=True)):
            new[node.id] = b.node(node.op, *src, arg=node.arg, loc=node.loc)
    return [new.get(r.id, r) for r in roots]


class _Body:
    """An SDF traced once on placeholder positions, to be instantiated at any position."""

    def __init__(self, trace, sdf, index: int):
        b = trace.builder
        self.b = b
        self.placeholders = [b.leaf(Op.INPUT, f"raymarch{index}:p{i}") for i in range(3)]
        out = sdf(Vec(*[Expr(n, trace) for n in self.placeholders]))
        label = None
        if isinstance(out, tuple) and len(out) == 2:
            out, label = out
        if isinstance(out, Vec):
            raise _fail(
                f"the SDF given to dx.raymarch returned a vec{len(out)}; it must return one "
                "signed distance (a scalar), or a (distance, label) pair"
            )
        if not (is_number(out) or (isinstance(out, Expr) and not out.is_bool)):
            raise _fail(
                "the SDF given to dx.raymarch must return a signed distance (a number or a "
                f"traced scalar), got {type(out).__name__}"
                + (" (a condition)" if isinstance(out, Expr) else "")
            )
        if label is not None and not (
            is_number(label) or (isinstance(label, Expr) and not label.is_bool)
        ):
            raise _fail("the label an SDF returns must be a scalar (e.g. dx.select(a < b, 0, 1))")
        self.dist = as_node(out, trace)
        self.label = None if label is None else as_node(label, trace)
        self.grad = node_vjp(b, self.dist, self.placeholders)
        self.decisions, self.flipped = self._flipped()
        self.grad1 = node_vjp(b, self.flipped, self.placeholders)
        roots = [self.dist, self.flipped, *self.grad, *self.grad1, *self.decisions]
        if self.label is not None:
            roots.append(self.label)
        self.order = topo_order(roots)
        self.dist_order = topo_order([self.dist])

    def _depends(self, order) -> set[int]:
        ids = {p.id for p in self.placeholders}
        for node in order:
            if any(s.id in ids for s in node.src):
                ids.add(node.id)
        return ids

    def _flipped(self) -> tuple[tuple[Node, ...], Node]:
        """(decision of each min/max, the SDF with the closest decision inverted)."""
        b = self.b
        order = topo_order([self.dist])
        varying = self._depends(order)
        mm = [n for n in order if n.op in (Op.MIN, Op.MAX) and n.id in varying]
        if not mm:
            return (), self.dist
        # min(a, b) takes a where a <= b, max(a, b) where a >= b (as the AD rules break ties)
        decisions = [b.node(Op.LE if n.op is Op.MIN else Op.GE, *n.src) for n in mm]
        gaps = [b.node(Op.ABS, b.node(Op.SUB, *n.src)) for n in mm]
        closest = gaps[0]
        for g in gaps[1:]:
            closest = b.node(Op.MIN, closest, g)
        # c*: the first (nearest the leaves) min/max whose gap is the smallest
        star, earlier = [], b.const(False)
        for g in gaps:
            s = b.node(Op.AND, b.node(Op.LE, g, closest), b.node(Op.NOT, earlier))
            star.append(s)
            earlier = b.node(Op.OR, earlier, s)
        # invert every min/max that chose the operand c* chose (c* itself included)
        users: dict[int, list[tuple[int, bool]]] = {}
        for j, n in enumerate(mm):
            for is_a, operand in ((True, n.src[0]), (False, n.src[1])):
                users.setdefault(operand.id, []).append((j, is_a))

        def chose(j: int, is_a: bool) -> Node:
            return decisions[j] if is_a else b.node(Op.NOT, decisions[j])

        flips = [b.const(False)] * len(mm)
        for k, n in enumerate(mm):
            for is_a, operand in ((True, n.src[0]), (False, n.src[1])):
                picked = b.node(Op.AND, star[k], chose(k, is_a))
                for j, j_is_a in users[operand.id]:
                    flips[j] = b.node(Op.OR, flips[j], b.node(Op.AND, picked, chose(j, j_is_a)))
        index = {n.id: j for j, n in enumerate(mm)}
        new: dict[int, Node] = {}
        for node in order:
            if not node.src or node.id not in varying:
                continue
            src = [new.get(s.id, s) for s in node.src]
            same = b.node(node.op, *src, arg=node.arg, loc=node.loc)
            if node.id in index:
                other = b.node(Op.MAX if node.op is Op.MIN else Op.MIN, *src, loc=node.loc)
                same = b.node(Op.SELECT, flips[index[node.id]], other, same)
            new[node.id] = same
        return tuple(decisions), new.get(self.dist.id, self.dist)

    def at(self, roots, position: list[Node], order=None) -> list[Node]:
        mapping = {p.id: q for p, q in zip(self.placeholders, position, strict=True)}
        return substitute(self.b, order or self.order, roots, mapping)


def _vec3(value, what: str) -> Vec:
    if isinstance(value, tuple | list) and len(value) == 3:
        value = Vec(*value)
    if not isinstance(value, Vec) or len(value) != 3:
        got = f"a vec{len(value)}" if isinstance(value, Vec) else type(value).__name__
        raise _fail(f"dx.raymarch's {what} must be a vec3, got {got}")
    return value


@dataclass(frozen=True)
class MarchOptions:
    """The checked options of one `dx.raymarch` call."""

    steps: int
    t_max: float
    t_min: float
    gradient: str  # one of GRADIENTS


def _options(sdf, steps, t_max, t_min, gradient) -> MarchOptions:
    if not callable(sdf):
        raise _fail(f"dx.raymarch needs an SDF function of a vec3, got {type(sdf).__name__}")
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
        raise _fail(f"dx.raymarch needs steps >= 1 (an integer), got {steps!r}")
    if gradient not in GRADIENTS:
        raise _fail(f"gradient must be one of {GRADIENTS}, got {gradient!r}")
    for name, value in (("t_max", t_max), ("t_min", t_min)):
        if not is_number(value):
            raise _fail(f"dx.raymarch's {name} must be a number, got {type(value).__name__}")
    if not float(t_max) > float(t_min):
        raise _fail(f"dx.raymarch needs t_max > t_min, got t_max={t_max}, t_min={t_min}")
    return MarchOptions(steps, float(t_max), float(t_min), gradient)


def _rays(origin, direction) -> tuple[Vec, Vec]:
    o, d = _vec3(origin, "origin"), _vec3(direction, "direction")
    if all(is_number(c) for c in d) and sum(float(c) ** 2 for c in d) == 0.0:
        raise _fail("dx.raymarch's direction has length 0; give each ray a direction")
    return o, d


@dataclass(frozen=True)
class _Approach:
    """The unrolled march: t after the last step, and t and |f| at the closest approach."""

    t: Expr
    t_best: Expr
    closest: Expr


def _march(trace, body: _Body, o: Vec, d: Vec, opts: MarchOptions) -> _Approach:
    """The sphere-tracing loop, unrolled. A NaN distance makes t NaN for the rest of the march
    (min propagates NaN), so one test at the end finds it; the closest approach never takes a
    NaN (NaN < x is false). t's bound is max(t_max, t_best) = t_max: the same value, but each
    step then reads the previous step's tracking, so an interpreter that evaluates the nodes
    depth-first finishes each step before the next (memory does not grow with the steps)."""

    def dist_at(p: Vec) -> Expr:
        nodes = [as_node(c, trace) for c in p]
        return Expr(body.at([body.dist], nodes, body.dist_order)[0], trace)

    t: Expr | float = opts.t_min
    t_best: Expr | float = opts.t_min
    closest: Expr | float = FAR
    for _ in range(opts.steps):
        dist = dist_at(o + d * t)
        gap = fn.abs(dist)
        better = gap < closest
        t_best = fn.select(better, t, t_best)
        closest = fn.select(better, gap, closest)
        t = fn.min(t + dist, fn.max(opts.t_max, t_best))
    # every step reads the traced distance, so after one (steps >= 1) all three are traced
    assert isinstance(t, Expr) and isinstance(t_best, Expr) and isinstance(closest, Expr)
    return _refine(trace, body, o, d, opts, _Approach(t, t_best, closest))


def _refine(trace, body: _Body, o: Vec, d: Vec, opts: MarchOptions, march: _Approach):
    """NEWTON_STEPS Newton steps on f(o + t d) = 0 from the closest approach, each probe
    tracked like a march step.

    Sphere tracing creeps towards a surface it meets at a grazing angle (each step shrinks f
    by about the factor 1 - |cos|), so near a silhouette a hitting ray can end well above the
    surface and a missing ray can pass within any tolerance of it: a test |f| < tol then
    widens the silhouette by tol. Newton's step t <- t - f / f' (f' = <grad f, d>) converges
    quadratically on a hitting ray (from outside a convex surface it never passes the root;
    past it, f < 0, it steps back), while on a missing ray every probe keeps |f| >= its
    closest approach m > 0. So after the refinement a hit's |f| is at rounding level and a
    tolerance of HIT_RATIO t can be tight (the silhouette moves by HIT_RATIO t, far below a
    pixel). Probes are clamped to [t_min, t_max]; one where f' is ~0 takes a sphere step."""

    def probe(t: Expr) -> tuple[Expr, Expr]:
        p = [as_node(c, trace) for c in (o + d * t)]
        dist, *grad = body.at([body.dist, *body.grad], p)
        slope = fn.dot(Vec(*[Expr(g, trace) for g in grad]), d)
        return Expr(dist, trace), slope

    t, t_best, closest = march.t_best, march.t_best, march.closest
    for step in range(NEWTON_STEPS + 1):
        dist, slope = probe(t)
        if step:  # the first probe is the closest approach itself
            gap = fn.abs(dist)
            better = gap < closest
            t_best = fn.select(better, t, t_best)
            closest = fn.select(better, gap, closest)
        if step == NEWTON_STEPS:
            break
        steep = fn.abs(slope) > NEWTON_MIN_SLOPE
        newton = t - dist / fn.select(steep, slope, 1.0)
        t = fn.clamp(fn.select(steep, newton, t + dist), opts.t_min, opts.t_max)
    return _Approach(march.t, t_best, closest)


@dataclass(frozen=True)
class _Surface:
    """The march's outputs, sanitised: an invalid sample is a miss at t_max, zero normal."""

    t: Node
    hit: Node  # 1.0 / 0.0
    position: list[Node]  # p = o + t d, t the sanitised t
    grad: Vec  # the SDF's gradient at p (0 where invalid)
    label: Expr | None
    invalid: Expr
    invalid_node: Node


def _surface(trace, body: _Body, o: Vec, d: Vec, march: _Approach, t_max: float) -> _Surface:
    bad = (fn.dot(d, d) <= 0.0) | (march.t != march.t)
    bad_node = as_node(bad, trace, DType.BOOL)
    bad = Expr(bad_node, trace)
    converged = (march.closest < HIT_RATIO * march.t_best) & ~bad
    t_hat = fn.select(bad, t_max, march.t_best)
    hit_f = fn.select(converged, 1.0, 0.0)
    t_node, hit_node = as_node(t_hat, trace), as_node(hit_f, trace)
    p_hat = [as_node(c, trace) for c in (o + d * Expr(t_node, trace))]
    raw_grad = [Expr(g, trace) for g in body.at(body.grad, p_hat)]
    grad = Vec(*[fn.select(bad, 0.0, g) for g in raw_grad])
    label = None
    if body.label is not None:
        label = fn.select(bad, 0.0, Expr(body.at([body.label], p_hat)[0], trace))
    return _Surface(t_node, hit_node, p_hat, grad, label, bad, bad_node)


def _loop_record(trace, body: _Body, d: Vec, surface: _Surface, index: int) -> MarchLoop:
    """What the implicit-function-theorem rule reads (ir.regions.MarchLoop)."""
    b, p_hat, t_node = trace.builder, surface.position, surface.t
    f0, f1 = body.at([body.dist, body.flipped], p_hat)
    g0 = [as_node(c, trace) for c in surface.grad]
    axes = [b.leaf(Op.AXIS, i) for i in range(len(trace.axes))]
    gd0, *fx0 = node_vjp(b, f0, [t_node, *axes])
    gd1, *fx1 = node_vjp(b, f1, [t_node, *axes])
    raw = Vec(*[Expr(g, trace) for g in body.at(body.grad, p_hat)])
    cos = fn.abs(Expr(gd0, trace)) / (fn.length(raw) * fn.length(d) + 1e-20)
    outputs = [t_node, surface.hit, *g0]
    if surface.label is not None:
        outputs.append(as_node(surface.label, trace))
    # a constant output (a normal component of a plane, a fixed label) is a hash-consed
    # CONST shared with the rest of the program: it is no loop output
    unique = [n for n in {n.id: n for n in outputs}.values() if n.src]
    return MarchLoop(
        index=index,
        t=t_node,
        hit=surface.hit,
        outputs=tuple(unique),
        f0=f0,
        f1=f1,
        cos=as_node(cos, trace),
        gd0=gd0,
        gd1=gd1,
        fx0=tuple(fx0),
        fx1=tuple(fx1),
        decisions=tuple(body.at(list(body.decisions), p_hat)),
        invalid=surface.invalid_node,
    )


class RaymarchingLoop:
    """A sphere-traced ray per sample: `.t`, `.hit` (bool), `.position`, `.normal` (unit),
    `.label` (None unless the SDF returns one), `.distance` (the closest approach |f|) and
    `.invalid` (bool: NaN SDF along the march or a zero-length direction; such samples are
    misses and get no gradient). See the module docstring and docs/raymarch.md."""

    def __init__(
        self,
        sdf,
        origin,
        direction,
        steps: int = 64,
        t_max: float = 100.0,
        t_min: float = 0.0,
        gradient: str = "implicit",
    ):
        opts = _options(sdf, steps, t_max, t_min, gradient)
        o, d = _rays(origin, direction)
        trace = trace_of(o, d) or active_trace("dx.raymarch")
        index = len(trace.loops)
        body = _Body(trace, sdf, index)
        march = _march(trace, body, o, d, opts)
        surface = _surface(trace, body, o, d, march, opts.t_max)
        self.t = Expr(surface.t, trace)
        self.hit = Expr(surface.hit, trace) > 0.5
        self.position = o + d * self.t
        self.normal = surface.grad / fn.max(fn.length(surface.grad), 1e-12)
        self.label = surface.label
        self.distance = march.closest
        self.invalid = surface.invalid
        self.steps = steps
        self.gradient = gradient
        if gradient == "implicit":  # "unrolled" writes no record: the loop is plain nodes
            trace.loops.append(_loop_record(trace, body, d, surface, index))


def raymarch(
    sdf, origin, direction, steps=64, t_max=100.0, t_min=0.0, gradient="implicit"
) -> RaymarchingLoop:
    """Sphere-trace `sdf` along origin + t * direction (per sample) in `steps` steps; see
    `RaymarchingLoop` for what the result holds, and docs/raymarch.md."""
    return RaymarchingLoop(sdf, origin, direction, steps, t_max, t_min, gradient)
