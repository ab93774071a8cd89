"""Scenarios: whole experiments as TOML files, and the built-in ones of the paper.

``load_scenario("paper")`` is the paper's Figure 6 experiment, ``"paper-rigid-sphere"`` its
Figure 7; ``load_scenario("my.toml")`` reads a file; ``load_scenario("paper@2x")`` is a scene at
twice its overlap (its ``[overlap]`` table). The format is documented in
``docs/scenario-format.md``; the built-ins are ``dynnet/scenarios/*.toml``
(``dynnet scenario show paper`` prints one).
"""

from dynnet.scenarios.loader.builtin import builtin_scenarios, builtin_source, load_scenario
from dynnet.scenarios.loader.objects import MESH_PRIMITIVES, ObjectSpec, OverlapMove
from dynnet.scenarios.loader.scenario import Scenario, parse_scenario
from dynnet.scenarios.loader.solver import (
    DETECTOR_KINDS,
    default_engine,
    detector_classes,
    solver_keys,
)
from dynnet.scenarios.loader.toml_writer import to_toml

__all__ = [
    "DETECTOR_KINDS", "MESH_PRIMITIVES", "ObjectSpec", "OverlapMove", "Scenario",
    "builtin_scenarios", "builtin_source", "default_engine", "detector_classes", "load_scenario",
    "parse_scenario", "solver_keys", "to_toml",
]  # fmt: skip
