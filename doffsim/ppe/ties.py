"""Breakable ties: release a ``connect`` equality when it is pulled too hard.

Call :meth:`TieMonitor.update` after every ``mj_step``. A tie's load is the
norm of its constraint force (its ``efc_force`` rows), low-pass filtered
with a 10 ms time constant; after ``hold_steps`` consecutive steps above the
tie's threshold the equality is switched off. STACK_NOTES.md: a 30 N tie held
at 23 N and broke at 31 N this way.
"""

from __future__ import annotations

import mujoco
import numpy as np

from doffsim.errors import InvalidValueError
from doffsim.scene.handle import SceneHandle

FILTER_TIME = 0.01  # [s]


class TieMonitor:
    """Watches the worn item's ties and releases overloaded ones.

    Raises:
        InvalidValueError: If the scene has no PPE item.
    """

    def __init__(
        self, model: mujoco.MjModel, handle: SceneHandle, filter_time: float = FILTER_TIME
    ) -> None:
        if handle.ppe_item is None:
            raise InvalidValueError("the scene has no PPE item (build it with ppe=...)")
        item = handle.ppe_item
        self.names = tuple(item.ties)
        self.eqs = np.array([item.ties[n] for n in self.names], dtype=np.int64)
        self.thresholds = np.array([item.tie_thresholds[n] for n in self.names])
        self.hold_steps = np.array([item.tie_hold_steps[n] for n in self.names], dtype=np.int64)
        self.alpha = min(model.opt.timestep / filter_time, 1.0)
        self.load = np.zeros(len(self.names))  # filtered constraint force [N]
        self.peak = np.zeros(len(self.names))  # largest filtered load so far [N]
        self._above = np.zeros(len(self.names), dtype=np.int64)

    def update(self, model: mujoco.MjModel, data: mujoco.MjData) -> list[str]:
        """Updates the loads after a step; returns the ties released by this step."""
        if not len(self.eqs):
            return []
        active = data.eq_active[self.eqs].astype(bool)
        if not active.any():
            return []
        # MuJoCo puts the equality rows first (data.ne of them). The norm of
        # each equality's constraint force: its rows summed in one pass.
        force = data.efc_force[: data.ne]
        norms = np.sqrt(np.bincount(data.efc_id[: data.ne], weights=force * force,
                                    minlength=model.neq)[self.eqs])
        self.load[active] += self.alpha * (norms[active] - self.load[active])
        np.maximum(self.peak, self.load, out=self.peak)
        # Consecutive steps above the threshold, counted while a tie holds.
        self._above[active] = np.where(self.load[active] > self.thresholds[active],
                                       self._above[active] + 1, 0)
        released = []
        for k in np.flatnonzero(active & (self._above >= self.hold_steps)):
            data.eq_active[self.eqs[k]] = 0
            released.append(self.names[k])
        return released
