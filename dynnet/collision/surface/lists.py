"""What the detector keeps between rounds: each body's static data, the neighbour
lists of a skin around the contact band and their epochs (rebuilt when a vertex
moved past the skin), the inside tests they cache, and the rows they merge."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dynnet.collision import geometry
from dynnet.collision.base import Correspondences, Topology
from dynnet.collision.surface.closest import _norm2
from dynnet.collision.surface.normals import _normals_and_gaps

__all__ = ["SKIN_FRACTION"]


#: Default skin, as a fraction of the median surface edge length.
SKIN_FRACTION = 0.2


#: Slack of every certified bound, relative to the scene's size plus its largest coordinate:
#: covers the rounding of the distances (and is far above :data:`TIE_TOLERANCE`).
_SLACK = 1e-6


#: Inside status of a tracked vertex.
_UNKNOWN, _OUTSIDE, _INSIDE = -1, 0, 1


#: Inside backends whose answer is the exact winding number of a closed mesh, so it can be carried
#: while a vertex stays off the surface.
_EXACT_BACKENDS = ("crossings", "numpy")


@dataclass(frozen=True, eq=False)
class _Body:
    """What never changes about one object ``B`` as the other surface."""

    index: int
    face_ids: np.ndarray  # (F,) its faces in the topology, sorted
    faces: np.ndarray  # (F, 3) node ids
    nodes: np.ndarray  # sorted node ids its faces use
    local: np.ndarray  # (F, 3) faces renumbered into ``nodes``
    others: np.ndarray  # sorted surface nodes of the other objects (the queries)
    backend: str  # the resolved inside backend
    carry: bool  # inside status may be carried (exact backend on a closed mesh)


@dataclass(frozen=True, eq=False)
class _Static:
    """Per-topology arrays, cached across calls."""

    topology: Topology
    bodies: tuple[_Body, ...]
    watched: np.ndarray  # nodes whose displacement bounds everything (surface and face nodes)
    face_body: np.ndarray  # (f,) each face's index into ``bodies``
    columns: tuple[np.ndarray, np.ndarray, np.ndarray]  # the faces' corners, contiguous
    skin: float  # the default skin (from the first positions)
    unique: bool  # no vertex can have rows against two objects


@dataclass(frozen=True, eq=False)
class _Lists:
    """One object's tracked vertices at a build (see the module notes)."""

    tracked: np.ndarray  # (T,) node ids near B (sorted)
    lower: np.ndarray  # (T,) a lower bound of each one's distance to B at the build
    status: np.ndarray  # (T,) int8 inside status at the build, or _UNKNOWN
    near: np.ndarray  # (N,) index into tracked of the vertices with lists
    d0: np.ndarray  # (N,) their closest distance
    f0: np.ndarray  # (N,) their closest face (index into the body's faces)
    row: np.ndarray  # (E,) list entries: the near vertex (sorted)
    face: np.ndarray  # (E,) the face (index into the body's faces; sorted within a row)
    dist: np.ndarray  # (E,) its distance at the build
    untracked: np.ndarray  # node ids of the other surface vertices not tracked
    far: np.ndarray  # node ids of the tracked vertices without lists (outside, far)
    far_lower: np.ndarray  # a lower bound of their distances at the build


@dataclass(frozen=True, eq=False)
class _Merged:
    """All objects' lists as one set of rows (one per near vertex and object)."""

    vertex: np.ndarray  # (N,) node ids, sorted within each object
    body: np.ndarray  # (N,) index into the static bodies
    status: np.ndarray  # (N,) int8
    d0: np.ndarray  # (N,)
    f0: np.ndarray  # (N,) global face ids
    row: np.ndarray  # (E,) sorted
    face: np.ndarray  # (E,) global face ids, sorted within each row
    dist: np.ndarray  # (E,)


@dataclass(eq=False)
class _Chain:
    """Bounds at the last call, refreshed every call (tighter than the build's as ``D`` grows)."""

    positions: np.ndarray  # the last call's positions
    lower: np.ndarray  # (E,) a lower bound of each entry's distance then
    upper: np.ndarray  # (N,) an upper bound of each row's closest distance then (or inf)
    face: np.ndarray  # (N,) the face it is the distance to (global id)
    status: np.ndarray  # (N,) int8 inside status then, or _UNKNOWN


