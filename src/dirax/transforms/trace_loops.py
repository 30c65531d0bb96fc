"""Iterative-improvement loops of a traced program (spec ch. 6 §6.3.2 c, Defs 16-19).

A helper of the trace transform (`transforms.trace`): which nodes are the earlier iterations
of a loop whose trace logs its last iteration only. The IR has no loop op: a `dx.raymarch`
loop is known from its record (`ir.regions.MarchLoop`), a Python loop only from the nodes its
unrolled iterations made, one run per loop-carried variable on one source line.

    Def 16  X is iterative additive:        X_n = X_{n-1} + Z
    Def 17  Y depends on an additive X:     Y_n = select(c, Y_{n-1}, f(X_n, X_{n-1}, C))
    Def 19  a loop is iterative improvement when every output variable is one of those two

The earlier iterations are the nodes read only through the values entering the last one.
"""

from __future__ import annotations

from dataclasses import dataclass

from dirax.ir.graph import Graph, topo_order
from dirax.ir.node import Node
from dirax.ir.ops import Op


def reached(roots, blocked: frozenset[int], cut_edge: tuple[int, int] | None = None) -> set:
    """Ids of the nodes reached from `roots` going to sources, without expanding the nodes in
    `blocked` (they are reached, their sources not through them) nor the edge `cut_edge`
    (node id, source slot)."""
    seen: set[int] = set()
    stack = list(roots)
    while stack:
        node = stack.pop()
        if node.id in seen:
            continue
        seen.add(node.id)
        if node.id in blocked:
            continue
        for slot, s in enumerate(node.src):
            if cut_edge is not None and (node.id, slot) == cut_edge:
                continue
            if s.id not in seen:
                stack.append(s)
    return seen


def loop_iterations(graph: Graph) -> set[int]:
    """Ids of the unrolled iterations of the graph's iterative-improvement loops (its
    `dx.raymarch` records): the nodes read only through a loop's t, hit or invalid."""
    loops = graph.record.loops
    if not loops:
        return set()
    cuts = [n for loop in loops for n in (loop.t, loop.hit, loop.invalid)]
    outside = reached(graph.outputs, frozenset(n.id for n in cuts))
    below = reached(cuts, frozenset()) - {n.id for n in cuts}
    return below - outside


def _same_line(a: Node, b: Node) -> bool:
    return (
        a.loc is not None
        and b.loc is not None
        and (a.loc.file, a.loc.line)
        == (
            b.loc.file,
            b.loc.line,
        )
    )


def _carried(node: Node) -> tuple[Node, tuple[Node, ...], bool] | None:
    """(previous value, the other operands, additive?) when `node` updates a loop variable
    made on the same source line in the previous iteration: X_n = X_{n-1} ± Z (Def 16's form,
    additive) or Y_n = select(c, Y_{n-1}, f) / select(c, f, Y_{n-1}) (Def 17's form)."""
    if node.op in (Op.ADD, Op.SUB):
        a, b = node.src
        if a.op is node.op and _same_line(a, node):
            return a, (b,), True
        if node.op is Op.ADD and b.op is Op.ADD and _same_line(b, node):
            return b, (a,), True
    if node.op is Op.SELECT:
        c, a, b = node.src
        if a.op is Op.SELECT and _same_line(a, node):
            return a, (c, b), False
        if b.op is Op.SELECT and _same_line(b, node):
            return b, (c, a), False
    return None


@dataclass
class _Chain:
    """One loop variable of a Python loop unrolled when traced: its value per iteration."""

    elements: list[Node]
    additive: bool
    others: list[tuple[Node, ...]]  # per element after the first: its non-carried operands


def _chains(graph: Graph, accept=None) -> list[_Chain]:
    """The loop variables: runs X_1, X_2, ... of nodes on one source line, each updating the
    one before (`_carried`), that `accept` (default `_is_loop_variable`) accepts."""
    accept = _is_loop_variable if accept is None else accept
    link: dict[int, tuple[Node, tuple[Node, ...], bool]] = {}
    for node in graph.nodes:
        carried = _carried(node)
        if carried is not None and carried[0].id not in link:
            link[carried[0].id] = (node, carried[1], carried[2])
    targets = {nxt.id for nxt, _, _ in link.values()}
    by_id = {n.id: n for n in graph.nodes}
    chains = []
    for start in link:
        if start in targets:
            continue
        elements, others, additive = [by_id[start]], [], True
        while elements[-1].id in link:
            nxt, other, is_additive = link[elements[-1].id]
            elements.append(nxt)
            others.append(other)
            additive = additive and is_additive
        chain = _Chain(elements, additive, others)
        if accept(chain):
            chains.append(chain)
    return chains


