"""Figures, the network graph, the animation and the HTML viewer of a saved run (issue 5).

Every check reads back what was written or drawn: images non-blank and of the right size, as
many GIF frames as trace records, as many segments as edges, the viewer's state panel equal to
the trace."""

from __future__ import annotations

import io
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import dynnet
from dynnet.cli import main
from dynnet.errors import InputError
from dynnet.files.trace import Trace

matplotlib = pytest.importorskip("matplotlib")

import dynnet.drawing.scene  # noqa: E402, F401 - drawing.scene
from dynnet import drawing  # noqa: E402
from dynnet.drawing import DPI, FIGURE_FILES, FIGURE_SIZE  # noqa: E402
from dynnet.files.results import read_results  # noqa: E402
from dynnet.viewer import viewer_data, viewer_html, write_viewer  # noqa: E402
from dynnet.vocabulary import legend as vocabulary_legend  # noqa: E402


def call(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    return main(list(argv), stdout=out, stderr=err), out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def run_dir(saved_run) -> Path:
    """A saved run (conftest's small scenario) with its trace of all nodes, no figures."""
    return saved_run


@pytest.fixture(scope="module")
def results(run_dir):
    return read_results(run_dir)


@pytest.fixture(scope="module")
def plotted(run_dir, tmp_path_factory) -> tuple[int, str, Path]:
    out = tmp_path_factory.mktemp("figures")
    code, stdout, err = call("plot", str(run_dir), "--out", str(out), "--node", "3", "--depth",
                             "1", "--animate")  # fmt: skip
    assert code == 0, err
    return code, stdout, out


def _pixels(path: Path) -> np.ndarray:
    from matplotlib.image import imread

    return imread(path)


def test_import_dynnet_does_not_import_matplotlib():
    code = ("import sys, dynnet, dynnet.drawing, dynnet.viewer, dynnet.cli; "
            "print('matplotlib' in sys.modules)")  # fmt: skip
    env = dict(os.environ, PYTHONPATH=str(Path(dynnet.__file__).parents[1]))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         check=True)  # fmt: skip
    assert out.stdout.strip() == "False"


def test_plot_writes_every_figure_non_blank_and_of_the_documented_size(plotted):
    _, stdout, out = plotted
    names = [*FIGURE_FILES, "network.png", "neighbourhood.png", "rounds.gif"]
    assert stdout.split() == [str(out / name) for name in names]
    width, height = round(FIGURE_SIZE[0] * DPI), round(FIGURE_SIZE[1] * DPI)
    for name in names[:-1]:
        image = _pixels(out / name)
        assert image.shape[:2] == (height, width), name
        assert image[..., :3].std() > 0.05, f"{name} is (nearly) blank"


def test_gif_has_one_frame_per_trace_record(plotted, run_dir):
    from PIL import Image

    records = len(Trace.load(run_dir / "trace.npz").rounds)
    with Image.open(plotted[2] / "rounds.gif") as gif:
        assert gif.n_frames == records > 2
        gif.seek(gif.n_frames - 1)
        last = np.asarray(gif.convert("RGB"), dtype=float)
    assert last.std() > 5.0


def _edge_pairs(res) -> tuple[set, set]:
    internal = {tuple(sorted(map(int, p))) for p in res["internal_edges"]}
    external = {tuple(sorted(map(int, p))) for p in res["correspondences"]}
    return internal, external


def test_network_draws_one_segment_per_edge_and_one_point_per_node(results):
    """Penetrating means deeper than eps1 inside another object (the run's own depth, state.npz),
    in contact means chi2 non-empty: the two are told apart, each node drawn once, and the title
    counts the active external edges as report.json does."""
    drawn = drawing.draw_network(results, layout="xz")
    internal, external = _edge_pairs(results)
    assert len(external) > 0, "the scene must have contacts for this test"
    assert len(drawn.internal.get_segments()) == len(internal)
    assert len(drawn.external.get_segments()) == len(external)
    chi2 = set(results["correspondences"][:, 0].tolist())
    deep = set(np.flatnonzero(results["depth"] > results.report["eps1"]).tolist())
    status = results["status"]
    n = len(status)
    expected = {
        "fixed": sum(1 for i in range(n) if status[i] == 0 and i not in chi2 | deep),
        "mobile": sum(1 for i in range(n) if status[i] == 1 and i not in chi2 | deep),
        "in contact": len(chi2 - deep),
        "penetrating": len(deep),
    }
    assert {k: len(c.get_offsets()) for k, c in drawn.nodes.items()} == expected
    assert expected["in contact"] > 0
    # the xz projection puts each node at its (x, z)
    i = max(chi2)
    assert np.allclose(drawn.positions[i], results.positions[i][[0, 2]])
    legend = [t.get_text() for t in drawn.legend.get_texts()]
    assert legend[-4:] == [f"{vocabulary_legend(k)}: {expected[k]}" for k in expected]
    assert legend[-1].startswith("penetrating (deeper than eps1 inside another object)")
    assert f" {results.report['active_external_edges']} active external edges" in (
        drawn.ax.get_title()
    )


