"""The transfer pipeline: the person holds still, the robot takes the PPE off (thesis §5, §6).

Build (:func:`build_transfer`) then solve (:func:`solve_transfer`); the
build reads as its steps:

1. **Targets** (:func:`removal_targets`). The demonstrated motion of the
   part the robot holds relative to the target body, ``T^b_part,i`` (eq.
   5.7, the segment's :class:`~doffsim.process.RobotHold`), replayed on the
   body as the person holds their rest posture: the purified transfer
   motion (eq. 5.8), started from where the item is worn
   (:func:`start_from`), as tool targets in the demonstration's stance frame.
2. **Stance** (:func:`choose_stance`): the grid search of eq. 5.10
   (``doffsim.ik.stance_search``) places the person where the robot's
   tool(s) can follow the targets, and the first ranked stance whose
   approach from home keeps clear of the person is taken.
3. **IK** (:func:`removal_joints`): the tools along the removal, retimed
   to the robot's speeds near a person (``doffsim.pipelines.retime``); two
   tools on one part are solved together (two-arm closure).
4. **Placement**: after the removal/placement changepoint (eq. 6.1) the
   tools carry the item to the robot's bin, the part they hold kept clear
   of the person (:mod:`doffsim.pipelines.transfer_placement`).
5. **Retime**: slowed where IK would move a joint faster than Baxter can.
6. **Planning model** (``doffsim.pipelines.planning_model``) and the
   shooting problem's part-to-joint map (:mod:`doffsim.pipelines.transfer_cost`,
   which holds the cost).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, NamedTuple

import mujoco
import numpy as np

from doffsim import geometry
from doffsim.context import RunContext, context_or_new
from doffsim.errors import DoffsimError
from doffsim.ik.arm import ArmIK
from doffsim.ik.reachability import ReachabilityMap
from doffsim.ik.stance_grid import StanceGrid
from doffsim.ik.stance_search import StanceSearchResult
from doffsim.optimize import OptimizationResult, solve_cem
from doffsim.optimize.rollout import RolloutEvaluator
from doffsim.pipelines.approach import PathCheck, approach_trajectory, grasp_touch_frames
from doffsim.pipelines.capsules import body_geoms
from doffsim.pipelines.common import (
    BIN_DROP,
    IK_TOLERANCE,
    JOINT_SPEED_LIMITS,
    SPEED_SLACK,
    ik_path,
    joint_speed_ratio,
    pair_path,
    part_to_tool,
    require_hold,
    robot_columns,
    search_hold_stances,
    start_from,
)
from doffsim.pipelines.departure import (
    geom_points,
    held_item,
    item_clearance,
    moved_capsules,
    person_capsules,
)
from doffsim.pipelines.planning_model import PlanningModel, build_planning_model
from doffsim.pipelines.retime import interpolate_rows, joint_retime_indices, retime_indices
from doffsim.pipelines.transfer_cost import build_transfer_problem, part_map
from doffsim.pipelines.transfer_placement import placement_path
from doffsim.plan.plan import Plan
from doffsim.process.hold import RobotHold
from doffsim.process.processed import ProcessedSegment
from doffsim.scene.grasp import GraspEvent
from doffsim.scene.handle import SceneHandle
from doffsim.scene.names import PPE_PREFIX
from doffsim.stance import Stance, stance_to_world
from doffsim.validation import FrozenMap, require

if TYPE_CHECKING:  # the pipelines read the subject, they do not build one
    from doffsim.demo.types import Subject

#: Stances tried, best first, for an approach clear of the person.
MAX_STANCE_TRIES = 8


@dataclass(frozen=True, eq=False)
class TransferSetup:
    """A built transfer problem (inspect it before solving).

    Attributes:
        task: The item.
        subject: Who is assisted.
        stance: Where the person stands for the assisted removal.
        tools: Tool per robot arm.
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
        opened_ties: The item's ties the person opened before the segment.
    """

    task: str
    subject: Subject
    stance: Stance
    tools: Mapping[str, str]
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
    stance_search: StanceSearchResult | None = field(default=None)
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


class RemovalTargets(NamedTuple):
    """The removal as the robot's tools should follow it (step 1 of :func:`build_transfer`).

    Attributes:
        T_part_tool: Arm -> its tool frame in the held part's frame (4, 4).
        T_stance_body: The target body at the rest posture, in the
            demonstration's stance frame (4, 4).
        T_body_part: The held part relative to the body over the removal,
            started where it is worn (n_removal, 4, 4).
        tools: Arm -> tool targets over the removal in the demonstration's
            stance frame (n_removal, 4, 4).
    """

    T_part_tool: Mapping[str, np.ndarray]
    T_stance_body: np.ndarray
    T_body_part: np.ndarray
    tools: Mapping[str, np.ndarray]


def removal_targets(processed: ProcessedSegment, hold: RobotHold) -> RemovalTargets:
    """The tools' targets over the removal phase, in the demonstration's stance frame.

    The person holds their rest posture with the item worn as it was then;
    the removal starts from there (or from where the person's set-up step
    presents the part, ``processed.setup``), not from where the part was
    relative to the body when the demonstrated removal began (:func:`start_from`).

    Raises:
        DoffsimError: If the removal phase has fewer than three frames.
    """
    cp = int(processed.changepoint)
    if cp < 2:
        raise DoffsimError(
            f"{processed.task}: the removal phase has {cp + 1} frame(s) (the item is off the "
            "body at once); a transfer motion needs three")
    T_part_tool = part_to_tool(hold)
    T_world_body0 = processed.T_world_body_rest
    T_stance_body = geometry.inverse(stance_to_world(processed.demo_stance)) @ T_world_body0
    T_world_part_start = hold.T_world_part_start
    if processed.setup is not None:  # the person presents the part to the tools first
        T_world_part_start = processed.setup.present(T_world_part_start, T_world_body0)
    T_body_part_worn = geometry.inverse(T_world_body0) @ T_world_part_start
    T_body_part = start_from(hold.T_body_part[: cp + 1], T_body_part_worn)
    tools = {arm: T_stance_body @ T_body_part @ T_part_tool[arm] for arm in hold.arms}
    return RemovalTargets(T_part_tool, T_stance_body, T_body_part, tools)


def choose_stance(processed: ProcessedSegment, hold: RobotHold, targets: RemovalTargets,
                  grid: StanceGrid | None, reach_map: ReachabilityMap | None,
                  context: RunContext) -> tuple[Stance, dict, float, StanceSearchResult]:
    """Where the person stands: the searched stance whose approach keeps clear of them.

    Returns:
        The stance, each arm's joints at the removal's first waypoint there
        (7,) [rad], the approach's intrusion into the clearances [m] and the
        stance search.

    Raises:
        DoffsimError: If no stance of the grid reaches the removal, not even
            as a closest fit.
    """
    search = search_hold_stances(processed, targets.tools, grid, reach_map, context)
    if search.chosen is None:
        raise DoffsimError(
            f"{processed.task}: no stance of the {len(search.grid)}-stance grid lets the robot "
            "reach the removal motion, not even as a closest fit")
    index, intrusion = _clear_stance(search, processed, hold, context)
    q_start = {arm: np.array(t.q[0]) for arm, t in search.trajectories[index].items()}
    return search.grid.stance(index), q_start, intrusion, search


def _clear_stance(search: StanceSearchResult, processed: ProcessedSegment, hold: RobotHold,
                  context: RunContext) -> tuple[int, float]:
    """The best stance whose approach from home keeps clear of the person.

    The search ranks the stances by manipulability; the joint-space move to
    the pre-grasp pose (``doffsim.pipelines.approach``) does not see the
    person, so the ranked stances (feasible first, at most
    :data:`MAX_STANCE_TRIES`) are checked with :class:`PathCheck` in the full
    scene; the first clear one is used, else the one that intrudes least.

    Returns:
        The stance index and its approach's intrusion into the clearances [m].
    """
    ik, dt = context.arm_ik(hold.tools), processed.frame_period
    ranked = [search.chosen] + [
        int(i) for i in np.argsort(-np.nan_to_num(search.score, nan=-np.inf), kind="stable")
        if int(i) != search.chosen and int(i) in search.trajectories
        and search.status[int(i)] == search.status[search.chosen]]
    best = None
    for index in ranked[:MAX_STANCE_TRIES]:
        q_grasp = {arm: np.array(t.q[0]) for arm, t in search.trajectories[index].items()}
        approach = approach_trajectory(ik, q_grasp, dt)
        model, handle = context.scene(processed.subject.anthropometry, search.grid.stance(index),
                                      ppe=processed.task, tools=hold.tools)
        check = PathCheck(model, handle, hold.arms)
        intrusion = check(approach, processed.q_rest, with_item=True,
                          at_grasp=(0, grasp_touch_frames(dt)))
        check.close()
        if best is None or intrusion < best[1]:
            best = (index, intrusion)
        if intrusion == 0.0:
            break
    return best


def removal_joints(ik: ArmIK, hold: RobotHold, targets: RemovalTargets,
                   T_world_stance: np.ndarray, q_start: Mapping[str, np.ndarray | None],
                   dt: float) -> tuple[np.ndarray, dict[str, np.ndarray], float]:
    """The arms' joints along the removal, retimed to the robot's tool speeds near a person.

    Returns:
        The retimed frames' fractional indices into the removal (m,), arm ->
        joints (m, 7) [rad], and the worst tool position error [m].
    """
    arms = hold.arms
    index = retime_indices(targets.tools, dt)
    world = {arm: T_world_stance @ geometry.interpolate_transforms(targets.tools[arm], index)
             for arm in arms}
    if len(arms) == 2:  # both tools on one rigid part: solve them together (closure)
        lead, other = arms[-1], arms[0]
        T_lead_other = geometry.inverse(targets.T_part_tool[lead]) @ targets.T_part_tool[other]
        if q_start[lead] is None:
            q_start = {a: ik.home_joints(a) for a in arms}
        joints, worst = pair_path(ik, arms, world[lead], T_lead_other, q_start)
        return index, joints, worst
    joints, worst = {}, 0.0
    for arm in arms:
        joints[arm], err = ik_path(ik, arm, world[arm], q_start[arm])
        worst = max(worst, err)
    return index, joints, worst


def _rest_scene(processed: ProcessedSegment, hold: RobotHold,
                context: RunContext) -> tuple[mujoco.MjModel, SceneHandle, mujoco.MjData]:
    """The demonstration's scene with the person at the rest posture (kinematics only)."""
    model, handle = context.scene(processed.subject.anthropometry, processed.demo_stance,
                                  ppe=processed.task, tools=hold.tools)
    data = mujoco.MjData(model)
    data.qpos[:] = handle.home_qpos
    data.qpos[handle.human.qpos] = processed.q_rest
    mujoco.mj_kinematics(model, data)
    return model, handle, data


