"""The certificate's exact geometry kernels against brute-force and exact rational references.

References: ``dynnet.testing.checks`` (generalised winding numbers, brute-force point-mesh
distances, proper segment-triangle crossings; plain numpy, used in tests only) where a float
decision is clear, and exact rational brute force written here (a ray in a random direction for
the winding number, barycentric coordinates and line clipping for segment-triangle contact) where
it is not: points on vertices and edges, rays through them, segments through vertices, edges and
along faces, meshes moved by 1e6.
"""

from __future__ import annotations

import ast
import itertools
import types
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
import trimesh
from hypothesis import given
from hypothesis import strategies as st

from dynnet.certificate import geometry
from dynnet.certificate.geometry import (
    check_closed,
    distance_to_surface,
    edge_triangle_crossings,
    inside,
    surface_edges,
    winding_number,
)
from dynnet.testing.checks.geometry import (
    point_mesh_distance,
    segments_cross_triangles,
    winding_numbers,
)
from dynnet.testing.checks.state import load_state
from dynnet.testing.checks.surfaces import no_vertex_inside, surface_crossings

SOLVER_MODULES = (
    "dynnet.collision",
    "dynnet.contact",
    "dynnet.solve.engines",
    "dynnet.solve.scheduler",
    "dynnet.solve.direct",
    "dynnet.formulas",
    "dynnet.testing",
)

KINDS = ("box", "icosphere", "cylinder")


def primitive(kind: str, subdivisions: int = 1) -> trimesh.Trimesh:
    if kind == "box":
        return trimesh.creation.box()
    if kind == "icosphere":
        return trimesh.creation.icosphere(subdivisions=subdivisions, radius=0.6)
    return trimesh.creation.cylinder(radius=0.5, height=1.0, sections=8)


def placed(kind: str, seed: int, offset: float, subdivisions: int = 1) -> trimesh.Trimesh:
    """A primitive under a random rotation (seeded RandomState), moved by ``offset`` along a
    random direction."""
    rs = np.random.RandomState(seed)
    mesh = primitive(kind, subdivisions)
    mesh.apply_transform(trimesh.transformations.random_rotation_matrix(rand=rs.rand(3)))
    mesh.apply_translation(offset * rs.uniform(-1.0, 1.0, 3))
    return mesh


# --- exact rational references ------------------------------------------------------------------

#: the displacement of the inside test's rule, p + (t, t**2, t**3), realised with t = 2**-300:
#: far smaller than any gap the test meshes' float coordinates can make
T = Fraction(1, 2**300)


def displaced(point) -> tuple[Fraction, Fraction, Fraction]:
    x, y, z = (Fraction(float(c)) for c in point)
    return x + T, y + T**2, z + T**3


def _sub(u, v):
    return (u[0] - v[0], u[1] - v[1], u[2] - v[2])


def _cross(u, v):
    return (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])


def _dot(u, v):
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


def exact_winding(point, vertices, faces, seed: int = 0) -> int:
    """Winding number of a rational point by signed crossings of a ray in a random rational
    direction, in exact arithmetic (retrying another direction when the ray meets an edge)."""
    V = [tuple(Fraction(float(c)) for c in v) for v in vertices]
    rng = np.random.default_rng(seed)
    for _ in range(20):
        d = tuple(Fraction(int(rng.integers(-(10**9), 10**9)), 10**9) for _ in range(3))
        total, degenerate = 0, False
        for f in faces:
            a, b, c = (_sub(V[i], point) for i in f)
            sides = [_dot(d, _cross(a, b)), _dot(d, _cross(b, c)), _dot(d, _cross(c, a))]
            if (max(sides) > 0 and min(sides) < 0) or all(s == 0 for s in sides):
                continue  # the ray's line misses the triangle (or the triangle has no area)
            if 0 in sides:
                degenerate = True
                break
            n = _cross(_sub(b, a), _sub(c, a))
            along, offset = _dot(d, n), _dot(a, n)
            assert offset != 0, "the reference point lies on a face"
            if (offset > 0) == (along > 0):  # the crossing is ahead of the point
                total += 1 if along > 0 else -1
        if not degenerate:
            return total
    raise AssertionError("no non-degenerate ray direction found")


