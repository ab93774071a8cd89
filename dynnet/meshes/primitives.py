"""Primitive surfaces: the UV sphere, the subdivided box, the cylinder (section 3's shapes)."""

from __future__ import annotations

import numpy as np
import trimesh

from dynnet.limits import mesh_bytes, require_memory
from dynnet.meshes._inputs import _count, _positive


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
