"""The person's balance: centre of mass, support polygon, margin; the support motion keeps it."""

import math

import mujoco
import numpy as np
import pytest

from doffsim.context import RunContext
from doffsim.demo.generate import generate_demonstration
from doffsim.demo.subjects import simulated_subjects, subject_from_name
from doffsim.errors import InvalidValueError
from doffsim.human import names
from doffsim.human.anthropometry import ANKLE_FROM_HEEL_FRACTION
from doffsim.human.model import HIP_CENTRE_FRACTION, build_human
from doffsim.ik.feet import FEET, PlantedFeet, SupportPolygonLimit
from doffsim.ik.human_body import IK_BALANCE_MARGIN, BodyIK
from doffsim.metrics.balance import (
    BALANCE_MARGIN,
    FLOOR_CONTACT,
    BalanceError,
    BodyBalance,
    convex_hull,
    hull_signed_distance,
    signed_distance,
)
from doffsim.pipelines import support
from doffsim.pipelines.common import require_hold
from doffsim.process.processed import process_demonstration
from doffsim.study.config import NO_SUPPORT, StudyConfig

J = {name: i for i, name in enumerate(names.JOINTS)}
TILT = math.radians(15.0)


@pytest.fixture(scope="module")
def person():
    anthropometry = subject_from_name("p50-male").anthropometry
    model = build_human(anthropometry)
    return anthropometry, model, BodyBalance(model)


def _feet_rectangle(a):
    """The two soles' hull at the neutral posture, by hand (CCW from the back right)."""
    heel = -ANKLE_FROM_HEEL_FRACTION * a.foot_length
    toe = heel + a.foot_length
    side = HIP_CENTRE_FRACTION * a.hip_breadth + 0.5 * a.foot_breadth
    return np.array([[heel, -side], [toe, -side], [toe, side], [heel, side]])


def test_the_polygon_of_two_feet_is_the_hull_of_their_soles(person):
    a, model, balance = person
    _, polygon, _ = balance.at(np.zeros(model.nq))
    np.testing.assert_allclose(polygon, _feet_rectangle(a), atol=1e-9)
    # The same from the foot geoms' bottoms, read off MuJoCo directly.
    data = balance.data
    bottoms = []
    for foot in ("left_foot", "right_foot"):
        for g in range(model.ngeom):
            if model.geom_bodyid[g] == model.body(foot).id and model.geom_contype[g]:
                size = model.geom_size[g]
                for sx in (-1, 1):
                    for sy in (-1, 1):
                        bottoms.append(data.geom_xpos[g] + data.geom_xmat[g].reshape(3, 3)
                                       @ (size * [sx, sy, -1]))
    bottoms = np.array(bottoms)
    np.testing.assert_allclose(bottoms[:, 2], 0.0, atol=1e-9)  # the soles on the floor
    np.testing.assert_allclose(polygon, convex_hull(bottoms[:, :2]), atol=1e-9)


def test_standing_upright_the_com_is_inside_with_the_expected_margin(person):
    a, model, balance = person
    q = np.zeros(model.nq)
    com, polygon, margin = balance.at(q)
    # The COM is MuJoCo's own whole-body COM (subtree of the human root).
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(com, data.subtree_com[model.body("human").id], atol=1e-12)
    assert balance.total_mass == pytest.approx(a.mass, rel=1e-9)
    heel, toe = polygon[0, 0], polygon[1, 0]
    side = polygon[2, 1]
    expected = min(com[0] - heel, toe - com[0], side - abs(com[1]))
    assert abs(com[1]) < 1e-12  # symmetric
    assert margin == pytest.approx(expected, abs=1e-12)
    assert margin == pytest.approx(com[0] - heel, abs=1e-12)  # nearest the heel edge
    check = balance.check(q[None])
    assert check.balanced and check.reason() == ""
    assert check.worst_margin > BALANCE_MARGIN


