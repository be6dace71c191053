"""Stepping a model while watching MuJoCo's warnings."""

from __future__ import annotations

import mujoco
import numpy as np

from doffsim.errors import ModelError


def warning_counts(data: mujoco.MjData) -> dict[str, int]:
    """MuJoCo warning name -> how often it fired since the last reset (non-zero only)."""
    return {
        mujoco.mjtWarning(i).name: int(data.warning[i].number)
        for i in range(len(data.warning))
        if data.warning[i].number
    }


def check_warnings(data: mujoco.MjData, context: str = "simulation") -> None:
    """Raises ModelError if MuJoCo reported any warning.

    Raises:
        ModelError: Naming the warnings and the time they first appeared.
    """
    counts = warning_counts(data)
    if counts:
        raise ModelError(f"MuJoCo warnings during {context} at t = {data.time:.3f} s: {counts}")


def step_checked(model: mujoco.MjModel, data: mujoco.MjData, steps: int) -> None:
    """Steps ``steps`` times; raises ModelError on a MuJoCo warning or NaN state.

    Raises:
        ModelError: At the first warning or non-finite qpos.
    """
    for _ in range(steps):
        mujoco.mj_step(model, data)
        if (
            data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number
            or not np.isfinite(data.qpos).all()
        ):
            break
    check_warnings(data)
    if not np.isfinite(data.qpos).all():
        raise ModelError(f"the state became non-finite at t = {data.time:.3f} s")
