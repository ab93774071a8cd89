"""Tests of dynnet.meshes: the paper's meshes and scene (section 3), interior points, the internal
edge rules (2.4.1), fixed regions (2.5) and assembly."""

from __future__ import annotations

import builtins
import time

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import Delaunay, cKDTree

from dynnet import meshes as M
from dynnet.errors import InputError
from dynnet.material import Material

# ------------------------------------------------------------------ helpers


def assert_canonical(pairs: np.ndarray, n: int | None = None) -> None:
    """(m, 2) int64, i < j per row, strictly increasing lexicographic order (so unique)."""
    assert pairs.dtype == np.int64 and pairs.ndim == 2 and pairs.shape[1] == 2
    assert (pairs[:, 0] < pairs[:, 1]).all()
    if len(pairs) > 1:
        a, b = pairs[:-1], pairs[1:]
        assert ((a[:, 0] < b[:, 0]) | ((a[:, 0] == b[:, 0]) & (a[:, 1] < b[:, 1]))).all()
    if n is not None and len(pairs):
        assert pairs.min() >= 0 and pairs.max() < n


def as_set(pairs: np.ndarray) -> set[tuple[int, int]]:
    return {(int(i), int(j)) for i, j in pairs}


def assert_closed_outward(mesh: trimesh.Trimesh, centre=(0.0, 0.0, 0.0)) -> None:
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.volume > 0
    # every triangle faces away from the centre (both shapes are star-shaped about it)
    outward = np.einsum("ij,ij->i", mesh.face_normals, mesh.triangles_center - np.asarray(centre))
    assert (outward > 0).all()
    # no duplicate vertices, every vertex used
    assert len(np.unique(np.round(mesh.vertices, 9), axis=0)) == len(mesh.vertices)
    assert len(np.unique(mesh.faces)) == len(mesh.vertices)


@pytest.fixture(scope="module")
def scene():
    bodies = M.paper_scene()
    return bodies, M.assemble(bodies)


# ------------------------------------------------------------------ primitives


def test_paper_sphere_counts_and_shape():
    m = M.paper_sphere()
    assert (len(m.vertices), len(m.faces)) == (1026, 2048)
    assert_closed_outward(m)
    r = np.linalg.norm(m.vertices, axis=1)
    assert np.allclose(r, 45.0)
    # 32 rings of 32 vertices + 2 poles: 34 distinct heights, 33 bands, no ring on the equator
    heights = np.unique(np.round(m.vertices[:, 2], 9))
    assert len(heights) == 34 and not np.any(np.isclose(heights, 0.0))
    assert m.vertices[0].tolist() == [0.0, 0.0, -45.0] and m.vertices[-1].tolist() == [0, 0, 45]


def test_uv_sphere_matches_trimesh_layout():
    ours = np.round(M.paper_sphere().vertices, 9)
    theirs = np.round(trimesh.creation.uv_sphere(radius=45.0, count=(33, 16)).vertices, 9)
    assert set(map(tuple, ours)) == set(map(tuple, theirs))


@pytest.mark.parametrize("segments, rings", [(3, 1), (5, 2), (7, 6), (64, 31)])
def test_uv_sphere_any_resolution(segments, rings):
    m = M.uv_sphere(2.0, segments, rings)
    assert len(m.vertices) == segments * rings + 2
    assert len(m.faces) == 2 * segments * rings
    assert_closed_outward(m)


def test_paper_cube_counts_spacing_and_shape():
    m = M.paper_cube()
    assert (len(m.vertices), len(m.faces)) == (1538, 3072)
    assert_closed_outward(m)
    assert np.isclose(m.volume, 90.0**3)
    for axis in range(3):
        levels = np.unique(m.vertices[:, axis])
        assert len(levels) == 17
        assert np.allclose(np.diff(levels), 5.625)
    # every triangle is half a 5.625 grid square
    assert np.allclose(m.area_faces, 5.625**2 / 2)


@pytest.mark.parametrize("d", [1, 2, 5])
def test_subdivided_box_any_resolution(d):
    m = M.subdivided_box(3.0, d)
    assert (len(m.vertices), len(m.faces)) == (6 * d * d + 2, 12 * d * d)
    assert_closed_outward(m)
    assert np.isclose(m.volume, 27.0)


