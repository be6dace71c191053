"""Hood: a surgical/isolation hood over the head, ears and neck, down onto the shoulders.

Model (after the thesis, section 6.0.1: PPE as articulated rigid bodies):

* ``hood`` (free body, the root): the dome, a shell over the cranium (a
  trimesh mesh, collision by coacd hulls) that comes down over the ears,
  with the face opening cut in front from the brow down. It rests on the
  head on nine sphere pads found by casting rays at the subject's cranium:
  on the vertex, around the crown and around the skull's widest level
  (forehead, temples, back of the head), which hold it when the head bends;
  elsewhere it stands ``DOME_CLEARANCE`` off the skull, so it never reaches
  the face.
* ``cape`` (child): the collar and cape around the neck, a bell that flares
  over the shoulders, with the fringe as its lower edge. It rests on the
  shoulder girdle on four sphere pads found by rays cast down onto the
  subject's shoulders. It hangs from the dome by a slack slide along the
  neck (the fabric's give: the dome's weight stays on the head, the cape's
  on the shoulders) and a ball joint exactly where the neck's three hinges
  meet, so the dome turns with the head and the cape stays on the shoulders
  whatever the neck does. The ball has dry friction but no spring (a spring
  would roll the cape off the round girdle when the neck bends). The face
  opening goes on down into the cape to below the chin, and the collar
  stands off the face by ``NOSE_CLEARANCE`` (room for an N95 respirator
  and a face shield).

Nothing ties the hood to the person: it is held on by contact and gravity.
Every horizontal section of the dome's walls, collar and cape contains the
head's, so the hood comes off straight up over the head: the thesis'
conservative rigid stand-in for the fabric that deforms on a real removal.

Grasp sites (each z axis points into the part, the approach direction):
``crown`` (outer surface of the dome at the top/back of the crown: the
unassisted grip of the CDC N95-option surgical hood, DOFFING_PROTOCOLS.md)
and ``fringe_left``/``fringe_right`` (the wearer's left and right front of
the fringe, which the wearer turns up into the robot's grippers, as in the
thesis' assisted removal: z horizontal toward the wearer, y up, so the
jaws close on the turned-up hem above and below it), and ``hem_left``/
``hem_right`` beside them on the hem, where the wearer's hands hold the
fringe up into the grippers (the set-up step).

Sizes: the shells are made once at the reference (ANSUR II mean male) head
and scaled per subject: the dome and collar by the cranium the rays measure
(head length, breadth and height), the cape's height by the head joint's
height above the shoulder girdle (neck length and shoulder height). The
build checks the collar against the subject's face (nose, chin) and neck
circumference, and the cape's pads against the shoulder breadth.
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
from doffsim.ppe.item import PpeDesign, new_item_spec, pose
from doffsim.ppe.meshes import MeshPart, add_mesh_part, decompose
from doffsim.validation import FrozenMap

NAME = "hood"
CAPE = "cape"
BALL = "cape_ball"
SITES = FrozenMap({"crown": "hand", "crown_left": "hand", "crown_right": "hand",
                   "fringe_left": "gripper", "fringe_right": "gripper",
                   "hem_left": "hand", "hem_right": "hand"})
#: Light blue of SMS polypropylene surgical hoods; pads are collision only.
FABRIC_RGBA = (0.50, 0.68, 0.86, 1.0)
HEM_RGBA = (0.36, 0.52, 0.72, 1.0)

#: Reference head [m]: ANSUR II male means (HUMAN_DATA.md 4a); the doffsim
#: cranium is a capsule as long as the head and as wide as it is broad.
REF_HEAD_LENGTH = 0.1995
REF_HEAD_BREADTH = 0.1543
#: Shell wall thickness [m] (estimate: thick enough for stable hulls; the
#: fabric itself is under 1 mm).
SHELL_THICKNESS = 0.003
#: Gap between the dome and the skull, bridged by the pads [m] (estimate: a
#: loose one-size hood over hair).
DOME_CLEARANCE = 0.012
PAD_RADIUS = 0.5 * DOME_CLEARANCE  # [m]: the pads fill the gap
PAD_FRICTION = (1.0, 0.005, 0.0001)  # STACK_NOTES: pads with friction 1.0 held the goggles
#: Reference dome (mesh frame: the cranium's centre at its widest level) [m]:
#: semi-axes of the inner surface, the wall's depth below the widest level
#: (down over the ears to the head joint), the brow (top of the face opening)
#: below it, and the opening's half angle about the front.
DOME_A = 0.5 * REF_HEAD_LENGTH + DOME_CLEARANCE
DOME_B = 0.5 * REF_HEAD_BREADTH + DOME_CLEARANCE
DOME_WALL_DEPTH = 0.085
#: How much lower the wall reaches at the back, over the nape, so that no
#: gap opens above the collar when the head bends forward [m] (estimate).
DOME_NAPE_DEPTH = 0.030
DOME_BROW_DEPTH = 0.018
DOME_OPENING = math.radians(65.0)
#: The face stays this far inside the collar [m] (estimate: room for an N95
#: respirator over nose and mouth).
NOSE_CLEARANCE = 0.030
#: Reference nose tip ahead of the cranium's centre and chin (menton) below
#: the head joint [m], measured on the reference doffsim human.
REF_NOSE_AHEAD = 0.1128
REF_CHIN_DROP = 0.0753
CHIN_CLEARANCE = 0.015  # [m] the face opening reaches this far below the chin
#: Gap between the dome's outside and the collar's inside [m].
COLLAR_GAP = 0.002
#: Fit checks [m]: the collar's least clearance around the neck, and the
#: cape's pads at least this far inside the acromia (estimates).
NECK_CLEARANCE = 0.02
SHOULDER_MARGIN = 0.02
#: Reference cape (mesh frame: under the cranium's centre, at the head joint's
#: height) [m]: collar top above the head joint; the hem over the shoulders
#: below it (the reference shoulder girdle is 0.138 m down, less the pads),
#: and lower in front and behind by the droops; the hem's half-depths in
#: front and behind and its half-breadth; where the flare over the shoulders
#: starts (fraction of the height). Estimates, for a cape to the upper chest.
CAPE_TOP = 0.012
CAPE_DROP = 0.126
CAPE_DROOP_FRONT = 0.080
CAPE_DROOP_BACK = 0.030
HEM_FRONT = 0.170
HEM_BACK = 0.150
HEM_B = 0.165
CAPE_KNEE = 0.70
#: Fringe grasp sites: angle from the front, height above the hem, and the
#: stand-off outside the fabric where the tool centre point goes [m].
FRINGE_ANGLE = math.radians(40.0)
FRINGE_HEIGHT = 0.012
FRINGE_STANDOFF = 0.005
#: The hands' grips on the hem: this far outboard of each fringe site [m]
#: (clear of the waiting gripper's body and fingers: at 5 cm the hands hit
#: them) and this far below it (fingers under the hem) (UNVERIFIED).
HEM_GRIP_OUTBOARD = 0.10
HEM_GRIP_BELOW = 0.02
#: Dome pads: (polar angle from the top, azimuth from the front) [rad] of the
#: rays cast at the cranium's centre: the vertex, then front, sides and back
#: around the crown and near the widest level (which stop the dome sliding
#: when the head bends; they clear the skull as the hood lifts).
DOME_PADS = (
    (0.0, 0.0),
    *(
        (math.radians(polar), math.radians(azimuth))
        for polar in (40.0, 80.0)
        for azimuth in (0.0, 90.0, 180.0, 270.0)
    ),
)
#: Binding along the face opening and the fringe (visual) [m].
HEM_RADIUS = 0.0035
#: Crown site: polar angle behind the top of the dome.
CROWN_ANGLE = math.radians(25.0)
#: The two hands' crown grips (``crown_left``, ``crown_right``: the CDC's
#: "both hands at the top or back of the crown"): polar angle from the top
#: and azimuth from the front, mirrored (doffsim choice: just behind the
#: ears' line, where a hand reaches over the head from its own side; at
#: 125 deg, 7 cm apart, the hands got in each other's way and 2 right hands
#: in 20 subjects stopped 5 cm short; 100 deg reached on all the subjects tried).
CROWN_GRIP = (math.radians(35.0), math.radians(100.0))
#: The pinch holds a fold of fabric lifted off the dome: the grip point
#: stands this far outside the shell [m] (estimate: a finger's thickness).
CROWN_STANDOFF = 0.025
#: Cape pads: on the shoulder girdle at this fraction of the hem's half
#: breadth, in front of and behind its crest where the surface slopes by
#: PAD_SLOPE, so that they also hold the cape from sliding forward or back.
CAPE_PAD_FRACTION = 0.85
PAD_SLOPE = math.radians(35.0)
#: Mass [kg]: typical disposable hoods 40-80 g (UNVERIFIED), split between
#: dome and cape by fabric area.
MASS = 0.060
#: Ball joint between dome and cape at the head joint. No spring: a spring
#: would pass the neck's bending on to the cape, which the round shoulder
#: girdle cannot stop from rolling. Dry friction [N·m] instead holds the
#: ~27 g dome upright over a lifted cape (its gravity moment, about 0.025
#: N·m/rad, stays below it up to ~14 degrees of tilt) and passes on less than
#: half of what the cape's pads can hold by friction (about 0.015 N·m);
#: damping [N·m·s/rad] and cone limit [rad] (estimates).
BALL_FRICTION = 0.006
BALL_DAMPING = 0.005
BALL_RANGE = math.radians(30.0)
#: Slack slide along the neck between dome and cape [m], free within its
#: range (the fabric's give), so that the dome rests on the head and the cape
#: on the shoulders, each under its own weight; damping [N·s/m] (estimate).
SLACK_RANGE = (-0.012, 0.012)
SLACK_DAMPING = 0.5
SLACK = "cape_slack"


class Cranium(NamedTuple):
    """The subject's cranium as the rays measure it, in the head frame [m].

    Attributes:
        centre: Midpoint between the glabella and the back of the head, at
            the cranium's widest level (x, 0, z).
        half_length: Half the front-to-back extent.
        half_breadth: Half the side-to-side extent.
        height: The vertex above the widest level.
    """

    centre: np.ndarray
    half_length: float
    half_breadth: float
    height: float


def _measure_cranium(surface: HumanSurface) -> Cranium:
    """Finds the cranium's widest level, breadth, length and top by ray casts."""
    top = surface.cast("head", [0.0, 0.0, 0.5], [0.0, 0.0, -1.0])[2]
    levels = np.arange(top - 0.12, top - 0.02, 0.002)
    widths = [surface.cast("head", [0.0, 0.5, z], [0.0, -1.0, 0.0])[1] for z in levels]
    level = float(levels[int(np.argmax(widths))])
    half_breadth = float(max(widths))
    front = surface.cast("head", [0.5, 0.0, level], [-1.0, 0.0, 0.0])[0]
    back = surface.cast("head", [-0.5, 0.0, level], [1.0, 0.0, 0.0])[0]
    centre = np.array([0.5 * (front + back), 0.0, level])
    top = surface.cast("head", [centre[0], 0.0, 0.5], [0.0, 0.0, -1.0])[2]
    return Cranium(centre, 0.5 * float(front - back), half_breadth, float(top - level))


