"""The ``[solver]`` and ``[detector]`` tables: the keys :func:`dynnet.run` accepts,
the mode and engine, the detector kinds of section 2.2 and their parameters."""

from __future__ import annotations

import importlib
import inspect
import math
import re
from typing import Any

from dynnet.errors import InputError
from dynnet.scenarios.loader.values import _check_keys, _fail, _is_number, _suggest, _table

__all__ = ["DETECTOR_KINDS", "solver_keys", "default_engine", "detector_classes"]


#: ``[detector] kind`` -> (module, class name). Looked up lazily, so a detector that is not
#: importable only fails the scenarios that use it. Add new detectors here.
DETECTOR_KINDS: dict[str, tuple[str, str]] = {
    "radial": ("dynnet.collision.detectors", "RadialDetector"),
    "nearest": ("dynnet.collision.detectors", "NearestVertexDetector"),
    "surface": ("dynnet.collision.surface", "SurfacePointDetector"),
}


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
