"""Scenario files: a whole experiment (objects, detector, solver settings) as a TOML file.

The format is documented in ``docs/scenario-format.md``. A scenario is parsed with
:mod:`tomllib` and validated here, key by key; nothing in it is ever executed (fixed regions are
parsed by :func:`dynnet.meshes.fixed_mask`'s regular expression, detectors are looked up in
:data:`DETECTOR_KINDS`, solver keys are checked against :func:`dynnet.run`'s signature). Every
error is a :class:`dynnet.errors.InputError` naming the key path (``objects[1].material.k``), the
value and the rule. numpy, the meshes and the materials are imported where a scenario needs
them, so an error in a file (or a missing one) is reported without them.
"""

from __future__ import annotations

import copy
import difflib
import importlib
import inspect
import math
import re
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

from dynnet.errors import InputError, InputTypeError

if TYPE_CHECKING:
    import numpy as np

    from dynnet.material import Material

__all__ = [
    "DETECTOR_KINDS",
    "MESH_PRIMITIVES",
    "OverlapMove",
    "Scenario",
    "builtin_scenarios",
    "default_engine",
    "detector_classes",
    "load_scenario",
    "parse_scenario",
    "solver_keys",
    "to_toml",
]

#: ``[detector] kind`` -> (module, class name). Looked up lazily, so a detector that is not
#: importable only fails the scenarios that use it. Add new detectors here.
DETECTOR_KINDS: dict[str, tuple[str, str]] = {
    "radial": ("dynnet.collision.detectors", "RadialDetector"),
    "nearest": ("dynnet.collision.detectors", "NearestVertexDetector"),
    "surface": ("dynnet.collision.surface", "SurfacePointDetector"),
}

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

_TOP_KEYS = ("name", "description", "seed", "edge_rule", "detector", "solver", "overlap",
             "objects")  # fmt: skip
_OBJECT_KEYS = ("name", "mesh", "rotation", "translation", "material", "fixed", "interior",
                "edge_rule", "force")  # fmt: skip
_OVERLAP_KEYS = ("object", "direction", "depth")
#: ``NAME@2x``: the scenario NAME at twice its overlap (:meth:`Scenario.at_overlap`)
_OVERLAP_SUFFIX = re.compile(r"^(?P<factor>[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?)x$")
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
_BUILTIN_PACKAGE = "dynnet.scenarios"


# --------------------------------------------------------------------------------------------
# Errors and small checks
# --------------------------------------------------------------------------------------------


def _fail(path: str, value: object, rule: str) -> InputError:
    return InputError(f"{path} = {value!r}: {rule}")


