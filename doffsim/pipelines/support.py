"""The support pipeline: the robot holds the PPE still, the person moves out of it (thesis §5, §6).

Build (:func:`build_support`) then solve (:func:`solve_support`); the
build reads as its steps:

1. **Targets** (:func:`hold_targets`): the robot arm(s) take the item's
   held part where it is worn on the still person (the segment's
   :class:`~doffsim.process.RobotHold`; the support motion's first
   transform, eq. 5.9, is the body's own pose), a single waypoint in the
   demonstration's stance frame.
2. **Expected human motion** (:func:`person_motion`): the demonstrated pose
   of the held part relative to the target body, ``T^b_part,i`` (eq. 5.7),
   turned around with the part held where the robot holds it: the purified
   support motion ``T^0_b,i = T^0_part,0 (T^b_part,i)⁻¹`` (eq. 5.9), over
   the removal phase (up to the changepoint, eq. 6.1; after it the
   demonstrated part motion is the hand carrying the item to the bin, which
   the robot does). The person's hands do not hold the item (the robot
   does): they stay at the person's sides, away from the face. The nominal
   joint trajectory is whole-body IK (:class:`doffsim.ik.human_body.BodyIK`)
   of the target body's pose with the centre of mass kept over the feet:
   the person leans while it stays a margin inside them, and steps back
   (or sideways) where it would not (the thesis' translation joint at the
   feet; ``doffsim.ik.feet``); smoothed (:data:`SMOOTHING`), its feet put
   back flat where the steps put them (:class:`~doffsim.ik.feet.PlantedFeet`),
   then slowed where it would move a joint faster than a person does. A nominal that
   is not balanced (:mod:`doffsim.metrics.balance`: the centre of mass at
   least ``BALANCE_MARGIN`` inside the feet's support polygon, the feet
   flat on the floor) is an error.
3. **Stance** (:func:`choose_stance`): the grid search of eq. 5.10 over
   that single waypoint (``doffsim.ik.stance_search``), then, best first,
   the first stance whose robot hold, approach and carry keep clear of the
   person and of the robot itself (:mod:`doffsim.pipelines.support_robot`).
4. **Planning model** (``doffsim.pipelines.planning_model``: the robot and
   the part frozen where the robot holds it; only the person moves), scored
   by :mod:`doffsim.pipelines.support_cost`.

The solution (:func:`solve_support`): the optimiser's best offsets, the
feet put back where the nominal's steps put them; where they would take the person's centre
of mass within ``BALANCE_MARGIN`` of the support polygon's edge, they are
scaled back toward the (balanced) nominal until they do not
(:data:`BALANCE_BLEND`).

The plan (:func:`support_plan`): the robot approaches from home and grasps
(the person still), the person moves out of the item, the robot moves it
straight off the person (further, and up, where the part it holds would
otherwise pass near them: ``doffsim.pipelines.departure``) and carries it
to its bin along an SE(3) geodesic and lets go, and the person returns to
the rest posture. Every frame of the person's must be balanced; a plan that
is not is an error (:class:`UnbalancedMotionError`), not a plan.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from doffsim import geometry
from doffsim.context import RunContext, context_or_new
from doffsim.errors import DoffsimError
from doffsim.ik.feet import PlantedFeet
from doffsim.ik.human_body import OFFSET_NAMES, PERSON_JOINT_SPEEDS, BodyIK
from doffsim.ik.reachability import ReachabilityMap
from doffsim.ik.stance_grid import StanceGrid
from doffsim.ik.stance_search import StanceSearchResult
from doffsim.metrics.balance import BalanceCheck, BodyBalance
from doffsim.optimize import OffsetSpline, OptimizationResult, build_problem, solve_cem
from doffsim.optimize.rollout import RolloutEvaluator
from doffsim.pipelines.common import (
    IK_TOLERANCE,
    part_to_tool,
    require_hold,
    robot_columns,
    search_hold_stances,
    start_from,
)
from doffsim.pipelines.planning_model import PlanningModel, build_planning_model
from doffsim.pipelines.retime import interpolate_rows, joint_retime_indices
from doffsim.pipelines.support_cost import OFFSET_BOUNDS, STD_FRACTION, WEIGHTS, SupportCost
from doffsim.pipelines.support_robot import (
    CARRY_TOLERANCE,
    MAX_STANCE_TRIES,
    RobotPlan,
    RobotPlanner,
    least_intruding,
    stance_order,
)
from doffsim.plan.plan import Plan
from doffsim.process.hold import RobotHold
from doffsim.process.processed import ProcessedSegment
from doffsim.scene.grasp import GraspEvent
from doffsim.stance import Stance, stance_to_world
from doffsim.validation import FrozenMap, frozen64, require

if TYPE_CHECKING:  # the pipelines read the subject, they do not build one
    from doffsim.demo.types import Subject

#: The IK trajectory is smoothed by a moving average this long [s].
SMOOTHING = 0.14
#: The person's feet move no faster than this when they step [m/s]: a
#: deliberate step under a held item, about a foot length in two seconds
#: (a doffsim choice; a brisk step is 3-5 times faster, but the person's
#: root servo lags 2 v / ω behind a ramp, ω ≈ 8 rad/s for 80 kg at
#: ``doffsim.human.model.SERVOS['root_x']``, and a faster step pressed the
#: face into a held hood at 76 N, hood s01 of the default study).
STEP_SPEED = 0.1
#: Passes of the person's retiming at most (each plants the feet again).
RETIME_PASSES = 4
#: Return to the rest posture at the end: shortest duration [s].
MIN_RETURN = 1.0
#: Fractions of the optimiser's offsets tried, largest first, until the
#: person's motion is balanced (0: the nominal, balanced by construction).
BALANCE_BLEND = (1.0, 0.75, 0.5, 0.25, 0.0)


class UnbalancedMotionError(DoffsimError):
    """The person's planned motion would not keep them standing (``doffsim.metrics.balance``)."""


