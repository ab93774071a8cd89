"""dynnet.collision.detectors: semantics against brute force on small hand-built scenes."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from dynnet.collision import geometry as g
from dynnet.collision.base import Correspondences, Detector, Topology
from dynnet.collision.detectors import TIE_RTOL, NearestVertexDetector, RadialDetector
from dynnet.errors import DetectorError

# --- scenes -------------------------------------------------------------------------------------


def scene(meshes, interior=()):
    """Positions and topology of several meshes (surface nodes first, then interior points)."""
    positions, objects, faces, face_object, surface = [], [], [], [], []
    start = 0
    for i, mesh in enumerate(meshes):
        extra = np.asarray(interior[i] if i < len(interior) else np.zeros((0, 3))).reshape(-1, 3)
        n_surface = len(mesh.vertices)
        positions += [mesh.vertices, extra]
        objects.append(np.full(n_surface + len(extra), i))
        surface.append(np.arange(n_surface + len(extra)) < n_surface)
        faces.append(np.asarray(mesh.faces) + start)
        face_object.append(np.full(len(mesh.faces), i))
        start += n_surface + len(extra)
    topology = Topology(
        np.concatenate(objects),
        np.vstack(faces),
        np.concatenate(face_object),
        np.concatenate(surface),
    )
    return np.vstack(positions), topology


def box(extents=(1, 1, 1), centre=(0, 0, 0), subdivisions=0, rotation=None):
    mesh = trimesh.creation.box(extents=extents)
    for _ in range(subdivisions):
        mesh = mesh.subdivide()
    if rotation is not None:
        mesh.apply_transform(np.block([[rotation, np.zeros((3, 1))], [np.zeros((1, 3)), 1]]))
    mesh.apply_translation(centre)
    return mesh


def random_pair(seed: int):
    """Two overlapping bodies (boxes or an icosphere and a box), randomly placed and rotated."""
    rng = np.random.default_rng(seed)
    a = (
        trimesh.creation.icosphere(subdivisions=int(rng.integers(1, 3)))
        if rng.random() < 0.5
        else box(rng.uniform(1, 2, 3), subdivisions=int(rng.integers(0, 3)))
    )
    b = box(
        rng.uniform(0.8, 2, 3),
        centre=rng.uniform(-1, 1, 3),
        subdivisions=int(rng.integers(0, 3)),
        rotation=Rotation.random(random_state=seed).as_matrix(),
    )
    return [a, b]


def ambiguous(positions, topology, margin=1e-3) -> bool:
    """Some surface vertex lies within ``margin`` of another object's surface."""
    for b in range(topology.n_objects):
        nodes = np.flatnonzero(topology.surface & (topology.object_index != b))
        _, _, _, d2 = g.closest_points_brute_force(
            positions[nodes], positions, topology.object_faces(b)
        )
        if np.sqrt(d2).min() < margin:
            return True
    return False


# --- brute-force reference ----------------------------------------------------------------------


def brute_force(positions, topology, centre=None):
    """The detectors' rules, written out naively: exact winding numbers, all pairs, arccos."""
    objects, surface = topology.object_index, topology.surface
    n_obj = topology.n_objects
    inside = {}  # (node, object) -> bool
    for b in range(n_obj):
        for v in np.flatnonzero(surface & (objects != b)):
            w = g.winding_number_exact(positions[v], positions, topology.object_faces(b))[0]
            inside[(v, b)] = w > 0.5
    rows = {}
    for (v, b), is_in in inside.items():
        if not is_in:
            continue
        a = objects[v]
        opposite = [w for w in np.flatnonzero(surface & (objects == b)) if inside[(w, a)]]
        if centre is not None:
            if not opposite:
                continue
            u = positions[v] - centre
            angles = [
                np.arccos(np.clip(u @ (positions[w] - centre) / np.linalg.norm(u)
                                  / np.linalg.norm(positions[w] - centre), -1, 1))
                for w in opposite
            ]  # fmt: skip
            best = min(angles)
            chosen = [w for w, t in zip(opposite, angles, strict=True) if t <= best + 1e-7]
        else:
            pool = opposite or list(np.flatnonzero(surface & (objects == b)))
            dist = [np.linalg.norm(positions[v] - positions[w]) for w in pool]
            best = min(dist)
            chosen = [
                w for w, d in zip(pool, dist, strict=True) if d <= best * (1 + TIE_RTOL) + 1e-12
            ]
        rows.setdefault(int(v), set()).update(int(w) for w in chosen)
    return {v: frozenset(t) for v, t in rows.items()}


