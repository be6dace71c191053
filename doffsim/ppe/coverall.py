"""Coverall: a torso shell that opens at a front zipper, sleeves and legs that slide off.

Model (after the thesis, section 6.0.1: PPE as articulated rigid bodies, and
STACK_NOTES.md). A Tyvek-type coverall with a front zipper from the sternal
notch to the crotch, in eleven rigid pieces:

* ``coverall`` (free body, the root): the back panel, the yoke over the
  shoulder girdle and the back of the collar. It rests on the shoulder crests
  on two sphere pads and on the upper back on two more, placed by ray casts,
  and it is held there by contact and by the two sleeve ties below.
* ``front_left``, ``front_right``: the front halves, each on a vertical
  hinge at its side seam, so that once unzipped they swing open like doors
  when the lapels are pulled. Each rests on the chest on a sphere pad.
  Zipped, three ``connect`` ties between the halves along the front midline
  (``zipper_top``, ``zipper_middle``, ``zipper_bottom``) lock both hinges.
* ``<side>_sleeve_upper`` / ``<side>_sleeve_lower``: mounted in the
  upper-arm / forearm subtree on slide joints along the limb (damping 2,
  frictionloss 2 N, STACK_NOTES: never jams, clears with a 5 N pull), at 0
  when worn. A joint equality (``<side>_sleeve_seam``) moves the two pieces
  of a sleeve together. The end of travel, with the sleeve's top past the
  fingertips, is "sleeve off" (:func:`coverall_state`).
* ``<side>_leg_upper`` / ``<side>_leg_lower``: the same on the thigh and the
  shank (``<side>_leg_seam``); at the end of travel the hem is past the sole.

Sleeve ties: each upper sleeve is tied to the root (``sleeve_left``,
``sleeve_right``, released above :data:`SLEEVE_TIE_THRESHOLD` by
``TieMonitor``) at the shoulder joint centre, which is the upper-arm body's
origin. No shoulder hinge moves that point, so the tie never fights the arm.
It holds the shell to the torso there and locks the sleeve's slide while the
garment sits on the shoulders (a sleeve cannot be pulled off a worn coverall
before the seam gives way or the tie is released). The legs are not tied to
the shell: a tie at the hip would fight the lumbar joint, because the shell
rides on the torso and the legs on the pelvis.

Contacts: sleeves and legs are hollow tubes around the limbs that carry them,
so they are drawn only (no collision). The shell's pads touch the person. The
panels collide through coacd hulls over the front and back of the trunk,
20 mm off the skin, so they meet the person only when the garment is pushed.
The panels' sides, where the arms hang, do not collide.

Zipper: :func:`open_zipper` is the named event that opens it from the top, as
far as the pull has been drawn. The ties also part under a large force
(:data:`ZIPPER_TIE_THRESHOLD`). ``zipper_bottom`` is a marker site at the
crotch end of the zipper, where the wearer's hand stops.

Grasp sites, each with its z axis into the part: ``lapel_left`` and
``lapel_right`` (the front of the collar, for the two parallel grippers,
Table 7.1), ``shoulder_left`` and ``shoulder_right`` (front of the yoke at
the shoulders), ``zipper_pull`` (for the wearer's hand), and
``cuff_left`` and ``cuff_right`` (the sleeve cuffs, pulled to draw the
sleeves off).

Sizes: the shell's section is an ellipse around the trunk. Its breadth is
half the largest of the chest, waist and hip breadths + 20 mm. Its depth is
the least that keeps every ray hit on the trunk (above the lumbar joint)
20 mm inside. Its height runs from the crotch to the shoulder girdle's axis,
and it narrows over the upper chest (never closer than 8 mm to the skin). The
reference hulls (coacd, once, cached) are scaled per subject. The visual
panels follow the subject's fitted profile: they need no decomposition. The
tubes have the limb's radius (ray casts) + 12 mm (sleeves) or 15 mm (legs)
and the segment lengths. Mass: typical Tyvek coveralls weigh 150-250 g
(UNVERIFIED); doffsim uses 200 g, split over the pieces below (estimates).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from typing import NamedTuple

import mujoco
import numpy as np
import trimesh

from doffsim.errors import InvalidValueError, ModelError
from doffsim.human.anthropometry import Anthropometry
from doffsim.ppe.fitting import HumanSurface
from doffsim.ppe.item import Mount, PpeClasses, PpeDesign, Tie, box_inertia, new_item_spec, pose
from doffsim.ppe.meshes import decompose
from doffsim.validation import FrozenMap

NAME = "coverall"
SIDES = ("left", "right")
TYVEK_RGBA = (0.95, 0.96, 0.97, 1.0)
ELASTIC_RGBA = (0.82, 0.84, 0.88, 1.0)
ZIPPER_RGBA = (0.25, 0.27, 0.30, 1.0)

# Masses [kg]: 200 g in all (typical Tyvek coverall 150-250 g, UNVERIFIED),
# split roughly by fabric area (estimates).
MASS_BACK = 0.060  # back panel, yoke, back of the collar
MASS_FRONT = 0.025  # each front half
MASS_SLEEVE_UPPER = 0.012
MASS_SLEEVE_LOWER = 0.008
MASS_LEG_UPPER = 0.017
MASS_LEG_LOWER = 0.008

# Fit [m] (estimates: a coverall is worn loose over scrubs).
SHELL_CLEARANCE = 0.020  # colliding panel (hull) to the trunk
VISUAL_CLEARANCE = 0.008  # drawn panel to the trunk where it narrows
SLEEVE_CLEARANCE = 0.012  # sleeve tube around the arm's collision capsule
LEG_CLEARANCE = 0.015
YOKE_CLEARANCE = 0.012  # yoke capsule around the shoulder girdle
COLLAR_CLEARANCE = 0.012
COLLAR_HEIGHT = 0.045  # collar top above the shoulder joints
CROTCH_BELOW_HIP = 0.03  # shell's lower edge below the hip joint centres
THIGH_TOP_ABOVE_HIP = 0.06  # leg tube's top above the hip joint centre
CUFF_WIDTH = 0.02  # elastic cuff band at wrist and ankle
#: The upper sleeve's rounded top: its end this many radii below the
#: shoulder joint, so that it covers the arm's top but stays under the yoke.
SLEEVE_TOP_BELOW_JOINT = 0.4
#: The cuffs and hems reach past the wrist / ankle joint by this many limb
#: radii (over the top of the hand / the shoe).
HEM_OVERLAP = 0.8

PAD_RADIUS = 0.006  # [m], STACK_NOTES: small sphere pads seat items
PAD_FRICTION = (1.0, 0.005, 0.0001)  # STACK_NOTES: pads with friction 1.0
#: The shoulder pads are designed this deep in the skin [m]. A real coverall
#: hangs its sleeves and legs from the shoulders; here they ride on the limbs,
#: and the sleeve ties would otherwise carry most of the shell's weight,
#: leaving the pads touching at almost no force (they then lift off when a
#: gripper takes the weight of a front half). The preload presses each pad
#: with about 1.4 N against 0.9 N in each sleeve tie (measured; it stands in
#: for the missing weight, an estimate).
SHOULDER_PRELOAD = 0.0002

#: Sliding pieces: STACK_NOTES (damping 2 N·s/m, frictionloss 2 N).
SLIDE_DAMPING = 2.0
SLIDE_FRICTIONLOSS = 2.0
#: MuJoCo's friction loss is a soft constraint that creeps at about
#: g (1 - d) / d / b under a steady load (b = 2 / (dmax timeconst)): about
#: 9 mm/s at the default solref 0.02 and d = 0.9 (measured here). A hard
#: impedance (d = 0.99) and a 5 ms time constant bring it to ~0.3 mm/s.
SLIDE_SOLREF = (0.005, 1.0)
SLIDE_SOLIMP = (0.99, 0.99, 0.001, 0.5, 2.0)
#: Margin past the hand / foot at the end of travel, and the margin within
#: which a piece at the end of travel counts as off [m].
TRAVEL_MARGIN = 0.02
OFF_WITHIN = 0.01
#: The two pieces of a sleeve or leg move together (joint equality), as stiff
#: as the grasp welds (STACK_NOTES: solref 0.004 1).
SEAM_SOLREF = (0.004, 1.0)
SEAM_SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)

#: Front halves: vertical hinges at the side seams, closed at 0, open up to
#: 90 deg; a little damping for a limp fabric flap (estimate).
FRONT_RANGE = (-0.1, 0.5 * math.pi)
FRONT_DAMPING = 0.005  # [N·m·s/rad]

#: Ties [N] (estimates). A sleeve seam gives way when the coverall is peeled
#: off the shoulder or the sleeve is yanked (STACK_NOTES: a 30 N tie held at
#: 23 N and broke at 31 N); a zipper does not part under doffing loads.
SLEEVE_TIE_THRESHOLD = 20.0
ZIPPER_TIE_THRESHOLD = 80.0
#: Zipper ties, from the sternal notch (0) to the crotch (1), as fractions of
#: the zipper's length.
ZIPPER_TIES = ("zipper_top", "zipper_middle", "zipper_bottom")
ZIPPER_FRACTIONS = (0.05, 0.5, 0.95)

#: Reference panel [m]: the ellipse semi-axes of the trunk section, the height
#: from the crotch to the girdle axis and the wall thickness. The hulls are
#: decomposed at this size and scaled per subject.
REF_A = 0.15
REF_B = 0.20
REF_HEIGHT = 0.56
REF_THICKNESS = 0.003
#: Above this fraction of the height the section narrows in depth (over the
#: upper chest to the shoulders), to TOP_RATIO of its depth at the top.
NARROW_FROM = 0.78
TOP_RATIO = 0.4
#: Colliding parts of the panels: heights (fractions) and angles [rad] from
#: the front midline (front halves) or the back midline (back panel). They
#: cover the trunk above the lumbar joint and stay clear of the arms.
HULL_T = (0.38, 0.78)
HULL_FRONT_PHI = (0.05, 0.5)
HULL_BACK_HALF_PHI = 0.5
#: Ray directions [rad from +x] that measure the trunk's depth, front and back.
DEPTH_RAYS = (0.0, 0.3, -0.3, 0.6, -0.6)
#: Height fractions where the drawn panels follow the subject.
PROFILE_T = np.linspace(0.0, 1.0, 41)
#: Heights of the zipper's ends as fractions of the shell's height.
ZIPPER_T = (1.0, 0.03)
#: Height fraction and angle [rad] of the lapel grasp sites: on the upper
#: chest, 9-11 cm either side of the zipper. Closer (0.3 rad), the two Baxter
#: forearms collide when both grippers hold the lapels (measured).
LAPEL_T = 0.93
LAPEL_PHI = 0.5


# Meshes --------------------------------------------------------------------------


def narrowing(t: np.ndarray | float) -> np.ndarray:
    """Depth of the section at height fraction ``t`` relative to the trunk's (1 below NARROW_FROM).

    A quarter ellipse, from 1 at NARROW_FROM to TOP_RATIO at the top: the
    panel rounds over the upper chest like the chest itself.
    """
    s = np.clip((np.asarray(t, float) - NARROW_FROM) / (1.0 - NARROW_FROM), 0.0, 1.0)
    return np.sqrt(1.0 - s * s * (1.0 - TOP_RATIO**2))


def _grid_shell(outer: np.ndarray, inner: np.ndarray) -> trimesh.Trimesh:
    """A closed thin shell between two grids of points, each (n_t, n_phi, 3) [m].

    Rows run up (t), columns around (phi, counter-clockwise seen from above).
    """
    n_t, n_p, _ = outer.shape
    off = n_t * n_p

    def idx(layer: int, i: int, j: int) -> int:
        return layer * off + i * n_p + j

    faces = []
    for i in range(n_t - 1):
        for j in range(n_p - 1):
            a, b, c, d = idx(0, i, j), idx(0, i + 1, j), idx(0, i + 1, j + 1), idx(0, i, j + 1)
            faces += [[a, c, b], [a, d, c]]  # outer surface, facing out
            a, b, c, d = idx(1, i, j), idx(1, i + 1, j), idx(1, i + 1, j + 1), idx(1, i, j + 1)
            faces += [[a, b, c], [a, c, d]]  # inner surface, facing in
    # The four rims joining the two surfaces, each wound against its neighbours.
    rims = (
        ([(0, j) for j in range(n_p)], True),  # lower edge
        ([(n_t - 1, j) for j in range(n_p)], False),  # upper edge
        ([(i, 0) for i in range(n_t)], False),  # first side
        ([(i, n_p - 1) for i in range(n_t)], True),  # last side
    )
    for rim, flip in rims:
        for (i0, j0), (i1, j1) in itertools.pairwise(rim):
            a, b, c, d = idx(0, i0, j0), idx(0, i1, j1), idx(1, i1, j1), idx(1, i0, j0)
            faces += [[a, c, b], [a, d, c]] if flip else [[a, b, c], [a, c, d]]
    vertices = np.vstack([outer.reshape(-1, 3), inner.reshape(-1, 3)])
    mesh = trimesh.Trimesh(vertices, np.array(faces), process=True)
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def panel_mesh(
    phi: tuple[float, float],
    t: tuple[float, float] = (0.0, 1.0),
    depth: Callable[[float], float] | None = None,
    breadth: float = REF_B,
    height: float = REF_HEIGHT,
    thickness: float = REF_THICKNESS,
) -> trimesh.Trimesh:
    """A sector of the shell: angles ``phi`` [rad] from +x, height fractions ``t``.

    The frame is on the shell's axis at its lower edge (the crotch), x
    forward, z up. At height fraction u the outer surface is the ellipse of
    semi-axes (depth(u), breadth) at z = u * height; the wall is ``thickness``
    thick. The default is the reference panel (REF_A narrowed).

    Args:
        phi: First and last angle [rad].
        t: Lowest and highest height fraction.
        depth: Depth semi-axis [m] as a function of the height fraction.
        breadth: Breadth semi-axis [m].
        height: Crotch to top [m].
        thickness: Wall thickness [m].
    """
    depth = depth or (lambda u: REF_A * float(narrowing(u)))
    ps = np.linspace(*phi, max(4, math.ceil(abs(phi[1] - phi[0]) / 0.06)) + 1)
    ts = np.linspace(*t, max(4, math.ceil(abs(t[1] - t[0]) / 0.025)) + 1)

    def grid(inset: float) -> np.ndarray:
        return np.array(
            [
                [
                    [(depth(u) - inset) * math.cos(p), (breadth - inset) * math.sin(p), u * height]
                    for p in ps
                ]
                for u in ts
            ]
        )

    return _grid_shell(grid(0.0), grid(thickness))


# Fitting ---------------------------------------------------------------------------


class _Fit(NamedTuple):
    """What the builder measures on the subject, in the torso frame [m].

    Attributes:
        shoulders: Left and right shoulder joint centres, (2, 3).
        crest: Top of the shoulder girdle (x, z) at the pads' |y| (third value).
        girdle: Axis (x, z) and radius of the shoulder girdle.
        neck: Centre x and radius of the neck at the collar.
        hip_z: Height of the hip joint centres.
        chest_z: Nipple height.
        radii: Limb collision radius by body name.
    """

    shoulders: np.ndarray
    crest: tuple[float, float, float]
    girdle: tuple[float, float, float]
    neck: tuple[float, float]
    hip_z: float
    chest_z: float
    radii: dict


def _in_torso(surface: HumanSurface, body: str) -> np.ndarray:
    """A human body's origin in the torso frame [m]."""
    T = np.linalg.inv(surface.pose("torso")) @ surface.pose(body)
    return T[:3, 3]


