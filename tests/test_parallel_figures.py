"""The figures of ``dynnet run`` drawn in two processes (dynnet.drawing.parallel)."""

from __future__ import annotations

import os
import signal

import pytest

from dynnet.drawing import FIGURE_FILES, parallel, write_figures
from dynnet.files.results import read_results, write_results

pytest.importorskip("matplotlib")
pytestmark = pytest.mark.skipif(not parallel.available(), reason="needs fork and 2 cores")


def test_the_early_and_late_figures_are_every_figure_once():
    assert sorted([*parallel.EARLY, *parallel.LATE]) == sorted(FIGURE_FILES)


def test_figures_drawn_in_two_processes_are_the_bytes_drawn_in_one(saved_run, tmp_path):
    res = read_results(saved_run)
    write_figures(res, tmp_path / "one")
    with parallel.ParallelFigures() as figures:
        (tmp_path / "two").mkdir()
        figures.start(res.report, res.arrays, tmp_path / "two")
        written = figures.wait()
        process = figures._process
    assert written == sorted(FIGURE_FILES)
    for name in FIGURE_FILES:
        assert (tmp_path / "two" / name).read_bytes() == (tmp_path / "one" / name).read_bytes()
    assert not process.is_alive()  # closed: no process left behind


def test_the_scene_at_rest_drawn_while_solving_is_moved_into_the_results(
    saved_run, small_scenario, tmp_path
):
    """start_early draws scene_before.png from the network at rest into a directory of its own;
    wait() moves it into the results directory: the same bytes as drawn from the results."""
    from dynnet.scenarios import load_scenario

    res = read_results(saved_run)
    write_figures(res, tmp_path / "one", ["scene_before.png"])
    (tmp_path / "two").mkdir()
    with parallel.ParallelFigures() as figures:
        figures.start_early(load_scenario(small_scenario).network(), tmp_path)
        figures.start(res.report, res.arrays, tmp_path / "two")
        assert figures.wait() == sorted(FIGURE_FILES)
    assert sorted(p.name for p in (tmp_path / "two").iterdir()) == sorted(FIGURE_FILES)
    name = "scene_before.png"
    assert (tmp_path / "two" / name).read_bytes() == (tmp_path / "one" / name).read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["one", "two"]  # no early directory


def test_the_figure_processes_ignore_the_signals_the_main_process_handles(saved_run, tmp_path):
    """Ctrl-C reaches the whole process group: only the main process may act on it."""
    res = read_results(saved_run)
    with parallel.ParallelFigures() as figures:
        os.kill(figures._process.pid, signal.SIGINT)
        os.kill(figures._process.pid, signal.SIGTERM)
        figures.start(res.report, res.arrays, tmp_path)
        assert figures.wait() == sorted(FIGURE_FILES)


def test_a_failing_figure_process_fails_the_write_and_leaves_nothing(
    saved_run, small_scenario, tmp_path
):
    """A job that cannot be drawn (the arrays lack the positions) raises FigureProcessError with
    the process's error; write_results then leaves no results directory and no temporary one."""
    res = read_results(saved_run)
    arrays = {k: v for k, v in res.arrays.items() if k != "positions"}
    with parallel.ParallelFigures() as figures:
        figures.start(res.report, arrays, tmp_path)
        with pytest.raises(parallel.FigureProcessError, match="KeyError: 'positions'"):
            figures.wait()

    class Broken(parallel.ParallelFigures):
        def start(self, report, arrays, directory):
            super().start(report, {}, directory)

    from dynnet.scenarios import load_scenario
    from dynnet.solve.scheduler import run

    scenario = load_scenario(small_scenario)
    result = run(scenario.network(), max_rounds=2)
    out = tmp_path / "results"
    with Broken() as figures, pytest.raises(parallel.FigureProcessError):
        write_results(result, scenario, out, 0.0, figures=figures)
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".results.tmp-")]


def test_closing_while_drawing_stops_both_processes_at_once(saved_run, tmp_path):
    """A failed or interrupted write closes the figure processes while they draw: both (the
    leader and the sibling it forked) are gone at once, and nothing more is written."""
    import time

    res = read_results(saved_run)
    figures = parallel.ParallelFigures()
    figures.start(res.report, res.arrays, tmp_path)
    group = figures._process.pid
    figures.close()
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline:
        try:
            os.killpg(group, 0)
        except ProcessLookupError:
            break
        time.sleep(0.02)
    else:
        pytest.fail("a figure process outlived close()")
    written = sorted(p.name for p in tmp_path.iterdir())
    time.sleep(0.5)
    assert sorted(p.name for p in tmp_path.iterdir()) == written


def test_the_parent_is_unfrozen_after_the_fork():
    """The objects frozen for the fork (gc.freeze, so the figure processes' collections do not
    copy the pages they share) are given back to the parent's collector: nothing of the parent's
    is kept out of its collections, so nothing of it can leak."""
    import gc

    frozen = gc.get_freeze_count()
    with parallel.ParallelFigures():
        assert gc.get_freeze_count() == frozen
    assert gc.get_freeze_count() == frozen


def test_a_figure_goes_to_whichever_process_is_free(
    saved_run, small_scenario, tmp_path, monkeypatch
):
    """While the first process is held on ``scene_before.png`` (its early job), the second draws
    every figure of LATE, one after the other: none waits behind the busy process."""
    import threading
    import time

    from dynnet.drawing import figures as figure_module
    from dynnet.scenarios import load_scenario

    draw, release = figure_module.write_figures, tmp_path / "release"

    def held(data, directory, names=FIGURE_FILES):  # inherited by the forked processes
        if tuple(names) == parallel.EARLY:
            while not release.exists():
                time.sleep(0.01)
        written = draw(data, directory, names)
        for name in names:
            (tmp_path / f"{name}.pid").write_text(str(os.getpid()))
        return written

    monkeypatch.setattr(figure_module, "write_figures", held)
    res = read_results(saved_run)
    (tmp_path / "out").mkdir()
    markers = [tmp_path / f"{name}.pid" for name in parallel.LATE]

    def release_when_late_drawn():
        deadline = time.monotonic() + 120.0
        while not all(m.exists() for m in markers) and time.monotonic() < deadline:
            time.sleep(0.02)
        release.touch()

    with parallel.ParallelFigures() as figures:
        figures.start_early(load_scenario(small_scenario).network(), tmp_path)
        figures.start(res.report, res.arrays, tmp_path / "out")
        releaser = threading.Thread(target=release_when_late_drawn)
        releaser.start()
        assert figures.wait() == sorted(FIGURE_FILES)
        releaser.join()
        lead = figures._process.pid
    drawers = {m.read_text() for m in markers}
    assert len(drawers) == 1 and drawers != {str(lead)}
    assert (tmp_path / "scene_before.png.pid").read_text() == str(lead)
