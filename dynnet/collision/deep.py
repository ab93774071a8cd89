"""Deep contacts: a vertex whose closest point lies on the far side of the other body.

Not in the paper (its ``Cv``, section 2.2, is the nearest vertices, "usually shortest, but not
always"). The closest surface point of a vertex inside another body is the right correspondence
while the vertex is shallow. A vertex pressed more than half-way through the other body is closer
to its *far* side, and moving it there pulls it through the other body: it tears through
(benchmarks/README.md, issue 10: ``two-spheres@3x`` and ``paper@3x`` on the direct solver ended
with 62-94 eps1 deep vertices and 688-4264 edge-triangle crossings).

The rule (:func:`redirect`), after Hermann, Faure and Raffin, "Ray-traced collision detection for
deformable bodies" (GRAPP 2008), who cast a ray from each vertex inside the other body along its
own inward normal to the other body's surface:

1. *suspect*: a row deeper inside the other body than its triangle's longest edge
   (``-g > h``) whose direction ``n`` (the other surface's normal at the closest point) points
   the way of the vertex's own outward normal ``m``, ``n . m > FAR_SIDE``. Within a contact
   they oppose (``n . m`` near -1: the vertex is pushed back the way its surface faces the other
   body); at a sharp edge of the vertex's own body pressed into the other a little off its
   face they can agree while the vertex is shallow (a box's edge a tenth of its faces from the
   other box's side), and the closest point is then the right one. No row of the built-in
   scenarios at 1x is a suspect (none is redirected: the 1x results are unchanged);
2. *the ray*: from the vertex along ``-m``, its first crossing of the other body's surface (where
   it leaves that body) and of its own surface (the triangles at the vertex not counted);
3. *redirected* when the ray leaves the other body first: that surface lies within the vertex's
   own body, it is the surface the vertex passed through on its way in. The row then corresponds
   to that exit point (its triangle and weights), with the detector's direction there and the gap
   along it (negative). Otherwise (the ray leaves the vertex's own body first: a vertex on the
   back of a body pressed in, whose closest point is the entry side) the row keeps its closest
   point.
"""

from __future__ import annotations

import numpy as np

from dynnet.collision.base import Correspondences, Topology

#: A row is redirected when the other surface's normal at its closest point and the vertex's own
#: normal make less than 60 degrees (``n . m`` above this): its closest point is on the far side.
#: Within a shallow contact they oppose (``n . m`` near -1); at its rim they are near 90 degrees.
FAR_SIDE = 0.5

#: Barycentric slack of a ray's hit (a ray through an edge or a corner of the mesh).
_EDGE = 1e-9

#: Ray-triangle pairs tested at once (bounds the temporary memory).
_CHUNK = 1 << 18