def _thickness(surface: HumanSurface, y: float, z: float) -> tuple[float, float]:
    """Front and back x of the trunk at (y, z) by two horizontal rays [m]."""
    front = surface.cast("torso", [0.5, y, z], [-1.0, 0.0, 0.0])[0]
    back = surface.cast("torso", [-0.5, y, z], [1.0, 0.0, 0.0])[0]
    return float(front), float(back)


def _measure(a: Anthropometry, surface: HumanSurface) -> _Fit:
    shoulders = np.array([_in_torso(surface, f"{s}_upper_arm") for s in SIDES])
    shoulder_z = float(shoulders[:, 2].mean())
    front, back = _thickness(surface, 0.0, shoulder_z + 0.02)
    neck_x, neck_r = 0.5 * (front + back), 0.5 * (front - back)
    # Pads on the shoulder crests, between the neck and the shoulder joints.
    pad_y = neck_r + 0.4 * (abs(shoulders[0, 1]) - neck_r)
    tops = [
        (x, surface.cast("torso", [x, pad_y, shoulder_z + 0.3], [0.0, 0.0, -1.0])[2])
        for x in np.linspace(-0.04, 0.04, 17)
    ]
    crest_x, crest_z = max(tops, key=lambda p: p[1])
    # The girdle's section: the circle through the crest and the two points
    # 20 mm below it (chord half-width w, sagitta d: r = (w² + d²) / 2d).
    d = 0.02
    front, back = _thickness(surface, pad_y, crest_z - d)
    w = 0.5 * (front - back)
    girdle_r = (w * w + d * d) / (2.0 * d)
    if not (0.0 < neck_r < 0.15 and 0.0 < girdle_r < 0.15):
        raise ModelError(
            f"coverall fitting failed: neck radius {neck_r:.3f} m, shoulder girdle radius "
            f"{girdle_r:.3f} m (expected 0-0.15 m)"
        )
    radii = {}
    for side in SIDES:
        for part, length in (
            ("upper_arm", a.upper_arm_length),
            ("forearm", a.forearm_length),
            ("thigh", a.thigh_length),
            ("shank", a.shank_length),
        ):
            body = f"{side}_{part}"
            radii[body] = float(surface.cast(body, [0.5, 0, -0.5 * length], [-1, 0, 0])[0])
    return _Fit(
        shoulders=shoulders,
        crest=(float(crest_x), float(crest_z), float(pad_y)),
        girdle=(0.5 * (front + back), float(crest_z - girdle_r), float(girdle_r)),
        neck=(float(neck_x), float(neck_r)),
        hip_z=float(_in_torso(surface, "left_thigh")[2]),
        chest_z=shoulder_z - 0.10 * a.stature,  # nipples 0.10 H below the acromion (Winter)
        radii=radii,
    )


