"""The ``[[objects]]`` of a scenario: a mesh (a primitive or a file), its placement,
its fixed nodes (section 2.5's ``Status``), its interior points and internal
edges (section 2.4.1), and the overlap moves of ``NAME@2x``."""

from __future__ import annotations

import inspect
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from dynnet.errors import InputError
from dynnet.scenarios.loader.values import (
    _NAME,
    _check_keys,
    _fail,
    _integer,
    _nonzero_vector,
    _number,
    _string,
    _suggest,
    _table,
    _vector,
)

if TYPE_CHECKING:
    import numpy as np

    from dynnet.material import Material

__all__ = ["MESH_PRIMITIVES", "ObjectSpec", "OverlapMove"]


#: ``mesh.primitive`` -> (function in dynnet.meshes, {parameter: kind}), kind "length" (a
#: number > 0) or "count" (an int >= the minimum in _COUNT_MINIMUM).
MESH_PRIMITIVES: dict[str, tuple[str, dict[str, str]]] = {
    "paper-sphere": ("paper_sphere", {"radius": "length"}),
    "paper-cube": ("paper_cube", {"edge": "length"}),
    "uv-sphere": ("uv_sphere", {"radius": "length", "segments": "count", "rings": "count"}),
    "box": ("subdivided_box", {"edge": "length", "divisions": "count"}),
    "cylinder": ("cylinder", {"radius": "length", "height": "length", "segments": "count",
                              "sections": "count", "cap_rings": "count"}),
}  # fmt: skip


_COUNT_MINIMUM = {"segments": 3, "rings": 1, "divisions": 1, "sections": 1, "cap_rings": 1}


_OBJECT_KEYS = ("name", "mesh", "rotation", "translation", "material", "fixed", "interior",
                "edge_rule", "force")  # fmt: skip


_OVERLAP_KEYS = ("object", "direction", "depth")


#: ``NAME@2x``: the scenario NAME at twice its overlap (:meth:`Scenario.at_overlap`)
_OVERLAP_SUFFIX = re.compile(r"^(?P<factor>[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?)x$")


def _edge_rule(value: object, path: str):
    if isinstance(value, str):
        if value in ("faces", "tetrahedra"):
            return value
        raise _fail(path, value, 'must be "faces", "tetrahedra" or {distance = threshold}'
                    + _suggest(value, ("faces", "tetrahedra", "distance")))  # fmt: skip
    if isinstance(value, dict):
        _check_keys(value, ("distance",), path)
        if "distance" not in value:
            raise _fail(path, value, "a table edge rule is {distance = threshold}")
        return ("distance", _number(value["distance"], f"{path}.distance", positive=True))
    raise _fail(path, value, 'must be "faces", "tetrahedra" or {distance = threshold}')


@dataclass(frozen=True)
class ObjectSpec:
    """One validated ``[[objects]]`` entry."""

    name: str
    mesh: dict
    mesh_file: Path | None
    translation: tuple[float, float, float]
    material: Material
    fixed: Any
    interior: dict | None
    edge_rule: Any
    force: tuple[float, float, float] | None
    rotation: tuple[tuple[float, float, float], float] | None = None
    """(unit axis, degrees), applied to the mesh about its own origin before the translation."""


@dataclass(frozen=True)
class OverlapMove:
    """One validated ``[overlap]`` entry: ``object`` presses deeper when moved along the unit
    vector ``direction``; ``depth`` is how far it overlaps the others along it at 1x."""

    object: str
    direction: tuple[float, float, float]
    depth: float


def _check_rotation(value: object, path: str) -> tuple[tuple[float, float, float], float]:
    table = _table(value, path)
    _check_keys(table, ("axis", "degrees"), path)
    for key in ("axis", "degrees"):
        if key not in table:
            raise _fail(f"{path}.{key}", None, "is required: rotation = {axis = [x, y, z], "
                        "degrees = angle}")  # fmt: skip
    axis = _nonzero_vector(table["axis"], f"{path}.axis", "the axis of the rotation")
    return axis, _number(table["degrees"], f"{path}.degrees")


