"""Demonstration processing: target body, purification, changepoint, critical points."""

import math

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mink.lie import SE3
from scipy.spatial.transform import Rotation

from doffsim import geometry
from doffsim.context import RunContext
from doffsim.demo.types import Demonstration, Subject
from doffsim.errors import InvalidValueError
from doffsim.human.anthropometry import Anthropometry
from doffsim.human.names import BODIES, JOINTS
from doffsim.process.changepoint import (
    GEOMETRIC_MARGIN,
    OFF_BODY_MIN_DURATION,
    find_geometric_changepoint,
    find_state_changepoint,
)
from doffsim.process.critical_points import EPS_A, EPS_V, MIN_STEP, find_critical_points
from doffsim.process.processed import process_demonstration, process_segment, purify_motion
from doffsim.process.target_body import choose_target_body, compute_body_poses, excluded_bodies
from doffsim.scene.build import build_scene
from doffsim.scene.grasp import GraspEvent
from doffsim.segment import Segment
from doffsim.stance import Stance

SUBJECT = Subject("s00", Anthropometry.from_percentile(50, "female"))
STANCE = Stance(1.0, 0.0, math.pi)
DT = 1.0 / 30.0


@pytest.fixture(scope="module")
def scene():
    return build_scene(SUBJECT.anthropometry, STANCE)


@pytest.fixture(scope="module")
def context():
    return RunContext()


def _pose(rotvec=(0.0, 0.0, 0.0), translation=(0.0, 0.0, 0.0)):
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    T[:3, 3] = translation
    return T


def _random_poses(n, rng):
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = Rotation.random(n, random_state=rng).as_matrix()
    T[:, :3, 3] = rng.normal(size=(n, 3))
    return T


def _fk(scene, qpos, body):
    """World pose of one human body per frame, by MuJoCo directly (qpos in JOINTS order)."""
    model, handle = scene
    data = mujoco.MjData(model)
    data.qpos[:] = handle.home_qpos
    out = np.tile(np.eye(4), (len(qpos), 1, 1))
    b = handle.human.bodies[body]
    for i, q in enumerate(qpos):
        data.qpos[handle.human.qpos] = q
        mujoco.mj_kinematics(model, data)
        out[i, :3, :3] = data.xmat[b].reshape(3, 3)
        out[i, :3, 3] = data.xpos[b]
    return out


def _demo(qpos, part_poses, ppe_state=None, events=(), joint_names=JOINTS):
    n = len(qpos)
    return Demonstration(
        task="goggles",
        subject=SUBJECT,
        stance=STANCE,
        times=np.arange(n) * DT,
        joint_names=tuple(joint_names),
        human_qpos=np.asarray(qpos),
        part_names=("goggles",),
        part_poses=np.asarray(part_poses)[:, None],
        grasp_events=tuple(events),
        ppe_state=ppe_state or {},
    )


def _whole(demo, graspers=("human/right",)):
    n = demo.n_frames
    return Segment(0, n - 1, 0.0, float(demo.times[-1]), "goggles", graspers, ("frame_front",))


def _head_motion(n, moving=40):
    """Neck and trunk move during the first `moving` frames, then hold still."""
    q = np.zeros((n, len(JOINTS)))
    s = np.clip(np.arange(n) / (moving - 1), 0.0, 1.0)
    q[:, JOINTS.index("neck_flexion")] = 0.5 * s
    q[:, JOINTS.index("neck_twist")] = -0.3 * s
    q[:, JOINTS.index("lumbar_flexion")] = 0.2 * s
    return q


T_HEAD_GOGGLES = _pose((0.1, 0.0, 0.05), (0.1, 0.0, 0.12))


@pytest.fixture(scope="module")
def goggles_demo(scene):
    """Goggles ride on the moving head for 30 frames, then are carried to the torso and left there.

    Over the whole segment the torso is nearer; over the attached frames the head is.
    """
    n, attached = 150, 30
    q = _head_motion(n)
    head = _fk(scene, q, "head")
    torso = _fk(scene, q, "torso")
    part = head @ T_HEAD_GOGGLES
    target = torso[-1] @ _pose(translation=(0.02, 0.0, 0.0))
    for i in range(attached, n):
        s = min((i - attached + 1) / 10, 1.0)
        part[i] = part[attached - 1].copy()
        part[i, :3, 3] = (1 - s) * part[attached - 1, :3, 3] + s * target[:3, 3]
    on_body = np.arange(n) < attached
    return _demo(q, part, {"on_body": on_body}), head


