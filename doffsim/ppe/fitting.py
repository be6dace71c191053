"""Fits PPE to a subject by casting rays at the human's collision geometry.

Items are sized from the :class:`~doffsim.human.anthropometry.Anthropometry`
and placed by measuring the built human (a ray from in front of the face
finds the brow; one from behind finds the back of the head), so an item fits
whatever head or torso the human builder makes.
"""

from __future__ import annotations

import mujoco
import numpy as np

from doffsim import geometry
from doffsim.errors import ModelError
from doffsim.human.anthropometry import Anthropometry
from doffsim.human.model import build_human

_COLLISION_ONLY = np.array([0, 0, 0, 1, 0, 0], dtype=np.uint8)


class HumanSurface:
    """The subject's collision surface at the neutral posture, for ray casts.

    Positions are in a body's frame (``"head"``, ``"torso"``...), the frame
    an item's worn pose is given in.
    """

    def __init__(self, anthropometry: Anthropometry) -> None:
        self.anthropometry = anthropometry
        self.model = build_human(anthropometry)
        self.data = mujoco.MjData(self.model)
        mujoco.mj_forward(self.model, self.data)

    def pose(self, body: str) -> np.ndarray:
        """T_world_body (4, 4) at the neutral posture."""
        b = self.data.body(body)
        return geometry.from_pos_mat(b.xpos, b.xmat)

    def site(self, name: str, body: str) -> np.ndarray:
        """Position of a human site in a body's frame [m]."""
        T = self.pose(body)
        return T[:3, :3].T @ (self.data.site(name).xpos - T[:3, 3])

    def cast(self, body: str, origin: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """Where a ray first hits the human's collision geometry, in ``body``'s frame [m].

        Args:
            body: Frame of ``origin``, ``direction`` and the result.
            origin: Ray start [m].
            direction: Ray direction (normalised here).

        Raises:
            ModelError: If the ray misses the body (a fitting bug, not user input).
        """
        T = self.pose(body)
        d = np.asarray(direction, float)
        d = d / np.linalg.norm(d)
        start = T[:3, :3] @ np.asarray(origin, float) + T[:3, 3]
        world_dir = T[:3, :3] @ d
        geom = np.array([-1], dtype=np.int32)
        distance = mujoco.mj_ray(
            self.model, self.data, start, world_dir, _COLLISION_ONLY, 1, -1, geom
        )
        if distance < 0:
            raise ModelError(f"fitting ray from {origin} along {direction} missed the {body}")
        return np.asarray(origin, float) + distance * d
