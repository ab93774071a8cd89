"""A direct solver for the equilibrium the converging mode's rounds approach (a reference).

Not in the paper. The rounds of ``mode="converging"`` (:mod:`dynnet.contact.force`) converge to a
contact equilibrium; this module computes that equilibrium directly, to check the rounds against
and to give a fast answer (``converging-formulation``, "A direct reference").

The model, with ``d = x - P`` (fixed nodes have ``d = 0``):

* internal forces ``-A d``, ``A = sum over objects of (L_w restricted to the object) kron K_obj``
  with ``L_w`` the Laplacian of the internal edges weighted by
  :func:`dynnet.solve.measures.internal_weights` (the same factors as the rounds), mobile rows and
  columns only;
* external input ``s_in``;
* contact ``c`` (a row of the detector's :class:`~dynnet.collision.base.Correspondences`): vertex
  ``v`` touches the point ``sum_j beta_j x_{m_j}`` of a triangle with unit normal ``n``; the gap
  ``g = n . (x_v - sum_j beta_j x_{m_j})`` is linear in ``x`` for fixed ``n, beta``; the force
  ``lambda_c >= 0`` puts ``+lambda n`` on ``v`` and ``-beta_j lambda n`` on ``m_j``.

Equilibrium on the mobile nodes: ``-A d + s_in + G^T lambda = 0`` (``G`` the Jacobian of the gaps),
with ``g >= 0``, ``lambda >= 0``, ``g lambda = 0``.

Algorithm (:func:`solve_equilibrium`):

* outer loop: detect at the current positions (new triangles, normals, barycentric weights, with
  the detector's hysteresis); stop when the positions move less than ``eps1``, every mobile node's
  net force is below ``eps2`` and the pressed vertices (``lambda > 0``) are those of the last
  outer iteration; a body held by no fixed node (``A`` singular on it) gets the proximal term of
  :data:`PROXIMAL` (``A`` is then regular; the term is 0 at the fixed point);
* inner loop, for fixed ``n, beta``: an active set (primal-dual: drop active contacts with
  ``lambda < 0``, add contacts with ``g < 0``) until it settles; active contacts are equalities
  ``g = -C lambda`` with a small compliance ``C = compliance * (G diag(A)^-1 G^T)_cc`` (contacts
  tested from both objects are partly redundant; the compliance keeps the system regular);
* each active-set system is ``[[A, G^T], [G, -C]]``. ``method="schur"`` (default) factors ``A``
  once (it never changes: per object ``A^-1 = L^-1 kron K^-1``, so only the scalar Laplacian is
  factored, by CHOLMOD) and solves the dense contact block ``(G A^-1 G^T + C) lambda = -q``:
  ``G A^-1 G^T`` from the block of ``L^-1`` over the contact nodes (one blocked solve for the
  nodes not seen before, kept across outer iterations), the active rows factored once per
  outer iteration and again only when the active set changed by more than an eighth
  (:class:`_ActiveBlock`); ``method="kkt"`` factors the whole sparse KKT matrix each inner step
  with ``scipy.sparse.linalg.splu``.

Cost: the contact block is dense, ``c x c`` for ``c`` contacts, and each outer iteration factors
its active rows (``|I|^3 / 3``): on the paper's scene refined by f (``c ~ 250 f^2``) this grows
faster than the surface (benchmarks/bench_direct.py: time ~ vertices^1.4 from f = 1 to 2,
^2.0-2.2 from 2 to 4; 0.17, 1.2-1.5 and 25-31 s at f = 1, 2, 4, peak 1.6 GB at f = 4), and at
f = 6.25 (127,028 nodes) the first Schur block does not fit in 6 GB (benchmarks/README.md,
issue 11, session 5): ``engine="auto"`` stops at :data:`AUTO_DIRECT_MAX_NODES`.

The final state is written into the network's nodes and graph by a
:class:`~dynnet.solve.engines.vectorized.VectorizedEngine`, as after the vectorised rounds:
``chi1``, ``chi2`` with weights, ``chi3`` = outer iterations, the contact point with its force, the
external edges of the final correspondences, the internal edges' factors; ``chi1_previous`` is
``P`` (there is no previous round); every node's ``chi4`` and every edge's signal are those the
object engine computes from the final state (its output functions at the final positions and
contact forces), written on the first access of the graph.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.sparse as sp
from cholespy import CholeskySolverD, MatrixType
from scipy.sparse.csgraph import connected_components
from scipy.sparse.linalg import splu

from dynnet.collision.base import Correspondences
from dynnet.collision.surface.detector import SurfacePointDetector
from dynnet.contact.creases import ContactRows, carry, faces_at
from dynnet.contact.edges import EdgeContact, target_gaps
from dynnet.contact.force import (
    ForceContact,
    contact_nodes,
    contact_rows,
    distribute,
    forces_on_nodes,
)
from dynnet.contact.normals import hold_normals
from dynnet.errors import InputError, require
from dynnet.network import DynamicNetwork
from dynnet.solve import diagnostics
from dynnet.solve.engines import ROUND_ENGINES
from dynnet.solve.engines.vectorized import VectorizedEngine
from dynnet.solve.laplacian import InternalForces, weighted_laplacian
from dynnet.solve.measures import (
    as_detector,
    extra_contact_arrays,
    final_state,
    internal_weights,
    judge,
    node_depths,
    penetrations,
    refuse_unresolvable,
    stall_merit,
)
from dynnet.solve.modes import resolve
from dynnet.solve.records import RoundRecord, RunResult

METHODS = ("schur", "kkt")

#: Outer iterations without a 1 % improvement of the residual (the larger of penetration / eps1
#: and force / eps2) after which the outer update is under-relaxed by :data:`RELAXATION`: where
#: the contact directions turn with the contact points (the smoothed normals at edges and
#: corners), the full re-linearisation can cycle between contact sets.
RELAX_AFTER = 3
RELAXATION = 0.5
#: ... and after which the solve, if its relaxation is down to :data:`RELAX_FLOOR`, ends
#: "stalled" (as the rounds' ``stall_rounds``); otherwise the relaxation is halved and the count
#: starts again (a cycle that 0.5 did not damp: ``block-edge-into-face@3x`` cycled at 220 eps2
#: with 0.5 and converged at 0.25 in 78 iterations, ``sphere-into-corner@3x`` in 60; a solve that
#: converges within the first count is the same as with 0.5 alone: halving it sooner stalled
#: ``paper-rigid-sphere@2x``).
STALL_ITERATIONS = 30
RELAX_FLOOR = 0.125


#: The proximal weight of the loose nodes (a body held by contacts only, whose stiffness alone is
#: singular), relative to each one's degree: each outer iteration minimises the energy plus
#: ``rho_v / 2 (d_v - d_k)^T K (d_v - d_k)`` over the loose nodes, ``d_k`` the last iteration's
#: displacement (the proximal point method, Rockafellar, "Monotone operators and the proximal
#: point algorithm", SIAM J. Control Optim. 14, 1976: on a convex problem with a minimiser the
#: iterates converge to one, however singular). At a fixed point ``d = d_k`` the term is 0: the
#: equilibrium is the unregularised one, and every measure and the certificate use the true
#: forces.
PROXIMAL = 1e-3


def _refuse_untouched_loose(network: DynamicNetwork, found: Correspondences) -> None:
    """A loose piece (:func:`loose_nodes`) that touches no other object at the start has no
    equilibrium of its own (any rigid motion is one): :class:`~dynnet.errors.InputError`."""
    loose = loose_nodes(network)
    if not loose.any():
        return
    touched = np.zeros(network.n_nodes, dtype=bool)
    touched[found.vertices] = True
    touched[found.targets] = True
    obj = network.object_index
    for o in np.unique(obj[loose]):
        if not touched[obj == o].any():
            first = int(np.flatnonzero(loose & (obj == o))[0])
            raise InputError(
                f"object {network.names[o]!r}: {int((loose & (obj == o)).sum())} mobile node(s) "
                f"(e.g. node {first}) are not connected to any fixed node by internal edges and "
                "it touches no other object, so its equilibrium is not unique (any rigid motion "
                "is one); fix at least one of its nodes (Status 0) or press it against another "
                "object"
            )


def loose_nodes(network: DynamicNetwork) -> np.ndarray:
    """``(n,) bool``: the mobile nodes that no path of internal edges ties to a fixed node (they
    would move as a rigid body: the direct solver refuses them)."""
    n = network.n_nodes
    edges = network.internal_edges.reshape(-1, 2)
    graph = sp.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    count, label = connected_components(graph, directed=False)
    mobile = network.status == 1
    anchored = np.zeros(count, dtype=bool)
    anchored[label[~mobile]] = True
    return mobile & ~anchored[label]


# --- the linear model --------------------------------------------------------------------------


class _Factor:
    """A sparse Cholesky factor of a symmetric positive definite matrix (CHOLMOD through
    :mod:`cholespy`). On this solver's scalar Laplacians, against ``scipy.sparse.linalg.splu``
    (benchmarks/README.md, issue 11): its solves took 0.2-0.4x the time (3 to 1024 right-hand
    sides), its factorization 0.4-0.7x at f = 4 and 1.3-1.6x on the paper's scene (9 ms)."""

    #: right-hand sides solved at once by :meth:`solve` (bounds the temporary memory)
    CHUNK = 256

    def __init__(self, matrix: sp.spmatrix):
        coo = sp.coo_matrix(matrix)
        self.n = matrix.shape[0]
        self._solver = CholeskySolverD(self.n, coo.row.astype(np.int32), coo.col.astype(np.int32),
                                       coo.data.astype(np.float64), MatrixType.COO)  # fmt: skip

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """``x`` with ``matrix @ x = rhs``, ``rhs`` of shape ``(n,)`` or ``(n, k)``."""
        rhs = np.ascontiguousarray(rhs, dtype=np.float64)
        out = np.empty_like(rhs)
        if rhs.ndim == 1 or rhs.shape[1] <= self.CHUNK:
            self._solver.solve(rhs, out)
            return out
        for start in range(0, rhs.shape[1], self.CHUNK):
            part = np.ascontiguousarray(rhs[:, start : start + self.CHUNK])
            solved = np.empty_like(part)
            self._solver.solve(part, solved)
            out[:, start : start + self.CHUNK] = solved
        return out


