"""Faster equivalents of mink's limits: the same constraints, fewer QP rows.

Collision avoidance. ``mink.CollisionAvoidanceLimit`` returns one QP row per geom pair it watches
(657 for Baxter's two arms against the torso and each other), and every pair
farther apart than the detection distance gets the row ``0 · Δq <= ∞``. Such
a row constrains nothing, but the QP solver still carries it: with Baxter's
arms it made one IK iteration 1.6 times as slow as without collision limits
(``benchmarks/run.py``, ``ik_iterations_per_second``). :class:`NearCollisionLimit`
returns the same constraint without those rows, and culls the far pairs by
their bounding spheres (:class:`doffsim.ik.broadphase.SpherePairs`).

The rows it keeps are mink's own (``compute_contact_normal_jacobian``, the
same bound and sign), so the feasible set of every QP is unchanged.

Joint limits. mink's ``ConfigurationLimit`` and ``VelocityLimit`` are two
boxes on the step ``Δq`` (4 rows per joint, rebuilt every iteration);
:class:`JointBoxLimit` is their intersection, one box (2 rows per joint,
the matrix built once), for models of hinge and slide joints.
"""

from __future__ import annotations

import mink
import mujoco
import numpy as np
from mink.limits.collision_avoidance_limit import compute_contact_normal_jacobian

from doffsim.errors import InvalidValueError
from doffsim.ik.broadphase import SpherePairs

_BOX_JOINTS = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))


class NearCollisionLimit(mink.CollisionAvoidanceLimit):
    """``mink.CollisionAvoidanceLimit`` without the rows of pairs out of detection range.

    Takes mink's arguments (``model``, ``geom_pairs``, distances, gain, ...).
    """

    def __init__(self, model: mujoco.MjModel, *args, **kwargs) -> None:
        super().__init__(model, *args, **kwargs)
        self._pairs = SpherePairs(model, self.geom_id_pairs, self.collision_detection_distance)

    def compute_qp_inequalities(self, configuration: mink.Configuration,
                                dt: float) -> mink.Constraint:
        """The rows (``G Δq <= h``) of mink's limit for the pairs within the detection distance."""
        model, data = self.model, configuration.data
        distmax = self.collision_detection_distance
        rows, dists = [], []
        pairs = self._pairs
        for idx in pairs.near(data):
            g1, g2 = int(pairs.geom1[idx]), int(pairs.geom2[idx])
            dist = mujoco.mj_geomDistance(model, data, g1, g2, distmax, self._fromto)
            if abs(dist - distmax) < 1e-12:  # farther than distmax (mink's test)
                continue
            rows.append(compute_contact_normal_jacobian(
                model, data, g1, g2, self._fromto, self._normal, self._jac1, self._jac2))
            dists.append(dist)
        if not rows:
            return mink.Constraint()
        bounds, signs = self.row_bounds(np.array(dists), dt)
        return mink.Constraint(G=signs[:, None] * np.array(rows), h=bounds)

    def row_bounds(self, dist: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Mink's bound ``h`` (k,) and row sign (k,) of pairs at distances ``dist`` (k,) [m].

        ``h = gain (d − d_min) / dt + relaxation`` (``relaxation`` within
        ``d_min``); the normal row is negated unless the geoms overlap.
        """
        d_min = self.minimum_distance_from_collisions
        bounds = np.where(dist > d_min, self.gain * (dist - d_min) / dt + self.bound_relaxation,
                          self.bound_relaxation)
        return bounds, np.where(dist >= 0, -1.0, 1.0)


class JointBoxLimit(mink.Limit):
    """mink's ``ConfigurationLimit(model, gain)`` and ``VelocityLimit(model, velocities)`` in one.

    Per degree of freedom ``i`` the step is bounded by
    ``-min(gain (q_i - lower_i), v_i dt) <= Δq_i <= min(gain (upper_i - q_i), v_i dt)``,
    each term computed as mink computes it.

    Args:
        model: A model of hinge and slide joints.
        velocities: Joint name -> speed limit [rad/s or m/s] (mink's VelocityLimit).
        gain: mink's ConfigurationLimit gain.

    Raises:
        InvalidValueError: For a model with free or ball joints.
    """

    def __init__(self, model: mujoco.MjModel, velocities, gain: float = 0.95) -> None:
        odd = [model.joint(j).name for j in range(model.njnt)
               if int(model.jnt_type[j]) not in _BOX_JOINTS]
        if odd:
            raise InvalidValueError(f"JointBoxLimit takes hinge and slide joints only; got {odd}")
        configuration = mink.ConfigurationLimit(model, gain=gain)
        velocity = mink.VelocityLimit(model, velocities)
        self.gain = gain
        qposadr = model.jnt_qposadr[model.dof_jntid]  # dof -> its qpos entry
        self._cfg = np.asarray(configuration.indices, dtype=np.int64)
        self._cfg_q = qposadr[self._cfg]
        self._lower = configuration.lower[self._cfg_q]
        self._upper = configuration.upper[self._cfg_q]
        self._speed = np.full(model.nv, np.inf)
        if len(velocity.indices):
            self._speed[np.asarray(velocity.indices, dtype=np.int64)] = velocity.limit
        limited = np.zeros(model.nv, dtype=bool)
        limited[self._cfg] = True
        limited |= np.isfinite(self._speed)
        self._rows = np.flatnonzero(limited)
        eye = np.eye(model.nv)[self._rows]
        self._G = np.vstack([eye, -eye])
        self._G.setflags(write=False)
        # The speed steps v dt of all and of the configuration-limited dofs,
        # cached for the dt they were computed at.
        self._step_dt = self._step = self._step_cfg = None

    def step_bounds(self, qpos: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """The box ``−down <= Δq <= up`` at configurations ``qpos`` (..., nq): ``(down, up)``.

        Both (..., nv) [rad or m], ``inf`` on degrees of freedom without limits.
        """
        if dt != self._step_dt:
            step = self._speed * dt
            self._step, self._step_cfg, self._step_dt = step, step[self._cfg], dt
        q = qpos[..., self._cfg_q]
        up = np.broadcast_to(self._step, (*q.shape[:-1], self._step.size)).copy()
        down = up.copy()
        up[..., self._cfg] = np.minimum(self._step_cfg, self.gain * (self._upper - q))
        down[..., self._cfg] = np.minimum(self._step_cfg, self.gain * (q - self._lower))
        return down, up

    def compute_qp_inequalities(self, configuration: mink.Configuration,
                                dt: float) -> mink.Constraint:
        """``G Δq <= h`` with ``G = [I; -I]`` over the limited degrees of freedom."""
        if not self._rows.size:
            return mink.Constraint()
        # data.qpos, read only (mink's ``q`` copies all of it).
        down, up = self.step_bounds(configuration.data.qpos, dt)
        return mink.Constraint(G=self._G, h=np.concatenate([up[self._rows], down[self._rows]]))
