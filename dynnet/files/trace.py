"""A run's trace: the state of chosen nodes at every (or every ``every``-th) round.

The contract with its readers (the viewer, the animation) is docs/inspection.md's "The trace file".
The scheduler calls :meth:`Trace.begin` when it initialises (section 2.10) and :meth:`Trace.record`
each time it evaluates a state (section 2.12's test), before the transition of that round; records
are copies of the engine's arrays (``engine.positions()``, ``engine.correspondences``,
``engine.contact_forces``) and of the total force the round uses, so both engines are traced the
same way and the vectorised engine needs no per-node Python loop.

Examples
--------
>>> import numpy as np, dynnet
>>> from dynnet.files.trace import Trace
>>> P = np.zeros((5, 3)); P[:, 0] = [0.0, 1.0, 2.0, 1.6, 2.6]
>>> net = dynnet.DynamicNetwork.from_arrays(P, [0, 0, 0, 1, 1], [0, 1, 1, 1, 0],
...     [[0, 1], [1, 2], [3, 4]], [dynnet.Material(1.0), dynnet.Material(2.0)])
>>> Cv = lambda x: {2: [3], 3: [2]} if x[2, 0] > x[3, 0] else {}
>>> trace = Trace(nodes=[2, 3])
>>> result = dynnet.run(net, Cv, mode="paper", alpha=0.5, max_rounds=3, trace=trace)
>>> trace
Trace(2 nodes, 4 records: rounds 0..3, every 1)
>>> trace.chi1[:, :, 0].round(4)
array([[1.7333, 1.7333],
       [1.6667, 1.7   ],
       [1.6778, 1.6778],
       [1.6556, 1.6667]])
>>> trace.node(2).chi2_count
array([1, 0, 1, 0])
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dynnet import vocabulary
from dynnet.errors import InputError, require
from dynnet.files.atomic import write_atomically
from dynnet.inspection import Inspectable, Table, elide, fields, format_value
from dynnet.inspection import jsonable as _jsonable

__all__ = ["TRACE_FILE", "NodeHistory", "Trace", "default_every"]

#: the trace file of ``dynnet run --trace`` in a results directory (:mod:`dynnet.files.results`)
TRACE_FILE = "trace.npz"

#: the arrays of a trace file and their dtypes (the contract)
ARRAYS = {
    "rounds": np.int64, "nodes": np.int64, "objects": np.int64, "status": np.int8,
    "chi1": np.float64, "force": np.float64, "depth": np.float64, "chi2_count": np.int64,
    "contact_force": np.float64, "alpha": np.float64, "chi3": np.int64,
}  # fmt: skip
#: networks up to this many nodes are traced every round by default
FULL_TRACE_NODES = 20_000
#: above it, the default thins the rounds to keep about this many node records
TRACE_BUDGET = FULL_TRACE_NODES * 1000
#: the bytes a trace may hold in memory by default: beyond, it keeps every other record and
#: records half as often (72 bytes a node and record: 256 MB is 3.5 million node records, the
#: paper's scene for 1,100 rounds)
TRACE_MEMORY = 256 * 2**20
#: bytes of one node in one record: chi1 and force (3 floats each), depth, #chi2, contact force
_RECORD_BYTES = 8 * (3 + 3 + 1 + 1 + 1)
#: the per-node columns of the CSV export, in order
CSV_COLUMNS = ("round", "node", "object", "status", "x", "y", "z", "fx", "fy", "fz", "depth",
               "chi2_count", "contact_force", "alpha", "chi3")  # fmt: skip


def default_every(n_nodes: int, max_rounds: int) -> int:
    """``every`` of the default trace: 1 up to 20,000 nodes, else ``ceil(N R / 2e7)``.

    >>> default_every(3236, 1000), default_every(100_000, 1000)
    (1, 5)
    """
    if n_nodes <= FULL_TRACE_NODES:
        return 1
    return max(1, math.ceil(n_nodes * max(max_rounds, 1) / TRACE_BUDGET))


@dataclass(frozen=True, eq=False)
class NodeHistory(Inspectable):
    """One node's traced state, one entry per record (:meth:`Trace.node`)."""

    node: int
    object: int
    status: int
    rounds: np.ndarray
    chi1: np.ndarray
    force: np.ndarray
    depth: np.ndarray
    chi2_count: np.ndarray
    contact_force: np.ndarray
    alpha: np.ndarray
    chi3: np.ndarray
    #: the object's name and the node's rest position ``P`` (section 2.5), when known
    object_name: str = ""
    rest_position: np.ndarray | None = None

    def rows(self) -> list[list]:
        """``[round, x, y, z, |F|, depth, #chi2, lambda, alpha]`` per record."""
        magnitude = np.linalg.norm(self.force, axis=1)
        return [
            [int(r), *self.chi1[k], magnitude[k], self.depth[k], int(self.chi2_count[k]),
             self.contact_force[k], self.alpha[k]]
            for k, r in enumerate(self.rounds)
        ]  # fmt: skip

    def _tables(self) -> list[Table]:
        status = vocabulary.MOBILE if self.status else vocabulary.FIXED
        name = self.object_name or f"object {self.object}"
        rest = "" if self.rest_position is None else f", P = {format_value(self.rest_position)}"
        return [Table(f"node {self.node} ({name}, {status}{rest})",
                      ("round", "x", "y", "z", "|force|", "depth", "#chi2", "lambda", "alpha"),
                      self.rows())]  # fmt: skip

    def __repr__(self) -> str:
        return f"NodeHistory(node={self.node}, {len(self.rounds)} records)"


