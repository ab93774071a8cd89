"""Sections 2.3, 2.5, 2.6 and 2.9: a vertex of the network and its state.

A :class:`Node` stands for one vertex ``a_i`` of an object. It keeps the constants of section 2.5
(rest position ``P`` and mobility ``Status``) and the four-part state of section 2.6:

* ``chi1``: the current position;
* ``chi2``: the corresponding vertices in the other object(s), ``Cv(v)``;
* ``chi3``: how many times the state has been updated;
* ``chi4``: the neighbours' ``(chi1, chi2)`` as of the start of the round.

The state is read-only from outside; only the scheduler (:mod:`dynnet.solve.scheduler`) writes it,
once per round, for all nodes together (synchronous rounds).
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import NamedTuple

import numpy as np

from dynnet import formulas
from dynnet.inspection import Inspectable, fields


def _frozen(vector: np.ndarray) -> np.ndarray:
    array = np.array(vector, dtype=float)
    array.setflags(write=False)
    return array


class ContactPoint(NamedTuple):
    """Where a vertex touches another object (the converging mode's extra state).

    ``face`` is the triangle (index into the network's faces), ``normal`` its unit outward
    normal, ``gap`` the signed distance ``n . (x_v - point)`` when detected (negative: inside),
    ``force`` the contact force magnitude ``lambda >= 0`` the vertex carries.
    """

    face: int
    normal: np.ndarray
    gap: float
    force: float


class NeighbourState(NamedTuple):
    """One entry of ``chi4``: a neighbour's ``(chi1, chi2)`` at the start of the round (2.6),
    with the weights of its ``chi2`` and its contact point, if any."""

    chi1: np.ndarray
    chi2: frozenset[int]
    chi2_weights: Mapping[int, float] = MappingProxyType({})
    contact: ContactPoint | None = None


class Node(Inspectable):
    """One network vertex ``v`` (sections 2.3, 2.5, 2.6).

    Parameters
    ----------
    id : int
        The node id (the vertex index).
    object : int
        The object the vertex belongs to.
    P : (3,) float
        Rest position before any deformation (section 2.5).
    status : {0, 1}
        1 if the vertex may move, 0 if fixed (section 2.5).
    K_inv : (3, 3) float
        The compliance of the vertex's object (section 2.9).
    external_input : (3,) float
        ``s(v,in)``, the sum of external forces such as gravity (section 2.8).

    Examples
    --------
    >>> node = Node(0, 0, [1.0, 2.0, 3.0], 1, np.eye(3))
    >>> node.chi1, node.chi2, node.chi3
    (array([1., 2., 3.]), frozenset(), 0)
    >>> node.transition(np.array([1.0, 0.0, 0.0]), alpha=0.5)
    array([1.5, 2. , 3. ])
    """

    __slots__ = (
        "_id", "_object", "_P", "_status", "_K_inv", "_external_input",
        "_chi1", "_chi2", "_chi2_weights", "_chi3", "_chi4", "_contact", "_chi1_previous",
    )  # fmt: skip

    def __init__(
        self,
        id: int,
        object: int,
        P,
        status: int,
        K_inv: np.ndarray,
        external_input=None,
    ):
        self._id = int(id)
        self._object = int(object)
        self._P = _frozen(P)
        self._status = int(status)
        self._K_inv = _frozen(K_inv)
        self._external_input = _frozen(np.zeros(3) if external_input is None else external_input)
        self._chi1 = self._P
        self._chi2: frozenset[int] = frozenset()
        self._chi2_weights: Mapping[int, float] = MappingProxyType({})
        self._chi3 = 0
        self._chi4: Mapping[int, NeighbourState] = MappingProxyType({})
        self._contact: ContactPoint | None = None
        self._chi1_previous = self._P

    # -- constants (section 2.5) ---------------------------------------------------------------
    @property
    def id(self) -> int:
        return self._id

    @property
    def object(self) -> int:
        return self._object

    @property
    def P(self) -> np.ndarray:
        """Rest position ``P(v)`` (section 2.5), read-only."""
        return self._P

    @property
    def status(self) -> int:
        """``Status(v)``: 1 mobile, 0 fixed (section 2.5)."""
        return self._status

    @property
    def K_inv(self) -> np.ndarray:
        return self._K_inv

    @property
    def external_input(self) -> np.ndarray:
        """``s(v,in)`` (section 2.8), read-only."""
        return self._external_input

    # -- state (section 2.6) -------------------------------------------------------------------
    @property
    def chi1(self) -> np.ndarray:
        """Current position (section 2.6, part 1), read-only."""
        return self._chi1

    @property
    def chi2(self) -> frozenset[int]:
        """Corresponding vertices in the other object(s), ``Cv(v)`` (section 2.6, part 2)."""
        return self._chi2

    @property
    def chi2_weights(self) -> Mapping[int, float]:
        """The weight of each corresponding vertex in the mean of 2.9 (``1/#chi2`` each)."""
        return self._chi2_weights

    @property
    def chi3(self) -> int:
        """Number of updates so far (section 2.6, part 3)."""
        return self._chi3

    @property
    def chi4(self) -> Mapping[int, NeighbourState]:
        """Neighbours' ``(chi1, chi2)`` at the start of the round (section 2.6, part 4)."""
        return self._chi4

    @property
    def contact(self) -> ContactPoint | None:
        """The contact point and force of the converging mode, or None."""
        return self._contact

    @property
    def chi1_previous(self) -> np.ndarray:
        """``chi1`` one round earlier (what momentum needs), read-only."""
        return self._chi1_previous

    @property
    def displacement(self) -> np.ndarray:
        """``d = chi1 - P``."""
        return self._chi1 - self._P

    # -- transition (section 2.9) --------------------------------------------------------------
    def transition(
        self, total_force: np.ndarray, alpha: float, start: np.ndarray | None = None
    ) -> np.ndarray:
        """``chi1(t')`` from the sum of incoming signals and ``s(v,in)`` (section 2.9).

        ``start`` replaces ``chi1`` as the point moved from (the converging mode's correction
        moves from ``chi1(t')``)."""
        origin = self._chi1 if start is None else start
        return formulas.transition(origin, self._status, alpha, self._K_inv, total_force)

    def corrected(self, chi1_prime: np.ndarray, weight: float, target: np.ndarray) -> np.ndarray:
        """``chi1(t+1)``: move ``weight`` of the way toward ``target`` (section 2.9)."""
        return formulas.correction(chi1_prime, self._status, weight, target)

    # -- written by the scheduler only ---------------------------------------------------------
    def _commit(
        self,
        chi1: np.ndarray,
        chi2: Mapping[int, float],
        chi3: int,
        contact: ContactPoint | None = None,
    ) -> None:
        self._chi1_previous = self._chi1
        self._chi1 = _frozen(chi1)
        self._chi2 = frozenset(chi2)
        self._chi2_weights = MappingProxyType(dict(chi2))
        self._chi3 = int(chi3)
        self._contact = contact

    def _reset(self) -> None:
        """Back to the state before the initial state of section 2.10: at rest, no
        correspondences, ``chi3 = 0``, no momentum."""
        self._chi1 = self._chi1_previous = self._P
        self._chi2 = frozenset()
        self._chi2_weights = MappingProxyType({})
        self._chi3 = 0
        self._chi4 = MappingProxyType({})
        self._contact = None

    def _advance(self, chi1: np.ndarray, chi1_previous: np.ndarray, chi3: int) -> None:
        """Set the position part of the state from read-only arrays (the vectorised engine)."""
        self._chi1_previous = chi1_previous
        self._chi1 = chi1
        self._chi3 = int(chi3)

    def _correspond(self, chi2: Mapping[int, float], contact: ContactPoint | None) -> None:
        """Set ``chi2`` (with weights) and the contact point (the vectorised engine)."""
        self._chi2 = frozenset(chi2)
        self._chi2_weights = MappingProxyType(dict(chi2))
        self._contact = contact

    def _state(self) -> NeighbourState:
        """What a neighbour records of this node in its ``chi4``."""
        return NeighbourState(self._chi1, self._chi2, self._chi2_weights, self._contact)

    def _snapshot(self, chi4: dict[int, NeighbourState]) -> None:
        self._chi4 = MappingProxyType(chi4)

    def _tables(self):
        contact = self._contact
        rows = [
            ("object", self._object), ("status", "mobile" if self._status else "fixed"),
            ("P", self._P), ("chi1", self._chi1), ("chi1 - P", self.displacement),
            ("chi2", {t: round(w, 6) for t, w in sorted(self._chi2_weights.items())} or "{}"),
            ("chi3", self._chi3),
            ("chi4", f"{len(self._chi4)} neighbours"
                     + (f" {sorted(self._chi4)}" if 0 < len(self._chi4) <= 12 else "")),
            ("s(v,in)", self._external_input),
        ]  # fmt: skip
        if contact is not None:
            rows += [("contact face", contact.face), ("contact normal", contact.normal),
                     ("contact gap", contact.gap), ("contact force", contact.force)]  # fmt: skip
        return [fields(f"Node {self._id}", rows)]

    def __repr__(self) -> str:
        x = ", ".join(f"{c:.6g}" for c in self._chi1)
        chi2 = sorted(self._chi2)
        contact = "" if self._contact is None else f", contact_force={self._contact.force:.6g}"
        return (
            f"Node({self._id}, object={self._object}, status={self._status}, chi1=[{x}], "
            f"chi2={chi2}, chi3={self._chi3}, chi4={len(self._chi4)} neighbours{contact})"
        )
