"""The doffing scene: composition, stance, handle, stepping without warnings."""

import math

import mujoco
import numpy as np
import pytest

from doffsim.context import SCENE_CAPACITY, RunContext, context_or_new
from doffsim.errors import DoffsimError, InvalidValueError, UnknownNameError
from doffsim.human import names as human_names
from doffsim.human.anthropometry import Anthropometry, parse_subject
from doffsim.robot import names as robot_names
from doffsim.scene.build import build_scene, build_scene_spec
from doffsim.scene.names import HUMAN_PREFIX
from doffsim.scene.simulate import step_checked, warning_counts
from doffsim.stance import Stance

SUBJECTS = [f"p{p}-{sex}" for sex in ("female", "male") for p in (5, 50, 95)]


@pytest.mark.parametrize("subject", SUBJECTS)
def test_every_subject_steps_two_seconds_without_warnings(subject):
    """2 s under bounded random servo targets (new targets every 0.1 s)."""
    model, handle = build_scene(subject, (0.8, 0.0, math.pi))
    data = mujoco.MjData(model)
    handle.reset(model, data)
    rng = np.random.default_rng(0)
    lo, hi = model.actuator_ctrlrange.T
    steps_per_target = round(0.1 / model.opt.timestep)
    for _ in range(20):
        data.ctrl[:] = np.clip(
            handle.home_ctrl + 0.15 * (hi - lo) * rng.uniform(-1, 1, model.nu), lo, hi
        )
        step_checked(model, data, steps_per_target)
    assert data.time == pytest.approx(2.0)
    assert warning_counts(data) == {}
    assert np.isfinite(data.qpos).all()


def test_stance_places_the_feet_frame():
    stance = Stance(0.9, -0.2, 2.5)
    model, handle = build_scene("p50-male", stance)
    data = mujoco.MjData(model)
    handle.reset(model, data)
    base = data.site_xpos[handle.base_site]
    feet = data.site_xpos[handle.human.stance_site]
    np.testing.assert_allclose(feet[:2] - base[:2], [0.9, -0.2], atol=1e-9)
    assert feet[2] == pytest.approx(0.0)  # on the floor
    forward = data.site_xmat[handle.human.stance_site].reshape(3, 3)[:, 0]
    assert math.atan2(forward[1], forward[0]) == pytest.approx(2.5)


def test_person_faces_the_robot_at_theta_pi():
    model, handle = build_scene("p50-female", "0.8,0,3.14159265")
    data = mujoco.MjData(model)
    handle.reset(model, data)
    nose = data.site_xpos[handle.human.face_sites[human_names.FACE_POINTS.index("nose_tip")]]
    ear = data.site_xpos[handle.human.face_sites[human_names.FACE_POINTS.index("ear_left")]]
    assert nose[0] < ear[0]  # the nose points toward the robot (-x)


def test_home_keyframe_and_rest():
    model, handle = build_scene("p95-male", (0.85, 0.1, math.pi))
    key = model.key("home")
    np.testing.assert_array_equal(key.qpos, handle.home_qpos)
    data = mujoco.MjData(model)
    handle.reset(model, data)
    assert data.ncon == 0  # nobody touches anybody at home
    step_checked(model, data, 1000)
    np.testing.assert_allclose(data.qpos, handle.home_qpos, atol=2e-3)


def test_handle_ids_point_at_the_named_things():
    model, handle = build_scene("p50-female", (0.8, 0.0, math.pi), tools={"right": "suction"})
    for arm, ids in handle.arms.items():
        assert [model.joint(j).name for j in ids.joints] == list(robot_names.arm_joints(arm))
        assert [model.actuator(a).name for a in ids.actuators] == list(robot_names.arm_joints(arm))
        assert model.site(ids.tool_site).name == robot_names.tool_site(arm)
        np.testing.assert_array_equal(ids.qpos, model.jnt_qposadr[ids.joints])
    assert handle.arms["right"].tool == "suction" and handle.arms["right"].finger_qpos.size == 0
    assert handle.arms["left"].finger_qpos.size == 2
    assert [model.joint(j).name for j in handle.human.joints] == [
        HUMAN_PREFIX + n for n in human_names.JOINTS
    ]
    assert [model.site(s).name for s in handle.human.face_sites] == [
        HUMAN_PREFIX + n for n in human_names.FACE_POINTS
    ]
    assert model.body(handle.human.bodies["head"]).name == HUMAN_PREFIX + "head"
    assert model.site(handle.human.grasp_sites["left"]).name == HUMAN_PREFIX + "left_hand_grasp"
    with pytest.raises(ValueError):
        handle.home_qpos[0] = 1.0  # read-only


def test_tools_follow_the_thesis_table():
    """Table 7.1: suction for the goggles and face shield, two grippers otherwise."""

    from doffsim.scene.tasks import TASK_TOOLS

    assert sorted(TASK_TOOLS["goggles"].values()) == ["gripper", "suction"]
    assert sorted(TASK_TOOLS["faceshield"].values()) == ["gripper", "suction"]
    for task in ("apron", "hood", "coverall"):
        assert set(TASK_TOOLS[task].values()) == {"gripper"}


def test_spec_can_be_inspected_before_compiling():
    spec = build_scene_spec("p50-female", (0.8, 0.0, math.pi))
    assert isinstance(spec, mujoco.MjSpec)
    assert spec.body(HUMAN_PREFIX + "head") is not None
    assert spec.body("left_upper_shoulder") is not None


@pytest.mark.parametrize(
    ("stance", "match"),
    [
        ((0.3, 0.0, math.pi), "pedestal"),
        ((0.0, 0.0, 0.0), "pedestal"),
        ((5.0, 0.0, 0.0), "within 3.0 m"),
        ((float("nan"), 0.0, 0.0), "finite"),
        ((0.8, 0.0), "three finite"),
        ("0.8,zero,3", "three numbers"),
        (None, "three numbers"),
    ],
)
def test_bad_stances_raise(stance, match):
    with pytest.raises(InvalidValueError, match=match):
        build_scene("p50-female", stance)


