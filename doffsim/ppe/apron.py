"""Apron: a disposable polyethylene bib apron as three hinged rigid panels.

Model (after the thesis, section 6.0.1, DOFFING_PROTOCOLS.md and STACK_NOTES.md):

* ``apron`` (the root, a free body): the bib, from the suprasternal notch to
  the chest line, tilted forward over the upper chest; narrower at the top
  (the neck) than at the bottom. Rests on the chest on two sphere pads.
* ``middle`` (child, the hinge ``chest_fold`` at the chest line): from the
  chest line to just above the lumbar joint; rests on the waist on two pads.
* ``skirt`` (child of ``middle``, the hinge ``waist_fold`` at the waist):
  hangs freely in front of the hips and thighs down to just below the knees.

Each panel is a thin sheet curved about a vertical axis (a trimesh mesh;
collision: coacd hulls, made once at a reference size and scaled per
subject). The hinges pitch about the person's left-right axis, so the apron
can fold and roll forward and down; the panels never collide with each other
(doffsim.contacts), so folding is free.

Ties (``connect`` equalities released by ``doffsim.ppe.ties.TieMonitor``):
``neck_loop`` from the bib to the back of the neck at the cervicale (the
loop over the neck) and ``waist_tie`` from the middle panel to the back of
the waist. Both are pulled forward when the front of the apron is pulled.
The named event :func:`lift_neck_loop` lets the neck loop go as the wearer
lifts it over the head by its ends (the ``over_head`` technique); the loop
itself is not a body (the drawn one hugs the neck, 0.33-0.40 m around,
shorter than a real loop, which passes over the head when the apron is put
on).

Grasp sites (z axis into the sheet, from the front): ``neck_left`` and
``neck_right`` near the bib's top corners (where two grippers hold the bib
top), ``pinch_left`` and ``pinch_right`` below them (where the wearer's
hands pinch the bib to tear the neck loop, ``PINCH_U``/``PINCH_V``), and
``waist_left`` and ``waist_right`` near the middle panel's side edges at
the level of the waist tie.

The person's forearms pass through the panels (``ARM_BODIES``: a film gives
way around a forearm; MuJoCo contact excludes, ``PpeDesign.excludes``).

Fitting (rays at the subject's collision surface, torso frame, neutral
posture): a grid of rays from the front measures the chest, waist, hips,
thighs and the hanging arms and hands; every panel's collision hulls clear
them by at least ``MIN_GAP``. The bib's top edge sits as far back as the
neck and shoulder girdle allow and the bib tilts forward just enough to clear
the chest; the chest fold goes at the height where the bib and the middle
panel follow the trunk most closely; the middle panel hangs back until it
meets the waist; the skirt hangs at its equilibrium (centre of mass under
the fold). The pads touch the body along its surface normal and the ties are
anchored on the skin, so the worn pose is free of internal forces (at rest
the ties carry the apron's weight, ~0.5 N each).

The drawn neck loop and waist ties (visual only) belong to the bib and the
middle panel and move with them after the ties release.

Sizes: half width 0.6 of the larger of the chest and waist breadths (the
hanging arms and hands bound a rigid panel's width: real 0.6-0.8 m wide
aprons wrap under the arms, a rigid sheet cannot); the bib's top is half as
wide; length from the suprasternale (at acromion height, ANSUR II) to
0.1 shank length below the knee joint (0.85 m for the 5th-percentile female,
1.06 m for the 95th-percentile male).
"""

from __future__ import annotations

import itertools
import math
from typing import NamedTuple

import mujoco
import numpy as np
import trimesh

from doffsim.errors import InvalidValueError, ModelError
from doffsim.human.anthropometry import Anthropometry
from doffsim.ppe.fitting import HumanSurface
from doffsim.ppe.item import PpeClasses, PpeDesign, Tie, new_item_spec, pose
from doffsim.ppe.meshes import MeshPart, add_mesh_part, decompose
from doffsim.scene.grasp import held_by
from doffsim.scene.names import PPE_PREFIX
from doffsim.validation import FrozenMap

NAME = "apron"
#: Bodies, top to bottom: the bib is the item's root.
BIB, MIDDLE, SKIRT = NAME, "middle", "skirt"
CHEST_FOLD, WAIST_FOLD = "chest_fold", "waist_fold"
NECK_LOOP, WAIST_TIE = "neck_loop", "waist_tie"
NECK_SITES = ("neck_left", "neck_right")
#: The wearer's pinches of the neck loop's ends, below the robot's neck sites.
PINCH_SITES = ("pinch_left", "pinch_right")
WAIST_SITES = ("waist_left", "waist_right")

#: The person's forearms do not collide with the panels: a 20 um
#: polyethylene film gives way around a forearm laid on it, which a rigid
#: panel cannot. With them colliding, a forearm laid on the bib as the hands
#: reach the neck loop (the CDC's pinch, elbow near its 150 deg limit)
#: pressed it with 30-80 N and broke both ties before any grasp (measured,
#: p50 male). The upper arms and the hands still collide (the hands grasp
#: and push).
ARM_BODIES = ("left_forearm", "right_forearm")

