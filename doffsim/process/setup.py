"""The person's set-up step for the robot's grasp: which grips, and where the part is brought.

In the thesis' assisted trials the person set some items up for the robot
before it could take them (seed §7.0.2, ``BEHAVIOUR_DATA.md``): the face
shield held by its bottom lip so that the suction cup had a flat surface,
the hood's fringes placed onto the two grippers by touch. A
:class:`SetupStep` says what the person holds (:data:`doffsim.scene.tasks.SETUP_GRIPS`)
and where they bring the part the robot takes: the robot's sites
:data:`~doffsim.scene.tasks.SETUP_PRESENT` along
:data:`~doffsim.scene.tasks.SETUP_DIRECTION` (out along the sites'
outward direction, the mean of their z axes reversed, toward the tools;
or up), a translation given in the target body's frame. A free part (the
face shield, the goggles) moves by it; a part that hangs from the item's
root (the hood's cape, on a ball joint) moves with the whole item.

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
from dataclasses import dataclass

import mujoco
import numpy as np

from doffsim import geometry
from doffsim.errors import DoffsimError
from doffsim.process.hold import held_part
from doffsim.scene.handle import SceneHandle
from doffsim.scene.names import HUMAN_PREFIX, PPE_PREFIX
from doffsim.scene.tasks import ROBOT_GRASP_SITES, SETUP_DIRECTION, SETUP_GRIPS, SETUP_PRESENT
from doffsim.validation import FrozenMap, frozen


@dataclass(frozen=True, eq=False)
class SetupStep:
    """What the person does so that the robot can take the item (see the module docstring).

    Attributes:
        task: The item.
        grips: Hand side -> the item's site it holds (unprefixed).
        robot_sites: Robot arm -> the site its tool takes (the hold's).
        part: The part the robot takes (unprefixed).
        moved: The body whose free joint the presentation moves (unprefixed):
            the part, or the item's root where the part hangs from it (the
            hood's cape, on a ball joint: the person lifts the hood by it).
        body: The target body the move is given in (unprefixed).
        distance: How far the robot's sites are brought toward the tools [m].
        offset_body: The move, in ``body``'s frame (3,) [m].
    """

    task: str
    grips: Mapping[str, str]
    robot_sites: Mapping[str, str]
    part: str
    moved: str
    body: str
    distance: float
    offset_body: np.ndarray

    def move(self, T_world_body: np.ndarray) -> np.ndarray:
        """The presentation as a world-frame translation (4, 4), the body at ``T_world_body``.

        ``move @ T_world_part`` is the presented part's pose.
        """
        M = np.eye(4)
        M[:3, 3] = np.asarray(T_world_body, dtype=float)[:3, :3] @ self.offset_body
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

    Moves the free joint of ``setup.moved`` and recomputes the kinematics.

    Returns:
        The world-frame move applied (4, 4).
    """
    body = model.body(HUMAN_PREFIX + setup.body).id
    M = setup.move(geometry.from_pos_mat(data.xpos[body], data.xmat[body]))
    adr = int(model.jnt_qposadr[_free_joint(model, model.body(PPE_PREFIX + setup.moved).id)])
    data.qpos[adr:adr + 3] += M[:3, 3]
    mujoco.mj_kinematics(model, data)
    return M


def _free_joint(model: mujoco.MjModel, body: int) -> int:
    """The body's free joint, or -1."""
    first = int(model.body_jntadr[body])
    for j in range(first, first + int(model.body_jntnum[body])):
        if int(model.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_FREE):
            return j
    return -1


def setup_step(task: str, sites: Mapping[str, str], part: str, model: mujoco.MjModel,
               handle: SceneHandle, body: str, T_world_body: np.ndarray) -> SetupStep | None:
    """The item's set-up step, or None for an item the robot takes as worn.

    Args:
        task: The item.
        sites: Robot arm -> the site its tool takes (``RobotHold.sites``).
        part: The part they lie on (unprefixed, ``RobotHold.part``).
        model: The item's scene at the demonstration's stance.
        handle: Its handle.
        body: The segment's target body (unprefixed).
        T_world_body: Its pose at the scene's home state (4, 4) [m].

    Raises:
        DoffsimError: If neither the part nor the item's root is free to move.
    """
    if task not in SETUP_GRIPS:
        return None
    data = mujoco.MjData(model)
    handle.reset(model, data)
    mujoco.mj_kinematics(model, data)
    site_ids = handle.ppe_item.grasp_sites
    if SETUP_DIRECTION[task] == "up":
        direction = np.array([0.0, 0.0, 1.0])
    else:  # out: the robot sites' outward direction, toward the tools
        inward = np.mean([data.site_xmat[site_ids[s]].reshape(3, 3)[:, 2]
                          for s in sites.values()], axis=0)
        direction = -inward / np.linalg.norm(inward)
    distance = float(SETUP_PRESENT[task])
    part_id = model.body(PPE_PREFIX + part).id
    moved = part_id if _free_joint(model, part_id) >= 0 else int(model.body_rootid[part_id])
    if _free_joint(model, moved) < 0:
        raise DoffsimError(f"{task}: neither the part {part!r} the robot takes nor the "
                           "item's root is free to move; the set-up step cannot present it")
    offset = np.asarray(T_world_body)[:3, :3].T @ (distance * direction)
    return SetupStep(task=task, grips=FrozenMap(SETUP_GRIPS[task]),
                     robot_sites=FrozenMap(sites), part=part,
                     moved=model.body(moved).name[len(PPE_PREFIX):], body=body,
                     distance=distance, offset_body=frozen(offset))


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
    return setup_step(task, sites, part, model, handle,
                      model.body(anchor).name[len(HUMAN_PREFIX):],
                      geometry.from_pos_mat(data.xpos[anchor], data.xmat[anchor]))
