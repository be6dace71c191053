"""Executing a plan in the full simulation: contacts, ties, 2 ms steps (the check).

The planners score candidates in a reduced, contact-free model
(``doffsim.pipelines.planning_model``); the chosen plan is then replayed
here in the full scene — the person, the robot and the PPE with every
contact, the item's ties breaking by force — to verify that it works: the
item comes off, nobody is pushed through, no contact force exceeds its
ISO/TS 15066 limit (:class:`doffsim.execute.safety.SafetyMonitor`). The executed
trajectory is what the plan's scores (λ, E, MS, S) are computed from.

Servo targets are interpolated linearly between the plan's frames; grasp
events switch the grasp welds on and off at their times. If the plan starts
away from the scene's home pose, a pre-roll (:data:`PRE_ROLL`) first moves
the person and the robot there with the item worn (not part of the plan's
clock). After the last frame the scene runs on for :data:`SETTLE` so that a
released item falls and comes to rest.

With the person's own steps (``before``, :class:`~doffsim.process.person_steps.PersonSteps`:
the coverall's unzipping), the execution is the whole assisted procedure:
the person first does those steps in the same scene (the robot holding
its home pose), releasing the ties as the demonstration did, and the plan
starts where they end. Their frames come first (``Execution.lead_frames``).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field

import mujoco
import numpy as np

from doffsim import contacts
from doffsim.context import RunContext, context_or_new
from doffsim.demo.types import TREMOR_TIME, check_seed
from doffsim.errors import InvalidValueError, unknown_name
from doffsim.execute.safety import SafetyMonitor, SafetyReport
from doffsim.human import names as human_names
from doffsim.plan.plan import Plan
from doffsim.ppe.state import PpeState, ppe_state
from doffsim.ppe.ties import TieMonitor
from doffsim.process.person_steps import PersonSteps
from doffsim.robot import names as robot_names
from doffsim.scene.grasp import GraspError, GraspEvent, grasp, release
from doffsim.scene.handle import SceneHandle
from doffsim.scene.simulate import warning_counts
from doffsim.validation import FrozenMap, require

#: Move from home to the plan's first frame before the plan starts [s].
PRE_ROLL = 1.0
#: Run on after the last frame so that a released item settles [s].
SETTLE = 1.0
#: Clearances and tool speeds are measured every this many physics steps (50 ms;
#: contact forces every step).
DISTANCE_EVERY = 25
#: A grasp closes when the tool or hand is this close to the site [m]
#: (a little more than the demonstrations' 3 cm: servo lag).
GRASP_REACH = 0.04


@dataclass(frozen=True, eq=False)
class Execution:
    """What happened when a plan ran in the full scene.

    Attributes:
        plan: The plan executed.
        model: The scene (kept for scoring and rendering).
        handle: Its handle.
        times: Plan frame times [s] (n,), then the settling frames.
        qpos: Full scene configuration at each of those times, (m, nq).
        contact_force: Largest contact force on the person from the robot or
            the PPE it holds, over each frame's steps, (m,) [N].
        plan_frames: How many of the frames belong to the plan (after the
            lead frames; the rest settle).
        final: The item's state at the end.
        safety: The safety report over the plan and the settling time.
        robot_penetration: Deepest robot-to-person contact over the run [m], >= 0.
        grasp_failures: Events that could not be carried out (too far).
        released_ties: Ties that broke, in order.
        warnings: MuJoCo warnings (name -> count); none is expected.
        lead_frames: Frames of the person's own steps before the plan's
            first frame (0 without them); ``times`` starts at the first.
    """

    plan: Plan
    model: mujoco.MjModel
    handle: SceneHandle
    times: np.ndarray
    qpos: np.ndarray
    contact_force: np.ndarray
    plan_frames: int
    final: PpeState
    safety: SafetyReport
    robot_penetration: float
    grasp_failures: tuple[GraspEvent, ...] = ()
    released_ties: tuple[str, ...] = ()
    warnings: Mapping[str, int] = field(default_factory=lambda: FrozenMap({}))
    lead_frames: int = 0

    @property
    def off_body(self) -> bool:
        """The item ended off the person."""
        return self.final.off_body

    @property
    def plan_span(self) -> slice:
        """The plan's frames (after the person's own steps, before the settling)."""
        return slice(self.lead_frames, self.lead_frames + self.plan_frames)

    @property
    def procedure_span(self) -> slice:
        """The person's own steps and the plan: every frame but the settling."""
        return slice(0, self.lead_frames + self.plan_frames)

    @property
    def plan_times(self) -> np.ndarray:
        """Times of the plan's frames on the execution's clock [s], (n,)."""
        return self.times[self.plan_span]

    @property
    def plan_qpos(self) -> np.ndarray:
        """Configurations over the plan's frames only, (n, nq)."""
        return self.qpos[self.plan_span]


