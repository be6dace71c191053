"""The robot's approach to a grasp: from home, to a pre-grasp pose, straight in.

Both pipelines start with the robot at home and the PPE on the person; the
robot must reach the grasp site without sweeping through the person. The
approach moves in joint space to a pre-grasp pose :data:`STANDOFF` back
along the tool's approach axis (tool z), then straight in along that axis,
slowly, by IK — the last centimetres near the face are a straight line.
"""

from __future__ import annotations

from collections.abc import Mapping

import mujoco
import numpy as np

from doffsim import contacts
from doffsim.ik.arm import ArmIK
from doffsim.pipelines.common import JOINT_SPEED_LIMITS
from doffsim.pipelines.retime import interpolate_rows, joint_retime_indices
from doffsim.robot import names as robot_names
from doffsim.scene.handle import descends

#: Along its approach and carry the robot keeps this clearance from the
#: person [m], checked every PATH_CHECK_EVERY-th frame, and SELF_GAP [m]
#: between its own links; its tools, which hold the item at the face, keep
#: TOOL_PERSON_GAP [m] from the person and stay TOOL_ITEM_GAP [m] off the
#: item until they grasp it.
PATH_CLEARANCE = 0.01
PATH_CHECK_EVERY = 5
SELF_GAP = 0.001
TOOL_PERSON_GAP = 0.005
TOOL_ITEM_GAP = 0.001
#: Within this distance of the grasp pose [m] (the end of the straight-in
#: approach, the dwell, the start of the carry) the tools may come as close
#: as touching the person, not into them: an item lying on the body (an
#: apron at the waist) is grasped with a finger between it and the body,
#: 2-3 mm from the torso (a doffsim choice).
GRASP_TOUCH = 0.01
#: Pre-grasp standoff along the approach axis [m].
STANDOFF = 0.10
#: Joint speed of the move to the pre-grasp pose [rad/s] (a doffsim choice,
#: under Baxter's 1.5-4 rad/s limits; the tool speed cap below governs).
JOINT_SPEED = 0.8
#: Speed of the straight-in approach [m/s].
APPROACH_SPEED = 0.05
#: Pause before the grasp closes [s].
DWELL = 0.2
#: Shortest move to the pre-grasp pose [s].
MIN_MOVE = 1.0
#: Tool speed cap of the move to the pre-grasp pose [m/s].
MOVE_TOOL_SPEED = 0.4


def _min_jerk(tau: np.ndarray) -> np.ndarray:
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


def _cap_tool_speed(ik: ArmIK, home: Mapping[str, np.ndarray], pre: Mapping[str, np.ndarray],
                    tau: np.ndarray, dt: float) -> np.ndarray:
    """Re-times the joint-space move so that no tool exceeds :data:`MOVE_TOOL_SPEED`."""
    if not pre:
        return tau
    need = np.zeros(tau.size - 1)
    for arm in pre:
        points = np.array([ik.tool_pose(arm, home[arm] + s * (pre[arm] - home[arm]))[:3, 3]
                           for s in tau])
        need = np.maximum(need, np.linalg.norm(np.diff(points, axis=0), axis=1) / MOVE_TOOL_SPEED)
    clock = np.concatenate([[0.0], np.cumsum(np.maximum(need, dt))])
    m = int(np.ceil(clock[-1] / dt - 1e-9)) + 1
    return np.interp(np.minimum(np.arange(m) * dt, clock[-1]), clock, tau)


def grasp_touch_frames(dt: float) -> int:
    """How many last frames of :func:`approach_trajectory` are within :data:`GRASP_TOUCH`."""
    return int(np.ceil(GRASP_TOUCH / APPROACH_SPEED / dt)) + max(round(DWELL / dt), 1)


def joint_move(ik: ArmIK, start: Mapping[str, np.ndarray], end: Mapping[str, np.ndarray],
               dt: float) -> dict[str, np.ndarray]:
    """A minimum-jerk joint-space move (start excluded), tool speeds capped.

    Its duration: Baxter moving at :data:`JOINT_SPEED` at most, no tool
    faster than :data:`MOVE_TOOL_SPEED`, and at least :data:`MIN_MOVE`.

    Returns:
        Arm -> (k, 7) joints [rad], ending at ``end``.
    """
    travel = max(float(np.abs(end[a] - start[a]).max()) for a in end)
    n = max(int(np.ceil(max(travel / JOINT_SPEED, MIN_MOVE) / dt)), 2)
    tau = _cap_tool_speed(ik, start, end, _min_jerk(np.linspace(0.0, 1.0, n)), dt)
    return {a: start[a] + tau[1:, None] * (end[a] - start[a]) for a in end}


