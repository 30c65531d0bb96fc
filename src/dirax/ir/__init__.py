"""The IR: ops, nodes, graphs, the semantics table, the verifier and the text dump.

Imports nothing else of dirax (except the leaf module dirax.errors).
"""

from dirax.ir.graph import Graph, ParamSpec, topo_order
from dirax.ir.node import GraphBuilder, Node, SourceLoc
from dirax.ir.ops import DType, Op
from dirax.ir.printer import dump
from dirax.ir.verify import verify

__all__ = [
    "DType",
    "Graph",
    "GraphBuilder",
    "Node",
    "Op",
    "ParamSpec",
    "SourceLoc",
    "dump",
    "topo_order",
    "verify",
]
