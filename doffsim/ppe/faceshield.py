"""Face shield: a curved visor on a foam brow pad, held by an elastic strap behind the head.

Model (after the thesis, section 6.0.1, STACK_NOTES.md and the goggles):

* ``faceshield`` (free body): the visor and the foam brow pad. The visor is
  a sector of a surface of revolution that wraps around the face and flares
  forward toward its bottom (curved in width and in height), with a rounded
  bottom edge; a watertight trimesh shell made here, collision by coacd
  hulls (cached; the reference visor is scaled per subject). The item rests
  on the forehead on six small sphere pads (two rows of three, placed by
  rays cast at the forehead, the brow pad's foam drawn around them); the
  visor stands off the face and touches nothing.
* ``strap`` (child, a weak pitch hinge on the line through the brow pad's
  ends at the temples, where the elastic is fixed): lets the strap swing up
  over the back of the head.
* ``band`` (child, a sprung slide along the strap): the elastic's part
  behind the head, a capsule stretched around the back of the head while
  worn (~5 N); once it loses contact with the head the spring snaps it to
  its lower limit (the collapse). A visual tendon per side draws the
  elastic from the brow pad's end past the side of the head to the band.

Grasp sites (each site's z axis points into the part, the approach
direction): ``visor_lip``, on the visor's outer face just above the middle
of its bottom edge, where the wearer holds the shield up for the robot's
suction cup (thesis ch. 7: the subject held it "using the bottom lip of the
shield so that the vacuum gripper has a flat surface"), and
``headband_back``, the middle of the elastic behind the head, for a hand;
``visor_edge``, the hand's grip on the bottom lip beside the suction site,
where the wearer holds the shield up for the robot (the set-up step).

Sizes (typical disposable face shields, UNVERIFIED): a PET visor ~0.5 mm
thick, ~0.22 m tall from above the brow to well below the chin, ~0.3 m wide
wrapped around the face; a 20-30 mm foam brow pad; an elastic band; 30-60 g
in all (here 48 g for the 5th-percentile female, 54 g for the 95th-percentile
male). The visor is modelled 1.5 mm thick so that its hulls collide stably;
its mass uses the real 0.5 mm. The reference visor (mean ANSUR II male
head) is scaled per subject, width and depth by head breadth, height by
head height, and placed as close to the forehead as the brow pad allows
while clearing the nose, chin and neck by ``FACE_CLEARANCE`` (measured by
rays), which fits the 5th-percentile female to the 95th-percentile male.
"""

from __future__ import annotations

import itertools
import math
from typing import NamedTuple

import mujoco
import numpy as np
import trimesh

from doffsim.errors import ModelError
from doffsim.human.anthropometry import Anthropometry
from doffsim.ppe.fitting import HumanSurface
from doffsim.ppe.item import PpeClasses, PpeDesign, box_inertia, new_item_spec, pose
from doffsim.ppe.meshes import MeshPart, add_mesh_part, curved_shell, decompose
from doffsim.validation import FrozenMap

NAME = "faceshield"
VISOR_RGBA = (0.82, 0.92, 1.0, 0.3)
EDGE_RGBA = (0.7, 0.82, 0.92, 0.7)
FOAM_RGBA = (0.93, 0.93, 0.88, 1.0)
ELASTIC_RGBA = (0.15, 0.3, 0.7, 1.0)


class VisorShape(NamedTuple):
    """A visor's shape [m]: see :func:`visor_grid`.

    Attributes:
        radius: Outer radius at the top edge.
        half_angle: Half of the angular span [rad].
        height: Extent along -z in the middle.
        flare: Radial growth at the middle of the bottom edge, a fraction of ``radius``.
        side_height: Height at the side edges, a fraction of ``height``.
    """

    radius: float
    half_angle: float
    height: float
    flare: float
    side_height: float


#: Reference visor (mean ANSUR II male head), scaled per subject: 0.30 m of
#: arc at the top edge, 0.22 m tall in the middle, 0.14 m at the sides (a
#: rounded bottom edge, clear of the shoulders when the head bows), the
#: radius growing by 16 % toward the bottom (standing off nose and chin).
REF_SHAPE = VisorShape(radius=0.104, half_angle=1.45, height=0.22, flare=0.16, side_height=0.65)
#: Modelled visor wall [m]; real disposable visors are ~0.5 mm PET (UNVERIFIED),
#: thickened for stable collision. The mass uses the real thickness.
MODEL_THICKNESS = 0.0015
REAL_THICKNESS = 0.0005
PET_DENSITY = 1380.0  # [kg/m³], polyethylene terephthalate (1.33-1.40 g/cm³)
#: Mean head breadth and height of the reference head (ANSUR II male) [m].
REF_HEAD_BREADTH = 0.1543
REF_HEAD_HEIGHT = 0.2314

