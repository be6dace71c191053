"""The target body part b of a manipulation phase (thesis eq. 5.6, as corrected in DESIGN.md).

Of all the human's bodies except the grasping arms (hand, forearm *and*
upper arm) of the human graspers of the segment (a robot grasper excludes
nothing; DESIGN.md excludes the hand and forearm, but a two-handed grasp at
the neck carries the upper arms along with the part too, so they would win
for the same reason the hand would), the one whose origin has the smallest
cumulative distance to the PPE part's origin over the *attached* frames of
the segment. Ties go to the body listed first in
:data:`doffsim.human.names.BODIES`. Body poses come from forward kinematics
of the demonstrated human joint values (:func:`compute_body_poses`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import mujoco
import numpy as np

from doffsim.errors import InvalidValueError, unknown_name
from doffsim.human.names import BODIES
from doffsim.scene.handle import SceneHandle
from doffsim.validation import real_array


class BodyPoses(NamedTuple):
    """World poses of the human's bodies per frame.

    Attributes:
        names: Body names (unprefixed, :data:`doffsim.human.names.BODIES` order), (m,).
        poses: ``T^0_body`` per frame and body, (n, m, 4, 4) [m].
    """

    names: tuple[str, ...]
    poses: np.ndarray



def compute_body_poses(
    model: mujoco.MjModel,
    handle: SceneHandle,
    joint_names: Sequence[str],
    human_qpos: object,
) -> BodyPoses:
    """Computes the world poses of the human's bodies per frame by forward kinematics.

    The scene is put in its home configuration, every human joint is set to 0
    and the demonstrated joints are written through the scene's joint-name →
    qpos-address mapping; joints missing from ``joint_names`` stay 0.

    Args:
        model: The scene's model (from :func:`doffsim.scene.build.build_scene`).
        handle: Its handle.
        joint_names: The demonstration's joints, (hd,).
        human_qpos: Their values per frame, (n, hd) [rad; m for root slides].

    Returns:
        The :class:`BodyPoses` of the bodies in ``handle.human.bodies``.

    Raises:
        InvalidValueError: If ``human_qpos`` is not (n, len(joint_names)) finite values.
        UnknownNameError: If a joint is not one of the scene's human joints.
    """
    names = tuple(joint_names)
    q = real_array("human_qpos", human_qpos, "an array (n, hd) of joint values")
    if q.ndim != 2 or q.shape[1] != len(names):
        raise InvalidValueError(
            f"human_qpos must have shape (n, {len(names)}) (one column per joint name); "
            f"got {q.shape}"
        )
    address = dict(zip(handle.human.joint_names, handle.human.qpos, strict=True))
    for name in names:
        if name not in address:
            raise unknown_name("human joint", name, handle.human.joint_names)
    columns = np.array([address[name] for name in names], dtype=np.int64)
    body_names = tuple(handle.human.bodies)
    body_ids = np.array([handle.human.bodies[b] for b in body_names], dtype=np.int64)
    data = mujoco.MjData(model)
    data.qpos[:] = handle.home_qpos
    data.qpos[np.asarray(handle.human.qpos)] = 0.0
    poses = np.tile(np.eye(4), (q.shape[0], len(body_names), 1, 1))
    for i, row in enumerate(q):
        data.qpos[columns] = row
        mujoco.mj_kinematics(model, data)
        poses[i, :, :3, :3] = data.xmat[body_ids].reshape(-1, 3, 3)
        poses[i, :, :3, 3] = data.xpos[body_ids]
    return BodyPoses(body_names, poses)


def _full_configuration(
    handle: SceneHandle, joint_names: Sequence[str], q: np.ndarray
) -> np.ndarray:
    """One demonstrated configuration in the scene's joint order (missing joints 0)."""
    index = {name: k for k, name in enumerate(joint_names)}
    return np.array(
        [float(q[index[name]]) if name in index else 0.0 for name in handle.human.joint_names]
    )


def excluded_bodies(graspers: Sequence[str]) -> frozenset[str]:
    """Bodies that cannot be the target: the arms (hand, forearm, upper arm) of human graspers.

    Args:
        graspers: Grasper names (``"human/left"``, ``"robot/right"``, ...); a
            robot grasper excludes nothing.
    """
    out = set()
    for grasper in graspers:
        who, _, side = grasper.partition("/")
        if who == "human":
            out.update((f"{side}_hand", f"{side}_forearm", f"{side}_upper_arm"))
    return frozenset(out)


def choose_target_body(
    part_positions: object,
    body_names: Sequence[str],
    body_positions: object,
    graspers: Sequence[str] = (),
) -> tuple[str, dict[str, float]]:
    """Chooses the target body part b (eq. 5.6, corrected in DESIGN.md).

    ``b = argmin_j Σ_i ‖t_ppe,i − t_body,i,j‖`` over the candidate bodies ``j``:
    every body except the arms of the human graspers. Ties go
    to the candidate listed first in ``body_names``.

    Args:
        part_positions: The PPE part's origin per frame, (n, 3) [m]; pass only
            the frames to sum over (the attached ones).
        body_names: The bodies, (m,).
        body_positions: Their origins per frame, (n, m, 3) [m].
        graspers: The segment's graspers.

    Returns:
        ``(b, distances)``: the chosen body and each candidate's cumulative
        distance [m].

    Raises:
        InvalidValueError: If the shapes disagree or no candidate is left.
    """
    part = real_array("part_positions", part_positions, "an array (n, 3) of positions [m]")
    bodies = real_array("body_positions", body_positions, "an array (n, m, 3) of positions [m]")
    names = tuple(body_names)
    if part.ndim != 2 or part.shape[1] != 3 or bodies.shape != (part.shape[0], len(names), 3):
        raise InvalidValueError(
            f"part_positions (n, 3) and body_positions (n, {len(names)}, 3) must agree; got "
            f"{part.shape} and {bodies.shape}"
        )
    excluded = excluded_bodies(graspers)
    candidates = [k for k, name in enumerate(names) if name not in excluded]
    if not candidates:
        raise InvalidValueError(
            f"no candidate target body: all of {names} are arms of {graspers}"
        )
    total = np.linalg.norm(bodies[:, candidates] - part[:, None, :], axis=-1).sum(axis=0)
    distances = {names[k]: float(d) for k, d in zip(candidates, total, strict=True)}
    return names[candidates[int(np.argmin(total))]], distances


def _order_bodies(names: tuple[str, ...]) -> list[int]:
    """Indices of ``names`` in :data:`BODIES` order (unknown names last), for tie-breaking."""
    rank = {name: k for k, name in enumerate(BODIES)}
    return sorted(range(len(names)), key=lambda k: (rank.get(names[k], len(BODIES)), k))
