"""The person's set-up step for the robot's grasp: which grips, and where the part is brought.

In the thesis' assisted trials the person set some items up for the robot
before it could take them (seed §7.0.2, ``BEHAVIOUR_DATA.md``): the face
shield held by its bottom lip so that the suction cup had a flat surface,
the hood's fringes placed onto the two grippers by touch. A
:class:`SetupStep` says what the person holds (:data:`doffsim.scene.tasks.SETUP_GRIPS`)
and where they bring the part the robot takes: the robot's sites
:data:`~doffsim.scene.tasks.SETUP_PRESENT` out along their outward
direction (the mean of their z axes, reversed: toward the tools), given in
the target body's frame: a free part (the face shield, the goggles) is
translated, a part on a ball joint (the hood's cape, on the head) turned
about the joint, as the item lets it move.

The planners plan the robot's segment from that presented pose
(:meth:`SetupStep.present`): the tools' approach ends there, the
transfer's removal starts there, the support holds the part there. The
execution (:mod:`doffsim.execute.handover`) has the person do it with mink
IK and real contacts once the tools wait there: reach, grip, bring the part
to them, let go when they have it. Thesis: "the face shield held by its
bottom lip so that the vacuum gripper has a flat surface", the hood's
fringes placed onto the waiting grippers by touch; the goggles are
presented to the cup likewise (the issue's choice, no thesis account).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import NamedTuple

import mujoco
import numpy as np

from doffsim import geometry
from doffsim.errors import DoffsimError
from doffsim.process.hold import RobotHold, held_part
from doffsim.scene.handle import SceneHandle
from doffsim.scene.names import HUMAN_PREFIX, PPE_PREFIX
from doffsim.scene.tasks import ROBOT_GRASP_SITES, SETUP_GRIPS, SETUP_PRESENT
from doffsim.validation import FrozenMap, frozen

_FREE, _BALL = int(mujoco.mjtJoint.mjJNT_FREE), int(mujoco.mjtJoint.mjJNT_BALL)


@dataclass(frozen=True, eq=False)
class SetupStep:
    """What the person does so that the robot can take the item (see the module docstring).

    Attributes:
        task: The item.
        grips: Hand side -> the item's site it holds (unprefixed).
        robot_sites: Robot arm -> the site its tool takes (the hold's).
        part: The part the robot takes (unprefixed).
        body: The target body the move is given in (unprefixed).
        distance: How far the robot's sites are brought toward the tools [m].
        offset_body: The sites' mean displacement, in ``body``'s frame (3,) [m].
        pivot_body: For a part hinged to the rest of the item by a ball joint
            (the hood's cape), the joint's centre in ``body``'s frame (3,)
            [m]: the part turns about it; None for a free part (translated).
        rotation_body: The part's turn about the pivot, a rotation vector in
            ``body``'s axes (3,) [rad]; zeros for a free part.
    """

    task: str
    grips: Mapping[str, str]
    robot_sites: Mapping[str, str]
    part: str
    body: str
    distance: float
    offset_body: np.ndarray
    pivot_body: np.ndarray | None = None
    rotation_body: np.ndarray = field(default_factory=lambda: frozen(np.zeros(3)))

    def move(self, T_world_body: np.ndarray) -> np.ndarray:
        """The presentation as a world-frame rigid motion (4, 4), the body at ``T_world_body``.

        ``move @ T_world_part`` is the presented part's pose.
        """
        T_body = np.asarray(T_world_body, dtype=float)
        R = T_body[:3, :3]
        M = np.eye(4)
        if self.pivot_body is None:
            M[:3, 3] = R @ self.offset_body
            return M
        M[:3, :3] = geometry.rotation_exp(R @ self.rotation_body)
        pivot = R @ self.pivot_body + T_body[:3, 3]
        M[:3, 3] = pivot - M[:3, :3] @ pivot
        return M

    def present(self, T_world_part: np.ndarray, T_world_body: np.ndarray) -> np.ndarray:
        """The part's pose once presented, from where it is worn (4, 4) [m].

        Args:
            T_world_part: The worn part's pose (4, 4).
            T_world_body: The target body's pose then (4, 4).
        """
        return self.move(T_world_body) @ np.asarray(T_world_part, dtype=float)


def present_in_data(model: mujoco.MjModel, data: mujoco.MjData, setup: SetupStep) -> np.ndarray:
    """Puts the worn part of ``data`` (kinematics current) where the set-up presents it.

    Moves the part's joint (a free part's position, the ball joint's
    rotation) and recomputes the kinematics.

    Returns:
        The world-frame move applied (4, 4).
    """
    body = model.body(HUMAN_PREFIX + setup.body).id
    M = setup.move(geometry.from_pos_mat(data.xpos[body], data.xmat[body]))
    part = model.body(PPE_PREFIX + setup.part).id
    joint = _moving_joint(model, part)
    adr = int(model.jnt_qposadr[joint])
    if int(model.jnt_type[joint]) == _FREE:
        T = M @ geometry.from_pos_mat(data.xpos[part], data.xmat[part])
        data.qpos[adr:adr + 3] = T[:3, 3]
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, T[:3, :3].ravel())
        data.qpos[adr + 3:adr + 7] = quat
    else:  # a ball: turn it by the move's rotation, in the parent's axes
        R_parent = data.xmat[int(model.body_parentid[part])].reshape(3, 3)
        turn = np.empty(4)
        mujoco.mju_mat2Quat(turn, (R_parent.T @ M[:3, :3] @ R_parent).ravel())
        q = np.empty(4)
        mujoco.mju_mulQuat(q, turn, data.qpos[adr:adr + 4].copy())
        data.qpos[adr:adr + 4] = q
    mujoco.mj_kinematics(model, data)
    return M


def _moving_joint(model: mujoco.MjModel, body: int) -> int:
    """The body's free or ball joint (the one the presentation moves), or -1."""
    first = int(model.body_jntadr[body])
    for j in range(first, first + int(model.body_jntnum[body])):
        if int(model.jnt_type[j]) in (_FREE, _BALL):
            return j
    return -1


def setup_step(task: str, hold: RobotHold | _Sites | None, model: mujoco.MjModel,
               handle: SceneHandle, body: str, T_world_body: np.ndarray) -> SetupStep | None:
    """The item's set-up step, or None for an item the robot takes as worn.

    Args:
        task: The item.
        hold: The robot's hold of the segment (None: no set-up).
        model: The item's scene at the demonstration's stance.
        handle: Its handle.
        body: The segment's target body (unprefixed).
        T_world_body: Its pose at the scene's home state (4, 4) [m].

    Raises:
        DoffsimError: If the part is neither free nor on a ball joint.
    """
    if hold is None or task not in SETUP_GRIPS:
        return None
    data = mujoco.MjData(model)
    handle.reset(model, data)
    mujoco.mj_kinematics(model, data)
    sites = handle.ppe_item.grasp_sites
    ids = [sites[s] for s in hold.sites.values()]
    inward = np.mean([data.site_xmat[s].reshape(3, 3)[:, 2] for s in ids], axis=0)
    outward = -inward / np.linalg.norm(inward)
    distance = float(SETUP_PRESENT[task])
    R = np.asarray(T_world_body)[:3, :3]
    offset = R.T @ (distance * outward)
    part = model.body(PPE_PREFIX + hold.part).id
    joint = _moving_joint(model, part)
    kind = int(model.jnt_type[joint]) if joint >= 0 else None
    step = SetupStep(task=task, grips=FrozenMap(SETUP_GRIPS[task]),
                     robot_sites=FrozenMap(hold.sites), part=hold.part, body=body,
                     distance=distance, offset_body=frozen(offset))
    if kind == _FREE:
        return step
    if kind != _BALL:
        raise DoffsimError(f"{task}: the part {hold.part!r} the robot takes is neither free nor "
                           "on a ball joint; the set-up step cannot present it")
    # Turn about the ball so that the sites' mean moves ``distance`` out, as
    # near the outward direction as a turn allows (its part across the
    # radius r from the pivot): omega along r x outward, |omega| = distance / |r|.
    pivot = data.xpos[part] + data.xmat[part].reshape(3, 3) @ model.jnt_pos[joint]
    r = data.site_xpos[ids].mean(axis=0) - pivot
    axis = np.cross(r, outward)
    omega = axis / np.linalg.norm(axis) * distance / float(np.linalg.norm(r))
    offset = R.T @ np.cross(omega, r)  # the sites' mean's move, to first order
    T_body = np.asarray(T_world_body)
    return replace(step, offset_body=frozen(offset),
                   pivot_body=frozen(R.T @ (pivot - T_body[:3, 3])),
                   rotation_body=frozen(R.T @ omega))


def plan_setup(task: str, model: mujoco.MjModel, handle: SceneHandle) -> SetupStep | None:
    """The set-up step of a plan's item, in the plan's own scene (a saved plan's replay).

    The robot's sites and part are the item's (:data:`doffsim.scene.tasks.ROBOT_GRASP_SITES`),
    the move is given in the item's anchor body (the head, the target body
    of every item with a set-up step), at the scene's home state.
    """
    if task not in SETUP_GRIPS or handle.ppe_item is None:
        return None
    sites = dict(ROBOT_GRASP_SITES[task])
    part = held_part(model, handle, sites)
    data = mujoco.MjData(model)
    handle.reset(model, data)
    mujoco.mj_kinematics(model, data)
    anchor = handle.ppe_item.anchor_body
    hold = _Sites(FrozenMap(sites), part)
    return setup_step(task, hold, model, handle, model.body(anchor).name[len(HUMAN_PREFIX):],
                      geometry.from_pos_mat(data.xpos[anchor], data.xmat[anchor]))


class _Sites(NamedTuple):
    """The two things :func:`setup_step` reads of a robot hold."""

    sites: Mapping[str, str]
    part: str
