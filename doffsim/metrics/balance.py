"""Whether the person can stand: the whole-body centre of mass over the feet.

A person standing still (quasi-static: no momentum to speak of at the
speeds of doffing) stays upright only while the floor projection of the
whole-body centre of mass (COM) lies inside the support polygon, the convex
hull of the feet's contact with the floor. :class:`BodyBalance` reads both
from a model holding the doffsim human (``doffsim.human.model.build_human``
or a scene with it attached):

* the COM is MuJoCo's centre of mass of the subtree of the human's root
  body (``subtree_com``: every human body, and nothing else in the model:
  not the robot, not the PPE);
* the support polygon is the convex hull, in the floor plane, of the soles:
  the bottom faces of the feet's collision boxes (``doffsim.human.model``:
  one box per foot, heel to toe, its bottom face, local −z, the sole);
* the feet are on the floor when every sole corner is within
  :data:`FLOOR_CONTACT` of it (flat feet: a person doffing stands flat
  footed; a corner higher is a lifted heel or toe, one lower a foot through
  the floor); the floor is the plane z = 0 of the model's world frame (the
  stance frame of the human-only model; the floor of a doffsim scene);
* the margin is the signed distance [m] of the COM's floor projection to the
  polygon's boundary, positive inside (:func:`signed_distance`).

A posture is balanced when the margin is at least :data:`BALANCE_MARGIN`
and both feet rest flat on the floor (:class:`BalanceCheck`).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.spatial import ConvexHull, QhullError

from doffsim.errors import DoffsimError, unknown_name
from doffsim.human.names import FEET
from doffsim.validation import real_array, require

#: Static stability margin [m]: the COM's floor projection must stay at least
#: this far inside the support polygon. A doffsim choice: quiet standing sways
#: the centre of pressure by about 1 cm (RMS 5-10 mm antero-posterior in
#: healthy adults; Prieto et al. 1996, IEEE Trans. Biomed. Eng. 43(9)), and
#: humanoid planners keep the COM a few centimetres inside the polygon for
#: the same reason (model error, sway, servo lag); 2 cm is about twice the
#: sway and under a sixth of a foot length.
BALANCE_MARGIN = 0.02
#: Every sole corner is this close to the floor (above or below) when the
#: feet stand flat on it [m]; deeper is a foot through the floor, higher a
#: lifted heel or toe (a doffsim choice: the scale of the PPE contacts'
#: tolerated penetration, 2-5 mm).
FLOOR_CONTACT = 0.005
_BOX = int(mujoco.mjtGeom.mjGEOM_BOX)
#: The 4 corners of a unit box's bottom face (its sole), as signs of its half sizes (4, 3).
_SOLE = np.array([[sx, sy, -1.0] for sx in (-1, 1) for sy in (-1, 1)])


class BalanceError(DoffsimError):
    """A model without the doffsim human's feet, or a trajectory of the wrong shape."""


def convex_hull(points: np.ndarray) -> np.ndarray:
    """The convex hull (k, 2) of floor points (m, 2) [m], counter-clockwise, no repeats.

    Qhull's (``scipy.spatial.ConvexHull``), from its lowest-x (then lowest-y)
    vertex; collinear points on an edge are dropped. Fewer than three
    distinct points give them back, and points on one line the line's two
    ends (a segment or a point).
    """
    pts = np.unique(np.round(np.asarray(points, dtype=float), 12), axis=0)  # sorted by x, y
    if len(pts) < 3:
        return pts
    try:
        vertices = ConvexHull(pts).vertices  # counter-clockwise in 2-D
    except QhullError:  # all on one line
        return pts[[0, -1]]
    first = min(range(len(vertices)), key=lambda i: tuple(pts[vertices[i]]))
    return pts[np.roll(vertices, -first)]


