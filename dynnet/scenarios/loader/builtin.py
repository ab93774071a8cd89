"""The built-in scenarios shipped with dynnet (``dynnet scenario list``) and
:func:`load_scenario`, which reads a name, ``NAME@2x`` or a TOML file."""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path

from dynnet.errors import InputError, InputTypeError
from dynnet.scenarios.loader.objects import _split_overlap_suffix
from dynnet.scenarios.loader.scenario import Scenario, parse_scenario
from dynnet.scenarios.loader.values import _suggest

__all__ = ["builtin_scenarios", "builtin_source", "load_scenario"]


_BUILTIN_PACKAGE = "dynnet.scenarios"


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
