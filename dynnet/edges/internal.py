"""Sections 2.4.1 and 2.11: internal edges and their output function."""

from __future__ import annotations

import numpy as np

from dynnet import formulas
from dynnet.inspection import Inspectable, fields
from dynnet.nodes import Node


class InternalEdge(Inspectable):
    """An edge between two vertices of the same object (section 2.4.1).

    Direction convention: the edge ``source -> target`` carries the force *on the target*
    (section 2.7: "if the direction of e is toward a vertex, the force is applying on that
    vertex"). Its output function (section 2.11) is::

        s(e) = (1/2)^(Status_source * Status_target) K (d_source - d_target),   d = chi1 - P

    i.e. the paper's ``I(e) = (v_n, v_m)`` with target ``v_n`` and source ``v_m``. Read this way
    the signal restores: a target displaced alone is pulled back toward rest. Every internal edge
    exists in both directions, so a mobile pair feels equal and opposite forces.

    The signal is computed from the source node's state: its own ``chi1`` and the target's
    ``chi1`` as recorded in its ``chi4`` (section 2.11, last paragraph).

    Examples
    --------
    >>> a = Node(0, 0, [0.0, 0, 0], 1, np.eye(3))
    >>> b = Node(1, 0, [1.0, 0, 0], 1, np.eye(3))
    >>> edge = InternalEdge(a, b, K=np.eye(3))
    >>> edge.weight
    0.5
    """

    kind = "internal"
    __slots__ = ("source", "target", "K", "weight", "target_P", "signal")

    def __init__(self, source: Node, target: Node, K: np.ndarray, weight: float | None = None):
        self.source = source.id
        self.target = target.id
        self.K = K
        #: the factor (1/2)^(Status_n Status_m) of section 2.11 (or the one a mode chose)
        self.weight = (
            formulas.internal_weight(source.status, target.status) if weight is None else weight
        )
        self.target_P = target.P
        #: the last signal computed by :meth:`output` (a force vector on the target)
        self.signal = np.zeros(3)

    def output(self, source: Node) -> np.ndarray:
        """Compute and store ``s(e)`` from the source's state (section 2.11)."""
        target_chi1 = source.chi4[self.target].chi1
        self.signal = formulas.internal_signal(
            self.K, self.weight, source.chi1 - source.P, target_chi1 - self.target_P
        )
        return self.signal

    def _tables(self):
        return [
            fields(
                f"{type(self).__name__} {self.source} -> {self.target}",
                [
                    ("kind", self.kind),
                    ("weight", self.weight),
                    ("signal (force on target)", self.signal),
                ],
            )
        ]

    def __repr__(self) -> str:
        return f"InternalEdge({self.source} -> {self.target}, weight={self.weight:g})"
