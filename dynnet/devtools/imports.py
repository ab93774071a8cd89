"""The import graph of the dynnet package, read from the source with :mod:`ast` (nothing is
imported): every ``import`` and ``from ... import`` of a dynnet module, at module level or inside a
function, and the cycles they make.

``python -m dynnet.devtools.imports`` prints one line per module (what it imports at module
level, then ``| in functions:`` what its functions import), the cycles, and the imports inside
functions the rule below does not allow; ``--dot`` prints the graph for Graphviz instead
(``python -m dynnet.devtools.imports --dot | dot -Tsvg > imports.svg``).

Imports by name (``importlib.import_module``) are not seen: the scheduler's of the round engines
(``dynnet.solve.engines.ROUND_ENGINES``; the test checks that none of them reaches back to it) and
the package's own lazy public names (``dynnet.__getattr__``, through which the old path
``dynnet.solve.scheduler.run`` gives ``dynnet.run``). Imports under ``if TYPE_CHECKING:``
never run and are left out. Importing ``dynnet.a.b`` runs
``dynnet/a/__init__.py`` first, so it counts as importing ``dynnet.a`` too (except from inside
``dynnet.a``, whose package is already being imported).

The rule the test (``tests/test_imports.py``) holds the package to, with its one documented list
of exceptions:

* no import cycle, at module or function level (:data:`UPWARD_IMPORTS`, the list of documented
  exceptions, is empty), and no import of a higher layer of :data:`LAYERS`;
* no import inside a function except of a module in :data:`LAZY_IMPORTS` (heavy or optional:
  each says why it waits until it is needed), or in the modules of :data:`STARTUP_MODULES`, which
  ``import dynnet`` and the command's start (``dynnet --help``) load without numpy, scipy or
  networkx (``tests/test_startup.py``), so they import what a command needs when it runs
  (``dynnet run`` answers bad input before numpy too: :mod:`dynnet.run_scenario`).
  Standard-library modules are not counted (cheap, and never a cycle). hypothesis and
  playwright (the test extra) need no entry: only modules a run never loads import them
  (``dynnet.testing``'s strategies, at their top; the tests).
"""

from __future__ import annotations

import argparse
import ast
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

#: what a function may import when it is called, and why it waits (everything else is imported at
#: the top of its module)
LAZY_IMPORTS = {
    "matplotlib": "optional for a run (figures only); slow to import",
    "mpl_toolkits": "matplotlib's 3D axes",
    "embreex": "optional ray tracer of trimesh, tried where available",
    "igl": "libigl's winding numbers, loaded with the first inside test",
    "manifold3d": "the certificate's intersection volume only",
    "rich": "the test extra; the pretty tables of inspection only",
    "trimesh": "slow to import (~0.3 s); only mesh files and mesh repair need it",
    "networkx": "the graph is built on first access of net.graph (dynnet.run needs none)",
    "dynnet.meshes": "imports trimesh: DynamicNetwork.from_meshes needs it, from_arrays not",
    "scipy": "in dynnet.testing.checks: the independent checker's own KD-tree, when asked",
    "meshio": "VTU export only",
    "pyarrow": "a study's Parquet table only, where installed",
    "distributed": "a study run on a Dask cluster only",
    "IPython": "the notebook display only",
}

#: modules loaded by ``import dynnet`` or the command's start without numpy (tests/test_startup.py):
#: they import the dynnet modules a command or a public name needs when it is used
STARTUP_MODULES = (
    "dynnet", "dynnet.cli", "dynnet.files.checkpoint", "dynnet.files.export",
    "dynnet.files.per_node", "dynnet.run_scenario", "dynnet.scenarios.loader",
    "dynnet.scenarios.loader.values", "dynnet.scenarios.loader.solver",
    "dynnet.scenarios.loader.objects", "dynnet.scenarios.loader.scenario",
    "dynnet.scenarios.loader.builtin", "dynnet.scenarios.loader.toml_writer", "dynnet.notebook",
    "dynnet.study", "dynnet.study.command", "dynnet.study.plot", "dynnet.study.runner",
    "dynnet.study.spec",
)  # fmt: skip