def _depth_needed(
    surface: HumanSurface, z: float, back: bool, breadth: float, clearance: float
) -> float:
    """The least section depth [m] that keeps every ray hit ``clearance`` inside the ellipse.

    Rays toward the shell's axis at height ``z`` (torso frame) from the
    directions DEPTH_RAYS (front, or back if ``back``); the inner ellipse of
    semi-axes (depth - clearance, breadth - clearance) must contain each hit.

    Raises:
        ModelError: If the trunk is too broad for the shell at this height.
    """
    need = 0.0
    for phi in DEPTH_RAYS:
        angle = phi + (math.pi if back else 0.0)
        u = np.array([math.cos(angle), math.sin(angle), 0.0])
        try:
            hit = surface.cast("torso", 0.6 * u + [0.0, 0.0, z], -u)
        except ModelError:  # nothing at this height in this direction
            continue
        q = 1.0 - (abs(hit[1]) / (breadth - clearance)) ** 2
        if q < 0.05:
            raise ModelError(f"coverall fitting failed: the trunk at z = {z:.3f} m is too broad")
        need = max(need, clearance + abs(hit[0]) / math.sqrt(q))
    return need


class _Shell(NamedTuple):
    """The shell's size and placement (torso frame) [m].

    Attributes:
        origin: The root body's origin (midway between the shoulder joints).
        base: The shell frame (on its axis at the crotch).
        breadth: Section breadth semi-axis.
        height: Crotch to the top of the panels.
        depth_front: Depth of the colliding front panels.
        depth_back: Depth of the colliding back panel.
        front: Drawn front depth at PROFILE_T.
        back: Drawn back depth at PROFILE_T.
    """

    origin: np.ndarray
    base: np.ndarray
    breadth: float
    height: float
    depth_front: float
    depth_back: float
    front: np.ndarray
    back: np.ndarray

    def hull_scale(self, back: bool) -> tuple[float, float, float]:
        """Scale of the reference hulls for this subject."""
        depth = self.depth_back if back else self.depth_front
        return (depth / REF_A, self.breadth / REF_B, self.height / REF_HEIGHT)

    def depth(self, t: float, back: bool = False) -> float:
        """Drawn depth at height fraction ``t`` [m]."""
        return float(np.interp(t, PROFILE_T, self.back if back else self.front))

    def point(self, t: float, phi: float, out: float = 0.0) -> np.ndarray:
        """A point ``out`` outside the drawn outer surface, in the root frame [m]."""
        r = self.depth(t, math.cos(phi) < 0.0) + out
        p = np.array([r * math.cos(phi), (self.breadth + out) * math.sin(phi), t * self.height])
        return self.base + p - self.origin

    def panel(self, phi: tuple[float, float], back: bool) -> trimesh.Trimesh:
        """The drawn panel over ``phi`` [rad], in the shell frame."""
        return panel_mesh(
            phi, depth=lambda u: self.depth(u, back), breadth=self.breadth, height=self.height
        )


