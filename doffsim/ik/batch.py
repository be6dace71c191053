"""ArmIK's solves of one arm along many paths at once (the stance search's exact chains).

:class:`doffsim.ik.stance_search` tracks one motion from hundreds of stances:
per stance, :meth:`ArmIK.solve` at the first waypoint from home, then at
each next waypoint from the previous solution, until the first waypoint
that does not converge. :class:`BatchArmIK` runs all those chains side by
side. Every round, each unfinished chain takes one iteration of its own
current solve (its own waypoint, iteration budget, stall window and
posture target), and the iterations of all chains are one set of numpy
operations.

The iteration is ArmIK's (:meth:`doffsim.ik.arm.ArmIK._solve`), term for term:
mink's frame task (error ``e = log(T_tool⁻¹ T_target)``, Jacobian
``−Jl⁻¹(e) J_body`` with mink's small-angle thresholds, Levenberg-Marquardt
weight ``|e|²``), the posture task toward the solve's start, ``IK_DAMPING``,
and the joint box of :class:`doffsim.ik.limits.JointBoxLimit` (joint ranges
and speeds). Without self-collision rows that quadratic program is a box QP
(:func:`doffsim.ik.box_qp.solve_box_qp`, from all joints free and with DAQP's
primal tolerance, so that where the optimum lies within 1e-6 of a bound it
stops where DAQP stops). The collision limit adds rows only for geom pairs
within its detection distance: :class:`ClearanceBound` culls the pairs that
surely are not (in batch), ``mj_geomDistance`` measures the rest as the
limit does (:meth:`BatchArmIK.collision_rows`), and a chain whose box
optimum breaks one of its rows solves the QP with them (DAQP, as mink; over
every degree of freedom when a pair involves the other arm). A pair with a
gripper finger of the moving arm, or a chain whose other arm was moved by
such a QP, takes ArmIK's own mink step (:meth:`doffsim.ik.arm.ArmIK.velocity`).

So each chain follows ArmIK's iterates up to rounding, and up to where DAQP's
path to a tolerance-feasible point and block pivoting's differ (rare; by
less than 1e-6 rad): on the goggles removal over the full default grid
(``benchmarks/stance_search.py``) the joints of 342 of the 343 feasible
stances agree with ArmIK's to 3e-10 rad and the last one's to 2e-8 rad,
with the same verdict at every stance (``tests/test_ik_batch.py`` compares
chains).
"""

from __future__ import annotations

from typing import NamedTuple

import daqp
import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from doffsim.errors import ModelError
from doffsim.geometry import quat_to_matrix
from doffsim.ik.arm import (
    IK_DAMPING,
    IK_DT,
    POSITION_TOLERANCE,
    ROTATION_TOLERANCE,
    STALL_PROGRESS,
    STALL_ROTATION_WEIGHT,
    STALL_WINDOW,
    ArmIK,
)
from doffsim.ik.box_qp import solve_box_qp
from doffsim.robot import names
from doffsim.scene.handle import descends

_POSTURE_COST = 1e-3  # ArmIK's posture task
_MINVAL = 1e-15  # MuJoCo's mjMINVAL
_DAQP_PRIMAL_TOLERANCE = 1e-6  # daqp.solve's primal_tol (mink leaves the default)
#: mink's small-angle threshold (``lie/_lie_ops_c.c``'s EPS, ``lie.utils.get_epsilon``).
_EPS = 1e-10


class ChainBatch(NamedTuple):
    """Chains of solves along m paths of n waypoints.

    Attributes:
        q: Joint angles (m, n, 7) [rad]; waypoints after a chain's end are NaN.
        position_error: Position error of each solve (m, n) [m] (NaN after the end).
        rotation_error: Rotation error (m, n) [rad] (NaN after the end).
        failed: First waypoint that did not converge (m,), −1 if none.
        first_iterations: Iterations of each chain's first solve (m,).
        solves: Solves run.
        iterations: IK iterations run.
    """

    q: np.ndarray
    position_error: np.ndarray
    rotation_error: np.ndarray
    failed: np.ndarray
    first_iterations: np.ndarray
    solves: int
    iterations: int


