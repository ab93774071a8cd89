"""The ``dynnet`` command (also ``python -m dynnet``).

::

    dynnet run SCENARIO --out DIR [--engine object|vectorized] [--mode MODE] [--max-rounds N]
                                  [--alpha A] [--quiet] [--debug]
    dynnet scenario list
    dynnet scenario show NAME
    dynnet inspect DIR --node I [--round R] [--csv FILE | --json FILE]
    dynnet export DIR --format graphml|gexf|ply|obj|glb|csv [--out PATH]

``SCENARIO`` is a built-in name (``dynnet scenario list``) or a TOML file
(docs/scenario-format.md); ``DIR`` receives the results (docs/results-format.md). Exit status: 0
when the run finished (converged or not: the report says which), 2 on bad input, with one line
``dynnet: error: ...`` on stderr (``--debug`` shows the traceback), 1 on an internal error.
"""

from __future__ import annotations

import argparse
import importlib.util
import inspect
import math
import sys
import time
import traceback
from collections.abc import Sequence

from dynnet.errors import DynnetError

EXIT_OK, EXIT_INTERNAL, EXIT_INPUT = 0, 1, 2
PROG = "dynnet"


class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (``dynnet: error: ...``) raised, not printed."""

    def error(self, message: str):  # noqa: D102 - argparse API
        raise _UsageError(f"{message} (see '{self.prog} --help')")


def _run_accepts(name: str) -> bool:
    from dynnet.scheduler import run

    return name in inspect.signature(run).parameters


def _engine_names() -> list[str]:
    from dynnet.scheduler import _engine_classes

    return sorted(_engine_classes())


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
    run.add_argument("scenario", metavar="SCENARIO", help="a built-in name or a .toml file")
    run.add_argument("--out", required=True, metavar="DIR", help="results directory")
    run.add_argument("--engine", choices=_engine_names(),
                     help="default: the scenario's, else vectorized when available")  # fmt: skip
    run.add_argument("--mode", help="the formulation (run()'s mode); 'paper' is the literal one")
    run.add_argument("--max-rounds", type=int, metavar="N", help="limit on the rounds")
    run.add_argument("--alpha", type=float, metavar="A", help="constant step size")
    run.add_argument("--quiet", action="store_true",
                     help="no progress display and no summary line")  # fmt: skip
    run.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    run.add_argument("--trace", default="all", metavar="all|none|I,J,...",
                     help="record these nodes' state every round into trace.npz (default: all; "
                     "thinned above 20,000 nodes)")  # fmt: skip
    run.add_argument("--trace-every", type=int, metavar="K", help="record every K-th round")
    run.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                     help="show tracebacks on errors")  # fmt: skip

    inspect_ = commands.add_parser("inspect", help="one node's traced state, or one round "
                                   "explained (the paper's equations with numbers)")  # fmt: skip
    inspect_.add_argument("directory", metavar="DIR", help="a results directory (dynnet run)")
    inspect_.add_argument("--node", type=int, required=True, metavar="I", help="the node id")
    inspect_.add_argument("--round", type=int, metavar="R",
                          help="explain round R of the node (replays the run to R)")  # fmt: skip
    written = inspect_.add_mutually_exclusive_group()
    written.add_argument("--csv", metavar="FILE", help="also write it as CSV")
    written.add_argument("--json", metavar="FILE", help="also write it as JSON")

    from dynnet.export import FORMATS

    export = commands.add_parser("export", help="export a results directory (graph, meshes, "
                                 "trace)")  # fmt: skip
    export.add_argument("directory", metavar="DIR", help="a results directory (dynnet run)")
    export.add_argument("--format", required=True, choices=FORMATS)
    export.add_argument("--out", metavar="PATH", help="the file (graphml, gexf, csv) or directory "
                        "(ply, obj, glb); default: inside DIR")  # fmt: skip
    for command in (inspect_, export):
        command.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                             help="show tracebacks on errors")  # fmt: skip

    scenario = commands.add_parser("scenario", help="list or show the built-in scenarios")
    actions = scenario.add_subparsers(dest="action", metavar="ACTION", parser_class=_Parser)
    actions.required = True
    actions.add_parser("list", help="the built-in scenarios, one per line")
    show = actions.add_parser("show", help="print a scenario's TOML (copy it, edit it, run it)")
    show.add_argument("name", metavar="NAME", help="a built-in name or a .toml file")
    return parser


class _Progress:
    """One self-overwriting line on stderr: round, max penetration, max force."""

    def __init__(self, stream, max_rounds: int | None):
        self.stream = stream
        self.max_rounds = max_rounds
        self.start = time.perf_counter()
        self.last = 0.0
        self.width = 0

    def __call__(self, record) -> None:
        now = time.perf_counter()
        if now - self.last < 0.1:
            return
        self.last = now
        limit = f"/{self.max_rounds}" if self.max_rounds is not None else ""
        line = (
            f"round {record.round}{limit}  max penetration {record.max_penetration:.4g}  "
            f"max force {record.max_force:.4g}  {now - self.start:.1f} s"
        )
        self.width = max(self.width, len(line))
        self.stream.write("\r" + line.ljust(self.width))
        self.stream.flush()

    def close(self) -> None:
        if self.width:
            self.stream.write("\r" + " " * self.width + "\r")
            self.stream.flush()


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
        from dynnet.modes import MODES
    except ImportError:  # run() validates it
        return
    if mode not in MODES:
        import difflib

        close = difflib.get_close_matches(mode, MODES, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise _UsageError(f"--mode {mode!r}: unknown mode{hint} (modes: {', '.join(MODES)})")


def _command_run(args, stdout, stderr) -> int:
    from dynnet.results import write_results
    from dynnet.scenarios import load_scenario

    overrides = _overrides(args)
    if not args.no_figures and importlib.util.find_spec("matplotlib") is None:
        raise _UsageError("the figures need matplotlib (pip install matplotlib), or pass "
                          "--no-figures")  # fmt: skip
    scenario = load_scenario(args.scenario)
    settings = scenario.run_settings(**overrides)  # validates before the slow part
    start = time.perf_counter()
    network = scenario.network()
    setup = time.perf_counter() - start
    trace = _trace(args, network, settings)
    progress = None
    if not args.quiet and stderr.isatty():
        progress = _Progress(stderr, settings.get("max_rounds"))
    start = time.perf_counter()
    try:
        result = scenario.run(callback=progress, network=network, trace=trace, **overrides)
    finally:
        if progress is not None:
            progress.close()
    wall = time.perf_counter() - start
    out = write_results(result, scenario, args.out, wall, setup_time_s=setup,
                        figures=not args.no_figures)  # fmt: skip
    if not args.quiet:
        print(
            f"{result.status}: {result.rounds} rounds in {wall:.2f} s, "
            f"max penetration {result.max_penetration:.4g}, "
            f"max residual force {result.max_residual_force:.4g} -> {out}",
            file=stdout,
        )
    return EXIT_OK


def _trace(args, network, settings):
    """The :class:`dynnet.trace.Trace` that ``--trace`` / ``--trace-every`` ask for, or None."""
    from dynnet.trace import Trace, default_every

    every = args.trace_every
    if every is not None and every < 1:
        raise _UsageError(f"--trace-every {every}: must be >= 1")
    choice = args.trace.strip().lower()
    if choice == "none":
        return None
    nodes = "all"
    if choice != "all":
        try:
            nodes = [int(x) for x in choice.split(",")]
        except ValueError:
            raise _UsageError(f"--trace {args.trace!r}: must be all, none or node ids like "
                              "1,5,9") from None  # fmt: skip
        bad = [i for i in nodes if not 0 <= i < network.n_nodes]
        if bad:
            raise _UsageError(f"--trace {args.trace!r}: node ids {bad} are not in 0 .. "
                              f"{network.n_nodes - 1}")  # fmt: skip
    if every is None:
        every = default_every(network.n_nodes, settings.get("max_rounds", 1000))
    return Trace(nodes, every)


def _show(shown, stdout) -> None:
    """Print an inspectable object: a rich table on a terminal when rich is installed, else
    plain text."""
    if stdout.isatty() and importlib.util.find_spec("rich") is not None:
        from rich.console import Console

        Console(file=stdout).print(shown)
    else:
        stdout.write(f"{shown}\n")


def _command_inspect(args, stdout) -> int:
    from dynnet.explain import explain
    from dynnet.results import read_results

    if args.round is None:
        trace = read_results(args.directory).trace
        _show(trace.node(args.node), stdout)
        shown = trace.subset([args.node])
    else:
        shown = explain(args.directory, args.node, round=args.round)
        _show(shown, stdout)
    if args.csv:
        print(f"wrote {shown.to_csv(args.csv)}", file=stdout)
    if args.json:
        print(f"wrote {shown.to_json(args.json)}", file=stdout)
    return EXIT_OK


def _command_export(args, stdout) -> int:
    from dynnet.export import export

    for path in export(args.directory, args.format, args.out):
        print(f"wrote {path}", file=stdout)
    return EXIT_OK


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
            return _command_run(args, stdout, stderr)
        if args.command == "inspect":
            return _command_inspect(args, stdout)
        if args.command == "export":
            return _command_export(args, stdout)
        return _command_scenario(args, stdout)
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=stderr)
        return 130
    except (_UsageError, DynnetError, OSError) as error:
        if debug:
            traceback.print_exc(file=stderr)
        message = str(error) or type(error).__name__
        if isinstance(error, OSError) and error.filename is not None:
            message = f"{error.strerror or error}: {error.filename}"
        print(f"{PROG}: error: {_one_line(message)}", file=stderr)
        return EXIT_INPUT
    except Exception as error:  # noqa: BLE001 - the last line of defence, reported on one line
        if debug:
            traceback.print_exc(file=stderr)
        hint = "" if debug else " (run with --debug for the traceback)"
        print(f"{PROG}: internal error: {type(error).__name__}: {_one_line(str(error))}{hint}",
              file=stderr)  # fmt: skip
        return EXIT_INTERNAL


def _one_line(message: str) -> str:
    return " ".join(message.split())


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())


__all__ = ["build_parser", "main"]
