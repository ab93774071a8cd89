"""Overlap levels (``[overlap]``, ``NAME@2x``), object rotations and the shipped mesh file.

Every built-in has an ``[overlap]`` table; ``load_scenario("NAME@<f>x")`` moves exactly its named
objects by ``(f - 1) * depth * direction`` (their fixed half-spaces with them). The depths the
built-ins state are checked against the meshes: moved back by ``depth`` the bodies no longer
overlap, moved back a little less they do.
"""

from __future__ import annotations

import fnmatch
import hashlib
import io
import math
import re
import tomllib
from pathlib import Path

import manifold3d
import numpy as np
import pytest
import trimesh

from dynnet.cli import main
from dynnet.errors import InputError
from dynnet.mesh_checks import mesh_problems
from dynnet.scenarios import builtin_scenarios, builtin_source, load_scenario, parse_scenario
from dynnet.testing.checks.geometry import point_mesh_distance, winding_numbers

ROOT = Path(__file__).resolve().parent.parent
MESHES = ROOT / "dynnet" / "scenarios" / "meshes"
LEVELS = (1, 2, 3)

SMALL = """
name = "small"

[overlap]
object = "upper"
direction = [0.0, 0.0, -2.0]
depth = 0.3

[[objects]]
name = "lower"
mesh = { primitive = "box", edge = 2.0, divisions = 2 }
material = { k = 1.0 }
fixed = "z <= -0.5"

[[objects]]
name = "upper"
mesh = { primitive = "box", edge = 2.0, divisions = 2 }
translation = [0.25, 0.1, 1.7]
material = { k = 2.0 }
fixed = ["z >= 2.5", "x > 10"]
"""


def error_of(text: str) -> str:
    with pytest.raises(InputError) as info:
        parse_scenario(text)
    return str(info.value)


def deepest_vertex_inside(network) -> float:
    """The deepest surface vertex of any object inside another object, at rest (winding number
    > 1/2, exact distance to that object's surface); 0 when none is inside."""
    x = network.rest_positions
    surface = network.topology.surface
    deepest = 0.0
    for b in range(network.n_objects):
        faces = network.faces[network.face_object == b]
        for a in range(network.n_objects):
            if a == b:
                continue
            points = x[surface & (network.object_index == a)]
            inside = points[winding_numbers(points, x, faces) > 0.5]
            if len(inside):
                deepest = max(deepest, float(point_mesh_distance(inside, x, faces)[0].max()))
    return deepest


def _solid(mesh: trimesh.Trimesh, shift=(0.0, 0.0, 0.0)) -> manifold3d.Manifold:
    vertices = np.ascontiguousarray(np.asarray(mesh.vertices) + np.asarray(shift))
    faces = np.ascontiguousarray(mesh.faces, dtype=np.uint64)
    return manifold3d.Manifold(manifold3d.Mesh64(vert_properties=vertices, tri_verts=faces))


def overlap_volume(scenario, name: str, back: float, direction) -> float:
    """The volume object ``name`` shares with the others after moving ``back`` along
    ``-direction``."""
    bodies = scenario.bodies()
    moved = next(b for b in bodies if b.name == name)
    solid = _solid(moved.world_mesh, -back * np.asarray(direction))
    return sum((solid ^ _solid(b.world_mesh)).volume() for b in bodies if b.name != name)


# --- every built-in, every level ----------------------------------------------------------------


def test_every_builtin_has_an_overlap_table():
    for name in builtin_scenarios():
        assert load_scenario(name).overlap, f"{name} has no [overlap] table"


@pytest.fixture(scope="module", params=sorted(builtin_scenarios()))
def levels(request):
    """A built-in at 1x, 2x and 3x: {factor: (scenario, network)}."""
    name = request.param
    out = {}
    for factor in LEVELS:
        scenario = load_scenario(name if factor == 1 else f"{name}@{factor}x")
        out[factor] = (scenario, scenario.network())
    return name, out