def exact_meets(p, q, a, b, c) -> bool:
    """Whether the closed segment pq meets the closed triangle abc (non-degenerate), exactly:
    barycentric coordinates of the plane crossing, or clipping a coplanar segment by the
    triangle's three inner half-planes."""
    p, q, a, b, c = (tuple(Fraction(float(x)) for x in v) for v in (p, q, a, b, c))
    n = _cross(_sub(b, a), _sub(c, a))
    assert n != (0, 0, 0), "the reference needs triangles of nonzero area"
    sp, sq = _dot(_sub(p, a), n), _dot(_sub(q, a), n)
    if sp * sq > 0:
        return False
    d = _sub(q, p)
    if sp != 0 or sq != 0:
        s = sp / (sp - sq)
        x = tuple(p[k] + s * d[k] for k in range(3))
        return all(
            _dot(_cross(_sub(u, x), _sub(v, x)), n) >= 0 for u, v in ((b, c), (c, a), (a, b))
        )
    low, high = Fraction(0), Fraction(1)
    for r, s in ((a, b), (b, c), (c, a)):
        inward = _cross(n, _sub(s, r))
        start, rate = _dot(inward, _sub(p, r)), _dot(inward, d)
        if rate == 0:
            if start < 0:
                return False
        elif rate > 0:
            low = max(low, -start / rate)
        else:
            high = min(high, -start / rate)
    return low <= high


def all_pairs(va, edges, vb, faces):
    """Rows (edge, face) of every pair, and the corners of each, for brute force."""
    pairs = np.array(list(itertools.product(range(len(edges)), range(len(faces)))))
    e, f = edges[pairs[:, 0]], faces[pairs[:, 1]]
    return pairs, va[e[:, 0]], va[e[:, 1]], vb[f[:, 0]], vb[f[:, 1]], vb[f[:, 2]]


def float_classes(p0, p1, a, b, c) -> tuple[np.ndarray, np.ndarray]:
    """(proper, unclear) per pair by float orientations of coordinate differences: proper
    crossings and clear misses by a margin of 1e-9 L**3 (L the configuration's size; the
    differences of coordinates near 1e6 are exact, so the error is far below it), the rest
    (touching, coplanar, within the margin of either) unclear."""

    def orient(a, b, c, d):
        return np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a)

    size = max(float(np.abs(x - a).max()) for x in (p0, p1, b, c))
    tol = 1e-9 * size**3
    s0, s1 = orient(a, b, c, p0), orient(a, b, c, p1)
    lines = np.stack([orient(p0, p1, a, b), orient(p0, p1, b, c), orient(p0, p1, c, a)])
    miss = ((s0 > tol) & (s1 > tol)) | ((s0 < -tol) & (s1 < -tol))
    miss |= (lines.max(axis=0) > tol) & (lines.min(axis=0) < -tol)
    proper = ((s0 > tol) & (s1 < -tol)) | ((s0 < -tol) & (s1 > tol))
    proper &= (lines.min(axis=0) > tol) | (lines.max(axis=0) < -tol)
    return proper, ~miss & ~proper


def assert_crossings_exact(va, edges, vb, faces):
    """edge_triangle_crossings equals brute force over all pairs: clear pairs by float
    orientations (and, for meshes near the origin, the same as dynnet.testing's proper-crossing
    reference), the others by exact rational arithmetic."""
    got = {tuple(r) for r in edge_triangle_crossings(va, edges, vb, faces).tolist()}
    pairs, p0, p1, a, b, c = all_pairs(va, np.asarray(edges), vb, np.asarray(faces))
    proper, unclear = float_classes(p0, p1, a, b, c)
    if np.abs(np.concatenate([va, vb])).max() < 10:
        reference = segments_cross_triangles(p0, p1, a, b, c)
        assert np.array_equal(reference[~unclear], proper[~unclear])
    expected = {tuple(r) for r in pairs[proper].tolist()}
    for k in np.flatnonzero(unclear):
        if exact_meets(p0[k], p1[k], a[k], b[k], c[k]):
            expected.add(tuple(pairs[k].tolist()))
    assert got == expected
    return got


