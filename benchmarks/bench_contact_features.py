"""Contacts at edges and corners: every scene, engine and margin, judged by the independent checks.

    python benchmarks/bench_contact_features.py [--scenes corner cylinder builtins] \
        [--engines vectorized direct] [--margins 0 0.05 0.1] [--max-rounds 2000] \
        [--direct-iterations 200] [--json runs.jsonl] [--compare before.jsonl]

Scenes (issue 10):

* ``corner``: a cube (edge 30, 6 x 6 per face) standing on a corner, the corner pressed 6 units
  (1.05 mean edge lengths) into the top face of a block (edge 60, 12 x 12 per face); the block
  held below z = 0, the cube above its centre; interior grids (7.5), tetrahedral edges; 1634
  nodes.
* ``cylinder``: a cylinder (r 15, length 60, a ``trimesh.creation.cylinder`` subdivided to edges
  of 5) lying along x across the block's top edge x = z = 30, pushed 5 units into the top face, so
  the straight edge cuts a chord through its curved side; the cylinder held above its axis; 3176
  nodes.
* ``builtins``: every built-in scenario (``dynnet.scenarios.builtin_scenarios()``).

Each run: ``dynnet.run(network, engine=..., max_rounds=..., options={"margin": m})`` (the
converging mode's defaults otherwise), then ``dynnet.testing.check_all`` on the final state with
the run's ``eps1`` and ``eps2``: ``no_vertex_inside`` (deepest vertex, and how many are inside) and
``surface_crossings`` (edge-triangle crossings between objects). It prints a markdown table:
status, rounds (outer iterations for ``direct``), wall time of ``dynnet.run``, the largest force on
a mobile node over ``eps2``, the deepest vertex over ``eps1`` (count inside), crossings.

The direct solver refuses an object with no fixed node (``three-objects``' free ball): "refused".
``--json`` appends every run as a JSON line; ``--compare FILE`` reads such a file (e.g. from a run
of the code before a change) and prints both side by side. Only the public API is used, so the
script runs against older versions of dynnet too.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import trimesh

from dynnet import DynamicNetwork, Material, run
from dynnet.errors import InputError
from dynnet.meshes import Body, interior_grid, subdivided_box
from dynnet.scenarios import builtin_scenarios, load_scenario
from dynnet.testing import check_all, state_from_run

GRID = 7.5


def _interior(mesh: trimesh.Trimesh, translation) -> np.ndarray:
    placed = mesh.copy()
    placed.apply_translation(translation)
    return interior_grid(placed, GRID, (GRID / 2,) * 3, 3.0)


def _rotation_to(direction, target=(0.0, 0.0, 1.0)) -> np.ndarray:
    """The rotation taking the unit vector along ``direction`` to ``target`` (Rodrigues)."""
    v = np.asarray(direction, float) / np.linalg.norm(direction)
    t = np.asarray(target, float)
    axis = np.cross(v, t)
    s, c = np.linalg.norm(axis), float(v @ t)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + k + k @ k * ((1 - c) / s**2)


def _block() -> Body:
    block = subdivided_box(60.0, 12)
    return Body("block", block, Material(1.0), fixed="z <= 0", interior=_interior(block, (0, 0, 0)),
                edge_rule="tetrahedra")  # fmt: skip


def corner_scene(depth: float = 6.0) -> DynamicNetwork:
    """The cube on its corner pressed ``depth`` into the block's top face (z = 30)."""
    cube = subdivided_box(30.0, 6)
    cube.vertices = cube.vertices @ _rotation_to([-1, -1, -1]).T  # the corner (-,-,-) down
    t = (0.0, 0.0, 30.0 - depth - float(cube.vertices[:, 2].min()))
    return DynamicNetwork.from_meshes([
        _block(),
        Body("cube", cube, Material(1.0), fixed=f"z >= {t[2]}", interior=_interior(cube, t),
             translation=t, edge_rule="tetrahedra"),
    ])  # fmt: skip


def cylinder_scene(depth: float = 5.0, radius: float = 15.0, length: float = 60.0,
                   size: float = 5.0) -> DynamicNetwork:  # fmt: skip
    """The cylinder along x across the block's top edge, ``depth`` into its top face."""
    sections = int(round(2 * np.pi * radius / size))
    cylinder = trimesh.creation.cylinder(radius=radius, height=length, sections=sections)
    vertices, faces = trimesh.remesh.subdivide_to_size(cylinder.vertices, cylinder.faces, size)
    along_x = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0.0]])
    cylinder = trimesh.Trimesh(vertices @ along_x.T, faces)
    t = (30.0, 0.0, 30.0 + radius - depth)
    return DynamicNetwork.from_meshes([
        _block(),
        Body("cylinder", cylinder, Material(1.0), fixed=f"z >= {t[2]}",
             interior=_interior(cylinder, t), translation=t, edge_rule="tetrahedra"),
    ])  # fmt: skip