@dataclass(frozen=True, eq=False)
class SupportSetup:
    """A built support problem (inspect it before solving).

    Attributes:
        task: The item.
        subject: Who is assisted.
        stance: Where the person stands for the assisted removal.
        tools: Tool per robot arm.
        arms: The robot arms used.
        sites: Arm -> PPE site it holds.
        part: The PPE body the robot holds (unprefixed).
        body: The target body part the person moves out (unprefixed).
        joint_names: The person's joints, the columns of ``q_nominal`` (28,).
        times: Frame times of the person's motion from 0 [s] (n,).
        changepoint: Frame where the demonstrated removal ends (eq. 6.1).
        fixed: Frames whose posture is a constraint (critical points, ends).
        q_human0: The person's rest posture, ``joint_names`` order (28,).
        q_nominal: Nominal joint trajectory of the person (n, 28) [rad; m].
        q_robot_hold: The robot's holding configuration, left then right
            arm (14,) [rad]; an arm the task does not use stays at home.
        q_approach: The robot's approach from home to the hold (k, 14) [rad]
            (``doffsim.pipelines.approach``), the person still.
        q_placement: The robot's carry to its bin after the person is out,
            (m, 14) [rad], starting after ``q_robot_hold``.
        T_world_part: Where the robot holds the part (4, 4) [m].
        T_world_body_target: The support motion: target body poses (n, 4, 4).
        offset_map: Offset (n, 16; ``doffsim.ik.human_body.OFFSET_NAMES``) ->
            joint offset per frame (n, 28, 16).
        item_points: Surface points of the held part (p, 3) [m, world] and
            their radii (p,) [m].
        planning: The planning model (only the person moves).
        feet: Puts the person's feet back flat on the floor, where a frame has them.
        feet_step: Where the nominal's feet stand, moved from the rest
            posture's, per frame (n, 2) [m, stance frame x, y].
        balance: The person's centre of mass and support polygon
            (human-only model, stance frame).
        nominal_balance: The balance of ``q_nominal``, frame by frame.
        feasible: The stance search found a stance where the robot reaches
            the grasp, IK reached it within tolerance (the carry's drop over
            the bin within ``CARRY_TOLERANCE``), and the approach and
            carry keep clear (``path_intrusion`` 0).
        ik_error: Worst tracking error of the nominal, target body position [m].
        ik_rotation_error: Same for its orientation [rad].
        path_intrusion: How far the robot's approach and carry come inside
            their clearances at the stance [m] (0: clear; ``PathCheck``).
        stances_tried: The stances whose approach and carry were checked, in
            order (best first); ``stance`` is the first clear one, which ends
            the list, else the least intruding.
        stance_search: The stance search result (None for a given stance).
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
    joint_names: tuple[str, ...]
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
    feet: PlantedFeet
    feet_step: np.ndarray
    balance: BodyBalance
    nominal_balance: BalanceCheck
    feasible: bool
    ik_error: float
    ik_rotation_error: float
    path_intrusion: float
    stances_tried: tuple[Stance, ...]
    stance_search: StanceSearchResult | None = field(default=None)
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
        balance: The balance of ``q_human``, frame by frame.
        blend: The fraction of the optimiser's best offsets kept to keep the
            person balanced (:data:`BALANCE_BLEND`; 1: all of them).
    """

    setup: SupportSetup
    q_human: np.ndarray
    costs: Mapping[str, float]
    result: OptimizationResult
    balance: BalanceCheck
    blend: float = 1.0