def _rotation_matrix(axis: tuple[float, float, float], degrees: float) -> np.ndarray:
    """The rotation by ``degrees`` about the unit ``axis`` (right-handed, Rodrigues' formula);
    entries below 1e-15 in magnitude are set to 0, so quarter turns permute coordinates
    exactly."""
    import numpy as np

    x, y, z = axis
    angle = math.radians(degrees)
    c, s, t = math.cos(angle), math.sin(angle), 1.0 - math.cos(angle)
    matrix = np.array([
        [c + x * x * t, x * y * t - z * s, x * z * t + y * s],
        [y * x * t + z * s, c + y * y * t, y * z * t - x * s],
        [z * x * t - y * s, z * y * t + x * s, c + z * z * t],
    ])  # fmt: skip
    matrix[np.abs(matrix) < 1e-15] = 0.0
    return matrix


def _check_mesh(value: object, path: str, base_dir: Path | None) -> tuple[dict, Path | None]:
    table = _table(value, path)
    if ("primitive" in table) == ("path" in table):
        raise _fail(path, table, "give exactly one of 'primitive' (with its parameters) or "
                    "'path' (a mesh file)")  # fmt: skip
    if "path" in table:
        _check_keys(table, ("path",), path)
        given = _string(table["path"], f"{path}.path")
        file = Path(given).expanduser()
        if not file.is_absolute():
            file = (base_dir or Path.cwd()) / file
        if file.is_dir():
            raise _fail(f"{path}.path", given, f"is a directory, not a mesh file ({file})")
        if not file.is_file():
            raise _fail(f"{path}.path", given, f"mesh file not found (looked for {file})")
        return table, file
    primitive = table["primitive"]
    if not isinstance(primitive, str) or primitive not in MESH_PRIMITIVES:
        raise _fail(f"{path}.primitive", primitive,
                    f"unknown primitive{_suggest(primitive, MESH_PRIMITIVES)} "
                    f"(known: {', '.join(MESH_PRIMITIVES)})")  # fmt: skip
    _, parameters = MESH_PRIMITIVES[primitive]
    _check_keys(table, ("primitive", *parameters), path)
    for key, kind in parameters.items():
        if key in table:
            if kind == "length":
                _number(table[key], f"{path}.{key}", positive=True)
            else:
                _integer(table[key], f"{path}.{key}", _COUNT_MINIMUM[key])
    return table, None


def _check_fixed(value: object, path: str):
    from dynnet.regions import check_spec

    if isinstance(value, str):
        spec = value
    elif isinstance(value, list) and all(isinstance(v, str) for v in value):
        spec = list(value)
    elif isinstance(value, list) and all(
        isinstance(v, int) and not isinstance(v, bool) for v in value
    ):
        if any(v < 0 for v in value):
            raise _fail(path, value, "node indices must be >= 0")
        import numpy as np

        spec = np.asarray(value, dtype=np.int64)
    else:
        raise _fail(path, value, 'must be "all", "none", a half-space such as "z >= 45", a list '
                    "of half-spaces, or a list of node indices")  # fmt: skip
    try:
        check_spec(spec)
    except InputError as error:
        raise type(error)(f"{path}: {error}") from None
    return spec


def _check_interior(value: object, path: str) -> dict:
    table = _table(value, path)
    if ("grid" in table) == ("random" in table):
        raise _fail(path, table, "give exactly one of 'grid' (a spacing) or 'random' (a count)")
    if "grid" in table:
        _check_keys(table, ("grid", "offset", "margin"), path)
        _number(table["grid"], f"{path}.grid", positive=True)
        if "offset" in table:
            _vector(table["offset"], f"{path}.offset")
    else:
        _check_keys(table, ("random", "seed", "margin"), path)
        _integer(table["random"], f"{path}.random", 0)
        if "seed" in table:
            _integer(table["seed"], f"{path}.seed", 0)
    if "margin" in table:
        _number(table["margin"], f"{path}.margin", minimum=0.0)
    return table


