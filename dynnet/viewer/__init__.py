"""An interactive viewer of a saved run: one self-contained HTML file (``dynnet view DIR``).

The page holds everything inline (its script, its style and the data: no network access when it
is opened): the objects' surfaces before and after and, with a trace (``trace.npz``), at every
recorded round, drawn by a small software renderer (z-buffer on a 2D canvas) in ``viewer.js``;
the network's nodes and edges (section 2.3-2.4) as an optional layer over them. A slider runs
over the rounds; a click on a vertex shows its state (id, object, status, ``chi1``, ``#chi2``,
``chi3``, depth, contact force, force). The arrays are float32 / int little-endian,
gzip-compressed and base64-encoded (decoded in the page by the browser's own
``DecompressionStream``). The page says "loading" until it has drawn, then sets
``<body data-ready="true">`` (what a screenshot waits for).

The starting view (:data:`VIEW_KEYS`: objects hidden, colouring, round, selected node, the
network layer) comes from the ``view`` given to :func:`viewer_html` (held in the page, for pages
shown without a URL, such as an iframe's ``srcdoc``) and from the URL's query
(``view.html?hide=cube&colour=depth&round=20&node=893&network=1``), the URL winning.

``window.dynnetViewer`` in the page: ``ready`` (a Promise), ``project(i)`` (page coordinates of
node ``i`` in the current view), ``visible(i)``, ``select(i)``, ``setFrame(k)``, ``frames``,
``setNetwork(on)``, ``layer`` (what the network layer drew: nodes, internal and external edges).
"""

from __future__ import annotations

import base64
import gzip
import json
from importlib import resources
from pathlib import Path

import numpy as np

from dynnet.drawing._canvas import as_results
from dynnet.drawing.rounds import full_positions, load_trace
from dynnet.errors import InputError
from dynnet.files.atomic import write_atomically
from dynnet.files.per_node import node_state
from dynnet.files.trace import TRACE_FILE

__all__ = [
    "COLOURINGS", "VALUE_BUDGET", "VIEWER_FILE", "VIEW_KEYS", "check_view", "viewer_data",
    "viewer_html", "write_viewer",
]  # fmt: skip

VIEWER_FILE = "view.html"
#: at most this many (surface vertex, frame) pairs are embedded (about 15 bytes each on the
#: page): a longer trace is thinned to fit
VALUE_BUDGET = 4_000_000
#: the colourings of the page's "colour" menu
COLOURINGS = ("object", "displacement", "depth")
#: the keys of a starting view: objects hidden (names), colouring, round (an int, "before" or
#: "after"), selected node id, network layer on
VIEW_KEYS = ("hide", "colour", "round", "node", "network")


def _packed(array: np.ndarray, dtype: str) -> dict:
    """An array as ``{"dtype", "shape", "data"}``, data base64(gzip(little-endian bytes))."""
    array = np.ascontiguousarray(np.asarray(array).astype(np.dtype(dtype).newbyteorder("<")))
    raw = gzip.compress(array.tobytes(), compresslevel=6, mtime=0)
    return {"dtype": dtype, "shape": list(array.shape), "data": base64.b64encode(raw).decode()}


def _final_state(res) -> dict:
    """The state of every node after the run, from ``state.npz`` (NaN where not saved)."""
    n = len(res["status"])
    state = node_state(res.arrays)  # the depth every output shows
    return {"chi1": res.positions, "chi2_count": state["chi2_count"], "depth": state["depth"],
            "contact_force": state["contact_force"], "force": np.full((n, 3), np.nan),
            "chi3": int(res["chi3"].max(initial=0))}  # fmt: skip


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
    # the network layer: the nodes off the surface too, indexed after the surface vertices
    interior = np.setdiff1d(np.arange(n), ids)
    layer = np.concatenate((ids, interior))
    local_of = np.empty(n, dtype=np.int64)
    local_of[layer] = np.arange(n)
    pairs = res["correspondences"].reshape(-1, 2)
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
        "eps1": res.report.get("eps1"),
        "interior_ids": _packed(interior, "int32"),
        "interior_object": _packed(res["object_index"][interior], "int32"),
        "interior_status": _packed(res["status"][interior], "int32"),
        "interior_chi1": _packed(
            np.swapaxes(np.asarray(states["chi1"])[:, interior], 0, 1), "float32"
        ),  # fmt: skip
        "internal_edges": _packed(local_of[res["internal_edges"].reshape(-1, 2)], "int32"),
        "external_edges": _packed(local_of[pairs], "int32"),
    }


