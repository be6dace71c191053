"""The safety monitor: forces per ISO/TS 15066 region, clearances, tool speed near the head."""

import mujoco
import numpy as np
import pytest

from doffsim.execute.safety import ISO_TS_15066_LIMITS, REGIONS, SafetyMonitor
from doffsim.ik.arm import ArmIK, set_arm
from doffsim.scene.build import build_scene
from doffsim.scene.grasp import grasp

STANCE = (0.75, 0.0, np.pi)


@pytest.fixture(scope="module")
def scene():
    return build_scene("p50-female", STANCE, ppe="goggles")


def _tool_at(model, handle, data, point, approach):
    """Right tool (suction) centre at a point [m, world], approaching along ``approach``."""
    z = np.asarray(approach, float) / np.linalg.norm(approach)
    x = np.cross([0.0, 0.0, 1.0], z)
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    T[:3, 3] = point
    ik = ArmIK({"left": "gripper", "right": "suction"})
    result = ik.solve("right", T, max_iterations=600)
    set_arm(model, data, handle, "right", result.q)
    return result


def _tool_in_chest(model, handle, depth):
    """A fresh state with the right tool ``depth`` [m] inside the front of the torso.

    The torso's middle (widest) capsule; its front faces the robot (-x).
    """
    data = mujoco.MjData(model)
    handle.reset(model, data)
    mujoco.mj_kinematics(model, data)
    torso = handle.human.bodies["torso"]
    capsules = [g for g in range(model.ngeom) if model.geom_bodyid[g] == torso
                and model.geom_group[g] == 3
                and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE]
    middle = max(capsules, key=lambda g: model.geom_size[g][0])
    chest = data.geom_xpos[middle] - np.array([model.geom_size[middle][0] - depth, 0.0, 0.0])
    _tool_at(model, handle, data, chest, approach=[1.0, 0.0, 0.0])
    return data


def test_regions_cover_the_standard():
    assert set(REGIONS) == set(ISO_TS_15066_LIMITS)
    assert ISO_TS_15066_LIMITS["face"] == 65.0  # STACK_NOTES.md, ISO/TS 15066 Table A.2


def test_no_contact_no_force_and_clearances_measured(scene):
    model, handle = scene
    data = mujoco.MjData(model)
    handle.reset(model, data)
    monitor = SafetyMonitor(model, handle)
    monitor.update(data)
    report = monitor.report()
    assert report.safe and max(report.peak_force.values()) == 0.0
    # Baxter at home is far from the person (> 0.3 m from the face).
    assert report.min_head_clearance > 0.3


def test_tool_pushed_into_the_chest_is_a_chest_force(scene):
    model, handle = scene
    data = _tool_in_chest(model, handle, depth=0.02)
    monitor = SafetyMonitor(model, handle)
    monitor.update(data)
    report = monitor.report()
    touched = [r for r, f in report.peak_force.items() if f > 0]
    assert touched, "the tool should touch the person"
    assert set(touched) <= {"chest", "abdomen", "neck"}
    assert min(report.min_clearance[r] for r in touched) < 0.0  # penetration reads negative
    assert report.unsafe_regions == tuple(
        r for r in REGIONS if report.peak_force[r] > ISO_TS_15066_LIMITS[r])


def test_worn_ppe_counts_only_while_the_robot_holds_it(scene):
    model, handle = scene
    data = mujoco.MjData(model)
    handle.reset(model, data)
    mujoco.mj_forward(model, data)
    monitor = SafetyMonitor(model, handle)
    monitor.update(data)
    assert max(monitor.report().peak_force.values()) == 0.0  # the worn goggles rest on the face
    # Hold the goggles with the right tool (placed at the frame's grasp site).
    site = handle.ppe_item.grasp_sites["frame_front"]
    _tool_at(model, handle, data, data.site_xpos[site].copy(),
             approach=data.site_xmat[site].reshape(3, 3)[:, 2])
    grasp(data, "robot/right", "frame_front", max_distance=0.05)
    mujoco.mj_forward(model, data)
    held = SafetyMonitor(model, handle)
    held.update(data)
    forces = held.report().peak_force
    assert forces["face"] + forces["skull_forehead"] > 0.0


def test_forces_and_clearances_match_a_pair_by_pair_reading(scene):
    """The vectorised contact forces and the bounding-sphere cull change no number.

    Reference: mj_contactForce per contact and mj_geomDistance over every
    watched pair (no cull), to 1e-9 N and 1e-12 m.
    """
    model, handle = scene
    data = _tool_in_chest(model, handle, depth=0.015)
    mujoco.mj_step(model, data)  # contact forces need a solved step
    monitor = SafetyMonitor(model, handle)
    monitor.update(data)
    robot = {b for b in range(model.nbody)
             if not model.body(b).name.startswith(("human/", "ppe/", "bin/")) and b > 0}
    human = {b for b in range(model.nbody) if model.body(b).name.startswith("human/")}
    force6 = np.zeros(6)
    expected_peak = 0.0
    for k in range(data.ncon):
        b1 = model.geom_bodyid[data.contact.geom1[k]]
        b2 = model.geom_bodyid[data.contact.geom2[k]]
        if (b1 in human and b2 in robot) or (b2 in human and b1 in robot):
            mujoco.mj_contactForce(model, data, k, force6)
            expected_peak = max(expected_peak, float(np.linalg.norm(force6[:3])))
    assert expected_peak > 0.0
    assert monitor.step_force == pytest.approx(expected_peak, abs=1e-9)
    assert max(monitor.report().peak_force.values()) == pytest.approx(expected_peak, abs=1e-9)
    fromto = np.zeros(6)
    pairs = monitor._pairs
    closest = min(mujoco.mj_geomDistance(model, data, int(r), int(h), 0.5, fromto)
                  for r, h in zip(pairs.geom1, pairs.geom2, strict=True))
    assert min(monitor.report().min_clearance.values()) == pytest.approx(closest, abs=1e-12)