#: Height of the brow pad's centre above the sellion, as a fraction of the
#: sellion-to-vertex height: mid-forehead (estimate).
BROW_PAD_LEVEL = 0.3
#: The visor's top edge above the brow pad's centre [m] (at the reference size).
TOP_ABOVE_PAD = 0.015
#: Foam brow pad: the least and most thickness between forehead and visor
#: [m] (typical 20-30 mm, UNVERIFIED), its height, its density (polyurethane
#: foam, ~30 kg/m³, UNVERIFIED) and its half angle around the forehead [rad]:
#: it ends at the temples, where the elastic is fixed.
MIN_FOAM = 0.022
MAX_FOAM = 0.045
FOAM_HEIGHT = 0.025
FOAM_DENSITY = 30.0
FOAM_HALF_ANGLE = 1.0
#: Least distance along x from any point of the visor's inner face to the
#: face, chin or neck behind it [m]; covers the hulls' chords (~4 mm).
FACE_CLEARANCE = 0.015

PAD_RADIUS = 0.006  # [m], STACK_NOTES: sphere pads, r 6 mm, friction 1.0
PAD_FRICTION = (1.0, 0.005, 0.0001)
#: Pad rows above/below the pad centre [m] and angles around the forehead
#: [rad]: two rows, so that the pads also hold the visor's pitch.
PAD_ROW_OFFSET = 0.009
PAD_ANGLES = (-0.45, 0.0, 0.45)

STRAP_FRICTION = (0.3, 0.005, 0.0001)  # STACK_NOTES: band friction 0.3
BAND_RADIUS = 0.005  # [m], a 10 mm elastic
#: The band's height at the back of the head above the brow pad's [m].
BAND_RISE = 0.008
#: Slide spring: 30 N/m, damping 1 N·s/m, rest length 0, range 0.04-0.40 m
#: (STACK_NOTES); ~5 N tension at the worn length of ~0.16-0.18 m. Its
#: limit is as stiff as the PPE contacts, so the collapsed strap rests at 0.04 m.
STRAP_STIFFNESS = 30.0
STRAP_DAMPING = 1.0
STRAP_RANGE = (0.04, 0.40)
STRAP_LIMIT_SOLREF = (0.005, 1.0)
#: Pitch hinge at the temples: 0.05 N·m/rad (STACK_NOTES), +-100 deg.
HINGE_STIFFNESS = 0.05
HINGE_DAMPING = 0.002
MASS_STRAP = 0.002  # [kg], the hinge's carrier (UNVERIFIED)
MASS_BAND = 0.006  # [kg], ~0.35 m of 10 mm elastic (UNVERIFIED)
#: The suction site above the visor's bottom edge [m]: room for the 40 mm cup.
LIP_ABOVE_EDGE = 0.025
#: The hand's grip on the bottom lip: this far round from the middle toward
#: the wearer's right [rad], clear of the cup's arm (UNVERIFIED).
EDGE_GRIP_ANGLE = -0.9


def visor_radius(depth: np.ndarray, radius: float, height: float, flare: float) -> np.ndarray:
    """Outer radius of the visor at ``depth`` below its top edge [m]."""
    t = np.asarray(depth, float) / height
    return radius * (1.0 + flare * t * t)


def _visor_normal(depth: np.ndarray, radius: float, height: float, flare: float):
    """Outward unit normal of the visor's profile: (radial, z) components (it faces up)."""
    t = np.asarray(depth, float) / height
    slope = 2.0 * radius * flare * t / height  # d(radius)/d(depth)
    norm = np.hypot(1.0, slope)
    return 1.0 / norm, slope / norm


def visor_grid(shape: VisorShape, offset: float, segments: int, rows: int) -> np.ndarray:
    """Points (rows + 1, segments + 1, 3) of a visor face, ``offset`` inside the outer face.

    The outer face is the surface of revolution about z of the radius
    :func:`visor_radius`, spanning +-half_angle about +x; its top edge lies in
    z = 0 and passes through (radius, 0, 0); it flares forward going down.
    The bottom edge is rounded: the visor is ``height`` tall in the middle and
    ``side_height × height`` at its sides (a parabola in the angle).
    """
    u = np.linspace(-shape.half_angle, shape.half_angle, segments + 1)
    reach = shape.height * (1.0 - (1.0 - shape.side_height) * (u / shape.half_angle) ** 2)
    depth = np.outer(np.linspace(0.0, 1.0, rows + 1), reach)
    rho = visor_radius(depth, shape.radius, shape.height, shape.flare)
    n_r, n_z = _visor_normal(depth, shape.radius, shape.height, shape.flare)
    r = rho - offset * n_r
    return np.stack([r * np.cos(u), r * np.sin(u), -depth - offset * n_z], axis=-1)