class _InverseBlock:
    """The entries of ``L^-1`` among the nodes asked for so far (``L`` one object's scalar
    Laplacian), grown as new nodes are asked for.

    A new node costs one column solve; by symmetry its column also gives its row, so the block
    ``T = (L^-1)_UU`` over the nodes ``U`` seen so far is all that is kept (``|U|^2`` floats,
    not ``n |U|``). The contact nodes change little between outer iterations.
    """

    def __init__(self, factor: _Factor):
        self.factor = factor
        self.slot = np.full(factor.n, -1, dtype=np.int64)  # local node -> row of T
        self.known = np.zeros(0, dtype=np.int64)
        self.T = np.zeros((0, 0))

    def block(self, local: np.ndarray) -> np.ndarray:
        """``(L^-1)[local][:, local]`` for distinct local node indices ``local``."""
        where = self.slots(local)
        return self.T[np.ix_(where, where)]

    def slots(self, local: np.ndarray) -> np.ndarray:
        """The rows of :attr:`T` of local node indices ``local`` (repeats allowed), solving for
        the nodes not asked for before."""
        where = self.slot[local]
        if (where < 0).any():
            self._extend(np.unique(local[where < 0]))
            where = self.slot[local]
        return where

    def _extend(self, missing: np.ndarray) -> None:
        k, new = len(self.known), len(missing)
        T = np.empty((k + new, k + new))
        T[:k, :k] = self.T
        rows = np.concatenate([self.known, missing])
        for start in range(0, new, _Factor.CHUNK):
            part = missing[start : start + _Factor.CHUNK]
            rhs = np.zeros((self.factor.n, len(part)))
            rhs[part, np.arange(len(part))] = 1.0
            T[:, k + start : k + start + len(part)] = self.factor.solve(rhs)[rows]
        T[k:, :k] = T[:k, k:].T
        self.T = T
        self.known = rows
        self.slot[missing] = np.arange(k, k + new)


