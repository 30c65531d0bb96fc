"""The meaning of every non-leaf op, once, as NumPy functions.

This table is the definition of dirax semantics. It is used by constant folding (ir.node), by
the NumPy reference interpreter (backends.numpy_ref) and as the oracle of every backend test.
`docs/semantics.md` says the same in prose. Leaves and NEIGHBOR need the sampling grid, so the
interpreter evaluates them itself; everything else is pointwise and listed here.
"""

from __future__ import annotations

import numpy as np

from dirax.ir.ops import LEAF, Op


def _fract(x):
    return x - np.floor(x)


def _mod(a, b):
    # GLSL's mod: the result has the sign of b.
    return a - b * np.floor(a / b)


SEMANTICS = {
    Op.NEG: np.negative,
    Op.ADD: np.add,
    Op.SUB: np.subtract,
    Op.MUL: np.multiply,
    Op.DIV: np.divide,
    Op.POW: np.power,
    Op.SQRT: np.sqrt,
    Op.EXP: np.exp,
    Op.LOG: np.log,
    Op.SIN: np.sin,
    Op.COS: np.cos,
    Op.TAN: np.tan,
    Op.ATAN2: np.arctan2,
    Op.MIN: np.minimum,
    Op.MAX: np.maximum,
    Op.ABS: np.abs,
    Op.LT: np.less,
    Op.LE: np.less_equal,
    Op.GT: np.greater,
    Op.GE: np.greater_equal,
    Op.EQ: np.equal,
    Op.NE: np.not_equal,
    Op.AND: np.logical_and,
    Op.OR: np.logical_or,
    Op.NOT: np.logical_not,
    Op.SELECT: np.where,
    Op.FLOOR: np.floor,
    Op.FRACT: _fract,
    Op.MOD: _mod,
    Op.SIGN: np.sign,
}

# Ops the pointwise table does not cover, on purpose: they need the grid.
NEEDS_GRID = LEAF | frozenset({Op.NEIGHBOR})

assert set(SEMANTICS) | NEEDS_GRID == set(Op), "every op needs semantics"


# --- RANDOM: a counter-based hash, so every backend and every tile draws the same numbers -----
# The value at a sample depends only on its integer grid index, the stream id and the seed, so
# neighbour reads and tiles agree. Written against an array module `xp` (numpy or jax.numpy)
# so that the JAX backend runs this very function.
_AXIS_PRIMES = (0x9E3779B1, 0x85EBCA77, 0xC2B2AE3D, 0x27D4EB2F)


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
        h = _fmix32(xp, h ^ (index * xp.uint32(_AXIS_PRIMES[axis % len(_AXIS_PRIMES)])))
    return (h >> xp.uint32(8)).astype(xp.float32) * xp.float32(2.0**-24)
