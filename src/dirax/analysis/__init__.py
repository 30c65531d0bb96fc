"""Static analyses over the IR (reads `dirax.ir` only)."""

from dirax.analysis.dependence import Dependence, analyze, dirac_params, stencil_radius

__all__ = ["Dependence", "analyze", "dirac_params", "stencil_radius"]
