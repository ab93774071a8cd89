"""SurfacePointDetector: the fast path equals the reference, and the detector's semantics.

The fast path (certified neighbour lists, carried inside statuses) must give the rows of the plain
reference (every vertex against every triangle) on random deformed scenes, over sequences of calls
with ``previous`` the last answer. The semantics are checked against independent oracles from
:mod:`dynnet.testing.checks` (exact winding numbers, brute-force point-mesh distances).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from dynnet.collision import geometry
from dynnet.collision.base import Correspondences, Topology
from dynnet.collision.surface.detector import SurfacePointDetector
from dynnet.meshes import subdivided_box, uv_sphere
from dynnet.testing.checks.geometry import point_mesh_distance, winding_numbers

# --- scenes -------------------------------------------------------------------------------------


def scene(meshes, interior=()):
    """Positions and topology of ``[(vertices, faces), ...]``, then interior points (surface off).

    ``interior``: ``[(object, points), ...]``, appended after every surface vertex so that the
    surface vertices keep their ids.
    """
    positions, objects, faces, face_object = [], [], [], []
    start = 0
    for i, (vertices, tri) in enumerate(meshes):
        positions.append(np.asarray(vertices, dtype=float))
        objects.append(np.full(len(vertices), i))
        faces.append(np.asarray(tri) + start)
        face_object.append(np.full(len(tri), i))
        start += len(vertices)
    n_surface = start
    for i, points in interior:
        positions.append(np.asarray(points, dtype=float))
        objects.append(np.full(len(points), i))
    x = np.vstack(positions)
    surface = np.arange(len(x)) < n_surface
    topology = Topology(np.concatenate(objects), np.vstack(faces), np.concatenate(face_object),
                        surface)  # fmt: skip
    return x, topology


def _rotation(rng) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q *= np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def random_mesh(rng, kind: str, size: float):
    """A box or a UV sphere of about ``size``, rotated, its vertices perturbed a little."""
    if kind == "box":
        mesh = subdivided_box(size, int(rng.integers(1, 4)))
    else:
        mesh = uv_sphere(size / 2, int(rng.integers(6, 13)), int(rng.integers(4, 9)))
    vertices = np.array(mesh.vertices) @ _rotation(rng).T
    vertices += rng.normal(scale=0.01 * size, size=vertices.shape)
    return vertices, np.array(mesh.faces)


def random_scene(seed: int, n_objects: int = 2):
    """Overlapping random meshes: each next one placed at a random direction from the first."""
    rng = np.random.default_rng(seed)
    meshes = []
    for i in range(n_objects):
        size = rng.uniform(0.6, 1.4)
        vertices, faces = random_mesh(rng, str(rng.choice(["box", "sphere"])), size)
        if i:
            direction = rng.normal(size=3)
            vertices += direction / np.linalg.norm(direction) * rng.uniform(0.2, 0.9)
        meshes.append((vertices, faces))
    return rng, meshes


def assert_same(found: Correspondences, expected: Correspondences):
    np.testing.assert_array_equal(found.vertices, expected.vertices)
    np.testing.assert_array_equal(found.faces, expected.faces)
    np.testing.assert_array_equal(found.targets, expected.targets)
    for name in ("weights", "normals", "gaps"):
        np.testing.assert_allclose(getattr(found, name), getattr(expected, name), rtol=0,
                                   atol=1e-9, err_msg=name)  # fmt: skip


def run_both(x, topology, steps, band, hysteresis, **kwargs):
    """Call a fast and a reference detector along ``steps`` (displacements), comparing each."""
    fast = SurfacePointDetector(band, hysteresis, **kwargs)
    reference = SurfacePointDetector(
        band, hysteresis, fast=False, **{k: v for k, v in kwargs.items() if k != "skin"}
    )
    previous = None
    answers = []
    for step in steps:
        x = x + step
        found = fast(x, topology, previous)
        assert_same(found, reference(x, topology, previous))
        found.validate(topology)
        previous = found
        answers.append(found)
    return fast, answers


def walk(rng, shape, calls, scale):
    """Per call, a small random move of every node, and now and then a big one."""
    steps = []
    for _ in range(calls):
        big = rng.random() < 0.25
        steps.append(rng.normal(scale=scale * (30.0 if big else 1.0), size=shape))
    return steps


# --- the fast path equals the reference ---------------------------------------------------------


@given(seed=st.integers(0, 2**32 - 1), band=st.sampled_from([0.0, 0.03, 0.15]),
       hysteresis=st.sampled_from([0.0, 0.02, 0.2]),
       normals=st.sampled_from(["smooth", "feature"]))  # fmt: skip
def test_fast_equals_reference_on_random_deformed_scenes(seed, band, hysteresis, normals):
    rng, meshes = random_scene(seed)
    x, topology = scene(meshes)
    steps = [np.zeros_like(x)] + walk(rng, x.shape, 4, 0.004)
    fast, answers = run_both(x, topology, steps, band, hysteresis, normals=normals)
    assert fast.builds >= 1


@settings(max_examples=10)
@given(seed=st.integers(0, 2**32 - 1))
def test_fast_equals_reference_with_three_objects_and_interior_points(seed):
    rng, meshes = random_scene(seed, n_objects=3)
    centre = meshes[0][0].mean(axis=0)
    interior = [(0, centre + rng.normal(scale=0.05, size=(5, 3)))]
    x, topology = scene(meshes, interior)
    run_both(x, topology, [np.zeros_like(x)] + walk(rng, x.shape, 3, 0.004), 0.1, 0.05)


@settings(max_examples=25)
@given(seed=st.integers(0, 2**32 - 1))
@example(seed=32)  # a distance exactly the band (the kernels must agree to the last bit)
@example(seed=155)  # vertices exactly on the other surface: the inside test's batch matters
@example(seed=189)
def test_fast_equals_reference_on_exact_grids(seed):
    """Boxes and spheres on a grid of 1/8, moved on a grid of 1/64: vertices exactly on the other
    surface, distances exactly equal to the band, many tied triangles."""
    rng = np.random.default_rng(seed)
    meshes = []
    for i in range(2):
        if rng.random() < 0.7:
            mesh = subdivided_box(1.0, int(rng.integers(1, 5)))
        else:
            mesh = uv_sphere(0.5, 8, 6)
        vertices = np.array(mesh.vertices) + (rng.integers(-6, 7, size=3) / 8.0 if i else 0)
        meshes.append((vertices, np.array(mesh.faces)))
    x, topology = scene(meshes)
    band = float(rng.choice([0.0, 0.125, 0.25]))
    hysteresis = float(rng.choice([0.0, 0.125]))
    steps = [np.zeros_like(x)] + [rng.integers(-2, 3, size=x.shape) / 64.0 for _ in range(3)]
    run_both(x, topology, steps, band, hysteresis)


@pytest.mark.parametrize("backend", ["numpy", "igl", "crossings"])
def test_fast_equals_reference_with_other_inside_backends(backend):
    if backend not in geometry.available_backends():
        pytest.skip(f"{backend} not installed")
    rng, meshes = random_scene(7)
    x, topology = scene(meshes)
    run_both(x, topology, [np.zeros_like(x)] + walk(rng, x.shape, 3, 0.004), 0.1, 0.05,
             backend=backend)  # fmt: skip


def test_fast_equals_reference_on_an_open_mesh():
    """An open mesh: no crossings backend, no carried inside status (tested every call)."""
    rng, meshes = random_scene(11)
    (v0, f0), (v1, f1) = meshes
    x, topology = scene([(v0, f0[2:]), (v1, f1)])
    fast, _ = run_both(x, topology, [np.zeros_like(x)] + walk(rng, x.shape, 3, 0.004), 0.1,
                       0.05)  # fmt: skip
    assert not fast._static.bodies[0].carry and fast._static.bodies[1].carry


@pytest.mark.parametrize("skin", [1e-3, 0.05, 1.0])
def test_fast_equals_reference_whatever_the_skin(skin):
    rng, meshes = random_scene(3)
    x, topology = scene(meshes)
    fast, _ = run_both(x, topology, [np.zeros_like(x)] + walk(rng, x.shape, 4, 0.004), 0.1, 0.05,
                       skin=skin)  # fmt: skip
    assert fast.builds >= (4 if skin == 1e-3 else 1)


def test_small_moves_reuse_the_lists_and_big_ones_rebuild_them():
    rng, meshes = random_scene(5)
    x, topology = scene(meshes)
    steps = [np.zeros_like(x)] + [rng.normal(scale=1e-4, size=x.shape) for _ in range(3)]
    fast, _ = run_both(x, topology, steps, 0.1, 0.05)
    assert fast.builds == 1
    fast_more, _ = run_both(x, topology, steps + [rng.normal(scale=0.2, size=x.shape)], 0.1, 0.05)
    assert fast_more.builds == 2


def test_one_detector_on_two_topologies_in_turn():
    _, first = random_scene(21)
    _, second = random_scene(22)
    scenes = [scene(first), scene(second)]
    fast = SurfacePointDetector(0.1, 0.0)
    reference = SurfacePointDetector(0.1, 0.0, fast=False)
    for x, topology in scenes + scenes:
        assert_same(fast(x, topology), reference(x, topology))


def test_paper_scene_fast_equals_reference():
    """The scene of section 3 at rest (15.3 deep), moved a little, then a lot."""
    from dynnet.meshes import assemble, paper_scene

    a = assemble(paper_scene(interior=False, edge_rule="faces"))
    topology = Topology(a.object_index, a.faces, a.face_object, a.surface)
    rng = np.random.default_rng(0)
    x = np.array(a.rest_positions)
    steps = [np.zeros_like(x), rng.normal(scale=0.01, size=x.shape),
             rng.normal(scale=0.5, size=x.shape)]  # fmt: skip
    fast, answers = run_both(x, topology, steps, 0.75, 0.19)
    assert len(answers[0]) > 300 and fast.builds == 2


# --- the reference ------------------------------------------------------------------------------


def test_reference_distances_equal_the_brute_force_oracle():
    _, meshes = random_scene(2)
    x, topology = scene(meshes)
    found = SurfacePointDetector(0.2, fast=False)(x, topology)
    targets, weights = found.padded()
    points = np.einsum("rk,rkx->rx", weights, x[targets])
    b = topology.object_index[targets[:, 0]]
    for other in (0, 1):
        rows = b == other
        faces = topology.object_faces(other)
        d, _, _ = point_mesh_distance(x[found.vertices[rows]], x, faces)
        np.testing.assert_allclose(np.linalg.norm(x[found.vertices[rows]] - points[rows], axis=1),
                                   d, rtol=0, atol=1e-9)  # fmt: skip
        # the gap is the normal part of that distance (all of it off the triangle's edges)
        assert np.all(np.abs(found.gaps[rows]) <= d + 1e-12)


def test_ties_go_to_the_smallest_face_index():
    """A vertex right above a grid vertex of a flat face: six triangles are equally close."""
    box = subdivided_box(2.0, 2)  # the top face's centre (0, 0, 1) is a vertex of six triangles
    point = np.array([[0.0, 0.0, 0.9]])
    x, topology = scene([(box.vertices, box.faces), (point, np.zeros((0, 3), dtype=np.int64))])
    d, _, _ = point_mesh_distance(point, box.vertices, box.faces)
    tied = np.flatnonzero(
        [point_mesh_distance(point, box.vertices, box.faces[[f]])[0][0] < d[0] + 1e-12
         for f in range(len(box.faces))]
    )  # fmt: skip
    assert len(tied) >= 2
    for fast in (True, False):
        found = SurfacePointDetector(0.0, fast=fast)(x, topology)
        assert found.vertices.tolist() == [len(box.vertices)]
        assert found.faces.tolist() == [tied.min()]


# --- semantics ----------------------------------------------------------------------------------


def _inside_other(x, topology, vertices):
    """For each vertex, whether it is inside some other object (exact winding numbers)."""
    inside = np.zeros(len(vertices), dtype=bool)
    for other in range(topology.n_objects):
        mine = topology.object_index[vertices] != other
        w = winding_numbers(x[vertices], x, topology.object_faces(other))
        inside |= mine & (w > 0.5)
    return inside


def _distance_other(x, topology, vertices):
    """For each vertex, its distance to the nearest other object's surface."""
    best = np.full(len(vertices), np.inf)
    for other in range(topology.n_objects):
        mine = topology.object_index[vertices] != other
        d, _, _ = point_mesh_distance(x[vertices], x, topology.object_faces(other))
        best = np.where(mine, np.minimum(best, d), best)
    return best


