"""Checks and repairs of surface meshes, before they become an object's surface (section 2.3).

The inside tests of collision detection (section 2.2) count how often a surface winds around a
point, which means something only for a closed, consistently wound, outward-facing surface. A
mesh with holes, edges shared by three faces, faces of zero area, vertices at NaN or inward
normals gives wrong penetrations without any error, so such meshes are refused here, with what
is wrong and how to fix it; :func:`repair_mesh` applies trimesh's repairs and says what it
changed (``dynnet run --repair``, ``load_scenario(..., repair=True)``).

>>> import trimesh
>>> from dynnet.meshes import subdivided_box
>>> box = subdivided_box(2.0, 1)
>>> mesh_problems(box.vertices, box.faces)
[]
>>> holed = trimesh.Trimesh(box.vertices, box.faces[1:], process=False)
>>> [p.kind for p in mesh_problems(holed.vertices, holed.faces)]
['open']
>>> repaired, changes = repair_mesh(holed)
>>> changes, mesh_problems(repaired.vertices, repaired.faces)
({'faces_added_to_fill_holes': 1}, [])
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dynnet.collision.geometry import is_closed
from dynnet.errors import MeshError

__all__ = [
    "MeshProblem",
    "mesh_problems",
    "repair_mesh",
    "require_outward",
    "require_sound_mesh",
]

#: Faces with an area below this fraction of the squared bounding-box diagonal are degenerate.
DEGENERATE_AREA = 1e-14
#: Vertices closer than this fraction of the bounding-box diagonal are duplicates.
DUPLICATE_DISTANCE = 1e-9

_REPAIR_HINT = (
    "--repair (dynnet run), repair=True (load_scenario) or dynnet.mesh_checks.repair_mesh fixes it"
)


@dataclass(frozen=True)
class MeshProblem:
    """One thing wrong with a mesh: its kind, how many elements, what it is and how to fix it."""

    kind: str
    count: int
    detail: str
    fix: str

    def __str__(self) -> str:
        return f"{self.detail} ({self.fix})"


def _as_arrays(vertices, faces) -> tuple[np.ndarray, np.ndarray, list[MeshProblem]]:
    try:
        v = np.asarray(vertices, dtype=np.float64)
        f = np.asarray(faces)
    except (TypeError, ValueError) as error:
        shape = MeshProblem("shape", 1, f"vertices/faces cannot be read as arrays ({error})",
                            "give (n, 3) float vertices and (f, 3) int faces")  # fmt: skip
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64), [shape]
    problems = []
    if v.ndim != 2 or v.shape[1] != 3:
        problems.append(MeshProblem("shape", 1, f"vertices have shape {v.shape}",
                                    "vertices must be (n, 3)"))  # fmt: skip
    if f.size and (f.ndim != 2 or f.shape[1] != 3 or not np.issubdtype(f.dtype, np.integer)):
        problems.append(MeshProblem("shape", 1, f"faces have shape {f.shape}, dtype {f.dtype}",
                                    "faces must be (f, 3) integer vertex indices"))  # fmt: skip
    if problems:
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64), problems
    return v, f.reshape(-1, 3).astype(np.int64), []


def mesh_problems(vertices, faces, *, closed: bool = True) -> list[MeshProblem]:
    """Everything that keeps ``(vertices, faces)`` from being a sound surface; ``[]`` if none.

    Always checked: finite vertices, face indices in range, degenerate faces (a repeated vertex or
    zero area). With ``closed`` (a surface an inside test relies on): every edge shared by exactly
    two faces (``open``: holes, often from ``duplicate-vertices``; ``non-manifold``: three or
    more faces), neighbouring faces wound the same way, and a positive enclosed volume
    (``inverted``: normals pointing inward).
    """
    v, f, problems = _as_arrays(vertices, faces)
    if problems:
        return problems
    if len(f) == 0:
        return [MeshProblem("no-faces", 0, "the mesh has no triangles", "give a triangle mesh")]
    bad = (f < 0) | (f >= len(v))
    if bad.any():
        row = int(np.flatnonzero(bad.any(axis=1))[0])
        return [MeshProblem("bad-index", int(bad.any(axis=1).sum()),
                            f"{int(bad.any(axis=1).sum())} faces use vertex indices outside "
                            f"0..{len(v) - 1} (e.g. face {row}: {f[row].tolist()})",
                            "the faces must index the vertices")]  # fmt: skip
    finite = np.isfinite(v).all(axis=1)
    if not finite.all():
        first = int(np.flatnonzero(~finite)[0])
        problems.append(MeshProblem(
            "non-finite", int((~finite).sum()),
            f"{int((~finite).sum())} vertices are not finite (NaN or inf; e.g. vertex {first})",
            "correct them; the repairs (--repair, repair_mesh) drop the faces that use them and "
            "fill the holes",
        ))  # fmt: skip
    used = np.unique(f)
    good = v[finite]
    diag = float(np.linalg.norm(np.ptp(good, axis=0))) if len(good) else 0.0
    corners = v[f]
    with np.errstate(invalid="ignore", over="ignore"):  # non-finite vertices: reported above
        area = 0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0],
                                             corners[:, 2] - corners[:, 0]), axis=1)  # fmt: skip
    repeated = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 2] == f[:, 0])
    flat = repeated | (np.isfinite(area) & (area <= DEGENERATE_AREA * diag**2))
    if flat.any():
        problems.append(MeshProblem(
            "degenerate-faces", int(flat.sum()),
            f"{int(flat.sum())} degenerate faces (zero area or a repeated vertex; e.g. face "
            f"{int(np.flatnonzero(flat)[0])})",
            f"remove them; {_REPAIR_HINT}",
        ))  # fmt: skip
    ok = finite[used]
    keys = np.round((v[used[ok]] - good.min(axis=0)) / max(DUPLICATE_DISTANCE * diag, 1e-300))
    duplicates = int(ok.sum() - len(np.unique(keys, axis=0))) if ok.any() else 0
    duplicate = MeshProblem(
        "duplicate-vertices", duplicates,
        f"{duplicates} vertices duplicate others (two nodes at one place: the faces around "
        "them are not joined)", f"merge them; {_REPAIR_HINT}",
    )  # fmt: skip
    if not closed:
        return [*problems, duplicate] if duplicates else problems
    proper = f[~repeated]  # a face repeating a vertex has no proper edges
    tail, head = proper.reshape(-1), proper[:, [1, 2, 0]].reshape(-1)
    n = np.int64(len(v))
    undirected = np.minimum(tail, head) * n + np.maximum(tail, head)
    count = np.unique(undirected, return_counts=True)[1]
    open_edges, crowded = int((count == 1).sum()), int((count > 2).sum())
    if open_edges:
        cause = (f"; {duplicates} vertices duplicate others, so faces that meet are not joined"
                 if duplicates else "")  # fmt: skip
        problems.append(MeshProblem(
            "open", open_edges,
            f"not closed: {open_edges} boundary edges (edges of only one face){cause}",
            "merge duplicate vertices and fill the holes; " + _REPAIR_HINT
            + " for duplicates and small holes",
        ))  # fmt: skip
    if duplicates and not open_edges:
        problems.append(duplicate)
    if crowded:
        problems.append(MeshProblem(
            "non-manifold", crowded, f"non-manifold: {crowded} edges are shared by more than two "
            "faces", "remove duplicated or stray faces so that each edge joins exactly two faces "
            "(--repair removes duplicated faces)",
        ))  # fmt: skip
    same_way = int((np.unique(tail * n + head, return_counts=True)[1] > 1).sum())
    if same_way:
        problems.append(MeshProblem(
            "inconsistent-winding", same_way,
            f"inconsistent winding: {same_way} edges are traversed the same way by both their "
            "faces (neighbouring normals disagree)",
            f"rewind the faces consistently; {_REPAIR_HINT}",
        ))  # fmt: skip
    if not problems:
        volume = float(np.einsum("ij,ij->i", corners[:, 0],
                                 np.cross(corners[:, 1], corners[:, 2])).sum()) / 6.0  # fmt: skip
        if volume < 0:
            problems.append(MeshProblem(
                "inverted", len(f), f"inverted: the enclosed volume is {volume:.6g} < 0 (the "
                "normals point inward)", f"reverse every face's vertex order; {_REPAIR_HINT}",
            ))  # fmt: skip
        elif volume == 0:
            problems.append(
                MeshProblem(
                    "degenerate-faces", len(f), "the surface encloses no volume", "give a solid"
                )
            )
    return problems


def require_sound_mesh(vertices, faces, name: str, value: object = None, *,
                       closed: bool = True) -> None:  # fmt: skip
    """Raise :class:`~dynnet.errors.MeshError` naming ``name`` (and ``value``, e.g. the file)
    with every problem of :func:`mesh_problems` and how to fix it.

    >>> import numpy as np
    >>> from dynnet.meshes import subdivided_box
    >>> box = subdivided_box(2.0, 1)
    >>> require_sound_mesh(box.vertices, box.faces[:, ::-1], "mesh", "box.obj")
    Traceback (most recent call last):
    ...
    dynnet.errors.MeshError: mesh = 'box.obj': damaged mesh (8 vertices, 12 faces): inverted: ...
    """
    problems = mesh_problems(vertices, faces, closed=closed)
    if problems:
        size = f"{len(np.asarray(vertices))} vertices, {len(np.asarray(faces))} faces"
        text = "; ".join(str(p) for p in problems)
        where = name if value is None else f"{name} = {value!r}"
        raise MeshError(f"{where}: damaged mesh ({size}): {text}")


def require_outward(positions: np.ndarray, faces: np.ndarray, face_object: np.ndarray,
                    names) -> None:  # fmt: skip
    """Refuse an object whose faces form a closed surface enclosing a negative volume.

    Collision detection takes the faces as outward-facing (section 2.2); an inverted object
    would never be found penetrated. Open surfaces are left to the winding-number inside tests.
    """
    for obj, name in enumerate(names):
        own = faces[face_object == obj]
        if len(own) == 0 or not is_closed(own):
            continue
        corners = positions[own]
        volume = float(np.einsum("ij,ij->i", corners[:, 0],
                                 np.cross(corners[:, 1], corners[:, 2])).sum()) / 6.0  # fmt: skip
        if volume < 0:
            raise MeshError(
                f"faces of object {name!r}: the closed surface encloses a volume of {volume:.6g}"
                " < 0, so its normals point inward; reverse each face's vertex order (faces[:, "
                "::-1]) or repair the mesh with dynnet.mesh_checks.repair_mesh"
            )


def repair_mesh(mesh):
    """A repaired copy of the trimesh ``mesh`` and ``{what: how many}`` it changed.

    In order: drop the faces that use non-finite vertices, merge duplicate vertices, drop
    degenerate and duplicated faces and unreferenced vertices, fill holes, make the winding
    consistent, and turn an inverted surface outward (trimesh's repairs). Vertex numbering can
    change. What cannot be repaired (large holes, non-manifold edges) is still reported by
    :func:`mesh_problems` afterwards.
    """
    import trimesh

    v = np.asarray(mesh.vertices, dtype=np.float64)
    f = np.asarray(mesh.faces, dtype=np.int64).reshape(-1, 3)
    changes: dict[str, int] = {}

    def note(what: str, count: int) -> None:
        if count:
            changes[what] = changes.get(what, 0) + int(count)

    in_range = ((f >= 0) & (f < len(v))).all(axis=1)
    note("faces_with_bad_indices_removed", int((~in_range).sum()))
    f = f[in_range]
    finite = np.isfinite(v).all(axis=1)
    keep = finite[f].all(axis=1) if len(f) else np.zeros(0, bool)
    note("faces_with_non_finite_vertices_removed", int((~keep).sum()))
    f = f[keep]
    v = np.where(finite[:, None], v, 0.0)
    out = trimesh.Trimesh(v, f, process=False)
    before = len(out.vertices)
    out.remove_unreferenced_vertices()
    unreferenced = before - len(out.vertices)
    before = len(out.vertices)
    out.merge_vertices()
    note("vertices_merged", before - len(out.vertices))
    note("unreferenced_vertices_removed", unreferenced)
    before = len(out.faces)
    out.update_faces(out.nondegenerate_faces())
    note("degenerate_faces_removed", before - len(out.faces))
    before = len(out.faces)
    out.update_faces(out.unique_faces())
    note("duplicate_faces_removed", before - len(out.faces))
    out.remove_unreferenced_vertices()
    if len(out.faces):
        before = len(out.faces)
        _fill_holes(out)
        note("faces_added_to_fill_holes", len(out.faces) - before)
        wound = np.asarray(out.faces).copy()
        trimesh.repair.fix_winding(out)
        if len(wound) == len(out.faces):
            note("faces_rewound", int((np.asarray(out.faces) != wound).any(axis=1).sum()))
        if out.is_watertight and out.volume < 0:
            out.invert()
            note("surface_inverted_outward", 1)
    return trimesh.Trimesh(
        np.asarray(out.vertices, dtype=np.float64),
        np.asarray(out.faces, dtype=np.int64),
        process=False,
    ), changes


def _fill_holes(mesh) -> None:
    """trimesh's hole filling, with fans over larger holes where this trimesh offers them."""
    import inspect

    import trimesh

    if "use_fan" in inspect.signature(trimesh.repair.fill_holes).parameters:
        trimesh.repair.fill_holes(mesh, use_fan=True)
    else:  # pragma: no cover - older trimesh
        trimesh.repair.fill_holes(mesh)
