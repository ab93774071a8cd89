"""Section 2.2: the external collision detector and what it returns.

``Cv(A) = CollisionDetection(A)``: given the current positions of all vertices, a detector returns,
for every penetrating vertex, its corresponding vertices in the other object(s). dynnet stores that
answer as :class:`Correspondences` (compressed rows, one row per penetrating vertex) and checks it
against the network's :class:`Topology` before using it.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from dynnet.errors import DetectorError, InputError, InputTypeError, require


@dataclass(frozen=True, eq=False)
class Topology:
    """What a detector may know about the network besides the positions.

    Attributes
    ----------
    object_index : (n,) int
        The object each node belongs to, ``0 .. n_objects - 1``.
    faces : (f, 3) int or None
        Surface triangles in node ids (outward-facing, counter-clockwise); None when unknown.
    face_object : (f,) int or None
        The object of each face.
    surface : (n,) bool
        Nodes on a surface. Only these penetrate or correspond; interior points never do. With no
        faces every node counts as surface.
    """

    object_index: np.ndarray
    faces: np.ndarray | None
    face_object: np.ndarray | None
    surface: np.ndarray

    @property
    def n_nodes(self) -> int:
        return int(self.object_index.shape[0])

    @property
    def n_objects(self) -> int:
        return int(self.object_index.max()) + 1

    def check_positions(self, positions) -> np.ndarray:
        """``positions`` as an ``(n_nodes, 3)`` finite float array, else an InputError."""
        try:
            positions = np.asarray(positions, dtype=float)
        except (TypeError, ValueError) as error:
            raise InputError(f"positions: cannot be read as a float array ({error})") from None
        require(positions.shape == (self.n_nodes, 3), "positions", positions.shape,
                f"positions must be ({self.n_nodes}, 3): one row per node")  # fmt: skip
        require(bool(np.isfinite(positions).all()), "positions", "non-finite", "must be finite")
        return positions

    def object_faces(self, obj: int) -> np.ndarray:
        """The ``(f, 3)`` faces of object ``obj``; raises when the network has no faces."""
        if self.faces is None or self.face_object is None:
            raise DetectorError(
                "faces = None: this detector needs each object's surface triangles; build the "
                "network with faces=... (from_arrays) or from meshes"
            )
        return self.faces[self.face_object == obj]


@dataclass(frozen=True, eq=False)
class Correspondences:
    """``Cv`` for every vertex, as compressed rows (section 2.2).

    Row ``r`` says that node ``vertices[r]`` penetrates and corresponds to the nodes
    ``targets[offsets[r]:offsets[r+1]]`` with the weights ``weights[offsets[r]:offsets[r+1]]``
    (they sum to 1; the paper's mean gives ``1 / #chi2`` each). Vertices absent from ``vertices``
    have an empty ``Cv``.

    Detectors that correspond to a point of the other surface (the converging mode) also give,
    per row, the hit triangle ``faces`` (index into the topology's faces), its unit outward
    ``normals`` and the signed ``gaps`` ``n . (x_v - sum_m w_m x_m)`` (negative = penetrating);
    the targets are then that triangle's three vertices with barycentric weights.

    Examples
    --------
    >>> c = Correspondences.from_mapping({3: [0, 1], 0: [3]})
    >>> c.as_mapping()
    {0: frozenset({3}), 3: frozenset({0, 1})}
    >>> c.weights
    array([1. , 0.5, 0.5])
    """

    vertices: np.ndarray
    offsets: np.ndarray
    targets: np.ndarray
    weights: np.ndarray
    faces: np.ndarray | None = None
    normals: np.ndarray | None = None
    gaps: np.ndarray | None = None

    @classmethod
    def on_triangles(
        cls,
        vertices: np.ndarray,
        triangles: np.ndarray,
        barycentric: np.ndarray,
        faces: np.ndarray,
        normals: np.ndarray,
        gaps: np.ndarray,
    ) -> Correspondences:
        """Rows that correspond to points on triangles: vertex ``vertices[r]`` to the point
        ``sum_j barycentric[r, j] x(triangles[r, j])`` of face ``faces[r]``.

        ``triangles`` ``(c, 3)`` node ids, ``barycentric`` ``(c, 3)``, ``normals`` ``(c, 3)``,
        ``gaps`` ``(c,)``; rows are sorted by vertex.
        """
        vertices = np.asarray(vertices, dtype=np.int64)
        order = np.argsort(vertices, kind="stable")
        c = len(vertices)
        return cls(
            vertices[order],
            np.arange(0, 3 * c + 1, 3, dtype=np.int64),
            np.asarray(triangles, dtype=np.int64)[order].reshape(-1),
            np.asarray(barycentric, dtype=float)[order].reshape(-1),
            np.asarray(faces, dtype=np.int64)[order],
            np.asarray(normals, dtype=float)[order].reshape(c, 3),
            np.asarray(gaps, dtype=float)[order].reshape(c),
        )

    @property
    def on_surface(self) -> bool:
        """True when rows carry triangles, normals and gaps (surface-point correspondences)."""
        return self.normals is not None

    @classmethod
    def empty(cls) -> Correspondences:
        """No vertex penetrates."""
        return cls.from_mapping({})

    @classmethod
    def from_mapping(cls, mapping: Mapping[int, Iterable[int]]) -> Correspondences:
        """Rows from ``{vertex: corresponding vertices}``, weights ``1/#chi2`` (the paper's mean).

        Vertices with no corresponding vertex are dropped (their ``Cv`` is empty).
        """
        rows = []
        for vertex, targets in mapping.items():
            unique = sorted({_as_node_id(t, f"Cv({vertex!r})") for t in targets})
            if unique:
                rows.append((_as_node_id(vertex, "a Cv key"), unique))
        rows.sort()
        vertices = np.array([v for v, _ in rows], dtype=np.int64)
        counts = np.array([len(t) for _, t in rows], dtype=np.int64)
        offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        targets = np.array([t for _, ts in rows for t in ts], dtype=np.int64)
        weights = np.repeat(1.0 / np.maximum(counts, 1), counts)
        return cls(vertices, offsets, targets, weights)

    @classmethod
    def from_rows(
        cls,
        vertices: np.ndarray,
        targets: list[np.ndarray],
        weights: list[np.ndarray] | None = None,
    ) -> Correspondences:
        """Rows from per-vertex target arrays (and weights; default equal), sorted by vertex."""
        order = np.argsort(np.asarray(vertices, dtype=np.int64), kind="stable")
        vertices = np.asarray(vertices, dtype=np.int64)[order]
        targets = [np.asarray(targets[i], dtype=np.int64) for i in order]
        if weights is None:
            weights = [np.full(len(t), 1.0 / max(len(t), 1)) for t in targets]
        else:
            weights = [np.asarray(weights[i], dtype=float) for i in order]
        counts = np.array([len(t) for t in targets], dtype=np.int64)
        keep = counts > 0
        vertices, counts = vertices[keep], counts[keep]
        targets = [t for t, k in zip(targets, keep, strict=True) if k]
        weights = [w for w, k in zip(weights, keep, strict=True) if k]
        offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        flat_t = np.concatenate(targets) if targets else np.zeros(0, dtype=np.int64)
        flat_w = np.concatenate(weights) if weights else np.zeros(0)
        return cls(vertices, offsets, flat_t, flat_w)

    def __len__(self) -> int:
        return int(self.vertices.shape[0])

    @property
    def counts(self) -> np.ndarray:
        """``#chi2`` of each row's vertex."""
        return np.diff(self.offsets)

    @property
    def rows(self) -> np.ndarray:
        """The row (index into ``vertices``) of each entry of ``targets``."""
        return np.repeat(np.arange(len(self)), self.counts)

    def pairs(self) -> np.ndarray:
        """``(c, 2)`` pairs ``(v, w)`` with ``w`` in ``Cv(v)``, sorted."""
        return np.stack([self.vertices[self.rows], self.targets], axis=1)

    def as_mapping(self) -> dict[int, frozenset[int]]:
        """``{vertex: frozenset of corresponding vertices}`` for the penetrating vertices."""
        return {
            int(v): frozenset(int(t) for t in self.targets[a:b])
            for v, a, b in zip(self.vertices, self.offsets[:-1], self.offsets[1:], strict=True)
        }

    def padded(self) -> tuple[np.ndarray, np.ndarray]:
        """``(c, m)`` targets and weights, padded with weight 0 to the longest row.

        Padding entries point at the row's own vertex with weight 0, so weighted sums over a
        row are those of the unpadded row.
        """
        width = int(self.counts.max()) if len(self) else 1
        if self.targets.shape[0] == width * len(self):  # every row as long: nothing to pad
            return self.targets.reshape(-1, width), self.weights.reshape(-1, width)
        targets = np.repeat(self.vertices[:, None], width, axis=1)
        weights = np.zeros((len(self), width))
        column = np.arange(self.targets.shape[0]) - self.offsets[self.rows]
        targets[self.rows, column] = self.targets
        weights[self.rows, column] = self.weights
        return targets, weights

    def validate(self, topology: Topology) -> None:
        """Raise :class:`DetectorError` unless this is a valid ``Cv`` for ``topology``.

        Rules: node ids in range; one row per vertex; every target in another object than its
        vertex; only surface nodes penetrate or correspond; finite weights summing to 1.
        """
        n = topology.n_nodes
        for name, ids in (("vertex", self.vertices), ("target", self.targets)):
            bad = (ids < 0) | (ids >= n)
            if bad.any():
                raise DetectorError(
                    f"{name} id {int(ids[bad][0])} is not a node (the network has {n} nodes)"
                )
        if np.any(np.diff(self.vertices) <= 0):
            raise DetectorError("Cv lists a vertex twice or out of order; one row per vertex")
        rows = self.rows
        same = topology.object_index[self.vertices[rows]] == topology.object_index[self.targets]
        if same.any():
            i = int(np.flatnonzero(same)[0])
            raise DetectorError(
                f"Cv({int(self.vertices[rows[i]])}) contains {int(self.targets[i])} of the same "
                "object; corresponding vertices lie in the other object(s) (section 2.2)"
            )
        for name, ids in (("vertex", self.vertices), ("target", self.targets)):
            interior = ~topology.surface[ids]
            if interior.any():
                raise DetectorError(
                    f"{name} {int(ids[interior][0])} is an interior point; only surface vertices "
                    "penetrate or correspond"
                )
        if self.on_surface:
            c = len(self)
            if (
                self.gaps is None
                or self.faces is None
                or self.normals.shape != (c, 3)
                or self.gaps.shape != (c,)
                or self.faces.shape != (c,)
                or np.any(self.counts != 3)
            ):
                raise DetectorError(
                    "surface correspondences need, per row, 3 targets, a face, a (3,) normal "
                    "and a gap"
                )
            if not (np.isfinite(self.normals).all() and np.isfinite(self.gaps).all()):
                raise DetectorError("contact normals and gaps must be finite")
        if not np.all(np.isfinite(self.weights)) or np.any(self.weights < -1e-12):
            raise DetectorError("correspondence weights must be finite and >= 0")
        sums = np.add.reduceat(self.weights, self.offsets[:-1]) if len(self) else np.zeros(0)
        if not np.allclose(sums, 1.0, rtol=0, atol=1e-9):
            raise DetectorError("the weights of each vertex's correspondences must sum to 1")


def _as_node_id(value: object, where: str) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise DetectorError(f"{where}: {value!r} is not a node id (an int)")
    return int(value)


@runtime_checkable
class Detector(Protocol):
    """The paper's ``CollisionDetection()`` (section 2.2) as a callable.

    ``detector(positions, topology)`` takes the current positions ``(n, 3)`` of all nodes and the
    network's :class:`Topology` and returns the :class:`Correspondences` of that configuration.
    """

    def __call__(self, positions: np.ndarray, topology: Topology) -> Correspondences: ...


class FunctionDetector:
    """Wrap a user's ``Cv`` function ``positions (n, 3) -> {vertex: corresponding vertices}``.

    The function may also return :class:`Correspondences`. Its answer is validated every call.

    >>> import numpy as np
    >>> det = FunctionDetector(lambda x: {0: [1]} if x[0, 0] > x[1, 0] else {})
    >>> topo = Topology(np.array([0, 1]), None, None, np.array([True, True]))
    >>> det(np.array([[1.0, 0, 0], [0.0, 0, 0]]), topo).as_mapping()
    {0: frozenset({1})}
    """

    def __init__(self, function: Callable[[np.ndarray], Mapping[int, Iterable[int]]]):
        if not callable(function):
            raise InputTypeError(f"function = {function!r}: a detector must be callable")
        self.function = function

    def __call__(self, positions: np.ndarray, topology: Topology) -> Correspondences:
        answer = self.function(positions)
        if isinstance(answer, Correspondences):
            result = answer
        elif isinstance(answer, Mapping):
            result = Correspondences.from_mapping(answer)
        else:
            raise DetectorError(
                f"the detector function returned {type(answer).__name__}; it must return a "
                "mapping {vertex: corresponding vertices} or Correspondences"
            )
        result.validate(topology)
        return result

    def __repr__(self) -> str:
        return f"FunctionDetector({getattr(self.function, '__name__', self.function)!r})"
