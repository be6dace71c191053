"""Tool targets of a transfer motion, in the demonstration's stance frame and at each stance.

``T_stance_tool,i = T_world_stance(demo)⁻¹ · T_transfer,i · T_part_site``
(:func:`transfer_targets`), displaced to every stance of a grid by eq. 5.10,
``T_world_tool,i = T_world_stance(new) · T_stance_tool,i`` (:func:`world_targets`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import mujoco
import numpy as np

from doffsim import geometry
from doffsim.errors import InvalidValueError, unknown_name
from doffsim.ik.stance_grid import StanceGrid
from doffsim.process.processed import ProcessedSegment
from doffsim.robot import names
from doffsim.scene.handle import SceneHandle
from doffsim.scene.names import PPE_PREFIX
from doffsim.scene.tasks import ROBOT_GRASP_SITES
from doffsim.stance import Stance, stance_to_world
from doffsim.validation import FrozenMap, real_array


def _site_pose(model: mujoco.MjModel, site: int) -> np.ndarray:
    """T_body_site (4, 4), its rotation as MuJoCo computes it."""
    R = geometry.quat_to_matrix(model.site_quat[site])
    return geometry.from_pos_mat(model.site_pos[site], R)


def _body_poses(model: mujoco.MjModel, qpos: np.ndarray, bodies: Sequence[int]) -> list[np.ndarray]:
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    return [geometry.from_pos_mat(data.xpos[b], data.xmat[b]) for b in bodies]


def transfer_targets(
    processed: ProcessedSegment,
    model: mujoco.MjModel,
    handle: SceneHandle,
    arms: Sequence[str] | None = None,
    demo_stance: Stance | None = None,
    *,
    demo=None,
) -> Mapping[str, np.ndarray]:
    """Tool targets per arm for a transfer motion, in the demonstration's stance frame.

    ``T_stance_tool,i = T_world_stance(demo)⁻¹ · T_transfer,i · T_part_site``.
    When the grasp site lies on another body of the item than the segment's
    part (the goggles: the person pulls the band, the suction cup holds the
    frame), ``T_part_site = T_part_body,i · T_body_site`` with the site body's
    pose relative to the part per frame taken from ``demo`` (its
    ``part_poses``) when given, else from the scene's home state (the item
    worn and settled).

    Args:
        processed: The manipulation phase (``process_demonstration(demo)[k]``).
        model: A compiled scene with the item worn (``build_scene(subject,
            stance, ppe=task)``): the grasp sites' offsets come from it.
        handle: Its handle.
        arms: The arms that hold the item; default those of
            :data:`ROBOT_GRASP_SITES` for the item.
        demo_stance: The stance of the demonstration; default ``handle.stance``.
        demo: The :class:`~doffsim.demo.types.Demonstration` the segment was
            processed from (optional, see above).

    Returns:
        Arm -> read-only (n, 4, 4) targets of the tool site ``<arm>_gripper``.

    Raises:
        InvalidValueError: If the scene has no PPE item.
        UnknownNameError: For an item without a grasp-site entry, an unknown
            arm, an arm the item has no site for, or a site the item lacks.
    """
    item = handle.ppe_item
    if item is None:
        raise InvalidValueError("the scene has no PPE item; build it with ppe=<task>")
    if item.name not in ROBOT_GRASP_SITES:
        raise unknown_name("transfer task", item.name, ROBOT_GRASP_SITES)
    table = ROBOT_GRASP_SITES[item.name]
    chosen = tuple(table) if arms is None else tuple(arms)
    if not chosen:
        raise InvalidValueError("arms must name at least one arm")
    for arm in chosen:
        if arm not in names.ARMS:
            raise unknown_name("arm", arm, names.ARMS)
        if arm not in table:
            raise unknown_name(f"{item.name} transfer arm", arm, table)
    stance = handle.stance if demo_stance is None else Stance.parse(demo_stance)
    T_stance_world = geometry.inverse(stance_to_world(stance))
    T_transfer = np.asarray(processed.T_transfer)
    part = processed.segment.part
    part_body = model.body(PPE_PREFIX + part).id
    out = {}
    for arm in dict.fromkeys(chosen):
        site_name = table[arm]
        if site_name not in item.grasp_sites:
            raise unknown_name(f"{item.name} grasp site", site_name, item.grasp_sites)
        site = item.grasp_sites[site_name]
        body = int(model.site_bodyid[site])
        T_body_site = _site_pose(model, site)
        if body == part_body:
            T_part_site = np.broadcast_to(T_body_site, T_transfer.shape)
        else:
            body_name = model.body(body).name[len(PPE_PREFIX) :]
            if demo is not None and body_name in demo.part_names:
                frames = processed.segment.frames
                T_world_body = demo.part_poses[frames, demo.part_names.index(body_name)]
                T_part_body = geometry.inverse(processed.T_world_part) @ T_world_body
            else:
                T_wp, T_wb = _body_poses(model, handle.home_qpos, (part_body, body))
                T_part_body = np.broadcast_to(geometry.inverse(T_wp) @ T_wb, T_transfer.shape)
            T_part_site = T_part_body @ T_body_site
        targets = T_stance_world @ T_transfer @ T_part_site
        targets.setflags(write=False)
        out[arm] = targets
    return FrozenMap(out)


def resample_waypoints(targets: Mapping[str, np.ndarray], n: int) -> Mapping[str, np.ndarray]:
    """``n`` waypoints evenly spaced in frame index (first and last kept) of each arm's targets.

    Raises:
        InvalidValueError: If ``n < 2`` or the targets are malformed.
    """
    arms, T = _check_targets(targets)
    if int(n) != n or n < 2:
        raise InvalidValueError(f"n must be an integer >= 2; got {n!r}")
    idx = np.unique(np.round(np.linspace(0, T.shape[1] - 1, int(n))).astype(int))
    out = {}
    for k, arm in enumerate(arms):
        a = T[k, idx].copy()
        a.setflags(write=False)
        out[arm] = a
    return FrozenMap(out)


def _check_targets(targets: Mapping[str, np.ndarray]) -> tuple[tuple[str, ...], np.ndarray]:
    """Arms (in ``names.ARMS`` order) and the stacked targets (a, n, 4, 4), validated."""
    if not isinstance(targets, Mapping) or not targets:
        raise InvalidValueError("targets must map at least one arm to (n, 4, 4) tool poses")
    for arm in targets:
        if arm not in names.ARMS:
            raise unknown_name("arm", arm, names.ARMS)
    arms = tuple(a for a in names.ARMS if a in targets)
    stacked = []
    n = None
    for arm in arms:
        T = real_array(f"targets[{arm!r}]", targets[arm], "tool poses (n, 4, 4)")
        if T.ndim != 3 or T.shape[1:] != (4, 4) or T.shape[0] < 1:
            raise InvalidValueError(
                f"targets[{arm!r}] must have shape (n, 4, 4) with n >= 1; got {T.shape}"
            )
        if n is not None and T.shape[0] != n:
            raise InvalidValueError(
                f"every arm needs the same number of waypoints; got {n} and {T.shape[0]}"
            )
        n = T.shape[0]
        R = T[:, :3, :3]
        bad = (np.abs(R @ R.transpose(0, 2, 1) - np.eye(3)).max(axis=(1, 2)) > 1e-6) | (
            np.abs(T[:, 3] - [0.0, 0.0, 0.0, 1.0]).max(axis=1) > 1e-9
        )
        if bad.any():
            raise InvalidValueError(
                f"targets[{arm!r}][{int(np.argmax(bad))}] is not a rigid transform "
                "(orthonormal rotation, bottom row [0, 0, 0, 1])"
            )
        stacked.append(T)
    return arms, np.stack(stacked)


def world_targets(targets: Mapping[str, np.ndarray], grid: StanceGrid) -> Mapping[str, np.ndarray]:
    """Eq. 5.10: ``T_world_tool,i = T_world_stance(s) · T_stance_tool,i`` at every stance.

    Returns:
        Arm -> (m, n, 4, 4) world tool targets, m = ``len(grid)``.
    """
    arms, T = _check_targets(targets)
    S = np.array([stance_to_world(Stance(*s)) for s in grid.stances])
    return FrozenMap(
        {arm: np.einsum("mij,njk->mnik", S, T[k]) for k, arm in enumerate(arms)}
    )
