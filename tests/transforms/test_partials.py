"""The one derivative table (transforms.partials) and the two rule tables built on it.

Every op has a partials entry or a stated reason for none, an AD rule and an Aδ rule; Aδ keeps
AD's rule only for the ops it says why for, so a new smooth op cannot silently get plain AD
(as erf once did). Each partial is checked against central finite differences of the op's
NumPy semantics.
"""

from __future__ import annotations

import numpy as np
import pytest

from dirax.ir.node import GraphBuilder
from dirax.ir.ops import ARITY, DISCONTINUOUS, LEAF, SMOOTH, Op
from dirax.ir.semantics import SEMANTICS
from dirax.transforms.ad import VJP_RULES
from dirax.transforms.adelta.rules import ADELTA_RULES, AS_IN_AD
from dirax.transforms.partials import PARTIALS, WITHOUT_PARTIALS

LINEAR = frozenset({Op.NEG, Op.ADD, Op.SUB})


def test_every_op_has_a_partial_or_a_reason_for_none():
    assert set(PARTIALS) | set(WITHOUT_PARTIALS) == set(Op)
    assert not set(PARTIALS) & set(WITHOUT_PARTIALS)
    assert all(reason.strip() for reason in WITHOUT_PARTIALS.values())


@pytest.mark.parametrize("table", [VJP_RULES, ADELTA_RULES], ids=["ad", "adelta"])
def test_every_op_but_the_leaves_has_a_rule(table):
    assert set(table) == set(Op) - LEAF


def test_adelta_keeps_ads_rule_only_where_it_says_why():
    as_in_ad = {op for op, rule in ADELTA_RULES.items() if rule is VJP_RULES[op]}
    assert as_in_ad == set(AS_IN_AD)
    assert all(reason.strip() for reason in AS_IN_AD.values())
    # a nonlinear smooth op of a discontinuous argument needs the secant, and a jump its rule
    assert not as_in_ad & ((SMOOTH - LINEAR) | DISCONTINUOUS)


# Arguments away from kinks, jumps and the edges of each op's domain.
POINTS = {
    Op.LOG: (1.7,),
    Op.SQRT: (1.7,),
    Op.TAN: (0.4,),
    Op.POW: (1.3, 0.7),
    Op.DIV: (0.8, -1.6),
    Op.MOD: (2.7, 1.3),
    Op.FLOOR: (1.3,),
    Op.FRACT: (1.3,),
    Op.SIGN: (-0.4,),
    Op.MIN: (0.4, -0.9),
    Op.MAX: (0.4, -0.9),
}
STEP = 1e-6


def _numeric_partials(op: Op, args: tuple) -> list[float | None]:
    """Central differences of the op's semantics in each float argument (None for a bool)."""
    out = []
    for i, a in enumerate(args):
        if isinstance(a, bool):
            out.append(None)
            continue
        up, down = list(args), list(args)
        up[i], down[i] = a + STEP, a - STEP
        f = SEMANTICS[op]
        out.append(float((f(*map(np.float64, up)) - f(*map(np.float64, down))) / (2 * STEP)))
    return out


def _cases():
    for op in PARTIALS:
        if op is Op.SELECT:
            yield op, (True, 0.3, -1.2)
            yield op, (False, 0.3, -1.2)
        else:
            yield op, POINTS.get(op, (0.6,) if ARITY[op] == 1 else (0.6, -1.1))


@pytest.mark.parametrize("op, args", list(_cases()), ids=lambda v: getattr(v, "name", str(v)))
def test_each_partial_matches_finite_differences(op, args):
    b = GraphBuilder()  # constant operands: every node below folds to a number
    nodes = tuple(b.const(a) for a in args)
    out = b.node(op, *nodes)
    partials = PARTIALS[op](b, nodes, out)
    assert len(partials) == len(args)
    adj = b.const(-2.5)
    for p, want in zip(partials, _numeric_partials(op, args), strict=True):
        if want is None:  # the condition of a select
            assert p is None
            continue
        got = 0.0 if p is None else p.value(b).arg
        assert got == pytest.approx(want, rel=1e-6, abs=1e-6)
        scaled = 0.0 if p is None else p.times(b, adj).arg
        assert scaled == pytest.approx(-2.5 * got, rel=1e-12, abs=1e-12)