#: function-level imports that point up the layers, left out of the cycle test, each with why:
#: none is left (issue 12). The alias of a moved name is the public name itself
#: (``dynnet.solve.scheduler.run`` returns ``dynnet.run``, which the package imports by name); a
#: method that needs a higher layer lives on a class of that layer (``Results.view`` in
#: :mod:`dynnet.files.results`, above the notebook; the files without figures below the drawing
#: in :mod:`dynnet.files.run_files`); the command and the study both call
#: :mod:`dynnet.run_scenario`. The test fails on any entry added here that closes no cycle.
UPWARD_IMPORTS: dict[tuple[str, str], str] = {}

#: The layers of the package, lowest first (DESIGN.md's "dependencies point one way", refined):
#: a module imports only modules of its own layer or of a lower one (:func:`upward_imports`). A
#: module's layer is that of the longest prefix listed (``dynnet.files.results`` is above the
#: drawing that ``dynnet.files``' other modules are below).
LAYERS = (
    ("the base: errors, words, tables, constants, formulas", (
        "dynnet", "dynnet.errors", "dynnet.vocabulary", "dynnet.inspection", "dynnet.limits",
        "dynnet.progress", "dynnet.devtools", "dynnet.material", "dynnet.formulas",
        "dynnet.regions")),
    ("the geometry kernels and the detector's types", (
        "dynnet.collision", "dynnet.collision.base", "dynnet.collision.geometry")),
    ("the paper's objects (sections 2.3-2.6) and the meshes", (
        "dynnet.nodes", "dynnet.edges", "dynnet.network", "dynnet.meshes", "dynnet.mesh_checks")),
    ("detection, contact and the certificate", (
        "dynnet.collision.detectors", "dynnet.collision.surface", "dynnet.contact",
        "dynnet.certificate")),
    ("the solvers (sections 2.9-2.12)", ("dynnet.solve",)),
    ("the files of a run and the scenarios", ("dynnet.files", "dynnet.scenarios")),
    ("the drawing, the viewer, the notebook", ("dynnet.drawing", "dynnet.viewer",
                                              "dynnet.notebook")),
    ("the results with figures, explain, the checker", (
        "dynnet.files.results", "dynnet.explain", "dynnet.testing")),
    ("a scenario run into a directory", ("dynnet.run_scenario",)),
    ("the commands", ("dynnet.study", "dynnet.cli", "dynnet.__main__")),
)  # fmt: skip

PACKAGE = "dynnet"


@dataclass(frozen=True)
class Import:
    """One import statement's target: ``importer`` imports ``imported`` on line ``line``, at
    module level or inside a function (``in_function``)."""

    importer: str
    imported: str
    line: int
    in_function: bool

    @property
    def internal(self) -> bool:
        return self.imported == PACKAGE or self.imported.startswith(PACKAGE + ".")


def package_root() -> Path:
    """The directory of the dynnet package these tools belong to."""
    return Path(__file__).resolve().parent.parent


def module_files(root: Path | None = None) -> dict[str, Path]:
    """``{module name: source file}`` of every module of the package under ``root``."""
    root = package_root() if root is None else Path(root)
    modules = {}
    for path in sorted(root.rglob("*.py")):
        parts = path.relative_to(root.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        modules[".".join(parts)] = path
    return modules


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _statements(tree: ast.AST) -> Iterator[tuple[ast.stmt, bool]]:
    """Every import statement that can run, with whether it is inside a function."""

    def walk(node: ast.AST, in_function: bool) -> Iterator[tuple[ast.stmt, bool]]:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _is_type_checking(child.test):
                for other in child.orelse:
                    yield from walk_one(other, in_function)
                continue
            yield from walk_one(child, in_function)

    def walk_one(node: ast.AST, in_function: bool) -> Iterator[tuple[ast.stmt, bool]]:
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node, in_function
            return
        inner = in_function or isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef,
                                                 ast.Lambda))  # fmt: skip
        yield from walk(node, inner)

    yield from walk(tree, False)


