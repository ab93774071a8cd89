"""Scenario files: the built-ins, user files, and one clear error per mistake."""

from __future__ import annotations

import inspect
import io
import tomllib

import numpy as np
import pytest
import trimesh

import dynnet
from dynnet.cli import main
from dynnet.errors import InputError
from dynnet.meshes import assemble, paper_scene, subdivided_box
from dynnet.scenarios import (
    DETECTOR_KINDS,
    builtin_scenarios,
    builtin_source,
    load_scenario,
    parse_scenario,
    solver_keys,
    to_toml,
)

SMALL = """
name = "small"
edge_rule = "faces"

[detector]
kind = "nearest"

[solver]
alpha = 0.05
max_rounds = 3

[[objects]]
name = "lower"
mesh = { primitive = "box", edge = 2.0, divisions = 2 }
material = { k = 1.0, h = 0.0 }
fixed = "z <= -0.5"

[[objects]]
name = "upper"
mesh = { primitive = "box", edge = 2.0, divisions = 3 }
translation = [0.25, 0.1, 1.7]
material = { k = 2.0 }
fixed = ["z >= 2.5", "x > 10"]
"""


def error_of(text: str, **kwargs) -> str:
    with pytest.raises(InputError) as info:
        parse_scenario(text, **kwargs)
    return str(info.value)


# --- built-ins -----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def paper_network():
    return load_scenario("paper").network()


def test_builtins_are_listed():
    known = builtin_scenarios()
    assert {"paper", "paper-rigid-sphere"} <= set(known)
    assert all(description for description in known.values())


def test_paper_scenario_is_the_papers_scene(paper_network):
    net = paper_network
    assert net.n_nodes == 3236  # 1026 + 160 sphere, 1538 + 512 cube
    assert net.names == ("sphere", "cube")
    assert np.bincount(net.object_index).tolist() == [1026 + 160, 1538 + 512]
    assert len(net.faces) == 2048 + 3072
    assert net.k.tolist() == [3.0, 1.0] and net.h.tolist() == [0.0, 0.0]
    reference = assemble(paper_scene())
    for name in ("rest_positions", "status", "internal_edges", "faces", "surface"):
        assert np.array_equal(getattr(net.assembly, name), getattr(reference, name)), name


def test_paper_detector_and_solver():
    """The paper's radial detector (section 3) in mode "paper"; the converging mode's own
    detector (None: run()'s default) otherwise; the default mode is the converging one."""
    scenario = load_scenario("paper")
    detector = scenario.detector("paper")
    assert type(detector).__name__ == "RadialDetector"
    assert np.allclose(detector.centre, [0.0, 0.0, -29.7])
    assert scenario.detector("converging") is None
    assert scenario.mode() == "converging" and "alpha" not in scenario.solver
    assert set(scenario.solver) <= set(solver_keys())


def test_rigid_sphere_fixes_the_whole_sphere():
    sphere, cube = load_scenario("paper-rigid-sphere").bodies()
    assert sphere.fixed == "all" and cube.fixed == "z >= 45.0"
    assert sphere.n_nodes == 1026 + 160 and cube.n_nodes == 1538 + 512


@pytest.mark.parametrize("name", ["paper", "paper-rigid-sphere"])
def test_show_parses_back_to_an_equal_scenario(name):
    out = io.StringIO()
    assert main(["scenario", "show", name], stdout=out) == 0
    assert out.getvalue() == builtin_source(name)
    again = parse_scenario(out.getvalue())
    assert again == load_scenario(name)
    assert parse_scenario(again.as_toml()) == again


def test_to_toml_round_trips():
    data = tomllib.loads(SMALL)
    data["solver"]["options"] = {"band": 0.3, "flag": True}
    data["detector"]["name with space"] = 'x"y\\z'
    assert tomllib.loads(to_toml(data)) == data


# --- user files --------------------------------------------------------------------------


