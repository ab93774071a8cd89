"""A run in a notebook: the viewer inline, and a progress bar for :func:`dynnet.run`.

:func:`show` puts the self-contained viewer of ``dynnet view`` (:func:`dynnet.viewer.viewer_html`)
into a notebook cell as an ``<iframe srcdoc=...>``: the page, its script and its data are inside
the cell's output, so nothing is served and nothing is fetched; the slider runs over the traced
rounds and a click on a vertex shows its state, as in the file ``dynnet view`` writes. The output
survives the notebook's HTML export (``jupyter nbconvert --to html``) and the docs site.

:class:`NotebookProgress` is a ``callback`` for :func:`dynnet.run` that draws an HTML progress bar
in the cell that runs it (one display updated in place), and nothing outside a notebook.

Examples
--------
>>> import dynnet
>>> from dynnet.testing.scenes import two_boxes
>>> result = dynnet.run(dynnet.DynamicNetwork.from_meshes(two_boxes()), engine="vectorized",
...                     trace=dynnet.Trace())
>>> inline = show(result)
>>> html = inline._repr_html_()
>>> "<iframe" in html and "srcdoc=" in html and "https://" not in html
True
"""

from __future__ import annotations

import html
import os
import shutil
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

__all__ = ["InlineViewer", "NotebookProgress", "show"]

#: the iframe's height in CSS pixels: the viewer's 640-pixel canvas, its title and margins
IFRAME_HEIGHT = 760
#: its width: the 860-pixel canvas, the 330-pixel side panel, the gaps and margins
IFRAME_WIDTH = 1240


class InlineViewer:
    """The viewer of one run as notebook output (``_repr_html_``); ``html`` is the whole page."""

    def __init__(self, page: str, height: int = IFRAME_HEIGHT):
        self.html = page
        self.height = int(height)

    def _repr_html_(self) -> str:
        # the page is as wide as its canvas and side panel: a narrower cell scrolls sideways
        return (
            '<div style="overflow-x: auto; max-width: 100%">'
            f'<iframe class="dynnet-viewer" srcdoc="{html.escape(self.html, quote=True)}" '
            f'style="width: {IFRAME_WIDTH}px; max-width: none; height: {self.height}px; '
            'border: 0" sandbox="allow-scripts" title="dynnet viewer"></iframe></div>'
        )

    def __repr__(self) -> str:
        return f"InlineViewer({len(self.html)} characters, height={self.height})"


@contextmanager
def _results_directory(source):
    """A results directory holding ``source``: the path itself, a loaded Results' directory, or
    a temporary one written for a run (or Results) held in memory, removed afterwards."""
    import json

    import numpy as np

    from dynnet.files.run_files import REPORT, STATE, RunFiles, write_run_files

    if isinstance(source, (str, os.PathLike)):
        yield Path(source)
        return
    if isinstance(source, RunFiles) and source.directory is not None:
        yield source.directory
        return
    if not isinstance(source, RunFiles) and not (hasattr(source, "network")
                                                and hasattr(source, "history")):  # fmt: skip
        raise TypeError(f"source: {type(source).__name__} is not a RunResult, Results or a "
                        "results directory")  # fmt: skip
    scratch = Path(tempfile.mkdtemp(prefix="dynnet-show-"))
    try:
        run_dir = scratch / "run"
        if isinstance(source, RunFiles):
            run_dir.mkdir()
            np.savez(run_dir / STATE, **source.arrays)
            (run_dir / REPORT).write_text(json.dumps(source.report, allow_nan=False))
        else:
            write_run_files(source, None, run_dir, float("nan"))
        yield run_dir
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def show(source, *, height: int = IFRAME_HEIGHT) -> InlineViewer:
    """The viewer of a run, shown inline in a notebook cell (the last expression of the cell,
    or ``IPython.display.display(show(...))``).

    Parameters
    ----------
    source : RunResult, Results or path
        A run in memory (its trace, if it recorded one, gives the rounds), a loaded
        :class:`~dynnet.files.results.Results` or a results directory (``trace.npz`` in it gives the
        rounds; without one the viewer shows before and after and says so).
    height : int
        The frame's height in CSS pixels.
    """
    from dynnet.viewer import viewer_html

    with _results_directory(source) as directory:
        return InlineViewer(viewer_html(directory), height)


def _in_notebook() -> bool:
    """Whether an IPython kernel (a notebook's) runs this code: its display machinery is used
    only then."""
    import sys

    shell = sys.modules.get("IPython")
    if shell is None:
        return False
    ip = shell.get_ipython()
    return ip is not None and type(ip).__name__ == "ZMQInteractiveShell"


class NotebookProgress:
    """A ``callback`` for :func:`dynnet.run` (and ``dynnet.Scheduler``) drawing a progress bar in
    the notebook cell that runs it: round out of ``max_rounds``, max penetration and max force
    (section 2.12's measures), elapsed time. One display, updated at most 10 times a second and
    once more by :meth:`close`. Outside a notebook it draws nothing.

    >>> progress = NotebookProgress(max_rounds=100)
    >>> progress.line(40, 0.5, 0.25, 1.0)
    'round 40/100  max penetration 0.5  max force 0.25  1.0 s'
    """

    def __init__(self, max_rounds: int | None = None, label: str = "dynnet.run"):
        self.max_rounds = max_rounds
        self.label = label
        self.start = time.perf_counter()
        self.last = 0.0
        self.record = None
        self._handle = None
        self.active = _in_notebook()

    def line(self, round: int, penetration: float, force: float, seconds: float) -> str:
        """The text beside the bar."""
        limit = f"/{self.max_rounds}" if self.max_rounds is not None else ""
        return (f"round {round}{limit}  max penetration {penetration:.4g}  max force "
                f"{force:.4g}  {seconds:.1f} s")  # fmt: skip

    def _html(self, done: bool) -> str:
        r = self.record
        text = self.line(r.round, r.max_penetration, r.max_force, time.perf_counter() - self.start)
        most = self.max_rounds or max(r.round, 1)
        value = most if done else min(r.round, most)
        if done:
            text += f"  ({self.label}: done)"
        return (f'<div class="dynnet-progress"><progress value="{value}" '
                f'max="{most}" style="width: 40%"></progress> '
                f"<code>{html.escape(text)}</code></div>")  # fmt: skip

    def __call__(self, record) -> None:
        self.record = record
        now = time.perf_counter()
        if not self.active or now - self.last < 0.1:
            return
        self.last = now
        self._show(done=False)

    def _show(self, done: bool) -> None:
        from IPython.display import HTML, display

        if self._handle is None:
            self._handle = display(HTML(self._html(done)), display_id=True)
        else:
            self._handle.update(HTML(self._html(done)))

    def close(self) -> None:
        """Show the last round reached (the bar full)."""
        if self.active and self.record is not None:
            self._show(done=True)

    def __enter__(self) -> NotebookProgress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
