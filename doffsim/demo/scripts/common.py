"""What the item scripts share: where the person's bin is, two-hand moves, the turn back.

Site frames: z points into the part (the approach direction), so a negative
z offset is "in front of the part, on the approach side".
"""

from __future__ import annotations

import math

from doffsim.demo.postures import ARMS_RELAXED, arm_posture
from doffsim.demo.steps import (
    Move,
    Step,
    Target,
    from_site,
)
from doffsim.scene.build import PERSON_BIN_CENTRE

deg = math.radians

#: Where the person lets go of a removed item: above their bin
#: (``doffsim.scene.build.PERSON_BIN_CENTRE``) [m, stance frame].
BIN = (PERSON_BIN_CENTRE[0], PERSON_BIN_CENTRE[1], 0.85)

#: A right arm raised to reach the back of the head (an IK seed).
RIGHT_ARM_OVERHEAD = {
    "right_shoulder_flexion": deg(150),
    "right_shoulder_abduction": deg(20),
    "right_shoulder_rotation": deg(-30),
    "right_elbow_flexion": deg(110),
}

#: The hands let go of it with the body turned toward the bin (at the
#: person's right front, 45 deg) [rad], then step back and to the left from
#: it [m] (out of reach of anything that slides off the bin's rim).
TOWARD_BIN = math.atan2(PERSON_BIN_CENTRE[1], PERSON_BIN_CENTRE[0])
STEP_BACK = {"root_x": -0.14, "root_y": 0.14}


def both_hands(target) -> dict[str, Target]:
    """Both hands' targets from ``target(side)``."""
    return {side: target(side) for side in ("left", "right")}


def held(sites: dict[str, str], offset: tuple[float, float, float], frame: str) -> dict:
    """Both hands moved by the same ``offset`` [m] (in ``frame``'s axes) from the sites they hold.

    Two hands on one rigid part move it without fighting each other.
    """
    return {side: from_site(site, offset, frame) for side, site in sites.items()}


def turn_back_and_rest() -> tuple[Step, ...]:
    """The end of a two-hand item: turn back from the bin upright, arms down."""
    return (
        Move(
            {},
            {
                **arm_posture(shoulder_flexion=30, shoulder_abduction=25),
                "root_yaw": 0.0,
                "lumbar_flexion": 0.0,
            },
            1.0,
            "turn back",
        ),
        Move({}, ARMS_RELAXED, 0.8, "arms down"),
    )


def toward_bin(distance: float, up: float) -> tuple[float, float, float]:
    """An offset [m, stance axes] ``distance`` toward the bin and ``up`` higher."""
    return (distance * math.cos(TOWARD_BIN), distance * math.sin(TOWARD_BIN), up)