def first_exits(origins: np.ndarray, directions: np.ndarray, positions: np.ndarray,
                faces: np.ndarray, skip: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """The first crossing of each ray ``origins[r] + t directions[r]``, ``t > 0``, with the
    triangles ``faces`` (Moeller-Trumbore, every triangle tried), not counting the triangles
    that have node ``skip[r]`` as a corner (the ray's own vertex).

    Returns ``(face, bary, t)``: the local index of the triangle hit (-1 where none), the
    barycentric weights of the hit point ``(k, 3)`` and its ``t`` (inf where none).
    """
    k = len(origins)
    best_t = np.full(k, np.inf)
    best_face = np.full(k, -1, dtype=np.int64)
    best_bary = np.zeros((k, 3))
    a, b, c = positions[faces[:, 0]], positions[faces[:, 1]], positions[faces[:, 2]]
    e1, e2 = b - a, c - a
    per = max(1, _CHUNK // max(len(faces), 1))
    for start in range(0, k, per):
        o = origins[start : start + per, None, :]
        d = directions[start : start + per, None, :]
        p = np.cross(d, e2[None])
        det = np.einsum("rfx,fx->rf", p, e1)
        ok = np.abs(det) > 1e-14
        inv = 1.0 / np.where(ok, det, 1.0)
        s = o - a[None]
        u = np.einsum("rfx,rfx->rf", s, p) * inv
        q = np.cross(s, e1[None])
        v = np.einsum("rfx,rfx->rf", d, q) * inv
        t = np.einsum("fx,rfx->rf", e2, q) * inv
        # a ray through an edge or a corner hits its triangles within rounding
        hit = ok & (u >= -_EDGE) & (v >= -_EDGE) & (u + v <= 1 + _EDGE) & (t > 0)
        if skip is not None:
            own = skip[start : start + per, None, None] == faces[None]
            hit &= ~own.any(axis=2)
        t = np.where(hit, t, np.inf)
        face = np.argmin(t, axis=1)
        rows = np.arange(len(face))
        tt = t[rows, face]
        found = np.isfinite(tt)
        sl = slice(start, start + len(face))
        best_t[sl] = tt
        best_face[sl] = np.where(found, face, -1)
        uu, vv = u[rows, face], v[rows, face]
        bary = np.clip(np.stack([1 - uu - vv, uu, vv], axis=1), 0.0, None)
        bary /= bary.sum(axis=1, keepdims=True)
        best_bary[sl] = np.where(found[:, None], bary, 0.0)
    return best_face, best_bary, best_t


def far_side(found: Correspondences, own_normals: np.ndarray, sizes: np.ndarray) -> np.ndarray:
    """``(c,) bool``: the rows deeper inside the other body than their triangle's longest edge
    (``-gap > sizes``) whose direction points the way of the vertex's own normal
    (``n . m > FAR_SIDE``): their closest point may be on the far side."""
    facing = np.einsum("ij,ij->i", found.normals, own_normals)
    return (-found.gaps > sizes) & (facing > FAR_SIDE)


def turned(found: Correspondences, previous: Correspondences | None, positions: np.ndarray,
           face_object: np.ndarray) -> np.ndarray:  # fmt: skip
    """``(c,) bool``: the rows inside the other body whose vertex's last row (``previous``: the
    last round's or outer iteration's answer) on the same other object was deep (deeper than its
    triangle's longest edge) and pointed against this row's direction: it was redirected, and
    stays a suspect while it is inside (it does not switch back and forth as its depth passes its
    triangle's size)."""
    out = np.zeros(len(found), dtype=bool)
    if (previous is None or not len(previous) or previous.normals is None
            or len(previous.targets) != 3 * len(previous)):  # fmt: skip
        return out
    at = np.minimum(np.searchsorted(previous.vertices, found.vertices), len(previous) - 1)
    old = previous.faces[at]
    valid = (previous.vertices[at] == found.vertices) & (old >= 0) & (old < len(face_object))
    old = np.where(valid, old, 0)
    opposed = np.einsum("ij,ij->i", previous.normals[at], found.normals) < 0
    was_deep = -previous.gaps[at] > longest_edges(positions, previous.targets.reshape(-1, 3)[at])
    same = face_object[old] == face_object[found.faces]
    return valid & same & opposed & was_deep & (found.gaps < 0)


def longest_edges(positions: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """``(c,)``: the longest edge of each triangle ``(c, 3)`` node ids."""
    corners = positions[triangles]
    edges = corners - np.roll(corners, 1, axis=1)
    return np.sqrt(np.einsum("cka,cka->ck", edges, edges)).max(axis=1)


def redirect(found: Correspondences, positions: np.ndarray, topology: Topology,
             previous: Correspondences | None, normals_at, vertex_normals
             ) -> Correspondences:  # fmt: skip
    """``found`` with its far-side rows (:func:`far_side`) on the other body's surface where the
    ray along the vertex's own inward normal leaves it, where that exit lies within the vertex's
    own body along the ray (it leaves the other body before its own: the surface it passed
    through); see the module doc.

    ``previous``: the detector's last answer, or None (its redirected rows stay suspects,
    :func:`turned`). ``normals_at(face, bary) -> (k, 3)``: the detector's contact direction at
    a surface point (its smoothed normal); ``vertex_normals(vertices) -> (k, 3)``: unit outward
    normals of the vertices on their own surface (the angle-weighted pseudo-normals). A row
    keeps its closest
    point where the ray finds no such exit or the exit would not put the vertex inside
    (``n . (x - c) >= 0``).
    """
    if not len(found) or found.normals is None or len(found.targets) != 3 * len(found):
        return found
    faces_all = topology.faces
    own = vertex_normals(found.vertices)
    sizes = longest_edges(positions, faces_all[found.faces])
    suspect = far_side(found, own, sizes) | turned(found, previous, positions, topology.face_object)
    rows = np.flatnonzero(suspect)
    if not rows.size:
        return found
    face = found.faces.copy()
    weights = found.weights.reshape(-1, 3).copy()
    normals = found.normals.copy()
    gaps = found.gaps.copy()
    other = topology.face_object[face[rows]]
    mine = topology.object_index[found.vertices[rows]]
    for obj, body in {(int(a), int(b)) for a, b in zip(other, mine, strict=True)}:
        these = rows[(other == obj) & (mine == body)]
        face_ids = np.flatnonzero(topology.face_object == obj)
        vertex = found.vertices[these]
        x = positions[vertex]
        local, bary, t_other = first_exits(x, -own[these], positions, faces_all[face_ids])
        # the other surface it passed through lies within its own body along the ray
        own_faces = faces_all[topology.face_object == body]
        _, _, t_own = first_exits(x, -own[these], positions, own_faces, vertex)
        hit = (local >= 0) & (t_other < t_own)
        these, bary, hit_face = these[hit], bary[hit], face_ids[local[hit]]
        if not these.size:
            continue
        tri = positions[faces_all[hit_face]]
        point = np.einsum("rk,rkx->rx", bary, tri)
        n = normals_at(hit_face, bary)
        g = np.einsum("ij,ij->i", n, positions[found.vertices[these]] - point)
        keep = g < 0
        r = these[keep]
        face[r], weights[r], normals[r], gaps[r] = hit_face[keep], bary[keep], n[keep], g[keep]
    return Correspondences(found.vertices, found.offsets, faces_all[face].reshape(-1),
                           weights.reshape(-1), face, normals, gaps)  # fmt: skip