class _Model:
    """``A`` (per object), the mobile numbering and the internal forces of a network."""

    def __init__(self, network: DynamicNetwork, weights: np.ndarray, proximal: float = 0.0):
        self.network = network
        n = network.n_nodes
        self.n = n
        self.mobile = network.status == 1
        self.mobile_ids = np.flatnonzero(self.mobile)
        self.index = np.full(n, -1, dtype=np.int64)  # node -> mobile slot
        self.index[self.mobile_ids] = np.arange(len(self.mobile_ids))
        i, j = network.internal_edges.T if len(network.internal_edges) else (np.zeros(0, int),) * 2
        self.edge_i, self.edge_j, self.w = i, j, np.asarray(weights, dtype=float)
        self.K = np.stack([m.K for m in network.materials])
        self.K_inv = np.stack([m.K_inv for m in network.materials])
        self.loose = loose_nodes(network)
        if not proximal:
            self._check_regular()
        #: the weighted Laplacian of every node: internal forces are ``-K (laplacian @ d)``
        self.laplacian = weighted_laplacian(network, self.w)
        #: ``rho_v`` of the proximal term ``rho_v / 2 (d_v - d_k)^T K (d_v - d_k)`` on the loose
        #: nodes (:data:`PROXIMAL` times their degree; 0 elsewhere): ``L + diag(rho)`` is regular
        self.rho = np.where(self.loose, proximal * self.laplacian.diagonal(), 0.0)
        if self.loose.any():
            self.laplacian = (self.laplacian + sp.diags(self.rho)).tocsr()
        self.degree = self.laplacian.diagonal()
        self._internal = InternalForces(network, self.w)
        # per object: its mobile nodes, the scalar Laplacian, its factor and L^-1's block
        self.objects = []
        obj_of = network.object_index
        for o in range(network.n_objects):
            ids = np.flatnonzero(self.mobile & (obj_of == o))
            if not len(ids):
                self.objects.append(None)
                continue
            L = self.laplacian[ids][:, ids].tocsc()
            factor = _Factor(L)
            self.objects.append({"ids": ids, "L": L, "factor": factor,
                                 "inverse": _InverseBlock(factor)})  # fmt: skip
        self.local = np.full(n, -1, dtype=np.int64)  # node -> slot within its object's block
        for entry in self.objects:
            if entry is not None:
                self.local[entry["ids"]] = np.arange(len(entry["ids"]))
        diagonal_inverse = np.zeros((n, 3, 3))
        mob = self.mobile_ids
        diagonal_inverse[mob] = self.K_inv[obj_of[mob]] / self.degree[mob][:, None, None]
        self._diagonal_inverse = diagonal_inverse
        self._A = None

    def _check_regular(self) -> None:
        """Every mobile node must be tied to a fixed node by internal edges, or ``A`` is singular
        (a free-floating object, or a loose piece, moves as a rigid body)."""
        net = self.network
        loose = loose_nodes(net)
        if loose.any():
            first = int(np.flatnonzero(loose)[0])
            name = net.names[net.object_index[first]]
            raise InputError(
                f"object {name!r}: {int(loose.sum())} mobile node(s) (e.g. node {first}) are not "
                "connected to any fixed node by internal edges, so the equilibrium is not unique "
                "(the stiffness matrix is singular); fix at least one node of every object, or "
                "of every loose piece (Status 0), to use the direct solver"
            )

    # -- A ---------------------------------------------------------------------------------------
    def A(self) -> sp.csr_matrix:
        """The ``(3m, 3m)`` stiffness of the mobile nodes (``d`` ordered node-major)."""
        if self._A is None:
            blocks = []
            for o, entry in enumerate(self.objects):
                if entry is None:
                    continue
                blocks.append((entry["ids"], sp.kron(entry["L"], self.K[o])))
            m = len(self.mobile_ids)
            rows = []
            for ids, block in blocks:
                slots = (3 * self.index[ids][:, None] + np.arange(3)).ravel()
                coo = block.tocoo()
                rows.append((slots[coo.row], slots[coo.col], coo.data))
            r, c, v = (np.concatenate(x) for x in zip(*rows, strict=True)) if rows else ([],) * 3
            A = sp.coo_matrix((v, (r, c)), shape=(3 * m, 3 * m)).tocsr()
            self._A = A
        return self._A

    def A_diagonal_inverse(self) -> np.ndarray:
        """``(n, 3, 3)``: the inverse of each mobile node's diagonal block of ``A`` (0 if fixed)."""
        return self._diagonal_inverse

    def solve_A(self, force: np.ndarray) -> np.ndarray:
        """``d`` with ``A d = force`` on the mobile nodes, ``(n, 3)`` (0 on fixed nodes)."""
        d = np.zeros((self.n, 3))
        for o, entry in enumerate(self.objects):
            if entry is None:
                continue
            ids = entry["ids"]
            d[ids] = entry["factor"].solve(force[ids]) @ self.K_inv[o].T
        return d

    def inverse_block(self, o: int, nodes: np.ndarray) -> np.ndarray:
        """``(L_o^-1)[nodes][:, nodes]`` for distinct nodes of object ``o`` (one blocked solve
        for the nodes not asked for before)."""
        return self.objects[o]["inverse"].block(self.local[nodes])

    # -- forces ----------------------------------------------------------------------------------
    def internal_forces(self, d: np.ndarray) -> np.ndarray:
        """``-A d`` on every node, fixed ones included, ``(n, 3)``: the rounds' internal signals
        (:class:`dynnet.solve.laplacian.InternalForces`; without the proximal term)."""
        return self._internal(d)

    def proximal_force(self, d: np.ndarray) -> np.ndarray:
        """``rho_v K d_v`` on every node ``(n, 3)``: the proximal term's pull towards ``d``
        (the last outer iteration's displacement; 0 off the loose nodes)."""
        obj = self.network.object_index
        return self.rho[:, None] * np.einsum("nab,nb->na", self.K[obj], d)


# --- the contact block -------------------------------------------------------------------------


def _change_active_set(active, negative, violated, lam, g, careful: bool) -> None:
    """One active-set step, in place: drop contacts pulling (lambda < 0), add violated ones.
    ``careful`` (a set seen before: cycling) changes one at a time: the most negative force,
    else the deepest gap."""
    if careful:
        if negative.any():
            active[np.flatnonzero(negative)[np.argmin(lam[negative])]] = False
        else:
            active[np.flatnonzero(violated)[np.argmin(g[violated])]] = True
    else:
        active[negative] = False
        active[violated] = True


#: rows of the dense contact block handled at once where a whole ``c x c`` temporary is not needed
_ROWS = 512