SHEET_RGBA = (0.88, 0.93, 0.98, 0.92)
TIE_RGBA = (0.75, 0.85, 0.95, 1.0)

#: Reference sheet [m]: inner radius of curvature, half width (chord, at the
#: bottom edge), height, thickness. Scaled per subject (x, y by the half
#: width, z by each panel's height). The real film is 20-50 um thick; the
#: rigid panel is 2 mm thick so that its hulls are solid.
REF_RADIUS = 0.34
REF_HALF_WIDTH = 0.19
REF_HEIGHT = 0.3
REF_THICKNESS = 0.002
#: The bib's top edge is this fraction of its bottom width (a bib apron).
BIB_TOP_RATIO = 0.5
#: Half width = this fraction of max(chest breadth, waist breadth) (doffsim
#: choice, kept inside the hanging arms and in front of the hands).
WIDTH_FRACTION = 0.6
#: Hem below the knee joint, as a fraction of shank length (doffsim choice:
#: "down to the knees").
HEM_BELOW_KNEE = 0.1
#: The waist fold (middle/skirt hinge) above the lumbar joint, per 1.75 m of
#: stature [m]: points above the lumbar joint stay clear of the pelvis when
#: the trunk flexes forward.
WAIST_FOLD_ABOVE_LUMBAR = 0.03
#: The waist tie above the waist fold, per 1.75 m of stature [m].
WAIST_TIE_ABOVE_FOLD = 0.02

#: Total mass [kg]: typical disposable apron 50-100 g (UNVERIFIED, issue
#: text); split between the panels by area.
MASS = 0.070
#: Release forces [N]: estimates (UNVERIFIED). People break the neck loop of
#: a disposable apron with a sharp pull and pull the waist ties apart; no
#: published strength found. STACK_NOTES: a 30 N tie held at 23 N, broke at 31 N.
NECK_LOOP_THRESHOLD = 20.0
WAIST_TIE_THRESHOLD = 25.0

#: The wearer's pinch sites (``pinch_left``, ``pinch_right``: where the hands
#: take the bib to tear the neck loop, the CDC's "pinch the neck loop near
#: the shoulders") at u = +-0.7 across and v = 0.35 down the bib, below the
#: loop's ends (doffsim choice, measured): the 6-DOF arm (no scapula, no
#: forearm pronation) reaches no higher. At the robot's neck sites (u 0.8,
#: v 0.12) 4 of 24 subjects' hands stopped 3.1-4.2 cm short (3 cm allowed);
#: at (0.8, 0.35) 1 of 23; at (0.7, 0.35) none of 23 (20 simulated subjects,
#: p5-female, p50-male, p95-male). Held 1.5-2.5 cm off the sheet instead,
#: the pinched apron ended on the body for 1-3 of 5.
PINCH_U, PINCH_V = 0.7, 0.35
PAD_RADIUS = 0.005  # [m] sphere pads (STACK_NOTES: small pads seat items)
#: Lateral position of the pads, as a fraction of the panel's half angle.
PAD_U = 0.35
#: Polyethylene film on cotton scrubs (UNVERIFIED estimate). The apron's
#: geoms have priority, so MuJoCo uses this rather than the skin's 1.0.
FRICTION = (0.4, 0.005, 0.0001)
PRIORITY = 1
#: Smallest gap between a collision hull and the person in the worn pose [m].
MIN_GAP = 0.003
#: Hinges: pitch about the left-right axis, +-170 deg. Damping: air drag and
#: the film's bending, an estimate (UNVERIFIED) that damps a swing in ~1 s.
FOLD_RANGE = math.radians(170.0)
FOLD_DAMPING = 0.01  # [N·m·s/rad]
TIE_RADIUS = 0.003  # [m] drawn neck loop and waist ties (visual only)
#: The drawn waist ties pass the sides of the waist this far ahead of and
#: behind the lumbar axis, clear of the hanging arms [m].
WAIST_SIDE_X = 0.07

#: Tilts searched when fitting panels [rad]: the bib forward up to 60 deg,
#: the middle panel from 30 deg back to 30 deg forward, the skirt forward of
#: its hanging tilt by up to 30 deg.
BIB_MAX_TILT = math.radians(60.0)
MIDDLE_TILTS = (math.radians(30.0), -math.radians(30.0))
SKIRT_MAX_TILT = math.radians(30.0)
#: Heights of the chest fold tried [m].
FOLD_STEP = 0.01
#: coacd thresholds: hulls within ~1 mm of the sheet (12 and 8 hulls).
BIB_COACD_THRESHOLD = 0.02
SHEET_COACD_THRESHOLD = 0.03
#: Ray grid for the front of the body [m].
_GRID_DY, _GRID_DZ, _GRID_HALF_Y = 0.01, 0.005, 0.32
_RAY_START = 0.6  # [m] ahead of the torso frame, in front of everything
_COLLISION_ONLY = np.array([0, 0, 0, 1, 0, 0], dtype=np.uint8)


