"""The face region's surface and its distance to the hands (thesis eq. 4.1, on surfaces).

The thesis measured FD between the point clouds of the face and the hands
that a Kinect gave. doffsim measures it between surfaces:

- **The face region** is the part of the head's collision surface over the
  mucous membranes: a front patch over the eyes, nose and mouth (across the
  outer eye corners and :data:`FRONT_MARGIN` beyond, from
  :data:`BELOW_MOUTH` under the mouth to :data:`ABOVE_PUPILS` over the
  pupils: the lips and the brows) and a patch over each ear
  (:data:`EAR_HALF_SIZE` around the tragion). Each patch is sampled by
  casting rays onto the head's collision geoms (``mju_rayGeom``) on a grid
  :data:`FACE_SPACING` apart, from in front for the face and from the side
  for the ears: the points a depth camera facing the patch would see, in
  the head's frame, made once per scene (:func:`sample_face_region`).
  The capsule head leaves out what stands proud of it: the template's
  mouth lies 14–16 mm and its corners about 8 mm in front of the capsule
  face, and the tragion 12–14 mm outside the skull's capsule (the pinna), so
  the lips (the line through the mouth's corners and centre, sampled at the
  grid's spacing) and each landmark that lies outside the head's geoms are
  added to the cloud (:attr:`FaceRegion.added`).
- **The hands** are their collision geometry (a box per hand: the gloved
  hand), to which the distance of a point is exact
  (:mod:`doffsim.metrics.surface_distance`).

FD(f) is the smallest signed distance from a face point to a hand's
surface (:func:`face_surface_distances`). It is 1-Lipschitz in the hand's
position (a smallest distance moves no faster than the hand), so λ changes
continuously with the motion; its error against the true surface distance
is at most the sampling's, half a grid diagonal (2.1 mm at 3 mm spacing).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from typing import NamedTuple

import mujoco
import numpy as np

from doffsim.errors import InvalidValueError
from doffsim.human import names
from doffsim.metrics.surface_distance import (
    EXACT_GEOM_TYPES,
    local_geom_distances,
    point_geom_distances,
)
from doffsim.validation import real_array, require

#: Grid spacing of the face region's sampling [m] (a doffsim choice: finer
#: than a Kinect v2 pixel at 1 m, 2.7 mm).
FACE_SPACING = 0.003
#: The front patch reaches this far beyond the outer eye corners [m] (the
#: eye sockets' rims; a doffsim choice).
FRONT_MARGIN = 0.012
#: The front patch starts this far below the mouth's centre [m] (the lower
#: lip, ~15 mm, and a margin; a doffsim choice).
BELOW_MOUTH = 0.022
#: The front patch ends this far above the pupils [m] (the brows, ~25 mm
#: above the pupils; a doffsim choice).
ABOVE_PUPILS = 0.025
#: Half the size of an ear patch around the tragion, forward and up [m]
#: (an ear is ~60 mm long and ~35 mm wide, ANSUR II ear length; the patch
#: covers the ear and the ear canal).
EAR_HALF_SIZE = (0.02, 0.032)
#: How far in front of the head the rays start [m] (beyond any face).
_RAY_START = 0.35


#: Edge of the cells the face points are grouped in for the distance's pruning [m].
_CELL = 0.02


class _Cells(NamedTuple):
    """Points grouped in cubes: ``points[order][starts[c]:starts[c + 1]]`` is cell c."""

    order: np.ndarray
    starts: np.ndarray
    centres: np.ndarray
    radii: np.ndarray


def _cells(points: np.ndarray) -> _Cells:
    """Groups points in cubes of :data:`_CELL`: the order, cell starts, centres and radii."""
    keys = np.floor(points / _CELL).astype(np.int64)
    order = np.lexsort(keys.T[::-1])
    sorted_keys = keys[order]
    new = np.ones(len(order), bool)
    new[1:] = (sorted_keys[1:] != sorted_keys[:-1]).any(axis=1)
    starts = np.append(np.flatnonzero(new), len(order))
    centres = np.array([points[order[a:b]].mean(axis=0) for a, b in itertools.pairwise(starts)])
    radii = np.array([np.linalg.norm(points[order[a:b]] - c, axis=1).max()
                      for a, b, c in zip(starts[:-1], starts[1:], centres, strict=True)])
    return _Cells(order, starts, centres, radii)


@dataclass(frozen=True)
class FaceRegion:
    """The face region's surface, sampled, and the hands measured against it.

    Attributes:
        points_head: Points on the face region's surface, in the head
            body's frame [m], (n, 3).
        spacing: The sampling grid's spacing [m].
        head_body: The head's body id.
        head_geoms: The head's collision geom ids.
        hand_geoms: The hands' collision geom ids (primitives with an exact
            point distance).
        boxes_head: The patches' bounds in the head frame [m], (k, 2, 3):
            lower and upper corner of each (front, left ear, right ear); a
            surface point inside one is on the face region.
        added: How many of the last points are landmarks and the lips'
            line that stand proud of the head's geoms (the rest lie on them).
        cells: The points grouped in cubes of :data:`_CELL` for the
            distance's pruning (derived from ``points_head`` when made).
    """

    points_head: np.ndarray
    spacing: float
    head_body: int
    head_geoms: tuple[int, ...]
    hand_geoms: tuple[int, ...]
    boxes_head: np.ndarray
    added: int = 0
    cells: _Cells = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "cells", _cells(np.asarray(self.points_head, dtype=float)))

    def contains(self, points_head: object) -> np.ndarray:
        """Whether points in the head frame [m] (n, 3) lie within a patch's bounds, (n,)."""
        p = real_array("points_head", points_head, "an array (n, 3) of points [m]")
        return _inside(self.boxes_head, p)


