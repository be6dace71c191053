"""Grasping PPE: one mechanism for the person's hands and the robot's tools.

Every scene with a PPE item carries, for each grasper (``human/left``,
``human/right``, ``robot/left``, ``robot/right``) and each item body that has
a grasp site, a weld equality declared inactive. ``grasp`` writes the
current relative pose into the weld (so nothing jumps) and switches it on;
``release`` switches it off. The grasper must be near the site: a hand's
grasp site or a tool's centre point within ``max_distance`` of the PPE site.
Welds hold with ``solref 0.004 1`` (STACK_NOTES.md: 0.7 mm drift, no jitter).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import mujoco
import numpy as np

from doffsim.errors import DoffsimError, InvalidValueError, unknown_name
from doffsim.human import names as human_names
from doffsim.robot import names as robot_names
from doffsim.scene.names import HUMAN_PREFIX, PPE_PREFIX

#: Who can hold an item: the person's hands and the robot's tools.
GRASPERS = ("human/left", "human/right", "robot/left", "robot/right")
#: What a grasp event does.
GRASP_ACTIONS = ("grasp", "release")
WELD_SOLREF = (0.004, 1.0)
#: Index of a weld's torque scale in ``eq_data`` (anchor 3, relative pose 7, torque scale).
WELD_TORQUESCALE = 10
#: Default largest grasper-to-site distance for a grasp [m].
MAX_GRASP_DISTANCE = 0.03


class GraspEvent(NamedTuple):
    """A grasp or release of a PPE grasp site, in a demonstration or a plan.

    Checked by :class:`~doffsim.demo.types.Demonstration` and
    :class:`~doffsim.plan.Plan` (a NamedTuple cannot check itself).

    Attributes:
        time: When [s], on the demonstration's clock.
        grasper: ``"human/left"``, ``"human/right"``, ``"robot/left"`` or ``"robot/right"``.
        site: The PPE grasp site (unprefixed, e.g. ``"strap_back"``).
        part: The PPE part (body) the site is on (unprefixed, e.g. ``"band"``);
            one of the demonstration's ``part_names``.
        action: ``"grasp"`` or ``"release"``.
    """

    time: float
    grasper: str
    site: str
    part: str
    action: str


class GraspError(DoffsimError):
    """A grasp was refused (grasper too far from the site, unknown names)."""


@dataclass(frozen=True)
class GrasperIds:
    """A grasper's body and the site that must reach a PPE grasp site.

    Attributes:
        name: ``"human/left"``, ..., ``"robot/right"``.
        body: Body id of the hand or the tool.
        site: Site id of the hand's grasp site or the tool centre point.
    """

    name: str
    body: int
    site: int


def grasper_names(grasper: str, tool: str = "gripper") -> tuple[str, str]:
    """(body, site) names of a grasper in a scene.

    Args:
        grasper: One of :data:`GRASPERS`.
        tool: The tool on that robot arm (``"gripper"`` or ``"suction"``).
    """
    if grasper not in GRASPERS:
        raise unknown_name("grasper", grasper, GRASPERS)
    who, side = grasper.split("/")
    if who == "human":
        return HUMAN_PREFIX + f"{side}_hand", HUMAN_PREFIX + human_names.grasp_site(side)
    body = robot_names.gripper_body(side) if tool == "gripper" else f"{side}_suction_cup"
    return body, robot_names.tool_site(side)


def weld_name(grasper: str, ppe_body: str) -> str:
    """Name of the weld that lets ``grasper`` hold ``ppe_body`` (a prefixed body name)."""
    return f"grasp:{grasper}:{ppe_body}"


def add_grasp_welds(spec: mujoco.MjSpec, ppe_bodies: list[str], tools: dict[str, str]) -> None:
    """Declares the inactive welds between every grasper and every graspable PPE body."""
    for grasper in GRASPERS:
        side = grasper.split("/")[1]
        body, _ = grasper_names(grasper, tools.get(side, "gripper"))
        for ppe_body in ppe_bodies:
            spec.add_equality(
                name=weld_name(grasper, ppe_body),
                type=mujoco.mjtEq.mjEQ_WELD,
                objtype=mujoco.mjtObj.mjOBJ_BODY,
                name1=body,
                name2=ppe_body,
                active=False,
                solref=list(WELD_SOLREF),
            )


def _site_id(model: mujoco.MjModel, ppe_site: str) -> int:
    name = ppe_site if ppe_site.startswith(PPE_PREFIX) else PPE_PREFIX + ppe_site
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)
    if site < 0:
        sites = [
            model.site(i).name
            for i in range(model.nsite)
            if model.site(i).name.startswith(PPE_PREFIX)
        ]
        raise unknown_name("PPE site", ppe_site, [s[len(PPE_PREFIX) :] for s in sites])
    return site


def _weld_id(model: mujoco.MjModel, grasper: str, ppe_body: int) -> int:
    if grasper not in GRASPERS:
        raise unknown_name("grasper", grasper, GRASPERS)
    eq = mujoco.mj_name2id(
        model, mujoco.mjtObj.mjOBJ_EQUALITY, weld_name(grasper, model.body(ppe_body).name)
    )
    if eq < 0:
        raise GraspError(
            f"the scene has no grasp weld for {grasper} on {model.body(ppe_body).name}"
        )
    return eq


def _pose(xpos: np.ndarray, xquat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.array(xpos), np.array(xquat)


def grasp(
    data: mujoco.MjData,
    grasper: str,
    ppe_site: str,
    max_distance: float = MAX_GRASP_DISTANCE,
    pinch: bool = False,
) -> int:
    """Makes ``grasper`` hold the PPE body that carries ``ppe_site``.

    A firm grasp holds the body's pose relative to the grasper. A pinch holds
    only the site's point (the weld's anchor at the site, torque scale 0), so
    the part turns in the fingers as pinched fabric does. Grasping a body the
    grasper already holds changes the grip where the part is now.

    Args:
        data: The simulation (its model must come from ``build_scene`` with a PPE item).
        grasper: One of :data:`GRASPERS`.
        ppe_site: A grasp site of the item, e.g. ``"strap_back"`` (``"ppe/"`` optional).
        max_distance: Refuse the grasp beyond this grasper-to-site distance [m].
        pinch: Hold the site's point only.

    Returns:
        The id of the weld switched on.

    Raises:
        GraspError: If the grasper is too far from the site.
        UnknownNameError: For an unknown grasper or site.
    """
    model = data.model
    site = _site_id(model, ppe_site)
    ppe_body = int(model.site_bodyid[site])
    eq = _weld_id(model, grasper, ppe_body)
    grasper_body = int(model.eq_obj1id[eq])
    mujoco.mj_kinematics(model, data)
    grasper_site = _grasper_site(model, grasper)
    gap = float(np.linalg.norm(data.site_xpos[grasper_site] - data.site_xpos[site]))
    if not np.isfinite(max_distance) or max_distance < 0:
        raise InvalidValueError(
            f"max_distance must be a finite distance >= 0 [m], got {max_distance}"
        )
    if gap > max_distance:
        raise GraspError(
            f"{grasper} is {gap:.3f} m from {model.site(site).name} (a grasp needs at most "
            f"{max_distance:.3f} m)"
        )
    # Weld data: anchor (3, on body2), relative pose of body2 in body1 (3 + 4).
    p1, q1 = _pose(data.xpos[grasper_body], data.xquat[grasper_body])
    p2, q2 = _pose(data.xpos[ppe_body], data.xquat[ppe_body])
    q1_inv = np.empty(4)
    mujoco.mju_negQuat(q1_inv, q1)
    rel_pos = np.empty(3)
    mujoco.mju_rotVecQuat(rel_pos, p2 - p1, q1_inv)
    rel_quat = np.empty(4)
    mujoco.mju_mulQuat(rel_quat, q1_inv, q2)
    anchor = model.site_pos[site].copy() if pinch else np.zeros(3)  # on the PPE body
    held = np.empty(3)  # where the anchor sits in the grasper's frame
    mujoco.mju_rotVecQuat(held, anchor, rel_quat)
    model.eq_data[eq, 0:3] = anchor
    model.eq_data[eq, 3:6] = rel_pos + held
    model.eq_data[eq, 6:10] = rel_quat
    model.eq_data[eq, WELD_TORQUESCALE] = 0.0 if pinch else 1.0
    data.eq_active[eq] = 1
    return eq


def _grasper_site(model: mujoco.MjModel, grasper: str) -> int:
    who, side = grasper.split("/")
    if who == "human":
        return model.site(HUMAN_PREFIX + human_names.grasp_site(side)).id
    return model.site(robot_names.tool_site(side)).id


def release(data: mujoco.MjData, grasper: str, ppe_site: str | None = None) -> list[int]:
    """Lets go: switches off the grasper's welds (on one site's body, or all).

    Returns:
        The ids of the welds switched off.
    """
    model = data.model
    if grasper not in GRASPERS:
        raise unknown_name("grasper", grasper, GRASPERS)
    if ppe_site is not None:
        eqs = [_weld_id(model, grasper, int(model.site_bodyid[_site_id(model, ppe_site)]))]
    else:
        prefix = f"grasp:{grasper}:"
        eqs = [e for e in range(model.neq) if model.equality(e).name.startswith(prefix)]
    released = [e for e in eqs if data.eq_active[e]]
    data.eq_active[eqs] = 0
    return released


def held_by(data: mujoco.MjData, grasper: str) -> list[str]:
    """Names of the PPE bodies ``grasper`` holds now."""
    model = data.model
    prefix = f"grasp:{grasper}:"
    return [
        model.equality(e).name[len(prefix) :]
        for e in range(model.neq)
        if data.eq_active[e] and model.equality(e).name.startswith(prefix)
    ]