def _within(res, node: int, depth: int) -> set[int]:
    """Breadth-first search over internal edges and correspondences (the test's own)."""
    internal, external = _edge_pairs(res)
    neighbours: dict[int, set[int]] = {}
    for a, b in internal | external:
        neighbours.setdefault(a, set()).add(b)
        neighbours.setdefault(b, set()).add(a)
    seen, frontier = {node}, {node}
    for _ in range(depth):
        frontier = {m for v in frontier for m in neighbours.get(v, ())} - seen
        seen |= frontier
    return seen


@pytest.mark.parametrize("depth", [0, 1, 2])
def test_neighbourhood_holds_the_nodes_within_depth_and_their_edges(results, depth):
    node = drawing.default_node(results)
    drawn = drawing.draw_network(results, node=node, depth=depth, layout="spring")
    inside = _within(results, node, depth)
    assert set(drawn.graph.nodes) == inside
    internal, external = _edge_pairs(results)
    among = lambda pairs: [p for p in pairs if p[0] in inside and p[1] in inside]  # noqa: E731
    assert len(drawn.internal.get_segments()) == len(among(internal))
    assert len(drawn.external.get_segments()) == len(among(external))
    assert sum(len(c.get_offsets()) for c in drawn.nodes.values()) == len(inside)


def test_chi_labels_show_each_nodes_state(results):
    node = drawing.default_node(results)
    drawn = drawing.draw_network(results, node=node, depth=1, labels="chi", layout="xz")
    assert len(drawn.labels) == len(drawn.graph)
    text = next(t.get_text() for t in drawn.labels if t.get_text().startswith(f"{node}\n"))
    chi2 = sorted(results["correspondences"][results["correspondences"][:, 0] == node, 1])
    assert "chi2={" + ", ".join(map(str, chi2)) + "}" in text
    assert f"chi3={results['chi3'][node]}" in text


def test_spring_layout_is_seeded_and_bad_arguments_are_named(results):
    first = drawing.draw_network(results, node=0, depth=1, layout="spring", seed=3).positions
    again = drawing.draw_network(results, node=0, depth=1, layout="spring", seed=3).positions
    assert all(np.array_equal(first[i], again[i]) for i in first)
    with pytest.raises(InputError, match="layout = 'sideways'"):
        drawing.draw_network(results, layout="sideways")
    with pytest.raises(InputError, match="node = 10000"):
        drawing.draw_network(results, node=10_000)
    with pytest.raises(InputError, match="labels"):
        drawing.draw_network(results, labels="yes")


def test_network_of_a_live_network_before_a_run():
    """A DynamicNetwork is drawn too: no external edges before any correspondence."""
    P = np.zeros((5, 3))
    P[:, 0] = [0.0, 1.0, 2.0, 1.6, 2.6]
    net = dynnet.DynamicNetwork.from_arrays(
        P, [0, 0, 0, 1, 1], [0, 1, 1, 1, 0], [[0, 1], [1, 2], [3, 4]], dynnet.Material(1.0)
    )
    drawn = drawing.draw_network(net, layout="xy", labels="id")
    assert len(drawn.internal.get_segments()) == 3 and len(drawn.external.get_segments()) == 0
    assert len(drawn.nodes["fixed"].get_offsets()) == 2
    assert sorted(t.get_text() for t in drawn.labels) == ["0", "1", "2", "3", "4"]