def _suggest(word: str, choices) -> str:
    close = difflib.get_close_matches(str(word), list(choices), n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


def _check_keys(table: Mapping, allowed, path: str) -> None:
    for key in table:
        if key not in allowed:
            where = f"{path}.{key}" if path else key
            raise InputError(
                f"{where}: unknown key {key!r}{_suggest(key, allowed)} "
                f"(allowed: {', '.join(allowed)})"
            )


def _table(value: object, path: str) -> dict:
    if not isinstance(value, dict):
        raise _fail(path, value, "must be a table")
    return value


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _number(value: object, path: str, *, positive: bool = False, minimum: float | None = None):
    if not _is_number(value) or not math.isfinite(value):
        raise _fail(path, value, "must be a finite number")
    if positive and not value > 0:
        raise _fail(path, value, "must be > 0")
    if minimum is not None and value < minimum:
        raise _fail(path, value, f"must be >= {minimum}")
    return float(value)


def _integer(value: object, path: str, minimum: int) -> int:
    if not isinstance(value, int) or isinstance(value, bool) or value < minimum:
        raise _fail(path, value, f"must be an integer >= {minimum}")
    return value


def _vector(value: object, path: str) -> tuple[float, float, float]:
    if not isinstance(value, list) or len(value) != 3:
        raise _fail(path, value, "must be a list of 3 finite numbers")
    return tuple(_number(x, f"{path}[{i}]") for i, x in enumerate(value))  # type: ignore


def _string(value: object, path: str) -> str:
    if not isinstance(value, str):
        raise _fail(path, value, "must be a string")
    return value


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


# --------------------------------------------------------------------------------------------
# Registries checked against signatures
# --------------------------------------------------------------------------------------------


def solver_keys() -> dict[str, inspect.Parameter]:
    """The valid ``[solver]`` keys: every keyword-only parameter of :func:`dynnet.run` except
    ``callback``, read from its signature (so new options are accepted as soon as run() has
    them)."""
    from dynnet.solve.runner import run

    return {
        name: p
        for name, p in inspect.signature(run).parameters.items()
        if p.kind is inspect.Parameter.KEYWORD_ONLY and name not in ("callback", "trace")
    }


def _run_default(name: str) -> Any:
    """The default of :func:`dynnet.run`'s parameter ``name`` (``inspect.Parameter.empty`` when
    it has none or no such parameter)."""
    from dynnet.solve.runner import run

    parameter = inspect.signature(run).parameters.get(name)
    return inspect.Parameter.empty if parameter is None else parameter.default


def _check_mode(table: dict, path: str) -> None:
    """Validate ``mode`` and ``options`` with :func:`dynnet.solve.modes.resolve`, when both
    exist."""
    keys = solver_keys()
    if "mode" not in keys:
        return
    try:
        from dynnet.solve.modes import resolve
    except ImportError:
        return
    mode = table.get("mode", keys["mode"].default)
    options = table.get("options") if "options" in keys else None
    try:
        resolve(mode, options)
    except InputError as error:
        raise type(error)(f"{path}.{error}") from None


def default_engine() -> str:
    """``"auto"``: :func:`dynnet.run` picks the direct solver or the vectorised rounds
    (:func:`dynnet.solve.direct.choose_engine`)."""
    return "auto"


def detector_classes() -> dict[str, type]:
    """The importable detector classes of :data:`DETECTOR_KINDS`, by kind."""
    found = {}
    for kind, (module, name) in DETECTOR_KINDS.items():
        try:
            found[kind] = getattr(importlib.import_module(module), name)
        except (ImportError, AttributeError):
            continue
    return found


def _detector_class(kind: object, path: str) -> type:
    if not isinstance(kind, str):
        raise _fail(path, kind, "must be a string naming a detector kind")
    if kind not in DETECTOR_KINDS:
        raise _fail(path, kind, f"unknown detector kind{_suggest(kind, DETECTOR_KINDS)} "
                    f"(known: {', '.join(DETECTOR_KINDS)})")  # fmt: skip
    module, name = DETECTOR_KINDS[kind]
    try:
        return getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as error:
        rule = f"the detector {module}.{name} is not available ({error})"
        raise _fail(path, kind, rule) from None


def _detector_parameters(cls: type) -> dict[str, inspect.Parameter]:
    return {
        name: p
        for name, p in inspect.signature(cls).parameters.items()
        if p.kind not in (inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.VAR_KEYWORD)
    }


def _toml_to_python(value: Any) -> Any:
    """TOML arrays become tuples (hashable, what constructors expect for points)."""
    if isinstance(value, list):
        return tuple(_toml_to_python(v) for v in value)
    if isinstance(value, dict):
        return {k: _toml_to_python(v) for k, v in value.items()}
    return value


def _known_modes() -> tuple[str, ...] | None:
    if "mode" not in solver_keys():
        return ("paper",)
    try:
        from dynnet.solve.modes import MODES
    except ImportError:
        return None
    return tuple(MODES)


def _check_detector_modes(value: object, path: str) -> tuple[str, ...]:
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise _fail(path, value, "must be a non-empty list of mode names")
    known = _known_modes()
    for i, mode in enumerate(value):
        if known is not None and mode not in known:
            rule = f"unknown mode{_suggest(mode, known)} (modes: {', '.join(known)})"
            raise _fail(f"{path}[{i}]", mode, rule)
    return tuple(value)


def _check_detector(table: dict, path: str = "detector") -> tuple[str, dict, tuple | None]:
    table = _table(table, path)
    if "kind" not in table:
        raise _fail(path, table, f"needs a 'kind' (one of {', '.join(DETECTOR_KINDS)})")
    cls = _detector_class(table["kind"], f"{path}.kind")
    params = {k: v for k, v in table.items() if k not in ("kind", "modes")}
    modes = _check_detector_modes(table["modes"], f"{path}.modes") if "modes" in table else None
    accepted = _detector_parameters(cls)
    _check_keys(params, ("kind", "modes", *accepted), path)
    missing = [
        name for name, p in accepted.items()
        if p.default is inspect.Parameter.empty and name not in params
    ]  # fmt: skip
    if missing:
        raise _fail(f"{path}.{missing[0]}", None,
                    f"required by the {table['kind']!r} detector ({cls.__name__})")  # fmt: skip
    return table["kind"], params, modes


def _build_detector(kind: str, params: dict, path: str = "detector"):
    cls = _detector_class(kind, f"{path}.kind")
    try:
        return cls(**{k: _toml_to_python(v) for k, v in params.items()})
    except InputError as error:
        raise type(error)(f"{path}: {error}") from None
    except (TypeError, ValueError) as error:
        raise InputError(f"{path} = {params!r}: {cls.__name__} refused it: {error}") from None


_KINDS = {
    "bool": ("true or false", lambda v: isinstance(v, bool)),
    "int": ("an integer", lambda v: isinstance(v, int) and not isinstance(v, bool)),
    "float": ("a number", lambda v: _is_number(v) and math.isfinite(v)),
    "str": ("a string", lambda v: isinstance(v, str)),
    "Mapping": ("a table", lambda v: isinstance(v, dict)),
    "dict": ("a table", lambda v: isinstance(v, dict)),
}


def _expected_kinds(parameter: inspect.Parameter) -> list[str]:
    """What a ``[solver]`` value may be, from run()'s default and annotation."""
    default = parameter.default
    if default is not None and default is not inspect.Parameter.empty:
        kind = type(default).__name__
        if kind in _KINDS:
            return ["float", "int"] if kind == "float" else [kind]
    annotation = parameter.annotation
    text = annotation if isinstance(annotation, str) else getattr(annotation, "__name__", "")
    if annotation is not inspect.Parameter.empty and not isinstance(annotation, str):
        text = str(annotation)
    words = set(re.findall(r"[A-Za-z_]+", text))
    kinds = [kind for kind in _KINDS if kind in words]
    if "float" in kinds and "int" not in kinds:
        kinds.append("int")
    return kinds


def _check_solver_value(value: object, parameter: inspect.Parameter, where: str) -> None:
    kinds = _expected_kinds(parameter)
    if not kinds or any(_KINDS[kind][1](value) for kind in kinds):
        if kinds == ["int"] and value < 0:
            raise _fail(where, value, "must be an integer >= 0")
        return
    words = sorted({_KINDS[kind][0] for kind in kinds})
    raise _fail(where, value, f"must be {' or '.join(words)}")


def _check_solver(table: object, path: str = "solver") -> dict:
    table = _table(table, path)
    keys = solver_keys()
    _check_keys(table, tuple(keys), path)
    for key, value in table.items():
        _check_solver_value(value, keys[key], f"{path}.{key}")
    if "engine" in table:
        from dynnet.solve.scheduler import engine_names

        engines = engine_names()
        engine = table["engine"]
        if engine not in engines:
            rule = f"must be one of {engines}{_suggest(engine, engines)}"
            raise _fail(f"{path}.engine", engine, rule)
    _check_mode(table, path)
    return dict(table)


# --------------------------------------------------------------------------------------------
# Objects
# --------------------------------------------------------------------------------------------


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


def _nonzero_vector(value: object, path: str, what: str) -> tuple[float, float, float]:
    """A list of 3 finite numbers, not all 0, scaled to unit length."""
    vector = _vector(value, path)
    norm = math.sqrt(sum(x * x for x in vector))
    if not norm > 0 or not math.isfinite(norm):
        raise _fail(path, value, f"must be non-zero ({what})")
    return tuple(x / norm for x in vector)  # type: ignore[return-value]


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


# --------------------------------------------------------------------------------------------
# Overlap levels
# --------------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------------
# The scenario
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Scenario:
    """A validated scenario file.

    Two scenarios are equal when their parsed TOML (:attr:`data`) is equal.

    Attributes
    ----------
    name : str
        The ``name`` key, else the file's stem.
    data : dict
        The parsed TOML, as given (a copy is returned by :meth:`as_dict`).
    source : str
        The TOML text as given.
    path : Path or None
        The file it was read from (a built-in's file in the package; None for text).
    objects : tuple of ObjectSpec
    edge_rule : "faces", "tetrahedra", ("distance", d) or None
    detector_kind : str or None
        None when the file has no ``[detector]``: :func:`dynnet.run` then uses its mode's.
    detector_params : dict
    detector_modes : tuple of str or None
        The ``[detector] modes``: the detector is used only in these modes (others use
        :func:`dynnet.run`'s default detector); None: in every mode.
    repair : bool
        Repair damaged mesh files (:func:`dynnet.mesh_checks.repair_mesh`) instead of refusing
        them; :meth:`mesh_repairs` says what changed.
    solver : dict
        The ``[solver]`` table, keys valid for :func:`dynnet.run`.
    seed : int
    overlap : tuple of OverlapMove
        The ``[overlap]`` entries (empty without the table): what :meth:`at_overlap` moves.
    base_dir : Path or None
        The directory relative mesh paths were resolved against (None: the current one).
    """

    name: str
    data: dict
    source: str
    path: Path | None
    objects: tuple[ObjectSpec, ...]
    edge_rule: Any
    detector_kind: str | None
    detector_params: dict
    solver: dict
    seed: int
    description: str = ""
    detector_modes: tuple[str, ...] | None = None
    repair: bool = False
    overlap: tuple[OverlapMove, ...] = ()
    base_dir: Path | None = None

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Scenario):
            return NotImplemented
        return self.data == other.data

    def __hash__(self) -> int:
        return hash(self.source)

    def __repr__(self) -> str:
        names = ", ".join(o.name for o in self.objects)
        return f"Scenario({self.name!r}: {names}; detector {self.detector_kind!r})"

    def as_dict(self) -> dict:
        """A deep copy of the parsed TOML."""
        return copy.deepcopy(self.data)

    def as_toml(self) -> str:
        """The scenario as TOML text (from :attr:`data`; comments are not kept, see
        :attr:`source` for the text as given). Parses back to an equal scenario."""
        return to_toml(self.data)

    def at_overlap(self, factor: float) -> Scenario:
        """This scenario at ``factor`` times its overlap (``load_scenario("NAME@2x")``).

        Each ``[overlap]`` object is translated by ``(factor - 1) * depth * direction``, and its
        half-space fixed regions with it (so the same nodes stay fixed); nothing else changes.
        The result is parsed from the new file text (its :attr:`source`, which
        ``dynnet scenario show NAME@2x`` prints): its ``name`` gets the suffix ``@<factor>x``
        and its ``[overlap]`` depths are multiplied by ``factor`` (they are its own overlap).

        Parameters
        ----------
        factor : float
            Finite and > 0; 1 returns this scenario.

        Raises
        ------
        InputError
            ``factor`` is not a number > 0, or the scenario has no ``[overlap]`` table.
        """
        if not _is_number(factor) or not math.isfinite(factor) or not factor > 0:
            raise _fail(f"{self.name}: overlap factor", factor, "must be a finite number > 0")
        factor = float(factor)
        if factor == 1.0:
            return self
        if not self.overlap:
            raise _fail(f"{self.name}: overlap factor", factor, "the scenario has no [overlap] "
                        "table saying which object to move (docs/scenario-format.md)")  # fmt: skip
        data = self.as_dict()
        index = {spec.name: i for i, spec in enumerate(self.objects)}
        moved = []
        for move in self.overlap:
            i = index[move.object]
            shift = [(factor - 1.0) * move.depth * d for d in move.direction]
            table = data["objects"][i]
            placed = zip(self.objects[i].translation, shift, strict=True)
            table["translation"] = [_tidy(t + v) for t, v in placed]
            if "fixed" in table:
                table["fixed"] = _shifted_fixed(table["fixed"], shift)
            moved.append(f"# moved: {move.object!r} by {[_tidy(v) for v in shift]}\n")
        entries = data["overlap"] if isinstance(data["overlap"], list) else [data["overlap"]]
        for entry in entries:
            entry["depth"] = _tidy(factor * float(entry["depth"]))
        name = f"{self.name}@{factor:g}x"
        data["name"] = name
        header = (
            f"# {self.name} at {factor:g}x its overlap ({name}), written from its data: the "
            f"comments of\n# the original are not kept (dynnet scenario show {self.name}). Each "
            "[overlap] object is\n# translated by (factor - 1) * depth * direction, its fixed "
            "half-spaces with it; the\n# [overlap] depths are this file's own overlap.\n"
            f"{''.join(moved)}\n"
        )
        return parse_scenario(header + to_toml(data), base_dir=self.base_dir, name=name,
                              path=self.path, repair=self.repair)  # fmt: skip

    def object_edge_rule(self, i: int):
        """The internal-edge rule of object ``i``: its own ``edge_rule``, else the top-level one,
        else ``"faces"``."""
        own = self.objects[i].edge_rule
        if own is not None:
            return own
        return self.edge_rule if self.edge_rule is not None else "faces"

    def bodies(self) -> list:
        """The objects as :class:`dynnet.meshes.Body` (meshes built or read, interior points
        sampled; deterministic)."""
        from dynnet.meshes import Body, interior_grid, interior_random

        self.require_memory()
        bodies = []
        repairs = {}
        for i, spec in enumerate(self.objects):
            path = f"objects[{i}]"
            mesh, changes = _load_mesh(spec, f"{path}.mesh", self.repair)
            if changes is not None:
                repairs[spec.name] = changes
            interior = None
            if spec.interior is not None:
                placed = mesh.copy()
                placed.apply_translation(spec.translation)
                table = spec.interior
                try:
                    if "grid" in table:
                        interior = interior_grid(
                            placed, float(table["grid"]),
                            tuple(table.get("offset", (0.0, 0.0, 0.0))), table.get("margin"),
                        )  # fmt: skip
                    else:
                        interior = interior_random(
                            placed, table["random"], table.get("seed", self.seed),
                            float(table.get("margin", 0.0)),
                        )  # fmt: skip
                except InputError as error:
                    raise type(error)(f"{path}.interior: {error}") from None
            try:
                bodies.append(Body(spec.name, mesh, spec.material, fixed=spec.fixed,
                                   interior=interior, translation=spec.translation,
                                   edge_rule=self.object_edge_rule(i)))  # fmt: skip
            except InputError as error:
                raise type(error)(f"{path}: {error}") from None
        self.__dict__["_mesh_repairs"] = repairs
        self.__dict__["_setup_warnings"] = _empty_fixed_regions(self.objects, bodies)
        return bodies

    def require_memory(self) -> None:
        """Refuse (:class:`~dynnet.errors.ResourceError`) a scenario whose primitive meshes,
        interior points and network would not fit in the available memory, before building
        anything (:mod:`dynnet.limits`; mesh files are counted once loaded)."""
        from dynnet.limits import mesh_bytes, network_bytes, require_memory

        needed, nodes = 0, 0
        for i, spec in enumerate(self.objects):
            if spec.mesh_file is not None:
                continue
            vertices, faces, extent, share = _primitive_size(spec.mesh)
            interior = 0
            if spec.interior is not None and "grid" in spec.interior:
                interior = int(share * (extent / float(spec.interior["grid"])) ** 3)
            elif spec.interior is not None:
                interior = int(spec.interior["random"])
            per_node = 3 if self.object_edge_rule(i) == "faces" else 7  # Delaunay: ~7 per node
            needed += mesh_bytes(vertices, faces)
            needed += network_bytes(vertices + interior, per_node * (vertices + interior))
            nodes += vertices + interior
        require_memory(needed, f"scenario {self.name!r} (about {nodes} nodes)",
                       "use coarser meshes (fewer segments, rings or divisions) or a larger "
                       "interior grid spacing")  # fmt: skip

    def mesh_repairs(self) -> dict[str, dict[str, int]]:
        """``{object name: {repair: count}}`` of the mesh files repaired (``repair=True``), as
        :meth:`bodies` found them; empty without ``repair`` or when only primitives are used."""
        if not self.repair:
            return {}
        if "_mesh_repairs" not in self.__dict__:
            self.bodies()
        return dict(self.__dict__["_mesh_repairs"])

    def external_input(self, bodies: list | None = None) -> np.ndarray | None:
        """``s(v,in)`` (section 2.8) of every node from the objects' ``force``, or None."""
        if all(spec.force is None for spec in self.objects):
            return None
        import numpy as np

        bodies = self.bodies() if bodies is None else bodies
        rows = [
            np.tile(np.asarray(spec.force or (0.0, 0.0, 0.0)), (body.n_nodes, 1))
            for spec, body in zip(self.objects, bodies, strict=True)
        ]
        return np.vstack(rows)

    def network(self):
        """A new :class:`dynnet.DynamicNetwork` of the scenario (sections 2.3-2.5, 2.8)."""
        from dynnet.network import DynamicNetwork

        bodies = self.bodies()
        try:
            # each body carries its rule (its own, else the top-level one, else "faces")
            network = DynamicNetwork.from_meshes(bodies, None, self.external_input(bodies))
        except InputError as error:
            raise type(error)(f"objects: {error}") from None
        network.setup_warnings = list(self.__dict__.get("_setup_warnings", []))
        return network

    def mode(self, settings: Mapping | None = None) -> str:
        """The mode a run with ``settings`` (default: :attr:`solver`) uses: its ``mode``, else
        :func:`dynnet.run`'s default, else "paper" (a run() without modes)."""
        settings = self.solver if settings is None else settings
        default = _run_default("mode")
        return settings.get("mode", "paper" if default is inspect.Parameter.empty else default)

    def detector(self, mode: str | None = None):
        """A new detector built from the ``[detector]`` table, or None (run()'s default) when
        there is none or ``mode`` (default: :meth:`mode`) is not in its ``modes``."""
        if self.detector_kind is None:
            return None
        mode = self.mode() if mode is None else mode
        if self.detector_modes is not None and mode not in self.detector_modes:
            return None
        return _build_detector(self.detector_kind, self.detector_params)

    def run_settings(self, **overrides) -> dict:
        """The keyword arguments for :func:`dynnet.run`: ``[solver]``, then ``overrides`` (None
        values ignored); ``engine`` defaults to :func:`default_engine`."""
        settings = dict(self.solver)
        settings.update({k: v for k, v in overrides.items() if v is not None})
        settings.setdefault("engine", default_engine())
        _check_solver({k: v for k, v in settings.items()}, "solver")
        return settings

    def run(self, callback: Callable | None = None, network=None, trace=None, **overrides):
        """Build the network and the detector and :func:`dynnet.run` them (with ``trace``, a
        :class:`dynnet.files.trace.Trace`, if given)."""
        from dynnet.solve.runner import run

        network = self.network() if network is None else network
        settings = self.run_settings(**overrides)
        detector = self.detector(self.mode(settings))
        if trace is not None:
            settings["trace"] = trace
        return run(network, detector, callback=callback, **settings)


