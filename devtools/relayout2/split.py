#!/usr/bin/env python3
"""Split dynnet's three 1000+ line modules by responsibility (issue 12, point 4).

    python split.py TREE [--dry-run] [--also FILE ...]

``TREE`` is a dynnet checkout (a git work tree or an export). For each module of ``SPLITS``
(``dynnet/testing/checks.py``, ``dynnet/collision/surface.py``, ``dynnet/scenarios/loader.py``) it
makes a package of the same name: every top-level definition moves, by name, with its comments and
docstrings, into the submodule the plan gives it; each submodule gets a docstring, the imports its
code uses (the original module's, filtered, and its siblings' names) and an ``__all__`` of its
public names; the package's ``__init__.py`` is the old module's docstring and a facade that
re-exports every name code, tests, docs or benchmarks use (``dynnet.testing.checks.check_all``
keeps working). Then it rewrites, in the tree:

* ``from OLD import a, b`` in the package, tests and benchmarks -> the names' new homes;
* ``monkeypatch.setattr(OLD_or_its_alias, "_name", ...)`` / ``"OLD._name"`` of a moved name -> its
  new home (refused when a function of another submodule uses the name: the patch would not reach
  it);
* ``[text][OLD.name]`` cross-references in docs/ and docstrings -> ``[text][OLD.home.name]``,
  ``::: OLD`` on the API pages -> the package (``members: false``) and each submodule, the file
  path ``dynnet/x/old.py`` in text -> ``dynnet/x/old/``;
* ``dynnet/devtools/imports.py``'s STARTUP_MODULES (a startup module's submodules are startup
  modules too), ``tests/test_layout.py`` (each new home's names, checked like the earlier splits)
  and the edits of ``EDITS`` (exact replacements, e.g. a test that read the old file).

It checks everything before it writes anything, and stops with every problem listed when:

* a name the plan places is not defined by the module (renamed or removed: update the plan);
* the module defines a top-level name the plan does not place (new: add it to a submodule);
* a top-level statement is neither an import, a definition nor an assignment;
* the submodules would import each other in a cycle (move a name to break it);
* an exact edit's text is not found; the package already exists (it refuses to run twice).

Then ``ruff check --fix --select I,F401`` and ``ruff format`` on the files it wrote, and (in a git
work tree) ``git add -A`` of them; it does not commit.
"""

from __future__ import annotations

import argparse
import ast
import doctest
import re
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

# ------------------------------------------------------------------------------------------------
# the plans


@dataclass
class Split:
    """One module to split: ``old`` (dotted) -> ``{submodule: (docstring, [names])}``."""

    old: str
    modules: dict[str, tuple[str, list[str]]]
    #: the paragraph added to the package's docstring (None: one generated from the modules)
    intro: str | None = None
    #: the API page whose ``::: OLD`` becomes the package and its submodules
    api_page: str | None = None
    #: the dict name of tests/test_layout.py's table for this split
    layout_table: str = ""
    problems: list[str] = field(default_factory=list)


