"""PPE infrastructure on a synthetic item: wearing, mounts, ties, grasp refusal."""

import dataclasses
import math
from types import MappingProxyType

import mujoco
import numpy as np
import pytest

import doffsim.scene.build
from doffsim.errors import InvalidValueError, UnknownNameError
from doffsim.human.anthropometry import Anthropometry, parse_subject
from doffsim.ppe import build_ppe, person_ties
from doffsim.ppe.fitting import HumanSurface
from doffsim.ppe.item import Mount, PpeDesign, Tie, box_inertia, new_item_spec, pose
from doffsim.ppe.state import PpeStateReader
from doffsim.ppe.ties import TieMonitor
from doffsim.scene.grasp import GraspError, grasp, held_by, release

THRESHOLD = 20.0  # [N]


def _badge(anthropometry):
    """A 50 g badge tied to the chest, and a cuff that rides on the left forearm."""
    surface = HumanSurface(anthropometry)
    spec, classes = new_item_spec("apron")
    chest = surface.cast("torso", [0.5, 0.0, 0.35], [-1.0, 0.0, 0.0])
    body = spec.worldbody.add_body(name="apron")
    body.add_freejoint()
    body.add_geom(
        default=classes.collision, type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.005, 0.03, 0.02]
    )
    body.explicitinertial = True
    body.mass = 0.05
    body.inertia = box_inertia(0.05, [0.01, 0.06, 0.04])
    body.add_site(name="badge_grip", pos=[0.005, 0, 0], size=[0.005, 0, 0])
    cuff = spec.worldbody.add_body(name="cuff")
    cuff.add_joint(
        name="cuff_slide",
        type=mujoco.mjtJoint.mjJNT_SLIDE,
        axis=[0, 0, -1],
        range=[0, 0.3],
        damping=2.0,
        frictionloss=2.0,
    )
    cuff.add_geom(default=classes.visual, type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.05, 0.03])
    cuff.explicitinertial = True
    cuff.mass = 0.02
    cuff.inertia = [1e-5, 1e-5, 1e-5]
    return PpeDesign(
        name="apron",
        spec=spec,
        anchor="torso",
        T_anchor_item=pose(chest + np.array([0.015, 0.0, 0.0])),  # 1 cm off the chest
        joint_qpos=MappingProxyType({"cuff_slide": 0.0}),
        grasp_sites=MappingProxyType({"badge_grip": "hand"}),
        ties=(Tie("badge_pin", "apron", "human/torso", (0.0, 0.0, 0.0), THRESHOLD),),
        mounts=(Mount("cuff", "left_forearm", pose(np.array([0.0, 0.0, -0.1]))),),
    )


@pytest.fixture()
def scene(monkeypatch):
    monkeypatch.setattr(doffsim.scene.build, "build_ppe", lambda name, a: _badge(a))
    model, handle = doffsim.scene.build.build_scene("p50-male", (0.8, 0.0, math.pi), ppe="apron")
    data = mujoco.MjData(model)
    handle.reset(model, data)
    return model, handle, data


def _push(model, handle, data, force, seconds=0.3):
    monitor = TieMonitor(model, handle)
    body = handle.ppe_item.bodies[0]
    released = []
    for _ in range(round(seconds / model.opt.timestep)):
        data.xfrc_applied[body, :3] = force
        mujoco.mj_step(model, data)
        released += monitor.update(model, data)
    return released, monitor


def test_item_is_worn_at_its_pose_and_tied(scene):
    model, handle, data = scene
    item = handle.ppe_item
    assert item.ties["badge_pin"] >= 0 and data.eq_active[item.ties["badge_pin"]]
    mujoco.mj_forward(model, data)
    # The tie holds the badge where it is worn: at rest under its weight a
    # connect stretches a few mm at most (STACK_NOTES.md: 3-5 mm under load).
    rows = [
        i
        for i in range(data.nefc)
        if data.efc_type[i] == mujoco.mjtConstraint.mjCNSTR_EQUALITY
        and data.efc_id[i] == item.ties["badge_pin"]
    ]
    assert np.abs(data.efc_pos[rows]).max() < 3e-3
    state = PpeStateReader(model, handle).read(model, data)
    assert state.released_ties == frozenset()


def test_tie_holds_below_and_releases_above_threshold(scene):
    model, handle, data = scene
    released, monitor = _push(model, handle, data, [0.5 * THRESHOLD, 0.0, 0.0])
    assert released == [] and data.eq_active[handle.ppe_item.ties["badge_pin"]]
    assert 0.4 * THRESHOLD < monitor.peak[0] < THRESHOLD
    released, _ = _push(model, handle, data, [2.0 * THRESHOLD, 0.0, 0.0])
    assert released == ["badge_pin"]
    state = PpeStateReader(model, handle).read(model, data)
    assert state.released_ties == {"badge_pin"}


