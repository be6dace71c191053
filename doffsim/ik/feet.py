"""The person's feet in the whole-body IK: the centre of mass kept over them, and where they stand.

A person moving out of a held item either leans, the centre of mass (COM)
staying over the feet, or steps. The human model's root slides carry the
whole body (the thesis' translation joint at the feet, §5), so a step is
the feet moving together with the root: both soles translate over the
floor, flat, their placement to each other kept. Two pieces serve
:class:`doffsim.ik.human_body.BodyIK` and the support pipeline:

* :class:`SupportPolygonLimit`: the COM's floor projection kept a margin
  inside the support polygon of the feet, wherever the feet have moved
  (the polygon at the start, carried by the mean displacement of the feet);
* :class:`PlantedFeet`: puts the feet back flat on the floor, where a
  trajectory's frame has them (``step``), after joint values were blended
  (smoothed, retimed, offset by the optimiser): the ankles set the soles'
  pitch, the root x and z slides the ankles' place.
"""

from __future__ import annotations

import mink
import mujoco
import numpy as np

from doffsim.errors import DoffsimError
from doffsim.human import names
from doffsim.human.names import FEET

#: Gain of the balance limit: the fraction of the distance to the margin a
#: step may close (as mink's collision avoidance gain; a linearised
#: constraint, so less than 1).
BALANCE_GAIN = 0.5


class SupportPolygonLimit(mink.Limit):
    """The whole-body COM's floor projection kept ``margin`` inside the feet's support polygon.

    The polygon is the feet's at the start, carried by how far the feet have
    moved since (the mean of the two feet bodies' displacements in the floor
    plane, ``s``; the feet keep their placement to each other, so the soles'
    hull moves with them). One row per polygon edge (inward unit normal
    ``n``, vertex ``a``): the linearised ``n · (c − s + (J_c − J_s) Δq − a)
    >= margin``, the bound scaled by ``gain``, with ``c`` the COM of the
    subtree of ``root`` (``data.subtree_com``), ``J_c`` its Jacobian
    (``mj_jacSubtreeCom``) and ``J_s`` the feet's mean position Jacobian. A
    COM already within the margin is pushed back in. Where the COM is within
    ``step_band`` of an edge's margin, a second row keeps the feet from
    moving in over that edge (``n · J_s Δq <= 0``): a person steps out
    toward the centre of mass, not away from it.

    Args:
        model: The human-only model.
        polygon: The support polygon at the start (k >= 3, 2) [m],
            counter-clockwise (``BodyBalance.support_polygon``).
        feet0: The feet bodies' mean position at the start (2,) [m, floor plane].
        margin: How far inside [m].
        root: The body whose subtree is the person.
        gain: Fraction of the distance to the margin one step may close.
        step_band: How close to an edge's margin the feet may only move out
            over that edge [m] (0: never).
    """

    def __init__(self, model: mujoco.MjModel, polygon: np.ndarray, feet0: np.ndarray,
                 margin: float, root: str = "human", gain: float = BALANCE_GAIN,
                 step_band: float = 0.0) -> None:
        polygon = np.asarray(polygon, dtype=float)
        if polygon.ndim != 2 or polygon.shape[0] < 3 or polygon.shape[1] != 2:
            raise DoffsimError(f"a support polygon needs at least 3 vertices (k, 2); got "
                               f"{polygon.shape}: are both feet on the floor?")
        self.model, self.margin, self.gain = model, float(margin), float(gain)
        self.step_band = float(step_band)
        self.root = int(model.body(root).id)
        self.feet = [int(model.body(foot).id) for foot in FEET]
        self.feet0 = np.asarray(feet0, dtype=float)[:2].copy()
        edge = np.roll(polygon, -1, axis=0) - polygon
        inward = np.stack([-edge[:, 1], edge[:, 0]], axis=1)
        self.normals = inward / np.linalg.norm(inward, axis=1, keepdims=True)
        self.offsets = (self.normals * polygon).sum(axis=1)  # n · a
        self._jac = np.zeros((3, model.nv))
        self._foot_jac = np.zeros((3, model.nv))

    def distances(self, com_xy: np.ndarray, step: np.ndarray | None = None) -> np.ndarray:
        """Distances (k,) [m] of a floor point inside each edge's line (positive inside).

        ``step`` (2,) [m]: how far the feet have moved (default: not at all).
        """
        point = com_xy if step is None else com_xy - step
        return self.normals @ point - self.offsets

    def step(self, data: mujoco.MjData) -> np.ndarray:
        """How far the feet have moved since the start (2,) [m, floor plane]."""
        left, right = self.feet
        return 0.5 * (data.xpos[left, :2] + data.xpos[right, :2]) - self.feet0

    def com_distances(self, data: mujoco.MjData) -> np.ndarray:
        """How far the COM's floor projection is inside each edge of the moved polygon (k,) [m].

        ``data``'s kinematics and ``subtree_com``, as mink's configuration keeps them.
        """
        return self.distances(data.subtree_com[self.root, :2], self.step(data))

    def near_edges(self, distances: np.ndarray) -> np.ndarray:
        """The edges (k,) whose distances [m] (:meth:`com_distances`) are within the step band."""
        return distances < self.margin + self.step_band

    def compute_qp_inequalities(self, configuration: mink.Configuration,
                                dt: float) -> mink.Constraint:
        """``G Δq <= h``: one row per edge (``dt`` unused: a position limit)."""
        model, data = self.model, configuration.data
        mujoco.mj_jacSubtreeCom(model, data, self._jac, self.root)
        J_step = np.zeros((3, model.nv))
        for foot in self.feet:
            mujoco.mj_jacBody(model, data, self._foot_jac, None, foot)
            J_step += 0.5 * self._foot_jac
        d = self.com_distances(data)
        G = -self.normals @ (self._jac[:2] - J_step[:2])
        h = self.gain * (d - self.margin)
        near = self.near_edges(d)
        if near.any():  # the feet step out over the edges the COM nears, never back in
            G = np.vstack([G, self.normals[near] @ J_step[:2]])
            h = np.concatenate([h, np.zeros(int(near.sum()))])
        return mink.Constraint(G=G, h=h)


