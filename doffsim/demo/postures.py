"""Whole-arm postures the unassisted scripts share (joint angles, ``doffsim.human.names``)."""

from __future__ import annotations

import math

SIDES = ("left", "right")


def arm_posture(**angles: float) -> dict[str, float]:
    """The same arm joint angles [deg] on both sides, as a posture [rad].

    ``arm_posture(shoulder_flexion=30)`` sets ``left_shoulder_flexion`` and
    ``right_shoulder_flexion`` to 30 deg.
    """
    return {f"{side}_{kind}": math.radians(v) for side in SIDES for kind, v in angles.items()}


#: Rest posture of both arms: all arm joints at 0 (hanging).
ARMS_DOWN = arm_posture(
    shoulder_flexion=0,
    shoulder_abduction=0,
    shoulder_rotation=0,
    elbow_flexion=0,
    wrist_flexion=0,
    wrist_deviation=0,
)
#: Arms hanging a little away from the body [deg]: straight down, the
#: forearms of broad-hipped subjects already sit 12-16 mm inside the pelvis.
ARMS_RELAXED = {**ARMS_DOWN, **arm_posture(shoulder_abduction=5)}
#: Both arms forward, out of the way of a falling item [deg].
ARMS_FORWARD = arm_posture(
    shoulder_flexion=60,
    shoulder_abduction=25,
    shoulder_rotation=0,
    elbow_flexion=60,
    wrist_flexion=0,
    wrist_deviation=0,
)