# --- check_closed -------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", KINDS)
def test_closed_primitives_pass(kind):
    check_closed(primitive(kind).faces)
    check_closed(np.zeros((0, 3), dtype=int))


def test_open_mesh_is_refused_with_the_boundary_edge():
    faces = trimesh.creation.icosphere(subdivisions=1).faces[1:]
    with pytest.raises(ValueError, match=r"has no opposite edge .*the mesh is open"):
        check_closed(faces)
    with pytest.raises(ValueError, match="the mesh is open"):
        inside([[0.0, 0.0, 0.0]], trimesh.creation.icosphere(subdivisions=1).vertices, faces)


def test_flipped_face_is_refused_as_inconsistently_oriented():
    faces = trimesh.creation.box().faces.copy()
    faces[3] = faces[3, ::-1]
    with pytest.raises(ValueError, match="inconsistently oriented"):
        check_closed(faces)


def test_non_manifold_edge_and_repeated_vertex_are_refused():
    box = trimesh.creation.box().faces
    with pytest.raises(ValueError, match="used by faces 0 and 12"):
        check_closed(np.vstack([box, box[:1]]))
    with pytest.raises(ValueError, match=r"faces\[1\] = \[0, 0, 1\] repeats a vertex"):
        check_closed([[0, 1, 2], [0, 0, 1]])


def test_surface_edges_of_a_closed_mesh_are_its_directed_edges_one_way():
    faces = trimesh.creation.icosphere(subdivisions=2).faces
    edges = surface_edges(faces)
    directed = np.vstack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    one_way = directed[directed[:, 0] < directed[:, 1]]
    assert edges.tolist() == sorted(one_way.tolist())
    assert len(edges) == 3 * len(faces) // 2


# --- bad input ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda V, F: inside(np.zeros((2, 2)), V, F), r"points must have shape \(n, 3\)"),
        (lambda V, F: inside([[0, 0, np.nan]], V, F), r"points\[0\] = \[0.0, 0.0, nan\]"),
        (lambda V, F: inside([[0, 0, 1e100]], V, F), "magnitude at most 1e\\+90"),
        (lambda V, F: inside([[0, 0, 0]], V, F + 5), r"faces\[0\] = .*must be in \[0, 8\)"),
        (lambda V, F: inside([[0, 0, 0]], V, F.astype(float)), "integer vertex indices"),
        (lambda V, F: winding_number([[0, 0, 0]], V[:, :2], F), r"vertices must have shape"),
        (lambda V, F: edge_triangle_crossings(V, F, V, F), r"edges_a must have shape \(m, 2\)"),
        (lambda V, F: edge_triangle_crossings(V, [[0, 9]], V, F), r"edges_a\[0\] = \[0, 9\]"),
        (lambda V, F: edge_triangle_crossings(V, [[0, 1]], V, F[:, :2]), "faces_b must have"),
        (lambda V, F: distance_to_surface([[0, 0, 0]], V, F[:0]), "faces is empty"),
        (lambda V, F: check_closed([[0, -1, 2]]), r"faces\[0\] = \[0, -1, 2\]"),
    ],
)
def test_bad_input_names_the_argument_and_the_rule(call, message):
    box = trimesh.creation.box()
    with pytest.raises(ValueError, match=message):
        call(np.asarray(box.vertices), np.asarray(box.faces))


# --- exact predicates ---------------------------------------------------------------------------


