"""The support pipeline's shooting problem: the person's motion out of the held item, scored.

Candidates are smooth offsets (zero at the critical points, §6.0.2) of the
hips and knees (the pelvis and the ankles follow so that the feet stay flat
where they stand: :class:`doffsim.ik.feet.PlantedFeet`, of which
:meth:`doffsim.ik.human_body.BodyIK.offset_map` is the first-order part),
the trunk, the neck and the arms. Each is rolled out in the planning model
(``doffsim.pipelines.planning_model``: only the person moves, servos, no
contacts, 10 ms steps) and scored (:class:`SupportCost`) on: the
hands-to-face distance λ (eq. 4.2 on the 13 face and 10 hand points: a
planning proxy, read from the rollout's site sensors; the executed plans
are scored on surfaces, ``doffsim.metrics.face_region``), the smoothed
REBA cost (eqs. 6.21-6.25, ``doffsim.ergonomics.cost_field``), tracking of
the support motion (target body pose deviation), collisions of the
person's capsules with the robot's (held still) and with the held part
(beyond the intended contact of the worn item at the start), foot drift,
balance (the whole-body centre of mass closer than
:data:`~doffsim.ik.human_body.IK_BALANCE_MARGIN` to the edge of the feet's
support polygon, ``doffsim.metrics.balance``), joint speed above the person's
limits and joint acceleration.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from doffsim import geometry
from doffsim.ergonomics.cost_field import RebaCostField, reba_field_angles
from doffsim.ik.human_body import FEET, IK_BALANCE_MARGIN, PERSON_JOINT_SPEEDS, ROTATION_WEIGHT
from doffsim.metrics.balance import signed_distance
from doffsim.metrics.hands_to_face import DEFAULT_EPS_D, HANDS_TO_FACE_RATE_HZ
from doffsim.optimize.rollout import RolloutEvaluator
from doffsim.pipelines.capsules import nearest_capsule_distance
from doffsim.pipelines.planning_model import (
    STEPS_PER_FRAME,
    body_sensor,
    geom_capsules_from_sensors,
    site_sensor,
)
from doffsim.scene.names import HUMAN_PREFIX
from doffsim.stance import stance_to_world
from doffsim.validation import FrozenMap

if TYPE_CHECKING:
    from doffsim.pipelines.support import SupportSetup

#: Offset bounds per dimension [rad]: legs, trunk and neck, arms.
OFFSET_BOUNDS = np.array([0.3, 0.3, *[0.25] * 6, *[0.3] * 8])
#: Initial sampling std of the offsets, as a fraction of their bounds.
STD_FRACTION = 0.03
#: Clearance the person keeps from the robot [m]; closer costs (unless the
#: capsule started closer, as the face does at the held item's tool).
ROBOT_CLEARANCE = 0.05
#: Clearance the person keeps from the held part [m] (same exception: the
#: worn item touches the head at the start).
ITEM_CLEARANCE = 0.01
#: Cost weights (doffsim choices; each term's unit is in :meth:`SupportCost._costs`).
WEIGHTS = FrozenMap({
    "hands_to_face": 1.0,
    "reba": 0.1,
    "tracking": 20.0,
    "robot_collision": 2000.0,
    "item_collision": 2000.0,
    "feet": 2000.0,
    "balance": 20000.0,
    "joint_speed": 10.0,
    "smoothness": 2e-4,
})
#: Collisions are checked every this many frames (40 ms).
COLLISION_EVERY = 2
#: Points sampled along each human capsule for the robot clearance.
CAPSULE_SAMPLES = 4
#: Capsules of the person below this height at the start [m] (legs, feet)
#: are left out of the clearances (the robot's arms and the item are at the
#: face and the torso).
LEG_HEIGHT = 0.5


def _segment_point_distance(a: np.ndarray, b: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Distances (..., m, p) from segments a-b (..., m, 3) to fixed points (p, 3) [m].

    Expanded into matrix products as :func:`doffsim.pipelines.capsules.point_capsule_distance`
    (no (..., m, p, 3) temporary): |p − a − t·ab|² = |p − a|² − 2t (p − a)·ab + t² |ab|².
    """
    ab = b - a
    ab2 = np.maximum(np.einsum("...i,...i->...", ab, ab), 1e-12)[..., None]
    a_ab = np.einsum("...i,...i->...", a, ab)[..., None]
    pa_ab = ab @ points.T - a_ab  # (..., m, p): (p − a)·ab
    t = np.clip(pa_ab / ab2, 0.0, 1.0)
    pa2 = (np.einsum("pi,pi->p", points, points) - 2.0 * (a @ points.T)
           + np.einsum("...i,...i->...", a, a)[..., None])
    return np.sqrt(np.maximum(pa2 - 2.0 * t * pa_ab + t * t * ab2, 0.0))