def build_transfer(
    processed: ProcessedSegment,
    stance: Stance | None = None,
    grid: StanceGrid | None = None,
    reach_map: ReachabilityMap | None = None,
    *,
    context: RunContext | None = None,
) -> TransferSetup:
    """Builds the transfer problem of one processed segment (steps in the module docstring).

    Args:
        processed: One processed manipulation phase of a demonstration.
        stance: Use this stance instead of searching for one.
        grid: The stances searched (default
            :func:`doffsim.pipelines.common.planning_grid`).
        reach_map: The reachability map (default: the run's default map).
        context: The run's scenes, IK and maps (default a fresh one).

    Raises:
        DoffsimError: If the segment has no robot hold, its removal phase is
            under three frames, or no stance is reachable.
    """
    context = context_or_new(context)
    hold = require_hold(processed, "transfer")
    arms, dt = hold.arms, processed.frame_period
    ik = context.arm_ik(hold.tools)
    targets = removal_targets(processed, hold)

    search = intrusion = None
    if stance is None:
        stance, q_start, intrusion, search = choose_stance(processed, hold, targets, grid,
                                                            reach_map, context)
    else:
        q_start = dict.fromkeys(arms)
    stance = Stance.parse(stance)
    T_world_stance = stance_to_world(stance)
    T_world_body = T_world_stance @ targets.T_stance_body

    index, removal_q, worst = removal_joints(ik, hold, targets, T_world_stance, q_start, dt)
    T_body_part_removal = geometry.interpolate_transforms(targets.T_body_part, index)
    cp = index.size - 1

    # The placement: to the robot's bin, the part the tools hold (rigid in
    # the lead tool's frame) clear of the person where they stand now.
    model0, handle0, data0 = _rest_scene(processed, hold, context)
    part_id = model0.body(PPE_PREFIX + hold.part).id
    T_world_part0 = geometry.from_pos_mat(data0.xpos[part_id], data0.xmat[part_id])
    item = held_item(*geom_points(model0, data0, body_geoms(model0, {part_id})),
                     T_world_part0 @ targets.T_part_tool[arms[-1]])
    T_moved = T_world_stance @ geometry.inverse(stance_to_world(processed.demo_stance))
    person = moved_capsules(person_capsules(model0, data0), T_moved)
    placement_q, err = placement_path(ik, arms, {a: removal_q[a][-1] for a in arms}, dt,
                                      lambda T: item_clearance(item, person, T),
                                      T_world_stance[:3, 0])
    worst = max(worst, err)

    # Where IK had to move a joint faster than Baxter can, slow down there.
    q_nominal = np.concatenate(
        [np.concatenate([removal_q[a], placement_q[a]]) for a in arms], axis=1)
    slow = joint_retime_indices(q_nominal, dt, np.tile(JOINT_SPEED_LIMITS, len(arms)))
    q_nominal = interpolate_rows(q_nominal, slow)
    cp_slow = int(np.argmin(np.abs(slow - cp)))
    T_body_part_removal = geometry.interpolate_transforms(T_body_part_removal,
                                                          np.minimum(slow[: cp_slow + 1], cp))
    index = interpolate_rows(index, np.minimum(slow[: cp_slow + 1], cp))
    cp = cp_slow
    n = q_nominal.shape[0]
    speed_ratio = joint_speed_ratio(q_nominal, dt)
    removal_critical = [int(np.argmin(np.abs(index - i))) for i in processed.critical_points.removal
                        if i <= processed.changepoint]

    planning = build_planning_model(processed.subject.anthropometry, stance, processed.task,
                                    hold.tools, hold.sites, {a: removal_q[a][0] for a in arms},
                                    processed.q_rest, moving="robot", context=context)
    face = np.mean([data0.site_xpos[s] for s in handle0.human.face_sites], axis=0)
    face_world = T_moved @ np.r_[face, 1]
    return TransferSetup(
        task=processed.task, subject=processed.subject, stance=stance, tools=hold.tools,
        arms=arms, sites=hold.sites, part=hold.part, body=processed.body,
        times=np.arange(n) * dt, changepoint=cp, fixed=tuple(sorted({0, cp, n - 1,
                                                                   *removal_critical})),
        q_nominal=q_nominal, q_human=processed.q_rest, T_body_part_demo=T_body_part_removal,
        T_world_body=T_world_body, part_map=part_map(planning, arms, q_nominal, hold.part),
        goals=np.array([BIN_DROP, face_world[:3]]), planning=planning,
        feasible=worst < IK_TOLERANCE and speed_ratio <= 1.0 + SPEED_SLACK and not intrusion
        and (search is None or bool(search.feasible)),
        ik_errors=worst, joint_speed_ratio=speed_ratio, approach_intrusion=intrusion,
        stance_search=search, opened_ties=processed.opened_ties,
    )


