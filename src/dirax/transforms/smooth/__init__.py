"""The smoothing transform (ch. 5): a program -> its Gaussian-convolved approximation, as IR.

`transform` runs the sweep, `rules` holds the per-Op rule tables (adaptive Gaussian, Dorn,
None), `kernels` the Table 5.1 library, `mc` the Monte Carlo rule, `context` the shared state.
"""

from dirax.transforms.smooth.transform import (
    MC_SAMPLES,
    RHO_MODES,
    RULES,
    NodeRule,
    SmoothingFallbackWarning,
    SmoothOptions,
    smooth_transform,
)

__all__ = [
    "MC_SAMPLES",
    "RHO_MODES",
    "RULES",
    "NodeRule",
    "SmoothOptions",
    "SmoothingFallbackWarning",
    "smooth_transform",
]