@given(
    seed=st.integers(0, 2**31 - 1),
    offset=st.sampled_from([0.0, 1.0, 1e6, 1e15]),
    scale=st.sampled_from([1.0, 1e-80, 1e-110, 1e-160]),
)
def test_orientation_signs_are_exact_on_nearly_degenerate_input(seed, offset, scale):
    """Invariant: _orient2d / _orient3d equal the sign of the exact rational determinant, on
    points rounded onto a common line or plane (the float determinant is then all rounding),
    with exact coincidences of coordinates, and at scales where the products underflow."""
    rng = np.random.default_rng(seed)
    m = 64
    a, b, c = (scale * (offset + rng.uniform(-1, 1, (m, 3))) for _ in range(3))
    b[1::5, 0] = a[1::5, 0]  # a zero difference in one product only
    c[2::5, 1] = a[2::5, 1]
    t, s = rng.uniform(-2, 2, (2, m, 1))
    on_line = a + t * (b - a)  # rounded onto the line ab
    on_plane = a + t * (b - a) + s * (c - a)  # rounded onto the plane abc
    on_line[::4] = a[::4]  # and some exact coincidences
    two = geometry._orient2d(a[:, :2].T, b[:, :2].T, on_line[:, :2].T)
    three = geometry._orient3d(a.T, b.T, c.T, on_plane.T)
    for k in range(m):
        A, B, C, D = (tuple(Fraction(float(x)) for x in v[k]) for v in (a, b, on_line, on_plane))
        det2 = (B[0] - A[0]) * (C[1] - A[1]) - (B[1] - A[1]) * (C[0] - A[0])
        assert two[k] == (det2 > 0) - (det2 < 0)
        cc = tuple(Fraction(float(x)) for x in c[k])
        det3 = _dot(_sub(D, A), _cross(_sub(B, A), _sub(cc, A)))
        assert three[k] == (det3 > 0) - (det3 < 0)


def test_orient3d_sign_survives_an_underflowed_term():
    """(d - a) . ((b - a) x (c - a)) = 1e90 * 1e-340 - 1e-10 * 1e-250 > 0, but 1e-170 * 1e-170
    underflows to 0 in float64, leaving -1e-260 far outside Shewchuk's relative bound: only the
    absolute underflow slack sends it to the exact fallback."""
    a, b, c, d = ([[x], [y], [z]] for x, y, z in
                  ((0, 0, 0), (0, 1e-170, 0), (-1e-80, 0, 1e-170), (1e90, 0, -1e-10)))  # fmt: skip
    assert geometry._orient3d(*(np.array(x, dtype=float) for x in (a, b, c, d))).tolist() == [1]


@given(seed=st.integers(0, 2**31 - 1), dims=st.sampled_from([2, 3]))
def test_box_pairs_reports_every_overlapping_pair_exactly_once(seed, dims):
    """Invariant: the grid broad phase returns the overlapping closed boxes, each pair once,
    including boxes that touch, zero-size boxes and a box spanning everything."""
    rng = np.random.default_rng(seed)
    n1, n2 = rng.integers(0, 40, 2)
    lo1 = np.round(rng.uniform(0, 10, (dims, n1)), 1)
    lo2 = np.round(rng.uniform(0, 10, (dims, n2)), 1)
    hi1 = lo1 + np.round(rng.exponential(1.0, (dims, n1)), 1) * (rng.random(n1) < 0.8)
    hi2 = lo2 + np.round(rng.exponential(1.5, (dims, n2)), 1)
    if n2 and seed % 2:  # one huge box among small ones: the grid's cells grow
        lo2[:, 0], hi2[:, 0] = -5.0, 20.0
    i, j = geometry._box_pairs(lo1, hi1, lo2, hi2)
    got = list(zip(i.tolist(), j.tolist(), strict=True))
    overlap = np.all(
        (lo1[:, :, None] <= hi2[:, None, :]) & (lo2[:, None, :] <= hi1[:, :, None]), axis=0
    )
    assert sorted(got) == sorted(zip(*np.nonzero(overlap), strict=True))
    assert len(set(got)) == len(got)


# --- inside -------------------------------------------------------------------------------------


