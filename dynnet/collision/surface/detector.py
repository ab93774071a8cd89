"""The surface-point detector (section 2.2's ``CollisionDetection()`` of the
converging mode): each surface vertex in or near another object corresponds to its
closest point there, with the normal and the gap."""

from __future__ import annotations

import itertools

import numpy as np
from scipy.spatial import cKDTree

from dynnet.collision import deep, geometry
from dynnet.collision.base import Correspondences, Topology
from dynnet.collision.surface.closest import (
    _closest_brute_force,
    _closest_points,
    _corners,
    _cross,
    _norm2,
    _pick,
    _tie_tolerance,
)
from dynnet.collision.surface.lists import (
    _EXACT_BACKENDS,
    _INSIDE,
    _OUTSIDE,
    _SLACK,
    _UNKNOWN,
    SKIN_FRACTION,
    _Body,
    _Chain,
    _chain_part,
    _combine,
    _Epoch,
    _inside,
    _Lists,
    _merge,
    _rows,
    _Static,
    _stayed_off,
    _stayed_off_since,
)
from dynnet.collision.surface.normals import (
    NORMALS,
    _Adjacency,
    _adjacency,
    _kept,
    _signs,
    _smooth_normals,
    _unit_rows,
    _vertex_pseudo_normals,
)
from dynnet.errors import require

__all__ = ["DEEP", "SurfacePointDetector"]


#: the correspondence of a vertex whose closest point is on the far side of the other body:
#: that closest point, or the exit of the ray along its own inward normal (dynnet.collision.deep)
DEEP = ("closest", "ray")