def visor_shell(
    shape: VisorShape, thickness: float, segments: int = 32, rows: int = 12
) -> trimesh.Trimesh:
    """A watertight, doubly curved visor shell of ``thickness`` [m], opening toward -x.

    Args:
        shape: The outer face (:func:`visor_grid`).
        thickness: Wall thickness [m] (the inner face is the outer one moved
            along the inward normal).
        segments: Facets along the arc.
        rows: Facets along the height.

    Raises:
        ModelError: If the result is not a closed volume (bad arguments).
    """
    grids = [
        visor_grid(shape, offset, segments, rows).reshape(-1, 3) for offset in (0.0, thickness)
    ]
    cols, count = segments + 1, (rows + 1) * (segments + 1)

    def vid(side: int, i: int, j: int) -> int:
        return side * count + i * cols + j

    faces = []
    for i in range(rows):
        for j in range(segments):
            a, b, c, d = vid(0, i, j), vid(0, i, j + 1), vid(0, i + 1, j + 1), vid(0, i + 1, j)
            faces += [[a, d, c], [a, c, b]]  # outer face, normals outward
            a, b, c, d = (k + count for k in (a, b, c, d))
            faces += [[a, b, c], [a, c, d]]  # inner face, normals toward the axis
    edges = (
        [(0, j) for j in range(cols)],  # top edge, along +u
        [(rows, j) for j in range(segments, -1, -1)],  # bottom edge, along -u
        [(i, 0) for i in range(rows, -1, -1)],  # side at -half_angle, upward
        [(i, segments) for i in range(rows + 1)],  # side at +half_angle, downward
    )
    for edge in edges:
        for (i0, j0), (i1, j1) in itertools.pairwise(edge):
            o0, o1, n0, n1 = vid(0, i0, j0), vid(0, i1, j1), vid(1, i0, j0), vid(1, i1, j1)
            faces += [[o0, o1, n1], [o0, n1, n0]]
    mesh = trimesh.Trimesh(np.vstack(grids), np.array(faces), process=True)
    if not mesh.is_volume:
        raise ModelError("the face shield's visor mesh is not a closed volume")
    return mesh


def reference_visor() -> MeshPart:
    """The reference visor and its coacd hulls (decomposed once, cached on disk)."""
    return decompose(visor_shell(REF_SHAPE, MODEL_THICKNESS))


class Fit(NamedTuple):
    """Where the face shield sits on one subject [m].

    Attributes:
        s_xy: Scale of the reference visor across and along the face.
        s_z: Scale of the reference visor's height.
        origin: The root body's origin in the head frame: on the visor's axis,
            at the brow pad's centre height.
        top_z: The visor's top edge above the origin.
        foam: Forehead-to-visor gap straight ahead (the brow pad's thickness).
        pads: Pad centres in the root body's frame, (6, 3).
        forehead_radius: The forehead's distance from the visor's axis.
        band: The band's centre behind the head, in the root body's frame.
    """

    s_xy: float
    s_z: float
    origin: np.ndarray
    top_z: float
    foam: float
    pads: np.ndarray
    forehead_radius: float
    band: np.ndarray

    @property
    def scale(self) -> tuple[float, float, float]:
        """Mesh scale of the reference visor."""
        return (self.s_xy, self.s_xy, self.s_z)

    @property
    def hinge(self) -> np.ndarray:
        """The strap hinge (x) and the elastic's ends (+-y): the brow pad's ends [m]."""
        r, a = self.forehead_radius, FOAM_HALF_ANGLE
        return np.array([r * math.cos(a), r * math.sin(a), 0.0])


def _face_depth(surface: HumanSurface, y: float, z: float) -> float | None:
    """The x of the person's surface behind (y, z) of the head frame, seen from ahead [m]."""
    try:
        return float(surface.cast("head", [0.4, y, z], [-1.0, 0.0, 0.0])[0])
    except ModelError:  # nothing of the person behind this point of the visor
        return None