SPLITS = [
    Split(
        old="dynnet.testing.checks",
        api_page="docs/api/testing.md",
        layout_table="CHECKS",
        modules={
            "result": (
                "The outcome of one check (:class:`CheckResult`), what every check returns.",
                ["CheckResult"],
            ),
            "state": (
                "The state the checks read, from ``state.npz`` (docs/results-format.md) or a run in\n"
                "memory, its arrays under the names of the file, the tolerances of section 2.12\n"
                "(``eps1``, ``eps2`` from the mean surface edge) and a hand-made two-node state.",
                ["load_state", "state_from_run", "_state", "_get", "_S", "mean_edge_length",
                 "default_tolerances", "two_node_spring"],
            ),
            "forces": (
                "The fixed nodes stay at rest (section 2.5's ``Status``) and the forces of section\n"
                "2.11 recomputed from the state (``K`` of section 2.9, the internal and contact\n"
                "forces, the external input): their balance on every mobile node.",
                ["fixed_nodes_unmoved", "assert_fixed_nodes_unmoved", "stiffness_matrix",
                 "Forces", "forces", "free_nodes_balanced", "assert_free_nodes_balanced"],
            ),
            "contacts": (
                "Each contact's forces: Newton's third law across it (action = reaction, section\n"
                "2.11's external signals summed per pair of objects) and the contact forces\n"
                "pushing only where the bodies touch.",
                ["action_equals_reaction", "assert_action_equals_reaction", "contacts_closed",
                 "assert_contacts_closed"],
            ),
            "geometry": (
                "The checker's own geometry, plain numpy, exact up to rounding and independent of\n"
                ":mod:`dynnet.collision`: winding numbers, point-triangle distances and\n"
                "segment-triangle crossings (section 2.2's penetration, measured again).",
                ["_BLOCK", "winding_numbers", "_closest_on_triangles", "point_mesh_distance",
                 "_orient", "segments_cross_triangles", "_surface_edges", "_bbox_overlap",
                 "_edge_triangle_crossings", "_intersection_volumes"],
            ),
            "surfaces": (
                "The surfaces apart (section 2.12's penetration below ``eps1``): no surface vertex\n"
                "inside another object, and the edge-triangle crossings and intersection volume\n"
                "between objects.",
                ["no_vertex_inside", "assert_no_vertex_inside", "surface_crossings",
                 "assert_no_surface_crossings"],
            ),
            "report": (
                "Every check of one state into a :class:`Report` (:func:`check_all`), printed as\n"
                "a table.",
                ["Report", "_fmt", "check_all", "assert_all"],
            ),
        },
    ),
    Split(
        old="dynnet.collision.surface",
        api_page="docs/api/collision.md",
        layout_table="SURFACE",
        modules={
            "closest": (
                "The closest points on the other surface's triangles (section 2.2's corresponding\n"
                "points): exact point-triangle distances over candidate triangles, ties broken\n"
                "within :data:`TIE_TOLERANCE`, and the brute-force reference.",
                ["TIE_TOLERANCE", "_CHUNK_PAIRS", "_norm2", "_cross", "_closest_points",
                 "_tie_tolerance", "_pick", "_corners", "_closest_brute_force"],
            ),
            "normals": (
                "The normals of a contact and the sign of its gap: face normals, the angle-weighted\n"
                "pseudo-normals of edges and vertices, the smoothed normal field, and which side of\n"
                "the surface a vertex is on (inside: penetrating, section 2.2).",
                ["FEATURE_TOLERANCE", "DIRECTION_TOLERANCE", "NORMALS", "SMOOTHING",
                 "_Adjacency", "_adjacency", "_face_normals", "_gather", "_pseudo_normals",
                 "_edge_pseudo_normals", "_vertex_pseudo_normals", "_smoothstep", "_unit_rows",
                 "_smooth_normals", "_unit", "_signs", "_kept", "_normals_and_gaps",
                 "_feature_normals"],
            ),
            "lists": (
                "What the detector keeps between rounds: each body's static data, the neighbour\n"
                "lists of a skin around the contact band and their epochs (rebuilt when a vertex\n"
                "moved past the skin), the inside tests they cache, and the rows they merge.",
                ["SKIN_FRACTION", "_SLACK", "_UNKNOWN", "_OUTSIDE", "_INSIDE", "_EXACT_BACKENDS",
                 "_Body", "_Static", "_Lists", "_Merged", "_Chain", "_Epoch", "_chain_part",
                 "_stayed_off", "_stayed_off_since", "_inside", "_rows", "_empty_rows",
                 "_combine", "_merge"],
            ),
            "detector": (
                "The surface-point detector (section 2.2's ``CollisionDetection()`` of the\n"
                "converging mode): each surface vertex in or near another object corresponds to its\n"
                "closest point there, with the normal and the gap.",
                ["SurfacePointDetector", "DEEP"],
            ),
        },
    ),
    Split(
        old="dynnet.scenarios.loader",
        api_page="docs/api/results.md",
        layout_table="LOADER",
        modules={
            "values": (
                "The checks of a scenario file's values: each names the key, the value and the\n"
                "rule, with a suggestion for a mistyped key (docs/errors.md).",
                ["_NAME", "_fail", "_suggest", "_check_keys", "_table", "_is_number", "_number",
                 "_integer", "_vector", "_string", "_nonzero_vector"],
            ),
            "solver": (
                "The ``[solver]`` and ``[detector]`` tables: the keys :func:`dynnet.run` accepts,\n"
                "the mode and engine, the detector kinds of section 2.2 and their parameters.",
                ["DETECTOR_KINDS", "solver_keys", "_run_default", "_check_mode",
                 "default_engine", "detector_classes", "_detector_class",
                 "_detector_parameters", "_toml_to_python", "_known_modes",
                 "_check_detector_modes", "_check_detector", "_build_detector", "_KINDS",
                 "_expected_kinds", "_check_solver_value", "_check_solver"],
            ),
            "objects": (
                "The ``[[objects]]`` of a scenario: a mesh (a primitive or a file), its placement,\n"
                "its fixed nodes (section 2.5's ``Status``), its interior points and internal\n"
                "edges (section 2.4.1), and the overlap moves of ``NAME@2x``.",
                ["MESH_PRIMITIVES", "_COUNT_MINIMUM", "_OBJECT_KEYS", "_OVERLAP_KEYS",
                 "_OVERLAP_SUFFIX", "_edge_rule", "ObjectSpec", "OverlapMove",
                 "_check_rotation", "_rotation_matrix", "_check_mesh", "_check_fixed",
                 "_check_interior", "_check_object", "_load_mesh", "_rotated",
                 "_primitive_size", "_read_mesh_file", "_check_overlap", "_tidy",
                 "_shifted_fixed", "_split_overlap_suffix"],
            ),
            "scenario": (
                "A whole experiment parsed: :class:`Scenario` (its network of sections 2.3-2.6,\n"
                "its detector, its run) and :func:`parse_scenario`.",
                ["_TOP_KEYS", "Scenario", "_empty_fixed_regions", "parse_scenario"],
            ),
            "builtin": (
                "The built-in scenarios shipped with dynnet (``dynnet scenario list``) and\n"
                ":func:`load_scenario`, which reads a name, ``NAME@2x`` or a TOML file.",
                ["_BUILTIN_PACKAGE", "builtin_scenarios", "builtin_source", "_builtin_file",
                 "load_scenario"],
            ),
            "toml_writer": (
                "A scenario written back as TOML (:func:`to_toml`): the writer of the subset of\n"
                "TOML the scenario files use.",
                ["_BARE_KEY", "_key", "_string_literal", "_value", "_is_table_array", "to_toml",
                 "_is_flat", "_emit"],
            ),
        },
    ),
]  # fmt: skip