@pytest.mark.parametrize("fast", [True, False])
@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_band_zero_gives_exactly_the_inside_vertices(seed, fast):
    _, meshes = random_scene(seed)
    x, topology = scene(meshes)
    surface = np.flatnonzero(topology.surface)
    inside = surface[_inside_other(x, topology, surface)]
    found = SurfacePointDetector(0.0, fast=fast)(x, topology)
    assert len(inside) > 0
    np.testing.assert_array_equal(found.vertices, inside)


@pytest.mark.parametrize("fast", [True, False])
@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_band_adds_the_outside_vertices_within_it(seed, fast):
    _, meshes = random_scene(seed)
    x, topology = scene(meshes)
    surface = np.flatnonzero(topology.surface)
    inside = _inside_other(x, topology, surface)
    distance = _distance_other(x, topology, surface)
    band = 0.1
    expected = surface[inside | (distance < band)]
    found = SurfacePointDetector(band, fast=fast)(x, topology)
    assert np.any(~inside & (distance < band))  # the band adds some
    np.testing.assert_array_equal(found.vertices, expected)


@pytest.mark.parametrize("fast", [True, False])
def test_gaps_are_negative_exactly_for_the_inside_vertices(fast):
    for seed in range(4):
        _, meshes = random_scene(seed)
        x, topology = scene(meshes)
        found = SurfacePointDetector(0.15, fast=fast)(x, topology)
        inside = _inside_other(x, topology, found.vertices)
        assert inside.any() and (~inside).any()
        np.testing.assert_array_equal(found.gaps < 0, inside)