def _hit_and_normal(
    surface: HumanSurface, body: str, origin: np.ndarray, direction: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Where a ray hits the human and the outward surface normal there (three rays)."""
    d = np.asarray(direction, float)
    d = d / np.linalg.norm(d)
    u = np.cross(d, [0.0, 0.0, 1.0] if abs(d[2]) < 0.9 else [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(d, u)
    hit = surface.cast(body, origin, d)
    a = surface.cast(body, np.asarray(origin) + 0.001 * u, d)
    b = surface.cast(body, np.asarray(origin) + 0.001 * v, d)
    normal = np.cross(a - hit, b - hit)
    normal /= np.linalg.norm(normal)
    if normal @ d > 0:
        normal = -normal
    return hit, normal


# Meshes -----------------------------------------------------------------------


def _grid_shell(outer: np.ndarray, inner: np.ndarray, keep: np.ndarray) -> trimesh.Trimesh:
    """A watertight shell between two surfaces sampled on one periodic grid.

    Args:
        outer: Outer surface points (n_u, n_v, 3), periodic in u (angles about
            z, counterclockwise from above), v from the top down; row v = 0 may
            be a pole (all its points equal).
        inner: Inner surface points, same shape.
        keep: Which grid cells (n_u, n_v - 1) are fabric; the rest are holes.

    Raises:
        ModelError: If the result is not a closed, consistently wound volume.
    """
    n_u, n_v, _ = outer.shape
    pole = bool(np.allclose(outer[:, 0], outer[0, 0]))
    vertices, index = [], {}
    for layer, points in enumerate((outer, inner)):
        for j in range(n_v):
            for i in range(n_u):
                key = (layer, 0 if (pole and j == 0) else i, j)
                if key not in index:
                    index[key] = len(vertices)
                    vertices.append(points[i, j])

    def vid(layer: int, i: int, j: int) -> int:
        return index[(layer, 0 if (pole and j == 0) else i % n_u, j)]

    faces = []

    def quad(a: int, b: int, c: int, d: int) -> None:
        for tri in ((a, b, c), (a, c, d)):
            if len(set(tri)) == 3:
                faces.append(tri)

    for i in range(n_u):
        for j in range(n_v - 1):
            if not keep[i, j]:
                continue
            a, b, c, d = (i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)
            quad(vid(0, *a), vid(0, *d), vid(0, *c), vid(0, *b))  # outer: normals outward
            quad(vid(1, *a), vid(1, *b), vid(1, *c), vid(1, *d))  # inner: toward the head
            # Rims where the fabric ends (holes, the grid's top and bottom), wound
            # along the cell's a-b-c-d cycle so they match both layers.
            for p0, p1, neighbour in (
                (a, b, keep[i, j - 1] if j > 0 else pole),
                (b, c, keep[(i + 1) % n_u, j]),
                (c, d, keep[i, j + 1] if j < n_v - 2 else False),
                (d, a, keep[i - 1, j]),
            ):
                if not neighbour:
                    quad(vid(0, *p0), vid(0, *p1), vid(1, *p1), vid(1, *p0))
    mesh = trimesh.Trimesh(np.array(vertices), np.array(faces), process=True)
    if not (mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0):
        raise ModelError("the hood shell mesh is not a closed volume (a mesh generator bug)")
    return mesh


def _normals(points: np.ndarray) -> np.ndarray:
    """Unit normals (n_u, n_v, 3) of a surface grid, periodic in u, pointing outward."""
    du = np.roll(points, -1, axis=0) - np.roll(points, 1, axis=0)
    dv = np.gradient(points, axis=1)
    normals = np.cross(du, dv)
    length = np.linalg.norm(normals, axis=-1, keepdims=True)
    flat = length[..., 0] < 1e-12  # a pole: take the next row's mean
    normals = np.where(length > 1e-12, normals / np.maximum(length, 1e-12), 0.0)
    if flat.any():
        normals[flat] = normals[:, 1].mean(axis=0)
    normals /= np.linalg.norm(normals, axis=-1, keepdims=True)
    centre = points.reshape(-1, 3).mean(axis=0)
    if np.sum(normals * (points - centre)) < 0:
        normals = -normals
    return normals


def _shell(inner: np.ndarray, keep: np.ndarray) -> trimesh.Trimesh:
    """A fabric shell SHELL_THICKNESS thick, outward from the inner surface grid."""
    return _grid_shell(inner + SHELL_THICKNESS * _normals(inner), inner, keep)


def _angles(half_open: float, n_open: int, n_rest: int) -> np.ndarray:
    """Angles about the front [rad], counterclockwise, with grid lines at +-half_open."""
    front = np.linspace(-half_open, half_open, n_open + 1)[:-1]
    rest = np.linspace(half_open, 2 * math.pi - half_open, n_rest + 1)[:-1]
    return np.concatenate([front, rest])


def _open_front(theta: np.ndarray, half_open: float) -> np.ndarray:
    """Cells whose middle angle lies within +-half_open of the front."""
    mid = np.angle(np.exp(1j * (theta + 0.5 * np.diff(theta, append=theta[0] + 2 * math.pi))))
    return np.abs(mid) < half_open


def _dome_depth(theta: np.ndarray) -> np.ndarray:
    """How far the reference dome's wall reaches below the widest level [m]: lower at the nape."""
    return DOME_WALL_DEPTH + DOME_NAPE_DEPTH * np.maximum(0.0, -np.cos(theta)) ** 2


def _dome_point(theta: np.ndarray, phi: np.ndarray | None, t: np.ndarray | None) -> np.ndarray:
    """Inner surface of the reference dome (n_theta, n, 3) [m].

    Args:
        theta: Angles about the front [rad].
        phi: Polar angles of the cap from the top [rad], or None for the wall.
        t: Fractions of the wall from the brow (0) down to its lower edge (1).
    """
    if phi is not None:
        return np.stack(
            [
                DOME_A * np.outer(np.cos(theta), np.sin(phi)),
                DOME_B * np.outer(np.sin(theta), np.sin(phi)),
                DOME_B * np.outer(np.ones_like(theta), np.cos(phi)),
            ],
            axis=-1,
        )
    z = -DOME_BROW_DEPTH - np.outer(_dome_depth(theta) - DOME_BROW_DEPTH, t)
    return np.stack(
        [
            DOME_A * np.outer(np.cos(theta), np.ones_like(t)),
            DOME_B * np.outer(np.sin(theta), np.ones_like(t)),
            z,
        ],
        axis=-1,
    )


def dome_mesh(fine: bool = False) -> trimesh.Trimesh:
    """The reference dome: an ellipsoidal cap, walls down over the ears, the face opening.

    Args:
        fine: The finer mesh that is drawn (the coarse one is decomposed).
    """
    k = 2 if fine else 1
    theta = _angles(DOME_OPENING, 8 * k, 24 * k)
    phi = np.linspace(0.0, 0.5 * math.pi, 8 * k + 1)
    walls = np.linspace(0.0, 1.0, 2 * k + 1)
    inner = np.concatenate([_dome_point(theta, phi, None), _dome_point(theta, None, walls)], 1)
    keep = np.ones((len(theta), inner.shape[1] - 1), dtype=bool)
    below_brow = np.arange(len(phi), keep.shape[1])  # the cell from the equator to the brow stays
    keep[np.ix_(_open_front(theta, DOME_OPENING), below_brow)] = False
    return _shell(inner, keep)


class _CapeShape(NamedTuple):
    """The reference collar, derived from the dome and the reference face [m, rad].

    Attributes:
        a_front: Collar's inner half-depth ahead of the cranium's centre.
        a_back: Collar's inner half-depth behind it.
        b_top: Collar's inner half-breadth.
        opening: Half angle of the face opening, continuing the dome's.
        chin_row: Height fraction where the front panel starts, below the chin.
    """

    a_front: float
    a_back: float
    b_top: float
    opening: float
    chin_row: float


def _cape_shape() -> _CapeShape:
    a_front = REF_NOSE_AHEAD + NOSE_CLEARANCE
    return _CapeShape(
        a_front=a_front,
        a_back=DOME_A + SHELL_THICKNESS + COLLAR_GAP,
        b_top=DOME_B + SHELL_THICKNESS + COLLAR_GAP,
        opening=math.acos(DOME_A * math.cos(DOME_OPENING) / a_front),
        chin_row=(CAPE_TOP + REF_CHIN_DROP + CHIN_CLEARANCE)
        / (CAPE_TOP + CAPE_DROP + CAPE_DROOP_FRONT),
    )


def _cape_point(shape: _CapeShape, theta: float, s: float) -> np.ndarray:
    """A point of the reference cape's inner surface [m]; s = 0 the collar top, 1 the hem.

    The collar is an egg-shaped tube (deeper in front, for the face) that
    flares below CAPE_KNEE over the shoulders; the hem hangs lower in front
    and behind than over the shoulders.
    """
    c, s_theta = math.cos(theta), math.sin(theta)
    front = c >= 0.0
    flare = max(0.0, (s - CAPE_KNEE) / (1.0 - CAPE_KNEE)) ** 2
    a_top = shape.a_front if front else shape.a_back
    a = a_top + ((HEM_FRONT if front else HEM_BACK) - a_top) * flare
    b = shape.b_top + (HEM_B - shape.b_top) * flare
    hem = -CAPE_DROP - (CAPE_DROOP_FRONT if front else CAPE_DROOP_BACK) * c * c
    return np.array([a * c, b * s_theta, CAPE_TOP + (hem - CAPE_TOP) * s])


def _cape_rows(shape: _CapeShape, k: int) -> np.ndarray:
    flare = CAPE_KNEE + (1.0 - CAPE_KNEE) * np.linspace(0.0, 1.0, 4 * k + 1)
    return np.unique(
        np.concatenate(
            [
                np.linspace(0.0, shape.chin_row, 3 * k + 1),
                np.linspace(shape.chin_row, CAPE_KNEE, 2 * k + 1),
                flare,
            ]
        ).round(12)
    )


def cape_mesh(fine: bool = False) -> trimesh.Trimesh:
    """The reference collar and cape, open in front down to below the chin.

    Args:
        fine: The finer mesh that is drawn (the coarse one is decomposed).
    """
    k = 2 if fine else 1
    shape = _cape_shape()
    theta = _angles(shape.opening, 10 * k, 30 * k)
    rows = _cape_rows(shape, k)
    inner = np.array([[_cape_point(shape, t, s) for s in rows] for t in theta])
    keep = np.ones((len(theta), len(rows) - 1), dtype=bool)
    above_chin = np.flatnonzero(rows[:-1] < shape.chin_row - 1e-9)
    keep[np.ix_(_open_front(theta, shape.opening), above_chin)] = False
    return _shell(inner, keep)


def _parts() -> tuple[MeshPart, MeshPart]:
    """Dome and cape: fine meshes drawn, coarse ones decomposed by coacd (cached on disk).

    Built anew for each fit (0.08 s once the hulls are on disk); a run keeps
    the fitted hood (:meth:`doffsim.context.RunContext.ppe_design`).
    """
    return (
        MeshPart(dome_mesh(fine=True), decompose(dome_mesh()).hulls),
        MeshPart(cape_mesh(fine=True), decompose(cape_mesh()).hulls),
    )


# Bodies -----------------------------------------------------------------------


class _Fit(NamedTuple):
    """Where and how large the hood is on one subject (head frame) [m]."""

    cranium: Cranium
    dome_scale: np.ndarray  # (3,) scale of the reference dome
    cape_scale: np.ndarray  # (3,) scale of the reference cape


def _fit(anthropometry: Anthropometry, surface: HumanSurface) -> _Fit:
    """Scales the reference hood to the subject's cranium and shoulders.

    Raises:
        ModelError: If the collar would touch the face or neck, or the cape
            would not rest on the shoulders.
    """
    cranium = _measure_cranium(surface)
    sx = (cranium.half_length + DOME_CLEARANCE) / DOME_A
    sy = (cranium.half_breadth + DOME_CLEARANCE) / DOME_B
    sz = (cranium.height + DOME_CLEARANCE) / DOME_B
    pad_y = CAPE_PAD_FRACTION * HEM_B * sy
    girdle = surface.cast("head", [0.0, pad_y, 0.0], [0.0, 0.0, -1.0])[2]
    fit = _Fit(
        cranium,
        np.array([sx, sy, sz]),
        np.array([sx, sy, (-girdle - 2.0 * PAD_RADIUS) / CAPE_DROP]),
    )
    problems = _fit_problems(anthropometry, surface, fit)
    if problems:
        raise ModelError("the hood does not fit this subject: " + "; ".join(problems))
    return fit


def _fit_problems(anthropometry: Anthropometry, surface: HumanSurface, fit: _Fit) -> list[str]:
    """What keeps the scaled hood from fitting: the collar against face and neck, the pads."""
    shape = _cape_shape()
    sx, sy = fit.dome_scale[:2]
    sellion = surface.site("sellion", "head")[2]
    chin = sellion - anthropometry.face_length
    face_front = max(
        surface.cast("head", [0.5, 0.0, z], [-1.0, 0.0, 0.0])[0]
        for z in np.linspace(chin, sellion, 12)
    )
    nose_gap = fit.cranium.centre[0] + shape.a_front * sx - face_front
    chin_gap = chin - fit.cape_scale[2] * _cape_point(shape, 0.0, shape.chin_row)[2]
    neck_gap = shape.b_top * sy - anthropometry.neck_circumference / (2 * math.pi)
    pad_y = CAPE_PAD_FRACTION * HEM_B * sy
    problems = []
    if nose_gap < 0.5 * NOSE_CLEARANCE:
        problems.append(f"the collar is only {nose_gap:.3f} m in front of the face")
    if chin_gap < 0.5 * CHIN_CLEARANCE:
        problems.append(f"the front panel starts only {chin_gap:.3f} m below the chin")
    if neck_gap < NECK_CLEARANCE:
        problems.append(f"the collar clears the neck by only {neck_gap:.3f} m")
    if pad_y > 0.5 * anthropometry.shoulder_breadth - SHOULDER_MARGIN:
        problems.append(
            f"the cape's pads ({pad_y:.3f} m out) would miss the shoulders (too narrow)"
        )
    return problems


def _scaled(mesh: trimesh.Trimesh, scale: np.ndarray) -> trimesh.Trimesh:
    out = mesh.copy()
    out.apply_transform(np.diag([*scale, 1.0]))
    return out


def _set_shell_inertial(
    body: mujoco.MjsBody, mesh: trimesh.Trimesh, pos: np.ndarray, mass: float
) -> None:
    """Mass, centre and full inertia of a uniform shell (mesh in the body at ``pos``)."""
    props = mesh.mass_properties
    inertia = props["inertia"] * mass / props["volume"]
    body.explicitinertial = True
    body.mass = mass
    body.ipos = (pos + props["center_mass"]).tolist()
    body.fullinertia = [
        inertia[0, 0],
        inertia[1, 1],
        inertia[2, 2],
        inertia[0, 1],
        inertia[0, 2],
        inertia[1, 2],
    ]


def _add_pad(body, classes, name: str, hit: np.ndarray, normal: np.ndarray, origin) -> None:
    """A sphere pad resting on the skin at ``hit`` (head frame), in a body at ``origin``."""
    body.add_geom(
        default=classes.collision,
        name=name,
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        pos=(hit + PAD_RADIUS * normal - origin).tolist(),
        size=[PAD_RADIUS, 0, 0],
        friction=list(PAD_FRICTION),
    )


def _add_hem(body, classes, points: np.ndarray, closed: bool = False) -> None:
    """The binding along a fabric edge (visual capsules through ``points`` (n, 3) [m])."""
    if closed:
        points = np.vstack([points, points[:1]])
    for p0, p1 in itertools.pairwise(points):
        if np.linalg.norm(p1 - p0) < 1e-6:
            continue  # a corner listed twice
        body.add_geom(
            default=classes.visual,
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[*p0, *p1],
            size=[HEM_RADIUS, 0, 0],
            rgba=list(HEM_RGBA),
        )


def _site_frame(z_axis: np.ndarray, up: np.ndarray) -> list[float]:
    """Site axes (MuJoCo ``xyaxes``): z along ``z_axis``, y as close to ``up`` as can be."""
    z = z_axis / np.linalg.norm(z_axis)
    y = up - (up @ z) * z
    y /= np.linalg.norm(y)
    return [*np.cross(y, z), *y]


def _add_dome(spec, classes, surface: HumanSurface, fit: _Fit, mass: float,
              part: MeshPart) -> mujoco.MjsBody:
    """The root body (frame at the cranium's centre): shell, pads, hem, crown site."""
    c, scale = fit.cranium.centre, fit.dome_scale
    dome = spec.worldbody.add_body(name=NAME)
    dome.add_freejoint(name=f"{NAME}_free")
    add_mesh_part(
        spec, dome, "dome", part, classes.visual, classes.collision, tuple(scale), rgba=FABRIC_RGBA
    )
    _set_shell_inertial(dome, _scaled(part.visual, scale), np.zeros(3), mass)
    # Pads where rays from DOME_PADS directions hit the cranium.
    for k, (polar, azimuth) in enumerate(DOME_PADS):
        d = np.array(
            [
                math.sin(polar) * math.cos(azimuth),
                math.sin(polar) * math.sin(azimuth),
                math.cos(polar),
            ]
        )
        hit, normal = _hit_and_normal(surface, "head", c + 0.4 * d, -d)
        _add_pad(dome, classes, f"dome_pad{k}", hit, normal, c)
    # Binding round the face opening: up one side, across the brow, down the other.
    middle = 0.5 * SHELL_THICKNESS
    side = np.linspace(1.0, 0.0, 6)
    brow = np.linspace(DOME_OPENING, -DOME_OPENING, 13)
    edge = np.concatenate(
        [
            _dome_point(np.array([DOME_OPENING]), None, side)[0],
            _dome_point(brow, None, np.array([0.0]))[:, 0],
            _dome_point(np.array([-DOME_OPENING]), None, side[::-1])[0],
        ]
    )
    _add_hem(dome, classes, _outward(edge, middle) * scale)
    _add_crown(dome, scale)
    return dome


def _add_crown(dome, scale: np.ndarray) -> None:
    """The crown grasp sites on the dome's outside.

    ``crown`` is CROWN_ANGLE behind the top; ``crown_left``/``crown_right``
    at CROWN_GRIP on either side, CROWN_STANDOFF off the shell.
    """
    a, b, h = (np.array([DOME_A, DOME_B, DOME_B]) + SHELL_THICKNESS) * scale
    polar, azimuth = CROWN_GRIP
    grips = {  # name: (polar angle, azimuth, stand-off off the shell [m])
        "crown": (CROWN_ANGLE, math.pi, 0.0),
        "crown_left": (polar, azimuth, CROWN_STANDOFF),
        "crown_right": (polar, -azimuth, CROWN_STANDOFF),
    }
    for name, (polar, azimuth, standoff) in grips.items():
        direction = np.array([math.sin(polar) * math.cos(azimuth),
                              math.sin(polar) * math.sin(azimuth), math.cos(polar)])
        point = direction * np.array([a, b, h])
        inward = -point / np.array([a, b, h]) ** 2  # the ellipsoid's normal, inward
        point = point - standoff * inward / np.linalg.norm(inward)
        dome.add_site(
            name=name,
            pos=point.tolist(),
            size=[0.006, 0, 0],
            xyaxes=_site_frame(inward, np.array([1.0, 0.0, 0.0])),
            group=4,
        )


def _outward(points: np.ndarray, distance: float) -> np.ndarray:
    """Points moved ``distance`` out from the vertical axis (horizontally) [m]."""
    radial = points * np.array([1.0, 1.0, 0.0])
    return points + distance * radial / np.linalg.norm(radial, axis=-1, keepdims=True)


def _cape_normal(shape: _CapeShape, theta: float, s: float) -> np.ndarray:
    """Outward unit normal of the reference cape's surface."""
    e = 1e-4
    du = _cape_point(shape, theta + e, s) - _cape_point(shape, theta - e, s)
    dv = _cape_point(shape, theta, min(s + e, 1.0)) - _cape_point(shape, theta, max(s - e, 0.0))
    n = np.cross(du, dv)
    n /= np.linalg.norm(n)
    return n if n @ (_cape_point(shape, theta, s) * [1.0, 1.0, 0.0]) > 0 else -n


def _shoulder_pads(surface: HumanSurface, y: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """Two pad seats on the shoulder at ``y`` (head frame): in front of and behind the crest.

    Rays cast down find the crest of the shoulder girdle near the head joint
    and, walking out each side of it, the first point where the surface
    slopes by PAD_SLOPE.

    Raises:
        ModelError: If no such slope lies within 6 cm of the crest.
    """

    def down(x: float) -> tuple[np.ndarray, np.ndarray]:
        return _hit_and_normal(surface, "head", [x, y, 0.0], [0.0, 0.0, -1.0])

    xs = np.linspace(-0.03, 0.03, 31)
    crest = float(xs[int(np.argmax([down(x)[0][2] for x in xs]))])
    seats = []
    for step in (0.002, -0.002):
        for x in crest + step * np.arange(1, 31):
            hit, normal = down(float(x))
            if normal[2] <= math.cos(PAD_SLOPE):
                seats.append((hit, normal))
                break
        else:
            raise ModelError(f"no shoulder slope found for the hood's cape pads at y = {y:.3f} m")
    return seats


def _add_cape(spec, dome, classes, surface: HumanSurface, fit: _Fit, mass: float,
              part: MeshPart) -> None:
    """The cape: ball-jointed at the head joint, pads on the shoulders, hems, fringe sites."""
    c, scale = fit.cranium.centre, fit.cape_scale
    # Body frame at the head joint (the origin of the head frame).
    cape = dome.add_body(name=CAPE, pos=(-c).tolist())
    cape.add_joint(
        name=SLACK,
        type=mujoco.mjtJoint.mjJNT_SLIDE,
        axis=[0.0, 0.0, 1.0],
        range=list(SLACK_RANGE),
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        damping=SLACK_DAMPING,
    )
    cape.add_joint(
        name=BALL,
        type=mujoco.mjtJoint.mjJNT_BALL,
        range=[0.0, BALL_RANGE],
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        frictionloss=BALL_FRICTION,
        damping=BALL_DAMPING,
    )
    pos = np.array([c[0], 0.0, 0.0])  # the mesh frame, under the cranium's centre
    add_mesh_part(
        spec,
        cape,
        "cape",
        part,
        classes.visual,
        classes.collision,
        tuple(scale),
        pos=tuple(pos),
        rgba=FABRIC_RGBA,
    )
    _set_shell_inertial(cape, _scaled(part.visual, scale), pos, mass)
    pad_y = CAPE_PAD_FRACTION * HEM_B * scale[1]
    for k, (hit, normal) in enumerate(
        pad for side in (1.0, -1.0) for pad in _shoulder_pads(surface, side * pad_y)
    ):
        _add_pad(cape, classes, f"cape_pad{k}", hit, normal, np.zeros(3))
    _add_cape_edges(cape, classes, scale, pos)


def _on_cape(theta: float, s: float, out: float, scale: np.ndarray, pos: np.ndarray) -> np.ndarray:
    """The cape's point at (theta, s), ``out`` outward of the inner surface, in the body [m]."""
    shape = _cape_shape()
    normal = _cape_normal(shape, theta, s)
    return (_cape_point(shape, theta, s) + out * normal) * scale + pos


def _add_cape_edges(cape, classes, scale: np.ndarray, pos: np.ndarray) -> None:
    """Bindings round the face opening and the fringe; the fringe grasp sites."""
    shape = _cape_shape()
    middle = 0.5 * SHELL_THICKNESS
    rows = _cape_rows(shape, 1)
    collar = rows[rows <= shape.chin_row]  # down one side, across below the chin, up
    opening = [(shape.opening, s) for s in collar]
    opening += [(t, shape.chin_row) for t in np.linspace(shape.opening, -shape.opening, 13)[1:]]
    opening += [(-shape.opening, s) for s in collar[::-1][1:]]
    _add_hem(cape, classes, np.array([_on_cape(t, s, middle, scale, pos) for t, s in opening]))
    fringe = np.linspace(0.0, 2 * math.pi, 48, endpoint=False)
    hem = np.array([_on_cape(t, 1.0, middle, scale, pos) for t in fringe])
    _add_hem(cape, classes, hem, closed=True)
    for name, sign in (("fringe_left", 1.0), ("fringe_right", -1.0)):
        theta = sign * FRINGE_ANGLE
        normal = _cape_normal(shape, theta, 1.0) / scale
        horizontal = normal * [1.0, 1.0, 0.0] / np.linalg.norm(normal[:2])
        point = (
            _on_cape(theta, 1.0, SHELL_THICKNESS, scale, pos)
            + FRINGE_STANDOFF * horizontal
            + np.array([0.0, 0.0, FRINGE_HEIGHT])
        )
        cape.add_site(
            name=name,
            pos=point.tolist(),
            size=[0.006, 0, 0],
            xyaxes=_site_frame(-horizontal, np.array([0.0, 0.0, 1.0])),
            group=4,
        )
        # The hand's grip on the hem beside it (the set-up step: the wearer
        # holds the fringe up into the gripper from under it, outboard of
        # its jaws).
        grip = point + np.array([0.0, sign * HEM_GRIP_OUTBOARD, -HEM_GRIP_BELOW])
        cape.add_site(
            name=name.replace("fringe", "hem"),
            pos=grip.tolist(),
            size=[0.006, 0, 0],
            xyaxes=_site_frame(np.array([0.0, 0.0, 1.0]), horizontal),
            group=4,
        )  # z axis up: the palm under the hem, lifting it


def build_hood(anthropometry: Anthropometry, surface: HumanSurface | None = None) -> PpeDesign:
    """Builds a hood fitted to one subject (worn pose in the head frame).

    Args:
        anthropometry: The subject.
        surface: The subject's collision surface (built here if not given).

    Raises:
        ModelError: If the hood cannot be fitted to the subject.
    """
    surface = surface or HumanSurface(anthropometry)
    fit = _fit(anthropometry, surface)
    spec, classes = new_item_spec(NAME)
    dome_part, cape_part = _parts()
    dome_area = _scaled(dome_part.visual, fit.dome_scale).area
    cape_area = _scaled(cape_part.visual, fit.cape_scale).area
    dome_mass = MASS * dome_area / (dome_area + cape_area)
    dome = _add_dome(spec, classes, surface, fit, dome_mass, dome_part)
    _add_cape(spec, dome, classes, surface, fit, MASS - dome_mass, cape_part)
    return PpeDesign(
        name=NAME,
        spec=spec,
        anchor="head",
        T_anchor_item=pose(fit.cranium.centre),
        joint_qpos=FrozenMap({}),
        grasp_sites=SITES,
        notes=(
            "rigid hood: dome on the cranium (9 pads), cape on a slack slide and a ball "
            "joint at the head joint, resting on the shoulder girdle (4 pads); no ties",
            f"mass {MASS * 1000:.0f} g (typical 40-80 g, UNVERIFIED)",
        ),
    )
