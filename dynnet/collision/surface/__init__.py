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

One module each: :mod:`~dynnet.collision.surface.closest`, :mod:`~dynnet.collision.surface.normals`,
:mod:`~dynnet.collision.surface.lists`, :mod:`~dynnet.collision.surface.detector`; every name is
importable from ``dynnet.collision.surface`` as well.
"""

from __future__ import annotations

from dynnet.collision.surface.closest import TIE_TOLERANCE
from dynnet.collision.surface.closest import _closest_points as _closest_points
from dynnet.collision.surface.detector import DEEP, SurfacePointDetector
from dynnet.collision.surface.lists import SKIN_FRACTION
from dynnet.collision.surface.normals import (
    DIRECTION_TOLERANCE,
    FEATURE_TOLERANCE,
    NORMALS,
    SMOOTHING,
)
from dynnet.collision.surface.normals import _adjacency as _adjacency
from dynnet.collision.surface.normals import _smooth_normals as _smooth_normals

__all__ = [
    "DEEP",
    "DIRECTION_TOLERANCE",
    "FEATURE_TOLERANCE",
    "NORMALS",
    "SKIN_FRACTION",
    "SMOOTHING",
    "SurfacePointDetector",
    "TIE_TOLERANCE",
]
