"""The notebooks of docs/notebooks run in a real Jupyter kernel without an error, are stored
without outputs (nothing stale can pass: the site and this test execute them), and the viewer
they show inline works in a headless Chromium on the notebook's HTML export (nbconvert): the
canvas draws, nothing is fetched, no console error, a click on a vertex shows its state.

Skipped only when the kernel packages are missing and ``DYNNET_REQUIRE_BROWSER`` is unset
(``.ci/run`` sets it and installs ``.[test]``); the time of each notebook is printed.
"""

from __future__ import annotations

import html
import io
import json
import os
import re
import time
from pathlib import Path

import numpy as np
import pytest

import dynnet
from dynnet.files.results import read_results
from dynnet.files.trace import Trace
from dynnet.notebook import NotebookProgress, show
from dynnet.viewer import viewer_html

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "docs" / "notebooks").glob("*.ipynb"))
REQUIRED = os.environ.get("DYNNET_REQUIRE_BROWSER") == "1"
BROWSER = "/usr/bin/chromium"
BROWSER_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                "--disable-background-networking", "--disable-component-update",
                "--disable-sync"]  # fmt: skip
#: nbclient's limit on one cell, in seconds (each notebook runs in well under this in all)
CELL_TIMEOUT = 60


def _kernel_packages():
    try:
        import nbclient
        import nbconvert
        import nbformat
    except ImportError:
        if REQUIRED:
            raise
        pytest.skip("nbclient / nbconvert / nbformat are not installed (pip install -e '.[test]')")
    return nbclient, nbconvert, nbformat


@pytest.fixture(scope="module")
def executed(request, tmp_path_factory):
    """Every notebook executed once in a fresh python3 kernel: name -> (notebook, seconds)."""
    nbclient, _, nbformat = _kernel_packages()
    work = tmp_path_factory.mktemp("notebooks")
    done = {}
    for path in NOTEBOOKS:
        notebook = nbformat.read(path, as_version=4)
        start = time.perf_counter()
        nbclient.NotebookClient(notebook, timeout=CELL_TIMEOUT, kernel_name="python3",
                                resources={"metadata": {"path": str(work)}}).execute()  # fmt: skip
        done[path.stem] = (notebook, time.perf_counter() - start)
    plugins = request.config.pluginmanager
    reporter, capture = plugins.get_plugin("terminalreporter"), plugins.get_plugin("capturemanager")
    if reporter is not None and capture is not None:
        times = ", ".join(f"{name} {seconds:.1f} s" for name, (_, seconds) in done.items())
        total = sum(seconds for _, seconds in done.values())
        with capture.global_and_fixture_disabled():  # on the terminal, past pytest's capture
            reporter.write_line(f"\nnotebooks executed in {total:.1f} s: {times}")
    return done


def _outputs(notebook, kind: str) -> str:
    """All ``kind`` outputs (``stdout`` text, or a mime type like ``text/html``) of a notebook."""
    found = []
    for cell in notebook.cells:
        for output in cell.get("outputs", []):
            if kind == "stdout" and output.get("name") == "stdout":
                found.append(output["text"])
            elif kind in output.get("data", {}):
                found.append(output["data"][kind])
    return "\n".join(found)


def test_the_three_notebooks_are_there_and_stored_without_outputs():
    assert [p.stem for p in NOTEBOOKS] == ["paper-experiment", "paper-section-by-section",
                                           "write-a-property-test"]  # fmt: skip
    for path in NOTEBOOKS:
        notebook = json.loads(path.read_text(encoding="utf-8"))
        assert notebook["metadata"]["kernelspec"]["name"] == "python3"
        for cell in notebook["cells"]:
            if cell["cell_type"] == "code":
                assert cell["outputs"] == [] and cell["execution_count"] is None, (
                    f"{path.name} holds outputs: clear them (the docs build executes it)"
                )


def test_every_notebook_runs_without_an_error_in_a_real_kernel(executed):
    assert set(executed) == {p.stem for p in NOTEBOOKS}
    for name, (notebook, _) in executed.items():
        errors = [o for c in notebook.cells for o in c.get("outputs", [])
                  if o.get("output_type") == "error"]  # fmt: skip
        assert not errors, f"{name}: {errors[0]['ename']}: {errors[0]['evalue']}"
        warned = [o["text"] for c in notebook.cells for o in c.get("outputs", [])
                  if o.get("name") == "stderr"]  # fmt: skip
        assert not warned, f"{name} shows the reader a warning: {warned[0][:300]}"
        assert all(c.get("execution_count") for c in notebook.cells if c.cell_type == "code")
    # each has its figures and says what its text claims
    section, experiment, testing = (executed[n][0] for n in ("paper-section-by-section",
                                    "paper-experiment", "write-a-property-test"))  # fmt: skip
    assert "largest difference between the engines" in _outputs(section, "stdout")
    assert "literal paper: diverged" in _outputs(experiment, "stdout")
    assert "the property failed" in _outputs(testing, "stdout")
    assert "Falsifying example" in _outputs(testing, "stdout") or "Failing test case" in _outputs(
        testing, "stdout")  # fmt: skip
    for notebook, figures in ((section, 1), (experiment, 4), (testing, 2)):
        assert _outputs(notebook, "image/png").count("\n") + 1 >= figures


