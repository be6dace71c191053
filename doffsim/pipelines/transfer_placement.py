"""The transfer's placement leg: from the removal's end to the robot's bin, clear of the person.

After the removal/placement changepoint (eq. 6.1) the robot carries the
item to its bin (:data:`doffsim.pipelines.common.BIN_DROP`). One arm (the
eyewear's suction cup) follows the SE(3) geodesic to above the bin; two
arms (a garment) first back away from the person, then translate rigidly
(two-arm closure) to a drop both reach (:func:`pair_drop`). Either way the
part the tools hold keeps clear of the person
(:mod:`doffsim.pipelines.departure`).
"""

from __future__ import annotations

import math

import numpy as np

from doffsim import geometry
from doffsim.ik.arm import ArmIK
from doffsim.pipelines.approach import joint_move
from doffsim.pipelines.common import BIN_DROP, IK_TOLERANCE, drop_pose, ik_path, pair_path
from doffsim.pipelines.departure import ITEM_CLEARANCE, clear_leg
from doffsim.pipelines.retime import geodesic_leg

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


def placement_path(ik: ArmIK, arms: tuple[str, ...], q_end: dict[str, np.ndarray],
                   dt: float, clearance, forward: np.ndarray) -> tuple[
                       dict[str, np.ndarray], float]:
    """Joint paths of the placement leg from the removal's end, and their worst IK error [m].

    One arm: the tool along the SE(3) geodesic to :func:`drop_pose` (above
    the bin, pointing down). Two arms (a garment at the chest): the tools
    first back away from the person along the lead tool's approach axis (up
    to :data:`RETREAT`), then the pair translates rigidly (closure) to the
    drop of :func:`pair_drop`. Either way, where the item would come near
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
            q_off, err = ik_path(ik, lead, straight(T_end[lead], way.via), q_end[lead])
            if err >= IK_TOLERANCE:  # the departure out of reach: straight on from the end
                way = way._replace(via=T_end[lead], away=0.0, up=0.0)
                q_off = q_off[:0]
        q_from = q_off[-1] if len(q_off) else q_end[lead]
        q, err = ik_path(ik, lead, geodesic_leg(way.via, drop_pose(way.via), dt), q_from)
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
    T_goal = pair_drop(ik, lead, T_back, T_lead_other, q_end, clearance)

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
    return pair_path(ik, arms, np.concatenate(leg), T_lead_other, q_end)


def pair_drop(ik: ArmIK, lead: str, T_back: np.ndarray, T_lead_other: np.ndarray,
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