class _Contacts:
    """The contacts of one detection: ``G``, the compliance ``C`` and the rest gaps."""

    def __init__(self, model: _Model, found: Correspondences, margin=0.0):
        self.found = found
        nodes, coefficients = contact_nodes(found)
        mobile = model.mobile[nodes]
        # a contact whose four nodes are all fixed cannot change: it takes no force
        self.usable = mobile.any(axis=1)
        self.rows = np.flatnonzero(self.usable)
        self.nodes = nodes[self.rows]
        self.coefficients = np.where(mobile, coefficients, 0.0)[self.rows]
        self.normals = found.normals[self.rows]
        P = model.network.rest_positions
        # g(d) = g_rest + G d with g_rest the gap at d = 0 (same n, beta), less the gap each
        # contact is held at (options margin; per row: contact.edges.target_gaps)
        target = np.broadcast_to(margin, len(nodes))[self.rows]
        self.g_rest = np.einsum("cj,cja,ca->c", coefficients[self.rows], P[nodes[self.rows]],
                                self.normals) - target  # fmt: skip
        Dinv = model.A_diagonal_inverse()[self.nodes]  # (c, 4, 3, 3)
        jacobi = np.einsum("cj,ca,cjab,cb->c", self.coefficients**2, self.normals, Dinv,
                           self.normals)  # fmt: skip
        self.jacobi = jacobi
        self.model = model

    def __len__(self) -> int:
        return len(self.rows)

    def gaps(self, d: np.ndarray) -> np.ndarray:
        """Linear gaps at displacement ``d`` ``(n, 3)`` (fixed ``n``, ``beta``)."""
        return self.g_rest + np.einsum("cj,cja,ca->c", self.coefficients, d[self.nodes],
                                       self.normals)  # fmt: skip

    def forces(self, lam: np.ndarray) -> np.ndarray:
        """``G^T lambda`` on every node, ``(n, 3)``: the contact force distribution
        (:func:`dynnet.contact.force.distribute`; fixed nodes' coefficients are 0 here)."""
        return distribute(self.model.n, self.nodes, self.coefficients, self.normals, lam)

    def G(self) -> sp.csr_matrix:
        """The ``(c, 3m)`` Jacobian of the gaps on the mobile nodes."""
        model = self.model
        c = len(self)
        slot = model.index[self.nodes]  # (c, 4)
        keep = slot >= 0
        row = np.repeat(np.arange(c)[:, None], 4, axis=1)[keep]
        values = (self.coefficients[:, :, None] * self.normals[:, None, :])[keep]  # (k, 3)
        cols = 3 * slot[keep][:, None] + np.arange(3)
        return sp.coo_matrix((values.ravel(), (np.repeat(row, 3), cols.ravel())),
                             shape=(c, 3 * len(model.mobile_ids))).tocsr()  # fmt: skip

    def schur(self) -> np.ndarray:
        """``S = G A^-1 G^T`` (dense ``c x c``): per object ``(B L^-1 B^T) o (N K^-1 N^T)`` with
        ``B`` (sparse) the coefficients of the contacts on the object's nodes, numbered as the
        rows of the kept block ``T`` of ``L^-1`` (:class:`_InverseBlock`): ``B T B^T`` is two
        sparse-times-dense products, with no gathered copy of ``T``.

        Objects whose ``K^-1`` are multiples ``kappa K0`` of one matrix share one elementwise
        product: ``(sum_i kappa_i B_i L_i^-1 B_i^T) o (N K0 N^T)`` (the paper's scene: one
        ``c x c`` elementwise product instead of two)."""
        model = self.model
        c = len(self)
        obj = model.network.object_index
        groups: dict[bytes, tuple[np.ndarray, list]] = {}  # shape -> (shape, [(B, T, kappa)])
        for o, entry in enumerate(model.objects):
            if entry is None:
                continue
            here = (obj[self.nodes] == o) & model.mobile[self.nodes]
            if not here.any():
                continue
            inverse = entry["inverse"]
            slots = inverse.slots(model.local[self.nodes[here]])
            # row by row (contacts in order, at most 4 distinct nodes each): CSR as it stands
            indptr = np.concatenate([[0], np.cumsum(here.sum(axis=1))])
            B = sp.csr_matrix((self.coefficients[here], slots, indptr),
                              shape=(c, len(inverse.known)))  # fmt: skip
            kappa = float(np.trace(model.K_inv[o])) / 3.0
            shape = model.K_inv[o] / kappa
            groups.setdefault(np.round(shape, 12).tobytes(), (shape, []))[1].append(
                (B, inverse.T, kappa)
            )
        S = None
        for shape, members in groups.values():
            product = None
            for B, T, kappa in members:
                term = B @ (B @ T).T  # B T B^T (T symmetric)
                term *= kappa
                product = term if product is None else product + term
            weights = self.normals @ shape
            for rows in range(0, c, _ROWS):  # o (N K0 N^T), a band of rows at a time
                product[rows : rows + _ROWS] *= weights[rows : rows + _ROWS] @ self.normals.T
            S = product if S is None else S + product
        return np.zeros((c, c)) if S is None else S


# --- the solver --------------------------------------------------------------------------------


#: :class:`_ActiveBlock` solves on an old factor only for sets of at least this many rows: below,
#: a new factorization was as fast or faster (one or three rows changed: 0.14 / 0.37 ms at 100
#: rows, 0.59 / 0.58 ms at 200, 3.4 / 1.3 ms at 400; a sixteenth of the rows added and as many
#: dropped: 3.0 / 3.7 ms at 400, 14 / 12 ms at 800)
BORDERED_FROM = 256


