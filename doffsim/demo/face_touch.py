"""Habitual face touches carried out in the physics: a free hand to the face and back.

A touch (:class:`~doffsim.demo.behaviour.FaceTouch`) is due at a time of the
demonstration; the script runner (``doffsim.demo.generate``) carries it out
at the first step boundary after that time where a hand can make it: the
drawn hand, else the other one. A hand can when it holds no part, is not
about to grasp one, and its way to the face is clear of the worn item
(:func:`path_is_clear`); if no hand can before the script ends, the
touch does not happen. The hand goes to the region's face point
(:func:`touch_point`) and back to where it was:

1. the human IK (``doffsim.ik.human``) solves for the hand on the point,
   keeping the IK's 1 cm self-clearance to the head; only that arm's joints
   take the solution, so the rest of the body (and a part the other hand
   holds) stays where it was;
2. the arm's servo targets follow minimum-jerk paths there over ``reach``
   seconds (divided by the subject's speed), shared by :data:`TOUCH_LEGS`:
   to :data:`TOUCH_VIA` (the elbow out, the hand by the shoulder), to the hand
   :data:`TOUCH_OFF` in front of the point (a second IK solve), and onto it
   (the slowest leg: the arm's servos overshoot less); the reach stops
   where the arm first touches the item: on the way to the face, a touch of
   the face through the goggles or the visor lands on them, as it does on a
   person; on the way out to :data:`TOUCH_VIA` (an item falling past the
   arm), the arm goes back and the touch waits for a later boundary (the
   attempt is recorded, ``reached`` false);
3. the hand rests for ``dwell`` seconds, then goes back the same way over
   ``back`` seconds to its servo targets from before the touch (straight
   from the face to the via posture in joint space, a p95 male's hand
   passed 2 cm into his jaw).

Why the way must be clear: the items are rigid. Leaning into the apron's
removal, a p5 female's upper arm on its way to the mouth pressed the rigid
apron's side panel with 50-76 N and broke its waist tie (25 N), where a
real apron would give. Such a touch waits until the way is clear.

The executed touches and cut-short attempts are the demonstration's
``face_touches`` (:class:`TouchRecord`); a study counts those that reached
the face.
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

from doffsim.demo.behaviour_rates import FACE_REGIONS
from doffsim.errors import unknown_name
from doffsim.human import names
from doffsim.scene.names import HUMAN_PREFIX

#: A starting arm posture for the IK's reach to the face [rad]: the upper arm
#: forward and in, the elbow bent (an IK seed, like the scripts' own).
TOUCH_SEED = {"shoulder_flexion": np.radians(50.0), "shoulder_abduction": np.radians(10.0),
              "shoulder_rotation": np.radians(30.0), "elbow_flexion": np.radians(130.0)}
#: The arm passes this posture on the way to the face and back [rad]: the
#: elbow out to the side and bent, the hand by the shoulder, so the forearm
#: rises beside the trunk, not through a worn apron or coverall in front of it
#: (straight in joint space, a p5 female's forearm pushed the rigid apron off
#: its ties). A doffsim choice.
TOUCH_VIA = {"shoulder_flexion": np.radians(20.0), "shoulder_abduction": np.radians(50.0),
             "shoulder_rotation": 0.0, "elbow_flexion": np.radians(120.0),
             "wrist_flexion": 0.0, "wrist_deviation": 0.0}
#: The hand's site aims this far in front of the face point [m]: the grasp
#: site lies a hand's thickness off the palm, so the fingers rest on the skin
#: rather than press into it (aimed at the point itself, a p95 male's hand
#: went 2 cm into the cheek; the physics does not collide the person with
#: itself). A doffsim choice.
TOUCH_STANDOFF = 0.01
#: The hand comes to the face and leaves it from this far in front of the
#: point [m] (the head's x axis). A doffsim choice.
TOUCH_OFF = 0.08
#: The IK keeps the hand 1 cm off the head only as it moves; a solve that
#: ends with the hand in the head (the nose sticks out: a p95 male's hand ended
#: 1.8 cm into it) is solved again aimed this far further out than the
#: overlap [m], up to this many times. A doffsim choice.
TOUCH_MARGIN = 0.005
TOUCH_RETRIES = 2
#: The shares of the reach (and the way back) of its three legs: to the via
#: posture, off the face, onto it. A doffsim choice.
TOUCH_LEGS = (0.4, 0.2, 0.4)


class TouchRecord(NamedTuple):
    """A face touch as it happened in a demonstration.

    Attributes:
        start: When the hand left for the face [s, demonstration time].
        end: When it was back [s].
        region: The face region (:data:`~doffsim.demo.behaviour.FACE_REGIONS`).
        side: The hand that touched (``"left"``/``"right"``).
        reached: False for an attempt the item cut short on the arm's way
            out (the arm went back; the touch was tried again later).
        held_back: Whether the person would hold it back when told not to
            touch the face (:attr:`doffsim.demo.behaviour.FaceTouch.held_back`).
    """

    start: float
    end: float
    region: str
    side: str
    reached: bool = True
    held_back: bool = False


def touch_point(model: mujoco.MjModel, data: mujoco.MjData, region: str, side: str) -> np.ndarray:
    """Where a touch of ``region`` by the ``side`` hand goes, in world coordinates (3,) [m].

    The face points of the human model (``doffsim.human.model``, ANSUR II
    landmarks): mouth -> ``mouth``; nose -> ``nose_tip``; eyes -> the pupil
    on the hand's side; cheek -> half way between the mouth corner and the
    outer eye corner on the hand's side (a doffsim choice: the cheek's middle);
    each :data:`TOUCH_STANDOFF` in front of the face (the head's x axis).

    Raises:
        UnknownNameError: For an unknown region or hand.
    """
    if region not in FACE_REGIONS:
        raise unknown_name("face region", region, FACE_REGIONS)
    if side not in names.SIDES:
        raise unknown_name("hand", side, names.SIDES)

    def site(name: str) -> np.ndarray:
        return data.site_xpos[model.site(HUMAN_PREFIX + name).id].copy()

    if region == "mouth":
        point = site("mouth")
    elif region == "nose":
        point = site("nose_tip")
    elif region == "eyes":
        point = site(f"pupil_{side}")
    else:
        point = 0.5 * (site(f"mouth_{side}") + site(f"eye_outer_{side}"))
    forward = data.xmat[model.body(HUMAN_PREFIX + "head").id].reshape(3, 3)[:, 0]
    return point + TOUCH_STANDOFF * forward


def arm_angles(side: str, angles: dict[str, float]) -> dict[str, float]:
    """Arm joint kinds -> angles as one arm's joints (``TOUCH_SEED``, ``TOUCH_VIA``) [rad]."""
    return {f"{side}_{kind}": float(value) for kind, value in angles.items()}


#: The bodies of an arm whose contact with the worn item ends a touch's reach.
ARM_BODIES = ("upper_arm", "forearm", "hand")
#: A touch waits (for a later step boundary, or the other hand) unless the
#: upper arm and forearm keep this far from the worn item [m] on the planned
#: way from :data:`TOUCH_VIA` to the face, checked on 2 x :data:`PATH_SAMPLES`
#: postures with the item where it is: the servos lag the path by
#: centimetres and a rigid item cannot give (a doffsim choice). The way out
#: to :data:`TOUCH_VIA` starts from the arm at rest beside the item and is
#: not checked.
PATH_CLEARANCE = 0.02
PATH_SAMPLES = 12
#: The check covers the way from :data:`TOUCH_VIA` to the point off the face
#: and this fraction of the way on: the hand's arrival may land on the item
#: (goggles, visor).
APPROACH_CHECKED = 0.7


def human_geoms(model: mujoco.MjModel, bodies: tuple[str, ...], prefix: str = HUMAN_PREFIX
                ) -> np.ndarray:
    """Collision geom ids of the person's named bodies (``"head"``, ``"left_hand"``...).

    ``prefix``: the bodies' prefix, the scene's ``human/`` by default, ``""``
    in the human model alone (the IK's).
    """
    ids = [model.body(prefix + body).id for body in bodies]
    return np.flatnonzero(np.isin(model.geom_bodyid, ids) & (model.geom_contype != 0))


def arm_geoms(model: mujoco.MjModel, side: str, parts: tuple[str, ...] = ARM_BODIES,
              prefix: str = HUMAN_PREFIX) -> np.ndarray:
    """Collision geom ids of one arm's ``parts`` (default the whole arm)."""
    return human_geoms(model, tuple(f"{side}_{part}" for part in parts), prefix)


def touches_item(data: mujoco.MjData, hand: np.ndarray, item_geoms: np.ndarray) -> bool:
    """Whether one of the geoms ``hand`` touches a geom of the worn item now."""
    n = data.ncon
    if n == 0:
        return False
    pairs = data.contact.geom[:n]
    a, b = np.isin(pairs[:, 0], hand), np.isin(pairs[:, 1], hand)
    return bool(np.any((a & np.isin(pairs[:, 1], item_geoms))
                       | (b & np.isin(pairs[:, 0], item_geoms))))


def path_is_clear(model: mujoco.MjModel, data: mujoco.MjData, scratch: mujoco.MjData,
                  qpos_address: np.ndarray, path: np.ndarray, limb: np.ndarray,
                  item_geoms: np.ndarray, clearance: float = PATH_CLEARANCE) -> bool:
    """Whether the limb's geoms stay ``clearance`` [m] from the item's along a joint path.

    Args:
        model: The scene.
        data: Its state now (the item's pose is read from it; not changed).
        scratch: A state to pose the person in.
        qpos_address: The human joints' qpos addresses (``names.JOINTS`` order).
        path: Human joint values along the way, (k, len(JOINTS)).
        limb: The moving geoms (:func:`arm_geoms`).
        item_geoms: The worn item's collision geoms.
        clearance: Least distance [m].
    """
    fromto = np.zeros(6)
    scratch.qpos[:] = data.qpos
    for q in path:
        scratch.qpos[qpos_address] = q
        mujoco.mj_kinematics(model, scratch)
        for a in limb:
            for b in item_geoms:
                if mujoco.mj_geomDistance(model, scratch, int(a), int(b), clearance,
                                          fromto) < clearance:
                    return False
    return True