def _axis_x(surface: HumanSurface, forehead_x: float, s_xy: float, s_z: float, top_z: float):
    """The x of the visor's axis: the thinnest brow pad that keeps the visor clear [m].

    The visor sits as close to the forehead as the brow pad allows
    (``MIN_FOAM``), or further forward where a point of its inner face would
    come closer than ``FACE_CLEARANCE`` (along x) to the nose, chin or neck
    behind it.
    """
    axis_x = forehead_x + MIN_FOAM - (REF_SHAPE.radius * s_xy - MODEL_THICKNESS)
    inner = visor_grid(REF_SHAPE, MODEL_THICKNESS, 30, 22).reshape(-1, 3) * [s_xy, s_xy, s_z]
    for px, py, pz in inner:
        face = _face_depth(surface, py, pz + top_z)
        if face is not None:
            axis_x = max(axis_x, face + FACE_CLEARANCE - px)
    return axis_x


def _pads(surface: HumanSurface, origin: np.ndarray) -> np.ndarray:
    """Pad centres (6, 3) on the forehead, in the frame at ``origin`` [m]."""
    pads = []
    for dz in (PAD_ROW_OFFSET, -PAD_ROW_OFFSET):
        for angle in PAD_ANGLES:
            # A ray from the visor toward its axis meets the forehead square on.
            inward = np.array([-math.cos(angle), -math.sin(angle), 0.0])
            start = origin + np.array([0.0, 0.0, dz]) - 0.2 * inward
            pads.append(surface.cast("head", start, inward) - PAD_RADIUS * inward - origin)
    return np.array(pads)


def fit(anthropometry: Anthropometry, surface: HumanSurface) -> Fit:
    """Sizes and places the face shield on one subject by casting rays.

    Args:
        anthropometry: The subject (head breadth and height scale the visor).
        surface: The subject's collision surface (where the rays land).

    Raises:
        ModelError: If the visor can clear the face only with a brow pad
            thicker than ``MAX_FOAM`` (a fitting failure).
    """
    s_xy = anthropometry.head_breadth / REF_HEAD_BREADTH
    s_z = anthropometry.head_height / REF_HEAD_HEIGHT
    sellion = surface.site("sellion", "head")
    vertex = surface.site("vertex", "head")
    pad_z = sellion[2] + BROW_PAD_LEVEL * (vertex[2] - sellion[2])
    top_z = pad_z + TOP_ABOVE_PAD * s_z
    forehead_x = float(surface.cast("head", [0.4, 0.0, pad_z], [-1.0, 0.0, 0.0])[0])
    axis_x = _axis_x(surface, forehead_x, s_xy, s_z, top_z)
    foam = axis_x + REF_SHAPE.radius * s_xy - MODEL_THICKNESS - forehead_x
    if foam > MAX_FOAM:
        raise ModelError(
            f"the face shield needs a {foam * 1000:.0f} mm brow pad to clear this face "
            f"(at most {MAX_FOAM * 1000:.0f} mm)"
        )
    origin = np.array([axis_x, 0.0, pad_z])
    back = surface.cast("head", [-0.4, 0.0, pad_z + BAND_RISE * s_z], [1.0, 0.0, 0.0])
    band = back - np.array([BAND_RADIUS, 0.0, 0.0]) - origin
    return Fit(
        s_xy, s_z, origin, top_z - pad_z, foam, _pads(surface, origin), forehead_x - axis_x, band
    )


Inertia = tuple[float, np.ndarray, np.ndarray]  # mass [kg], centre [m], inertia there [kg·m²]


def _visor_inertia(part: MeshPart, fitted: Fit) -> Inertia:
    """The scaled visor's inertia in the root body's frame.

    The mass is the real PET sheet's (area × REAL_THICKNESS × PET_DENSITY);
    its distribution is the modelled shell's.
    """
    mesh = part.visual.copy()
    mesh.apply_transform(np.diag([*fitted.scale, 1.0]))
    area = part.visual.volume / MODEL_THICKNESS * fitted.s_xy * fitted.s_z
    mass = area * REAL_THICKNESS * PET_DENSITY
    mesh.density = mass / mesh.volume
    com = mesh.center_mass + np.array([0.0, 0.0, fitted.top_z])
    return mass, com, np.asarray(mesh.moment_inertia)


