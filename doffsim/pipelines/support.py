"""The support pipeline: the robot holds the PPE still, the person moves out of it (thesis §5, §6).

Build (:func:`build_support`) then solve (:func:`solve_support`):

1. **Robot hold.** The robot arm(s) of :data:`ROBOT_GRASP_SITES` take the
   item where it is worn at the start of the support motion (its first
   transform, eq. 5.9, is the body's own pose: the person stands in the
   neutral posture, the item sits on them). The stance is the grid search
   of eq. 5.10 over that single waypoint (``doffsim.ik.stance_search``) unless
   given; exact IK (:class:`doffsim.ik.ArmIK`) gives the robot's holding
   configuration, which it keeps while the person moves.
2. **Expected human motion.** The demonstrated pose of the held part
   relative to the target body, ``T^b_part,i`` (eq. 5.7), turned around
   with the part held where the robot holds it: the purified support motion
   ``T^0_b,i = T^0_part,0 (T^b_part,i)⁻¹`` (eq. 5.9), over the removal
   phase (up to the changepoint, eq. 6.1; after it the demonstrated part
   motion is the hand carrying the item to the bin, which the robot does).
   The person's hands do not hold the item (the robot does): they stay at
   the person's sides, away from the face. The nominal joint trajectory is
   differential IK (mink) of the whole body tracking the target body's
   pose, with the feet fixed where the person stands (the pelvis moves, the
   trunk, neck and legs bend), smoothed (:data:`SMOOTHING`), then slowed
   where it would move a joint faster than a person does
   (:data:`PERSON_JOINT_SPEEDS`, from ``doffsim.ik.human``).
3. **Shooting optimisation** (``doffsim.optimize``): candidates are smooth
   offsets (zero at the critical points, §6.0.2) of the hips and knees (the
   pelvis and the ankles follow by a per-frame linear map that keeps the
   feet in place), the trunk, the neck and the arms. Each is rolled out
   in the planning model (``doffsim.pipelines.planning_model``: only the
   person moves, servos, no contacts, 10 ms steps) and scored on
   (:func:`_SupportCost._costs`): the hands-to-face distance λ (eq. 4.2 on
   the face and hand points), the smoothed REBA cost (eqs. 6.21-6.25,
   ``doffsim.ergonomics.cost_field``), tracking of the support motion
   (target body pose deviation), collisions of the person's capsules with
   the robot's (held still) and with the held part (beyond the intended
   contact of the worn item at the start), foot drift, joint speed above the
   person's limits and joint acceleration.

The plan (:func:`support_plan`): the robot approaches from home and grasps
(the person still), the person moves out of the item, the robot moves it
straight off the person (further, and up, where the part it holds would
otherwise pass near them: ``doffsim.pipelines.departure``) and carries it
to its bin along an SE(3) geodesic (as the transfer pipeline does) and lets
go, and the person returns to the neutral posture. Among the feasible
stances of the search the first (best first) whose approach and carry keep
clear of the person and of the robot itself is used (:class:`PathCheck`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import NamedTuple

import mink
import mujoco
import numpy as np

from doffsim import geometry
from doffsim.demo.types import Demonstration, GraspEvent
from doffsim.ergonomics.cost_field import COST_FIELD_DIMS, smoothed_reba_cost
from doffsim.errors import DoffsimError, InvalidValueError
from doffsim.human import names as human_names
from doffsim.human.model import build_human
from doffsim.ik.arm import JOINT_SPEEDS, ArmIK, Stall
from doffsim.ik.human import ARM_SPEED, SPINE_SPEED
from doffsim.ik.limits import JointBoxLimit, NearCollisionLimit
from doffsim.ik.qp import PostureTask, solve_ik_velocity
from doffsim.ik.reachability import ReachabilityMap
from doffsim.ik.stance_grid import StanceGrid
from doffsim.ik.stance_search import FEASIBLE, search_stances
from doffsim.metrics.hands_to_face import DEFAULT_EPS_D, HANDS_TO_FACE_RATE_HZ
from doffsim.optimize import OffsetSpline, OptimizationResult, build_problem, solve_cem
from doffsim.optimize.rollout import RolloutEvaluator
from doffsim.pipelines.approach import (
    GRASP_TOUCH,
    PathCheck,
    approach_trajectory,
    grasp_touch_frames,
)
from doffsim.pipelines.capsules import body_geoms, nearest_capsule_distance
from doffsim.pipelines.departure import (
    AWAY,
    clear_leg,
    geom_points,
    held_item,
    item_clearance,
    person_capsules,
)
from doffsim.pipelines.planning_model import (
    STEPS_PER_FRAME,
    PlanningModel,
    body_sensor,
    build_planning_model,
    geom_capsules_from_sensors,
    site_sensor,
)
from doffsim.pipelines.retime import geodesic_leg, interpolate_rows, joint_retime_indices
from doffsim.pipelines.transfer import (
    GRASP_GAP,
    IK_TOLERANCE,
    JOINT_SPEED_LIMITS,
    drop_pose,
    planning_grid,
)
from doffsim.plan.plan import Plan
from doffsim.process.changepoint import ties_opened_before
from doffsim.process.processed import ProcessedSegment
from doffsim.robot import names as robot_names
from doffsim.scene.build import build_scene
from doffsim.scene.handle import HUMAN_PREFIX, PPE_PREFIX, descends
from doffsim.scene.tasks import ROBOT_GRASP_SITES, TASK_TOOLS
from doffsim.stance import Stance, stance_to_world
from doffsim.validation import frozen64

#: Root slide speed limit of the person [m/s] (a doffsim choice: a slow squat).
ROOT_SPEED = 0.3
#: The person's joint speed limits [rad/s; m/s for the root slides], in
#: ``doffsim.human.names.JOINTS`` order: ``human_ik``'s ARM_SPEED for the
#: arms, SPINE_SPEED for the trunk, the neck, the legs and the root yaw.
PERSON_JOINT_SPEEDS = np.array([
    ARM_SPEED if joint in human_names.arm_joints("left") + human_names.arm_joints("right")
    else ROOT_SPEED if joint in ("root_x", "root_y", "root_z")
    else SPINE_SPEED
    for joint in human_names.JOINTS
])
#: Leg joints the optimiser offsets, on both legs alike; the pelvis and the
#: ankles follow so that the feet stay where they stand.
LEG_OFFSETS = ("hip_flexion", "knee_flexion")
#: Joints the optimiser offsets directly: trunk, neck and the arms down to
#: the elbows (the wrists and the hands hold their posture).
OFFSET_JOINTS = (
    *human_names.SPINE_JOINTS,
    *(f"{side}_{kind}" for side in human_names.SIDES
      for kind in ("shoulder_flexion", "shoulder_abduction", "shoulder_rotation",
                   "elbow_flexion")),
)
#: Names of the offset dimensions [rad]: :data:`LEG_OFFSETS`, then :data:`OFFSET_JOINTS`.
OFFSET_NAMES = (*LEG_OFFSETS, *OFFSET_JOINTS)
#: Offset bounds per dimension [rad]: legs, trunk and neck, arms.
OFFSET_BOUNDS = np.array([0.3, 0.3, *[0.25] * 6, *[0.3] * 8])
#: Initial sampling std of the offsets, as a fraction of their bounds.
STD_FRACTION = 0.03
#: Clearance the person keeps from the robot [m]; closer costs (unless the
#: capsule started closer, as the face does at the held item's tool).
ROBOT_CLEARANCE = 0.05
#: Clearance the person keeps from the held part [m] (same exception: the
#: worn item touches the head at the start).
ITEM_CLEARANCE = 0.01
#: Weight of the target body's rotation error against its position error
#: in the tracking cost and the IK [m per rad] (the head turns about the neck,
#: ~0.15 m below the face).
ROTATION_WEIGHT = 0.2
#: Cost weights (doffsim choices; each term's unit is in :meth:`_SupportCost._costs`).
WEIGHTS = MappingProxyType({
    "hands_to_face": 1.0,
    "reba": 0.1,
    "tracking": 20.0,
    "robot_collision": 2000.0,
    "item_collision": 2000.0,
    "feet": 2000.0,
    "joint_speed": 10.0,
    "smoothness": 2e-4,
})
#: Collisions are checked every this many frames (40 ms).
COLLISION_EVERY = 2
#: Points sampled along each human capsule for the robot clearance.
CAPSULE_SAMPLES = 4
#: Capsules of the person below this height at the start [m] (legs, feet)
#: are left out of the clearances (the robot's arms and the item are at the
#: face and the torso).
LEG_HEIGHT = 0.5
#: Differential IK of the person: step [s], damping, iterations per frame,
#: convergence [m] (target body position) and [rad] (orientation).
IK_DT = 0.02
IK_DAMPING = 1e-3
IK_ITERATIONS = 40
IK_POSITION_TOLERANCE = 1e-3
IK_ROTATION_TOLERANCE = 0.01
#: Posture task costs of the IK: the lateral root and the yaw stay (the feet
#: tasks hold the feet), the trunk, neck and legs are free to follow the
#: target body, the arms hold their rest posture.
_POSTURE_COSTS = {"root_x": 1e-3, "root_y": 100.0, "root_z": 1e-3, "root_yaw": 100.0,
                  "spine": 0.05, "leg": 0.01, "arm": 10.0}
#: Foot pose task cost of the IK (both feet stay where they stand).
FOOT_COST = 20.0
#: The IK trajectory is smoothed by a moving average this long [s].
SMOOTHING = 0.14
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
#: Return to the neutral posture at the end: shortest duration [s].
MIN_RETURN = 1.0


@dataclass(frozen=True, eq=False)
class SupportSetup:
    """A built support problem (inspect it before solving).

    Attributes:
        task: The item.
        demo: The demonstration it comes from.
        stance: Where the person stands for the assisted removal.
        arms: The robot arms used.
        sites: Arm -> PPE site it holds.
        part: The PPE body the robot holds (unprefixed).
        body: The target body part the person moves out (unprefixed).
        times: Frame times of the person's motion from 0 [s] (n,).
        changepoint: Frame where the demonstrated removal ends (eq. 6.1).
        fixed: Frames whose posture is a constraint (critical points, ends).
        q_human0: The person's neutral posture, ``names.JOINTS`` order (28,).
        q_nominal: Nominal joint trajectory of the person (n, 28) [rad; m].
        q_robot_hold: The robot's holding configuration, left then right
            arm (14,) [rad]; an arm the task does not use stays at home.
        q_approach: The robot's approach from home to the hold (k, 14) [rad]
            (``doffsim.pipelines.approach``), the person still.
        q_placement: The robot's carry to its bin after the person is out,
            (m, 14) [rad], starting after ``q_robot_hold``.
        T_world_part: Where the robot holds the part (4, 4) [m].
        T_world_body_target: The support motion: target body poses (n, 4, 4).
        offset_map: Offset (n, 16; :data:`OFFSET_NAMES`) -> joint offset per
            frame (n, 28, 16).
        item_points: Surface points of the held part (p, 3) [m, world] and
            their radii (p,) [m].
        planning: The planning model (only the person moves).
        feasible: The stance search found a stance where the robot reaches
            the grasp, IK reached it within tolerance (the carry's drop over
            the bin within :data:`CARRY_TOLERANCE`), and the approach and
            carry keep clear (``path_intrusion`` 0).
        ik_error: Worst tracking error of the nominal, target body position [m].
        ik_rotation_error: Same for its orientation [rad].
        path_intrusion: How far the robot's approach and carry come inside
            their clearances at the stance [m] (0: clear; :class:`PathCheck`).
        stances_tried: The stances whose approach and carry were checked, in
            order (best first); ``stance`` is the first clear one, which ends
            the list, else the least intruding.
        stance_search: The stance search result (None for a given stance).
    """

    task: str
    demo: Demonstration
    stance: Stance
    arms: tuple[str, ...]
    sites: Mapping[str, str]
    part: str
    body: str
    times: np.ndarray
    changepoint: int
    fixed: tuple[int, ...]
    q_human0: np.ndarray
    q_nominal: np.ndarray
    q_robot_hold: np.ndarray
    q_approach: np.ndarray
    q_placement: np.ndarray
    T_world_part: np.ndarray
    T_world_body_target: np.ndarray
    offset_map: np.ndarray
    item_points: tuple[np.ndarray, np.ndarray]
    planning: PlanningModel
    feasible: bool
    ik_error: float
    ik_rotation_error: float
    path_intrusion: float
    stances_tried: tuple[Stance, ...]
    stance_search: object = field(default=None)
    opened_ties: tuple[str, ...] = ()


@dataclass(frozen=True, eq=False)
class SupportSolution:
    """A solved support problem.

    Attributes:
        setup: What was solved.
        q_human: The person's planned joint trajectory (n, 28) [rad; m].
        costs: Every cost term of the plan (raw), the weighted total, and
            ``"nominal_total"`` (the nominal's weighted total).
        result: The optimiser's result (history, evaluations, stop reason).
    """

    setup: SupportSetup
    q_human: np.ndarray
    costs: Mapping[str, float]
    result: OptimizationResult


def _robot_columns(arm: str) -> slice:
    start = 0 if arm == "left" else 7
    return slice(start, start + 7)


# --------------------------------------------------------------------------
# The person's nominal motion.


class _BodyIK:
    """Whole-body differential IK of the person: one body's pose, feet fixed (mink)."""

    def __init__(self, anthropometry, body: str, q0: np.ndarray) -> None:
        self.model = build_human(anthropometry)
        model = self.model
        names = [model.joint(j).name for j in range(model.njnt)]
        if tuple(names) != human_names.JOINTS:
            raise DoffsimError(f"the human model's joints {names} are not names.JOINTS")
        #: The start posture, within the joint ranges (a settled home may sit
        #: a hair outside one).
        self.q0 = np.clip(q0, model.jnt_range[:, 0], model.jnt_range[:, 1])
        q0 = self.q0
        self.configuration = mink.Configuration(model)
        self.configuration.update(q0)
        self.body = mink.FrameTask(body, "body", position_cost=1.0,
                                   orientation_cost=ROTATION_WEIGHT, lm_damping=1.0)
        self.feet = []
        for side in human_names.SIDES:
            foot = mink.FrameTask(f"{side}_foot", "body", position_cost=FOOT_COST,
                                  orientation_cost=FOOT_COST, lm_damping=1.0)
            foot.set_target(self.configuration.get_transform_frame_to_world(
                f"{side}_foot", "body"))
            self.feet.append(foot)
        cost = np.empty(model.nv)
        for j, name in enumerate(human_names.JOINTS):
            if name in human_names.ROOT_JOINTS:
                cost[j] = _POSTURE_COSTS[name]
            elif name in human_names.SPINE_JOINTS:
                cost[j] = _POSTURE_COSTS["spine"]
            elif name in human_names.LEG_JOINTS:
                cost[j] = _POSTURE_COSTS["leg"]
            else:
                cost[j] = _POSTURE_COSTS["arm"]
        self.posture = PostureTask(model, cost=cost)
        self.posture.set_target(q0)
        self.limits = [JointBoxLimit(model, dict(zip(human_names.JOINTS, 2.0 * PERSON_JOINT_SPEEDS,
                                                     strict=True)))]

    def track(self, targets: np.ndarray) -> tuple[np.ndarray, float, float]:
        """Joint values (n, 28) following body targets (n, 4, 4) [stance frame], warm-started.

        Returns:
            The trajectory and the worst position [m] and rotation [rad] errors.
        """
        out, worst_p, worst_r = [], 0.0, 0.0
        tasks = [self.body, *self.feet, self.posture]
        for T in targets:
            self.body.set_target(mink.SE3.from_matrix(T))
            for _ in range(IK_ITERATIONS):
                error = self.body.compute_error(self.configuration)
                if (np.linalg.norm(error[:3]) < IK_POSITION_TOLERANCE
                        and np.linalg.norm(error[3:]) < IK_ROTATION_TOLERANCE):
                    break
                velocity = solve_ik_velocity(self.configuration, tasks, IK_DT, IK_DAMPING,
                                             self.limits)
                self.configuration.integrate_inplace(velocity, IK_DT)
            error = self.body.compute_error(self.configuration)
            worst_p = max(worst_p, float(np.linalg.norm(error[:3])))
            worst_r = max(worst_r, float(np.linalg.norm(error[3:])))
            out.append(self.configuration.q.copy())
        return np.array(out), worst_p, worst_r

    def body_pose(self, q: np.ndarray, body: str) -> np.ndarray:
        """T_stance_body (4, 4) at joint values ``q``."""
        self.configuration.update(q)
        return self.configuration.get_transform_frame_to_world(body, "body").as_matrix()

    def offset_map(self, q: np.ndarray) -> np.ndarray:
        """Offset (:data:`OFFSET_NAMES`) -> joint offset maps (n, 28, 16) along ``q`` (n, 28).

        Joint offsets are direct, the hip and knee ones on both legs alike;
        the pelvis (root x and z slides) and the ankles follow by the
        least-squares solution that keeps both feet's poses (first order:
        ``J_follow δq_follow = −J_leg δq_leg``). The pelvis cannot stand in
        for the knees: with straight legs it cannot move down to first order.
        """
        model = self.model
        data = mujoco.MjData(model)
        index = {name: j for j, name in enumerate(human_names.JOINTS)}
        dofs = {name: int(model.joint(name).dofadr[0]) for name in human_names.JOINTS}
        drive = [[dofs[f"{side}_{kind}"] for side in human_names.SIDES] for kind in LEG_OFFSETS]
        follow = [dofs["root_x"], dofs["root_z"],
                  *(dofs[f"{side}_ankle_flexion"] for side in human_names.SIDES)]
        out = np.zeros((q.shape[0], model.nv, len(OFFSET_NAMES)))
        for k, joint in enumerate(OFFSET_JOINTS):
            out[:, index[joint], len(LEG_OFFSETS) + k] = 1.0
        for k, columns in enumerate(drive):
            out[:, columns, k] = 1.0
        jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
        for i, qi in enumerate(q):
            data.qpos[:] = qi
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)
            rows = []
            for side in human_names.SIDES:
                mujoco.mj_jacBody(model, data, jacp, jacr, model.body(f"{side}_foot").id)
                rows.append(np.vstack([jacp, jacr]))
            J = np.vstack(rows)
            J_drive = np.stack([J[:, columns].sum(axis=1) for columns in drive], axis=1)
            out[i, follow, : len(LEG_OFFSETS)] = -np.linalg.lstsq(J[:, follow], J_drive,
                                                                 rcond=None)[0]
        return out