def test_small_scenario_builds(tmp_path):
    scenario = parse_scenario(SMALL)
    net = scenario.network()
    assert net.n_nodes == (6 * 4 + 2) + (6 * 9 + 2)
    assert scenario.name == "small" and scenario.solver == {"alpha": 0.05, "max_rounds": 3}
    assert type(scenario.detector()).__name__ == "NearestVertexDetector"


def test_mesh_path_is_relative_to_the_scenario_file(tmp_path, monkeypatch):
    folder = tmp_path / "scenes"
    folder.mkdir()
    box = subdivided_box(2.0, 2)
    box.export(folder / "box.ply")
    text = SMALL.replace(
        'mesh = { primitive = "box", edge = 2.0, divisions = 2 }', 'mesh = { path = "box.ply" }'
    ).replace('fixed = "z <= -0.5"', 'fixed = "z <= -0.5"\ninterior = { random = 5, seed = 3 }\n'
              'edge_rule = "tetrahedra"')  # fmt: skip
    (folder / "scene.toml").write_text(text)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    scenario = load_scenario(str(folder / "scene.toml"))
    bodies = scenario.bodies()
    assert np.array_equal(bodies[0].mesh.vertices, box.vertices)  # no reordering or merging
    assert np.array_equal(bodies[0].mesh.faces, box.faces)
    assert bodies[0].n_interior == 5
    again = scenario.bodies()
    assert np.array_equal(again[0].interior, bodies[0].interior)  # seeded
    assert scenario.network().n_nodes == 26 + 5 + 56
    # relative to the file, not the current directory
    monkeypatch.chdir(folder)
    with pytest.raises(InputError, match="objects\\[0\\].mesh.path"):
        parse_scenario(text, base_dir=elsewhere)


def test_external_force_per_object():
    text = SMALL.replace("material = { k = 2.0 }", "material = { k = 2.0 }\nforce = [0, 0, -1]")
    net = parse_scenario(text).network()
    assert np.array_equal(net.external_input[net.object_index == 1], [[0, 0, -1.0]] * 56)
    assert not net.external_input[net.object_index == 0].any()


# --- errors ------------------------------------------------------------------------------


def test_unknown_keys_suggest_the_right_one():
    message = error_of("objets = 1\n" + SMALL)
    assert "objets" in message and "did you mean 'objects'" in message
    message = error_of(SMALL.replace("max_rounds = 3", "max_round = 3"))
    assert "solver.max_round" in message and "did you mean 'max_rounds'" in message
    message = error_of(SMALL.replace("translation =", "translaton ="))
    assert "objects[1].translaton" in message and "'translation'" in message
    message = error_of(SMALL.replace('kind = "nearest"', 'kind = "radiall"'))
    assert "detector.kind" in message and "'radial'" in message
    message = error_of(SMALL.replace('kind = "nearest"', 'kind = "nearest"\nbackedn = "auto"'))
    assert "detector.backedn" in message and "'backend'" in message
    message = error_of(SMALL.replace('primitive = "box", edge = 2.0, divisions = 3',
                                     'primitive = "boxx", edge = 2.0'))  # fmt: skip
    assert "objects[1].mesh.primitive" in message and "'box'" in message
    message = error_of(SMALL.replace("divisions = 3", "divison = 3"))
    assert "objects[1].mesh.divison" in message and "'divisions'" in message


def test_solver_keys_follow_runs_signature(monkeypatch):
    def run(network, detector, *, alpha=None, mode="converging", options=None, callback=None):
        raise AssertionError("not called")

    expected = {
        name
        for name, p in inspect.signature(dynnet.run).parameters.items()
        if p.kind is p.KEYWORD_ONLY and name not in ("callback", "trace")
    }
    assert set(solver_keys()) == expected and "trace" not in expected
    monkeypatch.setattr("dynnet.solve.runner.run", run)
    assert set(solver_keys()) == {"alpha", "mode", "options"}
    scenario = parse_scenario(SMALL.replace("max_rounds = 3", 'mode = "paper"\n'
                                            "options = { band = 0.3 }"))  # fmt: skip
    assert scenario.solver["mode"] == "paper"
    assert "did you mean 'mode'" in error_of(SMALL.replace("max_rounds = 3", 'mdoe = "x"'))
    assert "callback" in error_of(SMALL.replace("max_rounds = 3", 'callback = "x"'))