def test_convergence_curves_hold_the_history_with_log_zeros_marked(results):
    lines = drawing.draw_convergence(results)
    history = results.history
    for panel in ("max_penetration", "max_force"):
        curve = lines[panel][0]
        zeros = [line for line in lines[panel] if line.get_marker() == "v"]
        marked = sum(len(line.get_xdata()) for line in zeros)
        if curve.axes.get_yscale() == "log":  # zeros are not on the curve but marked
            assert marked == int((history[panel] == 0).sum())
            assert np.isnan(curve.get_ydata()).sum() == int((history[panel] <= 0).sum())
        else:  # values within a factor of 10: a linear scale, zeros on the curve
            assert marked == 0 and np.array_equal(curve.get_ydata(), history[panel])
    curve = lines["penetrating"][0]
    assert np.array_equal(curve.get_ydata(), history["penetrating"])


def test_convergence_log_panels_mark_zeros_along_the_bottom():
    """A history like the paper run's: depth 15.3, then 0 for two rounds, then small."""
    from dynnet.files.results import Results

    depth = np.array([15.3, 0.0, 0.0, 0.9, 0.05, 0.01])
    history = {"history_round": np.arange(6), "history_max_penetration": depth,
               "history_alpha": np.full(6, 0.12)}  # fmt: skip
    lines = drawing.draw_convergence(Results(report={"eps1": 0.06}, arrays=history))
    curve, zeros, threshold = lines["max_penetration"]
    assert curve.axes.get_yscale() == "log"
    assert np.array_equal(zeros.get_xdata(), [1, 2]) and zeros.get_marker() == "v"
    assert np.array_equal(np.isnan(curve.get_ydata()), depth == 0)
    assert threshold.get_ydata()[0] == 0.06 and threshold.get_label() == "eps1 = 0.06"
    assert lines["alpha"] == []  # constant: stated in the notes, not drawn
    assert "alpha = 0.12 in every round" in lines["notes"][0].get_text()
    assert lines["max_force"] == [] and lines["penetrating"] == []
    varying = dict(history, history_alpha=np.array([0.1, 0.2, 0.4, 0.8, 1.6, np.nan]))
    lines = drawing.draw_convergence(Results(report={"eps1": 0.06}, arrays=varying))
    assert np.array_equal(lines["alpha"][0].get_ydata()[:5], [0.1, 0.2, 0.4, 0.8, 1.6])
    assert lines["alpha"][0].axes.get_yscale() == "log"  # a factor 16: a log scale
    assert "in every round" not in lines["notes"][0].get_text()


def test_convergence_notes_explain_alpha_the_quiet_rounds_and_the_fixed_reaction():
    """The notes give the two stability limits from the report (2 / lambda_max and
    2 (1 + mu) / lambda_max), the rounds after round 0 with nothing in contact (also shaded),
    and what the all-nodes force holds; a converged run says what converged means."""
    from dynnet.drawing.convergence import notes, quiet_rounds
    from dynnet.files.results import Results

    contacts = np.array([40, 0, 0, 0, 5, 9, 9])
    history = {"history_round": np.arange(7), "history_contacts": contacts,
               "history_max_force_all": np.full(7, 10.0),
               "history_alpha": np.array([0.12] * 6 + [np.nan])}  # fmt: skip
    report = {"status": "converged", "rounds": 6,
              "settings": {"stability_limit": 0.08, "momentum": 0.5}}  # fmt: skip
    assert quiet_rounds({"round": np.arange(7), "contacts": contacts}) == (1, 3)
    assert quiet_rounds({"contacts": np.array([0, 0, 3])}) is None  # nothing to lose at 0
    said = notes(report, Results(report=report, arrays=history).history)
    assert "2 / lambda_max = 0.08" in said[0] and "2 (1 + mu) / lambda_max = 0.12" in said[0]
    assert said[1].startswith("Rounds 1-3 (shaded): no vertex in contact")
    assert "reaction" in said[2]
    assert said[3].startswith("Converged: the termination rule of section 2.12 held")
    lines = drawing.draw_convergence(Results(report=report, arrays=history))
    spans = [p for p in lines["penetrating"][0].axes.patches]
    assert len(spans) == 1 and spans[0].get_x() == pytest.approx(0.5)
    assert lines["max_force"][0].get_label() == "all nodes (with the fixed nodes' reaction)"


