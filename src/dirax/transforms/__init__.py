"""IR -> IR transforms. They never import a backend."""

from dirax.transforms.ad import VJP_RULES, ad_transform
from dirax.transforms.reverse import gradient_graph

__all__ = ["VJP_RULES", "ad_transform", "gradient_graph"]
