"""One node, one number: the trace, the viewer's data, the GraphML export, ``dynnet inspect`` and
``report.json`` show the same depth, position and contact force for a node, and the same count of
active external edges as the network figure (issue 15; the words: docs/vocabulary.md)."""

from __future__ import annotations

import base64
import gzip
import io
import re

import networkx as nx
import numpy as np
import pytest

from dynnet import vocabulary
from dynnet.cli import main
from dynnet.files.export import export
from dynnet.files.results import read_results
from dynnet.files.summary import summarize
from dynnet.inspection import format_value
from dynnet.viewer import viewer_data


def unpack(packed: dict) -> np.ndarray:
    raw = gzip.decompress(base64.b64decode(packed["data"]))
    return np.frombuffer(raw, dtype=np.dtype(packed["dtype"]).newbyteorder("<")).reshape(
        packed["shape"]
    )


@pytest.fixture(scope="module", params=["converging", "paper"])
def stopped_run(request, small_scenario, tmp_path_factory):
    """The small scene stopped after 2 rounds, still penetrating (both modes)."""
    out = tmp_path_factory.mktemp(f"agree-{request.param}") / "out"
    args = ["--mode", request.param, "--max-rounds", "2", "--engine", "vectorized"]
    code = main(["run", str(small_scenario), "--out", str(out), "--no-figures", "--quiet", *args])
    assert code == 0
    return out


def test_one_node_has_one_depth_position_and_contact_force_everywhere(stopped_run, tmp_path):
    results = read_results(stopped_run)
    arrays, report, trace = results.arrays, results.report, results.trace
    depth = arrays["depth"]
    node = int(np.argmax(depth))
    assert depth[node] > 0, "the scene must end inside to compare depths"
    # report.json: the termination test's maximum is the deepest node's depth
    assert report["max_penetration"] == depth[node] == depth.max()
    assert results.history["max_penetration"][-1] == depth[node]
    # the trace's final record
    k = trace.index_of(node)
    assert trace.depth[-1, k] == depth[node]
    np.testing.assert_array_equal(trace.chi1[-1, k], arrays["positions"][node])
    force = np.zeros(len(depth))
    if "contact_vertices" in arrays:
        force[arrays["contact_vertices"]] = arrays["contact_forces"]
    assert trace.contact_force[-1, k] == force[node]
    # the GraphML file, read back
    (graphml,) = export(stopped_run, "graphml", tmp_path / "n.graphml")
    attributes = nx.read_graphml(graphml, node_type=int).nodes[node]
    assert attributes["depth"] == depth[node]
    assert attributes["contact_force"] == force[node]
    assert [attributes[c] for c in "xyz"] == arrays["positions"][node].tolist()
    # the viewer's data: the last frame (float32)
    data = viewer_data(stopped_run)
    ids = unpack(data["ids"])
    column = int(np.flatnonzero(ids == node)[0])
    assert unpack(data["depth"])[column, -1] == np.float32(depth[node])
    assert unpack(data["contact_force"])[column, -1] == np.float32(force[node])
    np.testing.assert_array_equal(unpack(data["chi1"])[column, -1],
                                  arrays["positions"][node].astype(np.float32))  # fmt: skip
    # inspect: the summary's deepest node, and the node's table
    deepest = summarize(results).deepest[0]
    assert deepest[0] == node and deepest[2] == depth[node]
    out = io.StringIO()
    assert main(["inspect", str(stopped_run), "--node", str(node)], stdout=out) == 0
    last = out.getvalue().splitlines()[-1].split()
    assert last[0] == str(report["rounds"]) and last[5] == format_value(depth[node])


def test_penetrating_counts_the_depths_beyond_eps1(stopped_run):
    """The history's "penetrating" is the vocabulary's word: deeper than eps1."""
    results = read_results(stopped_run)
    trace, report = results.trace, results.report
    counts = (trace.depth > report["eps1"]).sum(axis=1)
    np.testing.assert_array_equal(results.history["penetrating"], counts)
    assert vocabulary.PENETRATING == "penetrating"


def test_the_active_external_edges_are_counted_alike(stopped_run, tmp_path):
    """report.json, the GraphML export, the trace's #chi2 and the network figure's title count
    the same active external edges (section 2.4.2: one per (v, m in chi2(v)))."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from dynnet.drawing.network import draw_network

    results = read_results(stopped_run)
    count = results.report["active_external_edges"]
    assert count == len(results["correspondences"]) == int(results.trace.chi2_count[-1].sum())
    (graphml,) = export(stopped_run, "graphml", tmp_path / "n.graphml")
    kinds = [k for *_, k in nx.read_graphml(graphml).edges(data="kind")]
    assert kinds.count("external") == count
    figure, ax = plt.subplots()
    try:
        draw_network(results, ax)
        assert f"{count} {vocabulary.ACTIVE_EXTERNAL_EDGES}" in ax.get_title()
    finally:
        plt.close(figure)


def test_the_docs_give_the_literal_modes_divergence_as_measured():
    """README.md and the tutorial say after how many rounds ``dynnet run paper --mode paper``
    (the scenario, with the paper's radial detector) diverges; options.md's table runs
    ``dynnet.run(net, mode="paper")`` with the default detector instead and says so. Each number
    is the one measured here."""
    from pathlib import Path

    import dynnet
    from dynnet.meshes import paper_scene
    from dynnet.scenarios import load_scenario

    root = Path(__file__).resolve().parent.parent
    scenario = load_scenario("paper").run(mode="paper", engine="vectorized")
    assert scenario.status == vocabulary.DIVERGED
    said = {
        "README.md": r"`--mode paper` diverges after (\d+) rounds",
        "docs/tutorial.md": r"diverges on the same scene after (\d+) rounds",
    }
    for page, pattern in said.items():
        assert [int(n) for n in re.findall(pattern, (root / page).read_text())] == [
            scenario.rounds
        ], page
    library = dynnet.run(dynnet.DynamicNetwork.from_meshes(paper_scene()), mode="paper",
                         engine="vectorized")  # fmt: skip
    assert library.status == vocabulary.DIVERGED
    options = (root / "docs/options.md").read_text()
    assert f"| **paper mode** | diverged | {library.rounds} |" in options
    assert f"0.1 diverges in {library.rounds} rounds" in options
    assert f"`dynnet run paper --mode paper`, diverges after {scenario.rounds}" in options
