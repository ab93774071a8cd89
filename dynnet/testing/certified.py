"""The certificate as a public check (:mod:`dynnet.certificate`), for tests of your own scenes,
detectors and variants.

:func:`certificate_of` judges a run (a :class:`dynnet.RunResult`, a results directory or a
``state.npz``) with the run's own ``eps1`` and ``eps2`` where they are known (the result, or
``report.json`` beside the state), else with :func:`dynnet.run`'s defaults (``0.01 L`` and
``1e-3 min(k) L``, ``L`` the mean surface edge length). :func:`assert_certified` raises
``AssertionError`` with the certificate's summary (which item, where, by how much).

>>> import dynnet
>>> from dynnet.testing import two_boxes
>>> result = dynnet.run(dynnet.DynamicNetwork.from_meshes(two_boxes()), engine="vectorized")
>>> certificate_of(result).passed == result.converged
True
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from dynnet.certificate import Certificate, certify
from dynnet.testing.checks.state import load_state, mean_edge_length, state_from_run

__all__ = ["assert_certified", "certificate_of"]


def _tolerances(state, eps1, eps2) -> tuple[float, float]:
    length = mean_edge_length(state["rest_positions"], state.get("internal_edges", ()),
                              state.get("faces"))  # fmt: skip
    k = float(min(state["k"]))
    return (0.01 * length if eps1 is None else eps1, 1e-3 * k * length if eps2 is None else eps2)


def certificate_of(run, eps1: float | None = None, eps2: float | None = None) -> Certificate:
    """The certificate of ``run``: a RunResult, a results directory, a ``state.npz`` path or a
    mapping of its arrays."""
    if hasattr(run, "network") and hasattr(run, "history"):  # a RunResult
        state = state_from_run(run)
        eps1 = run.eps1 if eps1 is None else eps1
        eps2 = run.eps2 if eps2 is None else eps2
    elif isinstance(run, (str, os.PathLike)):
        path = Path(run)
        state = load_state(path)
        report = (path if path.is_dir() else path.parent) / "report.json"
        if report.is_file():
            saved = json.loads(report.read_text(encoding="utf-8"))
            eps1 = saved.get("eps1") if eps1 is None else eps1
            eps2 = saved.get("eps2") if eps2 is None else eps2
    else:
        state = dict(run)
    eps1, eps2 = _tolerances(state, eps1, eps2)
    return certify(state, eps1, eps2)


def assert_certified(run, eps1: float | None = None, eps2: float | None = None) -> Certificate:
    """:func:`certificate_of`, raising ``AssertionError`` with its summary unless it passed."""
    certificate = certificate_of(run, eps1, eps2)
    if not certificate.passed:
        raise AssertionError(certificate.summary())
    return certificate