class FakeDetector:
    def __init__(self, radius: float, gain: float = 1.0):
        if radius <= 0:
            raise ValueError("radius must be > 0")
        self.radius, self.gain = radius, gain


def test_detector_table_follows_the_class_signature(monkeypatch):
    monkeypatch.setitem(DETECTOR_KINDS, "fake", (__name__, "FakeDetector"))
    text = SMALL.replace('kind = "nearest"', 'kind = "fake"\nradius = 2.0')
    assert parse_scenario(text).detector().radius == 2.0
    assert "did you mean 'gain'" in error_of(text.replace("radius = 2.0", "radius = 2\ngian = 1"))
    assert "detector.radius" in error_of(text.replace("radius = 2.0", "gain = 1"))
    message = error_of(text.replace("radius = 2.0", "radius = -1.0"))
    assert message.startswith("detector") and "radius must be > 0" in message


@pytest.mark.parametrize(
    "old, new, where",
    [
        ("k = 2.0", 'k = "stiff"', "objects[1].material.k"),
        ("k = 2.0", "k = -2.0", "objects[1].material.k"),
        ("k = 2.0", "k = true", "objects[1].material.k"),
        ("k = 2.0 }", "k = 2.0, h = 0.5 }", "objects[1].material.h"),
        ("k = 2.0 }", "}", "objects[1].material.k"),
        ("[0.25, 0.1, 1.7]", "[0.25, 0.1]", "objects[1].translation"),
        ("[0.25, 0.1, 1.7]", '[0.25, "a", 1.7]', "objects[1].translation[1]"),
        ('fixed = "z <= -0.5"', "fixed = \"__import__('os')\"", "objects[0].fixed"),
        ('fixed = "z <= -0.5"', "fixed = 3", "objects[0].fixed"),
        ('fixed = "z <= -0.5"', "fixed = [-1, 2]", "objects[0].fixed"),
        ("divisions = 3", "divisions = 0", "objects[1].mesh.divisions"),
        ("divisions = 3", "divisions = 2.5", "objects[1].mesh.divisions"),
        ('name = "upper"', 'name = "lower"', "objects[1].name"),
        ('name = "upper"', 'name = "up/per"', "objects[1].name"),
        ("max_rounds = 3", "max_rounds = -1", "solver.max_rounds"),
        ("max_rounds = 3", 'max_rounds = "3"', "solver.max_rounds"),
        ("alpha = 0.05", 'alpha = "big"', "solver.alpha"),
        ("alpha = 0.05", 'engine = "fast"', "solver.engine"),
        ('edge_rule = "faces"', 'edge_rule = "face"', "edge_rule"),
        ('edge_rule = "faces"', "edge_rule = { distance = -1 }", "edge_rule.distance"),
        ('mesh = { primitive = "box", edge = 2.0, divisions = 2 }',
         'mesh = { primitive = "box", path = "x.ply" }', "objects[0].mesh"),
        ('fixed = "z <= -0.5"', 'interior = { grid = 1.0, random = 3 }', "objects[0].interior"),
        ('fixed = "z <= -0.5"', 'interior = { grid = 0 }', "objects[0].interior.grid"),
        ('fixed = "z <= -0.5"', 'interior = { random = 3, seed = -1 }',
         "objects[0].interior.seed"),
        ("seed", "seed", "seed"),
    ],
)  # fmt: skip
def test_bad_values_name_the_key_path(old, new, where):
    text = "seed = -2\n" + SMALL if old == "seed" else SMALL
    assert old in text
    message = error_of(text.replace(old, new, 1))
    assert message.startswith(where), message
    assert "\n" not in message


