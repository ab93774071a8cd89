"""Checkpoints: stop a run of rounds between two rounds and continue it later, bit for bit.

A checkpoint is one file, ``checkpoint.npz`` in the results directory, written atomically (a
temporary file, flushed to disk, then renamed over the old one): it is always a complete round.
It holds, as plain arrays (``np.load(..., allow_pickle=False)``), everything the next rounds
depend on (:meth:`dynnet.solve.scheduler.Scheduler.state`): ``chi1`` and last round's ``chi1``
(momentum), ``chi2`` with its triangles, normals and gaps, the contact forces, the depths
detected, the history; and, as JSON in its ``meta`` entry, the round counter, the status, the
step rule's values (:class:`~dynnet.solve.scheduler.AdaptiveStep` changes ``alpha`` as it goes), the
momentum and the spectrum, and the *identity* of the run: the scenario's text, the settings of
:func:`dynnet.run`, a fingerprint of the network built from them and the dynnet version.
Resuming with anything else is refused.

What is not saved, because the rounds do not depend on it: ``chi4`` (every round rebuilds it),
``chi3`` (the round counter), the edges' last signals (every round recomputes them), and the
caches of the detectors (:class:`~dynnet.collision.surface.SurfacePointDetector`'s neighbour
lists are certified to give the answer without them; ``tests/test_resume.py`` checks that
dropping them every round changes no bit).

The ``dynnet run`` command uses this module (``--checkpoint-every``, ``--resume``; signals are
turned into a checkpoint and a distinct exit status): docs/interruption.md. It imports numpy
only where a checkpoint is written or read, so the command's parser can use its constants.
"""

from __future__ import annotations

import json
import os
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from dynnet.errors import InputError

__all__ = [
    "CHECKPOINT",
    "DEFAULT_SECONDS",
    "Checkpoint",
    "Interrupted",
    "SignalGuard",
    "differing_arrays",
    "identity",
    "load",
    "network_fingerprint",
    "require_same_run",
    "run_rounds",
    "save",
    "scheduler_for",
]

#: The checkpoint's file name in a results directory.
CHECKPOINT = "checkpoint.npz"
FORMAT_NAME = "dynnet-checkpoint"
FORMAT_VERSION = 1
#: Without a number of rounds, a checkpoint once this many seconds of solving have passed since
#: the last one: a short run (the paper's scene solves in half a second) writes none unless
#: interrupted, a long one loses at most this much work to a SIGKILL (docs/interruption.md).
DEFAULT_SECONDS = 10.0


class Interrupted(Exception):
    """The rounds were stopped by a signal.

    Attributes
    ----------
    signal : int
        The signal number (``signal.SIGINT``, ``signal.SIGTERM``).
    checkpoint : Path or None
        The checkpoint written for the last completed round, or None (stopped at once, by a
        second signal or outside the rounds).
    rounds : int or None
        The rounds completed in that checkpoint.
    """

    def __init__(self, signum: int, checkpoint: Path | None = None, rounds: int | None = None):
        self.signal = int(signum)
        self.checkpoint = checkpoint
        self.rounds = rounds
        where = "" if checkpoint is None else f" after {rounds} rounds; checkpoint {checkpoint}"
        super().__init__(f"{signal.Signals(self.signal).name}{where}")

    @property
    def exit_status(self) -> int:
        """The shell's convention: ``128 + signal`` (130 for SIGINT, 143 for SIGTERM)."""
        return 128 + self.signal


class SignalGuard:
    """A context that turns SIGINT and SIGTERM into a request to stop between two rounds.

    While :attr:`defer` is True a first signal is only recorded in :attr:`received`
    (:func:`run_rounds` stops at the end of the round); a second one, or any signal while
    :attr:`defer` is False, raises :class:`Interrupted` at once. The previous handlers are put
    back on exit. Outside the main thread (where Python cannot handle signals) it does nothing.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self):
        self.received: int | None = None
        self.defer = True
        self._previous: dict = {}

    def _handle(self, signum, frame) -> None:
        if self.defer and self.received is None:
            self.received = signum
            return
        raise Interrupted(signum)

    def __enter__(self) -> SignalGuard:
        try:
            for number in self.SIGNALS:
                self._previous[number] = signal.signal(number, self._handle)
        except ValueError:  # not the main thread
            self._previous.clear()
        return self

    def __exit__(self, *exc) -> None:
        for number, handler in self._previous.items():
            signal.signal(number, handler)
        self._previous.clear()


# --- what a run is ------------------------------------------------------------------------------


def network_fingerprint(network) -> str:
    """A SHA-256 of the arrays that define ``network`` (rest positions, status, objects,
    materials, internal edges, external input, faces): equal only for the same network."""
    from hashlib import sha256

    import numpy as np

    digest = sha256()
    for array in (network.rest_positions, network.status, network.object_index, network.k,
                  network.h, network.internal_edges, network.external_input,
                  network.faces, network.face_object):  # fmt: skip
        array = np.zeros(0) if array is None else np.ascontiguousarray(array)
        digest.update(f"{array.dtype.str}{array.shape}".encode())
        digest.update(array.tobytes())
    return digest.hexdigest()


def _plain(value):
    """``value`` as JSON gives it back (tuples as lists, keys as strings)."""
    return json.loads(json.dumps(value))


def identity(scenario, settings: dict, network) -> dict:
    """What a checkpoint must match to be resumed: the scenario (its text, name and file), the
    :func:`dynnet.run` settings, the network's fingerprint and the dynnet version."""
    import dynnet

    path = None if scenario.path is None else str(Path(scenario.path).resolve())
    return {
        "scenario": {"name": scenario.name, "text": scenario.source, "path": path},
        "settings": _plain(settings),
        "network": network_fingerprint(network),
        "dynnet_version": dynnet.__version__,
    }