class PersonMotion(NamedTuple):
    """The person's nominal motion out of the held item (step 2 of :func:`build_support`).

    Attributes:
        q_human0: The rest posture within the joint ranges (28,) [rad; m].
        q_nominal: The nominal (n, 28) [rad; m], at the frame period.
        T_stance_body: The support motion, the target body's poses in the
            stance frame, retimed with it (n, 4, 4).
        changepoint: The removal's last frame, retimed.
        fixed: Frames whose posture is a constraint (critical points, ends).
        offset_map: Offsets -> joint offsets per frame (n, 28, 16).
        ik_error: Worst tracking error, target body position [m].
        ik_rotation_error: Worst tracking error, orientation [rad].
        feet: Puts the feet back flat on the floor, where a frame has them.
        step: Where the nominal's feet stand, moved from the rest posture's
            (n, 2) [m, stance frame x, y]: 0 while the person leans, the
            step where balance needs one.
        balance: The person's centre of mass and support polygon.
        nominal_balance: The balance of ``q_nominal``, frame by frame.
    """

    q_human0: np.ndarray
    q_nominal: np.ndarray
    T_stance_body: np.ndarray
    changepoint: int
    fixed: tuple[int, ...]
    offset_map: np.ndarray
    ik_error: float
    ik_rotation_error: float
    feet: PlantedFeet
    step: np.ndarray
    balance: BodyBalance
    nominal_balance: BalanceCheck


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


def _check_removal(processed: ProcessedSegment) -> int:
    """The segment's changepoint, if it has a removal phase a person can move out of.

    Raises:
        DoffsimError: Without a changepoint, or with a removal under three frames.
    """
    if processed.changepoint_source == "none":
        raise DoffsimError(
            f"{processed.task}: the item's state never changes in the demonstrated segment (no "
            "removal/placement changepoint), so the removal phase the person would move "
            "out of is undefined (the support motion would include the carry to the bin)")
    cp = int(processed.changepoint)
    if cp < 2:
        raise DoffsimError(
            f"{processed.task}: the removal phase has {cp + 1} frame(s); a support motion "
            "needs three")
    return cp


def hold_targets(processed: ProcessedSegment, hold: RobotHold) -> dict[str, np.ndarray]:
    """Arm -> its tool target (1, 4, 4) at the item, in the demonstration's stance frame.

    The item as worn, or as the person's set-up step presents it (``processed.setup``).
    """
    T_world_part = hold.T_world_part_home
    if processed.setup is not None:
        T_world_part = processed.setup.present(T_world_part, processed.T_world_body_rest)
    T_stance_part0 = geometry.inverse(stance_to_world(processed.demo_stance)) @ T_world_part
    T_part_tool = part_to_tool(hold)
    return {arm: (T_stance_part0 @ T_part_tool[arm])[None] for arm in hold.arms}


