"""The surfaces apart (section 2.12's penetration below ``eps1``): no surface vertex
inside another object, and the edge-triangle crossings and intersection volume
between objects."""

from __future__ import annotations

import math

import numpy as np

from dynnet.testing.checks.geometry import (
    _bbox_overlap,
    _edge_triangle_crossings,
    _intersection_volumes,
    _surface_edges,
    point_mesh_distance,
    winding_numbers,
)
from dynnet.testing.checks.result import CheckResult
from dynnet.testing.checks.state import _S, default_tolerances

__all__ = [
    "no_vertex_inside",
    "assert_no_vertex_inside",
    "surface_crossings",
    "assert_no_surface_crossings",
]


def no_vertex_inside(state, tolerance: float | None = None) -> CheckResult:
    """No surface vertex deeper than ``tolerance`` inside another object's deformed surface.

    Each surface vertex of each object is tested against every other object's surface (with the
    final positions) by the generalized winding number (inside when > 1/2); the depth of an
    inside vertex is its exact distance to that surface. ``tolerance`` defaults to
    ``0.01 L`` (``L`` the mean surface edge rest length). Reports the deepest vertex.
    """
    s = _S(state)
    name = "no_vertex_inside"
    if tolerance is None:
        tolerance = default_tolerances(s)["eps1"]
    objects = sorted(set(s.face_object.tolist()))
    if len(objects) < 2:
        return CheckResult(name, 0.0, tolerance, True, None, False, "fewer than two surfaces")
    broken = np.flatnonzero(s.surface & ~np.isfinite(s.x).all(axis=1))
    if len(broken):
        return CheckResult(name, math.inf, tolerance, False, int(broken[0]), True,
                           f"{len(broken)} surface vertices have non-finite positions, e.g. "
                           f"node {int(broken[0])}", {"non_finite": broken.tolist()})  # fmt: skip
    length = s.length()
    deepest, worst, worst_pair = 0.0, None, None
    inside_total, per_pair = 0, {}
    for b in objects:
        V, F, _ = s.object_mesh(b)
        lo, hi = V.min(axis=0), V.max(axis=0)
        pad = 1e-9 * max(1.0, float(np.abs(V).max()))
        for a in objects:
            if a == b:
                continue
            cand = np.flatnonzero(s.surface & (s.obj == a))
            pts = s.x[cand]
            near = np.all((pts >= lo - pad) & (pts <= hi + pad), axis=1)
            cand, pts = cand[near], pts[near]
            if not len(cand):
                per_pair[(a, b)] = {"inside": 0, "deepest": 0.0}
                continue
            w = winding_numbers(pts, V, F)
            ins = w > 0.5
            cand, pts = cand[ins], pts[ins]
            depth = point_mesh_distance(pts, V, F)[0] if len(cand) else np.zeros(0)
            per_pair[(a, b)] = {
                "inside": int(len(cand)),
                "deepest": float(depth.max()) if len(depth) else 0.0,
                "beyond_tolerance": int((depth > tolerance).sum()),
            }
            inside_total += len(cand)
            if len(depth) and depth.max() > deepest:
                j = int(depth.argmax())
                deepest, worst, worst_pair = float(depth[j]), int(cand[j]), (a, b)
    beyond = sum(p.get("beyond_tolerance", 0) for p in per_pair.values())
    ok = deepest <= tolerance
    if worst is None:
        msg = "no surface vertex inside another object"
    else:
        msg = (
            f"{inside_total} vertices inside (w > 1/2), {beyond} deeper than the tolerance; "
            f"deepest: node {worst} of object {worst_pair[0]} inside object {worst_pair[1]}, "
            f"depth {deepest:.4g} ({deepest / length:.3g} L)"
        )
    return CheckResult(name, deepest, tolerance, ok, worst, True, msg,
                       {"inside": inside_total, "pairs": per_pair})  # fmt: skip


def assert_no_vertex_inside(state, tolerance: float | None = None) -> CheckResult:
    return no_vertex_inside(state, tolerance).raise_if_failed()


def surface_crossings(
    state, max_crossings: int | None = None, max_volume: float | None = None, examples: int = 5
) -> CheckResult:
    """Edges of one object's surface crossing another object's triangles, and the intersection
    volume of the deformed solids.

    Counts proper edge-triangle crossings between different objects (both ways: A's edges
    through B's triangles and B's edges through A's), with a few examples, and, when manifold3d
    is importable, the volume of the pairwise intersections of the deformed solids
    (``details["volume"]``; None when manifold3d is missing or a deformed surface is not a valid
    solid). Vertex-based contact can leave edges through faces even when no vertex is inside;
    this reports it. Informational (``ok`` True) unless ``max_crossings`` or ``max_volume`` is
    given.
    """
    s = _S(state)
    name = "surface_crossings"
    objects = sorted(set(s.face_object.tolist()))
    meshes = {b: s.object_mesh(b) for b in objects}
    total, found, per_pair = 0, [], {}
    for i, a in enumerate(objects):
        for b in objects[i + 1 :]:
            Va, Fa, ida = meshes[a]
            Vb, Fb, idb = meshes[b]
            if not _bbox_overlap(Va.min(0), Va.max(0), Vb.min(0), Vb.max(0)):
                per_pair[(a, b)] = 0
                continue
            n_pair = 0
            for (Ve, Fe, ide), (Vt, Ft, _), ta in (
                (meshes[a], meshes[b], b),
                (meshes[b], meshes[a], a),
            ):
                E = _surface_edges(Fe)
                hits = _edge_triangle_crossings(Ve, E, Vt, Ft)
                n_pair += len(hits)
                face_ids = np.flatnonzero(s.face_object == ta)
                for e, t in hits[: max(0, examples - len(found))]:
                    found.append({
                        "edge": (int(ide[E[e, 0]]), int(ide[E[e, 1]])),
                        "face": int(face_ids[t]), "face_object": int(ta),
                    })  # fmt: skip
            per_pair[(a, b)] = n_pair
            total += n_pair
    vol = _intersection_volumes(s, objects) if len(objects) >= 2 else None
    volume = None
    if vol is not None:
        vs = list(vol["volumes"].values())
        volume = None if any(v is None for v in vs) else float(sum(vs))
    ok = True
    if max_crossings is not None and total > max_crossings:
        ok = False
    if max_volume is not None and volume is not None and volume > max_volume:
        ok = False
    tolerance = max_crossings if max_crossings is not None else None
    length = s.length()
    vol_txt = (
        "intersection volume n/a (manifold3d missing)"
        if vol is None
        else "intersection volume n/a (not a valid solid)"
        if volume is None
        else f"intersection volume {volume:.4g} ({volume / length**3:.3g} L^3)"
    )
    ex = "; e.g. " + ", ".join(
        f"edge {x['edge']} through face {x['face']} (object {x['face_object']})" for x in found[:2]
    ) if found else ""  # fmt: skip
    msg = f"{total} edge-triangle crossings{ex}; {vol_txt}"
    worst = found[0]["edge"][0] if found else None
    return CheckResult(
        name, total, tolerance, ok, worst, len(objects) >= 2, msg,
        {"crossings": total, "pairs": per_pair, "examples": found, "volume": volume,
         "volumes": None if vol is None else vol["volumes"],
         "solid_volumes": None if vol is None else vol["solid_volumes"]},
    )  # fmt: skip


def assert_no_surface_crossings(state, max_crossings: int = 0, max_volume: float | None = None):
    return surface_crossings(state, max_crossings, max_volume).raise_if_failed()