@given(
    kind=st.sampled_from(KINDS),
    seed=st.integers(0, 2**31 - 1),
    offset=st.sampled_from([0.0, 1e6]),
)
def test_inside_agrees_with_the_generalised_winding_number_away_from_the_surface(
    kind, seed, offset
):
    """Invariant: the exact winding number equals the rounded generalised winding number (solid
    angles) at points not within 1e-6 of the surface, and is 0 or 1 everywhere."""
    mesh = placed(kind, seed, offset, subdivisions=3)
    rng = np.random.default_rng(seed)
    points = mesh.bounds.mean(axis=0) + rng.uniform(-0.8, 0.8, (400, 3))
    w = winding_number(points, mesh.vertices, mesh.faces)
    assert set(w.tolist()) <= {0, 1}
    depth = point_mesh_distance(points, mesh.vertices, mesh.faces)[0]
    clear = depth > 1e-6
    reference = np.rint(winding_numbers(points - offset, mesh.vertices - offset, mesh.faces))
    assert np.array_equal(w[clear], reference[clear].astype(int))
    assert np.array_equal(inside(points, mesh.vertices, mesh.faces), w != 0)


def degenerate_points(mesh: trimesh.Trimesh, rng) -> np.ndarray:
    """Vertices, edge midpoints (rounded), points with a vertex's x and y at other heights
    (the +z ray through a vertex), and with an edge midpoint's x and y."""
    v = np.asarray(mesh.vertices)
    e = surface_edges(mesh.faces)
    mid = 0.5 * (v[e[:, 0]] + v[e[:, 1]])
    heights = rng.uniform(v[:, 2].min() - 0.2, v[:, 2].max() + 0.2, len(v))
    above = np.column_stack([v[:, :2], heights])
    mid_above = np.column_stack([mid[:, :2], rng.uniform(v[:, 2].min(), v[:, 2].max(), len(mid))])
    return np.vstack([v, mid, above, mid_above])


@given(
    kind=st.sampled_from(KINDS),
    seed=st.integers(0, 2**31 - 1),
    offset=st.sampled_from([0.0, 1e6]),
)
def test_degenerate_points_get_the_winding_number_of_the_displaced_point(kind, seed, offset):
    """Invariant: at points on vertices and edges and on rays through vertices and edges, the
    winding number is that of p + (t, t**2, t**3) for a tiny t, computed exactly by a ray in a
    random direction (so parity is consistent: always 0 or 1)."""
    mesh = placed(kind, seed, offset, subdivisions=0)
    rng = np.random.default_rng(seed)
    points = degenerate_points(mesh, rng)
    points = points[rng.choice(len(points), 10, replace=False)]
    w = winding_number(points, mesh.vertices, mesh.faces)
    expected = [exact_winding(displaced(p), mesh.vertices, mesh.faces, seed) for p in points]
    assert w.tolist() == expected


@pytest.mark.parametrize("offset", [0.0, 1e6])
def test_axis_aligned_box_rule_on_faces_edges_and_vertices(offset):
    """A point inside a face is inside exactly when the first nonzero component of the face's
    outward normal (x, then y, then z) is negative; edges and vertices follow the displaced
    point, checked exactly."""
    box = trimesh.creation.box()
    v = np.asarray(box.vertices) + offset
    centres = offset + np.array(
        [[-0.5, 0.1, 0.2], [0.5, 0.1, 0.2], [0.1, -0.5, 0.2], [0.1, 0.5, 0.2],
         [0.1, 0.2, -0.5], [0.1, 0.2, 0.5]]
    )  # fmt: skip
    assert winding_number(centres, v, box.faces).tolist() == [1, 0, 1, 0, 1, 0]
    # just inside and just outside each face: the bounding box culls nothing inside
    for sign in (-1, 1):
        for k in range(3):
            near = np.full((2, 3), offset + 0.25 * sign)
            near[:, k] = offset + sign * np.array([0.5 - 1e-9, 0.5 + 1e-9])
            assert winding_number(near, v, box.faces).tolist() == [1, 0]
    e = surface_edges(box.faces)
    others = np.vstack([v, 0.5 * (v[e[:, 0]] + v[e[:, 1]]), v + [0, 0, 0.25], v + [0, 0, 2]])
    w = winding_number(others, v, box.faces)
    assert w.tolist() == [exact_winding(displaced(p), v, box.faces) for p in others]


