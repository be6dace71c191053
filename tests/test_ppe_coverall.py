"""Coverall: worn and stable, sleeves follow the arms, sleeves and legs slide off, zipper opens."""

import dataclasses
import math

import mujoco
import numpy as np
import pytest
from ppe_helpers import site_pose, stand

from doffsim.errors import InvalidValueError
from doffsim.human.anthropometry import parse_subject
from doffsim.ik.arm import ArmIK, set_arm
from doffsim.ppe.coverall import (
    SLEEVE_TIE_THRESHOLD,
    ZIPPER_TIES,
    build_coverall,
    coverall_state,
    open_zipper,
)
from doffsim.ppe.state import PpeStateReader
from doffsim.ppe.ties import TieMonitor
from doffsim.scene.build import build_scene
from doffsim.scene.grasp import grasp
from doffsim.scene.simulate import check_warnings

SUBJECTS = ["p5-female", "p95-male"]
SIDES = ("left", "right")
PULL = 8.0  # [N] along the limb: the 5-10 N


@pytest.fixture(scope="module", params=SUBJECTS)
def worn(request):
    model, handle = build_scene(request.param, (0.8, 0.0, math.pi), ppe="coverall")
    return model, handle


def _fresh(worn):
    model, handle = worn
    data = mujoco.MjData(model)
    handle.reset(model, data)
    return model, handle, data


def _body(model, name: str) -> int:
    return model.body(name).id


def _in_frame(data, frame: int, body: int) -> np.ndarray:
    """Position of ``body`` in the frame of ``frame`` [m]."""
    return data.xmat[frame].reshape(3, 3).T @ (data.xpos[body] - data.xpos[frame])


def _limb_axis(data, body: int) -> np.ndarray:
    """Down the limb (the slides' direction) in the world frame."""
    return -data.xmat[body].reshape(3, 3)[:, 2]


def _step(model, data, monitor, steps: int, push=None) -> list[str]:
    """Steps with the tie monitor; ``push(k)`` sets ``xfrc_applied`` before step k."""
    released = []
    for k in range(steps):
        if push is not None:
            push(k)
        mujoco.mj_step(model, data)
        released += monitor.update(model, data)
    return released


def _zipper_gap(model, data, handle) -> float:
    """Distance between the two ends of the middle zipper tie [m]."""
    eq = handle.ppe_item.ties["zipper_middle"]
    a, b = model.eq_obj1id[eq], model.eq_obj2id[eq]
    pa = data.xpos[a] + data.xmat[a].reshape(3, 3) @ model.eq_data[eq, 0:3]
    pb = data.xpos[b] + data.xmat[b].reshape(3, 3) @ model.eq_data[eq, 3:6]
    return float(np.linalg.norm(pa - pb))


def test_design_mass_ties_and_which_parts_collide():
    for subject in SUBJECTS:
        design = build_coverall(parse_subject(subject))
        model = design.spec.compile()
        assert 0.150 <= model.body_mass.sum() <= 0.250  # typical Tyvek coverall [kg]
        for body in ("coverall", "front_left", "front_right"):
            assert (model.geom_bodyid == model.body(body).id)[model.geom_contype > 0].any()
        for mount in design.mounts:  # hollow tubes: drawn only
            geoms = model.geom_bodyid == model.body(mount.body).id
            assert not (model.geom_contype[geoms] | model.geom_conaffinity[geoms]).any()
        assert {t.name for t in design.ties} == {*ZIPPER_TIES, "sleeve_left", "sleeve_right"}


def test_worn_at_rest_and_standing(worn):
    model, handle, data = _fresh(worn)
    slip, penetration, state = stand(model, handle, data, 2.0)
    assert state.touching == {"torso"}
    assert penetration <= 0.002  # the bound [m]
    assert slip < 0.005  # [m] relative to the torso
    # Only the pads touch the person: the panels' hulls stand off the skin.
    item = set(handle.ppe_item.bodies.tolist())
    for contact in data.contact[: data.ncon]:
        for geom in (contact.geom1, contact.geom2):
            if model.geom_bodyid[geom] in item:
                assert "pad" in model.geom(geom).name
    worn_state = coverall_state(model, data, handle)
    assert worn_state.zipper_closed == set(ZIPPER_TIES)
    assert worn_state.sleeves_tied == set(SIDES)
    assert max(*worn_state.sleeve_travel.values(), *worn_state.leg_travel.values()) < 0.005