def test_render_paints_the_nearer_triangle_over_the_farther():
    """Two triangles, one behind the other (seen along -y from azimuth -90): the pixel at their
    common centre takes the nearer one's colour, a pixel outside both stays white."""
    from dynnet.drawing.render import Camera, render

    points = np.array([[-1, 0, -1], [1, 0, -1], [0, 0, 1], [-1, 1, -1], [1, 1, -1], [0, 1, 1.0]])
    faces = np.array([[3, 4, 5], [0, 1, 2]])  # the far one first: sorting must put it below
    camera = Camera.fit(points, (0.0, -90.0), 100, 100)
    red, blue = [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]
    image = render(points, faces, np.array([red, blue]), camera, edges=False, ambient=1.0)
    column, row, _ = camera.pixels([[0, 0, 0]])[0]
    assert image[int(row), int(column)].tolist() == [0, 0, 255, 255]  # the near one (y = 0)
    assert image[2, 2].tolist() == [255, 255, 255, 255]
    front = render(points, faces[:1], np.array([red]), camera, edges=False, ambient=1.0)
    assert front[int(row), int(column)].tolist() == [255, 0, 0, 255]


def test_cutaway_leaves_out_the_faces_in_front_of_the_plane_and_draws_its_edge(results):
    from dynnet.drawing.meshes import contact_y, section_segments
    from dynnet.drawing.scene import draw_cutaway

    drawn = draw_cutaway(results, "after")
    faces = results["faces"]
    y = contact_y(results)
    centroid_y = results.positions[faces].mean(axis=1)[:, 1]
    camera_side = np.sign(drawn.camera._axes(drawn.camera.view)[2][1])  # -1: camera at -y
    assert np.array_equal(drawn.faces, np.flatnonzero((centroid_y - y) * camera_side <= 0))
    assert drawn.cut == y and 0 < len(drawn.faces) < len(faces)
    solid, dashed = drawn.edges[:2], drawn.edges[2:]
    for b, lines in enumerate(solid):
        expected = section_segments(results.positions, faces[results["face_object"] == b], y)
        assert len(lines.get_segments()) == len(expected)
    assert all(line.get_linestyle()[0][1] for line in dashed)  # the rest positions: dashed
    labels = [t.get_text() for t in drawn.ax.get_legend().get_texts()]
    assert "fixed (Status 0, held at P)" in labels
    whole = draw_cutaway(results, "before", cut=False)
    assert len(whole.faces) == len(faces) and whole.edges == [] and whole.cut is None
    assert drawing.scene.nice_length(90.0) == 20.0 and drawing.scene.nice_length(0.7) == 0.1


def test_section_zooms_on_the_vertices_in_contact(results):
    from matplotlib.figure import Figure

    left, right = drawing.meshes.draw_section_panels(results, Figure())
    x0, x1, z0, z1 = drawing.meshes.contact_window(results)
    assert right.get_xlim() == pytest.approx((x0, x1)) or right.get_ylim() == pytest.approx(
        (z0, z1)
    )  # equal aspect widens one of them
    contact = np.unique(results["correspondences"][:, 0])
    xz = results.positions[contact][:, [0, 2]]
    assert (xz[:, 0] >= x0).all() and (xz[:, 0] <= x1).all()
    assert (xz[:, 1] >= z0).all() and (xz[:, 1] <= z1).all()
    assert (x1 - x0) < np.ptp(results.positions[:, 0])  # a zoom, not the whole


def test_section_after_is_the_cut_of_the_final_surface(results):
    drawn = drawing.draw_section(results)
    assert len(drawn) == 2 * len(results.names)
    faces = results["faces"][results["face_object"] == 1]
    y = drawing.meshes.contact_y(results)
    expected = drawing.section_segments(results.positions, faces, y)[:, :, [0, 2]]
    assert np.allclose(np.array(drawn[3].get_segments()), expected)


def test_scene_and_displacement_return_one_collection_per_object(results):
    assert len(drawing.draw_scene(results, "before", axis=False)) == 2
    (collections, bar) = drawing.draw_displacement(results, objects=[1])
    assert len(collections) == 1 and bar is not None
    assert bar.mappable.norm.vmax == pytest.approx(
        results.displacement[results["object_index"] == 1].max()
    )


def test_animation_formats_and_traces_are_checked(results, run_dir, tmp_path):
    with pytest.raises(InputError, match="unknown animation format '.avi'"):
        drawing.animate_rounds(results, run_dir, tmp_path / "rounds.avi")
    if shutil.which("ffmpeg") is None:
        with pytest.raises(InputError, match="needs ffmpeg"):
            drawing.animate_rounds(results, run_dir, tmp_path / "rounds.mp4")
    some = Trace.load(run_dir / "trace.npz")
    part = {k: v for k, v in some.arrays().items()}
    keep = [0, 5]
    for name in ("nodes", "objects", "status"):
        part[name] = part[name][keep]
    for name in ("chi1", "force", "depth", "chi2_count", "contact_force"):
        part[name] = part[name][:, keep]
    np.savez(tmp_path / "part.npz", **part)
    with pytest.raises(InputError, match="holds 2 of the"):
        drawing.animate_rounds(results, tmp_path / "part.npz", tmp_path / "rounds.gif")
    assert not list(tmp_path.glob("*.gif")) and not list(tmp_path.glob(".*"))


