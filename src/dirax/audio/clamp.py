"""Clamping without dead gradients (dissertation §4.3.1.3, Eq. 4.3a), as a JAX VJP.

The synth's bounded parameters (ADSR times >= 0, cutoffs inside (0, Nyquist), sigma >= 0, ...)
pass through f = min(max(theta, lo), hi) before the program sees them. Plain AD gives 0 to a
parameter outside its range, so it never comes back. Eq. 4.3a, with g = dL/df the incoming
gradient of the whole loss (a parameter is one number, so g is already summed over samples):

    f = min(theta, C):  dL/dtheta = select(theta < C, g, max(g, 0))
    f = max(theta, C):  dL/dtheta = select(theta > C, g, min(g, 0))

i.e. an out-of-range theta gets the gradient whenever descent along it moves f back inside,
and nothing otherwise. The forward value is the plain clamp. Reverse mode only (TEXT L1956).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp

from dirax.errors import ParamError


@jax.custom_vjp
def clamp_rule(x, lo, hi):
    """min(max(x, lo), hi) whose gradient follows Eq. 4.3a (lo, hi get no gradient)."""
    return jnp.minimum(jnp.maximum(x, lo), hi)


def _clamp_fwd(x, lo, hi):
    return clamp_rule(x, lo, hi), (x, lo, hi)


def _clamp_bwd(residuals, g):
    x, lo, hi = residuals
    inner = jnp.maximum(x, lo)
    # the outer min(inner, hi) first (reverse order), then the inner max(x, lo)
    g = jnp.where(inner < hi, g, jnp.maximum(g, 0.0))
    g = jnp.where(x > lo, g, jnp.minimum(g, 0.0))
    zero_lo, zero_hi = jnp.zeros_like(lo), jnp.zeros_like(hi)
    return g, zero_lo, zero_hi


clamp_rule.defvjp(_clamp_fwd, _clamp_bwd)


def _bounds(spec):
    lo = jnp.asarray([v if math.isfinite(v) else -jnp.inf for v in spec.lo], jnp.float32)
    hi = jnp.asarray([v if math.isfinite(v) else jnp.inf for v in spec.hi], jnp.float32)
    return lo, hi


def clamp_params(params: dict, program, method: str = "adelta") -> dict:
    """`params` with every bounded parameter of `program` clamped to its declared [lo, hi]:
    by Eq. 4.3a for method "adelta", by the plain clamp (zero gradient outside) for "ad"."""
    if method not in ("adelta", "ad"):
        raise ParamError(f"clamp_params: method is 'adelta' or 'ad', got {method!r}")
    specs = {p.name: p for p in program.params}
    out = {}
    for name, value in params.items():
        spec = specs.get(name)
        if spec is None or not any(map(math.isfinite, (*spec.lo, *spec.hi))):
            out[name] = value
            continue
        lo, hi = _bounds(spec)
        flat = jnp.reshape(jnp.asarray(value, jnp.float32), (-1,))
        clamped = clamp_rule(flat, lo, hi) if method == "adelta" else jnp.clip(flat, lo, hi)
        out[name] = jnp.reshape(clamped, jnp.shape(value))
    return out
