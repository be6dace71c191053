"""Scene wrappers of λ, E and MS: forward kinematics, resampling, Jacobians."""

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from doffsim import build_scene
from doffsim.ergonomics import PostureExtractor
from doffsim.errors import InvalidValueError, UnknownNameError
from doffsim.metrics import (
    effort_from_trajectory,
    effort_series,
    hands_to_face_from_trajectory,
    hands_to_face_series,
    robot_manipulability,
    robot_manipulability_sum,
)
from doffsim.metrics.face_region import (
    FACE_SPACING,
    face_surface_distances,
    sample_face_region,
)

STANCE = (0.8, 0.0, math.pi)
#: Right hand at the mouth (found by a grid search over these four joints).
HAND_TO_MOUTH = {
    "right_shoulder_flexion": 30.0,
    "right_shoulder_abduction": -30.0,
    "right_elbow_flexion": 130.0,
    "right_shoulder_rotation": 60.0,
}

#: REBA 11 (by hand in test_posture.test_high_effort_posture_by_hand).
HIGH_EFFORT = {
    "lumbar_flexion": 75.0,
    "lumbar_twist": 15.0,
    "neck_flexion": -30.0,
    "neck_twist": 25.0,
    "left_knee_flexion": 75.0,
    "right_knee_flexion": 75.0,
    "right_shoulder_flexion": 115.0,
    "right_shoulder_abduction": 30.0,
    "right_elbow_flexion": 17.0,
    "right_wrist_flexion": 34.0,
    "right_wrist_deviation": 17.0,
}


@pytest.fixture(scope="module")
def scene():
    return build_scene("p50-male", STANCE)


def pose(scene, **degrees):
    _, handle = scene
    q = np.array(handle.home_qpos, dtype=float)
    addr = dict(zip(handle.human.joint_names, handle.human.qpos, strict=True))
    for name, value in degrees.items():
        q[addr[name]] = math.radians(value)
    return q


def hold(q, seconds=1.0):
    """A trajectory holding one configuration: times (2,), qpos (2, nq)."""
    return np.array([0.0, seconds]), np.stack([q, q])


def head_to_hand_distance(model, q, handle):
    """MuJoCo's exact surface distance between the hands' and the whole head's geoms."""
    region = sample_face_region(model, handle)
    data = mujoco.MjData(model)
    data.qpos[:] = q
    mujoco.mj_forward(model, data)
    fromto = np.zeros(6)
    return min(mujoco.mj_geomDistance(model, data, h, g, 2.0, fromto)
               for h in region.hand_geoms for g in region.head_geoms)


def surface_distance(model, q, handle):
    return face_surface_distances(model, sample_face_region(model, handle), q[None])[0]


# Hands-to-face ------------------------------------------------------------------------


def test_neutral_posture_has_zero_lambda(scene):
    model, handle = scene
    times, qpos = hold(pose(scene))
    series = hands_to_face_series(model, handle, times, qpos)
    assert (series.values > 0.1).all()  # hands hang at the sides, far from the face
    assert hands_to_face_from_trajectory(model, handle, times, qpos) == 0.0


def test_series_is_at_30_hz(scene):
    model, handle = scene
    times, qpos = hold(pose(scene), seconds=2.0)
    series = hands_to_face_series(model, handle, times, qpos)
    assert series.times.size == 61
    np.testing.assert_allclose(np.diff(series.times), 1 / 30)
    assert hands_to_face_series(model, handle, times, qpos, rate_hz=10).times.size == 21


def test_hand_moving_toward_the_mouth_raises_lambda_monotonically(scene):
    model, handle = scene
    lambdas, distances = [], []
    for a in np.linspace(0.0, 1.0, 11):
        q = pose(scene, **{k: a * v for k, v in HAND_TO_MOUTH.items()})
        times, qpos = hold(q)
        distances.append(hands_to_face_series(model, handle, times, qpos).values[0])
        lambdas.append(hands_to_face_from_trajectory(model, handle, times, qpos))
    assert (np.diff(distances) < 0).all()
    assert (np.diff(lambdas) >= 0).all()
    assert lambdas[0] == 0.0 and lambdas[-1] > lambdas[-2] > 0.0
    # Held for 1 s at 30 Hz: 31 frames, each max(0.1 − FD, 0).
    assert lambdas[-1] == pytest.approx(31 * (0.1 - distances[-1]))


