"""Studies (dynnet/study/, docs/studies.md): the study file's validation and expansion, the runs
on local processes and on a Dask cluster (a LocalCluster started here), failures, resuming by
identity, the table, the plot and the command line.

The studies run here are tiny (two-spheres on coarse meshes, at most 60 rounds, a few cases):
the machine that runs the suite has two cores.
"""

from __future__ import annotations

import io
import json
import shutil
import struct
from pathlib import Path

import numpy as np
import pytest

from dynnet.cli import main
from dynnet.errors import InputError
from dynnet.study import (
    CASES,
    STUDY_FIGURE,
    TABLE_CSV,
    TABLE_PARQUET,
    builtin_studies,
    load_study,
    parse_study,
    read_table,
    run_study,
    timeless_report,
)

#: two-spheres made small: a case solves in well under a second
TINY_SET = """
[set]
"objects[0].mesh.segments" = 10
"objects[0].mesh.rings" = 5
"objects[1].mesh.segments" = 8
"objects[1].mesh.rings" = 4
"objects[0].interior" = { grid = 15.0, offset = [7.5, 7.5, 7.5], margin = 3.0 }
"objects[1].interior" = { grid = 15.0, offset = [7.5, 7.5, 7.5], margin = 3.0 }
"solver.max_rounds" = 60
"""

#: overlap 5x puts the small sphere's centre on the large one's: its fixed half inside the
#: other's, which dynnet.run refuses (a case that fails when it runs, not when it is loaded)
TINY = f"""
name = "tiny"
scenario = "two-spheres"
figures = false
{TINY_SET}
[parameters]
"objects[1].material.k" = [1.0, 4.0]
overlap = [1.0, 5.0]
"""


def tiny(tmp_path: Path, text: str = TINY, name: str = "tiny.toml") -> Path:
    file = tmp_path / name
    file.write_text(text, encoding="utf-8")
    return file


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """The tiny study run once on 2 local worker processes."""
    base = tmp_path_factory.mktemp("study")
    study = load_study(tiny(base))
    return study, run_study(study, base / "out", workers=2)


# --- the file ---------------------------------------------------------------------------------


def test_grid_is_every_combination_in_order_last_parameter_fastest():
    study = parse_study("""
scenario = "two-spheres"
[parameters]
"objects[0].material.k" = [1.0, 2.0]
"objects[1].translation[0]" = { from = 15.0, to = 16.0, steps = 3 }
""")
    values = [tuple(c.values.values()) for c in study.cases]
    assert values == [(k, x) for k in (1.0, 2.0) for x in (15.0, 15.5, 16.0)]
    for case in study.cases:  # each value reached its key path in the case's scenario
        k, x = case.values.values()
        assert case.scenario.objects[0].material.k == k
        assert case.scenario.objects[1].translation[0] == x
    assert [c.name for c in study.cases] == [f"case-{i:03d}" for i in range(6)]


def test_random_sample_is_seeded_and_within_the_ranges():
    text = """
scenario = "two-spheres"
[sample]
kind = "random"
count = 7
seed = {seed}
[parameters]
"objects[0].material.k" = {{ from = 1.0, to = 5.0 }}
"objects[1].material.k" = [2.0, 3.0]
"""
    a, b, c = (parse_study(text.format(seed=s)) for s in (3, 3, 4))
    draws = [list(case.values.values()) for case in a.cases]
    assert draws == [list(case.values.values()) for case in b.cases]
    assert draws != [list(case.values.values()) for case in c.cases]
    assert len(draws) == 7
    assert all(1.0 <= k0 <= 5.0 and k1 in (2.0, 3.0) for k0, k1 in draws)


