"""The smoothing transform: a graph -> the graph of its Gaussian-convolved approximation (ch. 5).

An IR -> IR pass (`compile.TRANSFORMS["smooth"]`; `dirax.smooth` is the user-facing entry).
The sampling axes are independent Gaussian inputs, X_a ~ N(x_a, σ_a²) with x_a the sample's
coordinate (σ = 0.5 px for shaders); parameters, constants, RANDOM and INPUT leaves are exact.
One forward sweep over `graph.nodes` gives every node a `Stat` (mean, variance); the output
graph's outputs are the means of the original outputs (optionally also their variances).

Each node gets a rule (`NodeRule`): "gaussian" (adaptive Gaussian, §2.1), "dorn" (§2.2),
"none" (the op on the means) or "mc" with n in {2, 4, 8, 16, 32} samples (§2.3), and a ρ mode
("zero", "constant", "affine") for its binary moments. The default rule applies to every node;
`rules` overrides it per node id or per Op. A node that depends on no random input is computed
exactly whatever its rule. An op with no closed-form rule (rules.NO_RULE) is sampled by MC and
a `SmoothingFallbackWarning` names it.
"""

from __future__ import annotations

import numbers
from collections.abc import Mapping
from dataclasses import dataclass, field

from dirax.errors import SmoothingError, warn_user
from dirax.ir.graph import Graph
from dirax.ir.node import GraphBuilder, Node
from dirax.ir.ops import Op
from dirax.ir.verify import verify
from dirax.transforms.smooth.context import SmoothContext, Stat
from dirax.transforms.smooth.mc import Sampler, mc_groups
from dirax.transforms.smooth.rules import NO_RULE, RULE_TABLES

RULES = ("gaussian", "dorn", "none", "mc")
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
        if self.rule not in RULES:
            raise SmoothingError(f"unknown smoothing rule {self.rule!r}; choose one of {RULES}")
        if self.samples not in MC_SAMPLES:
            raise SmoothingError(f"MC sample counts are {MC_SAMPLES}, got {self.samples!r}")
        if self.rho not in RHO_MODES:
            raise SmoothingError(f"unknown rho mode {self.rho!r}; choose one of {RHO_MODES}")


def parse_rule(spec, default: NodeRule) -> NodeRule:
    """A NodeRule from "gaussian", "dorn", "none", "mc" or "mc:16" (or a NodeRule)."""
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
    _warn_fallbacks(graph, rules, random_axes, default)

    def is_mc(n: Node) -> bool:
        if not n.src or n.op is Op.NEIGHBOR or not random_axes[n.id]:
            return False
        r = rules[n.id].rule
        return r == "mc" or (n.op in NO_RULE and r in ("gaussian", "dorn"))

    groups = mc_groups(graph.nodes, is_mc)
    ctx = SmoothContext(GraphBuilder(), graph, sigmas, random_axes, dict(options.rho_table or {}))
    sampler = Sampler(ctx)
    for node in graph.nodes:
        if not node.src:
            stat = _leaf_stat(ctx, node)
        elif node.op is Op.NEIGHBOR:
            stat = _neighbor(ctx, node)
        elif not random_axes[node.id]:
            stat = _exact_node(ctx, node)
        elif node.id in groups:
            root = groups[node.id]
            n = rules[root].samples if rules[root].rule == "mc" else default.samples
            stat = sampler.sample(node, root, groups, n)
        else:
            rule = rules[node.id]
            srcs = [ctx.stats[s.id] for s in node.src]
            stat = RULE_TABLES[rule.rule][node.op](ctx, node, srcs, rule.rho)
        ctx.stats[node.id] = stat
    return verify(_output_graph(ctx, graph, options.with_variance))


def _warn_fallbacks(graph: Graph, rules, random_axes, default: NodeRule) -> None:
    """Name, once, the ops that have no closed-form rule and are sampled by MC instead."""
    names = {
        n.op.name.lower()
        for n in graph.nodes
        if n.op in NO_RULE and random_axes[n.id] and rules[n.id].rule in ("gaussian", "dorn")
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
    meta = {**graph.meta, "smoothed": True}
    return Graph(
        f"{graph.name}.smooth",
        tuple(outputs),
        graph.axes,
        graph.params,
        tuple(names),
        inputs=graph.inputs,
        meta=meta,
    )
