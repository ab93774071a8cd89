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


# --- SurfacePointDetector: a loop of calls like a run ---------------------------------------------
#
# The converging mode's detector (closest surface points, a contact band, triangle hysteresis) on
# the paper's scene with its interior points, band 0.75 and hysteresis 0.19 (the defaults of
# ``dynnet.run`` in the scene's units). A run calls it once a round with ``previous`` = last
# round's answer, and contacts move little between rounds, so it is timed in loops of calls: from
# the rest positions (the sphere 15.3 deep in the cube), every node moves by a random step each call
# (N(0, sigma^2) per coordinate), ``previous`` is the last answer. "before" is the detector as it
# was (libigl closest points and the inside test at every call, now ``reference(closest="auto")``);
# "reference" its plain definition (``fast=False``: every vertex against every triangle), timed on
# fewer calls; the fast path is checked against it on those calls. Last, a real converging run of
# the scene (``dynnet.run``) is recorded and its detector calls replayed ("sigma" = run). Run with
# ``--surface-only`` to skip the tables above.

SURFACE_BAND, SURFACE_HYSTERESIS = 0.75, 0.19


def surface_scene():
    """The paper's scene as in ``dynnet.run``: sphere and cube with their interior points."""
    from dynnet.meshes import assemble
    from dynnet.meshes import paper_scene as bodies

    scene = assemble(bodies())
    topology = Topology(scene.object_index, scene.faces, scene.face_object, scene.surface)
    return np.array(scene.rest_positions), topology


def surface_walk(positions: np.ndarray, calls: int, sigma: float, seed: int = 0) -> list:
    rng = np.random.default_rng(seed)
    steps = rng.normal(scale=sigma, size=(calls,) + positions.shape)
    steps[0] = 0.0
    return list(positions + np.cumsum(steps, axis=0))


class _Recording:
    """A detector that records the positions it is called with (for replaying a run)."""

    wants_previous = True

    def __init__(self, inner):
        self.inner, self.positions, self.seconds = inner, [], 0.0

    def __call__(self, positions, topology, previous=None):
        self.positions.append(np.array(positions))
        start = time.perf_counter()
        found = self.inner(positions, topology, previous)
        self.seconds += time.perf_counter() - start
        return found


def surface_run(detector, label: str):
    """The converging run of the paper's scene (``dynnet.run``, vectorised engine) with
    ``detector``: the positions it saw, and a line about the run; None, message if it cannot run
    here."""
    from dynnet import DynamicNetwork, run
    from dynnet.meshes import assemble
    from dynnet.meshes import paper_scene as bodies

    scene = assemble(bodies())
    network = DynamicNetwork.from_arrays(
        scene.rest_positions, scene.object_index, scene.status, scene.internal_edges,
        scene.materials, faces=scene.faces, names=scene.names,
    )  # fmt: skip
    recording = _Recording(detector)
    try:
        start = time.perf_counter()
        result = run(network, recording, engine="vectorized")
        seconds = time.perf_counter() - start
    except Exception as error:  # the engines are not this benchmark's business
        return None, f"the run failed here ({type(error).__name__}: {error})"
    return recording.positions, (
        f"dynnet.run (vectorised engine), {label}: {result.status} in {result.rounds} rounds, "
        f"{seconds:.3f} s, of which the detector {recording.seconds:.3f} s "
        f"({len(recording.positions)} calls)"
    )


def surface_loop(make, walk, topology) -> tuple[np.ndarray, object, list]:
    """Per-call times (ms) of a fresh detector along ``walk``, the detector and its answers."""
    detector, previous, times, answers = make(), None, [], []
    for x in walk:
        start = time.perf_counter()
        previous = detector(x, topology, previous)
        times.append(time.perf_counter() - start)
        answers.append(previous)
    return np.array(times) * 1e3, detector, answers


def surface_same(a, b) -> bool:
    return bool(
        np.array_equal(a.vertices, b.vertices) and np.array_equal(a.faces, b.faces)
        and np.allclose(a.weights, b.weights, rtol=0, atol=1e-9)
        and np.allclose(a.gaps, b.gaps, rtol=0, atol=1e-9)
    )  # fmt: skip