def _empty_fixed_regions(specs, bodies) -> list[str]:
    """A warning (:mod:`dynnet.solve.diagnostics`) for every fixed region that matches no node."""
    import numpy as np

    from dynnet.meshes import fixed_mask
    from dynnet.solve import diagnostics

    found: list[str] = []
    for i, (spec, body) in enumerate(zip(specs, bodies, strict=True)):
        if isinstance(spec.fixed, str) and spec.fixed.strip().lower() in ("none", "all"):
            continue
        points = body.world_vertices
        if body.interior is not None:
            points = np.vstack([points, body.interior])
        if not fixed_mask(points, spec.fixed).any():
            lo, hi = points.min(axis=0), points.max(axis=0)
            span = ", ".join(
                f"{axis} {a:.4g} .. {b:.4g}" for axis, a, b in zip("xyz", lo, hi, strict=True)
            )
            diagnostics.warn(
                f"objects[{i}].fixed = {spec.fixed!r} matches no node of {spec.name!r} (its "
                f"nodes span {span}): nothing of it is fixed",
                found,
            )
    return found


def parse_scenario(
    text: str, *, base_dir: str | Path | None = None, name: str | None = None,
    path: Path | None = None, repair: bool = False,
) -> Scenario:  # fmt: skip
    """Parse and validate scenario TOML ``text``; mesh paths are relative to ``base_dir``
    (default: the current directory). With ``repair``, damaged mesh files are repaired
    (:func:`dynnet.mesh_checks.repair_mesh`) instead of refused."""
    if not isinstance(text, str):
        raise InputTypeError(f"text = {type(text).__name__}: scenario TOML must be a str")
    where = str(path) if path is not None else (name or "<scenario>")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise InputError(f"{where}: TOML syntax error: {error}") from None
    base = Path(base_dir) if base_dir is not None else None
    _check_keys(data, _TOP_KEYS, "")
    scenario_name = data.get("name", name or (path.stem if path is not None else "scenario"))
    scenario_name = _string(scenario_name, "name")
    description = _string(data.get("description", ""), "description")
    seed = _integer(data.get("seed", 0), "seed", 0)
    rule = _edge_rule(data["edge_rule"], "edge_rule") if "edge_rule" in data else None
    if "objects" not in data:
        raise _fail("objects", None, "is required: at least two [[objects]] tables")
    objects = data["objects"]
    if not isinstance(objects, list) or len(objects) < 2:
        raise _fail("objects", objects, "must be at least two [[objects]] tables")
    specs = tuple(_check_object(o, i, base) for i, o in enumerate(objects))
    names = [s.name for s in specs]
    for i, n in enumerate(names):
        if names.index(n) != i:
            raise _fail(f"objects[{i}].name", n, "object names must be unique")
    modes = None
    if "detector" in data:
        kind, params, modes = _check_detector(data["detector"])
    elif _run_default("detector") is None:
        kind, params = None, {}  # run() picks its mode's detector
    else:
        raise _fail("detector", None, f"is required: a [detector] table with a kind (one of "
                    f"{', '.join(DETECTOR_KINDS)})")  # fmt: skip
    solver = _check_solver(data.get("solver", {}))
    overlap = _check_overlap(data["overlap"], names) if "overlap" in data else ()
    scenario = Scenario(scenario_name, data, text, path, specs, rule, kind, params, solver, seed,
                        description, modes, bool(repair), overlap, base)  # fmt: skip
    if kind is not None:  # validates the parameters (cheap: detectors are built lazily)
        _build_detector(kind, params)
    return scenario