@pytest.mark.parametrize("normals", ["smooth", "feature"])
@pytest.mark.parametrize("fast", [True, False])
def test_normals_are_unit_and_outward_and_the_gaps_signed_distances(fast, normals):
    features = set()
    for seed in range(4):
        _, meshes = random_scene(seed)
        x, topology = scene(meshes)
        found = SurfacePointDetector(0.15, fast=fast, normals=normals)(x, topology)
        np.testing.assert_allclose(np.linalg.norm(found.normals, axis=1), 1.0, atol=1e-12)
        # the meshes are (nearly) convex: outward = away from the body's centre
        corners = x[topology.faces[found.faces]]
        body = topology.face_object[found.faces]
        centres = np.array([x[topology.object_index == b].mean(axis=0) for b in body])
        away = np.einsum("ij,ij->i", found.normals, corners.mean(axis=1) - centres)
        assert np.all(away > 0)
        # g = n . (x - c), negative exactly inside (test below), at most the distance
        targets, weights = found.padded()
        offset = x[found.vertices] - np.einsum("rk,rkx->rx", weights, x[targets])
        distance = np.linalg.norm(offset, axis=1)
        np.testing.assert_allclose(np.einsum("ij,ij->i", found.normals, offset), found.gaps,
                                   rtol=0, atol=1e-12)  # fmt: skip
        assert np.all(np.abs(found.gaps) <= distance + 1e-12)
        interior = np.all(found.weights.reshape(-1, 3) > 1e-9, axis=1)
        features |= set(interior.tolist())
        if normals == "feature":
            # n = sign (x - c) / |x - c|: the gradient of the signed distance
            np.testing.assert_allclose(np.abs(found.gaps), distance, rtol=0, atol=1e-12)
            # where the point is in a face's interior, the normal is the triangle's
            for k in (1, 2):
                edge = corners[interior, k] - corners[interior, 0]
                np.testing.assert_allclose(np.einsum("ij,ij->i", found.normals[interior], edge),
                                           0, atol=1e-9)  # fmt: skip
    assert features == {True, False}  # face interiors, and edges or corners