# SE(3) algebra and purification.


def test_invert_transforms_matches_mink_and_numpy():
    T = _random_poses(7, np.random.default_rng(0))
    inv = geometry.inverse(T)
    np.testing.assert_allclose(inv, np.linalg.inv(T), atol=1e-12)
    for a, b in zip(inv, T, strict=True):
        np.testing.assert_allclose(a, SE3.from_matrix(b).inverse().as_matrix(), atol=1e-12)
    np.testing.assert_allclose(geometry.inverse(T[0]), np.linalg.inv(T[0]), atol=1e-12)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 12))
def test_purified_motions_keep_the_relative_motion(seed, n):
    rng = np.random.default_rng(seed)
    body, part = _random_poses(n, rng), _random_poses(n, rng)
    out = purify_motion(body, part)
    # 5.7: the relative motion.
    np.testing.assert_allclose(body @ out.T_body_part, part, atol=1e-9)
    # 5.8: with the body held at T_b,0, the transfer motion reproduces the relative motion.
    np.testing.assert_allclose(
        geometry.inverse(body[0]) @ out.T_transfer, out.T_body_part, atol=1e-9
    )
    replay = purify_motion(np.repeat(body[:1], n, axis=0), out.T_transfer)
    np.testing.assert_allclose(replay.T_body_part, out.T_body_part, atol=1e-9)
    # 5.9: the support motion keeps the PPE at T_ppe,0 ...
    np.testing.assert_allclose(
        out.T_support @ out.T_body_part, np.repeat(part[:1], n, 0), atol=1e-9
    )
    # ... and moving the body along it with the PPE still reproduces the relative motion.
    replay = purify_motion(out.T_support, np.repeat(part[:1], n, axis=0))
    np.testing.assert_allclose(replay.T_body_part, out.T_body_part, atol=1e-9)
    # Both start where the demonstration starts.
    np.testing.assert_allclose(out.T_transfer[0], part[0], atol=1e-9)
    np.testing.assert_allclose(out.T_support[0], body[0], atol=1e-9)


def test_a_still_body_makes_transfer_the_world_motion_and_a_still_part_support_the_body():
    rng = np.random.default_rng(3)
    moving = _random_poses(9, rng)
    still = np.repeat(_random_poses(1, rng), 9, axis=0)
    np.testing.assert_allclose(purify_motion(still, moving).T_transfer, moving, atol=1e-9)
    np.testing.assert_allclose(purify_motion(moving, still).T_support, moving, atol=1e-9)


def test_purify_rejects_bad_shapes():
    with pytest.raises(InvalidValueError, match="T_world_part"):
        purify_motion(np.tile(np.eye(4), (3, 1, 1)), np.tile(np.eye(4), (4, 1, 1)))
    with pytest.raises(InvalidValueError, match="T_world_body"):
        purify_motion(np.eye(4), np.eye(4))


# Forward kinematics.


def test_body_poses_follow_the_demonstrated_joints_by_name(scene):
    model, handle = scene
    rng = np.random.default_rng(1)
    q_full = np.zeros((5, len(JOINTS)))
    subset = ("right_elbow_flexion", "neck_flexion", "lumbar_twist", "root_x")
    columns = [JOINTS.index(j) for j in subset]
    q_full[:, columns] = rng.uniform(-0.4, 0.4, size=(5, len(subset)))
    poses = compute_body_poses(model, handle, subset, q_full[:, columns])
    assert poses.names == tuple(handle.human.bodies) and poses.poses.shape == (5, 15, 4, 4)
    for body in ("head", "right_hand", "left_foot"):
        k = poses.names.index(body)
        np.testing.assert_allclose(poses.poses[:, k], _fk(scene, q_full, body), atol=1e-12)
    with pytest.raises(InvalidValueError, match="human_qpos"):
        compute_body_poses(model, handle, subset, q_full)


# Target body part.