def test_primitives_scale_to_100k_vertices_quickly():
    t0 = time.perf_counter()
    sphere = M.uv_sphere(1.0, 316, 158)
    box = M.subdivided_box(1.0, 129)
    elapsed = time.perf_counter() - t0
    assert len(sphere.vertices) + len(box.vertices) > 100_000 + 49_000
    assert elapsed < 2.0
    assert sphere.is_watertight and box.is_watertight and box.volume > 0


@pytest.mark.parametrize(
    "call",
    [
        lambda: M.uv_sphere(0.0, 8, 4),
        lambda: M.uv_sphere(1.0, 2, 4),
        lambda: M.uv_sphere(1.0, 8, 0),
        lambda: M.uv_sphere(float("nan"), 8, 4),
        lambda: M.subdivided_box(-1.0, 2),
        lambda: M.subdivided_box(1.0, 0),
        lambda: M.subdivided_box(1.0, 2.5),
        lambda: M.subdivided_box(1.0, True),
    ],
)
def test_primitives_reject_bad_input(call):
    with pytest.raises(InputError):
        call()


# ------------------------------------------------------------------ interior points


def test_paper_interior_counts(scene):
    bodies, _ = scene
    sphere, cube = bodies
    assert sphere.n_interior == 160 and cube.n_interior == 512
    # the sphere's grid is offset by half a spacing: no point at (or near) its centre
    d = np.linalg.norm(sphere.interior - M.PAPER_SPHERE_CENTRE, axis=1)
    assert d.min() > 9.0
    # the cube's grid is the full 8 x 8 x 8 lattice of 11.25 cells
    for axis in range(3):
        levels = np.unique(np.round(cube.interior[:, axis], 9))
        assert len(levels) == 8 and np.allclose(np.diff(levels), 11.25)


def test_paper_interior_margin_window():
    """Any margin in (4.81, 5.625] gives 160 / 512; the default 0.25 * spacing does not."""
    sphere, cube = M.paper_sphere(), M.paper_cube()
    half = (5.625,) * 3
    for margin in (4.85, M.PAPER_INTERIOR_MARGIN, 5.6):
        assert len(M.interior_grid(sphere, 11.25, half, margin)) == 160
        assert len(M.interior_grid(cube, 11.25, half, margin)) == 512
    assert len(M.interior_grid(sphere, 11.25, half)) == 208
    assert len(M.interior_grid(cube, 11.25, half, 5.7)) == 216  # outer layer dropped: 6^3
    # without the offset the centre is on the grid
    centred = M.interior_grid(sphere, 11.25, margin=M.PAPER_INTERIOR_MARGIN)
    assert np.any(np.all(centred == 0.0, axis=1))


def test_interior_grid_inside_and_away_from_surface():
    mesh = M.uv_sphere(10.0, 12, 9)
    pts = M.interior_grid(mesh, 2.0, margin=1.5)
    assert len(pts) > 0 and mesh.contains(pts).all()
    _, dist, _ = trimesh.proximity.closest_point(mesh, pts)
    assert dist.min() >= 1.5
    # deterministic and lexicographically ordered
    again = M.interior_grid(mesh, 2.0, margin=1.5)
    assert np.array_equal(pts, again)
    assert np.array_equal(np.lexsort(pts.T[::-1]), np.arange(len(pts)))


def test_interior_grid_moves_with_the_mesh():
    mesh = M.subdivided_box(4.0, 2)
    moved = mesh.copy()
    moved.apply_translation((10.3, -2.0, 7.7))
    a = M.interior_grid(mesh, 1.0, offset=(0.5, 0.5, 0.5))
    b = M.interior_grid(moved, 1.0, offset=(0.5, 0.5, 0.5))
    assert len(a) == 64 and np.allclose(a + (10.3, -2.0, 7.7), b)


def test_interior_grid_nonconvex():
    a = M.subdivided_box(2.0, 2)
    b = a.copy()
    b.apply_translation((2.0, 0.0, 0.0))
    c = a.copy()
    c.apply_translation((0.0, 2.0, 0.0))
    ell = trimesh.boolean.union([a, b, c], engine="manifold")
    pts = M.interior_grid(ell, 0.5, offset=(0.25, 0.25, 0.25), margin=0.1)
    assert len(pts) == 3 * 64
    # nothing in the missing quarter x > 1, y > 1
    assert not np.any((pts[:, 0] > 1) & (pts[:, 1] > 1))