def _tilted_back(model):
    """The whole body tilted 15° back about the ankles, the feet flat where they stood."""
    H = -model.body("left_shank").pos[2] - model.body("left_foot").pos[2]  # hip to ankle [m]
    q = np.zeros(model.nq)
    for side in names.SIDES:
        q[J[f"{side}_hip_flexion"]] = TILT  # the legs lean back under an upright pelvis
        q[J[f"{side}_ankle_flexion"]] = -TILT
    q[J["lumbar_flexion"]] = -TILT  # the trunk, the head and the arms lean back with them
    q[J["root_x"]] = -H * math.sin(TILT)
    q[J["root_z"]] = H * (math.cos(TILT) - 1.0)
    return q


def test_tilted_15_degrees_back_at_the_ankles_the_com_is_outside(person):
    a, model, balance = person
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    x0 = data.xipos.copy()  # every body's COM standing upright
    ankle = data.xpos[model.body("left_foot").id].copy()
    lumbar = data.xpos[model.body("torso").id].copy()
    R = np.array([[math.cos(TILT), 0, -math.sin(TILT)], [0, 1, 0],
                  [math.sin(TILT), 0, math.cos(TILT)]])  # z -> backwards
    hip_shift = R @ (data.xpos[model.body("pelvis").id] - ankle) + ankle \
        - data.xpos[model.body("pelvis").id]
    upper = {"torso", "head", *(f"{s}_{p}" for s in names.SIDES
                                for p in ("upper_arm", "forearm", "hand"))}
    expected = np.zeros(3)
    for b in range(1, model.nbody):
        name = model.body(b).name
        if name in upper:  # rotated about the lumbar joint, which moved with the pelvis
            x = lumbar + hip_shift + R @ (x0[b] - lumbar)
        elif name.endswith(("thigh", "shank")):  # rotated about the ankles
            x = ankle * [1, 0, 1] + R @ (x0[b] - ankle * [1, 0, 1])
        elif name == "pelvis":  # carried, upright
            x = x0[b] + hip_shift
        else:  # the feet and the root stay
            x = x0[b]
        expected += model.body_mass[b] * x
    expected /= model.body_mass.sum()
    q = _tilted_back(model)
    com, polygon, margin = balance.at(q)
    np.testing.assert_allclose(com, expected, atol=1e-9)
    heel = -ANKLE_FROM_HEEL_FRACTION * a.foot_length
    assert com[0] < heel  # behind the heels
    assert margin == pytest.approx(-(heel - com[0]), abs=1e-9)
    np.testing.assert_allclose(polygon, _feet_rectangle(a), atol=1e-9)  # the feet stayed
    check = balance.check(q[None])
    assert check.feet_on_floor and not check.balanced
    assert "outside the feet's support polygon at frame 0" in check.reason()


def test_signed_distance_inside_outside_and_round_a_corner():
    square = convex_hull(np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5], [0.5, 0]]))
    assert len(square) == 4  # the inner and the collinear points are dropped
    points = np.array([[0.5, 0.5], [0.9, 0.5], [1.5, 0.5], [2.0, 2.0], [0.0, 0.3]])
    np.testing.assert_allclose(signed_distance(points, square),
                               [0.5, 0.1, -0.5, -math.sqrt(2), 0.0], atol=1e-12)
    assert signed_distance(np.zeros(2), np.zeros((0, 2))) == -np.inf
    assert signed_distance(np.array([0.0, 1.0]), np.array([[0, 0], [2, 0]])) == -1.0


def test_the_batched_hull_distance_is_the_hull_and_distance_one_by_one():
    rng = np.random.default_rng(3)
    sets = rng.uniform(-0.2, 0.2, (200, 8, 2))
    sets[:50, 2] = 0.5 * (sets[:50, 0] + sets[:50, 1])  # a point on an edge or inside
    sets[50:60, 3] = sets[50:60, 4]  # two points at one place
    points = rng.uniform(-0.3, 0.3, (200, 2))
    points[:20] = sets[:20, 0]  # on a vertex
    expected = [signed_distance(p, convex_hull(v)) for p, v in zip(points, sets, strict=True)]
    np.testing.assert_allclose(hull_signed_distance(points, sets), expected, atol=1e-12)
    assert np.any(np.array(expected) > 0) and np.any(np.array(expected) < 0)