class PlantedFeet:
    """Puts the feet back flat on the floor where a frame has them: ankles and pelvis from the legs.

    The legs are planar chains under a pelvis that only slides and yaws
    (``doffsim.human.model``): hip flexion ``h`` (axis −y), knee flexion
    ``k`` (+y), ankle flexion ``a`` (−y). A foot's pitch is ``−h + k − a``,
    and its ankle lies at ``p + R_z(ψ) v(h, k)`` with
    ``v = o + R_y(−h) (0, 0, −l_thigh) + R_y(k − h) (0, 0, −l_shank)`` from
    the pelvis origin ``p`` (root slides and yaw ``ψ``), ``o`` the hip's
    offset on the pelvis. Each ankle is set to keep the foot's pitch at
    ``q0``, and the root x and z slides to put the ankles where they stand at
    ``q0`` moved by the frame's step (averaged over the two legs: the same,
    when the legs bend alike); the root y slide and the yaw are left (the
    feet's sideways place is the root's). Exact (``q0`` maps to itself) and
    vectorised: the nonlinear map of which
    :meth:`doffsim.ik.human_body.BodyIK.offset_map`'s follow columns are the
    first-order part. An ankle is kept within its range (the sole then
    tilts: :class:`doffsim.metrics.balance.BalanceCheck` sees it).

    Args:
        model: The human-only model (``build_human``).
        q0: A posture whose feet stand where they must (28,) [rad; m].
    """

    def __init__(self, model: mujoco.MjModel, q0: np.ndarray) -> None:
        index = {name: j for j, name in enumerate(names.JOINTS)}
        self._root = [index[j] for j in ("root_x", "root_z", "root_yaw")]
        self._root_y = index["root_y"]
        self._legs = []
        for side in names.SIDES:
            self._legs.append((
                index[f"{side}_hip_flexion"], index[f"{side}_knee_flexion"],
                index[f"{side}_ankle_flexion"],
                model.body(f"{side}_thigh").pos.copy(),  # hip offset on the pelvis [m]
                -float(model.body(f"{side}_shank").pos[2]),  # thigh length [m]
                -float(model.body(f"{side}_foot").pos[2]),  # shank length [m]
            ))
        self._q0 = np.asarray(q0, dtype=float).copy()
        self._ankles0 = self._ankles(self._q0)
        self._range = model.jnt_range.copy()

    def _ankles(self, q: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """Per leg, the ankle's x, y and z (...) [m] from the pelvis origin (yawed)."""
        yaw = q[..., self._root[2]]
        out = []
        for hip, knee, _, offset, thigh, shank in self._legs:
            h, k = q[..., hip], q[..., knee]
            vx = offset[0] + thigh * np.sin(h) + shank * np.sin(h - k)
            vz = offset[2] - thigh * np.cos(h) - shank * np.cos(h - k)
            out.append((np.cos(yaw) * vx - np.sin(yaw) * offset[1],
                        np.sin(yaw) * vx + np.cos(yaw) * offset[1], vz))
        return out

    def step(self, q: np.ndarray) -> np.ndarray:
        """How far the feet (the ankles' mean) are from where they stood at ``q0`` (..., 2) [m]."""
        q = np.asarray(q, dtype=float)
        now, before = self._ankles(q), self._ankles0
        root = (self._root[0], self._root_y)
        return np.stack([
            q[..., root[axis]] - self._q0[root[axis]]
            + 0.5 * sum(n[axis] - b[axis] for b, n in zip(before, now, strict=True))
            for axis in (0, 1)], axis=-1)

    def __call__(self, q: np.ndarray, step: np.ndarray | None = None) -> np.ndarray:
        """Joint values (..., 28) with the feet flat where ``step`` puts them (a copy of ``q``).

        Args:
            q: Joint values (..., 28) [rad; m].
            step: Where the feet stand, moved from ``q0`` (..., 2) [m] (its
                x is used; the sideways place is the root's); default where
                they stand at ``q0``.
        """
        q = np.array(q, dtype=float)
        ankles = self._ankles(q)
        q0 = self._q0
        for hip, knee, ankle, *_ in self._legs:  # the pitch of q0's foot kept, if the ankle can
            q[..., ankle] = np.clip(
                q0[ankle] + (q[..., knee] - q0[knee]) - (q[..., hip] - q0[hip]),
                *self._range[ankle])
        forward = 0.0 if step is None else np.asarray(step, dtype=float)[..., 0]
        for axis, j, moved in ((0, self._root[0], forward), (2, self._root[1], 0.0)):
            q[..., j] = q0[j] + moved + 0.5 * sum(
                before[axis] - now[axis] for before, now in zip(self._ankles0, ankles,
                                                                strict=True))
        return q
