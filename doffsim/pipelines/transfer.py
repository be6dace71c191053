"""The transfer pipeline: the person holds still, the robot takes the PPE off (thesis §5, §6).

Build (:func:`build_transfer`) then solve (:func:`solve_transfer`):

1. The demonstrated motion of the part the robot will hold, relative to the
   target body, ``T^b_part,i`` (eq. 5.7), replayed on the body as the person
   holds their neutral posture (the demonstration's first frame, q_h0):
   the purified transfer motion (eq. 5.8) for the planned scene.
2. Stance: the grid search of eq. 5.10 (``doffsim.ik.stance_search``) places
   the person where the robot's tool(s) can follow it; IK gives the nominal
   joint trajectory. After the removal/placement changepoint (eq. 6.1) the
   tool carries the item to the robot's bin beside the robot, the part it
   holds kept clear of the person (``doffsim.pipelines.departure``).
3. Shooting optimisation (``doffsim.optimize``): candidates are smooth
   offsets of the part's pose (position and rotation vector, 6 numbers per
   knot), zero at the critical points (§6.0.2), mapped to joint offsets by
   the arms' damped Jacobian pseudo-inverses at the nominal (both arms move
   the same part, so two-arm closure holds to first order, and its residual
   is a cost). Each candidate is rolled out in the planning model
   (``doffsim.pipelines.planning_model``: servos, the grasp weld, no
   contacts, 20 ms steps) and scored on: pose deviation Ω of the part
   relative to the body from the demonstration (eqs. 6.10-6.11 as corrected),
   curvature deviation ζ (6.12), 1/manipulability (6.13-6.14), robot-person
   clearance, part-head penetration and two-arm closure in the removal
   phase; legibility toward the robot's bin (6.15-6.18) in the placement
   phase; and joint acceleration (smoothness) throughout.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import mujoco
import numpy as np

from doffsim import geometry
from doffsim.demo.types import Demonstration, GraspEvent
from doffsim.errors import DoffsimError, InvalidValueError
from doffsim.ik.arm import JOINT_SPEEDS, ArmIK
from doffsim.ik.reachability import ReachabilityMap
from doffsim.ik.stance_grid import StanceGrid
from doffsim.ik.stance_search import search_stances
from doffsim.metrics.legibility import legibility
from doffsim.optimize import (
    OffsetSpline,
    OptimizationResult,
    ShootingProblem,
    build_problem,
    solve_cem,
)
from doffsim.optimize.rollout import RolloutEvaluator
from doffsim.pipelines.approach import (
    PathCheck,
    approach_trajectory,
    grasp_touch_frames,
    joint_move,
)
from doffsim.pipelines.capsules import body_geoms, nearest_capsule_distance_within
from doffsim.pipelines.departure import (
    ITEM_CLEARANCE,
    clear_leg,
    geom_points,
    held_item,
    item_clearance,
    moved_capsules,
    person_capsules,
)
from doffsim.pipelines.planning_model import (
    CARRIED,
    STEPS_PER_FRAME,
    PlanningModel,
    body_sensor,
    build_planning_model,
    geom_capsules_from_sensors,
    site_sensor,
)
from doffsim.pipelines.retime import (
    TOOL_SPEED,
    geodesic_leg,
    interpolate_rows,
    joint_retime_indices,
    retime_indices,
)
from doffsim.plan.plan import Plan
from doffsim.process.changepoint import ties_opened_before
from doffsim.process.processed import ProcessedSegment
from doffsim.robot import names as robot_names
from doffsim.scene.build import ROBOT_BIN_CENTRE, build_scene
from doffsim.scene.handle import HUMAN_PREFIX, PPE_PREFIX
from doffsim.scene.tasks import ROBOT_GRASP_SITES, TASK_TOOLS
from doffsim.stance import Stance, stance_to_world

#: Where the tool lets go over the robot's bin: 0.3 m above its rim [m, world].
BIN_DROP = (ROBOT_BIN_CENTRE[0], ROBOT_BIN_CENTRE[1], 0.85)
#: The tools first back away from the person this far along the approach axis [m].
RETREAT = 0.2
#: Two-arm drops that cannot reach across to the bin fall back toward this
#: point in front of the robot's centre [m, world] ...
CENTRE_DROP = (0.65, 0.0, 0.95)
#: ... at the first of these fractions of the way from the bin (0: over the
#: bin) that both arms reach, moved toward the bin by this many bisections
#: (1/64 of the way: 1.3 cm).
DROP_FALLBACKS = (0.0, 0.25, 0.5, 0.75, 1.0)
DROP_BISECTIONS = 4
#: Where the pair reaches none of them holding the tools as at the end of
#: the removal (a coverall lifted over the head), it tilts them down by these
#: angles about the horizontal across its approach [rad]: a garment let go
#: from above the head falls onto the person's feet.
DROP_TILTS = (math.pi / 4, math.pi / 2)
#: Tool speed toward the bin in the placement phase [m/s] (a doffsim choice).
PLACEMENT_SPEED = 0.25
#: Offsets searched: part position [m] and rotation vector [rad] bounds.
OFFSET_BOUNDS = np.array([0.08, 0.08, 0.08, 0.35, 0.35, 0.35])
#: Clearance the robot keeps from the person [m]; closer costs.
CLEARANCE = 0.05
#: Cost weights (doffsim choices; each term is normalised as documented in
#: :func:`_costs`).
WEIGHTS = MappingProxyType({
    "deviation": 1.0,
    "curvature": 0.2,
    "inv_manipulability": 0.05,
    "clearance": 50.0,
    "part_head": 200.0,
    "closure": 50.0,
    "legibility": 0.5,
    "smoothness": 1e-4,
    "tool_speed": 100.0,
})
#: The tool stops this short of the grasp site along the approach axis [m].
GRASP_GAP = 0.005
#: Stances tried, best first, for an approach clear of the person.
MAX_STANCE_TRIES = 8
#: A waypoint counts as reached within this tool position error [m].
IK_TOLERANCE = 2e-3
DAMPING = 0.05  # damped least squares for the part-to-joint map
#: The planner's stance grid (coarser than ``doffsim.ik.stance_search.default_grid``,
#: whose 1183 cells take minutes of exact IK): x [m], y [m], θ [rad].
PLANNING_XS = np.round(np.arange(0.6, 1.2 + 1e-9, 0.1), 6)
PLANNING_YS = np.round(np.arange(-0.3, 0.3 + 1e-9, 0.15), 6)
PLANNING_THETAS = np.pi + np.radians([-20.0, 0.0, 20.0])
#: Robot-person clearance is checked every this many frames (80 ms).
CLEARANCE_EVERY = 4
#: Capsules of the person that start below this height [m] (legs, feet) are
#: left out of the robot's clearance: the arms work at the face and torso.
LEG_HEIGHT = 0.5


@dataclass(frozen=True, eq=False)
class TransferSetup:
    """A built transfer problem (inspect it before solving).

    Attributes:
        task: The item.
        demo: The demonstration it comes from.
        stance: Where the person stands for the assisted removal.
        arms: The robot arms used.
        sites: Arm -> PPE site it holds.
        part: The PPE body the robot holds (unprefixed).
        body: The target body part (unprefixed).
        times: Plan frame times from 0 [s] (n,).
        changepoint: First frame of the placement phase.
        fixed: Frames whose pose is a constraint (critical points, ends).
        q_nominal: Nominal joint trajectory (n, 7·len(arms)) [rad].
        q_human: The person's posture held during the plan (28,).
        T_body_part_demo: Demonstrated part pose relative to the body (n_removal, 4, 4),
            started from the pose the item is worn in (:func:`start_from`).
        T_world_body: The body's pose in the planned scene (4, 4).
        part_map: Part pose offset -> joint offset per frame (n, 7·len(arms), 6).
        goals: Placement goals (k, 3) [m]: the robot's bin first, then the
            alternatives an observer could read into the motion (the face).
        planning: The planning model.
        feasible: Every waypoint reached within the IK tolerances.
        ik_errors: Largest IK position error along the nominal [m].
        joint_speed_ratio: Largest joint speed of the nominal over Baxter's
            limit (> 1: too fast, infeasible).
        approach_intrusion: How far the approach from home comes inside the
            clearances from the person [m] (0: clear; None: not checked, a
            given stance).
        stance_search: The stance search result (for the record and plots).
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
    q_nominal: np.ndarray
    q_human: np.ndarray
    T_body_part_demo: np.ndarray
    T_world_body: np.ndarray
    part_map: np.ndarray
    goals: np.ndarray
    planning: PlanningModel
    feasible: bool
    ik_errors: float
    joint_speed_ratio: float
    approach_intrusion: float | None = None
    stance_search: object = field(default=None)
    opened_ties: tuple[str, ...] = ()


