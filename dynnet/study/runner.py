"""Running a study: every case as ``dynnet run``, on local processes or a Dask cluster.

A study directory (docs/studies.md) holds ``study.json`` (the study file's text and its cases),
and for each case ``cases/<case>.toml`` (its scenario), ``cases/<case>/`` (its results: exactly
what ``dynnet run cases/<case>.toml --out cases/<case>`` writes, atomically, since that is what
runs) and ``cases/<case>.json`` (its record: identity, state, error, outcome), and the table of
every case, ``table.csv`` and ``table.parquet``. Every file is written atomically
(:mod:`dynnet.files.atomic`).

A case's *identity* is what its results depend on, as a checkpoint's is
(:func:`dynnet.files.checkpoint.identity`): its scenario text, the figures setting, the bytes of its
mesh files and the dynnet version. Run again into the same directory, a study skips every case
whose record says ``done`` with the same identity, continues a case interrupted during its rounds
from its checkpoint (``dynnet run --resume``) and runs the others (failed ones again).
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from dynnet.errors import InputError
from dynnet.files.atomic import write_atomically
from dynnet.files.checkpoint import Interrupted

__all__ = [
    "CASES",
    "STUDY_FILE",
    "TABLE_CSV",
    "TABLE_PARQUET",
    "StudyRun",
    "case_identity",
    "case_outcome",
    "is_study_directory",
    "read_table",
    "run_case",
    "run_study",
    "timeless_report",
]

#: The study directory's description (marks a directory as a study's).
STUDY_FILE = "study.json"
#: The folder of the cases' scenarios, records and results directories.
CASES = "cases"
TABLE_CSV = "table.csv"
TABLE_PARQUET = "table.parquet"
FORMAT_NAME = "dynnet-study"
FORMAT_VERSION = 1


def timeless_report(report: dict) -> dict:
    """``report`` without what differs between two runs of the same case: the clock's readings
    (every key ending in ``_s`` or ``_seconds``, at any depth) and ``scenario.path`` (where the
    case's file lay). What is left is the same, key for key, wherever the case ran.

    >>> timeless_report({"rounds": 3, "wall_time_s": 0.4, "settings": {"solver": {
    ...     "solve_seconds": 0.1, "method": "schur"}}, "scenario": {"path": "/a", "text": "t"}})
    {'rounds': 3, 'settings': {'solver': {'method': 'schur'}}, 'scenario': {'text': 't'}}
    """

    def strip(value):
        if isinstance(value, dict):
            return {k: strip(v) for k, v in value.items() if not k.endswith(("_s", "_seconds"))}
        if isinstance(value, list):
            return [strip(v) for v in value]
        return value

    out = strip(report)
    if isinstance(out.get("scenario"), dict):
        out["scenario"].pop("path", None)
    return out


def is_study_directory(directory: str | os.PathLike) -> bool:
    """Whether ``directory`` was written by :func:`run_study` (it holds ``study.json``)."""
    return (Path(directory) / STUDY_FILE).is_file()


def case_identity(case, figures: bool) -> dict:
    """What the results of ``case`` depend on: its scenario's text, ``figures``, the SHA-256 of
    each mesh file it reads and the dynnet version (a :class:`~dynnet.study.spec.Case`)."""
    import dynnet

    meshes = {}
    for spec in case.scenario.objects:
        if spec.mesh_file is not None:
            digest = hashlib.sha256(Path(spec.mesh_file).read_bytes()).hexdigest()
            meshes[str(Path(spec.mesh_file).resolve())] = digest
    return {"scenario": case.scenario.source, "figures": bool(figures), "meshes": meshes,
            "dynnet_version": dynnet.__version__}  # fmt: skip


def case_outcome(directory: str | os.PathLike) -> dict:
    """A case's row of the table, from its results directory: status, engine, rounds, solve and
    setup seconds, max penetration and residual force, the certificate's verdict and each of its
    items' (``passed``, ``failed`` or ``not evaluated``), and each object's max displacement
    ``|chi1 - P|``."""
    import numpy as np

    from dynnet.files.results import read_results

    results = read_results(directory)
    report = results.report
    certificate = report.get("certificate") or {}
    row = {
        "status": report["status"],
        "engine": report.get("engine"),
        "rounds": report.get("rounds"),
        "solve_s": report.get("wall_time_s"),
        "setup_s": report.get("setup_time_s"),
        "max_penetration": report.get("max_penetration"),
        "max_residual_force": report.get("max_residual_force"),
        "certificate": "passed" if certificate.get("passed") else "failed",
    }
    for item, verdict in certificate.get("items", {}).items():
        row[f"certificate.{item}"] = (
            "not evaluated" if not verdict.get("evaluated", True)
            else "passed" if verdict.get("passed") else "failed"
        )  # fmt: skip
    displacement, owner = results.displacement, results.arrays["object_index"]
    for b, name in enumerate(results.names):
        own = displacement[owner == b]
        row[f"max_displacement.{name}"] = float(np.max(own)) if len(own) else None
    return row


def run_case(job: dict) -> dict:
    """Run one case as ``dynnet run CASE.toml --out DIR --quiet`` does
    (:func:`dynnet.run_scenario.run_scenario`, in this process) and return its record's ``state``
    (``done``, ``failed`` or ``interrupted``), ``error`` (the command's line for it) and outcome.

    ``job`` is plain data (it travels to other processes and machines): ``toml`` and ``out``
    (paths), ``figures`` (bool) and ``resume`` (continue from ``out``'s checkpoint).
    """
    from dynnet.run_scenario import failure, run_scenario

    start = time.perf_counter()
    try:
        run_scenario(None if job["resume"] else job["toml"], job["out"], resume=job["resume"],
                     figures=job["figures"])  # fmt: skip
    except (Interrupted, KeyboardInterrupt) as stop:
        return {"state": "interrupted", "error": f"dynnet: {failure(stop)[1]}"}
    except Exception as error:  # noqa: BLE001 - a failed case is a row of the table, not a crash
        return {"state": "failed", "error": failure(error)[1],
                "seconds": time.perf_counter() - start}  # fmt: skip
    seconds = time.perf_counter() - start
    try:
        outcome = case_outcome(job["out"])
    except InputError as error:
        return {"state": "failed", "error": f"error: {error}", "seconds": seconds}
    return {"state": "done", "error": None, "seconds": seconds, "outcome": outcome}


#: What a case imports (about 1.5 s on the machine of benchmarks/README.md), imported once
#: before the local workers start (by this process on Linux, which then forks them; by a fork
#: server elsewhere) rather than by each worker.
_PRELOAD = ("dynnet.run_scenario", "dynnet.meshes", "dynnet.solve.scheduler", "dynnet.solve.direct",
            "dynnet.certificate", "dynnet.files.results", "dynnet.drawing.figures",
            "matplotlib.figure",
            "matplotlib.backends.backend_agg", "mpl_toolkits.mplot3d")  # fmt: skip


def _local_worker() -> None:
    """A local worker process: its figures are drawn in it (the workers are the parallelism,
    not :class:`dynnet.drawing.parallel.ParallelFigures`; the same bytes either way), and a
    SIGINT of the terminal is left to the rounds' checkpoint or to the end of the case."""
    import signal

    os.environ["DYNNET_PARALLEL_FIGURES"] = "0"
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _dask_case(job: dict) -> dict:
    """:func:`run_case` on a Dask worker (a thread of it: its figures drawn in that thread)."""
    os.environ["DYNNET_PARALLEL_FIGURES"] = "0"
    return run_case(job)


@dataclass
class StudyRun:
    """What :func:`run_study` did.

    Attributes
    ----------
    directory : Path
    rows : list of dict
        The table, one row per case in the study's order.
    ran, skipped, failed : list of str
        The cases run now, the ones skipped (done before, same identity), the ones that failed.
    interrupted : bool
        Whether the study was stopped before every case ran (run it again to resume).
    """

    directory: Path
    rows: list
    ran: list
    skipped: list
    failed: list
    interrupted: bool = False


def _write_json(path: Path, data: dict) -> None:
    text = json.dumps(data, indent=2, allow_nan=False) + "\n"
    write_atomically(path, lambda p: p.write_text(text, encoding="utf-8"))


def _read_json(path: Path) -> dict | None:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def _check_directory(out: Path) -> None:
    if out.exists() and not (out.is_dir() and (not any(out.iterdir()) or is_study_directory(out))):
        kind = "a directory that is not a study directory" if out.is_dir() else "a file"
        raise InputError(f"--out {str(out)!r}: exists and is {kind} (no {STUDY_FILE}); refusing "
                         "to write into it: choose a new or empty directory")  # fmt: skip


def _require_pyarrow() -> None:
    import importlib.util

    if importlib.util.find_spec("pyarrow") is None:
        raise InputError(f"the study's {TABLE_PARQUET} needs pyarrow: pip install "
                         "'dynnet[study]' (or pyarrow)")  # fmt: skip


def _row(case, record: dict, directory: str) -> dict:
    row = {"case": case.name, **{key: _cell(v) for key, v in case.values.items()}}
    if record["state"] == "done":
        row.update({"error": None, **record["outcome"]})
    else:
        row.update({"status": "failed", "error": record.get("error")})
    row["directory"] = directory
    return row


def _cell(value):
    """A parameter's value in the table: a number, bool or string as it is, else JSON text."""
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return json.dumps(value)


def run_study(
    study,
    out: str | os.PathLike,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable | None = None,
) -> StudyRun:
    """Run every case of ``study`` (a :class:`~dynnet.study.spec.Study`) into ``out``.

    Parameters
    ----------
    study : Study
    out : path
        The study directory: new, empty, or a study directory (its finished cases are skipped).
    workers : int, optional
        Local worker processes (default: the number of cores); ignored with ``scheduler``.
    scheduler : str, optional
        The address of a Dask distributed scheduler (``tcp://host:8786``): the cases run on its
        workers, which must see ``out`` at the same path and import the same dynnet.
    progress : callable, optional
        Called as ``progress(done, failed, running, total)`` as cases start and end.

    Returns
    -------
    StudyRun
        A failed case is in its rows with ``status`` "failed" and its ``error``; it does not
        stop the others.
    """
    out = Path(out)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):  # fmt: skip
        raise InputError(f"--workers {workers!r}: must be an integer >= 1")
    _check_directory(out)
    _require_pyarrow()
    client = None if scheduler is None else _connect(scheduler)  # before anything is written
    cases_dir = out / CASES
    cases_dir.mkdir(parents=True, exist_ok=True)
    _write_json(out / STUDY_FILE, {
        "format": FORMAT_NAME, "format_version": FORMAT_VERSION, "name": study.name,
        "description": study.description, "source": study.source,
        "scenario": study.base.name, "parameters": list(study.parameters),
        "cases": [{"case": c.name, "values": c.values} for c in study.cases],
    })  # fmt: skip
    records, jobs, skipped = {}, [], []
    for case in study.cases:
        identity = case_identity(case, study.figures)
        toml, results = cases_dir / f"{case.name}.toml", cases_dir / case.name
        record = _read_json(cases_dir / f"{case.name}.json")
        if (
            record is not None
            and record.get("identity") == identity
            and record.get("state") == "done"
            and (results / "report.json").is_file()
        ):
            records[case.name] = record
            skipped.append(case.name)
            continue
        if not toml.is_file() or toml.read_text(encoding="utf-8") != case.scenario.source:
            write_atomically(toml, lambda p, t=case.scenario.source: p.write_text(t, "utf-8"))
        jobs.append({"case": case.name, "toml": str(toml.absolute()),
                     "out": str(results.absolute()), "figures": study.figures,
                     "resume": _resumable(results, case.scenario.source),
                     "identity": identity})  # fmt: skip
    counts = {"done": len(skipped), "failed": 0}

    def finished(job: dict, record: dict) -> None:
        if record["state"] == "interrupted":
            return
        record = {"case": job["case"], "identity": job["identity"], **record}
        _write_json(cases_dir / f"{job['case']}.json", record)
        records[job["case"]] = record
        counts["failed" if record["state"] == "failed" else "done"] += 1

    def report(running: int) -> None:
        if progress is not None:
            progress(counts["done"], counts["failed"], running, len(study.cases))

    report(0)
    interrupted = False
    try:
        if client is not None:
            _run_on_dask(jobs, client, finished, report)
        elif jobs:
            _run_locally(jobs, workers or os.cpu_count() or 1, finished, report)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if client is not None:
            client.close()
    rows = [
        _row(case, records[case.name], f"{CASES}/{case.name}")
        for case in study.cases
        if case.name in records
    ]
    interrupted = interrupted or len(rows) < len(study.cases)
    _write_table(out, rows)
    ran = [job["case"] for job in jobs if job["case"] in records]
    failed = [name for name, r in records.items() if r["state"] == "failed"]
    return StudyRun(out, rows, ran, skipped, failed, interrupted)


def _resumable(results: Path, source: str) -> bool:
    """Whether the case's results directory holds a checkpoint of this very scenario (a case
    interrupted during its rounds): ``dynnet run --resume`` continues it."""
    from dynnet.files.checkpoint import CHECKPOINT

    file = results / CHECKPOINT
    if not file.is_file():
        return False
    from dynnet.files import checkpoint

    try:
        saved = checkpoint.load(file)
    except InputError:
        return False
    return saved.identity["scenario"]["text"] == source


def _worker_context():
    """How the local workers start, each with what a case imports already imported.

    On Linux they are forked from this process once it has imported :data:`_PRELOAD` (it runs
    no other thread then: the study's progress draws from this thread): the imports are paid
    once, as when the cases run one after another. Elsewhere on POSIX (macOS, where forking a
    process that has loaded system frameworks is unsafe) they fork from a fork server that
    imported them; on Windows they are spawned and import them each.
    """
    import importlib
    import multiprocessing
    import sys

    if sys.platform.startswith("linux"):
        for module in _PRELOAD:
            importlib.import_module(module)
        return multiprocessing.get_context("fork")
    if os.name == "posix":
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(list(_PRELOAD))
        return context
    return multiprocessing.get_context("spawn")


def _run_locally(jobs: list, workers: int, finished, report) -> None:
    """The jobs on ``workers`` local processes; a SIGINT lets the running cases end (or
    checkpoint) and starts no other."""
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    context = _worker_context()
    executor = ProcessPoolExecutor(min(workers, len(jobs)), mp_context=context,
                                   initializer=_local_worker)  # fmt: skip
    pending = {executor.submit(run_case, job): job for job in jobs}
    import pyarrow.parquet  # noqa: F401 - the table's writer, loaded while the workers run

    try:
        while pending:
            report(min(workers, sum(f.running() for f in pending)))
            done, _ = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
            for future in done:
                job = pending.pop(future)
                try:
                    record = future.result()
                except BrokenProcessPool as error:
                    record = {"state": "failed", "error": f"worker process died: {error}"}
                finished(job, record)
        report(0)
    except KeyboardInterrupt:
        for future in pending:
            future.cancel()
        for future in list(pending):  # the running cases end or checkpoint (SIGINT reached them)
            if not future.cancelled():
                try:
                    finished(pending[future], future.result())
                except BaseException:  # noqa: BLE001, S110 - a second interrupt: stop now
                    break
        raise
    finally:
        executor.shutdown(wait=True, cancel_futures=True)


def _connect(address: str):
    """A Dask distributed client of the scheduler at ``address``, or a one-line error."""
    try:
        from distributed import Client
    except ImportError:
        raise InputError("--scheduler needs Dask distributed: pip install 'dynnet[study]' (or "
                         "'dask[distributed]')") from None  # fmt: skip
    try:
        return Client(address, timeout=10, set_as_default=False)
    except (OSError, TimeoutError, ValueError, TypeError) as error:
        raise InputError(f"--scheduler {address!r}: cannot connect: {error}") from None


def _run_on_dask(jobs: list, client, finished, report) -> None:
    """The jobs as tasks of the Dask distributed ``client``'s cluster."""
    from distributed import as_completed

    slots = sum(client.nthreads().values()) or 1
    futures = {client.submit(_dask_case, job, key=f"dynnet-study-{job['case']}-"
                             f"{_digest(job['identity'])[:12]}", pure=False): job
               for job in jobs}  # fmt: skip
    left = len(futures)
    try:
        report(min(slots, left))
        for future in as_completed(list(futures), loop=client.loop):
            job = futures[future]
            try:
                record = future.result()
            except Exception as error:  # noqa: BLE001 - a lost worker, recorded as the failure
                record = {"state": "failed", "error": f"dask: {type(error).__name__}: {error}"}
            finished(job, record)
            left -= 1
            report(min(slots, left))
    except KeyboardInterrupt:
        client.cancel(list(futures))
        raise


def _digest(identity: dict) -> str:
    return hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()


# --- the table ----------------------------------------------------------------------------------


def _columns(rows: list) -> list[str]:
    columns: list[str] = []
    for row in rows:
        columns.extend(key for key in row if key not in columns)
    tail = [c for c in ("directory",) if c in columns]
    return [c for c in columns if c not in tail] + tail


def _csv_cell(value) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value)
    return str(value)


def _arrow_column(values: list):
    import pyarrow as pa

    present = [v for v in values if v is not None]
    if present and all(isinstance(v, bool) for v in present):
        return pa.array(values, pa.bool_())
    if present and all(isinstance(v, int) and not isinstance(v, bool) for v in present):
        return pa.array(values, pa.int64())
    if present and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present):
        return pa.array([None if v is None else float(v) for v in values], pa.float64())
    return pa.array([None if v is None else str(v) for v in values], pa.string())


def _write_table(out: Path, rows: list) -> None:
    """``table.csv`` and ``table.parquet``: one row per finished case, the same columns."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    columns = _columns(rows)
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(columns)
    for row in rows:
        writer.writerow([_csv_cell(row.get(c)) for c in columns])
    write_atomically(out / TABLE_CSV, lambda p: p.write_text(text.getvalue(), encoding="utf-8"))
    table = pa.table({c: _arrow_column([row.get(c) for row in rows]) for c in columns})
    write_atomically(out / TABLE_PARQUET, lambda p: pq.write_table(table, p))


def read_table(directory: str | os.PathLike) -> list[dict]:
    """The rows of a study directory's ``table.parquet`` (a list of dicts, in the cases' order)."""
    import pyarrow.parquet as pq

    file = Path(directory) / TABLE_PARQUET
    if not file.is_file():
        raise InputError(f"{str(directory)!r}: no {TABLE_PARQUET}; not a dynnet study directory "
                         "(dynnet study FILE --out DIR writes one)")  # fmt: skip
    return pq.read_table(file).to_pylist()