def _combine(parts: list[Inertia]) -> Inertia:
    """The inertia of rigidly joined parts (parallel axes)."""
    mass = sum(m for m, _, _ in parts)
    com = sum(m * c for m, c, _ in parts) / mass
    inertia = np.zeros((3, 3))
    for m, c, i in parts:
        d = c - com
        inertia += i + m * (d @ d * np.eye(3) - np.outer(d, d))
    return mass, com, inertia


def _add_visor(spec: mujoco.MjSpec, body, classes: PpeClasses, fitted: Fit) -> Inertia:
    """The visor's mesh and hulls, its drawn edges and the suction site; its inertia."""
    part = reference_visor()
    offset = np.array([0.0, 0.0, fitted.top_z])
    add_mesh_part(
        spec,
        body,
        "visor",
        part,
        classes.visual,
        classes.collision,
        scale=fitted.scale,
        pos=tuple(offset),
        rgba=VISOR_RGBA,
    )
    # A thin bead along the top and bottom edges, so that the clear sheet shows (visual).
    outer = visor_grid(REF_SHAPE, 0.0, 16, 1) * fitted.scale + offset
    for edge in outer:
        for p0, p1 in itertools.pairwise(edge):
            body.add_geom(
                default=classes.visual,
                type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                fromto=[*p0, *p1],
                size=[0.0012, 0, 0],
                rgba=list(EDGE_RGBA),
            )
    depth = REF_SHAPE.height - LIP_ABOVE_EDGE / fitted.s_z
    n_r, n_z = _visor_normal(depth, REF_SHAPE.radius, REF_SHAPE.height, REF_SHAPE.flare)
    lip_r = float(visor_radius(depth, REF_SHAPE.radius, REF_SHAPE.height, REF_SHAPE.flare))
    body.add_site(
        name="visor_lip",
        pos=[lip_r * fitted.s_xy, 0.0, fitted.top_z - depth * fitted.s_z],
        size=[0.005, 0, 0],
        xyaxes=[0, 1, 0, float(n_z), 0, -float(n_r)],
        group=4,
    )  # z axis along the visor's inward normal: into the visor
    _add_edge_grip(body, fitted)
    return _visor_inertia(part, fitted)


def _add_edge_grip(body, fitted: Fit) -> None:
    """The hand's grip on the bottom lip toward the visor's side, on the wearer's right.

    Where the wearer holds the shield for the robot (``visor_edge``): on the
    bottom edge, :data:`EDGE_GRIP_ANGLE` round from the middle, so that the
    hand and forearm stay out of the path of the suction cup and its arm,
    which come to the middle from the front; its z axis points up, into
    the edge from below (the fingers under the lip).
    """
    u = EDGE_GRIP_ANGLE
    shape = REF_SHAPE
    depth = shape.height * (1.0 - (1.0 - shape.side_height) * (u / shape.half_angle) ** 2)
    r = float(visor_radius(depth, shape.radius, shape.height, shape.flare)) * fitted.s_xy
    body.add_site(
        name="visor_edge",
        pos=[r * math.cos(u), r * math.sin(u), fitted.top_z - depth * fitted.s_z],
        size=[0.005, 0, 0],
        xyaxes=[-math.sin(u), math.cos(u), 0.0, -math.cos(u), -math.sin(u), 0.0],
        group=4,
    )  # z axis up: into the edge from below


def _add_brow_pad(spec: mujoco.MjSpec, body, classes: PpeClasses, fitted: Fit) -> Inertia:
    """Sphere pads on the forehead and the foam strip drawn behind the visor; its inertia."""
    for i, centre in enumerate(fitted.pads):
        body.add_geom(
            default=classes.collision,
            name=f"pad{i + 1}",
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            pos=centre.tolist(),
            size=[PAD_RADIUS, 0, 0],
            friction=list(PAD_FRICTION),
        )
    # Foam strip: from the visor's inner face back to the forehead (visual).
    outer = fitted.forehead_radius + fitted.foam
    foam = curved_shell(outer, FOAM_HALF_ANGLE, FOAM_HEIGHT * fitted.s_z, fitted.foam, 16)
    spec.add_mesh(
        name="brow_pad_visual",
        uservert=foam.vertices.ravel().tolist(),
        userface=foam.faces.ravel().tolist(),
    )
    body.add_geom(
        default=classes.visual,
        type=mujoco.mjtGeom.mjGEOM_MESH,
        meshname="brow_pad_visual",
        rgba=list(FOAM_RGBA),
    )
    foam.density = FOAM_DENSITY
    return float(foam.mass), np.asarray(foam.center_mass), np.asarray(foam.moment_inertia)