def person_motion(processed: ProcessedSegment, hold: RobotHold, cp: int) -> PersonMotion:
    """The person's nominal motion out of the item (eq. 5.9 by whole-body IK), retimed.

    The support motion in the stance frame is the body where it would be if
    the part stayed where it is worn at the start (or where the person's
    set-up step presented it: the demonstrated relative motion started from
    there, ``doffsim.pipelines.common.start_from``); it does not depend on
    the stance. The IK keeps the person's centre of mass over the feet (a
    step where a lean would not); the smoothed and retimed nominal has its
    feet put back flat where the steps put them.

    Raises:
        UnbalancedMotionError: If the nominal is not balanced
            (``doffsim.metrics.balance``).
    """
    dt = processed.frame_period
    body_ik = BodyIK(processed.subject.anthropometry, processed.body, processed.q_rest)
    q_human0 = body_ik.q0
    T_body_part = hold.T_body_part[: cp + 1]
    if processed.setup is not None:  # out of the part from where the person presented it
        T_world_body = processed.T_world_body_rest
        T_presented = processed.setup.present(hold.T_world_part_home, T_world_body)
        T_body_part = start_from(T_body_part, geometry.inverse(T_world_body) @ T_presented)
    T_stance_body0 = body_ik.body_pose(q_human0, processed.body)
    T_stance_body = T_stance_body0 @ T_body_part[0] @ geometry.inverse(T_body_part)
    body_ik.configuration.update(q_human0)
    q_track, err_p, err_r = body_ik.track(T_stance_body)
    width = max(round(SMOOTHING / dt), 1)
    step = _smoothed(body_ik.planted.step(q_track), width)  # where the feet stand [m]
    q_track = _smoothed(q_track, width)
    # Smoothing joint values bends the legs off the feet: put them back.
    lower, upper = body_ik.model.jnt_range.T
    q_track = np.clip(body_ik.planted(q_track, step), lower, upper)
    # Slow down where the person would move a joint faster than a person does
    # or step faster than STEP_SPEED, the feet planted again between the
    # frames (which moves the pelvis a little: slowed again until it keeps
    # to the speeds too).
    q_nominal, slow = q_track, np.arange(q_track.shape[0], dtype=float)
    speeds = np.concatenate([PERSON_JOINT_SPEEDS, [STEP_SPEED, STEP_SPEED]])
    for _ in range(RETIME_PASSES):
        again = joint_retime_indices(np.hstack([q_nominal, step]), dt, speeds)
        if again.size == q_nominal.shape[0] and np.allclose(again, np.arange(again.size)):
            break
        step = interpolate_rows(step, again)
        q_nominal = np.clip(body_ik.planted(interpolate_rows(q_nominal, again), step),
                            lower, upper)
        slow = np.interp(again, np.arange(slow.size), slow)
    balance = body_ik.balance.check(q_nominal)
    if not balance.balanced:
        raise UnbalancedMotionError(
            f"{processed.task}: the person's nominal motion out of the item would not keep "
            f"them standing: {balance.reason()}")
    T_stance_body = geometry.interpolate_transforms(T_stance_body, slow)
    n = q_nominal.shape[0]
    critical = [int(np.argmin(np.abs(slow - i))) for i in processed.critical_points.removal]
    return PersonMotion(
        q_human0=q_human0, q_nominal=q_nominal, T_stance_body=T_stance_body,
        changepoint=int(np.argmin(np.abs(slow - cp))),
        fixed=tuple(sorted({0, n - 1, *(c for c in critical if 0 < c < n - 1)})),
        offset_map=body_ik.offset_map(q_nominal), ik_error=err_p, ik_rotation_error=err_r,
        feet=body_ik.planted, step=step, balance=body_ik.balance, nominal_balance=balance)


def choose_stance(processed: ProcessedSegment, targets: Mapping[str, np.ndarray],
                  motion: PersonMotion, stance: Stance | None, grid: StanceGrid | None,
                  reach_map: ReachabilityMap | None, context: RunContext) -> tuple[
                      RobotPlan, tuple[RobotPlan, ...], StanceSearchResult | None]:
    """The robot's hold, approach and carry at the best stance that keeps them clear.

    The robot must reach the grasp (a one-waypoint search), and its approach
    and carry must keep clear of the person and of itself: the feasible
    stances are tried best first until one is clear, else the least
    intruding (its carry included) is taken.

    Returns:
        The chosen robot plan, every plan tried (in order) and the search
        (None for a given stance).

    Raises:
        DoffsimError: If no stance of the grid lets the robot reach the grasp.
    """
    search = None
    if stance is None:
        search = search_hold_stances(processed, targets, grid, reach_map, context,
                                     closest_fits=False)
        if search.chosen is None:
            raise DoffsimError(
                f"{processed.task}: no stance of the {len(search.grid)}-stance grid lets the "
                "robot reach the worn item's grasp sites")
        candidates = [(search.grid.stance(i), {arm: np.array(t.q[0]) for arm, t in
                                               search.trajectories[i].items()})
                      for i in stance_order(search, processed.demo_stance)[:MAX_STANCE_TRIES]]
    else:
        candidates = [(Stance.parse(stance), {})]
    planner = RobotPlanner(processed, motion.q_human0, motion.q_nominal[-1], context)
    tried = []
    for candidate, q_init in candidates:
        tried.append(planner.plan(candidate, q_init))
        if tried[-1].intrusion == 0.0:
            break
    robot = least_intruding(tried, planner.with_carry)
    return robot, tuple(tried), search