def check_valid(cv: Correspondences, topology: Topology):
    cv.validate(topology)
    np.testing.assert_allclose(cv.weights, np.repeat(1.0 / cv.counts, cv.counts))
    assert np.all(np.diff(cv.vertices) > 0)
    for a, b in zip(cv.offsets[:-1], cv.offsets[1:], strict=True):
        assert np.all(np.diff(cv.targets[a:b]) > 0)  # sorted, unique


# --- semantics against brute force --------------------------------------------------------------


@settings(max_examples=20)
@given(seed=st.integers(0, 2**31 - 1))
def test_nearest_vertex_detector_equals_brute_force(seed):
    positions, topology = scene(random_pair(seed))
    assume(not ambiguous(positions, topology))
    cv = NearestVertexDetector()(positions, topology)
    check_valid(cv, topology)
    assert cv.as_mapping() == brute_force(positions, topology)


@settings(max_examples=20)
@given(seed=st.integers(0, 2**31 - 1))
def test_radial_detector_equals_brute_force(seed):
    positions, topology = scene(random_pair(seed))
    assume(not ambiguous(positions, topology))
    centre = np.random.default_rng(seed).uniform(-3, 3, 3)
    cv = RadialDetector(centre)(positions, topology)
    check_valid(cv, topology)
    assert cv.as_mapping() == brute_force(positions, topology, centre)


@pytest.mark.parametrize("backend", g.available_backends())
@pytest.mark.parametrize("cull", [True, False])
def test_backends_and_culling_give_the_same_answer(backend, cull):
    positions, topology = scene(
        [trimesh.creation.icosphere(subdivisions=2), box((1.2, 1.2, 1.2), (0.4, 0.3, 0.9), 2)]
    )
    reference = brute_force(positions, topology)
    assert len(reference) > 10
    for detector in (NearestVertexDetector(backend=backend, cull=cull),):
        assert detector(positions, topology).as_mapping() == reference
    radial = RadialDetector((0.1, -0.2, 0.0), backend=backend, cull=cull)
    assert radial(positions, topology).as_mapping() == brute_force(
        positions, topology, np.array([0.1, -0.2, 0.0])
    )


def test_penetrating_set_is_the_vertices_inside_the_other_object():
    # Two 3x-subdivided cubes overlapping by 0.3 along z: exactly the vertices strictly inside
    # the other box penetrate, and every penetrating vertex gets a row.
    a, b = box(subdivisions=2), box(centre=(0.1, 0.2, 0.7), subdivisions=2)
    positions, topology = scene([a, b])
    cv = NearestVertexDetector()(positions, topology)
    inside_b = np.all(np.abs(a.vertices - [0.1, 0.2, 0.7]) < 0.5 - 1e-9, axis=1)
    inside_a = np.all(np.abs(b.vertices) < 0.5 - 1e-9, axis=1)
    expected = np.concatenate(
        [np.flatnonzero(inside_b), len(a.vertices) + np.flatnonzero(inside_a)]
    )
    assert expected.size > 0
    np.testing.assert_array_equal(cv.vertices, np.sort(expected))


# --- radial semantics ---------------------------------------------------------------------------


def test_radial_ties_are_all_included():
    # A's top-face centre (0, 0, 0.1) pokes into B, whose four bottom corners (+-0.3, +-0.3, 0)
    # are inside A and make the same angle with the vertical seen from the centre (0, 0, -5).
    a = box(centre=(0, 0, -0.4), subdivisions=1)
    b = box((0.6, 0.6, 1.0), centre=(0, 0, 0.5))
    positions, topology = scene([a, b])
    cv = RadialDetector((0, 0, -5))(positions, topology)
    top_centre = int(np.flatnonzero(np.all(np.isclose(a.vertices, [0, 0, 0.1]), axis=1))[0])
    corners = len(a.vertices) + np.flatnonzero(np.isclose(b.vertices[:, 2], 0.0))
    assert len(corners) == 4
    assert cv.as_mapping()[top_centre] == frozenset(corners.tolist())
    row = int(np.searchsorted(cv.vertices, top_centre))
    np.testing.assert_allclose(cv.weights[cv.offsets[row] : cv.offsets[row + 1]], 0.25)
    check_valid(cv, topology)


