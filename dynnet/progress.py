"""Progress of the command's long operations on a terminal: one line on stderr, overwritten.

The ``dynnet`` command shows progress only where someone watches it: on a terminal, unless
``--quiet`` or the environment says it runs in CI (``CI`` set to anything but ``0`` / ``false``,
as CI services set it). Library code never prints; it takes a ``progress(done, total)`` callback
(e.g. :func:`dynnet.files.vtk_export.write_vtu`), which :class:`TerminalProgress` is. An operation
that cannot count its steps (building the viewer's page) shows the time it has taken so far
(:meth:`TerminalProgress.ticking`). In a notebook, :class:`dynnet.notebook.NotebookProgress`
draws the bar of :func:`dynnet.run`.

>>> import io
>>> wanted(io.StringIO(), environ={})
False
>>> stream = io.StringIO()
>>> bar = TerminalProgress(stream, "export", active=True)
>>> bar(3, 12); bar.close()
>>> stream.getvalue().split("\\r")[1].strip()
'export: 3/12 (25 %)  0.0 s'
"""

from __future__ import annotations

import os
import threading
import time
from contextlib import contextmanager

__all__ = ["TerminalProgress", "in_ci", "wanted"]


def in_ci(environ=None) -> bool:
    """Whether the environment says CI (``CI`` set and not ``0`` / ``false`` / empty)."""
    value = (os.environ if environ is None else environ).get("CI", "")
    return value.strip().lower() not in ("", "0", "false", "no")


def wanted(stream, environ=None) -> bool:
    """Progress is shown on ``stream`` only when it is a terminal and not in CI."""
    isatty = getattr(stream, "isatty", None)
    return bool(isatty and isatty()) and not in_ci(environ)


class TerminalProgress:
    """``progress(done, total)``: ``label: done/total (p %)  seconds`` on one self-overwriting
    line, at most 10 updates a second; :meth:`close` clears it. Draws nothing unless ``active``
    (default: :func:`wanted` of the stream)."""

    def __init__(self, stream, label: str, *, active: bool | None = None):
        self.stream = stream
        self.label = label
        self.active = wanted(stream) if active is None else active
        self.start = time.perf_counter()
        self.last = -1.0
        self.width = 0
        self._lock = threading.Lock()

    def _write(self, text: str) -> None:
        with self._lock:
            prefix = f"{self.label}: " if self.label else ""
            line = f"{prefix}{text}  {time.perf_counter() - self.start:.1f} s"
            self.width = max(self.width, len(line))
            self.stream.write("\r" + line.ljust(self.width))
            self.stream.flush()

    def show(self, text: str, *, last: bool = False) -> None:
        """Show ``text`` (then the seconds so far), at most 10 times a second unless ``last``."""
        if not self.active:
            return
        now = time.perf_counter()
        if now - self.last < 0.1 and not last:
            return
        self.last = now
        self._write(text)

    def __call__(self, done: int, total: int | None = None) -> None:
        share = f" ({100 * done // total} %)" if total else ""
        self.show(f"{done}/{total}{share}" if total else f"{done}", last=done == total)

    @contextmanager
    def ticking(self, what: str, every: float = 0.25):
        """Show ``what`` and the seconds it has taken, every ``every`` s, until the block ends."""
        if not self.active:
            yield self
            return
        stop = threading.Event()

        def tick() -> None:
            while not stop.wait(every):
                self._write(what)

        self._write(what)
        thread = threading.Thread(target=tick, daemon=True)
        thread.start()
        try:
            yield self
        finally:
            stop.set()
            thread.join()
            self.close()

    def close(self) -> None:
        """Clear the line (the command's own output follows)."""
        if self.active and self.width:
            self.stream.write("\r" + " " * self.width + "\r")
            self.stream.flush()
            self.width = 0
