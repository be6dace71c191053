"""Shared steps of the PPE tests: wear checks and pulling an item off with a grasp."""

from __future__ import annotations

import itertools

import mujoco
import numpy as np

from doffsim.ik.arm import ArmIK, set_arm
from doffsim.ppe.state import PpeStateReader
from doffsim.scene.grasp import grasp
from doffsim.scene.simulate import check_warnings


def site_pose(data: mujoco.MjData, site: int) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = data.site_xmat[site].reshape(3, 3)
    T[:3, 3] = data.site_xpos[site]
    return T


def stand(model, handle, data, seconds: float, posture=None):
    """Simulates the person holding still (or moving slowly to ``posture``: joint -> angle [rad]
    reached linearly over the run); returns (worst slip of the item relative to its anchor [m],
    worst penetration [m], the last state)."""
    item = handle.ppe_item
    reader = PpeStateReader(model, handle)
    root, anchor = item.bodies[0], item.anchor_body

    def relative():
        R = data.xmat[anchor].reshape(3, 3)
        return R.T @ (data.xpos[root] - data.xpos[anchor])

    start = relative()
    slip = penetration = 0.0
    steps = round(seconds / model.opt.timestep)
    targets = {
        handle.human.actuators[handle.human.joint_names.index(j)]: v
        for j, v in (posture or {}).items()
    }
    for k in range(steps):
        for actuator, value in targets.items():
            data.ctrl[actuator] = value * (k + 1) / steps
        mujoco.mj_step(model, data)
        state = reader.read(model, data)
        penetration = max(penetration, state.penetration)
        slip = max(slip, float(np.linalg.norm(relative() - start)))
    check_warnings(data)
    return slip, penetration, reader.read(model, data)


def pull_off_with_robot(
    model, handle, data, arm: str, site_name: str, waypoints, seconds_per_m=8.0
):
    """Grasps ``site_name`` with the robot arm's tool (placed there by IK) and moves the tool
    through ``waypoints`` (offsets from the grasp position in the world frame [m]).

    Returns (time of the last contact with the person [s] or None, time the strap
    collapsed [s] or None, final state).
    """
    tools = {a: ids.tool for a, ids in handle.arms.items()}
    ik = ArmIK(tools)
    site = handle.ppe_item.grasp_sites[site_name]
    T0 = site_pose(data, site)
    start = ik.solve(arm, T0)
    assert start.converged, start
    set_arm(model, data, handle, arm, start.q)
    grasp(data, f"robot/{arm}", site_name)
    reader = PpeStateReader(model, handle)
    q, path = start.q, []
    points = [np.zeros(3), *map(np.asarray, waypoints)]
    for a, b in itertools.pairwise(points):
        n = max(2, int(np.linalg.norm(b - a) / 0.005))
        for s in np.linspace(0.0, 1.0, n)[1:]:
            T = T0.copy()
            T[:3, 3] = T0[:3, 3] + a + s * (b - a)
            result = ik.solve(arm, T, q_init=q)
            q = result.q
            path.append(q)
    steps_per_point = max(1, round(0.005 * seconds_per_m / model.opt.timestep))
    last_touch = collapsed = None
    actuators = handle.arms[arm].actuators
    for q in path + [path[-1]] * 100:
        data.ctrl[actuators] = q
        for _ in range(steps_per_point):
            mujoco.mj_step(model, data)
            state = reader.read(model, data)
            if state.on_body:
                last_touch, collapsed = data.time, None
            elif collapsed is None and state.strap_collapsed:
                collapsed = data.time
    check_warnings(data)
    return last_touch, collapsed, reader.read(model, data)