SCENES = {"corner": corner_scene, "cylinder": cylinder_scene}


def networks(names):
    """``(name, builder)`` of the scenes asked for (``builtins`` expands to every built-in)."""
    for name in names:
        if name == "builtins":
            for builtin in builtin_scenarios():
                yield builtin, load_scenario(builtin).network
        elif name in SCENES:
            yield name, SCENES[name]
        else:
            yield name, load_scenario(name).network


def measure(name, build, engine, margin, max_rounds, direct_iterations) -> dict:
    network = build()
    limit = direct_iterations if engine == "direct" else max_rounds
    start = time.perf_counter()
    try:
        result = run(network, engine=engine, max_rounds=limit, options={"margin": margin})
    except InputError as error:  # the direct solver refuses an object without a fixed node
        return {"scene": name, "engine": engine, "margin": margin, "status": "refused",
                "reason": str(error), "nodes": network.n_nodes}  # fmt: skip
    wall = time.perf_counter() - start
    report = check_all(state_from_run(result), result.eps1, result.eps2)
    inside, crossings = report["no_vertex_inside"], report["surface_crossings"]
    examples = crossings.details.get("examples", [])
    return {
        "scene": name,
        "engine": engine,
        "margin": margin,
        "status": result.status,
        "rounds": result.rounds,
        "seconds": wall,
        "force": result.history[-1].max_force / result.eps2 if result.history else 0.0,
        "deepest": inside.value / result.eps1,
        "inside": int(inside.details.get("inside", 0)) if inside.details else 0,
        "crossings": int(crossings.value),
        "examples": examples,
        "nodes": network.n_nodes,
    }


def _cells(row: dict | None) -> list[str]:
    if row is None:
        return ["", "", "", "", "", ""]
    if row["status"] == "refused":
        return ["refused", "", "", "", "", ""]
    return [
        row["status"],
        str(row["rounds"]),
        f"{row['seconds']:.1f}",
        f"{row['force']:.3g}",
        f"{row['deepest']:.2f} ({row['inside']})",
        str(row["crossings"]),
    ]


def table(rows: list[dict], before: list[dict] | None = None) -> str:
    key = ("scene", "engine", "margin")
    head = ["status", "rounds", "s", "max F / eps2", "deepest / eps1 (inside)", "crossings"]
    if before is None:
        lines = ["| scene | engine | margin | " + " | ".join(head) + " |"]
        lines.append("|" + "---|" * (3 + len(head)))
        for row in rows:
            lines.append(f"| {row['scene']} | {row['engine']} | {row['margin']:g} | "
                         + " | ".join(_cells(row)) + " |")  # fmt: skip
        return "\n".join(lines)
    old = {tuple(r[k] for k in key): r for r in before}
    head2 = [f"{h} before" for h in head] + [f"{h} after" for h in head]
    lines = ["| scene | engine | margin | " + " | ".join(head2) + " |"]
    lines.append("|" + "---|" * (3 + len(head2)))
    for row in rows:
        was = old.get(tuple(row[k] for k in key))
        lines.append(f"| {row['scene']} | {row['engine']} | {row['margin']:g} | "
                     + " | ".join(_cells(was) + _cells(row)) + " |")  # fmt: skip
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", nargs="+", default=["corner", "cylinder", "builtins"])
    parser.add_argument("--engines", nargs="+", default=["vectorized", "direct"])
    parser.add_argument("--margins", nargs="+", type=float, default=[0.0, 0.05, 0.1])
    parser.add_argument("--max-rounds", type=int, default=2000)
    parser.add_argument("--direct-iterations", type=int, default=200)
    parser.add_argument("--json", type=Path, help="append every run to this JSON-lines file")
    parser.add_argument("--compare", type=Path, help="a JSON-lines file of earlier runs")
    args = parser.parse_args()
    rows = []
    for name, build in networks(args.scenes):
        for engine in args.engines:
            for margin in args.margins:
                row = measure(name, build, engine, margin, args.max_rounds,
                              args.direct_iterations)  # fmt: skip
                rows.append(row)
                if args.json is not None:
                    with args.json.open("a") as out:
                        out.write(json.dumps(row) + "\n")
    before = None
    if args.compare is not None:
        before = [json.loads(line) for line in args.compare.read_text().splitlines() if line]
    print(table(rows, before))


if __name__ == "__main__":
    main()
