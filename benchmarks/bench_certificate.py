"""Cost of the certificate's geometry (dynnet.certificate.geometry) on final states. Not a test.

Run ``python benchmarks/bench_certificate.py [--state PATH/state.npz] [--repeat N]``. The workload
is what the certificate does with a two-object final state: for each object, its surface edges;
for each ordered pair (a, b), the inside test of every surface vertex of a against b's surface,
the depth (distance to b's surface) of the vertices found inside, and the crossings of every
surface edge of a with b's triangles. Scenes:

* ``paper``: the final state of ``dynnet run paper`` (``--state``, or a fresh run in a temporary
  directory), also compared with the brute-force references of ``dynnet.testing.checks``
  (generalised winding number > 1/2, proper edge-triangle crossings);
* ``ico k / box k``: an icosphere of radius 0.5 (``subdivisions = k``) sunk 0.01 into a unit box
  subdivided ``k`` times (``k = 4, 5, 6``; k = 6 has 65,540 vertices), to see the growth.

Times are process CPU time (``time.process_time``: the machine is shared, and other processes'
load does not count), the best of ``--repeat`` runs, in ms; the wall time of the best run is
shown next to it.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy
import trimesh

from dynnet.certificate import geometry

Mesh = tuple[np.ndarray, np.ndarray]


def paper_meshes(state: Path) -> tuple[list[Mesh], list[np.ndarray]]:
    """Per object: (surface vertices, faces in local indices) and the surface points tested."""
    s = np.load(state)
    x, faces, face_object = s["positions"], s["faces"], s["face_object"]
    meshes, points = [], []
    for b in sorted(set(face_object.tolist())):
        ids, local = np.unique(faces[face_object == b], return_inverse=True)
        meshes.append((x[ids], local.reshape(-1, 3)))
        points.append(x[s["surface"] & (s["object_index"] == b)])
    return meshes, points


def sphere_on_box(k: int) -> tuple[list[Mesh], list[np.ndarray]]:
    """An icosphere (radius 0.5, subdivisions k) sunk 0.01 into a unit box subdivided k times."""
    box = trimesh.creation.box()
    for _ in range(k):
        box = box.subdivide()
    sphere = trimesh.creation.icosphere(subdivisions=k, radius=0.5)
    sphere.apply_translation([0.0, 0.0, 0.5 + 0.5 - 0.01])
    meshes = [(np.asarray(m.vertices), np.asarray(m.faces)) for m in (sphere, box)]
    return meshes, [v for v, _ in meshes]


def certificate(meshes: list[Mesh], points: list[np.ndarray]) -> dict[str, float]:
    """The workload once; returns the CPU ms of each part and the counts."""
    clock = time.process_time
    out = {"edges": 0.0, "inside": 0.0, "depth": 0.0, "crossings": 0.0}
    counts = {"n_inside": 0, "n_crossings": 0, "deepest": 0.0}
    t = clock()
    edges = [geometry.surface_edges(f) for _, f in meshes]
    out["edges"] += clock() - t
    for a in range(len(meshes)):
        for b in range(len(meshes)):
            if a == b:
                continue
            (va, _), (vb, fb) = meshes[a], meshes[b]
            t0 = clock()
            hit = geometry.inside(points[a], vb, fb)
            t1 = clock()
            depth, _ = geometry.distance_to_surface(points[a][hit], vb, fb)
            t2 = clock()
            crossings = geometry.edge_triangle_crossings(va, edges[a], vb, fb)
            t3 = clock()
            out["inside"] += t1 - t0
            out["depth"] += t2 - t1
            out["crossings"] += t3 - t2
            counts["n_inside"] += int(hit.sum())
            counts["n_crossings"] += len(crossings)
            counts["deepest"] = max(counts["deepest"], float(depth.max(initial=0.0)))
    return {**{k: 1e3 * v for k, v in out.items()}, **counts}


def best(meshes, points, repeat: int) -> dict[str, float]:
    certificate(meshes, points)
    runs = []
    for _ in range(repeat):
        wall = time.perf_counter()
        r = certificate(meshes, points)
        r["wall"] = 1e3 * (time.perf_counter() - wall)
        r["total"] = r["edges"] + r["inside"] + r["depth"] + r["crossings"]
        runs.append(r)
    return min(runs, key=lambda r: r["total"])


def references(state: Path) -> tuple[int, int]:
    """Counts by dynnet.testing.checks (winding number > 1/2; proper edge-triangle crossings)."""
    from dynnet.testing.checks.state import load_state
    from dynnet.testing.checks.surfaces import no_vertex_inside, surface_crossings

    s = load_state(state)
    return no_vertex_inside(s).details["inside"], surface_crossings(s).details["crossings"]


def cpu_model() -> str:
    """The processor's name from /proc/cpuinfo (Linux), else platform.processor()."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown processor"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--state", type=Path, help="state.npz of `dynnet run paper`")
    parser.add_argument("--repeat", type=int, default=20)
    parser.add_argument("--sizes", type=int, nargs="*", default=[4, 5, 6])
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        state = args.state
        if state is None:
            out = Path(tmp) / "paper"
            subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "dynnet",
                    "run",
                    "paper",
                    "--out",
                    str(out),
                    "--no-figures",
                    "--quiet",
                ],
                check=True,
            )
            state = out / "state.npz"
        scenes = [("paper (final state)", *paper_meshes(state))]
        n_inside, n_cross = references(state)
    scenes += [(f"ico {k} / box {k}", *sphere_on_box(k)) for k in args.sizes]

    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, {cpu_model()}; Python "
        f"{platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}"
    )
    print()
    print(
        "| scene | vertices | faces | edges | inside | depth | crossings | **total** (wall) "
        "| us / vertex | inside found | crossings found |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name, meshes, points in scenes:
        r = best(
            meshes, points, args.repeat if name.startswith("paper") else max(3, args.repeat // 4)
        )
        nv = sum(len(v) for v, _ in meshes)
        nf = sum(len(f) for _, f in meshes)
        print(
            f"| {name} | {nv:,} | {nf:,} | {r['edges']:.2f} | {r['inside']:.2f} | "
            f"{r['depth']:.2f} | {r['crossings']:.2f} | **{r['total']:.2f}** ({r['wall']:.2f}) | "
            f"{1e3 * r['total'] / nv:.2f} | {r['n_inside']} | {r['n_crossings']} |"
        )
    name, meshes, points = scenes[0]
    r = certificate(meshes, points)
    print()
    print(
        f"{name}: inside {r['n_inside']} (reference, winding number > 1/2: {n_inside}), "
        f"deepest {r['deepest']:.4g}; crossings {r['n_crossings']} (reference, proper: "
        f"{n_cross})"
    )


if __name__ == "__main__":
    main()
