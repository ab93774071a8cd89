"""Contact forces carried as node state, applied equal and opposite (the converging mode).

Not in the paper; docs/converging.md derives it from paper-findings and
``converging-formulation``. It keeps the paper's network, internal edges and synchronous rounds,
and replaces "transmit the other side's internal force, then move half the depth" by:

* every contact vertex ``v`` carries a force magnitude ``lambda_v >= 0`` (extra node state);
* the external edges between ``v`` and the corners ``m`` of the triangle it touches carry
  ``+beta_m lambda_v n`` to ``v`` and ``-beta_m lambda_v n`` to ``m``: the forces of one contact sum
  to zero (action = reaction by construction);
* after detection, ``lambda`` takes one projected step that closes the gap,
  ``lambda <- max(0, lambda - g / (alpha D))`` (:func:`dynnet.formulas.contact_force_update`), and
  the change of the contact forces moves the nodes (:meth:`ForceContact.correct`): the general form
  of the paper's ``k2 / (k1 + k2)`` split.

At a fixed point the gap is zero wherever ``lambda > 0`` and every mobile node is balanced.
"""

from __future__ import annotations

import numpy as np

from dynnet import formulas
from dynnet.collision.base import Correspondences
from dynnet.contact.creases import (
    ContactRows,
    carry,
    corner_rows,
    crease_rows,
    faces_at,
    persisting_rows,
)
from dynnet.contact.edges import EDGE_GAP, EdgeContact, target_gaps
from dynnet.errors import InputError
from dynnet.inspection import Inspectable, fields
from dynnet.nodes import Node


def contact_nodes(correspondences) -> tuple[np.ndarray, np.ndarray]:
    """Each contact's four nodes ``(v, m1, m2, m3)`` and coefficients ``(1, -b1, -b2, -b3)``
    (of surface correspondences, or of :class:`~dynnet.contact.creases.ContactRows`)."""
    if isinstance(correspondences, ContactRows):
        return correspondences.nodes, correspondences.coefficients
    return corner_rows(correspondences)


def carried_forces(
    previous: Correspondences | None, forces: np.ndarray | None, current: Correspondences
) -> np.ndarray:
    """``lambda`` of every current contact: a vertex still in contact keeps its force, a new
    contact starts at 0."""
    out = np.zeros(len(current))
    if previous is None or forces is None or not len(previous) or not len(current):
        return out
    row = np.minimum(np.searchsorted(previous.vertices, current.vertices), len(previous) - 1)
    kept = previous.vertices[row] == current.vertices
    out[kept] = forces[row[kept]]
    return out


def compliance(network, correspondences) -> np.ndarray:
    """``D_c`` of every contact with mass splitting (:func:`dynnet.formulas.contact_compliance`)."""
    nodes, coefficients = contact_nodes(correspondences)
    K_inv = np.stack([m.K_inv for m in network.materials])[network.object_index[nodes]]
    n = correspondences.normals
    normal_compliance = network.status[nodes] * np.einsum("ci,cjik,ck->cj", n, K_inv, n)
    shares = np.zeros(network.n_nodes)
    np.add.at(shares, nodes.ravel(), np.abs(coefficients).ravel())
    return formulas.contact_compliance(coefficients, normal_compliance, shares[nodes])


def distribute(n_nodes: int, nodes, coefficients, normals, magnitudes) -> np.ndarray:
    """The contact force distribution, the one place it is written: contact ``c`` puts
    ``formulas.contact_signal(coefficients[c, j], magnitudes[c], normals[c])`` on node
    ``nodes[c, j]`` (``+lambda n`` on the vertex, ``-beta_m lambda n`` on corner ``m``: see
    :func:`contact_nodes`), summed per node in contact order, ``(n, 3)``.

    Parameters
    ----------
    n_nodes : int
    nodes : (c, 4) int
    coefficients : (c, 4) float
    normals : (c, 3) float
    magnitudes : (c,) float
        ``lambda`` of every contact (or a change of it).
    """
    out = np.zeros((n_nodes, 3))
    if not len(nodes):
        return out
    signals = formulas.contact_signal(
        coefficients, np.asarray(magnitudes)[:, None], np.asarray(normals)[:, None, :]
    )
    np.add.at(out, np.asarray(nodes).ravel(), signals.reshape(-1, 3))
    return out


