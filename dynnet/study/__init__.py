"""Studies: one scenario run many times with parameters varied, on local processes or a Dask
cluster (docs/studies.md).

``load_study("paper-stiffness-overlap")`` is the built-in study (the paper's scene over the
stiffness ratio and the overlap); ``run_study(study, "out/")`` runs its cases, each as
``dynnet run``, and writes the table of their outcomes; ``plot_study("out/")`` draws it.

The names below are imported from their modules on first use (PEP 562, as ``dynnet``'s own), so
that the command's parser, which adds ``dynnet study`` from :mod:`dynnet.study.command`, loads
neither the study files' parser nor the scenario loader (``dynnet --help``,
benchmarks/README.md).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

#: the module that defines each name of ``__all__``
_HOMES = {
    "dynnet.study.plot": ("STUDY_FIGURE", "plot_study"),
    "dynnet.study.runner": (
        "CASES", "STUDY_FILE", "TABLE_CSV", "TABLE_PARQUET", "StudyRun", "case_identity",
        "case_outcome", "is_study_directory", "read_table", "run_case", "run_study",
        "timeless_report",
    ),
    "dynnet.study.spec": (
        "OVERLAP", "Case", "Study", "builtin_studies", "builtin_study_source", "load_study",
        "parse_study",
    ),
}  # fmt: skip
_HOME = {name: module for module, names in _HOMES.items() for name in names}

__all__ = [
    "CASES", "OVERLAP", "STUDY_FIGURE", "STUDY_FILE", "TABLE_CSV", "TABLE_PARQUET", "Case",
    "Study", "StudyRun", "builtin_studies", "builtin_study_source", "case_identity",
    "case_outcome", "is_study_directory", "load_study", "parse_study", "plot_study", "read_table",
    "run_case", "run_study", "timeless_report",
]  # fmt: skip

if TYPE_CHECKING:  # the same names as plain imports, for type checkers and static readers
    from dynnet.study.plot import STUDY_FIGURE, plot_study
    from dynnet.study.runner import (
        CASES,
        STUDY_FILE,
        TABLE_CSV,
        TABLE_PARQUET,
        StudyRun,
        case_identity,
        case_outcome,
        is_study_directory,
        read_table,
        run_case,
        run_study,
        timeless_report,
    )
    from dynnet.study.spec import (
        OVERLAP,
        Case,
        Study,
        builtin_studies,
        builtin_study_source,
        load_study,
        parse_study,
    )


def __getattr__(name: str):
    """A public name, imported from its module on first use (then kept here)."""
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(home), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