@pytest.mark.parametrize("fast", [True, False])
def test_both_normal_rules_give_the_same_rows_and_signs(fast):
    """The rule changes the direction and the gap's size, not the rows nor the gap's sign; the
    smoothed gap is at most the distance, and equal to it where the direction is the face's."""
    for seed in range(4):
        rng, meshes = random_scene(seed)
        x, topology = scene(meshes)
        answers = []
        for normals in ("smooth", "feature"):
            previous, found_all = None, []
            detector = SurfacePointDetector(0.15, 0.05, fast=fast, normals=normals)
            step_rng = np.random.default_rng(seed)
            y = x
            for _ in range(3):
                found = detector(y, topology, previous)
                found_all.append((y, found))
                previous = found
                y = y + step_rng.normal(scale=0.004, size=y.shape)
            answers.append(found_all)
        for (y, smooth), (_, feature) in zip(*answers, strict=True):
            np.testing.assert_array_equal(smooth.vertices, feature.vertices)
            np.testing.assert_array_equal(smooth.faces, feature.faces)
            np.testing.assert_array_equal(smooth.weights, feature.weights)
            np.testing.assert_array_equal(np.sign(smooth.gaps), np.sign(feature.gaps))
            assert np.all(np.abs(smooth.gaps) <= np.abs(feature.gaps) + 1e-12)
            tri = y[topology.faces[smooth.faces]]
            own = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
            own /= np.linalg.norm(own, axis=1)[:, None]
            face_like = np.einsum("ij,ij->i", own, smooth.normals) > 1 - 1e-12
            assert face_like.any()
            np.testing.assert_allclose(smooth.gaps[face_like], feature.gaps[face_like], rtol=0,
                                       atol=1e-12)  # fmt: skip


@pytest.mark.parametrize("fast", [True, False])
def test_interior_points_never_appear(fast):
    rng, meshes = random_scene(4)
    # interior points of object 0, placed inside object 1 (where surface vertices would penetrate)
    x_plain, _ = scene(meshes)
    inner = meshes[1][0].mean(axis=0) + rng.normal(scale=0.02, size=(6, 3))
    x, topology = scene(meshes, [(0, inner)])
    assert np.all(winding_numbers(inner, x, topology.object_faces(1)) > 0.5)
    interior = np.flatnonzero(~topology.surface)
    found = SurfacePointDetector(0.1, fast=fast)(x, topology)
    assert not np.isin(found.vertices, interior).any()
    assert not np.isin(found.targets, interior).any()
    plain = SurfacePointDetector(0.1, fast=fast)(x_plain, scene(meshes)[1])
    assert_same(found, plain)


@pytest.mark.parametrize("fast", [True, False])
def test_three_objects_one_row_per_vertex_the_smaller_gap_wins(fast):
    hits = 0
    for seed in range(6):
        _, meshes = random_scene(seed, n_objects=3)
        x, topology = scene(meshes)
        found = SurfacePointDetector(0.2, fast=fast)(x, topology)
        assert np.all(np.diff(found.vertices) > 0)  # one row per vertex
        # each other object alone: the same vertex's row against it
        alone = {}
        for other in range(3):
            keep = topology.face_object == other
            only = Topology(topology.object_index, topology.faces[keep],
                            topology.face_object[keep], topology.surface)  # fmt: skip
            alone[other] = SurfacePointDetector(0.2, fast=fast)(x, only)
        for r, v in enumerate(found.vertices):
            gaps = {}
            for other, rows in alone.items():
                i = np.searchsorted(rows.vertices, v)
                if i < len(rows) and rows.vertices[i] == v:
                    gaps[other] = rows.gaps[i]
            assert found.gaps[r] == pytest.approx(min(gaps.values()), abs=1e-12)
            hits += len(gaps) > 1
    assert hits > 0  # some vertex was near two objects


