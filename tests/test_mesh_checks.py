"""Damaged meshes are detected, explained and (on request) repaired: dynnet.mesh_checks, the
scenario loader's ``repair=True`` and ``dynnet run --repair`` (issue 6)."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest
import trimesh

from dynnet.cli import main
from dynnet.errors import DynnetError, MeshError
from dynnet.mesh_checks import mesh_problems, repair_mesh, require_sound_mesh
from dynnet.meshes import subdivided_box, uv_sphere
from dynnet.scenarios import load_scenario

SPHERE = uv_sphere(1.0, 8, 5)
V, F = np.asarray(SPHERE.vertices), np.asarray(SPHERE.faces)


def _flip(rows):
    f = F.copy()
    f[rows] = f[rows][:, ::-1]
    return f


def _unmerged():
    """Every face with its own three vertices, as STL files store them."""
    return V[F.reshape(-1)], np.arange(3 * len(F)).reshape(-1, 3)


#: name -> (vertices, faces, the kinds mesh_problems reports, what repair_mesh changes)
DAMAGE = {
    "one face deleted": (V, F[1:], ["open"], {"faces_added_to_fill_holes": 1}),
    "five faces deleted": (V, np.delete(F, [3, 20, 40, 50, 60], 0), ["open"],
                           {"faces_added_to_fill_holes": 5}),
    "three faces flipped": (V, _flip([1, 7, 30]), ["inconsistent-winding"], {"faces_rewound": 3}),
    "inverted": (V, F[:, ::-1], ["inverted"], {"surface_inverted_outward": 1}),
    "NaN vertex": (np.vstack(([[np.nan] * 3], V[1:])), F, ["non-finite"],
                   {"faces_with_non_finite_vertices_removed": 8,
                    "unreferenced_vertices_removed": 1, "faces_added_to_fill_holes": 6}),
    "duplicated vertices": (*_unmerged(), ["open"], {"vertices_merged": 198}),
    "repeated-vertex faces": (V, np.vstack((F, [[0, 0, 1], [1, 2, 2]])), ["degenerate-faces"],
                              {"degenerate_faces_removed": 2}),
    "zero-area face": (np.vstack((V, (V[1] + V[2]) / 2)), np.vstack((F, [[1, 2, len(V)]])),
                       ["degenerate-faces", "open", "non-manifold", "inconsistent-winding"],
                       {"degenerate_faces_removed": 1}),
    "duplicated face": (V, np.vstack((F, F[:1])), ["non-manifold", "inconsistent-winding"],
                        {"duplicate_faces_removed": 1}),
}  # fmt: skip


def test_sound_meshes_have_no_problems():
    for mesh in (SPHERE, subdivided_box(2.0, 3), uv_sphere(45.0, 32, 32)):
        assert mesh_problems(mesh.vertices, mesh.faces) == []


@pytest.mark.parametrize("name", DAMAGE)
def test_each_damage_is_detected_and_repaired(name):
    vertices, faces, kinds, changes = DAMAGE[name]
    assert [p.kind for p in mesh_problems(vertices, faces)] == kinds
    repaired, done = repair_mesh(trimesh.Trimesh(vertices, faces, process=False))
    assert done == changes
    assert mesh_problems(repaired.vertices, repaired.faces) == []
    assert repaired.is_watertight and repaired.volume > 0
    lost = 1 if name == "NaN vertex" else 0  # the NaN vertex goes; every other one stays
    assert len(repaired.vertices) == len(V) - lost


def test_open_surfaces_are_fine_where_no_closed_surface_is_needed():
    assert mesh_problems(V, F[1:], closed=False) == []
    assert [p.kind for p in mesh_problems(V, np.vstack((F[1:], [[0, 0, 1]])), closed=False)] == [
        "degenerate-faces"
    ]


def test_unusable_arrays_are_problems_not_crashes():
    assert [p.kind for p in mesh_problems([[0, 0]], [[0, 0, 0]])] == ["shape"]
    assert [p.kind for p in mesh_problems(V, [[0.5, 1, 2]])] == ["shape"]
    assert [p.kind for p in mesh_problems(V, np.zeros((0, 3), int))] == ["no-faces"]
    (bad,) = mesh_problems(V, [[0, 1, 999]])
    assert bad.kind == "bad-index" and "e.g. face 0: [0, 1, 999]" in bad.detail
    assert [p.kind for p in mesh_problems([["a", "b", "c"]], [[0, 0, 0]])] == ["shape"]


def test_the_message_says_what_is_wrong_and_how_to_fix_it():
    with pytest.raises(MeshError) as caught:
        require_sound_mesh(*_unmerged(), "objects[0].mesh.path", "ball.stl")
    message = str(caught.value)
    assert message.startswith(
        "objects[0].mesh.path = 'ball.stl': damaged mesh (240 vertices, "
        "80 faces): not closed: 240 boundary edges"
    )
    assert "198 vertices duplicate others" in message and "--repair (dynnet run)" in message


def test_what_repair_cannot_fix_is_still_refused():
    """Two boxes glued along a face: the edges around it join four faces (non-manifold), which
    none of trimesh's repairs changes, so the mesh is still refused after repair_mesh."""
    box = subdivided_box(2.0, 1)
    shifted = box.vertices + [2.0, 0.0, 0.0]
    vertices = np.vstack((box.vertices, shifted))
    glued = trimesh.Trimesh(vertices, np.vstack((box.faces, box.faces + 8)), process=True)
    assert "non-manifold" in [p.kind for p in mesh_problems(glued.vertices, glued.faces)]
    repaired, _ = repair_mesh(glued)
    assert "non-manifold" in [p.kind for p in mesh_problems(repaired.vertices, repaired.faces)]


