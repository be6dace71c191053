"""Hood: worn on head and shoulders, stable, clear of the face, lifted off at the fringe."""

import dataclasses
import itertools
import math

import mujoco
import numpy as np
import pytest
from ppe_helpers import site_pose

from doffsim.errors import ModelError
from doffsim.human.anthropometry import parse_subject
from doffsim.ik.arm import ArmIK, set_arm
from doffsim.ppe.hood import BALL, CAPE, MASS, SLACK, build_hood
from doffsim.ppe.state import PpeStateReader
from doffsim.robot.baxter import arm_joint_limits
from doffsim.scene.build import build_scene
from doffsim.scene.grasp import grasp
from doffsim.scene.simulate import check_warnings

SUBJECTS = ["p5-female", "p95-male"]
#: 0.9 m in front of Baxter: the lift over a tall subject's head stays within
#: the arms' reach, and the arms clear the robot's own head at the top.
STANCE = (0.9, 0.0, math.pi)
SLOW_MOTION = {"neck_flexion": math.radians(20), "lumbar_flexion": math.radians(15)}
#: Robot arm -> fringe site: the robot faces the wearer, so its right arm
#: takes the wearer's left.
FRINGE_GRASPS = {"right": "fringe_left", "left": "fringe_right"}


@pytest.fixture(scope="module", params=SUBJECTS)
def worn(request):
    model, handle = build_scene(request.param, STANCE, ppe="hood")
    return model, handle


def _fresh(worn):
    model, handle = worn
    data = mujoco.MjData(model)
    handle.reset(model, data)
    return model, handle, data


def _face_geoms(model, handle) -> list[int]:
    """The head's collision geoms below the sellion: cheeks, jaw and nose (not the cranium)."""
    head = handle.human.bodies["head"]
    data = mujoco.MjData(model)
    handle.reset(model, data)
    R, p = data.xmat[head].reshape(3, 3), data.xpos[head]
    sellion = R.T @ (data.site("human/sellion").xpos - p)
    return [
        g
        for g in range(model.ngeom)
        if model.geom_bodyid[g] == head
        and model.geom_group[g] == 3
        and (R.T @ (data.geom_xpos[g] - p))[2] < sellion[2]
    ]


def _face_clearance(model, data, item_geoms, face) -> float:
    """Smallest distance between the hood and the face [m] (mj_geomDistance, up to 0.2 m)."""
    fromto = np.zeros(6)
    return min(
        mujoco.mj_geomDistance(model, data, int(a), int(b), 0.2, fromto)
        for a in item_geoms
        for b in face
    )


def _touches(model, data, geoms_a, geoms_b) -> bool:
    a, b = set(map(int, geoms_a)), set(map(int, geoms_b))
    return any(
        (c.geom1 in a and c.geom2 in b) or (c.geom2 in a and c.geom1 in b)
        for c in data.contact[: data.ncon]
    )


def _relative(data, body: int, anchor: int) -> np.ndarray:
    R = data.xmat[anchor].reshape(3, 3)
    return R.T @ (data.xpos[body] - data.xpos[anchor])


def _move(model, handle, data, seconds: float, posture=None) -> dict:
    """Simulates the person holding still or moving slowly (joint -> angle [rad], reached
    linearly over the run); returns the worst slip of the dome relative to the head and of
    the cape relative to the torso [m], the worst penetration [m], face contacts and the
    smallest face clearance [m], and the last state."""
    item, reader = handle.ppe_item, PpeStateReader(model, handle)
    head, torso = handle.human.bodies["head"], handle.human.bodies["torso"]
    dome, cape = item.bodies[0], model.body(f"ppe/{CAPE}").id
    face = _face_geoms(model, handle)
    start = _relative(data, dome, head), _relative(data, cape, torso)
    targets = {
        handle.human.actuators[handle.human.joint_names.index(j)]: v
        for j, v in (posture or {}).items()
    }
    out = {"slip": 0.0, "cape_slip": 0.0, "penetration": 0.0, "face_contact": False}
    out["face_clearance"] = _face_clearance(model, data, item.geoms, face)
    steps = round(seconds / model.opt.timestep)
    for k in range(steps):
        for actuator, value in targets.items():
            data.ctrl[actuator] = value * (k + 1) / steps
        mujoco.mj_step(model, data)
        state = reader.read(model, data)
        out["penetration"] = max(out["penetration"], state.penetration)
        out["slip"] = max(out["slip"], np.linalg.norm(_relative(data, dome, head) - start[0]))
        out["cape_slip"] = max(
            out["cape_slip"], np.linalg.norm(_relative(data, cape, torso) - start[1])
        )
        out["face_contact"] |= _touches(model, data, item.geoms, face)
        if k % 50 == 0:
            clearance = _face_clearance(model, data, item.geoms, face)
            out["face_clearance"] = min(out["face_clearance"], clearance)
    check_warnings(data)
    out["state"] = reader.read(model, data)
    return out