class SupportCost:
    """The batched cost of candidate offsets (see the module docstring).

    Args:
        setup: The built support problem.
        evaluator: An open rollout evaluator on ``setup.planning.model``.
        field: The smoothed REBA cost field over ``COST_FIELD_DIMS``.
    """

    def __init__(self, setup: SupportSetup, evaluator: RolloutEvaluator,
                 field: RebaCostField) -> None:
        self.setup, self.evaluator, self.field = setup, evaluator, field
        p = setup.planning
        model = p.model
        joints = [model.joint(HUMAN_PREFIX + name).id for name in setup.joint_names]
        self.lower, self.upper = model.jnt_range[joints].T
        self.dt = float(setup.times[1] - setup.times[0])
        self.bodies = {name: (body_sensor(p, HUMAN_PREFIX + name, "pos"),
                              body_sensor(p, HUMAN_PREFIX + name, "quat"))
                       for name in p.human_bodies}
        self.face = [site_sensor(p, s, "pos") for s in p.face_sites]
        self.hands = [site_sensor(p, s, "pos") for s in p.hand_sites]
        self.target = setup.T_world_body_target
        # The person's mass distribution (human-only model), the support
        # polygon where the feet stand, and the stance frame they are in.
        human = setup.balance.model
        self.mass = np.array([human.body_mass[human.body(name).id] for name in self.bodies])
        self.ipos = np.array([human.body_ipos[human.body(name).id] for name in self.bodies])
        self.polygon = setup.balance.at(setup.q_nominal[0])[1]
        self.feet0 = setup.balance.feet_centre(setup.q_nominal[0])  # [m, stance]
        self.T_stance_world = geometry.inverse(stance_to_world(setup.stance))
        # The nominal's rollout: where the feet are (servo lag moves them a
        # little; the cost is what a candidate adds), and the clearances at
        # the start (the intended contacts).
        nominal = self._rollout(setup.q_nominal[None])
        self.feet_nominal = self._feet(nominal)[0]
        a0, b0, self.radius = geom_capsules_from_sensors(p, nominal[:, :1], p.human_geoms)
        self.upper_body = np.flatnonzero(np.minimum(a0[0, 0, :, 2], b0[0, 0, :, 2]) > LEG_HEIGHT)
        self.robot_d0 = self._robot_distance(a0, b0)[0, 0]
        self.item_d0 = self._item_distance(a0, b0)[0, 0]

    def _feet(self, sens: np.ndarray) -> np.ndarray:
        """Foot positions (..., 2, 3) [m] from sensor data (..., nsensordata)."""
        return np.stack([sens[..., self.bodies[foot][0]] for foot in FEET], axis=-2)

    def joints(self, offsets: np.ndarray) -> np.ndarray:
        """Joint trajectories (batch, n, 28) of offsets (batch, n, 16), clipped to the ranges.

        The feet are put back flat where the nominal has them (``setup.feet``,
        ``setup.feet_step``) after the first-order map.
        """
        dq = np.einsum("nij,bnj->bni", self.setup.offset_map, offsets)
        q = np.clip(self.setup.q_nominal + dq, self.lower, self.upper)
        return np.clip(self.setup.feet(q, self.setup.feet_step), self.lower, self.upper)

    def com_margin(self, poses: dict[str, np.ndarray], feet: np.ndarray) -> np.ndarray:
        """Signed distance (...) [m] of the COM's floor projection inside the support polygon.

        Args:
            poses: Body name -> world pose (..., 4, 4) of every human body.
            feet: The feet's world positions (..., 2, 3) [m] (:meth:`_feet`):
                the polygon moves with them from where they stood.
        """
        com = sum(m * (T[..., :3, 3] + np.einsum("...ij,j->...i", T[..., :3, :3], c))
                  for m, c, T in zip(self.mass, self.ipos, poses.values(), strict=True))
        com = com / self.mass.sum()
        T = self.T_stance_world
        com_stance = com @ T[:3, :3].T + T[:3, 3]
        step = (feet.mean(axis=-2) @ T[:3, :3].T + T[:3, 3])[..., :2] - self.feet0
        return signed_distance(com_stance[..., :2] - step, self.polygon)

    def _rollout(self, q: np.ndarray) -> np.ndarray:
        """Sensor data per frame (batch, n, nsensordata) of joint targets (batch, n, 28)."""
        p = self.setup.planning
        batch, n, _ = q.shape
        controls = np.broadcast_to(p.ctrl0, (batch, n, p.ctrl0.size)).copy()
        controls[..., p.human_actuators] = q
        controls = np.repeat(controls, STEPS_PER_FRAME, axis=1)
        _, sens = self.evaluator.run(p.state0, controls)
        return sens[:, STEPS_PER_FRAME - 1:: STEPS_PER_FRAME]

    def _robot_distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Clearance (..., m_upper) [m] of the upper body's capsules from the robot's."""
        ub = self.upper_body
        radius = self.radius[ub]
        a, b = a[..., ub, :], b[..., ub, :]
        s = np.linspace(0.0, 1.0, CAPSULE_SAMPLES)[:, None, None]
        points = a[..., None, :, :] + s * (b - a)[..., None, :, :]  # (..., k, m, 3)
        d = nearest_capsule_distance(points, self.setup.planning.static["robot"])
        return d.min(axis=-2) - radius

    def _item_distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Clearance (..., m_upper) [m] of the upper body's capsules from the held part."""
        points, point_radius = self.setup.item_points
        ub = self.upper_body
        radius = self.radius[ub]
        d = _segment_point_distance(a[..., ub, :], b[..., ub, :], points) - point_radius
        return d.min(axis=-1) - radius

    def __call__(self, offsets: np.ndarray) -> dict[str, np.ndarray]:
        """The raw cost terms (batch,) of offsets (batch, n, 16), by name (:data:`WEIGHTS`)."""
        q = self.joints(offsets)
        return self._costs(q, self._rollout(q))

    def _costs(self, q: np.ndarray, sens: np.ndarray) -> dict[str, np.ndarray]:
        setup, p = self.setup, self.setup.planning
        poses = {name: geometry.from_pos_quat(sens[..., pos], sens[..., quat])
                 for name, (pos, quat) in self.bodies.items()}
        # λ (eq. 4.2) [m·frame at 30 Hz]: face-hand distances of every frame,
        # the frame sum scaled from the plan's rate to the thesis' 30 Hz.
        face = np.stack([sens[..., s] for s in self.face], axis=-2)
        hands = np.stack([sens[..., s] for s in self.hands], axis=-2)
        fd = np.linalg.norm(face[..., :, None, :] - hands[..., None, :, :], axis=-1).min(
            axis=(-1, -2))
        lam = np.maximum(DEFAULT_EPS_D - fd, 0.0).sum(axis=1) * HANDS_TO_FACE_RATE_HZ * self.dt
        # Smoothed REBA cost [deg]: mean over frames of the worse side.
        angles = reba_field_angles(poses)
        reba = np.maximum(*[self.field.cost(side) for side in angles.values()]).mean(axis=1)
        # Tracking [m]: the target body's pose deviation from the support motion.
        tracking = geometry.pose_error(self.target, poses[setup.body],
                                       rotation_weight=ROTATION_WEIGHT).mean(axis=1)
        # Collisions [m²]: every COLLISION_EVERY-th frame, each capsule's
        # intrusion into its clearance (no closer than it started).
        sub = sens[:, ::COLLISION_EVERY]
        a, b, _ = geom_capsules_from_sensors(p, sub, p.human_geoms)
        robot = np.maximum(np.minimum(self.robot_d0, ROBOT_CLEARANCE)
                           - self._robot_distance(a, b), 0.0)
        item = np.maximum(np.minimum(self.item_d0, ITEM_CLEARANCE)
                          - self._item_distance(a, b), 0.0)
        # Feet [m²]: how far a candidate moves the feet from the nominal's.
        feet = self._feet(sens)
        drift = ((feet - self.feet_nominal) ** 2).sum(axis=-1).mean(axis=(1, 2))
        # Balance [m²]: how far the COM comes closer than IK_BALANCE_MARGIN to
        # the support polygon's edge, squared, mean over frames.
        short = np.maximum(IK_BALANCE_MARGIN - self.com_margin(poses, feet), 0.0)
        balance = (short**2).mean(axis=1)
        # Joint speed above the person's limits [ratio²] and acceleration [(rad/s²)²].
        speed = np.abs(np.diff(q, axis=1)) / self.dt / PERSON_JOINT_SPEEDS
        over = (np.maximum(speed - 1.0, 0.0) ** 2).sum(axis=(1, 2)) / q.shape[1]
        smooth = (np.diff(q, n=2, axis=1) ** 2).sum(axis=(1, 2)) / self.dt**4 / q.shape[1]
        return {
            "hands_to_face": lam,
            "reba": reba,
            "tracking": tracking,
            "robot_collision": (robot**2).sum(axis=-1).mean(axis=1),
            "item_collision": (item**2).sum(axis=-1).mean(axis=1),
            "feet": drift,
            "balance": balance,
            "joint_speed": over,
            "smoothness": smooth,
        }
