"""Scenario files: a whole experiment (objects, detector, solver settings) as a TOML file.

The format is documented in ``docs/scenario-format.md``. A scenario is parsed with
:mod:`tomllib` and validated here, key by key; nothing in it is ever executed (fixed regions are
parsed by :func:`dynnet.meshes.fixed_mask`'s regular expression, detectors are looked up in
:data:`DETECTOR_KINDS`, solver keys are checked against :func:`dynnet.run`'s signature). Every
error is a :class:`dynnet.errors.InputError` naming the key path (``objects[1].material.k``), the
value and the rule. numpy, the meshes and the materials are imported where a scenario needs
them, so an error in a file (or a missing one) is reported without them.

One module each: :mod:`~dynnet.scenarios.loader.values`, :mod:`~dynnet.scenarios.loader.solver`,
:mod:`~dynnet.scenarios.loader.objects`, :mod:`~dynnet.scenarios.loader.scenario`,
:mod:`~dynnet.scenarios.loader.builtin`, :mod:`~dynnet.scenarios.loader.toml_writer`; every name is
importable from ``dynnet.scenarios.loader`` as well.
"""

from __future__ import annotations

from dynnet.scenarios.loader.builtin import builtin_scenarios, load_scenario
from dynnet.scenarios.loader.builtin import builtin_source as builtin_source
from dynnet.scenarios.loader.objects import MESH_PRIMITIVES, OverlapMove
from dynnet.scenarios.loader.objects import ObjectSpec as ObjectSpec
from dynnet.scenarios.loader.objects import _tidy as _tidy
from dynnet.scenarios.loader.scenario import Scenario, parse_scenario
from dynnet.scenarios.loader.solver import (
    DETECTOR_KINDS,
    default_engine,
    detector_classes,
    solver_keys,
)
from dynnet.scenarios.loader.toml_writer import to_toml
from dynnet.scenarios.loader.values import _check_keys as _check_keys
from dynnet.scenarios.loader.values import _fail as _fail
from dynnet.scenarios.loader.values import _is_number as _is_number
from dynnet.scenarios.loader.values import _suggest as _suggest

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
