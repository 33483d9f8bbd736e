"""The thesis' Chapter VII simulation runs as data, measured and compared with its tables, and their reproduction.

:mod:`.runs` holds the runs, :mod:`.measure` the tables' quantities and the spec's bar, :mod:`.reproduction` the
``kneeocp reproduce`` report (its figures are in :mod:`problems.plots.thesis_figures`).
"""

from .measure import EXTENSION_TOLERANCE, RELATIVE_TOLERANCE, Row, compare, measure
from .runs import RUNS, TABLE_RUNS, ThesisRun, get_run, run_thesis

__all__ = [
    "EXTENSION_TOLERANCE",
    "RELATIVE_TOLERANCE",
    "RUNS",
    "TABLE_RUNS",
    "Row",
    "ThesisRun",
    "compare",
    "get_run",
    "measure",
    "run_thesis",
]