def _targets(statement: ast.stmt, module: str, is_package: bool, modules: set[str]) -> list[str]:
    """The modules one import statement loads (a ``from a import b`` loads ``a.b`` when that is
    a module, else ``a``)."""
    if isinstance(statement, ast.Import):
        return [alias.name for alias in statement.names]
    base = statement.module or ""
    if statement.level:  # relative: from the importer's package
        package = module if is_package else module.rpartition(".")[0]
        for _ in range(statement.level - 1):
            package = package.rpartition(".")[0]
        base = f"{package}.{base}" if base else package
    found = [f"{base}.{alias.name}" for alias in statement.names
             if f"{base}.{alias.name}" in modules]  # fmt: skip
    return found if len(found) == len(statement.names) else [base, *found]


def imports(root: Path | None = None) -> list[Import]:
    """Every import of the package's modules, in module order."""
    files = module_files(root)
    names = set(files)
    out = []
    for module, path in files.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        is_package = path.name == "__init__.py"
        for statement, in_function in _statements(tree):
            for target in _targets(statement, module, is_package, names):
                out.append(Import(module, target, statement.lineno, in_function))
    return out


def graph(root: Path | None = None) -> dict[str, dict[str, bool]]:
    """``{module: {dynnet module it imports: True if only inside functions}}``, parent packages
    of an imported module included (see the module doc)."""
    names = set(module_files(root))
    edges: dict[str, dict[str, bool]] = {name: {} for name in names}
    for item in imports(root):
        if not item.internal:
            continue
        loaded = [item.imported]
        parts = item.imported.split(".")
        for cut in range(2, len(parts)):  # dynnet.a of dynnet.a.b (the root's init imports none)
            parent = ".".join(parts[:cut])
            if not (item.importer == parent or item.importer.startswith(parent + ".")):
                loaded.append(parent)
        for target in loaded:
            if target == item.importer or target not in names:
                continue
            seen = edges[item.importer].get(target, True)
            edges[item.importer][target] = seen and item.in_function
    return edges


def layer(module: str) -> int | None:
    """The index in :data:`LAYERS` of ``module``'s layer (its longest listed prefix), or None."""
    best, length = None, -1
    for index, (_, prefixes) in enumerate(LAYERS):
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > length:
                best, length = index, len(prefix)
    return best


def upward_imports(edges: dict[str, dict[str, bool]]) -> list[tuple[str, str]]:
    """The imports (module or function level) of a module of a higher layer of :data:`LAYERS`
    than the importer's."""
    return [(m, t) for m in sorted(edges) for t in sorted(edges[m])
            if layer(m) is not None and layer(t) is not None and layer(t) > layer(m)]  # fmt: skip


def without_upward(edges: dict[str, dict[str, bool]]) -> dict[str, dict[str, bool]]:
    """``edges`` less the documented :data:`UPWARD_IMPORTS`."""
    return {m: {t: lazy for t, lazy in targets.items() if (m, t) not in UPWARD_IMPORTS}
            for m, targets in edges.items()}  # fmt: skip


def cycles(edges: dict[str, dict[str, bool]]) -> list[list[str]]:
    """One cycle through each of :func:`components`, as a path ``[a, b, ..., a]``."""
    return [_path_through(c, edges) for c in components(edges)]


