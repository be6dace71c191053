"""Exact signed distances from points to the surfaces of MuJoCo primitive geoms.

The hands-to-face distance of eq. 4.1 is measured between surfaces
(:mod:`doffsim.metrics.face_region`): the face region's surface, sampled
densely as a point cloud, and the hand's collision geometry, to which the
distance of a point is exact. A distance is positive outside the geom,
zero on its surface and negative inside (the depth of the point under the
surface), as MuJoCo's signed contact distances are.

Geoms are given as in ``mjData``: the centre ``xpos`` [m] and the rotation
``xmat`` (world from geom) of each frame, and the geom's ``size`` as in
``mjModel.geom_size``:

- sphere: ``(radius, -, -)``;
- capsule: ``(radius, half length, -)`` along the geom's z;
- cylinder: ``(radius, half height, -)`` along the geom's z;
- box: ``(half x, half y, half z)``.

Ellipsoids and meshes have no closed-form point distance and are refused.
"""

from __future__ import annotations

import mujoco
import numpy as np

from doffsim.errors import InvalidValueError
from doffsim.validation import real_array

_T = mujoco.mjtGeom
#: Geom types with an exact point distance.
EXACT_GEOM_TYPES = {int(_T.mjGEOM_SPHERE): "sphere", int(_T.mjGEOM_CAPSULE): "capsule",
                    int(_T.mjGEOM_CYLINDER): "cylinder", int(_T.mjGEOM_BOX): "box"}


def _local(points: np.ndarray, xpos: np.ndarray, xmat: np.ndarray) -> np.ndarray:
    """Points (m, n, 3) in the geom frame of each frame: R^T (p − x)."""
    return np.einsum("mij,mni->mnj", xmat, points - xpos[:, None, :])


def _box_2d_or_3d(q: np.ndarray) -> np.ndarray:
    """Signed distance from per-axis excesses ``|p| − half extent`` (..., k)."""
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
    inside = np.minimum(q.max(axis=-1), 0.0)
    return outside + inside


def point_geom_distances(points: object, geom_type: int, size: object, xpos: object,
                         xmat: object) -> np.ndarray:
    """Signed distance from each point to a primitive geom's surface, per frame [m].

    Args:
        points: World points [m], (m, n, 3) for m frames, or (n, 3) for one.
        geom_type: A ``mujoco.mjtGeom`` value among :data:`EXACT_GEOM_TYPES`.
        size: The geom's ``size`` (3,) [m].
        xpos: The geom's centre [m], (m, 3) or (3,).
        xmat: Its rotation, world from geom, (m, 3, 3), (m, 9), (3, 3) or (9,).

    Returns:
        Signed distances [m], (m, n) (or (n,) for one frame): > 0 outside,
        < 0 inside.

    Raises:
        InvalidValueError: For an unsupported geom type, or arrays of the
            wrong shape or with non-finite values.
    """
    try:
        kind = int(geom_type)
    except (TypeError, ValueError):
        kind = -1
    if isinstance(geom_type, bool) or kind not in EXACT_GEOM_TYPES:
        raise InvalidValueError(
            f"geom type {geom_type!r} has no exact point distance; supported: "
            f"{', '.join(f'{v} ({k})' for k, v in EXACT_GEOM_TYPES.items())}")
    p = real_array("points", points, "an array (m, n, 3) or (n, 3) of points [m]")
    single = p.ndim == 2
    if single:
        p = p[None]
    if p.ndim != 3 or p.shape[2] != 3:
        raise InvalidValueError(f"points must be (m, n, 3) or (n, 3) [m]; got shape {p.shape}")
    m = p.shape[0]
    x = real_array("xpos", xpos, "an array (m, 3) or (3,) [m]").reshape(-1, 3)
    R = real_array("xmat", xmat, "rotations (m, 3, 3) or (m, 9)").reshape(-1, 3, 3)
    if x.shape[0] != m or R.shape[0] != m:
        raise InvalidValueError(f"xpos and xmat must have one row per frame ({m}); got "
                                f"{x.shape[0]} and {R.shape[0]}")
    s = real_array("size", size, "the geom's size (3,) [m]").reshape(-1)
    if s.size != 3 or (s[: {"sphere": 1, "capsule": 2, "cylinder": 2, "box": 3}[
            EXACT_GEOM_TYPES[kind]]] <= 0).any():
        raise InvalidValueError(f"size must be the geom's 3 sizes, > 0 where used [m]; got {s}")
    d = local_geom_distances(_local(p, x, R), kind, s)
    return d[0] if single else d


def local_geom_distances(local: np.ndarray, geom_type: int, size: np.ndarray) -> np.ndarray:
    """Signed distances of points given in the geom's own frame [m], (..., 3) -> (...).

    The unchecked core of :func:`point_geom_distances`, for callers that have
    checked their inputs and moved the points into the geom's frame.
    """
    name = EXACT_GEOM_TYPES[int(geom_type)]
    s = size
    if name == "sphere":
        return np.linalg.norm(local, axis=-1) - s[0]
    if name == "capsule":
        off = local.copy()
        off[..., 2] -= np.clip(local[..., 2], -s[1], s[1])
        return np.linalg.norm(off, axis=-1) - s[0]
    if name == "cylinder":
        radial = np.linalg.norm(local[..., :2], axis=-1) - s[0]
        height = np.abs(local[..., 2]) - s[1]
        return _box_2d_or_3d(np.stack([radial, height], axis=-1))
    return _box_2d_or_3d(np.abs(local) - s[:3])
