"""Hypothesis strategies for random closed meshes and penetrating scenes with sharp features.

* :func:`rotations`: uniformly random rotation matrices (Shoemake's map);
* :func:`closed_meshes`: boxes (a grid on each face), UV spheres, icospheres and closed cylinders
  (rings along the side and on the caps, so the side triangles are not slivers), of random
  size, resolution and rotation, all convex; each a :class:`ClosedMesh`;
* :func:`sharp_scenes`: two or three such bodies pressed into each other from a random direction
  (a corner or rim of one body into a face, edge or corner of the other) by a drawn depth that is
  measured, not guessed, each held on its far side; each a :class:`SharpScene`.

Every value is drawn from hypothesis data (a rotation from a numpy generator seeded by a drawn
integer, never from numpy's global one), so a seed or a database entry reproduces a scene
exactly.

>>> r = rotation_from_unit_cube((0.3, 0.1, 0.7))
>>> bool(np.allclose(r @ r.T, np.eye(3))), round(float(np.linalg.det(r)), 12)
(True, 1.0)
>>> mesh = cylinder(radius=0.5, height=1.0, sections=16, rings=4, cap_rings=2)
>>> len(mesh.vertices), mesh.is_watertight, bool(mesh.volume > 0)
(114, True, True)
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import trimesh
from hypothesis import assume
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from dynnet.errors import require
from dynnet.material import Material
from dynnet.meshes import Body, assemble, interior_grid, uv_sphere
from dynnet.network import DynamicNetwork
from dynnet.testing.checks.geometry import point_mesh_distance, winding_numbers
from dynnet.testing.checks.state import mean_edge_length

__all__ = [
    "KINDS",
    "ClosedMesh",
    "Contact",
    "SharpScene",
    "box",
    "closed_meshes",
    "cylinder",
    "rotation_from_unit_cube",
    "rotations",
    "sharp_scenes",
]

#: the shapes :func:`closed_meshes` and :func:`sharp_scenes` draw from
KINDS = ("box", "uv-sphere", "icosphere", "cylinder")

#: a body's fixed nodes are at least this many L (mean surface edge) away from the other bodies
_HOLD_CLEARANCE = 1.5


# ------------------------------------------------------------------------------------------------
# rotations


def rotation_from_unit_cube(u: Sequence[float]) -> np.ndarray:
    """The rotation matrix of Shoemake's uniform unit quaternion for ``u`` in ``[0, 1]^3``.

    ``q = (sqrt(1 - u1) sin 2 pi u2, sqrt(1 - u1) cos 2 pi u2, sqrt(u1) sin 2 pi u3,
    sqrt(u1) cos 2 pi u3)`` (x, y, z, w). For ``u`` uniform in the cube the rotation is uniform
    (Haar) on SO(3) (K. Shoemake, "Uniform random rotations", Graphics Gems III, 1992).

    Parameters
    ----------
    u : (3,) float
        In ``[0, 1]``.

    Returns
    -------
    (3, 3) float
        Orthonormal, determinant +1.

    Examples
    --------
    >>> rotation_from_unit_cube((1.0, 0.0, 0.0)).round(12) + 0.0  # q = (0, 0, 0, 1)
    array([[1., 0., 0.],
           [0., 1., 0.],
           [0., 0., 1.]])
    """
    u1, u2, u3 = (float(c) for c in u)
    a, b = math.sqrt(max(0.0, 1.0 - u1)), math.sqrt(max(0.0, u1))
    x, y = a * math.sin(2 * math.pi * u2), a * math.cos(2 * math.pi * u2)
    z, w = b * math.sin(2 * math.pi * u3), b * math.cos(2 * math.pi * u3)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])  # fmt: skip


def _unit() -> st.SearchStrategy[float]:
    return st.floats(0.0, 1.0)


@st.composite
def rotations(draw) -> np.ndarray:
    """Uniformly random (Haar) rotations: :func:`rotation_from_unit_cube` of three numbers from
    a numpy generator seeded by a drawn integer.

    Not of three drawn floats: hypothesis favours 0, 1/2, 1 and tiny numbers, and a fifth of the
    rotations it gives that way are half turns about an axis, the rest far from uniform. A
    failing example shrinks to seed 0, a fixed generic rotation.

    Returns
    -------
    (3, 3) float
        A proper rotation matrix.
    """
    seed = draw(st.integers(0, 2**32 - 1))
    return rotation_from_unit_cube(np.random.default_rng(seed).random(3))


def _perpendicular_frame(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    helper = np.eye(3)[int(np.argmin(np.abs(axis)))]
    e1 = np.cross(axis, helper)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(axis, e1)


def _cone_direction(draw, axis: np.ndarray, half_angle: float) -> np.ndarray:
    """A unit vector on the spherical cap of ``half_angle`` (radians) about ``axis``, by the
    cap's area-preserving map of two drawn numbers: hypothesis' preference for 0 and 1 makes
    the axis itself and the cap's rim frequent, cases worth testing."""
    cos_t = 1.0 - draw(_unit()) * (1.0 - math.cos(half_angle))
    sin_t = math.sqrt(max(0.0, 1.0 - cos_t * cos_t))
    phi = 2.0 * math.pi * draw(_unit())
    e1, e2 = _perpendicular_frame(axis)
    u = cos_t * axis + sin_t * (math.cos(phi) * e1 + math.sin(phi) * e2)
    return u / np.linalg.norm(u)


