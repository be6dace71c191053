"""Names of the Baxter model's joints, bodies, sites and actuators.

Joint and link names are the public URDF's (``left_s0`` ... ``right_w2``,
``left_upper_shoulder`` ...). The tool site ``<arm>_gripper`` is the tool
centre point of whatever tool is mounted, like the endpoint frame of the
real robot; with the electric gripper it is the URDF's ``<arm>_gripper``
frame.
"""

from __future__ import annotations

ARMS = ("left", "right")
ARM_JOINT_KINDS = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")
TOOLS = ("gripper", "suction")
#: Joint kind -> (lower, upper) limit [rad]: the public Baxter URDF's
#: ``<limit lower upper>`` (hpp-baxter, baxter.urdf; tests/test_baxter.py
#: checks them against it), the same for both arms.
JOINT_RANGES = {
    "s0": (-1.70167993878, 1.70167993878),
    "s1": (-2.147, 1.047),
    "e0": (-3.05417993878, 3.05417993878),
    "e1": (-0.05, 2.618),
    "w0": (-3.059, 3.059),
    "w1": (-1.57079632679, 2.094),
    "w2": (-3.059, 3.059),
}


def arm_joints(arm: str) -> tuple[str, ...]:
    """The seven joints of one arm, shoulder to wrist."""
    return tuple(f"{arm}_{kind}" for kind in ARM_JOINT_KINDS)


def tool_site(arm: str) -> str:
    """The tool centre point site of one arm."""
    return f"{arm}_gripper"


def finger_joints(arm: str) -> tuple[str, str]:
    """The two slide joints of one arm's electric gripper."""
    return (f"{arm}_gripper_l_finger_joint", f"{arm}_gripper_r_finger_joint")


def gripper_actuator(arm: str) -> str:
    """The finger position actuator of one arm's electric gripper."""
    return f"{arm}_gripper"


def suction_actuator(arm: str) -> str:
    """The adhesion (vacuum) actuator of one arm's suction tool."""
    return f"{arm}_suction"


def hand_body(arm: str) -> str:
    """The body that carries the tool flange."""
    return f"{arm}_hand"


def gripper_body(arm: str) -> str:
    """The root body of the electric gripper."""
    return f"{arm}_gripper_base"


def suction_body(arm: str) -> str:
    """The root body of the suction tool."""
    return f"{arm}_suction_gripper"


BASE_SITE = "base"
BASE_BODY = "base"
#: Bodies welded to the world (no joint between them and the floor).
STATIC_BODIES = ("base", "torso", "pedestal", "head", "screen")
