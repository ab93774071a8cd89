"""The internal-edge rules (section 2.4.1): polygon sides, pairs within a distance, and the
edges of a constrained tetrahedralisation."""

from __future__ import annotations

import numpy as np
import trimesh
from scipy.spatial import Delaunay, cKDTree

from dynnet.errors import InputError, require
from dynnet.meshes._inputs import _canonical_pairs, _mesh, _points, _positive
from dynnet.meshes.interior import _require_watertight


def edges_from_faces(faces: np.ndarray) -> np.ndarray:
    """Pairs of vertices of the same polygon (section 2.4.1, "vertices of the same triangle").

    Parameters
    ----------
    faces : (f, k) int
        Polygons as vertex indices (k >= 2; triangles: k = 3).

    Returns
    -------
    (m, 2) int64
        Undirected pairs ``i < j``, lexicographically sorted, no duplicates.

    Examples
    --------
    >>> edges_from_faces([[0, 1, 2], [2, 1, 3]])
    array([[0, 1],
           [0, 2],
           [1, 2],
           [1, 3],
           [2, 3]])
    """
    try:
        f = np.asarray(faces)
    except (TypeError, ValueError) as exc:
        raise InputError(f"faces: cannot be read as an (f, k) int array ({exc})") from None
    if f.size == 0:
        return np.zeros((0, 2), dtype=np.int64)
    require(f.ndim == 2 and f.shape[1] >= 2, "faces", f"shape {f.shape}", "must be (f, k), k >= 2")
    require(np.issubdtype(f.dtype, np.integer), "faces", f"dtype {f.dtype}", "must be integers")
    require(bool((f >= 0).all()), "faces", "array", "vertex indices must be >= 0")
    k = f.shape[1]
    a, b = np.triu_indices(k, 1)
    pairs = np.stack((f[:, a], f[:, b]), axis=-1).reshape(-1, 2)
    return _canonical_pairs(pairs, int(f.max()) + 1)


def edges_within_distance(points: np.ndarray, threshold: float) -> np.ndarray:
    """Pairs of points closer than ``threshold`` (section 2.4.1, Euclidean distance rule).

    Strictly less: grid neighbours exactly ``threshold`` apart are not joined.

    Parameters
    ----------
    points : (n, 3) float
    threshold : float
        Finite, > 0.

    Returns
    -------
    (m, 2) int64
        Undirected pairs ``i < j``, lexicographically sorted, no duplicates.

    Examples
    --------
    >>> edges_within_distance([[0, 0, 0], [1, 0, 0], [3, 0, 0]], 2.5)
    array([[0, 1],
           [1, 2]])
    """
    pts = _points(points)
    threshold = _positive(threshold, "threshold")
    if len(pts) < 2:
        return np.zeros((0, 2), dtype=np.int64)
    pairs = cKDTree(pts).query_pairs(threshold, output_type="ndarray").astype(np.int64)
    if len(pairs):
        dist = np.linalg.norm(pts[pairs[:, 0]] - pts[pairs[:, 1]], axis=1)
        pairs = pairs[dist < threshold]
    return _canonical_pairs(pairs, len(pts))


def tetrahedra(points: np.ndarray, mesh: trimesh.Trimesh) -> np.ndarray:
    """Delaunay tetrahedra of ``points`` that lie inside ``mesh`` (the kept cells of the rule).

    A tetrahedron is kept when its centroid is inside the mesh and its volume is not negligible
    (``> 1e-12 * diag^3``, ``diag`` the bounding-box diagonal; coplanar surface points give
    flat cells). Grids and UV spheres are full of cospherical points, where the Delaunay
    tetrahedralisation is not unique: ties are broken by a fixed, seeded jitter of
    ``1e-7 * diag`` (deterministic; without it qhull takes minutes on large grids). Used by
    :func:`edges_from_tetrahedra`.

    Returns
    -------
    (t, 4) int64
        Indices into ``points``.

    Examples
    --------
    >>> from dynnet.meshes import subdivided_box
    >>> cube = subdivided_box(2.0, 1)
    >>> pts = np.vstack((cube.vertices, [[0.0, 0.0, 0.0]]))
    >>> tetrahedra(pts, cube).shape[1]
    4
    """
    pts = _points(points)
    mesh = _mesh(mesh)
    require(len(pts) >= 4, "points", f"{len(pts)} points", "need at least 4 for tetrahedra")
    # Grid and UV-sphere points are massively cospherical: qhull then spends minutes resolving
    # ties (156 s for 54k cube points). A fixed, seeded jitter of 1e-7 * diag resolves them
    # (1-2 s); cells are then measured on the original points, so ties become flat cells and
    # are dropped by the volume test below.
    diag = float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))
    jitter = np.random.default_rng(0).uniform(-1.0, 1.0, pts.shape) * (1e-7 * diag)
    try:
        tri = Delaunay(pts + jitter)
    except Exception as exc:  # scipy raises QhullError (a RuntimeError) on flat input
        raise InputError(f"points: Delaunay tetrahedralisation failed ({exc})") from None
    simplices = tri.simplices.astype(np.int64)
    corners = pts[simplices]  # (t, 4, 3)
    e1, e2, e3 = (corners[:, i] - corners[:, 0] for i in (1, 2, 3))
    volume = np.abs(np.einsum("ij,ij->i", e1, np.cross(e2, e3))) / 6.0
    solid = volume > 1e-12 * diag**3
    simplices, corners = simplices[solid], corners[solid]
    inside = np.asarray(mesh.contains(corners.mean(axis=1)), dtype=bool)
    return simplices[inside]


def edges_from_tetrahedra(points: np.ndarray, mesh: trimesh.Trimesh) -> np.ndarray:
    """Edges of a Delaunay tetrahedralisation clipped to the mesh (section 2.4.1, "polyhedra").

    ``points`` are the mesh's vertices first (same order), then interior points. Delaunay
    tetrahedra (``scipy.spatial.Delaunay``) are kept when their centroid is inside the mesh, so
    non-convex shapes do not get edges across their concavities; the mesh's triangle edges are
    always included.

    Parameters
    ----------
    points : (n, 3) float
        ``points[:len(mesh.vertices)]`` must equal ``mesh.vertices``.
    mesh : trimesh.Trimesh
        Watertight surface of the body.

    Returns
    -------
    (m, 2) int64
        Undirected pairs ``i < j``, lexicographically sorted, no duplicates.

    Examples
    --------
    >>> from dynnet.meshes import subdivided_box
    >>> cube = subdivided_box(2.0, 1)
    >>> pts = np.vstack((cube.vertices, [[0.0, 0.0, 0.0]]))
    >>> e = edges_from_tetrahedra(pts, cube)
    >>> int((e == 8).any(axis=1).sum())  # the centre is joined to all 8 corners
    8
    """
    pts = _points(points)
    mesh = _mesh(mesh)
    _require_watertight(mesh, "mesh", "the tetrahedra rule")
    nv = len(mesh.vertices)
    require(
        len(pts) >= nv and np.allclose(pts[:nv], mesh.vertices, rtol=0.0, atol=1e-9),
        "points",
        f"{len(pts)} points",
        f"must start with the mesh's {nv} vertices, in mesh order",
    )
    tets = tetrahedra(pts, mesh)
    a, b = np.triu_indices(4, 1)
    pairs = np.vstack(
        (np.stack((tets[:, a], tets[:, b]), -1).reshape(-1, 2), edges_from_faces(mesh.faces))
    )
    return _canonical_pairs(pairs, len(pts))
