"""Builds the parametric human as an MjSpec, from an :class:`Anthropometry`.

The body is a tree of capsules and boxes: pelvis (the root, with the thesis'
XYZ foot joint and a yaw), torso (3-DOF lumbar joint at L4/L5), head (3-DOF
neck joint), two 6-DOF arms (shoulder flexion, abduction, rotation; elbow
flexion; wrist flexion and deviation) and two 3-DOF legs (hip, knee, ankle
flexion). Left and right limbs come from one function, mirrored.

Every body frame is aligned with the stance frame at the neutral posture
(x forward, y left, z up), so the signs of ``doffsim.human.names`` hold. The
stance frame is on the floor between the feet; the root joints are zero when
the person stands upright there.

Physics: posture servos (position actuators, critically damped) on every
joint, with torque limits of adult strength, and gravity compensation on
every body, so the servos hold a posture without sagging and yield to large
contact forces (a person's arm gives way to a pulling robot). Collision
geometry collides with the robot and with PPE, never with itself or the
floor (the root joint carries the body).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import mujoco
import numpy as np

from doffsim import contacts
from doffsim.errors import InvalidValueError
from doffsim.human import names
from doffsim.human.anthropometry import (
    ANKLE_FROM_HEEL_FRACTION,
    HEAD_JOINT_BELOW_TRAGION,
    Anthropometry,
)
from doffsim.human.tables import ROOT_RANGES, face_landmarks, joint_ranges, segment_inertia

_HINGE = mujoco.mjtJoint.mjJNT_HINGE
_SLIDE = mujoco.mjtJoint.mjJNT_SLIDE
_CAPSULE = mujoco.mjtGeom.mjGEOM_CAPSULE
_BOX = mujoco.mjtGeom.mjGEOM_BOX
_ELLIPSOID = mujoco.mjtGeom.mjGEOM_ELLIPSOID
_SPHERE = mujoco.mjtGeom.mjGEOM_SPHERE

SKIN_RGBA = (0.86, 0.70, 0.58, 1.0)
SCRUBS_RGBA = (0.30, 0.55, 0.62, 1.0)

#: Lateral offset of each hip joint centre as a fraction of hip breadth:
#: hip centres sit about half a hip breadth apart (engineering estimate).
HIP_CENTRE_FRACTION = 0.25
#: Hand thickness at the metacarpals [m] (UNVERIFIED; not in ANSUR II).
HAND_THICKNESS = 0.03


class Servo(NamedTuple):
    """Posture servo of one joint kind (doffsim choices, not a muscle model).

    Attributes:
        kp: Stiffness [N·m/rad] or [N/m] for the root slides.
        force: Torque [N·m] or force [N] limit: order of magnitude of adult
            maximal voluntary strength.
        damping: Passive joint damping [N·m·s/rad] or [N·s/m].
    """

    kp: float
    force: float
    damping: float


SERVOS = {
    "root_x": Servo(5000.0, 1000.0, 50.0),
    "root_y": Servo(5000.0, 1000.0, 50.0),
    "root_z": Servo(10000.0, 2000.0, 50.0),
    "root_yaw": Servo(500.0, 200.0, 10.0),
    "lumbar": Servo(600.0, 250.0, 5.0),
    "neck": Servo(60.0, 40.0, 0.5),
    "shoulder": Servo(150.0, 80.0, 1.0),
    "elbow": Servo(100.0, 70.0, 0.5),
    "wrist": Servo(15.0, 15.0, 0.05),
    "hip": Servo(500.0, 250.0, 2.0),
    "knee": Servo(400.0, 250.0, 2.0),
    "ankle": Servo(200.0, 150.0, 1.0),
}


def _servo(joint: str) -> Servo:
    if joint in SERVOS:
        return SERVOS[joint]
    return SERVOS[names.joint_kind(joint).split("_")[0]]


# Geometry helpers -----------------------------------------------------------


class _Classes(NamedTuple):
    """The human's default classes (Menagerie: visual group 2, collision group 3)."""

    visual: mujoco.MjsDefault
    collision: mujoco.MjsDefault


