"""Goggles: a curved lens frame seated on the face and an elastic strap behind the head.

Model (after the thesis, section 6.0.1, and STACK_NOTES.md):

* ``goggles`` (free body): the lens, a sector of a cylindrical shell made
  with trimesh (collision: coacd hulls), seated on the face by four small
  sphere pads, two on the brow and two on the cheekbones, found by casting
  rays at the subject's face.
* ``strap`` (child, a weak pitch hinge at the temples): lets the strap swing
  up over the back of the head.
* ``band`` (child, a sprung slide along the strap): the rigid band behind
  the head. Stretched around the back of the head while worn (~6 N); once
  it loses contact with the head the spring snaps it back to its lower limit.

Grasp sites: ``strap_back`` (middle of the band, the wearer's grip from
behind, CDC/WHO), ``frame_front`` (middle of the lens, for the suction
cup) and ``frame_side`` (the frame's side on the wearer's right, where a
hand holds the goggles up to the cup in the set-up step). Each site's z
axis points into the part (the approach direction).

Sizes: lens width = bizygomatic breadth (0.925 head breadth) + 20 mm; lens
height 55 mm at the mean head height; typical indirect-vent goggles weigh
60-100 g (UNVERIFIED): doffsim uses 80 g.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from doffsim.human.anthropometry import Anthropometry
from doffsim.ppe.fitting import HumanSurface
from doffsim.ppe.item import PpeDesign, box_inertia, new_item_spec, pose
from doffsim.ppe.meshes import add_mesh_part, curved_shell, decompose
from doffsim.validation import FrozenMap

NAME = "goggles"
LENS_RGBA = (0.75, 0.9, 1.0, 0.45)
FRAME_RGBA = (0.15, 0.45, 0.6, 1.0)
STRAP_RGBA = (0.1, 0.25, 0.4, 1.0)

#: Reference lens [m]: outer radius, half angle [rad], height, wall thickness.
#: Scaled per subject (x, y by face breadth, z by head height).
REF_RADIUS = 0.09
REF_HALF_ANGLE = 1.1
REF_HEIGHT = 0.055
REF_THICKNESS = 0.003
#: The set-up grip's angle in from the lens' end [rad] (on the frame beside
#: the eye, clear of the temple's strap hinge; UNVERIFIED).
FRAME_GRIP_INSET = 0.3
#: Mean head height and breadth of the reference head (ANSUR II male) [m].
REF_HEAD_HEIGHT = 0.2314
REF_FACE_BREADTH = 0.925 * 0.1543

PAD_RADIUS = 0.006  # [m], STACK_NOTES: 4 sphere pads, r 6 mm, friction 1.0
PAD_FRICTION = (1.0, 0.005, 0.0001)
STRAP_FRICTION = (0.3, 0.005, 0.0001)  # STACK_NOTES: band friction 0.3
BAND_RADIUS = 0.005  # [m], a 10 mm strap
#: Slide spring: 30 N/m, damping 1 N·s/m, rest length 0, range 0.04-0.40 m
#: (STACK_NOTES); ~6 N tension at the worn length of ~0.2 m.
STRAP_STIFFNESS = 30.0
STRAP_DAMPING = 1.0
STRAP_RANGE = (0.04, 0.40)
#: Pitch hinge at the temples: 0.05 N·m/rad (STACK_NOTES), +-100 deg.
HINGE_STIFFNESS = 0.05
HINGE_DAMPING = 0.002
MASS_FRAME = 0.080  # [kg]
MASS_STRAP = 0.002
MASS_BAND = 0.010
#: Lens front ahead of the nose at the lens' bottom edge [m].
NOSE_CLEARANCE = 0.008


def build_goggles(anthropometry: Anthropometry, surface: HumanSurface | None = None) -> PpeDesign:
    """Builds goggles fitted to one subject (worn pose in the head frame)."""
    surface = surface or HumanSurface(anthropometry)
    spec, classes = new_item_spec(NAME)

    # Size: scale the reference lens to the subject's face breadth and head height.
    s_xy = 0.925 * anthropometry.head_breadth / REF_FACE_BREADTH
    s_z = anthropometry.head_height / REF_HEAD_HEIGHT
    radius, height = REF_RADIUS * s_xy, REF_HEIGHT * s_z
    eye = surface.site("pupil_left", "head")
    centre_z = eye[2] - 0.004 * s_z  # the lens centre sits just below the pupils
    bottom_z = centre_z - 0.5 * height
    nose = surface.cast("head", [0.3, 0.0, bottom_z + 0.003], [-1.0, 0.0, 0.0])
    brow = surface.cast("head", [0.3, 0.0, centre_z + 0.3 * height], [-1.0, 0.0, 0.0])
    front_x = max(nose[0], brow[0]) + NOSE_CLEARANCE + REF_THICKNESS
    # Body frame: on the lens' cylinder axis, at the lens' mid-height.
    origin = np.array([front_x - radius, 0.0, centre_z])

    body = spec.worldbody.add_body(name=NAME)
    body.add_freejoint(name=f"{NAME}_free")
    lens = decompose(curved_shell(REF_RADIUS, REF_HALF_ANGLE, REF_HEIGHT, REF_THICKNESS))
    add_mesh_part(
        spec,
        body,
        "lens",
        lens,
        classes.visual,
        classes.collision,
        scale=(s_xy, s_xy, s_z),
        rgba=LENS_RGBA,
    )
    # Rim along the top and bottom edges (visual).
    for z in (-0.5 * height, 0.5 * height):
        for sign in (-1, 1):
            a0, a1 = 0.0, sign * REF_HALF_ANGLE
            p0 = [radius * math.cos(a0), radius * math.sin(a0), z]
            p1 = [radius * math.cos(a1), radius * math.sin(a1), z]
            body.add_geom(
                default=classes.visual,
                type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                fromto=[*p0, *p1],
                size=[0.003, 0, 0],
                rgba=list(FRAME_RGBA),
            )

    # Pads: where rays from in front of the face hit the brow and cheekbones.
    pads = []
    for y, dz in ((0.033, 0.3), (-0.033, 0.3), (0.042, -0.35), (-0.042, -0.35)):
        hit = surface.cast("head", [0.3, y * s_xy, centre_z + dz * height], [-1.0, 0.0, 0.0])
        centre = hit + np.array([PAD_RADIUS, 0.0, 0.0]) - origin
        pads.append(centre)
        body.add_geom(
            default=classes.collision,
            name=f"pad{len(pads)}",
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            pos=centre.tolist(),
            size=[PAD_RADIUS, 0, 0],
            friction=list(PAD_FRICTION),
        )
        # Foam seal from the pad forward to the lens (visual).
        lens_x = math.sqrt(max(radius**2 - centre[1] ** 2, 0.0)) - REF_THICKNESS * s_xy
        body.add_geom(
            default=classes.visual,
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[*centre, lens_x, centre[1], centre[2]],
            size=[PAD_RADIUS, 0, 0],
            rgba=list(FRAME_RGBA),
        )
    body.explicitinertial = True
    body.mass = MASS_FRAME
    body.ipos = [radius * 0.85, 0.0, 0.0]
    body.inertia = box_inertia(MASS_FRAME, [0.05, 2 * radius * math.sin(REF_HALF_ANGLE), height])
    body.add_site(
        name="frame_front",
        pos=[radius, 0.0, 0.0],
        size=[0.005, 0, 0],
        xyaxes=[0, 1, 0, 0, 0, -1],
        group=4,
    )  # z axis along -x: into the lens
    # The hand's grip for the set-up step: the frame's lower edge at its side
    # on the wearer's right, where a hand holds the goggles up to the cup.
    u = -(REF_HALF_ANGLE - FRAME_GRIP_INSET)
    radial = np.array([math.cos(u), math.sin(u), 0.0])
    tangent = np.array([-math.sin(u), math.cos(u), 0.0])
    body.add_site(
        name="frame_side",
        pos=(radius * radial - [0.0, 0.0, 0.5 * height]).tolist(),
        size=[0.005, 0, 0],
        xyaxes=[*tangent, *(-radial)],
        group=4,
    )  # z axis up: into the frame's lower edge from below

    # Strap: hinge on the line through the lens' two ends (the temples).
    temple_x = radius * math.cos(REF_HALF_ANGLE)
    strap = body.add_body(name="strap", pos=[temple_x, 0.0, 0.0])
    strap.add_joint(
        name="strap_pitch",
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=[0, 1, 0],
        range=[-math.radians(100), math.radians(100)],
        stiffness=HINGE_STIFFNESS,
        damping=HINGE_DAMPING,
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
    )
    strap.explicitinertial = True
    strap.mass = MASS_STRAP
    strap.inertia = [1e-7, 1e-7, 1e-7]

    # Worn band: on the back of the head at the cranium's widest level.
    half_band = 0.36 * anthropometry.head_breadth
    pivot_head = origin + np.array([temple_x, 0.0, 0.0])
    band_z = pivot_head[2] + 0.6 * (anthropometry.head_breadth / 2)
    back = surface.cast("head", [-0.4, 0.0, band_z], [1.0, 0.0, 0.0])
    band_head = back - np.array([BAND_RADIUS, 0.0, 0.0])
    offset = band_head - pivot_head  # points backward (and up)
    length = float(np.hypot(offset[0], offset[2]))
    pitch = math.atan2(offset[2], -offset[0])  # rotation about +y raising -x

    band = strap.add_body(name="band")
    band.add_joint(
        name="strap_length",
        type=mujoco.mjtJoint.mjJNT_SLIDE,
        axis=[-1, 0, 0],
        range=list(STRAP_RANGE),
        stiffness=STRAP_STIFFNESS,
        springref=0.0,
        damping=STRAP_DAMPING,
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
    )
    band.add_geom(
        default=classes.collision,
        name="band",
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[0, -half_band, 0, 0, half_band, 0],
        size=[BAND_RADIUS, 0, 0],
        friction=list(STRAP_FRICTION),
    )
    band.add_geom(
        default=classes.visual,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.002, half_band, 0.01],
        rgba=list(STRAP_RGBA),
    )
    band.explicitinertial = True
    band.mass = MASS_BAND
    band.inertia = box_inertia(MASS_BAND, [0.004, 2 * half_band, 0.02])
    band.add_site(
        name="strap_back",
        pos=[-BAND_RADIUS, 0.0, 0.0],
        size=[0.005, 0, 0],
        xyaxes=[0, 1, 0, 0, 0, 1],
        group=4,
    )  # z axis along +x: into the band

    return PpeDesign(
        name=NAME,
        spec=spec,
        anchor="head",
        T_anchor_item=pose(origin),
        joint_qpos=FrozenMap({"strap_pitch": pitch, "strap_length": length}),
        grasp_sites=FrozenMap({"strap_back": "hand", "frame_front": "suction",
                                "frame_side": "hand"}),
        strap_joint="strap_length",
    )
