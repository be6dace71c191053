"""The steps of a scripted doffing demonstration: where the hands go, and when they grasp.

A script is a tuple of steps. ``Move`` sends one or both hands to targets
and the spine and legs toward a posture over a nominal duration; ``Grasp``
and ``Release`` switch a hand's grasp of a PPE site; ``Wait`` holds still;
``Event`` calls one of the worn item's named events (a zipper opening as the
hand draws its pull down).
Targets are points in a frame that is read off the simulation when the move
starts: a PPE site, a human body, or the stance frame (``Target``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple

import mujoco
import numpy as np

from doffsim.errors import InvalidValueError
from doffsim.scene.names import HUMAN_PREFIX, PPE_PREFIX

FRAME_KINDS = ("site", "body", "stance")


class Target(NamedTuple):
    """A point given in a frame of the scene.

    Attributes:
        kind: ``"site"`` (a PPE site, unprefixed), ``"body"`` (a human body,
            unprefixed) or ``"stance"`` (the person's stance frame).
        name: The site or body name (ignored for ``"stance"``).
        offset: The point in that frame (3,) [m].
        face: For a site: turn the palm to face along the site's z axis (the
            approach direction into the part), fingers pointing down.
        frame: For a site: a human body (unprefixed) or ``"stance"`` whose axes
            the offset is given in, applied at the site's current position;
            default ``""``, the site's own axes. Two hands holding one rigid
            part move it consistently when both are sent the same offset so.
        turn: For a site: turn the hand by this rotation vector [rad], in the
            axes of ``frame`` (the stance frame if ``frame`` is ``""``), from its
            orientation when the move starts; None leaves the orientation free.
    """

    kind: str
    name: str
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    face: bool = False
    frame: str = ""
    turn: tuple[float, float, float] | None = None


def at_site(
    name: str, offset: tuple[float, float, float] = (0.0, 0.0, 0.0), face: bool = True
) -> Target:
    """A point at (an offset from) a PPE site, in the site's frame; the palm faces the site."""
    return Target("site", name, offset, face)


def from_site(
    name: str,
    offset: tuple[float, float, float],
    frame: str = "torso",
    turn: tuple[float, float, float] | None = None,
) -> Target:
    """The point ``offset`` [m] from a PPE site's current position, in a body's or the stance axes.

    A hand that holds the site moves by ``offset``, whatever the part's
    orientation: ``from_site("waist_left", (0.3, 0, 0))`` is 0.3 m ahead of
    the site along the torso's x axis (forward); ``frame="stance"`` gives the
    offset in the stance frame (x forward, z up from the floor). With
    ``turn``, a rotation vector [rad] in the same axes, the hand also turns by
    it from its orientation when the move starts (two hands holding a part
    turn it together, or a hinged part about its hinge); by default the
    hand's orientation is free.
    """
    return Target("site", name, offset, False, frame, turn)


def on_body(name: str, offset: tuple[float, float, float]) -> Target:
    """A point fixed in a human body's frame (``"head"``, ``"torso"``...)."""
    return Target("body", name, offset)


def in_stance(offset: tuple[float, float, float]) -> Target:
    """A point in the stance frame (x forward, y left, z up from the floor between the feet)."""
    return Target("stance", "", offset)


class Move(NamedTuple):
    """Hands to targets and the body toward a posture, over a duration.

    Attributes:
        hands: Side (``"left"``/``"right"``) -> target; hands not listed stay
            where the posture task puts them.
        posture: Human joint -> angle [rad] for the posture target (spine,
            legs, and the arms' rest posture); joints not listed keep their
            current target.
        duration: Nominal duration [s] (divided by the subject's speed).
        label: What this step is, for the record.
        seed: Joint -> angle [rad] to start the IK from (helps the arm find
            the way over the head instead of through it).
    """

    hands: Mapping[str, Target]
    posture: Mapping[str, float] = {}
    duration: float = 1.0
    label: str = ""
    seed: Mapping[str, float] = {}


