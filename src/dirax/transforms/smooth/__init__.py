"""The smoothing transform (ch. 5): a program -> its Gaussian-convolved approximation, as IR.

`transform` runs the sweep, `rules` holds the per-Op rule tables (adaptive Gaussian, Dorn,
None), `kernels` the Table 5.1 library, `mc` the Monte Carlo rule, `context` the shared state,
`ranges` the value intervals some rules use, `tangents` forward-mode derivatives.
"""

from dirax.transforms.smooth.transform import (
    FIXED_RULES,
    MC_SAMPLES,
    RHO_MODES,
    RULES,
    NodeRule,
    SmoothingFallbackWarning,
    SmoothOptions,
    needed_nodes,
    smooth_transform,
    tunable_nodes,
)

__all__ = [
    "FIXED_RULES",
    "MC_SAMPLES",
    "RHO_MODES",
    "RULES",
    "NodeRule",
    "SmoothOptions",
    "SmoothingFallbackWarning",
    "needed_nodes",
    "smooth_transform",
    "tunable_nodes",
]
