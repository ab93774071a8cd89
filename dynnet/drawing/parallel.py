"""The figures of ``dynnet run`` drawn on the machine's other core, while the run solves.

Importing matplotlib and drawing the five figures takes longer than the paper's scene takes to
solve (about 0.6 s + 1.0 s of CPU against 0.4 s, benchmarks/README.md). :class:`ParallelFigures`
forks a process when it is made, once the input is checked: it imports matplotlib and the
drawing code and draws a small figure (fonts and caches loaded) while the main process builds
and solves, and forks a second one from itself (all of that paid once). Once
:meth:`~ParallelFigures.start` hands them the finished results, the figures of :data:`LATE` go
one at a time, the costliest first, to whichever process is free (the first may still be
drawing ``scene_before.png``), while the main process writes the rest of the results directory.
A job's arrays travel as a file (a pipe holds 64 kB: sending them through it would wait until
the process, perhaps still drawing, reads them), read once per process. The files are the same
bytes as :func:`~dynnet.drawing.write_figures` writes in one process.

Before each fork the objects the new process inherits are frozen (:func:`gc.freeze`): its
collections of the oldest generation would otherwise visit every one of them and so copy every
page it shares with its parent (0.2-0.3 s of a figure process's CPU, benchmarks/README.md).

The processes ignore SIGINT and SIGTERM (the main process handles them, docs/interruption.md)
and end with :meth:`~ParallelFigures.close`, or when the main process ends: a process whose pipe
closes exits.
"""

from __future__ import annotations

import gc
import multiprocessing
import multiprocessing.connection
import os
import shutil
import signal
import sys
import tempfile
import traceback
from pathlib import Path

import numpy as np

from dynnet.drawing import figures
from dynnet.drawing._canvas import new_figure
from dynnet.drawing.render import Camera, render
from dynnet.errors import DynnetError
from dynnet.files.run_files import RunFiles

__all__ = ["EARLY", "LATE", "FigureProcessError", "ParallelFigures", "available"]

#: what needs only the network at rest: drawn by the first process while the run solves
EARLY = ("scene_before.png",)
#: what needs the run's results, in the order they are handed out: the costliest first (CPU
#: seconds on the paper's scene, benchmarks/bench_figures.py), so that the last to finish is a
#: short one
LATE = ("convergence.png", "scene_after.png", "displacement.png", "section.png")
#: the figure processes: the machine's two cores, the main process idle while they draw
PROCESSES = 2


class FigureProcessError(DynnetError, RuntimeError):
    """A figure process failed; the message carries its error and traceback."""


def available() -> bool:
    """Whether ``dynnet run`` draws its figures in parallel here: on Linux (forking after numpy
    and scipy are loaded is safe there), with 2+ cores, unless ``DYNNET_PARALLEL_FIGURES=0``."""
    return (
        sys.platform.startswith("linux")
        and (os.cpu_count() or 1) >= 2
        and os.environ.get("DYNNET_PARALLEL_FIGURES", "1") != "0"
    )


#: the signals the main process handles (docs/interruption.md), ignored by the figure processes
_SIGNALS = {signal.SIGINT, signal.SIGTERM}


def _lead(connections) -> None:
    """The first figure process: import matplotlib once, fork one process per further share (so
    the import is paid once), then serve the first share."""
    for number in _SIGNALS:  # blocked since the fork (see ParallelFigures): none is lost
        signal.signal(number, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, _SIGNALS)
    _own_group()
    _warm_up()  # before the fork: both processes share what it loaded
    gc.freeze()  # what the sibling inherits is never scanned by its collections (see below)
    children = []
    for connection in connections[1:]:
        pid = os.fork()
        if pid == 0:  # the forked process serves this share, then leaves without cleanup
            _serve(connection)
            os._exit(0)
        children.append(pid)
        connection.close()
    _serve(connections[0])
    for pid in children:
        os.waitpid(pid, 0)