class _Servos:
    """Writes interpolated plan targets into ``ctrl`` (with the person's tremor, if any)."""

    def __init__(self, handle: SceneHandle, plan: Plan, model: mujoco.MjModel,
                 tremor: float, seed: int) -> None:
        self.human = _as_slice(handle.human.actuators)
        self.arms = {arm: _as_slice(handle.arms[arm].actuators) for arm in robot_names.ARMS}
        self.plan = plan
        self.tremor_std = tremor
        self.rng = np.random.default_rng(seed)
        self.noise = np.zeros(len(handle.human.actuators))
        arm_joints = human_names.arm_joints("left") + human_names.arm_joints("right")
        self.arm_mask = np.array([j in arm_joints for j in human_names.JOINTS])
        self.low, self.high = model.actuator_ctrlrange[self.human].T
        self.decay = np.exp(-model.opt.timestep / TREMOR_TIME)
        self.kick = self.tremor_std * np.sqrt(1.0 - self.decay**2)

    def set(self, data: mujoco.MjData, human: np.ndarray, robot: np.ndarray) -> None:
        if self.tremor_std > 0:  # the generator's tremor, per physics step
            self.noise = self.decay * self.noise + self.kick * self.rng.standard_normal(
                self.noise.size)
            human = np.minimum(np.maximum(human + np.where(self.arm_mask, self.noise, 0.0),
                                          self.low), self.high)
        data.ctrl[self.human] = human
        data.ctrl[self.arms["left"]] = robot[:7]
        data.ctrl[self.arms["right"]] = robot[7:]