def _closed(setup: TransferSetup, q: np.ndarray, ik: ArmIK) -> np.ndarray:
    """Two-arm joints re-solved frame by frame so the tools keep their relative pose exactly.

    The optimiser's offsets keep the closure to first order only (one
    Jacobian per arm); here the lead tool keeps its optimised pose and the
    pair is re-solved with the closure as the priority (``ArmIK.solve_pair``).
    """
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


def _self_intrusion(setup: TransferSetup, rows: np.ndarray, context: RunContext) -> float:
    """How far the robot's links come inside ``SELF_GAP`` of each other along rows (k, 14) [m].

    Its closeness to the person along the removal is the execution's to
    measure (the safety monitor); the monitor does not look at the robot's
    own links.
    """
    model, handle = context.scene(setup.subject.anthropometry, setup.stance, ppe=setup.task,
                                  tools=setup.tools)
    check = PathCheck(model, handle, setup.arms)
    try:
        return check(rows, setup.q_human, with_item=False, person=False)
    finally:
        check.close()


def solve_transfer(setup: TransferSetup, seed: int = 0, population: int = 48,
                   iterations: int = 15, knots: int = 8, nthread: int | None = None,
                   time_budget: float | None = None, *,
                   context: RunContext | None = None) -> TransferSolution:
    """Optimises the robot's trajectory for a built transfer problem.

    Args:
        setup: From :func:`build_transfer`.
        seed: Seed of the optimiser.
        population: Candidates per iteration.
        iterations: Iterations at most.
        knots: Spline knots of the offset.
        nthread: Rollout threads (default: all CPUs).
        time_budget: Wall-clock budget [s], or None.
        context: The run's IK (default a fresh one).
    """
    require("setup", setup, TransferSetup, "TransferSetup (from build_transfer)")
    context = context_or_new(context)
    with RolloutEvaluator(setup.planning.model, nthread) as evaluator:
        problem = build_transfer_problem(setup, evaluator, knots)
        result = solve_cem(problem, population=population, iterations=iterations, seed=seed,
                           time_budget=time_budget)
        q_robot = problem.cost_fn.joints(result.trajectory[None])[0]
    if len(setup.arms) == 2:
        q_robot = _closed(setup, q_robot, context.arm_ik(setup.tools))
    costs = dict(result.terms)
    costs["total"] = result.cost
    return TransferSolution(setup, q_robot, FrozenMap(costs), result)


