"""How the study's answer moves with the margins ε_d and ε_e, from the stored series.

λ and E are sums over a trial's per-frame series
(:class:`~doffsim.metrics.series.MotionSeries`), which every unit file keeps,
so λ at any ε_d and E at any ε_e come from the files without simulating
again. :func:`sensitivity` gives, per item and condition (unassisted, and
the compared assisted trial where it succeeded, as the main table), the
mean λ at each ε_d of :data:`EPS_D_GRID` and the mean E_REBA and E_RULA at
each ε_e of :data:`EPS_E_GRID`, with how many trials scored above zero;
:func:`sensitivity_markdown` and :func:`sensitivity_plot` show them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from doffsim.paths import write_atomically
from doffsim.study.rows import StudyRow, read_unit, unit_path

#: Hands-to-face margins ε_d [m] of the sensitivity table (issue 24).
EPS_D_GRID = (0.05, 0.10, 0.15, 0.20)
#: Effort levels ε_e [score] of the sensitivity table.
EPS_E_GRID = tuple(float(v) for v in range(4, 12))
#: The conditions compared.
SENSITIVITY_CONDITIONS = ("unassisted", "assisted")


@dataclass(frozen=True)
class SensitivityCell:
    """One item, condition and margin.

    Attributes:
        task: The item.
        condition: ``"unassisted"`` or ``"assisted"``.
        metric: ``"lambda"``, ``"effort_reba"`` or ``"effort_rula"``.
        margin: ε_d [m] for λ, ε_e [score] for E.
        mean: Mean over the trials [m·frame or score·s] (NaN without trials).
        above_zero: Trials with a value > 0.
        n: Trials.
    """

    task: str
    condition: str
    metric: str
    margin: float
    mean: float
    above_zero: int
    n: int


def unit_rows_with_series(out: Path, tasks: Sequence[str],
                          subjects: Sequence[str]) -> list[StudyRow]:
    """The rows of the finished units of ``out`` (their series included)."""
    rows: list[StudyRow] = []
    for task in tasks:
        for subject in subjects:
            path = unit_path(out, task, subject)
            if path.exists():
                rows += read_unit(path, task, subject)
    return rows


def _trials(rows: Sequence[StudyRow], task: str, condition: str) -> list[StudyRow]:
    return [r for r in rows if r.task == task and r.condition == condition
            and r.series is not None and (condition == "unassisted" or r.success)]


def sensitivity(rows: Sequence[StudyRow], tasks: Sequence[str]) -> list[SensitivityCell]:
    """λ over :data:`EPS_D_GRID` and E over :data:`EPS_E_GRID`, per item and condition."""
    cells = []
    for task in tasks:
        for condition in SENSITIVITY_CONDITIONS:
            trials = _trials(rows, task, condition)
            grids = (("lambda", EPS_D_GRID, lambda s, m: s.hands_to_face(m)),
                     ("effort_reba", EPS_E_GRID, lambda s, m: s.effort(m, "reba")),
                     ("effort_rula", EPS_E_GRID, lambda s, m: s.effort(m, "rula")))
            for metric, grid, value in grids:
                for margin in grid:
                    v = np.array([value(r.series, margin) for r in trials])
                    cells.append(SensitivityCell(task, condition, metric, margin,
                                                 float(v.mean()) if v.size else float("nan"),
                                                 int((v > 0).sum()), int(v.size)))
    return cells


def _cell(cells: Sequence[SensitivityCell], task: str, condition: str, metric: str,
          margin: float) -> SensitivityCell:
    return next(c for c in cells if (c.task, c.condition, c.metric) == (task, condition, metric)
                and c.margin == margin)


def _text(c: SensitivityCell) -> str:
    if c.n == 0:
        return "–"
    return f"{c.mean:.4g} ({c.above_zero}/{c.n})"


def sensitivity_markdown(cells: Sequence[SensitivityCell], tasks: Sequence[str]) -> list[str]:
    """The sensitivity section of ``table.md``: one table per metric."""
    out = ["## Sensitivity to the margins", "",
           "Mean over the trials (and how many scored above zero, of n) at other margins, "
           "recomputed from each unit's stored per-frame series (FD at 30 Hz, posture "
           "scores at 60 Hz) without simulating again; unassisted: every subject, assisted: "
           "the compared trial where it succeeded. The thesis' margins: ε_d = 0.1 m, "
           "ε_e = 7.", ""]
    tables = (("lambda", "λ [m·frame] at ε_d [m]", EPS_D_GRID, "{:.2f}"),
              ("effort_reba", "E_REBA [score·s] at ε_e", EPS_E_GRID, "{:.0f}"),
              ("effort_rula", "E_RULA [score·s] at ε_e", EPS_E_GRID, "{:.0f}"))
    for metric, title, grid, fmt in tables:
        out += [f"### {title}", "",
                "| item | condition | " + " | ".join(fmt.format(m) for m in grid) + " |",
                "|---|---|" + "---|" * len(grid)]
        for task in tasks:
            for condition in SENSITIVITY_CONDITIONS:
                out.append(f"| {task} | {condition} | " + " | ".join(
                    _text(_cell(cells, task, condition, metric, m)) for m in grid) + " |")
        out.append("")
    return out


def sensitivity_plot(cells: Sequence[SensitivityCell], tasks: Sequence[str],
                     path: Path) -> Path:
    """``sensitivity.png``: λ against ε_d and E_REBA against ε_e per item, both conditions."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(tasks), figsize=(max(6.0, 3.0 * len(tasks)), 6.0),
                             dpi=110, squeeze=False)
    colours = {"unassisted": "#3182bd", "assisted": "#e6550d"}
    panels = (("lambda", EPS_D_GRID, "ε_d [m]", "λ [m·frame]"),
              ("effort_reba", EPS_E_GRID, "ε_e", "E_REBA [score·s]"))
    for row, (metric, grid, xlabel, ylabel) in enumerate(panels):
        for k, task in enumerate(tasks):
            ax = axes[row, k]
            for condition in SENSITIVITY_CONDITIONS:
                means = [_cell(cells, task, condition, metric, m).mean for m in grid]
                ax.plot(grid, means, "o-", color=colours[condition], label=condition)
            ax.axvline(0.1 if metric == "lambda" else 7.0, color="grey", lw=0.8, ls="--")
            ax.set_xlabel(xlabel)
            if k == 0:
                ax.set_ylabel(ylabel)
            if row == 0:
                ax.set_title(task)
            ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    try:
        return write_atomically(path, fig.savefig, "plot")
    finally:
        plt.close(fig)