def components(edges: dict[str, dict[str, bool]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted: the
    modules that import each other, directly or through others."""
    index, low, stack, on_stack, components = {}, {}, [], set(), []
    counter = [0]

    def connect(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(edges.get(v, {})):
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                components.append(sorted(component))

    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(limit, 10 * len(edges) + 100))
    try:
        for v in sorted(edges):
            if v not in index:
                connect(v)
    finally:
        sys.setrecursionlimit(limit)
    return sorted(components)


def _path_through(component: list[str], edges: dict[str, dict[str, bool]]) -> list[str]:
    """A shortest cycle from the component's first module back to it (breadth first)."""
    members, start = set(component), component[0]
    previous = {start: None}
    queue = [start]
    while queue:
        v = queue.pop(0)
        for w in sorted(edges[v]):
            if w == start:
                path = [v]
                while previous[path[-1]] is not None:
                    path.append(previous[path[-1]])
                return [*reversed(path), start]
            if w in members and w not in previous:
                previous[w] = v
                queue.append(w)
    return component  # pragma: no cover - a component always has a cycle


def forbidden_function_imports(root: Path | None = None) -> list[Import]:
    """The imports inside functions the rule of the module doc does not allow."""
    out = []
    for item in imports(root):
        if not item.in_function or item.importer in STARTUP_MODULES:
            continue
        if (item.importer, item.imported) in UPWARD_IMPORTS:
            continue
        top = item.imported.split(".")[0]
        if not item.internal and top in sys.stdlib_module_names:
            continue
        if item.imported in LAZY_IMPORTS or (not item.internal and top in LAZY_IMPORTS):
            continue
        out.append(item)
    return out


def report(root: Path | None = None) -> str:
    """The text ``python -m dynnet.devtools.imports`` prints."""
    edges = graph(root)
    lines = [f"import graph of {PACKAGE} ({len(edges)} modules; '| in functions:' imports that "
             "run only when a function is called)"]  # fmt: skip
    for module in sorted(edges):
        top = sorted(t for t, lazy in edges[module].items() if not lazy)
        lazy = sorted(t for t, lazy in edges[module].items() if lazy)
        line = f"{module} -> {', '.join(top) if top else '(none)'}"
        if lazy:
            line += f" | in functions: {', '.join(lazy)}"
        lines.append(line)
    for title, graph_ in (
        ("cycles", edges),
        ("cycles without the documented upward imports", without_upward(edges)),
    ):
        found = components(graph_)
        lines.append(f"{title}: {len(found)}")
        for members in found:
            lines.append(f"  {len(members)} modules: {', '.join(members)}")
            lines.append("    e.g. " + " -> ".join(_path_through(members, graph_)))
    up = upward_imports(edges)
    lines.append(f"imports up the layers (LAYERS): {len(up)}")
    lines += [f"  {m} -> {t}" for m, t in up]
    bad = forbidden_function_imports(root)
    lines.append(f"imports inside functions outside the rule: {len(bad)}")
    lines += [f"  {i.importer}:{i.line} imports {i.imported}" for i in bad]
    return "\n".join(lines)


def dot(root: Path | None = None) -> str:
    """The graph in Graphviz's language: function-level imports dashed, cycle edges red."""
    edges = graph(root)
    in_cycle = {(p[i], p[i + 1]) for p in cycles(edges) for i in range(len(p) - 1)}
    lines = ["digraph dynnet_imports {", "  rankdir=LR; node [shape=box, fontsize=10];"]
    for module in sorted(edges):
        for target, lazy in sorted(edges[module].items()):
            style = ["style=dashed"] if lazy else []
            if (module, target) in in_cycle:
                style.append("color=red")
            lines.append(
                f'  "{module}" -> "{target}"' + (f" [{', '.join(style)}]" if style else "")
            )
    lines.append("}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m dynnet.devtools.imports",
                                     description=__doc__.split("\n\n")[0])  # fmt: skip
    parser.add_argument("--dot", action="store_true", help="print the graph for Graphviz")
    parser.add_argument("--root", type=Path, default=None,
                        help="the package directory to read (default: this one)")  # fmt: skip
    args = parser.parse_args(argv)
    sys.stdout.write((dot(args.root) if args.dot else report(args.root)) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
