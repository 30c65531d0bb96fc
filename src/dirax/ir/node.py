"""The one immutable node type of the IR, and the builder that creates nodes.

Every pass creates nodes only through a `GraphBuilder`, which hash-conses them (structurally
equal nodes are one object, so common subexpressions are shared), folds constants with the
NumPy semantics table, and applies a few identities that can never change a value
(x + 0, x * 1, select on a constant condition, ...).

Argument contract per op (`Node.arg`):
    CONST    -> float or bool          AXIS     -> int (axis index)
    PARAM    -> (name: str, index: int) RANDOM   -> int (stream id)
    INPUT    -> str (field name)        NEIGHBOR -> (axis index: int, offset: int != 0)
    all other ops -> None
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, TypeAlias

import numpy as np

from dirax.ir.ops import ARITY, COMMUTATIVE, LEAF, DType, Op, operand_dtypes, result_dtype
from dirax.ir.semantics import SEMANTICS

# A node's `arg` has the type its op says (the contract above); a type checker cannot follow an
# op-dependent type, so readers unpack it as the op promises.
NodeArg: TypeAlias = Any


@dataclass(frozen=True, slots=True)
class SourceLoc:
    """Where in the user's code a node was created."""

    file: str
    line: int
    code: str = ""
    # "smoothstep#12": the node was made inside that call of a DSL built-in (a program trace,
    # `transforms.trace`, logs only the values a built-in returns, never its internals)
    builtin: str = ""

    def __str__(self) -> str:
        text = f"{self.file}:{self.line}"
        return f"{text}: {self.code}" if self.code else text


@dataclass(frozen=True, eq=False, slots=True)
class Node:
    """One scalar value per grid sample. Compared by identity: the builder makes equal nodes one."""

    id: int
    op: Op
    dtype: DType
    src: tuple[Node, ...]
    arg: NodeArg = None
    loc: SourceLoc | None = None

    def __repr__(self) -> str:
        arg = "" if self.arg is None else f" {self.arg!r}"
        return f"%{self.id}:{self.op.name.lower()}{arg}"


def _fold(op: Op, values: tuple[NodeArg, ...]) -> float | bool:
    """Evaluate an op on constant operands with the semantics table, as a Python scalar."""
    with np.errstate(all="ignore"):
        out = SEMANTICS[op](*[np.float64(v) if not isinstance(v, bool) else v for v in values])
    return bool(out) if isinstance(out, np.bool_ | bool) else float(out)


class GraphBuilder:
    """Creates hash-consed nodes. One builder per graph being built; no global state."""

    def __init__(self, fold_constants: bool = True):
        self._table: dict[tuple, Node] = {}
        self._count = 0
        self.fold_constants = fold_constants

    # --- leaves -------------------------------------------------------------------------------
    def const(self, value: float | bool) -> Node:
        if isinstance(value, bool | np.bool_):
            return self._make(Op.CONST, DType.BOOL, (), bool(value), None)
        return self._make(Op.CONST, DType.FLOAT, (), float(value), None)

    def leaf(self, op: Op, arg: NodeArg, loc: SourceLoc | None = None) -> Node:
        assert op in LEAF and op is not Op.CONST
        return self._make(op, DType.FLOAT, (), arg, loc)

    # --- inner nodes --------------------------------------------------------------------------
    def node(self, op: Op, *src: Node, arg: NodeArg = None, loc: SourceLoc | None = None) -> Node:
        """The node `op(*src)`, after constant folding and value-preserving identities."""
        if len(src) != ARITY[op]:
            raise ValueError(f"{op.name} takes {ARITY[op]} sources, got {len(src)}")
        src_dtypes = tuple(s.dtype for s in src)
        if src_dtypes != operand_dtypes(op, src_dtypes):
            raise TypeError(f"{op.name} got operands of dtype {[d.value for d in src_dtypes]}")
        simpler = self._simplify(op, src, arg)
        if simpler is not None:
            return simpler
        if op in COMMUTATIVE:
            src = tuple(sorted(src, key=lambda s: s.id))
        return self._make(op, result_dtype(op, src_dtypes), src, arg, loc)

    def _make(self, op, dtype, src, arg, loc) -> Node:
        key = (op, dtype, tuple(s.id for s in src), arg)
        found = self._table.get(key)
        if found is not None:
            return found
        node = Node(self._count, op, dtype, src, arg, loc)
        self._count += 1
        self._table[key] = node
        return node

    def _simplify(self, op: Op, src: tuple[Node, ...], arg: NodeArg) -> Node | None:
        consts = [s.arg if s.op is Op.CONST else None for s in src]
        if (
            self.fold_constants
            and src
            and op is not Op.NEIGHBOR
            and all(s.op is Op.CONST for s in src)
        ):
            return self.const(_fold(op, tuple(consts)))
        if op is Op.NEIGHBOR and src[0].op in (Op.CONST, Op.PARAM):
            return src[0]  # constant over the grid: every neighbour has the same value
        if op is Op.ADD:
            if consts[0] == 0.0:
                return src[1]
            if consts[1] == 0.0:
                return src[0]
        if op is Op.SUB and consts[1] == 0.0:
            return src[0]
        if op is Op.MUL:
            if consts[0] == 1.0:
                return src[1]
            if consts[1] == 1.0:
                return src[0]
        if op is Op.DIV and consts[1] == 1.0:
            return src[0]
        if op in (Op.NEG, Op.NOT) and src[0].op is op:
            return src[0].src[0]
        if op is Op.SELECT:
            if src[0].op is Op.CONST:
                return src[1] if src[0].arg else src[2]
            if src[1] is src[2]:
                return src[1]
        return None