def test_radial_picks_the_smallest_angle_not_the_nearest_vertex():
    # Seen from the centre, v's direction is closest to w_far's, though w_near is nearer to v.
    positions = np.array([[0.0, 0, 1], [0.05, 0, 0.2], [0.3, 0, 1.0]])
    centre = np.zeros(3)
    detector = RadialDetector(centre)
    layout_nodes = np.array([1, 2])
    rows, targets = detector.correspond(positions, None, np.array([0]), 0, 1, layout_nodes)
    assert targets.tolist() == [1]
    nearest = NearestVertexDetector().correspond(positions, None, np.array([0]), 0, 1, layout_nodes)
    assert nearest[1].tolist() == [2]


def test_radial_gives_an_empty_cv_when_the_other_object_has_no_penetrating_vertex():
    # A small cube pokes through the middle of a big cube's top face: no big-cube vertex is
    # inside the small one, so the radial detector (literal paper) gives nothing...
    big, small = box((4, 4, 4)), box(centre=(0, 0, 2.4))
    positions, topology = scene([big, small])
    assert len(RadialDetector((0, 0, 0))(positions, topology)) == 0
    # ...while the general detector falls back to the big cube's nearest surface vertices.
    cv = NearestVertexDetector()(positions, topology)
    bottom = 8 + np.flatnonzero(np.isclose(small.vertices[:, 2], 1.9))
    np.testing.assert_array_equal(cv.vertices, bottom)
    for v, targets in cv.as_mapping().items():
        d = np.linalg.norm(big.vertices - positions[v], axis=1)
        assert targets == frozenset(np.flatnonzero(np.isclose(d, d.min())).tolist())
    check_valid(cv, topology)


def test_fallback_is_used_only_when_the_other_object_has_no_penetrating_vertex():
    # A long bar B lies across A's top face. A's vertex (0.5, 0, 0.5) must correspond to B's
    # penetrating vertices (at x = -0.45), not to B's nearest vertex (0.6, 0, 0.35), which is
    # outside A.
    a = box(subdivisions=2)
    b = box((2.1, 0.6, 0.5), centre=(0.6, 0, 0.6), subdivisions=1)
    positions, topology = scene([a, b])
    cv = NearestVertexDetector()(positions, topology)
    v = int(np.flatnonzero(np.all(np.isclose(a.vertices, [0.5, 0, 0.5]), axis=1))[0])
    targets = np.array(sorted(cv.as_mapping()[v]))
    np.testing.assert_allclose(positions[targets][:, 0], -0.45)
    nearest = np.linalg.norm(b.vertices - positions[v], axis=1).min()
    assert nearest < 0.2 < np.linalg.norm(positions[targets] - positions[v], axis=1).min()
    assert cv.as_mapping() == brute_force(positions, topology)


# --- surface only, several objects, errors ------------------------------------------------------


@pytest.mark.parametrize("detector", [NearestVertexDetector(), RadialDetector((0, 0, 0))])
def test_interior_points_never_penetrate_or_correspond(detector):
    # Interior points of each cube placed inside the other cube (and next to its vertices).
    a, b = box(subdivisions=1), box(centre=(0.05, 0.03, 0.7), subdivisions=1)
    interior_a = np.array([[0.0, 0, 0.35], [0.1, 0.1, 0.4], [0, 0, 0]])  # inside both
    interior_b = np.array([[0.0, 0, 0.3], [0.1, -0.1, 0.45], [0, 0, 0.7]])
    positions, topology = scene([a, b], [interior_a, interior_b])
    cv = detector(positions, topology)
    assert len(cv) > 0
    interior = np.flatnonzero(~topology.surface)
    assert not np.isin(cv.vertices, interior).any()
    assert not np.isin(cv.targets, interior).any()
    surface_only = scene([a, b])
    cv_plain = detector(*surface_only)
    # Same answer as without the interior points (node ids of b shift by 3).
    shift = np.where(cv_plain.pairs() >= len(a.vertices), 3, 0)
    np.testing.assert_array_equal(cv.pairs(), cv_plain.pairs() + shift)