def _lowest_point(model, data, geoms) -> float:
    """Lowest corner of the geoms' bounding boxes [m] (world z)."""
    corners = np.array(list(itertools.product((-1.0, 1.0), repeat=3)))
    lowest = np.inf
    for g in geoms:
        local = model.geom_aabb[g, :3] + corners * model.geom_aabb[g, 3:]
        world = local @ data.geom_xmat[g].reshape(3, 3).T + data.geom_xpos[g]
        lowest = min(lowest, float(world[:, 2].min()))
    return lowest


def _plan_arm(ik, arm, targets, seeds):
    """Joint path through tool targets (4x4 each), solved from the last back to the first.

    The far end of a long lift is the hard pose; walking back from a solution
    there keeps the arm on one branch all the way (Baxter's IK from its home
    pose lands on branches that hit joint limits part-way up). The gripper is
    symmetric about its approach axis, so the targets may also be turned half
    a turn about it.
    """
    half_turn = np.diag([-1.0, -1.0, 1.0, 1.0])
    for seed, turn in itertools.product(seeds, (np.eye(4), half_turn)):
        turned = [T @ turn for T in targets]
        end = ik.solve(arm, turned[-1], q_init=seed, max_iterations=500)
        if not end.converged:
            continue
        path = [end.q]
        for T in turned[-2::-1]:
            step = ik.solve(arm, T, q_init=path[-1])
            if step.position_error > 0.002:
                break
            path.append(step.q)
        else:
            return path[::-1]
    raise AssertionError(f"no IK path for the {arm} arm")


def pull_off_with_two_robot_arms(
    model, handle, data, grasps, waypoints, seconds_per_m=8.0, watch=()
):
    """Grasps one site with each robot gripper (``grasps``: arm -> site), then moves both
    tools together through ``waypoints`` (offsets from the grasp positions in the world
    frame [m]), each tool keeping its orientation, so that the grasped part moves rigidly.

    Returns (time of the last contact with the person [s] or None, whether the item touched
    any of the ``watch`` geoms, the final state).
    """
    ik = ArmIK({a: ids.tool for a, ids in handle.arms.items()})
    limits = arm_joint_limits(ik.model, "left")
    rng = np.random.default_rng(0)
    seeds = [None] + [
        limits[:, 0] + (limits[:, 1] - limits[:, 0]) * rng.uniform(0.2, 0.8, 7) for _ in range(20)
    ]
    offsets = [np.zeros(3)]
    for a, b in itertools.pairwise([np.zeros(3), *map(np.asarray, waypoints)]):
        n = max(2, int(np.linalg.norm(b - a) / 0.005))
        offsets += [a + s * (b - a) for s in np.linspace(0.0, 1.0, n)[1:]]
    paths = {}
    for arm, site in grasps.items():
        T0 = site_pose(data, handle.ppe_item.grasp_sites[site])
        targets = []
        for offset in offsets:
            T = T0.copy()
            T[:3, 3] += offset
            targets.append(T)
        paths[arm] = _plan_arm(ik, arm, targets, seeds)
    for arm, site in grasps.items():
        set_arm(model, data, handle, arm, paths[arm][0])
        grasp(data, f"robot/{arm}", site)
    reader = PpeStateReader(model, handle)
    steps_per_point = max(1, round(0.005 * seconds_per_m / model.opt.timestep))
    last_touch, watched = None, False
    for k in range(len(offsets) + 100):
        for arm in grasps:
            data.ctrl[handle.arms[arm].actuators] = paths[arm][min(k, len(offsets) - 1)]
        for _ in range(steps_per_point):
            mujoco.mj_step(model, data)
            if reader.read(model, data).on_body:
                last_touch = data.time
            watched |= _touches(model, data, handle.ppe_item.geoms, watch)
    check_warnings(data)
    return last_touch, watched, reader.read(model, data)


