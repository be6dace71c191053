"""The doffing scene: Baxter, a simulated subject standing in front of it, later a PPE item.

``build_scene_spec`` composes the MjSpec (inspectable, not compiled);
``build_scene`` compiles it and resolves every name the rest of doffsim
needs to integer ids once, in a :class:`SceneHandle`. Every call compiles
afresh; a run that builds the same scenes many times keeps them in its
:class:`doffsim.context.RunContext`, which hands out copies.

Frames. The world frame is on the floor under Baxter's URDF base frame, x
forward from the robot, z up. A :class:`Stance` ``(x, y, theta)`` places the
human's stance frame (on the floor between the feet) at ``(x, y)`` in the
robot base frame, yawed by ``theta`` about z; ``theta = pi`` faces the robot
when the person stands in front of it (x > 0). The human's names carry the
prefix ``human/``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import NamedTuple

import mujoco
import numpy as np

from doffsim import contacts, geometry
from doffsim.errors import InvalidValueError, ModelError
from doffsim.human.anthropometry import Anthropometry, parse_subject
from doffsim.human.model import build_human_spec
from doffsim.ppe import PPE_ITEMS, PpeDesign, build_ppe
from doffsim.ppe.fitting import HumanSurface
from doffsim.robot import names as robot_names
from doffsim.robot.baxter import check_tools, home_configuration, load_baxter_spec
from doffsim.robot.meshes import apply_baxter_meshes
from doffsim.scene.grasp import add_grasp_welds
from doffsim.scene.handle import (
    ArmIds,
    SceneHandle,
    arm_ids,
    grasper_ids,
    human_ids,
    ids_of,
    ppe_ids,
    readonly,
    weld_ids,
)
from doffsim.scene.names import HUMAN_PREFIX, PERSON_BIN, PPE_PREFIX, ROBOT_BIN
from doffsim.scene.tasks import TASK_TOOLS
from doffsim.stance import Stance, check_stance, stance_to_world
from doffsim.validation import FrozenMap

#: Time the worn item is left to settle on the standing person when a scene
#: is built [s]; the settled state becomes the `home` keyframe.
SETTLE_SECONDS = 0.4

def resolve_subject(subject: Anthropometry | str | object) -> Anthropometry:
    """The anthropometry of a subject given as an Anthropometry, a name or a Subject.

    Raises:
        InvalidValueError: For anything else.
    """
    if isinstance(subject, Anthropometry):
        return subject
    if isinstance(subject, str):
        return parse_subject(subject)
    anthropometry = getattr(subject, "anthropometry", None)
    if isinstance(anthropometry, Anthropometry):
        return anthropometry
    raise InvalidValueError(
        f"subject must be an Anthropometry, a name like 'p50-female' or an object with an "
        f".anthropometry, got {type(subject).__name__}"
    )


class Scene(NamedTuple):
    """A compiled scene and its handle (``model, handle = build_scene(...)``)."""

    model: mujoco.MjModel
    handle: SceneHandle


def _check_ppe(ppe: str | None) -> None:
    if ppe is not None and ppe not in PPE_ITEMS:
        raise InvalidValueError(
            f"ppe {ppe!r} is not a PPE item. Valid: None, {', '.join(PPE_ITEMS)}"
        )


#: The person's bin for used PPE: centre of its floor in the stance frame
#: [m], at the person's right, a little ahead (a doffsim choice), and its
#: size (an open box 0.36 m square, 0.55 m high, like a clinical waste bin).
PERSON_BIN_CENTRE = (0.40, -0.40, 0.0)
#: The robot's bin, where assisted plans put the removed item: beside the
#: robot on its right, in front of the pedestal, clear of a person standing in
#: front of it [m, robot base frame at floor level] (a doffsim choice).
ROBOT_BIN_CENTRE = (0.45, -0.75, 0.0)
BIN_SIZE = (0.36, 0.36, 0.55)
BIN_WALL = 0.01  # [m]


def _translation(position: tuple[float, float, float]) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = position
    return T


def _add_bin(spec: mujoco.MjSpec, T_world_bin: np.ndarray, name: str) -> None:
    """An open box on the floor (world collision bits: PPE lands in it, people pass through)."""
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(T_world_bin[:3, :3]).ravel())
    body = spec.worldbody.add_body(name=name, pos=T_world_bin[:3, 3].tolist(), quat=quat.tolist())
    sx, sy, sz = (0.5 * v for v in BIN_SIZE)
    w = 0.5 * BIN_WALL
    walls = [
        ((0, 0, w), (sx, sy, w)),
        ((sx - w, 0, sz), (w, sy, sz)),
        ((-sx + w, 0, sz), (w, sy, sz)),
        ((0, sy - w, sz), (sx, w, sz)),
        ((0, -sy + w, sz), (sx, w, sz)),
    ]
    for pos, size in walls:
        body.add_geom(
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=list(pos),
            size=list(size),
            contype=contacts.WORLD,
            conaffinity=contacts.affinity(contacts.WORLD),
            rgba=[0.85, 0.75, 0.1, 1.0],
            group=0,
        )


def _compose(
    anthropometry: Anthropometry, stance: Stance, ppe: str | None, tools: dict[str, str],
    design: PpeDesign | None = None,
) -> tuple[mujoco.MjSpec, PpeDesign | None]:
    check_stance(stance, anthropometry)
    _check_ppe(ppe)
    if design is not None and (ppe is None or design.name != ppe):
        raise InvalidValueError(f"the design given is a {design.name}, not the scene's {ppe}")
    spec = load_baxter_spec(tools, scene=True)
    human = build_human_spec(anthropometry)
    frame = spec.worldbody.add_frame(
        pos=[stance.x, stance.y, 0.0],
        quat=[math.cos(stance.theta / 2), 0.0, 0.0, math.sin(stance.theta / 2)],
    )
    frame.attach_body(human.body("human"), HUMAN_PREFIX, "")
    if ppe is not None:
        _add_bin(spec, stance_to_world(stance) @ _translation(PERSON_BIN_CENTRE), PERSON_BIN)
        _add_bin(spec, _translation(ROBOT_BIN_CENTRE), ROBOT_BIN)
    # The human's own keyframe covers only its joints; build_scene adds the
    # scene's `home`.
    spec.delete(spec.key(HUMAN_PREFIX + "neutral"))
    if ppe is not None:
        # Attaching moves the bodies out of the item's spec: compose a copy.
        design = (build_ppe(ppe, anthropometry) if design is None
                  else dataclasses.replace(design, spec=design.spec.copy()))
        # Attaching moves the bodies out of the item's spec: read it first.
        site_bodies = sorted(
            {PPE_PREFIX + design.spec.site(s).parent.name for s in design.grasp_sites}
        )
        for mount in design.mounts:
            quat = np.empty(4)
            mujoco.mju_mat2Quat(quat, np.ascontiguousarray(mount.T_human_part[:3, :3]).ravel())
            frame = spec.body(HUMAN_PREFIX + mount.human_body).add_frame(
                pos=mount.T_human_part[:3, 3].tolist(), quat=quat.tolist()
            )
            frame.attach_body(design.spec.body(mount.body), PPE_PREFIX, "")
        # Attached at its worn pose, so that the item's reference configuration
        # (qpos0) is worn: MuJoCo anchors connect ties at qpos0.
        T_world_item = (
            stance_to_world(stance)
            @ HumanSurface(anthropometry).pose(design.anchor)
            @ (design.T_anchor_item)
        )
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, np.ascontiguousarray(T_world_item[:3, :3]).ravel())
        spec.worldbody.add_frame(pos=T_world_item[:3, 3].tolist(), quat=quat.tolist()).attach_body(
            design.spec.body(design.name), PPE_PREFIX, ""
        )
        for tie in design.ties:
            spec.add_equality(
                name=PPE_PREFIX + tie.name,
                type=mujoco.mjtEq.mjEQ_CONNECT,
                objtype=mujoco.mjtObj.mjOBJ_BODY,
                name1=PPE_PREFIX + tie.item_body,
                name2=tie.other_body,
                data=[*tie.anchor, *([0.0] * (mujoco.mjNEQDATA - 3))],
                solref=[0.004, 1.0],
            )
        for item_body, other_body in design.excludes:
            exclude = spec.add_exclude()
            exclude.bodyname1, exclude.bodyname2 = PPE_PREFIX + item_body, other_body
        add_grasp_welds(spec, site_bodies, tools)
    return spec, design


def build_scene_spec(
    subject: Anthropometry | str,
    stance: Stance | str | tuple[float, float, float],
    ppe: str | None = None,
    tools: Mapping[str, str] | None = None,
    *,
    design: PpeDesign | None = None,
) -> mujoco.MjSpec:
    """Composes (does not compile) Baxter, floor, the subject at a stance and a PPE item.

    Args:
        subject: An Anthropometry or a name like ``"p50-female"``.
        stance: Where the person stands, ``(x, y, theta)`` in the robot base frame.
        ppe: The PPE item worn (None: no item); one of ``doffsim.ppe.PPE_ITEMS``.
        tools: Tool per arm (``"gripper"`` or ``"suction"``); defaults to the
            thesis' choice for ``ppe`` (Table 7.1), else two grippers.
        design: The item already fitted to the subject
            (``doffsim.ppe.build_ppe(ppe, subject)``; it is not changed);
            default: fitted here.

    Raises:
        InvalidValueError: For a bad subject, stance, tool or PPE name.
    """
    anthropometry = resolve_subject(subject)
    chosen = check_tools(tools if tools is not None else TASK_TOOLS.get(ppe))
    return _compose(anthropometry, Stance.parse(stance), ppe, chosen, design)[0]


def build_scene(
    subject: Anthropometry | str,
    stance: Stance | str | tuple[float, float, float],
    ppe: str | None = None,
    tools: Mapping[str, str] | None = None,
    robot_meshes: bool = False,
    *,
    design: PpeDesign | None = None,
) -> Scene:
    """Builds and compiles the doffing scene (see :func:`build_scene_spec`).

    Args:
        subject: An Anthropometry or a name like ``"p50-female"``.
        stance: Where the person stands, ``(x, y, theta)`` in the robot base frame.
        ppe: The PPE item worn (None: no item).
        tools: Tool per arm; defaults to the thesis' choice for ``ppe``.
        robot_meshes: Draw Baxter with Rethink's meshes (converted once by
            ``doffsim baxter-meshes``); collision geometry is unchanged.
        design: The item already fitted to the subject (see
            :func:`build_scene_spec`).

    Returns:
        ``Scene(model, handle)``. The model has a ``home`` keyframe: Baxter in
        its neutral pose, the person upright at the stance.

    Raises:
        InvalidValueError: For a bad subject, stance, tool or PPE name.
        ModelError: If MuJoCo cannot compile the scene.
    """
    anthropometry = resolve_subject(subject)
    stance = Stance.parse(stance)
    chosen = check_tools(tools if tools is not None else TASK_TOOLS.get(ppe))
    return _build_scene(anthropometry, stance, ppe, chosen, robot_meshes, design)


def _build_scene(anthropometry: Anthropometry, stance: Stance, ppe: str | None,
                 chosen: Mapping[str, str], robot_meshes: bool,
                 design: PpeDesign | None) -> Scene:
    spec, design = _compose(anthropometry, stance, ppe, chosen, design)
    if robot_meshes:
        apply_baxter_meshes(spec)
    model = _compile(spec)
    arms = {arm: arm_ids(model, arm, tool) for arm, tool in chosen.items()}
    home_qpos, home_ctrl = _home(model, arms)
    item = None
    if design is not None:
        item = ppe_ids(model, design)
        _wear(model, item, design, home_qpos, home_ctrl)
    robot_home = spec.key("home")  # Baxter's own keyframe lacks the human
    if robot_home is not None:
        spec.delete(robot_home)
    spec.add_key(name="home", qpos=home_qpos.tolist(), ctrl=home_ctrl.tolist())
    model = _compile(spec)
    handle = SceneHandle(
        subject=anthropometry,
        stance=stance,
        ppe=ppe,
        arms=FrozenMap(arms),
        human=human_ids(model),
        base_site=int(ids_of(model, mujoco.mjtObj.mjOBJ_SITE, (robot_names.BASE_SITE,))[0]),
        home_qpos=readonly(home_qpos),
        home_ctrl=readonly(home_ctrl),
        ppe_item=item,
        graspers=grasper_ids(model, chosen),
        welds=weld_ids(model, item) if item is not None else FrozenMap({}),
    )
    return Scene(model, handle)


def _compile(spec: mujoco.MjSpec) -> mujoco.MjModel:
    try:
        return spec.compile()
    except ValueError as exc:
        raise ModelError(f"MuJoCo could not compile the scene: {exc}") from exc


def _home(model: mujoco.MjModel, arms: Mapping[str, ArmIds]) -> tuple[np.ndarray, np.ndarray]:
    """Qpos and ctrl of the home configuration (human joints at 0)."""
    qpos = model.qpos0.copy()
    for name, value in home_configuration().items():
        joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if joint >= 0:
            qpos[model.jnt_qposadr[joint]] = value
    ctrl = np.zeros(model.nu)
    for actuator in range(model.nu):
        if model.actuator_trntype[actuator] == mujoco.mjtTrn.mjTRN_JOINT:
            ctrl[actuator] = qpos[model.jnt_qposadr[model.actuator_trnid[actuator, 0]]]
    for ids in arms.values():
        if ids.tool == "suction":
            ctrl[ids.tool_actuator] = 0.0  # vacuum off
    return qpos, ctrl


def _wear(
    model: mujoco.MjModel, item, design: PpeDesign, qpos: np.ndarray, ctrl: np.ndarray
) -> None:
    """Puts the item at its worn pose on the person at home and lets it settle.

    Writes the settled state into ``qpos``: the item at rest on the person,
    the person and the robot held by their servos at home.
    """
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    T_world_anchor = geometry.from_pos_mat(data.xpos[item.anchor_body],
                                           data.xmat[item.anchor_body])
    T_world_item = T_world_anchor @ design.T_anchor_item
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, T_world_item[:3, :3].ravel())
    data.qpos[item.free_qpos : item.free_qpos + 3] = T_world_item[:3, 3]
    data.qpos[item.free_qpos + 3 : item.free_qpos + 7] = quat
    for joint, value in design.joint_qpos.items():
        data.qpos[item.joints[joint]] = value
    data.ctrl[:] = ctrl
    for _ in range(round(SETTLE_SECONDS / model.opt.timestep)):
        mujoco.mj_step(model, data)
    if not np.isfinite(data.qpos).all():
        raise ModelError(f"the {design.name} did not settle on the person (non-finite state)")
    # The whole settled state: the item where it came to rest and the person
    # as its weight left them (sub-millimetre), so that a reset starts at rest.
    qpos[:] = data.qpos