def test_a_vertex_inside_two_objects_corresponds_in_both():
    # Boxes B and C overlap A's top corner (0.5, 0.5, 0.5) region from two sides.
    a = box()
    b = box((0.6, 0.6, 0.6), centre=(0.6, 0.6, 0.6))
    c = box((0.6, 0.6, 0.6), centre=(0.45, 0.45, 0.45), rotation=Rotation.from_euler(
        "z", 20, degrees=True).as_matrix())  # fmt: skip
    positions, topology = scene([a, b, c])
    corner = 7  # (0.5, 0.5, 0.5)
    assert np.allclose(positions[corner], 0.5)
    cv = NearestVertexDetector()(positions, topology)
    check_valid(cv, topology)
    targets = cv.as_mapping()[corner]
    owners = set(topology.object_index[list(targets)].tolist())
    assert owners == {1, 2}
    row = int(np.searchsorted(cv.vertices, corner))
    weights = cv.weights[cv.offsets[row] : cv.offsets[row + 1]]
    np.testing.assert_allclose(weights, 1.0 / len(targets))
    assert cv.as_mapping() == brute_force(positions, topology)


def test_no_overlap_gives_no_correspondences():
    positions, topology = scene([box(), box(centre=(3, 0, 0))])
    for detector in (NearestVertexDetector(), RadialDetector((0, 0, 0))):
        cv = detector(positions, topology)
        assert len(cv) == 0 and cv.targets.size == 0


def test_without_faces_the_detectors_raise_a_detector_error():
    positions = np.zeros((4, 3))
    objects, surface = np.array([0, 0, 1, 1]), np.ones(4, bool)
    for faces, face_object in [
        (None, None),
        (np.zeros((0, 3), int), np.zeros(0, int)),
        (np.array([[0, 1, 0]]), np.array([0])),  # object 1 has no faces
    ]:
        topology = Topology(objects, faces, face_object, surface)
        for detector in (NearestVertexDetector(), RadialDetector((0, 0, 0))):
            with pytest.raises(DetectorError, match="faces"):
                detector(positions, topology)


def test_bad_arguments_raise():
    positions, topology = scene([box(), box(centre=(0.5, 0, 0))])
    with pytest.raises(ValueError, match="positions"):
        NearestVertexDetector()(positions[:-1], topology)
    with pytest.raises(ValueError, match="centre"):
        RadialDetector((0, 0))
    with pytest.raises(ValueError, match="backend"):
        NearestVertexDetector(backend="magic")


def test_detectors_are_deterministic_and_follow_the_protocol():
    positions, topology = scene(random_pair(7))
    for detector in (NearestVertexDetector(), RadialDetector((0.2, 0.1, 0))):
        assert isinstance(detector, Detector)
        first, second = detector(positions, topology), detector(positions, topology)
        for name in ("vertices", "offsets", "targets", "weights"):
            np.testing.assert_array_equal(getattr(first, name), getattr(second, name))
        # A fresh detector on a fresh (equal) topology gives the same rows.
        again = type(detector)(**({"centre": detector.centre} if hasattr(detector, "centre")
                                  else {}))(positions, scene(random_pair(7))[1])  # fmt: skip
        np.testing.assert_array_equal(again.pairs(), first.pairs())


def test_a_new_topology_is_not_served_from_the_cache():
    detector = NearestVertexDetector()
    positions, topology = scene([box(), box(centre=(0.5, 0.4, 0.3))])
    assert len(detector(positions, topology)) > 0
    far, far_topology = scene([box(), box(centre=(5, 0, 0)), box(centre=(10, 0, 0))])
    assert len(detector(far, far_topology)) == 0


# --- the paper's scene --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def paper():
    from dynnet import meshes

    sphere, cube = meshes.paper_scene(interior=False, edge_rule="faces")
    return scene([sphere.world_mesh, cube.world_mesh])


def test_paper_scene_penetration_counts(paper):
    # paper-findings.md: initially 257 sphere and 113 cube surface vertices penetrate.
    positions, topology = paper
    for detector in (NearestVertexDetector(), RadialDetector((0, 0, -29.7))):
        cv = detector(positions, topology)
        check_valid(cv, topology)
        owners = topology.object_index[cv.vertices]
        assert (owners == 0).sum() == 257 and (owners == 1).sum() == 113