# ------------------------------------------------------------------------------------------------
# meshes


def box(extents: Sequence[float], counts: Sequence[int]) -> trimesh.Trimesh:
    """A box centred at the origin, each face a grid of ``counts`` squares along its axes.

    The rectangles are split along one diagonal. ``2 (nx ny + ny nz + nz nx) + 2`` vertices;
    the vertices shared by faces are merged exactly (their coordinates are computed once per
    axis), in lexicographic order.

    Parameters
    ----------
    extents : (3,) float
        Edge lengths along x, y, z, > 0.
    counts : (3,) int
        Grid cells along x, y, z, >= 1.

    Returns
    -------
    trimesh.Trimesh
        Watertight, outward winding.

    Examples
    --------
    >>> m = box((2.0, 1.0, 1.0), (4, 2, 2))
    >>> len(m.vertices), len(m.faces), m.is_watertight, round(float(m.volume), 12)
    (42, 80, True, 2.0)
    """
    e = np.asarray(extents, dtype=np.float64)
    n = np.asarray(counts, dtype=np.int64)
    require(e.shape == (3,) and bool(np.isfinite(e).all() and (e > 0).all()), "extents",
            extents, "must be 3 finite numbers > 0")  # fmt: skip
    require(n.shape == (3,) and bool((n >= 1).all()), "counts", counts, "must be 3 integers >= 1")
    coords = [-e[a] / 2 + e[a] * np.arange(n[a] + 1) / n[a] for a in range(3)]
    points, faces = [], []
    start = 0
    # a face normal to axis a has grid axes (u, v) with e_u x e_v = +e_a
    for a, (ua, va) in ((0, (1, 2)), (1, (2, 0)), (2, (0, 1))):
        nu, nv = n[ua] + 1, n[va] + 1
        gu, gv = np.meshgrid(coords[ua], coords[va], indexing="ij")
        i, j = np.meshgrid(np.arange(nu - 1), np.arange(nv - 1), indexing="ij")
        c00 = (i * nv + j).ravel()
        c10, c11, c01 = c00 + nv, c00 + nv + 1, c00 + 1
        quad = np.concatenate([np.column_stack((c00, c10, c11)), np.column_stack((c00, c11, c01))])
        for side in (0, -1):
            p = np.empty((nu * nv, 3))
            p[:, a] = coords[a][side]
            p[:, ua], p[:, va] = gu.ravel(), gv.ravel()
            points.append(p)
            faces.append(start + (quad if side == -1 else quad[:, ::-1]))
            start += nu * nv
    vertices, inverse = np.unique(np.vstack(points), axis=0, return_inverse=True)
    return trimesh.Trimesh(vertices, inverse.reshape(-1)[np.vstack(faces)], process=False)


def cylinder(
    radius: float, height: float, sections: int, rings: int, cap_rings: int
) -> trimesh.Trimesh:
    """A closed cylinder along z centred at the origin, with rings along its side and its caps.

    ``trimesh.creation.cylinder`` revolves the profile ``(0, -h/2), (r, -h/2), (r, h/2),
    (0, h/2)``: one band of triangles ``h`` tall and ``2 pi r / sections`` wide, slivers for any
    fine ``sections``, and midpoint subdivision keeps their shape. This revolves (with the same
    ``trimesh.creation.revolve``) a profile with ``rings`` segments along the side and
    ``cap_rings`` along each cap's radius: ``sections (2 cap_rings + rings - 1) + 2`` vertices.
    The triangles at a cap's centre keep the fan's shape, ``1 / sin(2 pi / sections)`` as long
    (squared, over twice the area) as a right isosceles triangle, like a UV sphere's poles.

    Parameters
    ----------
    radius, height : float
        > 0.
    sections : int
        Vertices per ring, >= 3.
    rings : int
        Bands along the side, >= 1.
    cap_rings : int
        Bands from a cap's centre to its rim, >= 1.

    Returns
    -------
    trimesh.Trimesh
        Watertight, outward winding.

    Examples
    --------
    >>> m = cylinder(1.0, 2.0, sections=12, rings=4, cap_rings=1)
    >>> len(m.vertices), m.is_watertight, bool(m.is_winding_consistent and m.volume > 0)
    (62, True, True)
    """
    for name, value in (("radius", radius), ("height", height)):
        require(math.isfinite(value) and value > 0, name, value, "must be finite and > 0")
    require(sections >= 3, "sections", sections, "must be >= 3")
    for name, value in (("rings", rings), ("cap_rings", cap_rings)):
        require(value >= 1, name, value, "must be >= 1")
    half = height / 2.0
    radii = radius * np.arange(cap_rings + 1) / cap_rings
    side = -half + height * np.arange(1, rings) / rings
    profile = np.vstack([
        np.column_stack((radii, np.full(cap_rings + 1, -half))),
        np.column_stack((np.full(rings - 1, radius), side)),
        np.column_stack((radii[::-1], np.full(cap_rings + 1, half))),
    ])  # fmt: skip
    return trimesh.creation.revolve(profile, sections=int(sections))