# Mesh --------------------------------------------------------------------------


def curved_panel(
    radius: float,
    half_width: float,
    height: float,
    thickness: float,
    top_ratio: float = 1.0,
    columns: int = 16,
    rows: int = 6,
) -> trimesh.Trimesh:
    """A watertight sheet curved about a vertical axis, hanging down from its top edge.

    The inner surface passes through the origin at the middle of the top
    edge, facing -x (toward the wearer); the axis of curvature is at
    x = -radius. The sheet spans z in [-height, 0]; its half angle grows
    linearly from the top edge to the bottom edge (a trapezoid when
    ``top_ratio`` < 1).

    Args:
        radius: Inner radius of curvature [m].
        half_width: Half chord width of the bottom edge [m].
        height: Extent along z [m].
        thickness: Wall thickness, outward [m].
        top_ratio: Top edge width / bottom edge width.
        columns: Facets across.
        rows: Facets down.
    """
    a_bottom = math.asin(half_width / radius)
    a_top = math.asin(top_ratio * half_width / radius)
    v = np.linspace(0.0, 1.0, rows + 1)[:, None]
    u = np.linspace(-1.0, 1.0, columns + 1)[None, :]
    angle = u * (a_top + (a_bottom - a_top) * v)
    z = np.broadcast_to(-height * v, angle.shape)
    grids = []
    for r in (radius + thickness, radius):  # outer, inner
        grids.append(np.stack([r * np.cos(angle) - radius, r * np.sin(angle), z], axis=-1))
    vertices = np.concatenate([g.reshape(-1, 3) for g in grids])
    n = (rows + 1) * (columns + 1)
    outer = np.arange(n).reshape(rows + 1, columns + 1)
    inner = outer + n
    faces = []
    for i in range(rows):
        for j in range(columns):
            o, p = outer, inner
            faces += [
                [o[i, j], o[i + 1, j], o[i, j + 1]],
                [o[i, j + 1], o[i + 1, j], o[i + 1, j + 1]],
            ]
            faces += [
                [p[i, j], p[i, j + 1], p[i + 1, j]],
                [p[i, j + 1], p[i + 1, j + 1], p[i + 1, j]],
            ]
    for j in range(columns):  # top and bottom edges
        faces += [[outer[0, j], outer[0, j + 1], inner[0, j]]]
        faces += [[outer[0, j + 1], inner[0, j + 1], inner[0, j]]]
        faces += [[outer[rows, j], inner[rows, j], outer[rows, j + 1]]]
        faces += [[outer[rows, j + 1], inner[rows, j], inner[rows, j + 1]]]
    for i in range(rows):  # left (+y) and right (-y) edges
        c = columns
        faces += [[outer[i, c], outer[i + 1, c], inner[i, c]]]
        faces += [[outer[i + 1, c], inner[i + 1, c], inner[i, c]]]
        faces += [[outer[i, 0], inner[i, 0], outer[i + 1, 0]]]
        faces += [[outer[i + 1, 0], inner[i, 0], inner[i + 1, 0]]]
    return trimesh.Trimesh(vertices, np.array(faces), process=True)


def hull_inset(part: MeshPart, radius: float) -> float:
    """How far the collision hulls reach inside the sheet's inner surface [m].

    A hull of a curved piece fills the chord under its arc. The inner surface
    is the cylinder of ``radius`` about the vertical axis at x = -radius;
    the result is ``radius`` minus the hulls' least distance from that axis
    (exact: the least distance of a convex polytope from a line is reached
    on the edges of its projection).
    """
    axis = np.array([-radius, 0.0])
    least = math.inf
    for vertices, faces in part.hulls:
        xy = vertices[:, :2] - axis
        for a, b in ((0, 1), (1, 2), (2, 0)):
            p, q = xy[faces[:, a]], xy[faces[:, b]]
            d = q - p
            t = np.clip(-np.sum(p * d, axis=1) / np.maximum(np.sum(d * d, axis=1), 1e-18), 0, 1)
            least = min(least, float(np.min(np.linalg.norm(p + t[:, None] * d, axis=1))))
    return max(radius - least, 0.0)


class _Sheets(NamedTuple):
    """The two reference parts and how far their hulls reach inside the sheet [m]."""

    bib: MeshPart
    sheet: MeshPart
    bib_inset: float
    sheet_inset: float


def _reference_sheets() -> _Sheets:
    """The bib and the plain sheet at the reference size, decomposed (cached on disk)."""
    bib = decompose(
        curved_panel(REF_RADIUS, REF_HALF_WIDTH, REF_HEIGHT, REF_THICKNESS, BIB_TOP_RATIO),
        threshold=BIB_COACD_THRESHOLD,
    )
    sheet = decompose(
        curved_panel(REF_RADIUS, REF_HALF_WIDTH, REF_HEIGHT, REF_THICKNESS, 1.0),
        threshold=SHEET_COACD_THRESHOLD,
    )
    return _Sheets(bib, sheet, hull_inset(bib, REF_RADIUS), hull_inset(sheet, REF_RADIUS))


