"""An interactive viewer of a saved run: one self-contained HTML file (``dynnet view DIR``).

The page holds everything inline (its script, its style and the data: no network access when it
is opened): the objects' surfaces before and after and, with a trace (``trace.npz``), at every
recorded round, drawn by a small software renderer (z-buffer on a 2D canvas) in ``viewer.js``.
A slider runs over the rounds; a click on a vertex shows its state (id, object, status,
``chi1``, ``#chi2``, ``chi3``, depth, contact force, force). The arrays are float32 / int
little-endian, gzip-compressed and base64-encoded (decoded in the page by the browser's own
``DecompressionStream``).

``window.dynnetViewer`` in the page: ``ready`` (a Promise), ``project(i)`` (page coordinates of
node ``i`` in the current view), ``visible(i)``, ``select(i)``, ``setFrame(k)``, ``frames``.
"""

from __future__ import annotations

import base64
import gzip
import json
from importlib import resources
from pathlib import Path

import numpy as np

from dynnet.atomic import write_atomically
from dynnet.errors import InputError

__all__ = ["VALUE_BUDGET", "VIEWER_FILE", "viewer_data", "viewer_html", "write_viewer"]

VIEWER_FILE = "view.html"
#: at most this many (surface vertex, frame) pairs are embedded (about 15 bytes each on the
#: page): a longer trace is thinned to fit
VALUE_BUDGET = 4_000_000


def _packed(array: np.ndarray, dtype: str) -> dict:
    """An array as ``{"dtype", "shape", "data"}``, data base64(gzip(little-endian bytes))."""
    array = np.ascontiguousarray(np.asarray(array).astype(np.dtype(dtype).newbyteorder("<")))
    raw = gzip.compress(array.tobytes(), compresslevel=6, mtime=0)
    return {"dtype": dtype, "shape": list(array.shape), "data": base64.b64encode(raw).decode()}


def _final_state(res) -> dict:
    """The state of every node after the run, from ``state.npz`` (NaN where not saved)."""
    from dynnet.drawing._canvas import final_depth

    n = len(res["status"])
    chi2 = np.bincount(res["correspondences"].reshape(-1, 2)[:, 0], minlength=n)
    depth = final_depth(res)
    contact = np.zeros(n)
    if "contact_vertices" in res.arrays:
        contact[res["contact_vertices"]] = res["contact_forces"]
    return {"chi1": res.positions, "chi2_count": chi2, "depth": depth, "contact_force": contact,
            "force": np.full((n, 3), np.nan), "chi3": int(res["chi3"].max(initial=0))}  # fmt: skip


def _kept_records(count: int, most: int) -> np.ndarray:
    """Indices of at most ``most`` (>= 2) of ``count`` records, evenly spread, first and last
    always kept."""
    if count <= most:
        return np.arange(count)
    return np.unique(np.round(np.linspace(0, count - 1, most)).astype(np.int64))