def _vertex_count(kind: str, resolution: tuple[int, ...]) -> int:
    if kind == "box":
        nx, ny, nz = resolution
        return 2 * (nx * ny + ny * nz + nz * nx) + 2
    if kind == "uv-sphere":
        return resolution[0] * resolution[1] + 2
    if kind == "icosphere":
        return 10 * 4 ** resolution[0] + 2
    sections, rings, cap_rings = resolution
    return sections * (2 * cap_rings + rings - 1) + 2


def _resolution(kind: str, dims: tuple[float, ...], spacing: float) -> tuple[int, ...]:
    """Grid counts giving edges of about ``spacing`` on a shape of dimensions ``dims``."""
    if kind == "box":
        return tuple(max(1, round(e / spacing)) for e in dims)
    r = dims[0]
    if kind == "uv-sphere":
        return (max(6, round(2 * math.pi * r / spacing)), max(2, round(math.pi * r / spacing) - 1))
    if kind == "icosphere":  # mean edge of level n is about 1.16 r / 2^n
        return (min(3, max(0, round(math.log2(max(1.0, 1.16 * r / spacing))))),)
    return (max(6, round(2 * math.pi * r / spacing)), max(1, round(dims[1] / spacing)),
            max(1, round(r / spacing)))  # fmt: skip


def _build(kind: str, dims: tuple[float, ...], resolution: tuple[int, ...]) -> trimesh.Trimesh:
    if kind == "box":
        return box(dims, resolution)
    if kind == "uv-sphere":
        return uv_sphere(dims[0], *resolution)
    if kind == "icosphere":
        return trimesh.creation.icosphere(resolution[0], dims[0])
    return cylinder(dims[0], dims[1], *resolution)


def _smallest_extent(kind: str, dims: tuple[float, ...]) -> float:
    if kind == "box":
        return min(dims)
    if kind == "cylinder":
        return min(2 * dims[0], dims[1])
    return 2 * dims[0]


def _draw_dims(draw, kind: str, size: tuple[float, float], max_aspect: float) -> tuple:
    """Box ``(ex, ey, ez)``, sphere ``(r,)``, cylinder ``(r, h)``; the largest extent in
    ``size``, the others at least ``1 / max_aspect`` of it."""
    largest = draw(st.floats(*size))
    if kind == "box":
        return (largest,) + tuple(largest * draw(st.floats(1 / max_aspect, 1.0)) for _ in "yz")
    if kind == "cylinder":
        ratio = draw(st.floats(1 / max_aspect, max_aspect))  # height / diameter
        if ratio >= 1:
            return (largest / (2 * ratio), largest)
        return (largest / 2, largest * ratio)
    return (largest / 2,)


