"""Aδ: reverse-mode gradients that see discontinuities (dissertation ch. 2)."""

from dirax.transforms.adelta.rules import ADELTA_RULES
from dirax.transforms.adelta.transform import AdeltaOptions, adelta_transform

__all__ = ["ADELTA_RULES", "AdeltaOptions", "adelta_transform"]
