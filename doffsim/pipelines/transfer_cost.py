"""The transfer's shooting problem: part-pose offsets scored by rollouts of the planning model.

Candidates are smooth offsets of the held part's pose (position and
rotation vector, 6 numbers per knot), zero at the critical points (§6.0.2),
mapped to joint offsets by the arms' damped Jacobian pseudo-inverses at the
nominal (:func:`part_map`; both arms move the same part, so two-arm closure
holds to first order, and its residual is a cost). Each candidate is rolled
out in the planning model (``doffsim.pipelines.planning_model``: servos,
the grasp weld, no contacts) and scored (:class:`TransferCost`) on: pose
deviation Ω of the part relative to the body from the demonstration (eqs.
6.10-6.11 as corrected), curvature deviation ζ (6.12), 1/manipulability
(6.13-6.14), robot-person clearance, part-head penetration and two-arm
closure in the removal phase; legibility toward the robot's bin (6.15-6.18)
in the placement phase; and joint acceleration (smoothness) throughout.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco
import numpy as np

from doffsim import geometry
from doffsim.metrics.deviation import turning_angles
from doffsim.metrics.legibility import legibility
from doffsim.optimize import OffsetSpline, ShootingProblem, build_problem
from doffsim.optimize.rollout import RolloutEvaluator
from doffsim.pipelines.capsules import nearest_capsule_distance_within
from doffsim.pipelines.planning_model import (
    CARRIED,
    STEPS_PER_FRAME,
    PlanningModel,
    body_sensor,
    geom_capsules_from_sensors,
    site_sensor,
)
from doffsim.pipelines.retime import TOOL_SPEED
from doffsim.robot import names as robot_names
from doffsim.scene.names import PPE_PREFIX
from doffsim.validation import FrozenMap

if TYPE_CHECKING:
    from doffsim.pipelines.transfer import TransferSetup

#: Offsets searched: part position [m] and rotation vector [rad] bounds.
OFFSET_BOUNDS = np.array([0.08, 0.08, 0.08, 0.35, 0.35, 0.35])
#: Clearance the robot keeps from the person [m]; closer costs.
CLEARANCE = 0.05
#: Cost weights (doffsim choices; each term is normalised as documented in
#: :func:`_costs`).
WEIGHTS = FrozenMap({
    "deviation": 1.0,
    "curvature": 0.2,
    "inv_manipulability": 0.05,
    "clearance": 50.0,
    "part_head": 200.0,
    "closure": 50.0,
    "legibility": 0.5,
    "smoothness": 1e-4,
    "tool_speed": 100.0,
})
#: Damping of the least-squares part-to-joint map (:func:`part_map`).
DAMPING = 0.05
#: Robot-person clearance is checked every this many frames (80 ms).
CLEARANCE_EVERY = 4
#: Capsules of the person that start below this height [m] (legs, feet) are
#: left out of the robot's clearance: the arms work at the face and torso.
LEG_HEIGHT = 0.5


def part_map(planning: PlanningModel, arms: tuple[str, ...], q: np.ndarray,
             part: str) -> np.ndarray:
    """Damped pseudo-inverse maps from a part pose offset [δp, δθ] to the arms' joint offsets."""
    model = planning.model
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, planning.state0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    part_body = model.body(CARRIED + PPE_PREFIX + part).id
    n, k = q.shape[0], 7 * len(arms)
    out = np.zeros((n, k, 6))
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    for i in range(n):
        for a, arm in enumerate(arms):
            data.qpos[planning.arm_qpos[arm]] = q[i, 7 * a: 7 * a + 7]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        for a, arm in enumerate(arms):
            site = planning.tool_sites[arm]
            mujoco.mj_jacSite(model, data, jacp, jacr, site)
            dofs = planning.arm_dofs[arm]
            J = np.vstack([jacp[:, dofs], jacr[:, dofs]])
            r = data.site_xpos[site] - data.xpos[part_body]
            # A part twist [δp, δθ] moves the rigidly held tool by [δp + δθ × r, δθ].
            twist = np.eye(6)
            twist[:3, 3:] = -_skew(r)
            pinv = J.T @ np.linalg.inv(J @ J.T + DAMPING**2 * np.eye(6))
            out[i, 7 * a: 7 * a + 7] = pinv @ twist
    return out


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