def test_stance_just_outside_the_pedestal_is_accepted():
    a = Anthropometry.from_percentile(95, "male")
    model, _ = build_scene(a, (0.417 + 0.8 * a.foot_length, 0.0, math.pi))
    assert model.nq > 0


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"subject": "p50-robot"}, InvalidValueError, "female, male"),
        ({"subject": 42}, InvalidValueError, "Anthropometry"),
        ({"ppe": "gown"}, InvalidValueError, "ppe"),
        ({"tools": {"left": "magnet"}}, UnknownNameError, "suction"),
    ],
)
def test_bad_scene_arguments(kwargs, error, match):
    args = {"subject": "p50-female", "stance": (0.8, 0.0, math.pi), **kwargs}
    with pytest.raises(error, match=match):
        build_scene(**args)
    assert issubclass(error, DoffsimError)


def test_a_context_scene_is_a_fresh_copy_of_the_same_model():
    args = ("p50-female", (1.0, 0.0, np.pi))
    fresh, _ = build_scene(*args, ppe="goggles")
    context = RunContext()
    first, handle = context.scene(*args, ppe="goggles")
    first.opt.timestep = 0.01  # a caller changing its own model...
    first.body_pos[1] += 1.0
    again, handle_again = context.scene(*args, ppe="goggles")
    assert again is not first and handle_again is handle  # the handle is immutable
    assert context.compiled == 1
    # ...changes nobody else's: the copy equals a scene compiled afresh.
    assert again.opt.timestep == fresh.opt.timestep != 0.01
    for field in ("body_pos", "geom_size", "qpos0", "key_qpos", "eq_data", "actuator_gainprm"):
        np.testing.assert_array_equal(getattr(again, field), getattr(fresh, field))
    runs = []
    for model in (again, fresh):
        data = mujoco.MjData(model)
        mujoco.mj_resetDataKeyframe(model, data, 0)
        for _ in range(50):
            mujoco.mj_step(model, data)
        runs.append(data.qpos.copy())
    np.testing.assert_array_equal(*runs)  # bit for bit
    # Other arguments are other scenes (-0.0 too); the kept ones stay bounded.
    context.scene("p50-female", (1.0, -0.0, np.pi), ppe="goggles")
    assert context.compiled == 2
    for k in range(SCENE_CAPACITY + 2):
        context.scene("p50-female", (1.0 + 0.01 * k, 0.0, np.pi))
    assert context.compiled == 2 + SCENE_CAPACITY + 2
    context.scene(*args, ppe="goggles")  # dropped as the least recently used
    assert context.compiled == 2 + SCENE_CAPACITY + 3


def test_every_build_compiles_afresh_and_contexts_do_not_share(monkeypatch):
    import doffsim.scene.build as scene_module

    settled, _ = build_scene("p50-female", (1.0, 0.0, np.pi), ppe="goggles")
    kept = RunContext()
    kept.scene("p50-female", (1.0, 0.0, np.pi), ppe="goggles")
    # A changed constant is seen by the next build and by a new context (nothing
    # is kept outside a context): the goggles' home pose is where they were left.
    monkeypatch.setattr(scene_module, "SETTLE_SECONDS", 0.0)
    unsettled, _ = build_scene("p50-female", (1.0, 0.0, np.pi), ppe="goggles")
    assert np.abs(settled.key_qpos - unsettled.key_qpos).max() > 1e-3
    other, _ = RunContext().scene("p50-female", (1.0, 0.0, np.pi), ppe="goggles")
    np.testing.assert_array_equal(other.key_qpos, unsettled.key_qpos)
    # The context that compiled before the change keeps what it compiled.
    same, _ = kept.scene("p50-female", (1.0, 0.0, np.pi), ppe="goggles")
    np.testing.assert_array_equal(same.key_qpos, settled.key_qpos)


def test_a_context_fits_each_item_once_and_hands_out_the_same_design():
    context = RunContext()
    design = context.ppe_design("apron", parse_subject("p50-male"))
    assert context.ppe_design("apron", parse_subject("p50-male")) is design
    assert context.person_ties("apron", parse_subject("p50-male")) == {"neck_loop", "waist_tie"}
    # Composing a scene copies the design's spec: the design can be used again.
    context.scene("p50-male", (0.8, 0.0, np.pi), ppe="apron")
    context.scene("p50-male", (0.9, 0.0, np.pi), ppe="apron")
    assert context.compiled == 2
    with pytest.raises(InvalidValueError, match="RunContext"):
        context_or_new("context")


@pytest.mark.parametrize("subject", ["p5-female", "p95-male"])
def test_the_item_name_tables_are_the_built_items(subject):
    # scene.tasks.ITEM_PARTS / ITEM_GRASP_SITES (what demonstrations and plans are
    # checked against) are the bodies and grasp sites doffsim.ppe builds.
    from doffsim.demo.subjects import subject_from_name
    from doffsim.ppe import PPE_ITEMS, build_ppe
    from doffsim.scene.tasks import ITEM_GRASP_SITES, ITEM_PARTS

    anthropometry = subject_from_name(subject).anthropometry
    assert set(ITEM_PARTS) == set(ITEM_GRASP_SITES) == set(PPE_ITEMS)
    for item in PPE_ITEMS:
        design = build_ppe(item, anthropometry)
        assert ITEM_PARTS[item] == tuple(b.name for b in design.spec.bodies)[1:]
        assert dict(ITEM_GRASP_SITES[item]) == dict(design.grasp_sites)