def _probe(mesh, points):
    """A scene of ``mesh`` (object 0) and the ``points`` (object 1, no faces)."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    x, topology = scene([(mesh.vertices, mesh.faces), (points, np.zeros((0, 3), dtype=np.int64))])
    return x, topology, len(mesh.vertices) + np.arange(len(points))


@pytest.mark.parametrize("fast", [True, False])
def test_hysteresis_keeps_the_old_face_within_it_and_switches_beyond(fast):
    """A vertex inside a box near its edge x = z = 1: 0.1 from the side, 0.15 from the top. Last
    round's triangle was the top one above it (its closest point in its interior)."""
    box = subdivided_box(2.0, 4)  # spacing 0.5
    x, topology, (v,) = _probe(box, [0.9, 0.2, 0.85])
    d, closest_face, _ = point_mesh_distance(x[[v]], box.vertices, box.faces)
    assert d[0] == pytest.approx(0.1)
    above = [f for f in range(len(box.faces))
             if point_mesh_distance(x[[v]], box.vertices, box.faces[[f]])[0][0]
             == pytest.approx(0.15)]  # fmt: skip
    assert len(above) == 1
    old = above[0]
    previous = Correspondences.on_triangles([v], box.faces[[old]], [[1 / 3, 1 / 3, 1 / 3]], [old],
                                            [[0.0, 0.0, 1.0]], [-0.15])  # fmt: skip
    for h, face, gap, normal in ((0.0505, old, -0.15, [0, 0, 1]),
                                 (0.0495, int(closest_face[0]), -0.1, [1, 0, 0])):  # fmt: skip
        found = SurfacePointDetector(0.0, h, fast=fast)(x, topology, previous)
        assert found.faces.tolist() == [face]
        assert found.gaps[0] == pytest.approx(gap, abs=1e-12)
        np.testing.assert_allclose(found.normals[0], normal, atol=1e-12)
    # without previous the closest triangle
    found = SurfacePointDetector(0.0, 0.0505, fast=fast)(x, topology)
    assert found.faces.tolist() == [int(closest_face[0])]


@pytest.mark.parametrize("fast", [True, False])
def test_hysteresis_lets_go_of_a_triangle_the_vertex_slid_off(fast):
    """A vertex 0.1 below a flat grid face, last round's triangle a neighbour of the one above it:
    its closest point is on its border, so the vertex moved on (one and the same plane contact)
    and the closest triangle is taken, however large the hysteresis."""
    box = subdivided_box(2.0, 4)
    x, topology, (v,) = _probe(box, [0.1, 0.2, 0.9])
    d, closest_face, _ = point_mesh_distance(x[[v]], box.vertices, box.faces)
    single = np.array([point_mesh_distance(x[[v]], box.vertices, box.faces[[f]])[0][0]
                       for f in range(len(box.faces))])  # fmt: skip
    top = np.flatnonzero(np.all(np.isclose(box.vertices[box.faces][:, :, 2], 1.0), axis=1))
    old = int(top[(single[top] > d[0] + 0.05) & (single[top] < d[0] + 0.4)][0])
    previous = Correspondences.on_triangles([v], box.faces[[old]], [[1 / 3, 1 / 3, 1 / 3]], [old],
                                            [[0.0, 0.0, 1.0]], [-0.1])  # fmt: skip
    found = SurfacePointDetector(0.0, 1.0, fast=fast)(x, topology, previous)
    assert found.faces.tolist() == [int(closest_face[0])]
    assert found.gaps[0] == pytest.approx(-0.1, abs=1e-12)
    np.testing.assert_allclose(found.normals[0], [0, 0, 1], atol=1e-12)


# --- closest features: edges and corners ---------------------------------------------------------


def _wedge():
    """A prism along y whose edge along the top, x = 0, z = sqrt(3), is 60 degrees sharp (the
    faces' normals 120 degrees apart): a point near one face's side of the edge's region is more
    than 90 degrees from the other face's normal."""
    import trimesh

    h = np.sqrt(3.0)
    section = [(-1.0, 0.0), (1.0, 0.0), (0.0, h)]
    vertices = [(px, y, pz) for y in (-2.0, 2.0) for px, pz in section]
    faces = [(0, 1, 2), (3, 5, 4), (0, 3, 4), (0, 4, 1), (1, 4, 5), (1, 5, 2), (2, 5, 3),
             (2, 3, 0)]  # fmt: skip
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    mesh.fix_normals()
    assert mesh.is_watertight and mesh.volume > 0
    return mesh


