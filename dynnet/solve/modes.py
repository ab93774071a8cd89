"""Modes: the literal paper and the converging formulation, as named sets of options.

Every fix of ``paper-findings`` is one option that can be switched alone, so a user sees what each
one changes (docs/options.md has a page per option). ``mode="paper"`` is the formalism of section 2
as written; ``mode="converging"`` (the default) is the formulation that reaches force balance and
non-penetration (docs/converging.md).

>>> resolve("paper")["contact"], resolve("converging")["contact"]
('transmitted', 'force')
>>> resolve("paper", {"split": "conserving"})["split"]
'conserving'
>>> resolve("converging")["margin"], resolve("converging", {"contact": "transmitted"})["margin"]
(0.1, 0.0)
"""

from __future__ import annotations

import difflib
from collections.abc import Mapping

from dynnet.errors import InputError

#: each option, its allowed values, and what it fixes (docs/options.md)
OPTIONS: dict[str, tuple] = {
    # which point a vertex corresponds to: the paper's nearest vertices, or the closest point of
    # the other surface (barycentric weights over the hit triangle)   [findings 6]
    "correspondence": ("vertex", "surface"),
    # the contact band, in mean edge lengths: resolved contacts within it keep their
    # correspondence (0 = the paper)                                   [finding 7]
    "band": float,
    # keep last round's triangle while within this many mean edge lengths of the closest
    "hysteresis": float,
    # the contact model: the paper's transmitted internal force, or contact forces carried as
    # node state and applied equal and opposite                       [findings 5, 8]
    "contact": ("transmitted", "force"),
    # transmitted contact only: divide by #chi2(v_m) (the paper) or conserve the force
    "split": ("paper", "conserving"),
    # transmitted contact only: the share of the depth moved (2.9)
    "correction": ("stiffness", "half"),
    # internal edge factor: the paper's (1/2)^(Status Status), or 1 (Newton's third law) [finding 2]
    "internal_weights": ("paper", "newton"),
    # measure the depth after the correction (the paper) or before it [finding 9]
    "depth": ("after", "before"),
    # which nodes the force test covers: all (the paper), mobile, or free (mobile and not held
    # against a fixed body)                                              [finding 8]
    "balance_over": ("all", "mobile", "free"),
    # the step size: the paper's gamma/beta schedule (or a given constant alpha), "auto" (from the
    # network's spectrum), or "adaptive" (grows while the residual falls)  [finding 4]
    "step": ("schedule", "auto", "adaptive"),
    # heavy-ball momentum mu (0 = none; "auto" = from the spectrum)
    "momentum": (float, "auto"),
    # force contact only: hold every contact vertex this many mean edge lengths outside the
    # other surface, so that edges between contact vertices stop crossing faces (the
    # converging default 0.1: no edge-triangle crossing on any scene measured, issue 10;
    # benchmarks/bench_contact_features.py)
    "margin": float,
    # force contact, vectorised engine: the networks the rounds use, the fine one included; > 1
    # adds coarse networks (aggregates of nodes) whose correction follows every transition
    # (dynnet/solve/engines/multilevel.py, docs/converging.md)
    "levels": int,
    # with levels > 1: Anderson mixing of the results of this many past rounds while the contact
    # rows stay the same ("off": none; the multilevel rounds' default is 3)
    "anderson": (int, "off"),
    # surface correspondence only: a vertex inside another body whose closest point lies on the
    # far side of it keeps that point, or takes the exit of the ray along its own inward normal
    # (dynnet/collision/deep.py; issue 10, deep overlaps)
    "deep": ("closest", "ray"),
}

