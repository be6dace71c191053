"""The batched IK chains (doffsim.ik.batch) against ArmIK's own solves, and their parts."""

from __future__ import annotations

import daqp
import mink
import mujoco
import numpy as np
import pytest

from doffsim.ik.arm import IK_DAMPING, IK_DT, ArmIK
from doffsim.ik.batch import BatchArmIK, frame_errors
from doffsim.ik.box_qp import BoxQpError, solve_box_qp
from doffsim.ik.clearance import GeomSet, point_geom_distances
from doffsim.ik.stance_search import _Solver
from doffsim.robot import names

TOOLS = {"left": "gripper", "right": "suction"}


@pytest.fixture(scope="module")
def ik():
    return ArmIK(TOOLS)


@pytest.fixture(scope="module")
def batch(ik):
    return BatchArmIK(ik, "right")


def _columns(ik, arm="right"):
    """The arm's qpos entries (= its dofs) in ArmIK's model."""
    return np.array([ik.model.joint(j).qposadr[0] for j in names.arm_joints(arm)])


def _home(ik, arm="right"):
    return ik.home[_columns(ik, arm)]


def _qpos(ik, q, arm="right"):
    """Robot configurations (m, nq): home, the arm at q (m, 7)."""
    qpos = np.tile(ik.home, (len(q), 1))
    qpos[:, _columns(ik, arm)] = q
    return qpos


def test_box_qp_is_daqps_optimum():
    rng = np.random.default_rng(0)
    m, k = 300, 7
    A = rng.standard_normal((m, 6, k))
    H = A.transpose(0, 2, 1) @ A + 1e-3 * np.eye(k)
    c = 3.0 * rng.standard_normal((m, k))
    lower, upper = -0.5 * rng.random((m, k)), 0.5 * rng.random((m, k))
    x, state = solve_box_qp(H, c, lower, upper)
    G = np.vstack([np.eye(k), -np.eye(k)])
    for i in range(m):
        ref, *_ = daqp.solve(H[i], c[i], G, np.concatenate([upper[i], -lower[i]]),
                             np.full(2 * k, -1e30), np.zeros(2 * k, dtype=np.intc))
        np.testing.assert_allclose(x[i], ref, rtol=0, atol=1e-9)
    assert np.any(state != 0) and np.all((x >= lower) & (x <= upper))
    # Warm-started from the optimal partition: the same optimum.
    again, _ = solve_box_qp(H, c, lower, upper, state)
    np.testing.assert_allclose(again, x, rtol=0, atol=1e-12)
    with pytest.raises(BoxQpError):
        solve_box_qp(H[:1], c[:1], upper[:1] + 1.0, upper[:1])
    # An optimum 5e-7 past a bound: DAQP stops there (its primal tolerance), so
    # does primal_tolerance; exact, the box's optimum is on the bound.
    H1, c1 = np.eye(2)[None], np.array([[-1.0000005, 0.0]])
    box = (np.full((1, 2), -1.0), np.ones((1, 2)))
    ref, *_ = daqp.solve(H1[0], c1[0], np.vstack([np.eye(2), -np.eye(2)]), np.ones(4),
                         np.full(4, -1e30), np.zeros(4, dtype=np.intc))
    tolerant, _ = solve_box_qp(H1, c1, *box, primal_tolerance=1e-6)
    exact, _ = solve_box_qp(H1, c1, *box)
    np.testing.assert_allclose(tolerant[0], ref, rtol=0, atol=1e-12)
    assert ref[0] > 1.0 and exact[0, 0] == 1.0


def test_point_geom_distances_are_exact(ik):
    """Boxes and capsules against their definitions, cylinders against sampled surfaces."""
    model = ik.model
    data = mujoco.MjData(model)
    data.qpos[:] = ik.home
    mujoco.mj_kinematics(model, data)
    rng = np.random.default_rng(1)
    kinds = {int(mujoco.mjtGeom.mjGEOM_BOX), int(mujoco.mjtGeom.mjGEOM_CAPSULE),
             int(mujoco.mjtGeom.mjGEOM_CYLINDER)}
    geoms = [g for g in range(model.ngeom) if model.geom_group[g] == 3
             and int(model.geom_type[g]) in kinds]
    for g in geoms:
        points = data.geom_xpos[g] + 0.3 * rng.standard_normal((20, 3))
        got = point_geom_distances(points, GeomSet(
            data.geom_xpos[[g]], data.geom_xmat[[g]].reshape(1, 3, 3), model.geom_size[[g]],
            model.geom_type[[g]].astype(np.int64), model.geom_rbound[[g]]))[:, 0]
        local = (points - data.geom_xpos[g]) @ data.geom_xmat[g].reshape(3, 3)
        size = model.geom_size[g]
        if int(model.geom_type[g]) == int(mujoco.mjtGeom.mjGEOM_BOX):
            inside = np.all(np.abs(local) <= size, axis=1)
            outside = np.linalg.norm(np.maximum(np.abs(local) - size, 0.0), axis=1)
            expected = np.where(inside, np.max(np.abs(local) - size, axis=1), outside)
        elif int(model.geom_type[g]) == int(mujoco.mjtGeom.mjGEOM_CAPSULE):
            t = np.clip(local[:, 2], -size[1], size[1])
            expected = np.linalg.norm(local - np.c_[0 * t, 0 * t, t], axis=1) - size[0]
        else:  # a cylinder: brute force over points of its surface
            u = np.linspace(0, 2 * np.pi, 721)
            z = np.linspace(-size[1], size[1], 401)
            rim = np.concatenate([
                np.stack(np.broadcast_arrays(size[0] * np.cos(u)[:, None],
                                             size[0] * np.sin(u)[:, None], z[None]), -1)
                .reshape(-1, 3),
                *[np.stack([r * np.cos(u), r * np.sin(u), np.full_like(u, s * size[1])], -1)
                  for r in np.linspace(0, size[0], 41) for s in (-1, 1)]])
            far = np.linalg.norm(local[:, None] - rim[None], axis=2).min(axis=1)
            inside = (np.hypot(local[:, 0], local[:, 1]) <= size[0]) & (np.abs(local[:, 2])
                                                                          <= size[1])
            expected = np.where(inside, -far, far)
            np.testing.assert_allclose(got, expected, rtol=0, atol=2e-3)
            continue
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)


