"""The state the checks read, from ``state.npz`` (docs/results-format.md) or a run in
memory, its arrays under the names of the file, the tolerances of section 2.12
(``eps1``, ``eps2`` from the mean surface edge) and a hand-made two-node state."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from dynnet.files.run_files import state_arrays

__all__ = [
    "load_state",
    "state_from_run",
    "mean_edge_length",
    "default_tolerances",
    "two_node_spring",
]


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