def test_goggles_riding_the_head_target_the_head(scene, goggles_demo, context):
    demo, head = goggles_demo
    model, handle = scene
    out = process_segment(demo, _whole(demo), context)
    assert out.body == "head"
    assert out.changepoint == 30 and out.changepoint_source == "state"
    # Over the whole segment the torso would have won: the body is chosen over the attached frames.
    names = tuple(handle.human.bodies)
    part_t = demo.part_poses[:, 0, :3, 3]
    bodies_t = compute_body_poses(model, handle, demo.joint_names, demo.human_qpos).poses
    whole, _ = choose_target_body(part_t, names, bodies_t[:, :, :3, 3], ("human/right",))
    assert whole == "torso"
    np.testing.assert_allclose(out.T_world_body, head, atol=1e-12)
    np.testing.assert_allclose(out.T_world_part, demo.part_poses[:, 0], atol=0)
    # While attached the goggles do not move relative to the head.
    np.testing.assert_allclose(
        out.T_body_part[:30], np.repeat(T_HEAD_GOGGLES[None], 30, 0), atol=1e-9
    )
    np.testing.assert_allclose(out.goal_T_body_part, out.T_body_part[-1], atol=0)
    assert not np.allclose(out.goal_T_body_part, T_HEAD_GOGGLES, atol=1e-3)
    # Purification on the real segment.
    np.testing.assert_allclose(
        geometry.inverse(head[0]) @ out.T_transfer, out.T_body_part, atol=1e-9
    )
    np.testing.assert_allclose(
        out.T_support @ out.T_body_part, np.repeat(out.T_world_part[:1], 150, 0), atol=1e-9
    )
    # While the goggles ride rigidly on the head, the purified motions stand still.
    np.testing.assert_allclose(out.T_support[:30], np.repeat(head[:1], 30, 0), atol=1e-9)
    np.testing.assert_allclose(
        out.T_transfer[:30], np.repeat(out.T_world_part[:1], 30, 0), atol=1e-9
    )
    assert set(out.body_distances) == set(BODIES) - {"right_hand", "right_forearm",
                                                     "right_upper_arm"}
    assert out.body_distances["head"] == min(out.body_distances.values())
    np.testing.assert_allclose(out.times, demo.times)


def test_a_part_carried_by_the_left_hand_never_targets_the_left_hand_or_forearm(scene, context):
    n = 40
    q = np.zeros((n, len(JOINTS)))
    s = np.linspace(0.0, 1.0, n)
    q[:, JOINTS.index("left_shoulder_flexion")] = 1.3 * s
    q[:, JOINTS.index("left_elbow_flexion")] = 1.0 * s
    q[:, JOINTS.index("left_shoulder_abduction")] = 0.3 * s
    part = _fk(scene, q, "left_hand") @ _pose(translation=(0.0, 0.0, -0.06))
    demo = _demo(q, part)
    human = process_segment(demo, _whole(demo, ("human/left",)), context)
    assert human.body not in {"left_hand", "left_forearm"}
    assert {"left_hand", "left_forearm"}.isdisjoint(human.body_distances)
    # A robot grasper excludes nothing: the hand carrying the part is then nearest.
    robot = process_segment(demo, _whole(demo, ("robot/left",)), context)
    assert robot.body == "left_hand"
    both = process_segment(demo, _whole(demo, ("human/left", "human/right")), context)
    assert {"left_hand", "left_forearm", "right_hand", "right_forearm"}.isdisjoint(
        both.body_distances
    )


def test_excluded_bodies_and_ties():
    assert excluded_bodies(("human/left", "robot/right")) == {
        "left_hand", "left_forearm", "left_upper_arm"}
    assert excluded_bodies(("robot/left",)) == frozenset()
    part = np.zeros((3, 3))
    bodies = np.ones((3, 2, 3))
    assert choose_target_body(part, ("torso", "head"), bodies)[0] == "torso"  # tie: first
    with pytest.raises(InvalidValueError, match="no candidate"):
        choose_target_body(part, ("left_hand",), bodies[:, :1], ("human/left",))