def build_support(
    processed: ProcessedSegment,
    stance: Stance | None = None,
    grid: StanceGrid | None = None,
    reach_map: ReachabilityMap | None = None,
    *,
    context: RunContext | None = None,
) -> SupportSetup:
    """Builds the support problem of one processed segment (steps in the module docstring).

    Args:
        processed: The segment whose removal the person moves out of.
        stance: Where the person stands, instead of a search (the robot's
            hold, approach and carry there are still planned and checked).
        grid: The stances tried for the grasp, best first (default
            :func:`doffsim.pipelines.common.planning_grid`).
        reach_map: The map that prunes the grasp's stances (default: the run's).
        context: The run's scenes, IK, maps and cost field (default a fresh one).

    Raises:
        DoffsimError: If the segment has no robot hold, no removal/placement
            changepoint or a removal phase under three frames, or no stance
            lets the robot reach the grasp.
        UnbalancedMotionError: If the person's nominal motion is not balanced.
    """
    context = context_or_new(context)
    hold = require_hold(processed, "support")
    cp = _check_removal(processed)
    targets = hold_targets(processed, hold)
    motion = person_motion(processed, hold, cp)
    robot, tried, search = choose_stance(processed, targets, motion, stance, grid, reach_map,
                                         context)
    T_world_stance = stance_to_world(robot.stance)
    # The planner's model: the robot and the part frozen where the robot holds it.
    planning = build_planning_model(
        processed.subject.anthropometry, robot.stance, processed.task, hold.tools, hold.sites,
        {a: robot.q_robot_hold[robot_columns(a)] for a in hold.arms}, motion.q_human0,
        moving="human", context=context, setup=processed.setup)
    n = motion.q_nominal.shape[0]
    return SupportSetup(
        task=processed.task, subject=processed.subject, stance=robot.stance, tools=hold.tools,
        arms=hold.arms, sites=hold.sites, part=hold.part, body=processed.body,
        joint_names=processed.joint_names, times=frozen64(np.arange(n) * processed.frame_period),
        changepoint=motion.changepoint, fixed=motion.fixed,
        q_human0=frozen64(motion.q_human0), q_nominal=frozen64(motion.q_nominal),
        q_robot_hold=frozen64(robot.q_robot_hold), q_approach=frozen64(robot.approach),
        q_placement=frozen64(robot.placement), T_world_part=frozen64(robot.T_world_part),
        T_world_body_target=frozen64(T_world_stance @ motion.T_stance_body),
        offset_map=frozen64(motion.offset_map),
        item_points=(frozen64(robot.item_points[0]), frozen64(robot.item_points[1])),
        planning=planning, feet=motion.feet, feet_step=frozen64(motion.step),
        balance=motion.balance,
        nominal_balance=motion.nominal_balance,
        feasible=robot.hold_error < IK_TOLERANCE and robot.carry_error < CARRY_TOLERANCE
        and robot.intrusion == 0.0 and (search is None or bool(search.feasible)),
        ik_error=motion.ik_error, ik_rotation_error=motion.ik_rotation_error,
        path_intrusion=robot.intrusion, stances_tried=tuple(r.stance for r in tried),
        stance_search=search, opened_ties=processed.opened_ties,
    )