def test_interior_random_seeded_inside():
    mesh = M.paper_sphere()
    a = M.interior_random(mesh, 200, seed=3, margin=2.0)
    b = M.interior_random(mesh, 200, seed=3, margin=2.0)
    c = M.interior_random(mesh, 200, seed=4, margin=2.0)
    assert a.shape == (200, 3) and np.array_equal(a, b) and not np.array_equal(a, c)
    assert np.linalg.norm(a, axis=1).max() < 43.0
    assert M.interior_random(mesh, 0, seed=1).shape == (0, 3)
    rng = np.random.default_rng(5)
    assert np.array_equal(M.interior_random(mesh, 10, rng), M.interior_random(mesh, 10, 5))


def test_interior_rejects_open_mesh_and_bad_arguments():
    open_mesh = M.paper_cube()
    open_mesh = trimesh.Trimesh(open_mesh.vertices, open_mesh.faces[1:], process=False)
    with pytest.raises(InputError, match="watertight"):
        M.interior_grid(open_mesh, 10.0)
    with pytest.raises(InputError, match="watertight"):
        M.interior_random(open_mesh, 5, seed=0)
    cube = M.paper_cube()
    for bad in (
        lambda: M.interior_grid(cube, 0.0),
        lambda: M.interior_grid(cube, 10.0, offset=(1, 2)),
        lambda: M.interior_grid(cube, 10.0, margin=-1.0),
        lambda: M.interior_random(cube, -1, seed=0),
        lambda: M.interior_random(cube, 5, seed=0, margin=100.0),
    ):
        with pytest.raises(InputError):
            bad()


def test_surface_distance_matches_trimesh():
    mesh = M.paper_cube()
    pts = np.random.default_rng(0).uniform(-55, 55, (500, 3))
    _, expected, _ = trimesh.proximity.closest_point(mesh, pts)
    got = M._surface_distance(mesh, pts, 8.0)
    near = expected < 8.0
    assert near.sum() > 50
    assert np.allclose(got[near], expected[near], atol=1e-9)
    assert (got[~near] >= 8.0).all()


# ------------------------------------------------------------------ edge rules


@settings(max_examples=40, deadline=None)
@given(st.lists(st.lists(st.integers(0, 30), min_size=3, max_size=3), min_size=1, max_size=40))
def test_edges_from_faces_is_every_triangle_side_once(faces):
    edges = M.edges_from_faces(np.array(faces))
    assert_canonical(edges, 31)
    expected = {
        (min(a, b), max(a, b)) for f in faces for a, b in ((f[0], f[1]), (f[1], f[2]), (f[0], f[2]))
    }
    assert as_set(edges) == {e for e in expected if e[0] != e[1]}


def test_edges_from_faces_paper_meshes_euler():
    for mesh in (M.paper_sphere(), M.paper_cube()):
        edges = M.edges_from_faces(mesh.faces)
        # closed genus-0 triangle mesh: E = 3F / 2 and V - E + F = 2
        assert len(edges) == 3 * len(mesh.faces) // 2
        assert len(mesh.vertices) - len(edges) + len(mesh.faces) == 2
        assert as_set(edges) == as_set(np.sort(mesh.edges_unique, axis=1))


@settings(max_examples=30, deadline=None)
@given(
    st.integers(2, 60),
    st.floats(0.05, 1.5),
    st.integers(0, 2**31 - 1),
)
def test_edges_within_distance_matches_brute_force(n, threshold, seed):
    pts = np.random.default_rng(seed).random((n, 3))
    edges = M.edges_within_distance(pts, threshold)
    assert_canonical(edges, n)
    d = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
    i, j = np.nonzero(np.triu(d < threshold, 1))
    assert as_set(edges) == set(zip(i.tolist(), j.tolist(), strict=True))