def test_q_neutral_is_the_configuration_at_the_segment_start(goggles_demo, context):
    demo, _ = goggles_demo
    subset = ("neck_twist", "neck_flexion")  # lumbar_flexion missing: 0
    q = demo.human_qpos[:, [JOINTS.index(j) for j in subset]]
    small = _demo(q, demo.part_poses[:, 0], joint_names=subset)
    seg = Segment(12, 60, small.times[12], small.times[60], "goggles", ("human/right",), ())
    out = process_segment(small, seg, context)
    expected = np.zeros(len(JOINTS))
    expected[JOINTS.index("neck_twist")] = q[12, 0]
    expected[JOINTS.index("neck_flexion")] = q[12, 1]
    assert out.joint_names == JOINTS
    np.testing.assert_allclose(out.q_neutral, expected)
    assert len(out.times) == 49 and out.T_transfer.shape == (49, 4, 4)


# Changepoint.


def _times(n):
    return np.arange(n) * DT


def test_changepoint_from_on_body():
    state = {"on_body": np.arange(100) < 37}
    t = _times(100)
    assert find_state_changepoint(state, t, slice(0, 100)) == 37
    assert find_state_changepoint(state, t, slice(10, 80)) == 27
    assert find_state_changepoint(state, t, slice(0, 30)) is None
    assert find_state_changepoint(state, t, slice(50, 80)) == 0  # already off when it starts


def test_contact_flicker_is_not_the_changepoint():
    on = np.arange(100) < 60
    on[[20, 41, 42]] = False  # one and two frames (33 ms, 67 ms) of lost contact
    t = _times(100)
    assert pytest.approx(0.1) == OFF_BODY_MIN_DURATION
    assert find_state_changepoint({"on_body": on}, t, slice(0, 100)) == 60
    assert find_state_changepoint({"on_body": on}, t, slice(0, 100), min_off_duration=0.0) == 20
    on[44:47] = False  # three frames: 0.1 s
    assert find_state_changepoint({"on_body": on}, t, slice(0, 100)) == 44
    # Off at the very end of the segment counts, however short.
    assert find_state_changepoint({"on_body": np.arange(100) < 99}, t, slice(0, 100)) == 99


def test_changepoint_is_the_earliest_change():
    n = 100
    t = _times(n)
    strap = np.where(np.arange(n) < 20, 0.12, 0.04)
    state = {"on_body": np.arange(n) < 37, "strap_extension": strap}
    assert find_state_changepoint(state, t, slice(0, n)) == 20
    state["tie_released:neck_loop"] = np.arange(n) >= 15
    assert find_state_changepoint(state, t, slice(0, n)) == 15


def test_only_ties_to_the_person_are_changepoints():
    # A coverall's sleeve seam giving (frame 30) while it is still worn
    # (until 70) is not its removal when the person's ties are named.
    n = 100
    t = _times(n)
    state = {"on_body": np.arange(n) < 70, "tie_released:sleeve_left": np.arange(n) >= 30}
    assert find_state_changepoint(state, t, slice(0, n)) == 30
    assert find_state_changepoint(state, t, slice(0, n), person_ties=()) == 70
    assert find_state_changepoint(state, t, slice(0, n), person_ties={"sleeve_left"}) == 30
    with pytest.raises(InvalidValueError, match="collection of tie names"):
        find_state_changepoint(state, t, slice(0, n), person_ties="sleeve_left")


def test_strap_collapse_criteria():
    n = 60
    i = np.arange(n)
    t = _times(n)
    # A 50 % drop from the start value, far from the minimum.
    drop = np.where(i < 25, 0.30, 0.14)
    assert find_state_changepoint({"strap_extension": drop}, t, slice(0, n)) == 25
    # Within 5 mm of the demonstration's minimum, though less than a 50 % drop.
    near = np.concatenate([np.full(40, 0.06), np.linspace(0.06, 0.04, 20)])
    expected = int(np.flatnonzero(near <= 0.04 + 0.005)[0])
    assert 40 < expected < 59
    assert find_state_changepoint({"strap_extension": near}, t, slice(0, n)) == expected
    # Stretched and let back to its worn length (its minimum): no collapse.
    stretch = 0.12 + 0.05 * np.sin(np.pi * i / (n - 1))
    assert find_state_changepoint({"strap_extension": stretch}, t, slice(0, n)) is None