class _ActiveBlock:
    """Solves ``M_II x = b`` for the active sets ``I`` of one active-set loop, refactoring only
    when ``I`` changed much.

    With a Cholesky factor of ``M_{I0 I0}`` (an earlier set ``I0``), the set
    ``I = (I0 - D) + A`` is solved exactly on ``J = I0 + A`` by block elimination (the factor,
    and a factor of the Schur complement of the ``|A|`` added rows) with ``x_D = 0`` imposed by
    a capacitance matrix (``|D| x |D|``): ``|A| + |D| + 1`` solves with the factor instead of a
    new factorization, cheaper while ``|A| + |D| <= |I0| / 8`` (a factor costs ``|I|^3 / 3``,
    a solve ``2 |I0|^2`` per right-hand side) and ``|I0| >=`` :data:`BORDERED_FROM`.
    """

    def __init__(self, M: np.ndarray):
        self.M = M
        self.base = None  # I0
        self.factor = None

    def solve(self, idx: np.ndarray, b: np.ndarray) -> np.ndarray:
        if self.base is not None:
            added = idx[~np.isin(idx, self.base, assume_unique=True)]
            dropped = self.base[~np.isin(self.base, idx, assume_unique=True)]
            small = len(added) + len(dropped) <= len(self.base) // 8
            if small and len(self.base) >= BORDERED_FROM:
                return self._bordered(idx, b, added, dropped)
        try:  # factored in the copy the indexing makes
            self.factor = scipy.linalg.cho_factor(self.M[np.ix_(idx, idx)], overwrite_a=True,
                                                  check_finite=False)  # fmt: skip
        except np.linalg.LinAlgError:
            self.base = self.factor = None
            return scipy.linalg.lstsq(self.M[np.ix_(idx, idx)], b, check_finite=False)[0]
        self.base = idx
        return scipy.linalg.cho_solve(self.factor, b, check_finite=False)

    def _bordered(self, idx, b, added, dropped):
        M, base, factor = self.M, self.base, self.factor
        n0 = len(base)
        joined = np.concatenate([base, added])
        where = np.full(len(M), -1, dtype=np.int64)
        where[joined] = np.arange(len(joined))
        rhs = np.zeros((len(joined), 1))
        rhs[where[idx], 0] = b
        border = M[np.ix_(base, added)]
        if len(added):
            X = scipy.linalg.cho_solve(factor, border, check_finite=False)
            schur = scipy.linalg.cho_factor(M[np.ix_(added, added)] - border.T @ X,
                                            check_finite=False)  # fmt: skip

        def solve_joined(R):
            y = scipy.linalg.cho_solve(factor, R[:n0], check_finite=False)
            if not len(added):
                return y
            tail = scipy.linalg.cho_solve(schur, R[n0:] - border.T @ y, check_finite=False)
            return np.vstack([y - X @ tail, tail])

        x = solve_joined(rhs)[:, 0]
        if len(dropped):
            at = where[dropped]
            unit = np.zeros((len(joined), len(dropped)))
            unit[at, np.arange(len(dropped))] = 1.0
            Y = solve_joined(unit)
            x = x - Y @ np.linalg.solve(Y[at], x[at])  # x_D = 0
        return x[where[idx]]


# The edge stage of solve_equilibrium: the edge-edge rows (dynnet.contact.edges) join only once the
# outer iterations with the vertex-face rows alone have met their test or stalled with every vertex
# out, and only if some surface edges then cross (a pair of the rule's with a gap below 0):
# constraint generation, as an active-set method adds the constraints a solution violates (a solve
# that stalled with vertices inside has torn through: edge rows there only cost time, measured on
# mixed-materials@2x: over 6 minutes instead of 4 s, still stalled). With them from the first
# iteration the solver derailed on scenes it solved without them (measured: block-edge-into-face@3x
# stalled with 8-32 crossings instead of converging in 83 iterations; sphere-into-edge at 1x-3x and
# cylinder-across-edge@3x converged either way).

# The held-normal stage of solve_equilibrium: its contacts' normals (dynnet.contact.normals)
# are held once its outer iterations have stalled without them (the stall count then starts again):
# where the smoothed normal flips between two directions every iteration it settles then
# (measured: cylinder-across-edge@2x, stalled after 52 iterations without, converged in 11 with
# them from the first; @3x stalled, converged in 40), but from the first iteration they also
# cost a scene it solved (block-edge-into-face@2x: stalled after 41 instead of converging in 31).
# Not after a stall with vertices inside (torn through: paper@3x took 216 s instead of 73).

#: active-set steps from :func:`_start`'s set before starting again from every penetrating contact
#: (from it the loop settled in 1-9 steps on the paper's scene at f = 1, 2, 4 and the other
#: built-in scenarios; on the rigid-sphere variant, whose contacts tested from both sides act on
#: the same cube nodes, it wandered for 200 steps without settling, and took 21-37 from every
#: penetrating contact)
QUICK_STEPS = 12


def _start(carried: np.ndarray, penetrating: np.ndarray, owner: np.ndarray) -> np.ndarray:
    """The active-set loop's first set: the contacts whose vertex pressed last time, and of the
    penetrating others those of one object, the one with fewest.

    Contacts are tested from both objects, so an overlap appears twice (A's vertices inside B,
    B's inside A) and the two halves are partly redundant: starting from both made the first
    factorizations twice as large and dropped a third of the set at the next step (on the
    paper's scene at f = 4: 6182 rows, then 4106); the loop adds whatever of the other object
    is still violated. The solution does not depend on it (the problem is strictly convex);
    the factorization work does (f = 2, 4: 0.50, 0.53x the flops). The loop does not always
    settle from it: after :data:`QUICK_STEPS` it starts again from every penetrating contact."""
    fresh = np.flatnonzero(penetrating & (carried <= 0))
    if len(fresh):
        counts = np.bincount(owner[fresh])
        fewest = np.argmin(np.where(counts > 0, counts, len(owner) + 1))
        fresh = fresh[owner[fresh] == fewest]
    return np.union1d(np.flatnonzero(carried > 0), fresh)


def _active_set(M, C, q, start, tol, max_steps=200):
    """``lambda >= 0``, ``w = q + S lambda + C lambda >= 0`` on active rows, complementarity
    (primal-dual active set, single changes once it repeats a set), with ``M = S + diag(C)``.
    Returns lambda, the steps and whether it settled within ``max_steps``."""
    c = len(q)
    active = np.zeros(c, dtype=bool)
    active[start] = True
    seen = set()
    lam = np.zeros(c)
    careful = False
    block = _ActiveBlock(M)
    for step in range(1, max_steps + 1):
        lam = np.zeros(c)
        idx = np.flatnonzero(active)
        if idx.size:
            lam[idx] = block.solve(idx, -q[idx])
        g = q + M @ lam - C * lam  # q + S lambda
        negative = active & (lam < 0)
        violated = ~active & (g < -tol)
        if not negative.any() and not violated.any():
            return lam, step, True
        key = active.tobytes()
        if key in seen:
            careful = True
        seen.add(key)
        _change_active_set(active, negative, violated, lam, g, careful)
    lam = np.maximum(lam, 0.0)
    return lam, max_steps, False


def _kkt_active_set(model, contacts, C, s_in, start, tol, max_steps=200):
    """The same active set, each step one sparse KKT solve ``[[A, G^T], [G, -C]]`` (splu)."""
    A = model.A()
    G = contacts.G()
    m3 = A.shape[0]
    rhs_force = s_in[model.mobile_ids].ravel()
    c = len(contacts)
    active = np.zeros(c, dtype=bool)
    active[start] = True
    seen, careful = set(), False
    d = np.zeros((model.n, 3))
    lam = np.zeros(c)
    for step in range(1, max_steps + 1):
        idx = np.flatnonzero(active)
        Gw = G[idx]
        K = sp.bmat([[A, Gw.T], [Gw, -sp.diags(C[idx])]], format="csc")
        rhs = np.r_[rhs_force, -contacts.g_rest[idx]]
        solution = splu(K, permc_spec="COLAMD").solve(rhs)
        d = np.zeros((model.n, 3))
        d[model.mobile_ids] = solution[:m3].reshape(-1, 3)
        lam = np.zeros(c)
        lam[idx] = -solution[m3:]
        g = contacts.gaps(d)
        negative = active & (lam < 0)
        violated = ~active & (g < -tol)
        if not negative.any() and not violated.any():
            return lam, d, step
        key = active.tobytes()
        careful = careful or key in seen
        seen.add(key)
        _change_active_set(active, negative, violated, lam, g, careful)
    return np.maximum(lam, 0.0), d, max_steps