# Panels -------------------------------------------------------------------------


class _Panel(NamedTuple):
    """One fitted panel, in the torso frame at the neutral posture.

    Attributes:
        T: Pose of the panel frame (top edge middle, inner surface; x out of
            the sheet, z up along it) (4, 4).
        scale: Mesh scale (s, s, s_z) of the reference sheet.
        top_ratio: Top width / bottom width.
    """

    T: np.ndarray
    scale: tuple[float, float, float]
    top_ratio: float

    @property
    def radius(self) -> float:
        return REF_RADIUS * self.scale[0]

    @property
    def height(self) -> float:
        return REF_HEIGHT * self.scale[2]

    def angle(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Angle about the axis of curvature at (u across in [-1, 1], v down in [0, 1])."""
        half = REF_HALF_WIDTH * self.scale[0]
        a_bottom = math.asin(half / self.radius)
        a_top = math.asin(self.top_ratio * half / self.radius)
        return u * (a_top + (a_bottom - a_top) * v)

    def local(self, u, v, offset: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Points on the inner surface and their outward normals, panel frame.

        Args:
            u: Across, -1 (right edge) to 1 (left edge).
            v: Down, 0 (top edge) to 1 (bottom edge).
            offset: Distance out of the inner surface [m].

        Returns:
            Points and unit normals, (..., 3) each.
        """
        u, v = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
        a = self.angle(u, v)
        r = self.radius + offset
        points = np.stack([r * np.cos(a) - self.radius, r * np.sin(a), -self.height * v], -1)
        normals = np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], -1)
        return points, normals

    def torso(self, u, v, offset: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """As :meth:`local`, in the torso frame."""
        p, n = self.local(u, v, offset)
        return p @ self.T[:3, :3].T + self.T[:3, 3], n @ self.T[:3, :3].T

    def bottom(self) -> np.ndarray:
        """The middle of the bottom edge (the next hinge), torso frame (3,)."""
        return self.torso(0.0, 1.0)[0]


def _tilted(origin: np.ndarray, tilt: float) -> np.ndarray:
    """Pose at ``origin`` rotated by ``tilt`` about y (positive: bottom backward)."""
    c, s = math.cos(tilt), math.sin(tilt)
    return pose(origin, np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]))


class _Front:
    """The x of the front of the body on a (y, z) grid of the torso frame.

    Rays from in front along -x; a miss is -inf. Each cell holds the largest
    x of its 3 x 3 neighbourhood, so a lookup at the nearest cell is
    conservative.
    """

    def __init__(self, surface: HumanSurface, z_low: float, z_high: float) -> None:
        self.ys = np.arange(-_GRID_HALF_Y, _GRID_HALF_Y + 1e-9, _GRID_DY)
        self.zs = np.arange(z_low, z_high + 1e-9, _GRID_DZ)
        T = surface.pose("torso")
        direction = -T[:3, 0].copy()
        geom = np.array([-1], dtype=np.int32)
        x = np.full((len(self.ys), len(self.zs)), -np.inf)
        for j, y in enumerate(self.ys):
            for k, z in enumerate(self.zs):
                start = T[:3, :3] @ np.array([_RAY_START, y, z]) + T[:3, 3]
                d = mujoco.mj_ray(
                    surface.model, surface.data, start, direction, _COLLISION_ONLY, 1, -1, geom
                )
                if d >= 0:
                    x[j, k] = _RAY_START - d
        padded = np.pad(x, 1, constant_values=-np.inf)
        shifted = [
            padded[a : a + len(self.ys), b : b + len(self.zs)] for a in range(3) for b in range(3)
        ]
        self.x = np.max(shifted, axis=0)

    def at(self, points: np.ndarray) -> np.ndarray:
        """Front x at the (y, z) of each point (..., 3) [m]; -inf outside the grid."""
        j = np.rint((points[..., 1] - self.ys[0]) / _GRID_DY).astype(int)
        k = np.rint((points[..., 2] - self.zs[0]) / _GRID_DZ).astype(int)
        inside = (j >= 0) & (j < len(self.ys)) & (k >= 0) & (k < len(self.zs))
        out = np.full(points.shape[:-1], -np.inf)
        out[inside] = self.x[j[inside], k[inside]]
        return out

    def chest(self, z_low: float, z_high: float) -> float:
        """Height of the most forward point of the midline between two heights [m]."""
        zs = self.zs[(self.zs > z_low) & (self.zs < z_high)]
        x = self.at(np.stack([np.zeros_like(zs), np.zeros_like(zs), zs], -1))
        return float(zs[np.argmax(x)])

    def slack(self, panel: _Panel, need: float) -> tuple[np.ndarray, np.ndarray]:
        """Gap beyond ``need`` between the panel and the body, per sample (u, v) [m]."""
        rows = max(int(panel.height / _GRID_DZ), 4) + 1
        v = np.linspace(0.0, 1.0, rows)[:, None]
        u = np.linspace(-1.0, 1.0, 17)[None, :]
        points, _ = panel.torso(u, v)
        tilt = abs(math.atan2(panel.T[0, 2], panel.T[2, 2]))
        gap = points[..., 0] - self.at(points) - need / math.cos(tilt)
        return gap, np.broadcast_to(v, gap.shape)


