"""Geometry of the network: meshes, interior points, internal-edge rules and the paper's scene.

Pure array-level code: everything here returns numpy arrays (or trimesh meshes) and knows nothing
about the network classes. :func:`assemble` turns a list of :class:`Body` into the arrays a network
is built from (section 2.3: vertices; 2.4.1: internal edges; 2.5: rest positions ``P`` and
``Status``). :func:`paper_scene` is the scene of section 3.

Node numbering, everywhere: bodies in the order given; inside a body, its surface vertices first
(in mesh vertex order), then its interior points.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import trimesh
from scipy.spatial import Delaunay, cKDTree

from dynnet import regions
from dynnet.errors import InputError, require
from dynnet.limits import mesh_bytes, require_memory
from dynnet.material import Material
from dynnet.mesh_checks import require_sound_mesh

__all__ = [
    "Assembly",
    "Body",
    "EdgeRule",
    "PAPER_CUBE_CENTRE",
    "PAPER_CUBE_EDGE",
    "PAPER_INTERIOR_MARGIN",
    "PAPER_INTERIOR_SPACING",
    "PAPER_SPHERE_CENTRE",
    "PAPER_SPHERE_RADIUS",
    "assemble",
    "cylinder",
    "edges_from_faces",
    "edges_from_tetrahedra",
    "edges_within_distance",
    "fixed_mask",
    "interior_grid",
    "interior_random",
    "paper_cube",
    "paper_scene",
    "paper_sphere",
    "subdivided_box",
    "tetrahedra",
    "uv_sphere",
]

# --------------------------------------------------------------------------------------------
# The paper's scene (section 3; shared/notes/paper-findings.md "The paper's scene, exactly")
# --------------------------------------------------------------------------------------------

PAPER_SPHERE_RADIUS = 45.0
PAPER_CUBE_EDGE = 90.0
#: Cube centre: its bottom face is the plane z = 0.
PAPER_CUBE_CENTRE = (0.0, 0.0, 45.0)
#: Sphere centre: the top of the sphere reaches z = 15.3, 17 % of its diameter into the cube.
PAPER_SPHERE_CENTRE = (0.0, 0.0, -29.7)
#: Spacing of the interior grids (an eighth of the cube's edge).
PAPER_INTERIOR_SPACING = 11.25
#: Interior points closer than this to the surface are dropped. Any margin in (4.81, 5.625]
#: gives the reported 160 sphere / 512 cube points (the cube's outer grid layer lies 5.625 from
#: its faces, the sphere's shell of 48 points at radius 40.17 lies 4.81 from its facets, the
#: next shell inward 7.93); 0.45 * spacing = 5.0625 sits inside that window, away from both ends.
PAPER_INTERIOR_MARGIN = 0.45 * PAPER_INTERIOR_SPACING

# --------------------------------------------------------------------------------------------
# Small validation helpers
# --------------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------------
# Primitives
# --------------------------------------------------------------------------------------------


def uv_sphere(radius: float = 1.0, segments: int = 32, rings: int = 32) -> trimesh.Trimesh:
    """A UV sphere centred at the origin, poles on the z axis (section 3's sphere).

    Vertex 0 is the south pole (0, 0, -radius), then ``rings`` latitude rings of ``segments``
    vertices each from south to north, then the north pole: ``segments * rings + 2`` vertices,
    ``2 * segments * rings`` triangles, ``rings + 1`` latitude bands. Ring ``i`` (1-based) lies at
    polar angle ``pi * i / (rings + 1)`` from the south pole; vertex ``j`` of a ring at azimuth
    ``2 pi j / segments``. The vertex positions are those of
    ``trimesh.creation.uv_sphere(count=(rings + 1, segments // 2))`` for even ``rings``/``segments``
    (trimesh rounds odd counts up); this function accepts any ``segments >= 3``, ``rings >= 1``.

    Parameters
    ----------
    radius : float
        Finite, > 0.
    segments : int
        Vertices per latitude ring, >= 3.
    rings : int
        Latitude rings between the poles, >= 1.

    Returns
    -------
    trimesh.Trimesh
        Watertight, outward-facing triangles, no duplicate vertices (built with ``process=False``
        so the vertex order above is kept).

    Examples
    --------
    >>> m = uv_sphere(45.0, 32, 32)
    >>> len(m.vertices), len(m.faces), m.is_watertight, bool(m.volume > 0)
    (1026, 2048, True, True)
    """
    radius = _positive(radius, "radius")
    segments = _count(segments, "segments", 3)
    rings = _count(rings, "rings", 1)
    s, r = segments, rings
    require_memory(mesh_bytes(s * r + 2, 2 * s * r), f"uv_sphere(segments={s}, rings={r})",
                   "use fewer segments or rings")  # fmt: skip
    theta = np.pi * np.arange(1, r + 1) / (r + 1)  # polar angle from the south pole
    phi = 2.0 * np.pi * np.arange(s) / s
    sin_t, cos_t = np.sin(theta)[:, None], np.cos(theta)[:, None]
    ring_xyz = np.stack(
        (
            (sin_t * np.cos(phi)).ravel(),
            (sin_t * np.sin(phi)).ravel(),
            np.broadcast_to(-cos_t, (r, s)).ravel(),
        ),
        axis=1,
    )
    vertices = radius * np.vstack(([0.0, 0.0, -1.0], ring_xyz, [0.0, 0.0, 1.0]))
    south, north = 0, s * r + 1

    j = np.arange(s)
    jn = (j + 1) % s
    ring0 = 1  # first vertex of ring 0
    # south cap: (pole, ring0[j+1], ring0[j]) is counter-clockwise seen from below
    south_cap = np.column_stack((np.full(s, south), ring0 + jn, ring0 + j))
    last = 1 + (r - 1) * s
    north_cap = np.column_stack((np.full(s, north), last + j, last + jn))
    # bands between ring i and ring i+1 (north of it): two triangles per quad
    i = np.arange(r - 1)[:, None]
    a = 1 + i * s + j  # ring i, j
    b = 1 + i * s + jn  # ring i, j+1
    c = 1 + (i + 1) * s + jn  # ring i+1, j+1
    d = 1 + (i + 1) * s + j  # ring i+1, j
    bands = np.concatenate(
        (np.stack((a, b, c), -1).reshape(-1, 3), np.stack((a, c, d), -1).reshape(-1, 3))
    )
    faces = np.vstack((south_cap, bands, north_cap)).astype(np.int64)
    return trimesh.Trimesh(vertices=vertices, faces=faces, process=False)


def paper_sphere(radius: float = PAPER_SPHERE_RADIUS) -> trimesh.Trimesh:
    """The sphere of section 3: 1026 vertices, 2048 triangles (32 segments x 33 bands).

    Examples
    --------
    >>> m = paper_sphere()
    >>> len(m.vertices), len(m.faces)
    (1026, 2048)
    """
    return uv_sphere(radius, segments=32, rings=32)


def subdivided_box(edge: float = 1.0, divisions: int = 1) -> trimesh.Trimesh:
    """A cube centred at the origin, each face a ``divisions x divisions`` grid (section 3's cube).

    Each grid square is split into two triangles along the same diagonal; vertices shared by
    neighbouring faces appear once. ``6 d^2 + 2`` vertices and ``12 d^2`` triangles for
    ``d = divisions``; grid spacing ``edge / d``. Vertices are the surface points of the
    ``(d + 1)^3`` lattice in lexicographic (x, y, z) order; coordinates are computed as
    ``-edge/2 + edge * k / d`` so grid planes are exact where the numbers allow it.

    Parameters
    ----------
    edge : float
        Edge length, finite and > 0.
    divisions : int
        Grid squares along each edge, >= 1.

    Returns
    -------
    trimesh.Trimesh
        Watertight, outward winding (positive volume), no duplicate vertices.

    Examples
    --------
    >>> m = subdivided_box(2.0, 3)
    >>> len(m.vertices), len(m.faces), m.is_watertight, round(float(m.volume), 9)
    (56, 108, True, 8.0)
    """
    edge = _positive(edge, "edge")
    d = _count(divisions, "divisions", 1)
    require_memory(mesh_bytes(6 * d * d + 2, 12 * d * d), f"subdivided_box(divisions={d})",
                   "use fewer divisions")  # fmt: skip
    n = d + 1
    # index of each surface lattice point, -1 inside
    k = np.arange(n)
    on_face = (k == 0) | (k == d)
    surface = on_face[:, None, None] | on_face[None, :, None] | on_face[None, None, :]
    lattice_index = np.full((n, n, n), -1, dtype=np.int64)
    ijk = np.argwhere(surface)  # lexicographic
    lattice_index[surface] = np.arange(len(ijk))
    coords = -edge / 2.0 + edge * np.arange(n) / d
    vertices = coords[ijk]

    faces = []
    u_idx, v_idx = np.meshgrid(np.arange(d), np.arange(d), indexing="ij")
    u_idx, v_idx = u_idx.ravel(), v_idx.ravel()
    # for a face normal to axis a on side +, (u, v) axes with e_u x e_v = +e_a
    for axis, (u_ax, v_ax) in ((0, (1, 2)), (1, (2, 0)), (2, (0, 1))):
        for side in (0, d):
            if side == 0:
                u_ax_s, v_ax_s = v_ax, u_ax  # flip the orientation on the negative side
            else:
                u_ax_s, v_ax_s = u_ax, v_ax

            corners = []
            for du, dv in ((0, 0), (1, 0), (1, 1), (0, 1)):
                idx = np.empty((len(u_idx), 3), dtype=np.int64)
                idx[:, axis] = side
                idx[:, u_ax_s] = u_idx + du
                idx[:, v_ax_s] = v_idx + dv
                corners.append(lattice_index[idx[:, 0], idx[:, 1], idx[:, 2]])
            a, b, c, e = corners
            faces.append(np.column_stack((a, b, c)))
            faces.append(np.column_stack((a, c, e)))
    return trimesh.Trimesh(vertices=vertices, faces=np.vstack(faces), process=False)


def paper_cube(edge: float = PAPER_CUBE_EDGE) -> trimesh.Trimesh:
    """The cube of section 3: 1538 vertices, 3072 triangles, each face 16 x 16 (spacing 5.625).

    Examples
    --------
    >>> m = paper_cube()
    >>> len(m.vertices), len(m.faces)
    (1538, 3072)
    """
    return subdivided_box(edge, divisions=16)


def cylinder(
    radius: float = 1.0,
    height: float = 2.0,
    segments: int = 32,
    sections: int = 1,
    cap_rings: int = 1,
) -> trimesh.Trimesh:
    """A closed cylinder centred at the origin, its axis on z, with sharp cap rims.

    The side is ``sections`` bands between ``sections + 1`` rings of ``segments`` vertices (ring
    ``i`` at ``z = -height/2 + height * i / sections``, vertex ``j`` at azimuth
    ``2 pi j / segments``). Each cap is a disc of ``cap_rings`` bands: ``cap_rings - 1`` inner
    rings of ``segments`` vertices (at radii ``radius * (cap_rings - k) / cap_rings``,
    ``k = 1 .. cap_rings - 1``) and a centre vertex. The rims are the side's first and last
    rings, shared by the side and the caps: nothing rounds or bevels them, so the dihedral angle
    there is 90 degrees (the sharp edge the scenario ``cylinder-across-edge`` presses on).

    Vertex order: the side rings from the bottom up, then the bottom cap's inner rings (outer to
    inner) and its centre, then the top cap's likewise. ``segments * (sections + 1) +
    2 * (segments * (cap_rings - 1) + 1)`` vertices, ``2 * segments * sections +
    2 * segments * (2 * cap_rings - 1)`` triangles.

    Parameters
    ----------
    radius : float
        Of the rims (the side's vertices lie on it), finite and > 0.
    height : float
        Along z, finite and > 0.
    segments : int
        Vertices around each ring (the resolution along the rims), >= 3.
    sections : int
        Bands along the side, >= 1.
    cap_rings : int
        Bands from each cap's rim to its centre, >= 1 (1: a fan).

    Returns
    -------
    trimesh.Trimesh
        Watertight, outward winding (positive volume), no duplicate vertices (built with
        ``process=False`` so the vertex order above is kept).

    Examples
    --------
    >>> m = cylinder(2.0, 5.0, segments=12, sections=4, cap_rings=2)
    >>> len(m.vertices), len(m.faces), m.is_watertight, bool(m.volume > 0)
    (86, 168, True, True)
    >>> bool(np.isclose(m.volume, 6 * 2.0**2 * np.sin(2 * np.pi / 12) * 5.0))  # the 12-gon prism
    True
    """
    radius = _positive(radius, "radius")
    height = _positive(height, "height")
    s = _count(segments, "segments", 3)
    n = _count(sections, "sections", 1)
    c = _count(cap_rings, "cap_rings", 1)
    n_vertices = s * (n + 1) + 2 * (s * (c - 1) + 1)
    n_faces = 2 * s * n + 2 * s * (2 * c - 1)
    require_memory(mesh_bytes(n_vertices, n_faces),
                   f"cylinder(segments={s}, sections={n}, cap_rings={c})",
                   "use fewer segments, sections or cap_rings")  # fmt: skip
    phi = 2.0 * np.pi * np.arange(s) / s
    circle = np.column_stack((np.cos(phi), np.sin(phi)))
    z = -height / 2.0 + height * np.arange(n + 1) / n
    side = np.column_stack(
        (np.tile(radius * circle, (n + 1, 1)), np.repeat(z, s))
    )  # ring i: rows i*s .. i*s+s-1
    fractions = (c - np.arange(1, c)) / c  # inner ring radii / radius, outer to inner

    def cap_vertices(height_z: float) -> np.ndarray:
        rings = (fractions[:, None, None] * radius * circle[None]).reshape(-1, 2)
        flat = np.vstack((rings, [[0.0, 0.0]]))
        return np.column_stack((flat, np.full(len(flat), height_z)))

    vertices = np.vstack((side, cap_vertices(-height / 2.0), cap_vertices(height / 2.0)))

    j = np.arange(s)
    jn = (j + 1) % s
    i = np.arange(n)[:, None]
    a, b = i * s + j, i * s + jn  # ring i
    cc, d = (i + 1) * s + jn, (i + 1) * s + j  # ring i + 1
    side_faces = np.concatenate(
        (np.stack((a, b, cc), -1).reshape(-1, 3), np.stack((a, cc, d), -1).reshape(-1, 3))
    )

    def cap_faces(rim: int, first: int, top: bool) -> np.ndarray:
        """Triangles of one cap: ``rim`` its rim ring's first vertex, ``first`` its first own
        vertex; counter-clockwise seen from outside (+z for the top, -z for the bottom)."""
        starts = [rim] + [first + k * s for k in range(c - 1)]  # rings, outer to inner
        centre = first + (c - 1) * s
        out = []
        for outer, inner in zip(starts[:-1], starts[1:], strict=True):
            o, on, m, mn = outer + j, outer + jn, inner + j, inner + jn
            out += [np.column_stack((o, on, mn)), np.column_stack((o, mn, m))]
        last = starts[-1]
        out.append(np.column_stack((np.full(s, centre), last + j, last + jn)))
        triangles = np.vstack(out)
        return triangles if top else triangles[:, ::-1]

    bottom_first = s * (n + 1)
    top_first = bottom_first + s * (c - 1) + 1
    faces = np.vstack(
        (side_faces, cap_faces(0, bottom_first, False), cap_faces(n * s, top_first, True))
    ).astype(np.int64)
    return trimesh.Trimesh(vertices=vertices, faces=faces, process=False)


# --------------------------------------------------------------------------------------------
# Interior points (section 3: "we also considered some points inside the objects")
# --------------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------------
# Internal edge rules (section 2.4.1)
# --------------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------------
# Fixed regions (section 2.5, Status; the spec's grammar is dynnet.regions)
# --------------------------------------------------------------------------------------------

FixedSpec = str | Sequence[str] | np.ndarray | Sequence[int] | Sequence[bool]


def fixed_mask(points: np.ndarray, spec: FixedSpec) -> np.ndarray:
    """Which points are fixed (``Status = 0``, section 2.5), from a region spec.

    Parameters
    ----------
    points : (n, 3) float
        World coordinates (after placement).
    spec : str, list of str, (n,) bool or (k,) int
        ``"all"``; ``"none"``; a half-space ``"<axis> <op> <number>"`` with axis x, y or z and op
        one of ``< <= > >=`` (parsed with a regular expression, never evaluated; compared
        exactly, without tolerance); a list of half-spaces (a point is fixed when it lies in any);
        a boolean mask of shape (n,); or an array of node indices in ``[0, n)``.

    Returns
    -------
    (n,) bool
        True where the point is fixed.

    Raises
    ------
    InputError
        Naming the spec and the accepted forms.

    Examples
    --------
    >>> p = [[0, 0, -1], [0, 0, 0], [0, 0, 2]]
    >>> fixed_mask(p, "z >= 0")
    array([False,  True,  True])
    >>> fixed_mask(p, ["z<0", "z > 1.5"])
    array([ True, False,  True])
    >>> fixed_mask(p, [0, 2]).tolist(), fixed_mask(p, "none").any()
    ([True, False, True], np.False_)
    >>> fixed_mask(p, "__import__('os')")
    Traceback (most recent call last):
    ...
    dynnet.errors.InputError: fixed = "__import__('os')": not a valid fixed region; accepted: ...
    """
    pts = _points(points)
    n = len(pts)
    if isinstance(spec, str):
        word = spec.strip().lower()
        if word == "all":
            return np.ones(n, dtype=bool)
        if word == "none":
            return np.zeros(n, dtype=bool)
        axis, op, value = regions.parse_half_space(spec)
        coord = pts[:, axis]
        if op == "<":
            return coord < value
        if op == "<=":
            return coord <= value
        if op == ">":
            return coord > value
        return coord >= value
    if isinstance(spec, (list, tuple)) and spec and all(isinstance(s, str) for s in spec):
        mask = np.zeros(n, dtype=bool)
        for s in spec:
            require(s.strip().lower() not in ("all", "none"), "fixed", spec,
                    f"a list holds half-spaces only; accepted: {regions.ACCEPTED}")  # fmt: skip
            mask |= fixed_mask(pts, s)
        return mask
    if isinstance(spec, (list, tuple)) and len(spec) == 0:
        return np.zeros(n, dtype=bool)
    if isinstance(spec, (np.ndarray, list, tuple)):
        try:
            arr = np.asarray(spec)
        except (TypeError, ValueError):
            arr = np.asarray([], dtype=object)
        if arr.dtype == bool:
            require(arr.shape == (n,), "fixed", f"boolean mask of shape {arr.shape}",
                    f"must have shape ({n},), one per node; accepted: "
                    f"{regions.ACCEPTED}")  # fmt: skip
            return arr.copy()
        if np.issubdtype(arr.dtype, np.integer) and arr.ndim == 1:
            require(bool(((arr >= 0) & (arr < n)).all()), "fixed", f"indices {arr.tolist()[:8]}",
                    f"node indices must lie in [0, {n})")  # fmt: skip
            mask = np.zeros(n, dtype=bool)
            mask[arr] = True
            return mask
    raise InputError(f"fixed = {spec!r}: not a valid fixed region; accepted: {regions.ACCEPTED}")


# --------------------------------------------------------------------------------------------
# Bodies and assembly
# --------------------------------------------------------------------------------------------

EdgeRule = str | tuple[str, float]
_EDGE_RULES = '"faces", "tetrahedra" or ("distance", threshold)'


def _check_edge_rule(rule: object, name: str = "edge_rule") -> EdgeRule:
    if isinstance(rule, str) and rule in ("faces", "tetrahedra"):
        return rule
    if (
        isinstance(rule, (tuple, list))
        and len(rule) == 2
        and rule[0] == "distance"
        and isinstance(rule[1], (int, float, np.integer, np.floating))
        and not isinstance(rule[1], bool)
        and math.isfinite(rule[1])
        and rule[1] > 0
    ):
        return ("distance", float(rule[1]))
    raise InputError(f"{name} = {rule!r}: must be {_EDGE_RULES} with a finite threshold > 0")


@dataclass(frozen=True, eq=False)
class Body:
    """One object of the scene: its surface, material, fixed region and interior points.

    Parameters
    ----------
    name : str
        Unique, non-empty.
    mesh : trimesh.Trimesh
        The surface in local coordinates; its vertices become the body's surface nodes.
    material : Material
        Section 2.9's ``k`` and ``h``.
    fixed : spec
        Fixed region (``Status = 0``), see :func:`fixed_mask`; in world coordinates.
    interior : (p, 3) float, optional
        Interior points in world coordinates (already placed).
    translation : (3,) float
        Placement: world = local + translation.
    edge_rule : optional
        This body's internal-edge rule, used when :func:`assemble` is called without one.

    Examples
    --------
    >>> b = Body("cube", subdivided_box(2.0, 1), Material(1.0), fixed="z >= 1",
    ...          translation=(0, 0, 1))
    >>> b.world_vertices[:, 2].min(), b.n_nodes
    (np.float64(0.0), 8)
    """

    name: str
    mesh: trimesh.Trimesh
    material: Material
    fixed: FixedSpec = "none"
    interior: np.ndarray | None = None
    translation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    edge_rule: EdgeRule | None = field(default=None)

    def __post_init__(self) -> None:
        require(isinstance(self.name, str) and self.name.strip() != "", "name", self.name,
                "must be a non-empty string")  # fmt: skip
        where = f"body {self.name!r}"
        require(isinstance(self.mesh, trimesh.Trimesh), f"{where}: mesh",
                type(self.mesh).__name__, "must be a trimesh.Trimesh")  # fmt: skip
        require(len(self.mesh.vertices) > 0 and len(self.mesh.faces) > 0, f"{where}: mesh",
                self.mesh, "must have vertices and triangles")  # fmt: skip
        # finite vertices, face indices in range, no degenerate faces (dynnet.mesh_checks)
        require_sound_mesh(self.mesh.vertices, self.mesh.faces, f"{where}: mesh", closed=False)
        require(isinstance(self.material, Material), f"{where}: material",
                self.material, "must be a dynnet.Material")  # fmt: skip
        try:
            t = np.asarray(self.translation, dtype=np.float64)
        except (TypeError, ValueError):
            t = np.full(1, np.nan)
        require(t.shape == (3,) and bool(np.isfinite(t).all()), f"{where}: translation",
                self.translation, "must be 3 finite numbers")  # fmt: skip
        object.__setattr__(self, "translation", tuple(float(x) for x in t))
        if self.interior is not None:
            p = _points(self.interior, f"{where}: interior")
            p = p.copy()
            p.setflags(write=False)
            object.__setattr__(self, "interior", p)
        try:
            regions.check_spec(self.fixed)
        except InputError as exc:
            raise InputError(f"{where}: {exc}") from None
        if self.edge_rule is not None:
            object.__setattr__(
                self, "edge_rule", _check_edge_rule(self.edge_rule, f"{where}: edge_rule")
            )

    @property
    def world_vertices(self) -> np.ndarray:
        """(v, 3) float: the surface vertices after placement."""
        return np.asarray(self.mesh.vertices, dtype=np.float64) + np.asarray(self.translation)

    @property
    def world_mesh(self) -> trimesh.Trimesh:
        """The surface after placement (a new mesh, same vertex order)."""
        return trimesh.Trimesh(self.world_vertices, np.asarray(self.mesh.faces), process=False)

    @property
    def n_interior(self) -> int:
        """Number of interior points."""
        return 0 if self.interior is None else len(self.interior)

    @property
    def n_nodes(self) -> int:
        """Surface vertices plus interior points."""
        return len(self.mesh.vertices) + self.n_interior


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Assembly:
    """The arrays a network is built from (sections 2.3, 2.4.1, 2.5); all read-only.

    Attributes
    ----------
    rest_positions : (N, 3) float
        ``P`` of every node, world coordinates.
    object_index : (N,) int64
        Body of each node (index into ``names``).
    status : (N,) int64
        1 = mobile, 0 = fixed (section 2.5).
    internal_edges : (M, 2) int64
        Undirected internal edges in global node ids, ``i < j``, sorted.
    faces : (F, 3) int64
        Surface triangles in global node ids.
    face_object : (F,) int64
        Body of each triangle.
    surface : (N,) bool
        True for surface vertices, False for interior points.
    materials : tuple of Material
        One per body.
    names : tuple of str
        One per body.
    offsets : (B + 1,) int64
        Body ``b`` owns nodes ``offsets[b]:offsets[b + 1]``.
    """

    rest_positions: np.ndarray
    object_index: np.ndarray
    status: np.ndarray
    internal_edges: np.ndarray
    faces: np.ndarray
    face_object: np.ndarray
    surface: np.ndarray
    materials: tuple[Material, ...]
    names: tuple[str, ...]
    offsets: np.ndarray

    @property
    def n_nodes(self) -> int:
        """Total number of nodes ``N``."""
        return len(self.rest_positions)

    def nodes_of(self, name: str) -> np.ndarray:
        """Global node ids of the body called ``name``."""
        require(name in self.names, "name", name, f"must be one of {self.names}")
        b = self.names.index(name)
        return np.arange(self.offsets[b], self.offsets[b + 1])


def assemble(bodies: Sequence[Body], edge_rule: EdgeRule | None = None) -> Assembly:
    """Number the nodes of all bodies and build their internal edges (sections 2.3-2.5).

    Parameters
    ----------
    bodies : sequence of Body
        At least two, unique names.
    edge_rule : "faces", "tetrahedra" or ("distance", threshold), optional
        Section 2.4.1's rule, applied to every body. When omitted, each body's own
        ``edge_rule`` is used, or ``"faces"`` if it has none. ``"faces"`` joins surface vertices
        only, so it refuses bodies with interior points; ``"tetrahedra"`` needs watertight meshes.

    Returns
    -------
    Assembly

    Examples
    --------
    >>> a = Body("a", subdivided_box(1.0, 1), Material(1.0), fixed="all")
    >>> b = Body("b", subdivided_box(1.0, 1), Material(2.0), translation=(0, 0, 0.9))
    >>> s = assemble([a, b])
    >>> s.n_nodes, s.status.tolist()[6:10], s.internal_edges.shape, s.faces.max()
    (16, [0, 0, 1, 1], (36, 2), np.int64(15))
    """
    if edge_rule is not None:
        edge_rule = _check_edge_rule(edge_rule)
    require(isinstance(bodies, (list, tuple)), "bodies", type(bodies).__name__,
            "must be a list or tuple of Body")  # fmt: skip
    require(len(bodies) >= 2, "bodies", f"{len(bodies)} bodies", "need at least 2 bodies")
    for i, body in enumerate(bodies):
        require(isinstance(body, Body), f"bodies[{i}]", type(body).__name__, "must be a Body")
    names = [b.name for b in bodies]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    require(not duplicates, "bodies", names, f"names must be unique; repeated: {duplicates}")

    positions, objects, statuses, surfaces, edges, faces, face_obj = [], [], [], [], [], [], []
    offsets = [0]
    for b, body in enumerate(bodies):
        rule = edge_rule if edge_rule is not None else (body.edge_rule or "faces")
        where = f"body {body.name!r}"
        if body.n_interior:
            require(bool(body.mesh.is_watertight), f"{where}: mesh", body.mesh,
                    "must be watertight when interior points are given")  # fmt: skip
            require(rule != "faces", f"{where}: edge_rule", rule,
                    "'faces' joins surface vertices only and would leave the interior points "
                    "unconnected; use 'tetrahedra' or ('distance', threshold)")  # fmt: skip
        if rule == "tetrahedra":
            require(bool(body.mesh.is_watertight), f"{where}: mesh", body.mesh,
                    "must be watertight for the 'tetrahedra' edge rule")  # fmt: skip
        surf = body.world_vertices
        pts = surf if body.interior is None else np.vstack((surf, body.interior))
        nv, n = len(surf), len(pts)
        try:
            fixed = fixed_mask(pts, body.fixed)
        except InputError as exc:
            raise InputError(f"{where}: {exc}") from None
        body_faces = np.asarray(body.mesh.faces, dtype=np.int64)
        if rule == "faces":
            local = edges_from_faces(body_faces)
        elif rule == "tetrahedra":
            local = edges_from_tetrahedra(pts, body.world_mesh)
        else:
            local = edges_within_distance(pts, rule[1])
        start = offsets[-1]
        positions.append(pts)
        objects.append(np.full(n, b, dtype=np.int64))
        statuses.append((~fixed).astype(np.int64))
        surfaces.append(np.arange(n) < nv)
        edges.append(local + start)
        faces.append(body_faces + start)
        face_obj.append(np.full(len(body_faces), b, dtype=np.int64))
        offsets.append(start + n)

    return Assembly(
        rest_positions=_readonly(np.vstack(positions)),
        object_index=_readonly(np.concatenate(objects)),
        status=_readonly(np.concatenate(statuses)),
        internal_edges=_readonly(np.vstack(edges).astype(np.int64)),
        faces=_readonly(np.vstack(faces)),
        face_object=_readonly(np.concatenate(face_obj)),
        surface=_readonly(np.concatenate(surfaces)),
        materials=tuple(b.material for b in bodies),
        names=tuple(names),
        offsets=_readonly(np.asarray(offsets, dtype=np.int64)),
    )


def paper_scene(
    rigid_sphere: bool = False,
    interior: bool = True,
    edge_rule: EdgeRule = "tetrahedra",
    k_sphere: float = 3.0,
    k_cube: float = 1.0,
    h: float = 0.0,
) -> list[Body]:
    """The scene of section 3: a sphere (r = 45) pushed 15.3 units into a cube (edge 90).

    The cube is centred at :data:`PAPER_CUBE_CENTRE` (bottom face z = 0), the sphere at
    :data:`PAPER_SPHERE_CENTRE`, so it penetrates 17 % of its diameter. Fixed ("held by two
    hands"): the cube's upper half ``z >= 45`` and the sphere's lower half ``z <= -29.7``, or the
    whole sphere when ``rigid_sphere`` (Figure 7). Interior points: a grid of spacing 11.25 offset
    by half a spacing from each body's centre, at least :data:`PAPER_INTERIOR_MARGIN` from the
    surface (160 in the sphere, 512 in the cube).

    Parameters
    ----------
    rigid_sphere : bool
        Fix every sphere node (Figure 7).
    interior : bool
        Add the interior grids.
    edge_rule : "tetrahedra", "faces" or ("distance", threshold)
        Stored on both bodies (used by :func:`assemble` unless it is given a rule); "faces"
        requires ``interior=False``.
    k_sphere, k_cube, h : float
        Materials (Figure 6: ``k_sphere / k_cube = 3``, ``h = 0``).

    Returns
    -------
    list of Body
        ``[sphere, cube]``.

    Examples
    --------
    >>> sphere, cube = paper_scene(interior=False, edge_rule="faces")
    >>> sphere.n_nodes, cube.n_nodes, sphere.fixed, cube.fixed
    (1026, 1538, 'z <= -29.7', 'z >= 45.0')
    """
    rule = _check_edge_rule(edge_rule)
    require(isinstance(rigid_sphere, bool), "rigid_sphere", rigid_sphere, "must be a bool")
    require(isinstance(interior, bool), "interior", interior, "must be a bool")
    require(not (interior and rule == "faces"), "edge_rule", edge_rule,
            "'faces' leaves interior points unconnected: pass interior=False")  # fmt: skip
    sphere_mesh, cube_mesh = paper_sphere(), paper_cube()
    s_in = c_in = None
    if interior:
        half = (PAPER_INTERIOR_SPACING / 2.0,) * 3
        placed_s = sphere_mesh.copy()
        placed_s.apply_translation(PAPER_SPHERE_CENTRE)
        placed_c = cube_mesh.copy()
        placed_c.apply_translation(PAPER_CUBE_CENTRE)
        s_in = interior_grid(placed_s, PAPER_INTERIOR_SPACING, half, PAPER_INTERIOR_MARGIN)
        c_in = interior_grid(placed_c, PAPER_INTERIOR_SPACING, half, PAPER_INTERIOR_MARGIN)
    sphere = Body(
        "sphere",
        sphere_mesh,
        Material(k_sphere, h),
        fixed="all" if rigid_sphere else f"z <= {PAPER_SPHERE_CENTRE[2]}",
        interior=s_in,
        translation=PAPER_SPHERE_CENTRE,
        edge_rule=rule,
    )
    cube = Body(
        "cube",
        cube_mesh,
        Material(k_cube, h),
        fixed=f"z >= {PAPER_CUBE_CENTRE[2]}",
        interior=c_in,
        translation=PAPER_CUBE_CENTRE,
        edge_rule=rule,
    )
    return [sphere, cube]