@pytest.mark.parametrize("name", DAMAGE)
def test_scenario_refuses_a_damaged_file_and_repairs_it_on_request(ball_file_scenario, name):
    vertices, faces, kinds, changes = DAMAGE[name]
    path = ball_file_scenario(vertices, faces)
    with pytest.raises(MeshError, match=r"objects\[0\].mesh.path = 'ball.obj': damaged mesh"):
        load_scenario(path).network()
    scenario = load_scenario(path, repair=True)
    network = scenario.network()
    assert scenario.mesh_repairs() == {"ball": changes}
    assert network.n_nodes == len(V) - (name == "NaN vertex") + 56


def test_repair_leaves_primitives_and_sound_files_alone(ball_file_scenario):
    scenario = load_scenario(ball_file_scenario(V, F), repair=True)
    assert scenario.mesh_repairs() == {"ball": {}}
    assert np.allclose(scenario.bodies()[0].mesh.vertices, V)
    assert load_scenario("paper", repair=True).mesh_repairs() == {}


def test_cli_repair_prints_what_changed_and_report_records_it(tmp_path, ball_file_scenario):
    argv = ["run", str(ball_file_scenario(V, F[:, ::-1])), "--out", str(tmp_path / "o"),
            "--no-figures", "--max-rounds", "3"]  # fmt: skip
    out, err = io.StringIO(), io.StringIO()
    assert main(argv, stdout=out, stderr=err) == 2
    assert "inverted: the enclosed volume is" in err.getvalue() and "--repair" in err.getvalue()
    out, err = io.StringIO(), io.StringIO()
    assert main([*argv, "--repair"], stdout=out, stderr=err) == 0, err.getvalue()
    assert out.getvalue().splitlines()[0] == (
        "repaired the mesh of ball: surface inverted outward: 1"
    )
    report = json.loads((tmp_path / "o" / "report.json").read_text())
    assert report["mesh_repairs"] == {"ball": {"surface_inverted_outward": 1}}


def test_inverted_network_surfaces_are_refused_for_every_detector():
    """An inward-facing closed surface would never be found penetrated: refused when the network
    is built, whichever detector would run on it."""
    from dynnet import DynamicNetwork, Material
    from dynnet.meshes import Body

    inverted = trimesh.Trimesh(V, F[:, ::-1], process=False)
    with pytest.raises(
        DynnetError,
        match=r"faces of object 'ball': the closed surface encloses "
        r"a volume of -\d.* < 0, so its normals point inward",
    ):
        DynamicNetwork.from_meshes(
            [
                Body("ball", inverted, Material(1.0)),
                Body("box", subdivided_box(2.0, 1), Material(1.0)),
            ]
        )
