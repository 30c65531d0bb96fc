"""Variants: one smoothing rule per expression node of a program, the genome of the search.

Part of `dirax.tune` (the genetic search of spec §4, on top of `dirax.smoothing`). A `Space`
is built once per program from its traced graph (`compile.compile_graph`): the *expression
nodes* are the non-leaf nodes that depend on a smoothed axis (the others are computed exactly
whatever their rule, so searching over them is wasted), listed in DFS post-order
(`Graph.nodes`). A `Variant` is a tuple of `Gene`s aligned with that list:

    Gene(rule, samples, rho)   rule in {none, dorn, gaussian, mc, convolve}; samples in {2..32}
                               for mc (0 otherwise); convolve only on floor, fract, mod and
                               fract(v) < c (elsewhere it smooths as gaussian, written so)
                               rho in {zero, constant, affine} for binary nodes
                               under the gaussian rule ("zero" otherwise: no other rule reads it)

`repair` puts a variant into canonical form, so that two variants that smooth alike compare
equal (the duplicate check of the search relies on it). Variant files are JSON and carry the
program's structural fingerprint; loading one for another program is a clear error.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

from dirax.errors import SmoothingError
from dirax.ir.graph import Graph
from dirax.ir.ops import Op
from dirax.transforms.smooth.rules import NO_RULE, convolves
from dirax.transforms.smooth.transform import (
    CLOSED_FORM,
    MC_SAMPLES,
    RHO_MODES,
    RULES,
    NodeRule,
    axis_dependence,
    parse_rule,
    tunable_nodes,
)

FORMAT = "dirax-smooth-variant"
VERSION = 1
DEFAULT_SAMPLES = 8  # what the transform gives an MC group whose root is not itself MC
# ops whose gaussian rule reads ρ (bivariate moments of their two float operands)
RHO_OPS = frozenset(
    {Op.ADD, Op.SUB, Op.MUL, Op.DIV, Op.POW, Op.MIN, Op.MAX, Op.LT, Op.LE, Op.GT, Op.GE}
)


class TuneError(SmoothingError):
    """A tuning request or a variant file cannot be used (bad budget, wrong program, bad file)."""


@dataclass(frozen=True, order=True)
class Gene:
    """The smoothing of one expression node."""

    rule: str
    samples: int = 0
    rho: str = "zero"

    @property
    def name(self) -> str:
        """The rule as `dx.smooth` spells it: "gaussian", "mc:16", ..."""
        return f"mc:{self.samples}" if self.rule == "mc" else self.rule


Variant = tuple[Gene, ...]


def fingerprint(graph: Graph, fixed=None) -> str:
    """A hash of the graph's structure (ops, arguments, edges by position, outputs, params)
    and of the rules the program fixes for its own nodes.

    Node ids and source locations are left out: the same program traced in another process,
    or from a file in another folder, has the same fingerprint."""
    position = {n.id: i for i, n in enumerate(graph.nodes)}
    fixed = fixed or {}
    parts = [
        f"axes={graph.axes}",
        "params=" + ",".join(f"{p.name}:{p.size}" for p in graph.params),
        f"inputs={graph.inputs}",
    ]
    for n in graph.nodes:
        src = ",".join(str(position[s.id]) for s in n.src)
        parts.append(f"{n.op.name}({src}){n.arg!r}{fixed.get(n.id, '')}")
    parts.append("out=" + ",".join(str(position[o.id]) for o in graph.outputs))
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:16]


class Space:
    """The search space of one program: its expression nodes and what each may take.

    `fixed` maps node ids to the rules a program states for its own nodes ("linear" or
    "exact", a scene's `smooth_rules`): those nodes, and the nodes only they read, are not
    searched (`tunable_nodes` of the transform); the fixed rules travel with every variant."""

    def __init__(self, graph: Graph, rules: tuple[str, ...] = RULES, fixed=None):
        unknown = [r for r in rules if r not in RULES]
        if unknown or not rules:
            raise TuneError(f"the search rules are a subset of {RULES}, got {rules!r}")
        self.graph = graph
        self.rules = tuple(rules)
        self.fixed = {int(k): str(v) for k, v in (fixed or {}).items()}
        for rule in self.fixed.values():
            parse_rule(rule, NodeRule())  # a bad fixed rule is a SmoothingError here
        by_id = {n.id: n for n in graph.nodes}
        self.nodes = tuple(by_id[i] for i in tunable_nodes(graph, self.fixed))
        depends = axis_dependence(graph)
        if not self.nodes:
            raise TuneError(
                f"program {graph.name!r} has no expression that depends on its axes "
                f"{graph.axes}: there is nothing to smooth"
            )
        self.ids = tuple(n.id for n in self.nodes)
        self.position = {i: k for k, i in enumerate(self.ids)}
        self.binary = tuple(
            n.op in RHO_OPS and n.src[0] is not n.src[1] and all(depends[s.id] for s in n.src)
            for n in self.nodes
        )
        self.fingerprint = fingerprint(graph, self.fixed)

    @classmethod
    def of(cls, program, rules: tuple[str, ...] = RULES) -> Space:
        """The space of a program: its traced graph and the rules it states for itself."""
        from dirax.compile import compile_graph
        from dirax.smoothing import declared_rules

        return cls(compile_graph(program), rules, declared_rules(program))

    def __len__(self) -> int:
        return len(self.nodes)

    @cached_property
    def subtrees(self) -> tuple[tuple[int, ...], ...]:
        """Per position, the positions of the expression nodes in that node's subtree (its
        transitive sources and itself), in DFS order."""
        below: dict[int, frozenset[int]] = {}
        for n in self.graph.nodes:
            own = frozenset({self.position[n.id]}) if n.id in self.position else frozenset()
            below[n.id] = own.union(*(below[s.id] for s in n.src))
        return tuple(tuple(sorted(below[i])) for i in self.ids)

    @cached_property
    def _edges(self) -> tuple[tuple[int, ...], ...]:
        """Per position, the positions of its sources that are expression nodes."""
        return tuple(
            tuple(self.position[s.id] for s in n.src if s.id in self.position) for n in self.nodes
        )

    def uniform(self, gene: Gene) -> Variant:
        """The variant with `gene` on every node (ρ only where a node reads it)."""
        return repair(self, tuple(gene for _ in self.nodes))

    def node_rules(self, variant: Variant) -> dict[int, NodeRule]:
        """The `rules=` mapping of `dx.smooth` (node id -> NodeRule) for a variant, with the
        program's fixed rules."""
        out = {
            i: NodeRule(g.rule, g.samples or DEFAULT_SAMPLES, g.rho)
            for i, g in zip(self.ids, variant, strict=True)
        }
        out.update({i: NodeRule(r) for i, r in self.fixed.items()})
        return out