def test_overlap_factor_moves_the_overlap_object_as_name_at_factor_x():
    from dynnet.scenarios import load_scenario

    study = parse_study('scenario = "paper"\n[parameters]\noverlap = [2.0]\n')
    moved = study.cases[0].scenario
    expected = load_scenario("paper@2x")
    assert moved.objects[1].translation == expected.objects[1].translation
    assert moved.objects[1].fixed == expected.objects[1].fixed


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('scenario = "paper"\n[parameters]\n"objects[2].material.k" = [1.0]\n',
         "parameters.'objects[2].material.k': objects has 2 entries"),
        ('scenario = "paper"\n[parameters]\n"objects[0].material.k" = [-1.0]\n',
         "case-000 (objects[0].material.k = -1.0): objects[0].material.k"),
        ('scenario = "paper"\n[parameters]\n"objects..k" = [1.0]\n',
         "parameters.'objects..k' = 'objects..k': must be a key path"),
        ('scenario = "paper"\n[parameters]\n"name.x" = [1.0]\n',
         "parameters.'name.x': name is not a table"),
        ('scenario = "paper"\n[parameters]\noverlap = { from = 1.0, to = 2.0 }\n',
         "needs 'steps'"),
        ('scenario = "paper"\n[parameters]\noverlap = [0.0]\n',
         "parameters.'overlap'[0] = 0.0: an overlap factor must be a number > 0"),
        ('scenario = "paper"\n[parameters]\noverlap = []\n', "must be a non-empty list"),
        ('scenario = "paper"\nsampel = {}\n[parameters]\noverlap = [1.0]\n',
         "did you mean 'sample'?"),
        ('scenario = "no-such"\n[parameters]\noverlap = [1.0]\n',
         "scenario = 'no-such': scenario 'no-such': no such built-in scenario"),
        ('scenario = "paper"\n[sample]\nkind = "random"\n[parameters]\noverlap = [1.0]\n',
         "sample.count = None: is required"),
        ('scenario = "paper"\n[set]\noverlap = 2.0\n[parameters]\noverlap = [1.0]\n',
         "set.'overlap' = 2.0: is also in [parameters]"),
        ('scenario = "paper"\n', "parameters = None: is required"),
    ],
)  # fmt: skip
def test_a_bad_study_is_refused_with_one_line_naming_the_key(text, message):
    with pytest.raises(InputError) as caught:
        parse_study(text)
    assert message in str(caught.value)
    assert "\n" not in str(caught.value)


def test_a_bad_study_file_is_refused_by_the_command_before_anything_is_written(tmp_path):
    file = tiny(tmp_path, TINY.replace("[1.0, 4.0]", "[1.0, -4.0]"))
    err = io.StringIO()
    code = main(["study", str(file), "--out", str(tmp_path / "out")], stdout=io.StringIO(),
                stderr=err)  # fmt: skip
    assert code == 2
    assert err.getvalue().startswith("dynnet: error: case-002 (objects[1].material.k = -4.0")
    assert err.getvalue().count("\n") == 1
    assert not (tmp_path / "out").exists()


def test_workers_with_a_scheduler_are_refused_at_once(tmp_path):
    err = io.StringIO()
    argv = ["study", str(tiny(tmp_path)), "--out", str(tmp_path / "out"), "--workers", "2",
            "--scheduler", "tcp://127.0.0.1:8786"]  # fmt: skip
    assert main(argv, stdout=io.StringIO(), stderr=err) == 2
    assert err.getvalue() == ("dynnet: error: --workers is for local processes; with --scheduler "
                              "the cluster's workers run the cases\n")  # fmt: skip
    assert not (tmp_path / "out").exists()


def test_the_builtin_study_is_the_paper_scene_over_stiffness_and_overlap():
    assert "paper-stiffness-overlap" in builtin_studies()
    study = load_study("paper-stiffness-overlap")
    assert study.base.name == "paper" and len(study.cases) >= 12
    assert list(study.parameters) == ["objects[0].material.k", "overlap"]
    ratios = {c.scenario.objects[0].material.k / c.scenario.objects[1].material.k
              for c in study.cases}  # fmt: skip
    assert ratios == {1.0, 3.0, 10.0}
    depths = {c.scenario.objects[1].translation[2] for c in study.cases}
    assert len(depths) == 4  # four overlaps of the cube


def test_study_show_prints_the_file_and_list_names_it():
    out = io.StringIO()
    assert main(["study", "show", "paper-stiffness-overlap"], stdout=out) == 0
    assert parse_study(out.getvalue()).name == "paper-stiffness-overlap"
    out = io.StringIO()
    assert main(["study", "list"], stdout=out) == 0
    assert out.getvalue().startswith("paper-stiffness-overlap  ")


# --- running -------------------------------------------------------------------------------------


