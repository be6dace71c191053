"""The planner's model: only what moves, without contacts, with sensors.

Candidates are scored by rolling a reduced scene forward with
``mujoco.rollout`` (``doffsim.optimize.RolloutEvaluator``). Only the side
that moves is simulated: the robot and the PPE it holds (transfer), or the
person (support). The side that holds still is taken out of the model and
kept as fixed capsules measured once in the full scene
(``PlanningModel.static``), and the support pipeline's held item is frozen
in place. Servos track the candidate's joint targets, and sensors record what
the costs need: tool and part poses, capsules of the moving collision geoms,
face and hand points. Contacts are off and the step is 10 ms (two per
demonstration frame); distances come from capsules in numpy
(``doffsim.pipelines.capsules``). The chosen plan is then executed in the
full scene (contacts, 2 ms) to check it (``doffsim.execute.execution``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import mujoco
import numpy as np

from doffsim import geometry
from doffsim.context import RunContext, context_or_new
from doffsim.errors import InvalidValueError
from doffsim.pipelines.capsules import Capsules, geom_capsules
from doffsim.process.setup import SetupStep, present_in_data
from doffsim.robot import names as robot_names
from doffsim.scene.build import build_scene_spec
from doffsim.scene.grasp import grasp
from doffsim.scene.handle import descends
from doffsim.scene.names import BIN_PREFIX, HUMAN_PREFIX, PERSON_BIN, PPE_PREFIX, ROBOT_BIN
from doffsim.stance import Stance
from doffsim.validation import FrozenMap

#: Planning step [s]: half the demonstration's frame period (50 Hz frames,
#: two steps each). Baxter's stiff servos go unstable at 20 ms.
PLANNING_TIMESTEP = 0.01
STEPS_PER_FRAME = 2
_DISTAL = ("lower_elbow", "upper_forearm", "lower_forearm", "wrist", "hand", "gripper",
           "finger", "suction")


@dataclass(frozen=True, eq=False)
class PlanningModel:
    """The scene prepared for rollouts, with its own ids (its qpos layout differs).

    Attributes:
        model: Contacts off, 10 ms step, the frozen side's joints removed,
            the robot's grasp welds on from the start.
        state0: Initial full-physics state.
        ctrl0: Servo targets that hold the initial state (nu,).
        sensors: Sensor name -> slice into ``sensordata``; names are
            ``geom:<geom>:pos|axis``, ``site:<site>:pos|quat`` and
            ``body:<body>:pos|quat``.
        arm_qpos: Arm -> qpos addresses of its 7 joints (empty if frozen).
        arm_dofs: Arm -> dof addresses.
        arm_actuators: Arm -> its 7 servos.
        tool_sites: Arm -> tool site id.
        human_qpos: qpos addresses of the person's 28 joints (empty if frozen).
        human_actuators: The person's servos, in joint order (empty if frozen).
        human_bodies: Human body name (unprefixed) -> body id.
        face_sites: Face point site ids (13,).
        hand_sites: Hand point site ids, both hands (10,).
        robot_geoms: Robot collision geoms recorded as capsules (the distal links).
        human_geoms: Human collision geoms recorded as capsules.
        item_geoms: PPE collision geoms recorded as capsules.
        held: Arm -> PPE site the arm holds.
        moving: ``"robot"`` or ``"human"``.
        static: Capsules of what holds still, measured in the full scene at
            the initial configuration [m, world]: ``"human"``, ``"head"``
            (transfer), ``"robot"``, ``"item"`` (support).
    """

    model: mujoco.MjModel
    state0: np.ndarray
    ctrl0: np.ndarray
    sensors: Mapping[str, slice]
    arm_qpos: Mapping[str, np.ndarray]
    arm_dofs: Mapping[str, np.ndarray]
    arm_actuators: Mapping[str, np.ndarray]
    tool_sites: Mapping[str, int]
    human_qpos: np.ndarray
    human_actuators: np.ndarray
    human_bodies: Mapping[str, int]
    face_sites: np.ndarray
    hand_sites: np.ndarray
    robot_geoms: tuple[int, ...]
    human_geoms: tuple[int, ...]
    item_geoms: tuple[int, ...]
    held: Mapping[str, str]
    moving: str
    static: Mapping[str, Capsules]


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty(4)
    mujoco.mju_mulQuat(out, a, b)
    return out


def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    out = np.empty(3)
    mujoco.mju_rotVecQuat(out, np.asarray(v, float), q)
    return out


def freeze_joints(spec: mujoco.MjSpec, reference: mujoco.MjModel,
                  values: Mapping[str, float]) -> None:
    """Bakes joints into their bodies' poses at given values and removes them.

    Every joint of a body must be frozen together. Actuators on a frozen
    joint and equalities that use one are removed too, and so are keyframes
    (their qpos no longer fits).

    Args:
        spec: The spec to change (compiles to ``reference``).
        reference: The compiled spec, for each body's resolved local pose.
        values: Joint name -> value [rad or m].
    """
    bodies: dict[int, list[int]] = {}
    for name in values:
        j = reference.joint(name).id
        bodies.setdefault(int(reference.jnt_bodyid[j]), []).append(j)
    for b, joints in bodies.items():
        adr, num = int(reference.body_jntadr[b]), int(reference.body_jntnum[b])
        if sorted(joints) != list(range(adr, adr + num)):
            raise ValueError(f"freeze all joints of body {reference.body(b).name} together")
        pos = reference.body_pos[b].copy()
        quat = reference.body_quat[b].copy()
        for j in range(adr, adr + num):
            value = values[reference.joint(j).name]
            axis = reference.jnt_axis[j]
            if reference.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE:
                pos = pos + _rotate(quat, axis * value)
            else:  # hinge about the joint's anchor
                anchor = reference.jnt_pos[j]
                rot = np.empty(4)
                mujoco.mju_axisAngle2Quat(rot, axis, value)
                pos = pos + _rotate(quat, anchor - _rotate(rot, anchor))
                quat = _quat_mul(quat, rot)
        body = spec.body(reference.body(b).name)
        body.alt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT
        body.pos, body.quat = pos, quat
    frozen = set(values)
    for actuator in list(spec.actuators):
        if actuator.target in frozen:
            spec.delete(actuator)
    for equality in list(spec.equalities):
        if equality.name1 in frozen or equality.name2 in frozen:
            spec.delete(equality)
    for name in values:
        spec.delete(spec.joint(name))
    for key in list(spec.keys):
        spec.delete(key)


def _delete_subtree_refs(spec: mujoco.MjSpec, bodies: set[str], joints: set[str]) -> None:
    """Deletes what refers to bodies or joints about to be deleted."""
    for actuator in list(spec.actuators):
        if actuator.target in joints:
            spec.delete(actuator)
    for equality in list(spec.equalities):
        if equality.name1 in bodies | joints or equality.name2 in bodies | joints:
            spec.delete(equality)
    for exclude in list(spec.excludes):
        if exclude.bodyname1 in bodies or exclude.bodyname2 in bodies:
            spec.delete(exclude)
    for key in list(spec.keys):
        spec.delete(key)


#: Prefix of the held item's bodies and geoms once the planning model carries
#: it on the tool.
CARRIED = "plan_"


def _carry_item(spec: mujoco.MjSpec, model0: mujoco.MjModel, data0: mujoco.MjData,
                handle0, held: Mapping[str, str], names: dict[int, str]) -> dict[int, str]:
    """Moves the held item onto the lead arm's tool as a rigid extension (thesis §6.0.1).

    The item's part that carries the grasp site becomes a child of the tool
    body at their relative pose in the initial configuration; its own joints
    (a strap) are frozen as worn, and only the held part's geoms are kept as
    planning capsules (a strap band slides off the head in reality, not rigidly).

    Returns:
        Geom id (in the full scene) -> name in the planning model, without the
        item geoms that are not on the held part.
    """
    lead = sorted(held)[-1]
    site = handle0.ppe_item.grasp_sites[held[lead]]
    part_body = int(model0.site_bodyid[site])
    root_body = int(handle0.ppe_item.bodies[0])
    tool_body = int(model0.body(handle0.graspers[f"robot/{lead}"].body).id)
    T_tool = geometry.from_pos_mat(data0.xpos[tool_body], data0.xmat[tool_body])
    T_root = geometry.from_pos_mat(data0.xpos[root_body], data0.xmat[root_body])
    T_rel = np.linalg.inv(T_tool) @ T_root
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(T_rel[:3, :3]).ravel())
    root_name = model0.body(root_body).name
    item_names = {model0.body(b).name for b in handle0.ppe_item.bodies}
    for equality in list(spec.equalities):
        if equality.name1 in item_names or equality.name2 in item_names:
            spec.delete(equality)
    spec.copy_during_attach = True
    frame = spec.body(model0.body(tool_body).name).add_frame(
        pos=T_rel[:3, 3].tolist(), quat=quat.tolist())
    carried = frame.attach_body(spec.body(root_name), CARRIED, "")
    for joint in list(carried.joints):
        spec.delete(joint)
    spec.delete(spec.body(root_name))
    reference = spec.compile()
    joints = {}
    for j in range(model0.njnt):
        # Only the carried subtree: parts mounted on the person's limbs (a
        # coverall's sleeves) are left with the person.
        if model0.jnt_type[j] != 0 and descends(model0, int(model0.jnt_bodyid[j]), root_body):
            joints[CARRIED + model0.joint(j).name] = float(data0.qpos[model0.jnt_qposadr[j]])
    if joints:
        freeze_joints(spec, reference, joints)
    kept = {}
    for g, name in names.items():
        if model0.body(model0.geom_bodyid[g]).name in item_names:
            if model0.geom_bodyid[g] == part_body:
                kept[g] = CARRIED + name
        else:
            kept[g] = name
    return kept


def build_planning_model(
    subject,
    stance: Stance,
    ppe: str,
    tools: Mapping[str, str],
    held: Mapping[str, str],
    q_robot0: Mapping[str, np.ndarray],
    q_human0: np.ndarray,
    moving: str,
    context: RunContext | None = None,
    setup: SetupStep | None = None,
) -> PlanningModel:
    """Builds the planner's model for one subject, stance and item.

    Args:
        subject: The subject's Anthropometry.
        stance: Where the person stands.
        ppe: The worn item.
        tools: Tool per arm.
        held: Arm -> PPE grasp site it holds from the start.
        q_robot0: Arm -> its 7 joint angles at the start [rad].
        q_human0: The person's 28 joint values at the start.
        moving: ``"robot"`` (transfer: the person holds still) or
            ``"human"`` (support: the robot holds the item still).
        context: The run's scenes and fitted item (default a fresh one).
        setup: The person's set-up step, for support: the held part is
            frozen where it presents it (``doffsim.process.setup``).
    """
    if moving not in ("robot", "human"):
        raise InvalidValueError(f"moving must be 'robot' or 'human', got {moving!r}")
    context = context_or_new(context)
    model0, handle0 = context.scene(subject, stance, ppe=ppe, tools=tools)
    # The full scene at the initial configuration, for the static capsules.
    data0 = mujoco.MjData(model0)
    data0.qpos[:] = handle0.home_qpos
    data0.qpos[handle0.human.qpos] = q_human0
    for arm, q in q_robot0.items():
        data0.qpos[handle0.arms[arm].qpos] = q
    mujoco.mj_kinematics(model0, data0)
    if moving == "human":  # the held item stays where the robot holds it
        if setup is not None:
            present_in_data(model0, data0, setup)
        for arm, site_name in held.items():
            grasp(data0, f"robot/{arm}", site_name, max_distance=0.05)

    def collision_geoms(test) -> list[int]:
        return [g for g in range(model0.ngeom)
                if model0.geom_group[g] == 3 and test(model0.body(model0.geom_bodyid[g]).name)]

    def is_robot(name: str) -> bool:
        return not name.startswith((HUMAN_PREFIX, PPE_PREFIX, BIN_PREFIX)) and name != "world"

    robot_geoms = collision_geoms(lambda n: is_robot(n) and any(k in n for k in _DISTAL))
    human_geoms = collision_geoms(lambda n: n.startswith(HUMAN_PREFIX))
    item_geoms = list(handle0.ppe_item.geoms)
    head = handle0.human.bodies["head"]
    static = {}
    if moving == "robot":
        static["human"] = geom_capsules(model0, data0, human_geoms)
        static["head"] = geom_capsules(model0, data0, [g for g in human_geoms
                                                       if model0.geom_bodyid[g] == head])
    else:
        static["robot"] = geom_capsules(model0, data0, robot_geoms)
        static["item"] = geom_capsules(model0, data0, item_geoms)

    spec = build_scene_spec(subject, stance, ppe=ppe, tools=tools,
                            design=context.ppe_design(ppe, subject))
    spec_geoms = list(spec.geoms)  # same order as the compiled geoms
    recorded = robot_geoms + item_geoms if moving == "robot" else human_geoms
    names = {}
    for g in recorded:
        if not spec_geoms[g].name:
            spec_geoms[g].name = f"plan_geom{g}"
        names[g] = spec_geoms[g].name
    # Take out what holds still.
    if moving == "robot":
        gone = {model0.body(b).name for b in range(model0.nbody)
                if model0.body(b).name.startswith((HUMAN_PREFIX, BIN_PREFIX))}
        gone_joints = {model0.joint(j).name for j in range(model0.njnt)
                       if model0.joint(j).name.startswith(HUMAN_PREFIX)}
        roots = [HUMAN_PREFIX + "human", PERSON_BIN, ROBOT_BIN]
    else:
        gone = {model0.body(b).name for b in range(model0.nbody)
                if is_robot(model0.body(b).name) or model0.body(b).name.startswith(BIN_PREFIX)}
        gone_joints = {model0.joint(j).name for j in range(model0.njnt)
                       if is_robot(model0.body(model0.jnt_bodyid[j]).name)}
        roots = ["base", PERSON_BIN, ROBOT_BIN]
    _delete_subtree_refs(spec, gone, gone_joints)
    for root in roots:
        body = spec.body(root)
        if body is not None:
            spec.delete(body)
    if moving == "robot":
        names = _carry_item(spec, model0, data0, handle0, held, names)
        item_geoms = [g for g in item_geoms if g in names]
        # The fingers do not take part: freeze them (and their mimic equality).
        fingers = {j: float(data0.qpos[model0.joint(j).qposadr[0]])
                   for arm, ids in handle0.arms.items() if ids.tool == "gripper"
                   for j in robot_names.finger_joints(arm)}
        if fingers:
            freeze_joints(spec, spec.compile(), fingers)
    if moving == "human":  # the item, frozen where the robot holds it
        item_joints = {model0.joint(j).name: j for j in range(model0.njnt)
                       if model0.jnt_bodyid[j] in set(handle0.ppe_item.bodies)}
        spec.delete(spec.joint(model0.joint(item_joints.pop(next(
            n for n, j in item_joints.items()
            if model0.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE))).name))
        root = spec.body(PPE_PREFIX + ppe)
        root.pos = data0.xpos[handle0.ppe_item.bodies[0]].copy()
        root.quat = data0.xquat[handle0.ppe_item.bodies[0]].copy()
        reference = spec.compile()
        freeze_joints(spec, reference, {n: float(data0.qpos[model0.jnt_qposadr[j]])
                                        for n, j in item_joints.items()})

    axis_sensor = (mujoco.mjtSensor.mjSENS_FRAMEXAXIS, mujoco.mjtSensor.mjSENS_FRAMEYAXIS,
                   mujoco.mjtSensor.mjSENS_FRAMEZAXIS)
    for g, name in names.items():
        spec.add_sensor(name=f"geom:{name}:pos", type=mujoco.mjtSensor.mjSENS_FRAMEPOS,
                        objtype=mujoco.mjtObj.mjOBJ_GEOM, objname=name)
        spec.add_sensor(name=f"geom:{name}:axis", type=axis_sensor[_capsule_axis(model0, g)],
                        objtype=mujoco.mjtObj.mjOBJ_GEOM, objname=name)
    tool_names = {arm: model0.site(ids.tool_site).name for arm, ids in handle0.arms.items()}
    if moving == "robot":
        site_names = list(tool_names.values())
        root = int(handle0.ppe_item.bodies[0])
        body_names = [CARRIED + model0.body(b).name for b in handle0.ppe_item.bodies
                      if descends(model0, int(b), root)]
    else:
        site_names = [model0.site(s).name for s in handle0.human.face_sites] + [
            model0.site(s).name for side in handle0.human.hand_sites.values() for s in side]
        body_names = [model0.body(b).name for b in handle0.human.bodies.values()]
    for name in site_names:
        spec.add_sensor(name=f"site:{name}:pos", type=mujoco.mjtSensor.mjSENS_FRAMEPOS,
                        objtype=mujoco.mjtObj.mjOBJ_SITE, objname=name)
        spec.add_sensor(name=f"site:{name}:quat", type=mujoco.mjtSensor.mjSENS_FRAMEQUAT,
                        objtype=mujoco.mjtObj.mjOBJ_SITE, objname=name)
    for name in body_names:
        for kind, typ in (("pos", mujoco.mjtSensor.mjSENS_FRAMEPOS),
                          ("quat", mujoco.mjtSensor.mjSENS_FRAMEQUAT)):
            spec.add_sensor(name=f"body:{name}:{kind}", type=typ,
                            objtype=mujoco.mjtObj.mjOBJ_XBODY, objname=name)
    model = spec.compile()
    model.opt.timestep = PLANNING_TIMESTEP
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT

    def ids(kind: mujoco.mjtObj, names_: list[str]) -> np.ndarray:
        found = np.array([mujoco.mj_name2id(model, kind, n) for n in names_], dtype=np.int64)
        return found if (found >= 0).all() else np.zeros(0, np.int64)

    joint, act = mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_ACTUATOR
    site = mujoco.mjtObj.mjOBJ_SITE
    arm_joints = {a: ids(joint, list(robot_names.arm_joints(a))) for a in handle0.arms}
    person = handle0.human  # the person's names, in the full scene's order
    human_joints = ids(joint, [HUMAN_PREFIX + n for n in person.joint_names])
    data = mujoco.MjData(model)
    # Every joint left starts as in the full scene's initial configuration.
    for j in range(model.njnt):
        j0 = model0.joint(model.joint(j).name).id
        n = {0: 7, 1: 4, 2: 1, 3: 1}[int(model.jnt_type[j])]
        data.qpos[model.jnt_qposadr[j]: model.jnt_qposadr[j] + n] = data0.qpos[
            model0.jnt_qposadr[j0]: model0.jnt_qposadr[j0] + n]
    for a in range(model.nu):
        data.ctrl[a] = handle0.home_ctrl[model0.actuator(model.actuator(a).name).id]
    human_acts = ids(act, [HUMAN_PREFIX + n for n in person.joint_names])
    if len(human_acts):
        data.ctrl[human_acts] = q_human0
    arm_acts = {a: ids(act, list(robot_names.arm_joints(a))) for a in handle0.arms}
    for arm, q in q_robot0.items():
        if len(arm_acts[arm]):
            data.ctrl[arm_acts[arm]] = q
    mujoco.mj_forward(model, data)
    state = np.empty(mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    mujoco.mj_getState(model, data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    geom_ids = {g: model.geom(names[g]).id for g in names}
    keep_robot = moving == "robot"
    return PlanningModel(
        model=model,
        state0=state,
        ctrl0=data.ctrl.copy(),
        sensors=FrozenMap(_sensor_slices(model)),
        arm_qpos=FrozenMap({a: model.jnt_qposadr[j] if len(j) else j
                                   for a, j in arm_joints.items()}),
        arm_dofs=FrozenMap({a: model.jnt_dofadr[j] if len(j) else j
                                   for a, j in arm_joints.items()}),
        arm_actuators=FrozenMap(arm_acts),
        tool_sites=FrozenMap({a: int(model.site(n).id) for a, n in tool_names.items()}
                                    if keep_robot else {}),
        human_qpos=model.jnt_qposadr[human_joints] if len(human_joints) else human_joints,
        human_actuators=human_acts,
        human_bodies=FrozenMap({n: int(model.body(HUMAN_PREFIX + n).id)
                                for n in person.bodies} if not keep_robot else {}),
        face_sites=ids(site, [model0.site(s).name for s in person.face_sites]),
        hand_sites=ids(site, [model0.site(s).name for side in person.hand_sites.values()
                              for s in side]),
        robot_geoms=tuple(geom_ids[g] for g in robot_geoms) if keep_robot else (),
        human_geoms=tuple(geom_ids[g] for g in human_geoms) if not keep_robot else (),
        item_geoms=tuple(geom_ids[g] for g in item_geoms) if keep_robot else (),
        held=FrozenMap(dict(held)),
        moving=moving,
        static=FrozenMap(static),
    )


def _sensor_slices(model: mujoco.MjModel) -> dict[str, slice]:
    out = {}
    for i in range(model.nsensor):
        adr, dim = int(model.sensor_adr[i]), int(model.sensor_dim[i])
        out[model.sensor(i).name] = slice(adr, adr + dim)
    return out


def site_sensor(planning: PlanningModel, site: int, kind: str) -> slice:
    """The sensor slice of a site's position (``"pos"``) or orientation (``"quat"``)."""
    return planning.sensors[f"site:{planning.model.site(site).name}:{kind}"]


