"""Face shield: worn clear of the face, stable, strap stretched, strap collapses when pulled off."""

import math

import mujoco
import numpy as np
import pytest
from ppe_helpers import pull_off_with_robot, stand

from doffsim.errors import ModelError
from doffsim.human.anthropometry import parse_subject
from doffsim.ppe import faceshield
from doffsim.ppe.faceshield import (
    MODEL_THICKNESS,
    REF_SHAPE,
    STRAP_STIFFNESS,
    visor_grid,
    visor_shell,
)
from doffsim.ppe.state import PpeStateReader
from doffsim.scene.build import build_scene
from doffsim.scene.grasp import GraspError, grasp
from doffsim.scene.simulate import check_warnings

SUBJECTS = ["p5-female", "p95-male"]
#: The least distance the issue allows between the visor and the face [m].
VISOR_CLEARANCE = 0.005


@pytest.fixture(scope="module", params=SUBJECTS)
def worn(request):
    model, handle = build_scene(request.param, (0.8, 0.0, math.pi), ppe="faceshield")
    return model, handle


def _fresh(worn):
    model, handle = worn
    data = mujoco.MjData(model)
    handle.reset(model, data)
    return model, handle, data


def _visor_geoms(model, handle):
    return [g for g in handle.ppe_item.geoms if model.geom(g).name.startswith("ppe/visor_hull")]


def _person_geoms(model, handle):
    """The head's and the torso's (neck, chest) collision geoms."""
    bodies = {handle.human.bodies["head"], handle.human.bodies["torso"]}
    return [
        g
        for g in range(model.ngeom)
        if model.geom_bodyid[g] in bodies and (model.geom_contype[g] or model.geom_conaffinity[g])
    ]


def _visor_to_person(model, data, handle) -> float:
    """Least distance between a visor hull and the head or torso [m] (mj_geomDistance)."""
    fromto = np.zeros(6)
    return min(
        mujoco.mj_geomDistance(model, data, v, p, 0.1, fromto)
        for v in _visor_geoms(model, handle)
        for p in _person_geoms(model, handle)
    )


def _move_head(model, handle, data, seconds=2.0):
    """Slowly bows the head 20° while turning it to +20°, then to -20° (neck twist).

    Returns (worst slip relative to the head [m], worst penetration [m], every
    body part touched, the number of steps in which the visor touched the person).
    """
    human, item = handle.human, handle.ppe_item
    flexion = human.actuators[human.joint_names.index("neck_flexion")]
    twist = human.actuators[human.joint_names.index("neck_twist")]
    reader = PpeStateReader(model, handle)
    visor = set(_visor_geoms(model, handle))
    root, head = item.bodies[0], item.anchor_body

    def relative():
        return data.xmat[head].reshape(3, 3).T @ (data.xpos[root] - data.xpos[head])

    start, slip, penetration, touched, visor_steps = relative(), 0.0, 0.0, set(), 0
    steps = round(seconds / model.opt.timestep)
    for k in range(steps):
        s = (k + 1) / steps
        data.ctrl[flexion] = math.radians(20) * min(1.0, 2 * s)
        data.ctrl[twist] = math.radians(20) * (2 * s if s < 0.5 else 3 - 4 * s)
        mujoco.mj_step(model, data)
        state = reader.read(model, data)
        touched |= state.touching
        penetration = max(penetration, state.penetration)
        slip = max(slip, float(np.linalg.norm(relative() - start)))
        geoms = {int(g) for c in data.contact[: data.ncon] for g in (c.geom1, c.geom2)}
        visor_steps += bool(geoms & visor)
    check_warnings(data)
    return slip, penetration, touched, visor_steps


def test_the_visor_is_a_closed_shell_curved_in_width_and_height():
    mesh = visor_shell(REF_SHAPE, MODEL_THICKNESS)
    assert mesh.is_watertight and mesh.is_volume
    # The size: ~0.3 m of arc at the top, 0.2-0.23 m tall.
    assert 0.28 < 2 * REF_SHAPE.half_angle * REF_SHAPE.radius < 0.32
    assert 0.20 <= -mesh.bounds[0, 2] <= 0.23
    # Curved in height: the middle line of the outer face flares forward
    # going down and bows off its chord (a straight cone would not).
    profile = visor_grid(REF_SHAPE, 0.0, 32, 12)[:, 16]  # top to bottom
    x, z = profile[:, 0], profile[:, 2]
    assert np.all(np.diff(x) > 0)
    chord = np.interp(z, [z[-1], z[0]], [x[-1], x[0]])
    assert np.max(chord - x) > 0.003  # [m]
    assert mesh.bounds[1, 0] == pytest.approx(x[-1])  # the mesh's foremost point