def _detect(detector, network, positions, previous) -> Correspondences:
    if getattr(detector, "wants_previous", False):
        found = detector(positions, network.topology, previous=previous)
    else:
        found = detector(positions, network.topology)
    if not isinstance(found, Correspondences):
        raise InputError(
            f"the detector returned {type(found).__name__}; it must return Correspondences "
            "(wrap a plain function in dynnet.FunctionDetector)"
        )
    if not getattr(detector, "certified", False):  # dynnet's own: valid by construction
        found.validate(network.topology)
    if not found.on_surface:
        raise InputError(
            f"the direct solver uses contact forces along surface normals, but {detector!r} "
            "gives vertex correspondences: use a SurfacePointDetector (the default detector)"
        )
    return found


def solve_equilibrium(
    network: DynamicNetwork,
    detector=None,
    *,
    options: Mapping | None = None,
    eps1: float | None = None,
    eps2: float | None = None,
    max_iterations: int = 50,
    compliance: float = 1e-3,
    method: str = "schur",
    callback: Callable[[RoundRecord], None] | None = None,
) -> RunResult:
    """The contact equilibrium of the converging mode, solved directly (see the module doc).

    Parameters
    ----------
    network : DynamicNetwork
        A body no fixed node holds is solved with the proximal term of :data:`PROXIMAL` (it must
        touch another object at the start, else :class:`~dynnet.errors.InputError`).
    detector : Detector or callable, optional
        Default: the converging mode's :class:`~dynnet.collision.surface.SurfacePointDetector`
        (band and hysteresis from ``options``).
    options : mapping, optional
        Options of mode ``"converging"`` (``internal_weights``, ``band``, ``hysteresis``).
    eps1, eps2 : float, optional
        Stop when positions change less than ``eps1`` in an outer iteration and every mobile
        node's net force is below ``eps2`` (defaults as :func:`dynnet.run`).
    max_iterations : int
        Outer iterations (re-detections).
    compliance : float
        The relative compliance of the active contacts: ``C_c = compliance * (G diag(A)^-1
        G^T)_cc``.
    method : {"schur", "kkt"}
        Dense Schur complement on a once-factored ``A`` (fast), or the sparse KKT matrix
        factored every active-set step.
    callback : callable, optional
        Called with each outer iteration's :class:`~dynnet.solve.records.RoundRecord`.

    Returns
    -------
    RunResult
        ``rounds`` = outer iterations, one history record per outer iteration (measured on a
        fresh detection at the new positions), ``engine = "direct"``; ``status`` "converged"
        only when the certificate (:func:`dynnet.certificate.certify`) of the final state passes,
        "uncertified" when the solver's own test held and the certificate did not. The final
        state is written into ``network``'s nodes; ``settings["solver"]`` has the timings and
        counts.
    """
    if not isinstance(network, DynamicNetwork):
        raise TypeError(f"network: {type(network).__name__} is not a DynamicNetwork")
    opts = resolve("converging", options)
    require(opts["contact"] == "force", "options.contact", opts["contact"],
            "the direct solver solves the 'force' contact model")  # fmt: skip
    require(method in METHODS, "method", method, f"one of {METHODS}")
    require(isinstance(max_iterations, int) and not isinstance(max_iterations, bool)
            and max_iterations >= 1, "max_iterations", max_iterations,
            "must be an int >= 1")  # fmt: skip
    require(isinstance(compliance, (int, float)) and math.isfinite(compliance) and compliance > 0,
            "compliance", compliance, "must be finite and > 0")  # fmt: skip
    length = network.mean_edge_length()
    eps1 = 0.01 * length if eps1 is None else eps1
    eps2 = 1e-3 * float(network.k.min()) * length if eps2 is None else eps2
    for name, value in (("eps1", eps1), ("eps2", eps2)):
        require(isinstance(value, (int, float)) and math.isfinite(value) and value > 0,
                name, value, "a termination threshold must be finite and > 0")  # fmt: skip
    detector = as_detector(detector, opts, length)
    margin = opts["margin"] * length
    weights = internal_weights(network, opts["internal_weights"])
    started = time.perf_counter()
    P = network.rest_positions
    found = _detect(detector, network, P, None)
    refuse_unresolvable(network, found, eps1)
    _refuse_untouched_loose(network, found)
    factor_started = time.perf_counter()
    model = _Model(network, weights, proximal=PROXIMAL)
    factor_time = time.perf_counter() - factor_started
    s_in = np.asarray(network.external_input, dtype=float)
    mobile = model.mobile
    tol = 1e-9 * length
    blow_up = 1e3 * max(float(np.ptp(P, axis=0).max()), length)
    proximal = bool(model.loose.any())
    d_free = model.solve_A(s_in) if method == "schur" else None

    faces = network.topology.faces
    n_faces = 0 if faces is None else len(faces)
    adjacency = None if faces is None else faces_at(faces, network.n_nodes)
    reach = (opts["band"] + opts["margin"]) * length

    edges = None if faces is None else EdgeContact(faces, network.topology.face_object)

    # the edge-edge rows join once the vertex rows have done what they can (the edge stage,
    # above), the normals are held once the iterations stall (the held-normal stage, above)
    edge_stage = holding = False

    def edges_cross(positions) -> bool:
        return edges is not None and edges.crossing(positions, reach)

    def with_creases(found, positions, previous=None) -> ContactRows:
        """The contact rows (:func:`dynnet.contact.force.contact_rows`: the detector's, the
        crease and the edge-edge rows, held by ``previous``: last iteration's rows, forces and
        detector rows) but the kept ones: those are the rounds' way to release a force over a
        few rounds; here each outer iteration's solve sets every force afresh (kept as hard
        constraints, rows on faces a vertex has left held it there: measured on
        cylinder-across-edge@3x, stalled with 52 crossings instead of converged)."""
        rows, _, kept_from = contact_rows(positions, found, faces,
                                          None if faces is None else reach, margin, adjacency,
                                          edges if edge_stage else None, previous)  # fmt: skip
        return rows.take(np.arange(kept_from))

    def measure(d, found, rows, lam_found, iteration):
        positions = P + d
        force = model.internal_forces(d) + s_in + forces_on_nodes(model.n, rows, lam_found)
        magnitude = np.linalg.norm(force, axis=1)
        depth = penetrations(positions, found)
        return RoundRecord(
            round=iteration,
            max_penetration=float(depth.max(initial=0.0)),
            max_force=float(magnitude[mobile].max(initial=0.0)),
            max_force_all=float(magnitude.max(initial=0.0)),
            penetrating=int(np.count_nonzero(depth > eps1)),
            contacts=len(found),
            alpha=math.nan,
            empty_chi2_divisions=0,
        )

    d = np.zeros((model.n, 3))
    warned = diagnostics.before_run(network, found)
    previous_rows, previous_lam, previous_primary = None, None, 0
    history: list[RoundRecord] = []
    status = "max_rounds"
    inner_steps = []
    active_vertices = None
    best, best_iteration, relax, phase = math.inf, 0, 1.0, 0
    rows = with_creases(found, P)
    final_found, final_rows, final_lam = found, rows, np.zeros(len(rows))
    iteration = 0
    for iteration in range(1, max_iterations + 1):
        contacts = _Contacts(model, rows, target_gaps(rows, margin))
        carried_all = carry(previous_rows, previous_lam, previous_primary, rows, len(found),
                            n_faces)[0]  # fmt: skip
        carried = carried_all[contacts.rows]
        penetrating = contacts.gaps(d) < -tol
        full_start = np.flatnonzero((carried > 0) | penetrating)
        C = compliance * contacts.jacobi
        force_in = s_in + model.proximal_force(d) if proximal else s_in
        if method == "schur":
            if proximal:  # the proximal point of the last iteration's d (see PROXIMAL)
                d_free = model.solve_A(force_in)
            M = contacts.schur()
            M.flat[:: len(C) + 1] += C  # S + diag(C), in place
            q = contacts.gaps(d_free)
            owner = network.object_index[rows.vertices[contacts.rows]]
            lam, steps, settled = _active_set(M, C, q, _start(carried, penetrating, owner), tol,
                                              QUICK_STEPS)  # fmt: skip
            if not settled:  # the loop wandered from the one-object start: from every contact
                lam, more, _ = _active_set(M, C, q, full_start, tol)
                steps += more
            d_new = d_free + model.solve_A(contacts.forces(lam))
        else:
            lam, d_new, steps = _kkt_active_set(model, contacts, C, force_in, full_start, tol)
        inner_steps.append(steps)
        lam_found = np.zeros(len(rows))
        lam_found[contacts.rows] = lam
        if relax < 1.0:  # the outer linearisation cycles: under-relaxed (see RELAXATION)
            lam_found = carried_all + relax * (lam_found - carried_all)
            d_new = d + relax * (d_new - d)
        moved = float(np.linalg.norm(d_new - d, axis=1).max(initial=0.0))
        d = d_new
        if not (np.isfinite(d).all() and np.abs(d).max(initial=0.0) < blow_up):
            status = "diverged"
            history.append(measure(np.nan_to_num(d), found, rows, lam_found, iteration))
            break
        # re-detect at the new positions; the forces carry over by vertex
        fresh = _detect(detector, network, P + d, found)
        if holding:  # the normals flipped: held (dynnet.contact.normals, the held-normal stage)
            fresh = hold_normals(fresh, found, lam_found[: len(found)], P + d)
        fresh_rows = with_creases(fresh, P + d, (rows, lam_found, len(found)))
        lam_fresh = carry(rows, lam_found, len(found), fresh_rows, len(fresh), n_faces)[0]
        record = measure(d, fresh, fresh_rows, lam_fresh, iteration)
        history.append(record)
        if callback is not None:
            callback(record)
        # the pressed vertices (a vertex whose contact moved on to a neighbouring face, or that
        # gained a crease row, is still the same contact, as carry() has it)
        now_active = frozenset(rows.vertices[lam_found > 0].tolist())
        settled = now_active == active_vertices
        active_vertices = now_active
        previous_rows, previous_lam, previous_primary = rows, lam_found, len(found)
        final_found, final_rows, final_lam = fresh, fresh_rows, lam_fresh
        found, rows = fresh, fresh_rows
        balanced = record.max_force < eps2 and record.max_penetration < eps1
        # no contact before or after: the linear solve was exact, another pass changes nothing
        exact = not len(previous_rows) and not len(fresh)
        done = balanced and (exact or (settled and moved < eps1))
        merit = stall_merit(record, eps1, eps2, "mobile")
        if merit < 0.99 * best:
            best, best_iteration = merit, iteration
        elif iteration - best_iteration >= RELAX_AFTER and relax == 1.0:
            relax = RELAXATION
        stuck = iteration - best_iteration >= STALL_ITERATIONS * (1 + phase)
        vertices_out = record.max_penetration < eps1  # else: torn through, no edge stage
        if (done or stuck) and not edge_stage and vertices_out and edges_cross(P + d):
            edge_stage = True  # edges still cross: on with the edge-edge rows (the edge stage)
            rows = final_rows = with_creases(fresh, P + d, (previous_rows, previous_lam,
                                                            previous_primary))  # fmt: skip
            final_lam = carry(previous_rows, previous_lam, previous_primary, rows, len(fresh),
                              n_faces)[0]  # fmt: skip
            best, best_iteration, relax, phase, active_vertices = math.inf, iteration, 1.0, 0, None
            continue
        if stuck and not done and not holding and vertices_out:
            holding = True  # held normals from now on (the held-normal stage, above)
            best, best_iteration, relax, phase, active_vertices = math.inf, iteration, 1.0, 0, None
            continue
        if done:
            status = "converged"
            break
        if stuck:
            if relax * RELAXATION < RELAX_FLOOR:
                status = "stalled"
                break
            relax *= RELAXATION  # a cycle the last factor did not damp: a smaller one
            phase += 1
    solve_time = time.perf_counter() - started
    # the nodes get the final state as after the vectorised rounds (arrays written at once)
    engine = VectorizedEngine(network, ForceContact(margin=margin), weights)
    engine.live = False
    primary = len(final_found)
    engine.commit(P + d, final_found, final_lam[:primary], iteration)
    engine.finish()  # chi4 and the edges' signals from the final state, on first access
    extra = (final_rows.take(np.arange(primary, len(final_rows))), final_lam[primary:])
    state = final_state(network, P + d, final_found, final_lam[:primary], weights, extra)
    certificate = judge(state, eps1, eps2, status)
    if status == "converged" and not certificate.passed:
        status = "uncertified"
    return RunResult(
        network=network,
        status=status,
        rounds=iteration,
        history=history,
        eps1=eps1,
        eps2=eps2,
        engine="direct",
        settings={
            "mode": "converging",
            "options": dict(opts),
            "engine": "direct",
            "max_rounds": max_iterations,
            "detector": repr(detector),
            "solver": {
                "method": method,
                "compliance": compliance,
                "inner_steps": inner_steps,
                "factor_seconds": factor_time,
                "solve_seconds": solve_time,
            },
        },
        certificate=certificate,
        warnings=warned,
        depth=node_depths(model.n, final_found, penetrations(P + d, final_found)),
        extra_contacts=extra_contact_arrays(state),
    )


