"""Surface distances of eq. 4.1: exact point–geom distances, the face region, continuity."""

import math

import mujoco
import numpy as np
import pytest

from doffsim import build_scene
from doffsim.errors import InvalidValueError
from doffsim.metrics.face_region import (
    FACE_SPACING,
    face_surface_distances,
    sample_face_region,
)
from doffsim.metrics.hands_to_face import hands_to_face_score
from doffsim.metrics.surface_distance import point_geom_distances

T = mujoco.mjtGeom
STANCE = (0.8, 0.0, math.pi)


def random_rotation(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, q)
    return mat.reshape(3, 3)


@pytest.fixture(scope="module")
def scene():
    return build_scene("p50-male", STANCE)


# Exact distances (tolerance 1e-9 m, the issue asks 1e-6) ------------------------------


def test_sphere_distance_is_analytic():
    rng = np.random.default_rng(1)
    centre, radius = np.array([0.1, -0.2, 0.3]), 0.07
    points = centre + rng.normal(scale=0.2, size=(500, 3))
    d = point_geom_distances(points, T.mjGEOM_SPHERE, [radius, 0, 0], centre,
                             random_rotation(rng))
    np.testing.assert_allclose(d, np.linalg.norm(points - centre, axis=1) - radius, atol=1e-9)
    assert (d < 0).any() and (d > 0).any()


def test_capsule_distance_is_analytic():
    """Distance to the segment between the end centres, less the radius."""
    rng = np.random.default_rng(2)
    R, centre, radius, half = random_rotation(rng), np.array([0.0, 0.5, 1.0]), 0.04, 0.1
    a, b = centre - half * R[:, 2], centre + half * R[:, 2]
    points = centre + rng.normal(scale=0.15, size=(500, 3))
    t = np.clip(((points - a) @ (b - a)) / ((b - a) @ (b - a)), 0.0, 1.0)
    closest = a + t[:, None] * (b - a)
    expected = np.linalg.norm(points - closest, axis=1) - radius
    d = point_geom_distances(points, T.mjGEOM_CAPSULE, [radius, half, 0], centre, R)
    np.testing.assert_allclose(d, expected, atol=1e-9)


def test_box_distance_matches_mujoco():
    """A tiny sphere's distance to a box by MuJoCo's own collision, plus its radius."""
    spec = mujoco.MjSpec()
    body = spec.worldbody.add_body(pos=[0.1, 0.2, 0.3], quat=[0.9, 0.1, 0.3, -0.2])
    body.add_geom(type=T.mjGEOM_BOX, size=[0.05, 0.02, 0.1])
    probe = spec.worldbody.add_body(mocap=True)
    probe.add_geom(type=T.mjGEOM_SPHERE, size=[1e-4, 0, 0])
    model = spec.compile()
    data = mujoco.MjData(model)
    rng = np.random.default_rng(3)
    for p in rng.normal(loc=[0.1, 0.2, 0.3], scale=0.15, size=(50, 3)):
        data.mocap_pos[0] = p
        mujoco.mj_forward(model, data)
        ours = point_geom_distances(p[None], T.mjGEOM_BOX, model.geom_size[0], data.geom_xpos[0],
                                    data.geom_xmat[0])[0]
        if ours > 1e-3:  # MuJoCo's penetration depth inside a box is not a point distance
            theirs = mujoco.mj_geomDistance(model, data, 0, 1, 1.0, None) + 1e-4
            assert ours == pytest.approx(theirs, abs=1e-6)


def test_unsupported_geom_is_refused():
    with pytest.raises(InvalidValueError, match="no exact point distance"):
        point_geom_distances(np.zeros((1, 3)), T.mjGEOM_ELLIPSOID, [0.1, 0.1, 0.1],
                             np.zeros(3), np.eye(3))
    with pytest.raises(InvalidValueError, match="points"):
        point_geom_distances(np.zeros((2, 2)), T.mjGEOM_SPHERE, [0.1, 0, 0], np.zeros(3),
                             np.eye(3))


# The face region ------------------------------------------------------------------------