def signed_distance(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Signed distances (...) [m] of floor points (..., 2) to a convex polygon's boundary.

    Positive inside, negative outside, the Euclidean distance to the nearest
    edge either way. ``polygon`` (k, 2) is counter-clockwise
    (:func:`convex_hull`); with fewer than three vertices it has no inside,
    and the distance is minus the distance to the segment or point; with
    none, −inf.
    """
    points = np.asarray(points, dtype=float)
    k = len(polygon)
    if k == 0:
        return np.full(points.shape[:-1], -np.inf)
    a = polygon
    b = np.roll(polygon, -1, axis=0) if k > 1 else polygon
    ab = b - a
    ap = points[..., None, :] - a  # (..., k, 2)
    length2 = np.maximum((ab * ab).sum(axis=-1), 1e-30)
    t = np.clip((ap * ab).sum(axis=-1) / length2, 0.0, 1.0)
    nearest = np.linalg.norm(ap - t[..., None] * ab, axis=-1).min(axis=-1)
    if k < 3:
        return -nearest
    # Counter-clockwise: inside is left of every edge.
    cross = ab[:, 0] * ap[..., 1] - ab[:, 1] * ap[..., 0]
    inside = np.all(cross >= 0.0, axis=-1)
    return np.where(inside, nearest, -nearest)


def hull_signed_distance(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Signed distances (n,) [m] of floor points (n, 2) to the convex hulls of point sets (n, m, 2).

    :func:`signed_distance` to ``convex_hull(vertices[i])``, for every ``i``
    at once: an ordered pair (a, b) of distinct points is a hull edge, going
    counter-clockwise, when no point lies right of it; a point is inside when
    it is left of every such edge, and its distance is to the nearest one.
    Collinear points give several edges along one side, which changes
    neither. At least three points not on one line are needed (two feet
    on the floor give eight).
    """
    points = np.asarray(points, dtype=float)
    v = np.asarray(vertices, dtype=float)
    a, b = v[:, :, None, :], v[:, None, :, :]  # (n, m, 1, 2), (n, 1, m, 2): pair (i, j)
    ab = b - a  # (n, m, m, 2)
    length2 = (ab * ab).sum(axis=-1)
    # Every point's side of every pair's line: (n, m, m, m).
    rel = v[:, None, None, :, :] - a[:, :, :, None, :]
    side = ab[..., None, 0] * rel[..., 1] - ab[..., None, 1] * rel[..., 0]
    scale = np.sqrt(np.maximum(length2, 1e-30))[..., None]
    edge = (length2 > 1e-20) & np.all(side >= -1e-12 * scale, axis=-1)  # (n, m, m)
    ap = points[:, None, None, :] - a  # (n, m, m, 2)
    t = np.clip((ap * ab).sum(axis=-1) / np.maximum(length2, 1e-30), 0.0, 1.0)
    distance = np.linalg.norm(ap - t[..., None] * ab, axis=-1)
    cross = ab[..., 0] * ap[..., 1] - ab[..., 1] * ap[..., 0]
    nearest = np.where(edge, distance, np.inf).min(axis=(1, 2))
    inside = np.all(~edge | (cross >= 0.0), axis=(1, 2))
    return np.where(inside, nearest, -nearest)


@dataclass(frozen=True)
class BalanceCheck:
    """How well a trajectory of the person stands, frame by frame.

    Attributes:
        margins: Signed distance of the COM's floor projection to the
            support polygon's boundary per frame (n,) [m], positive inside.
        com: Whole-body centre of mass per frame (n, 3) [m, model world].
        sole_low: Lowest sole corner per frame (n,) [m above the floor];
            below −``FLOOR_CONTACT``: a foot through the floor.
        sole_high: Highest sole corner per frame (n,) [m above the floor];
            above ``FLOOR_CONTACT``: a heel, a toe or a foot off the floor.
        required: The margin asked for [m] (:data:`BALANCE_MARGIN`).
    """

    margins: np.ndarray
    com: np.ndarray
    sole_low: np.ndarray
    sole_high: np.ndarray
    required: float = BALANCE_MARGIN

    @property
    def worst_frame(self) -> int:
        """The frame of the smallest margin."""
        return int(np.argmin(self.margins))

    @property
    def worst_margin(self) -> float:
        """The smallest margin over the frames [m]."""
        return float(self.margins.min())

    @property
    def feet_on_floor(self) -> bool:
        """Both soles lie flat on the floor (within ``FLOOR_CONTACT``), every frame."""
        return bool(np.all(self.sole_low >= -FLOOR_CONTACT)
                    and np.all(self.sole_high <= FLOOR_CONTACT))

    @property
    def balanced(self) -> bool:
        """Every frame keeps the required margin, with both feet on the floor."""
        return self.worst_margin >= self.required and self.feet_on_floor

    def reason(self) -> str:
        """Why the trajectory is not balanced ('' when it is)."""
        out = []
        if self.worst_margin < self.required:
            i = self.worst_frame
            where = "inside" if self.margins[i] >= 0 else "outside"
            out.append(
                f"the centre of mass is {abs(self.margins[i]) * 1e3:.1f} mm {where} the feet's "
                f"support polygon at frame {i} of {len(self.margins)} (at least "
                f"{self.required * 1e3:.0f} mm inside is needed)")
        if np.any(self.sole_low < -FLOOR_CONTACT):
            i = int(np.argmin(self.sole_low))
            out.append(f"a foot is {-self.sole_low[i] * 1e3:.1f} mm through the floor at frame {i}")
        if np.any(self.sole_high > FLOOR_CONTACT):
            i = int(np.argmax(self.sole_high))
            out.append(f"a sole corner is {self.sole_high[i] * 1e3:.1f} mm off the floor at "
                       f"frame {i}")
        return "; ".join(out)


class BodyBalance:
    """The person's centre of mass and support polygon in one model (ids resolved once).

    Args:
        model: A model with the doffsim human (``build_human``, or a scene).
        prefix: The human's name prefix in ``model`` ('' in the human-only
            model, ``doffsim.scene.names.HUMAN_PREFIX`` in a scene).
        root: The human's root body (unprefixed): its subtree is the person.
    """

    def __init__(self, model: mujoco.MjModel, prefix: str = "", root: str = "human") -> None:
        require("model", model, mujoco.MjModel, "MjModel with the doffsim human")
        require("prefix", prefix, str)
        require("root", root, str)
        self.model = model
        self.data = mujoco.MjData(model)
        bodies = [model.body(b).name for b in range(model.nbody)]
        if prefix + root not in bodies:
            raise unknown_name("body", prefix + root, bodies)
        #: The person's root body: MuJoCo's ``subtree_com`` of it is the COM.
        self.root = model.body(prefix + root).id
        #: Total mass of the person [kg].
        self.total_mass = float(model.body_subtreemass[self.root])
        feet = []
        for foot in FEET:
            if prefix + foot not in bodies:
                raise unknown_name("body", prefix + foot, bodies)
            body = model.body(prefix + foot).id
            geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == body
                     and model.geom_type[g] == _BOX and model.geom_contype[g] != 0]
            if not geoms:
                raise BalanceError(f"body {prefix + foot!r} has no collision box (the sole)")
            feet.append(geoms)
        #: Per foot, its collision boxes (geom ids).
        self.foot_geoms = tuple(tuple(g) for g in feet)
        #: The feet bodies (ids), :data:`FEET` order.
        self.feet = np.array([model.body(prefix + foot).id for foot in FEET])
        self._soles = np.array([g for geoms in self.foot_geoms for g in geoms])
        #: Each sole's corners in its geom's frame (g, 4, 3) [m].
        self._corners = _SOLE[None] * model.geom_size[self._soles][:, None, :]

    def _joints(self, q: object, frames: bool) -> np.ndarray:
        """``q`` as finite joint values, (nq,) or (n >= 1, nq) with ``frames``."""
        nq = self.model.nq
        expected = f"an array (n, {nq}) of joint values" if frames else \
            f"an array ({nq},) of joint values"
        q = real_array("q", q, expected)
        ok = q.ndim == 2 and q.shape[0] >= 1 and q.shape[1] == nq if frames else q.shape == (nq,)
        if not ok:
            raise BalanceError(f"q must be {expected} [rad; m]; got shape {q.shape}")
        return q

    def _forward(self, q: np.ndarray) -> None:
        data = self.data
        data.qpos[:] = q
        mujoco.mj_kinematics(self.model, data)
        mujoco.mj_comPos(self.model, data)

    def com(self) -> np.ndarray:
        """The whole-body COM (3,) [m, world] at the data's current kinematics."""
        return self.data.subtree_com[self.root].copy()

    def sole_corners(self) -> np.ndarray:
        """The corners (4 g, 3) [m, world] of the feet's soles, current kinematics."""
        data = self.data
        return np.concatenate([data.geom_xpos[g] + local @ data.geom_xmat[g].reshape(3, 3).T
                               for g, local in zip(self._soles, self._corners, strict=True)])

    def feet_centre(self, q: np.ndarray) -> np.ndarray:
        """The feet bodies' mean position at joint values ``q`` (nq,) [m, floor plane] (2,)."""
        self._forward(self._joints(q, frames=False))
        return self.data.xpos[self.feet, :2].mean(axis=0)

    def support_polygon(self) -> np.ndarray:
        """The support polygon (k, 2) [m, floor plane], counter-clockwise, current kinematics."""
        return convex_hull(self.sole_corners()[:, :2])

    def at(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """COM (3,) [m], support polygon (k, 2) [m] and margin [m] at joint values ``q`` (nq,)."""
        self._forward(self._joints(q, frames=False))
        com, polygon = self.com(), self.support_polygon()
        return com, polygon, float(signed_distance(com[:2], polygon))

    def check(self, q: np.ndarray, required: float = BALANCE_MARGIN) -> BalanceCheck:
        """The balance of every frame of a trajectory ``q`` (n, nq) [rad; m].

        Raises:
            BalanceError: If ``q`` is not (n, nq) with n >= 1.
            InvalidValueError: If it holds anything but finite numbers.
        """
        q = self._joints(q, frames=True)
        n = q.shape[0]
        data, soles = self.data, self._soles
        coms, xpos, xmat = np.empty((n, 3)), np.empty((n, len(soles), 3)), \
            np.empty((n, len(soles), 3, 3))
        for i, qi in enumerate(q):  # the kinematics per frame, the rest at once
            self._forward(qi)
            coms[i], xpos[i] = data.subtree_com[self.root], data.geom_xpos[soles]
            xmat[i] = data.geom_xmat[soles].reshape(-1, 3, 3)
        corners = (xpos[:, :, None, :] + np.einsum("ngij,gcj->ngci", xmat, self._corners)
                   ).reshape(n, -1, 3)
        margins = hull_signed_distance(coms[:, :2], corners[..., :2])
        low, high = corners[..., 2].min(axis=1), corners[..., 2].max(axis=1)
        for array in (margins, coms, low, high):
            array.setflags(write=False)
        return BalanceCheck(margins, coms, low, high, required)