def test_plot_command_reports_bad_input_on_one_line(tmp_path, run_dir):
    code, _, err = call("plot", str(tmp_path))
    assert code == 2 and "not a dynnet results directory" in err and err.count("\n") == 1
    code, _, err = call("plot", str(run_dir), "--depth", "-1", "--out", str(tmp_path / "f"))
    assert code == 2 and "--depth -1" in err


# -- the viewer -----------------------------------------------------------------------------


def test_viewer_page_is_self_contained(run_dir):
    page = viewer_html(run_dir)
    lowered = page.lower()
    for outside in ("http://", "https://", "<script src", '<link rel="stylesheet"', "@import"):
        assert outside not in lowered, outside
    assert "DecompressionStream" in page and "dynnetViewer" in page


def test_viewer_without_a_trace_shows_before_and_after_and_says_so(run_dir, tmp_path):
    bare = tmp_path / "bare"
    shutil.copytree(run_dir, bare)
    (bare / "trace.npz").unlink()
    data = viewer_data(bare)
    assert not data["has_trace"] and "No trace" in data["note"]
    assert [f["label"].split()[0] for f in data["frames"]] == ["before", "after"]
    with_trace = viewer_data(run_dir)
    records = len(Trace.load(run_dir / "trace.npz").rounds)
    assert with_trace["has_trace"] and len(with_trace["frames"]) == 1 + records
    assert with_trace["frames"][0]["label"].startswith("before")


def test_viewer_thins_a_long_trace_evenly_and_says_so(run_dir):
    trace = Trace.load(run_dir / "trace.npz")
    surface = len(np.unique(read_results(run_dir)["faces"]))
    data = viewer_data(run_dir, budget=4 * surface)  # room for P and 3 rounds
    rounds = [f["round"] for f in data["frames"][1:]]
    assert len(rounds) == 3 and rounds[0] == trace.rounds[0] and rounds[-1] == trace.rounds[-1]
    assert f"3 of the trace's {len(trace.rounds)} records" in data["note"]
    assert data["chi1"]["shape"] == [surface, 4, 3]
    assert viewer_data(run_dir)["note"] == ""


BROWSER = "/usr/bin/chromium"
BROWSER_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                "--disable-background-networking", "--disable-component-update",
                "--disable-sync"]  # fmt: skip


@pytest.fixture(scope="module")
def browser_page(tmp_path_factory):
    """A headless Chromium page (Playwright); skips without one unless DYNNET_REQUIRE_BROWSER."""
    required = os.environ.get("DYNNET_REQUIRE_BROWSER") == "1"
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        if required:
            raise
        pytest.skip("playwright is not installed")
    if not Path(BROWSER).is_file():
        if required:
            pytest.fail(f"DYNNET_REQUIRE_BROWSER=1 but {BROWSER} is missing")
        pytest.skip(f"{BROWSER} is missing")
    with sync_playwright() as playwright:
        context = playwright.chromium.launch_persistent_context(
            str(tmp_path_factory.mktemp("chromium-profile")), executable_path=BROWSER,
            headless=True, args=BROWSER_ARGS, viewport={"width": 1280, "height": 800},
        )  # fmt: skip
        page = context.new_page()
        page.errors = []
        page.on("console", lambda m: page.errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: page.errors.append(str(e)))
        yield page
        context.close()


def _open(page, html: Path) -> None:
    page.errors.clear()
    page.goto(html.as_uri())
    page.evaluate("window.dynnetViewer.ready")


def _canvas_variance(page) -> float:
    from PIL import Image

    shot = page.locator("#view").screenshot()
    return float(np.asarray(Image.open(io.BytesIO(shot)).convert("RGB"), dtype=float).std())


def _number(text: str) -> float:
    return float(text.strip())