# --- engine="auto" -------------------------------------------------------------------------------

#: ``engine="auto"`` runs the direct solver on networks of at least this many nodes (and rounds
#: below), where it applies. Measured side by side (benchmarks/bench_direct.py and its
#: ``--auto``, margin 0.05, medians), direct / rounds time: 0.4-0.6 on the 1700-node scenarios,
#: 0.35-0.40 on the paper's scene and its rigid-sphere variant (3236), 0.31-0.33 at 4x its
#: surface (12836), 0.53-0.66 at 16x (52612, where the rounds stall uncertified after 1200);
#: 0.95-1.5 on two-spheres (996 nodes, 23-29 outer iterations). Smaller scenes (196-964 nodes)
#: were also solved faster directly (0.3-0.5), but there the rounds take at most ~0.25 s and
#: record the per-round trace that ``dynnet inspect``, ``plot --animate`` and ``view`` read.
AUTO_DIRECT_NODES = 1500
#: ... and of at most this many: its dense contact blocks (``c x c`` for ``c`` contacts, and the
#: block of each object's ``L^-1`` over its contact nodes) grow as the square of the contacts,
#: about as the square of the nodes. Measured on benchmarks/bench_scaling.py's scenes (issue 11,
#: session 5): 52,612 nodes (f = 4) converged certified, 1.5 GB peak; 127,028 nodes (f = 6.25,
#: 100,004 surface vertices) ran out of memory (6 GB of address space) in its first Schur block,
#: one array of c x u (u the contact nodes) alone 1.25 GiB. 70,000 nodes is where the f = 4 peak,
#: scaled by the square, reaches 3 GB.
AUTO_DIRECT_MAX_NODES = 70_000