def test_worn_at_rest_and_standing(worn):
    model, handle, data = _fresh(worn)
    slip, penetration, state = stand(model, handle, data, 2.0)
    assert state.touching == {"head"}
    assert penetration <= 0.002  # the bound [m]
    assert slip < 0.005  # [m] relative to the head
    # The elastic is stretched around the back of the head.
    tension = STRAP_STIFFNESS * state.strap_extension
    assert 3.0 < tension < 9.0  # [N], the range
    assert not state.strap_collapsed
    mass = model.body_subtreemass[handle.ppe_item.bodies[0]]
    assert 0.030 <= mass <= 0.060  # [kg], typical disposable face shields


def test_the_visor_stands_off_the_nose_and_chin(worn):
    model, handle, data = _fresh(worn)
    for _ in range(50):  # 0.1 s at rest: the pads seat on the forehead
        mujoco.mj_step(model, data)
    assert len(_visor_geoms(model, handle)) > 1  # coacd hulls, not one convex blob
    assert _visor_to_person(model, data, handle) >= VISOR_CLEARANCE
    # The six brow pads and the band touch the head, nothing else does.
    touching = {
        model.geom(int(g)).name
        for c in data.contact[: data.ncon]
        for g in (c.geom1, c.geom2)
        if int(g) in handle.ppe_item.geoms
    }
    assert touching == {f"ppe/pad{i}" for i in range(1, 7)} | {"ppe/band"}


def test_stays_on_while_the_head_bows_and_turns(worn):
    model, handle, data = _fresh(worn)
    slip, penetration, touched, visor_steps = _move_head(model, handle, data)
    assert touched == {"head"}
    assert slip < 0.005 and penetration <= 0.002  # [m]
    assert visor_steps == 0  # the visor never touched the person


def test_strap_collapses_when_pulled_off_by_the_suction_tool(worn):
    model, handle, data = _fresh(worn)
    assert handle.arms["right"].tool == "suction"
    strap = data.xpos[model.body("ppe/strap").id]
    vertex = data.site_xpos[model.site("human/vertex").id]
    # Up until the strap's ends are 12 cm over the crown (the elastic goes
    # over the head), then forward, away from the face. Baxter reaches only
    # ~5 cm toward itself with the cup facing the person at these heights.
    up = vertex[2] - strap[2] + 0.12
    last_touch, collapsed, state = pull_off_with_robot(
        model, handle, data, "right", "visor_lip", [(0.0, 0.0, up), (-0.05, 0.0, up)]
    )
    assert state.off_body and state.held_by == {"robot/right"}
    assert last_touch is not None and collapsed is not None
    assert collapsed - last_touch < 0.5  # the bound [s]
    assert state.strap_extension < 0.045  # at its lower limit (0.04 m)
    assert np.isfinite(data.qpos).all()


def test_a_hand_at_its_side_cannot_grasp_the_headband(worn):
    model, handle, data = _fresh(worn)
    mujoco.mj_forward(model, data)
    hand = data.site_xpos[handle.human.grasp_sites["right"]]
    band = data.site_xpos[handle.ppe_item.grasp_sites["headband_back"]]
    assert band[2] - hand[2] > 0.5  # [m]: the hand hangs at the side
    with pytest.raises(GraspError, match="headband_back"):
        grasp(data, "human/right", "headband_back")
    assert not data.eq_active[handle.welds[("human/right", "headband_back")]]


def test_fitting_fails_clearly_when_the_brow_pad_would_be_too_thick(monkeypatch):
    monkeypatch.setattr(faceshield, "MAX_FOAM", 0.010)  # [m], thinner than any fit
    with pytest.raises(ModelError, match="brow pad"):
        faceshield.build_faceshield(parse_subject("p50-female"))