def test_frames_are_mujocos(ik, batch):
    rng = np.random.default_rng(2)
    q = _home(ik) + 0.4 * rng.standard_normal((6, 7))
    R, p, _axes, _anchors = batch.frames(q)
    R_tool, p_tool = batch.tool_frames(R, p)
    data = mujoco.MjData(ik.model)
    for k in range(len(q)):
        data.qpos[:] = ik.home
        data.qpos[_columns(ik)] = q[k]
        mujoco.mj_kinematics(ik.model, data)
        np.testing.assert_allclose(p[k], data.xpos[batch._bodies], rtol=0, atol=1e-12)
        np.testing.assert_allclose(R[k], data.xmat[batch._bodies].reshape(-1, 3, 3), rtol=0,
                                   atol=1e-12)
        np.testing.assert_allclose(ik.tool_pose("right", q[k]), np.block(
            [[R_tool[k], p_tool[k][:, None]], [np.zeros((1, 3)), 1.0]]), rtol=0, atol=1e-12)


def test_one_step_is_minks(ik, batch):
    """Far from any collision pair the batched step is ArmIK's mink step (same QP)."""
    rng = np.random.default_rng(3)
    q = _home(ik) + 0.2 * rng.standard_normal((8, 7))
    q_posture = q + 0.01 * rng.standard_normal(q.shape)
    targets = np.stack([ik.tool_pose("right", qq + 0.3 * rng.standard_normal(7)) for qq in q])
    R, p, axes, anchors = batch.frames(q)
    R_tool, p_tool = batch.tool_frames(R, p)
    e = frame_errors(R_tool, p_tool, targets[:, :3, :3], targets[:, :3, 3])
    H, c, lower, upper = batch.box_problem(_qpos(ik, q), q_posture, e, R_tool, p_tool, axes,
                                           anchors)
    dq, _ = solve_box_qp(H, c, lower, upper)
    task = mink.FrameTask("right_gripper", "site", position_cost=1.0, orientation_cost=1.0,
                          lm_damping=1.0)
    for k in range(len(q)):
        qpos = ik.home.copy()
        qpos[_columns(ik)] = q[k]
        post = ik.home.copy()
        post[_columns(ik)] = q_posture[k]
        ik.configuration.update(qpos)
        task.set_target(mink.SE3.from_matrix(targets[k]))
        np.testing.assert_allclose(e[k], task.compute_error(ik.configuration), rtol=0,
                                   atol=1e-12)
        velocity = ik.velocity("right", qpos, targets[k], post)
        # ArmIK's QP exactly: the box, and the collision rows where there are any.
        rows = batch.collision_rows(R[k:k + 1], p[k:k + 1], axes[k:k + 1], anchors[k:k + 1])[0]
        assert rows is not None  # no gripper finger in a pair here
        assert not np.any(np.delete(rows[0], _columns(ik), axis=1))  # nor the other arm
        G = np.vstack([np.eye(7), -np.eye(7), rows[0][:, _columns(ik)]])
        h = np.concatenate([upper[k], -lower[k], rows[1]])
        x, *_ = daqp.solve(H[k], c[k], G, h, np.full(h.size, -1e30),
                           np.zeros(h.size, dtype=np.intc))
        np.testing.assert_allclose(x / IK_DT, velocity[_columns(ik)], rtol=0, atol=1e-8)
        if not rows[0].shape[0] or np.all(rows[0][:, _columns(ik)] @ dq[k] <= rows[1]):
            np.testing.assert_allclose(dq[k] / IK_DT, velocity[_columns(ik)], rtol=0, atol=1e-8)
        assert np.all(velocity[np.setdiff1d(np.arange(ik.model.nv), _columns(ik))] == 0.0)
    assert IK_DAMPING > 0.0


