"""Deep overlaps (issue 10): far-side rows take the exit of the ray along the vertex's own inward
normal (dynnet/collision/deep.py), and the direct solver's free bodies (the proximal term)."""

import numpy as np
import pytest

import dynnet
from dynnet import DynamicNetwork, Material
from dynnet.collision import deep
from dynnet.collision.surface.detector import SurfacePointDetector
from dynnet.errors import InputError
from dynnet.meshes import Body, subdivided_box, uv_sphere
from dynnet.solve.direct import solve_equilibrium
from dynnet.testing import scenes


def deep_spheres(centre: float = 0.8) -> DynamicNetwork:
    """A sphere (r 0.667) pressed past its own centre into a unit sphere: the unit sphere's pole
    (1, 0, 0) lies 0.2 from the small sphere's centre, 0.47 from its far side and 0.87 from the
    side it came in through. Each held on its far half."""
    return DynamicNetwork.from_meshes([
        Body("large", uv_sphere(1.0, 16, 9), Material(1.0), fixed="x <= 0.0"),
        Body("small", uv_sphere(0.667, 12, 7), Material(1.0), fixed=f"x >= {centre - 0.02}",
             translation=(centre, 0.0, 0.0)),
    ])  # fmt: skip


def test_the_first_exit_of_a_ray_from_inside_a_box_is_the_face_it_points_at():
    box = subdivided_box(2.0, 3)
    faces, positions = np.asarray(box.faces), np.asarray(box.vertices, dtype=float)
    origins = np.array([[0.1, 0.2, 0.3]] * 3 + [[0.0, 0.0, 0.0]])
    directions = np.array([[1.0, 0, 0], [0, -1.0, 0], [0, 0, 1.0], [1.0, 1.0, 1.0]])
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    face, bary, t = deep.first_exits(origins, directions, positions, faces)
    np.testing.assert_allclose(t, [0.9, 1.2, 0.7, np.sqrt(3.0)], atol=1e-12)
    assert (face >= 0).all()
    hit = np.einsum("rk,rkx->rx", bary, positions[faces[face]])
    np.testing.assert_allclose(hit, origins + t[:, None] * directions, atol=1e-12)
    # the last ray leaves through the box's corner (1, 1, 1), a vertex of the mesh
    np.testing.assert_allclose(hit[3], [1.0, 1.0, 1.0], atol=1e-12)


def test_a_ray_skips_the_triangles_at_its_own_vertex_and_misses_nothing_else():
    box = subdivided_box(2.0, 2)
    faces, positions = np.asarray(box.faces), np.asarray(box.vertices, dtype=float)
    top = int(np.flatnonzero(np.all(np.isclose(positions, [0.0, 0.0, 1.0]), axis=1))[0])
    down = np.array([[0.0, 0.0, -1.0]])
    face, _, t = deep.first_exits(positions[[top]], down, positions, faces, np.array([top]))
    assert face[0] >= 0 and not np.isin(top, faces[face[0]]) and t[0] == pytest.approx(2.0)


def test_a_vertex_pressed_past_the_other_bodys_centre_corresponds_to_the_side_it_came_in():
    net = deep_spheres()
    P, topology = net.rest_positions, net.topology
    pole = int(np.argmax(np.where(net.object_index == 0, P[:, 0], -np.inf)))
    assert np.allclose(P[pole], [1.0, 0.0, 0.0])
    band = 0.1 * net.mean_edge_length()
    closest = SurfacePointDetector(band=band)(P, topology)
    ray = SurfacePointDetector(band=band, deep="ray")(P, topology)
    r = int(np.searchsorted(closest.vertices, pole))
    assert closest.vertices[r] == ray.vertices[r] == pole
    # its closest point is on the small sphere's far side, pushing it on through (+x)
    assert closest.normals[r, 0] > 0.9 and -0.5 < closest.gaps[r] < -0.4
    # the ray's exit is the side it came in through: pushed back (-x), 0.87 deep
    assert ray.normals[r, 0] < -0.9 and ray.gaps[r] == pytest.approx(-0.867, abs=0.02)
    assert net.object_index[ray.targets[3 * r : 3 * r + 3]].tolist() == [1, 1, 1]
    # every row it changed was a far-side row; the others are the closest points, unchanged
    changed = np.flatnonzero(ray.faces != closest.faces)
    assert changed.size and (closest.gaps[changed] < 0).all() and (ray.gaps[changed] < 0).all()
    same = np.setdiff1d(np.arange(len(closest)), changed)
    np.testing.assert_array_equal(ray.normals[same], closest.normals[same])
    np.testing.assert_array_equal(ray.gaps[same], closest.gaps[same])


def test_the_fast_detector_and_its_reference_redirect_the_same_rows():
    net = deep_spheres()
    detector = SurfacePointDetector(band=0.5, deep="ray")
    fast = detector(net.rest_positions, net.topology)
    slow = detector.reference(net.rest_positions, net.topology)
    np.testing.assert_array_equal(fast.vertices, slow.vertices)
    np.testing.assert_array_equal(fast.faces, slow.faces)
    np.testing.assert_allclose(fast.gaps, slow.gaps, atol=1e-9)