def repair(space: Space, variant: Variant) -> Variant:
    """The canonical form of a variant: samples only on MC nodes, ρ only where it is read, and
    every node of a connected MC sub-graph with the sample count the transform will use (its
    root's; spec §8 item 21), so variants that smooth alike are equal. "convolve" differs from
    "gaussian" on floor, fract, mod and fract(v) < c only (`rules.convolves`), and is
    "gaussian" elsewhere."""
    variant = tuple(
        Gene("gaussian", g.samples, g.rho) if g.rule == "convolve" and not convolves(n) else g
        for g, n in zip(variant, space.nodes, strict=True)
    )
    genes = [
        Gene(
            g.rule,
            g.samples if g.rule == "mc" else 0,
            g.rho if g.rule == "gaussian" and space.binary[k] else "zero",
        )
        for k, g in enumerate(variant)
    ]
    # nodes the transform samples: MC-marked ones and ops without a closed form
    is_mc = [
        g.rule == "mc" or (n.op in NO_RULE and g.rule in CLOSED_FORM)
        for g, n in zip(genes, space.nodes, strict=True)
    ]
    parent = list(range(len(genes)))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for k in range(len(genes)):
        if is_mc[k]:
            for s in space._edges[k]:
                if is_mc[s]:
                    parent[find(s)] = find(k)
    root: dict[int, int] = {}
    for k in range(len(genes)):  # DFS order: the last member of a group is its root
        if is_mc[k]:
            root[find(k)] = k
    for k, g in enumerate(genes):
        if g.rule == "mc":
            r = genes[root[find(k)]]
            genes[k] = Gene("mc", r.samples if r.rule == "mc" else DEFAULT_SAMPLES)
    return tuple(genes)