def _add_strap(
    spec: mujoco.MjSpec, body, classes: PpeClasses, fitted: Fit, breadth: float
) -> tuple[float, float]:
    """The hinge at the temples, the sprung band behind the head and the drawn elastic.

    Returns:
        The worn strap pitch [rad] and length [m].
    """
    hinge = fitted.hinge
    strap = body.add_body(name="strap", pos=[hinge[0], 0.0, 0.0])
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
    offset = fitted.band - np.array([hinge[0], 0.0, 0.0])  # backward (and up)
    length = float(np.hypot(offset[0], offset[2]))
    pitch = math.atan2(offset[2], -offset[0])  # rotation about +y raising -x

    half_band = 0.36 * breadth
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
        solref_limit=list(STRAP_LIMIT_SOLREF),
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
        pos=[0.5 * BAND_RADIUS, 0.0, 0.0],
        size=[0.5 * BAND_RADIUS, half_band, BAND_RADIUS],
        rgba=list(ELASTIC_RGBA),
    )
    band.explicitinertial = True
    band.mass = MASS_BAND
    band.inertia = box_inertia(MASS_BAND, [0.004, 2 * half_band, 0.02])
    band.add_site(
        name="headband_back",
        pos=[-BAND_RADIUS, 0.0, 0.0],
        size=[0.005, 0, 0],
        xyaxes=[0, 1, 0, 0, 0, 1],
        group=4,
    )  # z axis along +x: into the band
    _add_elastic(spec, strap, band, hinge[1], length, half_band, breadth)
    return pitch, length


def _add_elastic(
    spec: mujoco.MjSpec, strap, band, end_y: float, length: float, half_band: float, breadth: float
) -> None:
    """The elastic drawn as a tendon per side: pad end, past the side of the head, band end.

    Tendons without stiffness, limits or actuators do not act on the physics.
    """
    for side, s in (("left", 1.0), ("right", -1.0)):
        points = (
            (strap, "pad_end", [0.0, s * end_y, 0.0]),
            (strap, "temple", [-0.4 * length, s * (0.5 * breadth + 0.008), 0.0]),
            (band, "band_end", [0.0, s * half_band, 0.0]),
        )
        tendon = spec.add_tendon(
            name=f"elastic_{side}", width=0.8 * BAND_RADIUS, rgba=list(ELASTIC_RGBA)
        )
        for carrier, where, pos in points:
            name = f"elastic_{side}_{where}"
            carrier.add_site(name=name, pos=pos, size=[0.002, 0, 0], group=5)
            tendon.wrap_site(name)


def _inertial(body, inertia: Inertia) -> None:
    """Sets a body's explicit inertial from (mass, centre, 3 × 3 inertia)."""
    mass, com, i = inertia
    body.explicitinertial = True
    body.mass = mass
    body.ipos = com.tolist()
    body.fullinertia = [i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]]


def build_faceshield(
    anthropometry: Anthropometry, surface: HumanSurface | None = None
) -> PpeDesign:
    """Builds a face shield fitted to one subject (worn pose in the head frame).

    Args:
        anthropometry: The subject.
        surface: The subject's collision surface, if already built.

    Raises:
        ModelError: If the visor cannot be fitted clear of the subject's face.
    """
    surface = surface or HumanSurface(anthropometry)
    fitted = fit(anthropometry, surface)
    spec, classes = new_item_spec(NAME)
    body = spec.worldbody.add_body(name=NAME)
    body.add_freejoint(name=f"{NAME}_free")
    visor = _add_visor(spec, body, classes, fitted)
    foam = _add_brow_pad(spec, body, classes, fitted)
    _inertial(body, _combine([visor, foam]))
    pitch, length = _add_strap(spec, body, classes, fitted, anthropometry.head_breadth)
    return PpeDesign(
        name=NAME,
        spec=spec,
        anchor="head",
        T_anchor_item=pose(fitted.origin),
        joint_qpos=FrozenMap({"strap_pitch": pitch, "strap_length": length}),
        grasp_sites=FrozenMap({"visor_lip": "suction", "headband_back": "hand",
                                "visor_edge": "hand"}),
        strap_joint="strap_length",
        notes=(
            f"visor {REF_SHAPE.height * fitted.s_z:.3f} m tall, {visor[0] * 1000:.0f} g; "
            f"brow pad {fitted.foam * 1000:.0f} mm thick",
            "visor modelled 1.5 mm thick (real PET ~0.5 mm) for stable collision",
            "masses are typical of disposable face shields (UNVERIFIED)",
        ),
    )
