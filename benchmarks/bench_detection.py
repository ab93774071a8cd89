"""Per-call cost of collision detection on the paper's scene (section 3). Not a test.

Run ``python benchmarks/bench_detection.py [--repeat N]``. Prints one table: the inside-test
backends (both directions: sphere vertices against the cube and cube vertices against the sphere,
with and without bounding-box culling), the closest-point search for the penetrating vertices, and
each detector per backend, with and without culling. Every timing includes building whatever the
backend builds (the meshes deform every round, so nothing can be reused). Times are the best of
``--repeat`` batches (the mean within a batch), which is robust to other work on the machine.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from dynnet.collision import geometry
from dynnet.collision.base import Topology
from dynnet.collision.detectors import NearestVertexDetector, RadialDetector

SPHERE_CENTRE = np.array([0.0, 0.0, -29.7])


def paper_scene() -> tuple[np.ndarray, Topology, str]:
    """Positions and topology of the paper's scene with its interior points when available."""
    try:
        from dynnet.meshes import assemble
        from dynnet.meshes import paper_scene as bodies

        scene = assemble(bodies())
        topology = Topology(scene.object_index, scene.faces, scene.face_object, scene.surface)
        return np.array(scene.rest_positions), topology, "dynnet.meshes.paper_scene()"
    except ImportError:
        import trimesh

        sphere = trimesh.creation.uv_sphere(radius=45, count=(33, 16))
        sphere.apply_translation(SPHERE_CENTRE)
        cube = trimesh.creation.box(extents=(90, 90, 90))
        for _ in range(4):
            cube = cube.subdivide()
        cube.merge_vertices()
        cube.apply_translation([0, 0, 45])
        n = len(sphere.vertices)
        topology = Topology(
            np.repeat([0, 1], [n, len(cube.vertices)]),
            np.vstack([sphere.faces, cube.faces + n]),
            np.repeat([0, 1], [len(sphere.faces), len(cube.faces)]),
            np.ones(n + len(cube.vertices), bool),
        )
        return np.vstack([sphere.vertices, cube.vertices]), topology, "trimesh (surface only)"


def best_ms(function, repeat: int, budget: float = 0.25) -> float:
    """Best over ``repeat`` batches of the mean per-call time, in ms."""
    function()
    start = time.perf_counter()
    function()
    once = time.perf_counter() - start
    calls = max(1, min(200, int(budget / max(once, 1e-6) / repeat)))
    best = np.inf
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(calls):
            function()
        best = min(best, (time.perf_counter() - start) / calls)
    return best * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="batches per timing (best is kept)")
    args = parser.parse_args()

    positions, topology, source = paper_scene()
    surface, objects = topology.surface, topology.object_index
    print(f"scene: {source}: {topology.n_nodes} nodes, {int(surface.sum())} surface vertices, "
          f"{len(topology.faces)} faces")  # fmt: skip
    print(f"python {platform.python_version()}, {os.cpu_count()} cpus, load "
          f"{' '.join(f'{x:.1f}' for x in os.getloadavg())}, "
          f"IGL_NUM_THREADS={os.environ.get('IGL_NUM_THREADS', '(unset: dynnet sets 1)')}, "
          f"backends {geometry.available_backends()}")  # fmt: skip

    directions = []
    for b in range(topology.n_objects):
        query = positions[surface & (objects != b)]
        faces = topology.object_faces(b)
        directions.append((query, faces))

    rows: list[tuple[str, str, float, str]] = []

    def both(function):
        return lambda: [function(q, f) for q, f in directions]

    for backend in geometry.available_backends():
        for cull in (True, False):
            if backend == "numpy" and not cull:
                note = "exact, every point"
            else:
                note = ""
            ms = best_ms(
                both(lambda q, f, b=backend, c=cull: geometry.inside(q, positions, f, b, c)),
                args.repeat,
            )
            hits = sum(int(geometry.inside(q, positions, f, backend, cull).sum())
                       for q, f in directions)  # fmt: skip
            rows.append(("inside, both objects", f"{backend}, cull={cull}", ms,
                         f"{hits} inside {note}".strip()))  # fmt: skip
    if "igl" in geometry.available_backends():
        fast = geometry._igl_fast_winding()
        prepared = []
        for q, f in directions:
            vertices, local = geometry._compact(positions, f)
            lower, upper = vertices.min(axis=0), vertices.max(axis=0)
            prepared.append((q[geometry.in_box(q, lower, upper)], vertices, local))
        ms = best_ms(lambda: [fast(v, f, q) for q, v, f in prepared], args.repeat)
        rows.append(("  raw libigl call", "fast_winding_number", ms,
                     f"{sum(len(q) for q, _, _ in prepared)} culled queries"))  # fmt: skip

    penetrating = []
    for q, f in directions:
        penetrating.append((q[geometry.inside(q, positions, f)], f))
    backends = ["numpy"] + (["igl"] if "igl" in geometry.available_backends() else [])
    for backend in backends:
        ms = best_ms(
            lambda b=backend: [
                geometry.closest_points_on_triangles(q, positions, f, backend=b)
                for q, f in penetrating
            ],
            args.repeat,
        )
        rows.append(("closest points", backend, ms,
                     f"{sum(len(q) for q, _ in penetrating)} penetrating vertices"))  # fmt: skip
    ms = best_ms(
        lambda: [geometry.closest_points_brute_force(q, positions, f) for q, f in penetrating],
        1,
    )
    rows.append(("closest points", "brute force", ms, "reference"))

    for make in (lambda **kw: RadialDetector(SPHERE_CENTRE, **kw), NearestVertexDetector):
        for backend in geometry.available_backends():
            for cull in (True, False):
                detector = make(backend=backend, cull=cull)
                cv = detector(positions, topology)
                ms = best_ms(lambda d=detector: d(positions, topology), args.repeat)
                rows.append((type(detector).__name__, f"{backend}, cull={cull}", ms,
                             f"{len(cv)} rows, {cv.targets.size} targets"))  # fmt: skip

    width = max(len(r[0]) for r in rows), max(len(r[1]) for r in rows)
    print(f"\n{'what':<{width[0]}}  {'backend':<{width[1]}}  {'ms/call':>8}  notes")
    print(f"{'-' * width[0]}  {'-' * width[1]}  {'-' * 8}  {'-' * 30}")
    for what, backend, ms, note in rows:
        print(f"{what:<{width[0]}}  {backend:<{width[1]}}  {ms:8.2f}  {note}")


if __name__ == "__main__":
    main()
