"""Run a scenario into a results directory: what ``dynnet run SCENARIO --out DIR`` does once its
arguments are parsed, and what a study does for each of its cases (:mod:`dynnet.study.runner`).

:func:`run_scenario` loads the scenario (or the checkpoint it resumes), checks the settings and
the directory before anything slow, builds the network, runs the rounds (checkpointed, traced:
docs/interruption.md) or the direct solver (``--engine auto`` chooses), and writes the results
with their figures. Nothing here prints: it returns a :class:`ScenarioRun` the caller reports,
and :func:`failure` gives the exit status and the one line of what stopped a run.

Above the solvers, the files and the drawing; below the command line (:mod:`dynnet.cli`, which
parses and prints) and the study, which both call it. Bad input answers before numpy is imported
(the scenario, the checkpoint and the settings are read without it, as the command's start is:
``tests/test_startup.py``), so the solvers and the files are imported when the run starts.
"""

from __future__ import annotations

import contextlib
import importlib.util
import os
import signal
import time
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

from dynnet.errors import DynnetError, InputError
from dynnet.files import checkpoint
from dynnet.files.checkpoint import Interrupted
from dynnet.scenarios import load_scenario

__all__ = ["ScenarioRun", "blas_threads", "failure", "run_scenario"]

#: the exit status of a run stopped by bad input, and of one stopped by a bug
EXIT_INPUT, EXIT_INTERNAL = 2, 1


@dataclass
class ScenarioRun:
    """What :func:`run_scenario` did.

    Attributes
    ----------
    result : RunResult
    wall_time_s : float
        The solve's time (the rounds or the direct solve, with the step's eigen-solve).
    out : Path
        The results directory written.
    choice : EngineChoice or None
        ``engine="auto"``'s choice (:func:`dynnet.solve.direct.choose_engine`), else None.
    scenario : Scenario
    direct : bool
        Whether the result is the direct solver's (its ``rounds`` are outer iterations).
    """

    result: object
    wall_time_s: float
    out: Path
    choice: object
    scenario: object
    direct: bool


def run_scenario(
    source,
    out: str | os.PathLike,
    *,
    resume: bool = False,
    repair: bool = False,
    overrides: Mapping | None = None,
    figures: bool = True,
    trace: str | None = None,
    trace_every: int | None = None,
    checkpoint_every: int | None = None,
    progress: Callable | None = None,
    on_network: Callable | None = None,
) -> ScenarioRun:
    """Run the scenario ``source`` (a built-in name or a TOML file) into ``out``.

    Parameters
    ----------
    source : str, path or None
        The scenario; None with ``resume`` (the checkpoint's own).
    out : path
        The results directory (a checkpoint in it with ``resume``).
    resume : bool
        Continue the rounds from ``out``'s checkpoint (its settings, unless given again).
    repair : bool
        Repair the scenario's meshes (:meth:`dynnet.scenarios.Scenario.mesh_repairs`).
    overrides : mapping
        Settings over the scenario's (``engine``, ``max_rounds``, ``alpha``, ``mode``; None
        values are left out).
    figures : bool
        Draw the figures: in two processes forked at the start where possible
        (:class:`dynnet.drawing.parallel.ParallelFigures`), else at the end.
    trace, trace_every : str, int
        The trace to keep: ``"all"`` (default), ``"none"`` or node ids ``"1,5,9"``, every
        ``trace_every`` rounds (default :func:`dynnet.files.trace.default_every`).
    checkpoint_every : int
        Rounds between checkpoints (0: only when interrupted).
    progress : callable, optional
        ``progress(max_rounds)`` makes the callback of the rounds (it has ``close()``).
    on_network : callable, optional
        ``on_network(scenario)``, called once the network is built (before the solve).

    Returns
    -------
    ScenarioRun

    Raises
    ------
    InputError
        On bad input, before anything is written; :class:`~dynnet.files.checkpoint.Interrupted`
        on SIGINT / SIGTERM, after writing a checkpoint.
    """
    if figures and importlib.util.find_spec("matplotlib") is None:
        raise InputError("the figures need matplotlib (pip install matplotlib), or pass "
                         "--no-figures")  # fmt: skip
    if checkpoint_every is not None and checkpoint_every < 0:
        raise InputError(f"--checkpoint-every {checkpoint_every}: must be >= 0 (0: only when "
                         "interrupted)")  # fmt: skip
    out = Path(out)
    saved = checkpoint.load(out / checkpoint.CHECKPOINT) if resume else None
    scenario = (
        load_scenario(source, repair=repair) if source is not None
        else saved.scenario(repair=repair)
    )  # fmt: skip
    overrides = dict(overrides or {})
    if saved is not None:  # the checkpoint's settings, unless given again
        overrides = {**saved.identity["settings"],
                     **{k: v for k, v in overrides.items() if v is not None}}  # fmt: skip
    settings = scenario.run_settings(**overrides)  # validates before the slow part
    if settings["engine"] == "direct" and (saved is not None or checkpoint_every):
        raise InputError("--engine direct solves the equilibrium without rounds: there is "
                         "nothing to checkpoint or resume")  # fmt: skip
    from dynnet.files.results import check_out_dir

    check_out_dir(out)
    from dynnet.solve.diagnostics import SetupWarning

    options = _Options(trace, trace_every, checkpoint_every, progress, on_network)
    # the setup warnings are the result's (report.json's), not printed as they happen
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SetupWarning)
        with blas_threads(), figure_writer(figures) as drawer:
            return _solve(scenario, settings, out, saved, drawer, options)