def transfer_plan(solution: TransferSolution, segment: int = 0, *,
                  context: RunContext | None = None) -> Plan:
    """The executable :class:`~doffsim.plan.Plan` of a solved transfer problem.

    The robot approaches from home (:mod:`doffsim.pipelines.approach`),
    grasps, follows the optimised removal and placement (slowed down where
    the optimiser's offsets would move a joint faster than Baxter can), and
    lets go over its bin; the person holds the rest posture throughout.
    The plan is feasible if the setup was (``TransferSetup.feasible``) and
    the robot's links keep ``SELF_GAP`` from each other along it.

    Args:
        solution: From :func:`solve_transfer`.
        segment: Index of the segment in the demonstration's processed segments.
        context: The run's scenes and IK (default a fresh one).
    """
    require("solution", solution, TransferSolution, "TransferSolution (from solve_transfer)")
    context = context_or_new(context)
    setup = solution.setup
    ik = context.arm_ik(setup.tools)
    dt = float(setup.times[1] - setup.times[0])
    q_grasp = {arm: solution.q_robot[0, 7 * a: 7 * a + 7] for a, arm in enumerate(setup.arms)}
    approach = approach_trajectory(ik, q_grasp, dt)
    main = np.repeat(approach[-1:], setup.times.size, axis=0)
    for a, arm in enumerate(setup.arms):
        main[:, robot_columns(arm)] = solution.q_robot[:, 7 * a: 7 * a + 7]
    # The nominal keeps Baxter's joint speeds; the optimiser's offsets can
    # make a joint faster (up to 14 times in an apron transfer): slowed down
    # again there (the person holds still, so only the clock changes).
    main = interpolate_rows(main, joint_retime_indices(main, dt, np.tile(JOINT_SPEED_LIMITS, 2)))
    # Nor do the offsets see the robot's own links (a forearm into its
    # shoulder, an elbow into the screen): such a path is not feasible.
    self_intrusion = _self_intrusion(setup, main, context)
    robot = np.concatenate([approach, main[1:]])
    n = robot.shape[0]
    times = np.arange(n) * dt
    t_grasp = (approach.shape[0] - 1) * dt
    events = [GraspEvent(t_grasp, f"robot/{arm}", setup.sites[arm], setup.part, "grasp")
              for arm in setup.arms]
    events += [GraspEvent(float(times[-1]), f"robot/{arm}", setup.sites[arm], setup.part,
                          "release") for arm in setup.arms]
    return Plan(
        task=setup.task, variant="transfer", subject=setup.subject, stance=setup.stance,
        tools=setup.tools, segment=segment, times=times,
        human_qpos=np.repeat(setup.q_human[None], n, axis=0), robot_qpos=robot,
        events=tuple(events), costs=solution.costs,
        feasible=setup.feasible and self_intrusion == 0.0,
        history=np.array([r.best_cost for r in solution.result.history]),
        opened_ties=setup.opened_ties,
    )