def test_a_tie_released_before_the_segment_is_not_its_change():
    i = np.arange(100)
    state = {"tie_released:neck_loop": i >= 10, "tie_released:waist": i >= 70}
    t = _times(100)
    assert find_state_changepoint(state, t, slice(0, 50)) == 10
    assert find_state_changepoint(state, t, slice(40, 100)) == 30  # the waist tie


def test_unknown_channels_are_ignored_and_bad_ones_rejected():
    t = _times(10)
    assert find_state_changepoint({"penetration": np.ones(10)}, t, slice(0, 10)) is None
    with pytest.raises(InvalidValueError, match="on_body"):
        find_state_changepoint({"on_body": np.ones(9, bool)}, t, slice(0, 10))


def test_geometric_changepoint():
    d = np.array([0.2, 0.21, 0.19, 0.24, 0.26, 0.3])
    assert find_geometric_changepoint(d) == 4
    assert find_geometric_changepoint(d, margin=0.2) is None
    with pytest.raises(InvalidValueError, match="margin"):
        find_geometric_changepoint(d, margin=0.0)


def test_without_state_channels_the_changepoint_is_geometric(scene, context):
    """The goggles ride the head for 30 frames, then leave radially at 12 mm per frame."""
    n = 60
    q = _head_motion(n, moving=30)
    head = _fk(scene, q, "head")
    part = head @ T_HEAD_GOGGLES
    away = part[29, :3, 3] - head[29, :3, 3]
    away /= np.linalg.norm(away)
    for i in range(30, n):
        part[i] = part[29]
        part[i, :3, 3] = part[29, :3, 3] + 0.012 * (i - 29) * away
    demo = _demo(q, part)
    assert pytest.approx(0.05) == GEOMETRIC_MARGIN
    out = process_segment(demo, _whole(demo), context)
    assert out.body == "head"
    assert out.changepoint == 34 and out.changepoint_source == "geometric"  # 5 × 12 mm > 5 cm
    assert out.removal == range(0, 35) and out.placement == range(34, 60)
    # No change at all: the last index.
    still = _demo(q, head @ T_HEAD_GOGGLES)
    out = process_segment(still, _whole(still), context)
    assert out.changepoint == n - 1 and out.changepoint_source == "none"
    assert out.placement == range(n - 1, n)


# Critical points.


def _timed(points, dt=0.1):
    points = np.asarray(points, dtype=float)
    return points, np.arange(len(points)) * dt


def test_defaults():
    assert pytest.approx(math.radians(30)) == EPS_A
    assert pytest.approx(0.05) == EPS_V
    assert pytest.approx(1e-3) == MIN_STEP


def test_an_l_shaped_path_has_its_corner():
    leg = np.arange(10) * 0.01
    points = np.concatenate(
        [np.c_[leg, 0 * leg, 0 * leg], np.c_[np.full(10, 0.09), 0.01 * np.arange(1, 11), 0 * leg]]
    )
    np.testing.assert_array_equal(find_critical_points(*_timed(points)), [0, 9, 19])
    # The corner is a direction change even when speed changes are not looked at.
    np.testing.assert_array_equal(find_critical_points(*_timed(points), eps_v=10.0), [0, 9, 19])


def test_a_straight_path_at_constant_speed_has_only_its_endpoints():
    points = np.outer(np.arange(30), [0.003, -0.002, 0.001])
    np.testing.assert_array_equal(find_critical_points(points, np.arange(30) * DT), [0, 29])


def test_stopping_and_restarting_are_critical():
    x = np.concatenate([np.arange(11) * 0.01, np.full(9, 0.10), 0.10 + np.arange(1, 11) * 0.01])
    points = np.c_[x, np.zeros_like(x), np.zeros_like(x)]
    np.testing.assert_array_equal(find_critical_points(*_timed(points)), [0, 10, 19, 29])
    # A speed change without a turn (0.1 m/s to 0.2 m/s) is critical too.
    x = np.concatenate([np.arange(11) * 0.01, 0.10 + np.arange(1, 11) * 0.02])
    points = np.c_[x, np.zeros_like(x), np.zeros_like(x)]
    np.testing.assert_array_equal(find_critical_points(*_timed(points)), [0, 10, 20])
    np.testing.assert_array_equal(find_critical_points(*_timed(points), eps_v=0.2), [0, 20])