@dataclass
class _Options:
    trace: str | None
    trace_every: int | None
    checkpoint_every: int | None
    progress: Callable | None
    on_network: Callable | None


def figure_writer(figures: bool):
    """What draws the figures: two processes forked now, which import matplotlib while the run
    builds and solves (:class:`dynnet.drawing.parallel.ParallelFigures`), where that is
    possible; else True (drawn in this process at the end) or False (no figures)."""
    if not figures:
        return contextlib.nullcontext(False)
    from dynnet.drawing import parallel

    if not parallel.available():
        return contextlib.nullcontext(True)
    return parallel.ParallelFigures()


def _solve(scenario, settings, out, saved, figures, options) -> ScenarioRun:
    """Build the network, run it, write the results (the checks of :func:`run_scenario` done)."""
    from dynnet.files.results import write_results

    start = time.perf_counter()
    network = scenario.network()
    setup = time.perf_counter() - start
    choice = None
    if settings["engine"] == "auto":  # chosen here: the rounds' path checkpoints and traces
        choice = _choose_engine(scenario, network, settings, saved, options)
        settings = {**settings, "engine": choice.engine}
    direct = settings["engine"] == "direct"
    if figures not in (True, False):  # the scene at rest is drawn while the run solves
        figures.start_early(network, out.absolute().parent)
    if options.on_network is not None:
        options.on_network(scenario)
    trace = None if direct else _trace(options, network, settings)
    progress = None
    if options.progress is not None:
        progress = options.progress(settings.get("max_rounds"))
    if direct:
        result, wall = _solve_directly(scenario, network, settings, progress)
        if choice is not None and not result.converged:  # auto: the rounds after all
            choice = choice.fallen_back(result)
            settings = {**settings, "engine": choice.engine}
            direct = False
            trace = _trace(options, network, settings)
            if options.progress is not None:
                progress = options.progress(settings.get("max_rounds"))
    if direct:
        _note_choice(result, choice)
        out = write_results(result, scenario, out, wall, setup_time_s=setup, figures=figures)
    else:
        result, wall, out = _run_rounds(scenario, network, settings, trace, progress, out, saved,
                                        setup, figures, choice, options)  # fmt: skip
    return ScenarioRun(result, wall, out, choice, scenario, direct)


def _choose_engine(scenario, network, settings, saved, options):
    """``engine="auto"``'s :class:`~dynnet.solve.direct.EngineChoice`: rounds whenever an option
    that only rounds have is given (a trace, checkpoints, a resumed run, a step size)."""
    from dynnet.solve.direct import choose_engine

    traced = options.trace is not None and options.trace.strip().lower() != "none"
    given = [
        flag
        for flag, present in (
            ("--resume", saved is not None),
            ("--checkpoint-every", options.checkpoint_every is not None),
            ("--trace", traced), ("--trace-every", options.trace_every is not None),
            ("--alpha", settings.get("alpha") is not None),
        )
        if present
    ]  # fmt: skip
    mode = scenario.mode(settings)
    return choose_engine(network, scenario.detector(mode), mode=mode,
                         options=settings.get("options"),
                         rounds_for=given[0] if given else None)  # fmt: skip


def _note_choice(result, choice) -> None:
    """Record ``engine="auto"``'s choice (or nothing) in the result's settings (report.json)."""
    if choice is not None:
        result.settings["engine_choice"] = choice.as_dict()


def _solve_directly(scenario, network, settings, progress):
    """``(result, seconds)`` of ``engine="direct"``
    (:func:`dynnet.solve.direct.solve_equilibrium`)."""
    start = time.perf_counter()
    try:
        result = scenario.run(callback=progress, network=network, **settings)
    finally:
        if progress is not None:
            progress.close()
    return result, time.perf_counter() - start


