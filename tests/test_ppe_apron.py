"""Apron: worn, stable while standing and leaning, ties hold and release, robot takes it off."""

import math

import mujoco
import numpy as np
import pytest
from ppe_helpers import site_pose, stand

from doffsim.ik.arm import ArmIK, set_arm
from doffsim.ppe.apron import (
    MIDDLE,
    NECK_LOOP,
    NECK_LOOP_THRESHOLD,
    NECK_SITES,
    SKIRT,
    WAIST_FOLD,
    WAIST_SITES,
    WAIST_TIE,
    WAIST_TIE_THRESHOLD,
)
from doffsim.ppe.state import PpeStateReader
from doffsim.ppe.ties import TieMonitor
from doffsim.scene.build import build_scene
from doffsim.scene.grasp import grasp
from doffsim.scene.simulate import check_warnings

SUBJECTS = ["p5-female", "p95-male"]
#: A step further from Baxter than the goggles' 0.8 m, so that both arms can
#: pull the apron 15 cm toward the robot.
STANCE = (0.9, 0.0, math.pi)
#: Body parts the worn apron may rest on.
TRUNK_AND_LEGS = {"torso", "pelvis", "left_thigh", "right_thigh"}
#: The robot faces the person: the person's left is the robot's right.
ARM_FOR = {"neck_left": "right", "neck_right": "left", "waist_left": "right", "waist_right": "left"}
#: The tool stops this far out of the sheet when it grasps [m] (the finger
#: tips reach ~3 mm past the tool centre point).
STANDOFF = 0.006
PATH_TOLERANCE = 0.005  # [m]
THRESHOLD = {NECK_LOOP: NECK_LOOP_THRESHOLD, WAIST_TIE: WAIST_TIE_THRESHOLD}


@pytest.fixture(scope="module", params=SUBJECTS)
def worn(request):
    return build_scene(request.param, STANCE, ppe="apron")


def _fresh(worn):
    model, handle = worn
    data = mujoco.MjData(model)
    handle.reset(model, data)
    return model, handle, data


def _tilt(handle, data, body: int) -> float:
    """Pitch of a panel from the vertical, its bottom forward positive [rad]."""
    forward = data.xmat[handle.human.bodies["pelvis"]].reshape(3, 3)[:, 0]
    up = data.xmat[body].reshape(3, 3)[:, 2]
    return math.atan2(-forward @ up, up[2])


def test_worn_at_rest_and_standing(worn):
    model, handle, data = _fresh(worn)
    slip, penetration, state = stand(model, handle, data, 2.0)
    assert "torso" in state.touching and state.touching <= TRUNK_AND_LEGS
    assert penetration <= 0.002  # the bound [m]
    assert slip < 0.005  # [m], the bib relative to the torso
    assert not state.released_ties and not state.held_by


def test_stays_on_through_a_slow_forward_lean(worn):
    model, handle, data = _fresh(worn)
    skirt = model.body("ppe/" + SKIRT).id
    hanging = _tilt(handle, data, skirt)
    lean = math.radians(25)  # CDC: lean forward so the apron hangs away
    slip, penetration, state = stand(model, handle, data, 2.0, {"lumbar_flexion": lean})
    lumbar = data.qpos[handle.human.qpos[handle.human.joint_names.index("lumbar_flexion")]]
    assert lumbar > math.radians(20)
    assert slip < 0.005 and penetration <= 0.002
    assert "torso" in state.touching and not state.released_ties
    # The skirt keeps hanging: it swings back against the fold by about the lean.
    swing = data.qpos[handle.ppe_item.joints[WAIST_FOLD]]
    assert -1.2 * lumbar < swing < -0.6 * lumbar
    assert abs(_tilt(handle, data, skirt) - hanging) < math.radians(10)


def _pull(model, handle, data, body: int, point, direction, force, seconds):
    """Pulls ``body`` at ``point`` (body frame) with a force [N] along ``direction``
    (torso frame) until a tie releases or time is up; returns (monitor, released)."""
    monitor = TieMonitor(model, handle)
    torso = handle.human.bodies["torso"]
    unit = np.asarray(direction, float) / np.linalg.norm(direction)
    released = []
    for _ in range(round(seconds / model.opt.timestep)):
        f = data.xmat[torso].reshape(3, 3) @ unit * force
        p = data.xpos[body] + data.xmat[body].reshape(3, 3) @ point
        data.xfrc_applied[body] = [*f, *np.cross(p - data.xipos[body], f)]
        mujoco.mj_step(model, data)
        released += monitor.update(model, data)
        if released:
            break
    data.xfrc_applied[body] = 0.0
    check_warnings(data)
    return monitor, released


def _load(monitor, tie: str) -> float:
    return float(monitor.peak[monitor.names.index(tie)])


