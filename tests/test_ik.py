"""Baxter's IK: the compact collision limit, the direct QP step, the solve memo, the stall exit."""

import mink
import numpy as np
import pytest

from doffsim.errors import DoffsimError
from doffsim.ik import arm as ik_module
from doffsim.ik.arm import (
    IK_DT,
    JOINT_SPEEDS,
    PAIR_STILL_STEP,
    STALL_WINDOW,
    ArmIK,
    _collision_pairs,
)
from doffsim.ik.limits import JointBoxLimit, NearCollisionLimit
from doffsim.ik.qp import IkSolveError, PostureTask, solve_ik_velocity
from doffsim.robot import names
from doffsim.validation import BoundedMemo


@pytest.fixture(scope="module")
def ik():
    return ArmIK()


def _arm_q(ik, arm):
    return ik.home[[ik.model.joint(j).qposadr[0] for j in names.arm_joints(arm)]]


def _folded_configurations(ik, count=40, seed=3):
    """Arm configurations spread over the joint range, many near the torso or the other arm."""
    rng = np.random.default_rng(seed)
    lo, hi = ik.model.jnt_range[:, 0], ik.model.jnt_range[:, 1]
    out = []
    for _ in range(count):
        q = ik.home.copy()
        for j in range(ik.model.njnt):
            if ik.model.jnt_limited[j]:
                q[ik.model.jnt_qposadr[j]] = rng.uniform(lo[j], hi[j])
        out.append(q)
    return out


def test_near_collision_limit_keeps_exactly_minks_finite_rows(ik):
    full = mink.CollisionAvoidanceLimit(
        ik.model, _collision_pairs(ik.model),
        minimum_distance_from_collisions=0.01, collision_detection_distance=0.05)
    near = ik._limits[-1]
    assert isinstance(near, NearCollisionLimit)
    assert near.geom_id_pairs == full.geom_id_pairs
    configuration = mink.Configuration(ik.model)
    rows_seen = 0
    for q in _folded_configurations(ik):
        configuration.update(q)
        a = full.compute_qp_inequalities(configuration, IK_DT)
        b = near.compute_qp_inequalities(configuration, IK_DT)
        finite = np.isfinite(a.h)
        if not finite.any():
            assert b.inactive
            continue
        rows_seen += int(finite.sum())
        # Same rows (any order), to round-off (1e-12).
        key = np.lexsort(np.column_stack([a.G[finite], a.h[finite]]).T)
        key_b = np.lexsort(np.column_stack([b.G, b.h]).T)
        np.testing.assert_allclose(b.G[key_b], a.G[finite][key], atol=1e-12)
        np.testing.assert_allclose(b.h[key_b], a.h[finite][key], atol=1e-12)
    assert rows_seen > 0, "no configuration brought a pair within detection range"


def test_the_direct_qp_step_is_mink_solve_ik_bit_for_bit(ik):
    # One arm's task, the two-arm closure and the posture task, with the joint
    # box and the collision limit: the same velocity as mink.solve_ik (exact).
    configuration = mink.Configuration(ik.model)
    checked = 0
    for k, q in enumerate(_folded_configurations(ik, count=30, seed=5)):
        configuration.update(q)
        lead = names.ARMS[k % 2]
        task, pair, posture = ik._tasks[lead], ik._pairs[lead], ik._posture
        target = ik.tool_pose(lead, _arm_q(ik, lead) + 0.1)
        task.set_target(mink.SE3.from_matrix(target))
        pair.set_target(mink.SE3.from_matrix(np.eye(4)))
        posture.set_target(ik.home)
        configuration.update(q)
        for tasks in ([task, posture], [task, pair, posture]):
            expected = mink.solve_ik(configuration, tasks, IK_DT, "daqp", damping=1e-3,
                                     limits=ik._limits)
            got = solve_ik_velocity(configuration, tasks, IK_DT, 1e-3, ik._limits)
            np.testing.assert_array_equal(got, expected)
            checked += 1
    assert checked == 60