def check_view(data: dict, view: dict | None) -> dict:
    """``view`` (keys of :data:`VIEW_KEYS`) checked against the page's ``data``
    (:func:`viewer_data`): objects named in ``hide`` exist, ``colour`` is one of
    :data:`COLOURINGS`, ``round`` is ``"before"``, ``"after"`` or a round the page holds,
    ``node`` a surface vertex. Returns it JSON-ready; InputError naming what is wrong."""
    if view is None:
        return {}
    if not isinstance(view, dict):
        raise InputError(f"view: {type(view).__name__}, must be a dict with keys of {VIEW_KEYS}")
    unknown = sorted(set(view) - set(VIEW_KEYS))
    if unknown:
        raise InputError(f"view: unknown key(s) {unknown}; the keys are {', '.join(VIEW_KEYS)}")
    out = {}
    hide = view.get("hide")
    if hide is not None:
        hide = [hide] if isinstance(hide, str) else list(hide)
        missing = [name for name in hide if name not in data["names"]]
        if missing:
            raise InputError(f"view hide = {missing}: no such object; the objects are "
                             f"{', '.join(data['names'])}")  # fmt: skip
        out["hide"] = hide
    colour = view.get("colour")
    if colour is not None:
        if colour not in COLOURINGS:
            raise InputError(f"view colour = {colour!r}: must be one of {', '.join(COLOURINGS)}")
        out["colour"] = colour
    chosen = view.get("round")
    if chosen is not None:
        rounds = [f["round"] for f in data["frames"] if f["round"] is not None]
        if chosen not in ("before", "after"):
            try:
                chosen = int(chosen)
            except (TypeError, ValueError):
                raise InputError(f"view round = {chosen!r}: must be a round number, 'before' or "
                                 "'after'") from None  # fmt: skip
            if chosen not in rounds:
                held = f"{rounds[0]}..{rounds[-1]}" if rounds else "none (no trace)"
                raise InputError(f"view round = {chosen}: not recorded in the page; its "
                                 f"rounds: {held} ({len(rounds)} records), or 'before' / "
                                 "'after'")  # fmt: skip
        out["round"] = chosen
    node = view.get("node")
    if node is not None:
        ids = _unpacked(data["ids"])
        if not isinstance(node, (int, np.integer)) or int(node) not in set(ids.tolist()):
            raise InputError(f"view node = {node!r}: not a surface vertex of the run (the page "
                             f"shows vertices {int(ids.min())}..{int(ids.max())} on the "
                             "surfaces)")  # fmt: skip
        out["node"] = int(node)
    if view.get("network") is not None:
        out["network"] = bool(view["network"])
    return out


def _unpacked(packed: dict) -> np.ndarray:
    raw = gzip.decompress(base64.b64decode(packed["data"]))
    return np.frombuffer(raw, dtype=np.dtype(packed["dtype"]).newbyteorder("<"))


def viewer_html(directory, *, view: dict | None = None) -> str:
    """The whole page for a results directory (see :func:`viewer_data`); ``view`` is its
    starting view (:data:`VIEW_KEYS`, checked by :func:`check_view`), which the URL's query
    parameters override."""
    assets = resources.files("dynnet.viewer")
    page = (assets / "viewer.html").read_text(encoding="utf-8")
    script = (assets / "viewer.js").read_text(encoding="utf-8")
    data = viewer_data(directory)
    start = json.dumps(check_view(data, view), separators=(",", ":"))
    data = json.dumps(data, separators=(",", ":"), allow_nan=False)
    title = Path(directory).absolute().name
    return (page.replace("{{TITLE}}", title.replace("<", "&lt;"))
            .replace("{{VIEW}}", start.replace("</", "<\\/"))
            .replace("{{DATA}}", data.replace("</", "<\\/"))
            .replace("{{SCRIPT}}", script))  # fmt: skip


def write_viewer(directory, out=None, *, view: dict | None = None) -> Path:
    """Write the viewer of a results directory to ``out`` (default ``DIR/view.html``),
    atomically, opening on ``view`` (see :func:`viewer_html`). Returns the path."""
    out = Path(directory) / VIEWER_FILE if out is None else Path(out)
    html = viewer_html(directory, view=view)
    write_atomically(out, lambda tmp: tmp.write_text(html, encoding="utf-8"))
    return out