@pytest.mark.parametrize("ratio, releases", [(0.5, False), (1.5, True)])
def test_neck_loop_holds_below_and_releases_above_its_threshold(worn, ratio, releases):
    model, handle, data = _fresh(worn)
    # The bib's top edge pulled forward and down (the unassisted pull).
    force = ratio * NECK_LOOP_THRESHOLD
    monitor, released = _pull(
        model, handle, data, handle.ppe_item.bodies[0], np.zeros(3), (1, 0, -1), force, 0.5
    )
    peak = _load(monitor, NECK_LOOP)
    if releases:
        assert released == [NECK_LOOP] and peak >= NECK_LOOP_THRESHOLD
        assert _load(monitor, WAIST_TIE) < WAIST_TIE_THRESHOLD
    else:
        assert not released and 0.3 * NECK_LOOP_THRESHOLD < peak < NECK_LOOP_THRESHOLD


@pytest.mark.parametrize("ratio, releases", [(0.6, False), (1.6, True)])
def test_waist_tie_holds_below_and_releases_above_its_threshold(worn, ratio, releases):
    model, handle, data = _fresh(worn)
    # The middle panel pulled forward near its bottom edge.
    middle = model.body("ppe/" + MIDDLE).id
    force = ratio * WAIST_TIE_THRESHOLD
    monitor, released = _pull(
        model, handle, data, middle, np.array([0.0, 0.0, -0.15]), (1, 0, 0), force, 0.5
    )
    peak = _load(monitor, WAIST_TIE)
    if releases:
        assert released == [WAIST_TIE] and peak >= WAIST_TIE_THRESHOLD
    else:
        assert not released and 0.3 * WAIST_TIE_THRESHOLD < peak < WAIST_TIE_THRESHOLD
    assert _load(monitor, NECK_LOOP) < NECK_LOOP_THRESHOLD


class _Grippers:
    """Both robot grippers holding two grasp sites and moving them together."""

    def __init__(self, model, handle, data, ik, sites):
        self.model, self.handle, self.data, self.ik = model, handle, data, ik
        self.start, self.q = {}, {}
        for site in sites:
            T = site_pose(data, handle.ppe_item.grasp_sites[site])
            T[:3, 3] -= STANDOFF * T[:3, 2]
            result = ik.solve(ARM_FOR[site], T)
            assert result.converged, (site, result)
            set_arm(model, data, handle, ARM_FOR[site], result.q)
            self.start[site], self.q[site] = T, result.q
        for site in sites:
            grasp(data, f"robot/{ARM_FOR[site]}", site)

    def move(self, offset, speed, monitor, reader):
        """Moves the sites by ``offset`` (world) at ``speed`` [m/s], stepping the
        physics. Returns the last state and, per released tie, the peak loads
        of all ties [N] when it released."""
        steps, released = 5, {}
        n = max(2, round(np.linalg.norm(offset) / speed / (steps * self.model.opt.timestep)))
        for i in range(1, n + 1):
            for site, T0 in self.start.items():
                T = T0.copy()
                T[:3, 3] += np.asarray(offset) * i / n
                result = self.ik.solve(ARM_FOR[site], T, q_init=self.q[site])
                # Along the path, a few mm off is fine: the servos track it.
                assert result.position_error < PATH_TOLERANCE, (site, i, result)
                self.q[site] = result.q
                self.data.ctrl[self.handle.arms[ARM_FOR[site]].actuators] = result.q
            for _ in range(steps):
                mujoco.mj_step(self.model, self.data)
                for tie in monitor.update(self.model, self.data):
                    released[tie] = dict(zip(monitor.names, monitor.peak.tolist(), strict=True))
        return reader.read(self.model, self.data), released


def _clearance(model, handle, data) -> float:
    """Least distance between the apron's collision geoms and the person's [m] (<= 0.1)."""
    human = [
        g
        for g in range(model.ngeom)
        if model.geom_bodyid[g] in set(handle.human.bodies.values()) and model.geom_group[g] == 3
    ]
    fromto = np.zeros(6)
    return min(
        mujoco.mj_geomDistance(model, data, int(a), b, 0.1, fromto)
        for a in handle.ppe_item.geoms
        for b in human
    )


@pytest.mark.parametrize("sites", [NECK_SITES, WAIST_SITES], ids=["neck", "waist"])
def test_two_grippers_break_both_ties_and_take_it_off(worn, sites):
    model, handle, data = _fresh(worn)
    ik = ArmIK({arm: ids.tool for arm, ids in handle.arms.items()})
    monitor, reader = TieMonitor(model, handle), PpeStateReader(model, handle)
    torso, bib = handle.human.bodies["torso"], handle.ppe_item.bodies[0]
    start = data.xpos[bib] - data.xpos[torso]
    # Forward (toward the robot) and, from the neck, down: the unassisted pull.
    forward, down = np.array([-1.0, 0.0, 0.0]), np.array([0.0, 0.0, -1.0])
    offset = 0.15 * forward + (0.10 * down if sites == NECK_SITES else 0.0)
    grippers = _Grippers(model, handle, data, ik, sites)
    state, released = grippers.move(offset, 0.12, monitor, reader)
    assert state.released_ties == {NECK_LOOP, WAIST_TIE}
    first, second = released  # in the order they gave
    if sites == NECK_SITES:
        assert first == NECK_LOOP  # pulled at the bib's top, the neck loop goes first
    # Each tie gave at its threshold; the second still held when the first gave.
    assert released[first][first] >= THRESHOLD[first]
    assert released[first][second] < THRESHOLD[second]
    assert released[second][second] >= THRESHOLD[second]
    assert state.off_body and state.held_by == {"robot/left", "robot/right"}
    assert _clearance(model, handle, data) > 0.02  # [m] well clear of the person
    assert np.linalg.norm(data.xpos[bib] - data.xpos[torso] - start) > 0.1
    check_warnings(data)