MIN_ITERATIONS = 3  # a run of two updates on one line is too easily an expression


def _is_loop_variable(chain: _Chain) -> bool:
    """A run long enough to be a loop's; an additive one must feed back: each increment Z_n
    reads X_{n-1} (t_n = t_{n-1} + sdf(o + t_{n-1} d)). That leaves out one-line sums such as
    a - b - c, and sums of independent terms (octaves of a texture), which log every term."""
    if len(chain.elements) < MIN_ITERATIONS:
        return False
    if not chain.additive:
        return True
    return all(
        reaches_any(others, {previous.id}, set())
        for previous, others in zip(chain.elements, chain.others, strict=False)
    )


def reaches_any(roots, targets: set[int], stop: set[int]) -> bool:
    """Whether some node of `targets` lies below `roots`, not looking below `stop`."""
    seen: set[int] = set()
    stack = list(roots)
    while stack:
        node = stack.pop()
        if node.id in seen:
            continue
        seen.add(node.id)
        if node.id in targets:
            return True
        if node.id not in stop:
            stack.extend(node.src)
    return False


def unrolled_loops(graph: Graph, accept=None) -> list[list[_Chain]]:
    """The Python loops unrolled when traced, each as its loop-carried variables: the chains
    of `_chains` (those `accept` takes, default `_is_loop_variable`) grouped so that chains
    whose updates read each other are one loop. A chain's elements are the variable's value
    after each iteration, the last one leaving the loop."""
    chains = _chains(graph, accept)
    owner = {e.id: i for i, chain in enumerate(chains) for e in chain.elements}
    group = list(range(len(chains)))  # union-find: chains whose updates read each other

    def find(i: int) -> int:
        while group[i] != i:
            group[i] = group[group[i]]
            i = group[i]
        return i

    for i, chain in enumerate(chains):
        for operands in chain.others:
            for j in {owner[n.id] for n in topo_order(operands) if n.id in owner}:
                group[find(i)] = find(j)
    loops: dict[int, list[_Chain]] = {}
    for i, chain in enumerate(chains):
        loops.setdefault(find(i), []).append(chain)
    return list(loops.values())


def python_loop_iterations(graph: Graph) -> set[int]:
    """Ids of the earlier iterations of the Python loops (unrolled when traced) that are
    iterative-improvement loops (Defs 16-19): loops whose every loop-carried variable is
    iterative additive (X_n = X_{n-1} + Z) or dependent on one (Y_n = select(c, Y_{n-1},
    f(X, C)), f reading no other carried variable). The loop's variables are the chains of
    `_chains` whose updates read each other (one loop, `unrolled_loops`); its earlier
    iterations are the nodes read only through the values entering the last one."""
    dropped: set[int] = set()
    for members in unrolled_loops(graph):
        if _is_iterative_improvement(members):
            cuts = [chain.elements[-2] for chain in members]
            outside = reached(graph.outputs, frozenset(n.id for n in cuts))
            below = reached(cuts, frozenset())
            dropped |= (below - outside) | ({n.id for n in cuts} - outside)
    return dropped


def _is_iterative_improvement(members: list[_Chain]) -> bool:
    """Def 19 on one loop: every carried variable additive, or a select whose new value f
    reads the loop's state only through its additive variables (Def 17)."""
    additive = {e.id for chain in members if chain.additive for e in chain.elements}
    carried = {e.id for chain in members if not chain.additive for e in chain.elements}
    if not additive:
        return False
    # a loop feeds its state back (t_n reads sdf(o + t_{n-1} d)); a run of one op on one line
    # with no feedback, such as a + b + c, is an expression, not a loop
    state = additive | carried
    if not any(reaches_any(ops, state, set()) for c in members for ops in c.others):
        return False
    for chain in members:
        if chain.additive:
            continue
        for operands in chain.others:
            if reaches_any(operands[1:], carried, additive):
                return False
    return True
