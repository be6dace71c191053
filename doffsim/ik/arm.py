"""Differential inverse kinematics of Baxter's arms with mink.

IK runs on a robot-only model with the scene's tools (the arm kinematics
and the world frame are the scene's), so no human or PPE coordinate is an IK
variable (STACK_NOTES.md: mink treats every DOF as one). A posture task
keeps the other arm where it is; joint ranges, joint speeds and
self-collision are hard limits (mink's, with fewer QP rows:
:mod:`doffsim.ik.limits`). Solving starts from the given configuration, by
default Baxter's bent ``home`` pose (q = 0 is a straight, singular arm).

A solve gives up early once it stalls (:data:`STALL_WINDOW`), a two-arm
solve once its joints stand still (:data:`PAIR_STILL_STEP`), and each
:class:`ArmIK` remembers its solves (a
:class:`~doffsim.validation.BoundedMemo`): a run keeps one
ArmIK per tool choice (:class:`doffsim.context.RunContext`), so the transfer
and support pipelines, which search the same stances for the same first
grasp pose, solve each question once.

Build (``ArmIK``) and solve (``ArmIK.solve``) are separate.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping
from typing import NamedTuple

import mink
import mujoco
import numpy as np

from doffsim.errors import unknown_name
from doffsim.ik.clearance import ClearanceBound
from doffsim.ik.limits import JointBoxLimit, NearCollisionLimit
from doffsim.ik.qp import PostureTask, solve_ik_velocity
from doffsim.robot import names
from doffsim.robot.baxter import check_tools, home_configuration, load_baxter_spec
from doffsim.scene.handle import descends
from doffsim.validation import BoundedMemo, FrozenMap, real_array

#: Convergence: 1 mm and 0.01 rad (the Baxter model's FK tolerance).
POSITION_TOLERANCE = 1e-3
ROTATION_TOLERANCE = 1e-2
IK_DT = 0.01  # [s] integration step; only the limits see it
IK_DAMPING = 1e-3
#: Cost of the two tools' relative pose against the lead tool's pose (solve_pair).
PAIR_COST = 100.0
#: Baxter's joint speed limits [rad/s] (URDF: 1.5 shoulder and elbow, 4 wrist).
JOINT_SPEEDS = FrozenMap({
    j: (1.5 if j.split("_")[1][0] in "se" else 4.0) for arm in names.ARMS
    for j in names.arm_joints(arm)})
#: A solve gives up once its error (position [m] + STALL_ROTATION_WEIGHT ×
#: rotation [rad]) fell by less than
#: STALL_PROGRESS of itself over the last STALL_WINDOW iterations: an arm
#: held at a joint limit or collision bound short of an unreachable target.
#: Over the goggles, face shield and hood transfer builds (22613 converged
#: solves) no solve that converged would have stopped; the failed ones
#: stopped 45-50 % sooner. Single-arm solves only (solve_pair: PAIR_STILL_STEP).
STALL_WINDOW = 30
STALL_PROGRESS = 0.01
STALL_ROTATION_WEIGHT = 0.1  # [m/rad]
#: solve_pair stops once its joints stand still: every joint's step under
#: PAIR_STILL_STEP for PAIR_STILL_ITERATIONS iterations in a row (a joint or
#: collision bound, or the closure, holds the lead short of a target out of
#: reach). The steps keep shrinking then, so the iterations left in the
#: budget would move no joint by more than PAIR_STILL_STEP each (6e-5 rad at
#: most for a 60-iteration waypoint). In a coverall placement 520 of 1165
#: waypoints ran to that budget; the rule cut its iterations from 31975 to
#: 14962, with the same study tables. Unlike the single-arm stall rule this
#: looks at the motion, not the error: a pair still sliding along a bound
#: keeps going.
PAIR_STILL_STEP = 1e-6  # [rad]
PAIR_STILL_ITERATIONS = 3
#: Solves an ArmIK remembers (each memo, least recently used out first).
SOLVE_CACHE_SIZE = 4096


class IkResult(NamedTuple):
    """Result of one IK solve.

    Attributes:
        q: The arm's 7 joint angles [rad] (s0 ... w2).
        converged: Both tolerances met.
        position_error: Tool centre point to target [m].
        rotation_error: Tool frame to target frame [rad].
        iterations: IK iterations used.
    """

    q: np.ndarray
    converged: bool
    position_error: float
    rotation_error: float
    iterations: int


class Stall:
    """Call with each IK iteration's errors; True once it stalls (:data:`STALL_WINDOW`)."""

    def __init__(self) -> None:
        self._errors: deque[float] = deque(maxlen=STALL_WINDOW + 1)

    def __call__(self, position: float, rotation: float) -> bool:
        """Records this iteration's position [m] and rotation [rad] errors; True if stalled."""
        error = float(position) + STALL_ROTATION_WEIGHT * float(rotation)
        self._errors.append(error)
        if len(self._errors) <= STALL_WINDOW:
            return False
        before = self._errors[0]
        return before - error < STALL_PROGRESS * before


