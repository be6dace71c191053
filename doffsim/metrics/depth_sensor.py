"""A Kinect-class depth camera's view of the face and hands (``--sensor kinect``).

The thesis measured FD (eq. 4.1) on the point clouds a Microsoft Kinect v2
gave of the subjects' faces and hands (seed §7.1). :func:`sensed_face_distances`
simulates that measurement on top of the exact surfaces of
:mod:`doffsim.metrics.face_region`, so that a reader can see how much the
measurement alone moves λ:

1. **The camera** stands still, :attr:`DepthSensor.range_m` from the
   person's head at home, :attr:`~DepthSensor.azimuth` to the person's
   left of straight ahead (the robot stands in front) and
   :attr:`~DepthSensor.elevation` above, looking at the head.
2. **Pixels.** Each frame, rays are cast through the pixels (the Kinect v2's
   512 × 424 depth image, focal length 365.5 px: its factory depth
   intrinsics, fx ≈ fy ≈ 365.5 px as libfreenect2 reads them) that cover
   the face region and the hands, with ``mj_multiRay`` against the person's
   and the robot's collision geometry. A pixel whose first hit is the face
   region (inside its patches) is a face point; one on a hand's geom, a
   hand point. A hand between the camera and the face hides the face
   behind it; an arm, the other hand or the robot hides either. Worn PPE is
   transparent to the camera (a goggle lens, a visor: the thesis' sensor
   tracked the face through them), and hits beyond the sensor's range
   (0.5–4.5 m) are dropped.
3. **Noise.** Each point moves along its ray by the Kinect v2's axial noise,
   σ_z(z, θ) = 1.5 − 0.5 z + 0.3 z² + 0.1 z^1.5 θ² / (π/2 − θ)² [mm] (z the
   depth [m], θ the angle between the ray and the surface's normal; the
   indoor fit of Fankhauser et al. 2015, "Kinect v2 for mobile robot
   navigation: evaluation and modeling", ICAR), and across it by a lateral
   noise of :attr:`~DepthSensor.lateral_px` pixels (0.8 px, the fit of
   Nguyen, Izadi & Lovell 2012 for the first Kinect below 60°, used here for
   want of a v2 fit; an assumption), each from the run's seeded generator.
4. **FD** of a frame is the smallest distance between the noisy face and
   hand points. A frame where either is unseen is *not observed* and takes
   the value interpolated between the nearest observed frames, as a tracker
   would bridge a gap (edges hold the nearest value).

Frames where the exact FD exceeds :data:`SENSED_WITHIN` are not imaged:
they keep the exact value, which no margin ε_d ≤ 0.2 m and no noise of a
few millimetres can bring into λ.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import NamedTuple

import mujoco
import numpy as np
from scipy.spatial.distance import cdist

from doffsim import contacts
from doffsim.errors import InvalidValueError, unknown_name
from doffsim.metrics.face_region import FaceRegion, face_surface_distances
from doffsim.validation import real_array, require

#: Depth sensors ``--sensor`` accepts ("exact": no sensor, the surfaces).
SENSORS = ("exact", "kinect")
#: Frames with an exact FD above this are not imaged [m] (see the module).
SENSED_WITHIN = 0.35
#: The ray group the camera sees: the person's and the robot's collision geoms.
_SEEN_GROUP = 3
_HIDDEN_GROUP = 5


@dataclass(frozen=True)
class DepthSensor:
    """A depth camera at a fixed place, looking at the person's head.

    Attributes:
        width: Image width [px] (Kinect v2: 512).
        height: Image height [px] (Kinect v2: 424).
        focal_px: Focal length [px] (Kinect v2: 365.5).
        range_m: Distance from the head at home [m] (a doffsim choice, the
            middle of the Kinect v2's 0.5–4.5 m).
        azimuth: Direction to the person's left of straight ahead [rad]
            (a doffsim choice: 35°, beside the robot in front).
        elevation: Above the head [rad] (a doffsim choice: 10°, a tripod
            above head height).
        min_depth: Nearest depth measured [m] (Kinect v2: 0.5).
        max_depth: Farthest depth measured [m] (Kinect v2: 4.5).
        lateral_px: Lateral noise σ_L [px] (see the module).
        axial_scale: Factor on the axial noise model (1: the published fit;
            0: the sensor's sampling and occlusion alone).
    """

    width: int = 512
    height: int = 424
    focal_px: float = 365.5
    range_m: float = 2.0
    azimuth: float = math.radians(35.0)
    elevation: float = math.radians(10.0)
    min_depth: float = 0.5
    max_depth: float = 4.5
    lateral_px: float = 0.8
    axial_scale: float = 1.0

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 2:
                raise InvalidValueError(f"{name} must be an integer >= 2 [px]; got {value!r}")
        checks = (("focal_px", 0.0, True), ("range_m", 0.0, True), ("min_depth", 0.0, False),
                  ("max_depth", 0.0, True), ("lateral_px", 0.0, False),
                  ("axial_scale", 0.0, False))
        for name, low, strict in checks:
            value = getattr(self, name)
            if (isinstance(value, bool) or not isinstance(value, (int, float))
                    or not math.isfinite(value) or value < low or (strict and value == low)):
                raise InvalidValueError(f"{name} must be a finite number "
                                        f"{'>' if strict else '>='} {low}; got {value!r}")
        if self.max_depth <= self.min_depth:
            raise InvalidValueError(f"max_depth must exceed min_depth; got {self.max_depth} "
                                    f"and {self.min_depth}")

    def axial_sigma(self, depth: np.ndarray, incidence: np.ndarray) -> np.ndarray:
        """The axial noise σ_z [m] at depths [m] and incidence angles [rad]."""
        theta = np.clip(incidence, 0.0, math.radians(80.0))
        mm = (1.5 - 0.5 * depth + 0.3 * depth**2
              + 0.1 * depth**1.5 * theta**2 / (0.5 * math.pi - theta) ** 2)
        return 1e-3 * self.axial_scale * mm


def depth_sensor(name: str) -> DepthSensor | None:
    """The sensor named by ``--sensor``: None for ``exact``, the Kinect v2 for ``kinect``."""
    if name not in SENSORS:
        raise unknown_name("sensor", name, SENSORS)
    return None if name == "exact" else DepthSensor()


class SensedDistances(NamedTuple):
    """FD as the depth camera measured it.

    Attributes:
        values: FD per frame [m], (m,), gaps interpolated.
        observed: Frames where both the face and a hand were seen (or that
            were not imaged, being far), (m,).
    """

    values: np.ndarray
    observed: np.ndarray


def _camera(model: mujoco.MjModel, handle: object, region: FaceRegion,
            sensor: DepthSensor) -> tuple[np.ndarray, np.ndarray]:
    """The camera's position [m] and rotation (world from camera: x right, y down, z ahead)."""
    data = mujoco.MjData(model)
    data.qpos[:] = handle.home_qpos
    mujoco.mj_kinematics(model, data)
    R_head = data.xmat[region.head_body].reshape(3, 3)
    target = data.xpos[region.head_body] + R_head @ region.points_head.mean(axis=0)
    yaw = handle.stance.theta
    forward = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    left = np.array([-math.sin(yaw), math.cos(yaw), 0.0])
    up = np.array([0.0, 0.0, 1.0])
    ce = math.cos(sensor.elevation)
    position = target + sensor.range_m * (ce * math.cos(sensor.azimuth) * forward
                                          + ce * math.sin(sensor.azimuth) * left
                                          + math.sin(sensor.elevation) * up)
    z = target - position
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    return position, np.column_stack([x, np.cross(z, x), z])


def _seen_model(model: mujoco.MjModel) -> mujoco.MjModel:
    """A copy of the scene whose PPE geoms lie in a group the camera does not see."""
    seen = copy.copy(model)
    group = seen.geom_group.copy()
    group[(model.geom_contype & contacts.PPE) != 0] = _HIDDEN_GROUP
    seen.geom_group[:] = group
    return seen


def _pixels(points_world: np.ndarray, position: np.ndarray, R: np.ndarray,
            sensor: DepthSensor) -> np.ndarray:
    """Pixel centres (k, 2) covering the image box of world points, a pixel of margin."""
    cam = (points_world - position) @ R
    cam = cam[cam[:, 2] > 1e-6]
    if cam.shape[0] == 0:
        return np.empty((0, 2))
    u = sensor.focal_px * cam[:, 0] / cam[:, 2] + 0.5 * sensor.width
    v = sensor.focal_px * cam[:, 1] / cam[:, 2] + 0.5 * sensor.height
    u0, u1 = (int(np.clip(f(u) + d, 0, sensor.width - 1)) for f, d in ((np.min, -1), (np.max, 1)))
    v0, v1 = (int(np.clip(f(v) + d, 0, sensor.height - 1)) for f, d in ((np.min, -1), (np.max, 1)))
    gu, gv = np.meshgrid(np.arange(u0, u1 + 1) + 0.5, np.arange(v0, v1 + 1) + 0.5, indexing="ij")
    return np.column_stack([gu.ravel(), gv.ravel()])


def _box_corners(model: mujoco.MjModel, data: mujoco.MjData, geom: int) -> np.ndarray:
    """The corners (8, 3) of a geom's bounding box in the world."""
    half = model.geom_size[geom].copy()
    if model.geom_type[geom] in (mujoco.mjtGeom.mjGEOM_SPHERE,):
        half[:] = half[0]
    elif model.geom_type[geom] in (mujoco.mjtGeom.mjGEOM_CAPSULE,
                                   mujoco.mjtGeom.mjGEOM_CYLINDER):
        half = np.array([half[0], half[0], half[1] + half[0]])
    signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
    return data.geom_xpos[geom] + (signs * half) @ data.geom_xmat[geom].reshape(3, 3).T


def sensed_face_distances(model: mujoco.MjModel, handle: object, region: FaceRegion,
                          qpos: object, sensor: DepthSensor,
                          rng: np.random.Generator) -> SensedDistances:
    """FD of each configuration as the depth camera measures it (see the module).

    Args:
        model: The scene.
        handle: Its handle (the person's stance and home configuration).
        region: The face region sampled in it.
        qpos: Scene configurations (m, nq).
        sensor: The camera.
        rng: The run's generator (the noise).
    """
    from doffsim.scene.handle import SceneHandle  # the handle module reads the metrics

    require("model", model, mujoco.MjModel, "mujoco.MjModel (from build_scene)")
    require("handle", handle, SceneHandle, "SceneHandle (from build_scene)")
    require("region", region, FaceRegion, "FaceRegion (from sample_face_region)")
    if not isinstance(sensor, DepthSensor):
        raise InvalidValueError(f"sensor must be a DepthSensor; got {sensor!r}")
    require("rng", rng, np.random.Generator, "numpy.random.Generator")
    q = real_array("qpos", qpos, f"an array (m, {model.nq}) of scene configurations")
    exact = face_surface_distances(model, region, q)
    seen = _seen_model(model)
    data = mujoco.MjData(model)
    position, R = _camera(model, handle, region, sensor)
    group = np.zeros(6, np.uint8)
    group[_SEEN_GROUP] = 1
    head_geoms, hand_geoms = set(region.head_geoms), set(region.hand_geoms)
    values = exact.copy()
    observed = np.ones(q.shape[0], bool)
    for i in np.flatnonzero(exact <= SENSED_WITHIN):
        data.qpos[:] = q[i]
        mujoco.mj_kinematics(model, data)
        head_x, head_R = data.xpos[region.head_body], data.xmat[region.head_body].reshape(3, 3)
        face_world = region.points_head @ head_R.T + head_x
        boxes = [face_world] + [_box_corners(model, data, g) for g in region.hand_geoms]
        pix = np.unique(np.concatenate([_pixels(b, position, R, sensor) for b in boxes]), axis=0)
        rays = np.column_stack([(pix[:, 0] - 0.5 * sensor.width) / sensor.focal_px,
                                (pix[:, 1] - 0.5 * sensor.height) / sensor.focal_px,
                                np.ones(len(pix))]) @ R.T
        rays /= np.linalg.norm(rays, axis=1, keepdims=True)
        n = rays.shape[0]
        geomid = np.full(n, -1, np.int32)
        dist = np.full(n, -1.0)
        normal = np.zeros((n, 3))
        mujoco.mj_multiRay(seen, data, position, rays.ravel(), group, 1, -1, geomid, dist,
                           normal.ravel(), n, 2.0 * sensor.max_depth)
        hit = geomid >= 0
        depth = dist * (rays @ R[:, 2])
        hit &= (depth >= sensor.min_depth) & (depth <= sensor.max_depth)
        points = position + dist[:, None] * rays
        on_head = hit & np.isin(geomid, list(head_geoms))
        local = (points - head_x) @ head_R
        face = on_head & region.contains(local)
        hand = hit & np.isin(geomid, list(hand_geoms))
        keep = face | hand
        if not (face.any() and hand.any()):
            observed[i] = False
            continue
        cos_inc = np.abs(np.einsum("ij,ij->i", normal[keep], rays[keep]))
        sigma_z = sensor.axial_sigma(depth[keep], np.arccos(np.clip(cos_inc, 0.0, 1.0)))
        sigma_l = sensor.lateral_px * depth[keep] / sensor.focal_px
        noisy = (points[keep] + rays[keep] * (sigma_z * rng.standard_normal(sigma_z.size))[:, None]
                 + (R[:, :2] @ (sigma_l * rng.standard_normal((2, sigma_l.size)))).T)
        kind = face[keep]
        values[i] = cdist(noisy[kind], noisy[~kind]).min()
    if not observed.all():  # with no frame observed, FD is unknown: the exact values stay
        frames = np.arange(q.shape[0])
        if observed.any():
            values[~observed] = np.interp(frames[~observed], frames[observed], values[observed])
    return SensedDistances(values, observed)