def _add_defaults(spec: mujoco.MjSpec) -> _Classes:
    top = spec.add_default("human", spec.default)
    top.joint.armature = 0.01  # numerical: steadies the light hand and foot at dt = 2 ms
    visual = spec.add_default("human_visual", top)
    visual.geom.group = 2
    visual.geom.contype = 0
    visual.geom.conaffinity = 0
    visual.geom.density = 0.0
    collision = spec.add_default("human_collision", top)
    collision.geom.group = 3
    collision.geom.contype = contacts.HUMAN
    collision.geom.conaffinity = contacts.affinity(contacts.HUMAN)
    collision.geom.density = 0.0
    collision.geom.rgba = [0.5, 0.9, 0.5, 0.4]
    collision.geom.friction = [1.0, 0.005, 0.0001]
    # Stiff contacts keep worn PPE within 2 mm of the skin (STACK_NOTES.md).
    collision.geom.solref = [0.005, 1.0]
    collision.geom.solimp = [0.95, 0.99, 0.001, 0.5, 2.0]
    return _Classes(visual, collision)


def _shape(
    body: mujoco.MjsBody,
    classes: _Classes,
    rgba: tuple[float, ...] | None = SKIN_RGBA,
    collide: bool = True,
    **kwargs,
) -> None:
    """Adds one shape as a visual geom and, unless ``collide`` is False, a collision geom."""
    if collide:
        body.add_geom(default=classes.collision, **kwargs)
    if rgba is not None:
        body.add_geom(default=classes.visual, rgba=list(rgba), **kwargs)


# Inertia ----------------------------------------------------------------------


def _segment_inertial(
    body: mujoco.MjsBody,
    anthro: Anthropometry,
    segment: str,
    origin: np.ndarray,
    direction: np.ndarray,
    length: float,
) -> None:
    """Sets a body's inertial from de Leva's fractions along a segment axis.

    Args:
        body: The body to set.
        anthro: The subject (mass, sex).
        segment: Row of segment_inertia.csv.
        origin: Segment origin in the body frame [m] (de Leva's first landmark).
        direction: Unit vector from the origin to the other end.
        length: Segment length [m].
    """
    p = segment_inertia(anthro.sex_code)[segment]
    mass = p.mass_fraction * anthro.mass
    com = origin + p.com_fraction * length * direction
    # Long axis along `direction`; the two others share the sagittal and
    # transverse radii (x: antero-posterior, y: medio-lateral for a vertical
    # segment).
    inertia = mass * (length * np.array([p.rg_sagittal, p.rg_transverse, p.rg_longitudinal])) ** 2
    axis = int(np.argmax(np.abs(direction)))
    order = {0: [2, 1, 0], 1: [0, 2, 1], 2: [0, 1, 2]}[axis]
    body.explicitinertial = True
    body.mass = mass
    body.ipos = com.tolist()
    body.inertia = inertia[order].tolist()


def _trunk_inertial(
    body: mujoco.MjsBody, anthro: Anthropometry, bottom_z: float, top_z: float
) -> None:
    """Torso = de Leva's upper + middle trunk, combined by the parallel-axis rule.

    Args:
        body: The torso body.
        anthro: The subject.
        bottom_z: Height of the omphalion (bottom of the middle trunk) in the body frame [m].
        top_z: Height of the suprasternale (top of the upper trunk) [m].
    """
    params = segment_inertia(anthro.sex_code)
    upper, middle = params["upper_trunk"], params["middle_trunk"]
    # de Leva's reference lengths (M 170.7 + 215.5 mm, F 142.5 + 205.3 mm)
    # split the suprasternale-omphalion span.
    share = {"M": 170.7 / (170.7 + 215.5), "F": 142.5 / (142.5 + 205.3)}[anthro.sex_code]
    span = top_z - bottom_z
    parts = []
    for p, seg_top, seg_len in (
        (upper, top_z, share * span),
        (middle, top_z - share * span, (1 - share) * span),
    ):
        m = p.mass_fraction * anthro.mass
        z = seg_top - p.com_fraction * seg_len
        i = m * (seg_len * np.array([p.rg_sagittal, p.rg_transverse, p.rg_longitudinal])) ** 2
        parts.append((m, z, i))
    mass = sum(m for m, _, _ in parts)
    z_com = sum(m * z for m, z, _ in parts) / mass
    inertia = sum(i + m * (z - z_com) ** 2 * np.array([1.0, 1.0, 0.0]) for m, z, i in parts)
    body.explicitinertial = True
    body.mass = mass
    body.ipos = [0.0, 0.0, z_com]
    body.inertia = inertia.tolist()