@dataclass(frozen=True, eq=False)
class _Epoch:
    static: _Static
    positions: np.ndarray  # X0, a copy
    skin: float
    slack: float
    lists: tuple[_Lists, ...]
    merged: _Merged
    chain: _Chain


def _chain_part(epoch: _Epoch, i: int):
    """The last call's positions, statuses and closest distances of body ``i``'s rows."""
    start = int(sum(lists.near.size for lists in epoch.lists[:i]))
    rows = slice(start, start + epoch.lists[i].near.size)
    return epoch.chain.positions, epoch.chain.status[rows], epoch.chain.upper[rows]


def _stayed_off(epoch: _Epoch, X, rows, best, lower, step, reach) -> np.ndarray:
    """Whether each merged row's vertex stayed off the surface on the way from the build's
    positions to these (moving every node along a straight line): then its inside status is the
    build's (the winding number changes only through the surface).

    Along the way its distance to a triangle ``f`` is at least ``dist0 - t R`` and at least
    ``dist1 - (1 - t) R``, ``R`` the largest displacement of the vertex relative to one of ``f``'s
    corners (``t`` from 0 to 1): it stays positive when ``dist0 + dist1 > R`` (both positive).
    ``dist0``: the list's distances (outside the list: more than ``d0 + skin``); ``dist1``: the
    entries' bounds now (the distance itself where measured; outside the list at least the
    closest distance ``best``), ``R``: per entry, else ``D_p + D_B``.
    """
    m, slack, x0 = epoch.merged, epoch.slack, epoch.positions
    d1 = best[rows]
    ok = (d1 > slack) & (m.d0[rows] + epoch.skin + d1 > step[rows] + reach[rows] + slack)
    start, stop = np.searchsorted(m.row, rows), np.searchsorted(m.row, rows, side="right")
    count = stop - start
    entry = np.repeat(start - np.cumsum(count) + count, count) + np.arange(count.sum())
    owner = np.repeat(np.arange(rows.size), count)
    vertex = m.vertex[m.row[entry]]
    relative = X[vertex] - x0[vertex]
    corners = m.face[entry]
    faces = epoch.static.topology.faces
    spread = np.zeros(entry.size)
    for k in range(3):
        corner = faces[corners, k]
        spread = np.maximum(spread, _norm2(relative - (X[corner] - x0[corner])))
    a, b = m.dist[entry], lower[entry]
    fine = (a > slack) & (b > slack) & (a + b > np.sqrt(spread) + slack)
    ok &= np.bincount(owner[~fine], minlength=rows.size) == 0
    return ok


def _stayed_off_since(lists: _Lists, x0, skin, X, body: _Body, vertices, j, now, slack):
    """:func:`_stayed_off` at a build, for the vertices ``tracked[j]`` of the last build's
    ``lists`` (positions ``x0``), ``now`` a lower bound of their distances to ``B`` at ``X``."""
    step = np.sqrt(_norm2(X[vertices] - x0[vertices]))
    reach = float(np.sqrt(_norm2(X[body.nodes] - x0[body.nodes])).max())
    ok = lists.lower[j] + now > step + reach + slack  # every face, absolute displacements
    k = np.minimum(np.searchsorted(lists.near, j), max(lists.near.size - 1, 0))
    listed = np.flatnonzero(lists.near[k] == j) if lists.near.size else np.zeros(0, np.int64)
    if listed.size:
        rows = k[listed]
        # outside the list: farther than d0 + skin at the build
        ok[listed] = lists.d0[rows] + skin + now[listed] > step[listed] + reach + slack
        start = np.searchsorted(lists.row, rows)
        count = np.searchsorted(lists.row, rows, side="right") - start
        entry = np.repeat(start - np.cumsum(count) + count, count) + np.arange(count.sum())
        owner = np.repeat(listed, count)
        relative = X[vertices[owner]] - x0[vertices[owner]]
        spread = np.zeros(entry.size)
        for c in range(3):
            corner = body.faces[lists.face[entry], c]
            spread = np.maximum(spread, _norm2(relative - (X[corner] - x0[corner])))
        fine = lists.dist[entry] + now[owner] > np.sqrt(spread) + slack
        ok &= np.bincount(owner[~fine], minlength=vertices.size) == 0
    return ok & (now > slack)