def _smoothed(q: np.ndarray, width: int) -> np.ndarray:
    """A centred moving average (n, k) over ``width`` frames (IK jitter out), the ends padded."""
    if width < 2 or q.shape[0] < 3:
        return q.copy()
    half = width // 2
    padded = np.concatenate([np.repeat(q[:1], half, axis=0), q, np.repeat(q[-1:], half, axis=0)])
    kernel = np.ones(2 * half + 1) / (2 * half + 1)
    out = np.stack([np.convolve(padded[:, j], kernel, mode="valid") for j in range(q.shape[1])],
                   axis=1)
    out[0] = q[0]  # the start posture exactly
    return out


def _held_part(model: mujoco.MjModel, handle, sites: Mapping[str, str]) -> str:
    ids = {arm: handle.ppe_item.grasp_sites[site] for arm, site in sites.items()}
    parts = {model.body(int(model.site_bodyid[s])).name[len(PPE_PREFIX):] for s in ids.values()}
    if len(parts) != 1:
        raise DoffsimError(f"the robot's sites {dict(sites)} lie on different parts {parts}")
    return parts.pop()


class _CarryIK:
    """Tool IK of the carry: ArmIK's model, task and limits, and the pairs it leaves out.

    :class:`doffsim.ik.ArmIK` keeps each arm off the torso and the other arm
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
            if position < IK_POSITION_TOLERANCE and rotation < IK_ROTATION_TOLERANCE:
                break
            if stall(position, rotation):
                break
            velocity = solve_ik_velocity(self.configuration, [task, self.posture], CARRY_IK_DT,
                                         IK_DAMPING, self.limits)
            self.configuration.integrate_inplace(velocity, CARRY_IK_DT)
        error = task.compute_error(self.configuration)
        return self.configuration.q[self.qpos[arm]].copy(), float(np.linalg.norm(error[:3]))


def _ik_path(ik: _CarryIK, arm: str, targets: np.ndarray, q0: np.ndarray) -> tuple[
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


class _RobotPlan(NamedTuple):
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


def _stance_order(result, reference: Stance) -> list[int]:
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


class _Robot:
    """Plans and checks the robot's hold, approach and carry at candidate stances."""

    def __init__(self, anthropometry, task: str, tools: Mapping[str, str],
                 arms: tuple[str, ...], part: str, T_part_site: Mapping[str, np.ndarray],
                 ik: ArmIK, dt: float, q_human0: np.ndarray, q_human_end: np.ndarray) -> None:
        self.anthropometry, self.task, self.tools, self.arms = anthropometry, task, tools, arms
        self.part, self.T_part_site, self.ik, self.dt = part, T_part_site, ik, dt
        self.q_human0, self.q_human_end = q_human0, q_human_end
        self.carry_ik = _CarryIK(ik)

    def plan(self, stance: Stance, q_init: Mapping[str, np.ndarray]) -> _RobotPlan:
        """The hold, the approach and, if the approach is clear, the carry."""
        ik, arms = self.ik, self.arms
        model, handle = build_scene(self.anthropometry, stance, ppe=self.task, tools=self.tools)
        data = mujoco.MjData(model)
        handle.reset(model, data)
        body = model.body(PPE_PREFIX + self.part).id
        T_world_part = geometry.from_pos_mat(data.xpos[body], data.xmat[body])
        item_points = geom_points(model, data, body_geoms(model, {body}))  # [m, world]
        hold_error, q_hold = 0.0, {}
        for arm in arms:
            result = ik.solve(arm, T_world_part @ self.T_part_site[arm],
                              q_init=q_init.get(arm), max_iterations=400)
            q_hold[arm] = result.q
            hold_error = max(hold_error, result.position_error)
        home = {arm: ik.home[[ik.model.joint(j).qposadr[0] for j in robot_names.arm_joints(arm)]]
                for arm in robot_names.ARMS}
        q_robot_hold = np.concatenate([q_hold.get(arm, home[arm]) for arm in robot_names.ARMS])
        approach = approach_trajectory(ik, q_hold, self.dt)
        check = PathCheck(model, handle, arms)
        intrusion = check(approach, self.q_human0, with_item=True,
                          at_grasp=(0, grasp_touch_frames(self.dt)))
        robot = _RobotPlan(stance, T_world_part, item_points, q_robot_hold, approach, None,
                           hold_error, 0.0, intrusion)
        if intrusion == 0.0:
            robot = self.with_carry(robot, (model, handle, data, check))
        check.close()
        return robot

    def with_carry(self, robot: _RobotPlan, scene: tuple | None = None) -> _RobotPlan:
        """``robot`` (a :meth:`plan` without its carry) with the carry planned and counted.

        Args:
            robot: The plan; its hold and approach are kept as they are.
            scene: ``(model, handle, data, check)`` of its stance, as
                :meth:`plan` built them (None: built anew, the same).
        """
        ik, arms = self.ik, self.arms
        if scene is None:
            model, handle = build_scene(self.anthropometry, robot.stance, ppe=self.task,
                                        tools=self.tools)
            data = mujoco.MjData(model)
            handle.reset(model, data)
            check = PathCheck(model, handle, arms)
        else:
            model, handle, data, check = scene
        q_hold = {arm: robot.q_robot_hold[_robot_columns(arm)] for arm in arms}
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
        cols = _robot_columns(lead)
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
            return _ik_path(self.carry_ik, lead, leg, q_hold[lead])[1] < CARRY_TOLERANCE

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
            q_arm, err = _ik_path(self.carry_ik, arm, path, q_hold[arm])
            placement[:, _robot_columns(arm)] = q_arm
            error = max(error, err)
        carry = np.vstack([q_robot_hold, placement])
        slow = joint_retime_indices(carry, dt, np.tile(JOINT_SPEED_LIMITS, 2))
        return interpolate_rows(carry, slow)[1:], error


