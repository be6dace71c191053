"""Integer ids of a compiled scene, resolved once: robot arms, human, PPE item.

Hot loops index MuJoCo arrays with these; nothing downstream looks names up
per step.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import mujoco
import numpy as np

from doffsim.errors import InvalidValueError, ModelError
from doffsim.human import names as human_names
from doffsim.human.anthropometry import Anthropometry
from doffsim.robot import names as robot_names
from doffsim.scene.grasp import GRASPERS, GrasperIds, grasper_names, weld_name
from doffsim.scene.names import HUMAN_PREFIX, PPE_PREFIX
from doffsim.stance import Stance
from doffsim.validation import FrozenMap


def ids_of(model: mujoco.MjModel, kind: mujoco.mjtObj, names: tuple[str, ...]) -> np.ndarray:
    """Ids of named objects of one kind (read-only); ModelError if one is missing."""
    out = np.array([mujoco.mj_name2id(model, kind, n) for n in names], dtype=np.int64)
    missing = [n for n, i in zip(names, out, strict=True) if i < 0]
    if missing:
        raise ModelError(f"the scene lacks {kind.name} {missing}")
    return readonly(out)


def descends(model: mujoco.MjModel, body: int, root: int) -> bool:
    """Whether ``body`` is ``root`` or in its subtree."""
    while body > 0:
        if body == root:
            return True
        body = int(model.body_parentid[body])
    return False


def readonly(array: np.ndarray) -> np.ndarray:
    """The array, made read-only (ids and home states must not be mutated)."""
    array = np.asarray(array)
    array.setflags(write=False)
    return array


@dataclass(frozen=True)
class ArmIds:
    """Integer ids of one Baxter arm in a compiled scene.

    Attributes:
        arm: ``"left"`` or ``"right"``.
        tool: ``"gripper"`` or ``"suction"``.
        joints: Joint ids of s0 ... w2, (7,).
        qpos: Their qpos addresses, (7,).
        dofs: Their dof addresses, (7,).
        actuators: Their position actuators, (7,).
        tool_site: Site id of the tool centre point ``<arm>_gripper``.
        tool_actuator: Finger position actuator (gripper) or adhesion
            actuator (suction).
        finger_qpos: qpos addresses of the two fingers, (2,); empty for suction.
    """

    arm: str
    tool: str
    joints: np.ndarray
    qpos: np.ndarray
    dofs: np.ndarray
    actuators: np.ndarray
    tool_site: int
    tool_actuator: int
    finger_qpos: np.ndarray


@dataclass(frozen=True)
class HumanIds:
    """Integer ids of the human in a compiled scene (names without ``human/``).

    Attributes:
        joint_names: The human's joints in model order (``doffsim.human.names.JOINTS``).
        joints: Joint ids, (28,).
        qpos: qpos addresses, (28,).
        dofs: dof addresses, (28,).
        actuators: Posture servos, in joint order, (28,).
        bodies: Body name -> body id.
        face_sites: Site ids of ``FACE_POINTS``, (13,).
        hand_sites: Side -> site ids of the hand points, (5,).
        grasp_sites: Side -> site id of the hand's grasp site.
        stance_site: Site id of the stance frame.
    """

    joint_names: tuple[str, ...]
    joints: np.ndarray
    qpos: np.ndarray
    dofs: np.ndarray
    actuators: np.ndarray
    bodies: Mapping[str, int]
    face_sites: np.ndarray
    hand_sites: Mapping[str, np.ndarray]
    grasp_sites: Mapping[str, int]
    stance_site: int


@dataclass(frozen=True)
class SceneHandle:
    """Everything doffsim needs about a compiled scene, resolved once.

    Attributes:
        subject: The subject's anthropometry.
        stance: Where the subject stands.
        ppe: The worn PPE item, or None.
        arms: ``"left"``/``"right"`` -> :class:`ArmIds`.
        human: :class:`HumanIds`.
        base_site: Site id of Baxter's URDF base frame.
        home_qpos: Robot at home, human upright at the stance, the item worn
            and settled, (nq,).
        home_ctrl: Servo targets that hold the home configuration, (nu,).
        ppe_item: Ids of the worn item, or None.
        graspers: Grasper name -> :class:`~doffsim.scene.grasp.GrasperIds`.
        welds: (grasper, PPE site) -> grasp weld id (empty without an item).
    """

    subject: Anthropometry
    stance: Stance
    ppe: str | None
    arms: Mapping[str, ArmIds]
    human: HumanIds
    base_site: int
    home_qpos: np.ndarray
    home_ctrl: np.ndarray
    ppe_item: PpeIds | None
    graspers: Mapping[str, GrasperIds]
    welds: Mapping[tuple[str, str], int]

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Puts the scene in its home configuration, at rest, and runs forward kinematics."""
        mujoco.mj_resetData(model, data)
        data.qpos[:] = self.home_qpos
        data.ctrl[:] = self.home_ctrl
        mujoco.mj_forward(model, data)

    def worn_item(self, name: str) -> PpeIds:
        """The worn item's ids, if the scene wears the item ``name`` (an item's named events).

        Raises:
            InvalidValueError: If it wears another item or none, naming both.
        """
        if self.ppe_item is None or self.ppe_item.name != name:
            article = "an" if name[:1] in "aeiou" else "a"
            raise InvalidValueError(f"the scene does not wear {article} {name} "
                                    f"(ppe={self.ppe!r}); build it with ppe='{name}'")
        return self.ppe_item


