"""The study: unassisted against robot-assisted doffing, for simulated subjects and items.

For each simulated subject (``doffsim.demo.subjects.simulated_subjects``)
and item: generate the unassisted demonstration, plan the assisted variants
from it (``doffsim.planner``), execute every condition in the full
simulation (the assisted person follows the expected motion with the
subject's own tremor) and score λ, E (REBA and RULA), duration, MS and S.
As in the thesis (§7.0.2), per subject and item the assisted variant with
the lower λ is the one compared (ties: the lower S), by the planner's own
choice rule (:func:`doffsim.study.rows.choose_assisted`).

One module per job: :mod:`~doffsim.study.config` (the parameters),
:mod:`~doffsim.study.unit` (one subject and item),
:mod:`~doffsim.study.rows` (typed rows, unit files, ``scores.csv``),
:mod:`~doffsim.study.run` (the units, locally or in processes; resuming),
:mod:`~doffsim.study.report` (tables and box plots),
:mod:`~doffsim.study.statistics` (the paired comparisons: intervals, Holm),
:mod:`~doffsim.study.recordings` (Rerun recordings, videos).
"""

from doffsim.study.config import StudyConfig
from doffsim.study.rows import COLUMNS, CONDITIONS, StudyRow, choose_assisted, read_scores
from doffsim.study.run import run_study
from doffsim.study.statistics import PairedComparison, compare_paired, holm
from doffsim.study.unit import run_unit

__all__ = [
    "COLUMNS",
    "CONDITIONS",
    "PairedComparison",
    "StudyConfig",
    "StudyRow",
    "choose_assisted",
    "compare_paired",
    "holm",
    "read_scores",
    "run_study",
    "run_unit",
]
