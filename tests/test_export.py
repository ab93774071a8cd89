"""Exports (dynnet.files.export, dynnet export): the files read back to the state they were made
of."""

from __future__ import annotations

import csv
import io
import json

import networkx as nx
import numpy as np
import pytest
import trimesh

import dynnet
from dynnet.cli import main
from dynnet.errors import InputError
from dynnet.files.export import export, network_graph, node_state
from dynnet.files.results import read_results
from dynnet.solve.scheduler import penetrations
from dynnet.testing.scenes import sphere_into_box


def call(*argv):
    out, err = io.StringIO(), io.StringIO()
    return main(list(argv), stdout=out, stderr=err), out.getvalue(), err.getvalue()


def plain(value) -> bool:
    return type(value) in (int, float, str)


@pytest.fixture(scope="module")
def converged():
    net = dynnet.DynamicNetwork.from_meshes(sphere_into_box())
    dynnet.run(net, engine="vectorized", max_rounds=30)
    return net


def test_node_state_is_the_networks(converged):
    """chi2 counts, depths (the scheduler's measure) and contact forces of the live network."""
    corr = converged.correspondences()
    from dynnet.files.results import network_arrays

    state = node_state(network_arrays(converged))
    np.testing.assert_array_equal(state["chi2_count"],
                                  [len(n.chi2) for n in converged.nodes])  # fmt: skip
    depth = np.zeros(converged.n_nodes)
    depth[corr.vertices] = penetrations(converged.positions(), corr)
    np.testing.assert_allclose(state["depth"], depth, atol=1e-15)
    forces = [0.0 if n.contact is None else n.contact.force for n in converged.nodes]
    np.testing.assert_array_equal(state["contact_force"], forces)
    assert state["contact_force"].max() > 0


@pytest.mark.parametrize("fmt", ["graphml", "gexf"])
def test_graph_files_read_back_with_the_same_attributes(converged, tmp_path, fmt):
    """networkx reads the same nodes, edges and attribute values; all plain types (Gephi)."""
    graph = network_graph(converged, gephi=fmt == "gexf")
    for _, data in graph.nodes(data=True):
        assert all(plain(v) for k, v in data.items() if k != "viz")
    for _, _, data in graph.edges(data=True):
        assert all(plain(v) for v in data.values())
    path = tmp_path / f"n.{fmt}"
    (nx.write_graphml if fmt == "graphml" else nx.write_gexf)(graph, path)
    back = nx.read_graphml(path, node_type=int) if fmt == "graphml" else \
        nx.read_gexf(path, node_type=int)  # fmt: skip
    assert set(back.nodes) == set(graph.nodes) and set(back.edges) == set(graph.edges)
    for i in (0, int(converged.correspondences().vertices[0])):
        for key, value in graph.nodes[i].items():
            if key != "viz":
                assert back.nodes[i][key] == value, key
    u, v = next((u, v) for u, v, k in graph.edges(data="kind") if k == "external")
    assert back.edges[u, v]["kind"] == "external"
    assert back.edges[u, v]["weight"] == graph.edges[u, v]["weight"]
    internal = 2 * len(converged.internal_edges)
    assert graph.number_of_edges() == internal + len(converged.correspondences().targets)
    np.testing.assert_array_equal([graph.nodes[i]["x"] for i in range(converged.n_nodes)],
                                  converged.positions()[:, 0])  # fmt: skip


def test_saved_run_exports_every_format(saved_run, tmp_path):
    results = read_results(saved_run)
    code, out, err = call("export", str(saved_run), "--format", "graphml",
                          "--out", str(tmp_path / "g.graphml"))  # fmt: skip
    assert (code, err) == (0, "") and "g.graphml" in out
    graph = nx.read_graphml(tmp_path / "g.graphml", node_type=int)
    np.testing.assert_array_equal([graph.nodes[i]["z"] for i in range(len(results.positions))],
                                  results.positions[:, 2])  # fmt: skip
    for fmt in ("ply", "obj", "glb"):
        written = export(saved_run, fmt, tmp_path / fmt)
        assert sorted(p.name for p in written) == sorted(
            f"{name}-{when}.{fmt}" for name in results.names for when in ("before", "after")
        )
        mesh = trimesh.load(tmp_path / fmt / f"ball-after.{fmt}", force="mesh", process=False)
        np.testing.assert_allclose(
            np.sort(mesh.vertices, axis=0),
            np.sort(results.meshes["ball"].vertices, axis=0),
            atol=1e-7,
        )  # OBJ keeps 8 decimals
    rest = trimesh.load(tmp_path / "ply" / "box-before.ply", process=False)
    lower = results["object_index"] == 0  # the box
    np.testing.assert_allclose(np.sort(rest.vertices, axis=0),
                               np.sort(results.rest_positions[lower], axis=0))  # fmt: skip
    (path,) = export(saved_run, "csv", tmp_path / "t.csv")
    with open(path, newline="") as file:
        assert sum(1 for _ in csv.reader(file)) == 1 + results.trace.chi1.shape[0] * len(lower)
    with pytest.raises(InputError, match="format = 'stl'"):
        export(saved_run, "stl")


def test_inspect_command(saved_run, tmp_path):
    code, out, err = call("inspect", str(saved_run), "--node", "3", "--json",
                          str(tmp_path / "n.json"))  # fmt: skip
    results = read_results(saved_run)
    trace = results.trace
    P = ", ".join(f"{c:g}" for c in results.rest_positions[3])
    # the object by name and the rest position P in the title (issue 15)
    assert code == 0 and err == "" and out.startswith(f"node 3 (box, mobile, P = [{P}])")
    assert out.count("\n") == 3 + len(trace.rounds) + 1  # title, header, rule, rows, "wrote"
    assert json.loads((tmp_path / "n.json").read_text())["nodes"] == [3]
    node = int(np.argmax(trace.chi2_count[1]))
    code, out, err = call("inspect", str(saved_run), "--node", str(node), "--round", "1",
                          "--csv", str(tmp_path / "s.csv"))  # fmt: skip
    assert code == 0 and "incoming signals (section 2.11)" in out and "correction" in out
    with open(tmp_path / "s.csv", newline="") as file:
        rows = list(csv.DictReader(file))
    total = np.sum([[float(r[c]) for c in ("fx", "fy", "fz")] for r in rows], axis=0)
    np.testing.assert_allclose(total, trace.force[1, node], rtol=1e-9, atol=1e-12)
    code, _, err = call("inspect", str(saved_run), "--node", "100000")
    assert code == 2 and "--node 100000: not a node of this run: ids 0.." in err
