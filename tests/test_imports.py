"""The package's imports (read with ast by :mod:`dynnet.devtools.imports`, module and function
level): no cycle but through the documented upward imports, and no import inside a function
outside the documented rule (heavy or optional libraries, the startup modules, aliases)."""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys

import dynnet
from dynnet.devtools import imports


def test_the_import_graph_has_no_cycle_at_module_or_function_level():
    """No exception is left: any import that closes a cycle (an upward one, at module level or
    inside a function) fails this test."""
    assert imports.UPWARD_IMPORTS == {}
    assert imports.cycles(imports.graph()) == []


def test_no_module_imports_a_higher_layer_and_every_module_has_one():
    edges = imports.graph()
    assert [m for m in edges if imports.layer(m) is None] == []
    assert imports.upward_imports(edges) == []


def test_an_upward_import_is_found_at_module_and_function_level(tmp_path):
    """On a package made for the test: the formulas importing the network (module level) and
    the network importing the command (in a function) are both upward."""
    root = tmp_path / "dynnet"
    root.mkdir()
    (root / "__init__.py").write_text("")
    (root / "formulas.py").write_text("import dynnet.network\n")
    (root / "network.py").write_text("def f():\n    import dynnet.cli\n")
    (root / "cli.py").write_text("import dynnet.formulas\n")
    up = imports.upward_imports(imports.graph(root))
    assert up == [("dynnet.formulas", "dynnet.network"), ("dynnet.network", "dynnet.cli")]


def test_the_layers_that_were_cycles_point_one_way():
    """What closed the last cycles (issue 12): the study and the command both run a scenario
    through dynnet.run_scenario (the study never imports the command); the drawing, the viewer
    and the notebook read dynnet.files.run_files and never reach dynnet.files.results, which
    draws the figures and views a run above them; the scheduler's old path of dynnet.run does
    not import the runner."""
    edges = imports.graph()
    assert "dynnet.cli" not in reachable(edges, "dynnet.study.runner")
    assert "dynnet.run_scenario" in edges["dynnet.study.runner"]
    assert "dynnet.run_scenario" in edges["dynnet.cli"]
    for low in ("dynnet.drawing", "dynnet.viewer", "dynnet.notebook", "dynnet.files.export",
                "dynnet.files.vtk_export", "dynnet.testing.checks"):  # fmt: skip
        assert "dynnet.files.results" not in reachable(edges, low), low
    assert {"dynnet.drawing", "dynnet.notebook"} <= set(edges["dynnet.files.results"])
    assert "dynnet.solve.runner" not in reachable(edges, "dynnet.solve.scheduler")
    from dynnet.files import results, run_files

    assert issubclass(results.Results, run_files.RunFiles) and callable(results.Results.view)


def test_no_import_inside_a_function_outside_the_documented_rule():
    assert imports.forbidden_function_imports() == []


def test_the_graph_sees_module_and_function_level_imports_and_skips_type_checking(tmp_path):
    """On a package made for the test: a cycle through a function-level import is found, an
    import under TYPE_CHECKING is not an edge, ``from pkg import sub`` names the submodule, and
    the rule tells a lazy library from a forbidden import."""
    root = tmp_path / "dynnet"
    (root / "sub").mkdir(parents=True)
    (root / "__init__.py").write_text("")
    (root / "a.py").write_text("from dynnet import b\n")
    (root / "b.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import dynnet.sub.c\n"
        "def f():\n    import dynnet.a\n    import numpy\n    import matplotlib.pyplot\n"
    )
    (root / "sub" / "__init__.py").write_text("")
    (root / "sub" / "c.py").write_text("import dynnet.a\n")
    edges = imports.graph(root)
    assert edges["dynnet.a"] == {"dynnet.b": False}
    assert edges["dynnet.b"] == {"dynnet.a": True}  # not dynnet.sub.c: TYPE_CHECKING only
    assert edges["dynnet.sub.c"] == {"dynnet.a": False}
    assert imports.components(edges) == [["dynnet.a", "dynnet.b"]]
    bad = imports.forbidden_function_imports(root)
    # matplotlib may wait until it is needed; numpy may not (outside the startup modules)
    assert [(i.importer, i.imported) for i in bad] == [
        ("dynnet.b", "dynnet.a"),
        ("dynnet.b", "numpy"),
    ]


