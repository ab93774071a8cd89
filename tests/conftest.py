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


#: a small two-object scenario (two boxes pressed together, 64 nodes) for command-line tests
SMALL_SCENARIO = """
name = "two-boxes"
edge_rule = "faces"

[solver]
max_rounds = 6

[[objects]]
name = "lower"
mesh = { primitive = "box", edge = 2.0, divisions = 2 }
material = { k = 1.0 }
fixed = "z <= -0.5"

[[objects]]
name = "upper"
mesh = { primitive = "box", edge = 2.0, divisions = 3 }
translation = [0.3, 0.2, 1.7]
material = { k = 2.0 }
fixed = "z >= 2.5"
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