def test_viewer_shows_the_traced_state_of_a_clicked_vertex(browser_page, run_dir, tmp_path):
    page = browser_page
    html = write_viewer(run_dir, tmp_path / "view.html")
    _open(page, html)
    assert page.errors == []
    assert _canvas_variance(page) > 10.0
    trace = Trace.load(run_dir / "trace.npz")
    last = len(trace.rounds) - 1  # the trace's last record, the page's last frame
    assert page.evaluate("window.dynnetViewer.frame") == last + 1
    contacts = np.flatnonzero(trace.chi2_count[last] > 0).tolist()
    visible = page.evaluate(f"{contacts}.filter(i => window.dynnetViewer.visible(i))")
    assert visible, "no contact vertex is in view"
    node = visible[0]
    x, y = page.evaluate(f"window.dynnetViewer.project({node})")
    page.mouse.click(x, y)
    assert page.evaluate("window.dynnetViewer.selected") == node
    text = lambda name: page.inner_text(f"#state-{name}")  # noqa: E731
    assert _number(text("id")) == node
    assert _number(text("chi2")) == trace.chi2_count[last, node]
    assert _number(text("chi3")) == trace.chi3[last]
    assert _number(text("depth")) == pytest.approx(trace.depth[last, node], rel=1e-5, abs=1e-6)
    assert _number(text("contact")) == pytest.approx(trace.contact_force[last, node], rel=1e-5,
                                                     abs=1e-6)  # fmt: skip
    chi1 = [float(v) for v in text("chi1").strip("()").split(",")]
    assert chi1 == pytest.approx(trace.chi1[last, node], rel=1e-5, abs=1e-6)
    assert text("object") == read_results(run_dir).names[trace.objects[node]]
    # the slider to round 0 (frame 1): the state after the initialisation
    page.locator("#frame").fill("1")
    assert "round 0" in page.inner_text("#frame-label")
    chi1 = [float(v) for v in text("chi1").strip("()").split(",")]
    assert chi1 == pytest.approx(trace.chi1[0, node], rel=1e-5, abs=1e-6)
    assert _number(text("chi2")) == trace.chi2_count[0, node]
    # frame 0: the rest positions P, nothing else recorded
    page.locator("#frame").fill("0")
    assert "before" in page.inner_text("#frame-label")
    chi1 = [float(v) for v in text("chi1").strip("()").split(",")]
    assert chi1 == pytest.approx(read_results(run_dir).rest_positions[node], rel=1e-5, abs=1e-6)
    assert text("chi2") == text("chi3") == text("force") == "not recorded"
    assert page.errors == []


def test_viewer_fits_a_narrow_window_and_a_click_still_picks_the_vertex_under_it(
    browser_page, run_dir, tmp_path
):
    """On a page narrower than the canvas (a docs site's column, a phone) the viewer shrinks to
    the window instead of scrolling sideways, and a click maps to the canvas's own pixel."""
    page = browser_page
    page.set_viewport_size({"width": 560, "height": 800})
    try:
        _open(page, write_viewer(run_dir, tmp_path / "narrow.html"))
        assert page.evaluate("document.documentElement.scrollWidth") <= 560
        shown = page.evaluate("document.getElementById('view').clientWidth")
        assert shown < page.evaluate("document.getElementById('view').width")
        trace = Trace.load(run_dir / "trace.npz")
        contacts = np.flatnonzero(trace.chi2_count[-1] > 0).tolist()
        node = page.evaluate(f"{contacts}.filter(i => window.dynnetViewer.visible(i))")[0]
        x, y = page.evaluate(f"window.dynnetViewer.project({node})")
        page.mouse.click(x, y)
        assert page.evaluate("window.dynnetViewer.selected") == node
        assert page.errors == []
    finally:
        page.set_viewport_size({"width": 1280, "height": 800})


def test_viewer_without_trace_in_the_browser(browser_page, run_dir, tmp_path):
    page = browser_page
    bare = tmp_path / "bare"
    shutil.copytree(run_dir, bare)
    (bare / "trace.npz").unlink()
    _open(page, write_viewer(bare))
    assert "No trace" in page.inner_text("#note")
    assert page.evaluate("window.dynnetViewer.frames.length") == 2
    assert _canvas_variance(page) > 10.0 and page.errors == []


def test_view_command_writes_the_page(run_dir, tmp_path):
    code, out, err = call("view", str(run_dir), "--out", str(tmp_path / "v.html"))
    assert code == 0, err
    assert out.strip() == str(tmp_path / "v.html")
    assert (tmp_path / "v.html").read_text().startswith("<!DOCTYPE html>")
    code, _, err = call("view", str(tmp_path))
    assert code == 2 and "not a dynnet results directory" in err