def _check_object(value: object, i: int, base_dir: Path | None) -> ObjectSpec:
    path = f"objects[{i}]"
    table = _table(value, path)
    _check_keys(table, _OBJECT_KEYS, path)
    for key in ("name", "mesh", "material"):
        if key not in table:
            raise _fail(f"{path}.{key}", None, "is required")
    name = _string(table["name"], f"{path}.name")
    if not _NAME.match(name):
        raise _fail(f"{path}.name", name, "must be letters, digits, '_', '.' or '-' (it names "
                    "the object's mesh file in the results)")  # fmt: skip
    mesh, mesh_file = _check_mesh(table["mesh"], f"{path}.mesh", base_dir)
    material = _table(table["material"], f"{path}.material")
    _check_keys(material, ("k", "h"), f"{path}.material")
    if "k" not in material:
        raise _fail(f"{path}.material.k", None, "is required (the stiffness, section 2.9)")
    k = _number(material["k"], f"{path}.material.k", positive=True)
    h = _number(material.get("h", 0.0), f"{path}.material.h")
    if not -1.0 < h < 0.5:
        raise _fail(f"{path}.material.h", material["h"],
                    "Poisson's ratio must lie in the open interval (-1, 0.5)")  # fmt: skip
    translation = _vector(table.get("translation", [0.0, 0.0, 0.0]), f"{path}.translation")
    fixed = _check_fixed(table.get("fixed", "none"), f"{path}.fixed")
    interior = _check_interior(table["interior"], f"{path}.interior") if "interior" in table \
        else None  # fmt: skip
    rule = _edge_rule(table["edge_rule"], f"{path}.edge_rule") if "edge_rule" in table else None
    force = _vector(table["force"], f"{path}.force") if "force" in table else None
    rotation = _check_rotation(table["rotation"], f"{path}.rotation") if "rotation" in table \
        else None  # fmt: skip
    from dynnet.material import Material

    return ObjectSpec(name, mesh, mesh_file, translation, Material(k, h), fixed, interior, rule,
                      force, rotation)  # fmt: skip


def _load_mesh(spec: ObjectSpec, path: str, repair: bool = False) -> tuple[Any, dict | None]:
    """The object's mesh and, for a file mesh loaded with ``repair``, what the repairs changed.

    A file mesh must be a sound closed surface (:func:`dynnet.mesh_checks.mesh_problems`), as
    the inside tests need; with ``repair`` trimesh's repairs are applied first."""
    from dynnet import meshes

    if spec.mesh_file is None:
        function, parameters = MESH_PRIMITIVES[spec.mesh["primitive"]]
        kwargs = {k: v for k, v in spec.mesh.items() if k in parameters}
        try:
            return _rotated(getattr(meshes, function)(**kwargs), spec.rotation), None
        except InputError as error:
            raise type(error)(f"{path}: {error}") from None
    from dynnet.mesh_checks import repair_mesh, require_sound_mesh

    mesh = _read_mesh_file(spec, path)
    changes = None
    if repair:
        mesh, changes = repair_mesh(mesh)
    where = f"{path}.path" + (" (after --repair)" if repair else "")
    require_sound_mesh(mesh.vertices, mesh.faces, where, spec.mesh["path"])
    return _rotated(mesh, spec.rotation), changes


def _rotated(mesh, rotation: tuple[tuple[float, float, float], float] | None):
    """``mesh`` turned by the object's ``rotation`` about its own origin (vertex and face
    order kept), or ``mesh`` itself without one."""
    import numpy as np
    import trimesh

    if rotation is None:
        return mesh
    vertices = np.asarray(mesh.vertices, dtype=float) @ _rotation_matrix(*rotation).T
    return trimesh.Trimesh(vertices, np.asarray(mesh.faces, dtype=np.int64), process=False)


def _primitive_size(mesh: dict) -> tuple[int, int, float, float]:
    """Vertices, faces, bounding-box edge and the share of the box inside, of a primitive."""
    from dynnet import meshes

    function, _ = MESH_PRIMITIVES[mesh["primitive"]]
    parameters = inspect.signature(getattr(meshes, function)).parameters
    given = {**{k: p.default for k, p in parameters.items()}, **mesh}
    if function == "cylinder":
        s, n, c = given["segments"], given["sections"], given["cap_rings"]
        radius, height = float(given["radius"]), float(given["height"])
        extent = max(2.0 * radius, height)
        return (s * (n + 1) + 2 * (s * (c - 1) + 1), 2 * s * n + 2 * s * (2 * c - 1), extent,
                math.pi * radius**2 * height / extent**3)  # fmt: skip
    if "radius" in given:  # the UV spheres (the paper's: 32 x 32)
        s, r = given.get("segments", 32), given.get("rings", 32)
        return s * r + 2, 2 * s * r, 2.0 * float(given["radius"]), math.pi / 6.0
    d = given.get("divisions", 16)  # the boxes (the paper's cube: 16 x 16 per face)
    return 6 * d * d + 2, 12 * d * d, float(given["edge"]), 1.0


