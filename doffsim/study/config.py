"""A study's parameters: subjects, items, seed, margins, optimiser effort and the stance grid."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from doffsim.errors import InvalidValueError, unknown_name
from doffsim.ik.stance_grid import StanceGrid
from doffsim.ppe import PPE_ITEMS

#: Items whose support variant the thesis does not plan (Table 7.1: the
#: coverall comes off by transfer motions only).
NO_SUPPORT = ("coverall",)
#: The study's default stance grid [m, m, rad]: a 3 × 3 neighbourhood in
#: front of Baxter, facing it; coarser than the planner's default
#: (``doffsim.pipelines.common.planning_grid``) so that a 10-subject study
#: stays within minutes.
STUDY_XS = (0.8, 0.9, 1.0)
STUDY_YS = (-0.15, 0.0, 0.15)
STUDY_THETAS = (math.pi,)
#: Rough wall time of one unit per item [s] (``benchmarks/run.py``,
#: ``plan_seconds_<item>``, 2 cores). Only the order of the work uses it:
#: the longest units go first, so no worker is left with a long unit while
#: the other one idles at the end (results do not depend on the order).
UNIT_SECONDS = {"hood": 41.0, "coverall": 38.0, "faceshield": 17.0, "apron": 17.0,
                "goggles": 14.0}


@dataclass(frozen=True)
class StudyConfig:
    """Every parameter of a study run (written to ``config.json``).

    Attributes:
        subjects: Number of simulated subjects.
        tasks: Items, in the order of the tables.
        seed: Population and optimiser seed.
        eps_d: Hands-to-face margin ε_d [m] (thesis 0.1).
        eps_e: Acceptable effort score ε_e (thesis 7).
        population: CEM candidates per iteration.
        iterations: CEM iterations.
        record: Write Rerun recordings.
        stance_xs: Stance grid x values [m] (both pipelines search it).
        stance_ys: Stance grid y values [m].
        stance_thetas: Stance grid yaws [rad].
    """

    subjects: int = 10
    tasks: tuple[str, ...] = PPE_ITEMS
    seed: int = 0
    eps_d: float = 0.1
    eps_e: float = 7.0
    population: int = 16
    iterations: int = 4
    record: bool = True
    stance_xs: tuple[float, ...] = STUDY_XS
    stance_ys: tuple[float, ...] = STUDY_YS
    stance_thetas: tuple[float, ...] = STUDY_THETAS

    def __post_init__(self) -> None:
        object.__setattr__(self, "tasks", tuple(self.tasks))
        for name in ("stance_xs", "stance_ys", "stance_thetas"):
            object.__setattr__(self, name, tuple(float(v) for v in getattr(self, name)))
        for task in self.tasks:
            if task not in PPE_ITEMS:
                raise unknown_name("PPE item", task, PPE_ITEMS)
        if not self.tasks:
            raise InvalidValueError("tasks must name at least one item")
        if len(set(self.tasks)) != len(self.tasks):
            raise InvalidValueError(f"tasks must not repeat; got {self.tasks}")
        for name in ("subjects", "seed", "population", "iterations"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < (
                    0 if name == "seed" else 1):
                raise InvalidValueError(f"{name} must be an integer >= "
                                        f"{0 if name == 'seed' else 1}; got {value!r}")
        for name in ("eps_d", "eps_e"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise InvalidValueError(f"{name} must be a finite number >= 0; got {value!r}")

    def as_json(self) -> dict:
        """The configuration as a JSON object."""
        out = dataclasses.asdict(self)
        for name in ("tasks", "stance_xs", "stance_ys", "stance_thetas"):
            out[name] = list(getattr(self, name))
        return out

    def grid(self) -> StanceGrid:
        """The stance grid both pipelines search."""
        return StanceGrid(self.stance_xs, self.stance_ys, self.stance_thetas)