def test_a_foot_through_or_off_the_floor_is_not_balanced(person):
    _, model, balance = person
    q = np.zeros(model.nq)
    q[J["root_z"]] = -2 * FLOOR_CONTACT
    assert "through the floor" in balance.check(q[None]).reason()
    q[J["root_z"]] = 2 * FLOOR_CONTACT
    assert "off the floor" in balance.check(q[None]).reason()
    with pytest.raises(BalanceError, match="joint values"):
        balance.check(q)


def test_planted_feet_put_the_feet_back_flat_where_they_stood(person):
    _, model, balance = person
    planted = PlantedFeet(model, np.zeros(model.nq))
    rng = np.random.default_rng(0)
    q = np.zeros((5, model.nq))
    for side in names.SIDES:
        hip = rng.uniform(0.0, 1.0, 5)
        q[:, J[f"{side}_hip_flexion"]] = hip
        # The ankle flexion that keeps the sole flat, knee − hip, within its range.
        q[:, J[f"{side}_knee_flexion"]] = hip + rng.uniform(-0.8, 0.3, 5)
    q[:, [J[f"right_{k}"] for k in ("hip_flexion", "knee_flexion")]] = \
        q[:, [J[f"left_{k}"] for k in ("hip_flexion", "knee_flexion")]]
    check = balance.check(planted(q))
    np.testing.assert_allclose(check.sole_low, 0.0, atol=1e-9)
    np.testing.assert_allclose(check.sole_high, 0.0, atol=1e-9)
    # A squat deeper than the ankle can flex: the ankle stops at its range
    # and the heel comes off the floor, which the check sees.
    deep = np.zeros(model.nq)
    for side in names.SIDES:
        deep[J[f"{side}_hip_flexion"]], deep[J[f"{side}_knee_flexion"]] = 0.5, 1.2
    out = planted(deep)
    assert out[J["left_ankle_flexion"]] == pytest.approx(model.joint("left_ankle_flexion")
                                                         .range[1], abs=1e-12)
    assert not balance.check(out[None]).feet_on_floor


def test_the_balance_limit_rows_are_the_com_jacobian_relative_to_the_feet(person):
    _, model, balance = person
    import mink

    polygon = balance.at(np.zeros(model.nq))[1]
    feet0 = np.mean([balance.data.xpos[model.body(f).id, :2] for f in FEET], axis=0)
    limit = SupportPolygonLimit(model, polygon, feet0, IK_BALANCE_MARGIN, gain=1.0)
    configuration = mink.Configuration(model)
    q = _tilted_back(model) * 0.3
    q[J["root_x"]] -= 0.05  # the feet have stepped back 5 cm

    def distances(qi):
        configuration.update(qi)
        return limit.com_distances(configuration.data)

    configuration.update(q)
    np.testing.assert_allclose(limit.step(configuration.data), [-0.05, 0.0], atol=1e-3)
    constraint = limit.compute_qp_inequalities(configuration, 0.02)
    step = 1e-6  # [rad; m], central differences
    rng = np.random.default_rng(1)
    dq = rng.normal(size=model.nv) * step
    k = len(polygon)  # the edge rows (then, for edges within the margin, the feet's)
    predicted = -(constraint.G[:k] @ dq)  # the change of each edge distance
    actual = 0.5 * (distances(q + dq) - distances(q - dq))
    np.testing.assert_allclose(predicted, actual, atol=1e-10)
    # A pure translation of the person (root x, y) moves the COM and the
    # polygon alike: no edge distance changes.
    shift = np.zeros(model.nv)
    shift[[J["root_x"], J["root_y"]]] = [0.3, -0.2]
    np.testing.assert_allclose(constraint.G[:k] @ shift, 0.0, atol=1e-12)
    np.testing.assert_allclose(distances(q + shift), distances(q), atol=1e-12)
    # Near an edge's margin, a row per edge keeps the feet from stepping in
    # over it: its change is the feet's move along the edge's inward normal.
    banded = SupportPolygonLimit(model, polygon, feet0, IK_BALANCE_MARGIN, gain=1.0,
                                 step_band=1.0)  # every edge near
    configuration.update(q)
    rows = banded.compute_qp_inequalities(configuration, 0.02)
    np.testing.assert_allclose(rows.G[:k], constraint.G[:k], atol=1e-12)
    assert rows.G.shape[0] == 2 * k
    np.testing.assert_array_equal(rows.h[k:], 0.0)

    def feet_step(qi):
        configuration.update(qi)
        return banded.step(configuration.data)

    moved = 0.5 * (feet_step(q + dq) - feet_step(q - dq))
    np.testing.assert_allclose(rows.G[k:] @ dq, banded.normals @ moved, atol=1e-10)
    # The distances are those of BodyBalance's own polygon at q.
    margin = balance.at(q)[2]
    np.testing.assert_allclose(distances(q).min(), margin, atol=1e-9)
    np.testing.assert_allclose(constraint.h[:k], distances(q) - IK_BALANCE_MARGIN, atol=1e-12)


