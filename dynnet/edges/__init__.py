"""Network edges and their output functions (sections 2.4, 2.7, 2.11)."""

from dynnet.edges.external import ExternalEdge
from dynnet.edges.internal import InternalEdge

__all__ = ["ExternalEdge", "InternalEdge"]
