"""Bodies and their assembly (sections 2.3, 2.4.1, 2.5): :class:`Body` (one object of the
scene) and :func:`assemble` (the arrays a network is built from)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import trimesh

from dynnet import regions
from dynnet.errors import InputError, require
from dynnet.material import Material
from dynnet.mesh_checks import require_sound_mesh
from dynnet.meshes._inputs import _points
from dynnet.meshes.fixed import FixedSpec, fixed_mask
from dynnet.meshes.internal_edges import (
    edges_from_faces,
    edges_from_tetrahedra,
    edges_within_distance,
)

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
    >>> from dynnet.meshes import subdivided_box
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
    >>> from dynnet.meshes import subdivided_box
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