def body_sensor(planning: PlanningModel, body: str, kind: str) -> slice:
    """The sensor slice of a body's (prefixed name) position or orientation."""
    return planning.sensors[f"body:{body}:{kind}"]


def geom_capsules_from_sensors(planning: PlanningModel, sensordata: np.ndarray,
                               geoms: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray,
                                                                np.ndarray]:
    """Capsule segments of geoms from recorded sensors.

    Args:
        planning: The planning model.
        sensordata: (..., nsensordata).
        geoms: Geom ids (in the planning model).

    Returns:
        a, b: segment ends (..., m, 3) [m]; radius (m,) [m].
    """
    model = planning.model
    pos = np.stack([sensordata[..., planning.sensors[f"geom:{model.geom(g).name}:pos"]]
                    for g in geoms], axis=-2)
    axis = np.stack([sensordata[..., planning.sensors[f"geom:{model.geom(g).name}:axis"]]
                     for g in geoms], axis=-2)
    half, radius = _capsule_dims(model, geoms)
    return pos - half[:, None] * axis, pos + half[:, None] * axis, radius


def _capsule_axis(model: mujoco.MjModel, geom: int) -> int:
    """The geom's local axis (0 x, 1 y, 2 z) that its containing capsule runs along."""
    if model.geom_type[geom] == mujoco.mjtGeom.mjGEOM_BOX:
        return int(np.argmax(model.geom_size[geom]))
    return 2


def _capsule_dims(model: mujoco.MjModel, geoms: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Half length along the capsule axis and radius of the capsule that contains each geom."""
    half, radius = [], []
    for g in geoms:
        size = model.geom_size[g]
        kind = model.geom_type[g]
        if kind in (mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_CYLINDER):
            half.append(size[1])
            radius.append(size[0])
        elif kind == mujoco.mjtGeom.mjGEOM_BOX:
            k = _capsule_axis(model, g)
            others = [size[i] for i in range(3) if i != k]
            radius.append(float(np.hypot(*others)))
            half.append(float(max(size[k] - radius[-1], 0.0)))
        else:  # spheres, ellipsoids, meshes: the bounding sphere
            half.append(0.0)
            radius.append(float(model.geom_rbound[g]))
    return np.array(half), np.array(radius)