class Trace(Inspectable):
    """Records the state of ``nodes`` every ``every`` rounds of a run (and the final state).

    Parameters
    ----------
    nodes : "all" or sequence of int
        The node ids to trace (sorted, unique); "all" for every node (the viewer needs it).
    every : int
        Record rounds ``0, every, 2 every, ...``; the final state is always recorded.
    memory : int
        The bytes the records may take (default :data:`TRACE_MEMORY`): when a record would pass
        it, every other record is dropped and ``every`` doubles, so a long run keeps evenly
        spaced rounds in bounded memory.

    Pass it to :func:`dynnet.run` (``trace=``); after the run the arrays of the contract are
    attributes: ``rounds``, ``nodes``, ``objects``, ``status``, ``chi1``, ``force``, ``depth``,
    ``chi2_count``, ``contact_force``, ``alpha``, ``chi3``.
    """

    def __init__(
        self, nodes: str | Sequence[int] = "all", every: int = 1, memory: int = TRACE_MEMORY
    ):
        require(isinstance(every, int) and not isinstance(every, bool) and every >= 1,
                "every", every, "must be an int >= 1")  # fmt: skip
        require(isinstance(memory, int) and not isinstance(memory, bool) and memory > 0,
                "memory", memory, "must be a number of bytes > 0")  # fmt: skip
        self.memory = memory
        if isinstance(nodes, str):
            require(nodes == "all", "nodes", nodes, "must be 'all' or a sequence of node ids")
            self._wanted = None
        else:
            ids = np.asarray(list(nodes))
            require(ids.size > 0 and ids.ndim == 1 and np.issubdtype(ids.dtype, np.integer)
                    and bool((ids >= 0).all()), "nodes", list(nodes),
                    "must be 'all' or a non-empty sequence of node ids >= 0")  # fmt: skip
            self._wanted = np.unique(ids.astype(np.int64))
        self.every = every
        self._static: dict[str, np.ndarray] = {}
        self._records: list[dict] = []
        self._pending = None
        self._stacked: dict[str, np.ndarray] | None = None
        self._names: tuple[str, ...] = ()
        self._rest: np.ndarray | None = None

    # -- recording (called by the scheduler) ---------------------------------------------------
    def begin(self, network) -> None:
        """Start a new recording of ``network`` (forgets earlier records)."""
        n = network.n_nodes
        if self._wanted is None:
            ids = np.arange(n, dtype=np.int64)
        else:
            ids = self._wanted
            require(int(ids.max()) < n, "trace nodes", ids[ids >= n].tolist(),
                    f"node ids must be in 0 .. {n - 1}")  # fmt: skip
        self._all = self._wanted is None
        self._n = n
        self._static = {
            "nodes": ids,
            "objects": np.asarray(network.object_index[ids], dtype=np.int64),
            "status": np.asarray(network.status[ids], dtype=np.int8),
        }
        self._records, self._pending, self._stacked = [], None, None
        self.describe(network.names, network.rest_positions)

    def describe(self, names, rest_positions) -> None:
        """Give the tables the objects' ``names`` and every node's rest position ``P`` (the
        trace file holds neither: a results directory's ``state.npz`` does)."""
        self._names = tuple(str(name) for name in names)
        self._rest = np.asarray(rest_positions, dtype=float)

    def record(self, round_record, engine, force: np.ndarray, depth: np.ndarray) -> None:
        """Record the state the scheduler has just evaluated, if its round is due.

        ``round_record`` is the round's :class:`~dynnet.solve.scheduler.RoundRecord` (its ``alpha``
        is read later: the scheduler sets it after this call); ``force`` the total force on every
        node; ``depth`` the penetration of every row of ``engine.correspondences``. Rounds not due
        are kept by reference only, so that :meth:`finish` can add the final state.
        """
        if round_record.round % self.every:
            self._pending = (round_record, force, depth)
            return
        self._pending = None
        self._take(round_record, engine, force, depth)
        width = len(self._records[-1]["depth"])
        while len(self._records) > 1 and len(self._records) * width * _RECORD_BYTES > self.memory:
            self._records = self._records[::2]  # rounds 0, 2 every, 4 every, ...
            self.every *= 2
        if self._records[-1]["record"] is not round_record:  # dropped: still the final state
            self._pending = (round_record, force, depth)  # if the run ends here

    def finish(self, engine) -> None:
        """Add the final state when it was not due (the engine still holds it)."""
        if self._pending is not None:
            self._take(*self._pending[:1], engine, *self._pending[1:])
            self._pending = None

    def _take(self, round_record, engine, force, depth) -> None:
        corr = engine.correspondences
        per_node = np.zeros(self._n)
        count = np.zeros(self._n, dtype=np.int64)
        carried = np.zeros(self._n)
        if len(corr):
            per_node[corr.vertices] = depth
            count[corr.vertices] = corr.counts
            if len(engine.contact_forces) == len(corr):
                carried[corr.vertices] = engine.contact_forces
        ids = None if self._all else self._static["nodes"]
        pick = (lambda a: np.array(a)) if ids is None else (lambda a: np.asarray(a)[ids])
        self._records.append({
            "record": round_record, "chi1": pick(engine.positions()), "force": pick(force),
            "depth": pick(per_node), "chi2_count": pick(count), "contact_force": pick(carried),
        })  # fmt: skip
        self._stacked = None

    # -- the arrays ----------------------------------------------------------------------------
    def arrays(self) -> dict[str, np.ndarray]:
        """The arrays of the trace file (the contract's names and dtypes)."""
        if self._stacked is None:
            require(bool(self._static), "trace", "never started",
                    "pass it to dynnet.run(..., trace=...) or load a trace file")  # fmt: skip
            records = self._records
            t = len(self._static["nodes"])
            out = dict(self._static)
            out["rounds"] = np.array([r["record"].round for r in records], dtype=np.int64)
            for name, shape in (("chi1", (t, 3)), ("force", (t, 3)), ("depth", (t,)),
                                ("chi2_count", (t,)), ("contact_force", (t,))):  # fmt: skip
                out[name] = np.array([r[name] for r in records], dtype=ARRAYS[name]).reshape(
                    (len(records), *shape)
                )
            out["alpha"] = np.array([r["record"].alpha for r in records], dtype=np.float64)
            out["chi3"] = out["rounds"].copy()
            self._stacked = {name: np.asarray(out[name], dtype=ARRAYS[name]) for name in ARRAYS}
        return self._stacked

    def __getattr__(self, name: str):
        if name in ARRAYS:
            return self.arrays()[name]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def __len__(self) -> int:
        return len(self.arrays()["rounds"])

    def index_of(self, node: int) -> int:
        """The column of ``node`` in the per-node arrays; InputError when it is not traced."""
        nodes = self.arrays()["nodes"]
        k = int(np.searchsorted(nodes, node))
        if k >= len(nodes) or nodes[k] != node:
            shown = nodes[:10].tolist()
            more = ", ..." if len(nodes) > 10 else ""
            raise InputError(f"node = {node!r}: not in the trace (traced nodes: {shown}{more})")
        return k

    def node(self, i: int) -> NodeHistory:
        """The per-round table of node ``i``."""
        a, k = self.arrays(), self.index_of(i)
        b = int(a["objects"][k])
        return NodeHistory(
            int(i), b, int(a["status"][k]), a["rounds"], a["chi1"][:, k],
            a["force"][:, k], a["depth"][:, k], a["chi2_count"][:, k], a["contact_force"][:, k],
            a["alpha"], a["chi3"], self._names[b] if b < len(self._names) else "",
            None if self._rest is None or i >= len(self._rest) else self._rest[i].copy(),
        )  # fmt: skip

    def subset(self, nodes: Sequence[int]) -> Trace:
        """A trace of some of the traced nodes only (same records)."""
        a = self.arrays()
        columns = [self.index_of(int(i)) for i in sorted(set(nodes))]
        out = Trace([int(a["nodes"][k]) for k in columns], self.every)
        out._static = {k: a[k][columns] for k in ("nodes", "objects", "status")}
        out._names, out._rest = self._names, self._rest
        out._stacked = {
            name: (value[:, columns] if value.ndim >= 2 else
                   value[columns] if name in out._static else value)
            for name, value in a.items()
        }  # fmt: skip
        return out

    # -- files ---------------------------------------------------------------------------------
    def save(self, path: str | os.PathLike) -> Path:
        """Write the trace file (an ``.npz`` readable with ``allow_pickle=False``), atomically."""
        arrays = self.arrays()
        return write_atomically(path, lambda p: np.savez(p, **arrays))

    @classmethod
    def load(cls, path: str | os.PathLike) -> Trace:
        """Read a trace file written by :meth:`save`."""
        path = Path(path)
        if not path.is_file():
            raise InputError(
                f"{str(path)!r}: no such trace file (dynnet run writes one when it runs rounds, "
                "unless --trace none: --engine vectorized, or --trace all with --engine auto; the "
                "direct solver runs no rounds)"
            )
        with np.load(path, allow_pickle=False) as data:
            missing = sorted(set(ARRAYS) - set(data.files))
            if missing:
                raise InputError(f"{str(path)!r}: not a dynnet trace (missing {missing})")
            arrays = {name: np.asarray(data[name], dtype=ARRAYS[name]) for name in ARRAYS}
        steps = np.diff(arrays["rounds"][:-1])  # the final record may come early
        trace = cls(arrays["nodes"].tolist(), int(steps.min()) if steps.size else 1)
        trace._static = {k: arrays[k] for k in ("nodes", "objects", "status")}
        trace._stacked = arrays
        return trace

    def csv_rows(self) -> np.ndarray:
        """One row per (record, traced node) with :data:`CSV_COLUMNS`, ``(R T, 15)`` float."""
        a = self.arrays()
        r, t = a["chi1"].shape[:2]
        columns = [
            np.repeat(a["rounds"], t), np.tile(a["nodes"], r), np.tile(a["objects"], r),
            np.tile(a["status"], r), *a["chi1"].reshape(-1, 3).T, *a["force"].reshape(-1, 3).T,
            a["depth"].ravel(), a["chi2_count"].ravel(), a["contact_force"].ravel(),
            np.repeat(a["alpha"], t), np.repeat(a["chi3"], t),
        ]  # fmt: skip
        return np.column_stack(columns).astype(float)

    def to_csv(self, path: str | os.PathLike) -> Path:
        """Write the trace as CSV, one line per (round, node), atomically."""
        integer = {"round", "node", "object", "status", "chi2_count", "chi3"}
        formats = ["%d" if c in integer else "%.17g" for c in CSV_COLUMNS]
        rows = self.csv_rows()

        def write(file: Path) -> None:
            buffer = io.StringIO()
            csv.writer(buffer, lineterminator="\n").writerow(CSV_COLUMNS)
            np.savetxt(buffer, rows, fmt=formats, delimiter=",")
            file.write_text(buffer.getvalue(), encoding="utf-8")

        return write_atomically(path, write)

    def to_json(self, path: str | os.PathLike) -> Path:
        """Write the trace's arrays as JSON lists (NaN as null), atomically."""
        text = json.dumps(_jsonable(self.arrays()), allow_nan=False)
        return write_atomically(path, lambda p: p.write_text(text + "\n", encoding="utf-8"))

    # -- display -------------------------------------------------------------------------------
    def _tables(self) -> list[Table]:
        a = self.arrays()
        rows = []
        for k, r in enumerate(a["rounds"]):
            rows.append([int(r), a["alpha"][k], float(a["depth"][k].max(initial=0.0)),
                         float(np.linalg.norm(a["force"][k], axis=-1).max(initial=0.0)),
                         int(np.count_nonzero(a["chi2_count"][k]))])  # fmt: skip
        rows = elide(rows)
        summary = fields("trace", [("nodes traced", len(a["nodes"])), ("records", len(a["rounds"])),
                                   ("every", self.every)])  # fmt: skip
        return [
            summary,
            Table(
                "records (over the traced nodes)",
                ("round", "alpha", "max depth", "max |force|", "with chi2"),
                rows,
            ),
        ]

    def __repr__(self) -> str:
        if not self._static:
            return (
                f"Trace(nodes={'all' if self._wanted is None else self._wanted.tolist()}, "
                f"every={self.every}, not started)"
            )
        rounds = self.arrays()["rounds"]
        span = f"rounds {rounds[0]}..{rounds[-1]}" if len(rounds) else "no rounds"
        return (f"Trace({len(self._static['nodes'])} nodes, {len(rounds)} records: {span}, "
                f"every {self.every})")  # fmt: skip