@dataclass(frozen=True, eq=False)
class TransferSolution:
    """A solved transfer problem.

    Attributes:
        setup: What was solved.
        q_robot: Planned joint trajectory (n, 7·len(arms)) [rad].
        costs: Every cost term of the plan (raw) and the weighted total.
        result: The optimiser's result (history, evaluations, stop reason).
    """

    setup: TransferSetup
    q_robot: np.ndarray
    costs: Mapping[str, float]
    result: OptimizationResult


def _site_in_body(model: mujoco.MjModel, site: int) -> np.ndarray:
    """T_body_site (4, 4) of a site in its body's frame."""
    return geometry.from_pos_quat(model.site_pos[site], model.site_quat[site])


def _ik_path(ik: ArmIK, arm: str, targets: np.ndarray, q0: np.ndarray | None) -> tuple[
        np.ndarray, float]:
    """IK along targets (n, 4, 4), warm-started; returns (q (n, 7), worst position error)."""
    q, worst, out = q0, 0.0, []
    for k, T in enumerate(targets):
        result = ik.solve(arm, T, q_init=q, max_iterations=400 if k == 0 else 60)
        q = result.q
        worst = max(worst, result.position_error)
        out.append(q)
    return np.array(out), worst


def _clear_stance(search, ik: ArmIK, q_human: np.ndarray, subject, task: str, tools,
                  arms: tuple[str, ...], dt: float) -> tuple[int, float]:
    """The best stance whose approach from home keeps clear of the person.

    The search ranks the stances by manipulability; the joint-space move to
    the pre-grasp pose (``doffsim.pipelines.approach``) does not see the
    person, so the ranked stances (feasible first, at most
    :data:`MAX_STANCE_TRIES`) are checked with :class:`PathCheck` in the full
    scene; the first clear one is used, else the one that intrudes least.

    Returns:
        The stance index and its approach's intrusion into the clearances [m].
    """
    ranked = [search.chosen] + [
        int(i) for i in np.argsort(-np.nan_to_num(search.score, nan=-np.inf), kind="stable")
        if int(i) != search.chosen and int(i) in search.trajectories
        and search.status[int(i)] == search.status[search.chosen]]
    best = None
    for index in ranked[:MAX_STANCE_TRIES]:
        q_grasp = {arm: np.array(t.q[0]) for arm, t in search.trajectories[index].items()}
        approach = approach_trajectory(ik, q_grasp, dt)
        model, handle = build_scene(subject, search.grid.stance(index), ppe=task, tools=tools)
        check = PathCheck(model, handle, arms)
        intrusion = check(approach, q_human, with_item=True, at_grasp=(0, grasp_touch_frames(dt)))
        check.close()
        if best is None or intrusion < best[1]:
            best = (index, intrusion)
        if intrusion == 0.0:
            break
    return best