def viewer_data(directory, *, budget: int = VALUE_BUDGET) -> dict:
    """The data the page embeds, as a JSON-ready dict: surface vertices (node ids), faces in
    those local ids, objects, status, and per frame (the rest positions, then the trace's
    rounds, or without a trace the final state) the positions and states of the surface
    vertices, node-major (``[vertex, frame]``); -1 and NaN where a value was not recorded.

    When the trace has more than ``budget`` (surface vertex, round) pairs, the rounds shown are
    thinned evenly (first and last kept) and the page says so."""
    from dynnet.drawing._canvas import as_results
    from dynnet.drawing.rounds import full_positions, load_trace
    from dynnet.results import TRACE_FILE

    res = as_results(directory)
    faces = res["faces"].reshape(-1, 3)
    if not len(faces):
        raise InputError(f"{str(directory)!r}: the run has no surface faces to show")
    ids = np.unique(faces)
    local = np.searchsorted(ids, faces)
    n = len(res["status"])
    trace_file = Path(directory) / TRACE_FILE
    note = ""
    if trace_file.is_file():
        trace = load_trace(trace_file)
        try:
            chi1 = full_positions(trace, n)
        except InputError as error:
            trace, note = None, f"The trace is not shown: {error}."
    else:
        trace = None
        note = ("No trace in this directory: before and after only (dynnet run records one "
                "unless --trace none).")  # fmt: skip
    # the first frame: the rest positions P, before the initialisation (2.10) corrects them
    before = {"chi1": res.rest_positions, "chi2_count": np.full(n, -1),
              "depth": np.full(n, np.nan), "contact_force": np.full(n, np.nan),
              "force": np.full((n, 3), np.nan)}  # fmt: skip
    frames = [{"label": "before (rest positions P)", "round": None}]
    if trace is not None:
        kept = _kept_records(len(trace.rounds), max(2, budget // len(ids) - 1))
        if len(kept) < len(trace.rounds):
            note = (f"{len(kept)} of the trace's {len(trace.rounds)} records are shown, evenly "
                    "spread, to keep the page small.")  # fmt: skip
        frames += [{"label": f"round {int(t)}", "round": int(t)} for t in trace.rounds[kept]]
        frames[-1]["label"] += " (after)"
        recorded = {"chi1": chi1[kept], "chi2_count": trace.chi2_count[kept],
                    "depth": trace.depth[kept], "contact_force": trace.contact_force[kept],
                    "force": trace.force[kept]}  # fmt: skip
        states = {k: np.concatenate((before[k][None], recorded[k])) for k in before}
        chi3 = np.concatenate(([-1], trace.chi3[kept]))
    else:
        final = _final_state(res)
        frames.append({"label": f"after (round {res.report.get('rounds')})", "round": None})
        states = {k: np.stack((before[k], final[k])) for k in before}
        chi3 = np.array([-1, final["chi3"]])
    by_vertex = {k: np.swapaxes(np.asarray(v)[:, ids], 0, 1) for k, v in states.items()}
    return {
        "names": list(res.names),
        "status_of_run": res.report.get("status"),
        "rounds_of_run": res.report.get("rounds"),
        "note": note,
        "has_trace": trace is not None,
        "frames": frames,
        "ids": _packed(ids, "int32"),
        "faces": _packed(local, "int32"),
        "object": _packed(res["object_index"][ids], "int32"),
        "status": _packed(res["status"][ids], "int32"),
        "rest": _packed(res.rest_positions[ids], "float32"),
        "chi1": _packed(by_vertex["chi1"], "float32"),
        "force": _packed(by_vertex["force"], "float32"),
        "depth": _packed(by_vertex["depth"], "float32"),
        "contact_force": _packed(by_vertex["contact_force"], "float32"),
        "chi2_count": _packed(by_vertex["chi2_count"], "int32"),
        "chi3": _packed(chi3, "int32"),
    }


def viewer_html(directory) -> str:
    """The whole page for a results directory (see :func:`viewer_data`)."""
    assets = resources.files("dynnet.viewer")
    page = (assets / "viewer.html").read_text(encoding="utf-8")
    script = (assets / "viewer.js").read_text(encoding="utf-8")
    data = json.dumps(viewer_data(directory), separators=(",", ":"), allow_nan=False)
    title = Path(directory).absolute().name
    return (page.replace("{{TITLE}}", title.replace("<", "&lt;"))
            .replace("{{DATA}}", data.replace("</", "<\\/"))
            .replace("{{SCRIPT}}", script))  # fmt: skip


def write_viewer(directory, out=None) -> Path:
    """Write the viewer of a results directory to ``out`` (default ``DIR/view.html``),
    atomically. Returns the path."""
    out = Path(directory) / VIEWER_FILE if out is None else Path(out)
    html = viewer_html(directory)
    write_atomically(out, lambda tmp: tmp.write_text(html, encoding="utf-8"))
    return out