def test_stays_on_and_sleeves_follow_slow_arm_motion(worn):
    model, handle, data = _fresh(worn)
    human, item = handle.human.bodies, handle.ppe_item
    posture = {}
    for side in SIDES:
        posture[f"{side}_shoulder_flexion"] = math.radians(30)
        posture[f"{side}_elbow_flexion"] = math.radians(45)
    pairs = [(human["torso"], item.bodies[0])]
    for side in SIDES:
        pairs.append((human[f"{side}_upper_arm"], _body(model, f"ppe/{side}_sleeve_upper")))
        pairs.append((human[f"{side}_forearm"], _body(model, f"ppe/{side}_sleeve_lower")))
    start = [_in_frame(data, a, b) for a, b in pairs]
    reader, monitor = PpeStateReader(model, handle), TieMonitor(model, handle)
    actuators = {
        handle.human.actuators[handle.human.joint_names.index(j)]: v for j, v in posture.items()
    }
    steps = round(2.0 / model.opt.timestep)
    drift, penetration = np.zeros(len(pairs)), 0.0
    for k in range(steps + 100):  # 2 s of motion, then 0.2 s holding
        for actuator, value in actuators.items():
            data.ctrl[actuator] = value * min(1.0, (k + 1) / steps)
        mujoco.mj_step(model, data)
        assert not monitor.update(model, data)
        penetration = max(penetration, reader.read(model, data).penetration)
        now = [_in_frame(data, a, b) for a, b in pairs]
        drift = np.maximum(drift, [np.linalg.norm(n - s) for n, s in zip(now, start, strict=True)])
    check_warnings(data)
    elbow = handle.human.qpos[handle.human.joint_names.index("left_elbow_flexion")]
    assert data.qpos[elbow] > math.radians(40)  # the arm did move
    assert drift[0] < 0.005  # the shell on the torso [m]
    assert drift[1:].max() < 0.005  # each sleeve piece on its arm segment [m]
    assert penetration <= 0.002
    assert reader.read(model, data).touching == {"torso"}
    assert monitor.peak.max() < 0.25 * SLEEVE_TIE_THRESHOLD  # no tie is near its limit


def test_sleeves_held_while_worn_then_slide_off_when_the_seam_gives(worn):
    model, handle, data = _fresh(worn)
    monitor = TieMonitor(model, handle)
    cuffs = {s: _body(model, f"ppe/{s}_sleeve_lower") for s in SIDES}
    forearms = {s: handle.human.bodies[f"{s}_forearm"] for s in SIDES}
    force = {}

    def push(k):
        for side in SIDES:
            data.xfrc_applied[cuffs[side], :3] = force[side] * _limb_axis(data, forearms[side])

    # On the shoulders, the shell holds the sleeves on: an 8 N pull does not move them.
    force.update(dict.fromkeys(SIDES, PULL))
    assert not _step(model, data, monitor, round(0.5 / model.opt.timestep), push)
    state = coverall_state(model, data, handle)
    assert state.sleeves_tied == set(SIDES)
    assert max(state.sleeve_travel.values()) < 0.01  # less than ~5 mm
    # Pull harder (+40 N/s) until each sleeve's seam gives way, then keep 8 N.
    released_at = {}
    for k in range(round(2.0 / model.opt.timestep)):
        for side in SIDES:
            if side not in released_at:
                force[side] = PULL + 40.0 * k * model.opt.timestep
        for tie in _step(model, data, monitor, 1, push):
            side = tie.removeprefix("sleeve_")
            released_at[side], force[side] = force[side], PULL
        if len(released_at) == len(SIDES):
            break
    for side in SIDES:
        assert SLEEVE_TIE_THRESHOLD <= released_at[side] <= 1.25 * SLEEVE_TIE_THRESHOLD
    # With the seam parted, 8 N draws each sleeve past the fingertips.
    for _ in range(40):
        _step(model, data, monitor, 25, push)
        if coverall_state(model, data, handle).sleeves_off == set(SIDES):
            break
    check_warnings(data)
    state = coverall_state(model, data, handle)
    assert state.sleeves_off == set(SIDES) and not state.sleeves_tied
    item = handle.ppe_item.joints
    for side in SIDES:  # the seam carried the upper piece along
        upper = data.qpos[item[f"{side}_sleeve_upper_slide"]]
        assert upper == pytest.approx(data.qpos[item[f"{side}_sleeve_lower_slide"]], abs=0.01)
    assert PpeStateReader(model, handle).read(model, data).touching == {"torso"}


