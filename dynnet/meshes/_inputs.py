"""Argument checks shared by the mesh builders: points, positive numbers, counts, meshes,
canonical vertex pairs."""

from __future__ import annotations

import math

import numpy as np
import trimesh

from dynnet.errors import InputError, require


def _points(points: object, name: str = "points") -> np.ndarray:
    """(n, 3) finite float64 array or InputError."""
    try:
        arr = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name}: cannot be read as an (n, 3) float array ({exc})") from None
    require(arr.ndim == 2 and arr.shape[1] == 3, name, f"shape {arr.shape}", "must be (n, 3)")
    require(bool(np.isfinite(arr).all()), name, "array", "must be finite (no NaN or inf)")
    return arr


def _positive(value: object, name: str) -> float:
    require(
        isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool),
        name,
        value,
        "must be a real number",
    )
    value = float(value)  # type: ignore[arg-type]
    require(math.isfinite(value) and value > 0, name, value, "must be finite and > 0")
    return value


def _count(value: object, name: str, minimum: int) -> int:
    require(
        isinstance(value, (int, np.integer)) and not isinstance(value, bool) and value >= minimum,
        name,
        value,
        f"must be an integer >= {minimum}",
    )
    return int(value)  # type: ignore[arg-type]


def _mesh(mesh: object, name: str = "mesh") -> trimesh.Trimesh:
    require(
        isinstance(mesh, trimesh.Trimesh), name, type(mesh).__name__, "must be a trimesh.Trimesh"
    )
    require(len(mesh.faces) > 0, name, mesh, "must have at least one triangle")
    return mesh  # type: ignore[return-value]


def _canonical_pairs(pairs: np.ndarray, n: int) -> np.ndarray:
    """Undirected pairs as (m, 2) int64: i < j per row, lexicographically sorted, unique."""
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    lo = np.minimum(pairs[:, 0], pairs[:, 1])
    hi = np.maximum(pairs[:, 0], pairs[:, 1])
    keep = lo != hi
    key = np.unique(lo[keep] * np.int64(max(n, 1)) + hi[keep])
    return np.column_stack((key // max(n, 1), key % max(n, 1))).astype(np.int64)