def start_from(T_body_part: np.ndarray, T_body_part_start: np.ndarray) -> np.ndarray:
    """A part path (n, 4, 4) moved to begin at another pose, the move fading out along it.

    Frame k is premultiplied (in the body frame) by the correction that takes
    the path's first pose to ``T_body_part_start``, scaled by 1 - k/(n-1)
    along its SE(3) log (rotation and translation separately): the path
    starts exactly there and ends where it ended.

    A hood's cape hangs from the head joint and rests on the shoulders: when
    the person has bent the neck before taking it, it sits 0.18 rad further
    round the head than on the still person the robot works on, 4 cm at the
    fringe the grippers take.
    """
    n = T_body_part.shape[0]
    C = T_body_part_start @ geometry.inverse(T_body_part[0])
    omega = geometry.rotation_log(C[:3, :3])
    w = 1.0 - np.arange(n) / max(n - 1, 1)
    fade = np.tile(np.eye(4), (n, 1, 1))
    fade[:, :3, :3] = geometry.rotation_exp(w[:, None] * omega)
    fade[:, :3, 3] = w[:, None] * C[:3, 3]
    return fade @ T_body_part


def _pair_path(ik: ArmIK, arms: tuple[str, ...], lead_targets: np.ndarray,
               T_lead_other: np.ndarray, q0: dict[str, np.ndarray]) -> tuple[
                   dict[str, np.ndarray], float]:
    """Two-arm IK along the lead tool's targets with the other tool held rigidly to it.

    Returns:
        Arm -> (n, 7) joints, and the worst lead position error [m].
    """
    lead = arms[-1]
    q, worst, out = dict(q0), 0.0, {a: [] for a in arms}
    for k, T in enumerate(lead_targets):
        q, err, _ = ik.solve_pair(lead, T, T_lead_other, q, max_iterations=300 if k == 0 else 60)
        worst = max(worst, err)
        for a in arms:
            out[a].append(q[a])
    return {a: np.array(v) for a, v in out.items()}, worst


def planning_grid(subject=None) -> StanceGrid:
    """The planner's stance grid: PLANNING_XS × PLANNING_YS × PLANNING_THETAS.

    Args:
        subject: Whose feet the pedestal check uses (default the largest).
    """
    return StanceGrid(PLANNING_XS, PLANNING_YS, PLANNING_THETAS, subject)


