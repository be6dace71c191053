"""Bounding-sphere culling of geom pairs before MuJoCo's narrow phase.

Two geoms whose bounding spheres (``geom_rbound`` about ``geom_xpos``) are
more than a margin apart are more than that margin apart themselves, so a
distance query with that margin as its cap (``mj_geomDistance``) can skip
them. Both the IK's collision limit and the safety monitor watch hundreds
of pairs of which a few are near at any time.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np


class SpherePairs:
    """Geom pairs with their bounding-sphere reach, culled with one gather per side.

    Args:
        model: The compiled model.
        pairs: (geom1, geom2) id pairs.
        margin: Pairs farther apart than this [m] are culled.
    """

    def __init__(self, model: mujoco.MjModel, pairs: Sequence[tuple[int, int]],
                 margin: float) -> None:
        ids = np.array(pairs, dtype=np.int64).reshape(-1, 2)
        self.geom1, self.geom2 = ids[:, 0].copy(), ids[:, 1].copy()
        rbound = model.geom_rbound
        reach = rbound[self.geom1] + rbound[self.geom2] + margin
        # A geom without a bounding sphere (a plane, a height field) is never culled.
        unbounded = (rbound[self.geom1] <= 0.0) | (rbound[self.geom2] <= 0.0)
        self._reach_sq = np.where(unbounded, np.inf, reach * reach)

    def near(self, data: mujoco.MjData) -> np.ndarray:
        """Indices of the pairs whose bounding spheres are within the margin, ascending."""
        x = data.geom_xpos
        d = np.take(x, self.geom1, axis=0) - np.take(x, self.geom2, axis=0)
        return np.flatnonzero(np.einsum("ij,ij->i", d, d) <= self._reach_sq)
