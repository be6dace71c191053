"""Where the person stands relative to the robot (the thesis' stance grid, eq. 5.10)."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from doffsim.errors import InvalidValueError
from doffsim.human.anthropometry import ANKLE_FROM_HEEL_FRACTION, Anthropometry

#: Baxter's pedestal footprint in the base frame [m]: the foot box of
#: pedestal_link_collision.DAE (x from -0.502 to 0.417, y within +-0.416).
PEDESTAL_FOOTPRINT = ((-0.502, 0.417), (-0.416, 0.416))
#: Stances further than this from the robot base [m] are rejected: Baxter
#: reaches about 1.2 m, the doffing grid never needs more.
MAX_STANCE_DISTANCE = 3.0
#: Largest accepted |theta| of a stance [rad]: one turn either way (a yaw
#: beyond it names the same direction and is most likely a unit mistake).
MAX_STANCE_YAW = 2.0 * math.pi


class Stance(NamedTuple):
    """Where the person stands, in the robot base frame.

    Attributes:
        x: Forward of the robot base [m].
        y: To the robot's left [m].
        theta: Yaw of the person's forward axis about z [rad]; pi faces the robot.
    """

    x: float
    y: float
    theta: float

    @classmethod
    def parse(cls, value: Stance | str | tuple[float, float, float]) -> Stance:
        """A stance from a ``"x,y,theta"`` string or a 3-sequence.

        A :class:`Stance` is checked too (a NamedTuple takes any values).

        Raises:
            InvalidValueError: If the value is not three finite numbers.
        """
        parts = value.split(",") if isinstance(value, str) else value
        try:
            if isinstance(parts, (bytes, dict)) or any(
                    isinstance(v, bool) or (isinstance(v, str) and not isinstance(value, str))
                    for v in parts):
                raise TypeError("not numbers")
            numbers = [float(v) for v in parts]
        except (TypeError, ValueError) as exc:
            shown = (f"an array of shape {np.shape(value)}" if isinstance(value, np.ndarray)
                     else repr(value))
            raise InvalidValueError(
                f"stance {shown} is not three numbers x,y,theta ([m], [m], [rad])"
            ) from exc
        if len(numbers) != 3 or not all(math.isfinite(v) for v in numbers):
            raise InvalidValueError(
                f"stance {value!r} must be three finite numbers x,y,theta ([m], [m], [rad])"
            )
        return cls(*numbers)


#: Where the person stands for an unassisted demonstration: 1.25 m in front
#: of Baxter, facing it, out of reach of its arms at home (which reach
#: x = 0.65 m); the robot does nothing in an unassisted demonstration.
DEMO_STANCE = Stance(1.25, 0.0, 3.141592653589793)


def check_stance_region(stance: Stance) -> None:
    """Rejects stances far from the robot or turned more than a turn (any subject).

    Raises:
        InvalidValueError: Naming the stance and the valid region.
    """
    if abs(stance.theta) > MAX_STANCE_YAW:
        raise InvalidValueError(
            f"stance {tuple(stance)}: theta = {stance.theta!r} rad; valid yaws lie in "
            f"[-{MAX_STANCE_YAW:.4f}, {MAX_STANCE_YAW:.4f}] rad (is it in degrees?)"
        )
    if math.hypot(stance.x, stance.y) > MAX_STANCE_DISTANCE:
        raise InvalidValueError(
            f"stance {tuple(stance)} is {math.hypot(stance.x, stance.y):.2f} m from the robot "
            f"base; valid stances lie within {MAX_STANCE_DISTANCE} m of it"
        )


def check_stance(stance: Stance, subject: Anthropometry) -> None:
    """Rejects stances out of :func:`check_stance_region` or with the feet on the pedestal.

    Raises:
        InvalidValueError: Naming the stance and the valid region.
    """
    check_stance_region(stance)
    # The feet occupy a circle about the stance frame: the toes reach
    # (1 - ANKLE_FROM_HEEL) of a foot length ahead of the ankle.
    radius = (1.0 - ANKLE_FROM_HEEL_FRACTION) * subject.foot_length
    (x0, x1), (y0, y1) = PEDESTAL_FOOTPRINT
    dx = max(x0 - stance.x, 0.0, stance.x - x1)
    dy = max(y0 - stance.y, 0.0, stance.y - y1)
    if math.hypot(dx, dy) < radius:
        raise InvalidValueError(
            f"stance {tuple(stance)} puts the person's feet on Baxter's pedestal "
            f"(x in [{x0}, {x1}], y in [{y0}, {y1}] m); the stance must be at least "
            f"{radius:.2f} m outside it, e.g. x >= {x1 + radius:.2f} in front of the robot"
        )


def stance_to_world(stance: Stance) -> np.ndarray:
    """T_world_stance (4, 4): the stance frame on the floor, yawed by theta."""
    T = np.eye(4)
    c, s = math.cos(stance.theta), math.sin(stance.theta)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:2, 3] = [stance.x, stance.y]
    return T