def _wedge_probes():
    """Points 0.2 from the wedge's edge, in directions from one face's normal to the other's."""
    apex = np.array([0.0, 0.3, np.sqrt(3.0)])
    n_right, n_left = np.array([np.sqrt(3), 0, 1]) / 2, np.array([-np.sqrt(3), 0, 1]) / 2
    turns = np.linspace(0.02, 0.98, 9)
    directions = np.array([(1 - t) * n_right + t * n_left for t in turns])
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    return apex + 0.2 * directions, directions


@pytest.mark.parametrize("normals", ["smooth", "feature"])
@pytest.mark.parametrize("fast", [True, False])
def test_outside_a_sharp_edge_the_gap_is_the_positive_distance(fast, normals):
    mesh = _wedge()
    points, directions = _wedge_probes()
    x, topology, probes = _probe(mesh, points)
    found = SurfacePointDetector(0.5, fast=fast, normals=normals)(x, topology)
    assert found.vertices.tolist() == probes.tolist()
    # the distance with "feature"; along the edge's pseudo-normal (straight up) with "smooth"
    expected = 0.2 if normals == "feature" else 0.2 * directions[:, 2]
    np.testing.assert_allclose(found.gaps, expected, rtol=0, atol=1e-12)
    assert np.all(found.gaps > 0.05)
    # a single face's normal would make some of these gaps negative (the rule before)
    tri = x[topology.faces[found.faces]]
    face_normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    face_normals /= np.linalg.norm(face_normals, axis=1)[:, None]
    assert np.any(np.einsum("ij,ij->i", face_normals, 0.2 * directions) < 0)
    if normals == "feature":  # along x - c
        np.testing.assert_allclose(found.normals, directions, rtol=0, atol=1e-12)
    else:  # the edge's pseudo-normal, straight up (the closest point is on the edge)
        np.testing.assert_allclose(found.normals, np.tile([0.0, 0.0, 1.0], (9, 1)), atol=1e-12)


@pytest.mark.parametrize("normals", ["smooth", "feature"])
@pytest.mark.parametrize("fast", [True, False])
def test_inside_near_an_edge_the_gap_is_minus_the_depth(fast, normals):
    box = subdivided_box(2.0, 4)
    points = [[0.95, 0.2, 0.85], [0.85, 0.2, 0.95], [0.97, -0.3, 0.97]]
    x, topology, probes = _probe(box, points)
    for band in (0.0, 0.5):
        found = SurfacePointDetector(band, fast=fast, normals=normals)(x, topology)
        assert found.vertices.tolist() == probes.tolist()
        np.testing.assert_allclose(found.gaps[:2], [-0.05, -0.05], rtol=0, atol=1e-12)
        np.testing.assert_allclose(found.normals[:2], [[1, 0, 0], [0, 0, 1]], atol=1e-12)
        third = found.normals[2]
        # -0.03 from the side face (x = 1) or the top (z = 1), along the normal
        assert found.gaps[2] == pytest.approx(-0.03 * max(third[0], third[2]), abs=1e-12)
        if normals == "feature":
            # on the bisector (the medial axis) two faces are equally close, not the edge: one of
            # their normals (the smaller face index), never a blend
            assert min(np.abs(third - [1, 0, 0]).max(), np.abs(third - [0, 0, 1]).max()) < 1e-12
        else:  # 0.06 of a face's height from the box's edge: turned toward its pseudo-normal
            assert third[0] > 0.9 and 0.1 < third[2] < 0.5 and abs(third[1]) < 1e-12


@pytest.mark.parametrize("normals", ["smooth", "feature"])
@pytest.mark.parametrize("fast", [True, False])
def test_corners_outside_a_box_corner_and_a_sharp_apex(fast, normals):
    box = subdivided_box(2.0, 2)
    offset = np.array([0.1, 0.2, 0.3])
    x, topology, probes = _probe(box, [1.0 + offset, -1.0 - offset])
    found = SurfacePointDetector(0.5, fast=fast, normals=normals)(x, topology)
    assert found.vertices.tolist() == probes.tolist()
    assert np.all(found.weights.reshape(-1, 3).max(axis=1) == 1.0)  # on a vertex
    unit = offset / np.linalg.norm(offset) if normals == "feature" else np.ones(3) / np.sqrt(3)
    np.testing.assert_allclose(found.normals, [unit, -unit], atol=1e-12)
    np.testing.assert_allclose(found.gaps, unit @ offset, rtol=0, atol=1e-12)
    # the apex of a thin pyramid: its faces' normals more than 90 degrees from some directions
    # of the apex's region
    import trimesh

    cone = trimesh.creation.cone(radius=0.3, height=2.0, sections=6)
    tip = np.array([0.0, 0.0, 2.0])
    up = [[0.0, 0.0, 1.0], [0.3, 0.0, 0.95], [0.0, -0.3, 0.95]]
    up = np.array([u / np.linalg.norm(u) for u in up])
    x, topology, probes = _probe(cone, tip + 0.1 * up)
    found = SurfacePointDetector(0.5, fast=fast, normals=normals)(x, topology)
    assert found.vertices.tolist() == probes.tolist()
    expected = up if normals == "feature" else np.tile([0.0, 0.0, 1.0], (3, 1))
    np.testing.assert_allclose(found.normals, expected, atol=1e-12)
    np.testing.assert_allclose(found.gaps, np.einsum("ij,ij->i", expected, 0.1 * up), rtol=0,
                               atol=1e-12)  # fmt: skip
    # a point just inside, below the tip: negative; minus its distance with "feature"
    x, topology, probes = _probe(cone, tip - [0.0, 0.0, 0.05])
    found = SurfacePointDetector(0.5, fast=fast, normals=normals)(x, topology)
    depth = point_mesh_distance(x[probes], cone.vertices, cone.faces)[0][0]
    assert -depth - 1e-12 <= found.gaps[0] < 0
    if normals == "feature":
        assert found.gaps[0] == pytest.approx(-depth, abs=1e-12)