def _least_intruding(tried: list[_RobotPlan], with_carry) -> _RobotPlan:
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


def build_support(
    demo: Demonstration,
    processed: ProcessedSegment,
    stance: Stance | None = None,
    grid: StanceGrid | None = None,
    reach_map: ReachabilityMap | None = None,
) -> SupportSetup:
    """Builds the support problem of one processed segment.

    Args:
        demo: The unassisted demonstration.
        processed: One processed manipulation phase of it.
        stance: Use this stance instead of searching for one.
        grid: The stances searched (default
            :func:`doffsim.pipelines.transfer.planning_grid`).
        reach_map: The reachability map (default: the cached default map).

    Raises:
        InvalidValueError: If the item has no robot grasp sites.
        DoffsimError: If the segment has no removal/placement changepoint or a
            removal phase under three frames, or no stance lets the robot
            reach the grasp.
    """
    task = demo.task
    if task not in ROBOT_GRASP_SITES:
        raise InvalidValueError(
            f"task {task!r} has no robot grasp sites; valid: {', '.join(ROBOT_GRASP_SITES)}")
    cp = int(processed.changepoint)
    if processed.changepoint_source == "none":
        raise DoffsimError(
            f"{task}: the item's state never changes in the demonstrated segment (no "
            "removal/placement changepoint), so the removal phase the person would move "
            "out of is undefined (the support motion would include the carry to the bin)")
    if cp < 2:
        raise DoffsimError(
            f"{task}: the removal phase has {cp + 1} frame(s); a support motion needs three")
    sites = dict(ROBOT_GRASP_SITES[task])
    arms = tuple(a for a in robot_names.ARMS if a in sites)
    tools = dict(TASK_TOOLS[task])
    subject = demo.subject
    # The neutral posture: the demonstration's first frame (standing, the arms
    # at the sides; at the segment's start the hand is on the item, which the
    # robot holds instead), as the transfer pipeline's person holds.
    body_ik = _BodyIK(subject.anthropometry, processed.body, demo.full_qpos()[0])
    q_human0 = body_ik.q0

    # The held part, its worn pose and its demonstrated motion relative to the body.
    model0, handle0 = build_scene(subject.anthropometry, demo.stance, ppe=task, tools=tools)
    part = _held_part(model0, handle0, sites)
    data0 = mujoco.MjData(model0)
    handle0.reset(model0, data0)
    part_id = model0.body(PPE_PREFIX + part).id
    T_world_stance_demo = stance_to_world(demo.stance)
    T_stance_part0 = geometry.inverse(T_world_stance_demo) @ geometry.from_pos_mat(
        data0.xpos[part_id], data0.xmat[part_id])
    gap = np.eye(4)
    gap[2, 3] = -GRASP_GAP
    T_part_site = {}
    for arm, site in sites.items():
        s = handle0.ppe_item.grasp_sites[site]
        T_part_site[arm] = geometry.from_pos_quat(model0.site_pos[s], model0.site_quat[s]) @ gap
    targets_stance = {arm: (T_stance_part0 @ T_part_site[arm])[None] for arm in arms}

    # The removal phase only: after the changepoint the demonstrated part
    # motion is the hand carrying the item to the bin, which the robot does.
    dt = float(np.median(np.diff(demo.times)))
    frames = np.arange(processed.segment.start_index, processed.segment.start_index + cp + 1)
    T_body_part = geometry.inverse(processed.T_world_body[: cp + 1]) @ demo.part_trajectory(
        part)[frames]

    # The support motion (eq. 5.9) in the stance frame: the body where it
    # would be if the part stayed where it is worn at the start. It does not
    # depend on the stance.
    T_stance_body0 = body_ik.body_pose(q_human0, processed.body)
    T_stance_body = T_stance_body0 @ T_body_part[0] @ geometry.inverse(T_body_part)
    body_ik.configuration.update(q_human0)
    q_track, err_p, err_r = body_ik.track(T_stance_body)
    q_track = _smoothed(q_track, max(round(SMOOTHING / dt), 1))
    # Slow down where the person would move a joint faster than a person does.
    slow = joint_retime_indices(q_track, dt, PERSON_JOINT_SPEEDS)
    q_nominal = np.clip(interpolate_rows(q_track, slow), *body_ik.model.jnt_range.T)
    T_stance_body = geometry.interpolate_transforms(T_stance_body, slow)
    n = q_nominal.shape[0]
    times = np.arange(n) * dt
    cp_slow = int(np.argmin(np.abs(slow - cp)))
    critical = [int(np.argmin(np.abs(slow - i))) for i in processed.critical_points.removal]
    fixed = sorted({0, n - 1, *(c for c in critical if 0 < c < n - 1)})
    offset_map = body_ik.offset_map(q_nominal)

    # Stance: the robot must reach the grasp (a one-waypoint search), and its
    # approach and carry must keep clear of the person and of itself: the
    # feasible stances are tried best first until one is clear.
    ik = ArmIK(tools)
    search_result = None
    if stance is None:
        grid = grid if grid is not None else planning_grid(subject.anthropometry)
        search_result = search_stances(targets_stance, grid, tools, reach_map, ik=ik,
                                       reference=demo.stance, closest_fits=False)
        if search_result.chosen is None:
            raise DoffsimError(
                f"{task}: no stance of the {len(grid)}-stance grid lets the robot reach the "
                "worn item's grasp sites")
        candidates = [(grid.stance(i), {arm: np.array(t.q[0]) for arm, t in
                                        search_result.trajectories[i].items()})
                      for i in _stance_order(search_result, demo.stance)[:MAX_STANCE_TRIES]]
    else:
        candidates = [(Stance.parse(stance), {})]
    planner = _Robot(subject.anthropometry, task, tools, arms, part, T_part_site, ik, dt,
                     q_human0, q_nominal[-1])
    tried = []
    for candidate, q_init in candidates:
        tried.append(planner.plan(candidate, q_init))
        if tried[-1].intrusion == 0.0:
            break
    # The first clear stance, else the least intruding, carry included.
    robot = _least_intruding(tried, planner.with_carry)
    stance = robot.stance
    T_world_stance = stance_to_world(stance)

    # The planner's model: the robot and the part frozen where the robot holds it.
    planning = build_planning_model(subject.anthropometry, stance, task, tools, sites,
                                    {a: robot.q_robot_hold[_robot_columns(a)] for a in arms},
                                    q_human0, moving="human")
    return SupportSetup(
        task=task, demo=demo, stance=stance, arms=arms, sites=MappingProxyType(sites),
        part=part, body=processed.body, times=frozen64(times), changepoint=cp_slow,
        fixed=tuple(fixed), q_human0=frozen64(q_human0), q_nominal=frozen64(q_nominal),
        q_robot_hold=frozen64(robot.q_robot_hold), q_approach=frozen64(robot.approach),
        q_placement=frozen64(robot.placement), T_world_part=frozen64(robot.T_world_part),
        T_world_body_target=frozen64(T_world_stance @ T_stance_body),
        offset_map=frozen64(offset_map),
        item_points=(frozen64(robot.item_points[0]), frozen64(robot.item_points[1])),
        planning=planning,
        feasible=robot.hold_error < IK_TOLERANCE and robot.carry_error < CARRY_TOLERANCE
        and robot.intrusion == 0.0
        and (search_result is None or bool(search_result.feasible)),
        ik_error=err_p, ik_rotation_error=err_r, path_intrusion=robot.intrusion,
        stances_tried=tuple(r.stance for r in tried), stance_search=search_result,
        opened_ties=ties_opened_before(demo.ppe_state, processed.segment.start_index),
    )


