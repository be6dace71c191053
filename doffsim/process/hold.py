"""How the robot takes over the item in a manipulation phase: its tools, sites and held part.

The robot holds each item by the grasp sites of the thesis' Table 7.1
(:data:`doffsim.scene.tasks.ROBOT_GRASP_SITES`), with the tools of
:data:`doffsim.scene.tasks.TASK_TOOLS`. All of an item's robot sites lie on
one of its bodies, the *held part*; both pipelines follow that part's
demonstrated motion relative to the target body (eq. 5.7), which may be
another part than the one the person's hand held (the goggles: the person
pulls the strap, the suction cup holds the frame).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import mujoco
import numpy as np

from doffsim import geometry
from doffsim.errors import DoffsimError
from doffsim.robot import names as robot_names
from doffsim.scene.handle import SceneHandle
from doffsim.scene.names import PPE_PREFIX
from doffsim.scene.tasks import ROBOT_GRASP_SITES, TASK_TOOLS
from doffsim.validation import FrozenMap, frozen


@dataclass(frozen=True, eq=False)
class RobotHold:
    """The robot's grasp of the item in one phase, and the held part's motion.

    Arrays are read-only; ``n_seg`` is the phase's frame count.

    Attributes:
        tools: Tool per robot arm (both arms; :data:`TASK_TOOLS` of the item).
        arms: The arms that hold the item, in ``doffsim.robot.names.ARMS`` order.
        sites: Arm -> the PPE grasp site it holds (unprefixed).
        part: The PPE body the sites lie on, which the robot holds (unprefixed).
        T_part_site: Arm -> the site's pose in the part's frame (4, 4) [m]
            (site z: into the part, the tool's approach).
        T_world_part: The held part's demonstrated world poses over the
            phase, (n_seg, 4, 4) [m].
        T_body_part: The same relative to the phase's target body, ``T^b_part,i``
            (eq. 5.7), (n_seg, 4, 4).
        T_world_part_start: The held part's world pose at the demonstration's
            first frame, as the person wore it then (4, 4) [m].
        T_world_part_home: Where the held part rests on the still person in
            the scene's home state (the item worn and settled) at the
            demonstration's stance (4, 4) [m].
    """

    tools: Mapping[str, str]
    arms: tuple[str, ...]
    sites: Mapping[str, str]
    part: str
    T_part_site: Mapping[str, np.ndarray]
    T_world_part: np.ndarray
    T_body_part: np.ndarray
    T_world_part_start: np.ndarray
    T_world_part_home: np.ndarray


def held_part(model: mujoco.MjModel, handle: SceneHandle, sites: Mapping[str, str]) -> str:
    """The item body all of ``sites`` lie on (unprefixed).

    Raises:
        DoffsimError: If they lie on different bodies.
    """
    ids = {arm: handle.ppe_item.grasp_sites[site] for arm, site in sites.items()}
    parts = {model.body(int(model.site_bodyid[s])).name[len(PPE_PREFIX):] for s in ids.values()}
    if len(parts) != 1:
        raise DoffsimError(f"the robot's sites {dict(sites)} lie on different parts {parts}")
    return parts.pop()


def robot_hold(task: str, model: mujoco.MjModel, handle: SceneHandle,
               part_poses: Mapping[str, np.ndarray], frames: slice,
               T_world_body: np.ndarray) -> RobotHold | None:
    """The robot's hold of one phase; None where the robot holds nothing the demonstration records.

    Args:
        task: The item.
        model: The item's scene at the demonstration's stance, with the
            task's tools (``doffsim.context.RunContext.scene(subject, stance, task)``).
        handle: Its handle.
        part_poses: Part name -> its demonstrated world poses over the whole
            demonstration (n, 4, 4) [m].
        frames: The phase's frames of the demonstration.
        T_world_body: The target body's world poses over the phase (n_seg, 4, 4).

    Returns:
        The hold, or None for a scene without the item, an item without
        robot grasp sites, or a demonstration that does not record the part
        they lie on (its motion is then unknown).

    Raises:
        DoffsimError: If the item's sites lie on different parts.
    """
    if handle.ppe_item is None or task not in ROBOT_GRASP_SITES:
        return None
    sites = dict(ROBOT_GRASP_SITES[task])
    part = held_part(model, handle, sites)
    if part not in part_poses:
        return None
    T_part_site = {}
    for arm, site in sites.items():
        s = handle.ppe_item.grasp_sites[site]
        T_part_site[arm] = frozen(geometry.from_pos_quat(model.site_pos[s], model.site_quat[s]))
    trajectory = part_poses[part]
    T_world_part = frozen(np.asarray(trajectory)[frames])
    data = mujoco.MjData(model)
    handle.reset(model, data)
    body = model.body(PPE_PREFIX + part).id
    return RobotHold(
        tools=FrozenMap(TASK_TOOLS[task]),
        arms=tuple(a for a in robot_names.ARMS if a in sites),
        sites=FrozenMap(sites),
        part=part,
        T_part_site=FrozenMap(T_part_site),
        T_world_part=T_world_part,
        T_body_part=frozen(geometry.inverse(T_world_body) @ T_world_part),
        T_world_part_start=frozen(trajectory[0]),
        T_world_part_home=frozen(geometry.from_pos_mat(data.xpos[body], data.xmat[body])),
    )
