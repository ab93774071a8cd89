"""The ``dynnet`` command (also ``python -m dynnet``).

::

    dynnet run SCENARIO --out DIR [--engine auto|direct|vectorized|object] [--mode MODE]
                                  [--max-rounds N]
                                  [--alpha A] [--repair] [--quiet] [--debug] [--checkpoint-every N]
                                  [--require-converged] [--compare-modes]
    dynnet run --resume DIR [--repair]
    dynnet scenario list
    dynnet scenario show NAME
    dynnet plot DIR [--out FIGDIR] [--node I] [--depth D] [--animate]
    dynnet study FILE --out DIR [--workers N] [--scheduler ADDRESS]
    dynnet study list | show NAME
    dynnet view DIR [--out FILE.html] [--hide OBJECT] [--colour C] [--round N] [--node ID]
                    [--network]
    dynnet inspect DIR [--node I [--round R] [--csv FILE | --json FILE]] [--format markdown]
    dynnet export DIR --format graphml|gexf|ply|obj|glb|csv|vtu|vtk-graph [--out PATH]

``SCENARIO`` is a built-in name (``dynnet scenario list``) or a TOML file
(docs/scenario-format.md); ``DIR`` receives the results (docs/results-format.md). Exit status: 0
when the run finished (converged or not: the report says which), 2 on bad input, with one line
``dynnet: error: ...`` on stderr (``--debug`` shows the traceback), 1 on an internal error, 3 when
``--require-converged`` is given and the run did not converge (``converged`` means certified:
an ``uncertified``, ``stalled``, ``max_rounds`` or ``diverged`` run exits 3), 130 / 143 on
SIGINT / SIGTERM after writing a checkpoint that ``--resume DIR`` continues
(docs/interruption.md).

Until a command runs, this module imports only what the parser needs (the engine names, the
export formats and the checkpoint's constants, none of which imports numpy), so ``dynnet --help``
and an error in the arguments answer at once.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import gc
import importlib.util
import math
import sys
import traceback
from collections.abc import Sequence
from pathlib import Path

from dynnet.files.checkpoint import DEFAULT_SECONDS, Interrupted

EXIT_OK, EXIT_INTERNAL, EXIT_INPUT, EXIT_NOT_CONVERGED = 0, 1, 2, 3
PROG = "dynnet"


class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (``dynnet: error: ...``) raised, not printed."""

    def error(self, message: str):  # noqa: D102 - argparse API
        raise _UsageError(f"{message} (see '{self.prog} --help')")


def _run_accepts(name: str) -> bool:
    import inspect

    from dynnet.solve.runner import run

    return name in inspect.signature(run).parameters