class Grasp(NamedTuple):
    """A hand grasps a PPE site (refused if the hand is not there).

    On a part the hand already holds, it changes its grip (firm or pinch)
    without letting go: no new grasp event.

    Attributes:
        side: ``"left"`` or ``"right"``.
        site: The PPE grasp site (unprefixed).
        pinch: Hold the part at the site only, letting it turn in the fingers
            (a pinch of fabric carries no torque); default a firm grip that
            holds the part's orientation too.
    """

    side: str
    site: str
    pinch: bool = False


class Release(NamedTuple):
    """A hand lets go of whatever it holds."""

    side: str


class Wait(NamedTuple):
    """Hold still for a nominal duration [s]."""

    duration: float
    label: str = ""


class Event(NamedTuple):
    """Calls a named event of the worn item, e.g. ``doffsim.ppe.coverall.open_zipper``.

    Attributes:
        name: The event function's dotted path, in a ``doffsim.ppe`` item
            module; it is called as ``function(model, data, handle, **args)``.
        args: Its keyword arguments.
        label: What this step is, for the record.
    """

    name: str
    args: Mapping[str, float] = {}
    label: str = ""


Step = Move | Grasp | Release | Wait | Event


def palm_rotation(side: str, approach: np.ndarray) -> np.ndarray:
    """Hand orientation (3, 3) whose palm faces along ``approach``, fingers pointing down.

    The hand frame (``doffsim.human.model``): x toward the thumb, the palm
    normal along +y for the right hand and -y for the left, z from the
    fingertips toward the wrist.
    """
    palm = np.asarray(approach, dtype=float)
    palm = palm / np.linalg.norm(palm)
    y = palm if side == "right" else -palm
    up = np.array([0.0, 0.0, 1.0])
    z = up - (up @ y) * y
    if np.linalg.norm(z) < 1e-6:  # approaching straight down or up: fingers forward
        z = np.array([-1.0, 0.0, 0.0]) - y[0] * y
    z = z / np.linalg.norm(z)
    return np.column_stack([np.cross(y, z), y, z])


def evaluate(
    target: Target, model: mujoco.MjModel, data: mujoco.MjData, T_stance_world: np.ndarray
) -> np.ndarray:
    """A target's position in the stance frame (3,) [m], read from the current state."""
    return evaluate_pose(target, model, data, T_stance_world)[0]


def evaluate_pose(
    target: Target, model: mujoco.MjModel, data: mujoco.MjData, T_stance_world: np.ndarray
) -> tuple[np.ndarray, np.ndarray | None]:
    """A target's position and approach axis in the stance frame, read from the state.

    Returns:
        The position (3,) [m] and, for ``face`` targets, the site's z axis (3,), else None.
    """
    offset = np.asarray(target.offset, dtype=float)
    if target.kind == "stance":
        return offset, None
    if target.kind == "site":
        site = model.site(PPE_PREFIX + target.name).id
        R = data.site_xmat[site].reshape(3, 3)
        axes = R
        if target.frame == "stance":
            axes = T_stance_world[:3, :3].T
        elif target.frame:
            axes = data.xmat[model.body(HUMAN_PREFIX + target.frame).id].reshape(3, 3)
        world = data.site_xpos[site] + axes @ offset
        approach = T_stance_world[:3, :3] @ R[:, 2] if target.face else None
        return T_stance_world[:3, :3] @ world + T_stance_world[:3, 3], approach
    if target.kind == "body":
        body = model.body(HUMAN_PREFIX + target.name).id
        world = data.xpos[body] + data.xmat[body].reshape(3, 3) @ offset
    else:
        raise InvalidValueError(
            f"target kind {target.kind!r} is not valid. Valid: {', '.join(FRAME_KINDS)}"
        )
    return T_stance_world[:3, :3] @ world + T_stance_world[:3, 3], None


def minimum_jerk(tau: float) -> float:
    """The minimum-jerk time scaling s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ on [0, 1] (Flash & Hogan 1985)."""
    tau = min(max(tau, 0.0), 1.0)
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)
