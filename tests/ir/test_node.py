"""The builder: hash-consing, commutative canonical order, folding, safe identities."""

import pytest

from dirax.ir import DType, GraphBuilder, Op


def test_structurally_equal_nodes_are_one_object():
    b = GraphBuilder()
    x = b.leaf(Op.AXIS, 0)
    assert b.leaf(Op.AXIS, 0) is x
    s1 = b.node(Op.SIN, x)
    assert b.node(Op.SIN, x) is s1
    assert b.node(Op.ADD, x, s1) is b.node(Op.ADD, s1, x)  # commutative
    assert b.node(Op.SUB, x, s1) is not b.node(Op.SUB, s1, x)


def test_constants_fold_with_the_semantics_table():
    b = GraphBuilder()
    c = b.node(Op.MUL, b.const(3.0), b.const(4.0))
    assert c.op is Op.CONST and c.arg == 12.0
    f = b.node(Op.FRACT, b.const(-0.25))
    assert f.arg == pytest.approx(0.75)
    m = b.node(Op.MOD, b.const(-1.0), b.const(3.0))
    assert m.arg == pytest.approx(2.0)
    lt = b.node(Op.LT, b.const(1.0), b.const(2.0))
    assert lt.dtype is DType.BOOL and lt.arg is True


def test_identities_never_change_values():
    b = GraphBuilder()
    x = b.leaf(Op.AXIS, 0)
    assert b.node(Op.ADD, x, b.const(0.0)) is x
    assert b.node(Op.MUL, b.const(1.0), x) is x
    assert b.node(Op.NEG, b.node(Op.NEG, x)) is x
    cond = b.node(Op.LT, x, b.const(1.0))
    assert b.node(Op.SELECT, b.const(True), x, b.const(2.0)) is x
    assert b.node(Op.SELECT, cond, x, x) is x
    p = b.leaf(Op.PARAM, ("a", 0))
    assert b.node(Op.NEIGHBOR, p, arg=(0, 1)) is p


def test_dtype_and_arity_are_checked():
    b = GraphBuilder()
    x = b.leaf(Op.AXIS, 0)
    with pytest.raises(ValueError):
        b.node(Op.ADD, x)
    cond = b.node(Op.LT, x, b.const(1.0))
    with pytest.raises(TypeError):
        b.node(Op.ADD, cond, x)
    with pytest.raises(TypeError):
        b.node(Op.AND, x, cond)
