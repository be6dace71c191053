"""Whole-body IK of the person: one body follows a path, the person standing on their feet.

The support pipeline's person moves out of an item the robot holds still:
the target body (the head, say) follows the support motion (eq. 5.9) while
the pelvis moves and the trunk, neck and legs bend (:class:`BodyIK`, mink
on the subject's human-only model, whose world frame is the stance frame).
The whole-body centre of mass stays :data:`IK_BALANCE_MARGIN` inside the
support polygon of the soles (:class:`~doffsim.ik.feet.SupportPolygonLimit`,
:mod:`doffsim.metrics.balance`): the person leans while it can, the feet
flat where they stand, and steps (both feet together, out over the edge the
centre of mass nears: :data:`STEP_TRIGGER`, :data:`STEP_COST`) where a lean
would take it further. Its optimiser offsets a few joints
(:data:`OFFSET_NAMES`); :meth:`BodyIK.offset_map` maps them to every joint
so that the feet keep their poses. :data:`PERSON_JOINT_SPEEDS` are the
speeds a person's joints keep.
"""

from __future__ import annotations

import math

import mink
import mujoco
import numpy as np

from doffsim.errors import DoffsimError
from doffsim.human import names
from doffsim.human.anthropometry import Anthropometry
from doffsim.human.model import build_human
from doffsim.ik.feet import FEET, PlantedFeet, SupportPolygonLimit
from doffsim.ik.human import ARM_SPEED, SPINE_SPEED
from doffsim.ik.limits import JointBoxLimit
from doffsim.ik.qp import PostureTask, solve_ik_velocity
from doffsim.metrics.balance import BALANCE_MARGIN, BodyBalance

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
#: Posture task costs of the IK: the root slides are free (the feet tasks
#: hold the feet, and so the root, where they stand), the yaw stays, the
#: trunk, neck and legs are free to follow the target body, the arms hold
#: their rest posture.
_POSTURE_COSTS = {"root_x": 1e-3, "root_y": 1e-3, "root_z": 1e-3, "root_yaw": 100.0,
                  "spine": 0.05, "leg": 0.01, "arm": 10.0}
#: Foot task cost of the IK: the soles' height and orientation, and the
#: feet's placement to each other.
FOOT_COST = 20.0
#: The IK keeps the centre of mass this far inside the feet's support polygon
#: [m]: the plan's :data:`~doffsim.metrics.balance.BALANCE_MARGIN` and 1 cm for
#: the smoothing, the retiming and the optimiser's offsets to spend (a
#: doffsim choice).
IK_BALANCE_MARGIN = BALANCE_MARGIN + 0.01
#: Cost of the feet's place on the floor in the IK while the person steps
#: [per m]: low against the target body's (1 per m), so that a step takes
#: 98 % of what balance keeps the lean from reaching (two feet at 0.1:
#: ``1 / (1 + 2 · 0.1²)``). The feet step (both together, their placement to
#: each other and their flat soles held at :data:`FOOT_COST`) only while
#: the centre of mass is within :data:`STEP_TRIGGER` of the IK's balance
#: margin; otherwise they stand where they are at :data:`FOOT_COST`, and
#: the person leans. A doffsim choice.
STEP_COST = 0.1
#: The person steps when the centre of mass comes this close to the IK's
#: balance margin [m] (a doffsim choice: people step as the centre of mass
#: nears the edge of the feet, not before; the band keeps the switch from
#: chattering at the margin).
STEP_TRIGGER = 0.01
#: The feet step along the floor axis (stance x, y) an edge's normal leans
#: to (|cos| above this, 45°): back over the heels, sideways over the outer
#: edge of a foot, not both at once for one edge (a doffsim choice).
STEP_ALIGNMENT = math.sqrt(0.5)


