"""Cheap clearance: bodies as capsules, probes as spheres, distances in numpy.

Scoring many candidate trajectories calls for distances at every frame of
every candidate; MuJoCo's narrow phase per pair is too slow for that. The
planner instead approximates the person by the capsules of their collision
geometry (boxes and spheres become capsules or spheres that contain them)
and the robot and the PPE by probe spheres, and measures signed distances in
batched numpy. The chosen plan is then checked with MuJoCo's exact geometry
(``doffsim.execute.safety``).
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np


class Capsules(NamedTuple):
    """Capsules in a common frame.

    Attributes:
        a: Segment start points (m, 3) [m].
        b: Segment end points (m, 3) [m] (a == b for a sphere).
        radius: Radii (m,) [m].
        body: Body id of each capsule (m,).
    """

    a: np.ndarray
    b: np.ndarray
    radius: np.ndarray
    body: np.ndarray


def geom_capsules(model: mujoco.MjModel, data: mujoco.MjData, geoms: list[int]) -> Capsules:
    """World-frame capsules that contain the given geoms at the current state.

    Capsules and spheres are exact; a box becomes the capsule along its
    longest axis whose radius covers the other two half sizes; a cylinder
    becomes a capsule of its radius and half length.
    """
    a, b, r, body = [], [], [], []
    for g in geoms:
        size = model.geom_size[g]
        centre = data.geom_xpos[g]
        R = data.geom_xmat[g].reshape(3, 3)
        kind = model.geom_type[g]
        if kind == mujoco.mjtGeom.mjGEOM_CAPSULE or kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
            half, radius = size[1], size[0]
            axis = R[:, 2]
        elif kind == mujoco.mjtGeom.mjGEOM_BOX:
            k = int(np.argmax(size))
            others = [size[i] for i in range(3) if i != k]
            radius = float(np.hypot(*others))
            half = max(size[k] - radius, 0.0)
            axis = R[:, k]
        else:  # sphere, ellipsoid, mesh: the bounding sphere
            half, radius, axis = 0.0, float(model.geom_rbound[g]), R[:, 2]
        a.append(centre - half * axis)
        b.append(centre + half * axis)
        r.append(radius)
        body.append(model.geom_bodyid[g])
    return Capsules(np.array(a), np.array(b), np.array(r), np.array(body, dtype=np.int64))


def point_capsule_distance(points: np.ndarray, capsules: Capsules) -> np.ndarray:
    """Signed distance from points to capsule surfaces [m], shape (..., m).

    Expanded into dot products (matrix products) so that no (..., m, 3)
    temporary is built: |p − a − t·ab|² = |p − a|² − 2t (p − a)·ab + t² |ab|².

    Args:
        points: (..., 3) [m], in the capsules' frame.
        capsules: m capsules.
    """
    p = np.asarray(points, dtype=float)
    a, ab = capsules.a, capsules.b - capsules.a  # (m, 3)
    ab2 = np.maximum(np.einsum("mi,mi->m", ab, ab), 1e-12)
    pa_ab = p @ ab.T - np.einsum("mi,mi->m", a, ab)  # (..., m): (p − a)·ab
    t = np.clip(pa_ab / ab2, 0.0, 1.0)
    pa2 = np.einsum("...i,...i->...", p, p)[..., None] - 2.0 * (p @ a.T) + np.einsum(
        "mi,mi->m", a, a)
    d2 = np.maximum(pa2 - 2.0 * t * pa_ab + t * t * ab2, 0.0)
    return np.sqrt(d2) - capsules.radius


def nearest_capsule_distance(points: np.ndarray, capsules: Capsules) -> np.ndarray:
    """Signed distance from each point to the nearest capsule surface [m], shape (...).

    The same numbers as ``point_capsule_distance(points, capsules).min(axis=-1)``,
    computed one capsule at a time: the (..., m) temporaries of the batched
    form do not fit in the caches for a population of trajectories, the
    per-capsule (...) arrays do (about 4× faster on a 2-core machine).

    Args:
        points: (..., 3) [m], in the capsules' frame.
        capsules: m >= 1 capsules.
    """
    p = np.asarray(points, dtype=float)
    coords = [np.ascontiguousarray(p[..., k]) for k in range(3)]
    best = np.full(p.shape[:-1], np.inf)
    t, work, d = (np.empty_like(best) for _ in range(3))
    for a, b, r in zip(capsules.a, capsules.b, capsules.radius, strict=True):
        ab = b - a
        ab2 = max(float(ab @ ab), 1e-12)
        # t = clip((p − a)·ab / |ab|², 0, 1), then d = |p − a − t ab| − r.
        t.fill(-float(a @ ab) / ab2)
        for c, ab_k in zip(coords, ab, strict=True):
            np.multiply(c, ab_k / ab2, out=work)
            t += work
        np.clip(t, 0.0, 1.0, out=t)
        d.fill(0.0)
        for c, a_k, ab_k in zip(coords, a, ab, strict=True):
            np.multiply(t, ab_k, out=work)
            work += a_k
            np.subtract(c, work, out=work)
            work *= work
            d += work
        np.sqrt(d, out=d)
        d -= r
        np.minimum(best, d, out=best)
    return best


def nearest_capsule_distance_within(points: np.ndarray, capsules: Capsules,
                                    within: float) -> np.ndarray:
    """:func:`nearest_capsule_distance` where it is below ``within`` [m]; +inf elsewhere.

    Points outside the capsules' axis-aligned box grown by the largest
    radius and ``within`` are farther than ``within`` from every capsule
    surface and are not computed (+inf); the others get exactly the numbers
    of :func:`nearest_capsule_distance`. For costs that only see distances
    below a margin (clearance, sinking in), this skips most points.

    Args:
        points: (..., 3) [m], in the capsules' frame.
        capsules: m >= 1 capsules.
        within: Distances at or above this may read +inf [m].
    """
    p = np.asarray(points, dtype=float)
    grow = float(capsules.radius.max()) + float(within)
    lo = np.minimum(capsules.a, capsules.b).min(axis=0) - grow
    hi = np.maximum(capsules.a, capsules.b).max(axis=0) + grow
    near = np.all((p >= lo) & (p <= hi), axis=-1)
    out = np.full(p.shape[:-1], np.inf)
    if near.any():
        out[near] = nearest_capsule_distance(p[near], capsules)
    return out


def body_geoms(model: mujoco.MjModel, bodies: set[int], group: int = 3) -> list[int]:
    """Geom ids of a set of bodies in one geom group (3 = collision)."""
    return [g for g in range(model.ngeom)
            if model.geom_bodyid[g] in bodies and model.geom_group[g] == group]