def scheduler_for(scenario, network, settings: dict, trace=None):
    """The :class:`~dynnet.solve.scheduler.Scheduler` :meth:`Scenario.run` would run (its detector,
    ``settings`` as from :meth:`Scenario.run_settings`), recording ``trace`` if given (a resumed
    run's trace starts at the round it resumes from)."""
    from dynnet.solve.scheduler import Scheduler

    detector = scenario.detector(scenario.mode(settings))
    return Scheduler(network, detector, trace=trace, **settings)


# --- the file -----------------------------------------------------------------------------------


@dataclass
class Checkpoint:
    """A checkpoint loaded back: ``meta`` (the JSON part) and the scheduler's ``state``."""

    path: Path
    meta: dict
    state: dict

    @property
    def identity(self) -> dict:
        return self.meta["identity"]

    @property
    def rounds(self) -> int:
        return int(self.state["rounds"])

    def scenario(self, repair: bool = False):
        """The scenario the checkpoint was made with (parsed again from its text; ``repair`` as
        ``dynnet run --repair``: a run made with it resumes with it)."""
        from dynnet.scenarios import parse_scenario

        recorded = self.identity["scenario"]
        path = None if recorded["path"] is None else Path(recorded["path"])
        return parse_scenario(recorded["text"], name=recorded["name"], path=path,
                              base_dir=None if path is None else path.parent,
                              repair=repair)  # fmt: skip


