"""The figures of docs/scenarios.md: every built-in run once, its pictures copied into docs/figures.

    python benchmarks/scenario_figures.py [--scenarios NAME ...] [--figures docs/figures]

For each scenario (default: every built-in, at 1x; ``NAME@2x`` works too):
``python -m dynnet run NAME --out DIR --quiet`` in a subprocess (figures on), then ``DIR``'s
``scene_after.png`` and ``section.png`` are copied to ``FIGURES/scenario-NAME-scene_after.png``
and ``FIGURES/scenario-NAME-section.png``. A picture above ``--max-kb`` (150) is written again
with a 256-colour palette. It prints one markdown row per scenario (status, rounds and solve time
from report.json, the pictures' sizes): the numbers the text quotes come from here, not by hand.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from dynnet.scenarios import builtin_scenarios

ROOT = Path(__file__).resolve().parent.parent
PICTURES = ("scene_after.png", "section.png")


def shrink(path: Path, max_bytes: int) -> None:
    """Rewrite ``path`` with a 256-colour palette when it is larger than ``max_bytes``."""
    if path.stat().st_size <= max_bytes:
        return
    from PIL import Image

    with Image.open(path) as image:
        small = image.convert("RGB").quantize(colors=256, method=Image.Quantize.MEDIANCUT)
    small.save(path, optimize=True)


def figures(name: str, figures_dir: Path, work: Path, max_bytes: int) -> list[str]:
    """Run ``name``, copy its pictures; the markdown row."""
    out = work / name.replace("@", "_")
    done = subprocess.run(
        [sys.executable, "-m", "dynnet", "run", name, "--out", str(out), "--quiet"],
        capture_output=True,
        text=True,
        check=False,
    )
    if not (out / "report.json").is_file():
        raise SystemExit(f"{name}: dynnet run wrote no report (exit {done.returncode}):\n"
                         f"{done.stderr[-2000:]}")  # fmt: skip
    report = json.loads((out / "report.json").read_text(encoding="utf-8"))
    sizes = []
    for picture in PICTURES:
        target = figures_dir / f"scenario-{name}-{picture}"
        shutil.copyfile(out / picture, target)
        shrink(target, max_bytes)
        sizes.append(f"{target.name} ({target.stat().st_size // 1024} KB)")
    return [name, report["status"], str(report["rounds"]), f"{report['wall_time_s']:.2f}",
            ", ".join(sizes)]  # fmt: skip


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", nargs="*", default=sorted(builtin_scenarios()))
    parser.add_argument("--figures", type=Path, default=ROOT / "docs" / "figures")
    parser.add_argument("--max-kb", type=int, default=150, help="palette above this size")
    args = parser.parse_args(argv)
    args.figures.mkdir(parents=True, exist_ok=True)
    lines = ["| scenario | status | rounds | solve s | pictures |", "|---|---|---:|---:|---|"]
    with tempfile.TemporaryDirectory() as work:
        for name in args.scenarios:
            cells = figures(name, args.figures, Path(work), 1024 * args.max_kb)
            lines.append("| " + " | ".join(cells) + " |")
            print(lines[-1], file=sys.stderr, flush=True)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