@dataclass(frozen=True)
class EngineChoice:
    """What ``engine="auto"`` picked (:func:`choose_engine`) and why, in a few words."""

    engine: str
    reason: str

    def as_dict(self) -> dict:
        return {"asked": "auto", "engine": self.engine, "reason": self.reason}

    def fallen_back(self, direct: RunResult, rounds: str = "vectorized") -> EngineChoice:
        """The choice after the direct solver did not converge: the rounds run instead."""
        why = f"the direct solver ended {direct.status} after {direct.rounds} outer iterations"
        return EngineChoice(rounds, f"{self.reason}; {why}, so the rounds ran")


def choose_engine(
    network: DynamicNetwork,
    detector=None,
    *,
    mode: str = "converging",
    options: Mapping | None = None,
    rounds_for: str | None = None,
) -> EngineChoice:
    """The engine :func:`dynnet.run` uses for ``engine="auto"``.

    The direct solver (:func:`solve_equilibrium`) where it applies and was measured faster, the
    vectorised rounds otherwise; where the direct solver is chosen and does not converge
    (certified), :func:`dynnet.run` runs the rounds after it (:meth:`EngineChoice.fallen_back`).
    In order, the rounds are chosen when

    1. the caller needs rounds (``rounds_for``: a trace, checkpoints, a step size);
    2. ``mode`` is not "converging" (the literal paper mode always runs rounds);
    3. the contact model is not "force", or the detector does not give surface points (a
       detector other than :class:`~dynnet.collision.surface.SurfacePointDetector`);
    4. some mobile node is tied to no fixed node (:func:`loose_nodes`: ``A`` would be singular);
    5. the network has fewer than :data:`AUTO_DIRECT_NODES` nodes, or more than
       :data:`AUTO_DIRECT_MAX_NODES` (where the direct solver's dense blocks exceed the memory).

    Parameters
    ----------
    network : DynamicNetwork
    detector : Detector or callable, optional
        What the run will be given (None: the mode's default).
    mode : str
    options : mapping, optional
        The run's options (validated by :func:`dynnet.solve.modes.resolve`).
    rounds_for : str, optional
        Why the caller needs rounds, if it does (e.g. "a trace").

    Returns
    -------
    EngineChoice
    """
    rounds = "vectorized" if "vectorized" in ROUND_ENGINES else "object"
    if rounds_for is not None:
        return EngineChoice(rounds, f"{rounds_for} needs rounds")
    if mode != "converging":
        return EngineChoice(rounds, f"mode {mode!r} runs rounds")
    opts = resolve(mode, options)
    if opts["contact"] != "force":
        return EngineChoice(rounds, f"contact {opts['contact']!r} runs rounds")
    if opts["levels"] > 1:
        return EngineChoice("vectorized", f"levels {opts['levels']} are the rounds' (multilevel)")
    # the force contact's own default detector gives surface points (modes.resolve insists)
    if detector is not None and not isinstance(detector, SurfacePointDetector):
        return EngineChoice(rounds, "the detector gives no surface points")
    loose = loose_nodes(network)
    if loose.any():
        name = network.names[network.object_index[int(np.flatnonzero(loose)[0])]]
        return EngineChoice(rounds, f"object {name!r} is not held by a fixed node")
    n = network.n_nodes
    if n < AUTO_DIRECT_NODES:
        return EngineChoice(rounds, f"{n} nodes < {AUTO_DIRECT_NODES}")
    if n > AUTO_DIRECT_MAX_NODES:
        return EngineChoice(rounds, f"{n} nodes > {AUTO_DIRECT_MAX_NODES} (the direct solver's "
                                    "dense contact blocks would not fit in memory)")  # fmt: skip
    return EngineChoice("direct", f"converging, force contact, {n} nodes >= {AUTO_DIRECT_NODES}")
