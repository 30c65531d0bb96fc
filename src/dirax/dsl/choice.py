"""`dx.choice`: a categorical choice whose gradient reaches its scores (dissertation §4.3.1.2).

A discrete parameter x ∈ {A, B, ...} becomes one score random variable per choice,

    Y_c = mu_c + sigma_c · U_c,    U_c ~ Uniform[-sqrt(3), sqrt(3)]  (zero mean, unit variance),

drawn independently per choice and per sample (a `dx.random()` stream each), and the value at
a sample is the option whose score is largest there: g[n] = g_{argmax_c Y_c[n]}[n]. Written
with `select` only, so nothing here needs a rule of its own: where two neighbouring samples
pick different options A and B, the Aδ select rule (Eq. 2.11) sees the branching
select(Y_A > Y_B, g_A, g_B) and sends

    d g / d mu_A = ½ (g_A - g_B)(n') / |p[n] - p[n']|,  p = Y_A - Y_B,  and -that to mu_B,

(U_A, -U_B times it to sigma_A, sigma_B), plus AD through the winning option's own value.
Plain AD gives the scores nothing. The argmax is a running tournament: option c replaces the
best so far where Y_c > max(Y_0..Y_{c-1}); max is C0 (AD), so each comparison is one jump.
With every sigma at 0 the choice is argmax mu at every sample (ties go to the first option).
"""

from __future__ import annotations

import math

from dirax.dsl.functions import max as dx_max
from dirax.dsl.functions import random, select
from dirax.dsl.trace import trace_error
from dirax.dsl.values import Vec

SQRT3 = math.sqrt(3.0)


def _items(values, what: str) -> list:
    items = list(values.items) if isinstance(values, Vec) else list(values)
    if not items:
        raise trace_error(f"dx.choice needs at least one {what}")
    return items


def choice(options, mu, sigma, *, streams=None):
    """The option with the largest score `mu_c + sigma_c·U_c` at each sample.

    `options`, `mu` and `sigma` are sequences (or `Vec`s) of the same length: the values of
    the choices (traced values or numbers) and each choice's score mean and spread (usually
    parameters). `streams` optionally fixes the `dx.random` stream of each choice's U
    (default: the next unused ones), so two programs can share their draws.
    """
    options = _items(options, "option")
    mus, sigmas = _items(mu, "score mean"), _items(sigma, "score spread")
    if not len(options) == len(mus) == len(sigmas):
        raise trace_error(
            f"dx.choice takes one mu and one sigma per option: got {len(options)} options, "
            f"{len(mus)} mu and {len(sigmas)} sigma"
        )
    if streams is not None and len(list(streams)) != len(options):
        raise trace_error(f"dx.choice takes one stream per option, got {list(streams)!r}")
    if len(options) == 1:
        return options[0]
    picks = list(streams) if streams is not None else [None] * len(options)
    scores = [
        m + s * (SQRT3 * (2.0 * random(k) - 1.0))
        for m, s, k in zip(mus, sigmas, picks, strict=True)
    ]
    best_value, best_score = options[0], scores[0]
    for value, score in zip(options[1:], scores[1:], strict=True):
        wins = score > best_score
        best_value = select(wins, value, best_value)
        best_score = dx_max(score, best_score)
    return best_value