@pytest.mark.parametrize("fast", [True, False])
def test_on_the_surface_the_direction_is_the_features_pseudo_normal(fast):
    box = subdivided_box(2.0, 2)
    x, topology, probes = _probe(box, [[1.0, 1.0, 1.0], [1.0, 0.3, 1.0], [0.4, 0.3, 1.0]])
    expected = [np.ones(3) / np.sqrt(3), [1 / np.sqrt(2), 0, 1 / np.sqrt(2)], [0, 0, 1]]
    for normals in ("smooth", "feature"):
        found = SurfacePointDetector(0.5, fast=fast, normals=normals)(x, topology)
        np.testing.assert_allclose(found.gaps, 0.0, atol=1e-15)
        np.testing.assert_allclose(found.normals, expected, atol=1e-12)


@pytest.mark.parametrize("normals", ["smooth", "feature"])
@pytest.mark.parametrize("fast", [True, False])
def test_the_direction_turns_continuously_around_an_edge_of_a_box(fast, normals):
    """A point moved in steps across the edge x = z = 1 of a box, 0.1 outside: over the top face
    the normal is the top's, beside the side face the side's, and in between it turns with the
    point; no step turns it more than the geometry implies (the rule before jumped 90 degrees).

    ``"feature"``: a step of 0.01 at 0.1 from the edge turns the direction by at most 0.1 rad.
    ``"smooth"``: it turns while the closest point is within ``SMOOTHING`` of a face's height
    (0.5 here) of the edge: the weight of the edge's pseudo-normal changes at most 1.5 / 0.05 per
    unit length (the smoothstep's slope), the blend of two unit vectors 45 degrees apart turns at
    most ``sin 45 / (1/2 + cos 45 / 2)`` per unit of weight: 0.25 rad a step.
    """
    box = subdivided_box(2.0, 4)
    step = 0.01
    over = [(t, 0.2, 1.1) for t in np.arange(0.7, 1.1, step)]  # over the top, past the edge
    down = [(1.1, 0.2, t) for t in np.arange(1.1, 0.7 - step / 2, -step)]  # down the side
    path = np.array(over + down)
    detector = SurfacePointDetector(0.3, 0.0, fast=fast, normals=normals)
    normals_seen, previous = [], None
    for point in path:
        x, topology, _ = _probe(box, point)
        found = detector(x, topology, previous)
        previous = found
        normals_seen.append(found.normals[0])
    seen = np.array(normals_seen)
    np.testing.assert_allclose(seen[0], [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(seen[-1], [1, 0, 0], atol=1e-12)
    turn = np.arccos(np.clip(np.einsum("ij,ij->i", seen[1:], seen[:-1]), -1, 1))
    blend = np.sin(np.pi / 4) / (0.5 + 0.5 * np.cos(np.pi / 4))
    bound = step / 0.1 if normals == "feature" else blend * 1.5 * step / 0.05
    assert turn.max() <= bound + 1e-9
    assert turn.sum() == pytest.approx(np.pi / 2, abs=1e-9)


def test_smooth_normals_agree_across_every_edge_and_corner_and_are_exact_on_flat_parts():
    """The smoothed normal field (surface._smooth_normals): on a deformed mesh, the faces at an
    edge give the same normal at every point of it, and the faces at a vertex the same at it; on
    a flat subdivided face, the face's normal everywhere away from the box's edges."""
    from dynnet.collision import surface

    rng = np.random.default_rng(4)
    mesh = subdivided_box(2.0, 3)
    x = np.array(mesh.vertices) + rng.normal(scale=0.05, size=(len(mesh.vertices), 3))
    faces = np.array(mesh.faces)
    adjacency = surface._adjacency(faces, len(x))
    # every face's edge opposite each corner k, at points along it; the other face at the edge
    # runs through its corners the other way round, so the same point has t and 1 - t swapped.
    # At t = 0 and 1 the points are corners: edge by edge, every face at a corner agrees.
    f = np.repeat(np.arange(len(faces)), 3)
    k = np.tile(np.arange(3), len(faces))
    edge = adjacency.edge_of[f, k]
    rows = np.arange(f.size)
    for t in (0.0, 0.03, 0.15, 0.3, 0.5, 0.85, 1.0):
        here, there = np.zeros((f.size, 3)), np.zeros((f.size, 3))
        here[rows, (k + 1) % 3], here[rows, (k + 2) % 3] = 1.0 - t, t
        there[rows, (k + 1) % 3], there[rows, (k + 2) % 3] = t, 1.0 - t
        n = surface._smooth_normals(x, faces, adjacency, f, here)
        m = surface._smooth_normals(x, faces, adjacency, f, there)
        for e in np.unique(edge):
            i, j = np.flatnonzero(edge == e)
            np.testing.assert_allclose(n[i], m[j], rtol=0, atol=1e-12)
    # flat: a box face's interior, including its inner edges and vertices
    box = subdivided_box(2.0, 4)
    xb, fb = np.array(box.vertices), np.array(box.faces)
    adjacency = surface._adjacency(fb, len(xb))
    top = np.flatnonzero(np.all(np.isclose(xb[fb][:, :, 2], 1.0), axis=1)
                         & np.all(np.abs(xb[fb][:, :, :2]) < 0.99, axis=(1, 2)))  # fmt: skip
    samples = rng.dirichlet([0.3, 0.3, 0.3], size=top.size)
    n = surface._smooth_normals(xb, fb, adjacency, top, samples)
    np.testing.assert_allclose(n, np.tile([0.0, 0.0, 1.0], (top.size, 1)), atol=1e-12)


def test_reference_with_library_closest_points_agrees_up_to_ties():
    """``closest="numpy"`` (geometry's search): same vertices and distances; faces up to ties."""
    _, meshes = random_scene(9)
    x, topology = scene(meshes)
    det = SurfacePointDetector(0.15, fast=False)
    brute, library = det(x, topology), det.reference(x, topology, closest="numpy")
    np.testing.assert_array_equal(brute.vertices, library.vertices)

    def distances(found):
        targets, weights = found.padded()
        return np.linalg.norm(x[found.vertices] - np.einsum("rk,rkx->rx", weights, x[targets]),
                              axis=1)  # fmt: skip

    np.testing.assert_allclose(distances(brute), distances(library), rtol=0, atol=1e-9)
    differ = brute.faces != library.faces  # ties (an edge or a vertex shared by both triangles)
    assert np.all(brute.faces[differ] < library.faces[differ])
    same = ~differ
    np.testing.assert_allclose(brute.gaps[same], library.gaps[same], rtol=0, atol=1e-9)


def test_invalid_arguments():
    from dynnet.errors import InputError

    with pytest.raises(InputError):
        SurfacePointDetector(0.1, skin=0.0)
    with pytest.raises(InputError):
        SurfacePointDetector(0.1, fast="yes")
    x, topology = scene(random_scene(0)[1])
    with pytest.raises(InputError):
        SurfacePointDetector(0.1).reference(x, topology, closest="kd")


def test_a_converging_run_is_the_same_with_the_fast_path():
    """dynnet.run with the fast detector and with the reference: the same rounds and states."""
    from dynnet import DynamicNetwork, Material, run
    from dynnet.meshes import Body

    lower = Body("lower", subdivided_box(1.0, 3), Material(1.0), fixed="z <= -0.25")
    upper = Body("upper", uv_sphere(0.45, 12, 8), Material(2.0), fixed="z >= 1.0",
                 translation=(0.07, 0.04, 0.85))  # fmt: skip
    results = []
    for fast in (True, False):
        network = DynamicNetwork.from_meshes([lower, upper])
        detector = SurfacePointDetector(0.08, 0.02, fast=fast)
        results.append(run(network, detector, alpha=0.05, max_rounds=25, engine="vectorized"))
    fast, reference = results
    assert fast.rounds == reference.rounds >= 10
    np.testing.assert_allclose(fast.network.positions(), reference.network.positions(), rtol=0,
                               atol=1e-9)  # fmt: skip
    assert [r.contacts for r in fast.history] == [r.contacts for r in reference.history]
    assert max(r.contacts for r in fast.history) > 0


def test_open_mesh_winding_changes_off_the_surface():
    """Through the hole of an open box the (generalised) winding number goes from ~0 to ~1
    without touching the surface: nothing may be carried, the test runs every call."""
    if "igl" not in geometry.available_backends():
        pytest.skip("libigl not installed")
    box = subdivided_box(2.0, 2)
    top = np.all(np.isclose(np.array(box.vertices)[box.faces][:, :, 2], 1.0), axis=1)
    probe = subdivided_box(0.05, 1)
    probe_vertices = np.array(probe.vertices) + [0.0, 0.0, 1.6]
    x, topology = scene([(box.vertices, box.faces[~top]), (probe_vertices, probe.faces)])
    down = np.zeros_like(x)
    down[len(box.vertices) :, 2] = -0.1
    fast, answers = run_both(x, topology, [np.zeros_like(x)] + [down] * 12, 0.3, 0.0)
    counts = [len(found) for found in answers]
    assert counts[0] == 0 and counts[-1] == len(probe_vertices)  # outside, then inside