def arm_ids(model: mujoco.MjModel, arm: str, tool: str) -> ArmIds:
    """Resolves one Baxter arm's ids in a compiled scene."""
    joint = mujoco.mjtObj.mjOBJ_JOINT
    joints = ids_of(model, joint, robot_names.arm_joints(arm))
    tool_actuator = (
        robot_names.gripper_actuator(arm)
        if tool == "gripper"
        else robot_names.suction_actuator(arm)
    )
    fingers = robot_names.finger_joints(arm) if tool == "gripper" else ()
    return ArmIds(
        arm=arm,
        tool=tool,
        joints=joints,
        qpos=readonly(model.jnt_qposadr[joints]),
        dofs=readonly(model.jnt_dofadr[joints]),
        actuators=ids_of(model, mujoco.mjtObj.mjOBJ_ACTUATOR, robot_names.arm_joints(arm)),
        tool_site=int(ids_of(model, mujoco.mjtObj.mjOBJ_SITE, (robot_names.tool_site(arm),))[0]),
        tool_actuator=int(ids_of(model, mujoco.mjtObj.mjOBJ_ACTUATOR, (tool_actuator,))[0]),
        finger_qpos=readonly(
            model.jnt_qposadr[ids_of(model, joint, fingers)]
            if fingers
            else np.zeros(0, dtype=np.int64)
        ),
    )


def human_ids(model: mujoco.MjModel) -> HumanIds:
    """Resolves the human's ids in a compiled scene."""
    p = HUMAN_PREFIX
    site = mujoco.mjtObj.mjOBJ_SITE
    prefixed = tuple(p + n for n in human_names.JOINTS)
    joints = ids_of(model, mujoco.mjtObj.mjOBJ_JOINT, prefixed)
    bodies = ids_of(model, mujoco.mjtObj.mjOBJ_BODY, tuple(p + n for n in human_names.BODIES))
    return HumanIds(
        joint_names=human_names.JOINTS,
        joints=joints,
        qpos=readonly(model.jnt_qposadr[joints]),
        dofs=readonly(model.jnt_dofadr[joints]),
        actuators=ids_of(model, mujoco.mjtObj.mjOBJ_ACTUATOR, prefixed),
        bodies=FrozenMap(dict(zip(human_names.BODIES, bodies.tolist(), strict=True))),
        face_sites=ids_of(model, site, tuple(p + n for n in human_names.FACE_POINTS)),
        hand_sites=FrozenMap(
            {
                side: ids_of(model, site, tuple(p + n for n in human_names.hand_points(side)))
                for side in human_names.SIDES
            }
        ),
        grasp_sites=FrozenMap(
            {
                side: int(ids_of(model, site, (p + human_names.grasp_site(side),))[0])
                for side in human_names.SIDES
            }
        ),
        stance_site=int(ids_of(model, site, (p + human_names.STANCE_SITE,))[0]),
    )