def test_edges_within_distance_is_strict():
    pts = np.array([[0.0, 0, 0], [1.0, 0, 0], [2.5, 0, 0]])
    assert M.edges_within_distance(pts, 1.0).shape == (0, 2)
    assert M.edges_within_distance(pts, 1.5).tolist() == [[0, 1]]
    assert M.edges_within_distance(pts, 1.6).tolist() == [[0, 1], [1, 2]]
    with pytest.raises(InputError):
        M.edges_within_distance(pts, 0.0)
    with pytest.raises(InputError):
        M.edges_within_distance(pts[:, :2], 1.0)


def test_tetrahedra_edges_paper_bodies(scene):
    bodies, _ = scene
    for body in bodies:
        pts = np.vstack((body.world_vertices, body.interior))
        mesh = body.world_mesh
        edges = M.edges_from_tetrahedra(pts, mesh)
        assert_canonical(edges, len(pts))
        assert as_set(M.edges_from_faces(mesh.faces)) <= as_set(edges)
        degree = np.bincount(edges.ravel(), minlength=len(pts))
        assert degree.min() >= 3  # every node, interior ones included, is connected
        assert degree[len(body.world_vertices) :].min() >= 4
        # convex bodies: every edge midpoint is inside or on the surface
        mid = pts[edges].mean(axis=1)
        sd = trimesh.proximity.signed_distance(mesh, mid)  # > 0 inside
        assert sd.min() > -1e-6
        tets = M.tetrahedra(pts, mesh)
        corners = pts[tets]
        vol = np.einsum(
            "ij,ij->i",
            corners[:, 1] - corners[:, 0],
            np.cross(corners[:, 2] - corners[:, 0], corners[:, 3] - corners[:, 0]),
        )
        # the kept cells tile the body: total volume equals the mesh's volume
        assert np.isclose(np.abs(vol).sum() / 6.0, mesh.volume, rtol=1e-9)


def test_tetrahedra_edges_respect_concavity():
    a = M.subdivided_box(2.0, 2)
    b = a.copy()
    b.apply_translation((2.0, 0.0, 0.0))
    c = a.copy()
    c.apply_translation((0.0, 2.0, 0.0))
    ell = trimesh.boolean.union([a, b, c], engine="manifold")
    interior = M.interior_grid(ell, 1.0, offset=(0.5, 0.5, 0.5), margin=0.2)
    pts = np.vstack((ell.vertices, interior))
    edges = M.edges_from_tetrahedra(pts, ell)
    assert_canonical(edges, len(pts))
    assert as_set(M.edges_from_faces(ell.faces)) <= as_set(edges)

    # "far outside": the midpoint lies outside by more than a fifth of the edge's length (the
    # centroid rule lets one edge cut the re-entrant corner: 0.25 out on a 1.66 edge, ratio 0.15)
    def worst_ratio(pairs):
        sd = trimesh.proximity.signed_distance(ell, pts[pairs].mean(axis=1))  # > 0 inside
        length = np.linalg.norm(pts[pairs[:, 0]] - pts[pairs[:, 1]], axis=1)
        return float((-sd / length).max())

    assert worst_ratio(edges) < 0.2
    # the unclipped Delaunay tetrahedralisation does join points across the notch
    simplices = Delaunay(pts).simplices
    i, j = np.triu_indices(4, 1)
    all_edges = np.unique(
        np.sort(np.stack((simplices[:, i], simplices[:, j]), -1).reshape(-1, 2), axis=1), axis=0
    )
    assert worst_ratio(all_edges) > 0.3


def test_tetrahedra_requires_mesh_vertices_first():
    cube = M.subdivided_box(2.0, 1)
    pts = np.vstack(([[0.0, 0.0, 0.0]], cube.vertices))
    with pytest.raises(InputError, match="must start with the mesh's 8 vertices"):
        M.edges_from_tetrahedra(pts, cube)
    open_cube = trimesh.Trimesh(cube.vertices, cube.faces[1:], process=False)
    with pytest.raises(InputError, match="watertight"):
        M.edges_from_tetrahedra(cube.vertices, open_cube)


# ------------------------------------------------------------------ fixed regions

P = np.array([[-1.0, 0.5, 0.0], [0.0, -3.0, 45.0], [2.0, 1.0, 50.0], [0.5, 0.0, -1.0]])