def test_face_region_lies_on_the_head(scene):
    """Every sampled point is on a head collision geom's surface (1e-9 m), the
    patches cover the face landmarks of the eyes, nose and mouth, and the lips
    and ears that stand proud of the capsule head are in the cloud."""
    model, handle = scene
    region = sample_face_region(model, handle)
    assert region.points_head.shape[0] > 1000
    sites = {model.site(s).name.removeprefix("human/"): model.site_pos[s]
             for s in handle.human.face_sites}
    added = region.points_head[-region.added:]
    for name in ("mouth", "mouth_left", "mouth_right", "ear_left", "ear_right"):
        assert np.linalg.norm(added - sites[name], axis=1).min() < 1e-12, name
    lips = added[np.abs(added[:, 2] - sites["mouth"][2]) < 0.01]
    assert np.diff(np.sort(lips[:, 1])).max() <= FACE_SPACING + 1e-12
    on_geoms = region.points_head[: -region.added]
    per_geom = []
    for g in region.head_geoms:
        mat = np.empty(9)
        mujoco.mju_quat2Mat(mat, model.geom_quat[g])
        per_geom.append(point_geom_distances(on_geoms, model.geom_type[g],
                                             model.geom_size[g], model.geom_pos[g], mat))
    assert np.abs(np.min(per_geom, axis=0)).max() < 1e-9
    for name in ("pupil_left", "pupil_right", "nose_tip", "mouth", "mouth_left", "ear_right"):
        # The landmark's nearest sampled point, within the patch's bounds.
        assert region.contains(sites[name][None])[0], name
    # Sampled on a grid at most 3 mm apart.
    front = region.points_head[region.points_head[:, 0] > 0.02]
    gaps = np.sort(np.linalg.norm(front[:, None, 1:] - front[None, :, 1:], axis=2), axis=1)[:, 1]
    assert 0.95 * FACE_SPACING <= np.median(gaps) <= FACE_SPACING + 1e-12


def test_lambda_is_continuous_in_the_hand_position(scene):
    """Bringing the hand toward the mouth in 200 small steps (the four joints of a
    hand-to-mouth pose scaled from 84 % to 92 %): FD moves no more than the
    hand's farthest surface point does, so λ of a held pose (31 frames) jumps
    by no more than 31 times that, across ε_d = 0.1 m."""
    model, handle = scene
    region = sample_face_region(model, handle)
    addr = dict(zip(handle.human.joint_names, handle.human.qpos, strict=True))
    hand_to_mouth = {"right_shoulder_flexion": 30.0, "right_shoulder_abduction": -30.0,
                     "right_elbow_flexion": 130.0, "right_shoulder_rotation": 60.0}
    q = np.tile(np.array(handle.home_qpos), (200, 1))
    for k, scale in enumerate(np.linspace(0.84, 0.92, 200)):
        for name, deg in hand_to_mouth.items():
            q[k, addr[name]] = math.radians(scale * deg)
    fd = face_surface_distances(model, region, q)
    assert fd.max() > 0.1 > fd.min()  # the sweep crosses ε_d
    data = mujoco.MjData(model)
    corners = []
    box = region.hand_geoms[1]  # the right hand (SIDES order: left, right)
    signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
    for row in q:
        data.qpos[:] = row
        mujoco.mj_kinematics(model, data)
        R = data.geom_xmat[box].reshape(3, 3)
        corners.append(data.geom_xpos[box] + (signs * model.geom_size[box]) @ R.T)
    moved = np.linalg.norm(np.diff(np.array(corners), axis=0), axis=2).max(axis=1)
    assert (np.abs(np.diff(fd)) <= moved + 1e-9).all()
    lam = np.array([hands_to_face_score(np.full(31, d), 0.1) for d in fd])
    assert (np.abs(np.diff(lam)) <= 31 * moved + 1e-9).all()
    assert lam[0] == 0.0 or lam[-1] == 0.0


def test_pruned_distance_equals_every_point_measured(scene):
    """The cells' pruning skips no nearest point: against every face point measured
    against both hand boxes (1e-12 m), over 150 random arm poses, near and far."""
    model, handle = scene
    region = sample_face_region(model, handle)
    rng = np.random.default_rng(7)
    q = np.tile(np.array(handle.home_qpos), (150, 1))
    for side in ("left", "right"):
        for name, (lo, hi) in {"shoulder_flexion": (0, 150), "shoulder_abduction": (-40, 60),
                               "shoulder_rotation": (-30, 90), "elbow_flexion": (0, 150),
                               "wrist_flexion": (-60, 60)}.items():
            addr = handle.human.qpos[handle.human.joint_names.index(f"{side}_{name}")]
            q[:, addr] = np.radians(rng.uniform(lo, hi, size=150))
    fast = face_surface_distances(model, region, q)
    data = mujoco.MjData(model)
    brute = []
    for row in q:
        data.qpos[:] = row
        mujoco.mj_kinematics(model, data)
        R = data.xmat[region.head_body].reshape(3, 3)
        world = region.points_head @ R.T + data.xpos[region.head_body]
        brute.append(min(point_geom_distances(world, model.geom_type[g], model.geom_size[g],
                                              data.geom_xpos[g], data.geom_xmat[g]).min()
                         for g in region.hand_geoms))
    np.testing.assert_allclose(fast, brute, rtol=0, atol=1e-12)
    assert (fast < 0.1).any() and (fast > 0.3).any()