def _skew(v: np.ndarray) -> np.ndarray:
    """(m, 3, 3) cross-product matrices of v (m, 3)."""
    S = np.zeros((*v.shape[:-1], 3, 3))
    S[..., 0, 1], S[..., 0, 2], S[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    S[..., 1, 0], S[..., 2, 0], S[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    return S


def frame_errors(R_tool: np.ndarray, p_tool: np.ndarray, R_target: np.ndarray,
                 p_target: np.ndarray) -> np.ndarray:
    """Mink's frame task errors ``log(T_tool⁻¹ T_target)`` (m, 6): [v, ω] in the tool frame.

    :func:`doffsim.geometry.se3_log` with mink's small-angle thresholds and a
    quaternion-based rotation log (scipy's, as mink's), so that the errors
    are mink's to rounding.
    """
    R_bt = R_tool.transpose(0, 2, 1) @ R_target
    p_bt = np.einsum("mji,mj->mi", R_tool, p_target - p_tool)
    omega = Rotation.from_matrix(R_bt).as_rotvec()
    # mink's so3 log is zero where the quaternion's vector part |sin(θ/2)| < EPS.
    omega[np.abs(np.sin(0.5 * np.linalg.norm(omega, axis=1))) < _EPS] = 0.0
    t2 = np.einsum("mi,mi->m", omega, omega)
    theta = np.sqrt(t2)
    W = _skew(omega)
    W2 = W @ W
    small = t2 < _EPS
    half = 0.5 * np.where(small, 1.0, theta)
    k = np.where(small, 1.0 / 12.0,
                 (1.0 - half * np.cos(half) / np.sin(half)) / np.where(small, 1.0, t2))
    Vinv = np.eye(3) - 0.5 * W + k[:, None, None] * W2
    return np.concatenate([np.einsum("mij,mj->mi", Vinv, p_bt), omega], axis=1)


def _ljacinv_se3(e: np.ndarray) -> np.ndarray:
    """Mink's ``se3_jlog`` as its frame task takes it (m, 6, 6), at task errors e (m, 6) = [v, ω].

    ``SE3.ljacinv(e)``; the identity where |ω|² is below mink's EPS, as
    mink's (so its small-angle series never apply).
    """
    v, w = e[:, :3], e[:, 3:]
    t2 = np.einsum("mi,mi->m", w, w)
    small = t2 < _EPS
    t2 = np.where(small, 1.0, t2)  # any value: replaced by the identity below
    theta = np.sqrt(t2)
    s, c = np.sin(theta), np.cos(theta)
    beta = (1.0 - theta * s / (2.0 * (1.0 - c))) / t2
    W = _skew(w)
    Jinv = np.eye(3) - 0.5 * W + beta[:, None, None] * (W @ W)
    t4 = t2 * t2
    B = (theta - s) / (t2 * theta)
    C = (1.0 - 0.5 * t2 - c) / t4
    D = (2.0 * theta - 3.0 * s + theta * c) / (2.0 * t4 * theta)
    V = _skew(v)
    VW = V @ W
    WV = VW.transpose(0, 2, 1)
    WVW = WV @ W
    VWW = VW @ W
    Q = (0.5 * V + B[:, None, None] * (WV + VW + WVW)
         - C[:, None, None] * (VWW - VWW.transpose(0, 2, 1) - 3.0 * WVW)
         + D[:, None, None] * (WVW @ W + W @ WVW))
    out = np.zeros((e.shape[0], 6, 6))
    out[:, :3, :3] = Jinv
    out[:, :3, 3:] = -Jinv @ Q @ Jinv
    out[:, 3:, 3:] = Jinv
    out[small] = np.eye(6)
    return out


class BatchArmIK:
    """ArmIK's single-arm solves, batched over targets (the other arm at home).

    Args:
        ik: The ArmIK whose model, limits and home this runs.
        arm: The arm that moves.

    Attributes:
        row_iterations: Iterations that solved a QP with collision rows (DAQP).
        fallback_iterations: Iterations that took ArmIK's own mink step.

    Raises:
        ModelError: If the arm's joints are not seven consecutive qpos
            entries, one dof each.
    """

    def __init__(self, ik: ArmIK, arm: str) -> None:
        ik.check_arm(arm)
        self.ik, self.arm = ik, arm
        model = ik.model
        bodies = ik.arm_bodies(arm)
        self._bodies = bodies
        slot = {b: k for k, b in enumerate(bodies)}
        self._parent = [slot.get(int(model.body_parentid[b]), -1) for b in bodies]
        data = mujoco.MjData(model)
        data.qpos[:] = ik.home
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)  # mj_jac of the other arm's bodies at home
        top = int(model.body_parentid[bodies[0]])  # above the upper shoulder
        self._R_top, self._p_top = data.xmat[top].reshape(3, 3).copy(), data.xpos[top].copy()
        joints = names.arm_joints(arm)
        qadr = np.array([model.joint(j).qposadr[0] for j in joints])
        self._dofs = np.array([model.joint(j).dofadr[0] for j in joints])
        if (model.nq != model.nv or not np.array_equal(qadr, self._dofs)
                or not np.array_equal(qadr, qadr[0] + np.arange(7))):
            raise ModelError(f"the {arm} arm's joints are not 7 consecutive one-dof qpos entries")
        self._arm = slice(int(qadr[0]), int(qadr[0]) + 7)  # its qpos and dofs
        self._off_arm = np.setdiff1d(np.arange(model.nv), self._dofs)
        self._local = []  # per body: (pos, R, joint index or -1, axis, anchor, ref, K, K²)
        for b in bodies:
            pos, R = model.body_pos[b].copy(), quat_to_matrix(model.body_quat[b])
            j, axis, anchor, ref, K = -1, None, None, 0.0, None
            for jid in range(int(model.body_jntadr[b]),
                             int(model.body_jntadr[b]) + int(model.body_jntnum[b])):
                axis = model.jnt_axis[jid] / np.linalg.norm(model.jnt_axis[jid])
                anchor = model.jnt_pos[jid].copy()
                adr = int(model.jnt_qposadr[jid])
                ref = float(model.qpos0[adr])
                if adr in qadr:
                    j = adr - int(qadr[0])
                    K = _skew(axis[None])[0]
                else:  # a finger slide: fixed at home
                    pos = pos + R @ axis * (ik.home[adr] - ref)
            self._local.append((pos, R, j, axis, anchor, ref, K, None if K is None else K @ K))
        site = model.site(names.tool_site(arm)).id
        self._site_body = slot[int(model.site_bodyid[site])]
        self._site_pos = model.site_pos[site].copy()
        self._site_R = quat_to_matrix(model.site_quat[site])
        self._box, self._collision = ik.joint_limit, ik.collision_limit
        self.clearance = ik.clearance_bound(arm)
        # For collision_rows: the other geoms at home, the moving ones written per configuration.
        self._scratch = data
        clearance = self.clearance
        self._geom_R = np.stack([quat_to_matrix(model.geom_quat[g]) for g in clearance.geoms])
        joint_bodies = [int(model.jnt_bodyid[model.joint(j).id]) for j in joints]
        self._upstream = np.array([[descends(model, b, jb) for jb in joint_bodies]
                                   for b in bodies])
        self._pair_geoms = clearance.pairs.tolist()
        slots = clearance.pair_slots
        self._pair_slots = slots.tolist()
        # Each end's body's place in ``bodies`` (−1: a fixed end).
        self._pair_bodies = np.where(slots >= 0, clearance.geom_body[np.maximum(slots, 0)], -1)
        arm_dofs = set(self._dofs.tolist())

        def other_dofs(body: int) -> bool:  # a joint above the body that is not the arm's
            while body > 0:
                start, count = int(model.body_dofadr[body]), int(model.body_dofnum[body])
                if count and not set(range(start, start + count)) <= arm_dofs:
                    return True
                body = int(model.body_parentid[body])
            return False

        # A pair with the other arm (at home) has row entries on its joints too
        # (collision_rows takes them from mj_jac at home); one with a gripper
        # finger of the moving arm is left to mink's full step.
        off = np.array([[other_dofs(int(model.geom_bodyid[g])) for g in pair]
                        for pair in self._pair_geoms], dtype=bool).reshape(-1, 2)
        self._pair_fixed_jac = (off & (slots < 0)).tolist()
        self._pair_unsupported = np.any(off & (slots >= 0), axis=1).tolist()
        self._jac = np.zeros((3, model.nv))
        self._box_rows = np.vstack([np.eye(7), -np.eye(7)])
        self.row_iterations = 0
        self.fallback_iterations = 0

    def frames(self, q: np.ndarray):
        """World frames of the arm's bodies and joints at joint angles q (m, 7) [rad].

        Returns:
            ``(R (m, b, 3, 3), p (m, b, 3), axes (m, 7, 3), anchors (m, 7, 3))``.
        """
        m = q.shape[0]
        R_all = np.empty((m, len(self._bodies), 3, 3))
        p_all = np.empty((m, len(self._bodies), 3))
        axes, anchors = np.empty((m, 7, 3)), np.empty((m, 7, 3))
        for k, (pos, Rl, j, axis, anchor, ref, K, K2) in enumerate(self._local):
            if self._parent[k] < 0:
                R = np.broadcast_to(self._R_top @ Rl, (m, 3, 3))
                p = np.broadcast_to(self._R_top @ pos + self._p_top, (m, 3))
            else:
                Rp, pp = R_all[:, self._parent[k]], p_all[:, self._parent[k]]
                R, p = Rp @ Rl, pp + Rp @ pos
            if j >= 0:
                a = p + R @ anchor
                axes[:, j], anchors[:, j] = R @ axis, a
                angle = q[:, j] - ref
                R = R @ (np.eye(3) + np.sin(angle)[:, None, None] * K
                         + (1.0 - np.cos(angle))[:, None, None] * K2)
                p = a - R @ anchor
            R_all[:, k], p_all[:, k] = R, p
        return R_all, p_all, axes, anchors

    def tool_frames(self, R_body: np.ndarray, p_body: np.ndarray):
        """World rotation (m, 3, 3) and position (m, 3) of the tool site."""
        R, p = R_body[:, self._site_body], p_body[:, self._site_body]
        return R @ self._site_R, p + R @ self._site_pos

    def box_problem(self, qpos: np.ndarray, q_posture: np.ndarray, e: np.ndarray,
                    R_tool: np.ndarray, p_tool: np.ndarray, axes: np.ndarray,
                    anchors: np.ndarray):
        """ArmIK's QP of one iteration without collision rows: ``(H, c, lower, upper)``.

        Over the arm's joint steps Δq (m, 7) [rad] at robot configurations
        ``qpos`` (m, nq): ``½ Δqᵀ H Δq + cᵀ Δq`` within ``lower <= Δq <= upper``
        (mink's objective, JointBoxLimit's box); ``q_posture`` (m, 7) is the
        posture task's target.
        """
        jac = np.concatenate([np.cross(axes, p_tool[:, None] - anchors), axes], axis=2)
        Rt = R_tool.transpose(0, 2, 1)
        jac_body = np.concatenate([Rt @ jac[:, :, :3].transpose(0, 2, 1),
                                   Rt @ jac[:, :, 3:].transpose(0, 2, 1)], axis=1)
        J = -_ljacinv_se3(e) @ jac_body  # (m, 6, 7)
        mu = np.einsum("mi,mi->m", e, e)  # lm_damping 1 × |weighted error|²
        H = J.transpose(0, 2, 1) @ J
        H += (_POSTURE_COST * _POSTURE_COST) * np.eye(7)
        H += (IK_DAMPING + mu)[:, None, None] * np.eye(7)
        c = (np.einsum("mi,mij->mj", e, J)
             + (_POSTURE_COST * _POSTURE_COST) * (qpos[:, self._arm] - q_posture))
        down, up = self._box.step_bounds(qpos, IK_DT)
        return H, c, -down[:, self._arm], up[:, self._arm]

    def collision_rows(self, R_body: np.ndarray, p_body: np.ndarray, axes: np.ndarray,
                       anchors: np.ndarray) -> list[tuple[np.ndarray, np.ndarray] | None]:
        """The collision limit's rows ``G Δq <= h``, per configuration.

        Computed as :class:`doffsim.ik.limits.NearCollisionLimit` computes them
        (``mj_geomDistance`` on the same geom frames, the same bound and sign),
        with the moving points' Jacobians from the arm's joint axes. A pair
        whose distance bound (:meth:`ClearanceBound.candidates`) exceeds the
        detection distance is skipped: mink would skip it too.

        Args:
            R_body: World rotations of the arm's bodies (m, b, 3, 3).
            p_body: Their world positions (m, b, 3) [m].
            axes: World joint axes (m, 7, 3).
            anchors: Joint anchors (m, 7, 3) [m].

        Returns:
            Per configuration ``(G (r, nv), h (r,))`` over all the model's
            degrees of freedom (a pair with the other arm at home has entries
            on its joints), or None where a gripper finger of the moving arm
            is in a pair: there only mink's full step is ArmIK's.
        """
        data, model, limit = self._scratch, self.ik.model, self._collision
        distmax = limit.collision_detection_distance
        m, nv = len(p_body), model.nv
        clearance = self.clearance
        near = clearance.candidates(R_body, p_body)
        R_geom = (R_body[:, clearance.geom_body] @ self._geom_R).reshape(m, -1, 9)
        p_geom = p_body[:, clearance.geom_body] + np.einsum(
            "mkij,kj->mki", R_body[:, clearance.geom_body], clearance.geom_pos)
        fromto = np.zeros(6)
        hit, dists, ends = [], [], []
        unsupported = set()
        for i, k in near.tolist():
            pair = self._pair_geoms[k]
            for g, slot in zip(pair, self._pair_slots[k], strict=True):
                if slot >= 0:
                    data.geom_xpos[g] = p_geom[i, slot]
                    data.geom_xmat[g] = R_geom[i, slot]
            dist = mujoco.mj_geomDistance(model, data, pair[0], pair[1], distmax, fromto)
            if abs(dist - distmax) < 1e-12:
                continue
            if self._pair_unsupported[k]:
                unsupported.add(i)
            hit.append((i, k))
            dists.append(dist)
            ends.append(fromto.copy())
        if not hit:
            return [(np.zeros((0, nv)), np.zeros(0))] * m
        hit, ends = np.array(hit), np.array(ends)
        normal = ends[:, 3:] - ends[:, :3]
        length = np.linalg.norm(normal, axis=1)
        # As mju_normalize3: (1, 0, 0) where the witness points coincide.
        normal = np.where(length[:, None] < _MINVAL, np.array([1.0, 0.0, 0.0]),
                          normal / np.maximum(length, _MINVAL)[:, None])
        # n · (J(p₂) − J(p₁)), J(p) = a_j × (p − o_j) over the joints upstream of p's body.
        rows = np.zeros((len(hit), nv))
        for j, k in enumerate(hit[:, 1].tolist()):  # an end on the other arm, at home
            for end, (g, fixed) in enumerate(zip(self._pair_geoms[k], self._pair_fixed_jac[k],
                                                 strict=True)):
                if fixed:
                    point = ends[j, 3 * end: 3 * end + 3]
                    mujoco.mj_jac(model, data, self._jac, None, point, model.geom_bodyid[g])
                    rows[j] += (1.0 if end else -1.0) * (normal[j] @ self._jac)
        for end, sign in ((1, 1.0), (0, -1.0)):  # the ends on the moving arm
            body = self._pair_bodies[hit[:, 1], end]
            moving = body >= 0
            if moving.any():
                r = ends[moving, None, 3 * end: 3 * end + 3] - anchors[hit[moving, 0]]
                triple = np.einsum("hji,hi->hj", np.cross(axes[hit[moving, 0]], r),
                                   normal[moving])
                rows[np.ix_(np.flatnonzero(moving), self._dofs)] += sign * np.where(
                    self._upstream[body[moving]], triple, 0.0)
        bound, sign = limit.row_bounds(np.array(dists), IK_DT)
        rows *= sign[:, None]
        cuts = np.searchsorted(hit[:, 0], np.arange(1, m))  # hits come sorted by configuration
        return [None if i in unsupported else (G, h) for i, (G, h) in enumerate(
            zip(np.split(rows, cuts), np.split(bound, cuts), strict=True))]

    def _row_step(self, H, c, lower, upper, G, h, qpos, e, full: bool):
        """ArmIK's QP with collision rows (DAQP, as mink): Δq (7,), or (nv,) if ``full``.

        ``full``: some row has entries off the arm, so the QP is over every
        degree of freedom at ``qpos`` (nq,), as mink's (the others: posture
        cost, damping and the joint box).
        """
        if full:
            nv = self.ik.model.nv
            Hf = np.diag(np.full(nv, _POSTURE_COST * _POSTURE_COST + IK_DAMPING + float(e @ e)))
            Hf[self._arm, self._arm] = H
            cf = np.zeros(nv)
            cf[self._arm] = c
            down, up = self._box.step_bounds(qpos, IK_DT)
            box = np.isfinite(up)
            eye = np.eye(nv)[box]
            H, c, G = Hf, cf, np.vstack([eye, -eye, G])
            h = np.concatenate([up[box], down[box], h])
        else:
            G = np.vstack([self._box_rows, G[:, self._arm]])
            h = np.concatenate([upper, -lower, h])
        x, _, flag, _ = daqp.solve(H, c, G, h, np.full(h.size, -1e30),
                                   np.zeros(h.size, dtype=np.intc))
        return x if flag > 0 else None

    def track(self, T: np.ndarray, first_iterations: int, iterations: int) -> ChainBatch:
        """Chains of :meth:`ArmIK.solve` along m paths, as the stance search runs them.

        The first waypoint is solved from home with ``first_iterations``, every
        next one from the previous solution with ``iterations``; a chain stops
        at its first waypoint that does not converge.

        Args:
            T: Tool targets (m, n, 4, 4) in the world frame.
            first_iterations: Budget of the first waypoint's solve.
            iterations: Budget of each next waypoint's solve.
        """
        T = np.round(np.asarray(T, dtype=np.float64), 12) + 0.0  # as ArmIK.solve
        m, n = T.shape[:2]
        ik, home = self.ik, self.ik.home
        Q = np.full((m, n, 7), np.nan)
        PE, RE = np.full((m, n), np.nan), np.full((m, n), np.nan)
        failed = np.full(m, -1)
        first = np.zeros(m, dtype=np.int64)
        qpos = np.tile(home, (m, 1))  # each chain's robot (the other arm at home, or moved)
        q = qpos[:, self._arm]  # a view: its arm
        posture = q.copy()
        dirty = np.zeros(m, dtype=bool)  # a QP or mink step moved a joint of another arm
        waypoint = np.zeros(m, dtype=np.int64)
        used = np.zeros(m, dtype=np.int64)
        budget = np.full(m, first_iterations)
        errors = np.zeros((m, STALL_WINDOW + 1))
        count = np.zeros(m, dtype=np.int64)
        active = np.ones(m, dtype=bool)
        solves = total = 0
        # First waypoints solved before (the transfer and support pipelines
        # search the same stances for the same grasp pose): their known end.
        known = np.full(m, -1, dtype=np.int8)  # -1 unknown, 0 failed, 1 converged
        keys = [(self.arm, T[k, 0].tobytes(), int(first_iterations)) for k in range(m)]
        for k, key in enumerate(keys):
            hit = ik.batch_solves.get(key)
            if hit is not None:
                q[k], known[k], used[k] = hit
        while active.any():
            A = np.flatnonzero(active)
            R_body, p_body, axes, anchors = self.frames(q[A])
            R_tool, p_tool = self.tool_frames(R_body, p_body)
            step = np.zeros(A.size, dtype=bool)
            e = np.empty((A.size, 6))
            todo = np.arange(A.size)
            while todo.size:  # solves that end here; a converged one starts the next at once
                s = A[todo]
                Tt = T[s, waypoint[s]]
                e[todo] = frame_errors(R_tool[todo], p_tool[todo], Tt[:, :3, :3], Tt[:, :3, 3])
                pos = np.linalg.norm(e[todo, :3], axis=1)
                rot = np.linalg.norm(e[todo, 3:], axis=1)
                converged = (pos < POSITION_TOLERANCE) & (rot < ROTATION_TOLERANCE)
                out = used[s] >= budget[s]
                live = ~converged & ~out
                err = pos + STALL_ROTATION_WEIGHT * rot
                errors[s[live], count[s[live]] % (STALL_WINDOW + 1)] = err[live]
                count[s[live]] += 1
                before = errors[s, count[s] % (STALL_WINDOW + 1)]
                stalled = (live & (count[s] > STALL_WINDOW)
                           & (before - err < STALL_PROGRESS * before))
                ends = converged | out | stalled | (known[s] >= 0)
                converged = np.where(known[s] >= 0, known[s] == 1, converged)
                step[todo[~ends]] = True
                f, t = s[ends], todo[ends]
                ended = converged[ends]
                start = f[waypoint[f] == 0]
                first[start] = used[start]
                for j in np.flatnonzero((waypoint[f] == 0) & (known[f] < 0)).tolist():
                    k = int(f[j])
                    ik.batch_solves.put(keys[k], (q[k].copy(), int(ended[j]), int(used[k])))
                known[f] = -1
                Q[f, waypoint[f]] = q[f]
                PE[f, waypoint[f]], RE[f, waypoint[f]] = pos[ends], rot[ends]
                solves += f.size
                total += int(used[f].sum())
                fail = ~ended
                failed[f[fail]] = waypoint[f[fail]]
                last = ~fail & (waypoint[f] == n - 1)
                active[f[fail | last]] = False
                nxt = f[~fail & ~last]  # the next solve: from here, the other arm at home
                waypoint[nxt] += 1
                used[nxt], budget[nxt], count[nxt] = 0, iterations, 0
                posture[nxt] = q[nxt]
                qpos[np.ix_(nxt, self._off_arm)] = home[self._off_arm]
                dirty[nxt] = False
                todo = t[~fail & ~last]
            if not step.any():
                continue
            t = np.flatnonzero(step)
            s = A[t]
            H, c, lower, upper = self.box_problem(qpos[s], posture[s], e[t], R_tool[t], p_tool[t],
                                                  axes[t], anchors[t])
            # From all free, DAQP's tolerance: DAQP's point where the optimum is near a bound.
            dq, _ = solve_box_qp(H, c, lower, upper, None, _DAQP_PRIMAL_TOLERANCE)
            clear = ~dirty[s]  # ArmIK's QP with its collision rows
            for i, r in enumerate(self.collision_rows(R_body[t], p_body[t], axes[t], anchors[t])):
                if r is None or not clear[i]:
                    clear[i] = False
                    continue
                G, h = r
                if not G.shape[0] or np.all(G[:, self._arm] @ dq[i] <= h):
                    continue  # the box's optimum satisfies the rows: it is the optimum
                full = np.any(G[:, self._off_arm] != 0.0)
                x = self._row_step(H[i], c[i], lower[i], upper[i], G, h, qpos[s[i]], e[t[i]],
                                   full)
                if x is None:  # let mink say why
                    clear[i] = False
                    continue
                self.row_iterations += 1
                if full:
                    qpos[s[i], self._off_arm] += x[self._off_arm] / IK_DT * IK_DT
                    dirty[s[i]] |= bool(np.any(x[self._off_arm] != 0.0))
                    x = x[self._arm]
                dq[i] = x
            moved = s[clear]
            q[moved] += dq[clear] / IK_DT * IK_DT  # as mink integrates the velocity it returns
            for chain in s[~clear]:
                post = home.copy()
                post[self._arm] = posture[chain]
                qpos[chain] += ik.velocity(self.arm, qpos[chain], T[chain, waypoint[chain]],
                                           post) * IK_DT
                dirty[chain] |= bool(np.any(qpos[chain, self._off_arm] != home[self._off_arm]))
                self.fallback_iterations += 1
            used[s] += 1
        return ChainBatch(Q, PE, RE, failed, first, solves, total)