def test_the_direct_qp_step_without_limits_and_an_infeasible_one(ik):
    configuration = mink.Configuration(ik.model)
    configuration.update(ik.home)
    task = ik._tasks["right"]
    task.set_target(mink.SE3.from_matrix(ik.tool_pose("right", _arm_q(ik, "right") + 0.2)))
    expected = mink.solve_ik(configuration, [task], IK_DT, "daqp", damping=1e-3, limits=[])
    np.testing.assert_array_equal(solve_ik_velocity(configuration, [task], IK_DT, 1e-3, []),
                                  expected)

    class Contradiction(mink.Limit):  # dq_0 <= -1 and -dq_0 <= -1: no step satisfies both
        def compute_qp_inequalities(self, configuration, dt):
            G = np.zeros((2, configuration.model.nv))
            G[0, 0], G[1, 0] = 1.0, -1.0
            return mink.Constraint(G=G, h=np.array([-1.0, -1.0]))

    with pytest.raises(IkSolveError, match="no solution"):
        solve_ik_velocity(configuration, [task], IK_DT, 1e-3, [Contradiction()])
    assert issubclass(IkSolveError, DoffsimError)


def test_a_repeated_solve_is_remembered_and_copied(ik):
    ik.forget_solves()
    T = ik.tool_pose("right", _arm_q(ik, "right") + 0.2)
    first = ik.solve("right", T)
    assert first.converged
    assert len(ik.solves) == 1
    first.q[:] = 99.0  # the caller's copy; the memo keeps its own
    second = ik.solve("right", T)
    assert len(ik.solves) == 1
    assert second.converged and not np.any(second.q == 99.0)
    other = ArmIK()  # another instance remembers nothing of this one's
    assert len(other.solves) == 0
    third = other.solve("right", T)
    np.testing.assert_array_equal(third.q, second.q)  # deterministic from cold
    # Another budget or start is another question.
    ik.solve("right", T, max_iterations=299)
    assert len(ik.solves) == 2
    ik.forget_solves()
    assert len(ik.solves) == 0


def test_a_memo_forgets_the_least_recently_used_first():
    memo = BoundedMemo(capacity=2)
    memo.put(("a",), 1)
    memo.put(("b",), 2)
    assert memo.get(("a",)) == 1  # a is now the most recent
    memo.put(("c",), 3)
    assert memo.get(("b",)) is None and memo.get(("a",)) == 1 and memo.get(("c",)) == 3
    assert len(memo) == 2


def test_a_remembered_solve_equals_a_fresh_one_for_targets_equal_to_1e_12(ik):
    # The memo compares targets to 1e-12; the solve must not see the rest, or
    # a remembered answer would depend on which of two close targets came first.
    T = ik.tool_pose("right", _arm_q(ik, "right") + 0.3)
    nudged = T.copy()
    nudged[:3, 3] += 3e-14
    nudged[0, 0] -= 2e-14
    ik.forget_solves()
    remembered = (ik.solve("right", T), ik.solve("right", nudged))
    assert len(ik.solves) == 1
    ik.forget_solves()
    fresh = ik.solve("right", nudged)
    np.testing.assert_array_equal(fresh.q, remembered[1].q)
    np.testing.assert_array_equal(fresh.q, remembered[0].q)


def test_an_unreachable_target_stops_once_it_stalls(ik):
    ik.forget_solves()
    far = np.eye(4)
    far[:3, 3] = (3.0, -1.0, 2.0)  # 3 m away: the arm stretches toward it and stops
    result = ik.solve("right", far, max_iterations=2000)
    assert not result.converged
    assert STALL_WINDOW < result.iterations < 2000
    # A target in reach still converges with the stall rule on.
    T = ik.tool_pose("right", _arm_q(ik, "right") + np.array([0.8, -0.5, 0.5, 0.6, 0, 0, 0]))
    assert ik.solve("right", T, max_iterations=400).converged


def _box(constraint, nv):
    """Per-dof upper and lower step bounds of axis-aligned rows ``±e_i Δq <= h``."""
    up, down = np.full(nv, np.inf), np.full(nv, np.inf)
    for row, h in zip(constraint.G, constraint.h, strict=True):
        (i,) = np.flatnonzero(row)
        if row[i] > 0:
            up[i] = min(up[i], h / row[i])
        else:
            down[i] = min(down[i], h / -row[i])
    return up, down