@pytest.mark.parametrize("bodies", [scenes.two_boxes(), scenes.sphere_into_box(),
                                    scenes.three_objects()])  # fmt: skip
def test_shallow_contacts_are_not_redirected(bodies):
    """Within a shallow overlap every row's direction opposes its vertex's own normal: the rule
    changes nothing (the built-in scenarios at 1x are the same to the last bit)."""
    net = DynamicNetwork.from_meshes(bodies)
    P, topology = net.rest_positions, net.topology
    closest = SurfacePointDetector(band=0.3)(P, topology)
    ray = SurfacePointDetector(band=0.3, deep="ray")(P, topology)
    assert len(closest)
    for name in ("vertices", "targets", "weights", "faces", "normals", "gaps"):
        np.testing.assert_array_equal(getattr(ray, name), getattr(closest, name))


def test_a_row_on_the_back_of_a_body_keeps_its_closest_point():
    """A sphere pressed past its equator into a box: the vertices of its upper half inside the
    box face up like the box's top face (suspects), but their inward ray leaves the sphere
    before the box: the top face is the surface they came in through, they keep it."""
    net = DynamicNetwork.from_meshes([
        Body("box", subdivided_box(2.0, 6), Material(1.0), fixed="z <= -0.5"),
        Body("ball", uv_sphere(0.5, 16, 9), Material(1.0), fixed="z >= 0.9",
             translation=(0.0, 0.0, 0.6)),
    ])  # fmt: skip
    P, topology = net.rest_positions, net.topology
    closest = SurfacePointDetector(band=0.05)(P, topology)
    ray = SurfacePointDetector(band=0.05, deep="ray")(P, topology)
    ball = net.object_index[closest.vertices] == 1
    upper = ball & (P[closest.vertices, 2] > 0.6 + 1e-9) & (closest.gaps < 0)
    assert upper.sum() >= 8 and (closest.normals[upper, 2] > 0.99).all()
    np.testing.assert_array_equal(ray.faces[upper], closest.faces[upper])


def test_options_deep_is_the_converging_default_and_needs_surface_points():
    assert dynnet.solve.modes.resolve("converging")["deep"] == "ray"
    assert dynnet.solve.modes.resolve("paper")["deep"] == "closest"
    with pytest.raises(InputError, match="options.deep = 'ray' needs options.correspondence"):
        dynnet.solve.modes.resolve("paper", {"deep": "ray"})
    with pytest.raises(InputError, match="deep"):
        SurfacePointDetector(deep="radial")


def test_the_direct_solver_tears_through_on_the_closest_points_and_not_on_the_ray():
    torn = solve_equilibrium(deep_spheres(), options={"deep": "closest"}, max_iterations=200)
    assert torn.status != "converged" and not torn.certificate.passed
    done = solve_equilibrium(deep_spheres(), options={"deep": "ray"}, max_iterations=200)
    assert done.status == "converged" and done.certificate.passed


# --- free bodies in the direct solver -------------------------------------------------------------


def test_a_body_held_only_by_contacts_is_solved_directly_and_certified():
    """The ball of scenes.three_objects freed of its fixed nodes, squeezed between the slab and
    a box pressed on it from above: no fixed node, a singular stiffness, a proximal term."""
    slab, sphere, _ = scenes.three_objects()
    lid = Body("lid", subdivided_box(1.0, 4), Material(1.0), fixed="z >= 1.3",
               translation=(-0.6, 0.0, sphere.translation[2] + 0.4 + 0.5 - 0.1))  # fmt: skip
    free = Body(sphere.name, sphere.mesh, sphere.material, fixed="none",
                translation=sphere.translation)  # fmt: skip
    net = DynamicNetwork.from_meshes([slab, free, lid])
    assert dynnet.solve.direct.loose_nodes(net).sum() == free.n_nodes
    result = solve_equilibrium(net, max_iterations=200)
    assert result.status == "converged" and result.certificate.passed
    # the true forces balance (the proximal term is 0 at the fixed point)
    assert result.certificate["free_node_force"].value <= result.eps2


def test_a_loose_body_that_touches_nothing_is_refused_by_the_direct_solver():
    net = DynamicNetwork.from_meshes([
        Body("ground", subdivided_box(1.0, 2), Material(1.0), fixed="z <= -0.4"),
        Body("floating", subdivided_box(1.0, 2), Material(1.0), translation=(0, 0, 3)),
    ])  # fmt: skip
    with pytest.raises(InputError, match="'floating'.*touches no other object"):
        solve_equilibrium(net)


def test_a_free_body_wholly_inside_another_is_refused_by_both_engines():
    net = DynamicNetwork.from_meshes([
        Body("big", subdivided_box(4.0, 4), Material(1.0), fixed="z <= -1.9"),
        Body("small", uv_sphere(0.5, 8, 6), Material(1.0)),
    ])  # fmt: skip
    for engine in ("vectorized", "direct"):
        with pytest.raises(InputError, match="'small' lies wholly inside object 'big'"):
            dynnet.run(net, engine=engine)
