"""dynnet.collision.geometry: each fast kernel equals its naive reference (trimesh's style)."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from dynnet.collision import geometry as g
from dynnet.collision.geometry import backends, winding
from dynnet.errors import InputError

HAS_IGL = g._igl_fast_winding() is not None
needs_igl = pytest.mark.skipif(not HAS_IGL, reason="libigl not installed")


# --- random meshes ------------------------------------------------------------------------------


def transformed_mesh(kind: str, seed: int) -> trimesh.Trimesh:
    """An icosphere or a subdivided box, randomly scaled, rotated and translated."""
    rng = np.random.default_rng(seed)
    if kind == "sphere":
        mesh = trimesh.creation.icosphere(subdivisions=int(rng.integers(1, 3)))
    else:
        mesh = trimesh.creation.box(extents=rng.uniform(0.5, 2.0, 3))
        for _ in range(int(rng.integers(0, 3))):
            mesh = mesh.subdivide()
    matrix = np.eye(4)
    matrix[:3, :3] = Rotation.random(random_state=seed).as_matrix() * rng.uniform(0.5, 3.0)
    matrix[:3, 3] = rng.uniform(-5, 5, 3)
    mesh.apply_transform(matrix)
    return mesh


def query_points(mesh: trimesh.Trimesh, seed: int, n: int = 60) -> np.ndarray:
    """Points in and around the mesh's box, plus its own vertices and some far away."""
    rng = np.random.default_rng(seed + 1)
    lo, hi = mesh.bounds
    pad = 0.3 * (hi - lo)
    box = rng.uniform(lo - pad, hi + pad, (n, 3))
    far = mesh.centroid + rng.normal(size=(5, 3)) * 10 * np.ptp(mesh.bounds, axis=0).max()
    return np.vstack([box, mesh.vertices[:: max(1, len(mesh.vertices) // 10)], far])


meshes = st.builds(transformed_mesh, st.sampled_from(["sphere", "box"]), st.integers(0, 2**31 - 1))
seeds = st.integers(0, 2**31 - 1)


def mesh_scale(mesh) -> float:
    return float(np.linalg.norm(np.ptp(mesh.vertices, axis=0)))


# --- winding numbers ----------------------------------------------------------------------------


@needs_igl
@settings(max_examples=25)
@given(mesh=meshes, seed=seeds)
def test_fast_winding_number_equals_exact_away_from_the_surface(mesh, seed):
    points = query_points(mesh, seed)
    exact = g.winding_number_exact(points, mesh.vertices, mesh.faces)
    fast = g.winding_number(points, mesh.vertices, mesh.faces, backend="igl")
    # Off the surface (where both are 1/2 up to rounding) the approximation is within tolerance.
    _, _, _, d2 = g.closest_points_brute_force(points, mesh.vertices, mesh.faces)
    away = np.sqrt(d2) > 1e-3 * mesh_scale(mesh)
    assert away.sum() > 50
    np.testing.assert_allclose(fast[away], exact[away], rtol=0, atol=g.WINDING_TOLERANCE)


@settings(max_examples=20)
@given(mesh=meshes, seed=seeds)
def test_exact_winding_number_is_the_containment_indicator(mesh, seed):
    points = query_points(mesh, seed)
    exact = g.winding_number_exact(points, mesh.vertices, mesh.faces)
    _, _, _, d2 = g.closest_points_brute_force(points, mesh.vertices, mesh.faces)
    clear = np.sqrt(d2) > 1e-6 * mesh_scale(mesh)
    # Integer (0 or 1) away from the surface, and 1 exactly where trimesh says "inside".
    np.testing.assert_allclose(exact[clear], np.round(exact[clear]), atol=1e-9)
    expected = mesh.contains(points[clear])
    np.testing.assert_array_equal(exact[clear] > 0.5, expected)


def test_winding_number_on_the_surface_is_one_half():
    box = trimesh.creation.box()
    w = g.winding_number_exact([[0.5, 0.1, 0.2], [0.0, 0.0, 0.5]], box.vertices, box.faces)
    np.testing.assert_allclose(w, 0.5, atol=1e-12)


def test_winding_number_counts_nested_and_reversed_shells():
    outer = trimesh.creation.icosphere(subdivisions=2, radius=2.0)
    inner = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
    vertices = np.vstack([outer.vertices, inner.vertices])
    both = np.vstack([outer.faces, inner.faces + len(outer.vertices)])
    hollow = np.vstack([outer.faces, inner.faces[:, ::-1] + len(outer.vertices)])
    points = [[0, 0, 0], [1.5, 0, 0], [3, 0, 0]]
    np.testing.assert_allclose(g.winding_number_exact(points, vertices, both), [2, 1, 0], atol=1e-9)
    np.testing.assert_allclose(
        g.winding_number_exact(points, vertices, hollow), [0, 1, 0], atol=1e-9
    )


def test_exact_winding_number_chunks_give_the_same_answer(monkeypatch):
    mesh = transformed_mesh("sphere", 3)
    points = query_points(mesh, 3)
    whole = g.winding_number_exact(points, mesh.vertices, mesh.faces)
    monkeypatch.setattr(winding, "_CHUNK_PAIRS", 7)  # a few points per chunk
    np.testing.assert_allclose(
        g.winding_number_exact(points, mesh.vertices, mesh.faces), whole, rtol=0, atol=1e-12
    )


# --- ray crossings ------------------------------------------------------------------------------


@settings(max_examples=25)
@given(mesh=meshes, seed=seeds)
def test_ray_crossings_equal_the_exact_winding_number(mesh, seed):
    points = query_points(mesh, seed, n=150)
    exact = g.winding_number_exact(points, mesh.vertices, mesh.faces)
    _, _, _, d2 = g.closest_points_brute_force(points, mesh.vertices, mesh.faces)
    off = np.sqrt(d2) > 1e-9 * mesh_scale(mesh)
    crossings = g.winding_crossings(points, mesh.vertices, mesh.faces)
    assert crossings.dtype.kind == "i"
    np.testing.assert_array_equal(crossings[off], np.round(exact[off]).astype(int))


def test_ray_crossings_on_grid_aligned_points_of_an_axis_aligned_box():
    # Points on the box's own grid lines (the same x, y as its vertices): a ray along an axis would
    # run through edges and vertices; the generic ray and the top-left rule count them once.
    box = trimesh.creation.box(extents=(2, 2, 2))
    for _ in range(2):
        box = box.subdivide()
    grid = np.arange(-1.5, 1.51, 0.25)
    points = np.stack(np.meshgrid(grid, grid, grid, indexing="ij"), axis=-1).reshape(-1, 3)
    points = points[np.all(np.abs(np.abs(points) - 1) > 1e-9, axis=1)]  # not on the surface
    expected = np.all(np.abs(points) < 1, axis=1).astype(int)
    np.testing.assert_array_equal(g.winding_crossings(points, box.vertices, box.faces), expected)
    # Reversed faces: the winding number changes sign.
    np.testing.assert_array_equal(
        g.winding_crossings(points, box.vertices, box.faces[:, ::-1]), -expected
    )


def test_ray_crossings_count_overlapping_shells():
    a = trimesh.creation.icosphere(subdivisions=2)
    b = trimesh.creation.icosphere(subdivisions=2)
    b.apply_translation([1.0, 0.3, 0.1])
    mesh = trimesh.util.concatenate([a, b])  # closed, self-intersecting
    assert g.is_closed(mesh.faces)
    points = [[0.5, 0.15, 0.05], [-0.5, 0, 0], [1.5, 0.3, 0.1], [3, 0, 0]]
    np.testing.assert_array_equal(
        g.winding_crossings(points, mesh.vertices, mesh.faces), [2, 1, 1, 0]
    )
    np.testing.assert_array_equal(
        g.inside(points, mesh.vertices, mesh.faces), [True, True, True, False]
    )


def test_inside_auto_uses_winding_numbers_on_an_open_mesh(monkeypatch):
    sphere = trimesh.creation.icosphere(subdivisions=2)
    open_faces = sphere.faces[1:]  # one triangle missing
    assert g.is_closed(sphere.faces) and not g.is_closed(open_faces)
    assert g.resolve_backend("auto", closed=True) == "crossings"
    assert g.resolve_backend("auto", closed=False) in ("igl", "numpy")
    called = []
    monkeypatch.setattr(
        winding, "_crossings", lambda *a: called.append(1) or np.zeros(len(a[0]), int)
    )
    got = g.inside([[0, 0, 0], [0, 0, 3]], sphere.vertices, open_faces)
    np.testing.assert_array_equal(got, [True, False])
    assert called == []
    g.inside([[0, 0, 0]], sphere.vertices, sphere.faces)
    assert called == [1]


# --- inside -------------------------------------------------------------------------------------


@pytest.mark.parametrize("backend", g.available_backends())
@pytest.mark.parametrize("cull", [True, False])
def test_inside_is_correct_for_points_clearly_in_or_out_of_a_sphere(backend, cull):
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=2.0)
    sphere.apply_translation([1, -2, 3])
    rng = np.random.default_rng(0)
    directions = rng.normal(size=(300, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    radii = np.concatenate([rng.uniform(0, 1.9, 150), rng.uniform(2.05, 6, 150)])
    points = np.array([1, -2, 3]) + directions * radii[:, None]
    got = g.inside(points, sphere.vertices, sphere.faces, backend=backend, cull=cull)
    np.testing.assert_array_equal(got, radii < 2)


@pytest.mark.parametrize("backend", g.available_backends())
def test_inside_is_correct_for_points_clearly_in_or_out_of_a_box(backend):
    box = trimesh.creation.box(extents=(2, 4, 6))
    for _ in range(2):
        box = box.subdivide()
    rng = np.random.default_rng(1)
    points = rng.uniform(-4, 4, (400, 3))
    margin = np.min(np.abs(np.abs(points) - [1, 2, 3]), axis=1)
    points = points[margin > 0.05]
    expected = np.all(np.abs(points) < [1, 2, 3], axis=1)
    assert 20 < expected.sum() < len(points) - 20
    got = g.inside(points, box.vertices, box.faces, backend=backend)
    np.testing.assert_array_equal(got, expected)


def test_inside_culls_points_outside_the_bounding_box(monkeypatch):
    box = trimesh.creation.box()
    seen = []

    def spy(points, vertices, faces):
        seen.append(len(points))
        return np.zeros(len(points))

    monkeypatch.setattr(winding, "winding_number_exact", spy)
    points = [[0, 0, 0], [0.4, 0, 0], [5, 0, 0], [0, -5, 0]]
    g.inside(points, box.vertices, box.faces, backend="numpy")
    assert seen == [2]
    g.inside(points, box.vertices, box.faces, backend="numpy", cull=False)
    assert seen == [2, 4]


def test_inside_uses_only_the_vertices_the_faces_use():
    # A far-away unused vertex must not enlarge the culling box or change the answer.
    box = trimesh.creation.box()
    vertices = np.vstack([box.vertices, [[100.0, 100, 100]]])
    points = [[0, 0, 0], [50, 50, 50]]
    for backend in g.available_backends():
        np.testing.assert_array_equal(
            g.inside(points, vertices, box.faces, backend=backend), [True, False]
        )


def test_inside_with_no_faces_or_points_is_empty():
    assert g.inside(np.zeros((0, 3)), np.zeros((3, 3)), [[0, 1, 2]]).shape == (0,)
    assert not g.inside([[0, 0, 0]], np.zeros((3, 3)), np.zeros((0, 3), int)).any()


@pytest.mark.parametrize(
    "call",
    [
        lambda: g.inside([[0, 0]], np.zeros((3, 3)), [[0, 1, 2]]),
        lambda: g.inside([[0, 0, np.nan]], np.zeros((3, 3)), [[0, 1, 2]]),
        lambda: g.inside([[0, 0, 0]], np.zeros((3, 3)), [[0, 1, 3]]),
        lambda: g.inside([[0, 0, 0]], np.zeros((3, 3)), [[0.0, 1, 2]]),
        lambda: g.inside([[0, 0, 0]], np.zeros((3, 3)), [[0, 1, 2]], backend="magic"),
        lambda: g.winding_number([[0, 0, 0]], np.zeros((3, 3)), [[0, 1, 2]], backend="x"),
        lambda: g.closest_points_on_triangles([[0, 0, 0]], np.zeros((3, 3)), np.zeros((0, 3))),
        lambda: g.closest_points_on_triangles(
            [[0, 0, 0]], np.eye(3), [[0, 1, 2]], candidate_faces=[[1]], backend="numpy"
        ),
    ],
)
def test_bad_input_raises_input_error(call):
    with pytest.raises(InputError):
        call()


def test_without_libigl_everything_falls_back_to_numpy(monkeypatch):
    monkeypatch.setattr(backends, "_igl_fast_winding", lambda: None)
    monkeypatch.setattr(backends, "_igl_point_mesh_distance", lambda: None)
    assert "igl" not in g.available_backends()
    sphere = trimesh.creation.icosphere(subdivisions=1)
    points = [[0, 0, 0], [0, 0, 2]]
    np.testing.assert_allclose(
        g.winding_number(points, sphere.vertices, sphere.faces), [1, 0], atol=1e-9
    )
    with pytest.raises(InputError, match="libigl is not installed"):
        g.winding_number(points, sphere.vertices, sphere.faces, backend="igl")
    with pytest.raises(InputError, match="not installed"):
        g.inside(points, sphere.vertices, sphere.faces, backend="igl")
    face, _, _, d2 = g.closest_points_on_triangles(points, sphere.vertices, sphere.faces)
    assert face.shape == (2,) and d2[1] > 0.9


def test_package_imports_and_detects_without_libigl_and_embreex():
    script = textwrap.dedent(
        """
        import sys
        class Block:
            def find_spec(self, name, path=None, target=None):
                if name.split(".")[0] in ("igl", "embreex"):
                    raise ImportError("blocked: " + name)
        sys.meta_path.insert(0, Block())
        import numpy as np, trimesh
        from dynnet.collision import geometry, detectors
        from dynnet.collision.base import Topology
        found = geometry.available_backends()
        assert found == ("crossings", "numpy"), found
        a = trimesh.creation.box()
        b = trimesh.creation.box(transform=trimesh.transformations.translation_matrix(
            [0.2, 0.1, 0.8]))
        topo = Topology(np.repeat([0, 1], 8), np.vstack([a.faces, b.faces + 8]),
                        np.repeat([0, 1], 12), np.ones(16, bool))
        cv = detectors.NearestVertexDetector()(np.vstack([a.vertices, b.vertices]), topo)
        print(sorted(cv.as_mapping().items()))
        """
    )
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=60, check=False
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[(7, frozenset({8})), (8, frozenset({7}))]"


# --- closest points -----------------------------------------------------------------------------


def check_closest(result, reference, points, vertices, faces):
    """Same distances; each answer's point lies on its face at that distance.

    (The face itself may differ on ties: a point nearest to a shared edge or vertex.)
    """
    face, bary, closest, d2 = result
    scale = float(np.linalg.norm(np.ptp(vertices, axis=0)))
    tol = g.DISTANCE_TOLERANCE * scale**2
    np.testing.assert_allclose(d2, reference[3], rtol=1e-9, atol=tol)
    assert np.all(bary >= -1e-12) and np.allclose(bary.sum(axis=1), 1.0)
    tri = np.asarray(vertices)[np.asarray(faces)[face]]
    np.testing.assert_allclose(np.einsum("qj,qjx->qx", bary, tri), closest, atol=1e-9 * scale)
    np.testing.assert_allclose(((points - closest) ** 2).sum(axis=1), d2, rtol=1e-9, atol=tol)


@pytest.mark.parametrize("backend", ["numpy"] + (["igl"] if HAS_IGL else []))
@settings(max_examples=25)
@given(mesh=meshes, seed=seeds)
def test_closest_points_equal_brute_force(backend, mesh, seed):
    points = query_points(mesh, seed)
    reference = g.closest_points_brute_force(points, mesh.vertices, mesh.faces)
    fast = g.closest_points_on_triangles(points, mesh.vertices, mesh.faces, backend=backend)
    check_closest(fast, reference, points, mesh.vertices, mesh.faces)


@settings(max_examples=15)
@given(mesh=meshes, seed=seeds)
def test_closest_points_with_any_hints_are_still_exact(mesh, seed):
    rng = np.random.default_rng(seed)
    points = query_points(mesh, seed)
    hints = rng.integers(0, len(mesh.faces), (len(points), 3))
    reference = g.closest_points_brute_force(points, mesh.vertices, mesh.faces)
    fast = g.closest_points_on_triangles(
        points, mesh.vertices, mesh.faces, candidate_faces=hints, backend="numpy"
    )
    check_closest(fast, reference, points, mesh.vertices, mesh.faces)
    # The true answer as a hint gives the same result.
    again = g.closest_points_on_triangles(
        points, mesh.vertices, mesh.faces, candidate_faces=reference[0][:, None], backend="numpy"
    )
    np.testing.assert_allclose(again[3], reference[3], rtol=1e-9, atol=1e-12)


def test_closest_points_on_mixed_triangle_sizes_are_exact():
    # A UV sphere has tiny triangles at the poles and large ones at the equator; a box next to it
    # adds far-away large ones: the search radius must use each triangle's own size correctly.
    sphere = trimesh.creation.uv_sphere(radius=45, count=(33, 16))
    box = trimesh.creation.box(extents=(90, 90, 90))
    box.apply_translation([0, 0, 120])
    mesh = trimesh.util.concatenate([sphere, box])
    rng = np.random.default_rng(5)
    points = np.vstack([rng.uniform(-60, 60, (150, 3)), [[0, 0, 40], [0, 0, 0], [0, 0, 60]]])
    reference = g.closest_points_brute_force(points, mesh.vertices, mesh.faces)
    fast = g.closest_points_on_triangles(points, mesh.vertices, mesh.faces, backend="numpy")
    check_closest(fast, reference, points, mesh.vertices, mesh.faces)


def test_closest_point_regions_of_one_triangle():
    a, b, c = np.array([0.0, 0, 0]), np.array([2.0, 0, 0]), np.array([0.0, 2, 0])
    cases = {
        (0.5, 0.5, 3.0): ([0.5, 0.25, 0.25], [0.5, 0.5, 0]),  # face
        (-1.0, -1.0, 0.0): ([1, 0, 0], [0, 0, 0]),  # vertex A
        (3.0, -1.0, 1.0): ([0, 1, 0], [2, 0, 0]),  # vertex B
        (-1.0, 3.0, 0.0): ([0, 0, 1], [0, 2, 0]),  # vertex C
        (1.0, -2.0, 0.0): ([0.5, 0.5, 0], [1, 0, 0]),  # edge AB
        (-2.0, 1.0, 0.0): ([0.5, 0, 0.5], [0, 1, 0]),  # edge AC
        (2.0, 2.0, 0.0): ([0, 0.5, 0.5], [1, 1, 0]),  # edge BC
    }
    points = np.array(list(cases))
    n = len(points)
    bary, closest = g.point_triangle_closest(points, *(np.tile(x, (n, 1)) for x in (a, b, c)))
    np.testing.assert_allclose(bary, [v[0] for v in cases.values()], atol=1e-12)
    np.testing.assert_allclose(closest, [v[1] for v in cases.values()], atol=1e-12)


@settings(max_examples=30)
@given(seed=seeds, degenerate=st.booleans())
def test_point_triangle_closest_beats_every_sample_of_the_triangle(seed, degenerate):
    rng = np.random.default_rng(seed)
    tri = rng.normal(size=(3, 3))
    if degenerate:  # collinear corners: a segment
        tri[2] = tri[0] + rng.uniform(-2, 2) * (tri[1] - tri[0])
    p = rng.normal(size=(1, 3)) * 2
    bary, closest = g.point_triangle_closest(p, tri[0:1], tri[1:2], tri[2:3])
    best = np.sum((p - closest) ** 2)
    w = rng.dirichlet(np.ones(3), 4000)
    w = np.vstack([w, np.eye(3), [[0.5, 0.5, 0], [0, 0.5, 0.5], [0.5, 0, 0.5]]])
    samples = w @ tri
    assert best <= np.min(np.sum((samples - p) ** 2, axis=1)) + 1e-12
    assert np.all(bary >= -1e-12) and abs(bary.sum() - 1) < 1e-12
    np.testing.assert_allclose(bary[0] @ tri, closest[0], atol=1e-9)