def _engine_names() -> list[str]:
    from dynnet.solve.engines import ENGINE_NAMES

    return list(ENGINE_NAMES)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog=PROG,
        description="Dynamic networks for the deformation of penetrating 3D objects "
        "(E. Arbabi): run a scenario, write deformed meshes, figures and a report.",
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    from dynnet import __version__

    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    commands.required = True

    run = commands.add_parser("run", help="run a scenario and write its results")
    run.add_argument(
        "scenario",
        metavar="SCENARIO",
        nargs="?",
        help="a built-in name or a .toml file (with --resume: the checkpoint's)",
    )
    run.add_argument("--out", metavar="DIR", help="results directory (required without --resume)")
    run.add_argument("--engine", choices=_engine_names(),
                     help="default: the scenario's, else auto (the direct solver or the "
                     "vectorized rounds, by mode and size; the summary line says which "
                     "ran)")  # fmt: skip
    run.add_argument("--mode", help="the formulation (run()'s mode); 'paper' is the literal one")
    run.add_argument("--max-rounds", type=int, metavar="N", help="limit on the rounds")
    run.add_argument("--alpha", type=float, metavar="A", help="constant step size")
    run.add_argument("--quiet", action="store_true",
                     help="no progress display and no summary line")  # fmt: skip
    run.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    run.add_argument("--repair", action="store_true",
                     help="repair damaged mesh files (merge duplicate vertices, drop degenerate "
                     "faces, fix winding and normals, fill holes) and print what "
                     "changed")  # fmt: skip
    run.add_argument("--trace", metavar="all|none|I,J,...",
                     help="record these nodes' state every round into trace.npz (default: all; "
                     "thinned above 20,000 nodes or 256 MB)")  # fmt: skip
    run.add_argument("--trace-every", type=int, metavar="K", help="record every K-th round")
    run.add_argument("--checkpoint-every", type=int, metavar="N",
                     help="write DIR/checkpoint.npz every N rounds (0: only when interrupted; "
                     f"default: every {DEFAULT_SECONDS:g} s of solving)")  # fmt: skip
    run.add_argument(
        "--resume", metavar="DIR", help="continue the interrupted run whose checkpoint is in DIR"
    )
    run.add_argument(
        "--require-converged",
        action="store_true",
        help=f"exit with status {EXIT_NOT_CONVERGED} unless the run converged",
    )
    run.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                     help="show tracebacks on errors")  # fmt: skip
    run.add_argument("--compare-modes", action="store_true",
                     help="run the literal mode 'paper' and the mode 'converging' (rounds: "
                     "--engine vectorized unless given) into DIR/paper and DIR/converging and "
                     "draw them side by side into DIR/compare-modes.png")  # fmt: skip

    inspect_ = commands.add_parser("inspect", help="a run at a glance (objects and their node "
                                   "ids, contact, most loaded and deepest nodes), one node's "
                                   "traced state, or one round explained (the paper's "
                                   "equations with numbers)")  # fmt: skip
    inspect_.add_argument("directory", metavar="DIR", help="a results directory (dynnet run)")
    inspect_.add_argument("--node", type=int, metavar="I",
                          help="the node id (without: the run's summary)")  # fmt: skip
    inspect_.add_argument("--round", type=int, metavar="R",
                          help="explain round R of the node (replays the run to R)")  # fmt: skip
    inspect_.add_argument("--format", choices=("text", "markdown"), default="text",
                          help="markdown: the same tables as Markdown, for a handout")  # fmt: skip
    written = inspect_.add_mutually_exclusive_group()
    written.add_argument("--csv", metavar="FILE", help="also write it as CSV")
    written.add_argument("--json", metavar="FILE", help="also write it as JSON")

    from dynnet.files.export import FORMATS

    export = commands.add_parser("export", help="export a results directory (graph, meshes, "
                                 "trace)")  # fmt: skip
    export.add_argument("directory", metavar="DIR", help="a results directory (dynnet run)")
    export.add_argument("--format", required=True, choices=FORMATS)
    export.add_argument("--out", metavar="PATH", help="the file (graphml, gexf, csv, vtk-graph) or "
                        "directory (ply, obj, glb, vtu); default: inside DIR")  # fmt: skip
    for command in (inspect_, export):
        command.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                             help="show tracebacks on errors")  # fmt: skip

    scenario = commands.add_parser("scenario", help="list or show the built-in scenarios")
    actions = scenario.add_subparsers(dest="action", metavar="ACTION", parser_class=_Parser)
    actions.required = True
    actions.add_parser("list", help="the built-in scenarios, one per line")
    show = actions.add_parser("show", help="print a scenario's TOML (copy it, edit it, run it)")
    show.add_argument("name", metavar="NAME", help="a built-in name or a .toml file")

    plot = commands.add_parser("plot", help="all the figures of a saved run (docs/plotting.md), or "
                           "of a study directory its outcomes (docs/studies.md)")  # fmt: skip
    plot.add_argument("directory", metavar="DIR", help="a results directory")
    plot.add_argument("--out", metavar="FIGDIR", help="where to write (default DIR)")
    plot.add_argument("--node", type=int, metavar="I", help="the node whose neighbourhood to "
                      "draw (default: the contact vertex with the largest force)")  # fmt: skip
    plot.add_argument("--depth", type=int, default=1, metavar="D",
                      help="neighbourhood depth in edges (default 1)")  # fmt: skip
    plot.add_argument("--animate", action="store_true",
                      help="also rounds.gif from DIR/trace.npz")  # fmt: skip

    view = commands.add_parser("view", help="one self-contained HTML viewer of a saved run")
    view.add_argument("directory", metavar="DIR", help="a results directory")
    view.add_argument("--out", metavar="FILE.html", help="default DIR/view.html")
    # the page's starting view (URL parameters hide=, colour=, round=, node=, network= override)
    view.add_argument("--hide", action="append", metavar="OBJECT",
                      help="start with this object hidden (repeatable)")  # fmt: skip
    view.add_argument("--colour", choices=("object", "displacement", "depth"),
                      help="start coloured by this (default object)")  # fmt: skip
    view.add_argument("--round", metavar="N", help="start at round N (or before, after)")
    view.add_argument("--node", type=int, metavar="ID", help="start with vertex ID selected")
    view.add_argument("--network", action="store_true",
                      help="start with the network's nodes and edges shown")  # fmt: skip

    from dynnet.study.command import add_parser as add_study_parser

    add_study_parser(commands)
    return parser


