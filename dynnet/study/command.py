"""``dynnet study``: the command line of studies (its parser and its command).

::

    dynnet study list
    dynnet study show NAME
    dynnet study FILE --out DIR [--workers N] [--scheduler ADDRESS]

``FILE`` is a built-in study's name or a study file (docs/studies.md). Progress (cases done /
failed / running) is one self-overwriting line on stderr when it is a terminal; nothing
otherwise. The last line names the table; a failed case is a warning with its error. Exit status
0 when every case ran (failed ones included: the table says which), 130 when interrupted (run the
same command again to resume), 2 on bad input.
"""

from __future__ import annotations

import argparse

from dynnet.errors import InputError
from dynnet.progress import TerminalProgress, wanted

__all__ = ["add_parser", "command"]


def add_parser(commands) -> None:
    """Add ``study`` to the ``dynnet`` command's subparsers."""
    study = commands.add_parser("study", help="run a study: a scenario's cases with parameters "
                                "varied (docs/studies.md); or 'list', 'show NAME'")  # fmt: skip
    study.add_argument("target", nargs="+", metavar="FILE",
                       help="a built-in study's name or a study .toml file to run; 'list' the "
                       "built-in studies; 'show NAME' print one")  # fmt: skip
    study.add_argument("--out", metavar="DIR", help="the study directory (FILE only)")
    study.add_argument("--workers", type=int, metavar="N",
                       help="local worker processes (default: the number of cores)")  # fmt: skip
    study.add_argument("--scheduler", metavar="ADDRESS",
                       help="run the cases on this Dask distributed scheduler "
                       "(tcp://host:8786)")  # fmt: skip
    study.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                       help="show tracebacks on errors")  # fmt: skip


class _Progress:
    """One self-overwriting line on stderr (:class:`dynnet.progress.TerminalProgress`): cases
    done / failed / running of the total, at every change."""

    def __init__(self, stream):
        self.line = TerminalProgress(stream, "", active=True)

    def __call__(self, done: int, failed: int, running: int, total: int) -> None:
        self.line.show(f"cases {done + failed}/{total}: {done} done, {failed} failed, "
                       f"{running} running", last=True)  # fmt: skip

    def close(self) -> None:
        self.line.close()


def command(args, stdout, stderr) -> int:
    """Run ``dynnet study`` with parsed ``args``; returns the exit status."""
    from dynnet.study.runner import run_study
    from dynnet.study.spec import builtin_studies, builtin_study_source, load_study

    words = args.target
    if words == ["list"]:
        known = builtin_studies()
        width = max((len(n) for n in known), default=0)
        for name, description in known.items():
            print(f"{name.ljust(width)}  {description}", file=stdout)
        return 0
    if words[0] == "show":
        if len(words) != 2:
            raise InputError("study show needs one NAME (a built-in study or a .toml file)")
        name = words[1]
        text = builtin_study_source(name) if name in builtin_studies() else load_study(
            name).source  # fmt: skip
        stdout.write(text if text.endswith("\n") else text + "\n")
        return 0
    if len(words) != 1:
        raise InputError(f"study {' '.join(words)!r}: give one FILE (or 'list', 'show NAME')")
    if args.out is None:
        raise InputError(f"study {words[0]!r}: needs --out DIR (the study directory)")
    if args.workers is not None and args.scheduler is not None:
        raise InputError("--workers is for local processes; with --scheduler the cluster's "
                         "workers run the cases")  # fmt: skip
    study = load_study(words[0])  # every case validated before anything runs
    progress = _Progress(stderr) if wanted(stderr) else None
    try:
        run = run_study(study, args.out, workers=args.workers, scheduler=args.scheduler,
                        progress=progress)  # fmt: skip
    finally:
        if progress is not None:
            progress.close()
    for row in run.rows:
        if row["case"] in run.failed:
            print(f"dynnet: warning: {row['case']} failed: {row['error']}", file=stderr)
    done = len(run.rows) - len(run.failed)
    print(f"{len(study.cases)} cases: {done} done ({len(run.skipped)} before), "
          f"{len(run.failed)} failed, {len(study.cases) - len(run.rows)} not run -> "
          f"{run.directory / 'table.csv'}", file=stdout)  # fmt: skip
    if run.interrupted:
        print(f"dynnet: interrupted: run the same command again to resume (the {len(run.rows)} "
              "finished cases are kept)", file=stderr)  # fmt: skip
        return 130
    return 0