def forces_on_nodes(n_nodes: int, correspondences: Correspondences, magnitudes) -> np.ndarray:
    """The force every contact puts on its four nodes, summed per node, ``(n, 3)``
    (:func:`distribute` over :func:`contact_nodes`)."""
    if not len(correspondences):
        return np.zeros((n_nodes, 3))
    nodes, coefficients = contact_nodes(correspondences)
    return distribute(n_nodes, nodes, coefficients, correspondences.normals, magnitudes)


def contact_rows(positions, found: Correspondences, faces, reach, margin, adjacency=None,
                 edge_contact: EdgeContact | None = None,
                 previous=None) -> tuple[ContactRows, np.ndarray, int]:  # fmt: skip
    """Every contact row of the force contact at ``positions``, the one rule the rounds and the
    direct solver share: the detector's rows ``found`` (one per vertex), then with a ``reach``
    (None: none of these) the crease rows (:mod:`dynnet.contact.creases`) and the edge-edge
    rows (:mod:`dynnet.contact.edges`, ``edge_contact``; None: none), then the *kept* rows:
    last round's rows that carried a force and have no row now (a vertex out of the band, an
    edge pair no longer held), at the same face or edge pair, so that no row ends while it
    carries a force.

    ``previous``: ``(rows, forces, primary)`` of last round (``primary``: how many of them are
    the detector's). Returns the rows, the force each carries over (:func:`carry`, by key) and
    the index from which they are kept rows.
    """
    rows = ContactRows.of(found)
    primary = len(rows)
    old_rows, old_forces, old_primary = (
        (None, None, 0) if previous is None else previous
    )  # fmt: skip
    edge_kept, edge_kept_from = ContactRows.empty(), np.zeros(0, np.int64)
    if reach is not None:
        if len(found):
            rows = rows.join(crease_rows(positions, faces, found, reach, adjacency))
    if reach is not None and edge_contact is not None:
        edge_rows, edge_kept, edge_kept_from = edge_contact.rows(positions, reach, old_rows,
                                                                 old_forces,
                                                                 EDGE_GAP * margin)  # fmt: skip
        rows = rows.join(edge_rows)
    n_faces = 0 if faces is None else len(faces)
    carried, left = carry(old_rows, old_forces, old_primary, rows, primary, n_faces)
    kept_from = len(rows)
    if reach is not None and left.size:  # a vertex pushed out of the band
        kept, persisting = persisting_rows(positions, faces, old_rows.take(left), margin)
        rows = rows.join(persisting)
        carried = np.r_[carried, old_forces[left[kept]]]
    if len(edge_kept):  # an edge-edge row no longer held
        rows = rows.join(edge_kept)
        carried = np.r_[carried, old_forces[edge_kept_from]]
    return rows, carried, kept_from


#: The share of its force a kept row (a vertex pushed out of the band,
#: :func:`dynnet.contact.creases.persisting_rows`) loses at least each round.
RELEASE = 0.5


class ForceEdge(Inspectable):
    """An external edge of the converging mode, ``source -> target``, between a contact vertex
    and a corner of the triangle it touches (either way round).

    Its output function sums, from the source's state and ``chi4``, the edge's part of the
    distribution of :func:`distribute` (``formulas.contact_signal`` with the same coefficients):

    * ``+beta_source lambda_t n_t`` if the source is a corner of the target's contact triangle
      (the vertex's ``+lambda n``, whose shares over its three corners' edges sum to it);
    * ``-beta_target lambda_s n_s`` if the target is a corner of the source's contact triangle.

    ``tests/test_graph_state.py`` checks that the edges' signals into each node sum to
    :func:`forces_on_nodes`.
    """

    kind = "external"
    __slots__ = ("source", "target", "signal", "divided_by_empty")

    def __init__(self, source: Node, target: Node):
        if source.object == target.object:
            raise ValueError(f"external edge {source.id} -> {target.id} within one object")
        self.source = source.id
        self.target = target.id
        self.signal = np.zeros(3)
        self.divided_by_empty = False

    def output(self, source: Node, internal_force_on_source: np.ndarray) -> np.ndarray:
        signal = np.zeros(3)
        target = source.chi4[self.target]
        if target.contact is not None and self.source in target.chi2:
            beta = target.chi2_weights[self.source]
            signal = signal + formulas.contact_signal(beta, target.contact.force,
                                                      target.contact.normal)  # fmt: skip
        if source.contact is not None and self.target in source.chi2:
            beta = source.chi2_weights[self.target]
            signal = signal + formulas.contact_signal(-beta, source.contact.force,
                                                      source.contact.normal)  # fmt: skip
        self.signal = signal
        return signal

    def _tables(self):
        return [
            fields(
                f"{type(self).__name__} {self.source} -> {self.target}",
                [("kind", self.kind), ("signal (force on target)", self.signal)],
            )
        ]

    def __repr__(self) -> str:
        return f"ForceEdge({self.source} -> {self.target})"