def test_nonzero_rule_counts_overlapping_layers_and_inward_orientation():
    sphere = trimesh.creation.icosphere(subdivisions=2)
    v = np.asarray(sphere.vertices)
    two = np.vstack([v, v + [0.5, 0, 0]])
    faces = np.vstack([sphere.faces, sphere.faces + len(v)])
    points = [[0.25, 0, 0], [-0.8, 0, 0], [3, 0, 0]]
    assert winding_number(points, two, faces).tolist() == [2, 1, 0]
    flipped = sphere.faces[:, ::-1]
    assert winding_number(points, v, flipped).tolist() == [-1, -1, 0]
    assert inside(points, v, flipped).tolist() == [True, True, False]


def test_empty_inputs():
    box = trimesh.creation.box()
    assert winding_number(np.zeros((0, 3)), box.vertices, box.faces).shape == (0,)
    assert winding_number([[0, 0, 0]], box.vertices, np.zeros((0, 3), int)).tolist() == [0]
    assert inside([[5.0, 0, 0]], box.vertices, box.faces).tolist() == [False]
    assert edge_triangle_crossings(box.vertices, np.zeros((0, 2), int), box.vertices,
                                   box.faces).shape == (0, 2)  # fmt: skip
    d, f = distance_to_surface(np.zeros((0, 3)), box.vertices, box.faces)
    assert d.shape == f.shape == (0,)


# --- distance -----------------------------------------------------------------------------------


@given(
    kind=st.sampled_from(KINDS),
    seed=st.integers(0, 2**31 - 1),
    offset=st.sampled_from([0.0, 1e6]),
    spread=st.sampled_from([0.1, 1.0, 10.0]),
)
def test_distance_equals_brute_force(kind, seed, offset, spread):
    """Invariant: the distance equals the brute-force point-mesh distance (all pairs), and the
    returned face is at that distance; points near, far, and on vertices."""
    mesh = placed(kind, seed, offset, subdivisions=2)
    rng = np.random.default_rng(seed)
    centre = mesh.bounds.mean(axis=0)
    points = np.vstack([centre + spread * rng.normal(size=(40, 3)), mesh.vertices[:5]])
    d, f = distance_to_surface(points, mesh.vertices, mesh.faces)
    reference = point_mesh_distance(points - offset, mesh.vertices - offset, mesh.faces)[0]
    tolerance = 1e-12 * spread + 1e-15 * offset * 4
    assert np.allclose(d, reference, rtol=1e-12, atol=tolerance)
    own = [point_mesh_distance(p[None] - offset, mesh.vertices - offset, mesh.faces[[k]])[0][0]
           for p, k in zip(points, f, strict=True)]  # fmt: skip
    assert np.allclose(own, reference, rtol=1e-12, atol=tolerance)
    assert np.all(d[-5:] <= 1e-9 * (1 + offset))


def test_distance_of_points_far_from_the_surface():
    """Points whose box meets no face (all faces searched) and a box that meets the mesh while
    one point is far (the search grows to the largest distance found)."""
    sphere = trimesh.creation.icosphere(subdivisions=3)
    far = np.array([[10.0, 0, 0], [10.0, 1.0, 0]])
    both = np.array([[0.0, 0, 0], [10.0, 0, 0]])
    for points in (far, both):
        d, _ = distance_to_surface(points, sphere.vertices, sphere.faces)
        assert np.allclose(d, point_mesh_distance(points, sphere.vertices, sphere.faces)[0])


# --- crossings ----------------------------------------------------------------------------------