def test_every_case_gets_dynnet_runs_files_and_a_failing_case_stops_no_other(tiny_run):
    study, run = tiny_run
    assert [row["case"] for row in run.rows] == [c.name for c in study.cases]
    failing = {c.name for c in study.cases if c.values["overlap"] == 5.0}
    assert set(run.failed) == failing and not run.interrupted
    for row in run.rows:
        directory = run.directory / row["directory"]
        if row["case"] in failing:
            assert row["status"] == "failed"
            assert "wholly inside" in row["error"] or "fixed" in row["error"]
            assert not (directory / "report.json").exists()
            continue
        assert row["error"] is None and row["status"] == "converged"
        assert {"report.json", "state.npz", "large.ply", "small.ply"} <= {
            p.name for p in directory.iterdir()
        }
        report = json.loads((directory / "report.json").read_text())
        assert row["rounds"] == report["rounds"] and row["solve_s"] == report["wall_time_s"]
        assert row["certificate"] == "passed"
        assert {k for k in row if k.startswith("certificate.")} == {
            f"certificate.{item}" for item in report["certificate"]["items"]
        }
        with np.load(directory / "state.npz") as state:
            moved = np.linalg.norm(state["positions"] - state["rest_positions"], axis=1)
            for b, name in enumerate(("large", "small")):
                assert row[f"max_displacement.{name}"] == moved[state["object_index"] == b].max()


def test_csv_and_parquet_hold_the_same_table(tiny_run):
    import csv

    _, run = tiny_run
    parquet = read_table(run.directory)
    with open(run.directory / TABLE_CSV, newline="") as file:
        rows = list(csv.DictReader(file))
    assert [r["case"] for r in rows] == [r["case"] for r in parquet]
    for text_row, row in zip(rows, parquet, strict=True):
        assert text_row.keys() == row.keys()
        for key, value in row.items():
            if isinstance(value, float):
                assert float(text_row[key]) == value
            else:
                assert text_row[key] == ("" if value is None else str(value))
    assert (run.directory / TABLE_PARQUET).stat().st_size > 0


def test_a_resumed_study_runs_only_the_cases_not_finished_with_the_same_identity(
    tiny_run, tmp_path
):
    study, run = tiny_run
    out = tmp_path / "out"
    shutil.copytree(run.directory, out)
    done = [row["case"] for row in run.rows if row["status"] != "failed"]
    lost = done[0]  # as if the study had stopped before this case ended
    (out / CASES / f"{lost}.json").unlink()
    shutil.rmtree(out / CASES / lost)
    kept = {name: (out / CASES / name / "state.npz").stat().st_mtime_ns for name in done[1:]}
    again = run_study(study, out, workers=1)
    assert again.ran == sorted([lost, *run.failed])  # failed cases are tried again
    assert set(again.skipped) == set(done[1:])
    assert {n: (out / CASES / n / "state.npz").stat().st_mtime_ns for n in done[1:]} == kept
    assert [r.get("rounds") for r in again.rows] == [r.get("rounds") for r in run.rows]
    # another identity: a changed [set] value runs every case again
    changed = load_study(tiny(tmp_path, TINY.replace('max_rounds" = 60', 'max_rounds" = 59')))
    third = run_study(changed, out, workers=2)
    assert sorted(third.ran) == sorted(c.name for c in changed.cases) and not third.skipped


def test_a_study_interrupted_by_sigint_resumes_where_it_stopped(tmp_path):
    """A real interruption: SIGINT to the `dynnet study` process once its first case is
    recorded; it exits 130 keeping the finished cases, and running it again completes the rest
    without running those again."""
    import os
    import signal
    import subprocess
    import sys
    import time

    text = TINY.replace("overlap = [1.0, 5.0]", "overlap = [0.8, 1.0, 1.2]")
    file = tiny(tmp_path, text)
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    command = [sys.executable, "-m", "dynnet", "study", str(file), "--out", str(out),
               "--workers", "1"]  # fmt: skip
    process = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while not list((out / CASES).glob("case-*.json")) and time.monotonic() < deadline:
        time.sleep(0.05)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=120)
    records = sorted(p.stem for p in (out / CASES).glob("case-*.json"))
    if len(records) == 6:
        pytest.fail("the study finished before the interrupt: make its cases slower")
    assert process.returncode == 130, err.decode()
    assert b"run the same command again to resume" in err
    assert len(read_table(out)) == len(records) >= 1
    stamps = {n: (out / CASES / n / "state.npz").stat().st_mtime_ns for n in records}
    again = run_study(load_study(file), out, workers=2)
    assert sorted(again.skipped) == records and len(again.rows) == 6 and not again.failed
    assert {n: (out / CASES / n / "state.npz").stat().st_mtime_ns for n in records} == stamps