class _PlanRunner:
    """Steps a plan through the full scene, with its monitors (see :func:`execute_plan`)."""

    def __init__(self, plan: Plan, tremor: float, seed: int, context: RunContext,
                 before: PersonSteps | None = None) -> None:
        self.plan = plan
        self.before = before
        self.model, self.handle = context.scene(
            plan.subject.anthropometry, plan.stance, ppe=plan.task, tools=plan.tools)
        model = self.model
        self.data = mujoco.MjData(model)
        self.handle.reset(model, self.data)
        ties = self.handle.ppe_item.ties if self.handle.ppe_item is not None else {}
        self._tie_eqs = ties
        opened = before.ties if before is not None else ()
        for name in (*plan.opened_ties, *opened):
            if name not in ties:
                raise unknown_name(f"{plan.task} tie", name, tuple(ties))
        if before is not None and not set(plan.opened_ties) <= set(opened):
            raise InvalidValueError(
                f"the person's steps release {list(opened)}, not every tie the plan takes as "
                f"opened ({list(plan.opened_ties)})")
        if before is None:
            for name in plan.opened_ties:  # opened by the person before the segment
                self.data.eq_active[ties[name]] = 0
        self.servos = _Servos(self.handle, plan, model, tremor, seed)
        self.ties = TieMonitor(model, self.handle)
        self.safety = SafetyMonitor(model, self.handle)
        # Collision geoms by their collision bit (doffsim.contacts).
        self._robot_geom = (model.geom_contype & contacts.ROBOT) > 0
        self._human_geom = (model.geom_contype & contacts.HUMAN) > 0
        self.penetration = 0.0
        self.failures: list[GraspEvent] = []
        self.released: list[str] = []
        self.steps = 0
        self.frame_force = 0.0
        self.forces: list[float] = []

    def _home(self) -> tuple[np.ndarray, np.ndarray]:
        h = self.handle
        human = h.home_qpos[h.human.qpos]
        robot = np.concatenate([h.home_qpos[h.arms[a].qpos] for a in robot_names.ARMS])
        return human, robot

    def step(self) -> None:
        model, data = self.model, self.data
        mujoco.mj_step(model, data)
        self.released += self.ties.update(model, data)
        self.steps += 1
        self.safety.update(data, distances=self.steps % DISTANCE_EVERY == 0)
        self.frame_force = max(self.frame_force, self.safety.step_force)
        n = data.ncon
        if n:
            g1, g2 = data.contact.geom1[:n], data.contact.geom2[:n]
            mask = (self._robot_geom[g1] & self._human_geom[g2]) | (
                self._robot_geom[g2] & self._human_geom[g1])
            if mask.any():
                self.penetration = max(self.penetration, float(-data.contact.dist[:n][mask].min()))

    def follow(self, times: np.ndarray, targets, events, shift: float,
               out_times: list, out_qpos: list) -> None:
        """Servos from frame to frame, each frame recorded on the execution's clock.

        ``targets(k, w)`` gives the (human, robot) servo targets a fraction
        ``w`` of the way from frame ``k`` to ``k + 1``; ``events(t)`` runs
        after every step (``t`` on ``times``' clock); ``shift`` maps that
        clock to the execution's.
        """
        data, dt = self.data, self.model.opt.timestep
        events(times[0])
        out_times.append(times[0] + shift)
        out_qpos.append(data.qpos.copy())
        self._frame_done()
        for k in range(times.size - 1):
            span = times[k + 1] - times[k]
            steps = max(round(span / dt), 1)
            for s in range(1, steps + 1):
                w = s / steps
                self.servos.set(data, *targets(k, w))
                self.step()
                events(times[k] + w * span)
            out_times.append(times[k + 1] + shift)
            out_qpos.append(data.qpos.copy())
            self._frame_done()

    def person_steps(self, times: list[float], qpos: list[np.ndarray]) -> None:
        """The person's own steps, the robot at home: frames recorded into ``times``/``qpos``."""
        steps, data = self.before, self.data
        _, robot = self._home()
        pending = sorted(steps.events, key=lambda e: e.time)
        ties = list(steps.tie_releases)
        q = steps.human_qpos

        def events(t: float) -> None:
            while ties and ties[0].time <= t + 1e-9:
                data.eq_active[self._tie_eqs[ties.pop(0).tie]] = 0
            self.apply_events(t, pending)

        self.follow(steps.times, lambda k, w: ((1 - w) * q[k] + w * q[k + 1], robot), events,
                    0.0, times, qpos)
        events(np.inf)  # anything left (a release at the last instant)

    def pre_roll(self) -> None:
        plan = self.plan
        human0, robot0 = self._home()
        if self.before is not None:
            human0 = self.before.human_qpos[-1]
        if np.allclose(human0, plan.human_qpos[0], atol=1e-3) and np.allclose(
                robot0, plan.robot_qpos[0], atol=1e-3):
            return
        steps = round(PRE_ROLL / self.model.opt.timestep)
        for k in range(1, steps + 1):
            s = _min_jerk(k / steps)
            self.servos.set(self.data, human0 + s * (plan.human_qpos[0] - human0),
                            robot0 + s * (plan.robot_qpos[0] - robot0))
            self.step()

    def _frame_done(self) -> None:
        self.forces.append(self.frame_force)
        self.frame_force = 0.0

    def apply_events(self, t: float, pending: list[GraspEvent]) -> None:
        while pending and pending[0].time <= t + 1e-9:
            event = pending.pop(0)
            if event.action == "grasp":
                try:
                    grasp(self.data, event.grasper, event.site, max_distance=GRASP_REACH)
                except GraspError:
                    self.failures.append(event)
            else:
                release(self.data, event.grasper, event.site)

    def run(self) -> Execution:
        plan, model, data = self.plan, self.model, self.data
        times, qpos = [], []
        frame = float(np.median(np.diff(plan.times)))
        shift = 0.0  # plan clock -> execution clock
        if self.before is not None:
            self.person_steps(times, qpos)
            shift = times[-1] + frame - plan.times[0]
        lead = len(times)
        self.pre_roll()
        if self.before is None:
            data.time = 0.0  # the plan's clock
        pending = sorted(plan.events, key=lambda e: e.time)
        human, robot = plan.human_qpos, plan.robot_qpos
        self.follow(plan.times,
                    lambda k, w: ((1 - w) * human[k] + w * human[k + 1],
                                  (1 - w) * robot[k] + w * robot[k + 1]),
                    lambda t: self.apply_events(t, pending), shift, times, qpos)
        plan_frames = len(times) - lead
        dt = model.opt.timestep
        per_frame = max(round(frame / dt), 1)
        for k in range(1, round(SETTLE / frame) + 1):
            for _ in range(per_frame):
                self.step()
            times.append(plan.times[-1] + shift + k * per_frame * dt)
            qpos.append(data.qpos.copy())
            self._frame_done()
        mujoco.mj_forward(model, data)
        return Execution(
            plan=plan, model=model, handle=self.handle, times=np.array(times),
            qpos=np.array(qpos), contact_force=np.array(self.forces), plan_frames=plan_frames,
            final=ppe_state(model, data, self.handle), safety=self.safety.report(),
            robot_penetration=self.penetration, grasp_failures=tuple(self.failures),
            released_ties=tuple(self.released), warnings=FrozenMap(warning_counts(data)),
            lead_frames=lead,
        )


