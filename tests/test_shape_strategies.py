"""The strategies of dynnet.testing.shapes: closed meshes, rotations and sharp scenes; each test
names its invariant."""

import json
import math

import numpy as np
import pytest
import trimesh
from hypothesis import HealthCheck, Phase, given, seed, settings
from hypothesis import strategies as st
from scipy import stats

from dynnet.errors import InputError
from dynnet.testing import checks
from dynnet.testing.shapes import (
    box,
    closed_meshes,
    cylinder,
    rotation_from_unit_cube,
    rotations,
    sharp_scenes,
)

#: scenes cost about 0.1 s to draw and as much to check: fewer examples than the profile's
SCENES = settings(max_examples=12, suppress_health_check=[HealthCheck.too_slow])


def aspect(mesh: trimesh.Trimesh) -> np.ndarray:
    """Per triangle, longest edge squared over twice the area: 1 for a right isosceles one."""
    t = mesh.triangles
    longest = np.linalg.norm(t - np.roll(t, 1, axis=1), axis=2).max(axis=1)
    return longest**2 / (2.0 * mesh.area_faces)


def nominal_volume(shape) -> float:
    if shape.kind == "box":
        return float(np.prod(shape.dims))
    if shape.kind == "cylinder":
        return math.pi * shape.dims[0] ** 2 * shape.dims[1]
    return 4.0 / 3.0 * math.pi * shape.dims[0] ** 3


def contact_depth(pairs: dict, body: int) -> float:
    """The deepest penetration between ``body`` and the bodies before it, from the checker."""
    return max(v["deepest"] for (a, b), v in pairs.items() if max(a, b) == body)


# ------------------------------------------------------------------------------------------------
# meshes


@given(closed_meshes())
def test_closed_meshes_are_watertight_consistently_wound_outward_and_convex(shape):
    mesh = shape.mesh
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.volume > 0  # outward normals
    assert mesh.is_convex  # sharp_scenes' placement relies on it
    assert len(mesh.vertices) - len(mesh.edges_unique) + len(mesh.faces) == 2  # a sphere
    # an inscribed polyhedron: the box exactly, the round shapes a little less
    assert 0.75 * nominal_volume(shape) <= mesh.volume <= nominal_volume(shape) * (1 + 1e-9)


@given(closed_meshes())
def test_closed_meshes_have_their_dims_centred_at_the_origin_before_their_rotation(shape):
    local = shape.mesh.vertices @ shape.rotation
    if shape.kind == "box":
        np.testing.assert_allclose(local.min(axis=0), -np.array(shape.dims) / 2, rtol=1e-12)
        np.testing.assert_allclose(local.max(axis=0), np.array(shape.dims) / 2, rtol=1e-12)
    elif shape.kind == "cylinder":
        radius, height = shape.dims
        assert np.hypot(local[:, 0], local[:, 1]).max() == pytest.approx(radius, rel=1e-12)
        np.testing.assert_allclose(np.ptp(local[:, 2]), height, rtol=1e-12)
        np.testing.assert_allclose(local[:, 2].min(), -height / 2, rtol=1e-12)
    else:
        np.testing.assert_allclose(np.linalg.norm(local, axis=1), shape.dims[0], rtol=1e-12)


@given(st.data())
def test_closed_meshes_stay_under_max_vertices(data):
    bound = data.draw(st.integers(14, 900), label="max_vertices")
    shape = data.draw(closed_meshes(cells=(3, 40), max_vertices=bound))
    assert shape.n_vertices <= bound


@given(closed_meshes(kinds=("cylinder",), cells=(4, 12)))
def test_cylinder_sides_are_not_slivers(shape):
    """The side triangles (normals at right angles to the axis) stay within 3 of a right
    isosceles triangle's shape; trimesh.creation.cylinder's single band would be ~2 pi r / h."""
    normals = shape.mesh.face_normals @ shape.rotation  # local frame, axis = z
    side = np.abs(normals[:, 2]) < 1e-9
    assert side.any()
    assert aspect(shape.mesh)[side].max() <= 3.0


@given(closed_meshes(kinds=("box", "icosphere")))
def test_boxes_and_icospheres_have_no_narrow_triangles(shape):
    assert aspect(shape.mesh).max() <= 2.5


@given(st.tuples(*[st.floats(0.1, 3.0)] * 3), st.tuples(*[st.integers(1, 6)] * 3))
def test_box_has_the_counted_vertices_and_faces_and_its_volume(extents, counts):
    m = box(extents, counts)
    nx, ny, nz = counts
    assert len(m.vertices) == 2 * (nx * ny + ny * nz + nz * nx) + 2
    assert len(m.faces) == 4 * (nx * ny + ny * nz + nz * nx)
    assert m.is_watertight and m.is_winding_consistent
    assert m.volume == pytest.approx(np.prod(extents), rel=1e-12)


