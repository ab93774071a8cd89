"""Study files: one scenario run many times with parameters varied (docs/studies.md).

A study file is TOML, parsed with :mod:`tomllib` and validated here key by key, as scenario files
are (:mod:`dynnet.scenarios.loader`): nothing in it is executed. It names a base scenario (a
built-in name or a path), the values to give to *key paths* of that scenario's TOML
(``objects[0].material.k``, ``objects[1].translation[2]``, ``solver.options.momentum``, and
``overlap``: the factor of ``NAME@2x``), and how to combine them: every combination (a grid) or a
seeded random sample. Every case is expanded and parsed as a scenario when the study is loaded, so
a bad value is refused, with its key path and its case, before anything runs. Errors are
:class:`~dynnet.errors.InputError` in the scenario files' style: ``where = value: rule``.
"""

from __future__ import annotations

import copy
import itertools
import re
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from dynnet.errors import InputError, InputTypeError
from dynnet.scenarios.loader.builtin import load_scenario
from dynnet.scenarios.loader.objects import _tidy
from dynnet.scenarios.loader.scenario import parse_scenario
from dynnet.scenarios.loader.toml_writer import to_toml
from dynnet.scenarios.loader.values import _check_keys, _fail, _is_number, _suggest

__all__ = [
    "OVERLAP",
    "Case",
    "Study",
    "builtin_studies",
    "builtin_study_source",
    "load_study",
    "parse_study",
]

#: The parameter that is not a key path: the overlap factor of ``load_scenario("NAME@2x")``
#: (:meth:`dynnet.scenarios.Scenario.at_overlap`), applied after the key paths.
OVERLAP = "overlap"

_TOP_KEYS = ("name", "description", "scenario", "figures", "sample", "set", "parameters")
_SAMPLE_KEYS = ("kind", "count", "seed")
_RANGE_KEYS = ("from", "to", "steps")
_STEP = re.compile(r"\.?([A-Za-z_][A-Za-z0-9_-]*)|\[(\d+)\]")
_BUILTIN_PACKAGE = "dynnet.study"


@dataclass(frozen=True)
class Case:
    """One case of a study: its index, the values of the varied parameters (by key path, in the
    study file's order) and the scenario they give.

    Attributes
    ----------
    index : int
    name : str
        ``case-007``: the case's results directory and record in the study directory.
    values : dict
        ``{key path: value}`` of the varied parameters.
    scenario : Scenario
        The base scenario with the study's ``[set]`` and ``values`` applied, parsed and
        validated; its :attr:`~dynnet.scenarios.Scenario.source` is the case's TOML.
    """

    index: int
    name: str
    values: dict
    scenario: Any


@dataclass(frozen=True)
class Study:
    """A validated study file.

    Attributes
    ----------
    name, description : str
    source : str
        The study file's text as given.
    path : Path or None
    base : Scenario
        The base scenario.
    figures : bool
        Whether each case draws ``dynnet run``'s PNG figures (``figures = false`` is
        ``--no-figures``).
    parameters : dict
        ``{key path: the values given}`` (a list, or a ``{from, to, steps}`` range).
    cases : tuple of Case
    """

    name: str
    description: str
    source: str
    path: Path | None
    base: Any
    figures: bool
    parameters: dict
    cases: tuple[Case, ...]

    def __repr__(self) -> str:
        return f"Study({self.name!r}: {len(self.cases)} cases of {self.base.name!r})"


# --- key paths --------------------------------------------------------------------------------


def _steps(path: str, where: str) -> list[str | int]:
    """``"objects[0].material.k"`` -> ``["objects", 0, "material", "k"]``."""
    steps, at = [], 0
    while at < len(path):
        match = _STEP.match(path, at)
        if match is None or (at == 0 and path.startswith((".", "["))):
            raise _fail(where, path, "must be a key path like objects[0].material.k or "
                        "solver.options.momentum (names, '.', [index])")  # fmt: skip
        name, index = match.groups()
        steps.append(name if name is not None else int(index))
        at = match.end()
    if not steps:
        raise _fail(where, path, "must be a non-empty key path")
    return steps


def _path_error(where: str, rule: str) -> InputError:
    return InputError(f"{where}: {rule}")