def save(path: str | os.PathLike, scheduler, run_identity: dict, elapsed_s: float = 0.0) -> Path:
    """Write ``scheduler``'s state and ``run_identity`` to ``path`` atomically.

    ``elapsed_s`` (the solve time so far) is recorded so a resumed run can report the total.
    """
    import numpy as np

    path = Path(path)
    state = scheduler.state()
    arrays = state.pop("arrays")
    meta = {"format": FORMAT_NAME, "format_version": FORMAT_VERSION, "identity": run_identity,
            "elapsed_s": float(elapsed_s), **state}  # fmt: skip
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "wb") as file:
            np.savez(file, meta=np.array(json.dumps(meta, allow_nan=False)), **arrays)
            file.flush()
            os.fsync(file.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def load(path: str | os.PathLike) -> Checkpoint:
    """Read a checkpoint written by :func:`save` (pickles refused); a clear error otherwise."""
    import zipfile

    import numpy as np

    path = Path(path)
    if path.is_dir():
        path = path / CHECKPOINT
    if not path.is_file():
        raise InputError(f"--resume {str(path.parent)!r}: no {path.name} there (nothing to "
                         "resume: a run writes one every --checkpoint-every rounds, or every "
                         f"{DEFAULT_SECONDS:g} s of solving, and when interrupted)")  # fmt: skip
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
        meta = json.loads(str(arrays.pop("meta")))
    except (OSError, ValueError, KeyError, zipfile.BadZipFile) as error:
        raise InputError(f"{path}: not a readable dynnet checkpoint ({error})") from None
    if meta.get("format") != FORMAT_NAME or meta.get("format_version") != FORMAT_VERSION:
        raise InputError(f"{path}: format {meta.get('format')!r} version "
                         f"{meta.get('format_version')!r}; this dynnet reads {FORMAT_NAME!r} "
                         f"version {FORMAT_VERSION}")  # fmt: skip
    state = {key: meta[key] for key in ("rounds", "status", "momentum", "step_rule", "spectrum")}
    state["warnings"] = meta.get("warnings", [])
    state["arrays"] = arrays
    return Checkpoint(path, meta, state)


def require_same_run(checkpoint: Checkpoint, run_identity: dict) -> None:
    """Refuse (:class:`~dynnet.errors.InputError`) to resume ``checkpoint`` as another run."""
    recorded = checkpoint.identity
    where = f"--resume {str(checkpoint.path.parent)!r}"
    if recorded["scenario"]["text"] != run_identity["scenario"]["text"]:
        raise InputError(f"{where}: the checkpoint is of scenario "
                         f"{recorded['scenario']['name']!r} with another text than scenario "
                         f"{run_identity['scenario']['name']!r}; give the same scenario, or "
                         "none (the checkpoint's is used)")  # fmt: skip
    old, new = recorded["settings"], run_identity["settings"]
    if old != new:
        changed = sorted(k for k in old.keys() | new.keys() if old.get(k) != new.get(k))
        detail = ", ".join(f"{k}: {old.get(k)!r} -> {new.get(k)!r}" for k in changed)
        raise InputError(f"{where}: the checkpoint was made with other settings ({detail}); "
                         "resume with the same options (or none), or start afresh without "
                         "--resume")  # fmt: skip
    if recorded["dynnet_version"] != run_identity["dynnet_version"]:
        raise InputError(f"{where}: the checkpoint was made by dynnet "
                         f"{recorded['dynnet_version']}, this is {run_identity['dynnet_version']}; "
                         "finish it with that version, or start afresh")  # fmt: skip
    if recorded["network"] != run_identity["network"]:
        raise InputError(f"{where}: the scenario builds another network than the checkpoint's "
                         "(a mesh file changed?); start afresh without --resume")  # fmt: skip


def differing_arrays(a: dict, b: dict) -> list[str]:
    """The names of the arrays that are not the same bits in ``a`` and ``b`` (two ``state.npz``
    contents, say): another dtype or shape, any byte different (so ``-0.0`` is not ``0.0``, while
    a NaN equals the same NaN), or present in one only. An empty list is what a resumed run
    promises against an uninterrupted one.

    >>> import numpy as np
    >>> differing_arrays({"x": np.array([1.0, np.nan])}, {"x": np.array([1.0, np.nan])})
    []
    >>> differing_arrays({"x": np.zeros(2), "y": np.ones(1)}, {"x": np.array([0.0, -0.0])})
    ['x', 'y']
    """
    import numpy as np

    differ = set(a) ^ set(b)
    for name in set(a) & set(b):
        x, y = np.asarray(a[name]), np.asarray(b[name])
        if x.dtype != y.dtype or x.shape != y.shape or x.tobytes() != y.tobytes():
            differ.add(name)
    return sorted(differ)


# --- the rounds ---------------------------------------------------------------------------------


def run_rounds(
    scheduler,
    path: str | os.PathLike,
    run_identity: dict,
    *,
    every: int | None = None,
    resume: Checkpoint | None = None,
    callback: Callable | None = None,
    guard: SignalGuard | None = None,
):
    """Run ``scheduler`` to termination as :meth:`~dynnet.solve.scheduler.Scheduler.run` does, with
    checkpoints.

    A checkpoint is written to ``path`` every ``every`` rounds (0: never; None: whenever
    :data:`DEFAULT_SECONDS` of solving have passed since the last one). When ``guard`` has
    received a signal, the rounds stop at the end of the current one: the checkpoint of that
    state is written and :class:`Interrupted` raised. With ``resume``, the rounds continue from
    that checkpoint instead of the initial state (section 2.10).

    Returns
    -------
    (RunResult, float)
        The result and the solve time in seconds, including the time before ``resume``.
    """
    if every is not None and not (
        isinstance(every, int) and not isinstance(every, bool) and every >= 0
    ):
        raise InputError(f"checkpoint every = {every!r}: must be None or an int >= 0 (0: never)")
    if hasattr(scheduler.engine, "live"):
        scheduler.engine.live = False
    start, before = time.perf_counter(), 0.0
    if resume is None:
        scheduler.initialise()
    else:
        scheduler.restore(resume.state)
        before = float(resume.meta.get("elapsed_s", 0.0))

    def elapsed() -> float:
        return before + time.perf_counter() - start

    last = elapsed()
    while True:
        if guard is not None and guard.received is not None:
            save(path, scheduler, run_identity, elapsed())
            raise Interrupted(guard.received, Path(path), scheduler.rounds)
        if scheduler.status is not None:
            break
        going = scheduler.step()
        if callback is not None:
            callback(scheduler.history[-1])
        if not going:
            continue
        if every is None:
            due = elapsed() - last >= DEFAULT_SECONDS
        else:
            due = bool(every) and scheduler.rounds % every == 0
        if due:
            save(path, scheduler, run_identity, elapsed())
            last = elapsed()
    scheduler.finish()
    return scheduler.result(), elapsed()
