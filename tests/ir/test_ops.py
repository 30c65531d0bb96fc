"""Every op has an arity, a semantics entry (or needs the grid), and sits in sane groups."""

from dirax.backends import jax as jax_backend
from dirax.ir import ops
from dirax.ir.ops import Op
from dirax.ir.semantics import NEEDS_GRID, SEMANTICS
from dirax.transforms.ad import NO_RULE_NEEDED, VJP_RULES


def test_every_op_has_semantics_or_needs_the_grid():
    assert set(SEMANTICS) | NEEDS_GRID == set(Op)
    assert not set(SEMANTICS) & NEEDS_GRID


def test_every_op_has_an_ad_rule_or_is_a_leaf():
    assert set(VJP_RULES) | NO_RULE_NEEDED == set(Op)


def test_every_op_lowers_to_jax():
    assert frozenset(Op) == jax_backend.SUPPORTED


def test_groups_are_consistent():
    assert ops.COMPARISON <= ops.DISCONTINUOUS
    assert ops.LOGIC <= ops.DISCONTINUOUS
    assert Op.SELECT in ops.DISCONTINUOUS
    assert not ops.C0_ONLY & ops.DISCONTINUOUS
    assert not ops.SMOOTH & ops.DISCONTINUOUS
    assert ops.JUMP_SOURCES <= ops.DISCONTINUOUS
    for op in Op:
        assert (ops.ARITY[op] == 0) == (op in ops.LEAF)