def test_planted_feet_follow_a_step(person):
    _, model, balance = person
    planted = PlantedFeet(model, np.zeros(model.nq))
    q = np.zeros((3, model.nq))
    for side in names.SIDES:
        q[:, J[f"{side}_hip_flexion"]] = [0.2, 0.5, 0.8]
        q[:, J[f"{side}_knee_flexion"]] = [0.3, 0.6, 1.0]
    q[:, J["root_y"]] = [0.0, 0.04, -0.02]
    step = np.array([[-0.10, 0.0], [0.05, 0.04], [-0.2, -0.02]])
    out = planted(q, step)
    np.testing.assert_allclose(planted.step(out), step, atol=1e-12)
    rest = balance.at(np.zeros(model.nq))[1]
    for qi, (dx, dy) in zip(out, step, strict=True):
        _, polygon, _ = balance.at(qi)
        np.testing.assert_allclose(polygon, rest + np.array([dx, dy]), atol=1e-9)  # moved, flat
    check = balance.check(out)
    np.testing.assert_allclose(check.sole_low, 0.0, atol=1e-9)
    np.testing.assert_allclose(check.sole_high, 0.0, atol=1e-9)


def _head_moved(model, body_ik, dx, n=60):
    T0 = body_ik.body_pose(body_ik.q0, "head")
    targets = np.repeat(T0[None], n, axis=0)
    targets[:, 0, 3] += np.linspace(0.0, dx, n)
    body_ik.configuration.update(body_ik.q0)
    return targets


def test_the_person_leans_while_balanced_and_steps_only_when_not(person):
    a, model, balance = person
    q0 = np.zeros(model.nq)
    body_ik = BodyIK(a, "head", q0)
    # 3 cm back: a lean; the feet stay where they stand.
    q, err, _ = body_ik.track(_head_moved(model, body_ik, -0.03))
    assert err < 2e-3
    assert np.abs(body_ik.planted.step(q)).max() < 1e-3
    assert balance.check(q).worst_margin >= IK_BALANCE_MARGIN - 1e-3
    # 30 cm back: leaning that far takes the centre of mass behind the heels
    # (the model's centre of mass stands over the ankles, 5-6 cm in front of
    # the heel edge); the person steps back and tracks the head.
    q, err, _ = body_ik.track(_head_moved(model, body_ik, -0.30))
    check = balance.check(q)
    assert check.worst_margin >= IK_BALANCE_MARGIN - 1e-3, check.reason()
    assert check.feet_on_floor, check.reason()
    steps = body_ik.planted.step(q)
    assert steps[-1, 0] < -0.15  # back
    assert np.abs(steps[:, 1]).max() < 1e-3  # not sideways
    assert np.all(np.diff(steps[:, 0]) <= 1e-6)  # never forward again on the way back
    assert err < 2e-3