def test_builds_a_hood_fitted_to_the_subject(worn):
    model, handle, data = _fresh(worn)
    item = handle.ppe_item
    assert model.body(item.bodies[0]).name == "ppe/hood"
    assert {model.body(b).name for b in item.bodies} == {"ppe/hood", f"ppe/{CAPE}"}
    assert set(item.grasp_sites) == {"crown", "crown_left", "crown_right", "fringe_left",
                                     "fringe_right", "hem_left", "hem_right"}
    assert set(item.joints) == {SLACK, BALL} and not item.ties
    # 40-80 g (the typical range).
    mass = sum(model.body_mass[b] for b in item.bodies)
    assert mass == pytest.approx(MASS) and 0.04 <= mass <= 0.08
    # The cape's ball joint sits at the head joint, where the neck bends.
    cape = model.body(f"ppe/{CAPE}").id
    head = handle.human.bodies["head"]
    assert np.linalg.norm(data.xpos[cape] - data.xpos[head]) < 0.001
    # The fringe sites are at the front of the fringe, low on the chest, the
    # crown on top of the head.
    vertex = data.site("human/vertex").xpos
    crown = data.site_xpos[item.grasp_sites["crown"]]
    assert abs(crown[2] - vertex[2]) < 0.03
    for site in ("fringe_left", "fringe_right"):
        assert data.site_xpos[item.grasp_sites[site]][2] < data.xpos[head][2] - 0.08
    # The crown pinches: mirror images behind the vertex, left on the left,
    # above the ears, CROWN_STANDOFF off the dome (1 mm).
    R = data.xmat[head].reshape(3, 3)
    left, right = (R.T @ (data.site_xpos[item.grasp_sites[s]] - data.xpos[head])
                   for s in ("crown_left", "crown_right"))
    np.testing.assert_allclose(left * [1, -1, 1], right, atol=1e-3)
    assert left[1] > 0.03 and left[0] < (R.T @ (vertex - data.xpos[head]))[0]
    assert left[2] > (R.T @ (vertex - data.xpos[head]))[2] - 0.08


def test_worn_at_rest_and_standing(worn):
    model, handle, data = _fresh(worn)
    run = _move(model, handle, data, 2.0)
    assert run["state"].touching == {"head", "torso"}
    assert run["penetration"] <= 0.002  # the bound [m]
    assert run["slip"] < 0.005  # [m] dome relative to the head (the anchor)
    assert run["cape_slip"] < 0.005  # [m] cape relative to the torso


def test_stays_on_while_the_person_moves_slowly(worn):
    model, handle, data = _fresh(worn)
    run = _move(model, handle, data, 2.0, SLOW_MOTION)
    assert run["state"].touching == {"head", "torso"}
    assert run["penetration"] <= 0.002
    assert run["slip"] < 0.005 and run["cape_slip"] < 0.005


def test_does_not_touch_the_face(worn):
    model, handle, data = _fresh(worn)
    face = _face_geoms(model, handle)
    assert len(face) == 5  # cheekbones, jaw, the jaw's two sides, nose
    assert _face_clearance(model, data, handle.ppe_item.geoms, face) > 0.008
    run = _move(model, handle, data, 2.0, SLOW_MOTION)
    assert not run["face_contact"]
    assert run["face_clearance"] > 0.005  # [m], also with the head bent forward


def test_two_grippers_lift_it_off_by_the_fringe(worn):
    model, handle, data = _fresh(worn)
    assert {ids.tool for ids in handle.arms.values()} == {"gripper"}
    item = handle.ppe_item
    vertex = data.site("human/vertex").xpos[2]
    # Straight up until the whole hood is above the head, then forward.
    up = vertex - _lowest_point(model, data, item.geoms) + 0.03
    face = _face_geoms(model, handle)
    last_touch, face_touched, state = pull_off_with_two_robot_arms(
        model, handle, data, FRINGE_GRASPS, [(0.0, 0.0, up), (-0.08, 0.0, up + 0.03)], watch=face
    )
    assert state.off_body and state.held_by == {"robot/left", "robot/right"}
    assert last_touch is not None and not face_touched
    assert _lowest_point(model, data, item.geoms) > vertex  # clear of the head
    assert np.isfinite(data.qpos).all()


def test_refuses_shoulders_too_narrow_for_the_cape():
    subject = parse_subject("p5-female")
    narrow = dataclasses.replace(subject, shoulder_breadth=0.26)
    with pytest.raises(ModelError, match="shoulders"):
        build_hood(narrow)


def test_worn_until_lifted_clear_of_the_crown(worn):
    # Raised off the skin, the hood still surrounds the head (touching
    # nothing); once its lowest point is above the crown it is off.
    model, handle, data = _fresh(worn)
    mujoco.mj_forward(model, data)
    reader = PpeStateReader(model, handle)
    assert reader.read(model, data).surrounds == {"head", "torso"}
    item = handle.ppe_item
    free, z0 = item.free_qpos, data.qpos[item.free_qpos + 2]
    vertex = data.site("human/vertex").xpos[2]
    clear = vertex - _lowest_point(model, data, item.geoms)
    for lift, around in ((0.03, True), (0.5 * clear, True), (clear + 0.01, False)):
        data.qpos[free + 2] = z0 + lift
        mujoco.mj_forward(model, data)
        state = reader.read(model, data)
        assert ("head" in state.surrounds) == around, lift
        assert state.on_body == bool(state.touching or around), lift
    assert not state.on_body
