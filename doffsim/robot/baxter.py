"""Loads the Baxter MJCF and mounts a tool (gripper or suction) on each arm."""

from __future__ import annotations

from collections.abc import Mapping

import mujoco
import numpy as np

from doffsim.errors import InvalidValueError, unknown_name
from doffsim.paths import baxter_mjcf_dir
from doffsim.robot import names

#: Suction needs noslip iterations, or a held object creeps under shear
#: (STACK_NOTES.md).
SUCTION_NOSLIP_ITERATIONS = 10


def check_tools(tools: Mapping[str, str] | None) -> dict[str, str]:
    """Validates a tool choice per arm; missing arms get the electric gripper.

    Args:
        tools: Arm (``"left"``/``"right"``) -> tool (``"gripper"``/``"suction"``).

    Raises:
        UnknownNameError: For an unknown arm or tool name.
    """
    out = dict.fromkeys(names.ARMS, "gripper")
    if tools is not None and not isinstance(tools, Mapping):
        raise InvalidValueError(f"tools must be a mapping arm -> tool, e.g. {{'right': "
                                f"'suction'}}; got {type(tools).__name__}")
    for arm, tool in (tools or {}).items():
        if arm not in names.ARMS:
            raise unknown_name("arm", arm, names.ARMS)
        if tool not in names.TOOLS:
            raise unknown_name("tool", tool, names.TOOLS)
        out[arm] = tool
    return out


def mount_suction(spec: mujoco.MjSpec, arm: str) -> None:
    """Replaces the electric gripper of one arm by the suction tool.

    The tool centre point site keeps its name (``<arm>_gripper``).
    """
    spec.delete(spec.actuator(names.gripper_actuator(arm)))
    spec.delete(spec.equality(f"{arm}_gripper_mimic"))
    hand = spec.body(names.hand_body(arm))
    mount = spec.site(f"{arm}_tool_mount")
    spec.delete(spec.body(names.gripper_body(arm)))
    tool = mujoco.MjSpec.from_file(str(baxter_mjcf_dir() / "suction_gripper.xml"))
    frame = hand.add_frame(pos=list(mount.pos))
    frame.attach_body(tool.body("suction_gripper"), f"{arm}_", "")
    spec.option.noslip_iterations = max(spec.option.noslip_iterations, SUCTION_NOSLIP_ITERATIONS)


def load_baxter_spec(tools: Mapping[str, str] | None = None, scene: bool = False) -> mujoco.MjSpec:
    """Loads Baxter as an MjSpec with the chosen tools.

    Args:
        tools: Arm -> ``"gripper"`` (default) or ``"suction"``.
        scene: Load ``scene.xml`` (floor, light) instead of ``baxter.xml``.
    """
    chosen = check_tools(tools)
    path = baxter_mjcf_dir() / ("scene.xml" if scene else "baxter.xml")
    spec = mujoco.MjSpec.from_file(str(path))
    if any(tool == "suction" for tool in chosen.values()):
        # The home keyframe lists the finger joints a suction tool removes.
        spec.delete(spec.key("home"))
    for arm, tool in chosen.items():
        if tool == "suction":
            mount_suction(spec, arm)
    return spec


def home_configuration() -> dict[str, float]:
    """Joint name -> home angle [rad] or finger opening [m] (the ``home`` keyframe)."""
    model = mujoco.MjModel.from_xml_path(str(baxter_mjcf_dir() / "baxter.xml"))
    key = model.key("home")
    return {model.joint(j).name: float(key.qpos[model.jnt_qposadr[j]]) for j in range(model.njnt)}


def arm_joint_limits(model: mujoco.MjModel, arm: str) -> np.ndarray:
    """The (7, 2) joint limits of one arm [rad], in joint order."""
    if arm not in names.ARMS:
        raise unknown_name("arm", arm, names.ARMS)
    return np.array([model.joint(n).range for n in names.arm_joints(arm)])


def check_arm(arm: str) -> str:
    """Returns ``arm`` if it is ``"left"`` or ``"right"``."""
    if arm not in names.ARMS:
        raise InvalidValueError(f"arm {arm!r} is not valid. Valid: {', '.join(names.ARMS)}")
    return arm
