"""Inspection (dynnet.inspection, dynnet.explain): tables of every object, and explain() agrees
with what the engines actually do."""

from __future__ import annotations

import copy
import io
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import dynnet
from dynnet.cli import main
from dynnet.contact.edges import EDGE_GAP
from dynnet.contact.force import RELEASE
from dynnet.errors import InputError
from dynnet.explain import explain, replay
from dynnet.files.results import read_results
from dynnet.testing.scenes import penetrating_scenes, sphere_into_box


def scheduler_at(round, mode, engine):
    net = dynnet.DynamicNetwork.from_meshes(sphere_into_box())
    scheduler = dynnet.Scheduler(net, mode=mode, engine=engine)
    scheduler.initialise()
    for _ in range(round):
        assert scheduler.step()
    return scheduler


def watched_nodes(scheduler):
    """A contact vertex, a corner of its triangle (or its corresponding vertex), a fixed node and
    a mobile node far from the contact."""
    corr = scheduler.engine.correspondences
    status = scheduler.network.status
    mobile_far = int(np.flatnonzero(status == 1)[0])
    return sorted({int(corr.vertices[0]), int(corr.targets[0]), int(np.argmin(status)),
                   mobile_far})  # fmt: skip


@pytest.mark.parametrize("engine", ["object", "vectorized"])
@pytest.mark.parametrize("mode", ["paper", "converging"])
def test_explained_round_is_the_round_the_engine_runs(mode, engine):
    """explain's sum of signals is the engine's total force, and its "after" chi1, chi2, chi3
    and contact force are the state the next real round starts from."""
    scheduler = scheduler_at(2, mode, engine)
    nodes = watched_nodes(scheduler)
    explained = {i: explain(scheduler, i) for i in nodes}
    scheduler.engine.snapshot()
    force, _ = scheduler.engine.forces()
    assert scheduler.step()
    positions = scheduler.engine.positions()
    corr, lam = scheduler.engine.correspondences, scheduler.engine.contact_forces
    kinds = set()
    for i, e in explained.items():
        kinds |= {s.kind for s in e.signals}
        np.testing.assert_allclose(e.total, force[i], rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(e.after.chi1, positions[i], rtol=1e-12, atol=1e-15)
        assert e.after.chi3 == e.before.chi3 + 1 == scheduler.rounds
        row = np.flatnonzero(corr.vertices == i)
        if row.size:
            a, b = corr.offsets[row[0]], corr.offsets[row[0] + 1]
            assert e.after.chi2 == dict(zip(corr.targets[a:b].tolist(),
                                            corr.weights[a:b].tolist(), strict=True))  # fmt: skip
            if mode == "converging":
                assert e.after.contact_force == lam[row[0]]
        else:
            assert e.after.chi2 == {}
        np.testing.assert_allclose(e.chi1_prime + e.correction_term, e.after.chi1)
    assert {"internal", "input", "external" if mode == "paper" else "contact"} <= kinds


def test_explain_a_network_leaves_it_untouched():
    net = dynnet.DynamicNetwork.from_meshes(sphere_into_box())
    e = explain(net, 5, round=1, engine="vectorized")
    assert e.round == 1 and e.before.chi3 == 1
    assert all(node.chi3 == 0 for node in net.nodes)
    np.testing.assert_array_equal(net.positions(), net.rest_positions)
    with pytest.raises(InputError, match="node = 9999"):
        explain(net, 9999)
    with pytest.raises(InputError, match="round = 50: the run ends at round"):
        explain(net, 5, round=50, engine="vectorized", max_rounds=3)


def test_explain_a_saved_run_matches_its_trace(saved_run, small_scenario, tmp_path):
    """Round r of a saved run, replayed from report.json: the "before" is the trace's round r,
    the "after" its round r + 1."""
    trace = read_results(saved_run).trace
    node = int(trace.nodes[np.argmax(trace.chi2_count[1])])
    e = explain(saved_run, node, round=1)
    np.testing.assert_allclose(e.before.chi1, trace.chi1[1, node], rtol=1e-12)
    np.testing.assert_allclose(e.after.chi1, trace.chi1[2, node], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(e.total, trace.force[1, node], rtol=1e-12, atol=1e-15)
    assert e.alpha == trace.alpha[1]
    last = int(trace.rounds[-1])
    final = explain(saved_run, node, round=last)
    assert final.after is None and final.verdict == read_results(saved_run).report["status"]
    assert replay(saved_run, 0).rounds == 0
    untraced = tmp_path / "untraced"
    args = ["run", str(small_scenario), "--out", str(untraced), "--trace", "none", "--quiet"]
    assert main([*args, "--no-figures"]) == 0
    again = explain(untraced, node, round=1)
    np.testing.assert_array_equal(again.after.chi1, e.after.chi1)


def test_explanation_shows_the_numbers_it_holds():
    # round 2: the first round's correction lifts every vertex past the band (the margin)
    scheduler = scheduler_at(2, "converging", "vectorized")
    node = int(scheduler.engine.correspondences.vertices[0])
    e = explain(scheduler, node)
    text = str(e)
    for part in ("incoming signals (section 2.11)", "transition (section 2.9)",
                 "contact forces (the converging mode's addition, docs/converging.md)",
                 "contact force update (the converging mode's correction, docs/converging.md)",
                 f"{e.alpha:.6g}", "mu (momentum)", "sphere, mobile"):  # fmt: skip
        assert part in text, part
    # the contact forces are not among the signals of section 2.11, which has none
    incoming = text.split("incoming signals (section 2.11)")[1].split("contact forces")[0]
    assert "\ncontact" not in incoming and "beta" not in incoming
    assert repr(e).startswith(f"Explanation(node={node}, round=2")
    # head, incoming, contact forces, transition, contact force update, correction, state
    assert e._repr_html_().count("<table>") == 7
    markdown = e.to_markdown()
    assert markdown.startswith(f"## node {node} (sphere, mobile), round 2")
    assert "### contact forces (the converging mode's addition" in markdown
    assert markdown.count("| --- |") >= 7


NEGATIVE_ZERO = re.compile(r"(?<![\w.])-0(?![.\de])")


@pytest.mark.parametrize("mode", ["paper", "converging"])
def test_the_page_adds_up(mode):
    """Every line of an explanation follows from the ones above it, with every factor shown:
    the signals sum to F, chi1 + Status alpha K_inv F (+ the momentum term) is chi1(t'), the
    correction's factors give its term, and that term takes chi1(t') to chi1(t+1); no "-0", and
    no momentum rows where momentum is 0."""
    scheduler = scheduler_at(2, mode, "vectorized")
    corrected = 0
    for node in watched_nodes(scheduler):
        e = explain(scheduler, node)
        corrected += e.correction_weight is not None
        total = np.sum([s.vector for s in e.signals], axis=0)
        np.testing.assert_allclose(total, e.total, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(e.transition_term, e.status * e.alpha * (e.K_inv @ e.total),
                                   rtol=1e-12, atol=1e-15)  # fmt: skip
        np.testing.assert_allclose(e.before.chi1 + e.transition_term + e.momentum_term,
                                   e.chi1_prime, rtol=1e-12, atol=1e-15)  # fmt: skip
        if e.contact_updates:
            push = np.sum([s.vector for s in e.correction_signals], axis=0)
            np.testing.assert_allclose(e.status * e.alpha * (e.K_inv @ push), e.correction_term,
                                       rtol=1e-9, atol=1e-15)  # fmt: skip
            model = scheduler.model
            for u in e.contact_updates:
                assert u.change == u.force - u.carried
                # a vertex-face row's margin, or an edge-edge row's share of it (contact.edges)
                assert u.target in (model.margin, EDGE_GAP * model.margin)
                update = dynnet.formulas.contact_force_update(
                    u.carried, u.gap - u.target, e.alpha, u.compliance, model.omega
                )
                if u.kept:  # released: at most (1 - RELEASE) of what it carried
                    update = min(update, (1 - RELEASE) * u.carried)
                np.testing.assert_allclose(u.force, update, rtol=1e-12, atol=1e-15)
            assert "lambda after = max(0, lambda before - omega" in e.correction_rule
        elif e.correction_weight is not None:
            term = e.status * e.correction_weight * (e.correction_target - e.chi1_prime)
            np.testing.assert_allclose(term, e.correction_term, rtol=1e-9, atol=1e-15)
            assert "k_other / (k_self + k_other)" in e.correction_rule
        else:
            assert not e.correction_term.any()
        np.testing.assert_allclose(e.chi1_prime + e.correction_term, e.after.chi1, rtol=1e-12,
                                   atol=1e-15)  # fmt: skip
        text = str(e)
        assert not NEGATIVE_ZERO.search(text), NEGATIVE_ZERO.search(text)
        assert ("mu (momentum)" in text) == (e.momentum != 0.0)
    assert (mode == "paper") == (e.momentum == 0.0)
    assert corrected >= 1, "no watched node was corrected: the test checked no correction"


@pytest.mark.parametrize("engine", ["object", "vectorized"])
@pytest.mark.parametrize("mode", ["paper", "converging"])
def test_explain_shows_what_the_engine_computed(mode, engine):
    """explain's numbers are the engine's for that node and round, bit for bit: the total force
    the engine summed, chi1(t') of its transition, the committed chi1(t+1), chi2, lambda and
    the depths the run measured (the trace's), not a recomputation beside the engine."""
    net = dynnet.DynamicNetwork.from_meshes(sphere_into_box())
    trace = dynnet.Trace()
    scheduler = dynnet.Scheduler(net, mode=mode, engine=engine, trace=trace)
    scheduler.initialise()
    for _ in range(3):
        assert scheduler.step()
    nodes = watched_nodes(scheduler)
    explained = {i: explain(net, i, round=3, mode=mode, engine=engine) for i in nodes}
    engine_ = scheduler.engine
    engine_.snapshot()
    force, _ = engine_.forces()
    alpha = copy.deepcopy(scheduler.step_rule)(3, scheduler.history)  # the rule is not stepped
    chi1_prime = engine_.transition(force, alpha, scheduler.momentum)
    assert scheduler.step()
    scheduler.step()
    scheduler.finish()
    corr, lam = engine_.correspondences, engine_.contact_forces
    for i, e in explained.items():
        np.testing.assert_array_equal(e.total, force[i])
        np.testing.assert_array_equal(e.chi1_prime, chi1_prime[i])
        np.testing.assert_array_equal(e.before.chi1, trace.chi1[3, i])
        np.testing.assert_array_equal(e.after.chi1, trace.chi1[4, i])
        assert e.before.depth == trace.depth[3, i] and e.after.depth == trace.depth[4, i]
        assert e.alpha == trace.alpha[3]
        assert len(e.after.chi2) == trace.chi2_count[4, i]
        if mode == "converging" and e.after.contact_force is not None:
            assert e.after.contact_force == trace.contact_force[4, i]
    assert len(corr) and len(lam) == len(corr)


def test_every_object_has_a_repr_a_table_and_html():
    net = dynnet.DynamicNetwork.from_meshes(sphere_into_box())
    result = dynnet.run(net, engine="vectorized", max_rounds=4, trace=dynnet.Trace(every=2))
    edge = next(e for _, _, e in net.graph.edges(data="edge") if e.kind == "external")
    internal = net.graph.edges[0, next(iter(net.graph.successors(0)))]["edge"]
    node = net.node(int(net.correspondences().vertices[0]))
    shown = {
        "Node": (node, [f"Node {node.id}", "contact force", str(node.chi3)]),
        "ForceEdge": (edge, ["signal (force on target)"]),
        "InternalEdge": (internal, [f"weight                    {internal.weight:g}"]),
        "DynamicNetwork": (net, [f"nodes                                 {net.n_nodes}",
                                 "sphere", "box"]),
        "RunResult": (result, [result.status, "max penetration", "round"]),
        "RoundRecord": (result.history[0], ["max_penetration", "empty_chi2_divisions"]),
        "Material": (net.materials[0], ["K_inv"]),
        "Trace": (result.trace, ["records", "every"]),
    }  # fmt: skip
    for name, (obj, parts) in shown.items():
        text = str(obj)
        assert text != repr(obj) and "\n" in text, name
        for part in parts:
            assert part in text, (name, part)
        assert obj._repr_html_().startswith("<div><table>"), name
        assert "\n" not in repr(obj), name


def test_rich_renders_the_same_cells_and_text_needs_no_rich(monkeypatch):
    rich_console = pytest.importorskip("rich.console")
    node = dynnet.DynamicNetwork.from_meshes(sphere_into_box()).node(3)
    console = rich_console.Console(file=io.StringIO(), width=120, record=True)
    console.print(node)
    shown = console.export_text()
    assert "chi1" in shown and "mobile" in shown and "┃" in shown
    monkeypatch.setitem(__import__("sys").modules, "rich", None)
    monkeypatch.setitem(__import__("sys").modules, "rich.table", None)
    assert "chi1" in str(node)
    with pytest.raises(ImportError):
        node.__rich__()


def test_saved_results_have_a_table(saved_run):
    results = read_results(saved_run)
    text = str(results)
    assert "box" in text and "ball" in text and str(results.report["rounds"]) in text


@settings(max_examples=8)
@given(bodies=penetrating_scenes(), mode=st.sampled_from(["paper", "converging"]),
       rounds=st.integers(0, 3))  # fmt: skip
def test_property_explain_after_is_the_next_round_on_any_scene(bodies, mode, rounds):
    """On random penetrating scenes (materials with Poisson's ratio, several objects, rigid
    bodies), explain's "after" chi1 of every contact vertex and corner is the next round's."""
    net = dynnet.DynamicNetwork.from_meshes(bodies)
    scheduler = dynnet.Scheduler(net, mode=mode, engine="vectorized", max_rounds=10)
    scheduler.initialise()
    for _ in range(rounds):
        if not scheduler.step():
            return
    corr = scheduler.engine.correspondences
    nodes = sorted(set(corr.vertices[:3].tolist()) | set(corr.targets[:3].tolist()) | {0})
    explained = [explain(scheduler, i) for i in nodes]
    if not scheduler.step():
        assert all(e.after is None for e in explained)
        return
    positions = scheduler.engine.positions()
    for i, e in zip(nodes, explained, strict=True):
        np.testing.assert_allclose(e.after.chi1, positions[i], rtol=1e-12, atol=1e-14)


def test_a_saved_run_with_a_mesh_file_is_replayed_from_any_directory(
    ball_file_scenario, tmp_path, monkeypatch
):
    """report.json records the scenario file's path, so a run whose mesh path is relative to
    its scenario file is explained from another working directory too."""
    import trimesh

    ball = trimesh.creation.icosphere(subdivisions=2, radius=1.0)  # 0.2 into the block
    scenario = ball_file_scenario(ball.vertices, ball.faces)
    out = tmp_path / "out"
    assert main(["run", str(scenario), "--out", str(out), "--no-figures", "--quiet",
                 "--max-rounds", "3"]) == 0  # fmt: skip
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert replay(out, 2).rounds == 2


def test_inspect_writes_markdown_for_a_handout(saved_run):
    """``--format markdown``: the summary, a node's table and an explained round as Markdown."""
    node = int(read_results(saved_run).trace.nodes[0])
    pages = {}
    for extra in ([], ["--node", str(node)], ["--node", str(node), "--round", "1"]):
        out = io.StringIO()
        assert main(["inspect", str(saved_run), *extra, "--format", "markdown"], stdout=out) == 0
        pages[len(extra)] = out.getvalue()
    assert pages[0].startswith("## objects (status ")
    assert pages[2].startswith(f"## node {node} (") and "| round | x | y | z |" in pages[2]
    explained = pages[4]
    assert explained.startswith(f"## node {node} (") and "round 1" in explained.splitlines()[0]
    for heading in ("### incoming signals (section 2.11)", "### transition (section 2.9)",
                    "### state"):  # fmt: skip
        assert f"\n{heading}\n" in explained, heading
    assert "| --- |" in explained and "\n-----" not in explained
