"""The meaning of every non-leaf op, once, as NumPy functions.

This table is the definition of dirax semantics. It is used by constant folding (ir.node), by
the NumPy reference interpreter (backends.numpy_ref) and as the oracle of every backend test.
`docs/semantics.md` says the same in prose. Leaves and NEIGHBOR need the sampling grid, so the
interpreter evaluates them itself; everything else is pointwise and listed here.
"""

from __future__ import annotations

import numpy as np

from dirax.ir.ops import LEAF, Op


def pointwise_table(xp) -> dict:
    """op -> function over arrays of the array module `xp` (numpy, or jax.numpy for the JAX
    backend: the same definitions, so the two cannot drift apart)."""

    def fract(x):
        return x - xp.floor(x)

    def erf(x):
        # numpy has no erf of its own: scipy's for numpy, jax.lax's for jax.numpy (both are
        # accurate to the float precision)
        if xp is np:
            from scipy.special import erf as erf_impl
        else:
            from jax.lax import erf as erf_impl
        return erf_impl(x)

    def mod(a, b):
        # GLSL's mod: the result has the sign of b.
        return a - b * xp.floor(a / b)

    return {
        Op.NEG: xp.negative,
        Op.ADD: xp.add,
        Op.SUB: xp.subtract,
        Op.MUL: xp.multiply,
        Op.DIV: xp.divide,
        Op.POW: xp.power,
        Op.SQRT: xp.sqrt,
        Op.EXP: xp.exp,
        Op.LOG: xp.log,
        Op.SIN: xp.sin,
        Op.COS: xp.cos,
        Op.TAN: xp.tan,
        Op.ATAN2: xp.arctan2,
        Op.ERF: erf,
        Op.MIN: xp.minimum,
        Op.MAX: xp.maximum,
        Op.ABS: xp.abs,
        Op.LT: xp.less,
        Op.LE: xp.less_equal,
        Op.GT: xp.greater,
        Op.GE: xp.greater_equal,
        Op.EQ: xp.equal,
        Op.NE: xp.not_equal,
        Op.AND: xp.logical_and,
        Op.OR: xp.logical_or,
        Op.NOT: xp.logical_not,
        Op.SELECT: xp.where,
        Op.FLOOR: xp.floor,
        Op.FRACT: fract,
        Op.MOD: mod,
        Op.SIGN: xp.sign,
    }


SEMANTICS = pointwise_table(np)

# Ops the pointwise table does not cover, on purpose: they need the grid.
NEEDS_GRID = LEAF | frozenset({Op.NEIGHBOR})

assert set(SEMANTICS) | NEEDS_GRID == set(Op), "every op needs semantics"


# --- RANDOM: a counter-based hash, so every backend and every tile draws the same numbers -----
# The value at a sample depends only on its integer grid index, the stream id and the seed, so
# neighbour reads and tiles agree. Written against an array module `xp` (numpy or jax.numpy)
# so that the JAX backend runs this very function.
AXIS_PRIMES = (0x9E3779B1, 0x85EBCA77, 0xC2B2AE3D, 0x27D4EB2F)


def _fmix32(xp, h):
    # MurmurHash3's finalizer: every input bit affects every output bit.
    h = h ^ (h >> xp.uint32(16))
    h = h * xp.uint32(0x85EBCA6B)
    h = h ^ (h >> xp.uint32(13))
    h = h * xp.uint32(0xC2B2AE35)
    return h ^ (h >> xp.uint32(16))


def hash_uniform(xp, indices, stream: int, seed):
    """Uniform [0, 1) numbers from uint32 grid indices (one array per axis), a stream and a seed."""
    h = _fmix32(xp, xp.asarray(seed, dtype=xp.uint32) * xp.uint32(0x9E3779B9) + xp.uint32(stream))
    for axis, index in enumerate(indices):
        h = _fmix32(xp, h ^ (index * xp.uint32(AXIS_PRIMES[axis % len(AXIS_PRIMES)])))
    return (h >> xp.uint32(8)).astype(xp.float32) * xp.float32(2.0**-24)