#: exact replacements in the tree after the split: (file, old text, new text)
EDITS = [
    (
        "tests/test_checks.py",
        '    source = Path(checks.__file__).read_text(encoding="utf-8")\n'
        "    imported = set()\n"
        "    for node in ast.walk(ast.parse(source)):\n",
        "    imported = set()\n"
        '    sources = [p.read_text(encoding="utf-8") for p in Path(checks.__file__).parent.glob("*.py")]\n'
        "    for node in (n for s in sources for n in ast.walk(ast.parse(s))):\n",
    ),
    (
        "tests/test_checks.py",
        '    assert {m for m in imported if m.startswith("dynnet")} <= {"dynnet.files.run_files"}\n',
        "    own = {m for m in imported if m.startswith(checks.__name__)}  # its own submodules\n"
        '    assert {m for m in imported if m.startswith("dynnet")} - own <= {"dynnet.files.run_files"}\n',
    ),
]  # fmt: skip

#: where references are rewritten
CODE_DIRS = ("dynnet", "tests", "benchmarks")
TEXT_DIRS = ("docs",)
TEXT_FILES = ("README.md", "mkdocs.yml")
BANNER = re.compile(r"^# -{3,}(.*-{10,})?\s*$")  # "# -----" or "# --- title ------"


# ------------------------------------------------------------------------------------------------
# reading the module


@dataclass
class Piece:
    """One top-level statement of the old module and the source that goes with it."""

    names: list[str]
    text: str
    node: ast.stmt


def defined_names(node: ast.stmt) -> list[str]:
    if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
        return [node.name]
    targets = node.targets if isinstance(node, ast.Assign) else [node.target]
    names = []
    for target in targets:
        for sub in ast.walk(target):
            if isinstance(sub, ast.Name):
                names.append(sub.id)
    return names


def is_type_checking(node: ast.stmt) -> bool:
    return isinstance(node, ast.If) and (
        (isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING")
        or (isinstance(node.test, ast.Attribute) and node.test.attr == "TYPE_CHECKING")
    )


@dataclass
class Module:
    docstring: str  # its source text, quotes included
    imports: list[tuple[ast.stmt, bool]]  # (import statement, under TYPE_CHECKING)
    all_text: str | None
    all_names: list[str]
    pieces: list[Piece]
    problems: list[str]


def read_module(path: Path) -> Module:
    source = path.read_text(encoding="utf-8")
    lines = source.splitlines(keepends=True)
    tree = ast.parse(source)
    body = tree.body
    problems = []
    docstring = ""
    if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
        docstring = "".join(lines[: body[0].end_lineno])
        body = body[1:]
    imports, pieces, all_text, all_names = [], [], None, []
    previous_end = len(docstring.splitlines())
    for node in body:
        start = (node.decorator_list[0].lineno if getattr(node, "decorator_list", None)
                 else node.lineno)  # fmt: skip
        gap = lines[previous_end : start - 1]
        # lines of the gap that are not blank or comments would be lost: refuse
        for line in gap:
            if line.strip() and not line.lstrip().startswith("#"):
                problems.append(f"{path}: line not in any statement: {line.rstrip()!r}")
        # the comment lines directly above the statement are its own, but not a section's
        # banner (``# ----``) nor the title right under one (the submodule's docstring says it)
        leading = []
        for line in reversed(gap):
            if not line.startswith("#") or BANNER.match(line):
                break
            leading.insert(0, line)
        first = len(gap) - len(leading)
        keep = [line for i, line in enumerate(leading)
                if line.startswith("#:") or not (first + i >= 1
                                                 and BANNER.match(gap[first + i - 1]))]  # fmt: skip
        # indented comments right after the previous statement end its body: they go with it
        trailing = 0
        while trailing < first and gap[trailing].startswith((" ", "\t")) and \
                gap[trailing].lstrip().startswith("#"):  # fmt: skip
            trailing += 1
        if trailing and pieces and pieces[-1].node.end_lineno == previous_end:
            pieces[-1].text += "".join(gap[:trailing])
        elif trailing:
            problems.append(f"{path}:{previous_end + 1}: a comment after an import or __all__ "
                            "the split would drop")  # fmt: skip
        # any other comment of the gap would be lost: only banners and their titles may go
        for i in range(trailing, first):
            line = gap[i]
            if not line.lstrip().startswith("#") or BANNER.match(line):
                continue
            if i >= 1 and BANNER.match(gap[i - 1]):  # a banner's title
                continue
            problems.append(f"{path}:{previous_end + 1 + i}: a comment between statements the "
                            f"split would drop: {line.rstrip()!r}")  # fmt: skip
        text = "".join(keep) + "".join(lines[start - 1 : node.end_lineno])
        previous_end = node.end_lineno
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            if isinstance(node, ast.ImportFrom) and node.module == "__future__":
                continue
            imports.append((node, False))
            continue
        if is_type_checking(node):
            for inner in node.body:
                if isinstance(inner, (ast.Import, ast.ImportFrom)):
                    imports.append((inner, True))
                else:
                    problems.append(f"{path}:{inner.lineno}: a TYPE_CHECKING block holds more "
                                    "than imports")  # fmt: skip
            continue
        if isinstance(node, ast.Assign) and defined_names(node) == ["__all__"]:
            all_text = text
            all_names = list(ast.literal_eval(node.value))
            continue
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Assign,
                             ast.AnnAssign)):  # fmt: skip
            pieces.append(Piece(defined_names(node), text, node))
            continue
        problems.append(f"{path}:{node.lineno}: a top-level {type(node).__name__} the split cannot "
                        f"place: {ast.unparse(node)[:60]!r}")  # fmt: skip
    return Module(docstring, imports, all_text, all_names, pieces, problems)


