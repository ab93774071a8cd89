"""ParaView / pyvista output (dynnet.files.vtk_export): every field read back with meshio equals the
saved state or the trace, the forces equal the engines' own, and the graph's signals sum to them."""

from __future__ import annotations

import importlib.util
import io
import re
import shutil
import xml.etree.ElementTree as ET

import meshio
import numpy as np
import pytest

import dynnet
from dynnet import formulas
from dynnet.cli import main
from dynnet.files import vtk_export
from dynnet.files.results import read_results, write_results
from dynnet.files.trace import Trace
from dynnet.testing import checks
from dynnet.testing.scenes import two_boxes


def call(*argv):
    out, err = io.StringIO(), io.StringIO()
    return main(list(argv), stdout=out, stderr=err), out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    """The literal paper's contact (transmitted signals) on two boxes, traced."""
    net = dynnet.DynamicNetwork.from_meshes(two_boxes())
    result = dynnet.run(net, mode="paper", engine="vectorized", max_rounds=8, trace=Trace())
    return write_results(result, None, tmp_path_factory.mktemp("paper") / "run", 0.0,
                         figures=False)  # fmt: skip


def _object_ids(res, name):
    return np.flatnonzero(res["object_index"] == res.names.index(name))


def test_every_object_file_reads_back_with_every_field_of_the_final_state(saved_run, tmp_path):
    out = tmp_path / "vtk"
    code, stdout, err = call("export", str(saved_run), "--format", "vtu", "--out", str(out))
    assert code == 0, err
    res = read_results(saved_run)
    state = dynnet.files.export.node_state(res.arrays)
    for name in res.names:
        mesh = meshio.read(out / f"{name}.vtu")
        assert set(mesh.point_data) == set(vtk_export.POINT_FIELDS)
        ids = _object_ids(res, name)
        data = mesh.point_data
        np.testing.assert_array_equal(data["node_id"], ids)
        np.testing.assert_allclose(mesh.points, res.positions[ids])
        np.testing.assert_allclose(data["chi1"], res.positions[ids])
        np.testing.assert_allclose(data["displacement"], (res.positions - res.rest_positions)[ids])
        np.testing.assert_array_equal(data["status"], res["status"][ids])
        np.testing.assert_array_equal(data["chi3"], res["chi3"][ids])
        np.testing.assert_array_equal(data["chi2_count"], state["chi2_count"][ids])
        np.testing.assert_allclose(data["depth"], state["depth"][ids])
        np.testing.assert_allclose(data["contact_force"], state["contact_force"][ids])
        np.testing.assert_array_equal(data["object"], res.names.index(name))
        faces = res["faces"][res["face_object"] == res.names.index(name)]
        np.testing.assert_array_equal(ids[mesh.cells_dict["triangle"]], faces)
    assert f"wrote {out / 'rounds.pvd'}" in stdout.splitlines()[-1]


def test_the_series_holds_every_traced_round_of_every_object(saved_run, tmp_path):
    done = []
    files = vtk_export.write_vtu(saved_run, tmp_path / "vtk", progress=lambda k, n: done.append(
        (k, n)))  # fmt: skip
    trace = Trace.load(saved_run / "trace.npz")
    res = read_results(saved_run)
    collection = ET.parse(tmp_path / "vtk" / vtk_export.SERIES_FILE).getroot()
    entries = [(int(d.get("timestep")), int(d.get("part")), d.get("file"))
               for d in collection.iter("DataSet")]  # fmt: skip
    assert [(t, p) for t, p, _ in entries] == [(int(t), p) for t in trace.rounds
                                               for p in range(len(res.names))]  # fmt: skip
    assert done[-1] == (len(files) - 1, len(files) - 1)  # every file but the .pvd, counted
    k = len(trace.rounds) // 2
    for t, part, file in entries:
        if t != trace.rounds[k]:
            continue
        ids = _object_ids(res, res.names[part])
        data = meshio.read(tmp_path / "vtk" / file).point_data
        np.testing.assert_allclose(data["chi1"], trace.chi1[k, ids])
        np.testing.assert_allclose(data["force"], trace.force[k, ids])
        np.testing.assert_allclose(data["depth"], trace.depth[k, ids])
        np.testing.assert_array_equal(data["chi2_count"], trace.chi2_count[k, ids])
        np.testing.assert_array_equal(data["chi3"], trace.chi3[k])


@pytest.mark.parametrize("which", ["converging", "paper"])
def test_the_force_field_is_the_force_the_engine_used_in_the_last_round(
    which, saved_run, paper_run
):
    directory = saved_run if which == "converging" else paper_run
    res = read_results(directory)
    assert res.report["mode"] == which
    force = vtk_export.node_fields(res.arrays, res.report)["force"]
    trace = Trace.load(directory / "trace.npz")
    assert trace.rounds[-1] == res.report["rounds"]
    np.testing.assert_allclose(force, trace.force[-1], atol=1e-12)
    assert np.abs(force).max() > 1e-3  # the check is not between two zero arrays


def test_the_force_field_agrees_with_the_independent_checker(saved_run):
    res = read_results(saved_run)
    force = vtk_export.node_fields(res.arrays, res.report)["force"]
    np.testing.assert_allclose(force, checks.forces(checks.load_state(saved_run)).total,
                               atol=1e-12)  # fmt: skip