def test_a_turn_fires_only_above_eps_a():
    turn = math.radians(20)  # speed change 2·0.1·sin(10°) = 0.035 m/s < eps_v
    first = np.outer(np.arange(10), [0.01, 0, 0])
    second = first[-1] + np.outer(
        np.arange(1, 11), [0.01 * math.cos(turn), 0.01 * math.sin(turn), 0]
    )
    points = np.concatenate([first, second])
    np.testing.assert_array_equal(find_critical_points(*_timed(points)), [0, 19])
    np.testing.assert_array_equal(
        find_critical_points(*_timed(points), eps_a=math.radians(10)), [0, 9, 19]
    )


def test_noise_below_the_thresholds_fires_nothing():
    rng = np.random.default_rng(5)
    rest = 0.5 + rng.normal(scale=2e-4, size=(60, 3))  # 0.2 mm jitter at rest
    np.testing.assert_array_equal(find_critical_points(rest, np.arange(60) * DT), [0, 59])
    moving = np.outer(np.arange(60), [0.0033, 0, 0]) + rng.normal(scale=1e-4, size=(60, 3))
    np.testing.assert_array_equal(find_critical_points(moving, np.arange(60) * DT), [0, 59])


def test_a_run_of_critical_frames_is_one_critical_point():
    """A hard acceleration: the speed change exceeds eps_v on several successive frames."""
    speed = np.concatenate([np.full(10, 0.1), [0.3, 0.6, 1.0, 1.2], np.full(10, 1.2)])
    x = np.concatenate([[0.0], np.cumsum(speed * DT)])
    points = np.c_[x, np.zeros_like(x), np.zeros_like(x)]
    t = np.arange(len(x)) * DT
    # Per frame, the steps 9→10 … 13→14 each change the velocity by >= 0.2 m/s.
    np.testing.assert_array_equal(
        find_critical_points(points, t, merge_runs=False), [0, 10, 11, 12, 13, 24]
    )
    # Merged: the frame of the largest change (0.4 m/s, 11 → 12 … 12 → 13: index 12).
    np.testing.assert_array_equal(find_critical_points(points, t), [0, 12, 24])


def test_critical_points_edge_cases_and_errors():
    np.testing.assert_array_equal(find_critical_points(np.zeros((1, 3)), [0.0]), [0])
    np.testing.assert_array_equal(find_critical_points(np.zeros((2, 3)), [0.0, 0.1]), [0, 1])
    with pytest.raises(InvalidValueError, match="strictly increasing"):
        find_critical_points(np.zeros((3, 3)), [0.0, 0.1, 0.1])
    with pytest.raises(InvalidValueError, match="eps_a"):
        find_critical_points(np.zeros((3, 3)), [0.0, 0.1, 0.2], eps_a=-1)


def test_critical_points_of_each_phase(scene, context):
    """An L-shaped removal (corner at 15) then a straight placement after the changepoint 30."""
    n = 60
    q = np.zeros((n, len(JOINTS)))  # the body holds still
    head = _fk(scene, q, "head")
    start = (head[0] @ T_HEAD_GOGGLES)[:3, 3]
    path = np.empty((n, 3))
    for i in range(n):
        if i <= 15:
            path[i] = start + np.array([0.004 * i, 0, 0])
        elif i <= 30:
            path[i] = start + np.array([0.06, 0, 0.004 * (i - 15)])
        else:
            path[i] = start + np.array([0.06 + 0.004 * (i - 30), 0, 0.06])
    part = np.repeat((head[0] @ T_HEAD_GOGGLES)[None], n, axis=0)
    part[:, :3, 3] = path
    demo = _demo(q, part, {"on_body": np.arange(n) < 30})
    out = process_segment(demo, _whole(demo), context)
    assert out.changepoint == 30
    np.testing.assert_array_equal(out.critical_points.removal, [0, 15, 30])
    np.testing.assert_array_equal(out.critical_points.placement, [30, 59])
    np.testing.assert_array_equal(out.critical_points.all(), [0, 15, 30, 59])
    # A still body: the transfer motion is the world motion.
    np.testing.assert_allclose(out.T_transfer, out.T_world_part, atol=1e-9)