def builtin_scenarios() -> dict[str, str]:
    """``{name: description}`` of the built-in scenarios (``dynnet/scenarios/*.toml``)."""
    out = {}
    entries = resources.files(_BUILTIN_PACKAGE).iterdir()
    for entry in sorted(entries, key=lambda e: e.name.removesuffix(".toml")):
        if entry.name.endswith(".toml"):
            data = tomllib.loads(entry.read_text(encoding="utf-8"))
            out[entry.name[: -len(".toml")]] = str(data.get("description", ""))
    return out


def builtin_source(name: str) -> str:
    """The TOML text of built-in scenario ``name``."""
    known = builtin_scenarios()
    if name not in known:
        raise InputError(
            f"scenario {name!r}: no such built-in scenario{_suggest(name, known)} "
            f"(built-in: {', '.join(known)}; or give a path to a .toml file)"
        )
    return resources.files(_BUILTIN_PACKAGE).joinpath(f"{name}.toml").read_text(encoding="utf-8")


def _builtin_file(name: str) -> Path | None:
    """The file of built-in ``name`` when the package lies on the file system (as installed
    by pip), else None; its mesh files are relative to it (``dynnet/scenarios/meshes/``)."""
    entry = resources.files(_BUILTIN_PACKAGE).joinpath(f"{name}.toml")
    return entry if isinstance(entry, Path) else None


