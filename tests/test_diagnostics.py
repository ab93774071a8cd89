"""Warnings for setups that are probably wrong (dynnet.solve.diagnostics): each fires on a scene
made for it, as a Python warning, in ``RunResult.warnings``, in report.json and on the command's
stderr; a sound scene gets none."""

from __future__ import annotations

import io
import json
import warnings

import pytest

import dynnet
from dynnet.cli import main
from dynnet.meshes import Body, subdivided_box
from dynnet.solve.diagnostics import SetupWarning
from dynnet.testing import scenes


def _boxes(upper_fixed: str, translation=(0.1, 0.05, 0.8)) -> list[Body]:
    mesh = subdivided_box(1.0, 3)
    return [
        Body("lower", mesh, dynnet.Material(1.0), fixed="z <= -0.4"),
        Body("upper", mesh, dynnet.Material(1.0), fixed=upper_fixed, translation=translation),
    ]


def test_an_object_held_by_nothing_is_warned_about_and_its_slide_measured():
    net = dynnet.DynamicNetwork.from_meshes(_boxes("none"))
    with pytest.warns(SetupWarning) as caught:
        result = dynnet.run(net, engine="vectorized", max_rounds=800)
    messages = [str(w.message) for w in caught]
    assert result.warnings == messages and len(messages) == 1
    assert "'upper' has no fixed node and no external input" in messages[0]
    mean = (result.network.positions() - net.rest_positions)[net.object_index == 1].mean(axis=0)
    assert f"({mean[0]:.3g}, {mean[1]:.3g}, {mean[2]:.3g})" in messages[0]


def test_a_free_body_held_between_two_others_is_not_warned_about():
    """three-objects: the ball has no fixed node, but the two blocks hold it where it is."""
    net = dynnet.DynamicNetwork.from_meshes(scenes.three_objects())
    with warnings.catch_warnings():
        warnings.simplefilter("error", SetupWarning)
        result = dynnet.run(net, engine="vectorized")
    assert result.warnings == []


def test_objects_that_do_not_touch_are_warned_about():
    net = dynnet.DynamicNetwork.from_meshes(_boxes("z >= 3.4", translation=(0.0, 0.0, 3.0)))
    with pytest.warns(SetupWarning, match="do not touch at rest"):
        result = dynnet.run(net, engine="vectorized")
    assert result.rounds == 0 and len(result.warnings) == 1


def test_objects_whose_edges_cross_with_every_vertex_outside_are_not_said_not_to_touch():
    """Two boxes whose ridges cross between their vertices: no vertex is in contact, but the
    edges pass through each other, so there is something to resolve (the edge-edge rows do): no
    "do not touch" warning, on either solver."""
    from tests.test_edge_contact import crossing_ridges

    for engine in ("vectorized", "direct"):
        net = dynnet.DynamicNetwork.from_meshes(crossing_ridges())
        with warnings.catch_warnings():
            warnings.simplefilter("error", SetupWarning)
            result = dynnet.run(net, engine=engine)
        assert result.warnings == [] and result.status == "converged", engine


def test_a_sound_scene_gets_no_warning():
    net = dynnet.DynamicNetwork.from_meshes(scenes.two_boxes())
    with warnings.catch_warnings():
        warnings.simplefilter("error", SetupWarning)
        result = dynnet.run(net, engine="vectorized")
    assert result.warnings == []


def test_a_fixed_region_matching_no_node_is_named_in_the_report_and_on_stderr(tmp_path):
    scenario = tmp_path / "slide.toml"
    scenario.write_text(
        'name = "slide"\nedge_rule = "faces"\n'
        '[[objects]]\nname = "lower"\nmesh = { primitive = "box", edge = 1.0, divisions = 3 }\n'
        'material = { k = 1.0 }\nfixed = "z <= -0.4"\n'
        '[[objects]]\nname = "upper"\nmesh = { primitive = "box", edge = 1.0, divisions = 3 }\n'
        'translation = [0.1, 0.05, 0.8]\nmaterial = { k = 1.0 }\nfixed = "z >= 300.0"\n'
    )
    out, stdout, stderr = tmp_path / "out", io.StringIO(), io.StringIO()
    with warnings.catch_warnings():
        warnings.simplefilter("error", SetupWarning)  # the command prints them, never raises
        status = main(["run", str(scenario), "--out", str(out), "--no-figures"],
                      stdout=stdout, stderr=stderr)  # fmt: skip
    assert status == 0
    report = json.loads((out / "report.json").read_text())
    assert report["warnings"][0].startswith("objects[1].fixed = 'z >= 300.0' matches no node")
    assert "z 0.3 .. 1.3" in report["warnings"][0]
    assert any("moved as a rigid body" in w for w in report["warnings"][1:])
    printed = [line for line in stderr.getvalue().splitlines() if "warning:" in line]
    assert printed == [f"dynnet: warning: {w}" for w in report["warnings"]]