def _shell(a: Anthropometry, fit: _Fit, surface: HumanSurface) -> _Shell:
    origin = np.array([0.0, 0.0, float(fit.shoulders[:, 2].mean())])
    z_bottom = fit.hip_z - CROTCH_BELOW_HIP
    height = fit.girdle[1] - z_bottom
    breadth = 0.5 * max(a.chest_breadth, a.waist_breadth, a.hip_breadth) + SHELL_CLEARANCE
    hull_t = np.linspace(*HULL_T, 9)
    depths = {}
    for back in (False, True):
        hull = max(
            _depth_needed(surface, z_bottom + t * height, back, breadth, SHELL_CLEARANCE)
            for t in hull_t
        )
        drawn = [
            max(
                hull * float(narrowing(t)),
                _depth_needed(surface, z_bottom + t * height, back, breadth, VISUAL_CLEARANCE),
            )
            for t in PROFILE_T
        ]
        depths[back] = (hull, np.array(drawn))
    return _Shell(
        origin=origin,
        base=np.array([0.0, 0.0, z_bottom]),
        breadth=breadth,
        height=height,
        depth_front=depths[False][0],
        depth_back=depths[True][0],
        front=depths[False][1],
        back=depths[True][1],
    )


# Parts -----------------------------------------------------------------------------