@given(st.integers(3, 24), st.integers(1, 6), st.integers(1, 4))
def test_cylinder_has_the_counted_vertices_and_is_closed(sections, rings, cap_rings):
    m = cylinder(0.5, 1.5, sections, rings, cap_rings)
    assert len(m.vertices) == sections * (2 * cap_rings + rings - 1) + 2
    assert m.is_watertight and m.is_winding_consistent and m.volume > 0
    polygon = 0.5 * sections * 0.25 * math.sin(2 * math.pi / sections)  # the cross-section
    assert m.volume == pytest.approx(polygon * 1.5, rel=1e-12)


# ------------------------------------------------------------------------------------------------
# rotations


@given(rotations())
def test_rotations_are_proper_orthonormal(r):
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-12)


def test_drawn_rotations_turn_about_axes_spanning_space_and_by_many_angles():
    axes, angles = [], []

    @settings(max_examples=40, database=None)
    @given(rotations())
    def collect(r):
        w, v = np.linalg.eig(r)
        axes.append(np.real(v[:, int(np.argmin(np.abs(w - 1)))]))
        angles.append(math.degrees(math.acos(np.clip((np.trace(r) - 1) / 2, -1, 1))))

    collect()
    singular = np.linalg.svd(np.array(axes), compute_uv=False)
    assert singular[-1] > 0.2 * singular[0]  # not all about one axis, nor in one plane
    assert np.ptp(angles) > 90.0


def test_drawn_rotations_are_uniform_on_so3():
    """The rotation angles of 300 drawn rotations follow the Haar density (KS test)."""
    angles = []

    @settings(max_examples=300, database=None)
    @given(rotations())
    def collect(r):
        angles.append(math.acos(np.clip((np.trace(r) - 1) / 2, -1, 1)))

    collect()
    assert len(angles) == 300
    assert stats.kstest(angles, lambda t: (t - np.sin(t)) / np.pi).pvalue > 0.001


def test_the_rotation_map_is_uniform_on_so3():
    """Uniform u in the cube gives Haar rotations: the rotation angle has the density
    (1 - cos t) / pi, i.e. the CDF (t - sin t) / pi, and E[R] = 0."""
    u = np.random.default_rng(7).uniform(size=(4000, 3))
    r = np.array([rotation_from_unit_cube(x) for x in u])
    angle = np.arccos(np.clip((np.trace(r, axis1=1, axis2=2) - 1) / 2, -1, 1))
    assert stats.kstest(angle, lambda t: (t - np.sin(t)) / np.pi).pvalue > 0.01
    assert np.abs(r.mean(axis=0)).max() < 0.05
    # the normalised cube of the older scenes._rotation fails the same test
    q = np.random.default_rng(7).uniform(-1, 1, size=(4000, 4))
    w = np.abs(q[:, 0]) / np.linalg.norm(q, axis=1)
    assert stats.kstest(2 * np.arccos(w), lambda t: (t - np.sin(t)) / np.pi).pvalue < 0.01


# ------------------------------------------------------------------------------------------------
# scenes


@SCENES
@given(sharp_scenes(max_bodies=3))
def test_drawn_depth_is_the_measured_deepest_penetration_within_1_percent(scene):
    result = checks.no_vertex_inside(scene.rest_state())
    length = checks.mean_edge_length(scene.rest_state()["rest_positions"], np.zeros((0, 2)),
                                     scene.rest_state()["faces"])  # fmt: skip
    assert length == pytest.approx(scene.length, rel=1e-12)
    for contact in scene.contacts:
        assert 0.1 <= contact.depth <= 3.0
        measured = contact_depth(result.details["pairs"], contact.body) / scene.length
        assert measured == pytest.approx(contact.depth, rel=0.01), scene.parameters()
    assert result.value == pytest.approx(max(c.depth for c in scene.contacts) * scene.length,
                                         rel=0.01)  # fmt: skip