class ArmIK:
    """IK for the tool site of either Baxter arm.

    Args:
        tools: Tool per arm, as in the scene (``"gripper"`` or ``"suction"``).

    Attributes:
        solves: :meth:`solve`'s remembered answers.
        batch_solves: :class:`doffsim.ik.batch.BatchArmIK`'s first-waypoint
            solves on this model, ``(arm, target, budget) -> (q, converged,
            iterations)``; kept apart from :attr:`solves` (they agree up to
            rounding only).
        collision_limit: The self-collision limit (mink rows of the pairs
            :func:`_collision_pairs` watches).
    """

    def __init__(self, tools: Mapping[str, str] | None = None) -> None:
        self.tools = check_tools(tools)
        self.solves = BoundedMemo(SOLVE_CACHE_SIZE)
        self.batch_solves = BoundedMemo(SOLVE_CACHE_SIZE)
        self._clearance: dict[str, ClearanceBound] = {}
        self.model = load_baxter_spec(self.tools).compile()
        self.configuration = mink.Configuration(self.model)
        home = home_configuration()
        self.home = self.model.qpos0.copy()
        for j in range(self.model.njnt):
            self.home[self.model.jnt_qposadr[j]] = home.get(self.model.joint(j).name, 0.0)
        self._qpos = {
            arm: np.array([self.model.joint(n).qposadr[0] for n in names.arm_joints(arm)])
            for arm in names.ARMS
        }
        self._tasks = {
            arm: mink.FrameTask(
                names.tool_site(arm),
                "site",
                position_cost=1.0,
                orientation_cost=1.0,
                lm_damping=1.0,
            )
            for arm in names.ARMS
        }
        self._posture = PostureTask(self.model, cost=1e-3)
        # The other tool relative to the lead's (two-arm closure), per lead arm.
        self._pairs = {
            lead: mink.RelativeFrameTask(
                names.tool_site("left" if lead == "right" else "right"),
                "site",
                names.tool_site(lead),
                "site",
                position_cost=PAIR_COST,
                orientation_cost=PAIR_COST,
                lm_damping=1.0,
            )
            for lead in names.ARMS
        }
        # Joint limits, and Baxter's joint speed limits (URDF: 1.5 rad/s
        # shoulder and elbow, 4 rad/s wrist) that keep each step small, so
        # the linearised collision limit cannot tunnel through the torso
        # (STACK_NOTES.md): mink's ConfigurationLimit and VelocityLimit.
        self.joint_limit = JointBoxLimit(self.model, JOINT_SPEEDS)
        self.collision_limit = NearCollisionLimit(
            self.model,
            _collision_pairs(self.model),
            minimum_distance_from_collisions=0.01,
            collision_detection_distance=0.05,
        )
        self._limits = [self.joint_limit, self.collision_limit]

    def tool_pose(self, arm: str, q: np.ndarray) -> np.ndarray:
        """T_world_tool (4, 4) of one arm at joint angles ``q`` (7,)."""
        qpos = self.home.copy()
        qpos[self._qpos[self.check_arm(arm)]] = q
        self.configuration.update(qpos)
        frame = self.configuration.get_transform_frame_to_world(names.tool_site(arm), "site")
        return frame.as_matrix()

    def solve(
        self,
        arm: str,
        T_world_target: np.ndarray,
        q_init: np.ndarray | None = None,
        max_iterations: int = 300,
    ) -> IkResult:
        """Finds arm joint angles that put the tool site at a target pose.

        Args:
            arm: ``"left"`` or ``"right"``.
            T_world_target: Target pose of the tool site (4, 4) in the world frame.
            q_init: Start (7,) [rad]; default the home pose.
            max_iterations: Iteration budget.
        """
        self.check_arm(arm)
        T = real_array("T_world_target", T_world_target, "a (4, 4) homogeneous transform")
        qpos = self.home.copy()
        if q_init is not None:
            qpos[self._qpos[arm]] = real_array("q_init", q_init, "7 joint angles [rad]")
        # A solve is a function of the model (the tools), the arm, the target,
        # the start and the budget: the same question gets the remembered answer.
        # The target is rounded to 1e-12 (m, and rotation matrix entries) before
        # it is solved for: two pipelines compose the same grasp pose in
        # different orders, and a remembered answer must be the one a fresh
        # solve would give (results cannot depend on what a process solved
        # before, e.g. when the planner runs its variants in parallel).
        T = np.round(T, 12) + 0.0  # + 0.0: no -0.0
        key = (arm, T.tobytes(), qpos.tobytes(), int(max_iterations))
        hit = self.solves.get(key)
        if hit is not None:
            return hit._replace(q=hit.q.copy())
        result = self._solve(arm, T, qpos, max_iterations)
        self.solves.put(key, result._replace(q=result.q.copy()))
        return result

    def forget_solves(self) -> None:
        """Forgets the remembered solves (to time IK from cold, as the benchmarks do)."""
        self.solves.clear()
        self.batch_solves.clear()

    def home_joints(self, arm: str) -> np.ndarray:
        """One arm's joints (7,) [rad] in Baxter's home pose."""
        return self.home[self._qpos[self.check_arm(arm)]].copy()

    def arm_bodies(self, arm: str) -> list[int]:
        """The bodies that move with one arm: its upper shoulder and everything below."""
        root = self.model.body(f"{self.check_arm(arm)}_upper_shoulder").id
        return [b for b in range(self.model.nbody) if descends(self.model, b, root)]

    def clearance_bound(self, arm: str) -> ClearanceBound:
        """The batched culling of one arm's collision pairs, the other arm at home (built once).

        :class:`doffsim.ik.clearance.ClearanceBound` over :attr:`collision_limit`'s
        pairs; its distance grid takes about a second to build.
        """
        if self.check_arm(arm) not in self._clearance:
            limit = self.collision_limit
            self._clearance[arm] = ClearanceBound(
                self.model, self.home, self.arm_bodies(arm),
                [(int(a), int(b)) for a, b in limit.geom_id_pairs],
                limit.collision_detection_distance)
        return self._clearance[arm]

    def _solve(self, arm: str, T: np.ndarray, qpos: np.ndarray, max_iterations: int) -> IkResult:
        self.configuration.update(qpos)
        task = self._tasks[arm]
        task.set_target(mink.SE3.from_matrix(T))
        self._posture.set_target(qpos)
        tasks = [task, self._posture]
        stall = Stall()
        for iteration in range(1, max_iterations + 1):
            error = task.compute_error(self.configuration)
            pos_err, rot_err = float(np.linalg.norm(error[:3])), float(np.linalg.norm(error[3:]))
            if pos_err < POSITION_TOLERANCE and rot_err < ROTATION_TOLERANCE:
                return IkResult(
                    self.configuration.q[self._qpos[arm]].copy(),
                    True,
                    pos_err,
                    rot_err,
                    iteration - 1,
                )
            if stall(pos_err, rot_err):
                return IkResult(self.configuration.q[self._qpos[arm]].copy(), False, pos_err,
                                rot_err, iteration - 1)
            velocity = solve_ik_velocity(self.configuration, tasks, IK_DT, IK_DAMPING,
                                         self._limits)
            self.configuration.integrate_inplace(velocity, IK_DT)
        error = task.compute_error(self.configuration)
        pos_err, rot_err = float(np.linalg.norm(error[:3])), float(np.linalg.norm(error[3:]))
        return IkResult(
            self.configuration.q[self._qpos[arm]].copy(),
            pos_err < POSITION_TOLERANCE and rot_err < ROTATION_TOLERANCE,
            pos_err,
            rot_err,
            max_iterations,
        )

    def velocity(self, arm: str, qpos: np.ndarray, T_world_target: np.ndarray,
                 qpos_posture: np.ndarray) -> np.ndarray:
        """The velocity (nv,) of one iteration of :meth:`solve` [rad/s]: its mink step.

        Args:
            arm: The arm whose tool goes to the target.
            qpos: The robot's configuration (nq,) [rad].
            T_world_target: Target pose of the tool site (4, 4).
            qpos_posture: The posture task's target (nq,), the solve's start [rad].
        """
        self.configuration.update(qpos)
        task = self._tasks[self.check_arm(arm)]
        task.set_target(mink.SE3.from_matrix(T_world_target))
        self._posture.set_target(qpos_posture)
        return solve_ik_velocity(self.configuration, [task, self._posture], IK_DT, IK_DAMPING,
                                 self._limits)

    def solve_pair(
        self,
        lead: str,
        T_world_lead: np.ndarray,
        T_lead_other: np.ndarray,
        q_init: Mapping[str, np.ndarray],
        max_iterations: int = 100,
    ) -> tuple[dict[str, np.ndarray], float, float]:
        """Both arms at once: the lead tool toward a pose, the other rigidly held to it.

        The relative pose (two-arm closure, mink ``RelativeFrameTask``) costs
        :data:`PAIR_COST` times the lead's pose, so where the lead's target is
        out of reach the pair stays closed and the lead stops short.

        Args:
            lead: The lead arm; the other arm is the other one.
            T_world_lead: Target pose of the lead tool (4, 4).
            T_lead_other: Pose of the other tool in the lead tool's frame (4, 4).
            q_init: Arm -> start joints (7,) [rad].
            max_iterations: Iteration budget.

        Returns:
            ``(q, lead_position_error [m], closure_error [m])`` with ``q`` arm -> (7,).
        """
        self.check_arm(lead)
        other = "left" if lead == "right" else "right"
        qpos = self.home.copy()
        for arm in (lead, other):
            qpos[self._qpos[arm]] = real_array(f"q_init[{arm!r}]", q_init[arm], "7 angles [rad]")
        self.configuration.update(qpos)
        task = self._tasks[lead]
        task.set_target(mink.SE3.from_matrix(real_array("T_world_lead", T_world_lead, "(4, 4)")))
        pair = self._pairs[lead]
        pair.set_target(mink.SE3.from_matrix(real_array("T_lead_other", T_lead_other, "(4, 4)")))
        self._posture.set_target(qpos)
        tasks = [task, pair, self._posture]
        # No error-progress stall exit here: stopping the pair early where the
        # lead cannot reach (a removal or placement waypoint) while its joints
        # still moved changed the two-arm paths enough to change which
        # coverall removals succeeded (2 of 10). It stops when they stand still.
        still = 0
        for _ in range(max_iterations):
            e_lead, e_pair = task.compute_error(self.configuration), pair.compute_error(
                self.configuration)
            if (np.linalg.norm(e_lead[:3]) < POSITION_TOLERANCE
                    and np.linalg.norm(e_lead[3:]) < ROTATION_TOLERANCE
                    and np.linalg.norm(e_pair[:3]) < 0.1 * POSITION_TOLERANCE):
                break
            velocity = solve_ik_velocity(self.configuration, tasks, IK_DT, IK_DAMPING,
                                         self._limits)
            self.configuration.integrate_inplace(velocity, IK_DT)
            still = still + 1 if float(np.abs(velocity).max()) * IK_DT < PAIR_STILL_STEP else 0
            if still >= PAIR_STILL_ITERATIONS:
                break
        e_lead, e_pair = task.compute_error(self.configuration), pair.compute_error(
            self.configuration)
        q = {arm: self.configuration.q[self._qpos[arm]].copy() for arm in (lead, other)}
        return q, float(np.linalg.norm(e_lead[:3])), float(np.linalg.norm(e_pair[:3]))

    @staticmethod
    def check_arm(arm: str) -> str:
        """``arm`` if it is one of Baxter's arms.

        Raises:
            UnknownNameError: Otherwise.
        """
        if arm not in names.ARMS:
            raise unknown_name("arm", arm, names.ARMS)
        return arm


