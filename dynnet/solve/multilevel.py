"""Coarse networks by aggregation of nodes, and the V-cycle that lets their rounds correct the
fine network's (the multilevel transition of docs/converging.md; not in the paper).

A round of the converging mode moves every mobile node by ``alpha K_inv F``: one Jacobi step on
the mobile-node Laplacian ``L`` (:func:`dynnet.solve.stability.mobile_laplacian`). It damps a mode
of wavelength ``w`` (in edges) by about ``1 - c / w^2`` a round, so the smooth modes of a fine mesh
take rounds in proportion to the square of its resolution. A coarse network fixes that:

* **aggregation**: the mobile nodes are grouped into aggregates, each a node and its not yet
  aggregated neighbours (greedy, in node order: deterministic), left-over nodes joining the
  neighbouring aggregate they are most strongly connected to;
* **prolongation** ``P`` (``fine x coarse``): each fine node takes its aggregate's displacement,
  smoothed by one weighted Jacobi step of ``L`` (smoothed aggregation, Vanek, Mandel and Brezina
  1996), so that a coarse displacement becomes a smooth fine one;
* the **coarse network**: ``L_c = P^T L P`` is again a symmetric matrix with one row per
  aggregate; its nonzero off-diagonal entries are the coarse network's edges and their weights;
* recursively, down to a network small enough to solve exactly (a dense Cholesky factor, up to
  :data:`DENSE_ROWS` rows).

A V-cycle (:meth:`Hierarchy.vcycle`) from a residual ``r``: :data:`SMOOTHING_ROUNDS` synchronous
weighted Jacobi rounds of every node on its own level (each node moves by its residual over its
diagonal: a round of that level's network), the remaining residual summed into the aggregates
(``P^T r``), the coarse level's correction brought back (``P x_c``), and as many Jacobi rounds
again. Pre- and post-smoothing are the same, so the cycle is a symmetric positive definite
operator ``B ~ L^-1``. The multilevel rounds (:mod:`dynnet.solve.engines.multilevel`) run the coarse
part of such a cycle after every transition of the fine network, on coarse networks that also
hold the contacts (:meth:`Hierarchy.galerkin`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.sparse as sp

#: coarsening stops at a level with at most this many nodes
COARSEST_NODES = 400
#: the coarsest level is solved exactly (dense Cholesky) when it has at most this many rows;
#: a larger one (when ``levels`` stops the coarsening early) is smoothed only
DENSE_ROWS = 2000
#: Jacobi rounds before and after each coarse correction
SMOOTHING_ROUNDS = 1
#: connections weaker than this (relative to the diagonals) do not join aggregates
STRENGTH = 0.08
#: the power iterations that estimate ``rho(D^-1 L)`` on every level
POWER_ITERATIONS = 12


def _rho_jacobi(A: sp.csr_matrix, inverse_diagonal: np.ndarray) -> float:
    """An estimate of ``rho(D^-1 A)`` (a few power iterations from a fixed start: the same every
    run), raised 5 % so that a smoother weighted by it stays stable."""
    n = A.shape[0]
    x = np.linspace(1.0, 2.0, n)
    rho = 1.0
    for _ in range(POWER_ITERATIONS):
        y = inverse_diagonal * (A @ x)
        norm = float(np.linalg.norm(y))
        if norm == 0.0:
            return 1.0
        rho = norm / float(np.linalg.norm(x))
        x = y / norm
    return 1.05 * rho


def strong(A: sp.csr_matrix, theta: float) -> sp.csr_matrix:
    """The strong connections of ``A``: off-diagonal ``|A_ij| >= theta sqrt(A_ii A_jj)``."""
    A = sp.csr_matrix(A)
    diagonal = np.abs(A.diagonal())
    coo = A.tocoo()
    keep = (coo.row != coo.col) & (
        np.abs(coo.data) >= theta * np.sqrt(diagonal[coo.row] * diagonal[coo.col])
    )
    return sp.csr_matrix((coo.data[keep], (coo.row[keep], coo.col[keep])), shape=A.shape)


def aggregate(A: sp.csr_matrix) -> np.ndarray:
    """The aggregate of every node of the graph of ``A``'s off-diagonal entries, ``(n,)`` int.

    Pass 1 (in node order): a node none of whose neighbours is aggregated starts an aggregate of
    itself and its neighbours. Pass 2: every other node joins the aggregate of the neighbour it
    has the largest ``|A_ij|`` to. A node with no neighbour is an aggregate of its own.

    >>> import scipy.sparse as sp
    >>> path = sp.diags([[-1.0] * 5, [2.0] * 6, [-1.0] * 5], [-1, 0, 1]).tocsr()
    >>> aggregate(path).tolist()
    [0, 0, 1, 1, 1, 1]
    """
    A = sp.csr_matrix(A)
    n = A.shape[0]
    indptr, indices, data = A.indptr, A.indices, np.abs(A.data)
    owner = np.full(n, -1, dtype=np.int64)
    count = 0
    for i in range(n):
        neighbours = indices[indptr[i] : indptr[i + 1]]
        if owner[i] < 0 and (owner[neighbours] < 0).all():
            owner[neighbours] = count
            owner[i] = count
            count += 1
    for i in np.flatnonzero(owner < 0):
        row = slice(indptr[i], indptr[i + 1])
        neighbours, strength = indices[row], data[row]
        joined = owner[neighbours] >= 0
        if joined.any():
            owner[i] = owner[neighbours[joined][np.argmax(strength[joined])]]
        else:
            owner[i] = count
            count += 1
    return owner


@dataclass
class Level:
    """One network of the hierarchy: its matrix, Jacobi weights and the prolongation from the
    next coarser level (None on the coarsest)."""

    A: sp.csr_matrix
    jacobi: np.ndarray  # omega / diagonal, one per node
    P: sp.csr_matrix | None = None
    R: sp.csr_matrix | None = None  # P^T


@dataclass
class Hierarchy:
    """The fine network's mobile-node Laplacian and the coarse networks made from it.

    ``levels`` holds the networks, fine first; ``coarsest`` the dense solver of the last one
    (None: it is smoothed like the others).
    """

    levels: list[Level]
    coarsest: tuple | None = field(default=None, repr=False)

    @classmethod
    def build(cls, L: sp.spmatrix, levels: int, coarsest: int = COARSEST_NODES) -> Hierarchy:
        """Coarsen ``L`` (symmetric, nonnegative diagonal) into at most ``levels`` networks,
        stopping at one of at most ``coarsest`` nodes."""
        A = sp.csr_matrix(L, dtype=float)
        built: list[Level] = []
        while True:
            diagonal = A.diagonal()
            inverse = np.divide(1.0, diagonal, out=np.zeros_like(diagonal), where=diagonal > 0)
            rho = _rho_jacobi(A, inverse)
            level = Level(A, (4.0 / 3.0) / rho * inverse)
            built.append(level)
            if len(built) >= levels or A.shape[0] <= coarsest:
                break
            connections = strong(A, STRENGTH if not built[:-1] else 0.0)
            owner = aggregate(connections)
            n_coarse = int(owner.max()) + 1 if len(owner) else 0
            if n_coarse >= 0.9 * A.shape[0]:  # no longer coarsening
                break
            tentative = sp.csr_matrix(
                (np.ones(len(owner)), (np.arange(len(owner)), owner)), shape=(len(owner), n_coarse)
            )
            # smoothed by the strong connections only (the weak ones lumped into the diagonal),
            # so a node joined to many (a hub) does not spread every aggregate over its star
            filtered = connections - sp.diags(np.asarray(connections.sum(axis=1)).ravel())
            P = (tentative - sp.diags(level.jacobi) @ (filtered @ tentative)).tocsr()
            P.eliminate_zeros()
            level.P, level.R = P, P.T.tocsr()
            A = (level.R @ A @ P).tocsr()
        return cls(built, _dense_solver(built[-1].A))

    @classmethod
    def galerkin(cls, A: sp.spmatrix, prolongations: list) -> Hierarchy:
        """The hierarchy of ``A`` over given prolongations (fine first): every coarse network is
        the Galerkin product ``P^T A P`` of the one above, solved exactly at the bottom."""
        A = sp.csr_matrix(A, dtype=float)
        built = []
        for P in [*prolongations, None]:
            diagonal = A.diagonal()
            inverse = np.divide(1.0, diagonal, out=np.zeros_like(diagonal), where=diagonal > 0)
            level = Level(A, (4.0 / 3.0) / _rho_jacobi(A, inverse) * inverse)
            built.append(level)
            if P is not None:
                level.P, level.R = P, P.T.tocsr()
                A = (level.R @ A @ P).tocsr()
        # a lone level is smoothed, not solved: an exact solve of the coarse springs overshoots
        # the contact correction (two networks with an exact coarse solve stalled on the paper's
        # scene, three converged in 59 rounds)
        return cls(built, _dense_solver(built[-1].A) if len(built) > 1 else None)

    @property
    def sizes(self) -> list[int]:
        """The number of nodes of every level, fine first."""
        return [level.A.shape[0] for level in self.levels]

    def vcycle(self, r: np.ndarray, level: int = 0) -> np.ndarray:
        """``B r``: one V-cycle from the residual ``r`` (``(n,)`` or ``(n, k)``) of ``level``."""
        here = self.levels[level]
        if here.P is None and self.coarsest is not None:
            return _dense_solve(self.coarsest, r)
        weight = here.jacobi if r.ndim == 1 else here.jacobi[:, None]
        x = weight * r
        for _ in range(SMOOTHING_ROUNDS - 1):
            x = x + weight * (r - here.A @ x)
        if here.P is not None:
            x = x + here.P @ self.vcycle(here.R @ (r - here.A @ x), level + 1)
        for _ in range(SMOOTHING_ROUNDS):
            x = x + weight * (r - here.A @ x)
        return x


def anderson_weights(changes: list[np.ndarray]) -> np.ndarray:
    """Anderson mixing's ``gamma`` (type II, Walker and Ni 2011): the least-squares solution of
    ``min || f_k - sum_j gamma_j (f_{j+1} - f_j) ||`` over the last rounds' changes ``f_j``
    (oldest first, ``k + 1`` vectors), ``(k,)``.

    For a linear iteration ``x -> M x + b`` with ``k`` = the dimension it is exact: the mixture
    of the results ``g_k - sum_j gamma_j (g_{j+1} - g_j)`` is the fixed point.

    >>> M, b = np.array([[0.9, 0.0], [0.1, 0.5]]), np.array([1.0, 1.0])
    >>> xs = [np.zeros(2)]
    >>> for _ in range(2):
    ...     xs.append(M @ xs[-1] + b)
    >>> gs = [M @ x + b for x in xs]
    >>> gamma = anderson_weights([g - x for g, x in zip(gs, xs)])
    >>> mixture = gs[-1] - sum(c * (gs[j + 1] - gs[j]) for j, c in enumerate(gamma))
    >>> np.allclose(mixture, np.linalg.solve(np.eye(2) - M, b))
    True
    """
    differences = np.stack([b - a for a, b in zip(changes[:-1], changes[1:], strict=True)], axis=1)
    return np.linalg.lstsq(differences, changes[-1], rcond=None)[0]


def _dense_solver(A: sp.csr_matrix):
    """A dense solve of the coarsest level (None past :data:`DENSE_ROWS` rows): Cholesky, or
    (singular: a body no fixed node holds) the pseudo-inverse, which leaves such a body's rigid
    motion to the finer levels' rounds."""
    if A.shape[0] > DENSE_ROWS:
        return None
    dense = A.toarray()
    try:
        return ("cholesky", scipy.linalg.cho_factor(dense))
    except np.linalg.LinAlgError:
        return ("pinv", np.linalg.pinv(dense, hermitian=True))


def _dense_solve(solver, r: np.ndarray) -> np.ndarray:
    kind, data = solver
    if kind == "cholesky":
        return scipy.linalg.cho_solve(data, r)
    return data @ r