def build_transfer(
    demo: Demonstration,
    processed: ProcessedSegment,
    stance: Stance | None = None,
    grid: StanceGrid | None = None,
    reach_map: ReachabilityMap | None = None,
) -> TransferSetup:
    """Builds the transfer problem of one processed segment.

    Args:
        demo: The unassisted demonstration.
        processed: One processed manipulation phase of it.
        stance: Use this stance instead of searching for one.
        grid: The stances searched (default :func:`planning_grid`).
        reach_map: The reachability map (default: the cached default map).

    Raises:
        DoffsimError: If the item has no robot grasp sites, or no stance is reachable.
    """
    task = demo.task
    if task not in ROBOT_GRASP_SITES:
        raise InvalidValueError(f"task {task!r} has no robot grasp sites")
    sites = dict(ROBOT_GRASP_SITES[task])
    arms = tuple(a for a in robot_names.ARMS if a in sites)
    tools = dict(TASK_TOOLS[task])
    subject = demo.subject
    q_human = demo.full_qpos()[0]

    # The part the robot holds and its demonstrated motion relative to the body.
    model0, handle0 = build_scene(subject.anthropometry, demo.stance, ppe=task, tools=tools)
    site_ids = {arm: handle0.ppe_item.grasp_sites[site] for arm, site in sites.items()}
    part_bodies = {model0.body(int(model0.site_bodyid[s])).name[len(PPE_PREFIX):]
                   for s in site_ids.values()}
    if len(part_bodies) != 1:
        raise DoffsimError(
            f"{task}: the robot's sites {sites} lie on different parts {part_bodies}")
    part = part_bodies.pop()
    frames = np.arange(processed.segment.start_index, processed.segment.end_index + 1)
    T_world_part_demo = demo.part_trajectory(part)[frames]
    T_body_part = geometry.inverse(processed.T_world_body) @ T_world_part_demo
    cp = int(processed.changepoint)
    if cp < 2:
        raise DoffsimError(
            f"{task}: the removal phase has {cp + 1} frame(s) (the item is off the body at once); "
            "a transfer motion needs three")
    # The tool holds the part GRASP_GAP short of its grasp site (along the
    # approach axis, site z), so the grasp does not press the item into the person.
    gap = np.eye(4)
    gap[2, 3] = -GRASP_GAP
    T_part_site = {arm: _site_in_body(model0, s) @ gap for arm, s in site_ids.items()}

    # The body at the person's neutral posture, in the stance frame.
    data0 = mujoco.MjData(model0)
    data0.qpos[:] = handle0.home_qpos
    data0.qpos[handle0.human.qpos] = q_human
    mujoco.mj_kinematics(model0, data0)
    body_id = model0.body(HUMAN_PREFIX + processed.body).id
    T_world_body0 = geometry.from_pos_mat(data0.xpos[body_id], data0.xmat[body_id])
    T_stance_body = geometry.inverse(stance_to_world(demo.stance)) @ T_world_body0
    # The person holds that posture with the item worn as it was then; the
    # removal starts from there, not from where the part was relative to the
    # body when the demonstrated removal began.
    T_body_part_worn = geometry.inverse(T_world_body0) @ demo.part_trajectory(part)[0]
    T_body_part_removal = start_from(T_body_part[: cp + 1], T_body_part_worn)
    targets_stance = {arm: T_stance_body @ T_body_part_removal @ T_part_site[arm] for arm in arms}

    ik = ArmIK(tools)
    search_result = None
    if stance is None:
        grid = grid if grid is not None else planning_grid(subject.anthropometry)
        search_result = search_stances(targets_stance, grid, tools, reach_map, ik=ik,
                                       reference=demo.stance)
        if search_result.chosen is None:
            raise DoffsimError(
                f"{task}: no stance of the {len(grid)}-stance grid lets the robot reach the "
                "removal motion, not even as a closest fit")
        index, intrusion = _clear_stance(search_result, ik, q_human, subject.anthropometry,
                                         task, tools, arms, float(np.median(np.diff(demo.times))))
        stance = search_result.grid.stance(index)
        q_start = {arm: np.array(t.q[0]) for arm, t in search_result.trajectories[index].items()}
    else:
        q_start = dict.fromkeys(arms)
        intrusion = None
    stance = Stance.parse(stance)
    T_world_stance = stance_to_world(stance)
    T_world_body = T_world_stance @ T_stance_body

    # The robot follows the demonstrated path more slowly where the person was
    # fast (doffsim.pipelines.retime); the reference is resampled with it.
    dt = float(np.median(np.diff(demo.times)))
    index = retime_indices(targets_stance, dt)
    T_body_part_removal = geometry.interpolate_transforms(T_body_part_removal, index)
    worst = 0.0
    removal_q = {}
    world = {arm: T_world_stance @ geometry.interpolate_transforms(targets_stance[arm], index)
             for arm in arms}
    if len(arms) == 2:  # both tools on one rigid part: solve them together (closure)
        lead = arms[-1]
        other = arms[0]
        T_lead_other = geometry.inverse(T_part_site[lead]) @ T_part_site[other]
        if q_start[lead] is None:
            q_start = {a: ik.home[[ik.model.joint(j).qposadr[0]
                                   for j in robot_names.arm_joints(a)]] for a in arms}
        removal_q, worst = _pair_path(ik, arms, world[lead], T_lead_other, q_start)
    else:
        for arm in arms:
            removal_q[arm], err = _ik_path(ik, arm, world[arm], q_start[arm])
            worst = max(worst, err)
    cp = index.size - 1

    # After the changepoint, the placement (_placement): toward the robot's bin,
    # the part the tools hold (rigid in the lead tool's frame) clear of the person.
    part_id = model0.body(PPE_PREFIX + part).id
    T_world_part0 = geometry.from_pos_mat(data0.xpos[part_id], data0.xmat[part_id])
    item = held_item(*geom_points(model0, data0, body_geoms(model0, {part_id})),
                     T_world_part0 @ T_part_site[arms[-1]])
    person = moved_capsules(person_capsules(model0, data0),
                            T_world_stance @ geometry.inverse(stance_to_world(demo.stance)))
    placement_q, err = _placement(ik, arms, {a: removal_q[a][-1] for a in arms}, dt,
                                  lambda T: item_clearance(item, person, T),
                                  T_world_stance[:3, 0])
    worst = max(worst, err)
    q_nominal = np.concatenate(
        [np.concatenate([removal_q[a], placement_q[a]]) for a in arms], axis=1)
    # Where IK had to move a joint faster than Baxter can, slow down there.
    limits = np.tile(JOINT_SPEED_LIMITS, len(arms))
    slow = joint_retime_indices(q_nominal, dt, limits)
    q_nominal = interpolate_rows(q_nominal, slow)
    cp_slow = int(np.argmin(np.abs(slow - cp)))
    T_body_part_removal = geometry.interpolate_transforms(T_body_part_removal,
                                                          np.minimum(slow[: cp_slow + 1], cp))
    index = interpolate_rows(index, np.minimum(slow[: cp_slow + 1], cp))
    cp = cp_slow
    n = q_nominal.shape[0]
    times = np.arange(n) * dt
    speed_ratio = _joint_speed_ratio(q_nominal, dt)

    removal_critical = [int(np.argmin(np.abs(index - i))) for i in processed.critical_points.removal
                        if i <= processed.changepoint]
    fixed = sorted({0, cp, n - 1, *removal_critical})
    planning = build_planning_model(subject.anthropometry, stance, task, tools, sites,
                                    {a: removal_q[a][0] for a in arms}, q_human, moving="robot")
    part_map = _part_map(planning, arms, q_nominal, part)
    face = np.mean([data0.site_xpos[s] for s in handle0.human.face_sites], axis=0)
    face_world = T_world_stance @ geometry.inverse(stance_to_world(demo.stance)) @ np.r_[face, 1]
    goals = np.array([BIN_DROP, face_world[:3]])
    return TransferSetup(
        task=task, demo=demo, stance=stance, arms=arms, sites=MappingProxyType(sites),
        part=part, body=processed.body, times=times, changepoint=cp, fixed=tuple(fixed),
        q_nominal=q_nominal, q_human=q_human, T_body_part_demo=T_body_part_removal,
        T_world_body=T_world_body, part_map=part_map, goals=goals, planning=planning,
        feasible=worst < IK_TOLERANCE and speed_ratio <= 1.0 + SPEED_SLACK and not intrusion
        and (search_result is None or bool(search_result.feasible)),
        ik_errors=worst, joint_speed_ratio=speed_ratio, approach_intrusion=intrusion,
        stance_search=search_result,
        opened_ties=ties_opened_before(demo.ppe_state, processed.segment.start_index),
    )