DEFAULT_STUDY = StudyConfig()


@pytest.fixture(scope="module")
def study_subjects():
    return simulated_subjects(DEFAULT_STUDY.subjects, DEFAULT_STUDY.seed)


@pytest.mark.parametrize("task", [t for t in DEFAULT_STUDY.tasks if t not in NO_SUPPORT])
def test_every_default_study_support_motion_keeps_the_person_standing(task, study_subjects):
    """Every default-study subject's support motion, out of the item and back to rest.

    The plan's person frames are these (the rest posture while the robot
    approaches, the motion out, still while the robot carries the item off,
    the return); the optimiser's offsets on top are checked by
    ``support_plan``, which refuses an unbalanced plan
    (``test_pipelines_support.test_a_plan_that_would_not_stand_is_refused``).
    """
    context = RunContext()
    for subject in study_subjects:
        processed = process_demonstration(generate_demonstration(task, subject,
                                                                 context=context),
                                          context=context)[0]
        if processed.changepoint_source == "none":
            continue  # no support plan (build_support refuses it)
        motion = support.person_motion(processed, require_hold(processed, "support"),
                                       support._check_removal(processed))
        back = support.return_to_rest(motion.q_nominal[-1], motion.q_human0, motion.step[-1],
                                      motion.feet, processed.frame_period)
        frames = np.concatenate([motion.q_human0[None], motion.q_nominal, back])
        check = motion.balance.check(frames)
        where = f"{task} {subject.name}"
        assert check.balanced, f"{where}: {check.reason()}"
        assert check.worst_margin >= BALANCE_MARGIN, where
        np.testing.assert_allclose(back[-1], motion.q_human0, atol=1e-9)  # back where it stood
        np.testing.assert_array_equal(check.margins[1 : len(motion.q_nominal) + 1],
                                      motion.nominal_balance.margins)
        lower, upper = motion.balance.model.jnt_range.T
        assert np.all((frames >= lower - 1e-12) & (frames <= upper + 1e-12)), where


def test_recordings_show_the_balance_the_study_scores(tmp_path):
    """The recording's margin series is the scene's, and equals the human-only model's."""
    import pyarrow as pa
    import rerun as rr

    from doffsim.study.recordings import record_demonstration
    from doffsim.study.scope import person_balance

    demo = generate_demonstration("goggles", subject_from_name("p50-male"))
    path = tmp_path / "g.rrd"
    record_demonstration(path, demo, process_demonstration(demo), 0.1)
    values = []
    for chunk in rr.chunk.RrdReader(path).stream().to_chunks():
        if chunk.entity_path == "/metrics/balance/com_margin":
            batch = chunk.to_record_batch()
            if "Scalars:scalars" in batch.schema.names:  # (the series' style is a chunk too)
                column = batch.column("Scalars:scalars")
                assert not pa.types.is_duration(column.type)
                values += [row[0] for row in column.to_pylist()]
    # Where the person stands in the scene (the stance, the robot's frame)
    # does not change how well they stand.
    expected = person_balance(demo.subject.anthropometry, demo.full_qpos()).margins
    np.testing.assert_allclose(values, expected, atol=1e-9)


def test_bad_joint_values_and_models_are_named(person):
    _, model, balance = person
    with pytest.raises(InvalidValueError, match="model must be a MjModel"):
        BodyBalance("a model")
    with pytest.raises(InvalidValueError, match="finite"):
        balance.check(np.full((2, model.nq), np.nan))
    with pytest.raises(BalanceError, match=r"\(n, 28\) of joint values"):
        balance.check(np.zeros((0, model.nq)))
    with pytest.raises(BalanceError, match=r"\(28,\) of joint values"):
        balance.at(np.zeros(5))
