"""The stance grid of eq. 5.10: where the person may stand in front of the robot.

A :class:`StanceGrid` holds the stances ``(x, y, θ)`` (the person's stance
frame in the robot base frame, :class:`doffsim.stance.Stance`) that the
stance search (:mod:`doffsim.ik.stance_search`) tries; cells that put the
feet on Baxter's pedestal are left out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from doffsim.errors import InvalidValueError
from doffsim.human.anthropometry import Anthropometry
from doffsim.stance import PEDESTAL_FOOTPRINT, Stance, check_stance
from doffsim.validation import real_array

#: Default stance grid (:func:`default_grid`) in the robot base frame: x from
#: the pedestal's front edge region to the demonstration stance (1.25 m,
#: beyond which Baxter's ~1.2 m reach cannot help), y across the robot's
#: shoulders, θ facing the robot ± 35°.
DEFAULT_XS = np.round(np.arange(0.55, 1.25 + 1e-9, 0.05), 6)  # [m], 15 values
DEFAULT_YS = np.round(np.arange(-0.45, 0.45 + 1e-9, 0.075), 6)  # [m], 13 values
DEFAULT_THETAS = math.pi + np.radians(np.linspace(-35.0, 35.0, 7))  # [rad], 7 values


def _default_subject() -> Anthropometry:
    """The 95th-percentile man: the largest feet, so the pedestal check suits everyone."""
    return Anthropometry.from_percentile(95, "male")


def _axis(name: str, values: object) -> np.ndarray:
    a = real_array(name, values, "a 1-D array of values").reshape(-1)
    if a.size and np.any(np.diff(a) <= 0):
        raise InvalidValueError(f"{name} must be strictly increasing; got {a}")
    a = a.copy()
    a.setflags(write=False)
    return a


#: Most stances a grid may hold: each is a stance search's IK problem, so a
#: grid beyond it is a mistake of a step size, not a search.
MAX_GRID_STANCES = 100_000


@dataclass(frozen=True)
class StanceGrid:
    """A grid of stances (x, y, θ) of the person in the robot base frame.

    Cells that :func:`doffsim.stance.check_stance` rejects for ``subject``
    (feet on the pedestal, too far) are left out of ``stances``.

    Attributes:
        xs: Forward positions [m], strictly increasing, (nx,).
        ys: Lateral positions [m], strictly increasing, (ny,).
        thetas: Yaws [rad], strictly increasing, (nθ,); π faces the robot.
        subject: Whose feet the pedestal check uses (default the 95th
            percentile man, the largest feet).
        stances: The kept stances, (m, 3): x [m], y [m], θ [rad], in
            x-major, then y, then θ order.
        cells: Their indices into (xs, ys, thetas), (m, 3).
    """

    xs: np.ndarray
    ys: np.ndarray
    thetas: np.ndarray
    subject: Anthropometry | None = None
    stances: np.ndarray = field(init=False, repr=False)
    cells: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        xs, ys, thetas = _axis("xs", self.xs), _axis("ys", self.ys), _axis("thetas", self.thetas)
        object.__setattr__(self, "xs", xs)
        object.__setattr__(self, "ys", ys)
        object.__setattr__(self, "thetas", thetas)
        if not (xs.size and ys.size and thetas.size):
            raise InvalidValueError(
                f"the stance grid is empty ({xs.size} x, {ys.size} y, {thetas.size} θ values)"
            )
        if xs.size * ys.size * thetas.size > MAX_GRID_STANCES:
            raise InvalidValueError(
                f"the stance grid has {xs.size} x {ys.size} x {thetas.size} = "
                f"{xs.size * ys.size * thetas.size} stances; at most {MAX_GRID_STANCES} are "
                "searched (the planner's default has 225)")
        subject = self.subject if self.subject is not None else _default_subject()
        kept, cells = [], []
        for i, x in enumerate(xs):
            for j, y in enumerate(ys):
                try:
                    check_stance(Stance(float(x), float(y), 0.0), subject)
                except InvalidValueError:
                    continue
                for k, theta in enumerate(thetas):
                    kept.append((x, y, theta))
                    cells.append((i, j, k))
        if not kept:
            raise InvalidValueError(
                "every stance of the grid has the feet on the pedestal or is too far "
                f"(pedestal x in {PEDESTAL_FOOTPRINT[0]}, y in {PEDESTAL_FOOTPRINT[1]} m)"
            )
        stances = np.array(kept, dtype=np.float64)
        cells_a = np.array(cells, dtype=np.int64)
        stances.setflags(write=False)
        cells_a.setflags(write=False)
        object.__setattr__(self, "stances", stances)
        object.__setattr__(self, "cells", cells_a)

    def __len__(self) -> int:
        return len(self.stances)

    @property
    def shape(self) -> tuple[int, int, int]:
        """(nx, ny, nθ) of the full grid (before the pedestal check)."""
        return (len(self.xs), len(self.ys), len(self.thetas))

    def stance(self, index: int) -> Stance:
        """The kept stance ``index`` as a :class:`~doffsim.stance.Stance`."""
        return Stance(*(float(v) for v in self.stances[index]))


def default_grid(subject: Anthropometry | None = None) -> StanceGrid:
    """The default stance grid (:data:`DEFAULT_XS` × :data:`DEFAULT_YS` × :data:`DEFAULT_THETAS`).

    x 0.55–1.25 m in 5 cm steps, y −0.45–0.45 m in 7.5 cm steps, θ = π ± 35°
    in 7 steps (11.7°): 1365 cells, ~1180 after the pedestal check for the
    95th-percentile man (the rows x ≤ 0.60 m put his toes on the pedestal).
    """
    return StanceGrid(DEFAULT_XS, DEFAULT_YS, DEFAULT_THETAS, subject)
