"""The simulated Kinect v2 (``--sensor kinect``): sampling, occlusion, noise, seeds."""

import math

import numpy as np
import pytest

from doffsim import build_scene
from doffsim.errors import InvalidValueError, UnknownNameError
from doffsim.metrics.depth_sensor import (
    SENSED_WITHIN,
    DepthSensor,
    depth_sensor,
    sensed_face_distances,
)
from doffsim.metrics.face_region import FACE_SPACING, face_surface_distances, sample_face_region

STANCE = (0.8, 0.0, math.pi)
HAND_TO_MOUTH = {"right_shoulder_flexion": 30.0, "right_shoulder_abduction": -30.0,
                 "right_elbow_flexion": 130.0, "right_shoulder_rotation": 60.0}


def poses(handle, scales):
    addr = dict(zip(handle.human.joint_names, handle.human.qpos, strict=True))
    q = np.tile(np.array(handle.home_qpos), (len(scales), 1))
    for k, scale in enumerate(scales):
        for name, deg in HAND_TO_MOUTH.items():
            q[k, addr[name]] = math.radians(scale * deg)
    return q


@pytest.fixture(scope="module", params=[None, "faceshield"])
def scene(request):
    model, handle = build_scene("p50-male", STANCE, ppe=request.param)
    return model, handle, sample_face_region(model, handle)


def test_names_and_parameters():
    assert depth_sensor("exact") is None
    assert depth_sensor("kinect") == DepthSensor()
    with pytest.raises(UnknownNameError, match="exact, kinect"):
        depth_sensor("lidar")
    with pytest.raises(InvalidValueError, match="max_depth"):
        DepthSensor(min_depth=2.0, max_depth=1.0)
    with pytest.raises(InvalidValueError, match="focal_px"):
        DepthSensor(focal_px=0.0)


def test_without_noise_the_sensor_measures_the_surfaces(scene):
    """With its noise off, the camera's points lie on the surfaces: FD is never
    below the exact one (less the face sampling's half diagonal) and, seen from
    the side of the hand (35° to the person's right), within two pixels'
    footprint at 2 m (11 mm) of it; a hand at the side is not imaged and keeps
    the exact value. The face shield's visor does not hide the face."""
    model, handle, region = scene
    q = poses(handle, [0.0, 0.86, 0.88, 0.9, 0.92])
    exact = face_surface_distances(model, region, q)
    quiet = DepthSensor(azimuth=math.radians(-35.0), lateral_px=0.0, axial_scale=0.0)
    sensed = sensed_face_distances(model, handle, region, q, quiet, np.random.default_rng(0))
    assert exact[0] > SENSED_WITHIN and sensed.values[0] == exact[0]
    assert sensed.observed.all()
    near = slice(1, None)
    assert (sensed.values[near] >= exact[near] - FACE_SPACING / math.sqrt(2) - 1e-9).all()
    assert (sensed.values[near] <= exact[near] + 2 * 2.0 * 1 / 365.5 + 1e-9).all()


def test_noise_is_seeded_and_of_the_published_size(scene):
    model, handle, region = scene
    q = poses(handle, [0.9])
    runs = [sensed_face_distances(model, handle, region, q, DepthSensor(),
                                  np.random.default_rng(seed)).values[0] for seed in range(12)]
    again = sensed_face_distances(model, handle, region, q, DepthSensor(),
                                  np.random.default_rng(3)).values[0]
    assert again == runs[3]
    # σ_z ≈ 2.0 mm at 2 m: the smallest noisy distance spreads by millimetres.
    assert 2e-4 < np.std(runs) < 1e-2


def test_frames_the_camera_cannot_see_are_bridged():
    """Seen from just right of straight ahead, Baxter's arms hide the face or the
    hand near the mouth in some poses: those frames are not observed and take
    the value between the nearest observed ones (here the same pose's, before
    and after). Seen from straight ahead at head height, the robot hides them
    in every frame: FD is unknown and the exact values stay."""
    model, handle = build_scene("p50-male", STANCE)
    region = sample_face_region(model, handle)
    q = poses(handle, [0.92, 0.86, 0.92])
    quiet = {"lateral_px": 0.0, "axial_scale": 0.0}
    right = DepthSensor(azimuth=math.radians(-15.0), **quiet)
    sensed = sensed_face_distances(model, handle, region, q, right, np.random.default_rng(0))
    assert sensed.observed.tolist() == [True, False, True]
    assert sensed.values[1] == sensed.values[0] == sensed.values[2]
    ahead = DepthSensor(azimuth=0.0, elevation=0.0, **quiet)
    sensed = sensed_face_distances(model, handle, region, q, ahead, np.random.default_rng(0))
    assert not sensed.observed.any()
    np.testing.assert_array_equal(sensed.values, face_surface_distances(model, region, q))