def test_levels_move_exactly_the_named_objects(levels):
    name, out = levels
    base, net1 = out[1]
    moves = {move.object: move for move in base.overlap}
    for factor in LEVELS[1:]:
        scenario, net = out[factor]
        assert scenario.name == f"{name}@{factor}x"
        assert net.names == net1.names
        np.testing.assert_array_equal(net.object_index, net1.object_index)  # same node counts
        np.testing.assert_array_equal(net.status, net1.status)  # the same nodes fixed
        np.testing.assert_array_equal(net.internal_edges, net1.internal_edges)
        for i, object_name in enumerate(net.names):
            rows = net.object_index == i
            shift = np.zeros(3)
            if object_name in moves:
                move = moves[object_name]
                shift = (factor - 1) * move.depth * np.asarray(move.direction)
                assert np.linalg.norm(shift) > 0
            moved = net.rest_positions[rows] - net1.rest_positions[rows]
            np.testing.assert_allclose(moved, np.broadcast_to(shift, moved.shape), rtol=0,
                                       atol=1e-9)  # fmt: skip
        # the scaled file states its own overlap
        for move in scenario.overlap:
            assert move.depth == pytest.approx(factor * moves[move.object].depth, rel=1e-11)
            assert move.direction == moves[move.object].direction


def test_deepest_penetration_grows_with_the_factor(levels):
    name, out = levels
    depths = [deepest_vertex_inside(out[factor][1]) for factor in LEVELS]
    assert 0 < depths[0] < depths[1] < depths[2], f"{name}: {depths}"


@pytest.mark.parametrize("name", sorted(builtin_scenarios()))
def test_stated_depth_is_the_overlap_of_the_meshes(name):
    scenario = load_scenario(name)
    length = scenario.network().mean_edge_length()
    for move in scenario.overlap:
        assert overlap_volume(scenario, move.object, 0.0, move.direction) > 0
        # moved back by the stated depth: apart (or touching); by 0.99 of it: still overlapping
        apart = overlap_volume(scenario, move.object, move.depth, move.direction)
        assert apart < 1e-9 * length**3, f"{name}: {move.object} still overlaps by {apart}"
        assert overlap_volume(scenario, move.object, 0.99 * move.depth, move.direction) > 0


#: the scenes made for the levels: 3x reaches the paper's 2.5 mean edge lengths
SHARP = (
    "block-edge-into-face",
    "box-corner-into-sphere",
    "cylinder-across-edge",
    "mesh-into-block",
)


@pytest.mark.parametrize("name", sorted(builtin_scenarios()))
def test_header_states_the_levels(name):
    """Each header's "Overlap levels" paragraph states the [overlap] depth as its 1x, and where
    3x stays below the paper's 2.5 L, the factor that reaches it."""
    scenario = load_scenario(name)
    length = scenario.network().mean_edge_length()
    header = scenario.source.split("\n\n", 1)[0].replace("\n# ", " ")
    assert "Overlap levels" in header, f"{name}: no 'Overlap levels' paragraph in its header"
    stated = re.search(r"1x is ([0-9.]+)", header)
    assert stated, f"{name}: the header does not say what 1x is"
    assert {float(stated[1])} == {move.depth for move in scenario.overlap}
    deepest = max(move.depth for move in scenario.overlap)
    if name in SHARP:
        assert 3 * deepest / length >= 2.5
    elif 3 * deepest / length < 2.5:
        factor = re.search(r"2\.5 L is @([0-9.]+)x", header)
        assert factor, (
            f"{name}: 3x is {3 * deepest / length:.2f} L; the header names no 2.5 L level"
        )
        assert 2.5 <= float(factor[1]) * deepest / length < 2.6


def test_show_prints_the_effective_file():
    stdout = io.StringIO()
    assert main(["scenario", "show", "paper@2x"], stdout=stdout) == 0
    text = stdout.getvalue()
    assert text.startswith("# paper at 2x its overlap")
    data = tomllib.loads(text)
    assert data["name"] == "paper@2x"
    cube = next(o for o in data["objects"] if o["name"] == "cube")
    assert cube["translation"] == [0.0, 0.0, 29.7]  # moved down by 15.3
    assert cube["fixed"] == "z >= 29.7"
    assert data["overlap"]["depth"] == 30.6
    again = parse_scenario(text)
    assert again == load_scenario("paper@2x")
    assert again.objects[1].translation == (0.0, 0.0, 29.7)


def test_one_x_is_the_scenario_itself_and_levels_compose():
    assert load_scenario("two-spheres@1x") == load_scenario("two-spheres")
    # 1.5 times the 2x scene's 20 units: 30, as at 3x
    twice = load_scenario("two-spheres@2x@1.5x")
    assert twice.objects[1].translation == load_scenario("two-spheres@3x").objects[1].translation
    assert twice.overlap[0].depth == 30.0
    assert load_scenario("two-spheres@0.5x").objects[1].translation == (20.0, 0.0, 0.0)


