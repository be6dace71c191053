"""The held item's way off the person: legs along which it keeps clear of them.

Once the item is off (the transfer's changepoint) or the person is out of it
(support), the robot carries it to its bin. The tools may keep clear of the
person while the part they hold does not: a hood's cape is 30 cm across,
and a cape lifted just over the head and then lowered toward the bin drags
its back rim down the face. Here the held part's collision geometry, rigid
in the lead tool's frame, is tested against the person's capsules
(``doffsim.pipelines.capsules``) along candidate legs, before any IK is
solved: :func:`clear_leg` picks the first candidate departure (back away
from the person, then up) after which the part keeps
:data:`ITEM_CLEARANCE` all the way to the drop.

Only the held part is tested: the parts that hang from it by joints (a
goggles' strap, a hood's dome) swing on the way, and taking them as rigid
where they were worn would send the tools up over the head, dragging the
strap across the skull. The person is taken as still (the posture they hold
meanwhile), so the test is of the plan's geometry; the executed plan is
checked in the full simulation (``doffsim.execute.safety``).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from typing import NamedTuple

import mujoco
import numpy as np

from doffsim import geometry
from doffsim.errors import InvalidValueError
from doffsim.pipelines.capsules import Capsules, geom_capsules, nearest_capsule_distance_within
from doffsim.scene.names import HUMAN_PREFIX

#: Clearance the carried item keeps from the person [m] (a doffsim choice:
#: the fabric's sway and the servos' lag on the way to the bin).
ITEM_CLEARANCE = 0.03
#: Closer than that, or than at its start, by up to this much still counts
#: as clear [m] (the capsules contain the person's geoms more coarsely).
SLACK = 1e-3
#: Item surface points are thinned to one per cube this size [m].
ITEM_VOXEL = 0.02
#: Departures tried, shortest first: back away from the person this far [m] ...
AWAY = (0.0, 0.1, 0.2, 0.3, 0.4)
#: ... and up this far [m].
UP = (0.0, 0.1, 0.2, 0.3)


class HeldItem(NamedTuple):
    """An item's collision geometry in a tool's frame.

    Attributes:
        points: Surface points (p, 3) [m, tool frame].
        radius: Their radii (p,) [m] (0 for mesh vertices).
    """

    points: np.ndarray
    radius: np.ndarray


def geom_points(model: mujoco.MjModel, data: mujoco.MjData, geoms: Sequence[int],
                voxel: float = ITEM_VOXEL) -> tuple[np.ndarray, np.ndarray]:
    """Surface points (p, 3) [m, world] and radii (p,) [m] of collision geoms.

    Meshes give their vertices and face centroids (radius 0), spheres their
    centre (their radius), capsules and cylinders their ends and centre,
    other shapes their centre (the bounding sphere's radius); the points
    are thinned to one per ``voxel`` cube (the one with the largest radius).

    Raises:
        InvalidValueError: No geoms, a geom id out of range, or a voxel not > 0.
    """
    geoms = [int(g) for g in geoms]
    if not geoms or any(not 0 <= g < model.ngeom for g in geoms):
        raise InvalidValueError(
            f"geoms must be one or more geom ids in [0, {model.ngeom}); got {geoms!r}")
    if not (np.isfinite(voxel) and voxel > 0.0):
        raise InvalidValueError(f"voxel must be a finite size > 0 [m]; got {voxel!r}")
    points, radii = [], []
    for g in geoms:
        R, c = data.geom_xmat[g].reshape(3, 3), data.geom_xpos[g]
        kind = mujoco.mjtGeom(int(model.geom_type[g]))  # numpy ints are not `in` enum tuples
        if kind == mujoco.mjtGeom.mjGEOM_MESH:
            mesh = int(model.geom_dataid[g])
            adr, num = int(model.mesh_vertadr[mesh]), int(model.mesh_vertnum[mesh])
            vert = model.mesh_vert[adr: adr + num]
            fadr, fnum = int(model.mesh_faceadr[mesh]), int(model.mesh_facenum[mesh])
            faces = model.mesh_face[fadr: fadr + fnum]
            local = np.concatenate([vert, vert[faces].mean(axis=1)])
            points.append(c + local @ R.T)
            radii.append(np.zeros(len(local)))
        elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
            points.append(c[None])
            radii.append([model.geom_size[g][0]])
        elif kind in (mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_CYLINDER):
            half = model.geom_size[g][1] * R[:, 2]
            points.append(np.array([c - half, c, c + half]))
            radii.append([model.geom_size[g][0]] * 3)
        else:  # boxes, ellipsoids: the bounding sphere
            points.append(c[None])
            radii.append([model.geom_rbound[g]])
    points = np.concatenate(points)
    radii = np.concatenate([np.asarray(r, float) for r in radii])
    order = np.argsort(-radii, kind="stable")
    _, first = np.unique(np.floor(points[order] / voxel).astype(np.int64), axis=0,
                         return_index=True)
    keep = np.sort(order[first])
    return points[keep], radii[keep]


def held_item(points: np.ndarray, radius: np.ndarray, T_world_tool: np.ndarray) -> HeldItem:
    """Surface points (:func:`geom_points`) [m, world] in the frame of the tool holding them."""
    T_tool_world = geometry.inverse(T_world_tool)
    return HeldItem(points @ T_tool_world[:3, :3].T + T_tool_world[:3, 3], radius)


def person_capsules(model: mujoco.MjModel, data: mujoco.MjData) -> Capsules:
    """Capsules containing the person's collision geoms as placed in ``data`` [m, world]."""
    geoms = [g for g in range(model.ngeom) if model.geom_group[g] == 3
             and model.body(int(model.geom_bodyid[g])).name.startswith(HUMAN_PREFIX)]
    return geom_capsules(model, data, geoms)


def moved_capsules(capsules: Capsules, T: np.ndarray) -> Capsules:
    """Capsules moved rigidly by a transform (4, 4)."""
    R, p = T[:3, :3], T[:3, 3]
    return capsules._replace(a=capsules.a @ R.T + p, b=capsules.b @ R.T + p)


def item_clearance(item: HeldItem, person: Capsules, T_world_tool: np.ndarray) -> np.ndarray:
    """Distance of the held item from the person [m] per tool pose (k,).

    Distances of :data:`ITEM_CLEARANCE` and more read as +inf (not computed).

    Args:
        item: The item in the tool's frame.
        person: The person's capsules [m, world].
        T_world_tool: Tool poses (k, 4, 4).
    """
    T = np.asarray(T_world_tool, dtype=float)
    if T.ndim != 3 or T.shape[1:] != (4, 4) or not np.all(np.isfinite(T)):
        raise InvalidValueError(
            f"tool poses must be finite (k, 4, 4) transforms; got shape {T.shape}")
    out = np.full(T.shape[0], np.inf)
    # The item's bounding sphere first: poses whose sphere keeps the
    # clearance cannot bring any point closer (exact, and most of a carry).
    centre = 0.5 * (item.points.min(axis=0) + item.points.max(axis=0))
    bound = float(np.max(np.linalg.norm(item.points - centre, axis=1) + item.radius))
    centres = T[:, :3, :3] @ centre + T[:, :3, 3]
    near = np.flatnonzero(
        nearest_capsule_distance_within(centres, person, ITEM_CLEARANCE + bound)
        < ITEM_CLEARANCE + bound)
    if near.size:
        T = T[near]
        points = np.einsum("kij,pj->kpi", T[:, :3, :3], item.points) + T[:, None, :3, 3]
        within = ITEM_CLEARANCE + float(item.radius.max())
        d = nearest_capsule_distance_within(points, person, within) - item.radius
        out[near] = d.min(axis=1)
    return out


def is_clear(clearance: np.ndarray) -> bool:
    """The item never comes closer than :data:`ITEM_CLEARANCE`, or than it started.

    At its start the item may still be near the person (it has just come off
    the head); from there it must not come any closer, and where it is
    farther than the clearance it must stay so (both within :data:`SLACK`).
    """
    c = np.asarray(clearance, dtype=float)
    return bool(np.all(c >= min(ITEM_CLEARANCE, float(c[0])) - SLACK))


class Departure(NamedTuple):
    """The way off the person chosen by :func:`clear_leg`.

    Attributes:
        via: The tool pose the departure ends at (4, 4) [m, world].
        away: How far it backs away from the person [m].
        up: How far it rises [m].
        clear: The item keeps clear along the leg (else the least bad leg).
        clearance: The item's smallest distance from the person along the
            leg after its start [m] (+inf: beyond :data:`ITEM_CLEARANCE`).
    """

    via: np.ndarray
    away: float
    up: float
    clear: bool
    clearance: float


def clear_leg(T_start: np.ndarray, away_axis: np.ndarray,
              onward: Callable[[np.ndarray], np.ndarray],
              leg: Callable[[np.ndarray, np.ndarray], np.ndarray],
              clearance: Callable[[np.ndarray], np.ndarray],
              reachable: Callable[[np.ndarray], bool] = lambda T: True,
              away: Sequence[float] = AWAY, up: Sequence[float] = UP) -> Departure:
    """The shortest departure (back away, then up) after which the item stays clear.

    Candidates, shortest (away + up) first: the tool moves ``a`` along
    ``away_axis`` and ``u`` up (world z) to a via pose, then on along
    ``onward(via)``. The first reachable one whose whole leg keeps the item
    clear (:func:`is_clear`) is taken; where none does, the one whose item
    comes least close. The first candidate (the shortest: where the caller
    would go anyway) counts as reachable; ``reachable`` is asked of the
    others only where they would be taken.

    Args:
        T_start: The tool's pose where the departure begins (4, 4) [m, world].
        away_axis: Unit direction away from the person (3,) [world].
        onward: Via pose -> the poses (k, 4, 4) from it to the drop.
        leg: (T_from, T_to) -> the poses (k, 4, 4) of a straight leg between them.
        clearance: Tool poses (k, 4, 4) -> the item's clearance (k,) [m]
            (:func:`item_clearance`).
        reachable: Whether the robot reaches a via pose.
        away: Distances tried along ``away_axis`` [m].
        up: Distances tried upward [m].
    """
    axis = np.asarray(away_axis, dtype=float)
    for name, values in (("away", away), ("up", up)):
        if not len(values) or not all(np.isfinite(v) and v >= 0.0 for v in values):
            raise InvalidValueError(f"{name} must be one or more distances >= 0 [m]; "
                                    f"got {tuple(values)!r}")
    candidates = sorted(itertools.product(away, up), key=lambda c: (c[0] + c[1], c[1]))
    tried = []
    for n, (a, u) in enumerate(candidates):
        via = T_start.copy()
        via[:3, 3] += a * axis + u * np.array([0.0, 0.0, 1.0])
        poses = [T_start[None]] if not (a or u) else [T_start[None], leg(T_start, via)]
        poses.append(onward(via))
        c = clearance(np.concatenate(poses))
        found = Departure(via, float(a), float(u), is_clear(c), float(c[1:].min(initial=np.inf)))
        if found.clear and (n == 0 or reachable(via)):
            return found
        tried.append(found)
    # None keeps clear: the reachable one whose item comes least close (the
    # first on ties), IK asked in that order; the first candidate is reachable.
    order = sorted(range(len(tried)), key=lambda n: -tried[n].clearance)
    return next(tried[n] for n in order
                if n == 0 or (not tried[n].clear and reachable(tried[n].via)))