def _panel(top: np.ndarray, tilt: float, s: float, drop: float, top_ratio: float) -> _Panel:
    """A panel hanging from ``top`` at ``tilt``, reaching ``drop`` lower [m]."""
    return _Panel(_tilted(top, tilt), (s, s, drop / math.cos(tilt) / REF_HEIGHT), top_ratio)


def _first_tilt(start: float, stop: float, ok) -> float | None:
    """The first tilt from ``start`` toward ``stop`` [rad] for which ``ok(tilt)``.

    Steps of 1 deg, refined to 0.1 deg; ``ok`` must hold beyond its first success.
    """
    coarse = np.arange(start, stop, math.copysign(math.radians(1.0), stop - start))
    for i, tilt in enumerate(coarse):
        if ok(tilt):
            if i == 0:
                return float(tilt)
            return float(next(t for t in np.linspace(coarse[i - 1], tilt, 11)[1:] if ok(t)))
    return None


def _fit_bib(front: _Front, s: float, z_top: float, drop: float, need: float) -> _Panel:
    """The bib, hanging from its top edge at ``z_top`` and reaching ``drop`` lower [m].

    Its top edge sits as far back as the neck allows, and it tilts forward
    just enough to clear the chest: it rests on the neck region and the chest.
    """
    known = {}

    def x_top(tilt: float) -> float:
        if tilt not in known:
            panel = _panel(np.array([0.0, 0.0, z_top]), tilt, s, drop, BIB_TOP_RATIO)
            known[tilt] = -float(np.min(front.slack(panel, need)[0]))
        return known[tilt]

    least = min(x_top(t) for t in np.arange(0.0, -BIB_MAX_TILT, -math.radians(1.0)))
    tilt = _first_tilt(0.0, -BIB_MAX_TILT, lambda t: x_top(t) <= least + 0.0005)
    return _panel(np.array([x_top(tilt), 0.0, z_top]), tilt, s, drop, BIB_TOP_RATIO)


def _fit_hanging(
    front: _Front, s: float, top: np.ndarray, drop: float, start: float, stop: float, need: float
) -> _Panel | None:
    """A panel hanging from ``top`` at the first tilt that clears the body.

    Tilts run from ``start`` toward ``stop`` [rad]; None if none clears.
    """

    def clear(tilt: float) -> bool:
        return float(np.min(front.slack(_panel(top, tilt, s, drop, 1.0), need)[0])) >= 0.0

    tilt = _first_tilt(start, stop, clear)
    return None if tilt is None else _panel(top, tilt, s, drop, 1.0)


def _mean_gap(front: _Front, panel: _Panel, need: float) -> float:
    """Mean gap beyond ``need`` between a panel and the body behind it [m]."""
    slack = front.slack(panel, need)[0]
    return float(np.mean(slack[np.isfinite(slack)]))


def _fit_trunk(
    front: _Front, s: float, z_top: float, z_fold: float, bib_need: float, sheet_need: float
) -> tuple[_Panel, _Panel]:
    """The bib and the middle panel, folded where they follow the trunk best.

    The chest fold goes at the height that gives the least mean gap between
    the two panels and the front of the trunk.

    Raises:
        ModelError: If no fold height lets both clear the body.
    """
    z_chest = front.chest(z_fold + 0.05, z_top - 0.05)
    best = None
    for z in np.arange(z_chest - 0.03, z_top - 0.06, FOLD_STEP):
        bib = _fit_bib(front, s, z_top, z_top - z, bib_need)
        top = bib.bottom()
        middle = _fit_hanging(front, s, top, top[2] - z_fold, *MIDDLE_TILTS, sheet_need)
        if middle is None:
            continue
        gap = bib.height * _mean_gap(front, bib, bib_need)
        gap += middle.height * _mean_gap(front, middle, sheet_need)
        if best is None or gap < best[0]:
            best = (gap, bib, middle)
    if best is None:
        raise ModelError("the apron's bib and middle panel cannot clear the chest and waist")
    return best[1], best[2]


def _hanging_tilt(part: MeshPart, scale) -> float:
    """Tilt at which a free panel hangs: its centre of mass under its hinge [rad]."""
    com = _scaled(part.visual, scale).center_mass
    return math.atan2(com[0], -com[2])


def _scaled(mesh: trimesh.Trimesh, scale) -> trimesh.Trimesh:
    """A copy of the mesh scaled per axis."""
    return mesh.copy().apply_transform(np.diag([*scale, 1.0]))


# Building -----------------------------------------------------------------------


