"""The words of the figures' legends: :mod:`dynnet.vocabulary`'s, when it is there.

Until that module is on this branch the legends use the same words and glosses written here;
``tests/test_plotting.py`` checks they agree with :mod:`dynnet.vocabulary` whenever it is
importable, so the two cannot drift apart.
"""

from __future__ import annotations

__all__ = ["GLOSSES", "legend"]

#: word -> gloss, as dynnet.vocabulary.GLOSSES has them
GLOSSES = {
    "fixed": "Status 0, held at P",
    "mobile": "Status 1",
    "inside": "depth > 0",
    "penetrating": "deeper than eps1 inside another object",
    "in contact": "chi2 non-empty",
    "contact force": "lambda",
    "active external edges": "omega = 1",
}

try:  # pragma: no cover - which branch runs depends on what is merged
    from dynnet.vocabulary import GLOSSES as _VOCABULARY

    GLOSSES = {word: _VOCABULARY[word] for word in GLOSSES}
except ImportError:  # pragma: no cover
    pass


def legend(word: str) -> str:
    """``word (gloss)``, for a figure's legend (as :func:`dynnet.vocabulary.legend`)."""
    return f"{word} ({GLOSSES[word]})"