@pytest.mark.parametrize("which", ["converging", "paper"])
def test_the_graph_has_one_line_per_edge_and_its_signals_make_the_forces(
    which, saved_run, paper_run, tmp_path
):
    directory = saved_run if which == "converging" else paper_run
    code, _, err = call("export", str(directory), "--format", "vtk-graph", "--out",
                        str(tmp_path / "g.vtu"))  # fmt: skip
    assert code == 0, err
    graph = meshio.read(tmp_path / "g.vtu")
    res = read_results(directory)
    cells = {name: values[0] for name, values in graph.cell_data.items()}
    lines = graph.cells_dict["line"]
    internal, external = cells["kind"] == 0, cells["kind"] == 1
    np.testing.assert_array_equal(lines[internal], res["internal_edges"])
    np.testing.assert_array_equal(lines[external][:, ::-1], res["correspondences"])
    np.testing.assert_array_equal(lines[:, 0], cells["source"])
    # an internal edge's signal is section 2.11's c K (d_source - d_target)
    i, j = res["internal_edges"][0]
    obj = res["object_index"][j]
    d = res.positions - res.rest_positions
    expected = formulas.internal_signal(formulas.stiffness_matrix(res["k"][obj], res["h"][obj]),
                                        res["internal_weights"][0], d[i], d[j])  # fmt: skip
    np.testing.assert_allclose(cells["signal"][0], expected)
    np.testing.assert_allclose(cells["signal_magnitude"], np.linalg.norm(cells["signal"], axis=1))
    # the signals toward each node, plus s(v,in), are the force on it (section 2.9): internal
    # edges act both ways (-signal on the source); the converging mode's contacts too
    total = res["external_input"].copy()
    np.add.at(total, lines[:, 1], cells["signal"])
    both_ways = internal | (external if which == "converging" else False)
    np.add.at(total, lines[both_ways, 0], -cells["signal"][both_ways])
    np.testing.assert_allclose(total, graph.point_data["force"], atol=1e-12)
    np.testing.assert_allclose(total, Trace.load(directory / "trace.npz").force[-1], atol=1e-12)
    assert external.sum() > 0 and np.abs(cells["signal"][external]).max() > 0


def test_without_a_trace_the_final_state_is_written_and_the_series_is_named_missing(
    saved_run, tmp_path
):
    bare = tmp_path / "bare"
    shutil.copytree(saved_run, bare)
    (bare / "trace.npz").unlink()
    code, out, err = call("export", str(bare), "--format", "vtu")
    assert code == 0
    assert sorted(p.name for p in (bare / "vtk").iterdir()) == ["ball.vtu", "box.vtu"]
    assert err.count("\n") == 1 and err.startswith("dynnet: note: ")
    assert "has no trace.npz: the final state only, no rounds.pvd time series" in err
    # the time series that need the trace ask for it, on one line, before writing anything
    code, _, err = call("export", str(bare), "--format", "csv")
    assert code == 2 and err.count("\n") == 1 and "no such trace file" in err
    figures = tmp_path / "figures"
    code, _, err = call("plot", str(bare), "--animate", "--out", str(figures))
    assert code == 2 and err.count("\n") == 1 and "no such trace file" in err
    assert not figures.exists()


def test_a_trace_of_some_nodes_gives_no_series_and_says_why(small_scenario, tmp_path):
    out = tmp_path / "run"
    assert main(["run", str(small_scenario), "--out", str(out), "--no-figures", "--quiet",
                 "--trace", "1,2,3"]) == 0  # fmt: skip
    code, _, err = call("export", str(out), "--format", "vtu")
    assert code == 0 and not (out / "vtk" / "rounds.pvd").exists()
    assert re.search(r"holds 3 of the \d+ nodes: the final state only", err)


def test_an_out_directory_with_other_files_is_refused_and_nothing_is_left(saved_run, tmp_path):
    other = tmp_path / "mine"
    other.mkdir()
    (other / "notes.txt").write_text("keep")
    code, _, err = call("export", str(saved_run), "--format", "vtu", "--out", str(other))
    assert code == 2 and "holds other files (notes.txt)" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine"]
    # an earlier export is replaced whole
    again = tmp_path / "vtk"
    vtk_export.write_vtu(saved_run, again)
    (again / "stale.vtu").write_text("old")
    vtk_export.write_vtu(saved_run, again)
    assert not (again / "stale.vtu").exists() and (again / "rounds.pvd").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine", "vtk"]


@pytest.mark.skipif(importlib.util.find_spec("pyvista") is None, reason="pyvista not installed")
def test_pyvista_reads_the_series_with_the_rounds_as_time(saved_run, tmp_path):
    import pyvista

    vtk_export.write_vtu(saved_run, tmp_path / "vtk")
    reader = pyvista.get_reader(str(tmp_path / "vtk" / "rounds.pvd"))
    trace = Trace.load(saved_run / "trace.npz")
    assert reader.time_values == [float(t) for t in trace.rounds]
    reader.set_active_time_value(reader.time_values[-1])
    blocks = reader.read()
    res = read_results(saved_run)
    assert blocks.n_blocks == len(res.names)
    ids = _object_ids(res, res.names[0])
    np.testing.assert_allclose(np.asarray(blocks[0].point_data["chi1"]), trace.chi1[-1, ids])
    graph = pyvista.read(vtk_export.write_graph(saved_run, tmp_path / "g.vtu"))
    assert graph.n_cells == len(res["internal_edges"]) + len(res["correspondences"])