def test_known_distance(scene):
    """The right wrist site, placed analytically from the anthropometry, and the
    series' distance against MuJoCo's exact geom distance: the face region's
    points on the head's geoms are never closer to a hand than the head is,
    and within the sampling's half diagonal (2.1 mm) of it where the hand is
    at the mouth (the closest head point lies in the face region); the lips
    and ears that stand proud of the capsule head only bring FD closer."""
    model, handle = scene
    a = handle.subject
    q = pose(scene)
    data = mujoco.MjData(model)
    data.qpos[:] = q
    mujoco.mj_kinematics(model, data)
    # Stance frame at (0.8, 0) yawed by pi: the person's left is world −y.
    height = a.hip_height + a.trunk_length - a.upper_arm_length - a.forearm_length
    expected = [0.8, 0.5 * a.shoulder_breadth, height]
    np.testing.assert_allclose(
        data.site_xpos[handle.human.hand_sites["right"][0]], expected, atol=1e-9
    )
    region = sample_face_region(model, handle)
    on_geoms = dataclasses.replace(region, points_head=region.points_head[: -region.added],
                                   added=0)
    for scale, near in ((0.0, False), (0.8, False), (0.9, True)):
        q = pose(scene, **{k: scale * v for k, v in HAND_TO_MOUTH.items()})
        times, qpos = hold(q)
        series = hands_to_face_series(model, handle, times, qpos)
        surface = face_surface_distances(model, on_geoms, q[None])[0]
        exact = head_to_hand_distance(model, q, handle)
        assert exact > 0.05
        assert surface >= exact - 1e-9
        if near:
            assert surface <= exact + FACE_SPACING / math.sqrt(2) + 1e-9
        assert (series.values <= surface + 1e-12).all()
        assert series.values[0] == pytest.approx(surface_distance(model, q, handle), abs=1e-12)
    # The hand at the mouth goes into the face: a negative (signed) distance.
    times, qpos = hold(pose(scene, **HAND_TO_MOUTH))
    assert (hands_to_face_series(model, handle, times, qpos).values < 0).all()


def test_interpolation_between_samples(scene):
    """The middle 30 Hz frame of a 2-sample trajectory is the mean configuration."""
    model, handle = scene
    start, end = pose(scene), pose(scene, **HAND_TO_MOUTH)
    times = np.array([0.0, 2.0])
    series = hands_to_face_series(model, handle, times, np.stack([start, end]))
    middle = series.values[30]  # t = 1 s
    assert middle == pytest.approx(surface_distance(model, 0.5 * (start + end), handle))


def test_human_only_trajectory(scene):
    model, handle = scene
    q = pose(scene, **HAND_TO_MOUTH)
    times, qpos = hold(q)
    full = hands_to_face_from_trajectory(model, handle, times, qpos)
    human = hands_to_face_from_trajectory(model, handle, times, qpos[:, handle.human.qpos])
    assert human == pytest.approx(full)


# Effort ----------------------------------------------------------------------------


def test_effort_of_held_neutral_posture_is_zero(scene):
    model, handle = scene
    times, qpos = hold(pose(scene))
    series = effort_series(model, handle, times, qpos)
    assert series.times.size == 61
    assert (series.values == 1).all()  # REBA of standing upright
    assert effort_from_trajectory(model, handle, times, qpos, eps_e=7.0) == 0.0
    assert effort_from_trajectory(model, handle, times, qpos, method="rula") == 0.0


def test_effort_of_a_high_score_posture_held_one_second(scene):
    model, handle = scene
    q = pose(scene, **HIGH_EFFORT)
    s = PostureExtractor(model, handle).extract(q).reba.score
    assert s == 11  # by hand in test_posture.test_high_effort_posture_by_hand
    times, qpos = hold(q, seconds=1.0)
    assert effort_from_trajectory(model, handle, times, qpos, eps_e=7.0) == pytest.approx(
        (s - 7) * 1.0
    )
    times, qpos = hold(q, seconds=2.5)
    assert effort_from_trajectory(model, handle, times, qpos) == pytest.approx((s - 7) * 2.5)
    g = PostureExtractor(model, handle).extract(q).rula.grand_score
    assert effort_from_trajectory(model, handle, times, qpos, method="rula", eps_e=5) == (
        pytest.approx(max(g - 5, 0) * 2.5)
    )


def test_effort_counts_only_the_time_above_threshold(scene):
    """Neutral for 1 s, then the score-11 posture for 1 s (held from t = 1)."""
    model, handle = scene
    neutral = pose(scene)
    bent = pose(scene, **HIGH_EFFORT)
    times = np.array([0.0, 1.0 - 1e-9, 1.0, 2.0])
    qpos = np.stack([neutral, neutral, bent, bent])
    series = effort_series(model, handle, times, qpos)
    assert series.values[0] == 1 and series.values[-1] == 11
    assert effort_from_trajectory(model, handle, times, qpos) == pytest.approx(4.0)


# Manipulability ---------------------------------------------------------------------


def jacobian(model, handle, q, arm):
    data = mujoco.MjData(model)
    data.qpos[:] = q
    mujoco.mj_forward(model, data)
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jacp, jacr, handle.arms[arm].tool_site)
    dofs = handle.arms[arm].dofs
    return jacp[:, dofs], jacr[:, dofs]