class _Progress:
    """One self-overwriting line on stderr (:class:`dynnet.progress.TerminalProgress`): round,
    max penetration, max force."""

    def __init__(self, stream, max_rounds: int | None):
        from dynnet.progress import TerminalProgress

        self.line = TerminalProgress(stream, "", active=True)
        self.max_rounds = max_rounds

    def __call__(self, record) -> None:
        limit = f"/{self.max_rounds}" if self.max_rounds is not None else ""
        self.line.show(
            f"round {record.round}{limit}  max penetration {record.max_penetration:.4g}  "
            f"max force {record.max_force:.4g}"
        )

    def close(self) -> None:
        self.line.close()


def _overrides(args) -> dict:
    overrides = {"engine": args.engine, "max_rounds": args.max_rounds, "alpha": args.alpha}
    if args.max_rounds is not None and args.max_rounds < 0:
        raise _UsageError(f"--max-rounds {args.max_rounds}: must be >= 0")
    if args.alpha is not None and not (math.isfinite(args.alpha) and args.alpha > 0):
        raise _UsageError(f"--alpha {args.alpha}: must be finite and > 0")
    if args.mode is not None:
        if _run_accepts("mode"):
            _check_mode(args.mode)
            overrides["mode"] = args.mode
        elif args.mode != "paper":
            raise _UsageError(
                f"--mode {args.mode!r}: this version of dynnet.run() has no modes; only the "
                "literal 'paper' formulation is available"
            )
    return overrides