def _collision_pairs(model: mujoco.MjModel) -> list[tuple[list[int], list[int]]]:
    """Geom pairs the IK keeps apart: each arm against the body and the other arm."""

    def collision_geoms(bodies: set[int]) -> list[int]:
        return [
            g
            for g in range(model.ngeom)
            if model.geom_bodyid[g] in bodies and model.geom_group[g] == 3
        ]

    static = {model.body(n).id for n in names.STATIC_BODIES}
    arms = {}
    for arm in names.ARMS:
        root = model.body(f"{arm}_upper_shoulder").id
        # The shoulder links sit on the torso: leave them out of the torso pairs.
        arms[arm] = {
            b
            for b in range(model.nbody)
            if descends(model, b, root) and not model.body(b).name.endswith("shoulder")
        }
    pairs = [(collision_geoms(arms[arm]), collision_geoms(static)) for arm in names.ARMS]
    pairs.append((collision_geoms(arms["left"]), collision_geoms(arms["right"])))
    # The forearms, wrists and tools can fold back onto either arm's shoulder links.
    shoulders = {model.body(f"{arm}_{link}_shoulder").id
                 for arm in names.ARMS for link in ("upper", "lower")}
    for arm in names.ARMS:
        distal = {b for b in range(model.nbody)
                  if descends(model, b, model.body(f"{arm}_upper_forearm").id)}
        pairs.append((collision_geoms(distal), collision_geoms(shoulders)))
    return pairs


def set_arm(model: mujoco.MjModel, data: mujoco.MjData, handle, arm: str, q: np.ndarray) -> None:
    """Puts one arm of a scene at joint angles ``q`` and aims its servos there."""
    ids = handle.arms[arm]
    data.qpos[ids.qpos] = q
    data.qvel[ids.dofs] = 0.0
    data.ctrl[ids.actuators] = q
    mujoco.mj_forward(model, data)
