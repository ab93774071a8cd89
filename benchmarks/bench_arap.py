"""A libigl ARAP baseline against dynnet's converging mode on the paper's scene, in one run.

    python benchmarks/bench_arap.py [--repeat 5] [--passes 1 3] [--gaps 0 0.25] [--rigid]

The baseline (paper-findings: "a baseline that moved penetrating vertices halfway with ARAP"):

1. detect: the surface vertices of each object inside the other
   (``dynnet.collision.geometry.inside``) and their closest points on the other's surface
   (``dynnet.collision.geometry.closest_points_on_triangles``);
2. constrain every penetrating vertex to the point halfway to its closest point (plus ``gap / 2``
   further along the same direction, so the two surfaces end ``gap`` apart where they met), and
   every fixed vertex (the paper's fixed halves) to its rest position;
3. solve ARAP for the rest of each object (``igl.arap_precomputation`` + ``igl.arap_solve``, libigl
   2.6's API; default energy, 10 local-global iterations), either on the surface triangle mesh
   (``surface``: the free interior of the surface follows) or on the paper's volume mesh
   (``tets``: surface vertices + interior points, Delaunay tetrahedra as dynnet's tetrahedra rule);
4. ``--passes`` > 1 repeats 1-3 from the result (until a detection finds nothing inside),
   keeping the earlier passes' constraints (a vertex still inside gets a new target from where
   it is now; vertices pulled inside by ARAP are added): released constraints would let the
   surface spring back.

Side by side, in the same process and scene: ``dynnet.run`` in the converging mode as the
vectorised rounds (also with ``options={"margin": 0.05}``), the multilevel rounds
(``options={"levels": 4}``), the direct solver (``engine="direct"``) and ``engine="auto"`` (the
command's default, which picks one and says which). Per row, the ratio of its wall time to the
fastest ARAP row that leaves no vertex inside, and for dynnet the status and the certificate's
verdict. Prints the machine and the library versions; BLAS runs single-threaded (as
``dynnet run`` does) unless ``--threads``. Per row:
wall time (median of ``--repeat``; ARAP's detection, precomputation and solve all included; dynnet's
eigen-solves, detection and rounds included, the network built beforehand), the max penetration
afterwards (the deepest surface vertex inside the other object, measured the same way for every
row: generalized winding number inside test + distance to the other's surface), the number of
penetrating vertices, and ``dynnet.testing.checks.surface_crossings``: edge-triangle crossings
and the intersection volume (manifold3d), also in units of L and L^3 (L = the mean surface edge).
"""

from __future__ import annotations

import os
import sys

if "--threads" not in sys.argv:
    for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(_name, "1")

import argparse  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

LIBRARIES = ("numpy", "scipy", "cholespy", "libigl", "trimesh")


def scene(rigid: bool):
    from dynnet.meshes import assemble, paper_scene

    return assemble(paper_scene(rigid_sphere=rigid))


def penetration(assembly, positions: np.ndarray) -> tuple[float, int]:
    """Deepest surface vertex inside another object, and how many are inside (same for all)."""
    from dynnet.collision.geometry import closest_points_on_triangles, inside

    deepest, count = 0.0, 0
    objects = range(len(assembly.names))
    for a in objects:
        query = np.flatnonzero(assembly.surface & (assembly.object_index == a))
        for b in objects:
            if a == b:
                continue
            faces = assembly.faces[assembly.face_object == b]
            hit = query[inside(positions[query], positions, faces, backend="igl")]
            if not len(hit):
                continue
            *_, d2 = closest_points_on_triangles(positions[hit], positions, faces)
            deepest = max(deepest, float(np.sqrt(d2).max()))
            count += len(hit)
    return deepest, count


