"""Scoring executed plans and choosing among them (thesis eq. 5.19, issue: evaluation and choice).

Every candidate plan is executed in the full scene
(:func:`doffsim.execute.execution.execute_plan`) and scored on what happened
there: the person's effort E (REBA, and RULA reported beside it), the
hands-to-face metric λ, the robot's manipulability sum MS, and
S = E_REBA + λ + 1/MS. The lowest S wins, except that a plan whose contact
forces exceed an ISO/TS 15066 limit is never chosen while a safe one exists.
An operator may pick instead (``pick="ask"``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np

from doffsim import geometry
from doffsim.errors import InvalidValueError
from doffsim.execute.execution import Execution
from doffsim.execute.safety import SafetyReport
from doffsim.metrics.effort import DEFAULT_EPS_E
from doffsim.metrics.hands_to_face import DEFAULT_EPS_D
from doffsim.metrics.scene_metrics import (
    efforts_from_trajectory,
    hands_to_face_from_trajectory,
    robot_manipulability_sum,
)
from doffsim.metrics.score import candidate_score
from doffsim.plan.plan import Plan

PICKS = ("best", "ask")


def score_execution(execution: Execution, eps_d: float = DEFAULT_EPS_D,
                    eps_e: float = DEFAULT_EPS_E) -> dict[str, float]:
    """E_REBA, E_RULA [score·s], λ [m·frame], MS, S and the duration [s] of an executed plan.

    λ and E are the person's, over the plan's frames; MS sums the manipulability
    of the arms the plan uses over the same frames (eq. 6.14).
    """
    model, handle = execution.model, execution.handle
    times = execution.times[: execution.plan_frames]
    qpos = execution.plan_qpos
    efforts = efforts_from_trajectory(model, handle, times, qpos, eps_e=eps_e)
    e_reba, e_rula = efforts["reba"], efforts["rula"]
    lam = hands_to_face_from_trajectory(model, handle, times, qpos, eps_d=eps_d)
    arms = execution.plan.arms or ("right",)
    ms = robot_manipulability_sum(model, handle, qpos, arms=arms)
    scores = {
        "E_reba": e_reba,
        "E_rula": e_rula,
        "lambda": lam,
        "MS": ms,
        "duration": float(times[-1] - times[0]),
    }
    score = candidate_score(e_reba, lam, ms)
    if np.isfinite(score):  # a robot singular all along has no S (Plan.score reads inf)
        scores["S"] = score
    return scores


def safety_summary(report: SafetyReport) -> dict[str, float]:
    """A safety report flattened into named numbers (see :attr:`Plan.safety`)."""
    out = {f"min_clearance:{r}": v for r, v in report.min_clearance.items()}
    out.update({f"peak_force:{r}": v for r, v in report.peak_force.items()})
    out["max_tool_speed_near_head"] = report.max_tool_speed_near_head
    out["safe"] = 1.0 if report.safe else 0.0
    return out


def execution_checks(execution: Execution) -> dict[str, float]:
    """What the executed plan achieved: item off, penetration, closure, failures."""
    checks = {
        "off_body": 1.0 if execution.off_body else 0.0,
        "robot_penetration": execution.robot_penetration,
        "grasp_failures": float(len(execution.grasp_failures)),
        "mujoco_warnings": float(sum(execution.warnings.values())),
        "ties_released": float(len(execution.released_ties)),
    }
    plan = execution.plan
    if len(plan.arms) == 2:
        position, rotation = executed_closure(execution)
        checks["closure_position"] = position
        checks["closure_rotation"] = rotation
    return checks


def executed_closure(execution: Execution) -> tuple[float, float]:
    """Largest change of the two tools' relative pose while both hold the item [m, rad]."""
    plan, model, handle = execution.plan, execution.model, execution.handle
    held = both_holding_frames(plan)
    if held is None:
        return 0.0, 0.0
    start, end = held
    import mujoco

    data = mujoco.MjData(model)
    poses = []
    for q in execution.qpos[start : end + 1]:
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        T = [geometry.from_pos_mat(data.site_xpos[s], data.site_xmat[s])
             for s in (handle.arms[arm].tool_site for arm in plan.arms)]
        poses.append(geometry.inverse(T[0]) @ T[1])
    rel = np.array(poses)
    delta = geometry.inverse(rel[:1]) @ rel
    position = float(np.linalg.norm(delta[:, :3, 3], axis=-1).max())
    rotation = float(np.linalg.norm(geometry.rotation_log(delta[:, :3, :3]), axis=-1).max())
    return position, rotation


