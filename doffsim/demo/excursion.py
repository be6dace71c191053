"""A free hand's excursion from the script and back: face touches and adjustments.

The script runner (``doffsim.demo.generate``) owns one :class:`Excursions`.
At a step boundary where a face touch (``doffsim.demo.face_touch``) or an
adjustment (``doffsim.demo.adjustment``) is due it asks for the way
(:meth:`Excursions.plan_touch`, :meth:`Excursions.plan_adjustment`: servo
targets of the hand's arm only, or None when the way is not clear of the worn
item) and runs it (:meth:`Excursions.run`): minimum-jerk legs out, a rest,
and the same legs back to where the arm was.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from doffsim.demo.adjustment import ADJUST_PUSHES, ADJUST_SHORT, ADJUST_SITES
from doffsim.demo.behaviour import FaceTouch
from doffsim.demo.face_touch import (
    APPROACH_CHECKED,
    PATH_SAMPLES,
    TOUCH_MARGIN,
    TOUCH_OFF,
    TOUCH_RETRIES,
    TOUCH_SEED,
    TOUCH_VIA,
    arm_angles,
    arm_geoms,
    human_geoms,
    path_is_clear,
    touch_point,
    touches_item,
)
from doffsim.demo.steps import minimum_jerk, palm_rotation
from doffsim.human import names
from doffsim.ik.human import HandTarget
from doffsim.scene.names import HUMAN_PREFIX, PPE_PREFIX

#: Weight of the palm's orientation on the item in an adjustment [m/rad]
#: (the scripts' grasps use the same, ``doffsim.demo.generate``).
PALM_COST = 0.05


class Excursions:
    """Plans and runs a script runner's excursions (it owns this; no state beyond scratch data).

    Args:
        runner: The script runner (``doffsim.demo.generate._ScriptRunner``):
            its model, data, handle, IK, stance transform, servo targets,
            ticks and the worn item's geoms are used.
        record_hz: The runner's control rate [Hz].
    """

    def __init__(self, runner, record_hz: float) -> None:
        self.runner = runner
        self.record_hz = record_hz  # the runner's control rate [Hz]
        self._arm = {side: np.array([j in names.arm_joints(side) for j in names.JOINTS])
                     for side in names.SIDES}
        self._scratch: mujoco.MjData | None = None  # the scene, posed for path checks
        self._body: mujoco.MjData | None = None  # the IK's body, posed for hand-head gaps
        self._head_geoms = np.zeros(0, dtype=int)

    # Planning ----------------------------------------------------------------
    def _start(self, side: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The arm mask, the via posture and the IK seed from where the servos are."""
        q_back = self.runner.q_target
        q_via, seed = q_back.copy(), q_back.copy()
        for q, angles in ((q_via, TOUCH_VIA), (seed, TOUCH_SEED)):
            for joint, value in arm_angles(side, angles).items():
                q[names.JOINTS.index(joint)] = value
        return self._arm[side], q_via, seed

    def _solve(self, side: str, world: np.ndarray, seed: np.ndarray, q_via: np.ndarray,
               rotation: np.ndarray | None = None) -> np.ndarray:
        """The IK's joints with the hand's site at ``world`` (posture: the elbow out)."""
        r = self.runner
        goal = r.T_stance_world[:3, :3] @ world + r.T_stance_world[:3, 3]
        target = HandTarget(goal) if rotation is None else HandTarget(goal, rotation, PALM_COST)
        result = r.ik.solve(seed, {side: target}, posture=q_via, max_iterations=400)
        if rotation is not None and not result.converged:
            # The palm's orientation out of the arm's reach: the hand turned.
            result = r.ik.solve(seed, {side: HandTarget(goal)}, posture=q_via,
                                max_iterations=400)
        return result.q

    def _clear(self, side: str, way: Sequence[np.ndarray]) -> bool:
        """Whether the upper arm and forearm keep clear of the item from the via posture on."""
        r = self.runner
        s = np.linspace(0.0, 1.0, PATH_SAMPLES)[:, None]
        path = np.concatenate([way[0] + s * (way[1] - way[0]),
                               way[1] + APPROACH_CHECKED * s * (way[2] - way[1])])
        if self._scratch is None:
            self._scratch = mujoco.MjData(r.model)
        return path_is_clear(r.model, r.data, self._scratch, r.handle.human.qpos, path,
                             arm_geoms(r.model, side, ("upper_arm", "forearm")), r.item_geoms)

    def hand_head_gap(self, q: np.ndarray, side: str) -> float:
        """Least distance of the hand's collision geoms to the head's at ``q`` [m], < 0 inside."""
        model = self.runner.ik.model
        if self._body is None:
            self._body = mujoco.MjData(model)
            self._head_geoms = human_geoms(model, ("head",), prefix="")
        self._body.qpos[:] = q
        mujoco.mj_kinematics(model, self._body)
        fromto = np.zeros(6)
        return min(mujoco.mj_geomDistance(model, self._body, int(a), int(b), 0.5, fromto)
                   for a in arm_geoms(model, side, ("hand",), prefix="")
                   for b in self._head_geoms)

    def plan_touch(self, touch: FaceTouch, side: str) -> tuple[np.ndarray, ...] | None:
        """A touch's way (via, off the face, at the face), or None if it is not clear."""
        r = self.runner
        world = touch_point(r.model, r.data, touch.region, side)
        forward = r.data.xmat[r.model.body(HUMAN_PREFIX + "head").id].reshape(3, 3)[:, 0]
        arm, q_via, seed = self._start(side)
        way = [q_via]
        for standoff in (TOUCH_OFF, 0.0):
            for _ in range(TOUCH_RETRIES + 1):
                q = self._solve(side, world + standoff * forward, seed, q_via)
                gap = self.hand_head_gap(q, side)
                if gap >= 0.0:
                    break
                standoff += TOUCH_MARGIN - gap  # the hand in the head: aim further out
            way.append(np.where(arm, q, r.q_target))
            seed = q
        return tuple(way) if self._clear(side, way) else None

    def plan_adjustment(self, task: str) -> tuple[np.ndarray, ...] | None:
        """An adjustment's way (via, off the item, on it, pushed), or None if not clear."""
        r = self.runner
        side, name = ADJUST_SITES[task]
        site = r.model.site(PPE_PREFIX + name).id
        R_site = r.data.site_xmat[site].reshape(3, 3)
        head = r.data.xmat[r.model.body(HUMAN_PREFIX + "head").id].reshape(3, 3)
        on_item = r.data.site_xpos[site] - ADJUST_SHORT * R_site[:, 2]
        rotation = r.T_stance_world[:3, :3] @ palm_rotation(side, R_site[:, 2])
        arm, q_via, seed = self._start(side)
        way = [q_via]
        for point in (on_item - TOUCH_OFF * R_site[:, 2], on_item,
                      on_item + ADJUST_PUSHES[task] * head[:, 2]):
            q = self._solve(side, point, seed, q_via, rotation)
            way.append(np.where(arm, q, r.q_target))
            seed = q
        return tuple(way) if self._clear(side, way) else None

    # Running -----------------------------------------------------------------
    def run(self, side: str, way: Sequence[np.ndarray], shares: Sequence[float], reach: float,
            dwell: float, back: float, stop_on_item: bool) -> bool:
        """The hand out along ``way``, a rest, and back the same way to where it was.

        Args:
            side: The hand.
            way: Servo targets of the legs out (the first the via posture).
            shares: Each leg's share of ``reach`` and ``back``.
            reach: The way out at nominal speed [s] (divided by the subject's speed).
            dwell: The rest at the end [s].
            back: The way back [s].
            stop_on_item: The legs after the first stop where the arm meets the
                item (a face touch lands on goggles or a visor); the first
                always does.

        Returns:
            False if the arm met the item on its way out to the via posture:
            it went back at once, and the excursion did not happen.
        """
        r = self.runner
        speed = r.subject.style.speed
        arm = self._arm[side]
        q_back = r.q_target.copy()
        limb = arm_geoms(r.model, side)

        def go(q_from: np.ndarray, q_to: np.ndarray, seconds: float, stop: bool) -> bool:
            ticks = max(1, round(seconds / speed * self.record_hz))
            for k in range(1, ticks + 1):
                r.q_target = q_from + minimum_jerk(k / ticks) * (q_to - q_from)
                r.tick()
                if stop and touches_item(r.data, limb, r.item_geoms):
                    # The arm stops where it meets the item (servo targets where it is).
                    r.q_target = np.where(arm, r.data.qpos[r.handle.human.qpos], q_back)
                    return True
            return False

        starts = (q_back, *way[:-1])
        if go(starts[0], way[0], reach * shares[0], True):
            go(r.q_target.copy(), q_back, back * shares[0], False)
            return False
        for q_from, q_to, share in zip(starts[1:], way[1:], shares[1:], strict=True):
            if go(q_from, q_to, reach * share, stop_on_item):
                break
        r.hold(dwell / speed)
        for q_to, share in zip((*way[-2::-1], q_back), shares[::-1], strict=True):
            go(r.q_target.copy(), q_to, back * share, False)
        return True