def solve_support(setup: SupportSetup, seed: int = 0, population: int = 48,
                  iterations: int = 15, knots: int = 6, nthread: int | None = None,
                  time_budget: float | None = None, *,
                  context: RunContext | None = None) -> SupportSolution:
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
        context: The run's REBA cost field (default a fresh one).
    """
    require("setup", setup, SupportSetup, "SupportSetup (from build_support)")
    context = context_or_new(context)
    n = setup.q_nominal.shape[0]
    dim = len(OFFSET_NAMES)
    # A short motion has room for fewer knots (they sit between the anchors).
    knots = max(1, min(knots, n - len(setup.fixed)))
    spline = OffsetSpline(n, knots, dim, fixed=setup.fixed)
    with RolloutEvaluator(setup.planning.model, nthread) as evaluator:
        cost = SupportCost(setup, evaluator, context.reba_cost_field())
        problem = build_problem(np.zeros((n, dim)), spline, cost, weights=dict(WEIGHTS),
                                lower=-OFFSET_BOUNDS, upper=OFFSET_BOUNDS,
                                std=STD_FRACTION * OFFSET_BOUNDS)
        nominal = problem.cost(np.zeros((1, n, dim))).total[0]
        result = solve_cem(problem, population=population, iterations=iterations, seed=seed,
                           time_budget=time_budget)
        # The best offsets, scaled back toward the nominal until balanced.
        for blend in BALANCE_BLEND:
            q_human = cost.joints(blend * result.trajectory[None])[0]
            balance = setup.balance.check(q_human)
            if balance.balanced:
                break
        terms, total = dict(result.terms), result.cost
        if blend != 1.0:
            scored = problem.cost(blend * result.trajectory[None])
            terms = {name: float(value[0]) for name, value in scored.terms.items()}
            total = float(scored.total[0])
    costs = dict(terms)
    costs["total"] = total
    costs["nominal_total"] = float(nominal)
    return SupportSolution(setup, frozen64(q_human), FrozenMap(costs), result, balance, blend)


def return_to_rest(q_end: np.ndarray, q_rest: np.ndarray, step_end: np.ndarray,
                   feet: PlantedFeet, dt: float) -> np.ndarray:
    """The person's way back to the rest posture after the support motion (m, 28) [rad; m].

    Minimum jerk from ``q_end`` to ``q_rest`` (excluded, included), its peak
    joint speed within the person's limits and at least :data:`MIN_RETURN`
    long; the feet planted on the way, stepping back from ``step_end``
    (2,) [m] to where they stood.
    """
    delta = q_rest - q_end
    duration = max(1.875 * float((np.abs(delta) / PERSON_JOINT_SPEEDS).max()), MIN_RETURN)
    m = max(int(np.ceil(duration / dt)), 2)
    tau = np.arange(1, m + 1) / m
    s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    return feet(q_end + s[:, None] * delta, (1.0 - s)[:, None] * np.asarray(step_end))


def support_plan(solution: SupportSolution, segment: int = 0) -> Plan:
    """The executable :class:`~doffsim.plan.Plan` of a solved support problem.

    The robot approaches from home and grasps (the person still); the person
    moves out of the item while the robot holds it; the robot carries it to
    its bin and lets go; the person returns to the rest posture (stepping
    back to where they stood, if they stepped).

    Args:
        solution: From :func:`solve_support`.
        segment: Index of the segment in the demonstration's processed segments.

    Raises:
        UnbalancedMotionError: If a frame of the person's would not keep them
            standing (``doffsim.metrics.balance``).
    """
    require("solution", solution, SupportSolution, "SupportSolution (from solve_support)")
    setup = solution.setup
    dt = float(setup.times[1] - setup.times[0])
    approach = setup.q_approach
    hold = setup.q_robot_hold
    q_person = solution.q_human
    back = return_to_rest(q_person[-1], setup.q_human0, setup.feet_step[-1], setup.feet, dt)
    m = back.shape[0]
    k, n, p = approach.shape[0], q_person.shape[0], setup.q_placement.shape[0]
    human = np.concatenate([
        np.repeat(setup.q_human0[None], k, axis=0),  # still while the robot approaches
        q_person[1:],  # out of the item
        np.repeat(q_person[-1:], p, axis=0),  # still while the robot carries it away
        back,  # back to rest
    ])
    robot = np.concatenate([
        approach,
        np.repeat(hold[None], n - 1, axis=0),
        setup.q_placement,
        np.repeat(setup.q_placement[-1:], m, axis=0),
    ])
    balance = setup.balance.check(human)
    if not balance.balanced:
        raise UnbalancedMotionError(
            f"{setup.task}: the planned support motion would not keep the person standing: "
            f"{balance.reason()}")
    times = np.arange(human.shape[0]) * dt
    t_grasp = (k - 1) * dt
    t_release = (k - 1 + n - 1 + p) * dt
    events = [GraspEvent(t_grasp, f"robot/{arm}", setup.sites[arm], setup.part, "grasp")
              for arm in setup.arms]
    events += [GraspEvent(t_release, f"robot/{arm}", setup.sites[arm], setup.part, "release")
               for arm in setup.arms]
    return Plan(
        task=setup.task, variant="support", subject=setup.subject, stance=setup.stance,
        tools=setup.tools, segment=segment, times=times, human_qpos=human, robot_qpos=robot,
        events=tuple(events), costs=solution.costs, feasible=setup.feasible,
        history=np.array([r.best_cost for r in solution.result.history]),
        opened_ties=setup.opened_ties,
    )