def _assign(data: dict, path: str, value: Any, where: str) -> None:
    """Set key path ``path`` of the scenario ``data`` to ``value``: the tables on the way are made
    when missing, list indices must exist."""
    steps = _steps(path, where)
    node: Any = data
    for depth, step in enumerate(steps):
        last = depth == len(steps) - 1
        if isinstance(step, int):
            if not isinstance(node, list):
                raise _path_error(where, f"{_walked(steps[:depth])} is not a list")
            if step >= len(node):
                raise _path_error(where, f"{_walked(steps[:depth])} has {len(node)} entries "
                            f"(indices 0 .. {len(node) - 1})")  # fmt: skip
        elif not isinstance(node, dict):
            raise _path_error(where, f"{_walked(steps[:depth])} is not a table")
        if last:
            node[step] = copy.deepcopy(value)
            return
        if isinstance(step, str) and step not in node:
            node[step] = {}
        node = node[step]


def _walked(steps: list) -> str:
    out = ""
    for step in steps:
        out += f"[{step}]" if isinstance(step, int) else (f".{step}" if out else step)
    return out


# --- parameter values --------------------------------------------------------------------------


def _values(value: object, where: str, kind: str) -> list | dict:
    """A parameter's values: a non-empty list, or a range ``{from, to, steps}`` (``steps``
    optional in a random sample)."""
    if isinstance(value, list):
        if not value:
            raise _fail(where, value, "must be a non-empty list of values or a range "
                        "{from, to, steps}")  # fmt: skip
        return value
    if not isinstance(value, dict):
        raise _fail(where, value, "must be a list of values or a range {from, to, steps}")
    _check_keys(value, _RANGE_KEYS, where)
    for key in ("from", "to"):
        if key not in value:
            raise _fail(where, value, f"a range needs '{key}'")
        if not _is_number(value[key]):
            raise _fail(f"{where}.{key}", value[key], "must be a finite number")
    if "steps" in value:
        steps = value["steps"]
        if not isinstance(steps, int) or isinstance(steps, bool) or steps < 1:
            raise _fail(f"{where}.steps", steps, "must be an integer >= 1")
    elif kind == "grid":
        raise _fail(where, value, "a range in a grid sample needs 'steps' (the number of "
                    "values from 'from' to 'to')")  # fmt: skip
    return dict(value)


def _range_points(values: dict) -> list[float]:
    """The ``steps`` evenly spaced values of a range, ends included (12 significant digits)."""
    lo, hi, steps = float(values["from"]), float(values["to"]), values["steps"]
    if steps == 1:
        return [_tidy(lo)]
    return [_tidy(lo + (hi - lo) * i / (steps - 1)) for i in range(steps)]


def _grid(parameters: dict) -> list[dict]:
    """Every combination, the last parameter varying fastest."""
    axes = [v if isinstance(v, list) else _range_points(v) for v in parameters.values()]
    return [dict(zip(parameters, combo, strict=True)) for combo in itertools.product(*axes)]


def _random(parameters: dict, count: int, seed: int) -> list[dict]:
    """``count`` draws of :func:`numpy.random.default_rng` ``(seed)``, parameter by parameter in
    the file's order: a list or a range with steps gives one of its values, a range without steps
    a uniform number between its ends."""
    import numpy as np

    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        case = {}
        for key, values in parameters.items():
            if isinstance(values, dict) and "steps" not in values:
                case[key] = _tidy(float(rng.uniform(values["from"], values["to"])))
            else:
                choices = values if isinstance(values, list) else _range_points(values)
                case[key] = choices[int(rng.integers(len(choices)))]
        out.append(case)
    return out


# --- cases --------------------------------------------------------------------------------------


def _describe(values: dict) -> str:
    return ", ".join(f"{key} = {value!r}" for key, value in values.items())


def _absolute_mesh_paths(data: dict, base) -> None:
    """Mesh files relative to the base scenario's directory, made absolute: a case's TOML is
    written into the study directory and must find them from there."""
    for table in data.get("objects", []):
        mesh = table.get("mesh") if isinstance(table, dict) else None
        if isinstance(mesh, dict) and isinstance(mesh.get("path"), str):
            file = Path(mesh["path"]).expanduser()
            if not file.is_absolute():
                file = (base.base_dir or Path.cwd()) / file
            mesh["path"] = str(file.resolve())


