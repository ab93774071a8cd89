"""The fixed nodes stay at rest (section 2.5's ``Status``) and the forces of section
2.11 recomputed from the state (``K`` of section 2.9, the internal and contact
forces, the external input): their balance on every mobile node."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dynnet.testing.checks.result import CheckResult
from dynnet.testing.checks.state import _S, default_tolerances

__all__ = [
    "Forces",
    "fixed_nodes_unmoved",
    "assert_fixed_nodes_unmoved",
    "stiffness_matrix",
    "forces",
    "free_nodes_balanced",
    "assert_free_nodes_balanced",
]


@dataclass(frozen=True)
class Forces:
    """The forces on every node, ``(N, 3)`` each, recomputed from section 2.11.

    ``total = internal + contact + external``.
    """

    internal: np.ndarray
    contact: np.ndarray
    external: np.ndarray

    @property
    def total(self) -> np.ndarray:
        return self.internal + self.contact + self.external

    @property
    def norms(self) -> np.ndarray:
        """``|total|`` per node, ``(N,)``."""
        return np.linalg.norm(self.total, axis=1)


def fixed_nodes_unmoved(state) -> CheckResult:
    """``positions == rest_positions`` exactly (bit for bit) on every node with ``status == 0``."""
    s = _S(state)
    fixed = np.flatnonzero(s.status == 0)
    if not len(fixed):
        return CheckResult("fixed_nodes_unmoved", 0.0, 0.0, True, None, False, "no fixed nodes")
    moved = np.linalg.norm(s.x[fixed] - s.P[fixed], axis=1)
    # exact comparison: a NaN or any bit changed counts
    differs = np.any(s.x[fixed] != s.P[fixed], axis=1)
    moved = np.where(differs & ~np.isfinite(moved), np.inf, moved)
    n_moved = int(differs.sum())
    j = int(np.argmax(np.where(differs, moved, -1.0)))
    worst = int(fixed[j])
    value = float(moved[j]) if n_moved else 0.0
    if n_moved:
        msg = (
            f"{n_moved} of {len(fixed)} fixed nodes moved; node {worst} moved by {value:.6g} "
            f"(rest {s.P[worst].tolist()}, now {s.x[worst].tolist()})"
        )
    else:
        msg = f"{len(fixed)} fixed nodes, none moved"
    return CheckResult(
        "fixed_nodes_unmoved", value, 0.0, n_moved == 0, worst if n_moved else None, True, msg,
        {"fixed": len(fixed), "moved": n_moved},
    )  # fmt: skip


def assert_fixed_nodes_unmoved(state) -> CheckResult:
    return fixed_nodes_unmoved(state).raise_if_failed()


def stiffness_matrix(k: float, h: float) -> np.ndarray:
    """``K = k / (1 - h - 2 h^2) [[1-h, h, h], [h, 1-h, h], [h, h, 1-h]]`` (section 2.9)."""
    m = np.full((3, 3), float(h))
    np.fill_diagonal(m, 1.0 - h)
    return float(k) / (1.0 - h - 2.0 * h * h) * m


def forces(state) -> Forces:
    """The force on every node, recomputed from the formulas of section 2.11.

    * internal edges, both directions: the force on target ``t`` from source ``s`` is
      ``w K (d_s - d_t)`` with ``d = x - P``, ``w`` the edge's ``internal_weights`` entry and
      ``K`` the stiffness matrix of their object;
    * contact forces (when the state has ``contact_vertices``): ``+lambda n`` on the contact
      vertex, ``-beta_m lambda n`` on each corner ``m`` of its triangle (its rows of
      ``correspondences``, ``beta`` = ``correspondence_weights``), and ``coefficient lambda n``
      on each node of an extra contact (``extra_contact_*``: a vertex in a crease);
    * ``external_input``.
    """
    s = state if isinstance(state, _S) else _S(state)
    d = s.x - s.P
    internal = np.zeros((s.n, 3))
    if len(s.edges):
        i, j = s.edges[:, 0], s.edges[:, 1]
        Ks = np.stack([stiffness_matrix(s.k[b], s.h[b]) for b in range(s.n_objects)])
        K = Ks[s.obj[i]]
        f_on_i = s.weights[:, None] * np.einsum("eab,eb->ea", K, d[j] - d[i])
        np.add.at(internal, i, f_on_i)
        np.add.at(internal, j, -f_on_i)  # K (d_i - d_j) = -K (d_j - d_i), same weight
    contact = np.zeros((s.n, 3))
    if len(s.cv):
        rows = s.contact_rows()
        for v, lam, nrm in zip(s.cv, s.cf, s.cn, strict=True):
            f = lam * nrm
            contact[v] += f
            r = rows.get(int(v))
            if r is not None:
                np.add.at(contact, s.corr[r, 1], -s.corr_w[r, None] * f[None, :])
    for nodes, coefficients, lam, nrm in zip(s.xn, s.xc, s.xf, s.xnrm, strict=True):
        for node, coefficient in zip(nodes.tolist(), coefficients.tolist(), strict=True):
            contact[node] += coefficient * lam * nrm
    return Forces(internal, contact, s.external.copy())


def free_nodes_balanced(state, eps2: float | None = None, over: str = "mobile") -> CheckResult:
    """Every mobile node's total force (:func:`forces`) is below ``eps2``.

    ``eps2`` defaults to ``1e-3 * min(k) * mean internal edge length``. ``over="free"`` leaves
    out the nodes that take part in a correspondence (for states without contact forces, e.g.
    the paper's transmitted contact, where the contact load is not a force of the state).
    """
    s = _S(state)
    if eps2 is None:
        eps2 = default_tolerances(s)["eps2"]
    if over not in ("mobile", "free"):
        raise ValueError(f"over = {over!r}: must be 'mobile' or 'free'")
    mask = s.status != 0
    if over == "free":
        touched = np.zeros(s.n, dtype=bool)
        touched[s.corr.reshape(-1)] = True
        touched[s.cv] = True
        mask &= ~touched
    nodes = np.flatnonzero(mask)
    name = "free_nodes_balanced"
    if not len(nodes):
        return CheckResult(name, 0.0, eps2, True, None, False, f"no {over} nodes")
    f = forces(s)
    norms = f.norms[nodes]
    bad = ~(norms < eps2)
    j = int(np.argmax(np.where(np.isfinite(norms), norms, np.inf)))
    worst = int(nodes[j])
    value = float(norms[j])
    fw = f.total[worst]
    msg = (
        f"max |F| = {value:.4g} at node {worst} (object {int(s.obj[worst])}, F = "
        f"[{fw[0]:.4g}, {fw[1]:.4g}, {fw[2]:.4g}]: internal {np.linalg.norm(f.internal[worst]):.4g}"
        f", contact {np.linalg.norm(f.contact[worst]):.4g}); {int(bad.sum())} of {len(nodes)} "
        f"{over} nodes above eps2"
    )
    return CheckResult(
        name, value, float(eps2), not bad.any(), worst, True, msg,
        {"over": over, "nodes": len(nodes), "above": int(bad.sum()),
         "rms": float(np.sqrt(np.mean(norms**2)))},
    )  # fmt: skip


def assert_free_nodes_balanced(state, eps2: float | None = None, over: str = "mobile"):
    return free_nodes_balanced(state, eps2, over).raise_if_failed()