def shares(space: Space, variant: Variant) -> dict[str, float]:
    """Fraction of expression nodes per rule family."""
    counts = {r: 0 for r in RULES}
    for g in variant:
        counts[g.rule] += 1
    return {r: c / len(variant) for r, c in counts.items()}


# --- files --------------------------------------------------------------------------------------


def variant_json(space: Space, variant: Variant, **meta) -> dict:
    """The JSON object of a variant file (meta: error, time, scene, ... carried along)."""
    nodes = [
        {"position": k, "id": n.id, "op": n.op.name.lower(), "rule": g.name}
        | ({"rho": g.rho} if space.binary[k] else {})
        for k, (n, g) in enumerate(zip(space.nodes, variant, strict=True))
    ]
    return {
        "format": FORMAT,
        "version": VERSION,
        "program": space.graph.name,
        "fingerprint": space.fingerprint,
        **meta,
        "nodes": nodes,
    }


def save_variant(path, space: Space, variant: Variant, **meta) -> Path:
    path = Path(path)
    text = json.dumps(variant_json(space, variant, **meta), indent=1)
    path.write_text(text + "\n", encoding="utf-8")
    return path


def read_variant_file(path) -> dict:
    """A variant file's JSON object, checked for its format (not yet against a program)."""
    path = Path(path)
    if not path.is_file():
        raise TuneError(f"--smooth: the variant file {str(path)!r} does not exist")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as error:
        raise TuneError(
            f"{path}:{error.lineno}:{error.colno}: not a variant file (invalid JSON: "
            f"{error.msg}); use a variant_NN.json written by `dirax smooth`"
        ) from None
    except (OSError, UnicodeDecodeError) as error:
        raise TuneError(f"cannot read the variant file {str(path)!r}: {error}") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise TuneError(
            f'{path}: not a dirax variant file (no "format": "{FORMAT}"); use a '
            "variant_NN.json written by `dirax smooth`"
        )
    if data.get("version") != VERSION:
        raise TuneError(f"{path}: variant file version {data.get('version')!r}, expected {VERSION}")
    if not isinstance(data.get("nodes"), list) or not isinstance(data.get("fingerprint"), str):
        raise TuneError(f'{path}: a variant file needs a "fingerprint" and a "nodes" list')
    return data


def variant_from_json(space: Space, data: dict, where: str = "variant") -> Variant:
    """The variant a file describes, for this space's program; TuneError if it was tuned for
    another program or names an unknown rule."""
    if data["fingerprint"] != space.fingerprint:
        raise TuneError(
            f"{where} was tuned for program {data.get('program')!r} (fingerprint "
            f"{data['fingerprint']}), not for {space.graph.name!r} (fingerprint "
            f"{space.fingerprint}); tune this program with `dirax smooth` or pick its own file"
        )
    nodes = data["nodes"]
    if len(nodes) != len(space):
        raise TuneError(f"{where}: {len(nodes)} nodes, the program has {len(space)} to smooth")
    genes = []
    for k, (entry, node) in enumerate(zip(nodes, space.nodes, strict=True)):
        if not isinstance(entry, dict) or entry.get("op") != node.op.name.lower():
            raise TuneError(f"{where}: node {k} should be a {node.op.name.lower()} entry")
        try:
            rule = parse_rule(entry.get("rule"), NodeRule(rho=entry.get("rho", "zero")))
        except SmoothingError as error:
            raise TuneError(f"{where}: node {k} ({node.op.name.lower()}): {error}") from None
        if rule.rule not in space.rules:  # e.g. a scene's fixed "linear" on a searched node
            raise TuneError(
                f"{where}: node {k} ({node.op.name.lower()}) has rule {rule.rule!r}; a variant "
                f"assigns one of {', '.join(space.rules)}"
            )
        genes.append(Gene(rule.rule, rule.samples if rule.rule == "mc" else 0, rule.rho))
    return repair(space, tuple(genes))


def load_variant(path, space: Space) -> tuple[Variant, dict]:
    """(variant, file contents) of a variant file, checked against `space`'s program."""
    data = read_variant_file(path)
    return variant_from_json(space, data, str(path)), data


__all__ = [
    "MC_SAMPLES",
    "RHO_MODES",
    "RULES",
    "Gene",
    "Space",
    "TuneError",
    "Variant",
    "fingerprint",
    "load_variant",
    "repair",
    "save_variant",
]