def _case(study_name: str, base, fixed: dict, values: dict, index: int, width: int) -> Case:
    """The scenario of case ``index``: ``[set]`` then ``values`` applied to the base scenario's
    data, parsed again; then the overlap factor, if varied."""
    name = f"case-{index:0{width}d}"
    data = base.as_dict()
    _absolute_mesh_paths(data, base)
    data["name"] = f"{study_name}.{name}"
    data["description"] = f"case {index} of study {study_name!r}: {_describe(values)}"
    given = {**fixed, **values}
    for key, value in given.items():
        if key != OVERLAP:
            _assign(data, key, value, f"{'set' if key in fixed else 'parameters'}.{key!r}")
    header = (
        f"# {data['description']}\n# written by dynnet study from scenario {base.name!r} "
        "(its comments are not kept)\n\n"
    )
    try:
        scenario = parse_scenario(header + to_toml(data), name=data["name"], repair=base.repair,
                                  base_dir=base.base_dir)  # fmt: skip
        if OVERLAP in given:
            scenario = scenario.at_overlap(given[OVERLAP])
    except InputError as error:
        raise type(error)(f"{name} ({_describe(values)}): {error}") from None
    return Case(index, name, dict(values), scenario)


def _check_overlap_values(values: list | dict, where: str) -> None:
    points = values if isinstance(values, list) else [values["from"], values["to"]]
    for i, v in enumerate(points):
        if not _is_number(v) or not v > 0:
            at = f"{where}[{i}]" if isinstance(values, list) else where
            raise _fail(at, v, "an overlap factor must be a number > 0 (1: as given)")


def parse_study(text: str, *, path: Path | None = None, name: str | None = None) -> Study:
    """Parse and validate study TOML ``text``: every case is expanded and parsed as a scenario.

    The base scenario's path is relative to the study file's directory (``path``), else the
    current one.

    Examples
    --------
    >>> study = parse_study('''
    ... scenario = "paper"
    ... [parameters]
    ... "objects[0].material.k" = [1.0, 3.0]
    ... overlap = { from = 1.0, to = 2.0, steps = 3 }
    ... ''', name="demo")
    >>> [case.values for case in study.cases[:4]]  # doctest: +NORMALIZE_WHITESPACE
    [{'objects[0].material.k': 1.0, 'overlap': 1.0}, {'objects[0].material.k': 1.0, 'overlap': 1.5},
     {'objects[0].material.k': 1.0, 'overlap': 2.0}, {'objects[0].material.k': 3.0, 'overlap': 1.0}]
    >>> parse_study('scenario = "paper"\\n[parameters]\\n"objects[2].material.k" = [1.0]\\n')
    Traceback (most recent call last):
    ...
    dynnet.errors.InputError: parameters.'objects[2].material.k': objects has 2 entries ...
    """
    if not isinstance(text, str):
        raise InputTypeError(f"text = {type(text).__name__}: study TOML must be a str")
    where = str(path) if path is not None else (name or "<study>")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise InputError(f"{where}: TOML syntax error: {error}") from None
    _check_keys(data, _TOP_KEYS, "")
    study_name = data.get("name", name or (path.stem if path is not None else "study"))
    if not isinstance(study_name, str) or not re.match(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$",
                                                       study_name):  # fmt: skip
        raise _fail("name", study_name, "must be a name of letters, digits, '_', '.', '-'")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise _fail("description", description, "must be a string")
    figures = data.get("figures", True)
    if not isinstance(figures, bool):
        raise _fail("figures", figures, "must be true or false (false: dynnet run --no-figures)")
    if "scenario" not in data or not isinstance(data["scenario"], str):
        raise _fail("scenario", data.get("scenario"), "is required: a built-in scenario name "
                    "(dynnet scenario list) or a .toml file")  # fmt: skip
    base = _base_scenario(data["scenario"], path)
    sample = data.get("sample", {"kind": "grid"})
    if not isinstance(sample, dict):
        raise _fail("sample", sample, "must be a table {kind = \"grid\"} or "
                    "{kind = \"random\", count = N, seed = S}")  # fmt: skip
    _check_keys(sample, _SAMPLE_KEYS, "sample")
    kind = sample.get("kind", "grid")
    if kind not in ("grid", "random"):
        raise _fail("sample.kind", kind, f"must be \"grid\" or \"random\""
                    f"{_suggest(kind, ('grid', 'random'))}")  # fmt: skip
    if kind == "grid" and ("count" in sample or "seed" in sample):
        raise _fail("sample", sample, 'count and seed are for kind = "random"')
    parameters = data.get("parameters")
    if not isinstance(parameters, dict) or not parameters:
        raise _fail("parameters", parameters, "is required: a table of key paths and their "
                    "values, e.g. \"objects[0].material.k\" = [1.0, 3.0]")  # fmt: skip
    fixed = data.get("set", {})
    if not isinstance(fixed, dict):
        raise _fail("set", fixed, "must be a table of key paths and one value each")
    for key in fixed:
        if key in parameters:
            raise _fail(f"set.{key!r}", fixed[key], "is also in [parameters]: set or vary it")
        if key != OVERLAP:
            _steps(key, f"set.{key!r}")
        else:
            _check_overlap_values([fixed[key]], f"set.{key!r}")
    checked = {}
    for key, value in parameters.items():
        where_key = f"parameters.{key!r}"
        if key != OVERLAP:
            _steps(key, where_key)
        checked[key] = _values(value, where_key, kind)
        if key == OVERLAP:
            _check_overlap_values(checked[key], where_key)
    if kind == "grid":
        combos = _grid(checked)
    else:
        if "count" not in sample:
            raise _fail("sample.count", None, 'is required with kind = "random"')
        count, seed = sample["count"], sample.get("seed", 0)
        for key, v in (("count", count), ("seed", seed)):
            if not isinstance(v, int) or isinstance(v, bool) or v < (1 if key == "count" else 0):
                raise _fail(f"sample.{key}", v, f"must be an integer >= {int(key == 'count')}")
        combos = _random(checked, count, seed)
    width = max(3, len(str(len(combos) - 1)))
    cases = tuple(_case(study_name, base, fixed, combo, i, width) for i, combo in
                  enumerate(combos))  # fmt: skip
    return Study(study_name, description, text, path, base, figures, checked, cases)