def both_holding_frames(plan: Plan) -> tuple[int, int] | None:
    """Plan frames ``(start, end)`` from the last robot grasp to the first release, or None."""
    grasps = [e.time for e in plan.events if e.grasper.startswith("robot/") and e.action == "grasp"]
    releases = [e.time for e in plan.events
                if e.grasper.startswith("robot/") and e.action == "release"]
    if len(grasps) < 2:
        return None
    t0 = max(grasps)
    t1 = min(releases) if releases else plan.times[-1]
    start = int(np.searchsorted(plan.times, t0 - 1e-9)) + 1
    end = int(np.searchsorted(plan.times, t1 - 1e-9)) - 1
    return (start, end) if end > start else None


def evaluated(plan: Plan, execution: Execution, eps_d: float = DEFAULT_EPS_D,
              eps_e: float = DEFAULT_EPS_E) -> Plan:
    """The plan with its scores (margins ε_d [m], ε_e), safety report and checks."""
    return dataclasses.replace(
        plan,
        scores=score_execution(execution, eps_d, eps_e),
        safety=safety_summary(execution.safety),
        checks=execution_checks(execution),
    )


def choose_plan(
    plans: Sequence[Plan],
    pick: str = "best",
    ask: Callable[[str], str] = input,
    show: Callable[[str], None] = print,
) -> int:
    """Index of the chosen plan.

    ``"best"``: the lowest S among the feasible, safe plans that took the
    item off (then among the safe ones that took it off, then among the safe
    ones, then among all). ``"ask"``: lists every candidate with its scores
    and asks the operator for an index. A plan that failed its pipeline's
    checks (``Plan.feasible``: a closest-fit stance, the robot's links into
    each other, ...) loses to one that passed them even where it scores
    better in simulation: it is not a path to run on the robot.

    Raises:
        InvalidValueError: For no plans, an unknown pick, or an invalid answer.
    """
    if not plans:
        raise InvalidValueError("there are no candidate plans to choose from")
    if pick not in PICKS:
        raise InvalidValueError(f"pick must be one of {', '.join(PICKS)}; got {pick!r}")
    if pick == "ask":
        show(candidate_table(plans))
        answer = ask(f"choose a plan [0-{len(plans) - 1}]: ").strip()
        if not answer.isdigit() or int(answer) >= len(plans):
            raise InvalidValueError(
                f"the answer must be a plan index 0-{len(plans) - 1}; got {answer!r}")
        return int(answer)
    def took_off(p: Plan) -> bool:
        return p.safe and p.checks.get("off_body", 0.0) > 0.5

    for keep in (lambda p: p.feasible and took_off(p), took_off, lambda p: p.safe,
                 lambda p: True):
        pool = [i for i, p in enumerate(plans) if keep(p)]
        if pool:
            return min(pool, key=lambda i: (plans[i].score, i))
    raise AssertionError("unreachable")


def candidate_table(plans: Sequence[Plan]) -> str:
    """A terminal table of candidate plans and their scores."""
    head = (f"{'#':>2}  {'variant':9} {'S':>9} {'E_reba':>8} {'E_rula':>8} {'lambda':>8} "
            f"{'MS':>8} {'dur[s]':>7} {'off':>4} {'safe':>5} {'feasible':>8}")
    rows = [head, "-" * len(head)]
    for i, p in enumerate(plans):
        s = p.scores
        rows.append(
            f"{i:>2}  {p.variant:9} {s.get('S', np.inf):9.3f} {s.get('E_reba', np.nan):8.3f} "
            f"{s.get('E_rula', np.nan):8.3f} {s.get('lambda', np.nan):8.3f} "
            f"{s.get('MS', np.nan):8.3f} {p.duration:7.2f} "
            f"{'yes' if p.checks.get('off_body', 0) > 0.5 else 'no':>4} "
            f"{'yes' if p.safe else 'NO':>5} {'yes' if p.feasible else 'no':>8}")
    return "\n".join(rows)