@dataclass(frozen=True, eq=False, repr=False)
class ClosedMesh:
    """A drawn closed mesh and what it was drawn from.

    Attributes
    ----------
    kind : str
        One of :data:`KINDS`.
    mesh : trimesh.Trimesh
        The surface, rotated, centred at the origin: watertight, outward winding.
    rotation : (3, 3) float
        ``mesh.vertices = local @ rotation.T`` for the unrotated, axis-aligned ``local``.
    dims : tuple of float
        Box ``(ex, ey, ez)``; UV sphere and icosphere ``(radius,)``; cylinder
        ``(radius, height)`` (its axis is the local z).
    resolution : tuple of int
        Box cells ``(nx, ny, nz)``; UV sphere ``(segments, rings)``; icosphere
        ``(subdivisions,)``; cylinder ``(sections, rings, cap_rings)``.
    spacing : float
        The edge length the resolution was chosen for.
    """

    kind: str
    mesh: trimesh.Trimesh
    rotation: np.ndarray
    dims: tuple[float, ...]
    resolution: tuple[int, ...]
    spacing: float

    @property
    def n_vertices(self) -> int:
        """Number of vertices."""
        return len(self.mesh.vertices)

    @property
    def local_bounds(self) -> np.ndarray:
        """(2, 3) float: the axis-aligned bounds of the unrotated vertices."""
        local = np.asarray(self.mesh.vertices) @ self.rotation
        return np.array([local.min(axis=0), local.max(axis=0)])

    def describe(self) -> str:
        """One line: kind, dimensions, resolution, vertices, rotation axis and angle.

        >>> ClosedMesh("cylinder", cylinder(0.5, 2.0, 12, 8, 2), np.eye(3), (0.5, 2.0),
        ...            (12, 8, 2), 0.25).describe()
        'cylinder r 0.5 h 2 /12x8x2 (134 v), rotated 0.0 deg about (1.000, 0.000, 0.000)'
        """
        angle, axis = _axis_angle(self.rotation)
        if self.kind == "box":
            dims = "x".join(f"{d:.3g}" for d in self.dims)
        elif self.kind == "cylinder":
            dims = f"r {self.dims[0]:.3g} h {self.dims[1]:.3g}"
        else:
            dims = f"r {self.dims[0]:.3g}"
        res = "x".join(str(r) for r in self.resolution)
        return (f"{self.kind} {dims} /{res} ({self.n_vertices} v), rotated "
                f"{angle:.1f} deg about ({axis[0]:.3f}, {axis[1]:.3f}, {axis[2]:.3f})")  # fmt: skip

    def __repr__(self) -> str:
        return f"ClosedMesh({self.describe()})"

    def _repr_pretty_(self, printer, cycle) -> None:  # hypothesis' and IPython's printer
        printer.text(repr(self))


def _axis_angle(rotation: np.ndarray) -> tuple[float, np.ndarray]:
    """(angle in degrees, unit axis) of a rotation matrix."""
    r = np.asarray(rotation)
    angle = math.acos(min(1.0, max(-1.0, (np.trace(r) - 1) / 2)))
    axis = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    if np.linalg.norm(axis) < 1e-9:  # 0 or 180 degrees: the axis is an eigenvector of r + I
        w, v = np.linalg.eigh(r + r.T)
        axis = v[:, int(np.argmax(w))]
    return math.degrees(angle), axis / np.linalg.norm(axis)


def _closed_mesh(draw, kind: str, dims: tuple, spacing: float, max_vertices: int) -> ClosedMesh:
    resolution = _resolution(kind, dims, spacing)
    while _vertex_count(kind, resolution) > max_vertices:
        spacing *= 1.05
        resolution = _resolution(kind, dims, spacing)
    rotation = draw(rotations())
    mesh = _build(kind, dims, resolution)
    rotated = trimesh.Trimesh(np.asarray(mesh.vertices) @ rotation.T, np.asarray(mesh.faces),
                              process=False)  # fmt: skip
    return ClosedMesh(kind, rotated, rotation, tuple(float(d) for d in dims), resolution, spacing)


def _check_kinds(kinds: Sequence[str]) -> None:
    require(bool(kinds) and set(kinds) <= set(KINDS), "kinds", kinds,
            f"must be a non-empty subset of {KINDS}")  # fmt: skip


@st.composite
def closed_meshes(
    draw,
    kinds: Sequence[str] = KINDS,
    size: tuple[float, float] = (0.5, 2.0),
    cells: tuple[int, int] = (3, 12),
    spacing: float | None = None,
    max_aspect: float = 2.0,
    max_vertices: int = 700,
) -> ClosedMesh:
    """Random closed triangle meshes: watertight, consistently wound, outward and convex.

    Triangles are about ``spacing`` on a side, except at fine UV spheres' poles and cylinders'
    cap centres, fans of narrow triangles (see :func:`cylinder`).

    Parameters
    ----------
    kinds : sequence of str
        Drawn from, a subset of :data:`KINDS`: ``"box"`` (a grid on each face, see :func:`box`),
        ``"uv-sphere"`` (:func:`dynnet.meshes.uv_sphere`), ``"icosphere"``
        (``trimesh.creation.icosphere``, subdivisions 0-3), ``"cylinder"`` (closed, see
        :func:`cylinder`).
    size : (float, float)
        Range of the largest extent (a sphere's diameter).
    cells : (int, int)
        Range of the number of edges across the smallest extent (the resolution), unless
        ``spacing`` gives the edge length.
    spacing : float, optional
        Edge length to aim for instead of drawing ``cells``.
    max_aspect : float
        Largest extent / smallest extent of boxes and cylinders, >= 1.
    max_vertices : int
        Hard bound on the vertex count: the edges are coarsened (5 % at a time) until it holds,
        which wins over ``cells``.

    Returns
    -------
    ClosedMesh
        Centred at the origin, rotated by a uniformly random rotation.
    """
    _check_kinds(kinds)
    require(max_vertices >= 14, "max_vertices", max_vertices, "must be >= 14 (the coarsest shapes)")
    kind = draw(st.sampled_from(tuple(kinds)))
    dims = _draw_dims(draw, kind, size, max_aspect)
    if spacing is None:
        spacing = _smallest_extent(kind, dims) / draw(st.integers(*cells))
    return _closed_mesh(draw, kind, dims, float(spacing), max_vertices)