def test_structural_errors():
    assert error_of("name = 'x'\n").startswith("objects")
    one = SMALL.split("[[objects]]")
    assert error_of("[[objects]]".join(one[:2])).startswith("objects")
    assert error_of(SMALL.replace("[detector]\nkind", "[detectorx]\nkind")).startswith("detectorx")
    no_detector = SMALL.replace('[detector]\nkind = "nearest"\n', "")
    if inspect.signature(dynnet.run).parameters["detector"].default is None:
        assert parse_scenario(no_detector).detector() is None  # run() uses its mode's detector
    else:
        assert error_of(no_detector).startswith("detector")


def test_faces_rule_with_interior_points_is_refused_when_building():
    text = SMALL.replace('fixed = "z <= -0.5"', 'fixed = "z <= -0.5"\ninterior = { random = 3 }')
    with pytest.raises(InputError, match="edge_rule"):
        parse_scenario(text).network()


def test_toml_syntax_error(tmp_path):
    file = tmp_path / "broken.toml"
    file.write_text(SMALL.replace("alpha = 0.05", "alpha = = 0.05"))
    with pytest.raises(InputError) as info:
        load_scenario(str(file))
    assert "TOML syntax error" in str(info.value) and "broken.toml" in str(info.value)


def test_missing_files(tmp_path):
    with pytest.raises(InputError, match="not found"):
        load_scenario(str(tmp_path / "nothing.toml"))
    text = SMALL.replace('primitive = "box", edge = 2.0, divisions = 2', 'path = "gone.ply"')
    message = error_of(text, base_dir=tmp_path)
    assert message.startswith("objects[0].mesh.path = 'gone.ply'") and "gone.ply" in message


def test_unknown_builtin_suggests():
    with pytest.raises(InputError, match="did you mean 'paper'"):
        load_scenario("papre")


def test_unreadable_mesh_file(tmp_path):
    (tmp_path / "junk.ply").write_text("this is not a mesh")
    text = SMALL.replace('primitive = "box", edge = 2.0, divisions = 2', 'path = "junk.ply"')
    scenario = parse_scenario(text, base_dir=tmp_path)
    with pytest.raises(InputError, match=r"objects\[0\]\.mesh\.path"):
        scenario.bodies()


def test_mesh_file_is_loaded_without_processing(tmp_path):
    # duplicate vertices and an unreferenced one: trimesh's processing would merge/drop them
    vertices = np.vstack((subdivided_box(2.0, 1).vertices, subdivided_box(2.0, 1).vertices[:1]))
    mesh = trimesh.Trimesh(vertices, subdivided_box(2.0, 1).faces, process=False)
    mesh.export(tmp_path / "m.ply")
    text = SMALL.replace('primitive = "box", edge = 2.0, divisions = 2', 'path = "m.ply"')
    body = parse_scenario(text, base_dir=tmp_path).bodies()[0]
    assert len(body.mesh.vertices) == 9


def test_mode_and_options_are_validated_early():
    assert "mode" in solver_keys()
    message = error_of(SMALL.replace("max_rounds = 3", 'mode = "papr"'))
    assert message.startswith("solver.mode") and "'paper'" in message
    message = error_of(SMALL.replace("max_rounds = 3", "options = { splitt = 'paper' }"))
    assert message.startswith("solver.options.splitt") and "'split'" in message
    message = error_of(SMALL.replace("max_rounds = 3", "options = 3"))
    assert message.startswith("solver.options")


def test_detector_modes():
    scenario = load_scenario("paper")
    assert scenario.detector_modes == ("paper",)
    assert type(scenario.detector("paper")).__name__ == "RadialDetector"
    assert scenario.detector("converging") is None  # run() then uses the mode's own detector
    message = error_of(SMALL.replace('kind = "nearest"', 'kind = "nearest"\nmodes = ["papr"]'))
    assert message.startswith("detector.modes[0]") and "'paper'" in message