class TransferCost:
    """The batched cost of candidate part offsets (see the module docstring).

    Args:
        setup: The built transfer problem.
        evaluator: An open rollout evaluator on ``setup.planning.model``.
    """

    def __init__(self, setup: TransferSetup, evaluator: RolloutEvaluator) -> None:
        self.setup, self.evaluator = setup, evaluator
        p = setup.planning
        model = p.model
        joint_ranges = []
        for arm in setup.arms:
            for name in robot_names.arm_joints(arm):
                joint_ranges.append(model.joint(name).range)
        self.lower, self.upper = np.array(joint_ranges).T
        self.actuators = np.concatenate([p.arm_actuators[a] for a in setup.arms])
        self.ctrl0 = p.ctrl0
        data = mujoco.MjData(model)
        # The person holds still: their capsules are fixed (legs and feet are
        # out of the arms' way and left out).
        human = p.static["human"]
        self.upper_body = human._replace(**{k: v[human.a[:, 2] > LEG_HEIGHT]
                                             for k, v in human._asdict().items()})
        self.head = p.static["head"]
        self.part_pos = body_sensor(p, CARRIED + PPE_PREFIX + setup.part, "pos")
        self.part_quat = body_sensor(p, CARRIED + PPE_PREFIX + setup.part, "quat")
        self.tool_pos = {arm: site_sensor(p, p.tool_sites[arm], "pos") for arm in setup.arms}
        self.tool_quat = {arm: site_sensor(p, p.tool_sites[arm], "quat") for arm in setup.arms}
        self.cp = setup.changepoint
        self.dt = float(setup.times[1] - setup.times[0])
        self.data = data
        self.jac_frames = np.unique(np.linspace(0, setup.times.size - 1, 8).astype(int))

    def joints(self, offsets: np.ndarray) -> np.ndarray:
        """Joint trajectories (batch, n, 7k) of part offsets (batch, n, 6)."""
        dq = np.einsum("nij,bnj->bni", self.setup.part_map, offsets)
        return np.clip(self.setup.q_nominal + dq, self.lower, self.upper)

    def __call__(self, offsets: np.ndarray) -> dict[str, np.ndarray]:
        """The raw cost terms (batch,) of part offsets (batch, n, 6), by name (:data:`WEIGHTS`)."""
        setup = self.setup
        q = self.joints(offsets)
        batch, n, _ = q.shape
        controls = np.broadcast_to(self.ctrl0, (batch, n, self.ctrl0.size)).copy()
        controls[..., self.actuators] = q
        controls = np.repeat(controls, STEPS_PER_FRAME, axis=1)
        _, sens = self.evaluator.run(setup.planning.state0, controls)
        return self._costs(q, sens[:, STEPS_PER_FRAME - 1 :: STEPS_PER_FRAME])

    def _costs(self, q: np.ndarray, sens: np.ndarray) -> dict[str, np.ndarray]:
        setup, cp = self.setup, self.cp
        batch = q.shape[0]
        part = geometry.from_pos_quat(sens[..., self.part_pos], sens[..., self.part_quat])
        T_body_part = geometry.inverse(setup.T_world_body) @ part[:, : cp + 1]
        # Ω: mean SE(3) log distance to the demonstrated relative pose (1 m per rad).
        deviation = geometry.pose_error(setup.T_body_part_demo, T_body_part).mean(axis=1)
        # ζ: turning angles of the part path against the demonstration's.
        demo_path = (setup.T_world_body @ setup.T_body_part_demo)[:, :3, 3]
        curvature = np.array([np.abs(_turning(part[b, : cp + 1, :3, 3]) - _turning(demo_path))
                              .mean() for b in range(batch)])
        # Clearance of the robot's distal capsules (their two ends) from the
        # person's upper body, every CLEARANCE_EVERY-th frame.
        sub = sens[:, ::CLEARANCE_EVERY]
        a, b2, r = geom_capsules_from_sensors(setup.planning, sub, setup.planning.robot_geoms)
        points = np.concatenate([a, b2], axis=-2)  # (batch, n/k, 2m, 3)
        radius = np.concatenate([r, r])
        # Only distances below CLEARANCE count; farther points read +inf.
        d = nearest_capsule_distance_within(points, self.upper_body,
                                            CLEARANCE + float(radius.max())) - radius
        gap = np.maximum(CLEARANCE - d.min(axis=-1), 0.0)
        clearance = (gap**2).mean(axis=1)
        # The held part must not sink into the head (it starts touching it).
        ia, ib, ir = geom_capsules_from_sensors(setup.planning, sub, setup.planning.item_geoms)
        item_points = np.concatenate([ia, 0.5 * (ia + ib), ib], axis=-2)
        item_radius = np.concatenate([ir, ir, ir])
        # Only sinking in counts (di < -5 mm): farther points read +inf.
        di = nearest_capsule_distance_within(item_points, self.head,
                                             float(item_radius.max())) - item_radius
        sink = np.maximum(-0.005 - di.min(axis=-1), 0.0)
        part_head = (sink**2).mean(axis=1)
        # Two-arm closure: the tools' relative pose stays as it was at frame 0.
        closure = np.zeros(batch)
        if len(setup.arms) == 2:
            T = [geometry.from_pos_quat(sens[..., self.tool_pos[arm]],
                                        sens[..., self.tool_quat[arm]]) for arm in setup.arms]
            rel = geometry.inverse(T[0]) @ T[1]
            closure = geometry.pose_error(rel[:, :1], rel, rotation_weight=0.1).max(axis=1)
        # 1/MS from the Jacobians at a few frames of every candidate.
        inv_manip = self._inverse_manipulability(q)
        # Legibility of the placement (toward the bin, not back to the face).
        lead = setup.arms[-1]
        tool = sens[..., self.tool_pos[lead]][:, cp:]
        duration = (tool.shape[1] - 1) * self.dt
        legible = np.array([legibility(tool[b], setup.goals, 0, duration) for b in range(batch)])
        smooth = (np.diff(q, n=2, axis=1) ** 2).sum(axis=(1, 2)) / self.dt**4 / q.shape[1]
        # Tool speed above the limit near the person (the removal phase) [m/s].
        speed = np.zeros(batch)
        for arm in setup.arms:
            p = sens[..., self.tool_pos[arm]][:, : cp + 1]
            v = np.linalg.norm(np.diff(p, axis=1), axis=-1) / self.dt
            speed += (np.maximum(v - TOOL_SPEED, 0.0) ** 2).mean(axis=1)
        return {
            "deviation": deviation,
            "curvature": curvature,
            "inv_manipulability": inv_manip,
            "clearance": clearance,
            "part_head": part_head,
            "closure": closure,
            "legibility": 1.0 - legible,
            "smoothness": smooth,
            "tool_speed": speed,
        }

    def _inverse_manipulability(self, q: np.ndarray) -> np.ndarray:
        p, data = self.setup.planning, self.data
        model = p.model
        mujoco.mj_setState(model, data, p.state0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
        out = np.zeros(q.shape[0])
        for b in range(q.shape[0]):
            total = 0.0
            for i in self.jac_frames:
                for a, arm in enumerate(self.setup.arms):
                    data.qpos[p.arm_qpos[arm]] = q[b, i, 7 * a: 7 * a + 7]
                mujoco.mj_kinematics(model, data)
                mujoco.mj_comPos(model, data)
                for arm in self.setup.arms:
                    mujoco.mj_jacSite(model, data, jacp, jacr, p.tool_sites[arm])
                    dofs = p.arm_dofs[arm]
                    J = np.vstack([jacp[:, dofs], jacr[:, dofs]])
                    total += float(np.prod(np.linalg.svd(J, compute_uv=False)))
            out[b] = len(self.jac_frames) / max(total, 1e-12)
        return out


def _turning(points: np.ndarray) -> np.ndarray:
    return turning_angles(points, min_step=1e-3)


def build_transfer_problem(setup: TransferSetup, evaluator: RolloutEvaluator,
                           knots: int = 8) -> ShootingProblem:
    """The shooting problem of a built transfer, without solving it.

    Its decision variables are spline knots of the part's 6-D offset from
    the demonstrated motion (``setup.fixed`` frames pinned); its cost rolls
    the candidates out in ``evaluator`` (the planning model) and weighs the
    terms of :data:`WEIGHTS`. ``problem.cost_fn.joints(trajectories)`` maps
    offsets to the robot's joint trajectories.

    Args:
        setup: From :func:`build_transfer`.
        evaluator: An open rollout evaluator on ``setup.planning.model``.
        knots: Spline knots of the offset.
    """
    n = setup.q_nominal.shape[0]
    spline = OffsetSpline(n, knots, 6, fixed=setup.fixed)
    return build_problem(np.zeros((n, 6)), spline, TransferCost(setup, evaluator),
                         weights=dict(WEIGHTS), lower=-OFFSET_BOUNDS, upper=OFFSET_BOUNDS,
                         std=0.3 * OFFSET_BOUNDS)
