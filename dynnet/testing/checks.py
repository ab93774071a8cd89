"""Invariant checks recomputed from a saved state, independently of the engine code.

Everything here is derived again from the arrays of ``state.npz`` (docs/results-format.md) and
the paper's text (section 2.11 for the forces): this module does not import
``dynnet.formulas``, ``dynnet.solve.engines``, ``dynnet.contact`` or ``dynnet.solve.scheduler``, so
a bug there cannot hide itself. The geometry (winding numbers, point-triangle distances,
segment-triangle crossings) is plain numpy written for this module.

The checks (each returns a :class:`CheckResult`; each ``assert_*`` variant raises
``AssertionError`` naming the worst node and the numbers):

* :func:`fixed_nodes_unmoved`: ``positions == rest_positions`` exactly where ``status == 0``.
* :func:`free_nodes_balanced`: the total force (:func:`forces`) on every mobile node is below eps2.
* :func:`action_equals_reaction`: Newton's third law across each contact.
* :func:`contacts_closed`: contact forces are >= 0 and act only where the bodies touch.
* :func:`no_vertex_inside`: no surface vertex deeper than eps1 inside another object's deformed
  surface (generalized winding number, exact distance).
* :func:`surface_crossings`: edge-triangle crossings between objects and the intersection volume
  (informational unless limits are given).

:func:`check_all` runs them all into a :class:`Report`.

>>> import numpy as np
>>> state = two_node_spring(k=2.0, stretch=(0.1, 0.0, 0.0))
>>> forces(state).total[1]
array([-0.2,  0. ,  0. ])
>>> fixed_nodes_unmoved(state).ok, free_nodes_balanced(state).ok
(True, False)
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from dynnet.files.run_files import state_arrays

__all__ = [
    "CheckResult",
    "Forces",
    "Report",
    "action_equals_reaction",
    "assert_action_equals_reaction",
    "assert_all",
    "assert_contacts_closed",
    "assert_fixed_nodes_unmoved",
    "assert_free_nodes_balanced",
    "assert_no_surface_crossings",
    "assert_no_vertex_inside",
    "check_all",
    "contacts_closed",
    "default_tolerances",
    "fixed_nodes_unmoved",
    "forces",
    "free_nodes_balanced",
    "load_state",
    "mean_edge_length",
    "no_vertex_inside",
    "point_mesh_distance",
    "segments_cross_triangles",
    "state_from_run",
    "stiffness_matrix",
    "surface_crossings",
    "two_node_spring",
    "winding_numbers",
]

#: elements (points x triangles) handled per numpy block in the all-pairs kernels
_BLOCK = 400_000


# ------------------------------------------------------------------------------------------------
# results


@dataclass(frozen=True)
class CheckResult:
    """The outcome of one check.

    Attributes
    ----------
    name : str
    value : float or None
        The measured figure (the worst one); None when nothing could be measured.
    tolerance : float or None
        The limit ``value`` is compared with; None for a check that only reports.
    ok : bool
    worst : int or None
        The node (or contact vertex) where ``value`` was measured.
    applicable : bool
        False when the check had nothing to check (no fixed nodes, no contact, one side fixed).
    message : str
        One line: what was measured, where.
    details : dict
        Check-specific figures (per pair of objects, counts, examples).
    """

    name: str
    value: float | None
    tolerance: float | None
    ok: bool
    worst: int | None = None
    applicable: bool = True
    message: str = ""
    details: dict = field(default_factory=dict, repr=False, compare=False)

    def raise_if_failed(self) -> CheckResult:
        if not self.ok:
            raise AssertionError(f"{self.name}: {self.message}")
        return self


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


@dataclass(frozen=True)
class Report:
    """All checks of one state (:func:`check_all`)."""

    results: tuple[CheckResult, ...]
    length: float
    eps1: float
    eps2: float

    @property
    def ok(self) -> bool:
        return all(r.ok for r in self.results)

    def __getitem__(self, name: str) -> CheckResult:
        for r in self.results:
            if r.name == name:
                return r
        raise KeyError(name)

    def __iter__(self):
        return iter(self.results)

    def failed(self) -> list[CheckResult]:
        return [r for r in self.results if not r.ok]

    def as_dict(self) -> dict:
        """Plain values (for JSON): per check its value, tolerance, ok, worst, message."""
        return {
            "ok": self.ok,
            "mean_edge_length": self.length,
            "eps1": self.eps1,
            "eps2": self.eps2,
            "checks": {
                r.name: {
                    "value": r.value,
                    "tolerance": r.tolerance,
                    "ok": r.ok,
                    "applicable": r.applicable,
                    "worst": r.worst,
                    "message": r.message,
                }
                for r in self.results
            },
        }

    def __str__(self) -> str:
        rows = [("check", "value", "tolerance", "result", "where / what")]
        for r in self.results:
            verdict = "ok" if r.ok else "FAILED"
            if not r.applicable:
                verdict = "n/a"
            elif r.tolerance is None:
                verdict = "info"
            rows.append((r.name, _fmt(r.value), _fmt(r.tolerance), verdict, r.message))
        widths = [max(len(row[i]) for row in rows) for i in range(4)]
        lines = []
        for j, row in enumerate(rows):
            cells = "  ".join(c.ljust(w) for c, w in zip(row[:4], widths, strict=True))
            lines.append(cells + "  " + row[4])
            if j == 0:
                lines.append("  ".join("-" * w for w in widths) + "  " + "-" * 12)
        head = (
            f"dynnet.testing.check_all: {'all checks passed' if self.ok else 'FAILED'} "
            f"(mean edge L = {self.length:.4g}, eps1 = {self.eps1:.3g}, eps2 = {self.eps2:.3g})"
        )
        return head + "\n" + "\n".join(lines)


def _fmt(x) -> str:
    if x is None:
        return "-"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    return f"{float(x):.3g}"


# ------------------------------------------------------------------------------------------------
# input


def load_state(path_or_dir: str | os.PathLike) -> dict[str, np.ndarray]:
    """The arrays of a ``state.npz`` (or of ``DIR/state.npz``), read with pickles refused."""
    path = Path(path_or_dir)
    if path.is_dir():
        path = path / "state.npz"
    with np.load(path, allow_pickle=False) as data:
        return {name: data[name] for name in data.files}


def state_from_run(result) -> dict[str, np.ndarray]:
    """The state arrays of a :class:`dynnet.RunResult` in memory, with the contact forces.

    Uses :func:`dynnet.files.results.state_arrays` and adds ``contact_vertices``,
    ``contact_forces``, ``contact_normals`` (from the nodes' ``contact``, the converging mode) and
    ``contact_margin`` (the run's option ``margin`` times the mean edge length) when they are not
    already there.
    """
    arrays = dict(state_arrays(result))
    if "contact_vertices" not in arrays:
        net = result.network
        rows = [(i, net.node(i).contact) for i in range(net.n_nodes)]
        rows = [(i, c) for i, c in rows if c is not None]
        if rows:
            arrays["contact_vertices"] = np.array([i for i, _ in rows], dtype=np.int64)
            arrays["contact_forces"] = np.array([c.force for _, c in rows], dtype=np.float64)
            arrays["contact_normals"] = np.array(
                [np.asarray(c.normal, dtype=np.float64) for _, c in rows]
            ).reshape(-1, 3)
            margin = float(result.settings.get("options", {}).get("margin", 0.0))
            arrays["contact_margin"] = np.array(margin * net.mean_edge_length())
    return arrays


def _state(state: Any) -> Mapping[str, np.ndarray]:
    if isinstance(state, (str, os.PathLike)):
        return load_state(state)
    if hasattr(state, "network") and hasattr(state, "history"):  # a RunResult
        return state_from_run(state)
    if hasattr(state, "arrays") and isinstance(
        state.arrays, Mapping
    ):  # dynnet.files.results.Results
        return state.arrays
    if isinstance(state, Mapping):
        return state
    raise TypeError(
        f"state: expected a mapping of arrays (state.npz), a path, a Results or a RunResult, "
        f"got {type(state).__name__}"
    )


def _get(state: Mapping, name: str, shape_tail: tuple, dtype, default=None) -> np.ndarray:
    if name not in state:
        if default is not None:
            return default
        raise KeyError(f"state has no {name!r} array")
    a = np.asarray(state[name], dtype=dtype)
    if shape_tail and a.size == 0:
        a = a.reshape((0,) + shape_tail)
    return a


class _S:
    """The arrays of a state, validated and with the derived quantities the checks share."""

    def __init__(self, state: Any):
        s = _state(state)
        self.P = _get(s, "rest_positions", (3,), np.float64)
        self.x = _get(s, "positions", (3,), np.float64)
        n = len(self.P)
        self.n = n
        self.status = _get(s, "status", (), np.int64)
        self.obj = _get(s, "object_index", (), np.int64)
        self.k = np.atleast_1d(_get(s, "k", (), np.float64))
        self.h = np.atleast_1d(_get(s, "h", (), np.float64))
        self.edges = _get(s, "internal_edges", (2,), np.int64, np.zeros((0, 2), np.int64))
        self.edges = self.edges.reshape(-1, 2)
        self.weights = _get(s, "internal_weights", (), np.float64, np.ones(len(self.edges)))
        self.corr = _get(s, "correspondences", (2,), np.int64, np.zeros((0, 2), np.int64))
        self.corr = self.corr.reshape(-1, 2)
        self.corr_w = _get(s, "correspondence_weights", (), np.float64, np.zeros(len(self.corr)))
        self.faces = _get(s, "faces", (3,), np.int64, np.zeros((0, 3), np.int64)).reshape(-1, 3)
        fo = s.get("face_object")
        self.face_object = (
            self.obj[self.faces[:, 0]] if fo is None else np.asarray(fo, dtype=np.int64)
        )
        self.external = _get(s, "external_input", (3,), np.float64, np.zeros((n, 3)))
        self.has_contacts = "contact_vertices" in s
        self.cv = _get(s, "contact_vertices", (), np.int64, np.zeros(0, np.int64)).reshape(-1)
        self.cf = _get(s, "contact_forces", (), np.float64, np.zeros(0)).reshape(-1)
        self.cn = _get(s, "contact_normals", (3,), np.float64, np.zeros((0, 3))).reshape(-1, 3)
        self.margin = float(np.asarray(s.get("contact_margin", 0.0), dtype=np.float64))
        # contacts beyond one per vertex (a vertex in a crease): (v, m1, m2, m3), (1, -b1, ...)
        self.xn = _get(s, "extra_contact_nodes", (4,), np.int64, np.zeros((0, 4), np.int64))
        self.xc = _get(s, "extra_contact_coefficients", (4,), np.float64, np.zeros((0, 4)))
        self.xnrm = _get(s, "extra_contact_normals", (3,), np.float64, np.zeros((0, 3)))
        self.xf = _get(s, "extra_contact_forces", (), np.float64, np.zeros(0)).reshape(-1)
        if "surface" in s:
            self.surface = np.asarray(s["surface"], dtype=bool)
        else:
            self.surface = np.zeros(n, dtype=bool)
            self.surface[self.faces.reshape(-1)] = True
        self.n_objects = max(len(self.k), int(self.obj.max()) + 1 if n else 0)
        for name, a, shape in (
            ("positions", self.x, (n, 3)),
            ("status", self.status, (n,)),
            ("object_index", self.obj, (n,)),
            ("external_input", self.external, (n, 3)),
            ("internal_weights", self.weights, (len(self.edges),)),
            ("correspondence_weights", self.corr_w, (len(self.corr),)),
            ("contact_forces", self.cf, (len(self.cv),)),
            ("contact_normals", self.cn, (len(self.cv), 3)),
            ("extra_contact_coefficients", self.xc, (len(self.xn), 4)),
            ("extra_contact_normals", self.xnrm, (len(self.xn), 3)),
            ("extra_contact_forces", self.xf, (len(self.xn),)),
        ):
            if a.shape != shape:
                raise ValueError(f"state[{name!r}] has shape {a.shape}, expected {shape}")
        if len(self.k) < self.n_objects or len(self.h) < self.n_objects:
            raise ValueError(f"state: k and h need one entry per object ({self.n_objects})")

    # -- derived -------------------------------------------------------------------------------
    def length(self) -> float:
        return mean_edge_length(self.P, self.edges, self.faces)

    def contact_rows(self) -> dict[int, np.ndarray]:
        """``{v: rows of correspondences with v first}``."""
        out: dict[int, list[int]] = {}
        for r, v in enumerate(self.corr[:, 0]):
            out.setdefault(int(v), []).append(r)
        return {v: np.asarray(r, dtype=np.int64) for v, r in out.items()}

    def object_mesh(self, b: int) -> tuple[np.ndarray, np.ndarray]:
        """``(vertex positions, faces in local ids)`` of object ``b``'s deformed surface."""
        f = self.faces[self.face_object == b]
        ids, local = np.unique(f, return_inverse=True)
        return self.x[ids], local.reshape(-1, 3), ids


def mean_edge_length(
    rest_positions: np.ndarray, internal_edges: np.ndarray, faces: np.ndarray | None = None
) -> float:
    """The tolerances' length scale: mean rest length of the surface mesh's edges (the sides of
    the faces), or of the internal edges without faces (1.0 without either)."""
    e = np.asarray(internal_edges, dtype=np.int64).reshape(-1, 2)
    if faces is not None and len(faces):
        f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
        e = np.unique(np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1),
                      axis=0)  # fmt: skip
    if not len(e):
        return 1.0
    p = np.asarray(rest_positions, dtype=np.float64)
    return float(np.linalg.norm(p[e[:, 0]] - p[e[:, 1]], axis=1).mean())


def default_tolerances(state) -> dict[str, float]:
    """``{"length": L, "eps1": 0.01 L, "eps2": 1e-3 * min(k) * L}`` of a state: a run's defaults
    (:class:`dynnet.Scheduler`), so a run that met its own tolerances is judged by the same."""
    s = state if isinstance(state, _S) else _S(state)
    length = s.length()
    return {
        "length": length,
        "eps1": 0.01 * length,
        "eps2": 1e-3 * float(np.min(s.k[: s.n_objects])) * length,
    }


# ------------------------------------------------------------------------------------------------
# 1. fixed nodes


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


# ------------------------------------------------------------------------------------------------
# 2. forces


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


# ------------------------------------------------------------------------------------------------
# 3. Newton's third law


def action_equals_reaction(state, tolerance: float = 0.05) -> CheckResult:
    """Newton's third law across each contact.

    For each pair of objects (a, b) in contact (a vertex of one corresponding to points of the
    other): the sum of the non-contact forces (internal, plus external input) on a's contact
    nodes must equal minus the sum on b's, within ``tolerance`` relative to the larger of the
    two (but to no less than ``n eps2 / tolerance`` for ``n`` contact nodes: each may be off
    balance by ``eps2``). A fixed contact node's support takes an unknown share of its load:
    when the state carries contact forces, such a node counts by ``-(its contact force)`` (the
    load the contact puts through it, what it would hold without the support); without contact
    forces (the paper's transmitted contact) a pair with fixed loaded contact nodes is not
    applicable. A node in two pairs has its load split in proportion to the contact forces (or
    correspondence weights) it gets from each. When the state carries contact forces, each
    contact's corner weights must sum to one (its forces ``+lambda n`` and ``-beta_m lambda n``
    then sum to zero: the state holds ``lambda``, ``n`` and ``beta``, not the forces, so this is
    all that the sum of one contact's forces can test) and ``lambda >= 0``.
    """
    s = _S(state)
    name = "action_equals_reaction"
    eps2 = default_tolerances(s)["eps2"]
    rows = s.contact_rows()
    lam = dict(zip(s.cv.tolist(), s.cf.tolist(), strict=True))
    # share[(a, b)][node]: how much of the node's contact load comes from the pair (a, b): with
    # contact forces lambda (corners beta lambda), else the correspondence weights
    share: dict[tuple[int, int], dict[int, float]] = {}
    for v, r in rows.items():
        a = int(s.obj[v])
        scale = abs(lam[v]) if s.has_contacts and v in lam else 1.0
        for w, beta in zip(s.corr[r, 1].tolist(), s.corr_w[r].tolist(), strict=True):
            b = int(s.obj[w])
            if a == b:
                continue
            key = (min(a, b), max(a, b))
            d = share.setdefault(key, {})
            d[v] = d.get(v, 0.0) + scale * abs(beta)
            d[w] = d.get(w, 0.0) + scale * abs(beta)
    # an extra contact (vertex-face in a crease, or edge-edge): every pair of its nodes across
    # the two objects carries lambda |c_i| |c_j|
    for nodes, coefficients, lam in zip(s.xn.tolist(), s.xc.tolist(), s.xf.tolist(), strict=True):
        a = int(s.obj[nodes[0]])
        mine = [(n, c) for n, c in zip(nodes, coefficients, strict=True) if s.obj[n] == a]
        other = [(n, c) for n, c in zip(nodes, coefficients, strict=True) if s.obj[n] != a]
        for v, cv in mine:
            for w, cw in other:
                b = int(s.obj[w])
                key = (min(a, b), max(a, b))
                d = share.setdefault(key, {})
                d[v] = d.get(v, 0.0) + abs(lam * cv * cw)
                d[w] = d.get(w, 0.0) + abs(lam * cv * cw)
    if not share:
        return CheckResult(name, None, tolerance, True, None, False, "no contact")
    total_share: dict[int, float] = {}
    pairs_of: dict[int, int] = {}
    for d in share.values():
        for node, x in d.items():
            total_share[node] = total_share.get(node, 0.0) + x
            pairs_of[node] = pairs_of.get(node, 0) + 1
    f = forces(s)
    load = f.internal + f.external
    if s.has_contacts:  # a support's reaction is unknown: a fixed node counts by its contact force
        fixed = s.status == 0
        load[fixed] = -f.contact[fixed]
    per_pair = []
    worst_rel, worst_pair, worst_node = -1.0, None, None
    ok = True
    for (a, b), d in sorted(share.items()):
        nodes = np.array(sorted(d))
        frac = np.array([
            1.0 if pairs_of[i] == 1 else
            (d[i] / total_share[i] if total_share[i] > 0 else 1.0 / pairs_of[i])
            for i in nodes
        ])  # fmt: skip
        ia, ib = nodes[s.obj[nodes] == a], nodes[s.obj[nodes] == b]
        fa, fb = frac[s.obj[nodes] == a], frac[s.obj[nodes] == b]
        sa, sb = (fa[:, None] * load[ia]).sum(axis=0), (fb[:, None] * load[ib]).sum(axis=0)
        fixed_a, fixed_b = bool(np.all(s.status[ia] == 0)), bool(np.all(s.status[ib] == 0))
        scale = max(np.linalg.norm(sa), np.linalg.norm(sb))
        mismatch = float(np.linalg.norm(sa + sb))
        # relative to the larger sum, but never to less than what the force tolerance resolves:
        # each contact node may be off balance by eps2, so n eps2 of mismatch is always allowed
        floor = len(nodes) * eps2 / tolerance if tolerance > 0 else 0.0
        rel = mismatch / max(scale, floor, 1e-300)
        # not applicable: a side held by a support (all its contact nodes fixed: one side fixed;
        # some: the support takes an unknown share), or a load below what the force tolerance
        # resolves (each contact node may be off balance by eps2)
        held = bool(np.any(s.status[nodes] == 0)) and not s.has_contacts
        reason = (
            "one side fixed" if (fixed_a or fixed_b) and not s.has_contacts
            else "fixed contact nodes" if held
            else None
        )  # fmt: skip
        applicable = reason is None
        entry = {
            "objects": (a, b), "nodes": (len(ia), len(ib)), "sum_a": sa.tolist(),
            "sum_b": sb.tolist(), "relative": rel, "applicable": applicable,
            "fixed_nodes": (int((s.status[ia] == 0).sum()), int((s.status[ib] == 0).sum())),
            "shared_nodes": int(sum(pairs_of[i] > 1 for i in nodes)),
            "not_applicable": reason,
        }  # fmt: skip
        per_pair.append(entry)
        if not applicable:
            continue
        if not rel <= tolerance:
            ok = False
        if rel > worst_rel or not math.isfinite(rel):
            worst_rel, worst_pair = rel, entry
            # the node of the larger side with the largest load, as a place to look
            side = ia if np.linalg.norm(sa) >= np.linalg.norm(sb) else ib
            worst_node = int(side[np.argmax(np.linalg.norm(load[side], axis=1))])
    # each contact's forces sum to zero: lambda n (1 - sum of its corner weights), i.e. the
    # weights sum to one (the forces are not in the state, only lambda, n and beta)
    contact_residual, contact_worst, negative = 0.0, None, []
    if len(s.cv):
        lam_scale = max(float(np.max(np.abs(s.cf))), eps2)
        for v, lam, nrm in zip(s.cv, s.cf, s.cn, strict=True):
            r = rows.get(int(v), np.zeros(0, np.int64))
            total = lam * nrm * (1.0 - s.corr_w[r].sum())
            res = float(np.linalg.norm(total))
            if res > contact_residual or not math.isfinite(res):
                contact_residual, contact_worst = res, int(v)
            if not lam >= 0:
                negative.append(int(v))
        contact_ok = contact_residual <= 1e-9 * lam_scale and not negative
        ok = ok and contact_ok
    else:
        contact_ok = True
    applicable = worst_pair is not None or len(s.cv) > 0
    parts = []
    if worst_pair is not None:
        a, b = worst_pair["objects"]
        parts.append(
            f"objects {a}/{b}: |S_a + S_b| / max = {worst_rel:.3g} (|S_a| = "
            f"{np.linalg.norm(worst_pair['sum_a']):.4g}, |S_b| = "
            f"{np.linalg.norm(worst_pair['sum_b']):.4g}, {sum(worst_pair['nodes'])} contact nodes)"
        )
    skipped = [p for p in per_pair if not p["applicable"]]
    if skipped:
        parts.append("n/a: " + ", ".join(
            f"objects {p['objects'][0]}/{p['objects'][1]} ({p['not_applicable']})" for p in skipped
        ))  # fmt: skip
    if len(s.cv):
        parts.append(
            f"contact force sums: max {contact_residual:.3g}"
            + (
                f" at vertex {contact_worst}"
                if not contact_ok and contact_worst is not None
                else ""
            )
            + (f"; lambda < 0 at vertices {negative[:5]}" if negative else "")
        )
    worst = worst_node
    if not contact_ok:
        worst = negative[0] if negative else contact_worst
    value = worst_rel if worst_pair is not None else None
    return CheckResult(
        name, value, tolerance, ok, worst, applicable, "; ".join(parts),
        {"pairs": per_pair, "contact_residual": contact_residual, "negative_forces": negative},
    )  # fmt: skip


def assert_action_equals_reaction(state, tolerance: float = 0.05) -> CheckResult:
    return action_equals_reaction(state, tolerance).raise_if_failed()


def contacts_closed(state, tolerance: float | None = None) -> CheckResult:
    """Contact forces only where the bodies touch: for every contact vertex with ``lambda > 0``,
    the gap ``n . (x_v - sum beta_m x_m)`` recomputed from the positions is within
    ``tolerance`` of the gap the run holds contacts at (``contact_margin`` of the state: the
    option ``margin`` times the mean edge length; 0 when absent; default tolerance ``0.01 L``); a
    larger gap there means a force pushing bodies apart that no longer touch. Not applicable
    without contact forces.
    """
    s = _S(state)
    name = "contacts_closed"
    if tolerance is None:
        tolerance = default_tolerances(s)["eps1"]
    if not len(s.cv):
        return CheckResult(name, None, tolerance, True, None, False, "no contact forces in state")
    rows = s.contact_rows()
    gaps = np.zeros(len(s.cv))
    for c, (v, nrm) in enumerate(zip(s.cv, s.cn, strict=True)):
        r = rows.get(int(v), np.zeros(0, np.int64))
        point = (s.corr_w[r, None] * s.x[s.corr[r, 1]]).sum(axis=0)
        gaps[c] = float(nrm @ (s.x[v] - point))
    active = s.cf > 0
    if not active.any():
        return CheckResult(name, 0.0, tolerance, True, None, True,
                           f"{len(s.cv)} contacts, none carries a force",
                           {"gaps": gaps, "active": 0})  # fmt: skip
    open_gap = np.where(active, np.abs(gaps - s.margin), -1.0)
    c = int(np.argmax(open_gap))
    value = float(open_gap[c])
    ok = value <= tolerance
    target = f"gap - margin {s.margin:.3g}" if s.margin else "gap"
    msg = (
        f"{int(active.sum())} of {len(s.cv)} contacts carry force; max |{target}| there "
        f"{value:.3g} at vertex {int(s.cv[c])} (lambda = {s.cf[c]:.4g})"
    )
    return CheckResult(name, value, tolerance, ok, int(s.cv[c]), True, msg,
                       {"gaps": gaps, "active": int(active.sum())})  # fmt: skip


def assert_contacts_closed(state, tolerance: float | None = None) -> CheckResult:
    return contacts_closed(state, tolerance).raise_if_failed()


# ------------------------------------------------------------------------------------------------
# geometry kernels (numpy, exact up to rounding)


def winding_numbers(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """The generalized winding number of each point w.r.t. a triangle mesh (solid angles).

    ``sum over triangles of Omega / (4 pi)`` with Van Oosterom and Strackee's formula
    ``tan(Omega / 2) = det[a b c] / (|a||b||c| + (a.b)|c| + (b.c)|a| + (c.a)|b|)``. For a closed
    outward-oriented mesh: 1 inside, 0 outside, 1/2 on the surface.

    >>> import trimesh
    >>> box = trimesh.creation.box()
    >>> winding_numbers(np.array([[0, 0, 0], [2.0, 0, 0]]), box.vertices, box.faces).round(12)
    array([1., 0.])
    """
    q = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    V = np.asarray(vertices, dtype=np.float64)
    F = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    out = np.zeros(len(q))
    if not len(F) or not len(q):
        return out
    A, B, C = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    step = max(1, _BLOCK // len(F))
    for s0 in range(0, len(q), step):
        p = q[s0 : s0 + step, None, :]
        a, b, c = A[None] - p, B[None] - p, C[None] - p
        la, lb, lc = (np.sqrt(np.einsum("qfi,qfi->qf", u, u)) for u in (a, b, c))
        det = np.einsum("qfi,qfi->qf", a, np.cross(b, c))
        den = (
            la * lb * lc
            + np.einsum("qfi,qfi->qf", a, b) * lc
            + np.einsum("qfi,qfi->qf", b, c) * la
            + np.einsum("qfi,qfi->qf", c, a) * lb
        )
        out[s0 : s0 + step] = np.arctan2(det, den).sum(axis=1) / (2.0 * np.pi)
    return out


def _closest_on_triangles(p, a, b, c):
    """Closest points on triangles (a, b, c) to points p, (..., 3) broadcast (Ericson 5.1.5)."""
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = np.einsum("...i,...i", ab, ap), np.einsum("...i,...i", ac, ap)
    bp = p - b
    d3, d4 = np.einsum("...i,...i", ab, bp), np.einsum("...i,...i", ac, bp)
    cp = p - c
    d5, d6 = np.einsum("...i,...i", ab, cp), np.einsum("...i,...i", ac, cp)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = va + vb + vc
        v_in = vb / denom
        w_in = vc / denom
        t_ab = d1 / (d1 - d3)
        t_ac = d2 / (d2 - d6)
        t_bc = (d4 - d3) / ((d4 - d3) + (d5 - d6))
    shape = np.broadcast_shapes(p.shape, a.shape)
    out = a + v_in[..., None] * ab + w_in[..., None] * ac
    out = np.broadcast_to(out, shape).copy()

    def put(mask, value):
        nonlocal out
        if np.any(mask):
            out = np.where(mask[..., None], np.broadcast_to(value, shape), out)

    # the regions, from the last applied (lowest priority) to the first (highest)
    put((va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0), b + t_bc[..., None] * (c - b))
    put((vb <= 0) & (d2 >= 0) & (d6 <= 0), a + t_ac[..., None] * ac)
    put((vc <= 0) & (d1 >= 0) & (d3 <= 0), a + t_ab[..., None] * ab)
    put((d6 >= 0) & (d5 <= d6), np.broadcast_to(c, shape))
    put((d3 >= 0) & (d4 <= d3), np.broadcast_to(b, shape))
    put((d1 <= 0) & (d2 <= 0), np.broadcast_to(a, shape))
    # degenerate triangles (denominator 0 inside): fall back to the nearest corner
    bad = ~np.isfinite(out).all(axis=-1)
    if np.any(bad):
        corners = np.stack(np.broadcast_arrays(a, b, c), axis=-2)
        dd = np.linalg.norm(corners - p[..., None, :], axis=-1)
        pick = np.take_along_axis(corners, dd.argmin(-1)[..., None, None], axis=-2)[..., 0, :]
        out = np.where(bad[..., None], pick, out)
    return out


def point_mesh_distance(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray):
    """Exact unsigned distance from each point to a triangle mesh (all pairs, in blocks).

    Returns ``(distance (q,), closest face (q,), closest point (q, 3))``.

    >>> import trimesh
    >>> box = trimesh.creation.box()
    >>> d, f, x = point_mesh_distance(np.array([[0.0, 0, 0.1], [2.0, 2.0, 0]]), box.vertices,
    ...                               box.faces)
    >>> d.round(6).tolist(), f.shape
    ([0.4, 2.12132], (2,))
    """
    q = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    V = np.asarray(vertices, dtype=np.float64)
    F = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    dist = np.full(len(q), np.inf)
    face = np.full(len(q), -1, dtype=np.int64)
    closest = np.full((len(q), 3), np.nan)
    if not len(F) or not len(q):
        return dist, face, closest
    A, B, C = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    step = max(1, _BLOCK // (4 * len(F)))
    for s0 in range(0, len(q), step):
        p = q[s0 : s0 + step, None, :]
        x = _closest_on_triangles(p, A[None], B[None], C[None])
        d = np.linalg.norm(x - p, axis=-1)
        j = d.argmin(axis=1)
        r = np.arange(len(j))
        dist[s0 : s0 + step] = d[r, j]
        face[s0 : s0 + step] = j
        closest[s0 : s0 + step] = x[r, j]
    return dist, face, closest


def _orient(a, b, c, d):
    """Six times the signed volume of tetrahedron (a, b, c, d)."""
    return np.einsum("...i,...i", np.cross(b - a, c - a), d - a)


def segments_cross_triangles(p0, p1, a, b, c) -> np.ndarray:
    """Whether segments (p0, p1) properly cross triangles (a, b, c), pairwise (all (n, 3)).

    Proper crossings only: the segment's ends strictly on opposite sides of the triangle's plane
    and the crossing point strictly inside the triangle; touching, coplanar or degenerate cases
    (within rounding of the pairs' extent, measured about their bounding box's centre, so a
    translation of the whole scene changes nothing) are not counted.
    """
    points = [np.asarray(q, dtype=np.float64).reshape(-1, 3) for q in (p0, p1, a, b, c)]
    every = np.concatenate(points)
    if not len(every):
        return np.zeros(0, dtype=bool)
    # work about the bounding box's centre, so the tolerance follows the extent, not the position
    centre = 0.5 * (every.min(axis=0) + every.max(axis=0))
    p0, p1, a, b, c = (q - centre for q in points)
    scale = max(1e-300, float(np.max(np.abs(every - centre))))
    tol = 1e-12 * scale**3
    s0, s1 = _orient(a, b, c, p0), _orient(a, b, c, p1)
    sides = ((s0 > tol) & (s1 < -tol)) | ((s0 < -tol) & (s1 > tol))
    u = _orient(p0, p1, a, b)
    v = _orient(p0, p1, b, c)
    w = _orient(p0, p1, c, a)
    inside = ((u > tol) & (v > tol) & (w > tol)) | ((u < -tol) & (v < -tol) & (w < -tol))
    return sides & inside


def _surface_edges(faces: np.ndarray) -> np.ndarray:
    e = np.sort(np.vstack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    return np.unique(e, axis=0) if len(e) else e.reshape(0, 2)


def _bbox_overlap(lo1, hi1, lo2, hi2, pad=0.0):
    return bool(np.all(lo1 - pad <= hi2) and np.all(lo2 - pad <= hi1))


# ------------------------------------------------------------------------------------------------
# 4. no vertex inside


def no_vertex_inside(state, tolerance: float | None = None) -> CheckResult:
    """No surface vertex deeper than ``tolerance`` inside another object's deformed surface.

    Each surface vertex of each object is tested against every other object's surface (with the
    final positions) by the generalized winding number (inside when > 1/2); the depth of an
    inside vertex is its exact distance to that surface. ``tolerance`` defaults to
    ``0.01 L`` (``L`` the mean surface edge rest length). Reports the deepest vertex.
    """
    s = _S(state)
    name = "no_vertex_inside"
    if tolerance is None:
        tolerance = default_tolerances(s)["eps1"]
    objects = sorted(set(s.face_object.tolist()))
    if len(objects) < 2:
        return CheckResult(name, 0.0, tolerance, True, None, False, "fewer than two surfaces")
    broken = np.flatnonzero(s.surface & ~np.isfinite(s.x).all(axis=1))
    if len(broken):
        return CheckResult(name, math.inf, tolerance, False, int(broken[0]), True,
                           f"{len(broken)} surface vertices have non-finite positions, e.g. "
                           f"node {int(broken[0])}", {"non_finite": broken.tolist()})  # fmt: skip
    length = s.length()
    deepest, worst, worst_pair = 0.0, None, None
    inside_total, per_pair = 0, {}
    for b in objects:
        V, F, _ = s.object_mesh(b)
        lo, hi = V.min(axis=0), V.max(axis=0)
        pad = 1e-9 * max(1.0, float(np.abs(V).max()))
        for a in objects:
            if a == b:
                continue
            cand = np.flatnonzero(s.surface & (s.obj == a))
            pts = s.x[cand]
            near = np.all((pts >= lo - pad) & (pts <= hi + pad), axis=1)
            cand, pts = cand[near], pts[near]
            if not len(cand):
                per_pair[(a, b)] = {"inside": 0, "deepest": 0.0}
                continue
            w = winding_numbers(pts, V, F)
            ins = w > 0.5
            cand, pts = cand[ins], pts[ins]
            depth = point_mesh_distance(pts, V, F)[0] if len(cand) else np.zeros(0)
            per_pair[(a, b)] = {
                "inside": int(len(cand)),
                "deepest": float(depth.max()) if len(depth) else 0.0,
                "beyond_tolerance": int((depth > tolerance).sum()),
            }
            inside_total += len(cand)
            if len(depth) and depth.max() > deepest:
                j = int(depth.argmax())
                deepest, worst, worst_pair = float(depth[j]), int(cand[j]), (a, b)
    beyond = sum(p.get("beyond_tolerance", 0) for p in per_pair.values())
    ok = deepest <= tolerance
    if worst is None:
        msg = "no surface vertex inside another object"
    else:
        msg = (
            f"{inside_total} vertices inside (w > 1/2), {beyond} deeper than the tolerance; "
            f"deepest: node {worst} of object {worst_pair[0]} inside object {worst_pair[1]}, "
            f"depth {deepest:.4g} ({deepest / length:.3g} L)"
        )
    return CheckResult(name, deepest, tolerance, ok, worst, True, msg,
                       {"inside": inside_total, "pairs": per_pair})  # fmt: skip


def assert_no_vertex_inside(state, tolerance: float | None = None) -> CheckResult:
    return no_vertex_inside(state, tolerance).raise_if_failed()


# ------------------------------------------------------------------------------------------------
# 5. surface crossings


def _edge_triangle_crossings(Ve, E, Vt, T):
    """Pairs (edge row, triangle row) of proper crossings; broad phase by a KD-tree."""
    from scipy.spatial import cKDTree

    if not len(E) or not len(T):
        return np.zeros((0, 2), dtype=np.int64)
    p0, p1 = Ve[E[:, 0]], Ve[E[:, 1]]
    a, b, c = Vt[T[:, 0]], Vt[T[:, 1]], Vt[T[:, 2]]
    mid = 0.5 * (p0 + p1)
    cen = (a + b + c) / 3.0
    r_e = 0.5 * np.linalg.norm(p1 - p0, axis=1).max()
    r_t = max(np.linalg.norm(u - cen, axis=1).max() for u in (a, b, c))
    lists = cKDTree(mid).query_ball_tree(cKDTree(cen), r_e + r_t + 1e-12)
    counts = np.fromiter((len(x) for x in lists), dtype=np.int64, count=len(lists))
    if not counts.sum():
        return np.zeros((0, 2), dtype=np.int64)
    ei = np.repeat(np.arange(len(E)), counts)
    ti = np.fromiter((j for x in lists for j in x), dtype=np.int64, count=int(counts.sum()))
    hit = segments_cross_triangles(p0[ei], p1[ei], a[ti], b[ti], c[ti])
    return np.stack([ei[hit], ti[hit]], axis=1)


def _intersection_volumes(s: _S, objects) -> dict | None:
    try:
        import manifold3d
    except ImportError:
        return None
    solids = {}
    for b in objects:
        V, F, _ = s.object_mesh(b)
        try:
            mesh = manifold3d.Mesh64(
                vert_properties=np.ascontiguousarray(V, dtype=np.float64),
                tri_verts=np.ascontiguousarray(F, dtype=np.uint64),
            )
        except (AttributeError, TypeError):
            mesh = manifold3d.Mesh(
                vert_properties=np.ascontiguousarray(V, dtype=np.float32),
                tri_verts=np.ascontiguousarray(F, dtype=np.uint32),
            )
        m = manifold3d.Manifold(mesh)
        solids[b] = m if m.status() == manifold3d.Error.NoError else str(m.status())
    out = {}
    for i, a in enumerate(objects):
        for b in objects[i + 1 :]:
            ma, mb = solids[a], solids[b]
            if isinstance(ma, str) or isinstance(mb, str):
                out[(a, b)] = None
                continue
            out[(a, b)] = float((ma ^ mb).volume())
    return {"volumes": out, "solid_volumes": {
        b: (None if isinstance(m, str) else float(m.volume())) for b, m in solids.items()},
        "errors": {b: m for b, m in solids.items() if isinstance(m, str)}}  # fmt: skip


def surface_crossings(
    state, max_crossings: int | None = None, max_volume: float | None = None, examples: int = 5
) -> CheckResult:
    """Edges of one object's surface crossing another object's triangles, and the intersection
    volume of the deformed solids.

    Counts proper edge-triangle crossings between different objects (both ways: A's edges
    through B's triangles and B's edges through A's), with a few examples, and, when manifold3d
    is importable, the volume of the pairwise intersections of the deformed solids
    (``details["volume"]``; None when manifold3d is missing or a deformed surface is not a valid
    solid). Vertex-based contact can leave edges through faces even when no vertex is inside;
    this reports it. Informational (``ok`` True) unless ``max_crossings`` or ``max_volume`` is
    given.
    """
    s = _S(state)
    name = "surface_crossings"
    objects = sorted(set(s.face_object.tolist()))
    meshes = {b: s.object_mesh(b) for b in objects}
    total, found, per_pair = 0, [], {}
    for i, a in enumerate(objects):
        for b in objects[i + 1 :]:
            Va, Fa, ida = meshes[a]
            Vb, Fb, idb = meshes[b]
            if not _bbox_overlap(Va.min(0), Va.max(0), Vb.min(0), Vb.max(0)):
                per_pair[(a, b)] = 0
                continue
            n_pair = 0
            for (Ve, Fe, ide), (Vt, Ft, _), ta in (
                (meshes[a], meshes[b], b),
                (meshes[b], meshes[a], a),
            ):
                E = _surface_edges(Fe)
                hits = _edge_triangle_crossings(Ve, E, Vt, Ft)
                n_pair += len(hits)
                face_ids = np.flatnonzero(s.face_object == ta)
                for e, t in hits[: max(0, examples - len(found))]:
                    found.append({
                        "edge": (int(ide[E[e, 0]]), int(ide[E[e, 1]])),
                        "face": int(face_ids[t]), "face_object": int(ta),
                    })  # fmt: skip
            per_pair[(a, b)] = n_pair
            total += n_pair
    vol = _intersection_volumes(s, objects) if len(objects) >= 2 else None
    volume = None
    if vol is not None:
        vs = list(vol["volumes"].values())
        volume = None if any(v is None for v in vs) else float(sum(vs))
    ok = True
    if max_crossings is not None and total > max_crossings:
        ok = False
    if max_volume is not None and volume is not None and volume > max_volume:
        ok = False
    tolerance = max_crossings if max_crossings is not None else None
    length = s.length()
    vol_txt = (
        "intersection volume n/a (manifold3d missing)"
        if vol is None
        else "intersection volume n/a (not a valid solid)"
        if volume is None
        else f"intersection volume {volume:.4g} ({volume / length**3:.3g} L^3)"
    )
    ex = "; e.g. " + ", ".join(
        f"edge {x['edge']} through face {x['face']} (object {x['face_object']})" for x in found[:2]
    ) if found else ""  # fmt: skip
    msg = f"{total} edge-triangle crossings{ex}; {vol_txt}"
    worst = found[0]["edge"][0] if found else None
    return CheckResult(
        name, total, tolerance, ok, worst, len(objects) >= 2, msg,
        {"crossings": total, "pairs": per_pair, "examples": found, "volume": volume,
         "volumes": None if vol is None else vol["volumes"],
         "solid_volumes": None if vol is None else vol["solid_volumes"]},
    )  # fmt: skip


def assert_no_surface_crossings(state, max_crossings: int = 0, max_volume: float | None = None):
    return surface_crossings(state, max_crossings, max_volume).raise_if_failed()


# ------------------------------------------------------------------------------------------------
# 6. all


def check_all(
    state,
    eps1: float | None = None,
    eps2: float | None = None,
    *,
    tolerance: float = 0.05,
    over: str = "mobile",
    max_crossings: int | None = None,
    max_volume: float | None = None,
) -> Report:
    """Run every check on a state (a mapping of arrays, a path, a Results or a RunResult).

    ``eps1`` (penetration depth, default ``0.01 L``; also the contact-gap tolerance) and
    ``eps2`` (force, default ``1e-3 min(k) L``), ``L`` the mean surface edge rest length;
    ``tolerance`` is action = reaction's relative one. Surface crossings are reported, and
    checked only against ``max_crossings`` / ``max_volume`` when given.
    """
    arrays = _state(state)
    tol = default_tolerances(arrays)
    eps1 = tol["eps1"] if eps1 is None else float(eps1)
    eps2 = tol["eps2"] if eps2 is None else float(eps2)
    results = (
        fixed_nodes_unmoved(arrays),
        free_nodes_balanced(arrays, eps2, over),
        action_equals_reaction(arrays, tolerance),
        contacts_closed(arrays, eps1),
        no_vertex_inside(arrays, eps1),
        surface_crossings(arrays, max_crossings, max_volume),
    )
    return Report(results, tol["length"], eps1, eps2)


def assert_all(state, eps1: float | None = None, eps2: float | None = None, **kwargs) -> Report:
    """:func:`check_all`, raising ``AssertionError`` with the table when a check fails."""
    report = check_all(state, eps1, eps2, **kwargs)
    if not report.ok:
        raise AssertionError("\n" + str(report))
    return report


# ------------------------------------------------------------------------------------------------
# hand-made states


def two_node_spring(
    k: float = 1.0, h: float = 0.0, stretch=(0.1, 0.0, 0.0), weight: float = 1.0
) -> dict[str, np.ndarray]:
    """A 2-node state: node 0 fixed at the origin, node 1 (mobile) at (1, 0, 0) + ``stretch``,
    one internal edge of factor ``weight``; the force on node 1 is ``-weight K stretch``."""
    P = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    x = P.copy()
    x[1] += np.asarray(stretch, dtype=np.float64)
    return {
        "rest_positions": P,
        "positions": x,
        "status": np.array([0, 1]),
        "object_index": np.array([0, 0]),
        "k": np.array([float(k)]),
        "h": np.array([float(h)]),
        "internal_edges": np.array([[0, 1]]),
        "internal_weights": np.array([float(weight)]),
        "correspondences": np.zeros((0, 2), dtype=np.int64),
        "correspondence_weights": np.zeros(0),
        "faces": np.zeros((0, 3), dtype=np.int64),
        "face_object": np.zeros(0, dtype=np.int64),
        "external_input": np.zeros((2, 3)),
    }
