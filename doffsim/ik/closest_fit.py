"""Closest-fit arm trajectories: damped least-squares IK along a path, batched over stances.

Where no stance lets the robot follow a transfer motion exactly, the
thesis takes the closest fits (eq. 5.10): :func:`closest_fit` tracks the
path as well as the arm can, on the vectorised kinematics of
:mod:`doffsim.ik.reachability`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.spatial.transform import Rotation

from doffsim.ik.arm import POSITION_TOLERANCE, ROTATION_TOLERANCE
from doffsim.ik.reachability import ArmKinematics

#: Closest fit: damping λ [m] and iterations per waypoint of the DLS IK, and
#: the largest joint step of one iteration [rad].
DLS_DAMPING = 0.05
DLS_ITERATIONS = 30
DLS_MAX_STEP = 0.2


class ArmTrajectory(NamedTuple):
    """One arm's joint trajectory at one stance.

    Attributes:
        q: Joint angles per waypoint, (n, 7) [rad].
        position_error: Tool-to-target distance per waypoint, (n,) [m].
        rotation_error: Tool-to-target angle per waypoint, (n,) [rad].
    """

    q: np.ndarray
    position_error: np.ndarray
    rotation_error: np.ndarray


def _rotation_errors(R_target: np.ndarray, R: np.ndarray) -> np.ndarray:
    """World-frame rotation vectors (c, 3) taking R (c, 3, 3) to R_target."""
    return Rotation.from_matrix(R_target @ R.transpose(0, 2, 1)).as_rotvec()


def _dls_step(J: np.ndarray, e: np.ndarray, damping_matrix: np.ndarray) -> np.ndarray:
    """``Jᵀ(JJᵀ + λ²I)⁻¹ e`` for stacks J (c, 6, 7), e (c, 6)."""
    y = np.linalg.solve(J @ J.transpose(0, 2, 1) + damping_matrix, e[..., None])[..., 0]
    return np.einsum("cji,cj->ci", J, y)


def closest_fit(
    kinematics: ArmKinematics,
    T_world_tool: np.ndarray,
    q_start: np.ndarray,
    iterations: int = DLS_ITERATIONS,
    damping: float = DLS_DAMPING,
) -> ArmTrajectory:
    """Closest-fit joint trajectories by damped least-squares IK, batched over stances.

    Per waypoint ``i`` (from ``i = 0``), starting at the previous waypoint's
    result (``q_start`` for the first), ``iterations`` times:
    ``q ← clip(q + Jᵀ(JJᵀ + λ²I)⁻¹ e)``, with ``e`` the tool's position and
    rotation-vector error in the world frame and ``J`` the world-frame tool
    Jacobian; steps are scaled to at most :data:`DLS_MAX_STEP` per joint.

    Args:
        kinematics: The arm.
        T_world_tool: Targets (c, n, 4, 4) for c stances.
        q_start: Start configurations (c, 7) [rad].
        iterations: DLS iterations per waypoint.
        damping: λ [m].

    Returns:
        An :class:`ArmTrajectory` with arrays (c, n, 7) and (c, n).
    """
    T = np.asarray(T_world_tool, dtype=np.float64)
    c, n = T.shape[:2]
    lo, hi = kinematics.limits[:, 0], kinematics.limits[:, 1]
    q = np.clip(np.asarray(q_start, dtype=np.float64).reshape(c, 7), lo, hi)
    out = np.empty((c, n, 7))
    pe, re = np.empty((c, n)), np.empty((c, n))
    eye = np.eye(6) * damping**2
    for i in range(n):
        target = T[:, i]
        for _ in range(iterations + 1):
            pose, J = kinematics.fk_jacobian(q)
            e = np.concatenate(
                [
                    target[:, :3, 3] - pose[:, :3, 3],
                    _rotation_errors(target[:, :3, :3], pose[:, :3, :3]),
                ],
                axis=1,
            )
            active = (np.linalg.norm(e[:, :3], axis=1) >= POSITION_TOLERANCE) | (
                np.linalg.norm(e[:, 3:], axis=1) >= ROTATION_TOLERANCE
            )
            if _ == iterations or not active.any():
                break
            qa, Ja, ea = q[active], J[active], e[active]
            step = _dls_step(Ja, ea, eye)
            # Joint clamping: a joint at a limit that the step pushes further
            # is taken out of the Jacobian and the step solved again, so the
            # other joints do the work instead of the clip eating it.
            blocked = ((qa <= lo + 1e-9) & (step < 0.0)) | ((qa >= hi - 1e-9) & (step > 0.0))
            if blocked.any():
                step = _dls_step(Ja * ~blocked[:, None, :], ea, eye)
            scale = np.minimum(1.0, DLS_MAX_STEP / np.maximum(np.abs(step).max(axis=1), 1e-12))
            q[active] = np.clip(qa + step * scale[:, None], lo, hi)
        out[:, i] = q
        pe[:, i] = np.linalg.norm(e[:, :3], axis=1)
        re[:, i] = np.linalg.norm(e[:, 3:], axis=1)
    return ArmTrajectory(out, pe, re)
