"""Batched SE(3) helpers agree with mink.lie (the reference) and with their own inverses."""

import mink
import mujoco
import numpy as np
import pytest

from doffsim import geometry


def _random_transforms(rng, n):
    quat = rng.normal(size=(n, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    pos = rng.normal(size=(n, 3))
    return np.array([mink.SE3.from_rotation_and_translation(mink.SO3(q), p).as_matrix()
                     for q, p in zip(quat, pos, strict=True)])


@pytest.fixture
def transforms():
    return _random_transforms(np.random.default_rng(3), 50)


def test_inverse_matches_mink(transforms):
    for T, Ti in zip(transforms, geometry.inverse(transforms), strict=True):
        np.testing.assert_allclose(Ti, mink.SE3.from_matrix(T).inverse().as_matrix(), atol=1e-12)


def test_from_pos_quat_matches_mink():
    rng = np.random.default_rng(0)
    quat = rng.normal(size=(20, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    pos = rng.normal(size=(20, 3))
    T = geometry.from_pos_quat(pos, quat)
    for k in range(20):
        ref = mink.SE3.from_rotation_and_translation(mink.SO3(quat[k]), pos[k]).as_matrix()
        np.testing.assert_allclose(T[k], ref, atol=1e-12)


def test_se3_log_matches_mink(transforms):
    xi = geometry.se3_log(transforms)
    for T, x in zip(transforms, xi, strict=True):
        np.testing.assert_allclose(x, mink.SE3.from_matrix(T).log(), atol=1e-8)


def test_rotation_log_near_pi_and_identity():
    axis = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])
    for angle in (0.0, 1e-9, 1e-4, 1.0, np.pi - 1e-5, np.pi):
        R = geometry.rotation_exp(angle * axis)
        omega = geometry.rotation_log(R[None])[0]
        np.testing.assert_allclose(geometry.rotation_exp(omega), R, atol=1e-7)
        assert abs(np.linalg.norm(omega) - angle) < 1e-6


def test_rotation_exp_matches_mink():
    rng = np.random.default_rng(1)
    omega = rng.normal(size=(30, 3))
    R = geometry.rotation_exp(omega)
    for w, Rk in zip(omega, R, strict=True):
        np.testing.assert_allclose(Rk, mink.SO3.exp(w).as_matrix(), atol=1e-12)


def test_pose_error_is_zero_on_equal_poses_and_metric(transforms):
    np.testing.assert_allclose(geometry.pose_error(transforms, transforms), 0.0, atol=1e-9)
    shifted = transforms.copy()
    shifted[:, :3, 3] += transforms[:, :3, :3] @ np.array([0.03, 0.0, 0.04])
    np.testing.assert_allclose(geometry.pose_error(transforms, shifted), 0.05, atol=1e-9)


def test_interpolate_transforms_hits_frames_and_midpoints(transforms):
    T = transforms[:5]
    np.testing.assert_allclose(geometry.interpolate_transforms(T, np.arange(5.0)), T, atol=1e-9)
    mid = geometry.interpolate_transforms(T, np.array([0.5]))[0]
    # The midpoint halves the relative rotation and the translation.
    rel = np.linalg.inv(T[0][:3, :3]) @ mid[:3, :3]
    full = geometry.rotation_log((T[0][:3, :3].T @ T[1][:3, :3])[None])[0]
    np.testing.assert_allclose(geometry.rotation_log(rel[None])[0], full / 2, atol=1e-9)
    np.testing.assert_allclose(mid[:3, 3], (T[0][:3, 3] + T[1][:3, 3]) / 2, atol=1e-12)


def test_from_pos_mat_matches_from_pos_quat():
    quat = np.array([0.9, 0.1, -0.3, 0.3])
    quat /= np.linalg.norm(quat)
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, quat)
    pos = np.array([0.1, -0.2, 0.3])
    np.testing.assert_allclose(geometry.from_pos_mat(pos, R),
                               geometry.from_pos_quat(pos, quat), atol=1e-12)