def _warm_up() -> None:
    """Draw a small figure of the parts the figures use (ticks, a legend, a colour bar, an
    image, the painter): matplotlib's first drawing imports its modules, loads fonts and builds
    caches, paid here while the run solves instead of after it."""
    figure = new_figure(size=(2.0, 1.5))
    ax = figure.add_subplot()
    ax.plot([0, 1], [1, 10], label="curve")
    ax.set_yscale("log")
    ax.set_title("title")
    ax.legend(fontsize="small")
    figure.suptitle("x", fontsize="medium")
    points = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    picture = render(points, [[0, 1, 2]], [[0.5, 0.5, 0.5]], Camera.fit(points, (0, -90), 8, 8))
    figure.figimage(picture)
    from matplotlib.cm import ScalarMappable

    figure.colorbar(ScalarMappable(), ax=ax, label="|chi1 - P|")
    figure.canvas.draw()


def _own_group(pid: int = 0) -> None:
    """Make the leader (``pid``; 0: this process) lead a process group of its own, which its
    sibling joins by being forked from it, so that :meth:`ParallelFigures.close` can stop both
    at once. Both sides call it: whichever runs first wins, the other finds it done."""
    try:
        os.setpgid(pid, 0)
    except (PermissionError, ProcessLookupError):  # done already, or the process has left
        pass


def _serve(connection) -> None:
    """Draw what each job on ``connection`` asks until told to stop (or the main process ends).
    The jobs of one arrays file share one :class:`~dynnet.files.run_files.RunFiles` (read once, as
    :func:`~dynnet.drawing.write_figures` shares it between its figures)."""
    read = (None, None)
    while True:
        try:
            job = connection.recv()
        except (EOFError, OSError):  # the main process is gone
            return
        if job is None:
            return
        report, file, directory, names = job
        try:
            if not Path(directory).is_dir():
                raise FileNotFoundError(f"{directory}: the results directory is gone")
            if read[0] != (file, directory):
                with np.load(file, allow_pickle=False) as stored:  # ParallelFigures._arrays_file's
                    arrays = {name: stored[name] for name in stored.files}
                data = RunFiles(report=report, arrays=arrays, meshes={}, directory=Path(directory))
                read = ((file, directory), data)
            written = figures.write_figures(read[1], directory, names)
            connection.send(("ok", sorted(written)))
        except BaseException as error:  # noqa: BLE001 - reported to the main process
            connection.send(("error", f"{type(error).__name__}: {error}",
                             traceback.format_exc()))  # fmt: skip