@pytest.mark.parametrize(
    "spec, expected",
    [
        ("all", [1, 1, 1, 1]),
        ("none", [0, 0, 0, 0]),
        (" ALL ", [1, 1, 1, 1]),
        ("z >= 45", [0, 1, 1, 0]),
        ("z>45", [0, 0, 1, 0]),
        ("x < 0.5", [1, 1, 0, 0]),
        ("x <= .5", [1, 1, 0, 1]),
        ("y<=-3", [0, 1, 0, 0]),
        ("y > -3e0", [1, 0, 1, 1]),
        ("  z  <  +4.5E1 ", [1, 0, 0, 1]),
        (["z >= 50", "x < -0.5"], [1, 0, 1, 0]),
        (("y<=-3",), [0, 1, 0, 0]),
        ([], [0, 0, 0, 0]),
        (np.array([True, False, False, True]), [1, 0, 0, 1]),
        ([False, True, False, False], [0, 1, 0, 0]),
        (np.array([2, 0, 2]), [1, 0, 1, 0]),
        ([3], [0, 0, 0, 1]),
    ],
)
def test_fixed_mask_accepts(spec, expected):
    mask = M.fixed_mask(P, spec)
    assert mask.dtype == bool and mask.shape == (4,)
    assert mask.astype(int).tolist() == expected


@pytest.mark.parametrize(
    "spec",
    [
        "__import__('os')",
        "__import__('os').system('true')",
        "z >= 45; import os",
        "z >= 45 or True",
        "w > 0",
        "z => 3",
        "z == 3",
        "z >= ",
        "z >= inf",
        "z >= nan",
        "z >= 1e999",
        "Z >= 1",
        "",
        "some",
        ["z >= 1", "all"],
        ["z >= 1", "bogus"],
        np.array([True, False]),
        np.array([0, 4]),
        np.array([-1]),
        np.array([0.0, 1.0]),
        np.array([[0, 1]]),
        None,
        3,
        {"z": 1},
    ],
)
def test_fixed_mask_rejects(spec):
    with pytest.raises(InputError) as info:
        M.fixed_mask(P, spec)
    assert "fixed" in str(info.value)


@settings(max_examples=60, deadline=None)
@given(
    st.sampled_from("xyz"),
    st.sampled_from(["<", "<=", ">", ">="]),
    st.floats(-60, 60, allow_nan=False),
    st.sampled_from(["", " ", "  "]),
)
def test_fixed_mask_half_space_matches_numpy(axis, op, value, space):
    pts = np.random.default_rng(0).uniform(-50, 50, (200, 3))
    pts[:5, "xyz".index(axis)] = value  # points exactly on the plane
    spec = f"{space}{axis}{space}{op}{space}{value!r}{space}"
    coord = pts[:, "xyz".index(axis)]
    expected = {"<": coord < value, "<=": coord <= value, ">": coord > value, ">=": coord >= value}
    assert np.array_equal(M.fixed_mask(pts, spec), expected[op])


def test_fixed_mask_names_spec_and_accepted_forms():
    with pytest.raises(InputError) as info:
        M.fixed_mask(P, "__import__('os')")
    message = str(info.value)
    assert "__import__('os')" in message and '"all"' in message and "half-space" in message


def test_fixed_mask_never_evaluates(monkeypatch):
    def forbidden(*args, **kwargs):
        raise AssertionError("eval/exec must not be used")

    monkeypatch.setattr(builtins, "eval", forbidden)
    monkeypatch.setattr(builtins, "exec", forbidden)
    assert M.fixed_mask(P, "z >= 45").tolist() == [False, True, True, False]
    with pytest.raises(InputError):
        M.fixed_mask(P, "__import__('os')")


# ------------------------------------------------------------------ assembly


def _two_boxes(**kwargs):
    a = M.Body("a", M.subdivided_box(1.0, 1), Material(1.0), fixed="z <= -0.5")
    b = M.Body(
        "b",
        M.subdivided_box(1.0, 2),
        Material(2.0, 0.25),
        interior=np.array([[0.1, 0.0, 0.9], [-0.1, 0.0, 0.9]]),
        translation=(0.0, 0.0, 0.9),
        **kwargs,
    )
    return a, b