def test_levels_of_a_file_and_of_text(tmp_path):
    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    scaled = load_scenario(f"{path}@3x")
    # direction [0, 0, -2] is normalised: 2 * 0.3 down
    assert scaled.objects[1].translation == (0.25, 0.1, 1.1)
    assert scaled.objects[1].fixed == ["z >= 1.9", "x > 10.0"]
    assert scaled.objects[0].translation == (0.0, 0.0, 0.0)
    assert scaled.path == path
    assert parse_scenario(SMALL).at_overlap(3) == scaled


# --- bad input ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "old, new, where, words",
    [
        ('object = "upper"', 'object = "uper"', "overlap.object", "did you mean 'upper'"),
        ('object = "upper"', "object = 3", "overlap.object", "must be a string"),
        ('object = "upper"\n', "", "overlap.object", "is required"),
        ("depth = 0.3", "depth = 0.0", "overlap.depth", "must be > 0"),
        ("depth = 0.3", "depth = -1", "overlap.depth", "must be > 0"),
        ("depth = 0.3", 'depth = "deep"', "overlap.depth", "finite number"),
        ("depth = 0.3", "depth = 0.3\nspeed = 1", "overlap.speed", "unknown key"),
        ("[0.0, 0.0, -2.0]", "[0.0, 0.0, 0.0]", "overlap.direction", "must be non-zero"),
        ("[0.0, 0.0, -2.0]", "[0.0, -1.0]", "overlap.direction", "list of 3"),
        ("[0.0, 0.0, -2.0]", "[0.0, nan, 1.0]", "overlap.direction[1]", "finite"),
        ('[overlap]\nobject = "upper"\ndirection = [0.0, 0.0, -2.0]\ndepth = 0.3',
         "overlap = 3", "overlap", "must be a table"),
        ('[overlap]\nobject = "upper"\ndirection = [0.0, 0.0, -2.0]\ndepth = 0.3',
         '[[overlap]]\nobject = "upper"\ndirection = [0.0, 0.0, -1.0]\ndepth = 0.3\n'
         '[[overlap]]\nobject = "upper"\ndirection = [0.0, 0.0, 1.0]\ndepth = 0.3',
         "overlap[1].object", "named twice"),
    ],
)  # fmt: skip
def test_bad_overlap_tables_name_the_field(old, new, where, words):
    assert old in SMALL
    message = error_of(SMALL.replace(old, new, 1))
    assert message.startswith(where), message
    assert words in message
    assert "\n" not in message


@pytest.mark.parametrize(
    "name, words",
    [
        ("paper@0x", "paper: overlap factor = 0.0: must be a finite number > 0"),
        ("paper@-1x", "must be a finite number > 0"),
        ("paper@2", "overlap suffix = '@2': must be @<factor>x"),
        ("paper@twox", "overlap suffix = '@twox'"),
        ("papr@2x", "did you mean 'paper'"),
    ],
)
def test_bad_factors_are_refused(name, words):
    with pytest.raises(InputError) as info:
        load_scenario(name)
    assert words in str(info.value)
    assert "\n" not in str(info.value)


def test_a_scenario_without_overlap_cannot_be_scaled():
    text = SMALL.split("[overlap]")[0] + "[[objects]]" + SMALL.split("[[objects]]", 1)[1]
    scenario = parse_scenario(text)
    assert scenario.overlap == ()
    with pytest.raises(InputError, match=r"^small: overlap factor = 2.0: .*no \[overlap\] table"):
        scenario.at_overlap(2)
    assert scenario.at_overlap(1.0) is not None
    with pytest.raises(InputError, match="must be a finite number > 0"):
        parse_scenario(SMALL).at_overlap(math.inf)


# --- rotation -----------------------------------------------------------------------------------


def test_rotation_turns_the_mesh_about_its_origin_before_the_translation():
    text = SMALL.replace('translation = [0.25, 0.1, 1.7]',
                         'rotation = { axis = [0.0, 0.0, 3.0], degrees = 90.0 }\n'
                         'translation = [0.25, 0.1, 1.7]')  # fmt: skip
    turned, plain = parse_scenario(text).bodies()[1], parse_scenario(SMALL).bodies()[1]
    x, y, z = plain.mesh.vertices.T
    # a quarter turn about z is exact: (x, y, z) -> (-y, x, z)
    np.testing.assert_array_equal(turned.mesh.vertices, np.column_stack((-y, x, z)) + 0.0)
    np.testing.assert_array_equal(turned.mesh.faces, plain.mesh.faces)
    np.testing.assert_array_equal(turned.world_vertices, turned.mesh.vertices + (0.25, 0.1, 1.7))
    tilted = parse_scenario(
        SMALL.replace(
            "translation = [0.25, 0.1, 1.7]",
            "rotation = { axis = [1.0, 1.0, 0.0], degrees = 30.0 }",
        )
    )
    vertices = tilted.bodies()[1].mesh.vertices
    np.testing.assert_allclose(
        np.linalg.norm(vertices, axis=1), np.linalg.norm(plain.mesh.vertices, axis=1), atol=1e-12
    )
    assert trimesh.Trimesh(vertices, tilted.bodies()[1].mesh.faces).volume == pytest.approx(8.0)