def test_a_tie_to_a_part_the_person_carries_ties_the_item_to_them(monkeypatch):
    # The badge tied to the cuff on the forearm (like a coverall's shell to
    # the sleeve on the arm) is tied to the forearm; once released, to nothing.
    def design(anthropometry):
        seam = Tie("cuff_seam", "apron", "ppe/cuff", (0.0, 0.0, 0.0), THRESHOLD)
        return dataclasses.replace(_badge(anthropometry), ties=(seam,))

    monkeypatch.setattr(doffsim.scene.build, "build_ppe", lambda name, a: design(a))
    model, handle = doffsim.scene.build.build_scene("p50-male", (0.8, 0.0, math.pi), ppe="apron")
    data = mujoco.MjData(model)
    handle.reset(model, data)
    mujoco.mj_forward(model, data)
    reader = PpeStateReader(model, handle)
    assert reader.read(model, data).tied_to == {"left_forearm"}
    data.eq_active[handle.ppe_item.ties["cuff_seam"]] = 0
    mujoco.mj_forward(model, data)
    state = reader.read(model, data)
    assert state.tied_to == frozenset() and state.released_ties == {"cuff_seam"}


def test_person_ties_are_those_to_human_bodies():
    subject = parse_subject("p50-male")
    assert person_ties(build_ppe("apron", subject)) == {"neck_loop", "waist_tie"}
    # The coverall's zipper joins its front halves, its sleeve seams the
    # sleeves to the shell: none fastens it to the person directly.
    assert person_ties(build_ppe("coverall", subject)) == frozenset()
    assert person_ties(build_ppe("goggles", subject)) == frozenset()
    with pytest.raises(InvalidValueError, match="Valid: apron"):
        build_ppe("gown", subject)


def test_mounted_part_rides_on_the_forearm(scene):
    model, handle, data = scene
    cuff = model.body("ppe/cuff").id
    forearm = handle.human.bodies["left_forearm"]
    assert model.body_parentid[cuff] == forearm
    actuator = handle.human.actuators[handle.human.joint_names.index("left_elbow_flexion")]
    data.ctrl[actuator] = 1.0
    for _ in range(500):
        mujoco.mj_step(model, data)
    relative = data.xmat[forearm].reshape(3, 3).T @ (data.xpos[cuff] - data.xpos[forearm])
    # On the forearm's axis exactly (the slide is its only freedom), and still
    # on the forearm: it moved at most 2 cm along it while the elbow bent.
    np.testing.assert_allclose(relative[:2], [0.0, 0.0], atol=1e-9)
    assert relative[2] == pytest.approx(-0.1, abs=0.02)


def test_grasp_is_refused_when_far_and_welds_when_near(scene):
    model, _handle, data = scene
    with pytest.raises(GraspError, match=r"human/left is .* from ppe/badge_grip"):
        grasp(data, "human/left", "badge_grip")
    with pytest.raises(UnknownNameError, match="badge_grip"):
        grasp(data, "human/left", "no_such_site")
    with pytest.raises(UnknownNameError, match="robot/left"):
        grasp(data, "octopus", "badge_grip")
    # Within reach (a generous limit), the weld switches on without a jump.
    eq = grasp(data, "human/left", "badge_grip", max_distance=2.0)
    mujoco.mj_forward(model, data)
    rows = [
        i
        for i in range(data.nefc)
        if data.efc_type[i] == mujoco.mjtConstraint.mjCNSTR_EQUALITY and data.efc_id[i] == eq
    ]
    assert len(rows) == 6 and np.abs(data.efc_pos[rows]).max() < 1e-9
    assert held_by(data, "human/left") == ["ppe/apron"]
    assert release(data, "human/left") == [eq]
    assert held_by(data, "human/left") == []


def test_anthropometry_passes_through():
    a = Anthropometry.from_percentile(5, "female")
    design = _badge(a)
    assert design.anchor == "torso" and design.ties[0].threshold == THRESHOLD


def test_a_decomposition_writes_nothing_to_the_terminal(tmp_path, monkeypatch, capfd):
    """A first run builds the hull cache without CoACD's own log over the progress bar."""
    import trimesh

    from doffsim.ppe.meshes import decompose

    monkeypatch.setenv("DOFFSIM_CACHE", str(tmp_path))
    part = decompose(trimesh.creation.annulus(0.05, 0.1, 0.05))
    assert part.hulls and list((tmp_path / "hulls").glob("*.npz"))  # decomposed, not loaded
    out, err = capfd.readouterr()
    assert "CoACD" not in out + err and out == ""