def _placement(ik: ArmIK, arms: tuple[str, ...], q_end: dict[str, np.ndarray],
               dt: float, clearance, forward: np.ndarray) -> tuple[
                   dict[str, np.ndarray], float]:
    """Joint paths of the placement leg from the removal's end, and their worst IK error [m].

    One arm: the tool along the SE(3) geodesic to :func:`drop_pose` (above
    the bin, pointing down). Two arms (a garment at the chest): the tools
    first back away from the person along the lead tool's approach axis (up
    to :data:`RETREAT`), then the pair translates rigidly (closure) to the
    drop of :func:`_pair_drop`. Either way, where the item would come near
    the person on the way (``clearance``: lead tool poses -> the item's
    distance from the person, ``doffsim.pipelines.departure``), the tools
    first move further off along the person's ``forward`` axis and up
    (:func:`doffsim.pipelines.departure.clear_leg`).
    """
    T_end = {arm: ik.tool_pose(arm, q_end[arm]) for arm in arms}
    lead = arms[-1]
    away = forward * [1.0, 1.0, 0.0]
    away /= max(float(np.linalg.norm(away)), 1e-9)

    def straight(T_from: np.ndarray, T_to: np.ndarray) -> np.ndarray:
        return geodesic_leg(T_from, T_to, dt, minimum=0.5)

    if len(arms) == 1:
        # One arm ends its removal clear of the head: the SE(3) geodesic to
        # the drop, after a departure where the item would pass near the
        # person (where IK cannot follow the departure, without it); where IK
        # cannot follow the geodesic, a joint-space move to the IK at the drop
        # from where the departure ends instead.
        def reach_one(T: np.ndarray) -> bool:
            return ik.solve(lead, T, q_init=q_end[lead], max_iterations=300).converged

        way = clear_leg(T_end[lead], away, lambda T: geodesic_leg(T, drop_pose(T), dt),
                        straight, clearance, reach_one)
        q_off = np.empty((0, q_end[lead].size))  # the departure's joints, if any
        if way.away or way.up:
            q_off, err = _ik_path(ik, lead, straight(T_end[lead], way.via), q_end[lead])
            if err >= IK_TOLERANCE:  # the departure out of reach: straight on from the end
                way = way._replace(via=T_end[lead], away=0.0, up=0.0)
                q_off = q_off[:0]
        q_from = q_off[-1] if len(q_off) else q_end[lead]
        q, err = _ik_path(ik, lead, geodesic_leg(way.via, drop_pose(way.via), dt), q_from)
        if err < IK_TOLERANCE:
            return {lead: np.concatenate([q_off, q])}, err
        drop = ik.solve(lead, drop_pose(way.via), q_init=q_from, max_iterations=600)
        move = joint_move(ik, {lead: q_from}, {lead: drop.q}, dt)[lead]
        return {lead: np.concatenate([q_off, move])}, drop.position_error
    # Back away as far as the lead arm reaches, up to RETREAT.
    for distance in (RETREAT, 0.5 * RETREAT, 0.25 * RETREAT):
        T_back = T_end[lead].copy()
        T_back[:3, 3] -= distance * T_end[lead][:3, 2]
        retreat = geodesic_leg(T_end[lead], T_back, dt, minimum=0.5)
        if ik.solve(lead, T_back, q_init=q_end[lead], max_iterations=300).converged:
            break
    other = arms[0]
    T_lead_other = geometry.inverse(T_end[lead]) @ T_end[other]
    T_goal = _pair_drop(ik, lead, T_back, T_lead_other, q_end, clearance)

    def reach_pair(T: np.ndarray) -> bool:
        return ik.solve_pair(lead, T, T_lead_other, q_end, max_iterations=300)[1] < IK_TOLERANCE

    # Out of reach everywhere: let go where the departure ends, clear of the person.
    way = clear_leg(T_back, away, (lambda T: T[None]) if T_goal is None else (
        lambda T: geodesic_leg(T, T_goal, dt)), straight,
        lambda T: clearance(np.concatenate([[T_end[lead]], retreat, T])), reach_pair)
    leg = [retreat]
    if way.away or way.up:
        leg.append(straight(T_back, way.via))
    if T_goal is not None:
        leg.append(geodesic_leg(way.via, T_goal, dt))
    return _pair_path(ik, arms, np.concatenate(leg), T_lead_other, q_end)


def _pair_drop(ik: ArmIK, lead: str, T_back: np.ndarray, T_lead_other: np.ndarray,
               q_end: dict[str, np.ndarray], clearance) -> np.ndarray | None:
    """Where two tools let go of the item: the lead tool's pose (4, 4), or None.

    The pair translates rigidly (closure) from ``T_back`` until the tools'
    midpoint is above the bin, or, where one arm cannot reach that far
    across, at the first point both reach on the line from it toward the
    robot's centre (:data:`DROP_FALLBACKS`, then bisected toward the bin
    between it and the fallback before, :data:`DROP_BISECTIONS`); where
    none is reachable so, or the item would rest against the person there
    (``clearance``), with the tools tilted down (:data:`DROP_TILTS`). None
    where no drop is reachable and clear.
    """
    middle = 0.5 * (T_back[:3, 3] + (T_back @ T_lead_other)[:3, 3])
    shift = middle - T_back[:3, 3]  # the midpoint relative to the lead tool
    approach = T_back[:3, 2] * [1.0, 1.0, 0.0]
    across = np.cross(approach, [0.0, 0.0, -1.0])  # tilting about it turns the tools down
    across /= max(float(np.linalg.norm(across)), 1e-9)

    def reaches(T: np.ndarray) -> bool:
        # One two-arm IK at the drop before the whole path.
        return ik.solve_pair(lead, T, T_lead_other, q_end, max_iterations=400)[1] < IK_TOLERANCE

    for tilt in (0.0, *DROP_TILTS):
        R = geometry.rotation_exp(tilt * across)

        def goal(s: float, R: np.ndarray = R) -> np.ndarray:
            T = T_back.copy()
            T[:3, :3] = R @ T_back[:3, :3]
            T[:3, 3] = (1.0 - s) * np.asarray(BIN_DROP) + s * np.asarray(CENTRE_DROP) - R @ shift
            return T

        first = next((s for s in DROP_FALLBACKS if reaches(goal(s))), None)
        if first is None:
            continue
        near, far = max((s for s in DROP_FALLBACKS if s < first), default=first), first
        for _ in range(DROP_BISECTIONS if near < far else 0):  # unreachable, reachable
            mid = 0.5 * (near + far)
            near, far = (near, mid) if reaches(goal(mid)) else (mid, far)
        found = goal(far)
        if clearance(found[None])[0] >= ITEM_CLEARANCE:
            return found
    return None


