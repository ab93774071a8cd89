"""The multilevel rounds: coarse networks whose rounds correct the fine network's (the converging
mode's option ``levels``; not in the paper, docs/converging.md).

A round of the vectorised engine moves every mobile node by one transition (section 2.9, with
momentum): a Jacobi step, which damps smooth displacements by a fraction of a percent a round on
a fine mesh. The multilevel round adds, after that transition and before detection, the
correction of the coarse networks of :mod:`dynnet.solve.multilevel`:

* the residual of every mobile node at ``chi1(t')``, in force units: the external input, the
  internal signals and the contact forces it carries (``r = s_in - A d + G^T lambda``, ``A`` the
  internal edges' stiffness ``sum over objects of L_w kron K``, ``G`` the contact rows' gap
  Jacobian), with every pressed row's force as its own update will leave it after the gap the
  transition opened (:meth:`MultilevelEngine.released`);
* summed into the aggregates of the first coarse level (``P^T r``, ``P = P_scalar kron I_3``);
* the coarse networks solve ``H_c e = P^T r`` by one V-cycle, where ``H_c = P^T (A + G^T W G) P``
  also holds every pressed contact row (``lambda > 0``: the detector's and the crease rows of
  :mod:`dynnet.contact.creases`) as a spring of the stiffness its own force update uses,
  ``W = 1 / (alpha D)`` (:func:`dynnet.formulas.contact_force_update`): the coarse networks see
  the contacts, so a displacement of the interface moves both bodies together;
* every mobile node moves by its share ``P e``.

The contact forces, detection and correction are then those of every round (the coarse levels
only change where the nodes are when the detector looks), so a fixed point is the same
equilibrium and the same certificate judges it. The coarse networks are rebuilt when the set of
pressed rows has changed since they were built (:data:`REBUILD_FRACTION`; their prolongations,
from the internal edges alone, never change). With ``options.anderson = m`` the state committed
is the Anderson mixture of the last ``m + 1`` rounds' results while the contact rows stay the
same (:meth:`MultilevelEngine.mixed`); a fixed point of the rounds is one of the mixture.

Vectorised only: the object engine is the per-node reference of the single-level rounds.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from dynnet import formulas
from dynnet.contact.creases import ContactRows
from dynnet.contact.force import compliance, contact_nodes, forces_on_nodes
from dynnet.errors import InputError
from dynnet.network import DynamicNetwork
from dynnet.solve.engines.vectorized import VectorizedEngine
from dynnet.solve.multilevel import COARSEST_NODES, Hierarchy, anderson_weights
from dynnet.solve.stability import mobile_laplacian

#: the momentum of the multilevel rounds unless options.momentum is given (when there is a coarse
#: level): the coarse networks already move the smooth modes, and the single level's 0.7 made
#: them overshoot (a box on its corner into a sphere cycled for 200 rounds; with 0.3 it converged
#: in 21, the single level in 44; the paper's scene at f = 2: 58 rounds with 0.3, 82 with 0.7)
MOMENTUM = 0.3
#: rebuild the coarse networks when more than this share of the pressed contacts changed since the
#: last build (0: whenever one did). On the paper's scene 0 and 0.05 took the same rounds at f = 1
#: and 2 (59, 89; 0.05 with a sixth fewer rebuilds) and both stalled at f = 4 (386 rounds)
REBUILD_FRACTION = 0.0
#: the rounds Anderson mixing combines unless options.anderson says otherwise (when there is a
#: coarse level; paper's scene: 35 rounds at f = 1 and 62 at f = 2, without it 56 and 70)
ANDERSON = 3
#: the Anderson history restarts when a round's change grew more than this factor over the last
#: round's (the mixture went the wrong way)
ANDERSON_RESTART = 2.0


def stiffness_operator(network: DynamicNetwork, laplacian: sp.spmatrix) -> sp.csr_matrix:
    """``A = sum over objects of L_w kron K`` on the mobile nodes, ``(3m, 3m)``: the internal
    force on the mobile nodes is ``-A d`` (section 2.11's signals summed; ``d`` flattened)."""
    obj = network.object_index[network.status == 1]
    blocks = []
    for o, material in enumerate(network.materials):
        mask = sp.diags((obj == o).astype(float))
        blocks.append(sp.kron(mask @ laplacian @ mask, material.K))
    return sp.csr_matrix(sum(blocks)) if blocks else sp.csr_matrix((0, 0))


def gap_jacobian(correspondences, rows: np.ndarray, slot: np.ndarray, size: int) -> sp.csr_matrix:
    """``G``, ``(len(rows), size)``: the change of each contact's gap per displacement of the
    mobile nodes (``slot[node]`` its column block, -1 for a fixed node)."""
    nodes, coefficients = contact_nodes(correspondences)
    nodes, coefficients = nodes[rows], coefficients[rows]
    normals = np.asarray(correspondences.normals)[rows]
    column = slot[nodes]
    keep = column >= 0
    row = np.repeat(np.arange(len(rows))[:, None], 4, axis=1)[keep]
    values = (coefficients[:, :, None] * normals[:, None, :])[keep]
    columns = 3 * column[keep][:, None] + np.arange(3)
    return sp.csr_matrix((values.ravel(), (np.repeat(row, 3), columns.ravel())),
                         shape=(len(rows), size))  # fmt: skip


def _refuse_loose(network: DynamicNetwork, laplacian: sp.csr_matrix, mobile: np.ndarray) -> None:
    """Refuse a body that no fixed node holds: its coarse networks are singular (its rigid
    motion is free), and the multilevel rounds stalled on one (three-objects' ball)."""
    count, label = connected_components(laplacian, directed=False)
    held = np.zeros(count)
    np.add.at(held, label, np.asarray(laplacian.sum(axis=1)).ravel())  # the weight to fixed nodes
    loose = np.flatnonzero(held[label] <= 1e-12 * max(1.0, abs(laplacian).max()))
    if len(loose):
        node = int(mobile[loose[0]])
        name = network.names[network.object_index[node]]
        raise InputError(
            f"options.levels > 1: object {name!r} has {len(loose)} mobile node(s) (e.g. node "
            f"{node}) that no internal edge path ties to a fixed node; the multilevel rounds "
            "need every body held (fixed = ...), or use options.levels = 1"
        )


class MultilevelEngine(VectorizedEngine):
    """The vectorised engine with the coarse networks' correction after every transition.

    Parameters
    ----------
    network, model, internal_weights
        As :class:`~dynnet.solve.engines.vectorized.VectorizedEngine`.
    levels : int
        The most networks used, the fine one included (2: one coarse level). Fewer when the
        coarsening stops first (:class:`dynnet.solve.multilevel.Hierarchy`); ``levels = 1`` is the
        vectorised engine's round.
    coarsest : int
        The coarsening stops at a network of at most this many nodes.
    anderson : int
        The past rounds whose results Anderson mixing combines with this round's (0: none).

    Attributes
    ----------
    coarse : bool
        Whether there is a coarse network (a fine network at most ``coarsest`` nodes has none:
        the rounds are then the vectorised engine's).
    sizes : list of int
        Nodes of every network, fine (its mobile nodes) first.
    rebuilds : int
        How often the coarse networks were rebuilt for a new set of pressed contacts.
    anderson : int
        As the parameter (the scheduler sets it from ``options.anderson``).
    """

    name = "vectorized"

    def __init__(
        self,
        network: DynamicNetwork,
        model=None,
        internal_weights: np.ndarray | None = None,
        levels: int = 4,
        coarsest: int = COARSEST_NODES,
        anderson: int = 0,
    ):
        super().__init__(network, model, internal_weights)
        weights = network.internal_weights() if internal_weights is None else internal_weights
        laplacian = mobile_laplacian(network, weights).tocsr()
        self.mobile = np.flatnonzero(network.status == 1)
        _refuse_loose(network, laplacian, self.mobile)
        scalar = Hierarchy.build(laplacian, levels, coarsest)
        self.sizes = scalar.sizes
        self._slot = np.full(network.n_nodes, -1, dtype=np.int64)
        self._slot[self.mobile] = np.arange(len(self.mobile))
        self._A = stiffness_operator(network, laplacian)
        three = sp.identity(3, format="csr")
        self._prolongations = [sp.kron(level.P, three).tocsr()
                               for level in scalar.levels if level.P is not None]  # fmt: skip
        first = self._prolongations[0] if self._prolongations else None
        self._coarse_A = None if first is None else (first.T @ self._A @ first).tocsr()
        self.coarse = first is not None
        self._pressed: np.ndarray | None = None
        self._coarse: Hierarchy | None = None
        self._springs = None
        self.rebuilds = 0
        #: the rounds mixed by Anderson acceleration (0: none), and their results
        self.anderson = int(anderson)
        self._history: list = []

    def reset(self) -> None:
        super().reset()
        self._pressed, self._coarse, self._history = None, None, []

    def _contact_rows(self):
        """Every contact row of the committed state (the detector's, then the crease rows of
        :mod:`dynnet.contact.creases`) and its force."""
        corr = self.correspondences
        rows = ContactRows.of(corr) if len(corr) else ContactRows.empty()
        forces = np.asarray(self.contact_forces, dtype=float)
        crease_state = getattr(self.model, "crease_state", None)
        if crease_state is not None and len(corr):
            creases, crease_forces = crease_state(corr)
            rows, forces = rows.join(creases), np.r_[forces, crease_forces]
        return rows, forces

    def _coarse_networks(self, alpha: float) -> Hierarchy:
        """The coarse hierarchy holding the pressed contacts as springs (rebuilt when they have
        changed by more than :data:`REBUILD_FRACTION`)."""
        rows, forces = self._contact_rows()
        pressed = np.flatnonzero(forces > 0)
        n_faces = 0 if self.network.topology.faces is None else len(self.network.topology.faces)
        keys = np.sort(rows.keys(n_faces)[pressed]) if len(pressed) else np.zeros(0, np.int64)
        self._springs = None
        if len(pressed):
            D = compliance(self.network, rows)[pressed]
            G = gap_jacobian(rows, pressed, self._slot, self._A.shape[0])
            self._springs = (G, D, forces[pressed])
        if self._pressed is not None:
            changed = len(np.setxor1d(keys, self._pressed, assume_unique=True))
            if changed <= REBUILD_FRACTION * max(len(keys), len(self._pressed)):
                return self._coarse
        first = self._prolongations[0]
        H = self._coarse_A
        if self._springs is not None:
            G, D, _ = self._springs
            GP = (G @ first).tocsr()
            H = (H + GP.T @ sp.diags(1.0 / (alpha * D)) @ GP).tocsr()
        self._coarse = Hierarchy.galerkin(H, self._prolongations[1:])
        self._pressed = keys
        self.rebuilds += 1
        return self._coarse

    def residual(self, chi1: np.ndarray) -> np.ndarray:
        """``s_in - A d + G^T lambda`` of every mobile node at ``chi1``, flattened ``(3m,)``
        (the contact forces and correspondences committed)."""
        mobile = self.mobile
        d = (chi1[mobile] - self._P[mobile]).ravel()
        r = self._external_input[mobile].ravel() - self._A @ d
        if len(self.correspondences):
            n = self.network.n_nodes
            on = forces_on_nodes(n, self.correspondences, self.contact_forces)
            crease = getattr(self.model, "crease_forces", None)  # rows beyond one per vertex
            if crease is not None:
                on = on + crease(n, self.correspondences)
            r = r + on[mobile].ravel()
        return r

    def released(self, chi1: np.ndarray, alpha: float) -> np.ndarray:
        """The change of every pressed contact's force that the move from the committed
        ``chi1`` to ``chi1`` (the transition's ``chi1(t')``) asks for: the force update
        (:func:`dynnet.formulas.contact_force_update`) of the gap that move opened, linearised
        (``G (chi1(t') - chi1)``), minus the committed force. ``(p,)``, zeros without springs
        (:meth:`coarse_correction` adds ``G^T`` of it to the residual)."""
        if self._springs is None:
            return np.zeros(0)
        G, D, force = self._springs
        opened = G @ (chi1[self.mobile] - self.chi1[self.mobile]).ravel()
        return formulas.contact_force_update(force, opened, alpha, D) - force

    def coarse_correction(self, chi1: np.ndarray, alpha: float) -> np.ndarray:
        """``P B_c P^T r``: what the coarse networks add to every mobile node at ``chi1``,
        ``(m, 3)`` (zero without a coarse level). ``r`` is the residual at ``chi1`` with every
        pressed contact's force as its own update will leave it (:meth:`released`): the
        transition has already moved the contact nodes apart by what the committed force asks,
        and the force update takes that force off again; counting it twice pushed the bodies
        out of the contact band (box-corner-into-sphere cycled between the detector's rows and
        the persisting rows, every second round out of contact)."""
        if not self._prolongations:
            return np.zeros((len(self.mobile), 3))
        first = self._prolongations[0]
        coarse = self._coarse_networks(alpha)
        r = self.residual(chi1)
        if self._springs is not None:
            r = r + self._springs[0].T @ self.released(chi1, alpha)
        return (first @ coarse.vcycle(first.T @ r)).reshape(-1, 3)

    def commit(self, chi1, correspondences, contact_forces, chi3) -> None:
        """The vectorised engine's commit, of the Anderson mixture of the last rounds' results
        (:meth:`mixed`) when ``options.anderson`` asks for it."""
        if self.anderson and contact_forces is not None:
            chi1, contact_forces, previous = self.mixed(chi1, correspondences, contact_forces,
                                                        chi3)  # fmt: skip
            self.chi1 = previous  # what the commit keeps as chi1_previous (momentum)
        super().commit(chi1, correspondences, contact_forces, chi3)

    def mixed(self, chi1, correspondences, forces, chi3):
        """Anderson mixing of the rounds (Walker and Ni 2011, type II): the state to commit
        instead of the round's result ``g_k`` = (``chi1``, the committed ``chi1`` as the next
        ``chi1_previous``, every contact row's force), from the results of the last
        ``anderson + 1`` rounds: ``g_k - sum_j gamma_j (g_{j+1} - g_j)`` with ``gamma`` from
        :func:`~dynnet.solve.multilevel.anderson_weights` of the positions' changes
        ``f_j = g_j - x_j``, the forces clipped at 0. The history restarts whenever the contact
        rows (the detector's and the crease rows) differ from the last round's, when the
        change grew more than :data:`ANDERSON_RESTART` times, or when ``chi3`` is not the next
        round's (a new run, a restored checkpoint). Returns ``(chi1, forces, chi1_previous)``;
        with fewer than two rounds in the history, the round's own result."""
        creases, crease_forces = self.model.crease_state(correspondences)
        rows = ContactRows.of(correspondences).join(creases) if len(correspondences) else creases
        n_faces = len(self.network.topology.faces)
        key = rows.keys(n_faces)
        x = np.concatenate([np.ravel(self.chi1), np.ravel(self.chi1_previous)])
        g = np.concatenate([np.ravel(chi1), np.ravel(self.chi1)])
        every = np.r_[np.asarray(forces, dtype=float), crease_forces]
        entry = (g - x, g, every, key)
        history = self._history
        follows = len(self.chi3) and int(chi3) == int(self.chi3[0]) + 1
        if (
            not follows
            or not history
            or not np.array_equal(history[-1][3], key)
            or np.linalg.norm(entry[0]) > ANDERSON_RESTART * np.linalg.norm(history[-1][0])
        ):
            history = []  # fmt: skip
        self._history = history = [*history, entry][-(self.anderson + 1) :]
        if len(history) < 2:
            return chi1, forces, np.array(self.chi1)
        gamma = anderson_weights([h[0] for h in history])
        steps = list(zip(history[:-1], history[1:], strict=True))
        g_mixed = g - np.stack([b[1] - a[1] for a, b in steps], axis=1) @ gamma
        every = np.maximum(0.0, every - np.stack([b[2] - a[2] for a, b in steps], axis=1) @ gamma)
        primary = len(correspondences)
        if len(creases):
            arrays = self.model.crease_arrays(correspondences)
            arrays["crease_forces"] = every[primary:]
            self.model.restore_creases(correspondences, arrays)
        n = self.network.n_nodes
        return (g_mixed[: 3 * n].reshape(n, 3), every[:primary],
                g_mixed[3 * n :].reshape(n, 3))  # fmt: skip

    def transition(
        self, total_force: np.ndarray, alpha: float, mu: float | None = None
    ) -> np.ndarray:
        """The vectorised engine's transition (section 2.9, with momentum), then the coarse
        networks' correction, ``(n, 3)`` staged."""
        staged = super().transition(total_force, alpha, mu)
        if self._prolongations:
            staged = np.array(staged, dtype=float)
            staged[self.mobile] += self.coarse_correction(staged, alpha)
        return staged
