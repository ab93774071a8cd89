"""What ``import dynnet`` and the command's start cost: the public names are imported on first
use, and the parser, ``--help``, ``--version`` and an error on a missing scenario file need none
of numpy, scipy, networkx, trimesh and matplotlib (each checked in a fresh interpreter)."""

from __future__ import annotations

import importlib
import json
import os
import subprocess
import sys

import pytest

import dynnet

HEAVY = ("numpy", "scipy", "networkx", "trimesh", "matplotlib")

#: prints the heavy packages a piece of code imported, as JSON, after it ran
PROBE = """
import contextlib, io, json, sys
with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
    try:
{code}
    except SystemExit:  # argparse's --help and --version
        pass
print(json.dumps([m for m in {heavy!r} if m in sys.modules]))
"""


def imported_by(code: str) -> list[str]:
    """The packages of HEAVY that ``code`` (run in a fresh interpreter) imported."""
    body = "\n".join("        " + line for line in code.strip().splitlines())
    probe = PROBE.format(code=body, heavy=HEAVY)
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                          check=True)  # fmt: skip
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize(
    "code",
    [
        "import dynnet",
        "import dynnet.cli",
        "import dynnet.cli\ndynnet.cli.build_parser()",
        "from dynnet.cli import main\nmain(['--version'])",
        "from dynnet.cli import main\nmain(['--help'])",
        "from dynnet.cli import main\nassert main(['run', 'missing.toml', '--out', 'x']) == 2",
    ],
    ids=["import dynnet", "import dynnet.cli", "parser", "--version", "--help", "missing file"],
)
def test_the_command_starts_without_the_heavy_packages(code):
    assert imported_by(code) == []


def test_a_public_name_imports_what_it_needs_on_first_use():
    assert imported_by("import dynnet\ndynnet.Material") == ["numpy"]
    assert imported_by("from dynnet import run") == ["numpy", "scipy"]  # no graph: no networkx


def test_every_public_name_is_the_object_its_module_defines():
    assert sorted(dynnet._HOME) == sorted(dynnet.__all__)
    for name in dynnet.__all__:
        home = importlib.import_module(dynnet._HOME[name])
        assert getattr(dynnet, name) is getattr(home, name), name
    assert set(dynnet.__all__) <= set(dir(dynnet))
    assert "__version__" in dir(dynnet)


def test_submodules_are_attributes_and_unknown_names_are_not():
    assert dynnet.meshes is importlib.import_module("dynnet.meshes")
    from dynnet import run as imported

    assert imported is dynnet.solve.scheduler.run
    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        dynnet.no_such_name  # noqa: B018
    with pytest.raises(AttributeError):
        dynnet._private_name  # noqa: B018


def test_a_submodule_imported_first_does_not_hide_the_name_it_shares():
    code = ("import dynnet.explain, dynnet\nfrom dynnet import explain\n"
            "assert callable(explain) and dynnet.explain is explain\n"
            "assert explain is sys.modules['dynnet.explain'].explain")  # fmt: skip
    assert "numpy" in imported_by(code)  # the probe ran to its end: the assertions held


def test_the_run_limits_blas_to_one_thread_though_numpy_is_imported_later():
    """threadpoolctl limits the BLAS libraries loaded when it is called: the run's limit
    (dynnet.run_scenario.blas_threads) loads numpy's and scipy's first (the start imported
    neither)."""
    code = """
import json, sys
import dynnet.run_scenario as run_scenario
with run_scenario.blas_threads():
    import numpy, scipy.linalg
    from threadpoolctl import threadpool_info
    print(json.dumps([lib["num_threads"] for lib in threadpool_info()
                      if lib["user_api"] == "blas"]))
"""
    env = {k: v for k, v in os.environ.items()
           if k not in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}  # fmt: skip
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True, env=env)  # fmt: skip
    threads = json.loads(proc.stdout.strip().splitlines()[-1])
    assert len(threads) >= 2 and set(threads) == {1}  # numpy's and scipy's BLAS


def test_help_loads_neither_the_study_files_parser_nor_the_scenario_loader():
    """``dynnet --help`` adds ``dynnet study`` from :mod:`dynnet.study.command` alone (the study
    package's names wait until used): the parsers of study and scenario files stay unloaded."""
    code = """
import contextlib, io, json, sys
from dynnet.cli import main
with contextlib.redirect_stdout(io.StringIO()):
    try:
        main(["--help"])
    except SystemExit:
        pass
print(json.dumps(sorted(m for m in sys.modules if m.startswith("dynnet"))))
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)  # fmt: skip
    loaded = json.loads(proc.stdout.strip().splitlines()[-1])
    assert "dynnet.study.command" in loaded  # the probe ran the parser
    for module in ("dynnet.study.spec", "dynnet.study.runner", "dynnet.study.plot",
                   "dynnet.scenarios", "dynnet.scenarios.loader"):  # fmt: skip
        assert module not in loaded, module


def test_every_study_name_is_the_object_its_module_defines():
    import dynnet.study as study

    assert sorted(study._HOME) == sorted(study.__all__)
    for name in study.__all__:
        assert getattr(study, name) is getattr(importlib.import_module(study._HOME[name]), name)
    assert set(study.__all__) <= set(dir(study))
    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        study.no_such_name  # noqa: B018


def test_a_run_puts_the_collector_thresholds_back(small_scenario, tmp_path):
    """``dynnet run`` raises the collector's first threshold for itself only: after a run, and
    after a bad input, the caller's process has its own thresholds again."""
    import gc

    from dynnet.cli import main

    before = gc.get_threshold()
    gc.set_threshold(900, 11, 12)
    try:
        assert main(["run", str(small_scenario), "--out", str(tmp_path / "out"), "--quiet",
                     "--no-figures"]) == 0  # fmt: skip
        assert gc.get_threshold() == (900, 11, 12)
        assert main(["run", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "x")]) == 2
        assert gc.get_threshold() == (900, 11, 12)
    finally:
        gc.set_threshold(*before)
