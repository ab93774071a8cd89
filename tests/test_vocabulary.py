"""The words of every output are defined once (dynnet/vocabulary.py) and docs/vocabulary.md gives
each the same definition."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from dynnet import vocabulary
from dynnet.solve import scheduler

PAGE = Path(__file__).resolve().parent.parent / "docs" / "vocabulary.md"


def test_the_docs_page_defines_every_word_as_the_module_does():
    rows = dict(re.findall(r"^\| \*\*(.+?)\*\* \| (.+?) \|", PAGE.read_text(), re.MULTILINE))
    assert rows == vocabulary.DEFINITIONS


def test_every_status_a_run_can_end_with_is_a_word_with_a_gloss():
    assert scheduler.STATUSES == vocabulary.STATUSES
    for word in vocabulary.DEFINITIONS:
        assert vocabulary.legend(word).startswith(f"{word} (") and vocabulary.GLOSSES[word]
    with pytest.raises(KeyError, match="'touching' is not a word of dynnet's vocabulary"):
        vocabulary.legend("touching")