@dataclass(frozen=True)
class PpeIds:
    """Integer ids of the worn PPE item in a compiled scene (names carry ``ppe/``).

    Attributes:
        name: The item (``"goggles"``...).
        anchor_body: Human body the worn pose is given in.
        bodies: Body ids of the item, root first.
        geoms: Collision geom ids of the item.
        free_qpos: qpos address of the root's free joint (7 values: pos, quat).
        joints: Item joint name (unprefixed) -> qpos address.
        strap_qpos: qpos address of the strap's slide joint, or -1.
        strap_range: Its (lower, upper) limits [m].
        grasp_sites: Site name (unprefixed) -> site id.
        ties: Tie name (unprefixed) -> equality id.
        tie_thresholds: Tie name -> release force [N].
        tie_hold_steps: Tie name -> steps above the threshold before it releases.
    """

    name: str
    anchor_body: int
    bodies: np.ndarray
    geoms: np.ndarray
    free_qpos: int
    joints: Mapping[str, int]
    strap_qpos: int
    strap_range: tuple[float, float]
    grasp_sites: Mapping[str, int]
    ties: Mapping[str, int]
    tie_thresholds: Mapping[str, float]
    tie_hold_steps: Mapping[str, int]


def ppe_ids(model: mujoco.MjModel, design) -> PpeIds:
    """Resolves the worn item's ids (``design`` is its :class:`~doffsim.ppe.PpeDesign`)."""
    root = model.body(PPE_PREFIX + design.name).id
    bodies = [b for b in range(model.nbody) if model.body(b).name.startswith(PPE_PREFIX)]
    bodies.sort(key=lambda b: (b != root, b))
    geoms = [
        g for g in range(model.ngeom) if model.geom_bodyid[g] in bodies and model.geom_group[g] == 3
    ]
    joints = {}
    for j in range(model.njnt):
        name = model.joint(j).name
        if model.jnt_bodyid[j] in bodies and model.jnt_type[j] != mujoco.mjtJoint.mjJNT_FREE:
            joints[name[len(PPE_PREFIX) :]] = int(model.jnt_qposadr[j])
    free = next(
        j
        for j in range(model.njnt)
        if model.jnt_bodyid[j] == root and model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE
    )
    strap = design.strap_joint
    strap_range = (0.0, 0.0)
    if strap is not None:
        strap_range = tuple(float(v) for v in model.joint(PPE_PREFIX + strap).range)
    sites = ids_of(
        model, mujoco.mjtObj.mjOBJ_SITE, tuple(PPE_PREFIX + s for s in design.grasp_sites)
    )
    ties = ids_of(
        model, mujoco.mjtObj.mjOBJ_EQUALITY, tuple(PPE_PREFIX + t.name for t in design.ties)
    )
    return PpeIds(
        name=design.name,
        anchor_body=int(model.body(HUMAN_PREFIX + design.anchor).id),
        bodies=readonly(np.array(bodies, dtype=np.int64)),
        geoms=readonly(np.array(geoms, dtype=np.int64)),
        free_qpos=int(model.jnt_qposadr[free]),
        joints=FrozenMap(joints),
        strap_qpos=joints[strap] if strap is not None else -1,
        strap_range=strap_range,
        grasp_sites=FrozenMap(dict(zip(design.grasp_sites, sites.tolist(), strict=True))),
        ties=FrozenMap({t.name: int(e) for t, e in zip(design.ties, ties, strict=True)}),
        tie_thresholds=FrozenMap({t.name: t.threshold for t in design.ties}),
        tie_hold_steps=FrozenMap({t.name: t.hold_steps for t in design.ties}),
    )


def grasper_ids(model: mujoco.MjModel, tools: Mapping[str, str]) -> Mapping[str, GrasperIds]:
    """The graspers (hands, tools) of a scene."""
    out = {}
    for grasper in GRASPERS:
        body, site = grasper_names(grasper, tools[grasper.split("/")[1]])
        out[grasper] = GrasperIds(grasper, int(model.body(body).id), int(model.site(site).id))
    return FrozenMap(out)


def weld_ids(model: mujoco.MjModel, ppe: PpeIds) -> Mapping[tuple[str, str], int]:
    """(grasper, PPE site name) -> id of the weld that holds the site's body."""
    out = {}
    for grasper in GRASPERS:
        for site, site_id in ppe.grasp_sites.items():
            body = model.body(int(model.site_bodyid[site_id])).name
            out[(grasper, site)] = int(model.equality(weld_name(grasper, body)).id)
    return FrozenMap(out)