def test_viewer_page_says_loading_until_drawn():
    """The page as written: a loading message shown while ``data-ready`` is false (the script
    sets it true once drawn, and hides the message: test_viewer_marks_ready_...)."""
    from importlib import resources

    page = (resources.files("dynnet.viewer") / "viewer.html").read_text(encoding="utf-8")
    assert '<body data-ready="false">' in page
    assert '<div id="loading">loading' in page
    assert 'body[data-ready="true"] #loading { display: none; }' in page


def test_starting_views_are_checked_against_the_page(run_dir):
    from dynnet.viewer import check_view

    data = viewer_data(run_dir)
    names = data["names"]
    rounds = [f["round"] for f in data["frames"] if f["round"] is not None]
    node = int(read_results(run_dir)["faces"][0, 0])
    good = {"hide": names[0], "colour": "depth", "round": str(rounds[1]), "node": node,
            "network": 1}  # fmt: skip
    expected = {"hide": [names[0]], "colour": "depth", "round": rounds[1], "node": node,
                "network": True}  # fmt: skip
    assert check_view(data, good) == expected
    assert check_view(data, {"round": "after"}) == {"round": "after"}
    for bad, message in (
        ({"hide": ["nosuch"]}, "view hide = \\['nosuch'\\]: no such object; the objects are"),
        ({"colour": "rainbow"}, "view colour = 'rainbow': must be one of object"),
        ({"round": 10**6}, f"view round = {10**6}: not recorded in the page; its rounds: 0.."),
        ({"round": "soon"}, "view round = 'soon': must be a round number"),
        ({"node": -1}, "view node = -1: not a surface vertex of the run"),
        ({"zoom": 2}, "view: unknown key\\(s\\) \\['zoom'\\]"),
    ):
        with pytest.raises(InputError, match=message):
            check_view(data, bad)
    code, _, err = call("view", str(run_dir), "--hide", "nosuch", "--out", str(run_dir / "x.html"))
    assert code == 2 and "no such object" in err and err.count("\n") == 1
    assert not (run_dir / "x.html").exists()


def _canvas_pixels(page) -> np.ndarray:
    from PIL import Image

    shot = page.locator("#view").screenshot()
    return np.asarray(Image.open(io.BytesIO(shot)).convert("RGB"), dtype=float)


def _open_ready(page, url: str) -> None:
    """Open ``url`` and wait on the page's own mark, as a screenshot script would."""
    page.errors.clear()
    page.goto(url)
    page.wait_for_selector('body[data-ready="true"]', timeout=30_000)


def test_viewer_marks_ready_and_the_network_layer_draws_every_node_and_edge(
    browser_page, run_dir, tmp_path
):
    """Waiting on data-ready alone (no script call) gives a drawn canvas and a hidden loading
    message; with ``?network=1`` the layer draws every node, every internal edge and, on the
    last frame, one external edge per correspondence, and the canvas changes."""
    page = browser_page
    html = write_viewer(run_dir, tmp_path / "view.html")
    _open_ready(page, html.as_uri())
    assert not page.locator("#loading").is_visible()
    plain = _canvas_pixels(page)
    assert plain.std() > 10.0
    assert page.evaluate("window.dynnetViewer.layer")["nodes"] == 0
    _open_ready(page, html.as_uri() + "?network=1")
    res = read_results(run_dir)
    layer = page.evaluate("window.dynnetViewer.layer")
    assert layer == {"on": True, "nodes": len(res["status"]),
                     "internal": len(res["internal_edges"]),
                     "external": len(res["correspondences"])}  # fmt: skip
    assert page.locator("#network").is_checked()
    assert np.abs(_canvas_pixels(page) - plain).sum() > 0
    page.evaluate("window.dynnetViewer.setFrame(1)")  # round 0: no saved external edges there
    assert page.evaluate("window.dynnetViewer.layer")["external"] == 0
    page.evaluate("window.dynnetViewer.setNetwork(false)")
    assert page.evaluate("window.dynnetViewer.layer")["nodes"] == 0
    assert page.errors == []


