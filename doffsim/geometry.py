"""Batched SE(3) helpers on homogeneous transforms (..., 4, 4), vectorised in numpy.

``mink.lie.SE3`` is the reference for single transforms (the tests check
these against it); the planner needs the same operations on thousands of
poses at once.
"""

from __future__ import annotations

import mujoco
import numpy as np


def inverse(T: np.ndarray) -> np.ndarray:
    """T⁻¹ = [Rᵀ, −Rᵀ t] for transforms (..., 4, 4)."""
    T = np.asarray(T, dtype=np.float64)
    R = T[..., :3, :3]
    t = T[..., :3, 3]
    out = np.zeros_like(T)
    Rt = np.swapaxes(R, -1, -2)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, t)
    out[..., 3, 3] = 1.0
    return out


def from_pos_quat(pos: np.ndarray, quat: np.ndarray) -> np.ndarray:
    """Transforms (..., 4, 4) from positions (..., 3) and MuJoCo quaternions wxyz (..., 4)."""
    q = quat / np.linalg.norm(quat, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    R = np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)
    T = np.zeros((*pos.shape[:-1], 4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = pos
    T[..., 3, 3] = 1.0
    return T


def quat_to_matrix(quat: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of one MuJoCo quaternion wxyz, as MuJoCo computes it.

    ``mju_quat2Mat``: the model's rotations to the last bit of MuJoCo's own
    kinematics (:func:`from_pos_quat` is the batched, numpy version).
    """
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(quat, dtype=np.float64))
    return R.reshape(3, 3)


def from_pos_mat(pos: np.ndarray, mat: np.ndarray) -> np.ndarray:
    """Homogeneous transform (4, 4) from a position (3,) and a rotation matrix (9,) or (3, 3).

    MuJoCo's ``xpos``/``xmat`` (and ``site_xpos``/``site_xmat``) rows, for one frame.
    """
    T = np.eye(4)
    T[:3, :3] = np.asarray(mat).reshape(3, 3)
    T[:3, 3] = pos
    return T


def rotation_log(R: np.ndarray) -> np.ndarray:
    """Rotation vectors (..., 3) [rad] of rotation matrices (..., 3, 3)."""
    trace = np.einsum("...ii->...", R)
    cos = np.clip(0.5 * (trace - 1.0), -1.0, 1.0)
    angle = np.arccos(cos)
    vee = np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0],
                    R[..., 1, 0] - R[..., 0, 1]], -1)
    sin = np.sin(angle)
    small = sin < 1e-6
    scale = np.where(small, 0.5 + angle**2 / 12.0, angle / (2.0 * np.where(small, 1.0, sin)))
    omega = scale[..., None] * vee
    # Near pi, vee vanishes: take the axis from the symmetric part instead.
    near_pi = (angle > np.pi - 1e-3)
    if np.any(near_pi):
        # (R + Rᵀ)/2 − cos θ I = (1 − cos θ) u uᵀ: the largest row is along u.
        Rp = R[near_pi]
        M = 0.5 * (Rp + np.swapaxes(Rp, -1, -2)) - cos[near_pi][:, None, None] * np.eye(3)
        k = np.argmax(np.einsum("...ii->...i", M), axis=-1)
        rows = M[np.arange(len(k)), k]
        axis = rows / np.linalg.norm(rows, axis=-1, keepdims=True)
        sign = np.where(np.einsum("...i,...i->...", axis, vee[near_pi]) < 0, -1.0, 1.0)
        omega[near_pi] = axis * (angle[near_pi] * sign)[..., None]
    return omega


def se3_log(T: np.ndarray) -> np.ndarray:
    """Twists (..., 6) = [v, ω] of transforms (..., 4, 4): translation part V(ω)⁻¹ t, rotation ω."""
    omega = rotation_log(T[..., :3, :3])
    t = T[..., :3, 3]
    theta = np.linalg.norm(omega, axis=-1)
    small = theta < 1e-6
    th = np.where(small, 1.0, theta)
    half = 0.5 * th
    # V⁻¹ = I − ½ [ω]× + (1/θ²)(1 − (θ/2) cot(θ/2)) [ω]×²
    coef = np.where(small, 1.0 / 12.0, (1.0 - half / np.tan(half)) / th**2)
    cross1 = np.cross(omega, t)
    cross2 = np.cross(omega, cross1)
    v = t - 0.5 * cross1 + coef[..., None] * cross2
    return np.concatenate([v, omega], axis=-1)


def pose_error(T_a: np.ndarray, T_b: np.ndarray, rotation_weight: float = 1.0) -> np.ndarray:
    """‖log(T_a⁻¹ T_b)‖ per pose (...,), rotation weighted [m per rad]."""
    xi = se3_log(inverse(T_a) @ T_b)
    return np.sqrt(np.sum(xi[..., :3] ** 2, -1) + rotation_weight**2 * np.sum(xi[..., 3:] ** 2, -1))


def rotation_exp(omega: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of rotation vectors (..., 3) [rad] (Rodrigues)."""
    omega = np.asarray(omega, dtype=float)
    theta = np.linalg.norm(omega, axis=-1)
    small = theta < 1e-8
    th = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta**2 / 6.0, np.sin(th) / th)
    b = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(th)) / th**2)
    K = np.zeros((*omega.shape[:-1], 3, 3))
    K[..., 0, 1], K[..., 0, 2] = -omega[..., 2], omega[..., 1]
    K[..., 1, 0], K[..., 1, 2] = omega[..., 2], -omega[..., 0]
    K[..., 2, 0], K[..., 2, 1] = -omega[..., 1], omega[..., 0]
    return np.eye(3) + a[..., None, None] * K + b[..., None, None] * (K @ K)


def interpolate_transforms(T: np.ndarray, index: np.ndarray) -> np.ndarray:
    """Poses at fractional frame indices of a pose sequence, (m, 4, 4).

    Between frames ``i`` and ``i + 1`` the position moves linearly and the
    rotation along the geodesic: ``R_i exp(f log(R_iᵀ R_{i+1}))``.

    Args:
        T: Poses (n, 4, 4).
        index: Fractional indices (m,) in ``[0, n − 1]``.
    """
    T = np.asarray(T, dtype=float)
    index = np.clip(np.asarray(index, dtype=float), 0.0, T.shape[0] - 1)
    i = np.minimum(np.floor(index).astype(int), T.shape[0] - 2) if T.shape[0] > 1 else (
        np.zeros(index.shape, int))
    f = index - i
    if T.shape[0] == 1:
        return np.repeat(T, index.size, axis=0)
    A, B = T[i], T[i + 1]
    R_rel = np.swapaxes(A[:, :3, :3], -1, -2) @ B[:, :3, :3]
    out = np.zeros((index.size, 4, 4))
    out[:, :3, :3] = A[:, :3, :3] @ rotation_exp(f[:, None] * rotation_log(R_rel))
    out[:, :3, 3] = (1.0 - f)[:, None] * A[:, :3, 3] + f[:, None] * B[:, :3, 3]
    out[:, 3, 3] = 1.0
    return out