def drop_pose(T_world_tool: np.ndarray) -> np.ndarray:
    """Above the robot's bin, tool z down, keeping the tool's heading about z."""
    x = T_world_tool[:3, 0].copy()
    x[2] = 0.0
    if np.linalg.norm(x) < 1e-6:
        x = np.array([1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    z = np.array([0.0, 0.0, -1.0])
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    T[:3, 3] = BIN_DROP
    return T


#: Baxter's joint speed limits [rad/s] per arm joint, s0 ... w2 (doffsim.ik.JOINT_SPEEDS).
JOINT_SPEED_LIMITS = np.array([JOINT_SPEEDS[j] for j in robot_names.arm_joints("left")])


#: The retimed nominal moves its fastest joint at its limit to rounding (a
#: ratio of 1 + 6e-14 seen); this much over still counts as within.
SPEED_SLACK = 1e-9


def _joint_speed_ratio(q: np.ndarray, dt: float) -> float:
    """Largest joint speed of a trajectory over its limit (> 1: too fast)."""
    limits = np.tile(JOINT_SPEED_LIMITS, q.shape[1] // 7)
    return float((np.abs(np.diff(q, axis=0)) / dt / limits).max())


def _part_map(planning: PlanningModel, arms: tuple[str, ...], q: np.ndarray,
              part: str) -> np.ndarray:
    """Damped pseudo-inverse maps from a part pose offset [δp, δθ] to the arms' joint offsets."""
    model = planning.model
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, planning.state0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    part_body = model.body(CARRIED + PPE_PREFIX + part).id
    n, k = q.shape[0], 7 * len(arms)
    out = np.zeros((n, k, 6))
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    for i in range(n):
        for a, arm in enumerate(arms):
            data.qpos[planning.arm_qpos[arm]] = q[i, 7 * a: 7 * a + 7]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        for a, arm in enumerate(arms):
            site = planning.tool_sites[arm]
            mujoco.mj_jacSite(model, data, jacp, jacr, site)
            dofs = planning.arm_dofs[arm]
            J = np.vstack([jacp[:, dofs], jacr[:, dofs]])
            r = data.site_xpos[site] - data.xpos[part_body]
            # A part twist [δp, δθ] moves the rigidly held tool by [δp + δθ × r, δθ].
            twist = np.eye(6)
            twist[:3, 3:] = -_skew(r)
            pinv = J.T @ np.linalg.inv(J @ J.T + DAMPING**2 * np.eye(6))
            out[i, 7 * a: 7 * a + 7] = pinv @ twist
    return out


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


class _TransferCost:
    """The batched cost of candidate part offsets (see the module docstring)."""

    def __init__(self, setup: TransferSetup, evaluator: RolloutEvaluator) -> None:
        self.setup, self.evaluator = setup, evaluator
        p = setup.planning
        model = p.model
        joint_ranges = []
        for arm in setup.arms:
            for name in robot_names.arm_joints(arm):
                joint_ranges.append(model.joint(name).range)
        self.lower, self.upper = np.array(joint_ranges).T
        self.actuators = np.concatenate([p.arm_actuators[a] for a in setup.arms])
        self.ctrl0 = p.ctrl0
        data = mujoco.MjData(model)
        # The person holds still: their capsules are fixed (legs and feet are
        # out of the arms' way and left out).
        human = p.static["human"]
        self.upper_body = human._replace(**{k: v[human.a[:, 2] > LEG_HEIGHT]
                                             for k, v in human._asdict().items()})
        self.head = p.static["head"]
        self.part_pos = body_sensor(p, CARRIED + PPE_PREFIX + setup.part, "pos")
        self.part_quat = body_sensor(p, CARRIED + PPE_PREFIX + setup.part, "quat")
        self.tool_pos = {arm: site_sensor(p, p.tool_sites[arm], "pos") for arm in setup.arms}
        self.tool_quat = {arm: site_sensor(p, p.tool_sites[arm], "quat") for arm in setup.arms}
        self.cp = setup.changepoint
        self.dt = float(setup.times[1] - setup.times[0])
        self.data = data
        self.jac_frames = np.unique(np.linspace(0, setup.times.size - 1, 8).astype(int))

    def joints(self, offsets: np.ndarray) -> np.ndarray:
        """Joint trajectories (batch, n, 7k) of part offsets (batch, n, 6)."""
        dq = np.einsum("nij,bnj->bni", self.setup.part_map, offsets)
        return np.clip(self.setup.q_nominal + dq, self.lower, self.upper)

    def __call__(self, offsets: np.ndarray) -> dict[str, np.ndarray]:
        setup = self.setup
        q = self.joints(offsets)
        batch, n, _ = q.shape
        controls = np.broadcast_to(self.ctrl0, (batch, n, self.ctrl0.size)).copy()
        controls[..., self.actuators] = q
        controls = np.repeat(controls, STEPS_PER_FRAME, axis=1)
        _, sens = self.evaluator.run(setup.planning.state0, controls)
        return self._costs(q, sens[:, STEPS_PER_FRAME - 1 :: STEPS_PER_FRAME])

    def _costs(self, q: np.ndarray, sens: np.ndarray) -> dict[str, np.ndarray]:
        setup, cp = self.setup, self.cp
        batch = q.shape[0]
        part = geometry.from_pos_quat(sens[..., self.part_pos], sens[..., self.part_quat])
        T_body_part = geometry.inverse(setup.T_world_body) @ part[:, : cp + 1]
        # Ω: mean SE(3) log distance to the demonstrated relative pose (1 m per rad).
        deviation = geometry.pose_error(setup.T_body_part_demo, T_body_part).mean(axis=1)
        # ζ: turning angles of the part path against the demonstration's.
        demo_path = (setup.T_world_body @ setup.T_body_part_demo)[:, :3, 3]
        curvature = np.array([np.abs(_turning(part[b, : cp + 1, :3, 3]) - _turning(demo_path))
                              .mean() for b in range(batch)])
        # Clearance of the robot's distal capsules (their two ends) from the
        # person's upper body, every CLEARANCE_EVERY-th frame.
        sub = sens[:, ::CLEARANCE_EVERY]
        a, b2, r = geom_capsules_from_sensors(setup.planning, sub, setup.planning.robot_geoms)
        points = np.concatenate([a, b2], axis=-2)  # (batch, n/k, 2m, 3)
        radius = np.concatenate([r, r])
        # Only distances below CLEARANCE count; farther points read +inf.
        d = nearest_capsule_distance_within(points, self.upper_body,
                                            CLEARANCE + float(radius.max())) - radius
        gap = np.maximum(CLEARANCE - d.min(axis=-1), 0.0)
        clearance = (gap**2).mean(axis=1)
        # The held part must not sink into the head (it starts touching it).
        ia, ib, ir = geom_capsules_from_sensors(setup.planning, sub, setup.planning.item_geoms)
        item_points = np.concatenate([ia, 0.5 * (ia + ib), ib], axis=-2)
        item_radius = np.concatenate([ir, ir, ir])
        # Only sinking in counts (di < -5 mm): farther points read +inf.
        di = nearest_capsule_distance_within(item_points, self.head,
                                             float(item_radius.max())) - item_radius
        sink = np.maximum(-0.005 - di.min(axis=-1), 0.0)
        part_head = (sink**2).mean(axis=1)
        # Two-arm closure: the tools' relative pose stays as it was at frame 0.
        closure = np.zeros(batch)
        if len(setup.arms) == 2:
            T = [geometry.from_pos_quat(sens[..., self.tool_pos[arm]],
                                        sens[..., self.tool_quat[arm]]) for arm in setup.arms]
            rel = geometry.inverse(T[0]) @ T[1]
            closure = geometry.pose_error(rel[:, :1], rel, rotation_weight=0.1).max(axis=1)
        # 1/MS from the Jacobians at a few frames of every candidate.
        inv_manip = self._inverse_manipulability(q)
        # Legibility of the placement (toward the bin, not back to the face).
        lead = setup.arms[-1]
        tool = sens[..., self.tool_pos[lead]][:, cp:]
        duration = (tool.shape[1] - 1) * self.dt
        legible = np.array([legibility(tool[b], setup.goals, 0, duration) for b in range(batch)])
        smooth = (np.diff(q, n=2, axis=1) ** 2).sum(axis=(1, 2)) / self.dt**4 / q.shape[1]
        # Tool speed above the limit near the person (the removal phase) [m/s].
        speed = np.zeros(batch)
        for arm in setup.arms:
            p = sens[..., self.tool_pos[arm]][:, : cp + 1]
            v = np.linalg.norm(np.diff(p, axis=1), axis=-1) / self.dt
            speed += (np.maximum(v - TOOL_SPEED, 0.0) ** 2).mean(axis=1)
        return {
            "deviation": deviation,
            "curvature": curvature,
            "inv_manipulability": inv_manip,
            "clearance": clearance,
            "part_head": part_head,
            "closure": closure,
            "legibility": 1.0 - legible,
            "smoothness": smooth,
            "tool_speed": speed,
        }

    def _inverse_manipulability(self, q: np.ndarray) -> np.ndarray:
        p, data = self.setup.planning, self.data
        model = p.model
        mujoco.mj_setState(model, data, p.state0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
        out = np.zeros(q.shape[0])
        for b in range(q.shape[0]):
            total = 0.0
            for i in self.jac_frames:
                for a, arm in enumerate(self.setup.arms):
                    data.qpos[p.arm_qpos[arm]] = q[b, i, 7 * a: 7 * a + 7]
                mujoco.mj_kinematics(model, data)
                mujoco.mj_comPos(model, data)
                for arm in self.setup.arms:
                    mujoco.mj_jacSite(model, data, jacp, jacr, p.tool_sites[arm])
                    dofs = p.arm_dofs[arm]
                    J = np.vstack([jacp[:, dofs], jacr[:, dofs]])
                    total += float(np.prod(np.linalg.svd(J, compute_uv=False)))
            out[b] = len(self.jac_frames) / max(total, 1e-12)
        return out


class _Capsules:
    def __init__(self, a, b, radius):
        self.a, self.b, self.radius = a, b, radius


def _turning(points: np.ndarray) -> np.ndarray:
    from doffsim.metrics.deviation import turning_angles

    return turning_angles(points, min_step=1e-3)


def _closed(setup: TransferSetup, q: np.ndarray) -> np.ndarray:
    """Two-arm joints re-solved frame by frame so the tools keep their relative pose exactly.

    The optimiser's offsets keep the closure to first order only (one
    Jacobian per arm); here the lead tool keeps its optimised pose and the
    pair is re-solved with the closure as the priority (``ArmIK.solve_pair``).
    """
    ik = ArmIK(dict(TASK_TOOLS[setup.task]))
    lead, other = setup.arms[-1], setup.arms[0]
    col = {arm: 7 * setup.arms.index(arm) for arm in setup.arms}
    T0 = {arm: ik.tool_pose(arm, q[0, col[arm]: col[arm] + 7]) for arm in setup.arms}
    T_lead_other = geometry.inverse(T0[lead]) @ T0[other]
    out = q.copy()
    current = {arm: q[0, col[arm]: col[arm] + 7] for arm in setup.arms}
    for i in range(q.shape[0]):
        T_lead = ik.tool_pose(lead, q[i, col[lead]: col[lead] + 7])
        start = {arm: 0.5 * (current[arm] + q[i, col[arm]: col[arm] + 7]) for arm in setup.arms}
        current, _, _ = ik.solve_pair(lead, T_lead, T_lead_other, start, max_iterations=30)
        for arm in setup.arms:
            out[i, col[arm]: col[arm] + 7] = current[arm]
    return out


def _self_intrusion(setup: TransferSetup, rows: np.ndarray) -> float:
    """How far the robot's links come inside :data:`SELF_GAP` of each other along rows (k, 14) [m].

    Its closeness to the person along the removal is the execution's to
    measure (the safety monitor); the monitor does not look at the robot's
    own links.
    """
    model, handle = build_scene(setup.demo.subject.anthropometry, setup.stance, ppe=setup.task,
                                tools=dict(TASK_TOOLS[setup.task]))
    check = PathCheck(model, handle, setup.arms)
    try:
        return check(rows, setup.q_human, with_item=False, person=False)
    finally:
        check.close()


def build_transfer_problem(setup: TransferSetup, evaluator: RolloutEvaluator,
                           knots: int = 8) -> ShootingProblem:
    """The shooting problem of a built transfer, without solving it.

    Its decision variables are spline knots of the part's 6-D offset from
    the demonstrated motion (``setup.fixed`` frames pinned); its cost rolls
    the candidates out in ``evaluator`` (the planning model) and weighs the
    terms of :data:`WEIGHTS`. ``problem.cost_fn.joints(trajectories)`` maps
    offsets to the robot's joint trajectories.

    Args:
        setup: From :func:`build_transfer`.
        evaluator: An open rollout evaluator on ``setup.planning.model``.
        knots: Spline knots of the offset.
    """
    n = setup.q_nominal.shape[0]
    spline = OffsetSpline(n, knots, 6, fixed=setup.fixed)
    return build_problem(np.zeros((n, 6)), spline, _TransferCost(setup, evaluator),
                         weights=dict(WEIGHTS), lower=-OFFSET_BOUNDS, upper=OFFSET_BOUNDS,
                         std=0.3 * OFFSET_BOUNDS)


def solve_transfer(setup: TransferSetup, seed: int = 0, population: int = 48,
                   iterations: int = 15, knots: int = 8, nthread: int | None = None,
                   time_budget: float | None = None) -> TransferSolution:
    """Optimises the robot's trajectory for a built transfer problem.

    Args:
        setup: From :func:`build_transfer`.
        seed: Seed of the optimiser.
        population: Candidates per iteration.
        iterations: Iterations at most.
        knots: Spline knots of the offset.
        nthread: Rollout threads (default: all CPUs).
        time_budget: Wall-clock budget [s], or None.
    """
    with RolloutEvaluator(setup.planning.model, nthread) as evaluator:
        problem = build_transfer_problem(setup, evaluator, knots)
        result = solve_cem(problem, population=population, iterations=iterations, seed=seed,
                           time_budget=time_budget)
        q_robot = problem.cost_fn.joints(result.trajectory[None])[0]
    if len(setup.arms) == 2:
        q_robot = _closed(setup, q_robot)
    costs = dict(result.terms)
    costs["total"] = result.cost
    return TransferSolution(setup, q_robot, MappingProxyType(costs), result)


def transfer_plan(solution: TransferSolution, segment: int = 0) -> Plan:
    """The executable :class:`~doffsim.plan.Plan` of a solved transfer problem.

    The robot approaches from home (:mod:`doffsim.pipelines.approach`),
    grasps, follows the optimised removal and placement (slowed down where
    the optimiser's offsets would move a joint faster than Baxter can), and
    lets go over its bin; the person holds the neutral posture throughout.
    The plan is feasible if the setup was (``TransferSetup.feasible``) and
    the robot's links keep ``SELF_GAP`` from each other along it.

    Args:
        solution: From :func:`solve_transfer`.
        segment: Index of the segment in the demonstration's processed segments.
    """
    setup = solution.setup
    tools = dict(TASK_TOOLS[setup.task])
    ik = ArmIK(tools)
    dt = float(setup.times[1] - setup.times[0])
    q_grasp = {arm: solution.q_robot[0, 7 * a: 7 * a + 7] for a, arm in enumerate(setup.arms)}
    approach = approach_trajectory(ik, q_grasp, dt)
    main = np.repeat(approach[-1:], setup.times.size, axis=0)
    for a, arm in enumerate(setup.arms):
        column = 0 if arm == "left" else 7
        main[:, column: column + 7] = solution.q_robot[:, 7 * a: 7 * a + 7]
    # The nominal keeps Baxter's joint speeds; the optimiser's offsets can
    # make a joint faster (up to 14 times in an apron transfer): slowed down
    # again there (the person holds still, so only the clock changes).
    main = interpolate_rows(main, joint_retime_indices(main, dt, np.tile(JOINT_SPEED_LIMITS, 2)))
    # Nor do the offsets see the robot's own links (a forearm into its
    # shoulder, an elbow into the screen): such a path is not feasible.
    self_intrusion = _self_intrusion(setup, main)
    robot = np.concatenate([approach, main[1:]])
    n = robot.shape[0]
    times = np.arange(n) * dt
    t_grasp = (approach.shape[0] - 1) * dt
    events = []
    for arm in setup.arms:
        events.append(GraspEvent(t_grasp, f"robot/{arm}", setup.sites[arm], setup.part, "grasp"))
    for arm in setup.arms:
        events.append(GraspEvent(float(times[-1]), f"robot/{arm}", setup.sites[arm], setup.part,
                                 "release"))
    return Plan(
        task=setup.task, variant="transfer", subject=setup.demo.subject, stance=setup.stance,
        tools=tools, segment=segment, times=times,
        human_qpos=np.repeat(setup.q_human[None], n, axis=0), robot_qpos=robot,
        events=tuple(events), costs=solution.costs,
        feasible=setup.feasible and self_intrusion == 0.0,
        history=np.array([r.best_cost for r in solution.result.history]),
        opened_ties=setup.opened_ties,
    )
