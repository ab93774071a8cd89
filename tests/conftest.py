"""Test configuration: a deterministic hypothesis profile by default (derandomised, no deadline)."""

import os

import pytest
from hypothesis import HealthCheck, settings

settings.register_profile(
    "ci",
    derandomize=True,
    deadline=None,
    max_examples=30,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile("dev", deadline=None, max_examples=200)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


#: a small scenario for command-line tests: a coarse ball pressed into a box (about 100 nodes)
SMALL_SCENARIO = """
name = "ball-on-box"
edge_rule = "faces"
solver.max_rounds = 6

[[objects]]
name = "box"
mesh.primitive = "box"
mesh.edge = 1.5
mesh.divisions = 3
material.k = 1.0
fixed = "z <= -0.5"

[[objects]]
name = "ball"
mesh.primitive = "uv-sphere"
mesh.radius = 0.5
mesh.segments = 10
mesh.rings = 6
translation = [0.05, 0.0, 1.15]
material.k = 3.0
fixed = "z >= 1.3"
"""


@pytest.fixture(scope="session")
def small_scenario(tmp_path_factory):
    """The path of :data:`SMALL_SCENARIO` as a file."""
    path = tmp_path_factory.mktemp("scenario") / "two-boxes.toml"
    path.write_text(SMALL_SCENARIO)
    return path


@pytest.fixture(scope="session")
def saved_run(small_scenario, tmp_path_factory):
    """A results directory of ``dynnet run`` on the small scenario, with its default trace."""
    from dynnet.cli import main

    out = tmp_path_factory.mktemp("run") / "out"
    assert main(["run", str(small_scenario), "--out", str(out), "--no-figures", "--quiet"]) == 0
    return out