# Whole demonstrations.


def test_process_demonstration_segments_and_processes_each_phase(goggles_demo, context):
    demo, _ = goggles_demo
    events = (
        GraspEvent(demo.times[5], "human/right", "frame_front", "goggles", "grasp"),
        GraspEvent(demo.times[50], "human/right", "frame_front", "goggles", "release"),
        GraspEvent(demo.times[60], "human/left", "frame_front", "goggles", "grasp"),
        GraspEvent(demo.times[100], "human/left", "frame_front", "goggles", "release"),
    )
    demo = Demonstration(**{**vars(demo), "grasp_events": events})
    processed = process_demonstration(demo, context=context)
    assert [(p.segment.start_index, p.segment.end_index) for p in processed] == [(5, 50), (60, 100)]
    first, second = processed
    assert first.body == "head" and first.changepoint == 25  # frame 30 of the demonstration
    assert second.changepoint == 0  # already off the body
    alone = process_segment(demo, second.segment, context)
    np.testing.assert_allclose(alone.T_transfer, second.T_transfer, atol=1e-12)
    assert alone.body == second.body
    assert process_demonstration(demo, segments=(), context=context) == ()


def test_a_fresh_context_processes_as_a_shared_one(context, goggles_demo):
    demo, _ = goggles_demo
    seg = Segment(0, 40, 0.0, demo.times[40], "goggles", ("human/right",), ())
    fresh = process_segment(demo, seg)
    shared = process_segment(demo, seg, context)
    assert fresh.body == shared.body == "head"
    np.testing.assert_array_equal(fresh.T_world_body, shared.T_world_body)
    with pytest.raises(InvalidValueError, match="RunContext"):
        process_segment(demo, seg, "a scene")


def test_the_segment_carries_what_the_pipelines_read(context, goggles_demo):
    demo, head = goggles_demo
    out = process_segment(demo, _whole(demo), context)
    assert out.task == "goggles" and out.subject is demo.subject and out.demo_stance == STANCE
    assert out.frame_period == pytest.approx(DT, abs=1e-12)
    np.testing.assert_array_equal(out.q_rest, demo.full_qpos()[0])
    np.testing.assert_allclose(out.T_world_body_rest, head[0], atol=1e-12)
    assert out.opened_ties == ()
    # The robot holds the goggles' frame by its front (Table 7.1): the part
    # the demonstration records, its motion relative to the head.
    hold = out.hold
    assert hold.arms == ("right",) and dict(hold.sites) == {"right": "frame_front"}
    assert hold.part == "goggles" and hold.tools["right"] == "suction"
    np.testing.assert_array_equal(hold.T_world_part, demo.part_poses[:, 0])
    np.testing.assert_allclose(hold.T_body_part, out.T_body_part, atol=1e-12)
    np.testing.assert_array_equal(hold.T_world_part_start, demo.part_poses[0, 0])
    assert not hold.T_world_part.flags.writeable
    model, handle = context.scene(SUBJECT.anthropometry, STANCE, ppe="goggles")
    site = handle.ppe_item.grasp_sites["frame_front"]
    data = mujoco.MjData(model)
    handle.reset(model, data)
    site_pose = geometry.from_pos_mat(data.site_xpos[site], data.site_xmat[site])
    np.testing.assert_allclose(hold.T_world_part_home @ hold.T_part_site["right"], site_pose,
                               atol=1e-9)
    # A demonstration that does not record the part the robot holds has no hold.
    strap = Demonstration(**{**vars(demo), "part_names": ("strap",)})
    assert process_segment(strap, Segment(0, 40, 0.0, demo.times[40], "strap",
                                          ("human/right",), ()), context).hold is None


def test_bad_segments_are_rejected(context, goggles_demo):
    demo, _ = goggles_demo
    with pytest.raises(InvalidValueError, match="within"):
        process_segment(demo, Segment(0, 400, 0.0, 1.0, "goggles", (), ()), context)
    with pytest.raises(KeyError, match="PPE part"):
        process_segment(demo, Segment(0, 4, 0.0, demo.times[4], "visor", (), ()), context)