def bound_names(statement: ast.stmt) -> list[str]:
    """The names an import statement binds."""
    out = []
    for alias in statement.names:
        if alias.asname:
            out.append(alias.asname)
        elif isinstance(statement, ast.Import):
            out.append(alias.name.split(".")[0])
        else:
            out.append(alias.name)
    return out


def used_names(node: ast.AST) -> tuple[set[str], set[str]]:
    """``(names loaded anywhere, names loaded only in annotations)`` of a statement, the names of
    its doctests' examples counted as loads."""
    loads: set[str] = set()
    annotation: set[str] = set()

    def collect(tree, into):
        for sub in ast.walk(tree):
            if isinstance(sub, ast.Name) and isinstance(sub.ctx, ast.Load):
                into.add(sub.id)

    annotations = []
    for sub in ast.walk(node):
        if isinstance(sub, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for arg in [*sub.args.args, *sub.args.kwonlyargs, *sub.args.posonlyargs,
                        sub.args.vararg, sub.args.kwarg]:  # fmt: skip
                if arg is not None and arg.annotation is not None:
                    annotations.append(arg.annotation)
            if sub.returns is not None:
                annotations.append(sub.returns)
        elif isinstance(sub, ast.AnnAssign):
            annotations.append(sub.annotation)
    in_annotations: set[str] = set()
    for tree in annotations:
        collect(tree, in_annotations)
    ids_in_annotations = {id(s) for t in annotations for s in ast.walk(t)}
    for sub in ast.walk(node):
        if isinstance(sub, ast.Name) and isinstance(sub.ctx, ast.Load) and id(sub) not in \
                ids_in_annotations:  # fmt: skip
            loads.add(sub.id)
        if isinstance(sub, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Module)):
            doc = ast.get_docstring(sub, clean=True)
            if doc and ">>>" in doc:
                for example in doctest.DocTestParser().get_examples(doc):
                    try:
                        collect(ast.parse(example.source), loads)
                    except SyntaxError:
                        pass
    annotation = in_annotations - loads
    return loads | annotation, annotation


# ------------------------------------------------------------------------------------------------
# planning


@dataclass
class Plan:
    split: Split
    path: Path  # the old module's file
    module: Module
    home: dict[str, str]  # name -> submodule
    pieces: dict[str, list[Piece]]  # submodule -> its pieces, in the old order
    needs: dict[str, set[str]]  # submodule -> names of siblings it uses at run time
    type_needs: dict[str, set[str]]  # ... only in annotations
    imports: dict[str, list[tuple[ast.stmt, bool, list[str]]]]  # submodule -> kept imports