def _inside(body: _Body, X, vertices, distances, slack) -> np.ndarray:
    """Inside ``body`` or not, for the given (sorted) vertices, as the reference tests them.

    The ``"crossings"`` count may go either way for a vertex exactly on the surface (``distances``
    to it not above ``slack``), depending on the other query points: then it gets the
    reference's, every other vertex in the body's box.
    """
    nodes = X[body.nodes]
    if body.backend != "crossings" or np.all(distances > slack):
        return geometry.inside_compact(X[vertices], nodes, body.local, body.backend)
    lo, hi = nodes.min(axis=0), nodes.max(axis=0)
    batch = body.others[geometry.in_box(X[body.others], lo, hi)]
    where = np.minimum(np.searchsorted(batch, vertices), max(batch.size - 1, 0))
    hit = batch.size > 0 and batch[where] == vertices
    result = np.zeros(vertices.size, dtype=bool)
    if batch.size:
        inner = geometry.inside_compact(X[batch], nodes, body.local, body.backend)
        result[hit] = inner[where[hit]]
    return result


def _rows(candidates, points, positions, faces_all, adjacency, face, bary, closest, contact,
          sign, rule):  # fmt: skip
    """The rows (vertex, face, weights, normal, gap) of the candidates in ``contact``.

    ``face``, ``bary``, ``closest``: each candidate's row triangle (global face id), its
    barycentric weights and the point they give (the closest triangle, or last round's kept by
    :func:`_kept`); ``sign``: :func:`_signs`. Direction (by ``rule``) and gap by
    :func:`_normals_and_gaps`.
    """
    if not contact.any():
        return _empty_rows()
    normal, gap = _normals_and_gaps(positions, faces_all, adjacency, points[contact],
                                    face[contact], bary[contact], closest[contact],
                                    sign[contact], rule)  # fmt: skip
    return candidates[contact], face[contact], bary[contact], normal, gap


def _empty_rows():
    return (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 3)),
            np.zeros(0))  # fmt: skip


def _combine(found, faces_all, unique: bool = False) -> Correspondences:
    """One row per vertex: the object with the smallest gap (ties: lowest face id).

    ``unique``: no vertex has two rows (only two objects, each with faces).
    """
    found = [f for f in found if len(f[0])]
    if not found:
        z = np.zeros((0, 3))
        return Correspondences.on_triangles(
            np.zeros(0, np.int64), z.astype(np.int64), z, np.zeros(0, np.int64), z, np.zeros(0)
        )
    v, f, bary, n, g = (np.concatenate([x[k] for x in found]) for k in range(5))
    if not unique:
        order = np.lexsort((f, g, v))
        keep = order[np.r_[True, v[order][1:] != v[order][:-1]]]
        v, f, bary, n, g = v[keep], f[keep], bary[keep], n[keep], g[keep]
    return Correspondences.on_triangles(v, faces_all[f], bary, f, n, g)


def _merge(static: _Static, lists: tuple[_Lists, ...]) -> _Merged:
    """The objects' lists as one set of rows (global face ids)."""
    parts, offset = [], 0
    for i, (body, one) in enumerate(zip(static.bodies, lists, strict=True)):
        n = one.near.size
        parts.append((one.tracked[one.near], np.full(n, i, dtype=np.int64), one.status[one.near],
                      one.d0, body.face_ids[one.f0], one.row + offset, body.face_ids[one.face],
                      one.dist))  # fmt: skip
        offset += n
    if not parts:
        z, zi = np.zeros(0), np.zeros(0, np.int64)
        return _Merged(zi, zi, np.zeros(0, np.int8), z, zi, zi, zi, z)
    return _Merged(*(np.concatenate([p[k] for p in parts]) for k in range(8)))
