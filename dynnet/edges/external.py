"""Sections 2.4.2 and 2.11: external edges and their output function."""

from __future__ import annotations

import numpy as np

from dynnet import formulas
from dynnet.inspection import Inspectable, fields
from dynnet.nodes import Node


class ExternalEdge(Inspectable):
    """An edge between vertices of different objects (section 2.4.2).

    Conceptually every vertex of one object is joined to every vertex of the other in both
    directions (``2 N1 N2`` edges). The edge ``source -> target`` (the paper's ``I(e) = (v_n, v_m)``
    with target ``v_n`` and source ``v_m``) carries to the target the internal force that acts on
    the source, shared among the source's correspondences (section 2.11)::

        s(e) = omega * (sum of internal signals toward v_m) / #chi2(v_m),
        omega = 1 if v_m in chi2(v_n) else 0

    ``omega`` is read from the target's ``chi2`` recorded in the source's ``chi4``.

    ``#chi2(v_m) = 0`` (the source corresponds to the target but does not penetrate itself)
    would divide by zero. dynnet then passes the source's internal force on whole (divisor 1)
    and the scheduler counts each such edge per round in the history (``empty_chi2_divisions``),
    so it never happens silently. docs/formalism.md explains the choice.

    ``split="conserving"`` replaces ``omega / #chi2(v_m)`` by the weight of ``v_m`` in
    ``chi2(v_n)`` over the total weight of ``v_m`` in all the ``chi2`` it belongs to, so the
    source's force is passed on exactly once (paper-findings item 5); the source reads those
    weights from its ``chi4``.
    """

    kind = "external"
    __slots__ = ("source", "target", "split", "signal", "divided_by_empty")

    def __init__(self, source: Node, target: Node, split: str = "paper"):
        if source.object == target.object:
            raise ValueError(
                f"external edge {source.id} -> {target.id}: both nodes are in object "
                f"{source.object}; external edges join different objects (section 2.4.2)"
            )
        self.source = source.id
        self.target = target.id
        self.split = split
        self.signal = np.zeros(3)
        #: True when the last output had omega = 1 and #chi2(source) = 0
        self.divided_by_empty = False

    def omega(self, source: Node) -> int:
        """1 if the source is a corresponding vertex of the target, else 0 (section 2.11)."""
        return int(self.source in source.chi4[self.target].chi2)

    def output(self, source: Node, internal_force_on_source: np.ndarray) -> np.ndarray:
        """Compute and store ``s(e)`` (section 2.11) from the source's state and the sum of the
        internal signals on edges directed toward the source."""
        if self.split == "conserving":
            weight = source.chi4[self.target].chi2_weights.get(self.source, 0.0)
            total = sum(s.chi2_weights.get(self.source, 0.0) for s in source.chi4.values())
            self.divided_by_empty = False
            self.signal = formulas.external_signal(internal_force_on_source, total or 1.0, weight)
            return self.signal
        omega = self.omega(source)
        count = len(source.chi2)
        self.divided_by_empty = bool(omega and count == 0)
        self.signal = formulas.external_signal(internal_force_on_source, max(count, 1), omega)
        return self.signal

    def _tables(self):
        return [
            fields(
                f"{type(self).__name__} {self.source} -> {self.target}",
                [
                    ("kind", self.kind),
                    ("split", self.split),
                    ("signal (force on target)", self.signal),
                ],
            )
        ]

    def __repr__(self) -> str:
        return f"ExternalEdge({self.source} -> {self.target})"