def _base_scenario(given: str, path: Path | None):
    is_file = given.endswith(".toml") or "/" in given or "\\" in given
    if is_file and path is not None and not Path(given).expanduser().is_absolute():
        given = str(path.resolve().parent / given)
    try:
        return load_scenario(given)
    except InputError as error:
        raise type(error)(f"scenario = {given!r}: {error}") from None


def builtin_studies() -> dict[str, str]:
    """``{name: description}`` of the built-in studies (``dynnet/study/*.toml``)."""
    out = {}
    for entry in sorted(resources.files(_BUILTIN_PACKAGE).iterdir(), key=lambda e: e.name):
        if entry.name.endswith(".toml"):
            data = tomllib.loads(entry.read_text(encoding="utf-8"))
            out[entry.name[: -len(".toml")]] = str(data.get("description", ""))
    return out


def builtin_study_source(name: str) -> str:
    """The TOML text of built-in study ``name``."""
    known = builtin_studies()
    if name not in known:
        raise InputError(f"study {name!r}: no such built-in study{_suggest(name, known)} "
                         f"(built-in: {', '.join(known)}; or give a path to a .toml "
                         "file)")  # fmt: skip
    return resources.files(_BUILTIN_PACKAGE).joinpath(f"{name}.toml").read_text(encoding="utf-8")


def load_study(name_or_path: str | Path) -> Study:
    """A built-in study by name (:func:`builtin_studies`) or a study file by path.

    >>> study = load_study("paper-stiffness-overlap")
    >>> len(study.cases), study.cases[6].values
    (12, {'objects[0].material.k': 3.0, 'overlap': 1.5})
    """
    if not isinstance(name_or_path, (str, Path)):
        raise InputTypeError(f"name_or_path = {name_or_path!r}: must be a str or Path")
    text = str(name_or_path)
    is_path = isinstance(name_or_path, Path) or text.endswith(".toml") or "/" in text or (
        Path(text).is_file())  # fmt: skip
    if not is_path:
        return parse_study(builtin_study_source(text), name=text)
    file = Path(name_or_path).expanduser()
    if file.is_dir():
        raise InputError(f"study file {text!r}: is a directory, not a .toml file")
    if not file.is_file():
        raise InputError(f"study file {text!r}: not found")
    try:
        source = file.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise InputError(f"study file {text!r}: cannot be read: {error}") from None
    return parse_study(source, path=file)