class ForceContact:
    """Contact forces as node state (the converging mode's contact model).

    Parameters
    ----------
    omega : float
        Relaxation of the force update (1 closes a lone contact's gap in one step).
    margin : float
        The gap every contact is driven to (0: touching). A small margin keeps the edges between
        contact vertices from crossing the other surface's faces.
    """

    name = "force"
    needs_surface = True

    def __init__(self, omega: float = 1.0, margin: float = 0.0, creases: float | None = None):
        self.omega = omega
        self.margin = margin
        #: the reach of the crease rows (:mod:`dynnet.contact.creases`; None: none)
        self.creases = creases
        self._faces_at = None
        self._edge_contact = None
        #: the edge-edge rows are on (:meth:`start_edges`: once the vertex rows are done)
        self.edges_on = False
        # the crease rows of the state last corrected, for the detector rows ``_for`` (the
        # engine's committed correspondences: any other state has no crease rows)
        self._for: Correspondences | None = None
        self._creases = ContactRows.empty()
        self._crease_forces = np.zeros(0)
        self.last_rows, self.last_change = ContactRows.empty(), np.zeros(0)
        self.last_kept_from = 0

    # -- the object engine's view ----------------------------------------------------------------
    @staticmethod
    def edge_pairs(correspondences: Correspondences) -> set[tuple[int, int]]:
        """Both directions between every contact vertex and its triangle's corners."""
        v = correspondences.vertices[correspondences.rows].tolist()
        m = correspondences.targets.tolist()
        return set(zip(m, v, strict=True)) | set(zip(v, m, strict=True))

    @staticmethod
    def make_edge(source: Node, target: Node) -> ForceEdge:
        return ForceEdge(source, target)

    # -- the vectorised engine's view ------------------------------------------------------------
    def external_forces(self, n_nodes, correspondences, magnitudes, internal_force):
        """``+lambda n`` on each contact vertex, ``-beta_m lambda n`` on each corner, ``(n, 3)``
        (the crease rows' too, :meth:`crease_forces`)."""
        on = forces_on_nodes(n_nodes, correspondences, magnitudes)
        return on + self.crease_forces(n_nodes, correspondences), 0

    def crease_forces(self, n_nodes: int, correspondences: Correspondences) -> np.ndarray:
        """The force of the crease rows (:mod:`dynnet.contact.creases`) that go with the
        committed ``correspondences``, on every node ``(n, 3)`` (zeros when there are none)."""
        rows, forces = self.crease_state(correspondences)
        return forces_on_nodes(n_nodes, rows, forces)

    def crease_state(self, correspondences: Correspondences) -> tuple[ContactRows, np.ndarray]:
        """The crease rows and their forces that go with ``correspondences`` (none unless they
        are the rows this model last corrected)."""
        if self._for is not correspondences or not len(self._creases):
            return ContactRows.empty(), np.zeros(0)
        return self._creases, self._crease_forces

    #: the crease state's arrays in a checkpoint (:meth:`crease_arrays`)
    CREASE_ARRAYS = ("nodes", "coefficients", "normals", "gaps", "faces")

    def crease_arrays(self, correspondences: Correspondences) -> dict[str, np.ndarray]:
        """The crease rows and forces that go with ``correspondences``, as ``crease_*`` arrays
        (a checkpoint, :meth:`dynnet.solve.scheduler.Scheduler.state`)."""
        rows, forces = self.crease_state(correspondences)
        out = {f"crease_{name}": np.array(getattr(rows, name)) for name in self.CREASE_ARRAYS}
        out["crease_forces"] = np.array(forces, dtype=float)
        out["edge_rows_on"] = np.array(self.edges_on)
        return out

    def restore_creases(self, correspondences: Correspondences, arrays) -> None:
        """Make the crease rows of :meth:`crease_arrays` those of ``correspondences`` again."""
        self.edges_on = bool(arrays.get("edge_rows_on", False))
        if "crease_nodes" not in arrays:
            self._for, self._creases, self._crease_forces = None, ContactRows.empty(), np.zeros(0)
            return
        parts = [np.asarray(arrays[f"crease_{name}"]) for name in self.CREASE_ARRAYS]
        self._creases = ContactRows(parts[0].astype(np.int64).reshape(-1, 4),
                                    parts[1].astype(float).reshape(-1, 4),
                                    parts[2].astype(float).reshape(-1, 3),
                                    parts[3].astype(float).reshape(-1),
                                    parts[4].astype(np.int64).reshape(-1))  # fmt: skip
        self._crease_forces = np.asarray(arrays["crease_forces"], dtype=float).reshape(-1)
        self._for = correspondences

    def edge_contact(self, network) -> EdgeContact:
        """The edge-edge rows' rule for ``network``'s surface (:mod:`dynnet.contact.edges`),
        built once."""
        faces = network.topology.faces
        if self._edge_contact is None or self._edge_contact.source is not faces:
            self._edge_contact = EdgeContact(faces, network.topology.face_object)
        return self._edge_contact

    def start_edges(self, network, positions, depth: float, eps1: float) -> bool:
        """Turn the edge-edge rows on, once: when the rounds with the vertex rows have met their
        test or stalled with every vertex out (``depth < eps1``) and some surface edges cross
        (a pair of :mod:`dynnet.contact.edges`' rule with a gap below 0). True when it did.

        Constraint generation, as the direct solver does it (its edge stage):
        with the rows on from the first round, scenes the vertex rows solve slowed or stalled
        (measured: tests/test_resume.py's two boxes, 48 rounds without, stalled after 492
        with)."""
        faces = network.topology.faces
        if self.edges_on or self.creases is None or faces is None or not depth < eps1:
            return False
        self.edges_on = self.edge_contact(network).crossing(positions, self.creases)
        return self.edges_on

    # -- the correction -------------------------------------------------------------------------
    def correct(self, engine, chi1_prime, correspondences, alpha, previous):
        """Update every contact force from its gap at ``chi1(t')``, then move the nodes by what the
        change of the contact forces does in one transition. Returns ``(chi1, lambda)``."""
        if not correspondences.on_surface:
            raise InputError(
                "the force contact model needs surface correspondences (triangle, normal, gap): "
                "use a SurfacePointDetector, or mode='paper' for vertex correspondences"
            )
        old_correspondences, old_forces = previous
        old_creases, old_crease_forces = self.crease_state(old_correspondences)
        network = engine.network
        faces = network.topology.faces
        creases = self.creases is not None and faces is not None
        if creases and (self._faces_at is None or self._faces_at[0] is not faces):
            self._faces_at = (faces, faces_at(faces, network.n_nodes))
        old_rows = (ContactRows.of(old_correspondences)
                    if old_correspondences.on_surface and len(old_correspondences)
                    else ContactRows.empty()).join(old_creases)  # fmt: skip
        old_all_forces = np.r_[np.asarray(old_forces, float), old_crease_forces]
        rows, carried, kept_from = contact_rows(
            chi1_prime, correspondences, faces, self.creases if creases else None, self.margin,
            self._faces_at[1] if creases else None,
            self.edge_contact(network) if creases and self.edges_on else None,
            (old_rows, old_all_forces, len(old_correspondences)),
        )  # fmt: skip
        primary = len(correspondences)
        D = compliance(network, rows)
        movable = D > 0
        updated = np.zeros(len(rows))
        updated[movable] = formulas.contact_force_update(
            carried[movable],
            (rows.gaps - target_gaps(rows, self.margin))[movable],
            alpha,
            D[movable],
            self.omega,
        )
        # a kept row loses at least RELEASE of its force a round (it ends within a few rounds)
        updated[kept_from:] = np.minimum(updated[kept_from:], (1 - RELEASE) * carried[kept_from:])
        chi1 = engine.push(chi1_prime, rows, updated - carried, alpha)
        #: every row of this correction and the change of its force (what moved the nodes), and
        #: the index from which they are kept rows (their force at most (1 - RELEASE) carried)
        self.last_rows, self.last_change = rows, updated - carried
        self.last_kept_from = kept_from
        self._for = correspondences
        self._creases = rows.take(np.arange(primary, len(rows)))
        self._crease_forces = updated[primary:]
        return chi1, updated[:primary]