def _as_slice(indices) -> slice | np.ndarray:
    """A run of consecutive indices as a slice (cheaper to index with), else the array."""
    a = np.asarray(indices, dtype=np.int64)
    if a.size and np.all(np.diff(a) == 1):
        return slice(int(a[0]), int(a[-1]) + 1)
    return a


def _min_jerk(tau: float) -> float:
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


def execute_plan(plan: Plan, style_noise: bool = False, seed: int | None = None, *,
                 context: RunContext | None = None,
                 before: PersonSteps | None = None) -> Execution:
    """Runs a plan in the full scene and reports what happened.

    Args:
        plan: A plan from a pipeline or :func:`doffsim.plan.io.load_plan`.
        style_noise: Let the person follow the expected motion with their
            own tremor (``plan.subject.style.tremor``, as in the
            demonstrations) instead of exactly.
        seed: Seed of that noise (default the subject's seed).
        context: The run's scenes (default a fresh one).
        before: The person's own steps before the plan
            (``ProcessedSegment.person_steps``): executed first, in the same
            scene; they release the ties the plan takes as opened.

    Returns:
        The :class:`Execution`.

    Raises:
        InvalidValueError: For a ``plan`` that is not a Plan (a path: load it
            with :func:`doffsim.plan.io.load_plan`), a bad flag or seed.
    """
    if not isinstance(plan, Plan):
        hint = (" (load a file with doffsim.load_plan)"
                if isinstance(plan, (str, os.PathLike)) else "")
        raise InvalidValueError(f"execute_plan needs a Plan{hint}; got {type(plan).__name__}")
    if not isinstance(style_noise, bool):
        raise InvalidValueError(f"style_noise must be True or False; got {style_noise!r}")
    if seed is not None:
        seed = check_seed(seed)
    if before is not None:
        require("before", before, PersonSteps,
                "None or PersonSteps (ProcessedSegment.person_steps)")
    tremor = plan.subject.style.tremor if style_noise else 0.0
    runner = _PlanRunner(plan, tremor, plan.subject.seed if seed is None else seed,
                         context_or_new(context), before)
    return runner.run()
