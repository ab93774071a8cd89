"""A detector that corresponds each vertex to a point of the other surface (the converging mode).

The paper's ``Cv`` (section 2.2) maps a penetrating vertex to the nearest *vertices* of the other
object. On meshes whose vertices do not line up, that "depth" contains a sideways offset of about
half a grid spacing (paper-findings item 6). :class:`SurfacePointDetector` maps it instead to the
closest *point* of the other surface: the three corners of the hit triangle with barycentric
weights, the triangle's unit outward normal ``n`` and the signed gap ``g = n . (x_v - point)``.

Two more fixes live here, each a parameter:

* ``band``: a vertex stays in contact while it is inside the other body or closer than ``band`` to
  its surface, so a resolved contact keeps its correspondence instead of flipping every round
  (paper-findings item 7). ``band = 0`` is the paper: only penetrating vertices correspond.
* ``hysteresis``: a vertex keeps last round's triangle while that triangle is within
  ``hysteresis`` of the closest one (without it the contact set can cycle).
"""

from __future__ import annotations

import numpy as np

from dynnet.collision import geometry
from dynnet.collision.base import Correspondences, Topology
from dynnet.errors import require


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

    Only surface vertices are tested, each against every other object's surface; a vertex near
    two objects corresponds to the one with the smaller gap.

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

    wants_previous = True

    def __init__(self, band: float = 0.0, hysteresis: float = 0.0, backend: str = "auto"):
        for name, value in (("band", band), ("hysteresis", hysteresis)):
            require(isinstance(value, (int, float)) and np.isfinite(value) and value >= 0,
                    name, value, "must be a finite distance >= 0")  # fmt: skip
        require(backend in ("auto",) + geometry.INSIDE_BACKENDS, "backend", backend,
                f"one of {('auto',) + geometry.INSIDE_BACKENDS}")  # fmt: skip
        self.band = float(band)
        self.hysteresis = float(hysteresis)
        self.backend = backend

    def __call__(
        self,
        positions: np.ndarray,
        topology: Topology,
        previous: Correspondences | None = None,
    ) -> Correspondences:
        faces_all = topology.faces
        if faces_all is None:
            topology.object_faces(0)  # raises the "needs faces" error
        best: dict[str, list[np.ndarray]] = {k: [] for k in ("v", "f", "bary", "n", "g")}
        keep_previous = (
            self.hysteresis > 0 and previous is not None and previous.on_surface and len(previous)
        )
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
            local, bary, closest, d2 = geometry.closest_points_on_triangles(
                points, positions, faces
            )
            if keep_previous:
                local, bary, closest, d2 = self._keep_previous(
                    candidates, points, positions, faces, face_ids, previous,
                    (local, bary, closest, d2),
                )  # fmt: skip
            within = d2 < self.band**2 if self.band > 0 else np.zeros(len(points), dtype=bool)
            inner = geometry.inside(points, positions, faces, backend=self.backend)
            contact = inner | within
            if not contact.any():
                continue
            tri = positions[faces[local[contact]]]
            normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
            normal /= np.linalg.norm(normal, axis=1, keepdims=True)
            gap = np.einsum("ij,ij->i", normal, points[contact] - closest[contact])
            best["v"].append(candidates[contact])
            best["f"].append(face_ids[local[contact]])
            best["bary"].append(bary[contact])
            best["n"].append(normal)
            best["g"].append(gap)
        if not best["v"]:
            z = np.zeros((0, 3))
            return Correspondences.on_triangles(
                np.zeros(0, np.int64), z.astype(np.int64), z, np.zeros(0, np.int64), z, np.zeros(0)
            )
        v, f, bary, n, g = (np.concatenate(best[k]) for k in ("v", "f", "bary", "n", "g"))
        # one row per vertex: the object with the smallest gap (ties: lowest face id)
        order = np.lexsort((f, g, v))
        keep = order[np.r_[True, v[order][1:] != v[order][:-1]]]
        return Correspondences.on_triangles(
            v[keep], faces_all[f[keep]], bary[keep], f[keep], n[keep], g[keep]
        )

    def _keep_previous(self, candidates, points, positions, faces, face_ids, previous, found):
        """Where last round's triangle is within ``hysteresis`` of the closest, keep it."""
        local, bary, closest, d2 = (np.array(a) for a in found)
        row = np.searchsorted(previous.vertices, candidates)
        row = np.minimum(row, max(len(previous) - 1, 0))
        had = (previous.vertices[row] == candidates) if len(previous) else row < 0
        old_face = previous.faces[row[had]]
        slot = np.searchsorted(face_ids, old_face)
        slot = np.minimum(slot, len(face_ids) - 1)
        same_object = face_ids[slot] == old_face
        rows = np.flatnonzero(had)[same_object]
        if rows.size == 0:
            return local, bary, closest, d2
        old = slot[same_object]
        tri = positions[faces[old]]
        old_bary, old_closest = geometry.point_triangle_closest(
            points[rows], tri[:, 0], tri[:, 1], tri[:, 2]
        )
        old_d = np.linalg.norm(points[rows] - old_closest, axis=1)
        keep = old_d <= np.sqrt(d2[rows]) + self.hysteresis
        r = rows[keep]
        local[r], bary[r], closest[r] = old[keep], old_bary[keep], old_closest[keep]
        d2[r] = old_d[keep] ** 2
        return local, bary, closest, d2

    def __repr__(self) -> str:
        return f"SurfacePointDetector(band={self.band:g}, hysteresis={self.hysteresis:g})"