def test_assemble_numbering():
    a, b = _two_boxes()
    asm = M.assemble([a, b], edge_rule=("distance", 0.8))
    na, nb = 8, 26 + 2
    assert asm.n_nodes == na + nb and asm.offsets.tolist() == [0, na, na + nb]
    assert asm.object_index.tolist() == [0] * na + [1] * nb
    assert np.array_equal(asm.rest_positions[:na], a.mesh.vertices)
    assert np.allclose(asm.rest_positions[na : na + 26], b.mesh.vertices + (0, 0, 0.9))
    assert np.array_equal(asm.rest_positions[na + 26 :], b.interior)
    assert asm.surface.tolist() == [True] * (na + 26) + [False] * 2
    assert asm.status.tolist()[:na] == [0 if z <= -0.5 else 1 for z in a.mesh.vertices[:, 2]]
    assert asm.status[na:].all()  # b has no fixed region
    assert np.array_equal(asm.faces[: len(a.mesh.faces)], a.mesh.faces)
    assert np.array_equal(asm.faces[len(a.mesh.faces) :], b.mesh.faces + na)
    assert asm.face_object.tolist() == [0] * 12 + [1] * 48
    assert_canonical(asm.internal_edges, asm.n_nodes)
    ends = asm.object_index[asm.internal_edges]
    assert (ends[:, 0] == ends[:, 1]).all()  # internal edges never join two bodies
    assert asm.materials == (a.material, b.material) and asm.names == ("a", "b")
    assert asm.nodes_of("b").tolist() == list(range(na, na + nb))
    with pytest.raises(ValueError):
        asm.status[0] = 1  # read-only


def test_assemble_edge_rules():
    a, b = _two_boxes()
    na = 8
    faces_only = M.assemble([a, M.Body("b", b.mesh, b.material, translation=(0, 0, 0.9))])
    assert as_set(faces_only.internal_edges) == as_set(M.edges_from_faces(faces_only.faces))
    tets = M.assemble([a, b], edge_rule="tetrahedra")
    surface_edges = as_set(M.edges_from_faces(tets.faces))
    assert surface_edges < as_set(tets.internal_edges)
    interior_ids = np.flatnonzero(~tets.surface)
    assert np.isin(interior_ids, tets.internal_edges).all()
    # the body's own rule is used when assemble is given none; an explicit rule wins
    a2 = M.Body(a.name, a.mesh, a.material, fixed=a.fixed, edge_rule="tetrahedra")
    _, b2 = _two_boxes(edge_rule="tetrahedra")
    assert np.array_equal(M.assemble([a2, b2]).internal_edges, tets.internal_edges)
    far = M.assemble([a2, b2], edge_rule=("distance", 10.0))
    assert len(far.internal_edges) == 8 * 7 // 2 + 28 * 27 // 2
    assert far.internal_edges[:, 0].min() == 0 and (far.internal_edges < na + 28).all()


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda a, b: M.assemble([a]), "at least 2"),
        (lambda a, b: M.assemble([a, M.Body("a", b.mesh, b.material)]), "unique"),
        (lambda a, b: M.assemble([a, "b"]), "must be a Body"),
        (lambda a, b: M.assemble(iter([a, b])), "list or tuple"),
        (lambda a, b: M.assemble([a, b]), "body 'b'.*'faces' joins surface vertices only"),
        (lambda a, b: M.assemble([a, b], edge_rule="polyhedra"), "edge_rule"),
        (lambda a, b: M.assemble([a, b], edge_rule=("distance", -1)), "edge_rule"),
        (lambda a, b: M.assemble([a, M.Body("c", b.mesh, b.material, fixed=[99])]), "body 'c'"),
    ],
)
def test_assemble_validation(make, match):
    a, b = _two_boxes()
    with pytest.raises(InputError, match=match):
        make(a, b)