def load_scenario(name_or_path: str | Path, *, repair: bool = False) -> Scenario:
    """A built-in scenario by name (see :func:`builtin_scenarios`), or a TOML file by path.

    A string that names an existing file, ends in ``.toml`` or contains a path separator is a
    path; mesh paths inside the file are relative to the file's directory (a built-in's: the
    package's ``dynnet/scenarios/``). Mesh files must be sound closed surfaces; with ``repair``
    damaged ones are repaired instead (:meth:`Scenario.mesh_repairs` says what changed).

    A suffix ``@<factor>x`` (``"paper@2x"``, ``"my.toml@1.5x"``) gives the scenario at
    ``factor`` times its overlap (:meth:`Scenario.at_overlap`, the ``[overlap]`` table).

    Examples
    --------
    >>> deeper = load_scenario("paper@2x")
    >>> deeper.name, deeper.objects[1].translation, deeper.objects[1].fixed
    ('paper@2x', (0.0, 0.0, 29.7), 'z >= 29.7')
    """
    if isinstance(name_or_path, str) and not Path(name_or_path).is_file():
        base, factor = _split_overlap_suffix(name_or_path)
        if factor is not None:
            return load_scenario(base, repair=repair).at_overlap(factor)
    if isinstance(name_or_path, Path):
        is_path = True
    elif isinstance(name_or_path, str):
        is_path = (name_or_path.endswith(".toml") or "/" in name_or_path or "\\" in name_or_path
                   or Path(name_or_path).is_file())  # fmt: skip
    else:
        raise InputTypeError(f"name_or_path = {name_or_path!r}: must be a str or Path")
    if not is_path:
        text = builtin_source(name_or_path)
        file = _builtin_file(name_or_path)
        return parse_scenario(text, name=name_or_path, repair=repair, path=file,
                              base_dir=None if file is None else file.parent)  # fmt: skip
    file = Path(name_or_path).expanduser()
    if file.is_dir():
        raise InputError(f"scenario file {str(name_or_path)!r}: is a directory, not a .toml file")
    if not file.is_file():
        raise InputError(f"scenario file {str(name_or_path)!r}: not found")
    try:
        text = file.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise InputError(f"scenario file {str(name_or_path)!r}: cannot be read: {error}") from None
    return parse_scenario(text, base_dir=file.resolve().parent, path=file, repair=repair)