class ParallelFigures:
    """``processes`` figure processes, forked now; :meth:`start` gives them a run's results,
    :meth:`wait` returns the files written. A context manager (:meth:`close` on exit).

    ``write_results(..., figures=ParallelFigures())`` uses it in place of drawing in process.
    """

    def __init__(self, processes: int = PROCESSES):
        context = multiprocessing.get_context("fork")
        pipes = [context.Pipe() for _ in range(processes)]
        self._connections = [parent for parent, _ in pipes]
        #: the processes drawing (a job sent, its reply not read) and the figures still to hand out
        self._pending = []
        self._queue: list[tuple] = []
        self._written: list[str] = []
        self._jobs = 0
        #: a directory of our own beside the results: the jobs' files, the early figures
        self._scratch: Path | None = None
        self._early = False
        self._directory: Path | None = None
        self._process = context.Process(target=_lead, args=([child for _, child in pipes],),
                                        daemon=True, name="dynnet-figures")  # fmt: skip
        blocked = signal.pthread_sigmask(signal.SIG_BLOCK, _SIGNALS)  # held until we unblock
        ours = gc.get_freeze_count() == 0  # else whoever froze before unfreezes (dynnet.cli)
        gc.freeze()  # the objects the process inherits: out of its collections' reach
        try:
            self._process.start()
        finally:
            if ours:
                gc.unfreeze()
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
        _own_group(self._process.pid)
        for _, child in pipes:
            child.close()

    def start_early(self, network, directory: Path) -> None:
        """Hand the first process the figures of :data:`EARLY`, which need only the network at
        rest (drawn while the run solves); ``directory`` is where the results will be written
        (a temporary directory of its own until then)."""
        early = {
            "rest_positions": np.asarray(network.rest_positions, dtype=np.float64),
            "faces": np.asarray(network.faces, dtype=np.int64).reshape(-1, 3),
            "face_object": np.asarray(network.face_object, dtype=np.int64),
            "object_names": np.asarray(network.names, dtype=str),
            "object_index": np.asarray(network.object_index, dtype=np.int64),
            "status": np.asarray(network.status, dtype=np.int64),
        }
        early["positions"] = early["rest_positions"]
        scratch = self._scratch_in(Path(directory))
        self._send(self._connections[0], ({}, self._arrays_file(early), str(scratch), EARLY))
        self._early = True

    def start(self, report: dict, arrays: dict, directory: Path) -> None:
        """Hand the figures of these results to the processes, one each to those free; the rest
        go out in :meth:`wait` as they finish (not waiting here)."""
        self._directory = directory
        names = LATE if self._early else LATE + EARLY  # no start_early: EARLY drawn now too
        self._scratch_in(Path(directory).absolute().parent)
        file = self._arrays_file(arrays)
        self._queue = [(report, file, str(directory), (name,)) for name in names]
        for connection in list(self._pending):  # done with scene_before.png already?
            if connection.poll():
                self._collect(connection)
        for connection in self._connections:
            if connection not in self._pending and self._queue:
                self._send(connection, self._queue.pop(0))

    def _scratch_in(self, parent: Path) -> Path:
        """The directory of our own (made in ``parent`` the first time)."""
        if self._scratch is None:
            parent.mkdir(parents=True, exist_ok=True)
            self._scratch = Path(tempfile.mkdtemp(prefix=".dynnet-figures-", dir=parent))
        return self._scratch

    def _arrays_file(self, arrays: dict) -> str:
        """``arrays`` written to a new file in the scratch directory (a job names it: the
        message itself stays small)."""
        self._jobs += 1
        file = self._scratch / f"arrays-{self._jobs}.npz"
        np.savez(file, **arrays)
        return str(file)

    def _send(self, connection, job: tuple) -> None:
        """Send ``connection``'s process ``job``: ``(report, arrays file, directory, names)``."""
        try:
            connection.send(job)
        except OSError as error:
            raise FigureProcessError(f"a figure process died: {error!r}") from None
        self._pending.append(connection)

    def wait(self) -> list[str]:
        """The file names written by the jobs :meth:`start` gave, each remaining figure handed
        to the first process free; raises :class:`FigureProcessError` if a process failed or
        died."""
        while self._pending:
            for connection in multiprocessing.connection.wait(self._pending):
                self._collect(connection)
                if self._queue:
                    self._send(connection, self._queue.pop(0))
        written, self._written = self._written, []
        if self._early:  # drawn before the directory existed: moved into it
            for name in EARLY:
                os.replace(self._scratch / name, Path(self._directory) / name)
        self._remove_scratch()
        return sorted(written)

    def _collect(self, connection) -> None:
        """Read the reply of ``connection``'s process to its job: the files it wrote."""
        try:
            reply = connection.recv()
        except (EOFError, OSError) as error:
            raise FigureProcessError(f"a figure process died: {error!r}") from None
        if reply[0] != "ok":
            raise FigureProcessError(f"drawing the figures failed: {reply[1]}\n{reply[2]}")
        self._written.extend(reply[1])
        self._pending.remove(connection)

    def _remove_scratch(self) -> None:
        if self._scratch is not None:
            shutil.rmtree(self._scratch, ignore_errors=True)
        self._scratch, self._early = None, False

    def close(self) -> None:
        """Stop the processes: at once if they are still drawing (a failed or interrupted write
        is being cleaned up), else when they have read the stop."""
        drawing = bool(self._pending)
        self._pending, self._queue, self._written = [], [], []
        self._remove_scratch()
        if drawing:  # both, at once: nothing more may be written into the directory
            try:
                os.killpg(self._process.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        for connection in self._connections:
            try:
                connection.send(None)
            except (BrokenPipeError, OSError):
                pass
            connection.close()  # a process still drawing finds its pipe closed and leaves
        self._connections = []
        self._process.join(timeout=1.0)
        if self._process.is_alive():
            self._process.kill()
            self._process.join()

    def __enter__(self) -> ParallelFigures:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