def plan(tree: Path, split: Split) -> Plan:
    path = tree / (split.old.replace(".", "/") + ".py")
    package = path.with_suffix("")
    problems = split.problems
    if package.exists():
        problems.append(f"{package} exists: {split.old} is split already (refusing to run twice)")
        return None
    if not path.is_file():
        problems.append(f"{path}: not found")
        return None
    module = read_module(path)
    problems += module.problems
    home = {}
    for sub, (_, names) in split.modules.items():
        for name in names:
            if name in home:
                problems.append(f"{split.old}.{name}: placed twice ({home[name]}, {sub})")
            home[name] = sub
    defined = {}
    for piece in module.pieces:
        for name in piece.names:
            defined[name] = piece
    for name in home:
        if name not in defined:
            problems.append(f"{split.old}.{name}: in the plan but not defined by {path} "
                            "(renamed or removed? update SPLITS)")  # fmt: skip
    for name in defined:
        if name not in home:
            problems.append(f"{split.old}.{name}: a top-level name the plan does not place "
                            "(add it to a submodule of SPLITS)")  # fmt: skip
    for name in module.all_names:
        if name not in defined:
            problems.append(f"{split.old}.__all__ names {name}, which it does not define")
    pieces = {sub: [] for sub in split.modules}
    for piece in module.pieces:
        subs = {home.get(n) for n in piece.names}
        if len(subs) != 1 or None in subs:
            if None not in subs:
                problems.append(f"{split.old}: {', '.join(piece.names)} are one statement but "
                                f"placed in {sorted(subs)}")  # fmt: skip
            continue
        pieces[subs.pop()].append(piece)
    import_names = {}
    for statement, guarded in module.imports:
        for name in bound_names(statement):
            import_names[name] = (statement, guarded)
    needs, type_needs, imports = {}, {}, {}
    for sub, own in pieces.items():
        runtime, in_annotations = set(), set()
        for piece in own:
            a, b = used_names(piece.node)
            runtime |= a - b
            in_annotations |= b
        # a name used at run time anywhere in the submodule is a run-time need
        annotation_only = in_annotations - runtime
        loads = runtime | annotation_only
        mine = {n for p in own for n in p.names}
        needs[sub] = {n for n in runtime if n in home and home[n] != sub and n not in mine}
        type_needs[sub] = {n for n in annotation_only if n in home and home[n] != sub
                           and n not in runtime}  # fmt: skip
        kept = []
        for statement, guarded in module.imports:
            names = [n for n in bound_names(statement) if n in loads]
            if names:
                kept.append((statement, guarded, names))  # where it was: at the top or not
        imports[sub] = kept
    # no cycle among the submodules (run-time needs)
    edges = {sub: {home[n] for n in needs[sub]} for sub in pieces}
    cycle = find_cycle(edges)
    if cycle:
        detail = "; ".join(
            f"{a} uses {', '.join(sorted(n for n in needs[a] if home[n] == b))} of {b}"
            for a, b in zip(cycle, cycle[1:], strict=False)
        )
        problems.append(f"{split.old}: the submodules would import each other in a cycle "
                        f"{' -> '.join(cycle)} ({detail}): move a name")  # fmt: skip
    return Plan(split, path, module, home, pieces, needs, type_needs, imports)


def find_cycle(edges: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(v):
        state[v] = 1
        stack.append(v)
        for w in sorted(edges.get(v, ())):
            if state.get(w) == 1:
                return [*stack[stack.index(w) :], w]
            if w not in state:
                found = visit(w)
                if found:
                    return found
        stack.pop()
        state[v] = 2
        return None

    for v in sorted(edges):
        if v not in state:
            found = visit(v)
            if found:
                return found
    return None


# ------------------------------------------------------------------------------------------------
# writing the package


def import_text(statement: ast.stmt, names: list[str]) -> str:
    """``statement`` with only the aliases that bind ``names``."""
    kept = [a for a, n in zip(statement.names, bound_names(statement), strict=True) if n in names]
    clone = type(statement)(**{**{f: getattr(statement, f) for f in statement._fields},
                               "names": kept})  # fmt: skip
    return ast.unparse(clone)


def submodule_text(p: Plan, sub: str) -> str:
    doc, _ = p.split.modules[sub]
    out = [f'"""{doc}"""\n', "\nfrom __future__ import annotations\n\n"]
    guarded = []
    for statement, under_tc, names in p.imports[sub]:
        (guarded if under_tc else out).append(import_text(statement, names) + "\n")
    package = p.split.old
    by_home: dict[str, list[str]] = {}
    for name in sorted(p.needs[sub]):
        by_home.setdefault(p.home[name], []).append(name)
    type_home: dict[str, list[str]] = {}
    for name in sorted(p.type_needs[sub]):  # only in annotations: imported with the run-time
        if p.home[name] in by_home:  # names of its module, else under TYPE_CHECKING (no cycle)
            by_home[p.home[name]].append(name)
        else:
            type_home.setdefault(p.home[name], []).append(name)
    for other, names in sorted(by_home.items()):
        out.append(f"from {package}.{other} import {', '.join(sorted(names))}\n")
    for other, names in sorted(type_home.items()):
        guarded.append(f"from {package}.{other} import {', '.join(names)}\n")
    if guarded:
        if not any("TYPE_CHECKING" in line for line in out):
            out.append("from typing import TYPE_CHECKING\n")
        out.append("\nif TYPE_CHECKING:\n" + "".join("    " + g for g in guarded))
    public = [n for piece in p.pieces[sub] for n in piece.names if not n.startswith("_")]
    out.append("\n__all__ = [" + ", ".join(f'"{n}"' for n in public) + "]\n")
    for piece in p.pieces[sub]:
        out.append("\n\n" + piece.text.rstrip("\n") + "\n")
    return "".join(out)


def facade_text(p: Plan, exported: set[str]) -> str:
    doc = p.module.docstring.rstrip()
    assert doc.endswith('"""'), p.path
    listing = ", ".join(
        f":mod:`~{p.split.old}.{sub}`" for sub in p.split.modules
    )
    intro = p.split.intro or (
        f"One module each: {listing}; every name is importable from ``{p.split.old}`` as well."
    )
    doc = doc[:-3].rstrip() + "\n\n" + wrap(intro) + '\n"""\n'
    out = [doc, "\nfrom __future__ import annotations\n\n"]
    public = [n for piece in p.module.pieces for n in piece.names if not n.startswith("_")]
    listed = set(p.module.all_names) if p.module.all_text is not None else set(public)
    for sub in p.split.modules:
        names = [n for piece in p.pieces[sub] for n in piece.names if n in exported]
        plain = [n for n in names if n in listed]
        aliased = [n for n in names if n not in listed]
        if plain:
            out.append(f"from {p.split.old}.{sub} import {', '.join(plain)}\n")
        for name in aliased:
            out.append(f"from {p.split.old}.{sub} import {name} as {name}\n")
    if p.module.all_text is not None:
        out.append("\n" + p.module.all_text.rstrip("\n") + "\n")
    else:  # the old module's public names, now listed
        out.append("\n__all__ = [" + ", ".join(f'"{n}"' for n in sorted(public)) + "]\n")
    return "".join(out)


def wrap(text: str, width: int = 100) -> str:
    words, lines, line = text.split(), [], ""
    for word in words:
        if line and len(line) + 1 + len(word) > width:
            lines.append(line)
            line = word
        else:
            line = f"{line} {word}" if line else word
    lines.append(line)
    return "\n".join(lines)


# ------------------------------------------------------------------------------------------------
# references in the tree


def files(tree: Path, dirs, suffixes) -> list[Path]:
    out = []
    for d in dirs:
        root = tree / d
        if root.is_dir():
            out += [p for p in sorted(root.rglob("*")) if p.is_file() and p.suffix in suffixes
                    and ".venv" not in p.parts and "__pycache__" not in p.parts]  # fmt: skip
    out += [tree / f for f in TEXT_FILES if (tree / f).is_file()]
    return out


def external_uses(tree: Path, p: Plan) -> set[str]:
    """The names of the old module used outside it: ``OLD.name`` anywhere in text, ``from OLD
    import name``, and ``alias.name`` where ``alias`` is the module in a Python file; public names
    and ``__all__`` always."""
    old = p.split.old
    leaf = old.rsplit(".", 1)[1]
    names = set(p.home)
    used = {n for n in names if not n.startswith("_")} | set(p.module.all_names)
    dotted = re.compile(re.escape(old) + r"\.(\w+)")
    for path in files(tree, (*CODE_DIRS, *TEXT_DIRS), {".py", ".md", ".ipynb", ".yml"}):
        if path == p.path:
            continue
        text = path.read_text(encoding="utf-8", errors="replace")
        if leaf not in text:
            continue
        used |= {m for m in dotted.findall(text) if m in names}
        if path.suffix != ".py":
            continue
        try:
            module_tree = ast.parse(text)
        except SyntaxError:
            continue
        aliases = module_aliases(module_tree, old)
        for node in ast.walk(module_tree):
            if isinstance(node, ast.ImportFrom) and node.module == old:
                used |= {a.name for a in node.names if a.name in names}
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                    and node.value.id in aliases and node.attr in names):  # fmt: skip
                used.add(node.attr)
    # the facade's own docstring runs as a doctest in its namespace
    try:
        for example in doctest.DocTestParser().get_examples(ast.literal_eval(p.module.docstring)):
            for sub in ast.walk(ast.parse(example.source)):
                if isinstance(sub, ast.Name) and sub.id in names:
                    used.add(sub.id)
    except (ValueError, SyntaxError):
        pass
    return used