def test_collision_rows_are_the_limits(ik, batch):
    """Near the torso the rows are NearCollisionLimit's (same distances, bounds and signs)."""
    q = _home(ik).copy()
    q[[1, 3]] = [0.3, 2.4]  # the forearm folded down beside the torso
    candidates = []
    for w in np.linspace(-1.5, 1.5, 13):
        for s0 in np.linspace(-1.5, 0.5, 9):
            qq = q.copy()
            qq[0], qq[5] = s0, w
            candidates.append(qq)
    candidates = np.array(candidates)
    R, p, axes, anchors = batch.frames(candidates)
    limit = ik.collision_limit
    seen = 0
    every = batch.collision_rows(R, p, axes, anchors)
    for k in range(len(candidates)):
        rows = every[k]
        qpos = ik.home.copy()
        qpos[_columns(ik)] = candidates[k]
        ik.configuration.update(qpos)
        ref = limit.compute_qp_inequalities(ik.configuration, IK_DT)
        if rows is None:
            continue
        if ref.G is None:
            assert rows[0].shape[0] == 0
            continue
        seen += rows[0].shape[0]
        # The same rows, in any order: each of mink's has its twin here.
        assert rows[0].shape[0] == ref.G.shape[0]
        mine = np.c_[rows[0], rows[1]]
        theirs = np.c_[ref.G, ref.h]
        gap = np.abs(mine[:, None] - theirs[None]).max(axis=2)
        # 1e-5: the witness points of a capsule nearly parallel to a box face
        # move by ~1e-7 m when the geom frames differ in the last bits.
        assert gap.min(axis=0).max() < 1e-5 and gap.min(axis=1).max() < 1e-5
    assert seen > 0  # the test saw rows


@pytest.mark.parametrize("arm", ["right", "left"])
def test_chains_follow_armik(ik, arm):
    """Chains along random paths: the same verdicts, iterations and joints as ArmIK's solves.

    The right arm carries the suction tool, the left the gripper (whose
    fingers' pairs take mink's own step); the paths bring the arms near the
    torso and each other (collision rows, some with the other arm's joints).
    """
    batch = BatchArmIK(ik, arm)
    rng = np.random.default_rng(4)
    m, n = 12, 6
    q = _home(ik, arm) + 0.6 * rng.standard_normal((m, 7))
    # Four starts where a row has entries on the other arm's joints (a pair with it).
    lower, upper = ik.model.jnt_range[[ik.model.joint(j).id for j in names.arm_joints(arm)]].T
    pool = np.clip(_home(ik, arm) + 1.2 * rng.standard_normal((3000, 7)), lower, upper)
    R, p, axes, anchors = batch.frames(pool)
    rows = batch.collision_rows(R, p, axes, anchors)
    off_arm = np.setdiff1d(np.arange(ik.model.nv), _columns(ik, arm))
    crossing = {k: float(r[1][np.any(r[0][:, off_arm], axis=1)].min())
                for k, r in enumerate(rows) if r is not None and np.any(r[0][:, off_arm])}
    assert len(crossing) >= 4
    q[:4] = pool[sorted(crossing, key=crossing.get)[:4]]  # the closest: the rows bind
    steps = 0.08 * rng.standard_normal((m, n, 7))
    paths = q[:, None] + np.cumsum(steps, axis=1)
    T = np.stack([[ik.tool_pose(arm, qq) for qq in path] for path in paths])
    T[:3, :, 0, 3] += 0.6  # a few out of reach
    result = batch.track(T, 150, 50)
    solver = _Solver(ik, {}, 150, 50, 0)
    ik.forget_solves()
    for k in range(m):
        chain = solver.chain(k, arm, T[k])
        assert result.failed[k] == chain.failed
        np.testing.assert_allclose(result.q[k, : len(chain.q)], chain.q, rtol=0, atol=1e-8)
        assert np.all(np.isnan(result.q[k, len(chain.q):]))
    assert result.iterations == solver.iterations and result.solves == solver.solves
    assert np.any(result.failed >= 0) and np.any(result.failed < 0)
    # Rounded targets, as ArmIK.solve rounds them: no answer depends on the last bits.
    ik.forget_solves()
    again = batch.track(T + 1e-14, 150, 50)
    np.testing.assert_array_equal(again.failed, result.failed)
    # A chain's numbers do not depend on the chains beside it (bit for bit), so
    # the remembered first waypoints are the ones a fresh batch would give.
    for k in (0, 5):
        ik.forget_solves()
        alone = batch.track(T[k:k + 1], 150, 50)
        np.testing.assert_array_equal(alone.q[0], result.q[k])
    # Remembered first waypoints (every one, the second time) give the same chains and counts.
    ik.forget_solves()
    batch.track(T, 150, 50)
    remembered = batch.track(T, 150, 50)
    np.testing.assert_array_equal(remembered.q, result.q)
    assert remembered.iterations == result.iterations