def _inside(boxes: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Whether points (n, 3) lie within any of the boxes (k, 2, 3), (n,)."""
    lo, hi = boxes[:, 0], boxes[:, 1]
    inside = (points[:, None, :] >= lo[None]) & (points[:, None, :] <= hi[None])
    return inside.all(axis=2).any(axis=1)


def _collision_geoms(model: mujoco.MjModel, body: int) -> tuple[int, ...]:
    ids = np.flatnonzero((model.geom_bodyid == body) & (model.geom_contype != 0))
    return tuple(int(g) for g in ids)


def _geom_local(model: mujoco.MjModel, geom: int) -> tuple[np.ndarray, np.ndarray]:
    """A geom's centre and rotation in its body's frame."""
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, model.geom_quat[geom])
    return model.geom_pos[geom].copy(), mat


def _cast(model: mujoco.MjModel, geoms: tuple[int, ...], origins: np.ndarray,
          direction: np.ndarray) -> np.ndarray:
    """First hits of parallel rays on the geoms, in the body frame [m]; NaN rows for misses."""
    local = [_geom_local(model, g) for g in geoms]
    hits = np.full(origins.shape, np.nan)
    for k, start in enumerate(origins):
        best = np.inf
        for g, (pos, mat) in zip(geoms, local, strict=True):
            d = mujoco.mju_rayGeom(pos, mat, model.geom_size[g], start, direction,
                                   int(model.geom_type[g]))
            if 0.0 <= d < best:
                best = d
        if np.isfinite(best):
            hits[k] = start + best * direction
    return hits


def _grid(lo: float, hi: float, spacing: float) -> np.ndarray:
    """Evenly spaced values from ``lo`` to ``hi``, at most ``spacing`` apart."""
    count = max(int(np.ceil((hi - lo) / spacing - 1e-9)) + 1, 2)
    return np.linspace(lo, hi, count)


def sample_face_region(model: mujoco.MjModel, handle: object,
                       spacing: float = FACE_SPACING) -> FaceRegion:
    """Samples the face region's surface of a scene's person (see the module).

    Args:
        model: The compiled scene (or the human's own model, with a handle
            of it).
        handle: The scene's :class:`~doffsim.scene.handle.SceneHandle`.
        spacing: Grid spacing [m], in (0, 0.02].

    Raises:
        InvalidValueError: For a bad spacing, or a hand whose collision
            geometry has no exact point distance.
    """
    from doffsim.scene.handle import SceneHandle  # the handle module reads the metrics

    require("model", model, mujoco.MjModel, "mujoco.MjModel (from build_scene)")
    require("handle", handle, SceneHandle, "SceneHandle (from build_scene)")
    if isinstance(spacing, bool) or not isinstance(spacing, (int, float)) or not (
            0.0 < spacing <= 0.02):
        raise InvalidValueError(f"spacing must be a number in (0, 0.02] [m]; got {spacing!r}")
    human = handle.human
    face_sites = np.asarray(human.face_sites)
    head = int(model.site_bodyid[face_sites[0]])
    site = {n: model.site_pos[s] for n, s in zip(names.FACE_POINTS, face_sites, strict=True)}
    head_geoms = _collision_geoms(model, head)
    hand_geoms = tuple(g for side in names.SIDES
                       for g in _collision_geoms(model, human.bodies[f"{side}_hand"]))
    for g in hand_geoms:
        if int(model.geom_type[g]) not in EXACT_GEOM_TYPES:
            raise InvalidValueError(f"hand geom {model.geom(g).name!r} is of type "
                                    f"{model.geom_type[g]}, which has no exact point distance")
    y_half = max(abs(site["eye_outer_left"][1]), abs(site["eye_outer_right"][1])) + FRONT_MARGIN
    z_lo = site["mouth"][2] - BELOW_MOUTH
    z_hi = 0.5 * (site["pupil_left"][2] + site["pupil_right"][2]) + ABOVE_PUPILS
    # The front patch: in front of the ears' plane (the tragion's x) by 2 cm.
    x_front = 0.5 * (site["ear_left"][0] + site["ear_right"][0]) + 0.02
    boxes = [((x_front, -y_half, z_lo), (_RAY_START, y_half, z_hi))]
    ys, zs = _grid(-y_half, y_half, spacing), _grid(z_lo, z_hi, spacing)
    gy, gz = np.meshgrid(ys, zs, indexing="ij")
    origins = np.column_stack([np.full(gy.size, _RAY_START), gy.ravel(), gz.ravel()])
    patches = [_cast(model, head_geoms, origins, np.array([-1.0, 0.0, 0.0]))]
    dx, dz = EAR_HALF_SIZE
    for ear, sign in (("ear_left", 1.0), ("ear_right", -1.0)):
        ex, ey, ez = site[ear]
        boxes.append(((ex - dx, min(sign * _RAY_START, 0.5 * ey), ez - dz),
                      (ex + dx, max(sign * _RAY_START, 0.5 * ey), ez + dz)))
        gx, gz = np.meshgrid(_grid(ex - dx, ex + dx, spacing), _grid(ez - dz, ez + dz, spacing),
                             indexing="ij")
        origins = np.column_stack([gx.ravel(), np.full(gx.size, sign * _RAY_START), gz.ravel()])
        patches.append(_cast(model, head_geoms, origins, np.array([0.0, -sign, 0.0])))
    boxes_head = np.array(boxes, dtype=float)
    points = np.concatenate(patches)
    points = points[np.isfinite(points).all(axis=1)]
    points = points[_inside(boxes_head, points)]
    if points.shape[0] == 0:
        raise InvalidValueError("the face region's rays hit none of the head's geoms")
    proud = _proud_points(model, head_geoms, site, spacing)
    points = np.concatenate([points, proud])
    points.setflags(write=False)
    boxes_head.setflags(write=False)
    return FaceRegion(points, float(spacing), head, head_geoms, hand_geoms, boxes_head,
                      added=len(proud))


def _proud_points(model: mujoco.MjModel, head_geoms: tuple[int, ...],
                  site: dict[str, np.ndarray], spacing: float) -> np.ndarray:
    """The lips' line and the face landmarks outside the head's geoms, head frame (k, 3)."""
    lips = []
    for a, b in (("mouth_right", "mouth"), ("mouth", "mouth_left")):
        count = max(int(np.ceil(np.linalg.norm(site[b] - site[a]) / spacing)), 1)
        t = np.arange(count)[:, None] / count
        lips.append(site[a] + t * (site[b] - site[a]))
    candidates = np.concatenate([*lips, np.array([site[n] for n in names.FACE_POINTS])])
    depth = np.full(len(candidates), np.inf)
    for g in head_geoms:
        pos, mat = _geom_local(model, g)
        depth = np.minimum(depth, point_geom_distances(candidates, int(model.geom_type[g]),
                                                       model.geom_size[g], pos, mat))
    out = candidates[depth > 0.0]
    return np.unique(out, axis=0) if len(out) else np.empty((0, 3))


def face_surface_distances(model: mujoco.MjModel, region: FaceRegion,
                           qpos: object) -> np.ndarray:
    """FD of each configuration: the smallest face-point to hand-surface distance [m].

    Exact: the points are grouped in 2 cm cells, and a signed distance is
    1-Lipschitz, so a cell whose centre is further from a hand than the
    nearest cell's centre plus both cells' radii holds no nearest point and
    is skipped; the rest are measured point by point, in the head's frame.

    Args:
        model: The scene the region was sampled in.
        region: Its :class:`FaceRegion`.
        qpos: Scene configurations (m, nq).

    Returns:
        Signed distances [m], (m,): negative where a hand is inside the face.
    """
    require("model", model, mujoco.MjModel, "mujoco.MjModel (from build_scene)")
    require("region", region, FaceRegion, "FaceRegion (from sample_face_region)")
    q = real_array("qpos", qpos, f"an array (m, {model.nq}) of scene configurations")
    if q.ndim != 2 or q.shape[1] != model.nq:
        raise InvalidValueError(f"qpos must be (m, {model.nq}); got shape {q.shape}")
    data = mujoco.MjData(model)
    m = q.shape[0]
    geoms = np.asarray(region.hand_geoms)
    # Each hand geom's pose in the head's frame, per frame.
    head_x, head_R = np.empty((m, 3)), np.empty((m, 3, 3))
    world_x, world_R = np.empty((m, len(geoms), 3)), np.empty((m, len(geoms), 3, 3))
    for i, row in enumerate(q):
        data.qpos[:] = row
        mujoco.mj_kinematics(model, data)
        head_x[i] = data.xpos[region.head_body]
        head_R[i] = data.xmat[region.head_body].reshape(3, 3)
        world_x[i], world_R[i] = data.geom_xpos[geoms], data.geom_xmat[geoms].reshape(-1, 3, 3)
    geom_x = np.einsum("mgj,mji->gmi", world_x - head_x[:, None, :], head_R)
    geom_R = np.einsum("mji,mgjk->gmik", head_R, world_R)
    order, starts, centres, radii = region.cells
    sizes = [model.geom_size[g] for g in geoms]
    kinds = [int(model.geom_type[g]) for g in geoms]
    centre_d = np.stack([point_geom_distances(np.broadcast_to(centres, (m, *centres.shape)),
                                              kinds[k], sizes[k], geom_x[k], geom_R[k])
                         for k in range(len(geoms))])  # (geoms, m, cells)
    bound = (centre_d + radii).min(axis=(0, 2))  # no frame's FD exceeds it
    near = centre_d - radii <= bound[None, :, None]
    out = np.full(m, np.inf)
    points = region.points_head[order]
    counts = np.diff(starts)
    for k in range(len(geoms)):
        frame, cell = np.nonzero(near[k])
        # Every (frame, point) pair of the cells kept: the points of each cell in turn.
        n = counts[cell]
        pair_frame = np.repeat(frame, n)
        first = np.repeat(starts[cell] - np.cumsum(n) + n, n)
        pair_point = first + np.arange(n.sum())
        if pair_frame.size == 0:
            continue
        local = np.einsum("pij,pi->pj", geom_R[k, pair_frame],
                          points[pair_point] - geom_x[k, pair_frame])
        d = local_geom_distances(local, kinds[k], sizes[k])
        # pair_frame ascends (np.nonzero's row order): one segment per frame.
        seg = np.flatnonzero(np.r_[True, pair_frame[1:] != pair_frame[:-1]])
        frames = pair_frame[seg]
        out[frames] = np.minimum(out[frames], np.minimum.reduceat(d, seg))
    return out