class ArapBaseline:
    """Moves penetrating vertices halfway to the other surface and solves ARAP for the rest."""

    def __init__(self, assembly, mesh: str, gap: float, passes: int):
        self.assembly, self.mesh, self.gap, self.passes = assembly, mesh, gap, passes
        a = assembly
        self.parts = []
        for b in range(len(a.names)):
            nodes = a.nodes_of(a.names[b])
            surface = nodes[a.surface[nodes]]
            if mesh == "surface":
                ids = surface
                local = np.full(a.n_nodes, -1, dtype=np.int64)
                local[ids] = np.arange(len(ids))
                elements = local[a.faces[a.face_object == b]]
            else:
                import trimesh

                from dynnet.meshes import tetrahedra

                ids = nodes
                faces_local = a.faces[a.face_object == b] - nodes[0]
                body = trimesh.Trimesh(a.rest_positions[surface], faces_local, process=False)
                elements = tetrahedra(a.rest_positions[ids], body)
            self.parts.append((ids, np.ascontiguousarray(elements, dtype=np.int64)))

    def __call__(self) -> np.ndarray:
        import igl

        from dynnet.collision.geometry import closest_points_on_triangles, inside

        a = self.assembly
        x = np.array(a.rest_positions, dtype=np.float64)
        targets: dict[int, np.ndarray] = {}  # kept over passes: a released vertex springs back
        self.used = 0
        for _ in range(self.passes):
            found = 0
            for b in range(len(a.names)):
                query = np.flatnonzero(a.surface & (a.object_index == b) & (a.status == 1))
                for other in range(len(a.names)):
                    if other == b:
                        continue
                    faces = a.faces[a.face_object == other]
                    hit = query[inside(x[query], x, faces, backend="igl")]
                    if not len(hit):
                        continue
                    _, _, closest, d2 = closest_points_on_triangles(x[hit], x, faces)
                    step = closest - x[hit]
                    length = np.sqrt(d2)[:, None]
                    unit = np.divide(step, length, out=np.zeros_like(step), where=length > 0)
                    moved = x[hit] + 0.5 * step + 0.5 * self.gap * unit
                    for v, p in zip(hit.tolist(), moved, strict=True):
                        targets[v] = p
                    found += len(hit)
            if not found:
                break
            self.used += 1
            new = x.copy()
            moved_ids = np.fromiter(targets, dtype=np.int64, count=len(targets))
            moved_to = np.array(list(targets.values()), dtype=np.float64).reshape(-1, 3)
            for ids, elements in self.parts:
                mine = (moved_ids >= ids[0]) & (moved_ids <= ids[-1])  # ids are a range
                fixed = ids[a.status[ids] == 0]
                constrained = np.concatenate([fixed, moved_ids[mine]])
                b_local = (constrained - ids[0]).astype(np.int32)
                bc = np.vstack([a.rest_positions[fixed], moved_to[mine]])
                rest = np.ascontiguousarray(a.rest_positions[ids], dtype=np.float64)
                data = igl.ARAPData()
                igl.arap_precomputation(rest, elements, 3, b_local, data)
                new[ids] = igl.arap_solve(bc, data, np.ascontiguousarray(x[ids]))
            x = new
        return x


def state(assembly, positions: np.ndarray) -> dict:
    a = assembly
    return {
        "rest_positions": np.asarray(a.rest_positions), "positions": positions,
        "status": np.asarray(a.status), "object_index": np.asarray(a.object_index),
        "k": np.array([m.k for m in a.materials]), "h": np.array([m.h for m in a.materials]),
        "internal_edges": np.asarray(a.internal_edges), "faces": np.asarray(a.faces),
        "face_object": np.asarray(a.face_object), "surface": np.asarray(a.surface),
    }  # fmt: skip