def _touch(surface: HumanSurface, origin, direction) -> tuple[np.ndarray, np.ndarray]:
    """Where a ray hits the person, and the surface normal there (torso frame).

    The normal comes from two more rays 3 mm to the sides; it points back
    toward the ray's origin.
    """
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    u = np.cross(d, [0.0, 0.0, 1.0] if abs(d[2]) < 0.9 else [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(d, u)
    hit = surface.cast("torso", origin, d)
    p1 = surface.cast("torso", np.asarray(origin) + 0.003 * u, d)
    p2 = surface.cast("torso", np.asarray(origin) + 0.003 * v, d)
    normal = np.cross(p1 - hit, p2 - hit)
    normal /= np.linalg.norm(normal)
    return hit, normal if normal @ d < 0 else -normal


def _pad(
    body: mujoco.MjsBody, classes: PpeClasses, name: str, touch, frame, sink: float = 0.0
) -> None:
    """A sphere pad resting on the skin, ``sink`` [m] into it.

    Args:
        body: The item body that carries the pad.
        classes: The item's default classes.
        name: Geom name.
        touch: Skin point and outward normal in the torso frame (:func:`_touch`) [m].
        frame: The body's origin in the torso frame [m].
        sink: Depth of the pad in the skin as designed [m] (a preload).
    """
    hit, normal = touch
    centre = hit + (PAD_RADIUS - sink) * normal - frame
    body.add_geom(
        default=classes.collision,
        name=name,
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        pos=centre.tolist(),
        size=[PAD_RADIUS, 0, 0],
        friction=list(PAD_FRICTION),
    )


def _add_mesh(spec, body, classes, name: str, mesh: trimesh.Trimesh, pos) -> None:
    """A visual mesh geom (drawn in Tyvek white) at ``pos`` in the body [m]."""
    spec.add_mesh(
        name=name, uservert=mesh.vertices.ravel().tolist(), userface=mesh.faces.ravel().tolist()
    )
    body.add_geom(
        default=classes.visual,
        type=mujoco.mjtGeom.mjGEOM_MESH,
        meshname=name,
        pos=list(map(float, pos)),
        rgba=list(TYVEK_RGBA),
    )


def _add_hulls(spec, body, classes, name: str, phi, scale, pos) -> None:
    """The colliding part of a panel: coacd hulls of the reference sector, scaled."""
    for i, (v, f) in enumerate(decompose(panel_mesh(phi, HULL_T)).hulls):
        spec.add_mesh(
            name=f"{name}_hull{i}",
            uservert=v.ravel().tolist(),
            userface=f.ravel().tolist(),
            scale=list(scale),
        )
        body.add_geom(
            default=classes.collision,
            name=f"{name}_hull{i}",
            type=mujoco.mjtGeom.mjGEOM_MESH,
            meshname=f"{name}_hull{i}",
            pos=list(map(float, pos)),
        )


def _inertial(body: mujoco.MjsBody, mass: float, centre, extent) -> None:
    """Explicit inertial: mass [kg] at ``centre`` [m], a box of full ``extent`` [m]."""
    body.explicitinertial = True
    body.mass = mass
    body.ipos = list(map(float, centre))
    body.inertia = box_inertia(mass, np.asarray(extent, float))


def _site(body: mujoco.MjsBody, name: str, pos, xyaxes) -> None:
    body.add_site(
        name=name, pos=list(map(float, pos)), size=[0.006, 0, 0], xyaxes=list(xyaxes), group=4
    )


#: Site orientation (x axis, y axis): z along -x, into the front of the
#: garment (every grasp is approached from the front, where the robot stands);
#: x down, the orientation in which both Baxter arms reach every site.
_INTO_FRONT = (0, 0, -1, 0, -1, 0)


def _collar(spec, body, classes, fit: _Fit, shell: _Shell, phi, name: str, frame) -> None:
    """A sector of the collar around the neck (drawn), from the yoke's axis up.

    ``frame`` is the body's origin in the torso frame [m].
    """
    nx, nr = fit.neck
    ps = np.linspace(*phi, max(4, math.ceil(abs(phi[1] - phi[0]) / 0.1)) + 1)
    zs = np.linspace(fit.girdle[1], shell.origin[2] + COLLAR_HEIGHT, 3)

    def ring(r: float) -> np.ndarray:
        return np.array([[[nx + r * math.cos(p), r * math.sin(p), z] for p in ps] for z in zs])

    r = nr + COLLAR_CLEARANCE
    mesh = _grid_shell(ring(r), ring(r - REF_THICKNESS))
    _add_mesh(spec, body, classes, name, mesh, -np.asarray(frame))


def _add_root(spec, classes, fit: _Fit, shell: _Shell, surface: HumanSurface) -> None:
    root = spec.worldbody.add_body(name=NAME)
    root.add_freejoint(name=f"{NAME}_free")
    at_base = shell.base - shell.origin
    phi = (0.5 * math.pi, 1.5 * math.pi)
    _add_mesh(spec, root, classes, "back", shell.panel(phi, back=True), at_base)
    hull_phi = (math.pi - HULL_BACK_HALF_PHI, math.pi + HULL_BACK_HALF_PHI)
    _add_hulls(spec, root, classes, "back", hull_phi, shell.hull_scale(back=True), at_base)
    # The yoke over the shoulder girdle, out over the tops of the arms.
    gx, gz, gr = fit.girdle
    y_end, z = abs(fit.shoulders[0, 1]), gz - shell.origin[2]
    root.add_geom(
        default=classes.visual,
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[gx, -y_end, z, gx, y_end, z],
        size=[gr + YOKE_CLEARANCE, 0, 0],
        rgba=list(TYVEK_RGBA),
    )
    _collar(spec, root, classes, fit, shell, phi, "collar_back", shell.origin)
    crest_x, crest_z, pad_y = fit.crest
    for side, s in zip(SIDES, (1.0, -1.0), strict=True):
        top = _touch(surface, [crest_x, s * pad_y, crest_z + 0.3], [0.0, 0.0, -1.0])
        _pad(root, classes, f"shoulder_pad_{side}", top, shell.origin, SHOULDER_PRELOAD)
        back = _touch(surface, [-0.5, s * 0.3 * shell.breadth, fit.chest_z], [1.0, 0.0, 0.0])
        _pad(root, classes, f"back_pad_{side}", back, shell.origin)
        site = [gx + gr + YOKE_CLEARANCE, s * (pad_y + 0.03), z]  # front of the yoke
        _site(root, f"shoulder_{side}", site, _INTO_FRONT)
    _inertial(
        root,
        MASS_BACK,
        shell.point(0.6, math.pi, -0.4 * shell.depth_back),
        [0.1, 2 * shell.breadth, shell.height],
    )


def _add_front(spec, classes, fit: _Fit, shell: _Shell, surface, side: str) -> np.ndarray:
    """One front half on its side-seam hinge; returns its origin in the root frame [m]."""
    s = 1.0 if side == "left" else -1.0
    hinge = np.array([0.0, s * shell.breadth, shell.base[2] + 0.5 * shell.height]) - shell.origin
    front = spec.body(NAME).add_body(name=f"front_{side}", pos=hinge.tolist())
    front.add_joint(
        name=f"front_{side}_hinge",
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=[0, 0, s],  # positive opens: the zipper edge swings forward and out
        range=list(FRONT_RANGE),
        damping=FRONT_DAMPING,
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
    )
    at_base = shell.base - shell.origin - hinge
    phi = (0.0, 0.5 * math.pi) if s > 0 else (-0.5 * math.pi, 0.0)
    _add_mesh(spec, front, classes, f"front_{side}", shell.panel(phi, back=False), at_base)
    lo, hi = HULL_FRONT_PHI
    hull_phi = (lo, hi) if s > 0 else (-hi, -lo)
    scale = shell.hull_scale(back=False)
    _add_hulls(spec, front, classes, f"front_{side}", hull_phi, scale, at_base)
    frame = shell.origin + hinge  # this body's origin in the torso frame
    _collar(spec, front, classes, fit, shell, phi, f"collar_{side}", frame)
    chest = _touch(surface, [0.5, s * 0.25 * shell.breadth, fit.chest_z], [-1.0, 0.0, 0.0])
    _pad(front, classes, f"chest_pad_{side}", chest, frame)
    _site(front, f"lapel_{side}", shell.point(LAPEL_T, s * LAPEL_PHI) - hinge, _INTO_FRONT)
    _inertial(
        front,
        MASS_FRONT,
        shell.point(0.5, s * 0.25 * math.pi, -0.4 * shell.depth_front) - hinge,
        [0.1, shell.breadth, shell.height],
    )
    return hinge


def _zipper_points(fit: _Fit, shell: _Shell) -> np.ndarray:
    """The zipper from the top of the collar to the crotch, in the root frame (n, 3) [m]."""
    nx, nr = fit.neck
    x = nx + nr + COLLAR_CLEARANCE + 0.002
    collar = [
        np.array([x, 0.0, z]) - shell.origin
        for z in np.linspace(shell.origin[2] + COLLAR_HEIGHT - 0.005, fit.girdle[1], 3)
    ]
    body = [shell.point(t, 0.0, 0.002) for t in np.linspace(*ZIPPER_T, 24)]
    return np.array(collar + body)


def _add_zipper(spec, classes, fit: _Fit, shell: _Shell, hinges) -> tuple[Tie, ...]:
    """The zipper (drawn on the right half), its pull, and the ties between the halves."""
    points = _zipper_points(fit, shell)
    right = spec.body("front_right")
    at_right = points - hinges["right"]
    for p0, p1 in itertools.pairwise(at_right):
        right.add_geom(
            default=classes.visual,
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[*p0, *p1],
            size=[0.003, 0, 0],
            rgba=list(ZIPPER_RGBA),
        )
    pull = at_right[1] + np.array([0.004, 0.0, -0.012])
    right.add_geom(
        default=classes.visual,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=pull.tolist(),
        size=[0.002, 0.006, 0.012],
        rgba=list(ZIPPER_RGBA),
    )
    _site(right, "zipper_pull", pull, _INTO_FRONT)
    _site(right, "zipper_bottom", at_right[-1], _INTO_FRONT)
    # Ties at fractions of the zipper's length, measured along it.
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    along = np.concatenate([[0.0], np.cumsum(steps)]) / steps.sum()
    ties = []
    for name, fraction in zip(ZIPPER_TIES, ZIPPER_FRACTIONS, strict=True):
        point = np.array([np.interp(fraction, along, points[:, k]) for k in range(3)])
        anchor = tuple(float(v) for v in point - hinges["left"])
        ties.append(Tie(name, "front_left", "ppe/front_right", anchor, ZIPPER_TIE_THRESHOLD))
    return tuple(ties)


class _Limb(NamedTuple):
    """One sleeve or leg: its pieces, the limb segments that carry them, sizes [m].

    Attributes:
        upper: Upper piece (on the upper arm or the thigh).
        lower: Lower piece (on the forearm or the shank).
        upper_carrier: Human body under the upper piece.
        lower_carrier: Human body under the lower piece.
        upper_length: Length of the upper segment.
        lower_length: Length of the lower segment.
        travel: Slide at which the limb is out (the end of travel).
        is_sleeve: A sleeve (else a leg).
    """

    upper: str
    lower: str
    upper_carrier: str
    lower_carrier: str
    upper_length: float
    lower_length: float
    travel: float
    is_sleeve: bool


def _limbs(a: Anthropometry, side: str) -> tuple[_Limb, _Limb]:
    """The sleeve and the leg of one side."""
    sleeve = _Limb(
        f"{side}_sleeve_upper",
        f"{side}_sleeve_lower",
        f"{side}_upper_arm",
        f"{side}_forearm",
        a.upper_arm_length,
        a.forearm_length,
        a.forearm_length + a.hand_length + TRAVEL_MARGIN,  # the top past the fingertips
        True,
    )
    leg = _Limb(
        f"{side}_leg_upper",
        f"{side}_leg_lower",
        f"{side}_thigh",
        f"{side}_shank",
        a.thigh_length,
        a.shank_length,
        a.shank_length + a.ankle_height + TRAVEL_MARGIN,  # the top past the sole
        False,
    )
    return sleeve, leg


def _slide(body: mujoco.MjsBody, name: str, travel: float) -> None:
    body.add_joint(
        name=name,
        type=mujoco.mjtJoint.mjJNT_SLIDE,
        axis=[0, 0, -1],  # down the limb, toward the hand or the foot
        range=[0.0, travel],
        damping=SLIDE_DAMPING,
        frictionloss=SLIDE_FRICTIONLOSS,
        solref_friction=list(SLIDE_SOLREF),
        solimp_friction=list(SLIDE_SOLIMP),
        solref_limit=list(SLIDE_SOLREF),
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
    )


def _tube(body, classes, geom, z0: float, z1: float, radius: float, rgba=TYVEK_RGBA) -> None:
    """A drawn tube (capsule or cylinder) along the body's z axis from z0 to z1 [m]."""
    body.add_geom(
        default=classes.visual,
        type=geom,
        fromto=[0, 0, z0, 0, 0, z1],
        size=[radius, 0, 0],
        rgba=list(rgba),
    )


def _add_limb(spec, classes, fit: _Fit, limb: _Limb) -> tuple[Mount, Mount]:
    """The two sliding pieces of a sleeve or a leg and the seam that joins them."""
    clearance = SLEEVE_CLEARANCE if limb.is_sleeve else LEG_CLEARANCE
    r_up = fit.radii[limb.upper_carrier] + clearance
    r_low = fit.radii[limb.lower_carrier] + clearance
    upper = spec.worldbody.add_body(name=limb.upper)
    _slide(upper, f"{limb.upper}_slide", limb.travel)
    # Sleeve: its rounded top just over the arm's top, under the yoke's end.
    # Leg: from above the hip joint (inside the shell) down to the knee.
    top = -SLEEVE_TOP_BELOW_JOINT * r_up if limb.is_sleeve else THIGH_TOP_ABOVE_HIP
    _tube(upper, classes, mujoco.mjtGeom.mjGEOM_CAPSULE, top, -limb.upper_length, r_up)
    mass = MASS_SLEEVE_UPPER if limb.is_sleeve else MASS_LEG_UPPER
    extent = [2 * r_up, 2 * r_up, limb.upper_length]
    _inertial(upper, mass, [0, 0, -0.5 * limb.upper_length], extent)

    lower = spec.worldbody.add_body(name=limb.lower)
    _slide(lower, f"{limb.lower}_slide", limb.travel)
    # Down over the wrist (the top of the hand) or the ankle (the top of the shoe).
    length = limb.lower_length + HEM_OVERLAP * fit.radii[limb.lower_carrier]
    _tube(lower, classes, mujoco.mjtGeom.mjGEOM_CYLINDER, 0.0, -length, r_low)
    cuff = (-length + CUFF_WIDTH, -length)
    _tube(lower, classes, mujoco.mjtGeom.mjGEOM_CYLINDER, *cuff, r_low + 0.002, ELASTIC_RGBA)
    mass = MASS_SLEEVE_LOWER if limb.is_sleeve else MASS_LEG_LOWER
    _inertial(lower, mass, [0, 0, -0.5 * length], [2 * r_low, 2 * r_low, length])
    if limb.is_sleeve:
        side = limb.upper.split("_")[0]
        _site(lower, f"cuff_{side}", [r_low + 0.002, 0.0, -length + 0.5 * CUFF_WIDTH], _INTO_FRONT)
    spec.add_equality(
        name=limb.upper.replace("_upper", "_seam"),
        type=mujoco.mjtEq.mjEQ_JOINT,
        objtype=mujoco.mjtObj.mjOBJ_JOINT,
        name1=f"{limb.upper}_slide",
        name2=f"{limb.lower}_slide",
        data=[0.0, 1.0, 0.0, 0.0, 0.0] + [0.0] * (mujoco.mjNEQDATA - 5),  # upper = lower
        solref=list(SEAM_SOLREF),
        solimp=list(SEAM_SOLIMP),
    )
    return (
        Mount(limb.upper, limb.upper_carrier, np.eye(4)),
        Mount(limb.lower, limb.lower_carrier, np.eye(4)),
    )


def build_coverall(anthropometry: Anthropometry, surface: HumanSurface | None = None) -> PpeDesign:
    """Builds a coverall fitted to one subject (worn pose in the torso frame).

    Args:
        anthropometry: The subject.
        surface: The subject's collision surface (built here if not given).

    Raises:
        ModelError: If fitting by ray casts fails.
    """
    surface = surface or HumanSurface(anthropometry)
    fit = _measure(anthropometry, surface)
    shell = _shell(anthropometry, fit, surface)
    spec, classes = new_item_spec(NAME)
    _add_root(spec, classes, fit, shell, surface)
    hinges = {side: _add_front(spec, classes, fit, shell, surface, side) for side in SIDES}
    ties = list(_add_zipper(spec, classes, fit, shell, hinges))
    mounts = []
    joints = {f"front_{side}_hinge": 0.0 for side in SIDES}
    for side in SIDES:
        sleeve, leg = _limbs(anthropometry, side)
        for limb in (sleeve, leg):
            mounts += _add_limb(spec, classes, fit, limb)
            joints[f"{limb.upper}_slide"] = joints[f"{limb.lower}_slide"] = 0.0
        # At the shoulder joint centre (the upper sleeve's origin): no shoulder
        # hinge moves it, so the tie holds without fighting the arm.
        ties.append(
            Tie(
                f"sleeve_{side}", sleeve.upper, f"ppe/{NAME}", (0.0, 0.0, 0.0), SLEEVE_TIE_THRESHOLD
            )
        )
    return PpeDesign(
        name=NAME,
        spec=spec,
        anchor="torso",
        T_anchor_item=pose(shell.origin),
        joint_qpos=FrozenMap(joints),
        grasp_sites=FrozenMap(
            {
                "lapel_left": "gripper",
                "lapel_right": "gripper",
                "shoulder_left": "gripper",
                "shoulder_right": "gripper",
                "zipper_pull": "hand",
                "cuff_left": "gripper",
                "cuff_right": "gripper",
            }
        ),
        ties=tuple(ties),
        mounts=tuple(mounts),
        notes=(
            "Tyvek-type coverall, 200 g (typical 150-250 g, UNVERIFIED)",
            "sleeves and legs come off by state: their slides at the end of travel "
            "(coverall_state); they do not collide",
            f"sleeve ties {SLEEVE_TIE_THRESHOLD} N and zipper ties {ZIPPER_TIE_THRESHOLD} N "
            "(estimates); open_zipper() is the zipper's named event",
        ),
    )


# Run time -------------------------------------------------------------------------


def open_zipper(
    model: mujoco.MjModel, data: mujoco.MjData, handle, down_to: float = 1.0
) -> list[str]:
    """Opens the zipper from the sternal notch down to ``down_to`` (the named event).

    Call it as the wearer's hand draws the pull down (``zipper_pull`` to
    ``zipper_bottom``): every zipper tie above that point lets go.

    Args:
        model: The scene's model.
        data: Its state (the ties' ``eq_active`` are switched off here).
        handle: The scene's handle (a scene built with ``ppe="coverall"``).
        down_to: How far the zipper is open, 0 (closed) to 1 (down to the crotch).

    Returns:
        The zipper ties opened by this call.

    Raises:
        InvalidValueError: If the scene wears no coverall or ``down_to`` is not in [0, 1].
    """
    item = handle.worn_item(NAME)
    if not (math.isfinite(down_to) and 0.0 <= down_to <= 1.0):
        raise InvalidValueError(
            f"down_to must be in [0, 1] (fraction of the zipper), got {down_to}"
        )
    opened = []
    for name, fraction in zip(ZIPPER_TIES, ZIPPER_FRACTIONS, strict=True):
        eq = item.ties[name]
        if fraction <= down_to and data.eq_active[eq]:
            data.eq_active[eq] = 0
            opened.append(name)
    return opened


class CoverallState(NamedTuple):
    """What the coverall's own joints and ties say (contacts: ``PpeStateReader``).

    Attributes:
        zipper_closed: Zipper ties still closed.
        sleeves_tied: Sides whose sleeve is still tied to the shell.
        sleeve_travel: Side -> how far the sleeve has slid down the arm, 0 (worn) to 1 (off).
        leg_travel: Side -> the same for the legs.
    """

    zipper_closed: frozenset[str]
    sleeves_tied: frozenset[str]
    sleeve_travel: FrozenMap
    leg_travel: FrozenMap

    @property
    def zipper_open(self) -> bool:
        """No zipper tie holds the front halves together."""
        return not self.zipper_closed

    @property
    def sleeves_off(self) -> frozenset[str]:
        """Sides whose sleeve has slid past the fingertips."""
        return frozenset(s for s, v in self.sleeve_travel.items() if v >= 1.0)

    @property
    def legs_off(self) -> frozenset[str]:
        """Sides whose leg has slid past the sole."""
        return frozenset(s for s, v in self.leg_travel.items() if v >= 1.0)


def _travel(model: mujoco.MjModel, data: mujoco.MjData, item, piece: str) -> float:
    """Fraction of a piece's travel (1 within OFF_WITHIN of the end)."""
    joint = f"{piece}_slide"
    end = float(model.jnt_range[model.joint("ppe/" + joint).id, 1])
    q = float(data.qpos[item.joints[joint]])
    return 1.0 if q >= end - OFF_WITHIN else max(q, 0.0) / (end - OFF_WITHIN)


def coverall_state(model: mujoco.MjModel, data: mujoco.MjData, handle) -> CoverallState:
    """The coverall's zipper, sleeve ties and sleeve and leg positions now.

    Raises:
        InvalidValueError: If the scene wears no coverall.
    """
    item = handle.worn_item(NAME)
    return CoverallState(
        zipper_closed=frozenset(n for n in ZIPPER_TIES if data.eq_active[item.ties[n]]),
        sleeves_tied=frozenset(s for s in SIDES if data.eq_active[item.ties[f"sleeve_{s}"]]),
        sleeve_travel=FrozenMap(
            {s: _travel(model, data, item, f"{s}_sleeve_lower") for s in SIDES}
        ),
        leg_travel=FrozenMap(
            {s: _travel(model, data, item, f"{s}_leg_lower") for s in SIDES}
        ),
    )