class _Fit(NamedTuple):
    """Everything measured on the subject (torso frame at the neutral posture)."""

    bib: _Panel
    middle: _Panel
    skirt: _Panel
    bib_pads: np.ndarray  # (2, 3)
    middle_pads: np.ndarray  # (2, 3)
    neck_back: np.ndarray  # the neck loop's anchor on the back of the neck
    neck_side: np.ndarray  # the left side of the neck at the loop's height
    waist_back: np.ndarray  # the waist tie's anchor on the back of the waist
    waist_sides: tuple[float, float]  # |y| of the waist's side ahead of / behind the arms


def _in_torso(surface: HumanSurface, body: str) -> np.ndarray:
    """A human body's origin in the torso frame at the neutral posture [m]."""
    T = surface.pose("torso")
    return T[:3, :3].T @ (surface.pose(body)[:3, 3] - T[:3, 3])


def _fit(a: Anthropometry, surface: HumanSurface, sheets: _Sheets) -> _Fit:
    """Sizes the panels from the anthropometry and places them by ray casts.

    Raises:
        ModelError: If a panel cannot clear the body.
    """
    k = a.stature / 1.75
    s = WIDTH_FRACTION * max(a.chest_breadth, a.waist_breadth) / REF_HALF_WIDTH
    bib_need = MIN_GAP + s * sheets.bib_inset
    sheet_need = MIN_GAP + s * sheets.sheet_inset
    z_top = float(_in_torso(surface, "left_upper_arm")[2])  # suprasternale ~ acromion (ANSUR II)
    z_hem = float(_in_torso(surface, "left_shank")[2]) - HEM_BELOW_KNEE * a.shank_length
    z_fold = WAIST_FOLD_ABOVE_LUMBAR * k  # the torso frame's origin is the lumbar joint
    front = _Front(surface, z_hem - 0.05, z_top + 0.03)
    bib, middle = _fit_trunk(front, s, z_top, z_fold, bib_need, sheet_need)
    fold = middle.bottom()
    hang = _hanging_tilt(sheets.sheet, (s, s, (fold[2] - z_hem) / REF_HEIGHT))
    skirt = _fit_hanging(front, s, fold, fold[2] - z_hem, hang, hang - SKIRT_MAX_TILT, sheet_need)
    if skirt is None:
        raise ModelError("the apron's skirt cannot hang clear of the hips, thighs and hands")
    z_neck = z_top + a.shoulder_to_neck_base  # the loop crosses the neck at the cervicale
    z_tie = z_fold + WAIST_TIE_ABOVE_FOLD * k
    neck_back = surface.cast("torso", [-0.4, 0.0, z_neck], [1.0, 0.0, 0.0])
    neck_front = surface.cast("torso", [0.4, 0.0, z_neck], [-1.0, 0.0, 0.0])
    neck_x = 0.5 * (neck_back[0] + neck_front[0])
    return _Fit(
        bib=bib,
        middle=middle,
        skirt=skirt,
        bib_pads=_pads(surface, front, bib, bib_need),
        middle_pads=_pads(surface, front, middle, sheet_need),
        neck_back=neck_back,
        neck_side=surface.cast("torso", [neck_x, 0.4, z_neck], [0.0, -1.0, 0.0]),
        waist_back=surface.cast("torso", [-0.4, 0.0, z_tie], [1.0, 0.0, 0.0]),
        # The sides of the waist ahead of and behind the hanging arms.
        waist_sides=tuple(
            float(surface.cast("torso", [x, 0.5, z_tie], [0.0, -1.0, 0.0])[1])
            for x in (WAIST_SIDE_X, -WAIST_SIDE_X)
        ),
    )


def _cast(surface: HumanSurface, origin, direction) -> tuple[np.ndarray, np.ndarray]:
    """Where a ray (torso frame) first hits the person, and the surface normal there.

    Raises:
        ModelError: If the ray misses.
    """
    T = surface.pose("torso")
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    geom, dist, normal = np.array([-1], np.int32), np.zeros(1), np.zeros(3)
    start = T[:3, :3] @ np.asarray(origin, float) + T[:3, 3]
    mujoco.mj_multiRay(
        surface.model,
        surface.data,
        start,
        T[:3, :3] @ d,
        _COLLISION_ONLY,
        1,
        -1,
        geom,
        dist,
        normal,
        1,
        10.0,
    )
    if geom[0] < 0:
        raise ModelError(f"fitting ray from {origin} along {direction} missed the person")
    return np.asarray(origin, float) + dist[0] * d, T[:3, :3].T @ normal


def _pads(surface: HumanSurface, front: _Front, panel: _Panel, need: float) -> np.ndarray:
    """Two pad centres (torso frame) where the panel rests on the body.

    At +-PAD_U of the half angle across, at the height of the panel's lower
    half where it sits closest to the body; each pad touches the body along
    the surface normal (no interpenetration in the worn pose).
    """
    slack, v = front.slack(panel, need)
    lower = v >= 0.5
    v_pad = float(v[lower][np.argmin(slack[lower])])
    pads = []
    for u in (PAD_U, -PAD_U):
        point, normal = panel.torso(u, v_pad)
        hit, surface_normal = _cast(surface, point + 0.05 * normal, -normal)
        pads.append(hit + PAD_RADIUS * surface_normal)
    return np.array(pads)


