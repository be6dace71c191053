"""A demonstration's scene and full configurations, to replay it (recordings, videos).

A demonstration keeps the person's joints and the PPE parts' world poses,
not the item's own joints, so a replay sets the person from the joints and
draws the parts where they were recorded.
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

from doffsim.context import RunContext, context_or_new
from doffsim.demo.types import Demonstration
from doffsim.scene.handle import SceneHandle
from doffsim.scene.names import PPE_PREFIX


class DemonstrationScene(NamedTuple):
    """The scene a demonstration was made in, and its frames as scene configurations.

    Attributes:
        model: The scene (subject, stance and item of the demonstration).
        handle: Its handle.
        qpos: Scene configurations (n, nq): the robot and the item at home,
            the person at the recorded joints.
        part_bodies: Body id of each of the demonstration's ``part_names``.
    """

    model: mujoco.MjModel
    handle: SceneHandle
    qpos: np.ndarray
    part_bodies: tuple[int, ...]


def demonstration_scene(demo: Demonstration,
                        context: RunContext | None = None) -> DemonstrationScene:
    """Rebuilds a demonstration's scene (from the run's ``context``) and its configurations."""
    model, handle = context_or_new(context).scene(demo.subject.anthropometry, demo.stance,
                                                  ppe=demo.task)
    qpos = np.repeat(handle.home_qpos[None], demo.n_frames, axis=0)
    qpos[:, handle.human.qpos] = demo.full_qpos()
    bodies = tuple(model.body(PPE_PREFIX + part).id for part in demo.part_names)
    return DemonstrationScene(model, handle, qpos, bodies)