def module_aliases(tree: ast.Module, old: str) -> set[str]:
    """The names a file binds to the module ``old``."""
    package, leaf = old.rsplit(".", 1)
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name == old and a.asname:
                    out.add(a.asname)
        elif isinstance(node, ast.ImportFrom) and node.module == package:
            for a in node.names:
                if a.name == leaf:
                    out.add(a.asname or leaf)
    return out


def rewrite_imports(text: str, p: Plan) -> str:
    """``from OLD import a, b`` (anywhere in a Python file) -> one statement per new home."""
    old = p.split.old
    try:
        tree = ast.parse(text)
    except SyntaxError:
        return text
    lines = text.splitlines(keepends=True)
    edits = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module == old and node.level == 0:
            groups: dict[str, list[str]] = {}
            for a in node.names:
                if a.name == "*":
                    p.split.problems.append(f"from {old} import * in a file: cannot be rewritten")
                    return text
                sub = p.home.get(a.name)
                target = f"{old}.{sub}" if sub else old
                groups.setdefault(target, []).append(
                    f"{a.name} as {a.asname}" if a.asname else a.name
                )
            indent = re.match(r"\s*", lines[node.lineno - 1]).group(0)
            new = "".join(f"{indent}from {m} import {', '.join(ns)}\n"
                          for m, ns in groups.items())  # fmt: skip
            edits.append((node.lineno, node.end_lineno, new))
    for start, end, new in sorted(edits, reverse=True):
        tail = lines[end - 1]
        comment = ""
        if "#" in tail.split(")")[-1]:
            comment = "  #" + tail.split(")")[-1].split("#", 1)[1].rstrip("\n")
        if comment:
            new = new.rstrip("\n") + comment + "\n"
        lines[start - 1 : end] = [new]
    return "".join(lines)


SETATTR = re.compile(r"""\.setattr\(\s*(?P<target>[A-Za-z_][\w.]*)\s*,\s*(?P<q>["'])(?P<name>\w+)(?P=q)""")