# ------------------------------------------------------------------------------------------------
# scenes


@dataclass(frozen=True, eq=False, repr=False)
class Contact:
    """How one body of a :class:`SharpScene` was pressed into the bodies placed before it.

    Attributes
    ----------
    body : int
        The body that was moved.
    aim : (int, int)
        The body and vertex it was aimed at.
    lead : int
        The moved body's vertex furthest along ``direction`` (the first of ties): it travelled
        on the line through the aimed vertex.
    direction : (3,) float
        Unit direction of travel, within the drawn cone about the aimed vertex's inward normal.
    depth : float
        The drawn depth, in L: the deepest surface vertex of either side inside the other,
        over the pairs (``body``, earlier body).
    measured : float
        That deepest penetration measured at the final placement, in L (within 0.1 % of
        ``depth``).
    """

    body: int
    aim: tuple[int, int]
    lead: int
    direction: np.ndarray
    depth: float
    measured: float

    def describe(self) -> str:
        """One line."""
        u = self.direction
        return (f"body {self.body} (vertex {self.lead}) -> vertex {self.aim[1]} of body "
                f"{self.aim[0]} along ({u[0]:.3f}, {u[1]:.3f}, {u[2]:.3f}), "
                f"depth {self.depth:.4g} L "
                f"(measured {self.measured:.4g} L)")  # fmt: skip


@dataclass(frozen=True, eq=False, repr=False)
class SharpScene:
    """A drawn penetrating scene: bodies ready for :meth:`dynnet.DynamicNetwork.from_meshes` and
    the parameters they were drawn from.

    Attributes
    ----------
    bodies : tuple of dynnet.meshes.Body
        Named ``"<kind><index>"``; ``fixed`` is a boolean mask over the body's nodes.
    shapes : tuple of ClosedMesh
        One per body (``bodies[i].mesh`` is ``shapes[i].mesh``, placed by its ``translation``).
    contacts : tuple of Contact
        One per body after the first.
    length : float
        L, the mean rest length of the scene's surface edges
        (:func:`dynnet.testing.checks.mean_edge_length`, the checks' length scale).
    held : tuple of float
        Per body, the share of its distance range to the other bodies that is held: its nodes
        further than ``(1 - held) * max`` from them (and at least 1.5 L) are fixed.
    edge_rule : str
        ``"faces"``, or ``"tetrahedra"`` with interior points.
    """

    bodies: tuple[Body, ...]
    shapes: tuple[ClosedMesh, ...]
    contacts: tuple[Contact, ...]
    length: float
    held: tuple[float, ...]
    edge_rule: str

    @property
    def n_nodes(self) -> int:
        """Total number of nodes."""
        return sum(b.n_nodes for b in self.bodies)

    def network(self, **kwargs):
        """``DynamicNetwork.from_meshes(bodies, edge_rule, **kwargs)``."""
        return DynamicNetwork.from_meshes(list(self.bodies), self.edge_rule, **kwargs)

    def rest_state(self) -> dict[str, np.ndarray]:
        """The scene at rest as a state for :mod:`dynnet.testing.checks` (positions = rest
        positions): ``checks.no_vertex_inside(scene.rest_state())`` measures the drawn overlap.
        """
        a = assemble(list(self.bodies), self.edge_rule)
        return {
            "rest_positions": a.rest_positions, "positions": a.rest_positions,
            "status": a.status, "object_index": a.object_index,
            "k": np.array([m.k for m in a.materials]), "h": np.array([m.h for m in a.materials]),
            "internal_edges": a.internal_edges, "faces": a.faces, "face_object": a.face_object,
            "surface": a.surface,
        }  # fmt: skip

    def parameters(self) -> dict:
        """The drawn parameters as plain numbers and lists (for a failing property's message)."""
        out = {"L": self.length, "n_nodes": self.n_nodes, "edge_rule": self.edge_rule,
               "bodies": [], "contacts": []}  # fmt: skip
        for body, shape, held in zip(self.bodies, self.shapes, self.held, strict=True):
            angle, axis = _axis_angle(shape.rotation)
            fixed = np.asarray(body.fixed)
            out["bodies"].append({
                "name": body.name, "kind": shape.kind, "dims": list(shape.dims),
                "resolution": list(shape.resolution), "n_nodes": body.n_nodes,
                "n_fixed": int(fixed.sum()), "held": held, "k": body.material.k,
                "rotation_deg": angle, "rotation_axis": axis.tolist(),
                "translation": list(body.translation),
            })  # fmt: skip
        for c in self.contacts:
            out["contacts"].append({"body": c.body, "aim": list(c.aim), "lead": c.lead,
                                    "direction": c.direction.tolist(), "depth_L": c.depth,
                                    "measured_L": c.measured})  # fmt: skip
        return out

    def describe(self) -> str:
        """A few lines: the bodies, the contacts, L and the node count."""
        lines = [f"SharpScene: {len(self.bodies)} bodies, {self.n_nodes} nodes, "
                 f"L = {self.length:.4g}, edge rule {self.edge_rule!r}"]  # fmt: skip
        for i, (body, shape, held) in enumerate(zip(self.bodies, self.shapes, self.held,
                                                    strict=True)):  # fmt: skip
            lines.append(
                f"  {i} {body.name}: {shape.describe()}, k = {body.material.k:.3g}, "
                f"{int(np.asarray(body.fixed).sum())} fixed (held {held:.2f})"
            )
        lines += [f"  contact: {c.describe()}" for c in self.contacts]
        return "\n".join(lines)

    def __repr__(self) -> str:
        return self.describe()

    def _repr_pretty_(self, printer, cycle) -> None:  # hypothesis' and IPython's printer
        printer.text(repr(self))