def _read_mesh_file(spec: ObjectSpec, path: str):
    """The file mesh as it is in the file (no processing: the vertex order is kept)."""
    import numpy as np
    import trimesh

    try:
        loaded = trimesh.load(spec.mesh_file, force="mesh", process=False)
    except Exception as error:  # trimesh raises many kinds on unreadable files
        raise _fail(f"{path}.path", spec.mesh["path"],
                    f"could not be read as a triangle mesh: {error}") from None  # fmt: skip
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise _fail(f"{path}.path", spec.mesh["path"], "holds no triangles")
    return trimesh.Trimesh(np.asarray(loaded.vertices, dtype=float),
                           np.asarray(loaded.faces, dtype=np.int64), process=False)  # fmt: skip


def _check_overlap(value: object, names: list[str]) -> tuple[OverlapMove, ...]:
    """The ``[overlap]`` table (or array of tables) as :class:`OverlapMove` entries."""
    if isinstance(value, dict):
        entries = [(value, "overlap")]
    elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
        entries = [(v, f"overlap[{i}]") for i, v in enumerate(value)]
    else:
        raise _fail("overlap", value, "must be a table {object, direction, depth} or an array "
                    "of such tables ([[overlap]])")  # fmt: skip
    moves: list[OverlapMove] = []
    for table, path in entries:
        _check_keys(table, _OVERLAP_KEYS, path)
        for key in _OVERLAP_KEYS:
            if key not in table:
                raise _fail(f"{path}.{key}", None, "is required (object: the object that moves, "
                            "direction: where it moves to press deeper, depth: its overlap "
                            "along it)")  # fmt: skip
        name = _string(table["object"], f"{path}.object")
        if name not in names:
            raise _fail(f"{path}.object", name, f"no such object{_suggest(name, names)} "
                        f"(objects: {', '.join(names)})")  # fmt: skip
        if any(move.object == name for move in moves):
            raise _fail(f"{path}.object", name, "named twice: each object moves once")
        direction = _nonzero_vector(table["direction"], f"{path}.direction",
                                    "the direction the object moves to press deeper")  # fmt: skip
        depth = _number(table["depth"], f"{path}.depth", positive=True)
        moves.append(OverlapMove(name, direction, depth))
    return tuple(moves)


def _tidy(x: float) -> float:
    """``x`` rounded to 12 significant digits (``-29.7 + 15.3`` is written ``-14.4``); a
    translation and the bound of a half-space through the mesh's origin stay equal."""
    return float(f"{x:.12g}")


def _shifted_fixed(value: Any, shift: list[float]) -> Any:
    """A ``fixed`` value with its half-spaces moved by ``shift``; "all", "none" and node
    indices unchanged."""
    from dynnet.regions import parse_half_space

    def move(spec: str) -> str:
        if spec.strip().lower() in ("all", "none"):
            return spec
        axis, op, bound = parse_half_space(spec)
        return f"{'xyz'[axis]} {op} {_tidy(bound + shift[axis])!r}"

    if isinstance(value, str):
        return move(value)
    if isinstance(value, list) and all(isinstance(v, str) for v in value):
        return [move(v) for v in value]
    return value


def _split_overlap_suffix(name: str) -> tuple[str, float | None]:
    """``"paper@2x"`` -> ``("paper", 2.0)``; a name without ``@`` -> ``(name, None)``."""
    base, at, suffix = name.rpartition("@")
    if not at or "/" in suffix or "\\" in suffix:
        return name, None
    match = _OVERLAP_SUFFIX.match(suffix)
    if match is None:
        raise _fail(f"scenario {name!r}: overlap suffix", f"@{suffix}",
                    f"must be @<factor>x with a number > 0, e.g. {base}@2x")  # fmt: skip
    return base, float(match["factor"])
