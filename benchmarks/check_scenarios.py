"""Every built-in scenario at every overlap level through ``dynnet run``, judged by its certificate.

    python benchmarks/check_scenarios.py [--engines vectorized direct] [--levels 1 2 3]
        [--max-rounds N] [--scenarios paper two-spheres ...]

For each scenario, level and engine: ``python -m dynnet run NAME@<level>x --out DIR --engine E
--no-figures`` in a subprocess (its wall time measured around it), then the certificate from
``report.json`` (docs/certificate.md) and, as a second opinion, the certificate recomputed from
``state.npz`` by ``dynnet.testing.certificate_of`` (the two must agree). It prints one table:
status, rounds, the solve time (``wall_time_s``), the certificate's items (deepest vertex inside
over eps1, edge-triangle crossings, largest mobile force over eps2, worst third-law mismatch over
its 1 %) and its time as a share of the solve, and the crossings the rest state starts with.
A summary counts the rows converged (certified) per engine.
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from dynnet.certificate import certify
from dynnet.scenarios import builtin_scenarios, load_scenario
from dynnet.testing import certificate_of


def _over(item) -> str:
    if not item["evaluated"]:
        return "n/e"
    value, limit = item["value"], item["limit"]
    if value is None:
        return "-"
    text = f"{value / limit:.2g}" if limit else f"{value:g}"
    return text if item["passed"] else f"**{text}**"


def _rest_crossings(name: str) -> int:
    """Edge-triangle crossings of the scene at rest (what the run starts from)."""
    net = load_scenario(name).network()
    state = {
        "rest_positions": net.rest_positions, "positions": net.rest_positions,
        "status": net.status, "object_index": net.object_index, "k": net.k, "h": net.h,
        "faces": net.faces, "face_object": net.face_object,
        "object_names": np.asarray(net.names),
    }  # fmt: skip
    return int(certify(state, 1.0, 1.0)["edge_crossings"].value)


def row(name: str, engine: str, out: Path, max_rounds: int | None) -> tuple[list[str], bool]:
    start = time.perf_counter()
    limit = [] if max_rounds is None else ["--max-rounds", str(max_rounds)]
    argv = [sys.executable, "-m", "dynnet", "run", name, "--out", str(out), "--engine", engine,
            "--no-figures", "--quiet", *limit]  # fmt: skip
    done = subprocess.run(argv, check=False, capture_output=True, text=True)
    command = time.perf_counter() - start
    if not (out / "report.json").is_file():
        message = (done.stderr.strip().splitlines() or ["no report"])[-1]
        return [name, engine, "refused" if done.returncode == 2 else "error", *["-"] * 8,
                message[:80]], False  # fmt: skip
    report = json.loads((out / "report.json").read_text())
    cert = report["certificate"]
    items = cert["items"]
    again = certificate_of(out)
    agree = (
        again.passed == cert["passed"]
        and again["edge_crossings"].value == (items["edge_crossings"]["value"])
    )
    solve = report["wall_time_s"] or float("nan")
    return [
        name,
        engine,
        report["status"],
        str(report["rounds"]),
        f"{solve:.2f}",
        f"{command:.1f}",
        _over(items["vertices_inside"]),
        _over(items["edge_crossings"]),
        _over(items["free_node_force"]),
        _over(items["third_law"]),
        f"{100 * report['certificate_time_s'] / solve:.1f} %" + ("" if agree else " (DISAGREE)"),
        "",
    ], report["status"] == "converged"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--engines", nargs="*", default=["vectorized", "direct"])
    parser.add_argument("--levels", nargs="*", type=float, default=[1.0, 2.0, 3.0])
    parser.add_argument("--max-rounds", type=int, help="passed to dynnet run (default: the file's)")
    parser.add_argument("--scenarios", nargs="*", default=sorted(builtin_scenarios()))
    args = parser.parse_args(argv)
    print(f"python {platform.python_version()}, numpy {np.__version__}, {platform.machine()}; "
          f"max_rounds {args.max_rounds or 'as in the files'}\n")  # fmt: skip
    header = ["scenario", "engine", "status", "rounds", "solve s", "command s",
              "deepest inside / eps1", "edge crossings (rest)", "max mobile force / eps2",
              "third law / 1 %", "certificate / solve", "note"]  # fmt: skip
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    converged = {engine: 0 for engine in args.engines}
    # refused because fixed nodes overlap fixed nodes: no deformation can resolve the scene
    ill_posed = {engine: 0 for engine in args.engines}
    total = 0
    with tempfile.TemporaryDirectory() as tmp:
        for base in args.scenarios:
            for level in args.levels:
                name = base if level == 1 else f"{base}@{level:g}x"
                rest = _rest_crossings(name)
                for engine in args.engines:
                    cells, ok = row(name, engine, Path(tmp) / f"{name}-{engine}", args.max_rounds)
                    if cells[7] not in ("-",):
                        cells[7] = f"{cells[7]} ({rest})"
                    converged[engine] += ok
                    ill_posed[engine] += cells[2] == "refused" and "both are fixed" in cells[-1]
                    lines.append("| " + " | ".join(cells) + " |")
                    print(lines[-1], file=sys.stderr, flush=True)
                total += 1
    print("\n".join(lines))
    print()
    for engine, count in converged.items():
        print(
            f"{engine}: {count} of {total} converged and certified; {ill_posed[engine]} refused "
            "at once because fixed nodes overlap fixed nodes (no deformation resolves them)"
        )
    print("\nvalues are over their limit (< 1 passes; bold fails); n/e: not evaluated")


if __name__ == "__main__":
    main()
