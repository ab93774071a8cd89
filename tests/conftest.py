"""Test configuration: a deterministic hypothesis profile by default (derandomised, no deadline)."""

import os
from pathlib import Path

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


@pytest.fixture
def ball_file_scenario(tmp_path):
    """A function ``(vertices, faces, mode="converging") -> path`` writing ``ball.obj`` exactly
    as given (NaN, duplicates and all: OBJ keeps them) and ``ball.toml``: that ball, held on its
    top, pressed onto a box held on its bottom."""

    def write(vertices, faces, mode: str = "converging") -> Path:
        with open(tmp_path / "ball.obj", "w") as file:
            file.writelines(f"v {float(x)} {float(y)} {float(z)}\n" for x, y, z in vertices)
            file.writelines(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in faces)
        (tmp_path / "ball.toml").write_text(f"""
[[objects]]
name = "ball"
mesh = {{ path = "ball.obj" }}
material = {{ k = 1.0 }}
translation = [0.0, 0.0, 1.8]
fixed = "z >= 2.0"

[[objects]]
name = "block"
mesh = {{ primitive = "box", edge = 2.0, divisions = 3 }}
material = {{ k = 1.0 }}
fixed = "z <= -0.5"

[solver]
mode = "{mode}"
""")
        return tmp_path / "ball.toml"

    return write