def test_legs_slide_down_past_the_feet(worn):
    model, handle, data = _fresh(worn)
    monitor = TieMonitor(model, handle)
    hems = {s: _body(model, f"ppe/{s}_leg_lower") for s in SIDES}
    shanks = {s: handle.human.bodies[f"{s}_shank"] for s in SIDES}

    def push(k):
        for side in SIDES:
            data.xfrc_applied[hems[side], :3] = PULL * _limb_axis(data, shanks[side])

    for _ in range(40):  # at most 2 s
        _step(model, data, monitor, 25, push)
        if coverall_state(model, data, handle).legs_off == set(SIDES):
            break
    check_warnings(data)
    assert coverall_state(model, data, handle).legs_off == set(SIDES)
    assert data.time < 2.0


def test_zipper_opens_and_the_front_halves_separate(worn):
    model, handle, data = _fresh(worn)
    torso = handle.human.bodies["torso"]
    fronts = {s: _body(model, f"ppe/front_{s}") for s in SIDES}
    hinges = [handle.ppe_item.joints[f"front_{s}_hinge"] for s in SIDES]
    monitor = TieMonitor(model, handle)

    def push(k):  # 1.4 N on each half, forward and outward
        R = data.xmat[torso].reshape(3, 3)
        for side, s in zip(SIDES, (1.0, -1.0), strict=True):
            data.xfrc_applied[fronts[side], :3] = R @ np.array([1.0, s, 0.0])

    steps = round(0.5 / model.opt.timestep)
    assert not _step(model, data, monitor, steps, push)
    assert _zipper_gap(model, data, handle) < 0.002  # zipped: the halves stay together [m]
    assert np.abs(data.qpos[hinges]).max() < 0.02
    # Drawn half way down, then to the crotch.
    assert open_zipper(model, data, handle, down_to=0.5) == ["zipper_top", "zipper_middle"]
    assert coverall_state(model, data, handle).zipper_closed == {"zipper_bottom"}
    assert open_zipper(model, data, handle) == ["zipper_bottom"]
    assert open_zipper(model, data, handle) == []
    state = PpeStateReader(model, handle).read(model, data)
    assert set(ZIPPER_TIES) <= state.released_ties
    assert coverall_state(model, data, handle).zipper_open
    _step(model, data, monitor, steps, push)
    check_warnings(data)
    assert _zipper_gap(model, data, handle) > 0.05
    assert data.qpos[hinges].min() > 0.3  # [rad]
    # The shell is still on the shoulders.
    assert PpeStateReader(model, handle).read(model, data).touching == {"torso"}


def test_open_zipper_rejects_bad_input(worn):
    model, handle, data = _fresh(worn)
    with pytest.raises(InvalidValueError, match="down_to"):
        open_zipper(model, data, handle, down_to=1.5)
    with pytest.raises(InvalidValueError, match="coverall"):
        open_zipper(model, data, dataclasses.replace(handle, ppe=None, ppe_item=None))


def test_grasp_sites_face_into_the_garment(worn):
    _, handle, data = _fresh(worn)
    forward = data.xmat[handle.human.bodies["torso"]].reshape(3, 3)[:, 0]
    for site in handle.ppe_item.grasp_sites.values():
        z = data.site_xmat[site].reshape(3, 3)[:, 2]
        assert z @ forward < -0.99  # approached from the front, where the robot stands