class BodyIK:
    """Whole-body differential IK of the person: one body's pose, balanced on the feet (mink).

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
            foot = mink.FrameTask(f"{side}_foot", "body",
                                  position_cost=[STEP_COST, STEP_COST, FOOT_COST],
                                  orientation_cost=FOOT_COST, lm_damping=1.0)
            self.feet.append(foot)
        #: The feet's poses at ``q0`` (the soles flat on the floor) (4, 4) [m].
        self._T_world_feet_rest = [
            self.configuration.get_transform_frame_to_world(foot, "body").as_matrix()
            for foot in FEET]
        #: The feet's placement to each other, kept as they step.
        self.stance = mink.RelativeFrameTask(FEET[0], "body", FEET[1], "body",
                                             position_cost=FOOT_COST,
                                             orientation_cost=FOOT_COST, lm_damping=1.0)
        self.stance.set_target(self.configuration.get_transform(FEET[0], "body", FEET[1],
                                                                "body"))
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
        #: The person's balance (COM and support polygon, human-only model).
        self.balance = BodyBalance(model)
        #: The support polygon of the feet where they stand at ``q0`` (k, 2) [m].
        self.polygon = self.balance.at(q0)[1]
        #: Puts the feet back flat on the floor (where they stand at ``q0``, or stepped).
        self.planted = PlantedFeet(model, q0)
        feet0 = self.balance.feet_centre(q0)
        self.limits = [JointBoxLimit(model, dict(zip(names.JOINTS, 2.0 * PERSON_JOINT_SPEEDS,
                                                     strict=True))),
                       SupportPolygonLimit(model, self.polygon, feet0, IK_BALANCE_MARGIN,
                                           step_band=STEP_TRIGGER)]

    def track(self, targets: np.ndarray) -> tuple[np.ndarray, float, float]:
        """Joint values (n, 28) following body targets (n, 4, 4) [stance frame], warm-started.

        The feet start where they stand at ``q0``; where the person steps,
        they stay where the step put them (the way back is
        :func:`doffsim.pipelines.support.return_to_rest`'s).

        Returns:
            The trajectory and the worst position [m] and rotation [rad] errors.
        """
        out, worst_p, worst_r = [], 0.0, 0.0
        tasks = [self.body, *self.feet, self.stance, self.posture]
        configuration, balance = self.configuration, self.limits[1]
        planted = [T[:2, 3] for T in self._T_world_feet_rest]
        stepping = np.zeros(2, dtype=bool)
        for foot in self.feet:  # standing where they are
            foot.set_position_cost(FOOT_COST)
        for T in targets:
            self.body.set_target(mink.SE3.from_matrix(T))
            # The feet stand where they last stepped to, flat at their rest height.
            for foot, T_rest, xy in zip(self.feet, self._T_world_feet_rest, planted,
                                        strict=True):
                T_now = T_rest.copy()
                T_now[:2, 3] = xy
                foot.set_target(mink.SE3.from_matrix(T_now))
            stepped = False
            for _ in range(IK_ITERATIONS):
                error = self.body.compute_error(configuration)
                if (np.linalg.norm(error[:3]) < IK_POSITION_TOLERANCE
                        and np.linalg.norm(error[3:]) < IK_ROTATION_TOLERANCE):
                    break
                # Step along the normals of the edges the centre of mass nears.
                near = balance.near_edges(balance.com_distances(configuration.data))
                steps = np.abs(balance.normals[near]).max(axis=0, initial=0.0) > STEP_ALIGNMENT
                stepped |= bool(steps.any())
                if not np.array_equal(steps, stepping):  # the feet's costs change
                    stepping = steps
                    cost = np.where(steps, STEP_COST, FOOT_COST)
                    for foot in self.feet:
                        foot.set_position_cost([cost[0], cost[1], FOOT_COST])
                velocity = solve_ik_velocity(configuration, tasks, IK_DT, IK_DAMPING,
                                             self.limits)
                configuration.integrate_inplace(velocity, IK_DT)
            if stepped:  # the feet land where the step took them
                planted = [configuration.get_transform_frame_to_world(
                    foot, "body").translation()[:2] for foot in FEET]
            error = self.body.compute_error(configuration)
            worst_p = max(worst_p, float(np.linalg.norm(error[:3])))
            worst_r = max(worst_r, float(np.linalg.norm(error[3:])))
            out.append(configuration.q.copy())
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