def test_a_pair_stops_once_its_joints_stand_still_and_loses_nothing(ik, monkeypatch):
    q0 = {arm: _arm_q(ik, arm) for arm in names.ARMS}
    T_lead_other = np.linalg.inv(ik.tool_pose("right", q0["right"])) @ ik.tool_pose(
        "left", q0["left"])
    far = ik.tool_pose("right", q0["right"])
    far[:3, 3] += (0.3, 0.0, -0.8)  # out of reach: the pair stretches toward it and stops
    steps = []
    monkeypatch.setattr(ik_module, "solve_ik_velocity",
                        lambda *a: steps.append(1) or solve_ik_velocity(*a))
    q_stop, error, closure = ik.solve_pair("right", far, T_lead_other, q0, max_iterations=1500)
    stopped_after = len(steps)
    assert error > 0.1 and closure < 1e-3  # [m]: short of the target, still closed
    assert stopped_after < 1500
    # Without the rule the rest of the budget moves no joint by more than
    # PAIR_STILL_STEP per iteration left (the steps kept shrinking).
    monkeypatch.setattr(ik_module, "PAIR_STILL_ITERATIONS", 10**9)
    steps.clear()
    q_full, _, _ = ik.solve_pair("right", far, T_lead_other, q0, max_iterations=1500)
    assert len(steps) == 1500
    bound = (1500 - stopped_after) * PAIR_STILL_STEP  # [rad]
    for arm in names.ARMS:
        np.testing.assert_allclose(q_stop[arm], q_full[arm], rtol=0, atol=bound)
    assert max(np.abs(q_stop[a] - q_full[a]).max() for a in names.ARMS) > 0  # it did stop early


def test_joint_box_limit_is_minks_two_joint_limits(ik):
    box = JointBoxLimit(ik.model, JOINT_SPEEDS)
    mink_limits = [mink.ConfigurationLimit(ik.model), mink.VelocityLimit(ik.model, JOINT_SPEEDS)]
    configuration = mink.Configuration(ik.model)
    rng = np.random.default_rng(7)
    lo, hi = ik.model.jnt_range[:, 0], ik.model.jnt_range[:, 1]
    nv = ik.model.nv
    for k in range(30):
        # Inside the range, and (every third) a little outside it.
        q = rng.uniform(lo - 0.05 * (k % 3 == 0), hi + 0.05 * (k % 3 == 0))
        configuration.update(q)
        dt = IK_DT * (1 + k % 2)  # a change of dt renews the cached speed steps
        ours = box.compute_qp_inequalities(configuration, dt)
        theirs = [limit.compute_qp_inequalities(configuration, dt) for limit in mink_limits]
        up, down = _box(ours, nv)
        bounds = [_box(c, nv) for c in theirs]
        np.testing.assert_array_equal(up, np.minimum(bounds[0][0], bounds[1][0]))
        np.testing.assert_array_equal(down, np.minimum(bounds[0][1], bounds[1][1]))
    assert ours.G.shape[0] == 2 * nv < sum(c.G.shape[0] for c in theirs)


def test_joint_box_limit_refuses_free_joints():
    import mujoco

    model = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><body><freejoint/><geom size='0.1'/></body></worldbody></mujoco>")
    with pytest.raises(DoffsimError, match="hinge and slide"):
        JointBoxLimit(model, {})


def test_posture_task_is_minks_bit_for_bit_and_follows_its_cost(ik):
    # The cached Jacobians give mink's residual exactly, also after a new cost.
    ours, theirs = PostureTask(ik.model, cost=1e-3), mink.PostureTask(ik.model, cost=1e-3)
    configuration = mink.Configuration(ik.model)
    for k, q in enumerate(_folded_configurations(ik, count=6, seed=2)):
        if k == 3:
            cost = np.linspace(1e-3, 2e-2, ik.model.nv)
            ours.set_cost(cost)
            theirs.set_cost(cost)
        configuration.update(q)
        for task in (ours, theirs):
            task.set_target(ik.home)
        for a, b in zip(ours.compute_qp_residual(configuration),
                        theirs.compute_qp_residual(configuration), strict=True):
            np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(ours.compute_jacobian(configuration),
                                      theirs.compute_jacobian(configuration))