def dynnet_solver(rigid: bool, options: dict | None, engine: str = "vectorized"):
    import dynnet
    from dynnet import DynamicNetwork
    from dynnet.meshes import paper_scene

    holder = {}

    def prepare():
        holder["net"] = DynamicNetwork.from_meshes(paper_scene(rigid_sphere=rigid))

    def solve():
        result = dynnet.run(holder["net"], engine=engine, options=options)
        holder["result"] = result
        return result.network.positions()

    return prepare, solve, holder


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--passes", type=int, nargs="+", default=[1, 3, 10])
    parser.add_argument("--gaps", type=float, nargs="+", default=[0.0, 0.25])
    parser.add_argument("--meshes", nargs="+", default=["surface", "tets"],
                        choices=("surface", "tets"))  # fmt: skip
    parser.add_argument("--rigid", action="store_true", help="the rigid-sphere scene (Figure 7)")
    parser.add_argument("--threads", action="store_true", help="leave BLAS threading alone")
    args = parser.parse_args(argv)
    from importlib.metadata import version

    from dynnet.solve.modes import OPTIONS
    from dynnet.testing.checks.surfaces import surface_crossings

    libraries = ", ".join(f"{name} {version(name)}" for name in LIBRARIES)
    print(f"{platform.node()} {platform.machine()}, {os.cpu_count()} cpus, load "
          f"{' '.join(f'{x:.1f}' for x in os.getloadavg())}; python "
          f"{platform.python_version()}, {libraries}", flush=True)  # fmt: skip
    assembly = scene(args.rigid)
    from dynnet import DynamicNetwork

    length = DynamicNetwork.from_meshes(
        __import__("dynnet.meshes", fromlist=["paper_scene"]).paper_scene(rigid_sphere=args.rigid)
    ).mean_edge_length()
    before = penetration(assembly, np.asarray(assembly.rest_positions))
    rows = []

    def measure(label, prepare, solve, extra=None):
        walls, x = [], None
        for _ in range(args.repeat):
            prepare()
            start = time.perf_counter()
            x = solve()
            walls.append(time.perf_counter() - start)
        deepest, count = penetration(assembly, x)
        crossings = surface_crossings(state(assembly, x))
        volume = crossings.details.get("volume")
        rows.append((label, statistics.median(walls), min(walls), deepest, count,
                     crossings.details["crossings"], volume, extra or ""))  # fmt: skip
        print(f"  {label}: {statistics.median(walls):.3f} s", file=sys.stderr, flush=True)

    for mesh in args.meshes:
        for passes in args.passes:
            for gap in args.gaps:
                baseline = ArapBaseline(assembly, mesh, gap, passes)
                measure(
                    f"ARAP ({mesh}), up to {passes} pass(es), gap {gap:g}", lambda: None, baseline
                )
                rows[-1] = rows[-1][:-1] + (f"{baseline.used} ARAP solve(s)",)
    variants = [("dynnet rounds (converging, vectorized)", None, "vectorized")]
    if "margin" in OPTIONS:
        variants.append(("dynnet rounds, margin 0.05 L", {"margin": 0.05}, "vectorized"))
    if "levels" in OPTIONS:
        variants.append(("dynnet multilevel rounds (levels 4)", {"levels": 4}, "vectorized"))
    variants += [("dynnet direct", None, "direct"), ("dynnet auto (the command's default)", None,
                                                     "auto")]  # fmt: skip
    for label, options, engine in variants:
        prepare, solve, holder = dynnet_solver(args.rigid, options, engine)
        measure(label, prepare, solve)
        r = holder["result"]
        verdict = "passed" if r.certificate is not None and r.certificate.passed else "FAILED"
        ran = r.settings.get("engine_choice", {}).get("engine", r.engine)
        unit = "rounds" if ran != "direct" else "outer iterations"
        rows[-1] = rows[-1][:-1] + (f"{r.status} ({ran}), {r.rounds} {unit}; certificate "
                                    f"{verdict}",)  # fmt: skip

    scene_name = "paper-rigid-sphere" if args.rigid else "paper"
    print(
        f"\nscene {scene_name}: before: deepest vertex {before[0]:.3f} inside, {before[1]} "
        f"vertices inside; L = {length:.3f}; wall = median of {args.repeat} (min)\n"
    )
    clean = [row for row in rows if row[0].startswith("ARAP") and row[4] == 0]
    reference = min(clean, key=lambda row: row[1]) if clean else None
    if reference is not None:
        print(f"ratio: wall / the fastest ARAP row leaving no vertex inside ({reference[0]}, "
              f"{reference[1]:.3f} s)\n")  # fmt: skip
    print(
        "| solver | wall s (min) | / ARAP | max penetration | / L | vertices inside | "
        "edge-triangle crossings | intersection volume | / L^3 | note |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---|")
    for label, wall, best, deepest, count, crossings, volume, note in rows:
        vol = "n/a" if volume is None else f"{volume:.4g}"
        vol_l = "n/a" if volume is None else f"{volume / length**3:.3g}"
        ratio = "-" if reference is None else f"{wall / reference[1]:.2f}"
        print(
            f"| {label} | {wall:.3f} ({best:.3f}) | {ratio} | {deepest:.4f} | "
            f"{deepest / length:.2%} | {count} | {crossings} | {vol} | {vol_l} | {note} |"
        )


if __name__ == "__main__":
    main()