@given(
    kinds=st.tuples(st.sampled_from(KINDS), st.sampled_from(KINDS)),
    seed=st.integers(0, 2**31 - 1),
    offset=st.sampled_from([0.0, 1e6]),
)
def test_crossings_equal_brute_force_on_overlapping_rotated_meshes(kinds, seed, offset):
    """Invariant: the crossings of A's edges with B's faces are exactly the pairs whose closed
    segment and closed triangle meet (brute force over all pairs; exact where unclear)."""
    a = placed(kinds[0], seed, offset, subdivisions=1)
    b = placed(kinds[1], seed + 1, 0.0, subdivisions=1)
    b.apply_translation(a.bounds.mean(axis=0) - b.bounds.mean(axis=0) + [0.3, -0.2, 0.4])
    got = assert_crossings_exact(a.vertices, surface_edges(a.faces), b.vertices, b.faces)
    assert got  # they overlap, so some edges cross


@given(seed=st.integers(0, 2**31 - 1), offset=st.sampled_from([0.0, 1e6]))
def test_crossings_through_vertices_and_edges_of_a_rotated_mesh(seed, offset):
    """Invariant: segments aimed through the vertices and edge midpoints of a rotated mesh
    (rounding leaves them a hair to either side, or exactly through) are decided exactly."""
    mesh = placed("icosphere", seed, offset, subdivisions=0)
    rng = np.random.default_rng(seed)
    v = np.asarray(mesh.vertices)
    e = surface_edges(mesh.faces)
    targets = np.vstack([v, 0.5 * (v[e[:, 0]] + v[e[:, 1]])])[rng.choice(len(v) + len(e), 10)]
    direction = rng.normal(size=(10, 3))
    ends = np.vstack([targets - direction, targets + direction, targets])
    segments = np.column_stack([np.arange(10), np.arange(10, 20)])
    segments = np.vstack([segments, np.column_stack([np.arange(20, 30), np.arange(10)])])
    assert_crossings_exact(ends, segments, v, mesh.faces)


@pytest.mark.parametrize("offset", [0.0, 1e6])
def test_exact_contacts_with_an_axis_aligned_box(offset):
    """Segments through a vertex, along an edge, coplanar with faces (overlapping or not),
    ending on a face, and of zero length on a face: touching and coplanar overlap count."""
    box = trimesh.creation.box()
    v = np.asarray(box.vertices) + offset
    ends = offset + np.array(
        [
            [0.0, 0.0, 0.0], [1.0, 1.0, 1.0],  # 0-1 through the vertex (.5, .5, .5)
            [0.5, 0.5, -1.0], [0.5, 0.5, 1.0],  # 2-3 along the edge x = y = .5
            [-1.0, 0.0, 0.5], [1.0, 0.0, 0.5],  # 4-5 across the top face, in its plane
            [-1.0, 0.7, 0.5], [1.0, 0.7, 0.5],  # 6-7 in the top plane, beside the box
            [0.0, 0.0, 1.0], [0.1, 0.2, 0.5],  # 8-9 ending on the top face
            [2.0, 2.0, 2.0], [3.0, 3.0, 3.0],  # 10-11 far away
        ]
    )  # fmt: skip
    segments = np.array([[0, 1], [2, 3], [4, 5], [6, 7], [8, 9], [9, 9], [10, 11]])
    got = edge_triangle_crossings(ends, segments, v, box.faces)
    per_segment = {k: sorted(int(f) for e, f in got if e == k) for k in range(len(segments))}
    faces_at = {}
    for k, (i, j) in enumerate(segments):
        faces_at[k] = sorted(
            f for f in range(len(box.faces)) if exact_meets(ends[i], ends[j], *(v[box.faces[f]]))
        )
    assert per_segment == faces_at
    top = [f for f in range(12) if np.all(v[box.faces[f], 2] == offset + 0.5)]
    assert set(top) <= set(per_segment[2])  # coplanar overlap counts
    assert per_segment[3] == [] and per_segment[6] == []
    assert set(per_segment[5]) <= set(top) and per_segment[5]  # a point on the face
    at_vertex = [f for f in range(12) if (offset + 0.5 == v[box.faces[f]]).all(axis=1).any()]
    assert per_segment[0] == sorted(at_vertex)


