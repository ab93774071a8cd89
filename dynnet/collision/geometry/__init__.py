"""Array-level geometry kernels for collision detection (section 2.2's ``CollisionDetection()``).

Each kernel has an exact reference written in plain numpy and a fast path with the same signature;
the tests assert they agree within one shared tolerance constant (trimesh's style):

* :func:`winding_number` -- the generalised winding number of query points with respect to a
  triangle mesh. Reference: the exact sum of solid angles (van Oosterom & Strackee), vectorised and
  chunked to bound memory (:func:`winding_number_exact`). Fast: libigl's ``fast_winding_number``
  (Barill et al. 2018, a Barnes-Hut tree; :data:`WINDING_TOLERANCE` is its error away from the
  surface).
* :func:`inside` -- ``winding > 0.5`` with bounding-box culling. Backends: ``"crossings"``
  (:func:`winding_crossings`: the signed count of crossings of a ray, exact for closed meshes,
  pure numpy, the fastest here and the default for closed meshes), ``"igl"`` (libigl's fast
  winding number; the default for open meshes when installed), ``"embree"`` (trimesh
  ``contains`` with embreex: ray parity), ``"numpy"`` (exact winding numbers, slow).
* :func:`closest_points_on_triangles` -- exact point-triangle distance (Ericson's region method,
  vectorised) searched over a KD-tree of triangle centroids, verified against a conservative bound
  so the answer is the true closest triangle (or libigl's AABB tree when installed, about twice as
  fast); :func:`closest_points_brute_force` is the reference. They agree within
  :data:`DISTANCE_TOLERANCE`.

One module each: :mod:`~dynnet.collision.geometry.winding`,
:mod:`~dynnet.collision.geometry.inside`, :mod:`~dynnet.collision.geometry.closest` and
:mod:`~dynnet.collision.geometry.backends` (the optional libraries); every
name is importable from ``dynnet.collision.geometry`` as well.

The meshes deform every round, so no backend may rely on an acceleration structure built once: every
timing quoted in ``benchmarks/bench_detection.py`` includes the build. Accelerated libraries are
imported lazily; without them every function falls back to numpy (``"crossings"`` keeps the inside
test fast and exact without any of them).
"""

from __future__ import annotations

from dynnet.collision.geometry._inputs import _CHUNK_PAIRS as _CHUNK_PAIRS
from dynnet.collision.geometry._inputs import _compact as _compact
from dynnet.collision.geometry._inputs import _mesh_args as _mesh_args
from dynnet.collision.geometry.backends import IGL_THREADS as IGL_THREADS
from dynnet.collision.geometry.backends import _igl_fast_winding as _igl_fast_winding
from dynnet.collision.geometry.backends import _igl_point_mesh_distance as _igl_point_mesh_distance
from dynnet.collision.geometry.backends import available_backends
from dynnet.collision.geometry.closest import (
    DISTANCE_TOLERANCE,
    closest_points_brute_force,
    closest_points_on_triangles,
    point_triangle_closest,
)
from dynnet.collision.geometry.inside import (
    INSIDE_BACKENDS,
    inside,
    is_closed,
)
from dynnet.collision.geometry.inside import bounding_box as bounding_box
from dynnet.collision.geometry.inside import in_box as in_box
from dynnet.collision.geometry.inside import inside_compact as inside_compact
from dynnet.collision.geometry.inside import resolve_backend as resolve_backend
from dynnet.collision.geometry.winding import (
    WINDING_TOLERANCE,
    winding_crossings,
    winding_number,
    winding_number_exact,
)
from dynnet.collision.geometry.winding import _crossings as _crossings

__all__ = [
    "DISTANCE_TOLERANCE",
    "INSIDE_BACKENDS",
    "WINDING_TOLERANCE",
    "available_backends",
    "closest_points_brute_force",
    "closest_points_on_triangles",
    "inside",
    "is_closed",
    "point_triangle_closest",
    "winding_crossings",
    "winding_number",
    "winding_number_exact",
]
