"""Every built-in scenario through ``dynnet run``, then the independent checker on its results.

    python benchmarks/check_scenarios.py [--engine vectorized] [--max-rounds N]
        [--scenarios paper two-spheres@2x ...]

For each scenario: ``python -m dynnet run NAME --out DIR --no-figures`` in a subprocess (the
command's wall time is measured around it), then ``dynnet.testing.check_all`` on ``DIR`` with the
run's own ``eps1`` (1 % of the mean surface edge length) and ``eps2`` (1e-3 k L) from report.json.
It prints one table: rounds, status, the solve time (``wall_time_s``), the command's time, and per
check its value over its tolerance (< 1 passes) — fixed nodes unmoved, free nodes balanced,
action = reaction, contacts closed, no vertex inside (generalized winding numbers) — plus the
surface crossings and intersection volume the report records.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from dynnet.scenarios import builtin_scenarios
from dynnet.testing import check_all

CHECKS = (
    "fixed_nodes_unmoved",
    "free_nodes_balanced",
    "action_equals_reaction",
    "contacts_closed",
    "no_vertex_inside",
)


def _ratio(result) -> str:
    if not result.applicable:
        return "n/a"
    if result.value is None or not result.tolerance:
        return "pass" if result.ok else "FAIL"
    text = f"{result.value / result.tolerance:.3g}"
    return text if result.ok else f"{text} FAIL"


def row(name: str, engine: str, out: Path, max_rounds: int | None = None) -> list[str]:
    start = time.perf_counter()
    limit = [] if max_rounds is None else ["--max-rounds", str(max_rounds)]
    argv = [sys.executable, "-m", "dynnet", "run", name, "--out", str(out), "--engine", engine,
            "--no-figures", "--quiet", *limit]  # fmt: skip
    subprocess.run(argv, check=False)
    command = time.perf_counter() - start
    report = json.loads((out / "report.json").read_text())
    checked = check_all(out, report["eps1"], report["eps2"])
    crossings = report.get("surface_crossings", {})
    volume = crossings.get("intersection_volume")
    return [
        name,
        str(report["rounds"]),
        report["status"],
        f"{report['wall_time_s']:.3f}",
        f"{command:.2f}",
        *(_ratio(checked[c]) for c in CHECKS),
        "pass" if checked.ok else "FAIL",
        str(crossings.get("edge_triangle_crossings", "-")),
        "-" if volume is None else f"{volume:.3g}",
    ]


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--engine", default="vectorized")
    parser.add_argument("--max-rounds", type=int, help="passed to dynnet run (default: the file's)")
    parser.add_argument("--scenarios", nargs="*", default=sorted(builtin_scenarios()),
                        help="built-in names or files, NAME@2x for a level")  # fmt: skip
    args = parser.parse_args(argv)
    header = ["scenario", "rounds", "status", "solve s", "command s",
              *(f"{c} (value/tol)" for c in CHECKS), "checker", "edge-triangle crossings",
              "intersection volume"]  # fmt: skip
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.scenarios:
            cells = row(name, args.engine, Path(tmp) / name, args.max_rounds)
            lines.append("| " + " | ".join(cells) + " |")
            print(lines[-1], file=sys.stderr, flush=True)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
