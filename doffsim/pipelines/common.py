"""What the transfer and support pipelines share: the hold, the tolerances, the drop, the grid.

Both pipelines take a :class:`~doffsim.process.ProcessedSegment` and its
robot hold (:func:`require_hold`), hold the item's part
:data:`GRASP_GAP` short of its grasp sites (:func:`part_to_tool`), search
the same stance grid (:func:`search_hold_stances`, :func:`planning_grid`),
solve IK along paths with the same tolerance (:func:`ik_path`,
:func:`pair_path`), keep Baxter's joint speeds (:data:`JOINT_SPEED_LIMITS`)
and let go over the robot's bin (:func:`drop_pose`).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from doffsim import geometry
from doffsim.context import RunContext
from doffsim.errors import DoffsimError, InvalidValueError
from doffsim.ik.arm import JOINT_SPEEDS, ArmIK
from doffsim.ik.reachability import ReachabilityMap
from doffsim.ik.stance_grid import StanceGrid
from doffsim.ik.stance_search import StanceSearchResult, search_stances
from doffsim.process.hold import RobotHold
from doffsim.process.processed import ProcessedSegment
from doffsim.robot import names as robot_names
from doffsim.scene.build import ROBOT_BIN_CENTRE

#: The tool stops this short of the grasp site along the approach axis [m],
#: so that the grasp does not press the item into the person.
GRASP_GAP = 0.005
#: A waypoint counts as reached within this tool position error [m].
IK_TOLERANCE = 2e-3
#: Baxter's joint speed limits [rad/s] per arm joint, s0 ... w2 (doffsim.ik.arm.JOINT_SPEEDS).
JOINT_SPEED_LIMITS = np.array([JOINT_SPEEDS[j] for j in robot_names.arm_joints("left")])
#: A path retimed to Baxter's joint speeds moves its fastest joint at its
#: limit to rounding (a ratio of 1 + 6e-14 seen); this much over still counts as within.
SPEED_SLACK = 1e-9
#: Where the tool lets go over the robot's bin: 0.3 m above its rim [m, world].
BIN_DROP = (ROBOT_BIN_CENTRE[0], ROBOT_BIN_CENTRE[1], 0.85)
#: The planner's stance grid (coarser than ``doffsim.ik.stance_grid.default_grid``,
#: whose 1183 cells take minutes of exact IK): x [m], y [m], θ [rad].
PLANNING_XS = np.round(np.arange(0.6, 1.2 + 1e-9, 0.1), 6)
PLANNING_YS = np.round(np.arange(-0.3, 0.3 + 1e-9, 0.15), 6)
PLANNING_THETAS = np.pi + np.radians([-20.0, 0.0, 20.0])


def require_hold(processed: ProcessedSegment, variant: str) -> RobotHold:
    """The segment's robot hold.

    Raises:
        InvalidValueError: If ``processed`` is not a ProcessedSegment.
        DoffsimError: If the segment has none (the demonstration does not
            record the part the robot holds).
    """
    if not isinstance(processed, ProcessedSegment):
        raise InvalidValueError(
            f"the {variant} pipeline takes a ProcessedSegment "
            f"(doffsim.process_demonstration(demo)[k]); got {type(processed).__name__}")
    if processed.hold is None:
        raise DoffsimError(
            f"{processed.task}: no {variant} plan: the demonstration does not record the part "
            "the robot holds (doffsim.scene.tasks.ROBOT_GRASP_SITES), so its motion is unknown")
    return processed.hold


def part_to_tool(hold: RobotHold) -> dict[str, np.ndarray]:
    """Arm -> its tool frame in the held part's frame (4, 4): on the site, :data:`GRASP_GAP` back.

    The tool's z axis is the site's (into the part), so the gap is along it.
    """
    gap = np.eye(4)
    gap[2, 3] = -GRASP_GAP
    return {arm: hold.T_part_site[arm] @ gap for arm in hold.arms}


def robot_columns(arm: str) -> slice:
    """One arm's columns in a both-arm joint row (left then right, 7 each)."""
    start = 0 if arm == "left" else 7
    return slice(start, start + 7)


def joint_speed_ratio(q: np.ndarray, dt: float) -> float:
    """Largest joint speed of a path (n, 7k), frames ``dt`` [s] apart, over its limit."""
    limits = np.tile(JOINT_SPEED_LIMITS, q.shape[1] // 7)
    return float((np.abs(np.diff(q, axis=0)) / dt / limits).max())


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


def planning_grid(subject=None) -> StanceGrid:
    """The planner's stance grid: PLANNING_XS × PLANNING_YS × PLANNING_THETAS.

    Args:
        subject: Whose feet the pedestal check uses (default the largest).
    """
    return StanceGrid(PLANNING_XS, PLANNING_YS, PLANNING_THETAS, subject)


def search_hold_stances(processed: ProcessedSegment, targets: Mapping[str, np.ndarray],
                        grid: StanceGrid | None, reach_map: ReachabilityMap | None,
                        context: RunContext, closest_fits: bool = True) -> StanceSearchResult:
    """The stance search (eq. 5.10) for the hold's tool targets in the demonstration's stance frame.

    Args:
        processed: The segment (its subject, stance and hold).
        targets: Arm -> tool targets (n, 4, 4) in the demonstration's stance frame.
        grid: The stances searched (default :func:`planning_grid` for the subject).
        reach_map: The reachability map (default the run's).
        context: The run's IK and maps.
        closest_fits: Look for closest fits where no stance is feasible.
    """
    tools = processed.hold.tools
    grid = grid if grid is not None else planning_grid(processed.subject.anthropometry)
    if reach_map is None:
        reach_map = context.reachability_map(tools, arms=tuple(targets))
    return search_stances(targets, grid, tools, reach_map, ik=context.arm_ik(tools),
                          reference=processed.demo_stance, closest_fits=closest_fits)


def ik_path(ik: ArmIK, arm: str, targets: np.ndarray,
            q0: np.ndarray | None) -> tuple[np.ndarray, float]:
    """One arm's IK along tool targets (n, 4, 4), warm-started from the last solution.

    The first target gets 400 iterations (from ``q0``, or home), each next 60.

    Returns:
        The joints (n, 7) [rad] and the worst position error [m].
    """
    q, worst, out = q0, 0.0, []
    for k, T in enumerate(targets):
        result = ik.solve(arm, T, q_init=q, max_iterations=400 if k == 0 else 60)
        q = result.q
        worst = max(worst, result.position_error)
        out.append(q)
    return np.array(out), worst


def pair_path(ik: ArmIK, arms: tuple[str, ...], lead_targets: np.ndarray,
              T_lead_other: np.ndarray, q0: Mapping[str, np.ndarray]) -> tuple[
                  dict[str, np.ndarray], float]:
    """Two-arm IK along the lead tool's targets with the other tool held rigidly to it.

    The lead is ``arms[-1]``; the first target gets 300 iterations, each next 60.

    Returns:
        Arm -> (n, 7) joints [rad], and the worst lead position error [m].
    """
    lead = arms[-1]
    q, worst, out = dict(q0), 0.0, {a: [] for a in arms}
    for k, T in enumerate(lead_targets):
        q, err, _ = ik.solve_pair(lead, T, T_lead_other, q, max_iterations=300 if k == 0 else 60)
        worst = max(worst, err)
        for a in arms:
            out[a].append(q[a])
    return {a: np.array(v) for a, v in out.items()}, worst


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