def test_assemble_requires_watertight_meshes():
    a, _ = _two_boxes()
    cube = M.subdivided_box(1.0, 2)
    open_cube = trimesh.Trimesh(cube.vertices, cube.faces[2:], process=False)
    holed = M.Body("holed", open_cube, Material(1.0))
    assert M.assemble([a, holed]).n_nodes == 8 + 26  # faces rule: fine
    with pytest.raises(InputError, match="body 'holed'.*watertight.*tetrahedra"):
        M.assemble([a, holed], edge_rule="tetrahedra")
    with_points = M.Body("holed", open_cube, Material(1.0), interior=[[0.0, 0.0, 0.0]])
    with pytest.raises(InputError, match="body 'holed'.*watertight when interior"):
        M.assemble([a, with_points], edge_rule=("distance", 1.0))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"name": ""}, "name"),
        ({"translation": (0, 0)}, "translation"),
        ({"translation": (0, 0, float("nan"))}, "translation"),
        ({"translation": "abc"}, "translation"),
        ({"material": 1.0}, "material"),
        ({"mesh": np.zeros((4, 3))}, "mesh"),
        ({"interior": np.zeros((3, 2))}, "interior"),
        ({"fixed": "z >> 3"}, "body 'x'.*fixed"),
        ({"edge_rule": "faces!"}, "edge_rule"),
    ],
)
def test_body_validation(kwargs, match):
    args = {"name": "x", "mesh": M.subdivided_box(1.0, 1), "material": Material(1.0)}
    args.update(kwargs)
    with pytest.raises(InputError, match=match):
        M.Body(**args)


# ------------------------------------------------------------------ the paper's scene


def test_paper_scene_placement_and_fixed_counts(scene):
    bodies, asm = scene
    sphere, cube = bodies
    assert asm.names == ("sphere", "cube")
    assert sphere.translation == M.PAPER_SPHERE_CENTRE == (0.0, 0.0, -29.7)
    assert cube.translation == M.PAPER_CUBE_CENTRE == (0.0, 0.0, 45.0)
    assert asm.n_nodes == 1026 + 160 + 1538 + 512 == 3236
    s, c = asm.object_index == 0, asm.object_index == 1
    # overlap: the sphere's top reaches 15.3 = 17 % of its diameter above the cube's bottom
    overlap = asm.rest_positions[s, 2].max() - asm.rest_positions[c, 2].min()
    assert np.isclose(overlap, 15.3) and np.isclose(overlap / 90.0, 0.17)
    # mobile nodes: 593 sphere and 993 cube (surface + interior)
    assert asm.status[s].sum() == 593 and asm.status[c].sum() == 993
    # of which surface vertices: 513 and 737; interior points: 80 and 256
    assert asm.status[s & asm.surface].sum() == 513 and asm.status[c & asm.surface].sum() == 737
    assert asm.status[s & ~asm.surface].sum() == 80 and asm.status[c & ~asm.surface].sum() == 256
    # fixed halves: sphere below its centre, cube above its centre
    assert (asm.rest_positions[s & (asm.status == 0), 2] <= -29.7).all()
    assert (asm.rest_positions[c & (asm.status == 0), 2] >= 45.0).all()
    assert asm.materials == (Material(3.0, 0.0), Material(1.0, 0.0))


def test_paper_scene_initial_penetration(scene):
    bodies, _ = scene
    sphere, cube = (b.world_mesh for b in bodies)
    s_in = cube.contains(sphere.vertices)
    c_in = sphere.contains(cube.vertices)
    assert s_in.sum() == 257 and c_in.sum() == 113
    # depth below the other surface: at most the 15.3 overlap (the sphere's pole)
    depth_s = trimesh.proximity.signed_distance(cube, sphere.vertices[s_in])
    depth_c = trimesh.proximity.signed_distance(sphere, cube.vertices[c_in])
    assert depth_s.min() > 0 and depth_c.min() > 0
    assert np.isclose(depth_s.max(), 15.3) and 15.2 < depth_c.max() <= 15.3 + 1e-9
    # the "15.7 deep" of the notes is vertex to vertex: each penetrating sphere vertex to the cube
    # vertex nearest to where its ray towards the sphere's centre leaves the cube (section 3's
    # radial correspondences); vertex grids do not match, so it exceeds the surface depth
    centre = np.asarray(M.PAPER_SPHERE_CENTRE)
    origins = sphere.vertices[s_in]
    directions = centre - origins
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    hits, ray_ids, _ = cube.ray.intersects_location(origins, directions, multiple_hits=False)
    assert len(ray_ids) == 257
    nearest = cKDTree(cube.vertices).query(hits)[1]
    radial_depth = np.linalg.norm(cube.vertices[nearest] - origins[ray_ids], axis=1)
    assert np.isclose(radial_depth.max(), 15.69, atol=0.01)


