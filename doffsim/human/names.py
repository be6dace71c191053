"""Names of the doffsim human's joints, bodies and sites (one place for all).

In a scene the human is attached with the prefix ``human/`` (see
``doffsim.scene``); these are the names inside the human model.

Frames at the neutral posture: every body frame is aligned with the stance
frame, x forward (out of the face), y to the subject's left, z up. Joint
signs: flexion positive; lateral bends and twists positive toward the
subject's left; shoulder abduction positive away from the body; shoulder
rotation positive internal; wrist deviation positive radial; ankle
dorsiflexion positive.
"""

from __future__ import annotations

SIDES = ("left", "right")

#: The thesis' XYZ foot joint plus a yaw: where the person stands.
ROOT_JOINTS = ("root_x", "root_y", "root_z", "root_yaw")
SPINE_JOINTS = (
    "lumbar_flexion",
    "lumbar_lateral",
    "lumbar_twist",
    "neck_flexion",
    "neck_lateral",
    "neck_twist",
)
ARM_JOINT_KINDS = (
    "shoulder_flexion",
    "shoulder_abduction",
    "shoulder_rotation",
    "elbow_flexion",
    "wrist_flexion",
    "wrist_deviation",
)
LEG_JOINT_KINDS = ("hip_flexion", "knee_flexion", "ankle_flexion")


def arm_joints(side: str) -> tuple[str, ...]:
    """The six joints of one arm, shoulder to wrist."""
    return tuple(f"{side}_{kind}" for kind in ARM_JOINT_KINDS)


def leg_joints(side: str) -> tuple[str, ...]:
    """The three joints of one leg, hip to ankle."""
    return tuple(f"{side}_{kind}" for kind in LEG_JOINT_KINDS)


#: The thesis' 18 upper-body degrees of freedom.
UPPER_BODY_JOINTS = SPINE_JOINTS + arm_joints("left") + arm_joints("right")
LEG_JOINTS = leg_joints("left") + leg_joints("right")
#: Every joint, in the model's order.
JOINTS = ROOT_JOINTS + UPPER_BODY_JOINTS + LEG_JOINTS


def joint_kind(joint: str) -> str:
    """``"left_elbow_flexion"`` -> ``"elbow_flexion"`` (the row of joint_ranges.csv)."""
    for side in SIDES:
        if joint.startswith(side + "_"):
            return joint[len(side) + 1 :]
    return joint


BODIES = (
    "pelvis",
    "torso",
    "head",
    *(f"{side}_{part}" for side in SIDES for part in ("upper_arm", "forearm", "hand")),
    *(f"{side}_{part}" for side in SIDES for part in ("thigh", "shank", "foot")),
)
#: The feet, the bodies the person stands on (:data:`SIDES` order).
FEET = tuple(f"{side}_foot" for side in SIDES)

#: Face points over the mucous membranes (eyes, nose, mouth, ears): the
#: face side of the hands-to-face distance (thesis eq. 4.1).
FACE_POINTS = (
    "pupil_left",
    "pupil_right",
    "eye_inner_left",
    "eye_inner_right",
    "eye_outer_left",
    "eye_outer_right",
    "nose_tip",
    "subnasale",
    "mouth",
    "mouth_left",
    "mouth_right",
    "ear_left",
    "ear_right",
)

HAND_POINT_KINDS = ("wrist", "palm", "index_tip", "little_tip", "thumb_tip")


def hand_points(side: str) -> tuple[str, ...]:
    """Site names of the points of one hand (the hand side of eq. 4.1)."""
    return tuple(f"{side}_hand_{kind}" for kind in HAND_POINT_KINDS)


def grasp_site(side: str) -> str:
    """Site where one hand holds a grasped object."""
    return f"{side}_hand_grasp"


#: The stance frame: on the floor between the feet, standing upright.
STANCE_SITE = "stance"
