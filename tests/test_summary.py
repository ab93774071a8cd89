"""``dynnet inspect DIR`` without ``--node``: the run at a glance (dynnet.files.summary), and node
ids that are not in the run refused with the valid ranges."""

from __future__ import annotations

import io

import numpy as np
import pytest

from dynnet.cli import main
from dynnet.errors import InputError
from dynnet.files.results import read_results
from dynnet.files.summary import TOP, check_node, node_ranges, summarize

SCENARIO = """
name = "ball-on-box"
edge_rule = "faces"
[[objects]]
name = "box"
mesh = { primitive = "box", edge = 1.5, divisions = 4 }
material = { k = 1.0 }
fixed = "z <= -0.5"
[[objects]]
name = "ball"
mesh = { primitive = "uv-sphere", radius = 0.5, segments = 12, rings = 8 }
translation = [0.05, 0.02, 1.15]
material = { k = 2.0 }
fixed = "z >= 1.3"
"""


def call(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    return main(list(argv), stdout=out, stderr=err), out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("summary")
    scenario = tmp / "ball.toml"
    scenario.write_text(SCENARIO)
    code, _, err = call("run", str(scenario), "--out", str(tmp / "out"), "--no-figures",
                        "--quiet", "--engine", "vectorized")  # fmt: skip
    assert code == 0, err
    return tmp / "out"


def test_the_summary_gives_id_ranges_the_most_loaded_and_the_contact_nodes(run_dir):
    results = read_results(run_dir)
    summary = summarize(results)
    arrays = results.arrays
    assert node_ranges(arrays) == [("box", 0, 97), ("ball", 98, int(len(arrays["status"])) - 1)]
    forces = dict(zip(arrays["contact_vertices"].tolist(), arrays["contact_forces"].tolist(),
                      strict=True))  # fmt: skip
    largest = sorted((f for f in forces.values() if f > 0), reverse=True)[:TOP]
    assert [row[2] for row in summary.loaded] == largest
    assert all(row[1] == ("ball" if row[0] >= 98 else "box") for row in summary.loaded)
    np.testing.assert_array_equal(summary.contact_nodes,
                                  np.unique(arrays["correspondences"][:, 0]))  # fmt: skip
    code, out, _ = call("inspect", str(run_dir))
    assert code == 0 and "box     0..97" in out and f"{summary.loaded[0][0]}" in out


def test_a_node_outside_the_run_is_refused_with_the_valid_ranges(run_dir):
    arrays = read_results(run_dir).arrays
    n = len(arrays["status"])
    with pytest.raises(InputError, match=rf"ids 0..{n - 1} \(box 0..97, ball 98..{n - 1}\)"):
        check_node(arrays, n)
    code, _, err = call("inspect", str(run_dir), "--node", str(n))
    assert code == 2 and f"--node {n}: not a node of this run" in err
    code, _, err = call("inspect", str(run_dir), "--round", "2")
    assert code == 2 and "need --node" in err
