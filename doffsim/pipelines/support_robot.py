"""The support pipeline's robot: its hold of the worn item, its approach, and its carry to the bin.

At a candidate stance the robot takes the item where it is worn on the
still person (exact IK, :class:`doffsim.ik.arm.ArmIK`), approaches from
home (:mod:`doffsim.pipelines.approach`), and after the person has moved
out carries it off the person and to its bin (:class:`CarryIK`, the part
it holds kept clear of the person: :mod:`doffsim.pipelines.departure`).
:class:`RobotPlanner` plans and checks this at the searched stances, best
first, until one keeps clear of the person and of the robot itself.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple

import mink
import mujoco
import numpy as np

from doffsim import geometry
from doffsim.context import RunContext
from doffsim.ik.arm import (
    IK_DAMPING,
    JOINT_SPEEDS,
    POSITION_TOLERANCE,
    ROTATION_TOLERANCE,
    ArmIK,
    Stall,
)
from doffsim.ik.limits import JointBoxLimit, NearCollisionLimit
from doffsim.ik.qp import PostureTask, solve_ik_velocity
from doffsim.ik.stance_search import FEASIBLE, StanceSearchResult
from doffsim.pipelines.approach import (
    GRASP_TOUCH,
    PathCheck,
    approach_trajectory,
    grasp_touch_frames,
)
from doffsim.pipelines.capsules import body_geoms
from doffsim.pipelines.common import (
    JOINT_SPEED_LIMITS,
    drop_pose,
    part_to_tool,
    robot_columns,
)
from doffsim.pipelines.departure import (
    AWAY,
    clear_leg,
    geom_points,
    held_item,
    item_clearance,
    person_capsules,
)
from doffsim.pipelines.retime import geodesic_leg, interpolate_rows, joint_retime_indices
from doffsim.process.processed import ProcessedSegment
from doffsim.process.setup import present_in_data
from doffsim.robot import names as robot_names
from doffsim.scene.handle import descends
from doffsim.scene.names import PPE_PREFIX
from doffsim.stance import Stance, stance_to_world

#: The carry first moves the item this far straight off the person [m].
RETREAT = 0.15
#: The carry's IK is solved every this many frames (0.1 s), joint-space
#: interpolated between (the tool moves at most 15 mm between them). The
#: carry may leave the geodesic where the IK's self-collision limit holds the
#: arm back (the clearances are checked on the joint path itself); it must
#: end within CARRY_TOLERANCE [m] of the drop pose over the bin.
CARRY_IK_EVERY = 5
CARRY_TOLERANCE = 0.02
#: The carry's IK: integration step [s] and the clearance between the
#: robot's own links [m] (ArmIK's values).
CARRY_IK_DT = 0.01
SELF_CLEARANCE = 0.01
#: Feasible stances tried (best first) for a clear approach and carry.
MAX_STANCE_TRIES = 16


class CarryIK:
    """Tool IK of the carry: ArmIK's model, task and limits, and the pairs it leaves out.

    :class:`doffsim.ik.arm.ArmIK` keeps each arm off the torso and the other arm
    but leaves the shoulder links out of its pairs, and an arm folding toward
    the robot's bin brings its forearm onto its own upper shoulder (a contact
    the physics has). Here the forearm, wrist, hand and tool of each arm also
    keep :data:`SELF_CLEARANCE` from both arms' shoulder links.
    """

    def __init__(self, ik: ArmIK) -> None:
        model = ik.model
        self.ik = ik
        self.configuration = mink.Configuration(model)
        self.tasks = {arm: mink.FrameTask(robot_names.tool_site(arm), "site", position_cost=1.0,
                                          orientation_cost=1.0, lm_damping=1.0)
                      for arm in robot_names.ARMS}
        self.posture = PostureTask(model, cost=1e-3)

        def geoms(bodies: set[int]) -> list[int]:
            return [g for g in range(model.ngeom)
                    if model.geom_bodyid[g] in bodies and model.geom_group[g] == 3]

        def subtree(root: str) -> set[int]:
            r = model.body(root).id
            return {b for b in range(model.nbody) if descends(model, b, r)}

        static = {model.body(n).id for n in robot_names.STATIC_BODIES}
        shoulders = {model.body(f"{arm}_{link}").id for arm in robot_names.ARMS
                     for link in ("upper_shoulder", "lower_shoulder")}
        pairs = []
        for arm in robot_names.ARMS:
            links = subtree(f"{arm}_upper_elbow")
            distal = subtree(f"{arm}_upper_forearm")
            other = robot_names.ARMS[1 - robot_names.ARMS.index(arm)]
            pairs.append((geoms(links), geoms(static)))
            pairs.append((geoms(distal), geoms(shoulders)))
            if arm == "left":
                pairs.append((geoms(links), geoms(subtree(f"{other}_upper_elbow"))))
        self.limits = [
            JointBoxLimit(model, JOINT_SPEEDS),
            NearCollisionLimit(model, pairs, minimum_distance_from_collisions=SELF_CLEARANCE,
                               collision_detection_distance=0.05),
        ]
        self.qpos = {arm: np.array([model.joint(j).qposadr[0] for j in robot_names.arm_joints(arm)])
                     for arm in robot_names.ARMS}

    def solve(self, arm: str, T: np.ndarray, q_init: np.ndarray,
              max_iterations: int) -> tuple[np.ndarray, float]:
        """Joints (7,) [rad] that put the tool at ``T``, and the position error [m]."""
        qpos = self.ik.home.copy()
        qpos[self.qpos[arm]] = q_init
        self.configuration.update(qpos)
        task = self.tasks[arm]
        task.set_target(mink.SE3.from_matrix(T))
        self.posture.set_target(qpos)
        stall = Stall()
        for _ in range(max_iterations):
            error = task.compute_error(self.configuration)
            position, rotation = np.linalg.norm(error[:3]), np.linalg.norm(error[3:])
            if position < POSITION_TOLERANCE and rotation < ROTATION_TOLERANCE:
                break
            if stall(position, rotation):
                break
            velocity = solve_ik_velocity(self.configuration, [task, self.posture], CARRY_IK_DT,
                                         IK_DAMPING, self.limits)
            self.configuration.integrate_inplace(velocity, CARRY_IK_DT)
        error = task.compute_error(self.configuration)
        return self.configuration.q[self.qpos[arm]].copy(), float(np.linalg.norm(error[:3]))


def carry_path(ik: CarryIK, arm: str, targets: np.ndarray, q0: np.ndarray) -> tuple[
        np.ndarray, float]:
    """IK along tool targets (m, 4, 4), warm-started from ``q0``.

    Solved every :data:`CARRY_IK_EVERY`-th frame (and the last), interpolated
    in joint space between. Returns the joints (m, 7) [rad] and the position
    error at the last target [m].
    """
    m = targets.shape[0]
    solved = np.unique(np.r_[np.arange(0, m, CARRY_IK_EVERY), m - 1])
    q, out, error = q0, [], 0.0
    for i in solved:
        q, error = ik.solve(arm, targets[i], q, max_iterations=100)
        out.append(q)
    index = np.interp(np.arange(m), solved, np.arange(solved.size))
    return interpolate_rows(np.array(out), index), error


class RobotPlan(NamedTuple):
    """The robot's side of a support plan at one stance (see :meth:`_Robot.plan`).

    ``placement`` is None when the approach already intrudes (the carry was
    not planned); ``intrusion`` is then the approach's alone.
    """

    stance: Stance
    T_world_part: np.ndarray
    item_points: tuple[np.ndarray, np.ndarray]
    q_robot_hold: np.ndarray
    approach: np.ndarray
    placement: np.ndarray | None
    hold_error: float
    carry_error: float
    intrusion: float


def stance_order(result: StanceSearchResult, reference: Stance) -> list[int]:
    """Feasible stances, best first: by score, then nearest the reference (as the search)."""
    s = result.grid.stances
    feasible = result.indices(FEASIBLE)
    distance = np.hypot(s[feasible, 0] - reference.x, s[feasible, 1] - reference.y)
    dtheta = np.abs((s[feasible, 2] - reference.theta + np.pi) % (2 * np.pi) - np.pi)
    order = list(feasible[np.lexsort((feasible, dtheta, distance, -result.score[feasible]))])
    if result.chosen in order:  # the search's choice first (its ties are within SCORE_TIE)
        order.remove(result.chosen)
        order.insert(0, result.chosen)
    return order


class RobotPlanner:
    """Plans and checks the robot's hold, approach and carry at candidate stances.

    Args:
        processed: The segment: its subject, item and robot hold.
        q_human0: The person's posture while the robot approaches (28,) [rad; m].
        q_human_end: Where the person ends up, out of the item (28,) [rad; m].
        context: The run's scenes and IK.
    """

    def __init__(self, processed: ProcessedSegment, q_human0: np.ndarray,
                 q_human_end: np.ndarray, context: RunContext) -> None:
        hold = processed.hold
        self.anthropometry, self.task = processed.subject.anthropometry, processed.task
        self.tools, self.arms, self.part = hold.tools, hold.arms, hold.part
        self.T_part_site = part_to_tool(hold)
        self.ik, self.dt, self.context = context.arm_ik(hold.tools), processed.frame_period, context
        self.q_human0, self.q_human_end = q_human0, q_human_end
        self.carry_ik = CarryIK(self.ik)
        self.setup = processed.setup

    def plan(self, stance: Stance, q_init: Mapping[str, np.ndarray]) -> RobotPlan:
        """The hold, the approach and, if the approach is clear, the carry."""
        ik, arms = self.ik, self.arms
        model, handle = self.context.scene(self.anthropometry, stance, ppe=self.task,
                                           tools=self.tools)
        data = mujoco.MjData(model)
        handle.reset(model, data)
        body = model.body(PPE_PREFIX + self.part).id
        if self.setup is not None:  # held where the person's set-up step presents it
            present_in_data(model, data, self.setup)
        T_world_part = geometry.from_pos_mat(data.xpos[body], data.xmat[body])
        item_points = geom_points(model, data, body_geoms(model, {body}))  # [m, world]
        hold_error, q_hold = 0.0, {}
        for arm in arms:
            result = ik.solve(arm, T_world_part @ self.T_part_site[arm],
                              q_init=q_init.get(arm), max_iterations=400)
            q_hold[arm] = result.q
            hold_error = max(hold_error, result.position_error)
        home = {arm: ik.home_joints(arm) for arm in robot_names.ARMS}
        q_robot_hold = np.concatenate([q_hold.get(arm, home[arm]) for arm in robot_names.ARMS])
        approach = approach_trajectory(ik, q_hold, self.dt)
        check = PathCheck(model, handle, arms)
        intrusion = check(approach, self.q_human0, with_item=True,
                          at_grasp=(0, grasp_touch_frames(self.dt)))
        robot = RobotPlan(stance, T_world_part, item_points, q_robot_hold, approach, None,
                           hold_error, 0.0, intrusion)
        if intrusion == 0.0:
            robot = self.with_carry(robot, (model, handle, data, check))
        check.close()
        return robot

    def with_carry(self, robot: RobotPlan, scene: tuple | None = None) -> RobotPlan:
        """``robot`` (a :meth:`plan` without its carry) with the carry planned and counted.

        Args:
            robot: The plan; its hold and approach are kept as they are.
            scene: ``(model, handle, data, check)`` of its stance, as
                :meth:`plan` built them (None: built anew, the same).
        """
        ik, arms = self.ik, self.arms
        if scene is None:
            model, handle = self.context.scene(self.anthropometry, robot.stance, ppe=self.task,
                                               tools=self.tools)
            data = mujoco.MjData(model)
            handle.reset(model, data)
            check = PathCheck(model, handle, arms)
        else:
            model, handle, data, check = scene
        q_hold = {arm: robot.q_robot_hold[robot_columns(arm)] for arm in arms}
        # The held part keeps clear of the person where they end up.
        lead = arms[-1]
        T_world_lead = ik.tool_pose(lead, q_hold[lead])
        item = held_item(*robot.item_points, T_world_lead)
        out = mujoco.MjData(model)
        out.qpos[:] = data.qpos
        out.qpos[handle.human.qpos] = self.q_human_end
        mujoco.mj_kinematics(model, out)
        person = person_capsules(model, out)
        placement, carry_error = self._carry(
            robot.stance, q_hold, robot.q_robot_hold, lambda T: item_clearance(item, person, T))
        # The carry leaves the grasp: its first frames are within GRASP_TOUCH of it.
        cols = robot_columns(lead)
        near = next((k for k, q in enumerate(placement) if np.linalg.norm(
            ik.tool_pose(lead, q[cols])[:3, 3] - T_world_lead[:3, 3]) > GRASP_TOUCH),
            len(placement))
        intrusion = max(robot.intrusion, check(placement, self.q_human_end, with_item=False,
                                               at_grasp=(near, 0)))
        if scene is None:
            check.close()
        return robot._replace(placement=placement, carry_error=carry_error, intrusion=intrusion)

    def _carry(self, stance: Stance, q_hold: Mapping[str, np.ndarray],
               q_robot_hold: np.ndarray, clearance) -> tuple[np.ndarray, float]:
        """The carry (m, 14) [rad] and its drop error [m].

        The lead tool first moves straight away from the person (along their
        forward axis, level, :data:`RETREAT`), so that the item lifts off the
        face rather than being dragged across it, then along the SE(3)
        geodesic to above the bin (as in transfer); the other tool rigidly
        with it. Where the item (``clearance``: lead tool poses -> its
        distance from the person, ``doffsim.pipelines.departure``) would
        come near the person on the way, the tool moves further off and up
        first (:func:`doffsim.pipelines.departure.clear_leg`). Slower where
        IK would move a joint faster than Baxter can (as in transfer).
        """
        ik, arms, dt = self.ik, self.arms, self.dt
        lead = arms[-1]
        T_hold = {arm: ik.tool_pose(arm, q_hold[arm]) for arm in arms}

        def reachable(T: np.ndarray) -> bool:  # as the carry will be solved
            leg = geodesic_leg(T_hold[lead], T, dt, minimum=0.0)
            return carry_path(self.carry_ik, lead, leg, q_hold[lead])[1] < CARRY_TOLERANCE

        way = clear_leg(T_hold[lead], stance_to_world(stance)[:3, 0],
                        lambda T: geodesic_leg(T, drop_pose(T), dt),
                        lambda a, b: geodesic_leg(a, b, dt, minimum=0.0), clearance, reachable,
                        away=tuple(RETREAT + a for a in AWAY[:-1]))
        T_off = way.via
        off = geodesic_leg(T_hold[lead], T_off, dt, minimum=0.0)
        leg = np.concatenate([off, geodesic_leg(T_off, drop_pose(T_off), dt)])
        placement = np.repeat(q_robot_hold[None], leg.shape[0], axis=0)
        error = 0.0
        for arm in arms:
            path = leg @ (geometry.inverse(T_hold[lead]) @ T_hold[arm])
            q_arm, err = carry_path(self.carry_ik, arm, path, q_hold[arm])
            placement[:, robot_columns(arm)] = q_arm
            error = max(error, err)
        carry = np.vstack([q_robot_hold, placement])
        slow = joint_retime_indices(carry, dt, np.tile(JOINT_SPEED_LIMITS, 2))
        return interpolate_rows(carry, slow)[1:], error


def least_intruding(tried: list[RobotPlan], with_carry) -> RobotPlan:
    """The plan of least intrusion, its carry included, among stances tried.

    A stance whose approach intruded was tried without its carry, so its
    intrusion is a lower bound: while the least of them is one of those, its
    carry is planned (``with_carry(plan)``) and counted, until the least is
    a plan whose carry counts (the first of ties). ``tried`` is updated in
    place.
    """
    while True:
        k = min(range(len(tried)), key=lambda k: tried[k].intrusion)
        if tried[k].placement is not None:
            return tried[k]
        tried[k] = with_carry(tried[k])