def rewrite_patches(text: str, p: Plan, path: Path) -> str:
    """monkeypatch of a moved name -> its new home (string form)."""
    old = p.split.old
    try:
        tree = ast.parse(text)
    except SyntaxError:
        return text
    aliases = module_aliases(tree, old) | {old}

    def moved(name: str, where: str) -> str | None:
        sub = p.home.get(name)
        if sub is None:
            return None
        users = sorted({s for s, needs in p.needs.items() if name in needs})
        if users:
            p.split.problems.append(
                f"{path}: patches {old}.{name}, which {', '.join(f'{old}.{u}' for u in users)} "
                f"import(s) from {old}.{sub}: the patch would not reach them ({where})"
            )
        return f"{old}.{sub}.{name}"

    def object_form(match: re.Match) -> str:
        if match["target"] not in aliases:
            return match[0]
        new = moved(match["name"], match[0])
        return match[0] if new is None else f'.setattr("{new}"'

    text = SETATTR.sub(object_form, text)

    def string_form(match: re.Match) -> str:
        new = moved(match[2], match[0])
        return match[0] if new is None else f"{match[1]}{new}{match[1]}"

    text = re.sub(r"""(["'])""" + re.escape(old) + r"""\.(\w+)\1""", string_form, text) \
        if "setattr" in text or "patch(" in text else text  # fmt: skip
    return text


def rewrite_text(text: str, p: Plan) -> str:
    """Cross-references ``][OLD.name]`` -> ``][OLD.home.name]`` and the file path."""
    old = p.split.old

    def ref(match: re.Match) -> str:
        sub = p.home.get(match[1])
        return match[0] if sub is None else f"][{old}.{sub}.{match[1]}{match[2]}]"

    text = re.sub(r"\]\[" + re.escape(old) + r"\.(\w+)((?:\.\w+)*)\]", ref, text)
    file = old.replace(".", "/")
    return re.sub(re.escape(file) + r"\.py\b", file + "/", text)


def rewrite_api_page(text: str, p: Plan) -> str:
    old = p.split.old
    entry = re.compile(r"^::: " + re.escape(old) + r"[ \t]*\n", re.MULTILINE)
    if not entry.search(text):
        p.split.problems.append(f"{p.split.api_page}: no '::: {old}' line")
        return text
    block = f"::: {old}\n    options:\n      members: false\n\n" + "".join(
        f"::: {old}.{sub}\n\n" for sub in p.split.modules
    )
    return entry.sub(block.rstrip("\n") + "\n", text, count=1)


def rewrite_startup(text: str, p: Plan) -> str:
    """A startup module's submodules are startup modules (its function-level imports moved)."""
    match = re.search(r"^STARTUP_MODULES = \((?P<items>.*?)\)(?P<tail>.*)$", text,
                      re.MULTILINE | re.DOTALL)  # fmt: skip
    if match is None:
        p.split.problems.append("dynnet/devtools/imports.py: no STARTUP_MODULES tuple")
        return text
    end = text.index(")", match.start()) + 1
    items = list(ast.literal_eval("(" + text[match.start("items") : end - 1] + ")"))
    if p.split.old not in items:
        return text
    at = items.index(p.split.old) + 1
    items[at:at] = [f"{p.split.old}.{sub}" for sub in p.split.modules]
    body = wrap_items([f'"{item}"' for item in items], "    ")
    return text[: match.start()] + "STARTUP_MODULES = (\n" + body + "\n)" + text[end:]


def wrap_items(items: list[str], indent: str, width: int = 100) -> str:
    """``items`` joined by ``, `` with a trailing comma, in lines of at most ``width``."""
    lines, line = [], indent
    for item in items:
        piece = item + ","
        if line.strip() and len(line) + 1 + len(piece) > width:
            lines.append(line)
            line = indent + piece
        else:
            line = f"{line} {piece}" if line.strip() else indent + piece
    lines.append(line)
    return "\n".join(lines)


def layout_table(p: Plan, exported: set[str]) -> str:
    rows = []
    for sub in p.split.modules:
        names = [n for piece in p.pieces[sub] for n in piece.names if n in exported]
        if names:
            rows.append(f'    "{p.split.old}.{sub}": [\n'
                        + wrap_items([f'"{n}"' for n in names], "        ") + "\n    ],\n")
    return (f"#: The same for ``{p.split.old}`` (split by devtools/relayout2/split.py).\n"
            f"{p.split.layout_table} = {{\n" + "".join(rows) + "}  # fmt: skip\n")  # fmt: skip


def rewrite_layout_test(text: str, plans: list[Plan], exported: dict[str, set[str]]) -> str:
    anchor = "\n#: A module moved into a subpackage"
    if anchor not in text:
        plans[0].split.problems.append("tests/test_layout.py: no '#: A module moved into a "
                                       "subpackage' comment to put the tables before")  # fmt: skip
        return text
    tables = "".join(layout_table(p, exported[p.split.old]) + "\n" for p in plans)
    text = text.replace(anchor, "\n" + tables.rstrip("\n") + "\n" + anchor, 1)
    parametrize = '("dynnet.collision.geometry", GEOMETRY)'
    if parametrize not in text:
        plans[0].split.problems.append(f"tests/test_layout.py: no {parametrize} to extend")
        return text
    more = "".join(f', ("{p.split.old}", {p.split.layout_table})' for p in plans)
    return text.replace(parametrize, parametrize + more, 1)