def test_robot_grippers_open_the_unzipped_front_by_the_lapels(worn):
    model, handle, data = _fresh(worn)
    item = handle.ppe_item
    ik = ArmIK({arm: ids.tool for arm, ids in handle.arms.items()})
    # The subject faces the robot: its left lapel is on the robot's right.
    plan = {"right": "left", "left": "right"}
    start, paths = {}, {}
    for arm, side in plan.items():
        T0 = site_pose(data, item.grasp_sites[f"lapel_{side}"])
        result = ik.solve(arm, T0)
        assert result.converged, result
        set_arm(model, data, handle, arm, result.q)
        start[arm] = result.q
        # Waypoints: the lapel swung about its side-seam hinge, 0.12 ... 0.6 rad.
        joint = model.joint(f"ppe/front_{side}_hinge").id
        axis, pivot = data.xaxis[joint].copy(), data.xanchor[joint].copy()
        q, path = result.q, []
        for angle in np.linspace(0.0, 0.6, 6)[1:]:
            quat, R = np.empty(4), np.empty(9)
            mujoco.mju_axisAngle2Quat(quat, axis, angle)
            mujoco.mju_quat2Mat(R, quat)
            R = R.reshape(3, 3)
            T = T0.copy()
            T[:3, :3] = R @ T0[:3, :3]
            T[:3, 3] = pivot + R @ (T0[:3, 3] - pivot)
            q = ik.solve(arm, T, q_init=q).q
            path.append(q)
        paths[arm] = path
    for arm, side in plan.items():
        grasp(data, f"robot/{arm}", f"lapel_{side}")
    open_zipper(model, data, handle)
    monitor = TieMonitor(model, handle)
    torso, root = handle.human.bodies["torso"], item.bodies[0]
    on_shoulders = _in_frame(data, torso, root)
    STEPS = 150
    for i in range(5):  # 0.3 s per waypoint, servo targets interpolated
        previous = {arm: paths[arm][i - 1] if i else start[arm] for arm in plan}
        for k in range(STEPS):
            for arm in plan:
                target = previous[arm] + (k + 1) / STEPS * (paths[arm][i] - previous[arm])
                data.ctrl[handle.arms[arm].actuators] = target
            mujoco.mj_step(model, data)
            assert not monitor.update(model, data)  # the sleeves stay tied (peak 6-12 N)
    _step(model, data, monitor, 100)
    check_warnings(data)
    for side in SIDES:
        assert data.qpos[item.joints[f"front_{side}_hinge"]] > 0.5  # [rad]
    state = PpeStateReader(model, handle).read(model, data)
    assert state.held_by == {"robot/left", "robot/right"}
    assert state.touching == {"torso"}  # still on the shoulders
    assert np.linalg.norm(_in_frame(data, torso, root) - on_shoulders) < 0.002  # [m]


def test_worn_while_tied_by_the_sleeves_or_around_the_head_until_clear_of_it(worn):
    # The shell is tied to the person through the sleeves on the arms, and it
    # surrounds the trunk; lifted over the head (seams parted), it still
    # surrounds the head, touching nothing; lifted clear of the crown, it is off.
    model, handle, data = _fresh(worn)
    mujoco.mj_forward(model, data)
    reader = PpeStateReader(model, handle)
    state = reader.read(model, data)
    assert state.tied_to == {"left_upper_arm", "right_upper_arm"}
    assert state.surrounds == {"torso"}
    for eq in handle.ppe_item.ties.values():
        data.eq_active[eq] = 0
    free = handle.ppe_item.free_qpos
    crown = data.site("human/vertex").xpos[2]
    shell_z = data.qpos[free + 2]
    for lift, expected in ((crown - shell_z, {"head"}), (crown - shell_z + 1.0, frozenset())):
        data.qpos[free + 2] = shell_z + lift
        mujoco.mj_forward(model, data)
        state = reader.read(model, data)
        assert not state.touching and not state.tied_to
        assert expected <= state.surrounds if expected else not state.surrounds, lift
        assert state.on_body == bool(expected)