@pytest.mark.parametrize(
    "rotation, where, words",
    [
        ("rotation = { axis = [0.0, 0.0, 0.0], degrees = 5 }", "objects[1].rotation.axis",
         "must be non-zero"),
        ("rotation = { axis = [0.0, 0.0, 1.0] }", "objects[1].rotation.degrees", "is required"),
        ('rotation = { axis = [0.0, 0.0, 1.0], degrees = "a" }', "objects[1].rotation.degrees",
         "finite number"),
        ("rotation = { axis = [0.0, 0.0, 1.0], degrees = 5, about = 1 }",
         "objects[1].rotation.about", "unknown key"),
        ("rotation = 45", "objects[1].rotation", "must be a table"),
    ],
)  # fmt: skip
def test_bad_rotations_name_the_field(rotation, where, words):
    message = error_of(SMALL.replace("translation = [0.25, 0.1, 1.7]", rotation))
    assert message.startswith(where), message
    assert words in message


# --- the shipped mesh ---------------------------------------------------------------------------


def test_the_nut_is_closed_watertight_and_licensed():
    mesh = trimesh.load(MESHES / "nut.ply", force="mesh", process=False)
    assert (len(mesh.vertices), len(mesh.faces)) == (523, 1046)
    assert mesh_problems(mesh.vertices, mesh.faces) == []
    assert mesh.is_watertight and mesh.is_winding_consistent and mesh.is_volume
    assert mesh.euler_number == 0  # one hole through it
    assert (MESHES / "nut.ply").stat().st_size < 5 * 2**20
    digest = hashlib.sha256((MESHES / "nut.ply").read_bytes()).hexdigest()
    licence = (MESHES / "LICENSE-nut.txt").read_text(encoding="utf-8")
    assert digest in licence  # the licence file names the file it covers
    assert "The MIT License" in licence and "Permission is hereby granted" in licence


def test_the_mesh_files_are_package_data():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    patterns = config["tool"]["setuptools"]["package-data"]["dynnet.scenarios"]
    shipped = [p.relative_to(MESHES.parent).as_posix() for p in MESHES.iterdir()]
    assert shipped
    for name in shipped:
        assert any(fnmatch.fnmatch(name, pattern) for pattern in patterns), name


def test_a_builtin_mesh_is_found_from_any_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    scenario = load_scenario("mesh-into-block")
    assert scenario.path is not None and scenario.path.name == "mesh-into-block.toml"
    assert scenario.objects[1].mesh_file == MESHES.resolve() / "nut.ply"
    nut = scenario.bodies()[1]
    assert len(nut.mesh.vertices) == 523
    # what a replay does with report.json's scenario: the text, resolved against its path
    replayed = parse_scenario(builtin_source("mesh-into-block"), path=scenario.path,
                              base_dir=scenario.path.parent)  # fmt: skip
    np.testing.assert_array_equal(replayed.bodies()[1].world_vertices, nut.world_vertices)
    deeper = load_scenario("mesh-into-block@2x")
    assert deeper.objects[1].mesh_file == scenario.objects[1].mesh_file


def test_a_run_of_a_level_of_a_builtin_with_a_mesh_file_is_replayed(tmp_path, monkeypatch):
    """report.json records the effective text and the built-in's file: a replay (dynnet inspect
    --round, explain) rebuilds the same deeper scene, its mesh found beside the built-in."""
    from dynnet.explain import replay
    from dynnet.files.results import read_results

    out = tmp_path / "out"
    argv = ["run", "mesh-into-block@2x", "--out", str(out), "--no-figures", "--quiet",
            "--max-rounds", "2", "--trace", "none"]  # fmt: skip
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 0
    saved = read_results(out)
    assert saved.report["scenario"]["name"] == "mesh-into-block@2x"
    assert saved.report["scenario"]["path"].endswith("mesh-into-block.toml")
    np.testing.assert_array_equal(
        saved.rest_positions, load_scenario("mesh-into-block@2x").network().rest_positions
    )
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    again = replay(out, 2)
    assert again.rounds == 2
    np.testing.assert_array_equal(again.network.rest_positions, saved.rest_positions)
