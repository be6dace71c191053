"""Figures people would rather look at than read: stance-grid maps, optimiser histories."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from doffsim.errors import InvalidValueError
from doffsim.ik.stance_search import CLOSEST_FIT, FEASIBLE, UNREACHABLE, StanceSearchResult
from doffsim.paths import check_output_path, write_atomically
from doffsim.stance import PEDESTAL_FOOTPRINT


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_cost_history(histories: Mapping[str, np.ndarray], path: str | Path,
                      title: str = "") -> Path:
    """Best cost per optimiser iteration, one line per candidate, written as an image.

    Args:
        histories: Label -> best cost per iteration (k,).
        path: The image file (format from the suffix).
        title: Figure title.
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 4), dpi=120)
    for label, history in histories.items():
        history = np.asarray(history, dtype=float)
        ax.plot(np.arange(history.size), history, marker="o", ms=3, label=label)
    ax.set_xlabel("iteration")
    ax.set_ylabel("best weighted cost")
    ax.set_yscale("log")
    ax.grid(True, alpha=0.3)
    ax.legend()
    ax.set_title(title or "optimiser convergence")
    fig.tight_layout()
    try:
        return write_atomically(path, fig.savefig, "plot")
    finally:
        plt.close(fig)


_COLOURS = {FEASIBLE: "#2ca02c", CLOSEST_FIT: "#ff7f0e", UNREACHABLE: "#d62728"}


def plot_stance_grid(
    result: StanceSearchResult, path: str | Path, theta_index: int | None = None
) -> Path:
    """Draws a top-down map of a stance search and writes it as an image.

    Each (x, y) cell is coloured by the best status over its θ values
    (feasible > closest fit > unreachable; grey: left out by the pedestal
    check); a short arrow per feasible or closest-fit stance shows the
    person's facing direction θ. The chosen stance is a black star with a
    bold arrow; Baxter's base (the origin, x forward) and pedestal footprint
    are drawn.

    Args:
        result: The search result.
        path: The image file (format from the suffix, e.g. ``.png``).
        theta_index: Show only the stances of ``grid.thetas[theta_index]``.

    Returns:
        The path written.

    Raises:
        InvalidValueError: For a θ index outside the grid.
    """
    plt = _pyplot()
    from matplotlib.patches import Rectangle

    grid = result.grid
    if theta_index is not None and not 0 <= theta_index < len(grid.thetas):
        raise InvalidValueError(
            f"theta_index must be in [0, {len(grid.thetas)}); got {theta_index!r}"
        )
    path = check_output_path(path, "plot")
    rank = {FEASIBLE: 0, CLOSEST_FIT: 1, UNREACHABLE: 2}
    best = np.full(grid.shape[:2], 3)
    for (i, j, k), st in zip(grid.cells, result.status, strict=True):
        if theta_index is None or k == theta_index:
            best[i, j] = min(best[i, j], rank[st])
    dx = np.diff(grid.xs).min() if len(grid.xs) > 1 else 0.05
    dy = np.diff(grid.ys).min() if len(grid.ys) > 1 else 0.05
    fig, ax = plt.subplots(figsize=(7, 7))
    colours = [_COLOURS[FEASIBLE], _COLOURS[CLOSEST_FIT], _COLOURS[UNREACHABLE], "#cccccc"]
    for i, x in enumerate(grid.xs):
        for j, y in enumerate(grid.ys):
            ax.add_patch(
                Rectangle(
                    (x - dx / 2, y - dy / 2), dx, dy, color=colours[best[i, j]], alpha=0.35, lw=0
                )
            )
    arrow = 0.45 * min(dx, dy)  # [m] on the plot
    shown = [
        (x, y, theta, st)
        for (_, _, k), (x, y, theta), st in zip(
            grid.cells, grid.stances, result.status, strict=True
        )
        if st != UNREACHABLE and (theta_index is None or k == theta_index)
    ]
    if shown:
        x, y, theta, st = (np.array(v) for v in zip(*shown, strict=True))
        ax.quiver(
            x, y, arrow * np.cos(theta), arrow * np.sin(theta),
            color=[_COLOURS[v] for v in st], angles="xy", scale_units="xy", scale=1.0,
            width=0.0025, headwidth=3.0, headlength=3.5, headaxislength=3.0, zorder=3,
        )  # fmt: skip
    if result.chosen is not None:
        x, y, theta = grid.stances[result.chosen]
        ax.plot([x], [y], marker="*", color="black", markersize=16, zorder=5)
        length = max(2.0 * arrow, 0.1)  # [m] on the plot
        ax.quiver(
            [x], [y], [length * math.cos(theta)], [length * math.sin(theta)],
            color="black", angles="xy", scale_units="xy", scale=1.0, width=0.008, zorder=5,
        )  # fmt: skip
    (x0, x1), (y0, y1) = PEDESTAL_FOOTPRINT
    ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, hatch="//", color="0.3"))
    ax.plot([0.0], [0.0], marker="o", color="0.1", markersize=8)
    ax.arrow(0.0, 0.0, 0.15, 0.0, width=0.005, color="0.1")
    ax.annotate("Baxter base", (0.0, 0.0), (0.02, -0.06), fontsize=8)
    handles = [Rectangle((0, 0), 1, 1, color=c, alpha=0.5) for c in colours]
    ax.legend(
        handles,
        ["feasible", "closest fit", "unreachable", "on the pedestal"],
        loc="upper left",
        fontsize=8,
    )
    title = "stance search"
    if theta_index is not None:
        title += f", θ = {math.degrees(grid.thetas[theta_index]):.1f}°"
    if result.chosen is not None:
        s = grid.stances[result.chosen]
        title += f"\nchosen x={s[0]:.2f} m, y={s[1]:.2f} m, θ={math.degrees(s[2]):.1f}°"
        title += "" if result.feasible else " (closest fit, infeasible)"
    ax.set_title(title)
    ax.set_xlabel("x, forward of the robot base [m]")
    ax.set_ylabel("y, to the robot's left [m]")
    ax.set_aspect("equal")
    ax.set_xlim(min(x0, grid.xs[0]) - 0.1, grid.xs[-1] + 0.1)
    ax.set_ylim(min(y0, grid.ys[0]) - 0.1, max(y1, grid.ys[-1]) + 0.1)
    ax.grid(True, alpha=0.3)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        return write_atomically(path, lambda tmp: fig.savefig(tmp, dpi=110, bbox_inches="tight"),
                                "plot")
    finally:
        plt.close(fig)
