"""The trace (dynnet.files.trace, docs/inspection.md): what it records is what the engine
computed."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

import dynnet
from dynnet.cli import main
from dynnet.errors import InputError
from dynnet.files.trace import ARRAYS, CSV_COLUMNS, Trace, default_every
from dynnet.testing.scenes import sphere_into_box, two_boxes


def run_traced(engine="vectorized", mode="converging", max_rounds=6, **trace_args):
    net = dynnet.DynamicNetwork.from_meshes(sphere_into_box())
    trace = Trace(**trace_args)
    return dynnet.run(net, mode=mode, engine=engine, max_rounds=max_rounds, trace=trace), trace


@pytest.mark.parametrize("mode", ["paper", "converging"])
def test_records_agree_with_the_history_of_the_same_run(mode):
    """Each record's maxima over all nodes are the scheduler's measures of that state, the last
    record is the final state, alpha is the step taken (NaN at the end)."""
    result, trace = run_traced(mode=mode)
    assert trace.rounds.tolist() == [r.round for r in result.history]
    mobile = trace.status == 1
    for k, record in enumerate(result.history):
        force = np.linalg.norm(trace.force[k], axis=1)
        assert force[mobile].max() == pytest.approx(record.max_force, rel=1e-12)
        assert trace.depth[k].max() == pytest.approx(record.max_penetration, rel=1e-12, abs=0)
        assert np.count_nonzero(trace.chi2_count[k]) == record.contacts
    np.testing.assert_array_equal(trace.alpha, [r.alpha for r in result.history])
    assert np.isnan(trace.alpha[-1])
    np.testing.assert_array_equal(trace.chi1[-1], result.network.positions())
    np.testing.assert_array_equal(trace.chi1[0][~mobile], result.network.rest_positions[~mobile])
    if mode == "converging":
        final = result.network.correspondences()
        carried = [result.network.node(int(v)).contact.force for v in final.vertices]
        np.testing.assert_allclose(trace.contact_force[-1][final.vertices], carried)
    else:
        assert not trace.contact_force.any()


def test_both_engines_record_the_same_trace():
    """The object engine (node objects) and the vectorised one (arrays) are traced alike."""
    _, by_objects = run_traced(engine="object", max_rounds=3)
    _, by_arrays = run_traced(engine="vectorized", max_rounds=3)
    for name in ARRAYS:
        np.testing.assert_allclose(getattr(by_objects, name), getattr(by_arrays, name),
                                   rtol=1e-10, atol=1e-12, err_msg=name)  # fmt: skip


def test_every_k_rounds_keeps_those_rounds_and_the_final_state(tmp_path):
    _, full = run_traced(max_rounds=7)
    _, thin = run_traced(max_rounds=7, every=3, nodes=[5, 1, 5, 90])
    assert thin.nodes.tolist() == [1, 5, 90]
    assert thin.rounds.tolist() == [0, 3, 6, 7]
    assert Trace.load(thin.save(tmp_path / "thin.npz")).every == 3
    np.testing.assert_array_equal(thin.chi1, full.chi1[[0, 3, 6, 7]][:, [1, 5, 90]])
    history = thin.node(90)
    np.testing.assert_array_equal(history.force, full.force[[0, 3, 6, 7], 90])
    assert "node 90" in str(history) and len(history.rows()) == 4
    with pytest.raises(InputError, match="node = 2: not in the trace"):
        thin.node(2)


@pytest.mark.parametrize("max_rounds", [9, 10])
def test_a_memory_bound_keeps_evenly_spaced_rounds_and_the_final_state(max_rounds):
    """With room for 4 records of 3 nodes, a run of 10 or 11 states keeps rounds 0, 4, 8 (every
    other record dropped twice, every = 4) and the final one, equal to the full trace's."""
    _, full = run_traced(max_rounds=max_rounds, nodes=[1, 5, 90])
    _, bounded = run_traced(max_rounds=max_rounds, nodes=[1, 5, 90], memory=4 * 3 * 72)
    assert bounded.every == 4
    assert bounded.rounds.tolist() == [0, 4, 8, max_rounds]
    np.testing.assert_array_equal(bounded.chi1, full.chi1[[0, 4, 8, max_rounds]])


def test_save_load_csv_json_round_trip(tmp_path):
    _, trace = run_traced(max_rounds=2, nodes=[0, 3, 100])
    path = trace.save(tmp_path / "t.npz")
    with np.load(path, allow_pickle=False) as data:
        assert {name: data[name].dtype for name in data.files} == {
            name: np.dtype(dtype) for name, dtype in ARRAYS.items()
        }
    loaded = Trace.load(path)
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(loaded, name), getattr(trace, name))
    with open(trace.to_csv(tmp_path / "t.csv"), newline="") as file:
        rows = list(csv.DictReader(file))
    assert tuple(rows[0]) == CSV_COLUMNS and len(rows) == 3 * 3
    last = rows[-1]
    assert (int(last["round"]), int(last["node"])) == (2, 100)
    assert float(last["z"]) == trace.chi1[2, 2, 2] and last["alpha"] == "nan"
    data = json.loads(trace.to_json(tmp_path / "t.json").read_text())
    assert data["alpha"][-1] is None and data["chi1"] == trace.chi1.tolist()


def test_bad_input_names_the_field():
    with pytest.raises(InputError, match="every = 0"):
        Trace(every=0)
    with pytest.raises(InputError, match="nodes"):
        Trace(nodes=[-1])
    net = dynnet.DynamicNetwork.from_meshes(two_boxes())
    with pytest.raises(InputError, match=r"trace nodes = \[500\]"):
        dynnet.run(net, max_rounds=1, trace=Trace(nodes=[1, 500]))
    with pytest.raises(InputError, match="trace"):
        dynnet.run(net, engine="direct", trace=Trace())


def test_default_thins_only_large_networks():
    assert default_every(20_000, 1000) == 1
    assert default_every(40_000, 1000) == 2
    assert default_every(40_000, 10) == 1


def test_command_trace_options(small_scenario, tmp_path):
    out = tmp_path / "out"
    args = ["run", str(small_scenario), "--out", str(out), "--no-figures", "--quiet"]
    assert main([*args, "--trace", "3,1", "--trace-every", "2", "--max-rounds", "4"]) == 0
    trace = Trace.load(out / "trace.npz")
    assert trace.nodes.tolist() == [1, 3] and trace.rounds[0] == 0
    assert set(np.diff(trace.rounds[:-1])) <= {2} and trace.rounds[-1] <= 4
    assert main([*args, "--trace", "none"]) == 0
    assert not (out / "trace.npz").exists()
    assert main([*args, "--trace", "1,x"]) == 2
    assert main([*args, "--trace", "999"]) == 2