def approach_trajectory(
    ik: ArmIK, q_grasp: Mapping[str, np.ndarray], dt: float
) -> np.ndarray:
    """Both arms from home to their grasp configurations, (k, 14) [rad] at ``dt`` [s].

    Arms not in ``q_grasp`` stay at home. The last row is the grasp
    configuration; the grasp closes there (after :data:`DWELL`).

    Args:
        ik: The robot's IK (its tools as in the scene).
        q_grasp: Arm -> joints at the grasp (7,) [rad].
        dt: Frame period [s].
    """
    home = {arm: ik.home[[ik.model.joint(j).qposadr[0] for j in robot_names.arm_joints(arm)]]
            for arm in robot_names.ARMS}
    pre, straight = {}, {}
    for arm, q in q_grasp.items():
        T_grasp = ik.tool_pose(arm, q)
        n_in = max(int(np.ceil(STANDOFF / APPROACH_SPEED / dt)), 2)
        back = np.linspace(0.0, STANDOFF, n_in + 1)  # from the grasp backwards
        path, q_prev = [np.asarray(q, float)], np.asarray(q, float)
        for d in back[1:]:
            T = T_grasp.copy()
            T[:3, 3] -= d * T_grasp[:3, 2]
            q_prev = ik.solve(arm, T, q_init=q_prev, max_iterations=60).q
            path.append(q_prev)
        # Slowed where the IK steps a joint faster than Baxter can (a jump
        # between neighbouring solutions along the line).
        line = np.array(path[::-1])  # pre-grasp ... grasp
        straight[arm] = interpolate_rows(line, joint_retime_indices(line, dt, JOINT_SPEED_LIMITS))
        pre[arm] = straight[arm][0]
    travel = max([np.abs(pre[a] - home[a]).max() for a in pre] + [0.0])
    n_move = max(int(np.ceil(max(travel / JOINT_SPEED, MIN_MOVE) / dt)), 2)
    n_in = max([len(v) for v in straight.values()] + [2])
    n_dwell = max(round(DWELL / dt), 1)
    tau = _min_jerk(np.linspace(0.0, 1.0, n_move))
    tau = _cap_tool_speed(ik, home, pre, tau, dt)
    n_move = tau.size
    out = []
    for arm in robot_names.ARMS:
        if arm not in q_grasp:
            out.append(np.repeat(home[arm][None], n_move + n_in + n_dwell, axis=0))
            continue
        move = home[arm] + tau[:, None] * (pre[arm] - home[arm])
        line = straight[arm]
        if len(line) < n_in:  # pad so that both arms arrive together
            line = np.concatenate([np.repeat(line[:1], n_in - len(line), axis=0), line])
        out.append(np.concatenate([move, line, np.repeat(line[-1:], n_dwell, axis=0)]))
    return np.concatenate(out, axis=1)


class PathCheck:
    """How far a robot path comes inside its clearances [m] (0: clear).

    Kinematics and MuJoCo's own collision pairs in the full scene (every
    :data:`PATH_CHECK_EVERY`-th frame, robot geoms given a margin of
    :data:`PATH_CLEARANCE`). Along the approach (the person in the neutral
    posture, the item worn) the robot keeps :data:`PATH_CLEARANCE` from the
    person (its tools :data:`TOOL_PERSON_GAP`, and within
    :data:`GRASP_TOUCH` of the grasp only out of the person) and from the
    item (its tools stay :data:`TOOL_ITEM_GAP` off it before the grasp), and
    :data:`SELF_GAP` between its own links. Along the carry (the person in the last posture
    of their motion; the item, held, is left out) the same clearances from
    the person and between its links hold.
    """

    def __init__(self, model: mujoco.MjModel, handle, arms: tuple[str, ...]) -> None:
        self.model, self.handle = model, handle
        self.robot = (model.geom_contype & contacts.ROBOT) > 0
        self.human = (model.geom_contype & contacts.HUMAN) > 0
        self.item = (model.geom_contype & contacts.PPE) > 0
        tool_bodies = {handle.graspers[f"robot/{arm}"].body for arm in arms}
        self.tool = np.array([any(descends(model, int(model.geom_bodyid[g]), b)
                                  for b in tool_bodies) for g in range(model.ngeom)])
        self.margin = model.geom_margin.copy()
        model.geom_margin[self.robot] = PATH_CLEARANCE
        self.data = mujoco.MjData(model)
        self.data.qpos[:] = handle.home_qpos

    def close(self) -> None:
        """Gives the model its margins back."""
        self.model.geom_margin[:] = self.margin

    def __call__(self, rows: np.ndarray, q_human: np.ndarray, with_item: bool,
                 at_grasp: tuple[int, int] = (0, 0), person: bool = True) -> float:
        """Deepest intrusion into the clearances along robot joint rows (k, 14) [m].

        Args:
            rows: Both arms' joints per frame, ``doffsim.plan.ROBOT_JOINTS`` order.
            q_human: The person's posture (28,) held meanwhile.
            with_item: The item is worn and not yet grasped (tools keep off it).
            at_grasp: How many first and last rows are within
                :data:`GRASP_TOUCH` of the grasp: there the tools need no gap
                from the person, only to stay out of them.
            person: Count the clearances from the person (False: only the
                robot's own links, e.g. along a path whose closeness to the
                person the execution's safety monitor measures).
        """
        model, data, handle = self.model, self.data, self.handle
        robot, human, item, tool = self.robot, self.human, self.item, self.tool
        data.qpos[handle.human.qpos] = q_human
        worst = 0.0
        first, last = at_grasp[0], rows.shape[0] - at_grasp[1]
        for i in range(0, rows.shape[0], PATH_CHECK_EVERY):
            q = rows[i]
            tool_gap = 0.0 if i < first or i >= last else TOOL_PERSON_GAP
            for arm in robot_names.ARMS:
                data.qpos[handle.arms[arm].qpos] = q[slice(0, 7) if arm == "left" else slice(7, 14)]
            mujoco.mj_kinematics(model, data)
            mujoco.mj_collision(model, data)
            k = data.ncon
            if not k:
                continue
            g1, g2 = data.contact.geom1[:k], data.contact.geom2[:k]
            dist = data.contact.dist[:k]
            r1, r2 = robot[g1], robot[g2]
            by_tool = (r1 & tool[g1]) | (r2 & tool[g2])
            need = np.full(k, -np.inf)
            need[r1 & r2] = SELF_GAP
            if person:
                near = (r1 & human[g2]) | (r2 & human[g1])
                need[near] = np.where(by_tool[near], tool_gap, PATH_CLEARANCE)
            if with_item:
                touch = (r1 & item[g2]) | (r2 & item[g1])
                need[touch] = np.where(by_tool[touch], TOOL_ITEM_GAP, PATH_CLEARANCE)
            worst = max(worst, float(np.max(need - dist)))
        return max(worst, 0.0)