def test_a_directory_that_is_not_a_study_is_refused(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(InputError, match="not a study directory"):
        run_study(load_study(tiny(tmp_path)), tmp_path, workers=1)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt", "tiny.toml"]


def test_progress_counts_cases_on_a_terminal_and_nothing_otherwise(tmp_path, monkeypatch):
    """On a terminal the line counts the cases; not on a pipe, nor on a terminal in CI."""
    monkeypatch.delenv("CI", raising=False)

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    text = TINY.replace("overlap = [1.0, 5.0]", "overlap = [5.0]")  # two quick failures
    file = tiny(tmp_path, text)
    terminal, plain, out = Terminal(), io.StringIO(), io.StringIO()
    assert main(["study", str(file), "--out", str(tmp_path / "a"), "--workers", "1"],
                stdout=out, stderr=terminal) == 0  # fmt: skip
    assert "cases 2/2: 0 done, 2 failed, 0 running" in terminal.getvalue()
    assert main(["study", str(file), "--out", str(tmp_path / "b"), "--workers", "1"],
                stdout=io.StringIO(), stderr=plain) == 0  # fmt: skip
    lines = plain.getvalue().splitlines()
    assert len(lines) == 2 and all(" failed: " in line for line in lines)  # the warnings only
    assert out.getvalue().startswith("2 cases: 0 done (0 before), 2 failed, 0 not run -> ")
    monkeypatch.setenv("CI", "true")
    in_ci = Terminal()
    assert main(["study", str(file), "--out", str(tmp_path / "c"), "--workers", "1"],
                stdout=io.StringIO(), stderr=in_ci) == 0  # fmt: skip
    assert "cases 2/2" not in in_ci.getvalue() and " failed: " in in_ci.getvalue()


# --- the plot ------------------------------------------------------------------------------------


def _png_size(path: Path) -> tuple[int, int]:
    header = path.read_bytes()[:24]
    assert header[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", header[16:24])


def test_dynnet_plot_of_a_study_draws_each_outcome_against_each_parameter(tiny_run, tmp_path):
    _, run = tiny_run
    out = io.StringIO()
    assert main(["plot", str(run.directory), "--out", str(tmp_path)], stdout=out) == 0
    figure = tmp_path / STUDY_FIGURE
    assert out.getvalue().strip() == str(figure)
    # 2 parameters (columns) x 4 outcomes (rows: 2 objects' displacement, rounds, solve s)
    assert _png_size(figure) == (int((4.2 * 2 + 1.0) * 100), int((2.6 * 4 + 0.8) * 100))
    err = io.StringIO()
    assert main(["plot", str(run.directory), "--animate"], stdout=out, stderr=err) == 2
    assert "a study directory; --node and --animate are for a run's" in err.getvalue()


# --- the same bytes everywhere --------------------------------------------------------------------


def test_a_case_is_byte_identical_alone_in_a_local_study_and_on_a_dask_cluster(tmp_path):
    """`dynnet run CASE.toml` alone, the case in a local study and on a Dask LocalCluster write
    the same bytes in every file (figures included), report.json apart from its clock readings
    and the case file's path (:func:`dynnet.study.timeless_report`)."""
    import distributed  # a test dependency: this test must run, never skip

    text = TINY.replace("figures = false", "figures = true").replace(
        "overlap = [1.0, 5.0]", "overlap = [1.0]"
    )
    study = load_study(tiny(tmp_path, text))
    local = run_study(study, tmp_path / "local", workers=2)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:  # fmt: skip
        on_dask = run_study(study, tmp_path / "dask", scheduler=cluster.scheduler_address)
    assert not local.failed and not on_dask.failed and len(local.rows) == 2
    for case in study.cases:
        alone = tmp_path / "alone" / case.name
        toml = tmp_path / "local" / CASES / f"{case.name}.toml"
        assert main(["run", str(toml), "--out", str(alone), "--quiet"]) == 0
        directories = [alone, tmp_path / "local" / CASES / case.name,
                       tmp_path / "dask" / CASES / case.name]  # fmt: skip
        names = sorted(p.name for p in alone.iterdir())
        assert {"state.npz", "large.ply", "small.ply", "scene_after.png"} <= set(names)
        for directory in directories[1:]:
            assert sorted(p.name for p in directory.iterdir()) == names
            for name in names:
                a, b = (alone / name).read_bytes(), (directory / name).read_bytes()
                if name == "report.json":
                    a, b = (timeless_report(json.loads(x)) for x in (a, b))
                assert a == b, f"{case.name}/{name} differs in {directory.parent.parent.name}"
