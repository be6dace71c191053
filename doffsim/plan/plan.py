"""A robot-assisted doffing plan: what the person and the robot do in one segment.

A :class:`Plan` is what the planning pipelines (``doffsim.pipelines``)
produce per manipulation segment and what a user replays in simulation
(:func:`doffsim.execute.execution.execute_plan`), scores and compares with the
unassisted demonstration. It is self-contained: the subject, the stance and
the tools rebuild the scene; the trajectories and grasp events drive it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from doffsim.demo.types import Subject, check_human_ranges
from doffsim.errors import InvalidValueError, unknown_name
from doffsim.execute.safety import SafetyReport
from doffsim.human.names import JOINTS
from doffsim.plan.scores import ExecutionChecks, Scores
from doffsim.ppe import PPE_ITEMS
from doffsim.robot import names as robot_names
from doffsim.scene.grasp import GRASP_ACTIONS, GRASPERS, GraspEvent
from doffsim.scene.tasks import ITEM_GRASP_SITES
from doffsim.stance import Stance, check_stance
from doffsim.validation import (
    FrozenMap,
    check_frame_times,
    check_ranges,
    frozen64,
    real_array,
    real_scalar,
)

#: The two assistance variants of the thesis (§5): the robot pulls the PPE
#: off a still person, or holds it still while the person moves out.
VARIANTS = ("transfer", "support")
#: Robot joint columns of :attr:`Plan.robot_qpos`: both arms, left then right.
ROBOT_JOINTS = robot_names.arm_joints("left") + robot_names.arm_joints("right")
#: Largest segment index of a plan (a doffing has a handful of phases).
MAX_SEGMENT = 10_000
#: Each robot column's (lower, upper) limit [rad].
ROBOT_JOINT_LIMITS = {joint: robot_names.JOINT_RANGES[joint.split("_", 1)[1]]
                      for joint in ROBOT_JOINTS}
#: How far a plan's robot joint may lie outside Baxter's limit [rad]: the
#: planners keep inside them; a simulated arm's soft limits give way by
#: hundredths of a radian. A value beyond it cannot be commanded.
ROBOT_RANGE_TOLERANCE = dict.fromkeys(ROBOT_JOINTS, 0.05)


@dataclass(frozen=True, eq=False)
class Plan:
    """One assisted alternative for one manipulation segment.

    Construction checks shapes, finiteness, times and names, and stores
    read-only copies of the arrays.

    Attributes:
        task: The PPE item.
        variant: ``"transfer"`` or ``"support"``.
        subject: Who is assisted.
        stance: Where the person stands, in the robot base frame.
        tools: Tool per robot arm (``doffsim.scene.tasks.TASK_TOOLS[task]``).
        segment: Index of the demonstration's manipulation segment planned.
        times: Frame times from 0 [s], strictly increasing, (n,).
        human_qpos: The person's joints per frame, ``JOINTS`` order, (n, 28) [rad; m].
        robot_qpos: Both arms' joints per frame, :data:`ROBOT_JOINTS` order,
            (n, 14) [rad]; an arm the plan does not use holds its home.
        events: Grasps and releases on the plan's clock (robot and person).
        costs: The optimiser's cost terms (raw, by the pipeline's term names)
            and ``"total"``.
        scores: Scores of the executed plan (λ, E, MS, S); None before it is
            executed (:func:`doffsim.evaluate.evaluated`).
        feasible: The planned path passed its pipeline's checks before
            execution (a stance where every waypoint is reachable, not a
            closest fit; within the IK tolerances and Baxter's joint speeds;
            the robot's paths clear of the person and of its own links, as
            each pipeline documents).
        safety: The executed plan's safety report (ISO/TS 15066 per body
            region); None before execution.
        checks: What the execution achieved (item off, penetration,
            closure...); None before execution.
        history: Best cost per optimiser iteration, (k,).
        opened_ties: The item's ties the person opened before the segment
            (the coverall's zipper): released when the execution starts.
    """

    task: str
    variant: str
    subject: Subject
    stance: Stance
    tools: Mapping[str, str]
    segment: int
    times: np.ndarray
    human_qpos: np.ndarray
    robot_qpos: np.ndarray
    events: tuple[GraspEvent, ...] = ()
    costs: Mapping[str, float] = field(default_factory=lambda: FrozenMap({}))
    scores: Scores | None = None
    feasible: bool = True
    safety: SafetyReport | None = None
    checks: ExecutionChecks | None = None
    history: np.ndarray = field(default_factory=lambda: np.zeros(0))
    opened_ties: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.task, str) or self.task not in PPE_ITEMS:
            raise unknown_name("PPE item", self.task, PPE_ITEMS)
        if not isinstance(self.variant, str) or self.variant not in VARIANTS:
            raise unknown_name("plan variant", self.variant, VARIANTS)
        if not isinstance(self.subject, Subject):
            raise InvalidValueError(f"subject must be a Subject; got {type(self.subject).__name__}")
        object.__setattr__(self, "stance", Stance.parse(self.stance))
        check_stance(self.stance, self.subject.anthropometry)
        for arm, tool in dict(self.tools).items():
            if arm not in robot_names.ARMS:
                raise unknown_name("arm", arm, robot_names.ARMS)
            if tool not in robot_names.TOOLS:
                raise unknown_name("tool", tool, robot_names.TOOLS)
        object.__setattr__(self, "tools", FrozenMap(dict(self.tools)))
        segment = self.segment
        if (isinstance(segment, (bool, np.bool_)) or not isinstance(segment, (int, np.integer))
                or not 0 <= segment <= MAX_SEGMENT):
            raise InvalidValueError(
                f"segment must be an index in [0, {MAX_SEGMENT}]; got {segment!r}")
        object.__setattr__(self, "segment", int(self.segment))
        object.__setattr__(self, "segment", int(self.segment))
        times = frozen64(real_array("times", self.times, "an array (n,) of times [s]"))
        if times.ndim != 1 or times.size < 2:
            raise InvalidValueError(f"times must be (n,) with n >= 2 [s]; got shape {times.shape}")
        bad = np.flatnonzero(~(times[1:] > times[:-1]))
        if bad.size:
            i = int(bad[0])
            raise InvalidValueError(
                f"times must increase strictly; times[{i + 1}] = {times[i + 1]} follows "
                f"times[{i}] = {times[i]}")
        n = times.size
        human = _shaped("human_qpos", self.human_qpos, (n, len(JOINTS)))
        robot = _shaped("robot_qpos", self.robot_qpos, (n, len(ROBOT_JOINTS)))
        check_frame_times("times", times)
        check_human_ranges("human_qpos", human, JOINTS)
        check_ranges("robot_qpos", robot, ROBOT_JOINTS, ROBOT_JOINT_LIMITS, ROBOT_RANGE_TOLERANCE,
                     " [rad] (Baxter's joint limits, doffsim.robot.names.JOINT_RANGES)")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "human_qpos", human)
        object.__setattr__(self, "robot_qpos", robot)
        events = tuple(GraspEvent(*e) for e in self.events)
        for e in events:
            if e.grasper not in GRASPERS:
                raise unknown_name("grasper", e.grasper, GRASPERS)
            if e.action not in GRASP_ACTIONS:
                raise unknown_name("grasp action", e.action, GRASP_ACTIONS)
            sites = ITEM_GRASP_SITES[self.task]
            if e.site not in sites:
                raise unknown_name(f"grasp site of the {self.task} (event at {e.time!r} s)",
                                   e.site, sites)
            if e.grasper.startswith("robot/"):
                arm = e.grasper.split("/", 1)[1]
                if arm not in self.tools:
                    raise InvalidValueError(
                        f"the event at {e.time!r} s uses the {arm} arm, but tools "
                        f"{dict(self.tools)} names no tool for it")
                if self.tools[arm] != sites[e.site]:
                    raise InvalidValueError(
                        f"the event at {e.time!r} s takes the {self.task}'s {e.site} with the "
                        f"{arm} arm's {self.tools[arm]}; that site is taken with a "
                        f"{sites[e.site]}")
            if not times[0] - 1e-9 <= e.time <= times[-1] + 1e-9:
                raise InvalidValueError(
                    f"event {e} lies outside the plan's times [{times[0]}, {times[-1]}] s")
        object.__setattr__(self, "events", events)
        costs = {str(k): real_scalar(f"costs[{k!r}]", v, "a finite real number")
                 for k, v in dict(self.costs).items()}
        object.__setattr__(self, "costs", FrozenMap(costs))
        for name, kind in (("scores", Scores), ("safety", SafetyReport),
                           ("checks", ExecutionChecks)):
            value = getattr(self, name)
            if value is not None and not isinstance(value, kind):
                raise InvalidValueError(
                    f"{name} must be a {kind.__name__} or None; got {type(value).__name__}")
        object.__setattr__(self, "feasible", bool(self.feasible))
        history = frozen64(real_array("history", self.history, "an array (k,) of costs"))
        if history.ndim != 1:
            raise InvalidValueError(f"history must be (k,); got shape {history.shape}")
        object.__setattr__(self, "history", history)
        opened = tuple(self.opened_ties)
        if any(not isinstance(t, str) or not t for t in opened) or len(set(opened)) != len(opened):
            raise InvalidValueError(
                f"opened_ties must be distinct non-empty tie names; got {self.opened_ties!r}")
        object.__setattr__(self, "opened_ties", opened)

    @property
    def duration(self) -> float:
        """Plan length [s]."""
        return float(self.times[-1] - self.times[0])

    @property
    def safe(self) -> bool:
        """No contact force above its ISO/TS 15066 limit (True before execution)."""
        return self.safety is None or self.safety.safe

    @property
    def off_body(self) -> bool:
        """The executed plan took the item off the person (False before execution)."""
        return self.checks is not None and self.checks.off_body

    @property
    def score(self) -> float:
        """S = E + λ + 1/MS of the executed plan (inf before it is scored, or without S)."""
        if self.scores is None or self.scores.score is None:
            return float("inf")
        return self.scores.score

    @property
    def arms(self) -> tuple[str, ...]:
        """The robot arms that hold the item at some point (from the events)."""
        used = {e.grasper.split("/")[1] for e in self.events if e.grasper.startswith("robot/")}
        return tuple(a for a in robot_names.ARMS if a in used)

    def arm_qpos(self, arm: str) -> np.ndarray:
        """One arm's joints per frame, (n, 7) [rad]."""
        if arm not in robot_names.ARMS:
            raise unknown_name("arm", arm, robot_names.ARMS)
        start = 0 if arm == "left" else 7
        return self.robot_qpos[:, start : start + 7]


def _shaped(name: str, value: object, shape: tuple[int, int]) -> np.ndarray:
    arr = real_array(name, value, f"an array {shape}")
    if arr.shape != shape:
        raise InvalidValueError(f"{name} must have shape {shape}; got {arr.shape}")
    return frozen64(arr)
