"""Studies: one scenario run many times with parameters varied, on local processes or a Dask
cluster (docs/studies.md).

``load_study("paper-stiffness-overlap")`` is the built-in study (the paper's scene over the
stiffness ratio and the overlap); ``run_study(study, "out/")`` runs its cases, each as
``dynnet run``, and writes the table of their outcomes; ``plot_study("out/")`` draws it.
"""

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

__all__ = [
    "CASES", "OVERLAP", "STUDY_FIGURE", "STUDY_FILE", "TABLE_CSV", "TABLE_PARQUET", "Case",
    "Study", "StudyRun", "builtin_studies", "builtin_study_source", "case_identity",
    "case_outcome", "is_study_directory", "load_study", "parse_study", "plot_study", "read_table",
    "run_case", "run_study", "timeless_report",
]  # fmt: skip
