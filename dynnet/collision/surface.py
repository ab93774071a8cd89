"""A detector that corresponds each vertex to a point of the other surface (the converging mode).

The paper's ``Cv`` (section 2.2) maps a penetrating vertex to the nearest *vertices* of the other
object. On meshes whose vertices do not line up, that "depth" contains a sideways offset of about
half a grid spacing (paper-findings item 6). :class:`SurfacePointDetector` maps it instead to the
closest *point* ``c`` of the other surface: the three corners of the hit triangle with barycentric
weights, a unit outward contact direction ``n`` and the signed gap ``g = n . (x - c)`` (< 0 inside).

Two more fixes live here, each a parameter:

* ``band``: a vertex stays in contact while it is inside the other body or closer than ``band`` to
  its surface, so a resolved contact keeps its correspondence instead of flipping every round
  (paper-findings item 7). ``band = 0`` is the paper: only penetrating vertices correspond.
* ``hysteresis``: a vertex keeps last round's triangle while that triangle is within
  ``hysteresis`` of the closest one, its closest point lies in its interior and its normal agrees
  with the vertex's side (:func:`_kept`; without it the contact set can cycle).

Edges and corners
-----------------
The closest point lies in a face's interior, on an edge or on a vertex of the other surface; the
barycentric weights say which (a weight at or below :data:`FEATURE_TOLERANCE` is zero). Then:

* the *sign* ``s``: -1 for a vertex found inside beyond the band (the inside test), else the sign
  of ``p . (x - c)`` with ``p`` the angle-weighted pseudo-normal of that feature (the face's
  normal; an edge's two faces' normals summed; a vertex's faces' normals weighted by their angles
  there; Baerentzen and Aanaes, IEEE TVCG 2005: for a closed surface this is the sign of the
  signed distance, also where a single face's normal gets it wrong, outside a sharp edge);
* the *direction* ``n``, by ``normals``: ``"smooth"`` (the default) the other surface's
  smoothed normal at ``c`` (:func:`_smooth_normals`: the face's normal in its interior, turning
  to the edges' and corners' pseudo-normals within :data:`SMOOTHING` of them, continuous over
  the whole surface); ``"feature"`` the gradient of the signed distance, ``s (x - c) / |x - c|``
  (the pseudo-normal when ``|x - c|`` is below :data:`DIRECTION_TOLERANCE` of a face's size);
* the *gap* ``g = n . (x - c)``, of sign ``s``: ``s |x - c|`` with ``"feature"``, and with
  ``"smooth"`` where the direction is the face's; less where the smoothed normal turns
  (:func:`_normals_and_gaps`).

``"feature"`` turns continuously as a vertex moves around an edge or a corner at a fixed distance,
but not where the distance goes to 0 there (it is undefined at the feature itself, and the rounds
drive contacts to gaps near 0), nor where the closest point jumps between two faces of a dent (a
vertex pressed into a surface dents it around itself; its closest point then hops between the
dent's faces and their normals kick it to and fro): the rounds did not settle on a cube pressed
on its corner, a cylinder across an edge, or four of the seven built-in scenarios. The smoothed
normal depends only on the closest point, is defined on the surface, and changes little when the
closest point hops between neighbouring faces of a shallow dent; measuring the gap along it keeps
the force update's model right where it turns (outside an edge, with the signed distance as the
gap, a vertex held at a margin oscillated slowly): the rounds settle on all of them
(benchmarks/bench_contact_features.py).

The answer
----------
:meth:`SurfacePointDetector.reference` (``fast=False``) is its plain definition. For each object
``B`` and each surface vertex ``x`` of the other objects within ``band`` of ``B``'s bounding box:
the closest triangle of ``B`` (every triangle tried; on ties, which are common where the closest
point lies on an edge or a vertex shared by several triangles, the smallest face index among the
triangles within a relative :data:`TIE_TOLERANCE` of the closest distance); in contact when inside
``B`` (:func:`~dynnet.collision.geometry.inside`) or closer than ``band``; its sign; last round's
triangle instead where :func:`_kept` keeps it; its direction and gap; one row per vertex, the
object with the smallest gap. Both paths measure with one point-triangle kernel
(:func:`_closest_points`, row by row, so a distance is the same number whichever pairs it is
computed with) and give the ``"crossings"`` inside test the same query points (its answer for a
vertex exactly on the surface depends on them): ties, the band, the signs and the hysteresis are
decided alike, and the rows agree to the last bit in practice (the tests ask 1e-9). The edge and
vertex adjacency of the topology (:class:`_Adjacency`) is built once and cached; the normals and
angles come from the current positions, for the rows' triangles only.

How the default is fast (it runs once a round)
----------------------------------------------
Contacts move little between rounds, so it keeps *neighbour lists with a skin* (Verlet lists),
certified by how far the vertices moved since they were built:

* At a *build* (positions ``X0``), every vertex within ``band + skin`` of ``B``'s box gets its
  closest distance ``d0`` and the list of ``B``'s triangles within ``d0 + skin`` of it (a KD-tree
  of the triangles' centroids, conservative point-triangle bounds, then distances). Those outside
  ``B`` and farther than ``band + skin`` get no list.
* A later call measures the displacement ``D_p`` of every vertex since the build (``D`` the
  largest, ``D_B`` the largest of ``B``'s). A triangle's points move at most as far as its
  corners, so a distance changes by at most the vertex's plus the triangle's displacement: the
  triangles outside a list are still farther than ``d0 + skin - D_p - D_B``. The closest one found
  in the list is therefore the closest while it is nearer than that (always while ``4 D <= skin``;
  beyond, checked vertex by vertex, as are the vertices without lists: still out of contact).
  Otherwise the lists are built again. Within a list only the triangles whose lower bound (the
  build's distance, or the last call's, minus the displacements since) is below the closest one's
  upper bound are measured: one or two per vertex.
* Inside or not (needed beyond the band only): the winding number of a closed mesh changes only
  through the surface. Moving every node along a straight line from one set of positions to
  the next, a vertex's distance to a triangle stays above ``dist_before - t R`` and
  ``dist_after - (1 - t) R`` (``R`` its largest displacement relative to the triangle's corners),
  so it never touches the surface when the two distances add up to more than ``R``: it keeps its
  status. Statuses are tested (``"crossings"``, with the reference's query points) when needed
  and unknown, and carried from call to call and from build to build. With a backend that is
  not exact (``"igl"``, ``"embree"``) or an open mesh nothing is carried: the test runs at every
  call for the vertices beyond the band.

The cache belongs to the detector instance (one topology at a time); any positions may be passed,
a big move only costs a build.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from dynnet.collision import deep, geometry
from dynnet.collision.base import Correspondences, Topology
from dynnet.errors import require

#: Two triangles tie when their distances to a vertex differ by less than this, relative to the
#: distance plus the vertex's largest coordinate (far above rounding, far below any real gap).
TIE_TOLERANCE = 1e-9

#: A closest point's barycentric weight at or below this counts as zero: the point lies on the
#: triangle's edge opposite that corner, or (two of them) on its third corner. The point-triangle
#: kernel gives exact zeros off the interior; this only absorbs rounding (a projection that lands
#: on an edge), and misreading a point that near an edge changes neither the sign nor the
#: direction of its contact (see :func:`_pseudo_normals`).
FEATURE_TOLERANCE = 1e-9

#: Below this distance to its closest point, relative to the triangle's longest edge, a vertex
#: counts as on the surface: its contact direction is the feature's pseudo-normal instead of
#: ``(x - c) / |x - c|``.
DIRECTION_TOLERANCE = 1e-6

#: The contact direction rules (:func:`_normals_and_gaps`).
NORMALS = ("smooth", "feature")
#: the correspondence of a vertex whose closest point is on the far side of the other body:
#: that closest point, or the exit of the ray along its own inward normal (dynnet.collision.deep)
DEEP = ("closest", "ray")

#: Width of the smoothed normals' turns, in barycentric weight (:func:`_smooth_normals`): within
#: it of an edge the contact direction turns from the face's normal to the edge's pseudo-normal,
#: within it of a corner (and fading over as much again) to the corner's.
SMOOTHING = 0.1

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

#: Point-triangle pairs measured at once by the reference (bounds memory).
_CHUNK_PAIRS = 1 << 17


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


# --- closest features -------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class _Adjacency:
    """Which faces meet at each edge and at each vertex of the surfaces (per topology).

    Edges are the unordered corner pairs of the faces; a closed manifold surface has two faces at
    every edge, an open one has one at its border (its pseudo-normal is then that face's normal).
    """

    edge_of: np.ndarray  # (f, 3) the edge opposite each corner of each face
    edge_start: np.ndarray  # (e + 1,) offsets into edge_faces
    edge_faces: np.ndarray  # the faces at each edge, edge by edge
    vertex_start: np.ndarray  # (n + 1,) offsets into vertex_faces
    vertex_faces: np.ndarray  # the faces at each vertex, vertex by vertex
    vertex_corner: np.ndarray  # the vertex's corner (0, 1, 2) in each of those faces


def _adjacency(faces: np.ndarray, n_nodes: int) -> _Adjacency:
    """The edge -> faces and vertex -> faces tables of ``faces`` ``(f, 3)``."""
    f = faces.shape[0]
    # the edge opposite corner k joins the other two corners
    pairs = np.stack([faces[:, [1, 2]], faces[:, [2, 0]], faces[:, [0, 1]]], axis=1)  # (f, 3, 2)
    pairs = np.sort(pairs.reshape(-1, 2), axis=1)
    # the edges numbered as np.unique(pairs, axis=0) would, by one integer key per pair (faster)
    unique, edge = np.unique(pairs[:, 0] * np.int64(n_nodes) + pairs[:, 1], return_inverse=True)
    edge = edge.reshape(-1)
    order = np.argsort(edge, kind="stable")
    edge_start = np.searchsorted(edge[order], np.arange(unique.shape[0] + 1))
    corner_face = np.repeat(np.arange(f, dtype=np.int64), 3)
    nodes = faces.reshape(-1)
    by_vertex = np.argsort(nodes, kind="stable")
    vertex_start = np.searchsorted(nodes[by_vertex], np.arange(n_nodes + 1))
    return _Adjacency(edge.reshape(f, 3), edge_start, corner_face[order], vertex_start,
                      corner_face[by_vertex], np.tile(np.arange(3), f)[by_vertex])  # fmt: skip


def _face_normals(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit outward normals of the triangles ``faces`` ``(m, 3)`` (zero for a degenerate one)."""
    a, b, c = positions[faces[:, 0]], positions[faces[:, 1]], positions[faces[:, 2]]
    normal = _cross(b - a, c - a)
    length = np.sqrt(_norm2(normal))
    return normal / np.where(length > 0, length, 1.0)[:, None]


def _gather(start: np.ndarray, items: np.ndarray, keys: np.ndarray):
    """The items ``items[start[k]:start[k + 1]]`` of every key, and the row each belongs to."""
    first, count = start[keys], start[keys + 1] - start[keys]
    owner = np.repeat(np.arange(keys.size), count)
    at = np.repeat(first - np.cumsum(count) + count, count) + np.arange(int(count.sum()))
    return owner, at


def _pseudo_normals(positions, faces_all, adjacency: _Adjacency, face, bary) -> np.ndarray:
    """The angle-weighted pseudo-normal (not normalised) of the feature each point lies on.

    Baerentzen and Aanaes, "Signed distance computation using the angle weighted pseudonormal"
    (IEEE TVCG 11(3), 2005): a point of face ``face`` with barycentric weights ``bary`` lies on
    the face's interior (all weights above :data:`FEATURE_TOLERANCE`), on the edge opposite the
    one corner whose weight is not (its pseudo-normal: the sum of the unit normals of the faces
    at the edge, each weighted by its angle pi), or on the corner whose weight is the only one
    above it (the sum of the unit normals of the faces at the vertex, each weighted by its angle
    there, from the current positions). For a closed surface, the sign of that pseudo-normal
    dotted with ``x - c``, ``c`` the closest point of ``x``, is the sign of ``x``'s signed
    distance (their Theorem 1).
    """
    out = _face_normals(positions, faces_all[face])
    on = bary > FEATURE_TOLERANCE  # (m, 3)
    count = on.sum(axis=1)
    edge_rows = np.flatnonzero(count == 2)
    if edge_rows.size:
        opposite = np.argmin(on[edge_rows], axis=1)
        edge = adjacency.edge_of[face[edge_rows], opposite]
        out[edge_rows] = _edge_pseudo_normals(positions, faces_all, adjacency, edge)
    vertex_rows = np.flatnonzero(count == 1)
    if vertex_rows.size:
        corner = np.argmax(on[vertex_rows], axis=1)
        vertex = faces_all[face[vertex_rows], corner]
        out[vertex_rows] = _vertex_pseudo_normals(positions, faces_all, adjacency, vertex)
    return out


def _edge_pseudo_normals(positions, faces_all, adjacency: _Adjacency, edges) -> np.ndarray:
    """The pseudo-normals (not normalised) of ``edges``: the sum of the unit normals of the faces
    at each (each weighted by its angle, pi, there; Baerentzen and Aanaes)."""
    owner, at = _gather(adjacency.edge_start, adjacency.edge_faces, edges)
    total = np.zeros((len(edges), 3))
    np.add.at(total, owner, _face_normals(positions, faces_all[adjacency.edge_faces[at]]))
    return total


def _vertex_pseudo_normals(positions, faces_all, adjacency: _Adjacency, vertices) -> np.ndarray:
    """The angle-weighted pseudo-normals (not normalised) of ``vertices``: the sum of the unit
    normals of the faces at each, weighted by the face's angle there (Baerentzen and Aanaes)."""
    owner, at = _gather(adjacency.vertex_start, adjacency.vertex_faces, vertices)
    incident = faces_all[adjacency.vertex_faces[at]]
    k = adjacency.vertex_corner[at]
    rows = np.arange(at.size)
    p = positions[incident[rows, k]]
    u = positions[incident[rows, (k + 1) % 3]] - p
    w = positions[incident[rows, (k + 2) % 3]] - p
    cross = _cross(u, w)
    area = np.sqrt(_norm2(cross))
    angle = np.arctan2(area, np.einsum("ij,ij->i", u, w))
    total = np.zeros((len(vertices), 3))
    np.add.at(total, owner, (angle / np.where(area > 0, area, 1.0))[:, None] * cross)
    return total


def _smoothstep(t: np.ndarray) -> np.ndarray:
    """``3 t^2 - 2 t^3`` of ``t`` clipped to [0, 1]: 0, 1 and flat at both ends."""
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _unit_rows(vectors: np.ndarray) -> np.ndarray:
    length = np.sqrt(_norm2(vectors))
    return vectors / np.where(length > 0, length, 1.0)[:, None]


def _smooth_normals(positions, faces_all, adjacency: _Adjacency, face, bary) -> np.ndarray:
    """The smoothed unit outward normal of the other surface at each point (face, weights).

    A field over the surface that is continuous across edges and corners and exact on its flat
    parts, built from the unit normal ``n_f`` of the face, the unit pseudo-normals ``N_e`` of its
    edges and ``N_k`` of its corners (:func:`_edge_pseudo_normals`,
    :func:`_vertex_pseudo_normals`; Baerentzen and Aanaes 2005). With ``d`` =
    :data:`SMOOTHING`, ``S`` the smoothstep and ``b_k`` the barycentric weights:

    * corner weights ``v_k = 1 - S((1 - d - b_k) / d)``: 1 within ``d`` of corner ``k`` (in
      barycentric weight), 0 beyond ``2 d``;
    * edge weights ``e_k = 1 - S(b_k / d)`` for the edge opposite corner ``k``: 1 on it, 0
      beyond ``d``;
    * ``n = unit(sum_k v_k N_k + (1 - sum_k v_k) unit(sum_k e_k N_e_k + max(0, 1 - sum_k e_k)
      n_f))``.

    On an edge it depends only on the edge's own pseudo-normal and its two corners' (where a
    second edge's weight is not zero the corner's weight is 1), so the two faces at an edge give
    the same normal there, and every face at a corner gives ``N_k`` at it. In a face's interior it
    is ``n_f``; near an edge it turns to ``N_e``, near a corner to ``N_k``: a crease or a corner
    of the other surface is rounded over ``d`` of a face's height, so the contact direction of a
    vertex turns continuously as its closest point moves over it.
    """
    corners = faces_all[face]
    face_normal = _face_normals(positions, corners)
    unique, inverse = np.unique(corners, return_inverse=True)
    vertex_normal = _unit_rows(_vertex_pseudo_normals(positions, faces_all, adjacency, unique))
    vertex_normal = vertex_normal[inverse.reshape(corners.shape)]  # (r, 3 corners, 3)
    edges = adjacency.edge_of[face]
    unique, inverse = np.unique(edges, return_inverse=True)
    edge_normal = _unit_rows(_edge_pseudo_normals(positions, faces_all, adjacency, unique))
    edge_normal = edge_normal[inverse.reshape(edges.shape)]  # (r, 3 edges, 3)
    d = SMOOTHING
    corner_weight = 1.0 - _smoothstep((1.0 - d - bary) / d)
    edge_weight = 1.0 - _smoothstep(bary / d)
    rest = np.maximum(0.0, 1.0 - edge_weight.sum(axis=1))
    edge_part = np.einsum("rk,rkx->rx", edge_weight, edge_normal) + rest[:, None] * face_normal
    edge_part = _unit(edge_part, face_normal)
    normal = (np.einsum("rk,rkx->rx", corner_weight, vertex_normal)
              + (1.0 - corner_weight.sum(axis=1))[:, None] * edge_part)  # fmt: skip
    return _unit(normal, face_normal)


def _unit(vectors: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """``vectors`` normalised; ``fallback`` (unit) where a vector is zero."""
    length = np.sqrt(_norm2(vectors))
    zero = length <= 0
    unit = vectors / np.where(zero, 1.0, length)[:, None]
    unit[zero] = fallback[zero]
    return unit


def _signs(positions, faces_all, adjacency, points, face, bary, closest, inside) -> np.ndarray:
    """Each vertex's side of the other surface, -1 (inside) or +1, from its closest point.

    -1 where the vertex is known to be inside (a contact beyond the band, found by the inside
    test); else the sign of ``p . (x - c)``, ``c`` the closest point (face ``face``, weights
    ``bary``) and ``p`` the angle-weighted pseudo-normal of its feature (:func:`_pseudo_normals`),
    + on a tie (a vertex on the surface).
    """
    pseudo = _pseudo_normals(positions, faces_all, adjacency, face, bary)
    outward = np.einsum("ij,ij->i", pseudo, points - closest) >= 0
    return np.where(inside | ~outward, -1.0, 1.0)


def _kept(hysteresis, points, positions, faces_all, old_face, old_bary, old_d2, d2, sign):
    """Which vertices keep last round's triangle ``old_face`` (the hysteresis), and its point.

    Kept while (1) its distance is within ``hysteresis`` of the closest one's (``d2``, squared),
    (2) its closest point lies in its interior (every weight above :data:`FEATURE_TOLERANCE`):
    then that point is a local closest point of the surface and ``x - c`` lies along the
    triangle's normal, and (3) that normal agrees with the vertex's ``sign``,
    ``sign n . (x - c) >= 0``. The kept contact is then that face's: direction its normal, gap
    ``n . (x - c)``. A triangle whose closest point is on its border is not kept: the vertex has
    moved off it, to a neighbour that meets it there (one and the same contact), or around an
    edge or a corner (the closest feature's contact is the right one).
    """
    a, b, c = _corners(positions, faces_all, old_face)
    near = old_bary[:, 0:1] * a + old_bary[:, 1:2] * b + old_bary[:, 2:3] * c
    normal = _face_normals(positions, faces_all[old_face])
    keep = (
        (np.sqrt(old_d2) <= np.sqrt(d2) + hysteresis)
        & np.all(old_bary > FEATURE_TOLERANCE, axis=1)
        & (sign * np.einsum("ij,ij->i", normal, points - near) >= 0)
    )
    return keep, near


def _normals_and_gaps(positions, faces_all, adjacency, points, face, bary, closest, sign, rule):
    """The contact direction ``n`` and signed gap ``g`` of each row, ``g = n . (x - c)``.

    With ``s`` the vertex's side (:func:`_signs`) and ``c`` the row's point (the closest, or on
    last round's triangle kept by :func:`_kept`), by ``rule``:

    * ``"smooth"``: ``n`` the other surface's smoothed normal at ``c`` (:func:`_smooth_normals`),
      ``g = n . (x - c)``: the offset measured along the direction the contact force acts in, so
      the gap changes as the force update expects it to (its gradient in ``x`` is ``n`` while
      ``c`` stays on a flat face, an edge or a corner). Its sign is ``s`` (outside a convex edge
      or corner the smoothed normal lies within 90 degrees of ``x - c``; inside or in a dent,
      near the face's); its size is ``|x - c|`` where the direction is the face's, less (by the
      cosine of the angle between them) where it turns. Where ``n`` would put the vertex on the
      wrong side (``s g < 0``: a degenerate, knife-sharp feature), the ``"feature"`` row instead.
    * ``"feature"``: the gradient of the signed distance, ``n = s (x - c) / |x - c|``, while
      ``|x - c|`` is above :data:`DIRECTION_TOLERANCE` times the row triangle's longest edge;
      below, the normalised pseudo-normal of ``c``'s feature (:func:`_pseudo_normals`; the face's
      normal where that is zero); ``g = s |x - c|``. ``n`` is continuous as ``x`` moves around
      an edge or a corner at a distance, but not as ``g`` goes to 0 there nor where the closest
      point jumps (the medial axis).

    Where ``c`` is in a face's interior both give that face's normal and the distance on flat
    parts of a surface.
    """
    diff = points - closest
    distance = np.sqrt(_norm2(diff))
    if rule == "feature":
        return _feature_normals(positions, faces_all, adjacency, face, bary, diff, distance,
                                sign), sign * distance  # fmt: skip
    normal = _smooth_normals(positions, faces_all, adjacency, face, bary)
    gap = np.einsum("ij,ij->i", normal, diff)
    wrong = np.flatnonzero(sign * gap < 0)
    if wrong.size:
        normal[wrong] = _feature_normals(positions, faces_all, adjacency, face[wrong],
                                         bary[wrong], diff[wrong], distance[wrong],
                                         sign[wrong])  # fmt: skip
        gap[wrong] = sign[wrong] * distance[wrong]
    return normal, gap


def _feature_normals(positions, faces_all, adjacency, face, bary, diff, distance, sign):
    """The ``"feature"`` direction of :func:`_normals_and_gaps`, ``diff = x - c``."""
    tri = positions[faces_all[face]]
    sides = tri - tri[:, [1, 2, 0]]
    longest = np.sqrt(np.einsum("rkx,rkx->rk", sides, sides).max(axis=1))
    far = distance > DIRECTION_TOLERANCE * longest
    normal = np.empty_like(diff)
    normal[far] = (sign[far] / distance[far])[:, None] * diff[far]
    near = np.flatnonzero(~far)
    if near.size:
        fallback = _face_normals(positions, faces_all[face[near]])
        pseudo = _pseudo_normals(positions, faces_all, adjacency, face[near], bary[near])
        normal[near] = _unit(pseudo, fallback)
    return normal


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


# --- point-triangle kernels -----------------------------------------------------------------


def _norm2(x: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", x, x)


def _cross(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    out = np.empty_like(x)
    out[:, 0] = x[:, 1] * y[:, 2] - x[:, 2] * y[:, 1]
    out[:, 1] = x[:, 2] * y[:, 0] - x[:, 0] * y[:, 2]
    out[:, 2] = x[:, 0] * y[:, 1] - x[:, 1] * y[:, 0]
    return out


def _closest_points(p, a, b, c, barycentric: bool = False):
    """Squared distances of the points to the triangles ``abc``, row by row (and barycentrics).

    The projection on the triangle's plane when it falls inside the triangle, else the nearest
    point of its three edges (first of ``ab``, ``ac``, ``bc`` on ties); triangles with ``sin`` of
    the angle at ``a`` below ``1e-5`` count by their edges (the sliver rule of
    :func:`~dynnet.collision.geometry.point_triangle_closest`, which this matches within
    rounding with a third of its numpy operations). Returns ``d2`` or ``(d2, barycentric)``.
    """
    ab, ac, ap = b - a, c - a, p - a
    d00, d01, d11 = _norm2(ab), np.einsum("ij,ij->i", ab, ac), _norm2(ac)
    d20, d21 = np.einsum("ij,ij->i", ap, ab), np.einsum("ij,ij->i", ap, ac)
    denom = _norm2(_cross(ab, ac))  # = d00 d11 - d01^2, without its cancellation on slivers
    ok = denom > 1e-10 * d00 * d11
    inv = 1.0 / np.where(ok, denom, 1.0)
    v = (d11 * d20 - d01 * d21) * inv
    w = (d00 * d21 - d01 * d20) * inv
    inside = ok & (v >= 0) & (w >= 0) & (v + w <= 1)
    diff = ap - v[:, None] * ab - w[:, None] * ac
    face = np.where(inside, _norm2(diff), np.inf)
    start, edge = np.stack([a, a, b]), np.stack([ab, ac, c - b])
    rel = p[None] - start
    length2 = np.einsum("kij,kij->ki", edge, edge)
    along = np.einsum("kij,kij->ki", rel, edge) / np.where(length2 > 0, length2, 1.0)
    np.clip(along, 0.0, 1.0, out=along)
    rel -= along[..., None] * edge
    to_edge = np.einsum("kij,kij->ki", rel, rel)
    nearest = to_edge.argmin(axis=0)
    d2 = np.where(inside, face, to_edge[nearest, np.arange(p.shape[0])])
    if not barycentric:
        return d2
    t = along[nearest, np.arange(p.shape[0])]
    # edges ab, ac, bc (nearest 0, 1, 2): weights (1 - t, t, 0), (1 - t, 0, t), (0, 1 - t, t)
    bary = np.empty((p.shape[0], 3))
    bary[:, 0] = np.where(inside, 1.0 - v - w, np.where(nearest == 2, 0.0, 1.0 - t))
    on_ab_bc = np.where(nearest == 0, t, np.where(nearest == 2, 1.0 - t, 0.0))
    bary[:, 1] = np.where(inside, v, on_ab_bc)
    bary[:, 2] = np.where(inside, w, np.where(nearest == 0, 0.0, t))
    return d2, bary


def _tie_tolerance(points: np.ndarray) -> np.ndarray:
    """Per point, the coordinate part of the tie tolerance (see :data:`TIE_TOLERANCE`)."""
    return TIE_TOLERANCE * np.abs(points).max(axis=1)


def _pick(row, face, dist, scale, sorted_faces: bool = False) -> np.ndarray:
    """Per row (``row`` sorted, every row present), the index of its closest pair.

    Among the pairs within ``TIE_TOLERANCE * dist + scale[row]`` of the row's smallest distance,
    the one with the smallest face index (``sorted_faces``: faces already increase within a row).
    """
    if row.size == scale.size:  # one pair per row
        return np.arange(row.size)
    starts = np.flatnonzero(np.r_[True, row[1:] != row[:-1]])
    least = np.minimum.reduceat(dist, starts)[row]
    tied = np.flatnonzero(dist <= least * (1.0 + TIE_TOLERANCE) + scale[row])
    if not sorted_faces:
        tied = tied[np.lexsort((face[tied], row[tied]))]
    return tied[np.r_[True, row[tied][1:] != row[tied][:-1]]]


def _corners(positions, faces, which) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The corners ``a, b, c`` of the faces ``faces[which]``, each a contiguous ``(m, 3)``."""
    return tuple(positions[faces[which, k]] for k in range(3))


def _closest_brute_force(points, positions, faces):
    """The reference's closest triangles: every point against every face, the tie rule.

    Returns ``(local face, barycentric, squared distance)`` per point.
    """
    q, f = points.shape[0], faces.shape[0]
    scale = _tie_tolerance(points)
    local = np.empty(q, dtype=np.int64)
    bary = np.empty((q, 3))
    d2 = np.empty(q)
    step = max(1, _CHUNK_PAIRS // f)
    for start in range(0, q, step):
        stop = min(q, start + step)
        rows = np.repeat(np.arange(stop - start), f)
        ids = np.tile(np.arange(f), stop - start)
        pd2, pb = _closest_points(points[start:stop][rows], *_corners(positions, faces, ids), True)
        pick = _pick(rows, ids, np.sqrt(pd2), scale[start:stop], sorted_faces=True)
        local[start:stop], bary[start:stop], d2[start:stop] = ids[pick], pb[pick], pd2[pick]
    return local, bary, d2