def test_every_documented_lazy_import_is_used_and_the_lists_name_real_modules():
    """The lists of the rule stay true: every startup module and upward import exists, every
    lazy dynnet module is imported lazily somewhere."""
    found = imports.imports()
    modules = set(imports.module_files())
    assert set(imports.STARTUP_MODULES) <= modules
    assert {m for pair in imports.UPWARD_IMPORTS for m in pair} <= modules
    lazy = {i.imported for i in found if i.in_function}
    for name in imports.LAZY_IMPORTS:
        assert any(m == name or m.startswith(name + ".") for m in lazy), name


def test_moved_names_keep_their_old_import_paths():
    from dynnet.solve import measures, records, runner, scheduler

    assert scheduler.run is runner.run is dynnet.run
    assert scheduler.RunResult is records.RunResult and scheduler.RoundRecord is records.RoundRecord
    assert scheduler.penetrations is measures.penetrations
    assert scheduler.internal_weights is measures.internal_weights
    for name in scheduler.__all__:
        assert hasattr(scheduler, name), name


def test_the_scheduler_and_the_direct_solver_do_not_import_each_other():
    edges = imports.graph()
    assert "dynnet.solve.direct" not in edges["dynnet.solve.scheduler"]
    assert "dynnet.solve.scheduler" not in edges["dynnet.solve.direct"]
    assert "dynnet.solve.scheduler" not in edges["dynnet.contact.transmitted"]
    assert "dynnet.solve.scheduler" not in edges["dynnet.contact.force"]
    for module in ("dynnet.solve.records", "dynnet.solve.measures"):  # the types below the solvers
        below = edges[module]
        assert not {"dynnet.solve.scheduler", "dynnet.solve.direct", "dynnet.solve.runner"} & set(
            below
        ), module


def test_the_command_prints_the_graph_and_dot():
    out = subprocess.run([sys.executable, "-m", "dynnet.devtools.imports"], capture_output=True,
                         text=True, check=True).stdout  # fmt: skip
    assert out.splitlines()[0].startswith("import graph of dynnet")
    assert "dynnet.solve.runner -> " in out and "\ncycles: 0\n" in out
    dot = subprocess.run([sys.executable, "-m", "dynnet.devtools.imports", "--dot"],
                         capture_output=True, text=True, check=True).stdout  # fmt: skip
    assert dot.startswith("digraph") and '"dynnet.solve.runner" -> "dynnet.solve.scheduler"' in dot
    ast.parse("x = 1")  # ast is what reads the sources (nothing is imported to draw the graph)
    assert importlib.util.find_spec("dynnet.devtools.imports") is not None


def reachable(edges: dict[str, dict[str, bool]], start: str) -> set[str]:
    seen, todo = set(), [start]
    while todo:
        for target in edges[todo.pop()]:
            if target not in seen:
                seen.add(target)
                todo.append(target)
    return seen


def test_the_engines_imported_by_name_do_not_reach_back_to_the_scheduler():
    """The scheduler imports the round engines by name (``dynnet.solve.engines.ROUND_ENGINES`` and
    ``MULTILEVEL_ENGINE``, so the
    command's parser lists them without numpy), an import the ast graph cannot see: none of
    them may reach the scheduler, the runner or the direct solver, or that would be a cycle."""
    from dynnet.solve.engines import MULTILEVEL_ENGINE, ROUND_ENGINES

    edges = imports.graph()
    for module, _ in (*ROUND_ENGINES.values(), MULTILEVEL_ENGINE):
        assert not {
            "dynnet.solve.scheduler",
            "dynnet.solve.runner",
            "dynnet.solve.direct",
        } & reachable(edges, module)
