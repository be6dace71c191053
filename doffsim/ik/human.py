"""Differential IK of the doffsim human with mink: hands to targets, a posture for the rest.

IK runs on the subject's human-only model, whose world frame is the stance
frame, so targets are given in the stance frame. Tasks: a frame task per
hand (the hand's grasp site; position, and a weaker orientation), a posture
task that holds the body near a target posture (lumbar, neck, legs) and keeps
the feet where they stand (a high cost on the root joints), joint limits, and
a collision limit that keeps the hands and forearms out of the head and
torso (the physics does not collide the person with itself).

Build (``HumanIK``) and solve (``HumanIK.solve``) are separate.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple

import mink
import numpy as np

from doffsim import contacts
from doffsim.errors import InvalidValueError, unknown_name
from doffsim.human import names
from doffsim.human.anthropometry import Anthropometry
from doffsim.human.model import build_human
from doffsim.ik.limits import JointBoxLimit, NearCollisionLimit
from doffsim.ik.qp import PostureTask, solve_ik_velocity

POSITION_TOLERANCE = 0.005  # [m]: a hand within 5 mm of its target has arrived
IK_DT = 0.02  # [s] integration step (limits see it)
IK_DAMPING = 1e-3
#: Posture costs: the root (where the feet are) is all but fixed; the trunk
#: and neck follow their targets; the arms are free for the hand tasks.
ROOT_COST = 100.0
SPINE_COST = 2.0
LEG_COST = 1.0
ARM_COST = 0.02
#: Joint speed limits of the IK [rad/s]. They bound each IK step (IK_DT):
#: small steps keep the linearised collision limit from tunnelling a forearm
#: through the head (STACK_NOTES.md); they are not the person's speed.
ARM_SPEED = 1.5
SPINE_SPEED = 1.0
#: Closest a hand or forearm may come to the head or trunk [m].
SELF_CLEARANCE = 0.01


class HandTarget(NamedTuple):
    """Where a hand's grasp site should go, in the stance frame.

    Attributes:
        position: Target position (3,) [m].
        rotation: Target orientation (3, 3), or None for position only.
        orientation_cost: Weight of the orientation error against the
            position error [1/rad vs 1/m].
    """

    position: np.ndarray
    rotation: np.ndarray | None = None
    orientation_cost: float = 0.1


class HumanIkResult(NamedTuple):
    """Result of a human IK solve.

    Attributes:
        q: The human's joint values (28,), in ``names.JOINTS`` order.
        converged: Every hand within POSITION_TOLERANCE of its target.
        position_errors: Side -> hand position error [m].
        iterations: IK iterations used.
    """

    q: np.ndarray
    converged: bool
    position_errors: Mapping[str, float]
    iterations: int


class HumanIK:
    """Hand IK for one subject's body.

    Args:
        anthropometry: The subject.
    """

    def __init__(self, anthropometry: Anthropometry) -> None:
        self.model = build_human(anthropometry)
        # The physics never collides the person with itself, and mink's
        # collision limit drops pairs that cannot collide: make this
        # kinematic copy self-colliding so the limit sees hand-head pairs.
        collision = self.model.geom_group == 3
        self.model.geom_conaffinity[collision] |= contacts.HUMAN
        self.configuration = mink.Configuration(self.model)
        self._hands = {
            side: mink.FrameTask(
                names.grasp_site(side),
                "site",
                position_cost=1.0,
                orientation_cost=0.0,
                lm_damping=1.0,
            )
            for side in names.SIDES
        }
        self._posture = PostureTask(self.model, cost=self._posture_costs())
        joint_speed = {
            j: (SPINE_SPEED if j in names.SPINE_JOINTS else ARM_SPEED)
            for j in names.UPPER_BODY_JOINTS
        }
        self._limits = [
            JointBoxLimit(self.model, joint_speed),  # joint ranges and speeds
            NearCollisionLimit(
                self.model,
                self._self_collision_pairs(),
                minimum_distance_from_collisions=SELF_CLEARANCE,
                collision_detection_distance=0.10,
            ),
        ]

    def _posture_costs(self) -> np.ndarray:
        cost = np.empty(self.model.nv)
        for name in names.JOINTS:
            dof = self.model.joint(name).dofadr[0]
            if name in names.ROOT_JOINTS:
                cost[dof] = ROOT_COST
            elif name in names.SPINE_JOINTS:
                cost[dof] = SPINE_COST
            elif name in names.LEG_JOINTS:
                cost[dof] = LEG_COST
            else:
                cost[dof] = ARM_COST
        return cost

    def _self_collision_pairs(self) -> list[tuple[list[int], list[int]]]:
        def geoms(bodies: list[str]) -> list[int]:
            ids = {self.model.body(b).id for b in bodies}
            return [
                g
                for g in range(self.model.ngeom)
                if self.model.geom_bodyid[g] in ids and self.model.geom_group[g] == 3
            ]

        limbs = [f"{s}_{p}" for s in names.SIDES for p in ("hand", "forearm")]
        return [(geoms(limbs), geoms(["head", "torso", "pelvis"]))]

    def solve(
        self,
        q_init: np.ndarray,
        hands: Mapping[str, HandTarget],
        posture: np.ndarray | None = None,
        max_iterations: int = 200,
    ) -> HumanIkResult:
        """Moves the hands toward their targets from ``q_init``.

        Args:
            q_init: Start configuration (28,).
            hands: Side -> target; a hand not listed is left to the posture task.
            posture: Posture target (28,), default ``q_init``.
            max_iterations: Iteration budget.
        """
        q = np.asarray(q_init, dtype=float)
        if q.shape != (self.model.nq,) or not np.isfinite(q).all():
            raise InvalidValueError(
                f"q_init must be {self.model.nq} finite joint values, got shape {q.shape}"
            )
        for side in hands:
            if side not in names.SIDES:
                raise unknown_name("hand", side, names.SIDES)
        self.configuration.update(q)
        tasks: list[mink.Task] = [self._posture]
        self._posture.set_target(q if posture is None else np.asarray(posture, dtype=float))
        for side, target in hands.items():
            task = self._hands[side]
            T = np.eye(4)
            T[:3, 3] = target.position
            if target.rotation is not None:
                T[:3, :3] = target.rotation
                task.set_orientation_cost(target.orientation_cost)
            else:
                task.set_orientation_cost(0.0)
            task.set_target(mink.SE3.from_matrix(T))
            tasks.append(task)
        errors: dict[str, float] = {}
        for iteration in range(max_iterations + 1):
            errors = {
                side: float(np.linalg.norm(self._hands[side].compute_error(self.configuration)[:3]))
                for side in hands
            }
            if all(e < POSITION_TOLERANCE for e in errors.values()) or iteration == max_iterations:
                break
            velocity = solve_ik_velocity(self.configuration, tasks, IK_DT, IK_DAMPING,
                                         self._limits)
            self.configuration.integrate_inplace(velocity, IK_DT)
        converged = all(e < POSITION_TOLERANCE for e in errors.values())
        return HumanIkResult(self.configuration.q.copy(), converged, errors, iteration)

    def site_pose(self, q: np.ndarray, site: str) -> np.ndarray:
        """T_stance_site (4, 4) of a human site at configuration ``q``."""
        self.configuration.update(np.asarray(q, dtype=float))
        return self.configuration.get_transform_frame_to_world(site, "site").as_matrix()