# Joints and actuators ----------------------------------------------------------


class _Build(NamedTuple):
    """What every part builder needs."""

    spec: mujoco.MjSpec
    a: Anthropometry
    classes: _Classes


def _position_actuator(
    spec: mujoco.MjSpec, joint: str, servo: Servo, ctrlrange: tuple[float, float]
) -> None:
    act = spec.add_actuator(name=joint, target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    act.set_to_position(kp=servo.kp, dampratio=1.0)
    act.ctrlrange = list(ctrlrange)
    act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    act.forcerange = [-servo.force, servo.force]
    act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE


def _hinge(b: _Build, body: mujoco.MjsBody, name: str, axis: tuple[float, ...]) -> None:
    """A hinge with the range of joint_ranges.csv and its posture servo."""
    rng = joint_ranges()[names.joint_kind(name)]
    servo = _servo(name)
    body.add_joint(
        name=name,
        type=_HINGE,
        axis=list(axis),
        range=[rng.lower, rng.upper],
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        damping=servo.damping,
    )
    _position_actuator(b.spec, name, servo, (rng.lower, rng.upper))



_DOWN = np.array([0.0, 0.0, -1.0])


# Body parts -------------------------------------------------------------------


def _add_pelvis(b: _Build, parent: mujoco.MjsBody) -> mujoco.MjsBody:
    a = b.a
    pelvis = parent.add_body(name="pelvis", pos=[0.0, 0.0, a.hip_height], gravcomp=1.0)
    for name, axis in (("root_x", (1, 0, 0)), ("root_y", (0, 1, 0)), ("root_z", (0, 0, 1))):
        servo = SERVOS[name]
        pelvis.add_joint(
            name=name,
            type=_SLIDE,
            axis=list(axis),
            range=list(ROOT_RANGES[name]),
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            damping=servo.damping,
        )
        _position_actuator(b.spec, name, servo, ROOT_RANGES[name])
    servo = SERVOS["root_yaw"]
    pelvis.add_joint(
        name="root_yaw",
        type=_HINGE,
        axis=[0, 0, 1],
        range=list(ROOT_RANGES["root_yaw"]),
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        damping=servo.damping,
    )
    _position_actuator(b.spec, "root_yaw", servo, ROOT_RANGES["root_yaw"])
    pelvis.add_site(
        name=names.STANCE_SITE, pos=[0.0, 0.0, -a.hip_height], size=[0.01, 0, 0], group=4
    )
    # A capsule across the hips, from the hip joints to the lumbar joint; 0.9
    # of the hip breadth wide, so the hanging forearms clear it (the hip
    # breadth is measured over the trochanters, below the forearms).
    r = 0.5 * 0.9 * a.waist_depth
    half = max(0.5 * 0.9 * a.hip_breadth - r, 0.005)
    z = 0.5 * a.pelvis_height
    _shape(
        pelvis,
        b.classes,
        SCRUBS_RGBA,
        type=_CAPSULE,
        fromto=[0, -half, z, 0, half, z],
        size=[r, 0, 0],
    )
    _segment_inertial(
        pelvis, a, "lower_trunk", np.array([0.0, 0.0, a.pelvis_height]), _DOWN, a.pelvis_height
    )
    return pelvis


def _add_torso(b: _Build, pelvis: mujoco.MjsBody) -> mujoco.MjsBody:
    a = b.a
    torso = pelvis.add_body(name="torso", pos=[0.0, 0.0, a.pelvis_height], gravcomp=1.0)
    _hinge(b, torso, "lumbar_flexion", (0, 1, 0))
    _hinge(b, torso, "lumbar_lateral", (-1, 0, 0))
    _hinge(b, torso, "lumbar_twist", (0, 0, 1))

    shoulder_z = a.trunk_length - a.pelvis_height  # acromion above the lumbar joint
    # Waist just above the lumbar joint (the omphalion is within 1 cm of the
    # iliocristale height in ANSUR II); chest at the nipples, 0.10 H below the
    # acromion (Winter: 0.818 H and 0.720 H); the upper chest half-way.
    waist_z = 0.03 * a.stature / 1.75
    chest_z = shoulder_z - 0.10 * a.stature
    for breadth, depth, z in (
        (a.waist_breadth, a.waist_depth, waist_z),
        (a.chest_breadth, 0.95 * a.chest_depth, 0.5 * (waist_z + chest_z)),
        (a.chest_breadth, a.chest_depth, chest_z),
    ):
        r = 0.5 * depth
        half = max(0.5 * breadth - r, 0.005)
        _shape(
            torso,
            b.classes,
            rgba=None,
            type=_CAPSULE,
            fromto=[0, -half, z, 0, half, z],
            size=[r, 0, 0],
        )
    # One ellipsoid shows the trunk (the capsules above collide).
    _shape(
        torso,
        b.classes,
        SCRUBS_RGBA,
        collide=False,
        type=_ELLIPSOID,
        pos=[0, 0, 0.5 * (waist_z + chest_z) + 0.02],
        size=[
            0.5 * a.chest_depth,
            0.5 * max(a.chest_breadth, a.waist_breadth) + 0.01,
            0.5 * (chest_z - waist_z) + 0.5 * a.chest_depth,
        ],
    )
    # Shoulder girdle from acromion to acromion (straps, loops and lapels rest
    # on it); radius about the deltoid's thickness.
    r_girdle = 0.055 * a.stature / 1.75
    girdle_z = shoulder_z - 0.6 * r_girdle
    y_end = 0.5 * a.shoulder_breadth - 0.02
    _shape(
        torso,
        b.classes,
        SCRUBS_RGBA,
        type=_CAPSULE,
        fromto=[-0.01, -y_end, girdle_z, -0.01, y_end, girdle_z],
        size=[r_girdle, 0, 0],
    )
    # Neck: from the shoulders to just under the head joint.
    neck_r = a.neck_circumference / (2 * math.pi)
    head_z = shoulder_z + a.shoulder_to_neck_base + a.neck_length
    _shape(
        torso,
        b.classes,
        type=_CAPSULE,
        fromto=[-0.01, 0, shoulder_z, -0.005, 0, head_z - 0.5 * neck_r],
        size=[neck_r, 0, 0],
    )
    # The suprasternale and the acromion stand at nearly the same height
    # (ANSUR II: 0.819 H and 0.820 H).
    _trunk_inertial(torso, a, bottom_z=0.0, top_z=shoulder_z)
    return torso


def _add_head(b: _Build, torso: mujoco.MjsBody) -> None:
    a = b.a
    head_z = a.trunk_length - a.pelvis_height + a.shoulder_to_neck_base + a.neck_length
    head = torso.add_body(name="head", pos=[0.0, 0.0, head_z], gravcomp=1.0)
    _hinge(b, head, "neck_flexion", (0, 1, 0))
    _hinge(b, head, "neck_lateral", (-1, 0, 0))
    _hinge(b, head, "neck_twist", (0, 0, 1))

    # Head frame: origin at the head joint, HEAD_JOINT_BELOW_TRAGION below the
    # ear canal and at its depth. The sex's face template (mean head) is
    # scaled by the subject's head length (x), breadth (y) and height (z).
    template = face_landmarks(a.sex_code)
    length, breadth, height = _MEAN_HEAD[a.sex_code]
    sx, sy, sz = a.head_length / length, a.head_breadth / breadth, a.head_height / height
    vertex_z = HEAD_JOINT_BELOW_TRAGION + a.vertex_to_tragion
    tragion_x = template["ear_left"][0] * sx

    def landmark(name: str) -> np.ndarray:
        x, y, z = template[name]
        return np.array([x * sx - tragion_x, y * sy, vertex_z + z * sz])

    sellion = landmark("sellion")
    # Cranium: glabella 8 mm ahead of the sellion (engineering estimate), the
    # head length back to the opisthocranion, the head breadth wide.
    glabella_x = sellion[0] + 0.008
    back_x = glabella_x - a.head_length
    centre_x = 0.5 * (glabella_x + back_x)
    r = 0.5 * a.head_breadth
    cz = vertex_z - r
    _shape(
        head,
        b.classes,
        rgba=None,
        type=_CAPSULE,
        fromto=[back_x + r, 0, cz, glabella_x - r, 0, cz],
        size=[r, 0, 0],
    )
    _shape(
        head,
        b.classes,
        collide=False,
        type=_ELLIPSOID,
        pos=[centre_x, 0, cz - 0.01],
        size=[0.5 * a.head_length, r, r + 0.01],
    )
    # Lower face: cheekbones (a capsule across the face, bizygomatic breadth
    # = 0.925 head breadth in ANSUR II means, 142.6/154.3 M, 133.8/147.8 F),
    # the jaw (a capsule across the chin, bigonial breadth, HUMAN_DATA 4c) and
    # the nose from the sellion to its tip.
    chin_z = sellion[2] - a.face_length
    cheek_r = 0.035 * sz
    cheek_half = max(0.5 * 0.925 * a.head_breadth - cheek_r, 0.005)
    cheek_x = sellion[0] - 0.02 - cheek_r
    cheek_z = landmark("nose_tip")[2]
    _shape(
        head,
        b.classes,
        type=_CAPSULE,
        fromto=[cheek_x, -cheek_half, cheek_z, cheek_x, cheek_half, cheek_z],
        size=[cheek_r, 0, 0],
    )
    jaw_r = 0.04 * sz
    jaw_half = max(0.5 * _BIGONIAL[a.sex_code] * sy - jaw_r, 0.005)
    jaw_x = sellion[0] - 0.005 - jaw_r
    jaw_z = chin_z + jaw_r
    _shape(
        head,
        b.classes,
        type=_CAPSULE,
        fromto=[jaw_x, -jaw_half, jaw_z, jaw_x, jaw_half, jaw_z],
        size=[jaw_r, 0, 0],
    )
    # The jaw's sides, from the chin back to the angle of the jaw under the ear.
    for y in (-jaw_half, jaw_half):
        _shape(
            head,
            b.classes,
            type=_CAPSULE,
            fromto=[jaw_x, y, jaw_z, 0.0, 0.9 * y, cheek_z - 0.01],
            size=[0.8 * jaw_r, 0, 0],
        )
    nose_r = 0.011
    tip = landmark("nose_tip")
    _shape(
        head,
        b.classes,
        type=_CAPSULE,
        fromto=[*(sellion + np.array([-0.004, 0, -0.01])), *(tip + np.array([-nose_r, 0, 0.004]))],
        size=[nose_r, 0, 0],
    )
    for name in names.FACE_POINTS:
        head.add_site(
            name=name,
            pos=landmark(name).tolist(),
            size=[0.004, 0, 0],
            rgba=[0.9, 0.1, 0.1, 1],
            group=4,
        )
    head.add_site(name="sellion", pos=sellion.tolist(), size=[0.004, 0, 0], group=4)
    head.add_site(name="vertex", pos=[centre_x, 0, vertex_z], size=[0.004, 0, 0], group=4)
    _segment_inertial(
        head, a, "head", np.array([centre_x, 0.0, vertex_z]), _DOWN, vertex_z - chin_z
    )


#: Mean head length, breadth and height (vertex–menton) of each sex [m]: the
#: head that face_landmarks.csv describes (ANSUR II; HUMAN_DATA.md 4a, 4d).
_MEAN_HEAD = {"M": (0.1995, 0.1543, 0.2314), "F": (0.1898, 0.1478, 0.2174)}
#: Bigonial (jaw) breadth [m], HUMAN_DATA.md 4c (Farkas-type survey; secondary).
_BIGONIAL = {"M": 0.1066, "F": 0.0968}


def _add_arm(b: _Build, torso: mujoco.MjsBody, side: str) -> None:
    a = b.a
    s = 1.0 if side == "left" else -1.0
    upper = torso.add_body(
        name=f"{side}_upper_arm",
        pos=[0.0, s * 0.5 * a.shoulder_breadth, a.trunk_length - a.pelvis_height],
        gravcomp=1.0,
    )
    _hinge(b, upper, f"{side}_shoulder_flexion", (0, -1, 0))
    _hinge(b, upper, f"{side}_shoulder_abduction", (s, 0, 0))
    _hinge(b, upper, f"{side}_shoulder_rotation", (0, 0, -s))
    # Radii: 0.9 (upper arm) and 0.85 (forearm) of the flexed circumference's
    # radius, for the relaxed limb.
    r_upper = 0.9 * a.upper_arm_circumference / (2 * math.pi)
    _shape(
        upper,
        b.classes,
        SCRUBS_RGBA,
        type=_CAPSULE,
        fromto=[0, 0, -0.02, 0, 0, -a.upper_arm_length],
        size=[r_upper, 0, 0],
    )
    _segment_inertial(upper, a, "upper_arm", np.zeros(3), _DOWN, a.upper_arm_length)

    fore = upper.add_body(name=f"{side}_forearm", pos=[0, 0, -a.upper_arm_length], gravcomp=1.0)
    _hinge(b, fore, f"{side}_elbow_flexion", (0, -1, 0))
    r_fore = 0.85 * a.forearm_circumference / (2 * math.pi)
    _shape(
        fore,
        b.classes,
        SCRUBS_RGBA,
        type=_CAPSULE,
        fromto=[0, 0, 0, 0, 0, -a.forearm_length + 0.01],
        size=[r_fore, 0, 0],
    )
    _segment_inertial(fore, a, "forearm", np.zeros(3), _DOWN, a.forearm_length)

    hand = fore.add_body(name=f"{side}_hand", pos=[0, 0, -a.forearm_length], gravcomp=1.0)
    # The palm faces the body (-y for the left hand), the thumb forward.
    _hinge(b, hand, f"{side}_wrist_flexion", (-s, 0, 0))
    _hinge(b, hand, f"{side}_wrist_deviation", (0, -1, 0))
    _shape(
        hand,
        b.classes,
        type=_BOX,
        pos=[0, 0, -0.5 * a.hand_length],
        size=[0.5 * a.hand_breadth, 0.5 * HAND_THICKNESS, 0.5 * a.hand_length],
    )
    _segment_inertial(hand, a, "hand", np.zeros(3), _DOWN, a.hand_length)
    palm_y = -s * 0.5 * HAND_THICKNESS  # on the palm surface
    points = {
        "wrist": [0.0, 0.0, 0.0],
        "palm": [0.0, palm_y, -0.4 * a.hand_length],
        "index_tip": [0.35 * a.hand_breadth, 0.0, -a.hand_length],
        "little_tip": [-0.35 * a.hand_breadth, 0.0, -0.85 * a.hand_length],
        "thumb_tip": [0.5 * a.hand_breadth + 0.01, palm_y, -0.55 * a.hand_length],
    }
    for kind, pos in points.items():
        hand.add_site(
            name=f"{side}_hand_{kind}",
            pos=pos,
            size=[0.004, 0, 0],
            rgba=[0.1, 0.3, 0.9, 1],
            group=4,
        )
    hand.add_site(
        name=names.grasp_site(side),
        pos=[0.0, 2 * palm_y, -0.45 * a.hand_length],
        size=[0.006, 0, 0],
        rgba=[0.1, 0.9, 0.1, 1],
        group=4,
    )


def _add_leg(b: _Build, pelvis: mujoco.MjsBody, side: str) -> None:
    a = b.a
    s = 1.0 if side == "left" else -1.0
    thigh = pelvis.add_body(
        name=f"{side}_thigh", pos=[0, s * HIP_CENTRE_FRACTION * a.hip_breadth, 0], gravcomp=1.0
    )
    _hinge(b, thigh, f"{side}_hip_flexion", (0, -1, 0))
    # Radii: 0.85 of the circumference's radius (relaxed, non-circular limbs).
    r_thigh = 0.85 * a.thigh_circumference / (2 * math.pi)
    _shape(
        thigh,
        b.classes,
        SCRUBS_RGBA,
        type=_CAPSULE,
        fromto=[0, 0, -r_thigh, 0, 0, -a.thigh_length],
        size=[r_thigh, 0, 0],
    )
    _segment_inertial(thigh, a, "thigh", np.zeros(3), _DOWN, a.thigh_length)

    shank = thigh.add_body(name=f"{side}_shank", pos=[0, 0, -a.thigh_length], gravcomp=1.0)
    _hinge(b, shank, f"{side}_knee_flexion", (0, 1, 0))
    r_shank = 0.85 * a.calf_circumference / (2 * math.pi)
    _shape(
        shank,
        b.classes,
        SCRUBS_RGBA,
        type=_CAPSULE,
        fromto=[0, 0, -0.01, 0, 0, -a.shank_length + 0.02],
        size=[r_shank, 0, 0],
    )
    _segment_inertial(shank, a, "shank", np.zeros(3), _DOWN, a.shank_length)

    foot = shank.add_body(name=f"{side}_foot", pos=[0, 0, -a.shank_length], gravcomp=1.0)
    _hinge(b, foot, f"{side}_ankle_flexion", (0, -1, 0))
    heel_x = -ANKLE_FROM_HEEL_FRACTION * a.foot_length
    half = [0.5 * a.foot_length, 0.5 * a.foot_breadth, 0.5 * a.ankle_height]
    _shape(
        foot,
        b.classes,
        (0.2, 0.2, 0.22, 1.0),
        type=_BOX,
        pos=[heel_x + half[0], 0, -a.ankle_height + half[2]],
        size=half,
    )
    _segment_inertial(
        foot,
        a,
        "foot",
        np.array([heel_x, 0.0, -0.5 * a.ankle_height]),
        np.array([1.0, 0.0, 0.0]),
        a.foot_length,
    )


def build_human_spec(anthropometry: Anthropometry) -> mujoco.MjSpec:
    """Builds (does not compile) the human model for one subject.

    Args:
        anthropometry: The subject's body measurements.

    Returns:
        An MjSpec whose world body holds the body ``human``, standing upright
        with its stance frame at the origin, and a ``neutral`` keyframe (all
        joints at 0).

    Raises:
        InvalidValueError: If ``anthropometry`` is not an :class:`Anthropometry`.
    """
    if not isinstance(anthropometry, Anthropometry):
        raise InvalidValueError(
            f"anthropometry must be an Anthropometry, got {type(anthropometry).__name__}"
        )
    spec = mujoco.MjSpec()
    spec.modelname = "human"
    spec.compiler.degree = False
    spec.compiler.autolimits = True
    spec.option.timestep = 0.002
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    b = _Build(spec, anthropometry, _add_defaults(spec))
    root = spec.worldbody.add_body(name="human", childclass="human")
    pelvis = _add_pelvis(b, root)
    torso = _add_torso(b, pelvis)
    _add_head(b, torso)
    # Arms before legs: joints and servos then come in names.JOINTS order.
    for side in names.SIDES:
        _add_arm(b, torso, side)
    for side in names.SIDES:
        _add_leg(b, pelvis, side)
    spec.add_key(name="neutral")
    return spec


def build_human(anthropometry: Anthropometry) -> mujoco.MjModel:
    """Builds and compiles the human model for one subject (see build_human_spec)."""
    return build_human_spec(anthropometry).compile()