def _run_rounds(scenario, network, settings, trace, progress, out, saved, setup, figures, choice,
                options):  # fmt: skip
    """``(result, seconds, results directory)`` of the rounds, checkpointed every
    ``checkpoint_every`` rounds and on SIGINT / SIGTERM (docs/interruption.md)."""
    from dynnet.files.results import write_results

    file = out / checkpoint.CHECKPOINT
    start = time.perf_counter()  # the solve time counts the spectrum's eigen-solve too
    scheduler = checkpoint.scheduler_for(scenario, network, settings, trace=trace)
    built = time.perf_counter() - start
    identity = checkpoint.identity(scenario, settings, network)
    if saved is not None:
        checkpoint.require_same_run(saved, identity)
    with checkpoint.SignalGuard() as guard:  # a signal: a checkpoint, then Interrupted
        try:
            result, wall = checkpoint.run_rounds(
                scheduler, file, identity, resume=saved, callback=progress, guard=guard,
                every=options.checkpoint_every,
            )  # fmt: skip
            wall += built
        finally:
            if progress is not None:
                progress.close()
        guard.defer = False
        _note_choice(result, choice)
        try:
            out = write_results(result, scenario, out, wall, setup_time_s=setup,
                                figures=figures)  # fmt: skip
        except checkpoint.Interrupted as stop:
            checkpoint.save(file, scheduler, identity, wall)  # the finished rounds
            raise checkpoint.Interrupted(stop.signal, file, scheduler.rounds) from None
    return result, wall, out


def _trace(options, network, settings):
    """The :class:`dynnet.files.trace.Trace` that ``trace`` / ``trace_every`` ask for, or
    None."""
    from dynnet.files.trace import Trace, default_every

    every = options.trace_every
    if every is not None and every < 1:
        raise InputError(f"--trace-every {every}: must be >= 1")
    choice = (options.trace or "all").strip().lower()
    if choice == "none":
        return None
    nodes = "all"
    if choice != "all":
        try:
            nodes = [int(x) for x in choice.split(",")]
        except ValueError:
            raise InputError(f"--trace {options.trace!r}: must be all, none or node ids like "
                             "1,5,9") from None  # fmt: skip
        bad = [i for i in nodes if not 0 <= i < network.n_nodes]
        if bad:
            raise InputError(f"--trace {options.trace!r}: node ids {bad} are not in 0 .. "
                             f"{network.n_nodes - 1}")  # fmt: skip
    if every is None:
        every = default_every(network.n_nodes, settings.get("max_rounds", 1000))
    return Trace(nodes, every)


def blas_threads():
    """One BLAS thread for the run unless the environment sets a number (``OMP_NUM_THREADS``,
    ``OPENBLAS_NUM_THREADS``, ``MKL_NUM_THREADS``): the rounds' products are small and tall, and
    on 2 cores a second BLAS thread made them slower, never faster (a direct solve of the paper's
    scene took 2.6 s with it and 0.35 s without, benchmarks/README.md). threadpoolctl limits
    the libraries loaded when it is called: numpy's and scipy's BLAS are loaded first."""
    names = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
    if any(os.environ.get(name) for name in names):
        return contextlib.nullcontext()
    import numpy  # noqa: F401 - loads numpy's BLAS
    import scipy.linalg  # noqa: F401 - loads scipy's
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1, user_api="blas")


def failure(error: BaseException, *, debug: bool = False) -> tuple[int, str]:
    """``(exit status, one line)`` of what stopped a run or a command: 130 / 143 on a signal
    (with where its checkpoint is), 2 on bad input (the error's own line), 1 on a bug (its type
    and message; ``debug=False`` adds the hint of ``--debug``)."""
    if isinstance(error, Interrupted):
        return error.exit_status, _interrupted(error)
    if isinstance(error, KeyboardInterrupt):
        return 130, "interrupted"
    if isinstance(error, MemoryError):  # past the estimates of dynnet.limits
        return EXIT_INPUT, "error: out of memory: use coarser meshes or fewer interior points"
    if isinstance(error, (DynnetError, OSError)):
        message = str(error) or type(error).__name__
        if isinstance(error, OSError) and error.filename is not None:
            message = f"{error.strerror or error}: {error.filename}"
        return EXIT_INPUT, f"error: {_one_line(message)}"
    hint = "" if debug else " (run with --debug for the traceback)"
    return EXIT_INTERNAL, f"internal error: {type(error).__name__}: {_one_line(str(error))}{hint}"


def _interrupted(stop: Interrupted) -> str:
    name = signal.Signals(stop.signal).name
    if stop.checkpoint is None:
        return f"interrupted by {name}: stopped at once (an earlier checkpoint, if any, is kept)"
    return (
        f"interrupted by {name} after round {stop.rounds}: checkpoint written to "
        f"{stop.checkpoint}; continue with: dynnet run --resume {stop.checkpoint.parent}"
    )


def _one_line(message: str) -> str:
    return " ".join(message.split())