@pytest.mark.parametrize("arm", ["left", "right"])
def test_manipulability_at_home_matches_svd(scene, arm):
    model, handle = scene
    q = np.array(handle.home_qpos)
    jacp, jacr = jacobian(model, handle, q, arm)
    J6 = np.vstack([jacp, jacr])
    expected6 = np.prod(np.linalg.svd(J6, compute_uv=False))
    expected3 = np.prod(np.linalg.svd(jacp, compute_uv=False))
    assert expected6 > 0 and expected3 > 0
    assert robot_manipulability(model, handle, q, arm) == pytest.approx(expected6, rel=1e-10)
    assert robot_manipulability(model, handle, q, arm, rows="3xn") == pytest.approx(
        expected3, rel=1e-10
    )
    assert expected6 == pytest.approx(math.sqrt(np.linalg.det(J6 @ J6.T)), rel=1e-6)


def test_translational_jacobian_against_finite_differences(scene):
    """An independent check of the Jacobian the wrapper uses: the tool site moves
    by J·dq under small joint steps."""
    model, handle = scene
    q = np.array(handle.home_qpos)
    ids = handle.arms["left"]
    data = mujoco.MjData(model)

    def site(qq):
        data.qpos[:] = qq
        mujoco.mj_kinematics(model, data)
        return data.site_xpos[ids.tool_site].copy()

    h = 1e-6
    numeric = np.empty((3, 7))
    for j, addr in enumerate(ids.qpos):
        up, down = q.copy(), q.copy()
        up[addr] += h
        down[addr] -= h
        numeric[:, j] = (site(up) - site(down)) / (2 * h)
    expected = np.prod(np.linalg.svd(numeric, compute_uv=False))
    assert robot_manipulability(model, handle, q, "left", rows="3xn") == pytest.approx(
        expected, rel=1e-6
    )


def test_manipulability_sum_over_frames_and_arms(scene):
    model, handle = scene
    rng = np.random.default_rng(0)
    traj = np.stack([np.array(handle.home_qpos)] * 3)
    for arm in ("left", "right"):
        traj[1:, handle.arms[arm].qpos] += rng.uniform(-0.3, 0.3, (2, 7))
    singles = {
        arm: [robot_manipulability(model, handle, q, arm) for q in traj]
        for arm in ("left", "right")
    }
    assert robot_manipulability_sum(model, handle, traj) == pytest.approx(sum(singles["left"]))
    both = robot_manipulability_sum(model, handle, traj, arms=("left", "right"))
    assert both == pytest.approx(sum(singles["left"]) + sum(singles["right"]))


# Bad inputs -----------------------------------------------------------------------------


def test_bad_trajectories_are_rejected(scene):
    model, handle = scene
    q = np.stack([np.array(handle.home_qpos)] * 3)
    for fn in (hands_to_face_series, effort_series, hands_to_face_from_trajectory):
        with pytest.raises(InvalidValueError, match="times"):
            fn(model, handle, np.array([0.0, 0.5, 0.5]), q)  # not strictly increasing
        with pytest.raises(InvalidValueError, match="times"):
            fn(model, handle, np.array([0.0, 1.0]), q)  # one time per row
        with pytest.raises(InvalidValueError, match="qpos"):
            fn(model, handle, np.array([0.0, 0.5, 1.0]), q[:, :-1])
        with pytest.raises(InvalidValueError, match="qpos"):
            fn(model, handle, np.array([0.0, 0.5, 1.0]), q[0])
    bad = q.copy()
    bad[1, 20] = np.inf
    with pytest.raises(InvalidValueError, match="finite"):
        hands_to_face_series(model, handle, [0.0, 0.5, 1.0], bad)
    with pytest.raises(InvalidValueError, match="method"):
        effort_series(model, handle, [0.0, 0.5, 1.0], q, method="owas")
    with pytest.raises(InvalidValueError, match="duration"):
        effort_from_trajectory(model, handle, [0.0], q[:1])
    with pytest.raises(InvalidValueError, match="eps_d"):
        hands_to_face_from_trajectory(model, handle, [0.0, 0.5, 1.0], q, eps_d=-0.1)


def test_bad_manipulability_inputs_are_rejected(scene):
    model, handle = scene
    q = np.array(handle.home_qpos)
    with pytest.raises(UnknownNameError, match="middle"):
        robot_manipulability(model, handle, q, "middle")
    with pytest.raises(UnknownNameError, match="left, right"):
        robot_manipulability_sum(model, handle, q[None], arms=("left", "head"))
    with pytest.raises(InvalidValueError, match="rows"):
        robot_manipulability(model, handle, q, "left", rows="2xn")
    with pytest.raises(InvalidValueError, match="qpos"):
        robot_manipulability(model, handle, q[:-1], "left")
    with pytest.raises(InvalidValueError, match="qpos_traj"):
        robot_manipulability_sum(model, handle, q)
    with pytest.raises(InvalidValueError, match="arms"):
        robot_manipulability_sum(model, handle, q[None], arms=())