def _in(panel: _Panel, points: np.ndarray) -> np.ndarray:
    """Torso-frame points in the panel's frame."""
    return (np.asarray(points) - panel.T[:3, 3]) @ panel.T[:3, :3]


def _relative(parent: _Panel, child: _Panel) -> tuple[list[float], list[float]]:
    """pos, quat of the child's frame in the parent's."""
    T = np.linalg.inv(parent.T) @ child.T
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(T[:3, :3]).ravel())
    return T[:3, 3].tolist(), quat.tolist()


def _add_sheet(
    spec: mujoco.MjSpec,
    body: mujoco.MjsBody,
    name: str,
    part: MeshPart,
    panel: _Panel,
    classes: PpeClasses,
    mass: float,
) -> None:
    """The panel's mesh, hulls (with the apron's friction) and inertia."""
    add_mesh_part(
        spec, body, name, part, classes.visual, classes.collision, panel.scale, rgba=SHEET_RGBA
    )
    scaled = _scaled(part.visual, panel.scale)
    inertia = scaled.moment_inertia * (mass / scaled.mass)
    body.explicitinertial = True
    body.mass = mass
    body.ipos = scaled.center_mass.tolist()
    body.fullinertia = [*np.diag(inertia), inertia[0, 1], inertia[0, 2], inertia[1, 2]]


def _area(panel: _Panel) -> float:
    """Developed area of a panel [m²]."""
    widths = panel.angle(np.array([1.0, 1.0]), np.array([0.0, 1.0])) * 2 * panel.radius
    return float(np.mean(widths)) * panel.height


def _add_pads(
    body: mujoco.MjsBody, classes: PpeClasses, panel: _Panel, pads: np.ndarray, tag: str
) -> None:
    """Sphere pads (collision only) at torso-frame centres ``pads``."""
    for i, centre in enumerate(_in(panel, pads)):
        body.add_geom(
            default=classes.collision,
            name=f"{tag}_pad{i + 1}",
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            pos=centre.tolist(),
            size=[PAD_RADIUS, 0, 0],
        )


def _add_hinge(body: mujoco.MjsBody, name: str) -> None:
    """A fold: a damped hinge about the panel's top edge (the y axis)."""
    body.add_joint(
        name=name,
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=[0, 1, 0],
        range=[-FOLD_RANGE, FOLD_RANGE],
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        damping=FOLD_DAMPING,
    )


def _add_strap(body: mujoco.MjsBody, classes: PpeClasses, points: list[np.ndarray]) -> None:
    """A drawn strap (visual capsules) through ``points`` in the body's frame."""
    for p, q in itertools.pairwise(points):
        body.add_geom(
            default=classes.visual,
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[*p, *q],
            size=[TIE_RADIUS, 0, 0],
            rgba=list(TIE_RGBA),
        )


def _add_site(body: mujoco.MjsBody, panel: _Panel, name: str, u: float, v: float) -> None:
    """A grasp site on the sheet's outer surface, z axis into the sheet, x up along it."""
    point, normal = panel.local(u, v, REF_THICKNESS * panel.scale[0])
    body.add_site(
        name=name,
        pos=point.tolist(),
        size=[0.008, 0, 0],
        xyaxes=[0.0, 0.0, 1.0, -normal[1], normal[0], 0.0],
        group=4,
    )


