"""The one list of IR operations, grouped by what the transforms need to know about them.

Sits at the bottom of the pipeline: every other module (DSL, analyses, transforms, backends)
refers to ops through `Op` and the groups below, never by string name.

The IR is scalar: every node is one float or one bool per grid sample. Vectors exist only in
the DSL, as tuples of scalar nodes. `docs/semantics.md` states the meaning of each op in prose;
`dirax.ir.semantics` states it as NumPy functions.
"""

from __future__ import annotations

from enum import Enum, auto


class DType(Enum):
    FLOAT = "float"
    BOOL = "bool"


class Op(Enum):
    # leaves: values that come from outside the graph
    CONST = auto()  # arg: the float (or bool) value
    AXIS = auto()  # arg: index of the sampling axis; value = sample coordinate
    PARAM = auto()  # arg: (name, component index)
    RANDOM = auto()  # arg: stream id; uniform in [0, 1), a function of (sample, stream, seed)
    INPUT = auto()  # arg: name; a per-sample field given by the caller (e.g. a cotangent)

    # smooth arithmetic
    NEG = auto()
    ADD = auto()
    SUB = auto()
    MUL = auto()
    DIV = auto()
    POW = auto()  # a ** b
    SQRT = auto()
    EXP = auto()
    LOG = auto()
    SIN = auto()
    COS = auto()
    TAN = auto()
    ATAN2 = auto()  # atan2(y, x)
    ERF = auto()  # the error function (2/sqrt(pi)) int_0^x exp(-t^2) dt; smoothing needs it

    # continuous but only C0: kinks, differentiated like AD everywhere
    MIN = auto()
    MAX = auto()
    ABS = auto()

    # comparisons: float x float -> bool
    LT = auto()
    LE = auto()
    GT = auto()
    GE = auto()
    EQ = auto()
    NE = auto()

    # boolean logic: bool x bool -> bool
    AND = auto()
    OR = auto()
    NOT = auto()

    # discontinuous float functions
    SELECT = auto()  # select(cond, a, b) = a where cond else b
    FLOOR = auto()
    FRACT = auto()  # x - floor(x)
    MOD = auto()  # a - b * floor(a / b)  (GLSL mod: sign follows b)
    SIGN = auto()  # -1, 0, 1

    # structure: the value of src at the neighbouring grid sample
    NEIGHBOR = auto()  # arg: (axis index, integer offset)


# Leaves carry no sources.
LEAF = frozenset({Op.CONST, Op.AXIS, Op.PARAM, Op.RANDOM, Op.INPUT})
# Unary float -> float ops.
UNARY = frozenset(
    {
        Op.NEG,
        Op.SQRT,
        Op.EXP,
        Op.LOG,
        Op.SIN,
        Op.COS,
        Op.TAN,
        Op.ERF,
        Op.ABS,
        Op.FLOOR,
        Op.FRACT,
        Op.SIGN,
    }
)
# Binary float x float -> float ops.
BINARY = frozenset({Op.ADD, Op.SUB, Op.MUL, Op.DIV, Op.POW, Op.ATAN2, Op.MIN, Op.MAX, Op.MOD})
# Ops whose operands may be swapped without changing the value (used by hash-consing).
COMMUTATIVE = frozenset({Op.ADD, Op.MUL, Op.MIN, Op.MAX, Op.EQ, Op.NE, Op.AND, Op.OR})
# Float comparisons producing a bool.
COMPARISON = frozenset({Op.LT, Op.LE, Op.GT, Op.GE, Op.EQ, Op.NE})
# Bool -> bool logic.
LOGIC = frozenset({Op.AND, Op.OR, Op.NOT})
# Continuous everywhere but with kinks: C0-only. AD treats them as differentiable almost everywhere,
# and their internal branch does not make a parameter "Dirac".
C0_ONLY = frozenset({Op.MIN, Op.MAX, Op.ABS})
# Ops that introduce a jump in their output as a function of their float inputs. A node is
# statically continuous iff none of these lies among its transitive inputs.
DISCONTINUOUS = COMPARISON | LOGIC | frozenset({Op.SELECT, Op.FLOOR, Op.FRACT, Op.MOD, Op.SIGN})
# Discontinuous ops whose float arguments decide where the jump is (their arguments' parameters
# are Dirac parameters). SELECT and logic get their jumps from the comparisons below them.
JUMP_SOURCES = COMPARISON | frozenset({Op.FLOOR, Op.FRACT, Op.MOD, Op.SIGN})
# Everything smooth (C-infinity where defined).
SMOOTH = frozenset(
    {
        Op.NEG,
        Op.ADD,
        Op.SUB,
        Op.MUL,
        Op.DIV,
        Op.POW,
        Op.SQRT,
        Op.EXP,
        Op.LOG,
        Op.SIN,
        Op.COS,
        Op.TAN,
        Op.ATAN2,
        Op.ERF,
    }
)

# Number of sources per op (leaves have none).
ARITY: dict[Op, int] = {
    **{op: 0 for op in LEAF},
    **{op: 1 for op in UNARY},
    **{op: 2 for op in BINARY},
    **{op: 2 for op in COMPARISON},
    Op.AND: 2,
    Op.OR: 2,
    Op.NOT: 1,
    Op.SELECT: 3,
    Op.NEIGHBOR: 1,
}


def result_dtype(op: Op, src_dtypes: tuple[DType, ...]) -> DType:
    """The dtype an op produces from sources of the given dtypes (not for leaves)."""
    if op in COMPARISON or op in LOGIC:
        return DType.BOOL
    if op is Op.SELECT:
        return src_dtypes[1]
    if op is Op.NEIGHBOR:
        return src_dtypes[0]
    return DType.FLOAT


def operand_dtypes(op: Op, src_dtypes: tuple[DType, ...]) -> tuple[DType, ...]:
    """The dtypes an op requires of its sources (NEIGHBOR passes either through)."""
    if op in LOGIC:
        return (DType.BOOL,) * ARITY[op]
    if op is Op.SELECT:
        return (DType.BOOL, src_dtypes[1], src_dtypes[1])
    if op is Op.NEIGHBOR:
        return src_dtypes
    return (DType.FLOAT,) * ARITY[op]


assert set(ARITY) == set(Op), "every op needs an arity"