def _check_mode(mode: str) -> None:
    try:
        from dynnet.solve.modes import MODES
    except ImportError:  # run() validates it
        return
    if mode not in MODES:
        import difflib

        close = difflib.get_close_matches(mode, MODES, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise _UsageError(f"--mode {mode!r}: unknown mode{hint} (modes: {', '.join(MODES)})")


def _resume_target(args):
    """``(results directory, whether to resume from its checkpoint)`` from ``--out`` and
    ``--resume``."""
    if args.resume is None:
        if args.scenario is None or args.out is None:
            raise _UsageError("run needs a SCENARIO and --out DIR (or --resume DIR)")
        return Path(args.out), False
    if args.out is not None and Path(args.out).resolve() != Path(args.resume).resolve():
        raise _UsageError(
            f"--out {args.out!r} with --resume {args.resume!r}: a resumed run "
            "writes its results where its checkpoint is; leave out --out"
        )
    return Path(args.resume), True


def _compare_modes(args, stdout, stderr) -> int:
    """``run --compare-modes``: the scenario in each of COMPARED_MODES, into DIR/MODE, then
    the comparison figure (drawn with ``--no-figures`` too: it is what was asked for)."""
    from dynnet.drawing.compare import COMPARED_MODES, write_comparison
    from dynnet.files.results import check_out_dir, read_results

    if args.mode is not None or args.resume is not None:
        raise _UsageError("--compare-modes runs the modes " + " and ".join(COMPARED_MODES)
                          + " itself: leave out --mode and --resume")  # fmt: skip
    if args.scenario is None or args.out is None:
        raise _UsageError("run --compare-modes needs a SCENARIO and --out DIR")
    if importlib.util.find_spec("matplotlib") is None:
        raise _UsageError("--compare-modes draws a figure: it needs matplotlib")
    out = Path(args.out)
    for mode in COMPARED_MODES:  # before either run: nothing is half done on bad input
        check_out_dir(out / mode)
    codes = []
    for mode in COMPARED_MODES:
        if not args.quiet:
            print(f"mode {mode}:", file=stdout)
        one = argparse.Namespace(**{**vars(args), "compare_modes": False, "mode": mode,
                                    "out": str(out / mode),
                                    "engine": args.engine or "vectorized"})  # fmt: skip
        codes.append(_command_run(one, stdout, stderr))
    results = {mode: read_results(out / mode) for mode in COMPARED_MODES}
    path = write_comparison(out, results)
    if not args.quiet:
        print(f"the modes side by side -> {path}", file=stdout)
    return max(codes)


def _command_run(args, stdout, stderr) -> int:
    """``run``: the scenario into its results directory (:func:`dynnet.run_scenario.run_scenario`),
    then the one line of what it did."""
    if getattr(args, "compare_modes", False):
        return _compare_modes(args, stdout, stderr)
    from dynnet.run_scenario import run_scenario

    overrides = _overrides(args)
    out, resume = _resume_target(args)
    progress = None
    if not args.quiet and _progress_wanted(stderr):
        progress = functools.partial(_Progress, stderr)
    run = run_scenario(
        args.scenario, out, resume=resume, repair=args.repair, overrides=overrides,
        figures=not args.no_figures, trace=args.trace, trace_every=args.trace_every,
        checkpoint_every=args.checkpoint_every, progress=progress,
        on_network=None if args.quiet else functools.partial(_print_repairs, stdout),
    )  # fmt: skip
    result, choice = run.result, run.choice
    if not args.quiet:
        engine = result.engine if choice is None else f"{result.engine}, auto: {choice.reason}"
        unit = "outer iterations" if run.direct else "rounds"
        print(
            f"{result.status}: {result.rounds} {unit} ({engine}) in {run.wall_time_s:.2f} s, "
            f"max penetration {result.max_penetration:.4g}, "
            f"max residual force {result.max_residual_force:.4g} -> {run.out}",
            file=stdout,
        )
        if result.certificate is not None:
            print(result.certificate.summary(), file=stdout)
        for message in result.warnings:
            print(f"{PROG}: warning: {message}", file=stderr)
    if args.require_converged and not result.converged:
        print(f"{PROG}: not converged ({result.status}) and --require-converged: exit status "
              f"{EXIT_NOT_CONVERGED}", file=stderr)  # fmt: skip
        return EXIT_NOT_CONVERGED
    return EXIT_OK


def _print_repairs(stdout, scenario) -> None:
    for name, changes in scenario.mesh_repairs().items():
        done = ", ".join(f"{what.replace('_', ' ')}: {n}" for what, n in changes.items())
        print(f"repaired the mesh of {name}: {done or 'nothing to repair'}", file=stdout)


def _progress_wanted(stream) -> bool:
    """Progress on ``stream`` only on a terminal and not in CI (:mod:`dynnet.progress`)."""
    from dynnet.progress import wanted

    return wanted(stream)


def _command_plot(args, stdout, stderr) -> int:
    from dynnet.drawing import plot_run
    from dynnet.progress import TerminalProgress

    if args.depth < 0:
        raise _UsageError(f"--depth {args.depth}: must be >= 0")
    from dynnet.study import is_study_directory, plot_study

    if is_study_directory(args.directory):  # a study's: its outcomes against its parameters
        if args.node is not None or args.animate:
            raise _UsageError(f"{args.directory}: a study directory; --node and --animate are "
                              "for a run's (plot one of its cases/*/)")  # fmt: skip
        with TerminalProgress(stderr, "dynnet plot").ticking("drawing the study's figures"):
            written = plot_study(args.directory, args.out)
    elif args.animate:  # the frames of rounds.gif, counted
        _require_trace(Path(args.directory))
        bar = TerminalProgress(stderr, "dynnet plot: rounds.gif frame")
        written = plot_run(args.directory, args.out, node=args.node, depth=args.depth,
                           animate=True, progress=bar)  # fmt: skip
        bar.close()
    else:
        with TerminalProgress(stderr, "dynnet plot").ticking("drawing the figures"):
            written = plot_run(args.directory, args.out, node=args.node, depth=args.depth)
    for path in written.values():
        print(path, file=stdout)
    return EXIT_OK


def _require_trace(directory: Path) -> None:
    """The missing-trace error of :meth:`dynnet.files.trace.Trace.load` before anything is drawn or
    written (a time series needs the trace; nothing is left half-done)."""
    from dynnet.files.results import TRACE_FILE

    if not (directory / TRACE_FILE).is_file():
        from dynnet.files.trace import Trace

        Trace.load(directory / TRACE_FILE)  # raises its one-line InputError


def _command_view(args, stdout, stderr) -> int:
    from dynnet.progress import TerminalProgress
    from dynnet.viewer import write_viewer

    chosen = {"hide": args.hide, "colour": args.colour, "round": args.round, "node": args.node,
              "network": args.network or None}  # fmt: skip
    view = {key: value for key, value in chosen.items() if value is not None}
    with TerminalProgress(stderr, "dynnet view").ticking("building the page"):
        page = write_viewer(args.directory, args.out, view=view)
    print(page, file=stdout)
    return EXIT_OK


def _show(shown, stdout, format: str = "text") -> None:
    """Print an inspectable object: as Markdown when asked, a rich table on a terminal when rich
    is installed, else plain text."""
    if format == "markdown":
        stdout.write(f"{shown.to_markdown()}\n")
    elif stdout.isatty() and importlib.util.find_spec("rich") is not None:
        from rich.console import Console

        Console(file=stdout).print(shown)
    else:
        stdout.write(f"{shown}\n")


def _command_inspect(args, stdout) -> int:
    from dynnet.explain import explain
    from dynnet.files.results import read_results
    from dynnet.files.summary import check_node, summarize

    results = read_results(args.directory)
    if args.node is None:
        if args.round is not None or args.csv or args.json:
            raise _UsageError("--round, --csv and --json need --node I (dynnet inspect DIR "
                              "alone prints the run's summary)")  # fmt: skip
        _show(summarize(results), stdout, args.format)
        return EXIT_OK
    check_node(results.arrays, args.node)
    if args.round is None:
        trace = results.trace
        _show(trace.node(args.node), stdout, args.format)
        shown = trace.subset([args.node])
    else:
        shown = explain(args.directory, args.node, round=args.round)
        _show(shown, stdout, args.format)
    if args.csv:
        print(f"wrote {shown.to_csv(args.csv)}", file=stdout)
    if args.json:
        print(f"wrote {shown.to_json(args.json)}", file=stdout)
    return EXIT_OK


def _command_export(args, stdout, stderr) -> int:
    from dynnet.files.export import export
    from dynnet.progress import TerminalProgress

    bar = TerminalProgress(stderr, "dynnet export")
    with bar.ticking(f"writing {args.format}") if args.format == "csv" else _nothing():
        written = export(args.directory, args.format, args.out, progress=bar)
    bar.close()
    for path in written:
        print(f"wrote {path}", file=stdout)
    if args.format == "vtu" and not any(path.suffix == ".pvd" for path in written):
        from dynnet.files.vtk_export import series_trace

        _, why = series_trace(args.directory)
        print(f"{PROG}: note: {why}", file=stderr)
    return EXIT_OK


def _nothing():
    return contextlib.nullcontext()


def _command_scenario(args, stdout) -> int:
    from dynnet.scenarios import builtin_scenarios, builtin_source, load_scenario

    if args.action == "list":
        known = builtin_scenarios()
        width = max((len(n) for n in known), default=0)
        for name, description in known.items():
            print(f"{name.ljust(width)}  {description}", file=stdout)
        return EXIT_OK
    name = args.name
    if name in builtin_scenarios():
        text = builtin_source(name)
    else:
        text = load_scenario(name).source  # a path: validated, printed as given
    stdout.write(text if text.endswith("\n") else text + "\n")
    return EXIT_OK


def main(argv: Sequence[str] | None = None, *, stdout=None, stderr=None) -> int:
    """Run the command line with ``argv`` (default ``sys.argv[1:]``); returns the exit code."""
    stdout = sys.stdout if stdout is None else stdout
    stderr = sys.stderr if stderr is None else stderr
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    try:
        args = build_parser().parse_args(argv)
        debug = args.debug
        if args.command == "run":
            with _fewer_collections():
                return _command_run(args, stdout, stderr)
        if args.command == "plot":
            return _command_plot(args, stdout, stderr)
        if args.command == "view":
            return _command_view(args, stdout, stderr)
        if args.command == "inspect":
            return _command_inspect(args, stdout)
        if args.command == "export":
            return _command_export(args, stdout, stderr)
        if args.command == "study":
            from dynnet.study.command import command as study_command

            return study_command(args, stdout, stderr)
        return _command_scenario(args, stdout)
    except _UsageError as error:
        if debug:
            traceback.print_exc(file=stderr)
        print(f"{PROG}: error: {_one_line(str(error) or type(error).__name__)}", file=stderr)
        return EXIT_INPUT
    except (Interrupted, KeyboardInterrupt, Exception) as error:  # noqa: BLE001 - the last line
        from dynnet.run_scenario import failure  # of defence, reported on one line

        if debug and not isinstance(error, (Interrupted, KeyboardInterrupt)):
            traceback.print_exc(file=stderr)
        status, line = failure(error, debug=debug)
        print(f"{PROG}: {line}", file=stderr)
        return status


@contextlib.contextmanager
def _fewer_collections():
    """The cyclic garbage collector's first threshold at 200,000 allocations (700 by default)
    for a run, as mypy's command sets it: the run imports numpy, scipy and trimesh (the figure
    processes matplotlib), whose ~100,000 long-lived objects the default collections visited
    again and again (0.1-0.15 s of the paper run's 1.5 s of CPU, benchmarks/README.md); cycles
    are still collected, less often. Put back afterwards (``main`` may run in a caller's
    process)."""
    thresholds = gc.get_threshold()
    gc.set_threshold(200_000, 30, 30)
    try:
        yield
    finally:
        gc.set_threshold(*thresholds)


def _one_line(message: str) -> str:
    return " ".join(message.split())


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())


__all__ = ["build_parser", "main"]
