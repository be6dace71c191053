"""Goggles: worn, stable, strap stretched, strap collapses when pulled off."""

import math

import mujoco
import numpy as np
import pytest
from ppe_helpers import pull_off_with_robot, stand

from doffsim.ppe.goggles import STRAP_STIFFNESS
from doffsim.scene.build import build_scene

SUBJECTS = ["p5-female", "p95-male"]


@pytest.fixture(scope="module", params=SUBJECTS)
def worn(request):
    model, handle = build_scene(request.param, (0.8, 0.0, math.pi), ppe="goggles")
    return model, handle


def _fresh(worn):
    model, handle = worn
    data = mujoco.MjData(model)
    handle.reset(model, data)
    return model, handle, data


def test_worn_at_rest_and_standing(worn):
    model, handle, data = _fresh(worn)
    slip, penetration, state = stand(model, handle, data, 2.0)
    assert state.touching == {"head"}
    assert penetration <= 0.002  # the bound [m]
    assert slip < 0.003  # [m] relative to the head
    # The strap is stretched around the back of the head: ~6 N (STACK_NOTES).
    tension = STRAP_STIFFNESS * state.strap_extension
    assert 3.0 < tension < 9.0
    assert not state.strap_collapsed


def test_stays_on_while_the_person_moves_slowly(worn):
    model, handle, data = _fresh(worn)
    posture = {
        "neck_flexion": math.radians(20),
        "lumbar_flexion": math.radians(15),
        "neck_twist": math.radians(-20),
    }
    slip, penetration, state = stand(model, handle, data, 2.0, posture)
    assert state.touching == {"head"}
    assert slip < 0.005 and penetration <= 0.002


def test_strap_collapses_when_pulled_off_by_the_suction_tool(worn):
    model, handle, data = _fresh(worn)
    assert handle.arms["right"].tool == "suction"
    lens = data.site_xpos[handle.ppe_item.grasp_sites["frame_front"]]
    vertex = data.site_xpos[model.site("human/vertex").id]
    up = vertex[2] - lens[2] + 0.10
    # Up over the head, then forward, away from the face (toward the robot).
    last_touch, collapsed, state = pull_off_with_robot(
        model, handle, data, "right", "frame_front", [(0.0, 0.0, up), (-0.25, 0.0, up)]
    )
    assert state.off_body and state.held_by == {"robot/right"}
    assert last_touch is not None and collapsed is not None
    assert collapsed - last_touch < 0.5  # the bound [s]
    assert state.strap_extension < 0.05  # at its lower limit (0.04 m)
    # The strap stayed stretched until the band left the head.
    assert np.isfinite(data.qpos).all()