def test_grasp_sites_point_into_the_sheet(worn):
    model, handle, data = _fresh(worn)
    item = set(handle.ppe_item.bodies.tolist())
    geom = np.array([-1], dtype=np.int32)
    groups = np.array([0, 0, 0, 1, 0, 0], dtype=np.uint8)
    for name, site in handle.ppe_item.grasp_sites.items():
        z = data.site_xmat[site].reshape(3, 3)[:, 2]
        start = data.site_xpos[site] - 0.01 * z
        distance = mujoco.mj_ray(model, data, start, z, groups, 1, -1, geom)
        assert 0.0 <= distance < 0.015, name
        assert model.geom_bodyid[geom[0]] in item, name


def test_an_apron_held_away_on_its_ties_is_still_worn(worn):
    # Lifted 10 cm off the body, it touches nothing; only its ties to the
    # torso keep it on, and once they are released it is off.
    model, handle, data = _fresh(worn)
    reader = PpeStateReader(model, handle)
    free = handle.ppe_item.free_qpos
    forward = data.xmat[handle.human.bodies["torso"]].reshape(3, 3)[:, 0]
    data.qpos[free : free + 3] += 0.10 * forward
    mujoco.mj_forward(model, data)
    state = reader.read(model, data)
    assert not state.touching
    assert state.tied_to == {"torso"} and state.on_body
    for eq in handle.ppe_item.ties.values():
        data.eq_active[eq] = 0
    state = reader.read(model, data)
    assert not state.tied_to and state.off_body


def test_the_panels_let_the_forearms_through_and_stop_the_hands(worn):
    """A film gives way around a forearm (ARM_BODIES); hands and upper arms still touch it."""
    from doffsim.ppe.apron import ARM_BODIES, BIB

    model, _ = worn
    panels = {model.body(f"ppe/{b}").id for b in (BIB, MIDDLE, SKIRT)}
    excluded = {frozenset((int(model.exclude_signature[k]) >> 16,
                           int(model.exclude_signature[k]) & 0xFFFF))
                for k in range(model.nexclude)}
    arms = {model.body(f"human/{b}").id for b in ARM_BODIES}
    assert {frozenset((p, a)) for p in panels for a in arms} <= excluded
    assert set(ARM_BODIES) == {"left_forearm", "right_forearm"}
    others = {model.body(f"human/{s}_{part}").id for s in ("left", "right")
              for part in ("hand", "upper_arm")} | {model.body("human/torso").id}
    assert not any(frozenset((p, h)) in excluded for p in panels for h in others)


def test_the_wearers_pinch_sites_lie_below_the_neck_loops_ends(worn):
    """The hands pinch the bib below the robot's neck sites, on their own side."""
    from doffsim.ppe.apron import PINCH_SITES

    _, handle, data = _fresh(worn)
    sites = handle.ppe_item.grasp_sites
    R = data.xmat[handle.human.bodies["torso"]].reshape(3, 3)
    for pinch, neck, side in zip(PINCH_SITES, NECK_SITES, (1.0, -1.0), strict=True):
        p, n = (R.T @ data.site_xpos[sites[s]] for s in (pinch, neck))
        assert 0.02 < n[2] - p[2] < 0.15  # [m] below the loop's end
        assert side * p[1] > 0.03  # on the hand's own side of the chest


def test_lifting_the_neck_loop_needs_both_ends_held_and_lets_only_the_loop_go(worn):
    """The over_head technique's event: the loop leaves the neck, the waist tie holds on."""
    import dataclasses

    from doffsim.errors import InvalidValueError
    from doffsim.ppe.apron import BIB, lift_neck_loop
    from doffsim.scene.grasp import weld_name

    model, handle, data = _fresh(worn)
    ties = handle.ppe_item.ties
    with pytest.raises(InvalidValueError, match="neither hand"):
        lift_neck_loop(model, data, handle)
    data.eq_active[model.equality(weld_name("human/left", f"ppe/{BIB}")).id] = 1
    with pytest.raises(InvalidValueError, match="held by: left"):
        lift_neck_loop(model, data, handle)
    data.eq_active[model.equality(weld_name("human/right", f"ppe/{BIB}")).id] = 1
    assert data.eq_active[ties[NECK_LOOP]] and data.eq_active[ties[WAIST_TIE]]
    assert lift_neck_loop(model, data, handle) == [NECK_LOOP]
    assert not data.eq_active[ties[NECK_LOOP]] and data.eq_active[ties[WAIST_TIE]]
    assert lift_neck_loop(model, data, handle) == []  # already off the neck
    with pytest.raises(InvalidValueError, match="does not wear an apron"):
        lift_neck_loop(model, data, dataclasses.replace(handle, ppe_item=None, ppe="goggles"))