# ------------------------------------------------------------------------------------------------
# main


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("tree", type=Path, help="the dynnet checkout to split")
    parser.add_argument("--dry-run", action="store_true", help="check and print, write nothing")
    parser.add_argument("--also", type=Path, nargs="*", default=[],
                        help="more text files whose references to rewrite (/work/shared/DESIGN.md)")  # fmt: skip
    args = parser.parse_args(argv)
    tree = args.tree.resolve()
    if not (tree / "dynnet" / "__init__.py").is_file():
        sys.exit(f"{tree}: no dynnet/__init__.py (not a dynnet checkout)")

    plans = [plan(tree, split) for split in SPLITS]
    problems = [x for split in SPLITS for x in split.problems]
    if problems:
        print("split.py: nothing written; fix these first:", file=sys.stderr)
        for x in problems:
            print(f"  {x}", file=sys.stderr)
        return 2

    exported = {p.split.old: external_uses(tree, p) for p in plans}
    for p in plans:
        print(f"split  {p.split.old} ({len(p.module.pieces)} definitions):")
        for sub, own in p.pieces.items():
            names = [n for piece in own for n in piece.names]
            print(f"         .{sub}: {len(names)} names")
        print(f"       the facade re-exports {len(exported[p.split.old])} names")

    # every rewrite computed in memory first: a problem found there also writes nothing
    writes: dict[Path, str] = {}

    def current(path: Path) -> str:
        return writes[path] if path in writes else path.read_text(encoding="utf-8")

    for p in plans:
        package = p.path.with_suffix("")
        for sub in p.split.modules:
            writes[package / f"{sub}.py"] = submodule_text(p, sub)
        writes[package / "__init__.py"] = facade_text(p, exported[p.split.old])
    new_files = set(writes)
    olds = {p.path for p in plans}
    for path in files(tree, CODE_DIRS, {".py"}):
        if path in olds:
            continue
        text = current(path)
        new = text
        for p in plans:
            new = rewrite_imports(new, p)
            new = rewrite_patches(new, p, path)
            new = rewrite_text(new, p)
        if new != text:
            writes[path] = new
    also = [path.resolve() for path in args.also]
    for path in files(tree, (*CODE_DIRS, *TEXT_DIRS), {".md", ".ipynb", ".yml"}) + also:
        text = current(path)
        new = text
        for p in plans:
            new = rewrite_text(new, p)
            if p.split.api_page and path == tree / p.split.api_page:
                new = rewrite_api_page(new, p)
        if new != text:
            writes[path] = new
    for path in list(new_files):  # the moved docstrings' cross-references
        new = writes[path]
        for p in plans:
            new = rewrite_text(new, p)
        writes[path] = new
    devtools = tree / "dynnet" / "devtools" / "imports.py"
    if devtools.is_file():
        text = current(devtools)
        new = text
        for p in plans:
            new = rewrite_startup(new, p)
        writes[devtools] = new
    layout = tree / "tests" / "test_layout.py"
    if layout.is_file():
        writes[layout] = rewrite_layout_test(current(layout), plans, exported)
    for name, old, new in EDITS:
        path = tree / name
        if not path.is_file() or old not in current(path):
            SPLITS[0].problems.append(f"{name}: the text of an edit is not there: {old[:70]!r}")
            continue
        writes[path] = current(path).replace(old, new, 1)
    problems = [x for split in SPLITS for x in split.problems]
    if problems:
        print("split.py: nothing written; fix these first:", file=sys.stderr)
        for x in problems:
            print(f"  {x}", file=sys.stderr)
        return 2
    changed = {path: text for path, text in writes.items()
               if path in new_files or text != path.read_text(encoding="utf-8")}  # fmt: skip
    for path in sorted(changed):
        kind = "new " if path in new_files else "edit"
        print(f"{kind}   {path.relative_to(tree) if path.is_relative_to(tree) else path}")
    if args.dry_run:
        print("dry run: nothing written")
        return 0

    for p in plans:
        p.path.with_suffix("").mkdir()
    for path, text in changed.items():
        path.write_text(text, encoding="utf-8")
    for p in plans:
        p.path.unlink()

    touched = [str(path) for path in changed if path.suffix == ".py"]
    ruff = [sys.executable, "-m", "ruff"]
    subprocess.run([*ruff, "check", "--fix", "--select", "I,F401", "-q", *touched], cwd=tree, check=False)
    subprocess.run([*ruff, "format", "-q", *touched], cwd=tree, check=False)
    where = [d for d in CODE_DIRS if (tree / d).is_dir()]
    left = subprocess.run([*ruff, "check", "-q", *where], cwd=tree, capture_output=True,
                          text=True)  # fmt: skip
    if (tree / ".git").exists():
        subprocess.run(["git", "add", "-A", "--", *where, *TEXT_DIRS], cwd=tree, check=True)
        print("staged (git add -A), not committed")
    print("ruff: " + ("clean" if left.returncode == 0 else "left to fix:\n" + left.stdout))
    return 0 if left.returncode == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