@SCENES
@given(sharp_scenes(max_bodies=3))
def test_fixed_regions_are_non_empty_pin_each_body_and_keep_1L_from_the_others(scene):
    """Every body has at least 3 non-collinear fixed nodes (it cannot slide or turn away), none
    inside another body nor within 1 L of its surface (exact distance)."""
    state = scene.rest_state()
    x, obj, faces, fobj = (state[k] for k in ("rest_positions", "object_index", "faces",
                                              "face_object"))  # fmt: skip
    fixed = state["status"] == 0
    for b in range(len(scene.bodies)):
        p = x[fixed & (obj == b)]
        assert len(p) >= 3
        assert np.linalg.svd(p - p.mean(axis=0), compute_uv=False)[1] > 0.1 * scene.length
        for other in set(range(len(scene.bodies))) - {b}:
            f = faces[fobj == other]
            assert (checks.winding_numbers(p, x, f) < 0.5).all()
            assert checks.point_mesh_distance(p, x, f)[0].min() >= scene.length


@SCENES
@given(sharp_scenes(max_bodies=3))
def test_each_body_approached_along_the_line_through_the_aimed_vertex_within_the_cone(scene):
    """Its vertex furthest along the approach direction moved on the line through the aimed
    vertex, and the direction is within 60 degrees of that vertex's inward normal."""
    for c in scene.contacts:
        target = scene.bodies[c.aim[0]]
        aim = target.world_vertices[c.aim[1]]
        moved = scene.bodies[c.body].world_vertices
        lead = moved[c.lead]
        assert lead @ c.direction >= (moved @ c.direction).max() - 1e-12 * np.abs(moved).max()
        offset = lead - aim
        assert np.linalg.norm(np.cross(offset, c.direction)) <= 1e-9 * (1 + np.abs(lead).max())
        normal = target.mesh.vertex_normals[c.aim[1]]
        assert -normal @ c.direction >= math.cos(math.radians(60.0)) - 1e-9


@settings(max_examples=10, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_scenes_stay_under_max_nodes_and_build_a_network(data):
    bound = data.draw(st.integers(300, 1500), label="max_nodes")
    interior = data.draw(st.booleans(), label="interior")
    scene = data.draw(sharp_scenes(max_bodies=3, max_nodes=bound, interior=interior))
    assert scene.n_nodes <= bound
    net = scene.network()
    assert net.n_nodes == scene.n_nodes
    assert int((net.status == 0).sum()) == sum(int(np.sum(b.fixed)) for b in scene.bodies)
    assert scene.edge_rule == ("tetrahedra" if interior else "faces")
    for body in scene.bodies:
        assert body.material.h == 0.0 and 0.5 <= body.material.k <= 5.0
        if interior:
            assert body.n_interior > 0
            w = checks.winding_numbers(body.interior, body.world_vertices, body.mesh.faces)
            assert (w > 0.5).all()


def _draw_scenes(seed_value: int, n: int = 3) -> list:
    scenes = []

    @seed(seed_value)
    @settings(max_examples=n, database=None, derandomize=False, phases=[Phase.generate],
              suppress_health_check=[HealthCheck.too_slow])  # fmt: skip
    @given(sharp_scenes())
    def collect(scene):
        scenes.append(scene)

    collect()
    return scenes


def _fingerprint(scene) -> tuple:
    state = scene.rest_state()
    return (
        state["rest_positions"].tobytes(),
        state["status"].tobytes(),
        tuple(c.depth for c in scene.contacts),
        tuple(b.material.k for b in scene.bodies),
    )


def test_scenes_are_deterministic_for_a_hypothesis_seed():
    first, again, other = _draw_scenes(12), _draw_scenes(12), _draw_scenes(13)
    assert [_fingerprint(s) for s in first] == [_fingerprint(s) for s in again]
    assert [_fingerprint(s) for s in first] != [_fingerprint(s) for s in other]


@SCENES
@given(sharp_scenes())
def test_a_scene_describes_its_drawn_parameters(scene):
    params = json.loads(json.dumps(scene.parameters()))
    assert [b["kind"] for b in params["bodies"]] == [s.kind for s in scene.shapes]
    assert params["contacts"][0]["depth_L"] == scene.contacts[0].depth
    text = repr(scene)
    assert all(s.kind in text for s in scene.shapes) and f"{scene.contacts[0].depth:.4g} L" in text


@pytest.mark.parametrize(
    ("strategy", "name"),
    [
        (closed_meshes(kinds=("torus",)), "kinds"),
        (closed_meshes(max_vertices=10), "max_vertices"),
        (sharp_scenes(max_bodies=4), "max_bodies"),
        (sharp_scenes(cone=90.0), "cone"),
        (sharp_scenes(max_nodes=20), "max_nodes"),
    ],
)
def test_bad_arguments_raise_an_input_error_naming_them(strategy, name):
    @settings(max_examples=1, database=None)
    @given(strategy)
    def draw_one(_):
        pass

    with pytest.raises(InputError, match=name):
        draw_one()
