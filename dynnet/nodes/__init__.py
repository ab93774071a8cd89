"""Network vertices (sections 2.3, 2.5, 2.6)."""

from dynnet.nodes.node import ContactPoint, NeighbourState, Node

__all__ = ["ContactPoint", "NeighbourState", "Node"]
