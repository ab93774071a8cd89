"""The paper's contact (sections 2.9, 2.11): external edges transmit the internal force of the
corresponding vertex, and the correction moves penetrating vertices part of the way."""

from __future__ import annotations

import numpy as np

from dynnet import formulas
from dynnet.collision.base import Correspondences
from dynnet.edges import ExternalEdge
from dynnet.network import DynamicNetwork


def correction_weights(
    network: DynamicNetwork, correspondences: Correspondences, rule: str
) -> np.ndarray:
    """The share of its depth each penetrating vertex moves (section 2.9), one per row.

    ``"stiffness"``: ``k_other / (k_self + k_other)`` (1/2 for equal materials), where ``k_other``
    is the weighted mean ``k`` of the objects of the vertex's corresponding vertices;
    ``"half"``: the paper's 1/2 for every vertex.
    """
    if rule == "half":
        return np.full(len(correspondences), 0.5)
    k = network.k[network.object_index]
    k_other = np.zeros(len(correspondences))
    np.add.at(k_other, correspondences.rows, correspondences.weights * k[correspondences.targets])
    return formulas.correction_weight(k[correspondences.vertices], k_other)


def transmission_shares(
    correspondences: Correspondences, split: str, n_nodes: int
) -> tuple[np.ndarray, ...]:
    """For every pair ``(v_n, v_m)`` (entry of ``targets``): the numerator and divisor of
    :func:`dynnet.formulas.external_signal`.

    ``"paper"``: ``omega = 1`` over ``#chi2(v_m)`` (1 when ``v_m`` has none: counted as an empty
    division); ``"conserving"``: the weight of ``v_m`` in ``chi2(v_n)`` over the total weight
    pointing at ``v_m``, so ``v_m``'s force is passed on exactly once. Returns
    ``(numerator, divisor, empty)`` per entry.
    """
    targets = correspondences.targets
    if split == "paper":
        count = np.zeros(n_nodes)
        count[correspondences.vertices] = correspondences.counts
        own = count[targets]
        return np.ones(len(targets)), np.maximum(own, 1.0), own == 0
    total = np.zeros(n_nodes)
    np.add.at(total, targets, correspondences.weights)
    divisor = total[targets]  # 0 only where every weight on v_m is 0: its force goes nowhere
    return (
        correspondences.weights,
        np.where(divisor > 0, divisor, 1.0),
        np.zeros(len(targets), dtype=bool),
    )


class TransmittedContact:
    """Section 2.11's external signal and section 2.9's correction.

    Parameters
    ----------
    split : {"paper", "conserving"}
        Divide the transmitted force by ``#chi2(v_m)`` (the paper) or share it so it is
        conserved (paper-findings item 5).
    correction : {"stiffness", "half"}
        The share of the depth a penetrating vertex moves (see
        :func:`correction_weights`).
    """

    name = "transmitted"
    needs_surface = False

    def __init__(self, split: str = "paper", correction: str = "stiffness"):
        self.split = split
        self.correction = correction

    # -- the object engine's view ----------------------------------------------------------------
    @staticmethod
    def edge_pairs(correspondences: Correspondences) -> set[tuple[int, int]]:
        """The external edges with ``omega = 1``: ``v_m -> v_n`` for ``v_m`` in ``chi2(v_n)``."""
        sources = correspondences.targets.tolist()
        targets = correspondences.vertices[correspondences.rows].tolist()
        return set(zip(sources, targets, strict=True))

    def make_edge(self, source, target) -> ExternalEdge:
        return ExternalEdge(source, target, split=self.split)

    # -- the vectorised engine's view ------------------------------------------------------------
    def external_forces(self, n_nodes, correspondences, magnitudes, internal_force):
        """The force on every node from the external edges, ``(n, 3)``, and the number of empty
        divisions (section 2.11)."""
        out = np.zeros((n_nodes, 3))
        if not len(correspondences):
            return out, 0
        numerator, divisor, empty = transmission_shares(correspondences, self.split, n_nodes)
        signals = formulas.external_signal(
            internal_force[correspondences.targets], divisor, numerator
        )
        np.add.at(out, correspondences.vertices[correspondences.rows], signals)
        return out, int(empty.sum())

    # -- the correction (section 2.9) -----------------------------------------------------------
    def correct(self, engine, chi1_prime, correspondences, alpha, previous):
        """Move every penetrating node toward its corresponding vertices; no extra state."""
        weights = correction_weights(engine.network, correspondences, self.correction)
        return engine.move_toward(chi1_prime, correspondences, weights), np.zeros(
            len(correspondences)
        )