def build_apron(anthropometry: Anthropometry, surface: HumanSurface | None = None) -> PpeDesign:
    """Builds an apron fitted to one subject (worn pose in the torso frame).

    Raises:
        ModelError: If a panel cannot be placed clear of the body.
    """
    surface = surface or HumanSurface(anthropometry)
    sheets = _reference_sheets()
    fit = _fit(anthropometry, surface, sheets)
    spec, classes = new_item_spec(NAME)
    classes.collision.geom.friction = list(FRICTION)
    classes.collision.geom.priority = PRIORITY
    areas = [_area(p) for p in (fit.bib, fit.middle, fit.skirt)]
    masses = [MASS * area / sum(areas) for area in areas]

    bib = spec.worldbody.add_body(name=BIB)
    bib.add_freejoint(name=f"{NAME}_free")
    _add_sheet(spec, bib, "bib", sheets.bib, fit.bib, classes, masses[0])
    _add_pads(bib, classes, fit.bib, fit.bib_pads, "bib")

    pos, quat = _relative(fit.bib, fit.middle)
    middle = bib.add_body(name=MIDDLE, pos=pos, quat=quat)
    _add_hinge(middle, CHEST_FOLD)
    _add_sheet(spec, middle, "middle", sheets.sheet, fit.middle, classes, masses[1])
    _add_pads(middle, classes, fit.middle, fit.middle_pads, "middle")

    pos, quat = _relative(fit.middle, fit.skirt)
    skirt = middle.add_body(name=SKIRT, pos=pos, quat=quat)
    _add_hinge(skirt, WAIST_FOLD)
    _add_sheet(spec, skirt, "skirt", sheets.sheet, fit.skirt, classes, masses[2])

    _add_ties_drawn(bib, middle, classes, fit)
    for name, u in zip(NECK_SITES, (0.8, -0.8), strict=True):
        _add_site(bib, fit.bib, name, u, 0.12)
    for name, u in zip(PINCH_SITES, (PINCH_U, -PINCH_U), strict=True):
        _add_site(bib, fit.bib, name, u, PINCH_V)
    v_tie = _v_at(fit.middle, fit.waist_back[2])
    for name, u in zip(WAIST_SITES, (0.85, -0.85), strict=True):
        _add_site(middle, fit.middle, name, u, v_tie)

    return PpeDesign(
        name=NAME,
        spec=spec,
        anchor="torso",
        T_anchor_item=fit.bib.T,
        joint_qpos=FrozenMap({CHEST_FOLD: 0.0, WAIST_FOLD: 0.0}),
        grasp_sites=FrozenMap({**dict.fromkeys(NECK_SITES + WAIST_SITES, "gripper"),
                               **dict.fromkeys(PINCH_SITES, "hand")}),
        ties=(
            Tie(
                NECK_LOOP,
                BIB,
                "human/torso",
                tuple(_in(fit.bib, fit.neck_back)),
                NECK_LOOP_THRESHOLD,
            ),
            Tie(
                WAIST_TIE,
                MIDDLE,
                "human/torso",
                tuple(_in(fit.middle, fit.waist_back)),
                WAIST_TIE_THRESHOLD,
            ),
        ),
        excludes=tuple((panel, f"human/{arm}") for panel in (BIB, MIDDLE, SKIRT)
                       for arm in ARM_BODIES),
        notes=(
            "rigid panels: width bounded by the hanging arms (real aprons wrap under them)",
            "the panels let the forearms through (a film gives way around them)",
            "tie thresholds are estimates (UNVERIFIED)",
        ),
    )


def _v_at(panel: _Panel, z: float) -> float:
    """The v (0 top, 1 bottom) of the panel's centre line at torso height z."""
    top, bottom = panel.T[2, 3], panel.bottom()[2]
    return float(np.clip((top - z) / (top - bottom), 0.0, 1.0))


def _add_ties_drawn(bib, middle, classes: PpeClasses, fit: _Fit) -> None:
    """Draws the neck loop (on the bib) and the waist ties (on the middle panel)."""
    out = 0.5 * REF_THICKNESS * fit.bib.scale[0]
    back = fit.neck_back - np.array([TIE_RADIUS, 0.0, 0.0])
    for sign in (1.0, -1.0):
        corner, _ = fit.bib.torso(sign, 0.0, out)
        side = fit.neck_side * [1.0, sign, 1.0] + [0.0, sign * TIE_RADIUS, 0.0]
        _add_strap(bib, classes, list(_in(fit.bib, [corner, side, back])))
    v_tie = _v_at(fit.middle, fit.waist_back[2])
    knot = fit.waist_back - np.array([TIE_RADIUS, 0.0, 0.0])
    for sign in (1.0, -1.0):
        edge, _ = fit.middle.torso(sign, v_tie, out)
        sides = [
            np.array([x, sign * (y + TIE_RADIUS), knot[2]])
            for x, y in zip((WAIST_SIDE_X, -WAIST_SIDE_X), fit.waist_sides, strict=True)
        ]
        bow = knot + np.array([-0.01, 0.035 * sign, -0.03])
        loop = knot + np.array([-0.01, 0.03 * sign, 0.02])
        _add_strap(middle, classes, list(_in(fit.middle, [edge, *sides, knot, bow])))
        _add_strap(middle, classes, list(_in(fit.middle, [knot, loop])))


def lift_neck_loop(model: mujoco.MjModel, data: mujoco.MjData, handle) -> list[str]:
    """The neck loop lifted off the neck by its ends (the named event of ``over_head``).

    The loop is a strip of film around the back of the neck, modelled as the
    ``neck_loop`` tie (a connect at the back of the neck that breaks under
    a sharp pull: the CDC's tear). Lifted by both ends instead, it slides up
    the back of the head and over it (DOFFING_PROTOCOLS.md: "or lift it over
    the head"): the strip holds nothing once it leaves the neck, so the tie
    lets go here, as the hands begin to lift; what the strip's passage over
    the hair would add (a drag of a few newtons) is not simulated.

    Returns:
        The ties released (``[]`` if the loop was already off).

    Raises:
        InvalidValueError: If the scene wears no apron, or the two hands do
            not both hold the bib (the loop's ends).
    """
    item = handle.worn_item(NAME)
    holding = [side for side in ("left", "right")
               if f"{PPE_PREFIX}{BIB}" in held_by(data, f"human/{side}")]
    if len(holding) != 2:
        raise InvalidValueError(
            f"the neck loop is lifted by both its ends: both hands must hold the bib "
            f"(held by: {', '.join(holding) or 'neither hand'})")
    eq = item.ties[NECK_LOOP]
    if not data.eq_active[eq]:
        return []
    data.eq_active[eq] = 0
    return [NECK_LOOP]