# --------------------------------------------------------------------------
# Costs.


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def _angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    c = np.cross(a, b)
    return np.degrees(np.arctan2(np.linalg.norm(c, axis=-1), np.einsum("...i,...i->...", a, b)))


def reba_field_angles(poses: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The smoothed REBA cost's angles [deg] of postures, per arm, from body poses.

    The definitions of :class:`doffsim.ergonomics.posture.PostureExtractor`,
    vectorised over leading axes (candidates, frames).

    Args:
        poses: Body name (``doffsim.human.names.BODIES``) -> world poses (..., 4, 4).

    Returns:
        Side -> angles (..., 6) in :data:`doffsim.ergonomics.cost_field.COST_FIELD_DIMS`
        order: trunk, neck, upper arm, elbow, wrist and knee flexion.
    """
    pelvis, torso, head = poses["pelvis"], poses["torso"], poses["head"]
    forward = pelvis[..., :3, 0].copy()
    forward[..., 2] = 0.0
    forward = _unit(forward)
    t = torso[..., :3, 2]
    trunk = np.degrees(np.arctan2(np.einsum("...i,...i->...", t, forward), t[..., 2]))
    R_torso = torso[..., :3, :3]
    neck_rel = np.swapaxes(R_torso, -1, -2) @ head[..., :3, :3]
    neck = np.degrees(np.arctan2(neck_rel[..., 0, 2], neck_rel[..., 2, 2]))
    knee = np.maximum(*[
        _angle_between(poses[f"{side}_shank"][..., :3, 3] - poses[f"{side}_thigh"][..., :3, 3],
                       poses[f"{side}_foot"][..., :3, 3] - poses[f"{side}_shank"][..., :3, 3])
        for side in human_names.SIDES])
    out = {}
    for side, s in (("left", 1.0), ("right", -1.0)):
        upper, fore, hand = (poses[f"{side}_{b}"] for b in ("upper_arm", "forearm", "hand"))
        u = _unit(fore[..., :3, 3] - upper[..., :3, 3])
        w = _unit(hand[..., :3, 3] - fore[..., :3, 3])
        u_t = np.einsum("...ji,...j->...i", R_torso, u)
        flexion = np.degrees(np.arctan2(u_t[..., 0], -u_t[..., 2]))
        h_f = np.einsum("...ji,...j->...i", fore[..., :3, :3], -hand[..., :3, 2])
        wrist = np.degrees(np.arctan2(-s * h_f[..., 1], -h_f[..., 2]))
        out[side] = np.stack([trunk, neck, flexion, _angle_between(u, w), wrist, knee], axis=-1)
    return out


def _segment_point_distance(a: np.ndarray, b: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Distances (..., m, p) from segments a-b (..., m, 3) to fixed points (p, 3) [m].

    Expanded into matrix products as :func:`doffsim.pipelines.capsules.point_capsule_distance`
    (no (..., m, p, 3) temporary): |p − a − t·ab|² = |p − a|² − 2t (p − a)·ab + t² |ab|².
    """
    ab = b - a
    ab2 = np.maximum(np.einsum("...i,...i->...", ab, ab), 1e-12)[..., None]
    a_ab = np.einsum("...i,...i->...", a, ab)[..., None]
    pa_ab = ab @ points.T - a_ab  # (..., m, p): (p − a)·ab
    t = np.clip(pa_ab / ab2, 0.0, 1.0)
    pa2 = (np.einsum("pi,pi->p", points, points) - 2.0 * (a @ points.T)
           + np.einsum("...i,...i->...", a, a)[..., None])
    return np.sqrt(np.maximum(pa2 - 2.0 * t * pa_ab + t * t * ab2, 0.0))


class _SupportCost:
    """The batched cost of candidate offsets (see the module docstring)."""

    def __init__(self, setup: SupportSetup, evaluator: RolloutEvaluator) -> None:
        self.setup, self.evaluator = setup, evaluator
        p = setup.planning
        model = p.model
        joints = [model.joint(HUMAN_PREFIX + name).id for name in human_names.JOINTS]
        self.lower, self.upper = model.jnt_range[joints].T
        self.dt = float(setup.times[1] - setup.times[0])
        self.bodies = {name: (body_sensor(p, HUMAN_PREFIX + name, "pos"),
                              body_sensor(p, HUMAN_PREFIX + name, "quat"))
                       for name in human_names.BODIES}
        self.face = [site_sensor(p, s, "pos") for s in p.face_sites]
        self.hands = [site_sensor(p, s, "pos") for s in p.hand_sites]
        self.target = setup.T_world_body_target
        # The nominal's rollout: where the feet are (servo lag moves them a
        # little; the cost is what a candidate adds), and the clearances at
        # the start (the intended contacts).
        nominal = self._rollout(setup.q_nominal[None])
        self.feet_nominal = self._feet(nominal)[0]
        a0, b0, self.radius = geom_capsules_from_sensors(p, nominal[:, :1], p.human_geoms)
        self.upper_body = np.flatnonzero(np.minimum(a0[0, 0, :, 2], b0[0, 0, :, 2]) > LEG_HEIGHT)
        self.robot_d0 = self._robot_distance(a0, b0)[0, 0]
        self.item_d0 = self._item_distance(a0, b0)[0, 0]

    def _feet(self, sens: np.ndarray) -> np.ndarray:
        """Foot positions (..., 2, 3) [m] from sensor data (..., nsensordata)."""
        return np.stack([sens[..., self.bodies[f"{side}_foot"][0]]
                         for side in human_names.SIDES], axis=-2)

    def joints(self, offsets: np.ndarray) -> np.ndarray:
        """Joint trajectories (batch, n, 28) of offsets (batch, n, 16), clipped to the ranges."""
        dq = np.einsum("nij,bnj->bni", self.setup.offset_map, offsets)
        return np.clip(self.setup.q_nominal + dq, self.lower, self.upper)

    def _rollout(self, q: np.ndarray) -> np.ndarray:
        """Sensor data per frame (batch, n, nsensordata) of joint targets (batch, n, 28)."""
        p = self.setup.planning
        batch, n, _ = q.shape
        controls = np.broadcast_to(p.ctrl0, (batch, n, p.ctrl0.size)).copy()
        controls[..., p.human_actuators] = q
        controls = np.repeat(controls, STEPS_PER_FRAME, axis=1)
        _, sens = self.evaluator.run(p.state0, controls)
        return sens[:, STEPS_PER_FRAME - 1:: STEPS_PER_FRAME]

    def _robot_distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Clearance (..., m_upper) [m] of the upper body's capsules from the robot's."""
        ub = self.upper_body
        radius = self.radius[ub]
        a, b = a[..., ub, :], b[..., ub, :]
        s = np.linspace(0.0, 1.0, CAPSULE_SAMPLES)[:, None, None]
        points = a[..., None, :, :] + s * (b - a)[..., None, :, :]  # (..., k, m, 3)
        d = nearest_capsule_distance(points, self.setup.planning.static["robot"])
        return d.min(axis=-2) - radius

    def _item_distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Clearance (..., m_upper) [m] of the upper body's capsules from the held part."""
        points, point_radius = self.setup.item_points
        ub = self.upper_body
        radius = self.radius[ub]
        d = _segment_point_distance(a[..., ub, :], b[..., ub, :], points) - point_radius
        return d.min(axis=-1) - radius

    def __call__(self, offsets: np.ndarray) -> dict[str, np.ndarray]:
        q = self.joints(offsets)
        return self._costs(q, self._rollout(q))

    def _costs(self, q: np.ndarray, sens: np.ndarray) -> dict[str, np.ndarray]:
        setup, p = self.setup, self.setup.planning
        poses = {name: geometry.from_pos_quat(sens[..., pos], sens[..., quat])
                 for name, (pos, quat) in self.bodies.items()}
        # λ (eq. 4.2) [m·frame at 30 Hz]: face-hand distances of every frame,
        # the frame sum scaled from the plan's rate to the thesis' 30 Hz.
        face = np.stack([sens[..., s] for s in self.face], axis=-2)
        hands = np.stack([sens[..., s] for s in self.hands], axis=-2)
        fd = np.linalg.norm(face[..., :, None, :] - hands[..., None, :, :], axis=-1).min(
            axis=(-1, -2))
        lam = np.maximum(DEFAULT_EPS_D - fd, 0.0).sum(axis=1) * HANDS_TO_FACE_RATE_HZ * self.dt
        # Smoothed REBA cost [deg]: mean over frames of the worse side.
        angles = reba_field_angles(poses)
        reba = np.maximum(*[smoothed_reba_cost(angles[side], dims=COST_FIELD_DIMS)
                            for side in human_names.SIDES]).mean(axis=1)
        # Tracking [m]: the target body's pose deviation from the support motion.
        tracking = geometry.pose_error(self.target, poses[setup.body],
                                       rotation_weight=ROTATION_WEIGHT).mean(axis=1)
        # Collisions [m²]: every COLLISION_EVERY-th frame, each capsule's
        # intrusion into its clearance (no closer than it started).
        sub = sens[:, ::COLLISION_EVERY]
        a, b, _ = geom_capsules_from_sensors(p, sub, p.human_geoms)
        robot = np.maximum(np.minimum(self.robot_d0, ROBOT_CLEARANCE)
                           - self._robot_distance(a, b), 0.0)
        item = np.maximum(np.minimum(self.item_d0, ITEM_CLEARANCE)
                          - self._item_distance(a, b), 0.0)
        # Feet [m²]: how far a candidate moves the feet from the nominal's.
        drift = ((self._feet(sens) - self.feet_nominal) ** 2).sum(axis=-1).mean(axis=(1, 2))
        # Joint speed above the person's limits [ratio²] and acceleration [(rad/s²)²].
        speed = np.abs(np.diff(q, axis=1)) / self.dt / PERSON_JOINT_SPEEDS
        over = (np.maximum(speed - 1.0, 0.0) ** 2).sum(axis=(1, 2)) / q.shape[1]
        smooth = (np.diff(q, n=2, axis=1) ** 2).sum(axis=(1, 2)) / self.dt**4 / q.shape[1]
        return {
            "hands_to_face": lam,
            "reba": reba,
            "tracking": tracking,
            "robot_collision": (robot**2).sum(axis=-1).mean(axis=1),
            "item_collision": (item**2).sum(axis=-1).mean(axis=1),
            "feet": drift,
            "joint_speed": over,
            "smoothness": smooth,
        }


def solve_support(setup: SupportSetup, seed: int = 0, population: int = 48,
                  iterations: int = 15, knots: int = 6, nthread: int | None = None,
                  time_budget: float | None = None) -> SupportSolution:
    """Optimises the person's motion for a built support problem.

    Args:
        setup: From :func:`build_support`.
        seed: Seed of the optimiser.
        population: Candidates per iteration.
        iterations: Iterations at most.
        knots: Spline knots of the offset (at most one per frame that is not
            fixed).
        nthread: Rollout threads (default: all CPUs).
        time_budget: Wall-clock budget [s], or None.
    """
    n = setup.q_nominal.shape[0]
    dim = len(OFFSET_NAMES)
    # A short motion has room for fewer knots (they sit between the anchors).
    knots = max(1, min(knots, n - len(setup.fixed)))
    spline = OffsetSpline(n, knots, dim, fixed=setup.fixed)
    with RolloutEvaluator(setup.planning.model, nthread) as evaluator:
        cost = _SupportCost(setup, evaluator)
        problem = build_problem(np.zeros((n, dim)), spline, cost, weights=dict(WEIGHTS),
                                lower=-OFFSET_BOUNDS, upper=OFFSET_BOUNDS,
                                std=STD_FRACTION * OFFSET_BOUNDS)
        nominal = problem.cost(np.zeros((1, n, dim))).total[0]
        result = solve_cem(problem, population=population, iterations=iterations, seed=seed,
                           time_budget=time_budget)
        q_human = cost.joints(result.trajectory[None])[0]
    costs = dict(result.terms)
    costs["total"] = result.cost
    costs["nominal_total"] = float(nominal)
    return SupportSolution(setup, frozen64(q_human), MappingProxyType(costs), result)


def support_plan(solution: SupportSolution, segment: int = 0) -> Plan:
    """The executable :class:`~doffsim.plan.Plan` of a solved support problem.

    The robot approaches from home and grasps (the person still); the person
    moves out of the item while the robot holds it; the robot carries it to
    its bin and lets go; the person returns to the neutral posture.

    Args:
        solution: From :func:`solve_support`.
        segment: Index of the segment in the demonstration's processed segments.
    """
    setup = solution.setup
    tools = dict(TASK_TOOLS[setup.task])
    dt = float(setup.times[1] - setup.times[0])
    approach = setup.q_approach
    hold = setup.q_robot_hold
    q_person = solution.q_human
    # The person's return to the neutral posture (minimum jerk, its peak
    # joint speed within the person's limits).
    delta = setup.q_human0 - q_person[-1]
    duration = max(1.875 * float((np.abs(delta) / PERSON_JOINT_SPEEDS).max()), MIN_RETURN)
    m = max(int(np.ceil(duration / dt)), 2)
    tau = np.arange(1, m + 1) / m
    s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    back = q_person[-1] + s[:, None] * delta
    k, n, p = approach.shape[0], q_person.shape[0], setup.q_placement.shape[0]
    human = np.concatenate([
        np.repeat(setup.q_human0[None], k, axis=0),  # still while the robot approaches
        q_person[1:],  # out of the item
        np.repeat(q_person[-1:], p, axis=0),  # still while the robot carries it away
        back,  # back to neutral
    ])
    robot = np.concatenate([
        approach,
        np.repeat(hold[None], n - 1, axis=0),
        setup.q_placement,
        np.repeat(setup.q_placement[-1:], m, axis=0),
    ])
    times = np.arange(human.shape[0]) * dt
    t_grasp = (k - 1) * dt
    t_release = (k - 1 + n - 1 + p) * dt
    events = [GraspEvent(t_grasp, f"robot/{arm}", setup.sites[arm], setup.part, "grasp")
              for arm in setup.arms]
    events += [GraspEvent(t_release, f"robot/{arm}", setup.sites[arm], setup.part, "release")
               for arm in setup.arms]
    return Plan(
        task=setup.task, variant="support", subject=setup.demo.subject, stance=setup.stance,
        tools=tools, segment=segment, times=times, human_qpos=human, robot_qpos=robot,
        events=tuple(events), costs=solution.costs, feasible=setup.feasible,
        history=np.array([r.best_cost for r in solution.result.history]),
        opened_ties=setup.opened_ties,
    )
