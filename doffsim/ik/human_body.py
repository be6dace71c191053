"""Whole-body IK of the person: one body follows a path, the feet stay where they stand.

The support pipeline's person moves out of an item the robot holds still:
the target body (the head, say) follows the support motion (eq. 5.9) while
the pelvis moves and the trunk, neck and legs bend, the feet fixed
(:class:`BodyIK`, mink on the subject's human-only model, whose world frame
is the stance frame). Its optimiser offsets a few joints
(:data:`OFFSET_NAMES`); :meth:`BodyIK.offset_map` maps them to every joint
so that the feet keep their poses. :data:`PERSON_JOINT_SPEEDS` are the
speeds a person's joints keep.
"""

from __future__ import annotations

import mink
import mujoco
import numpy as np

from doffsim.errors import DoffsimError
from doffsim.human import names
from doffsim.human.anthropometry import Anthropometry
from doffsim.human.model import build_human
from doffsim.ik.human import ARM_SPEED, SPINE_SPEED
from doffsim.ik.limits import JointBoxLimit
from doffsim.ik.qp import PostureTask, solve_ik_velocity

#: Root slide speed limit of the person [m/s] (a doffsim choice: a slow squat).
ROOT_SPEED = 0.3
#: The person's joint speed limits [rad/s; m/s for the root slides], in
#: ``doffsim.human.names.JOINTS`` order: ``doffsim.ik.human``'s ARM_SPEED for the
#: arms, SPINE_SPEED for the trunk, the neck, the legs and the root yaw.
PERSON_JOINT_SPEEDS = np.array([
    ARM_SPEED if joint in names.arm_joints("left") + names.arm_joints("right")
    else ROOT_SPEED if joint in ("root_x", "root_y", "root_z")
    else SPINE_SPEED
    for joint in names.JOINTS
])
#: Leg joints the optimiser offsets, on both legs alike; the pelvis and the
#: ankles follow so that the feet stay where they stand.
LEG_OFFSETS = ("hip_flexion", "knee_flexion")
#: Joints the optimiser offsets directly: trunk, neck and the arms down to
#: the elbows (the wrists and the hands hold their posture).
OFFSET_JOINTS = (
    *names.SPINE_JOINTS,
    *(f"{side}_{kind}" for side in names.SIDES
      for kind in ("shoulder_flexion", "shoulder_abduction", "shoulder_rotation",
                   "elbow_flexion")),
)
#: Names of the offset dimensions [rad]: :data:`LEG_OFFSETS`, then :data:`OFFSET_JOINTS`.
OFFSET_NAMES = (*LEG_OFFSETS, *OFFSET_JOINTS)
#: Weight of the target body's rotation error against its position error
#: in the tracking cost and the IK [m per rad] (the head turns about the neck,
#: ~0.15 m below the face).
ROTATION_WEIGHT = 0.2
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
#: The feet, which the IK holds where they stand (``names.SIDES`` order).
FEET = tuple(f"{side}_foot" for side in names.SIDES)


class BodyIK:
    """Whole-body differential IK of the person: one body's pose, feet fixed (mink).

    Args:
        anthropometry: The subject.
        body: The body whose pose is tracked (unprefixed, e.g. ``"head"``).
        q0: The start posture, ``names.JOINTS`` order (28,) [rad; m].
    """

    def __init__(self, anthropometry: Anthropometry, body: str, q0: np.ndarray) -> None:
        self.model = build_human(anthropometry)
        model = self.model
        joints = [model.joint(j).name for j in range(model.njnt)]
        if tuple(joints) != names.JOINTS:
            raise DoffsimError(f"the human model's joints {joints} are not names.JOINTS")
        #: The start posture, within the joint ranges (a settled home may sit
        #: a hair outside one).
        self.q0 = np.clip(q0, model.jnt_range[:, 0], model.jnt_range[:, 1])
        q0 = self.q0
        self.configuration = mink.Configuration(model)
        self.configuration.update(q0)
        self.body = mink.FrameTask(body, "body", position_cost=1.0,
                                   orientation_cost=ROTATION_WEIGHT, lm_damping=1.0)
        self.feet = []
        for side in names.SIDES:
            foot = mink.FrameTask(f"{side}_foot", "body", position_cost=FOOT_COST,
                                  orientation_cost=FOOT_COST, lm_damping=1.0)
            foot.set_target(self.configuration.get_transform_frame_to_world(
                f"{side}_foot", "body"))
            self.feet.append(foot)
        cost = np.empty(model.nv)
        for j, name in enumerate(names.JOINTS):
            if name in names.ROOT_JOINTS:
                cost[j] = _POSTURE_COSTS[name]
            elif name in names.SPINE_JOINTS:
                cost[j] = _POSTURE_COSTS["spine"]
            elif name in names.LEG_JOINTS:
                cost[j] = _POSTURE_COSTS["leg"]
            else:
                cost[j] = _POSTURE_COSTS["arm"]
        self.posture = PostureTask(model, cost=cost)
        self.posture.set_target(q0)
        self.limits = [JointBoxLimit(model, dict(zip(names.JOINTS, 2.0 * PERSON_JOINT_SPEEDS,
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
        index = {name: j for j, name in enumerate(names.JOINTS)}
        dofs = {name: int(model.joint(name).dofadr[0]) for name in names.JOINTS}
        drive = [[dofs[f"{side}_{kind}"] for side in names.SIDES] for kind in LEG_OFFSETS]
        follow = [dofs["root_x"], dofs["root_z"],
                  *(dofs[f"{side}_ankle_flexion"] for side in names.SIDES)]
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
            for side in names.SIDES:
                mujoco.mj_jacBody(model, data, jacp, jacr, model.body(f"{side}_foot").id)
                rows.append(np.vstack([jacp, jacr]))
            J = np.vstack(rows)
            J_drive = np.stack([J[:, columns].sum(axis=1) for columns in drive], axis=1)
            out[i, follow, : len(LEG_OFFSETS)] = -np.linalg.lstsq(J[:, follow], J_drive,
                                                                 rcond=None)[0]
        return out