MODES: dict[str, dict] = {
    "paper": {
        "correspondence": "vertex",
        "band": 0.0,
        "hysteresis": 0.0,
        "contact": "transmitted",
        "split": "paper",
        "correction": "stiffness",
        "internal_weights": "paper",
        "depth": "after",
        "balance_over": "all",
        "step": "schedule",
        "momentum": 0.0,
        "margin": 0.0,
        "levels": 1,
        "anderson": "off",
        "deep": "closest",
    },
    "converging": {
        "correspondence": "surface",
        "band": 0.08,
        "hysteresis": 0.02,
        "contact": "force",
        "split": "conserving",
        "correction": "stiffness",
        "internal_weights": "paper",
        "depth": "before",
        "balance_over": "mobile",
        "step": "auto",
        "momentum": 0.7,
        "margin": 0.1,
        "levels": 1,
        "anderson": "off",
        "deep": "ray",
    },
}


def _check(name: str, value) -> object:
    allowed = OPTIONS[name]
    kinds = allowed if isinstance(allowed, tuple) else (allowed,)
    if value in [k for k in kinds if isinstance(k, str)]:
        return value
    if int in kinds:
        if isinstance(value, int) and not isinstance(value, bool) and value >= 1:
            return value
        raise InputError(f"options.{name} = {value!r}: must be a whole number >= 1")
    if float in kinds and isinstance(value, (int, float)) and not isinstance(value, bool):
        if value >= 0 and value == value and value != float("inf"):
            return float(value)
        raise InputError(f"options.{name} = {value!r}: must be a finite number >= 0")
    words = [repr(k) if isinstance(k, str) else "a number >= 0" for k in kinds]
    raise InputError(f"options.{name} = {value!r}: must be one of {', '.join(words)}")


def resolve(mode: str, options: Mapping | None = None) -> dict:
    """The options of ``mode`` with ``options`` overriding some, validated.

    Unknown modes and option names raise :class:`~dynnet.errors.InputError` with a suggestion.
    """
    if mode not in MODES:
        hint = difflib.get_close_matches(str(mode), MODES, n=1)
        raise InputError(
            f"mode = {mode!r}: unknown mode; use one of {tuple(MODES)}"
            + (f" (did you mean {hint[0]!r}?)" if hint else "")
        )
    if options is not None and not isinstance(options, Mapping):
        raise InputError(f"options = {options!r}: must be a mapping of option names to values")
    resolved = dict(MODES[mode])
    for name, value in (options or {}).items():
        if name not in OPTIONS:
            hint = difflib.get_close_matches(str(name), OPTIONS, n=1)
            raise InputError(
                f"options.{name}: unknown option; the options are {', '.join(OPTIONS)}"
                + (f" (did you mean {hint[0]!r}?)" if hint else "")
            )
        resolved[name] = _check(name, value)
    if resolved["contact"] == "force" and resolved["correspondence"] != "surface":
        raise InputError(
            "options.contact = 'force' needs options.correspondence = 'surface': a contact force "
            "acts along the normal of the triangle a vertex touches"
        )
    if resolved["contact"] != "force" and "margin" not in (options or {}):
        resolved["margin"] = 0.0  # the mode's margin is the force contact's; none without it
    if resolved["margin"] > 0 and resolved["contact"] != "force":
        raise InputError(
            "options.margin > 0 needs options.contact = 'force': the margin is a target gap for "
            "the contact forces"
        )
    if resolved["deep"] != "closest" and resolved["correspondence"] != "surface":
        raise InputError(
            f"options.deep = {resolved['deep']!r} needs options.correspondence = 'surface': it "
            "chooses a point of the other surface"
        )
    if resolved["levels"] > 1 and resolved["contact"] != "force":
        raise InputError(
            "options.levels > 1 needs options.contact = 'force': the coarse networks hold the "
            "contact forces as springs"
        )
    if resolved["anderson"] != "off" and resolved["levels"] == 1:
        raise InputError(
            "options.anderson needs options.levels > 1: Anderson mixing is part of the multilevel "
            "rounds (on the single level's heavy ball it took 103 rounds instead of 72 on the "
            "paper's scene)"
        )
    return resolved