class _Placed:
    """A convex shape at a translation, with what the overlap measurements need.

    Every shape :func:`closed_meshes` builds is convex (a test checks it), so a point is inside
    when it is behind every face plane and its distance to the surface is its distance to the
    nearest plane: one matrix product, where the generalized winding number and the exact
    point-triangle distances of :mod:`dynnet.testing.checks` cost a loop over all triangles.
    Those measure the final placement (:func:`_exact_pair_depth`)."""

    def __init__(self, shape: ClosedMesh, translation: np.ndarray):
        self.shape = shape
        self.translation = np.asarray(translation, dtype=np.float64)
        self.faces = np.asarray(shape.mesh.faces, dtype=np.int64)
        self.bounds = shape.local_bounds
        self.pad = 1e-9 * max(1.0, float(np.abs(self.bounds).max()))
        normals = np.asarray(shape.mesh.face_normals, dtype=np.float64)
        offsets = np.einsum("ij,ij->i", normals, np.asarray(shape.mesh.vertices)[self.faces[:, 0]])
        planes = np.column_stack((normals, offsets))
        keep = np.unique(np.round(planes, 12), axis=0, return_index=True)[1]  # coplanar faces
        self.normals, self.offsets = planes[np.sort(keep), :3], planes[np.sort(keep), 3]

    def at(self, translation: np.ndarray) -> _Placed:
        """The same shape at another translation (sharing its planes and bounds)."""
        moved = copy.copy(self)
        moved.translation = np.asarray(translation, dtype=np.float64)
        return moved

    @property
    def vertices(self) -> np.ndarray:
        return np.asarray(self.shape.mesh.vertices) + self.translation

    def _near(self, points: np.ndarray) -> np.ndarray:
        """Indices of the points inside the shape's own (oriented) bounding box."""
        local = (points - self.translation) @ self.shape.rotation
        return np.flatnonzero(np.all((local >= self.bounds[0] - self.pad)
                                     & (local <= self.bounds[1] + self.pad), axis=1))  # fmt: skip

    def depths(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(inside, depth) of world points: strictly behind every face plane, and the distance
        to the nearest plane (0 outside)."""
        inside = np.zeros(len(points), dtype=bool)
        depth = np.zeros(len(points))
        near = self._near(points)
        if len(near):
            worst = ((points[near] - self.translation) @ self.normals.T - self.offsets).max(axis=1)
            inside[near] = worst < 0
            depth[near] = np.maximum(0.0, -worst)
        return inside, depth

    def exact_depths(self, points: np.ndarray) -> np.ndarray:
        """Depth of world points by the checks' winding number (> 1/2) and exact distance."""
        depth = np.zeros(len(points))
        near = self._near(points)
        if len(near):
            v = self.vertices
            near = near[winding_numbers(points[near], v, self.faces) > 0.5]
            if len(near):
                depth[near] = point_mesh_distance(points[near], v, self.faces)[0]
        return depth


def _pair_depth(a: _Placed, b: _Placed) -> float:
    """The deepest surface vertex of either body inside the other."""
    return max(float(b.depths(a.vertices)[1].max()), float(a.depths(b.vertices)[1].max()))


def _exact_pair_depth(a: _Placed, b: _Placed) -> float:
    """:func:`_pair_depth` measured as :func:`dynnet.testing.checks.no_vertex_inside` does."""
    return max(float(b.exact_depths(a.vertices).max()), float(a.exact_depths(b.vertices).max()))


def _place(moving: _Placed, base: np.ndarray, direction: np.ndarray, others: list[_Placed],
           target: float, step: float) -> np.ndarray | None:  # fmt: skip
    """A translation ``base + s direction`` at which the deepest penetration between
    ``moving`` and ``others`` is ``target`` (within 0.1 %, above it), or None when ``moving``
    passes through them without reaching it.

    ``s`` grows from where the bodies' slabs along ``direction`` are disjoint in steps of
    ``step`` until the depth reaches ``target``; bisection then narrows the last step to
    ``1e-3 target``. The depth is 1-Lipschitz in ``s`` (every vertex moves by ``|ds|``), so the
    end with depth >= target is at most ``1e-3 target`` above it."""

    def depth(s: float) -> float:
        placed = moving.at(base + s * direction)
        return max(_pair_depth(placed, other) for other in others)

    own = np.asarray(moving.shape.mesh.vertices) @ direction
    others_along = np.concatenate([o.vertices @ direction for o in others])
    lead = base @ direction + own.max()
    start = others_along.min() - lead  # before it, the slabs along direction are disjoint
    end = others_along.max() - (base @ direction + own.min())  # after it, passed through
    lo = start
    while True:
        hi = min(lo + step, end)
        if depth(hi) >= target:
            break
        if hi >= end:
            return None
        lo = hi
    while hi - lo > 1e-3 * target:
        mid = 0.5 * (lo + hi)
        if depth(mid) >= target:
            hi = mid
        else:
            lo = mid
    return base + hi * direction


def _fixed_mask(nodes: np.ndarray, others: list[_Placed], held: float, length: float):
    """Nodes held on the far side: not inside another body, and at least ``1.5 L`` and
    ``(1 - held) max`` away from the other bodies by a lower bound of the distance. None when
    fewer than 3 non-collinear nodes qualify.

    Two lower bounds of the distance from an outside point to a convex body, the larger taken:
    its largest face-plane offset, and its distance to the nearest vertex minus
    ``longest edge / sqrt(3)`` (no point of a triangle is further from all its corners)."""
    inside = np.zeros(len(nodes), dtype=bool)
    clearance = np.full(len(nodes), np.inf)
    for other in others:
        inside |= other.depths(nodes)[0]
        planes = ((nodes - other.translation) @ other.normals.T - other.offsets).max(axis=1)
        longest = float(np.asarray(other.shape.mesh.edges_unique_length).max())
        corners = cKDTree(other.vertices).query(nodes)[0] - longest / math.sqrt(3.0)
        clearance = np.minimum(clearance, np.maximum(planes, corners))
    clearance[inside] = -np.inf
    threshold = max(_HOLD_CLEARANCE * length, (1.0 - held) * float(clearance.max()))
    fixed = clearance >= threshold
    p = nodes[fixed]
    if len(p) < 3 or np.linalg.svd(p - p.mean(axis=0), compute_uv=False)[1] < 0.1 * length:
        return None
    return fixed


@st.composite
def sharp_scenes(
    draw,
    min_bodies: int = 2,
    max_bodies: int = 2,
    kinds: Sequence[str] = KINDS,
    depth: tuple[float, float] = (0.1, 3.0),
    size: tuple[float, float] = (1.0, 2.0),
    cells: tuple[int, int] = (6, 10),
    max_aspect: float = 1.5,
    max_nodes: int = 1500,
    k: tuple[float, float] = (0.5, 5.0),
    held: tuple[float, float] = (0.2, 0.5),
    cone: float = 60.0,
    interior: bool = False,
) -> SharpScene:
    """Random penetrating scenes of :func:`closed_meshes` meeting at edges, corners and rims.

    Body 0 sits at the origin. Each further body is aimed at a drawn vertex of a drawn earlier
    body (a corner, an edge, a rim or a face point) from a direction drawn in a cone about that
    vertex's inward normal; it travels along that direction, its vertex furthest along it on
    the line through the aimed vertex, until the deepest surface vertex of either side inside
    the other (over every earlier body) is the drawn depth: found with the convex shapes' face
    planes, then measured as :func:`dynnet.testing.checks.no_vertex_inside` does (generalized
    winding number, exact distance) into :attr:`Contact.measured`. So a box's corner or a
    cylinder's rim leads, and the drawn depth is the true one. Each body is then held on its
    far side (:attr:`SharpScene.held`), never within 1.5 L of another body. Draws whose depth is
    not reached (a thin body passed through) or whose bodies cannot be held are rejected
    (``hypothesis.assume``): a few in a hundred with the defaults, more for three bodies pressed
    deep.

    Parameters
    ----------
    min_bodies, max_bodies : int
        Number of bodies, 2 or 3.
    kinds : sequence of str
        Shapes drawn from, see :func:`closed_meshes`.
    depth : (float, float)
        Range of each contact's depth in L (the scene's mean surface edge).
    size, max_aspect : see :func:`closed_meshes`
    cells : (int, int)
        Range of the number of edges across the smallest extent of the scene's thinnest body;
        all bodies use that edge length, coarsened where a body would exceed its share of
        ``max_nodes``.
    max_nodes : int
        Bound on the scene's node count (surface and interior).
    k : (float, float)
        Range of each body's stiffness; ``h = 0``.
    held : (float, float)
        Range of the share held (:attr:`SharpScene.held`).
    cone : float
        Half-angle in degrees of the cone of approach directions, in (0, 90).
    interior : bool
        Add interior grid points (spacing 1.5 times the body's edge, wider where a body would
        exceed its share of ``max_nodes``; the surfaces then get two thirds of their share) and
        use the ``"tetrahedra"`` edge rule.

    Returns
    -------
    SharpScene
    """
    _check_kinds(kinds)
    require(2 <= min_bodies <= max_bodies <= 3, "(min_bodies, max_bodies)",
            (min_bodies, max_bodies), "need 2 <= min_bodies <= max_bodies <= 3")  # fmt: skip
    require(max_nodes >= 14 * max_bodies, "max_nodes", max_nodes,
            "must leave each body 14 vertices (the coarsest shapes)")  # fmt: skip
    require(0 < cone < 90, "cone", cone, "must be in (0, 90) degrees")
    n = draw(st.integers(min_bodies, max_bodies))
    chosen = [draw(st.sampled_from(tuple(kinds))) for _ in range(n)]
    dims = [_draw_dims(draw, kind, size, max_aspect) for kind in chosen]
    thinnest = min(_smallest_extent(kind, d) for kind, d in zip(chosen, dims, strict=True))
    spacing = thinnest / draw(st.integers(*cells))
    share = max_nodes // n
    surface_share = 2 * share // 3 if interior else share
    shapes = [_closed_mesh(draw, kind, d, spacing, surface_share)
              for kind, d in zip(chosen, dims, strict=True)]  # fmt: skip
    offsets = np.cumsum([0] + [s.n_vertices for s in shapes])
    length = mean_edge_length(
        np.vstack([s.mesh.vertices for s in shapes]),
        np.zeros((0, 2), np.int64),
        np.vstack([np.asarray(s.mesh.faces) + o for s, o in zip(shapes, offsets, strict=False)]),
    )
    placed = [_Placed(shapes[0], np.zeros(3))]
    contacts = []
    for i in range(1, n):
        j = draw(st.integers(0, i - 1))
        vertex = draw(st.integers(0, shapes[j].n_vertices - 1))
        aim = placed[j].vertices[vertex]
        inward = -np.asarray(shapes[j].mesh.vertex_normals[vertex], dtype=np.float64)
        direction = _cone_direction(draw, inward / np.linalg.norm(inward), math.radians(cone))
        own = np.asarray(shapes[i].mesh.vertices)
        lead = int(np.argmax(own @ direction))
        base = aim - own[lead]
        target = draw(st.floats(*depth))
        moving = _Placed(shapes[i], np.zeros(3))
        translation = _place(moving, base, direction, placed, target * length, 0.5 * length)
        assume(translation is not None)
        placed.append(moving.at(translation))
        measured = max(_exact_pair_depth(placed[i], other) for other in placed[:i])
        contacts.append(Contact(i, (j, vertex), lead, direction, target, measured / length))

    shares = [draw(st.floats(*held)) for _ in range(n)]
    interiors = [_interior(p, share - p.shape.n_vertices) if interior else None for p in placed]
    bodies = []
    for i, p in enumerate(placed):
        nodes = p.vertices if interiors[i] is None else np.vstack((p.vertices, interiors[i]))
        fixed = _fixed_mask(nodes, placed[:i] + placed[i + 1 :], shares[i], length)
        assume(fixed is not None)
        bodies.append(Body(f"{p.shape.kind}{i}", p.shape.mesh, Material(draw(st.floats(*k)), 0.0),
                           fixed=fixed, interior=interiors[i],
                           translation=tuple(p.translation)))  # fmt: skip
    return SharpScene(tuple(bodies), tuple(shapes), tuple(contacts), length, tuple(shares),
                      "tetrahedra" if interior else "faces")  # fmt: skip


def _interior(p: _Placed, budget: int) -> np.ndarray:
    """At most ``budget`` interior grid points of a placed body, 1.5 times its edge length
    apart, or 10 % wider at a time until they fit."""
    world = trimesh.Trimesh(p.vertices, p.faces, process=False)
    spacing = 1.5 * p.shape.spacing
    while True:
        points = interior_grid(world, spacing, offset=(spacing / 2,) * 3)
        if len(points) <= budget:
            return points
        spacing *= 1.1