def test_the_progress_bar_of_the_run_ends_full_with_the_last_round(executed):
    notebook = executed["paper-experiment"][0]
    bars = re.findall(r'<progress value="(\d+)" max="(\d+)".*?<code>(.*?)</code>',
                      _outputs(notebook, "text/html"))  # fmt: skip
    assert len(bars) == 2  # the converging run and the literal one, each its own display
    for value, most, text in bars:
        assert value == most == "1000" and "done" in text
    rounds = [int(re.search(r"round (\d+)/1000", text)[1]) for _, _, text in bars]
    stdout = _outputs(notebook, "stdout")
    literal = int(re.search(r"literal paper: diverged after (\d+) rounds", stdout)[1])
    converging = int(re.search(r"converging mode: converged after (\d+) rounds", stdout)[1])
    assert rounds == [converging, literal]


def test_the_progress_bar_is_silent_outside_a_notebook():
    progress = NotebookProgress(max_rounds=10)
    assert not progress.active
    net = dynnet.DynamicNetwork.from_meshes(dynnet.testing.two_boxes())
    dynnet.run(net, engine="vectorized", max_rounds=3, callback=progress)
    progress.close()
    assert progress.record.round == 3 and progress._handle is None


def test_show_embeds_the_viewer_page_of_every_kind_of_source(saved_run):
    page = viewer_html(saved_run)
    srcdoc = lambda shown: html.unescape(  # noqa: E731
        re.search(r'srcdoc="([^"]*)"', shown._repr_html_())[1]
    )
    assert srcdoc(show(saved_run)) == page
    assert srcdoc(show(str(saved_run))) == page
    assert srcdoc(read_results(saved_run).view()) == page
    frame = read_results(saved_run).view(height=500)._repr_html_()
    assert "height: 500px" in frame and 'sandbox="allow-scripts"' in frame
    # a Results held in memory (no trace): before and after, the page says so
    in_memory = read_results(saved_run)
    in_memory.directory = None
    assert "No trace in this directory" in srcdoc(show(in_memory))
    with pytest.raises(TypeError, match="not a RunResult, Results or a results directory"):
        show(42)


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    """A headless Chromium (Playwright) whose every request outside file:, data: and about: is
    refused and recorded; skips without one unless DYNNET_REQUIRE_BROWSER."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        if REQUIRED:
            raise
        pytest.skip("playwright is not installed")
    if not Path(BROWSER).is_file():
        if REQUIRED:
            pytest.fail(f"DYNNET_REQUIRE_BROWSER=1 but {BROWSER} is missing")
        pytest.skip(f"{BROWSER} is missing")
    with sync_playwright() as playwright:
        context = playwright.chromium.launch_persistent_context(
            str(tmp_path_factory.mktemp("chromium-profile")), executable_path=BROWSER,
            headless=True, args=BROWSER_ARGS, viewport={"width": 1280, "height": 900},
        )  # fmt: skip
        context.fetched = []

        def refuse(route):
            context.fetched.append(route.request.url)
            route.abort()

        context.route(re.compile(r"^(?!file:|data:|about:|blob:).*"), refuse)
        page = context.new_page()
        page.errors = []
        page.on("console", lambda m: page.errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: page.errors.append(str(e)))
        yield page
        context.close()


def test_the_inline_viewer_works_in_the_notebooks_html_export(executed, browser, tmp_path):
    from nbconvert import HTMLExporter

    notebook = executed["paper-experiment"][0]
    exporter = HTMLExporter(mathjax_url="", require_js_url="")  # no CDN scripts: nothing fetched
    body, _ = exporter.from_notebook_node(notebook)
    export = tmp_path / "paper-experiment.html"
    export.write_text(body, encoding="utf-8")
    page = browser
    page.goto(export.as_uri())
    frame_element = page.locator("iframe.dynnet-viewer")
    assert frame_element.count() == 1
    frame_element.scroll_into_view_if_needed()
    frame = frame_element.element_handle().content_frame()
    frame.wait_for_function("window.dynnetViewer !== undefined")
    frame.evaluate("window.dynnetViewer.ready")
    from PIL import Image

    shot = np.asarray(Image.open(io.BytesIO(frame.locator("#view").screenshot())).convert("RGB"))
    assert shot.astype(float).std() > 10.0, "the canvas is blank"
    # the run the notebook made, again in this process (deterministic): the page's last frame
    trace = Trace(every=4)
    result = dynnet.scenarios.load_scenario("paper").run(engine="vectorized", trace=trace)
    frames = frame.evaluate("window.dynnetViewer.frames.length")
    assert frames == 1 + len(trace.rounds)
    assert frame.evaluate("window.dynnetViewer.frame") == frames - 1
    names = list(result.network.names)
    frame.locator("#objects input").nth(names.index("cube")).uncheck()  # to see the sphere's cap
    sphere = result.network.object_index == names.index("sphere")
    contacts = np.flatnonzero((trace.chi2_count[-1] > 0) & sphere[trace.nodes]).tolist()
    visible = frame.evaluate(f"{contacts}.filter(i => window.dynnetViewer.visible(i))")
    assert visible, "no contact vertex is in view"
    node = visible[0]
    x, y = frame.evaluate(f"window.dynnetViewer.project({node})")
    box = frame_element.bounding_box()  # project() is in the frame's page coordinates
    page.mouse.click(box["x"] + x, box["y"] + y)
    assert frame.evaluate("window.dynnetViewer.selected") == node
    text = lambda name: frame.inner_text(f"#state-{name}")  # noqa: E731
    assert int(text("id")) == node
    assert int(text("chi2")) == trace.chi2_count[-1, node] > 0
    assert int(text("chi3")) == trace.chi3[-1] == result.rounds
    chi1 = [float(v) for v in text("chi1").strip("()").split(",")]
    assert chi1 == pytest.approx(trace.chi1[-1, node], rel=1e-5, abs=1e-6)
    assert page.errors == [], page.errors
    assert page.context.fetched == [], f"the page fetched {page.context.fetched[:3]}"