def surface_main() -> None:
    from dynnet.collision.surface.detector import SurfacePointDetector
    from dynnet.collision.surface.lists import SKIN_FRACTION

    parser = argparse.ArgumentParser(description="SurfacePointDetector in a loop of calls")
    parser.add_argument("--repeat", type=int, default=5, help="loops per timing (best is kept)")
    parser.add_argument("--calls", type=int, default=100, help="calls per loop")
    args, _ = parser.parse_known_args()

    positions, topology = surface_scene()
    band, hysteresis = SURFACE_BAND, SURFACE_HYSTERESIS
    print(f"\nSurfacePointDetector(band={band}, hysteresis={hysteresis}) on the paper's scene "
          f"({topology.n_nodes} nodes, {int(topology.surface.sum())} surface vertices, "
          f"{len(topology.faces)} faces), loops of {args.calls} calls, best of {args.repeat}; "
          f"load {' '.join(f'{x:.1f}' for x in os.getloadavg())}")  # fmt: skip

    def fast(**kw):
        return lambda: SurfacePointDetector(band, hysteresis, **kw)

    class Before:  # the detector as it was: libigl closest points, the inside test every call
        wants_previous = True

        def __init__(self):
            self.detector = SurfacePointDetector(band, hysteresis, fast=False)

        def __call__(self, x, topology, previous=None):
            return self.detector.reference(x, topology, previous, closest="auto")

    before = Before

    edge = SurfacePointDetector(band)._static_for(topology, positions).skin / SKIN_FRACTION
    loops = [
        ("before (libigl closest points)", before, 0.01, args.calls),
        ("reference (fast=False)", fast(fast=False), 0.01, 3),
        (f"fast, skin {SKIN_FRACTION:g} x edge (default)", fast(), 0.01, args.calls),
        ("fast, skin 0.1 x edge", fast(skin=0.1 * edge), 0.01, args.calls),
        ("fast, skin 0.4 x edge", fast(skin=0.4 * edge), 0.01, args.calls),
        ("fast, big moves (sigma 0.2)", fast(), 0.2, args.calls),
        ("before, big moves (sigma 0.2)", before, 0.2, args.calls),
    ]
    print(surface_run(before(), "detector before")[1])
    recorded, about = surface_run(fast()(), "detector now")
    print(about)
    if recorded is not None:
        loops += [
            ("fast, the run's positions", fast(), "run", len(recorded)),
            ("before, the run's positions", before, "run", len(recorded)),
        ]
    rows, answers = [], {}
    for name, make, sigma, calls in loops:
        walk = recorded if sigma == "run" else surface_walk(positions, calls, sigma)
        best = None
        for _ in range(1 if calls < 10 else args.repeat):
            times, detector, found = surface_loop(make, walk, topology)
            if best is None or times.mean() < best.mean():
                best = times
        answers[name] = found
        builds = getattr(detector, "builds", None)
        note = f"{len(found[-1])} rows at the end"
        if builds is not None and not name.startswith("reference"):
            note += f", {builds} builds"
        rows.append((name, sigma, best, note))
    reference = answers["reference (fast=False)"]
    default = answers[loops[2][0]]
    agree = all(surface_same(a, b) for a, b in zip(default, reference, strict=False))
    print(f"fast == reference on the {len(reference)} reference calls: {agree}")
    width = max(len(r[0]) for r in rows)
    print(f"\n{'loop':<{width}}  {'sigma':>5}  {'mean':>7}  {'median':>7}  {'first':>7}  "
          f"{'max':>7}  notes (ms/call)")  # fmt: skip
    print(f"{'-' * width}  {'-' * 5}  {'-' * 7}  {'-' * 7}  {'-' * 7}  {'-' * 7}  {'-' * 24}")
    for name, sigma, t, note in rows:
        sigma = f"{sigma:5.2f}" if isinstance(sigma, float) else f"{sigma:>5}"
        print(f"{name:<{width}}  {sigma}  {t.mean():7.2f}  {np.median(t):7.2f}  {t[0]:7.2f}  "
              f"{t.max():7.2f}  {note}")  # fmt: skip


if __name__ == "__main__":
    import sys

    if "--surface-only" in sys.argv:
        sys.argv.remove("--surface-only")
    else:
        main()
    surface_main()
