"""A study's parameters: subjects, items, seed, margins, optimiser effort and the stance grid."""

from __future__ import annotations

import dataclasses
import hashlib
import math
import zlib
from dataclasses import dataclass

import numpy as np

from doffsim.demo.behaviour import BEHAVIOURS, behaviour_for_study
from doffsim.demo.behaviour_rates import default_rates_path
from doffsim.demo.subjects import MAX_SUBJECTS, simulated_subjects
from doffsim.demo.techniques import check_technique
from doffsim.demo.types import Subject
from doffsim.errors import InvalidValueError, unknown_name
from doffsim.ik.stance_grid import StanceGrid
from doffsim.metrics.depth_sensor import depth_sensor
from doffsim.planner import SETTING_RANGES, PlannerSettings, check_margin
from doffsim.ppe import PPE_ITEMS
from doffsim.validation import check_count, real_scalar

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
        population: CEM candidates per iteration (default: ``doffsim plan``'s,
            :class:`~doffsim.planner.PlannerSettings`).
        iterations: CEM iterations (default: ``doffsim plan``'s).
        record: Write Rerun recordings.
        stance_xs: Stance grid x values [m] (both pipelines search it).
        stance_ys: Stance grid y values [m].
        stance_thetas: Stance grid yaws [rad].
        behaviour: ``"observed"`` (the subjects' drawn techniques and face
            touches, ``models/human/behaviour.csv``) or ``"clean"``
            (guideline techniques, no events), ``doffsim.demo.behaviour.BEHAVIOURS``.
        techniques: (item, technique) pairs forced for every subject, sorted by item.
        sensor: How FD is measured: ``"exact"`` (the surfaces) or
            ``"kinect"`` (a simulated Kinect v2, ``doffsim.metrics.depth_sensor``).
    """

    subjects: int = 10
    tasks: tuple[str, ...] = PPE_ITEMS
    seed: int = 0
    eps_d: float = 0.1
    eps_e: float = 7.0
    population: int = PlannerSettings.population
    iterations: int = PlannerSettings.iterations
    record: bool = True
    stance_xs: tuple[float, ...] = STUDY_XS
    stance_ys: tuple[float, ...] = STUDY_YS
    stance_thetas: tuple[float, ...] = STUDY_THETAS
    behaviour: str = "observed"
    techniques: tuple[tuple[str, str], ...] = ()
    sensor: str = "exact"

    def __post_init__(self) -> None:
        if isinstance(self.tasks, str) or not isinstance(self.tasks, (tuple, list)):
            raise InvalidValueError(f"tasks must be a tuple of item names (of "
                                    f"{', '.join(PPE_ITEMS)}); got {self.tasks!r}")
        object.__setattr__(self, "tasks", tuple(self.tasks))
        for name in ("stance_xs", "stance_ys", "stance_thetas"):
            values = getattr(self, name)
            if isinstance(values, (str, bytes)) or not isinstance(values, (tuple, list)):
                raise InvalidValueError(f"{name} must be a tuple of numbers; got {values!r}")
            object.__setattr__(self, name, tuple(
                real_scalar(f"{name}[{k}]", v, "a finite number") for k, v in enumerate(values)))
        for task in self.tasks:
            if task not in PPE_ITEMS:
                raise unknown_name("PPE item", task, PPE_ITEMS)
        if not self.tasks:
            raise InvalidValueError("tasks must name at least one item")
        if len(set(self.tasks)) != len(self.tasks):
            raise InvalidValueError(f"tasks must not repeat; got {self.tasks}")
        # The planner's ranges (doffsim.planner.SETTING_RANGES, MARGIN_RANGES).
        ranges = {"subjects": (1, MAX_SUBJECTS), "seed": SETTING_RANGES["seed"],
                  "population": SETTING_RANGES["population"],
                  "iterations": SETTING_RANGES["iterations"]}
        for name, (lo, hi) in ranges.items():
            object.__setattr__(self, name, check_count(name, getattr(self, name), lo, hi))
        for name in ("eps_d", "eps_e"):
            object.__setattr__(self, name, check_margin(name, getattr(self, name)))
        if not isinstance(self.record, bool):
            raise InvalidValueError(f"record must be True or False; got {self.record!r}")
        self.grid()  # the stance grid's own checks (empty, repeated, unsorted values)
        if self.behaviour not in BEHAVIOURS:
            raise unknown_name("behaviour", self.behaviour, BEHAVIOURS)
        if isinstance(self.techniques, (str, bytes)) or not isinstance(
                self.techniques, (tuple, list)) or not all(
                isinstance(p, (tuple, list)) and len(p) == 2 for p in self.techniques):
            raise InvalidValueError(f"techniques must be (item, technique) pairs; got "
                                    f"{self.techniques!r}")
        pairs = tuple(sorted((item, check_technique(item, name)) for item, name in self.techniques))
        if len({item for item, _ in pairs}) != len(pairs):
            raise InvalidValueError(f"techniques names an item twice: {pairs}")
        object.__setattr__(self, "techniques", pairs)
        depth_sensor(self.sensor)  # the name's check

    def sensor_seed(self, task: str, index: int, condition: str) -> int:
        """The noise seed of one trial's sensor: the study seed, item, subject, condition."""
        key = [self.seed, zlib.crc32(task.encode()), index, zlib.crc32(condition.encode())]
        return int(np.random.SeedSequence(key).generate_state(1)[0])

    def subject(self, index: int) -> Subject:
        """The study's subject ``index`` (0-based), with its behaviour under the switches.

        Raises:
            InvalidValueError: For an index outside the study's population.
        """
        index = check_count("index", index, 0, self.subjects - 1, "a subject of the study: ")
        # Subject k of any population of more than k (the prefix property).
        subject = simulated_subjects(index + 1, self.seed)[index]
        behaviour = behaviour_for_study(subject.behaviour, self.behaviour, dict(self.techniques))
        return dataclasses.replace(subject, behaviour=behaviour)

    def as_json(self) -> dict:
        """The configuration as a JSON object."""
        out = dataclasses.asdict(self)
        for name in ("tasks", "stance_xs", "stance_ys", "stance_thetas"):
            out[name] = list(getattr(self, name))
        out["techniques"] = [list(p) for p in self.techniques]
        # The rates the observed behaviour is drawn from: a study resumed
        # after the file changed would mix two populations.
        out["behaviour_rates_sha256"] = hashlib.sha256(
            default_rates_path().read_bytes()).hexdigest()
        return out

    def grid(self) -> StanceGrid:
        """The stance grid both pipelines search."""
        return StanceGrid(self.stance_xs, self.stance_ys, self.stance_thetas)


#: ``--budget``'s named budgets: (population, iterations).
BUDGETS = {"plan": (PlannerSettings.population, PlannerSettings.iterations), "quick": (16, 4)}


def parse_budget(text: str) -> tuple[int, int]:
    """An optimiser budget (population, iterations) from ``--budget``.

    ``plan``: ``doffsim plan``'s 32 × 10; ``quick``: 16 × 4, the study's
    budget before; ``POPxITER``: e.g. ``24x6``.

    Raises:
        InvalidValueError: For anything else, or numbers outside the planner's ranges.
    """
    if not isinstance(text, str):
        raise InvalidValueError(f"--budget must be text like 32x10; got {text!r}")
    key = text.strip().lower()
    if key in BUDGETS:
        return BUDGETS[key]
    parts = key.split("x")
    if len(parts) != 2 or not all(p.strip().isdigit() for p in parts):
        raise InvalidValueError(f"--budget {text!r} is not one of {', '.join(BUDGETS)} or "
                                "POPULATIONxITERATIONS (e.g. 32x10)")
    population, iterations = (int(p) for p in parts)
    for name, value in (("population", population), ("iterations", iterations)):
        check_count(f"--budget's {name}", value, *SETTING_RANGES[name])
    return population, iterations