def test_viewer_opens_on_the_view_of_its_options_and_of_the_url(browser_page, run_dir, tmp_path):
    """``dynnet view --hide --colour --round --node`` (the builder's ``view``, held in the page
    for srcdoc iframes) sets the starting view; the URL's parameters override it; a parameter
    the page cannot show is said in the note."""
    page = browser_page
    res = read_results(run_dir)
    hidden, shown = res.names[1], res.names[0]
    node = int(res["faces"][res["face_object"] == 0][0, 0])
    out = tmp_path / "slide.html"
    code, _, err = call("view", str(run_dir), "--out", str(out), "--hide", hidden, "--colour",
                        "displacement", "--round", "0", "--node", str(node))  # fmt: skip
    assert code == 0, err
    page.errors.clear()
    page.set_content(out.read_text(encoding="utf-8"))  # no URL at all, as in an iframe srcdoc
    page.wait_for_selector('body[data-ready="true"]', timeout=30_000)
    state = "({h: dynnetViewer.hidden, c: dynnetViewer.colour, f: dynnetViewer.frame, s: "
    viewer = page.evaluate(state + "dynnetViewer.selected})")
    assert viewer == {"h": [hidden], "c": "displacement", "f": 1, "s": node}
    assert "round 0" in page.inner_text("#frame-label")
    assert not page.locator("#show-1").is_checked() and page.locator("#show-0").is_checked()
    assert page.inner_text("#state-id").strip() == str(node)
    _open_ready(page, out.as_uri() + f"?hide=&colour=depth&round=after&node={node}")
    viewer = page.evaluate("({h: window.dynnetViewer.hidden, c: window.dynnetViewer.colour, "
                           "f: window.dynnetViewer.frame})")  # fmt: skip
    assert viewer == {
        "h": [],
        "c": "depth",
        "f": len(page.evaluate("window.dynnetViewer.frames")) - 1,
    }
    assert page.locator("#colour").input_value() == "depth"
    _open_ready(page, out.as_uri() + "?round=999999&hide=nosuch")
    note = page.inner_text("#note")
    assert "Not shown as asked: hide=nosuch: no such object; round=999999" in note
    assert page.errors == [] and shown not in page.evaluate("window.dynnetViewer.hidden")


def test_compare_modes_runs_both_modes_and_draws_them_side_by_side(small_scenario, tmp_path):
    """``run --compare-modes``: the literal mode and the converging one, each a results
    directory of its own (rounds for both), and one figure whose curves are their histories."""
    from dynnet.drawing.compare import COMPARE_FILE, COMPARED_MODES, draw_comparison

    out = tmp_path / "modes"
    code, stdout, err = call("run", str(small_scenario), "--out", str(out), "--compare-modes",
                             "--no-figures")  # fmt: skip
    assert code == 0, err
    results = {mode: read_results(out / mode) for mode in COMPARED_MODES}
    assert [r.report["mode"] for r in results.values()] == ["paper", "converging"]
    assert {r.report["engine"] for r in results.values()} == {"vectorized"}
    assert stdout.splitlines()[0] == "mode paper:"
    assert stdout.splitlines()[-1] == f"the modes side by side -> {out / COMPARE_FILE}"
    image = _pixels(out / COMPARE_FILE)
    assert image.shape[:2] == (750, 1000) and image[..., :3].std() > 0.05
    drawn = draw_comparison(results)
    for mode, res in results.items():
        for key, field in (("depth", "max_penetration"), ("force", "max_force")):
            values = res.history[field]
            expected = np.where(values > 0, values, np.nan)
            assert np.array_equal(drawn[key][mode].get_ydata(), expected, equal_nan=True)
        assert drawn["sections"][mode].get_title().startswith(f"mode {mode!r}: ")
    # one window for both sections
    windows = {tuple(ax.get_xlim() + ax.get_ylim()) for ax in drawn["sections"].values()}
    assert len(windows) == 1


def test_compare_modes_refuses_a_mode_of_its_own_before_running(small_scenario, tmp_path):
    code, _, err = call("run", str(small_scenario), "--out", str(tmp_path / "m"),
                        "--compare-modes", "--mode", "paper")  # fmt: skip
    assert code == 2 and "leave out --mode" in err and err.count("\n") == 1
    (tmp_path / "m" / "paper").mkdir(parents=True)
    (tmp_path / "m" / "paper" / "notes.txt").write_text("mine")
    code, _, err = call("run", str(small_scenario), "--out", str(tmp_path / "m"),
                        "--compare-modes")  # fmt: skip
    assert code == 2 and "refusing to replace it" in err
    assert not (tmp_path / "m" / "converging").exists()
