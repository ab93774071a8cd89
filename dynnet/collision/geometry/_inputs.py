"""Checks of the kernels' array arguments, and the compaction of a mesh to the vertices its
faces use."""

from __future__ import annotations

import numpy as np

from dynnet.errors import require

_CHUNK_PAIRS = 1 << 18  # point-triangle pairs evaluated at once: bounds memory to a few MB


def _points(value, name: str) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.ndim == 1 and array.shape == (3,):
        array = array[None, :]
    require(
        array.ndim == 2 and array.shape[1] == 3, name, array.shape, f"{name} must be (n, 3) floats"
    )
    require(bool(np.all(np.isfinite(array))), name, "non-finite", f"{name} must be finite")
    return array


def _faces(value, n_vertices: int) -> np.ndarray:
    faces = np.asarray(value)
    if faces.size == 0:
        faces = faces.reshape(0, 3)
    require(
        faces.ndim == 2 and faces.shape[1] == 3, "faces", faces.shape, "faces must be (f, 3) ints"
    )
    require(faces.dtype.kind in "iu" or faces.size == 0, "faces", faces.dtype, "faces must be ints")
    faces = faces.astype(np.int64, copy=False)
    if faces.size:
        require(
            int(faces.min()) >= 0 and int(faces.max()) < n_vertices,
            "faces",
            (int(faces.min()), int(faces.max())),
            f"face indices must lie in 0 .. {n_vertices - 1} (the vertices given)",
        )
    return faces


def _mesh_args(points, vertices, faces) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    points = _points(points, "points")
    vertices = _points(vertices, "vertices")
    faces = _faces(faces, vertices.shape[0])
    return points, vertices, faces


def _compact(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Only the vertices the faces use, with the faces renumbered (order kept)."""
    used = np.zeros(vertices.shape[0], dtype=bool)
    used[faces.reshape(-1)] = True
    if used.all():
        return vertices, faces
    ids = np.flatnonzero(used)
    remap = np.full(vertices.shape[0], -1, dtype=np.int64)
    remap[ids] = np.arange(ids.shape[0])
    return vertices[ids], remap[faces]
