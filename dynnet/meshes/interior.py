"""Interior points (section 3: "we also considered some points inside the objects"): grids and
random samples kept a margin away from the surface."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from dynnet.errors import require
from dynnet.meshes._inputs import _count, _mesh, _positive


def _point_triangle_distance(
    p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray
) -> np.ndarray:
    """Distance from each point ``p[i]`` to the triangle ``(a[i], b[i], c[i])``; all (k, 3)."""
    n = np.cross(b - a, c - a)
    nn = np.einsum("ij,ij->i", n, n)
    safe = np.where(nn > 0, nn, 1.0)
    height = np.einsum("ij,ij->i", p - a, n) / safe
    q = p - height[:, None] * n  # projection onto the plane
    inside = nn > 0
    for x, y in ((a, b), (b, c), (c, a)):
        inside &= np.einsum("ij,ij->i", np.cross(y - x, q - x), n) >= 0
    plane = np.abs(height) * np.sqrt(nn)
    best = np.full(len(p), np.inf)
    for x, y in ((a, b), (b, c), (c, a)):
        d = y - x
        dd = np.einsum("ij,ij->i", d, d)
        t = np.clip(np.einsum("ij,ij->i", p - x, d) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(p - x - t[:, None] * d, axis=1))
    return np.where(inside, plane, best)


def _surface_distance(
    mesh: trimesh.Trimesh, points: np.ndarray, radius: float, chunk: int = 20_000
) -> np.ndarray:
    """Exact distance from each point to the mesh surface where it is below ``radius``.

    Points farther than ``radius`` get ``inf`` (or their true distance, when a candidate
    triangle happens to be found). Candidates: triangles with a vertex within
    ``radius + longest edge`` (cKDTree), then an exact point-triangle distance.
    """
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    out = np.full(len(points), np.inf)
    if len(points) == 0:
        return out
    edge_vectors = vertices[faces[:, [1, 2, 0]]] - vertices[faces]
    longest = float(np.sqrt(np.einsum("fij,fij->fi", edge_vectors, edge_vectors).max()))
    tree = cKDTree(vertices)
    # vertex -> incident faces, as CSR
    corner_vertex = faces.ravel()
    order = np.argsort(corner_vertex, kind="stable")
    face_of_corner = (np.arange(len(corner_vertex)) // 3)[order]
    degree = np.bincount(corner_vertex, minlength=len(vertices))
    start = np.concatenate(([0], np.cumsum(degree)[:-1]))
    for lo in range(0, len(points), chunk):
        pts = points[lo : lo + chunk]
        near = tree.query_ball_point(pts, radius + longest, return_sorted=False)
        counts = np.fromiter((len(x) for x in near), dtype=np.int64, count=len(pts))
        if counts.sum() == 0:
            continue
        vids = np.fromiter((v for x in near for v in x), dtype=np.int64, count=int(counts.sum()))
        pids = np.repeat(np.arange(len(pts)), counts)
        fcount = degree[vids]
        total = int(fcount.sum())
        first = np.repeat(start[vids] - np.concatenate(([0], np.cumsum(fcount)[:-1])), fcount)
        fids = face_of_corner[first + np.arange(total)]
        key = np.unique(np.repeat(pids, fcount) * np.int64(len(faces)) + fids)
        pp, ff = key // len(faces), key % len(faces)
        tri = vertices[faces[ff]]
        d = _point_triangle_distance(pts[pp], tri[:, 0], tri[:, 1], tri[:, 2])
        group = np.flatnonzero(np.r_[True, pp[1:] != pp[:-1]])
        out[lo + pp[group]] = np.minimum.reduceat(d, group)
    return out


def _inside_with_margin(mesh: trimesh.Trimesh, candidates: np.ndarray, margin: float) -> np.ndarray:
    """Boolean mask: strictly inside ``mesh`` and at least ``margin`` from its surface.

    A point within ``1e-9 * diag`` of the surface (``diag`` the bounding-box diagonal) counts
    as on it, and is dropped even when ``margin = 0``.
    """
    if len(candidates) == 0:
        return np.zeros(0, dtype=bool)
    inside = np.asarray(mesh.contains(candidates), dtype=bool)
    idx = np.flatnonzero(inside)
    if len(idx):
        on_surface = 1e-9 * float(np.linalg.norm(np.ptp(mesh.bounds, axis=0)))
        radius = max(margin, on_surface)
        distance = _surface_distance(mesh, candidates[idx], radius)
        ok = (distance >= margin) & (distance > on_surface)
        inside[idx[~ok]] = False
    return inside


def _require_watertight(mesh: trimesh.Trimesh, name: str, why: str) -> None:
    require(
        bool(mesh.is_watertight),
        name,
        f"mesh with {len(mesh.vertices)} vertices / {len(mesh.faces)} faces",
        f"must be watertight (closed, consistently wound) for {why}",
    )


def interior_grid(
    mesh: trimesh.Trimesh,
    spacing: float,
    offset: Sequence[float] = (0.0, 0.0, 0.0),
    margin: float | None = None,
) -> np.ndarray:
    """Points of a regular grid strictly inside ``mesh`` (section 3's interior points).

    The grid is ``c + offset + spacing * (i, j, k)`` for integers ``i, j, k``, where ``c`` is the
    centre of the mesh's axis-aligned bounding box, so the result moves with the mesh. Points
    closer than ``margin`` to the surface are dropped.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Watertight mesh.
    spacing : float
        Grid spacing, finite and > 0.
    offset : (3,) float
        Shift of the grid from the bounding-box centre; ``(spacing / 2,) * 3`` keeps the centre
        itself off the grid (a point exactly at a UV sphere's centre is cospherical with every
        surface vertex and got 77 Delaunay neighbours).
    margin : float, optional
        Minimum distance to the surface, >= 0; default ``0.25 * spacing``.

    Returns
    -------
    (p, 3) float
        In lexicographic (x, y, z) grid order; deterministic.

    Examples
    --------
    >>> from dynnet.meshes import subdivided_box
    >>> cube = subdivided_box(2.0, 2)
    >>> interior_grid(cube, 0.5, offset=(0.25, 0.25, 0.25)).shape
    (64, 3)
    >>> interior_grid(cube, 1.0)  # only the centre: (+-1, ...) lies on the surface
    array([[0., 0., 0.]])
    """
    mesh = _mesh(mesh)
    _require_watertight(mesh, "mesh", "interior points")
    spacing = _positive(spacing, "spacing")
    off = np.asarray(offset, dtype=np.float64)
    require(off.shape == (3,) and bool(np.isfinite(off).all()), "offset", offset,
            "must be 3 finite numbers")  # fmt: skip
    if margin is None:
        margin = 0.25 * spacing
    require(
        isinstance(margin, (int, float, np.integer, np.floating)) and not isinstance(margin, bool)
        and math.isfinite(margin) and margin >= 0,
        "margin", margin, "must be a finite number >= 0",
    )  # fmt: skip
    lo, hi = mesh.bounds
    origin = (lo + hi) / 2.0 + off
    kmin = np.ceil((lo - origin) / spacing).astype(np.int64)
    kmax = np.floor((hi - origin) / spacing).astype(np.int64)
    axes = [origin[a] + spacing * np.arange(kmin[a], kmax[a] + 1) for a in range(3)]
    n_candidates = int(np.prod([len(x) for x in axes]))
    require(n_candidates <= 20_000_000, "spacing", spacing,
            f"gives {n_candidates} grid candidates; use a larger spacing")  # fmt: skip
    if n_candidates == 0:
        return np.zeros((0, 3))
    gx, gy, gz = np.meshgrid(*axes, indexing="ij")
    candidates = np.column_stack((gx.ravel(), gy.ravel(), gz.ravel()))
    return candidates[_inside_with_margin(mesh, candidates, float(margin))]


def interior_random(
    mesh: trimesh.Trimesh, count: int, seed: int | np.random.Generator = 0, margin: float = 0.0
) -> np.ndarray:
    """``count`` uniform random points strictly inside ``mesh``, seeded (section 3).

    Rejection sampling in the bounding box with ``numpy.random.default_rng(seed)``; the same
    seed gives the same points.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Watertight mesh.
    count : int
        Number of points, >= 0.
    seed : int or numpy.random.Generator
        Seed of the generator (or a generator, which is advanced).
    margin : float
        Minimum distance to the surface, >= 0.

    Returns
    -------
    (count, 3) float

    Examples
    --------
    >>> from dynnet.meshes import subdivided_box
    >>> cube = subdivided_box(2.0, 1)
    >>> p = interior_random(cube, 5, seed=1, margin=0.1)
    >>> p.shape, bool((abs(p) < 0.9).all())
    ((5, 3), True)
    >>> bool((p == interior_random(cube, 5, seed=1, margin=0.1)).all())
    True
    """
    mesh = _mesh(mesh)
    _require_watertight(mesh, "mesh", "interior points")
    count = _count(count, "count", 0)
    require(
        isinstance(margin, (int, float, np.integer, np.floating)) and not isinstance(margin, bool)
        and math.isfinite(margin) and margin >= 0,
        "margin", margin, "must be a finite number >= 0",
    )  # fmt: skip
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    lo, hi = mesh.bounds
    # a point inside the mesh is at most half the smallest box extent from its surface
    half_extent = 0.5 * float(np.min(hi - lo))
    require(count == 0 or margin < half_extent, "margin", margin,
            f"no point inside is that far from the surface (< {half_extent:g})")  # fmt: skip
    box_volume = float(np.prod(hi - lo))
    rate = max(abs(float(mesh.volume)) / box_volume, 1e-3) if box_volume > 0 else 1.0
    out: list[np.ndarray] = []
    have, tried = 0, 0
    while have < count and tried < 10_000_000:
        batch = int(min(max(1.5 * (count - have) / rate, 64), 1_000_000))
        candidates = lo + (hi - lo) * rng.random((batch, 3))
        accepted = candidates[_inside_with_margin(mesh, candidates, float(margin))]
        out.append(accepted[: count - have])
        have += len(out[-1])
        tried += batch
        rate = max(len(accepted) / batch, 1e-4)
    require(have >= count, "margin", margin,
            f"left too little room: {have} of {count} points found in {tried} tries")  # fmt: skip
    return np.vstack(out) if out else np.zeros((0, 3))