def test_paper_scene_variants():
    sphere, cube = M.paper_scene(rigid_sphere=True, interior=False, edge_rule="faces")
    assert sphere.fixed == "all" and sphere.interior is None and cube.interior is None
    asm = M.assemble([sphere, cube])
    assert asm.status[asm.object_index == 0].sum() == 0
    assert asm.status[asm.object_index == 1].sum() == 737
    assert len(asm.internal_edges) == 3072 + 4608  # 3F/2 per body
    with pytest.raises(InputError, match="interior=False"):
        M.paper_scene(edge_rule="faces")
    with pytest.raises(InputError):
        M.paper_scene(k_sphere=0.0)
    s2, _ = M.paper_scene(k_sphere=6.0, k_cube=2.0, h=0.3, interior=False)
    assert s2.material == Material(6.0, 0.3)


def test_paper_scene_tetrahedra_network(scene):
    _, asm = scene
    assert_canonical(asm.internal_edges, asm.n_nodes)
    degree = np.bincount(asm.internal_edges.ravel(), minlength=asm.n_nodes)
    assert degree.min() >= 3
    # no interior point is joined to an excessive number of neighbours (a point exactly at the
    # sphere's centre, cospherical with all 1026 surface vertices, got 77)
    assert degree[~asm.surface].max() < 60
    assert 15_000 < len(asm.internal_edges) < 22_000


def test_paper_scene_and_assembly_are_fast_and_deterministic(scene):
    t0 = time.perf_counter()
    asm = M.assemble(M.paper_scene())
    assert time.perf_counter() - t0 < 5.0
    _, first = scene
    assert np.array_equal(asm.internal_edges, first.internal_edges)
    assert np.array_equal(asm.rest_positions, first.rest_positions)


# ------------------------------------------------------------------ the cylinder


@pytest.mark.parametrize("segments, sections, cap_rings", [(3, 1, 1), (12, 4, 2), (28, 16, 4)])
def test_cylinder_counts_closed_outward(segments, sections, cap_rings):
    m = M.cylinder(2.0, 5.0, segments, sections, cap_rings)
    s, n, c = segments, sections, cap_rings
    assert len(m.vertices) == s * (n + 1) + 2 * (s * (c - 1) + 1)
    assert len(m.faces) == 2 * s * n + 2 * s * (2 * c - 1)
    assert_closed_outward(m)
    assert m.euler_number == 2
    polygon = 0.5 * s * 2.0**2 * np.sin(2 * np.pi / s)
    assert m.volume == pytest.approx(polygon * 5.0, rel=1e-12)
    np.testing.assert_allclose(m.bounds[:, 2], [-2.5, 2.5])
    # the side's vertices on the radius, rings evenly along z
    side = m.vertices[: s * (n + 1)]
    np.testing.assert_allclose(np.hypot(side[:, 0], side[:, 1]), 2.0)
    np.testing.assert_allclose(np.unique(side[:, 2]), np.linspace(-2.5, 2.5, n + 1))


def test_cylinder_rims_are_sharp():
    s, n = 16, 3
    m = M.cylinder(1.0, 3.0, segments=s, sections=n, cap_rings=3)
    angles = np.degrees(m.face_adjacency_angles)
    rims = np.r_[0:s, n * s : (n + 1) * s]  # the side's first and last rings
    rim = np.isin(m.face_adjacency_edges, rims).all(axis=1)
    assert rim.sum() == 2 * s  # the rim edges of both caps, between a side and a cap triangle
    np.testing.assert_allclose(angles[rim], 90.0)
    assert (angles[~rim] < 360 / s + 1e-9).all()  # elsewhere at most one facet's turn


@pytest.mark.parametrize(
    "kwargs",
    [
        {"radius": 0.0},
        {"height": -1.0},
        {"segments": 2},
        {"sections": 0},
        {"cap_rings": 0},
        {"segments": 4.5},
        {"radius": float("inf")},
    ],
)
def test_cylinder_rejects_bad_input(kwargs):
    name = next(iter(kwargs))
    with pytest.raises(InputError, match=rf"^{name}"):
        M.cylinder(**kwargs)