# --------------------------------------------------------------------------------------------
# A small TOML writer (the subset scenarios use: tables, arrays of tables, scalars, arrays)
# --------------------------------------------------------------------------------------------

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _key(key: str) -> str:
    return key if _BARE_KEY.match(key) else _string_literal(key)


def _string_literal(s: str) -> str:
    escaped = (s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
               .replace("\t", "\\t").replace("\r", "\\r"))  # fmt: skip
    escaped = "".join(c if ord(c) >= 0x20 and ord(c) != 0x7F else f"\\u{ord(c):04x}"
                      for c in escaped)  # fmt: skip
    return f'"{escaped}"'


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _string_literal(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


def _is_table_array(v: Any) -> bool:
    return isinstance(v, list) and len(v) > 0 and all(isinstance(x, dict) for x in v)


def to_toml(data: Mapping) -> str:
    """``data`` as TOML text; ``tomllib.loads(to_toml(d)) == d`` for scenario-like data.

    >>> to_toml({"a": 1, "t": {"x": [1.5, 2.0]}, "objs": [{"name": "s"}]})
    'a = 1\\n\\n[t]\\nx = [1.5, 2.0]\\n\\n[[objs]]\\nname = "s"\\n'
    """
    lines: list[str] = []
    _emit(data, [], lines)
    return "\n".join(lines).strip("\n") + "\n"


def _is_flat(v: Any) -> bool:
    return isinstance(v, dict) and not any(
        isinstance(x, dict) or _is_table_array(x) for x in v.values()
    )


def _emit(table: Mapping, prefix: list[str], lines: list[str]) -> None:
    """Key/values first (small tables inside a table inline), then sub-tables."""

    def inline(v: Any) -> bool:
        if _is_table_array(v):
            return False
        return not isinstance(v, dict) or (bool(prefix) and _is_flat(v))

    for k, v in table.items():
        if inline(v):
            lines.append(f"{_key(k)} = {_value(v)}")
    for k, v in table.items():
        if inline(v):
            continue
        header = ".".join(_key(p) for p in (*prefix, k))
        if isinstance(v, dict):
            lines.extend(("", f"[{header}]"))
            _emit(v, [*prefix, k], lines)
        else:
            for item in v:
                lines.extend(("", f"[[{header}]]"))
                _emit(item, [*prefix, k], lines)
