"""The words dynnet's outputs use, each defined once (docs/vocabulary.md explains them).

Figures, the viewer, ``dynnet inspect``, the GraphML export and ``report.json`` take their words
from here, so "penetrating" means the same on every page. Each constant is the word as printed;
:data:`DEFINITIONS` gives its one-line meaning and :func:`legend` the word with a short gloss for
a figure's legend.

>>> from dynnet import vocabulary
>>> vocabulary.legend(vocabulary.PENETRATING)
'penetrating (deeper than eps1 inside another object)'
>>> vocabulary.STATUSES[0] == vocabulary.CONVERGED
True
>>> vocabulary.define("touching")
Traceback (most recent call last):
    ...
KeyError: "'touching' is not a word of dynnet's vocabulary: ...
"""

from __future__ import annotations

__all__ = [
    "ACTIVE_EXTERNAL_EDGES", "CONTACT_FORCE", "CONVERGED", "DEFINITIONS", "DEPTH", "DIVERGED",
    "FIXED", "GLOSSES", "INSIDE", "IN_CONTACT", "MAX_ROUNDS", "MOBILE", "PENETRATING", "STALLED",
    "STATUSES", "UNCERTIFIED", "define", "legend",
]  # fmt: skip

# --- what a node is ----------------------------------------------------------------------------

#: a node with ``Status = 0``: held at its rest position ``P`` (section 2.5)
FIXED = "fixed"
#: a node with ``Status = 1``: moved by the rounds (section 2.5)
MOBILE = "mobile"
#: how far a surface vertex is inside another object, as the run's termination test measures it
DEPTH = "depth"
#: a surface vertex inside another object at all, however little (depth > 0)
INSIDE = "inside"
#: a surface vertex deeper than ``eps1`` inside another object (section 2.12)
PENETRATING = "penetrating"
#: a vertex with a non-empty ``chi2`` (section 2.6)
IN_CONTACT = "in contact"
#: the converging mode's force ``lambda >= 0`` a contact carries along its normal
CONTACT_FORCE = "contact force"
#: the external edges with ``omega = 1``: one ``v_m -> v_n`` per ``v_m`` in ``chi2(v_n)`` (2.4.2)
ACTIVE_EXTERNAL_EDGES = "active external edges"

# --- how a run ends (RunResult.status) ---------------------------------------------------------

#: the termination rule of section 2.12 held and the certificate passed
CONVERGED = "converged"
#: the termination rule held, the certificate did not
UNCERTIFIED = "uncertified"
#: the residual stopped falling (1 % below its best) for ``stall_rounds`` rounds
STALLED = "stalled"
#: ``max_rounds`` rounds were done without the termination rule holding
MAX_ROUNDS = "max_rounds"
#: the positions left the finite numbers or went 1000 scene sizes away
DIVERGED = "diverged"
#: every way a run can end, the good one first
STATUSES = (CONVERGED, UNCERTIFIED, STALLED, MAX_ROUNDS, DIVERGED)

#: word -> its one-line definition (docs/vocabulary.md says the same, at more length)
DEFINITIONS = {
    FIXED: "a node with Status = 0, held at its rest position P (section 2.5)",
    MOBILE: "a node with Status = 1, moved by the rounds (section 2.5)",
    DEPTH: "how far a surface vertex is inside another object along its contact, as the run's "
    "termination test measured it in that state (0 when outside or not in contact)",
    INSIDE: "a surface vertex with a depth above 0: inside another object, however little",
    PENETRATING: "a surface vertex deeper than eps1 inside another object (section 2.12)",
    IN_CONTACT: "a vertex with a non-empty chi2 (section 2.6); in the converging mode it can "
    "carry a contact force",
    CONTACT_FORCE: "the converging mode's force lambda >= 0 along a contact's normal "
    "(+lambda n on the vertex, -beta lambda n on the triangle's corners)",
    ACTIVE_EXTERNAL_EDGES: "the external edges with omega = 1: one v_m -> v_n for every v_m in "
    "chi2(v_n) (section 2.4.2)",
    CONVERGED: "the termination rule of section 2.12 held (every depth below eps1, every force "
    "the mode checks below eps2) and the certificate passed",
    UNCERTIFIED: "the termination rule held but the certificate failed",
    STALLED: "the residual did not fall 1 % below its best for stall_rounds rounds",
    MAX_ROUNDS: "max_rounds rounds were done without the termination rule holding",
    DIVERGED: "the positions left the finite numbers or went 1000 scene sizes away",
}

#: word -> a gloss short enough for a legend or a column heading
GLOSSES = {
    FIXED: "Status 0, held at P",
    MOBILE: "Status 1",
    DEPTH: "inside another object, as the termination test measures it",
    INSIDE: "depth > 0",
    PENETRATING: "deeper than eps1 inside another object",
    IN_CONTACT: "chi2 non-empty",
    CONTACT_FORCE: "lambda",
    ACTIVE_EXTERNAL_EDGES: "omega = 1",
    CONVERGED: "termination rule held, certified",
    UNCERTIFIED: "termination rule held, certificate failed",
    STALLED: "residual stopped falling",
    MAX_ROUNDS: "round limit reached",
    DIVERGED: "positions blew up",
}


def define(word: str) -> str:
    """The one-line definition of ``word`` (one of this module's constants)."""
    try:
        return DEFINITIONS[word]
    except KeyError:
        known = ", ".join(sorted(DEFINITIONS))
        raise KeyError(f"{word!r} is not a word of dynnet's vocabulary: {known}") from None


def legend(word: str) -> str:
    """``word (gloss)``, for a figure's legend."""
    define(word)
    return f"{word} ({GLOSSES[word]})"