def test_boxes_in_exact_face_contact():
    """Two subdivided boxes stacked exactly (the upper one's bottom vertices on the lower one's
    top face): the rule puts points on a face with normal +z outside and on one with normal -z
    inside (at depth 0), checked exactly; the edges lying in the contact plane count as
    crossings (conservative)."""
    lower = trimesh.creation.box().subdivide()
    upper = lower.copy()
    upper.apply_translation([0.0, 0.0, 1.0])
    assert not winding_number(upper.vertices, lower.vertices, lower.faces).any()
    w = winding_number(lower.vertices, upper.vertices, upper.faces)
    top = np.flatnonzero(lower.vertices[:, 2] == 0.5)
    assert w[top].tolist() == [exact_winding(displaced(p), upper.vertices, upper.faces)
                               for p in lower.vertices[top]]  # fmt: skip
    corner = lower.vertices[top]
    assert w[top].tolist() == ((corner[:, 0] < 0.5) & (corner[:, 1] < 0.5)).astype(int).tolist()
    assert not np.delete(w, top).any()
    d, _ = distance_to_surface(lower.vertices[top], upper.vertices, upper.faces)
    assert np.all(d == 0)
    got = assert_crossings_exact(upper.vertices, surface_edges(upper.faces), lower.vertices,
                                 lower.faces)  # fmt: skip
    in_plane = [
        e for e, _ in got
        if np.all(upper.vertices[surface_edges(upper.faces)[e], 2] == 0.5)
    ]  # fmt: skip
    assert in_plane


# --- the paper's kind of state ------------------------------------------------------------------


def test_counts_agree_with_the_reference_checks_on_a_run(saved_run):
    """On a saved run's final state: the inside vertices are those with winding number > 1/2 and
    the crossings are the reference's proper crossings (no exact degeneracy in a real run)."""
    s = load_state(saved_run)
    x, faces, fo = s["positions"], s["faces"], s["face_object"]
    meshes = {}
    for b in sorted(set(fo.tolist())):
        ids, local = np.unique(faces[fo == b], return_inverse=True)
        meshes[b] = (x[ids], local.reshape(-1, 3))
    n_inside = n_cross = 0
    for a, b in itertools.permutations(meshes, 2):
        points = x[s["surface"] & (s["object_index"] == a)]
        hit = inside(points, *meshes[b])
        assert np.array_equal(hit, winding_numbers(points, *meshes[b]) > 0.5)
        n_inside += int(hit.sum())
        n_cross += len(edge_triangle_crossings(meshes[a][0], surface_edges(meshes[a][1]),
                                               *meshes[b]))  # fmt: skip
    assert n_inside == no_vertex_inside(s).details["inside"]
    assert n_cross == surface_crossings(s).details["crossings"]


# --- independence -------------------------------------------------------------------------------


def imported_modules(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, f"{path.name}: relative import of {node.module!r}"
            names.add(node.module)
    return names


def test_the_certificate_imports_nothing_from_the_solver():
    """The geometry module imports only numpy, scipy and the standard library; no module object
    from the solver is reachable from its namespace (tests/test_certificate.py checks the rest of
    the certificate)."""
    package = Path(geometry.__file__).parent
    for path in (package / "geometry.py",):
        for name in imported_modules(path):
            root = name.split(".")[0]
            assert root in {"__future__", "itertools", "numpy", "scipy"}, (path.name, name)
            assert not name.startswith(SOLVER_MODULES), (path.name, name)
    for value in vars(geometry).values():
        module = value if isinstance(value, types.ModuleType) else getattr(value, "__module__", "")
        name = module.__name__ if isinstance(module, types.ModuleType) else str(module or "")
        assert not name.startswith(SOLVER_MODULES), name
