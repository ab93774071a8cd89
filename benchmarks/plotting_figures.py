"""The figures of docs/plotting.md, drawn again by the current code into docs/figures.

    python benchmarks/plotting_figures.py [--figures docs/figures] [--max-kb 150] [--no-viewer]

Runs, each as a subprocess of ``python -m dynnet``: ``run paper --engine vectorized`` (the
rounds, so the convergence figure has rounds to show), ``plot DIR --animate``, ``view DIR`` with
a starting view (the cube hidden, coloured by displacement, the default node selected) and again
with the network layer, screenshot in headless Chromium (Playwright) once the page's
``data-ready`` mark is set, and ``run paper --compare-modes``. The pictures are copied to
``FIGURES/plotting-NAME.png`` (``rounds.gif``'s frame of round 1 as ``plotting-round1.png``); one
above ``--max-kb`` is written again with a 256-colour palette. It prints one markdown row per
picture and the numbers docs/plotting.md quotes (from report.json and the results), so the text
is written from them.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from scenario_figures import shrink

ROOT = Path(__file__).resolve().parent.parent
BROWSER = "/usr/bin/chromium"


def dynnet(*argv: str) -> str:
    done = subprocess.run([sys.executable, "-m", "dynnet", *argv], capture_output=True,
                          text=True, check=False)  # fmt: skip
    if done.returncode != 0:
        raise SystemExit(f"dynnet {' '.join(argv)}: exit {done.returncode}\n{done.stderr}")
    return done.stdout


def screenshot(page: Path, picture: Path) -> None:
    """``page`` opened in headless Chromium, the viewer's part of it saved once data-ready."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=BROWSER,
                                             args=["--no-sandbox", "--headless"])  # fmt: skip
        tab = browser.new_page(viewport={"width": 1240, "height": 720})
        tab.goto(page.as_uri())
        tab.wait_for_selector('body[data-ready="true"]', timeout=60_000)
        tab.locator("#layout").screenshot(path=str(picture))
        browser.close()


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--figures", type=Path, default=ROOT / "docs" / "figures")
    parser.add_argument("--max-kb", type=int, default=150, help="palette above this size")
    parser.add_argument("--no-viewer", action="store_true", help="no browser screenshots")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    from PIL import Image

    from dynnet.drawing import default_node
    from dynnet.files.results import read_results

    args.figures.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as work:
        run = Path(work) / "paper"
        dynnet("run", "paper", "--engine", "vectorized", "--out", str(run), "--quiet")
        dynnet("plot", str(run), "--animate")
        node = default_node(run)
        pictures = {name: run / f"{name}.png" for name in (
            "scene_before", "scene_after", "section", "displacement", "convergence", "network",
            "neighbourhood")}  # fmt: skip
        with Image.open(run / "rounds.gif") as gif:
            gif.seek(1)  # one frame per trace record, round 0 first
            gif.convert("RGB").save(Path(work) / "round1.png")
        pictures["round1"] = Path(work) / "round1.png"
        if not args.no_viewer:
            page = Path(work) / "view.html"
            dynnet("view", str(run), "--out", str(page), "--hide", "cube", "--colour",
                   "displacement", "--node", str(node))  # fmt: skip
            screenshot(page, Path(work) / "viewer.png")
            pictures["viewer"] = Path(work) / "viewer.png"
            dynnet("view", str(run), "--out", str(page), "--network", "--node", str(node))
            screenshot(page, Path(work) / "viewer-network.png")
            pictures["viewer-network"] = Path(work) / "viewer-network.png"
        modes = Path(work) / "modes"
        dynnet("run", "paper", "--compare-modes", "--no-figures", "--out", str(modes), "--quiet")
        pictures["compare-modes"] = modes / "compare-modes.png"
        rows = ["| picture | KB |", "|---|---:|"]
        for name, source in pictures.items():
            target = args.figures / f"plotting-{name}.png"
            shutil.copyfile(source, target)
            shrink(target, 1024 * args.max_kb)
            rows.append(f"| {target.name} | {target.stat().st_size // 1024} |")
        res = read_results(run)
        report = json.loads((run / "report.json").read_text(encoding="utf-8"))
        modes_reports = {m: json.loads((modes / m / "report.json").read_text(encoding="utf-8"))
                         for m in ("paper", "converging")}  # fmt: skip
        moved = {name: float(res.displacement[res["object_index"] == b].max())
                 for b, name in enumerate(res.names)}  # fmt: skip
        print("\n".join(rows))
        print(f"\npaper --engine vectorized: {report['status']} after {report['rounds']} rounds; "
              f"default node {node}; largest displacement {moved}; active external edges "
              f"{report['active_external_edges']}; stability_limit "
              f"{report['settings']['stability_limit']:.4g}")  # fmt: skip
        print("compare-modes: " + "; ".join(f"{m} {r['status']} after {r['rounds']} rounds"
                                            for m, r in modes_reports.items()))  # fmt: skip


if __name__ == "__main__":
    main()