class SurfacePointDetector:
    """Closest points on the other objects' current surfaces, with a contact band (section 2.2).

    Parameters
    ----------
    band : float
        Vertices outside the other body but closer than this to its surface stay in contact
        (>= 0; 0 gives the paper's "only penetrating vertices").
    hysteresis : float
        Keep last round's triangle while it is within this distance of the closest (>= 0).
    backend : str
        The inside-test backend of :func:`dynnet.collision.geometry.inside`.
    fast : bool
        ``True``: the certified neighbour lists of the module notes (same answer). ``False``: the
        plain :meth:`reference` (every vertex against every triangle).
    skin : float, optional
        The neighbour lists' skin (a distance > 0): longer lists, built less often. Default:
        :data:`SKIN_FRACTION` of the median surface edge length.
    normals : {"smooth", "feature"}
        The contact direction: the other surface's smoothed normal at the closest point
        (continuous over edges and corners; the default), or the gradient of the signed distance,
        ``(x - c) / |x - c|`` with its sign (see the module notes, "Edges and corners").

    Notes
    -----
    Only surface vertices are tested, each against every other object's surface; a vertex near
    two objects corresponds to the one with the smaller gap. ``builds`` counts the neighbour
    lists' builds.

    Examples
    --------
    >>> import trimesh
    >>> from dynnet import DynamicNetwork, Material
    >>> a, b = trimesh.creation.box(extents=(2, 2, 2)), trimesh.creation.box(extents=(1, 1, 1))
    >>> P = np.vstack([a.vertices, b.vertices + [0, 0, 1.4]])
    >>> net = DynamicNetwork.from_arrays(P, [0] * 8 + [1] * 8, [1] * 16, [],
    ...                                  Material(1.0), faces=np.vstack([a.faces, b.faces + 8]))
    >>> found = SurfacePointDetector(band=0.0)(net.rest_positions, net.topology)
    >>> found.vertices, np.round(found.gaps, 6)
    (array([ 8, 10, 12, 14]), array([-0.1, -0.1, -0.1, -0.1]))
    >>> found.normals[0]
    array([0., 0., 1.])
    """

    #: the rows are valid ``Cv`` by construction (tests/test_detectors.py checks them with
    #: ``Correspondences.validate``), so the scheduler does not validate them again each round
    certified = True

    wants_previous = True

    def __init__(
        self,
        band: float = 0.0,
        hysteresis: float = 0.0,
        backend: str = "auto",
        *,
        fast: bool = True,
        skin: float | None = None,
        normals: str = "smooth",
        deep: str = "closest",
    ):
        for name, value in (("band", band), ("hysteresis", hysteresis)):
            require(isinstance(value, (int, float)) and np.isfinite(value) and value >= 0,
                    name, value, "must be a finite distance >= 0")  # fmt: skip
        require(backend in ("auto",) + geometry.INSIDE_BACKENDS, "backend", backend,
                f"one of {('auto',) + geometry.INSIDE_BACKENDS}")  # fmt: skip
        require(isinstance(fast, bool), "fast", fast, "must be a bool")
        require(skin is None or (isinstance(skin, (int, float)) and np.isfinite(skin) and skin > 0),
                "skin", skin, "must be None or a finite distance > 0")  # fmt: skip
        self.band = float(band)
        self.hysteresis = float(hysteresis)
        self.backend = backend
        self.fast = fast
        self.skin = None if skin is None else float(skin)
        require(normals in NORMALS, "normals", normals, f"one of {NORMALS}")
        self.normals = normals
        require(deep in DEEP, "deep", deep, f"one of {DEEP}")
        self.deep = deep
        self._static: _Static | None = None
        self._adjacency: tuple[Topology, _Adjacency] | None = None
        self._epoch: _Epoch | None = None
        self.builds = 0

    def __call__(
        self,
        positions: np.ndarray,
        topology: Topology,
        previous: Correspondences | None = None,
    ) -> Correspondences:
        if topology.faces is None or topology.face_object is None:
            topology.object_faces(0)  # raises the "needs faces" error
        positions = topology.check_positions(positions)
        if not self.fast:
            return self.reference(positions, topology, previous)
        static = self._static_for(topology, positions)
        epoch = self._epoch
        if epoch is None or epoch.static is not static or epoch.positions.shape != positions.shape:
            epoch = self._build(static, positions, None)
        moved = positions - epoch.positions
        moved = np.sqrt(np.einsum("ij,ij->i", moved, moved))
        # While 4 D <= skin everything is certified; beyond, vertex by vertex (and a posteriori
        # for the closest triangles), else the lists are built again.
        certain = 4.0 * float(moved[static.watched].max(initial=0.0)) + epoch.slack <= epoch.skin
        if not certain and not self._still_valid(static, epoch, moved):
            epoch, moved, certain = self._build(static, positions, epoch), None, True
        given, previous = previous, (previous if self._keeps(previous) else None)
        if moved is None:
            moved = np.zeros(positions.shape[0])
        found = self._evaluate(static, epoch, positions, moved, previous, certain)
        if found is None:  # a closest triangle may lie outside its list
            epoch = self._build(static, positions, epoch)
            found = self._evaluate(static, epoch, positions, np.zeros(positions.shape[0]),
                                   previous, True)  # fmt: skip
        return self._deep(found, positions, topology, given)

    def _deep(self, found: Correspondences, positions, topology: Topology,
              previous: Correspondences | None) -> Correspondences:  # fmt: skip
        """The far-side rows on the ray's exit (``deep="ray"``, :mod:`dynnet.collision.deep`)."""
        if self.deep == "closest":
            return found
        faces, adjacency = topology.faces, self._adjacency_for(topology)
        return deep.redirect(
            found, positions, topology, previous,
            lambda face, bary: _smooth_normals(positions, faces, adjacency, face, bary),
            lambda vertices: _unit_rows(_vertex_pseudo_normals(positions, faces, adjacency,
                                                               vertices)),
        )  # fmt: skip

    def _still_valid(self, static: _Static, epoch: _Epoch, moved: np.ndarray) -> bool:
        """Whether the vertices without lists are still certainly out of contact."""
        for body, lists in zip(static.bodies, epoch.lists, strict=True):
            reach = float(moved[body.nodes].max())
            # untracked: were farther than band + skin from B's box
            if lists.untracked.size and not (
                float(moved[lists.untracked].max()) + reach + epoch.slack < epoch.skin
            ):
                return False
            # far: outside and farther than the band
            if lists.far.size and not np.all(
                lists.far_lower - moved[lists.far] - reach > self.band + epoch.slack
            ):
                return False
        return True

    # --- the reference ------------------------------------------------------------------------

    def reference(
        self,
        positions: np.ndarray,
        topology: Topology,
        previous: Correspondences | None = None,
        closest: str = "brute",
    ) -> Correspondences:
        """The plain definition of the answer (``fast=False``), object by object.

        ``closest``: ``"brute"`` tries every triangle (the definition, with its tie rule);
        ``"auto"``, ``"igl"`` or ``"numpy"`` take the closest triangle from
        :func:`~dynnet.collision.geometry.closest_points_on_triangles` instead, whose ties are
        broken otherwise (exactly equal distances only, or by libigl): equally close faces may
        differ. ``"auto"`` is this detector before it had a fast path.
        """
        require(closest in ("brute", "auto", "igl", "numpy"), "closest", closest,
                "one of 'brute', 'auto', 'igl', 'numpy'")  # fmt: skip
        faces_all = topology.faces
        if faces_all is None or topology.face_object is None:
            topology.object_faces(0)  # raises the "needs faces" error
        positions = topology.check_positions(positions)
        keep_previous = self._keeps(previous)
        adjacency = self._adjacency_for(topology)
        found = []
        for other in range(topology.n_objects):
            face_ids = np.flatnonzero(topology.face_object == other)
            faces = faces_all[face_ids]
            lower, upper = geometry.bounding_box(positions, faces, pad=self.band)
            candidates = np.flatnonzero(
                topology.surface
                & (topology.object_index != other)
                & geometry.in_box(positions, lower, upper)
            )
            if candidates.size == 0:
                continue
            points = positions[candidates]
            if closest == "brute":
                local, bary, d2 = _closest_brute_force(points, positions, faces)
            else:
                local = geometry.closest_points_on_triangles(points, positions, faces,
                                                             backend=closest)[0]  # fmt: skip
                d2, bary = _closest_points(points, *_corners(positions, faces, local), True)
            a, b, c = _corners(positions, faces, local)
            near = bary[:, 0:1] * a + bary[:, 1:2] * b + bary[:, 2:3] * c
            within = d2 < self.band**2 if self.band > 0 else np.zeros(len(points), dtype=bool)
            inner = geometry.inside(points, positions, faces, backend=self.backend)
            contact = inner | within
            face = face_ids[local]
            sign = np.zeros(len(points))
            sign[contact] = _signs(positions, faces_all, adjacency, points[contact],
                                   face[contact], bary[contact], near[contact],
                                   (inner & ~within)[contact])  # fmt: skip
            if keep_previous:
                face, bary, near = self._keep_previous(candidates, points, positions, face_ids,
                                                       previous, faces_all, face, bary, d2, near,
                                                       sign, contact)  # fmt: skip
            found.append(_rows(candidates, points, positions, faces_all, adjacency, face, bary,
                               near, contact, sign, self.normals))  # fmt: skip
        return self._deep(_combine(found, faces_all), positions, topology, previous)

    def _adjacency_for(self, topology: Topology) -> _Adjacency:
        """The topology's edge and vertex adjacency (:class:`_Adjacency`), built once."""
        cached = self._adjacency
        if cached is None or cached[0] is not topology:
            faces = np.asarray(topology.faces, dtype=np.int64)
            self._adjacency = cached = (topology, _adjacency(faces, topology.n_nodes))
        return cached[1]

    def _keeps(self, previous) -> bool:
        return bool(
            self.hysteresis > 0 and previous is not None and previous.on_surface and len(previous)
        )

    def _keep_previous(self, candidates, points, positions, face_ids, previous, faces_all, face,
                       bary, d2, near, sign, contact):  # fmt: skip
        """The rows in ``contact`` whose last round's triangle :func:`_kept` keeps, on it."""
        face, bary, near = face.copy(), bary.copy(), near.copy()
        row = np.searchsorted(previous.vertices, candidates)
        row = np.minimum(row, max(len(previous) - 1, 0))
        had = (previous.vertices[row] == candidates) & contact if len(previous) else row < 0
        old_face = previous.faces[row[had]]
        slot = np.searchsorted(face_ids, old_face)
        slot = np.minimum(slot, len(face_ids) - 1)
        same_object = face_ids[slot] == old_face
        rows = np.flatnonzero(had)[same_object]
        if rows.size == 0:
            return face, bary, near
        old = face_ids[slot[same_object]]
        old_d2, old_bary = _closest_points(points[rows], *_corners(positions, faces_all, old), True)
        keep, old_near = _kept(self.hysteresis, points[rows], positions, faces_all, old, old_bary,
                               old_d2, d2[rows], sign[rows])  # fmt: skip
        r = rows[keep]
        face[r], bary[r], near[r] = old[keep], old_bary[keep], old_near[keep]
        return face, bary, near

    # --- the fast path ------------------------------------------------------------------------

    def _static_for(self, topology: Topology, positions: np.ndarray) -> _Static:
        static = self._static
        if static is not None and static.topology is topology:
            return static
        faces_all = np.asarray(topology.faces, dtype=np.int64)
        face_object = np.asarray(topology.face_object)
        surface = np.asarray(topology.surface, dtype=bool)
        objects = np.asarray(topology.object_index)
        bodies = []
        for other in range(topology.n_objects):
            face_ids = np.flatnonzero(face_object == other)
            if face_ids.size == 0:
                continue
            faces = faces_all[face_ids]
            nodes = np.unique(faces)
            closed = geometry.is_closed(faces)
            backend = geometry.resolve_backend(self.backend, closed=closed)
            bodies.append(_Body(
                index=other, face_ids=face_ids, faces=faces, nodes=nodes,
                local=np.searchsorted(nodes, faces),
                others=np.flatnonzero(surface & (objects != other)), backend=backend,
                carry=closed and backend in _EXACT_BACKENDS,
            ))  # fmt: skip
        watched = np.union1d(np.flatnonzero(surface), faces_all.reshape(-1))
        face_body = np.full(faces_all.shape[0], -1, dtype=np.int64)
        for i, body in enumerate(bodies):
            face_body[body.face_ids] = i
        columns = tuple(np.ascontiguousarray(faces_all[:, k]) for k in range(3))
        edges = positions[faces_all] - positions[faces_all[:, [1, 2, 0]]]
        edge = float(np.median(np.sqrt(np.einsum("fcx,fcx->fc", edges, edges)))) if len(
            faces_all) else 0.0  # fmt: skip
        skin = SKIN_FRACTION * edge if edge > 0 else 1.0
        unique = len(bodies) <= 1 or (len(bodies) == 2 and topology.n_objects == 2)
        static = _Static(topology, tuple(bodies), watched, face_body, columns, skin, unique)
        self._static, self._epoch = static, None
        return static

    def _build(self, static: _Static, positions: np.ndarray, old: _Epoch | None) -> _Epoch:
        """New neighbour lists at ``positions`` (carrying inside statuses from ``old``)."""
        self.builds += 1
        watched = positions[static.watched]
        scale = (
            float(np.ptp(watched, axis=0).max() + np.abs(watched).max()) if len(watched) else 1.0
        )
        slack = _SLACK * scale
        skin = static.skin if self.skin is None else self.skin
        lists = tuple(
            self._build_lists(body, positions, skin, slack,
                              None if old is None else (old.lists[i], old.positions, old.skin,
                                                        _chain_part(old, i)))
            for i, body in enumerate(static.bodies)
        )  # fmt: skip
        merged = _merge(static, lists)
        x0 = positions.copy()
        chain = _Chain(x0, merged.dist, merged.d0, merged.f0, merged.status.copy())
        self._epoch = _Epoch(static, x0, skin, slack, lists, merged, chain)
        return self._epoch

    def _build_lists(self, body: _Body, X, skin, slack, old) -> _Lists:
        band = self.band
        limit = band + skin + slack  # farther (and outside): no list
        vertices = X[body.nodes]
        lo, hi = vertices.min(axis=0), vertices.max(axis=0)
        queries = X[body.others]
        box = geometry.in_box(queries, lo - (band + skin), hi + (band + skin))
        tracked, untracked = body.others[box], body.others[~box]
        t = tracked.size
        none = np.zeros(0, np.int64)
        if t == 0:
            return _Lists(tracked, np.zeros(0), np.zeros(0, np.int8), none, np.zeros(0), none,
                          none, none, np.zeros(0), untracked, none, np.zeros(0))  # fmt: skip
        points = X[tracked]
        a, b, c = X[body.faces[:, 0]], X[body.faces[:, 1]], X[body.faces[:, 2]]
        centre = (a + b + c) / 3.0
        radius = np.sqrt(np.maximum(np.maximum(_norm2(a - centre), _norm2(b - centre)),
                                    _norm2(c - centre)))  # fmt: skip
        widest = float(radius.max())
        unit = _cross(b - a, c - a)
        length = np.sqrt(_norm2(unit))
        unit /= np.where(length > 0, length, 1.0)[:, None]
        tree = None

        # Bounds of each distance, inside statuses: from the last build where it tracked the
        # vertex (carried by how far things moved since), else from the nearest centroid (it
        # lies on its triangle: an upper bound; minus the widest triangle: a lower bound).
        status = np.full(t, _UNKNOWN, dtype=np.int8)
        if body.carry:
            status[~geometry.in_box(points, lo, hi)] = _OUTSIDE
        lower = np.full(t, -np.inf)
        upper = np.full(t, np.inf)
        same = np.zeros(t, dtype=bool)
        if old is not None and old[0].tracked.size:
            lists, x0, old_skin, (chain_x, chain_status, chain_upper) = old
            j = np.minimum(np.searchsorted(lists.tracked, tracked), lists.tracked.size - 1)
            same = lists.tracked[j] == tracked
            step = np.sqrt(_norm2(points - x0[tracked]))
            reach = float(np.sqrt(_norm2(vertices - x0[body.nodes])).max())
            lower = np.where(same, lists.lower[j] - step - reach, -np.inf)
            if body.carry:
                carry = (same & (status == _UNKNOWN) & (lists.status[j] != _UNKNOWN)
                         & (lower > slack))  # fmt: skip
                status[carry] = lists.status[j[carry]]
            if lists.near.size:
                k = np.minimum(np.searchsorted(lists.near, j), lists.near.size - 1)
                has = np.flatnonzero(same & (lists.near[k] == j))
                f0 = lists.f0[k[has]]  # last build's closest face: its distance now
                upper[has] = np.sqrt(_closest_points(points[has], a[f0], b[f0], c[f0]))

        def nearest(which):
            nonlocal tree
            if tree is None:
                tree = cKDTree(centre, balanced_tree=False, compact_nodes=False)
            if which.size:
                dc, _ = tree.query(points[which], k=1)
                upper[which] = np.minimum(upper[which], dc)
                lower[which] = np.maximum(lower[which], dc - widest)

        nearest(np.flatnonzero(~same))
        far = (lower > limit) if body.carry else np.zeros(t, dtype=bool)

        def search(which, cap):
            """Closest distances ``d0`` and lists (all faces within ``d0 + skin``) of ``which``
            where ``d0 <= cap``; elsewhere ``d0 = inf`` and the lower bound rises above ``cap``."""
            nearest(which[np.isinf(upper[which])])
            p = points[which]
            reach = np.minimum(upper[which], cap) + skin + slack  # every face within reach
            balls = tree.query_ball_point(p, reach + widest, return_sorted=False)
            counts = np.fromiter(map(len, balls), dtype=np.int64, count=len(balls))
            face = np.fromiter(itertools.chain.from_iterable(balls), dtype=np.int64,
                               count=int(counts.sum()))  # fmt: skip
            row = np.repeat(np.arange(which.size), counts)
            # A lower bound: the height over the face's plane, and the distance in the plane to
            # the disc of radius ``radius`` around its centroid that holds it.
            diff = p[row] - centre[face]
            height2 = np.einsum("ij,ij->i", diff, unit[face]) ** 2
            planar = np.sqrt(np.maximum(_norm2(diff) - height2, 0.0)) - radius[face]
            ok = height2 + np.maximum(planar, 0.0) ** 2 <= reach[row] ** 2
            row, face = row[ok], face[ok]
            dist = np.sqrt(_closest_points(p[row], a[face], b[face], c[face]))
            d0 = np.full(which.size, np.inf)
            f0 = np.full(which.size, -1, dtype=np.int64)
            if row.size:
                present = row[np.r_[True, row[1:] != row[:-1]]]
                dense = np.cumsum(np.r_[False, row[1:] != row[:-1]])  # rows renumbered 0 ..
                pick = _pick(dense, face, dist, np.zeros(present.size))
                d0[present], f0[present] = dist[pick], face[pick]
            bound = np.minimum(d0, reach - slack)
            exact = d0 <= cap
            d0[~exact] = np.inf
            keep = exact[row] & (dist <= d0[row] + skin + slack)
            lower[which] = np.where(exact, d0, np.maximum(lower[which], bound))
            return d0, f0, which[row[keep]], face[keep], dist[keep]

        def test(which):
            """The statuses of ``which`` (off the surface: any batch gives the reference's)."""
            inner = geometry.inside_compact(points[which], vertices, body.local, body.backend)
            status[which] = np.where(inner, _INSIDE, _OUTSIDE)

        # 1. The vertices not certainly far: the closest distance where it is below the far
        #    limit (else they are far too, if outside).
        d0 = np.full(t, np.inf)
        f0 = np.full(t, -1, dtype=np.int64)
        parts = []
        searched = np.flatnonzero(~far)
        if searched.size:
            d, f, r, fc, dist = search(searched, limit if body.carry else np.inf)
            d0[searched], f0[searched] = d, f
            parts.append((r, fc, dist))
        # 2. Inside statuses, carried (the vertex stayed off the surface since the last call or
        #    build) or tested: the far vertices must be outside to be skipped.
        if body.carry:
            far = np.isinf(d0)
            if old is not None and old[0].tracked.size:
                now = np.where(np.isinf(d0), lower, d0)  # a lower bound of the distance now
                # the last call's status, if the vertex stayed off the surface since
                if lists.near.size:
                    k = np.minimum(np.searchsorted(lists.near, j), lists.near.size - 1)
                    has = np.flatnonzero(same & (lists.near[k] == j) & (status == _UNKNOWN))
                    last, known = chain_upper[k[has]], chain_status[k[has]]
                    step = np.sqrt(_norm2(points[has] - chain_x[tracked[has]]))
                    reach = float(np.sqrt(_norm2(vertices - chain_x[body.nodes])).max())
                    stayed = ((known != _UNKNOWN) & (last > slack) & (now[has] > slack)
                              & (last + now[has] > step + reach + slack)
                              & np.isfinite(last))  # fmt: skip
                    status[has[stayed]] = known[stayed]
                # else the last build's (as _stayed_off, the distances now bounded below by the
                # closest one, or the lower bound)
                maybe = np.flatnonzero(same & (status == _UNKNOWN) & (lists.status[j] != _UNKNOWN)
                                       & (now > slack))  # fmt: skip
                if maybe.size:
                    stayed = _stayed_off_since(lists, x0, old_skin, X, body, tracked[maybe],
                                               j[maybe], now[maybe], slack)  # fmt: skip
                    status[maybe[stayed]] = lists.status[j[maybe[stayed]]]
            # the far ones must be known; the others ride along (else tested when needed)
            if np.any(far & (status == _UNKNOWN)):
                test(np.flatnonzero((status == _UNKNOWN) & (d0 > slack)))
            # 3. Far vertices inside need lists too.
            deep = np.flatnonzero(far & (status == _INSIDE))
            if deep.size:
                d, f, r, fc, dist = search(deep, np.inf)
                d0[deep], f0[deep] = d, f
                parts.append((r, fc, dist))
                far[deep] = False
        near_mask = ~far & ~((d0 > limit) & (status == _OUTSIDE))
        near = np.flatnonzero(near_mask)
        row = np.concatenate([part[0] for part in parts]) if parts else none
        face = np.concatenate([part[1] for part in parts]) if parts else none
        dist = np.concatenate([part[2] for part in parts]) if parts else np.zeros(0)
        keep = near_mask[row]
        row, face, dist = row[keep], face[keep], dist[keep]
        order = np.argsort(row * body.faces.shape[0] + face)
        # rows renumbered 0 .. N - 1 in the order of ``near``; faces sorted within a row
        row, face, dist = (np.cumsum(near_mask) - 1)[row[order]], face[order], dist[order]
        return _Lists(tracked, lower, status, near, d0[near], f0[near], row, face, dist,
                      untracked, tracked[~near_mask], lower[~near_mask])  # fmt: skip

    def _evaluate(self, static: _Static, epoch: _Epoch, X, moved, previous, certain):
        """This call's rows: per near vertex, the list entries that can still be the closest.

        Unless ``certain``, None when some closest triangle may lie outside its list.
        """
        m, slack, faces_all = epoch.merged, epoch.slack, static.topology.faces
        if m.vertex.size == 0:
            return _combine([], faces_all)
        columns = static.columns
        face_step = np.maximum(np.maximum(moved[columns[0]], moved[columns[1]]), moved[columns[2]])
        reach = np.array([moved[body.nodes].max() for body in static.bodies])[m.body]
        step = moved[m.vertex]
        active = ~((m.status == _OUTSIDE) & (m.d0 - step - reach > self.band + slack))
        which = np.flatnonzero(active)
        if which.size == 0:
            return _combine([], faces_all)

        # Each entry's distance now is at least its build distance minus both displacements since
        # the build, and at least its last-call bound minus both displacements since then; the
        # closest distance is at most that to the build's (or the last call's) closest face plus
        # the displacements.
        chain = epoch.chain
        if chain.positions is epoch.positions:
            step1, face_step1 = step, face_step
        else:
            moved1 = X - chain.positions
            moved1 = np.sqrt(np.einsum("ij,ij->i", moved1, moved1))
            face_step1 = np.maximum(np.maximum(moved1[columns[0]], moved1[columns[1]]),
                                    moved1[columns[2]])  # fmt: skip
            step1 = moved1[m.vertex]
        lower = np.maximum(m.dist - step[m.row] - face_step[m.face],
                           chain.lower - step1[m.row] - face_step1[m.face])  # fmt: skip
        upper = np.minimum(m.d0 + step + face_step[m.f0],
                           chain.upper + step1 + face_step1[chain.face])  # fmt: skip
        entry = np.flatnonzero(active[m.row] & (lower <= upper[m.row] + slack))
        row = (np.cumsum(active) - 1)[m.row[entry]]
        face = m.face[entry]
        candidates, body, points = m.vertex[which], m.body[which], X[m.vertex[which]]

        # Last round's triangles (hysteresis), where in the same object: found among the pairs,
        # else measured as extra pairs.
        n_pairs = row.size
        p = points[row]
        face_all = face
        if previous is not None:
            j = np.minimum(np.searchsorted(previous.vertices, candidates), len(previous) - 1)
            old = np.asarray(previous.faces)[j]
            valid = (previous.vertices[j] == candidates) & (old >= 0) & (old < faces_all.shape[0])
            rows = np.flatnonzero(valid)
            rows = rows[static.face_body[old[rows]] == body[rows]]
            old_face = old[rows]
            n_faces = faces_all.shape[0]
            key, wanted = row * n_faces + face, rows * n_faces + old_face
            at = np.minimum(np.searchsorted(key, wanted), max(n_pairs - 1, 0))
            found = key[at] == wanted if n_pairs else np.zeros(wanted.size, dtype=bool)
            missing = np.flatnonzero(~found)
            if missing.size:
                at[missing] = n_pairs + np.arange(missing.size)
                p = np.concatenate([p, points[rows[missing]]])
                face_all = np.concatenate([face, old_face[missing]])

        # Distances of the pairs; per row the closest (the tie rule of the reference).
        d2_all, bary_all = _closest_points(p, X[columns[0][face_all]], X[columns[1][face_all]],
                                           X[columns[2][face_all]], barycentric=True)  # fmt: skip
        dist = np.sqrt(d2_all[:n_pairs])
        lower[entry] = dist
        pick = _pick(row, face, dist, _tie_tolerance(points), sorted_faces=True)
        # the faces outside a list are farther than d0 + skin - D_p - D_B
        if not certain and np.any(
            dist[pick] > m.d0[which] + epoch.skin - step[which] - reach[which] - slack
        ):
            return None
        gface, d2, bary = face[pick], d2_all[pick], bary_all[pick]
        best = np.full(m.vertex.size, np.inf)
        best[which] = dist[pick]
        best_face = m.f0.copy()
        best_face[which] = gface
        tri = [X[col[gface]] for col in columns]
        closest = bary[:, 0:1] * tri[0] + bary[:, 1:2] * tri[1] + bary[:, 2:3] * tri[2]

        # Inside statuses: the last call's where the vertex stayed off the surface since (its
        # distances then and now add up to more than the displacements), else the build's (as
        # _stayed_off), else tested, where needed: beyond the band.
        if chain.positions is epoch.positions:
            reach1 = reach
        else:
            reach1 = np.array([moved1[b.nodes].max() for b in static.bodies])[m.body]
        carry = np.array([b.carry for b in static.bodies])[m.body]
        stayed = (carry & (chain.status != _UNKNOWN) & (chain.upper > slack) & (best > slack)
                  & (chain.upper + best > step1 + reach1 + slack) & np.isfinite(chain.upper)
                  & np.isfinite(best))  # fmt: skip
        status = np.where(stayed, chain.status, _UNKNOWN).astype(np.int8)
        within = d2 < self.band**2 if self.band > 0 else np.zeros(which.size, dtype=bool)
        need = np.flatnonzero(~within)
        if need.size:
            w = which[need]
            s = status[w]
            built = np.flatnonzero((s == _UNKNOWN) & (m.status[w] != _UNKNOWN))
            if built.size:
                wb = w[built]
                ok = m.d0[wb] - step[wb] - reach[wb] > slack
                if not ok.all():
                    ok[~ok] = _stayed_off(epoch, X, wb[~ok], best, lower, step, reach)
                s[built[ok]] = m.status[wb[ok]]
            test = need[s == _UNKNOWN]
            for k in np.unique(body[test]):
                rows_k = test[body[test] == k]
                inner_k = _inside(
                    static.bodies[k], X, candidates[rows_k], best[which[rows_k]], slack
                )
                s[np.searchsorted(need, rows_k)] = np.where(inner_k, _INSIDE, _OUTSIDE)
            status[w] = s
        chain.positions, chain.lower, chain.upper, chain.face = X.copy(), lower, best, best_face
        chain.status = status
        inner = status[which] == _INSIDE
        contact = inner | within
        adjacency = self._adjacency_for(static.topology)
        sign = np.zeros(which.size)
        sign[contact] = _signs(X, faces_all, adjacency, points[contact], gface[contact],
                               bary[contact], closest[contact],
                               (inner & ~within)[contact])  # fmt: skip
        if previous is not None and rows.size:
            in_contact = contact[rows]
            rows, old_face, at = rows[in_contact], old_face[in_contact], at[in_contact]
            keep, old_near = _kept(self.hysteresis, points[rows], X, faces_all, old_face,
                                   bary_all[at], d2_all[at], d2[rows], sign[rows])  # fmt: skip
            r = rows[keep]
            gface[r], bary[r], closest[r] = old_face[keep], bary_all[at[keep]], old_near[keep]
        rows = _rows(candidates, points, X, faces_all, adjacency, gface, bary, closest, contact,
                     sign, self.normals)  # fmt: skip
        return _combine([rows], faces_all, unique=static.unique)

    def __repr__(self) -> str:
        return (f"SurfacePointDetector(band={self.band:g}, hysteresis={self.hysteresis:g}, "
                f"normals={self.normals!r})")  # fmt: skip
