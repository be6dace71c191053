"""Which of ArmIK's collision pairs may be within the detection distance, in batch.

ArmIK's collision limit (:class:`doffsim.ik.limits.NearCollisionLimit`,
mink's rows) adds a QP row for each watched geom pair closer than its
detection distance ``d_max`` (``mj_geomDistance``). When one arm moves and
everything else stands at home, :class:`ClearanceBound` finds, for many
configurations of the moving arm at once, the pairs that *may* be that
close, from lower bounds of their distances that need no narrow phase:

1. Per moving geom, against all its fixed partners at once (the static
   bodies and the other arm at home): the geom is covered by spheres (a
   capsule or cylinder of radius r and half-length h by k spheres of radius
   r + h/k along its axis, k = ⌈2h/r⌉; anything else by its bounding
   sphere), and the distance from a point to the partners is sampled once
   on a grid (:data:`GRID_SPACING`; exact point–box, point–capsule and
   point–cylinder distances). A distance field is 1-Lipschitz, so at a point
   c with nearest node n it is at least ``d(n) − |c − n|``; the geom's
   distance is at least the least of its spheres' ``d(n) − |c − n| − radius``.
2. Per pair, for the geoms step 1 did not clear: the moving geom's bounding
   sphere against the partner's exact shape (box, capsule, cylinder or
   sphere; any other by its bounding sphere); two moving geoms (the forearm
   against its own shoulder) by their bounding spheres.

A pair neither step clears is a candidate; only candidates need
``mj_geomDistance`` (:meth:`doffsim.ik.batch.BatchArmIK.collision_rows`).
The bounds err only on the safe side.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import mujoco
import numpy as np

from doffsim.errors import ModelError
from doffsim.geometry import quat_to_matrix

#: Spacing of the distance grid [m]: the Lipschitz bound loses at most half a
#: cell diagonal (52 mm at 60 mm). Coarser makes step 2 check more pairs;
#: finer makes the grid (built once per tools and arm) slower to build
#: (3.3 s at 40 mm against 1.1 s at 60 mm; the benchmark's stance search
#: took 22 s and 20 s, the same within this machine's noise).
GRID_SPACING = 0.06
_NODE_CHUNK = 65_536
#: Margin [m] added round the farthest the moving geoms can get from the arm's root.
GRID_MARGIN = 0.1

_BOX = int(mujoco.mjtGeom.mjGEOM_BOX)
_CAPSULE = int(mujoco.mjtGeom.mjGEOM_CAPSULE)
_CYLINDER = int(mujoco.mjtGeom.mjGEOM_CYLINDER)
_SPHERE = int(mujoco.mjtGeom.mjGEOM_SPHERE)


class GeomSet(NamedTuple):
    """Geoms where they stand in the world.

    Attributes: centres ``pos`` (f, 3) [m], rotations ``R`` (f, 3, 3), MuJoCo
    sizes ``size`` (f, 3) [m], types ``kind`` (f,) and bounding radii
    ``rbound`` (f,) [m].
    """

    pos: np.ndarray
    R: np.ndarray
    size: np.ndarray
    kind: np.ndarray
    rbound: np.ndarray


def geom_set(model: mujoco.MjModel, data: mujoco.MjData, geoms: Sequence[int]) -> GeomSet:
    """The geoms ``geoms`` where ``data`` has them."""
    g = np.asarray(geoms, dtype=np.int64)
    return GeomSet(data.geom_xpos[g].copy(), data.geom_xmat[g].reshape(-1, 3, 3).copy(),
                   model.geom_size[g].copy(), model.geom_type[g].astype(np.int64),
                   model.geom_rbound[g].copy())


def point_geom_distances(points: np.ndarray, geoms: GeomSet) -> np.ndarray:
    """Signed distances (n, f) [m] from points (n, 3) to geoms.

    Exact for boxes, capsules, cylinders and spheres; for any other type the
    distance to its bounding sphere (a lower bound outside it).
    """
    # Component by component, (n, f) each: numpy reduces short rows slowly.
    d = points[:, None, :] - geoms.pos[None]
    x, y, z = (np.einsum("nfi,fi->nf", d, geoms.R[:, :, k]) for k in range(3))
    return _local_distances(x, y, z, geoms)


def paired_distances(points: np.ndarray, geoms: GeomSet) -> np.ndarray:
    """Signed distances (n,) [m] from each point (n, 3) to its own geom (n of them)."""
    d = points - geoms.pos
    x, y, z = (np.einsum("ni,ni->n", d, geoms.R[:, :, k]) for k in range(3))
    return _local_distances(x, y, z, geoms)


def _local_distances(x, y, z, geoms: GeomSet) -> np.ndarray:
    """Distances from points at (x, y, z) in the geoms' frames (point_geom_distances)."""
    sx, sy, sz = geoms.size.T
    ax, ay, az = np.abs(x), np.abs(y), np.abs(z)
    qx, qy, qz = ax - sx, ay - sy, az - sz
    box = (np.sqrt(np.maximum(qx, 0.0) ** 2 + np.maximum(qy, 0.0) ** 2 + np.maximum(qz, 0.0) ** 2)
           + np.minimum(np.maximum(np.maximum(qx, qy), qz), 0.0))
    rho = np.sqrt(x * x + y * y)
    capsule = np.sqrt(rho * rho + np.maximum(az - sy, 0.0) ** 2) - sx
    qr, qh = rho - sx, az - sy
    cylinder = (np.sqrt(np.maximum(qr, 0.0) ** 2 + np.maximum(qh, 0.0) ** 2)
                + np.minimum(np.maximum(qr, qh), 0.0))
    centre = np.sqrt(rho * rho + z * z)
    kind = geoms.kind
    other = centre - np.where(kind == _SPHERE, sx, geoms.rbound)
    return np.where(kind == _BOX, box, np.where(kind == _CAPSULE, capsule,
                                                np.where(kind == _CYLINDER, cylinder, other)))


def _cover(model: mujoco.MjModel, geom: int) -> tuple[np.ndarray, np.ndarray]:
    """Spheres covering a geom: centres (k, 3) in its body's frame [m] and radii (k,) [m].

    A capsule or cylinder gets k = ⌈2h / r⌉ spheres along its axis.
    """
    kind, size = int(model.geom_type[geom]), model.geom_size[geom]
    axis = quat_to_matrix(model.geom_quat[geom])[:, 2]
    if kind in (_CAPSULE, _CYLINDER) and size[1] > 0.0:
        r, h = float(size[0]), float(size[1])
        k = max(1, math.ceil(2.0 * h / r))
        t = -h + (2 * np.arange(k) + 1) * h / k
        return model.geom_pos[geom] + t[:, None] * axis, np.full(k, r + h / k)
    radius = size[0] if kind == _SPHERE else model.geom_rbound[geom]
    return model.geom_pos[geom][None].copy(), np.array([float(radius)])


class ClearanceBound:
    """Finds the collision pairs of one moving body chain that may be near, in batch.

    Args:
        model: The robot model.
        qpos_fixed: Where everything but the chain stands (nq,).
        bodies: The moving bodies, in the order of the frames given to
            :meth:`candidates` (each body's subtree moves with it; list them all).
        pairs: Geom pairs (g1, g2) watched.
        distance: The detection distance ``d_max`` [m].

    Raises:
        ModelError: If a fixed geom has no bounding sphere (a plane).
    """

    def __init__(self, model: mujoco.MjModel, qpos_fixed: np.ndarray, bodies: Sequence[int],
                 pairs: Sequence[tuple[int, int]], distance: float) -> None:
        self.distance = float(distance)
        index = {int(b): k for k, b in enumerate(bodies)}
        moving = sorted(g for g in range(model.ngeom) if int(model.geom_bodyid[g]) in index)
        slot = {g: k for k, g in enumerate(moving)}
        #: The watched pairs with a moving geom, as given (the columns of :meth:`candidates`).
        self.pairs = np.array([(int(a), int(b)) for a, b in pairs
                               if int(a) in slot or int(b) in slot],
                              dtype=np.int64).reshape(-1, 2)
        fixed_of: dict[int, set[int]] = {}
        for a, b in self.pairs.tolist():
            if (a in slot) != (b in slot):
                g, other = (a, b) if a in slot else (b, a)
                if model.geom_rbound[other] <= 0.0:
                    raise ModelError(f"geom {other} has no bounding sphere; it cannot be bounded")
                fixed_of.setdefault(g, set()).add(other)
        data = mujoco.MjData(model)
        data.qpos[:] = qpos_fixed
        mujoco.mj_kinematics(model, data)
        #: The moving geoms (g,), ascending; their bodies' places in ``bodies`` (g,)
        #: and centres in those bodies (g, 3) [m].
        self.geoms = np.array(moving, dtype=np.int64)
        self.geom_body = np.array([index[int(model.geom_bodyid[g])] for g in moving],
                                  dtype=np.int64)
        self.geom_pos = model.geom_pos[moving].copy()
        #: Each pair's two geoms' places in :attr:`geoms`, −1 for a fixed one (p, 2).
        self.pair_slots = np.array([[slot.get(g, -1) for g in pair] for pair in
                                    self.pairs.tolist()], dtype=np.int64).reshape(-1, 2)
        self._geom_radius = model.geom_rbound[moving].copy()
        # Step 2's per-pair table: the moving end (first), and the other end's
        # slot if it moves too, else its shape where it stands.
        a_moving = self.pair_slots[:, 0] >= 0
        self._pair_first = np.where(a_moving, self.pair_slots[:, 0], self.pair_slots[:, 1])
        self._pair_second = np.where(a_moving, self.pair_slots[:, 1], self.pair_slots[:, 0])
        self._second = geom_set(model, data, np.where(a_moving, self.pairs[:, 1],
                                                      self.pairs[:, 0]))
        # The pairs of each moving geom (as first end), CSR.
        order = np.argsort(self._pair_first, kind="stable")
        self._pairs_by_geom = order
        self._pairs_start = np.searchsorted(self._pair_first[order], np.arange(len(moving) + 1))
        # Step 1's grid, round the chain's root as far as any moving geom can get
        # (a body's offset, plus twice its joint anchor's as the joint turns).
        root = int(bodies[0])
        centre = data.xpos[int(model.body_parentid[root])].copy()
        path = {}
        for b in bodies:
            b = int(b)
            step = float(np.linalg.norm(model.body_pos[b]))
            for j in range(int(model.body_jntadr[b]),
                           int(model.body_jntadr[b]) + int(model.body_jntnum[b])):
                step += 2.0 * float(np.linalg.norm(model.jnt_pos[j]))
            path[b] = path.get(int(model.body_parentid[b]), 0.0) + step
        reach = max(path[int(model.geom_bodyid[g])] + float(np.linalg.norm(model.geom_pos[g]))
                    + float(model.geom_rbound[g]) for g in moving) + GRID_MARGIN
        n = math.ceil(reach / GRID_SPACING)
        self._origin = centre - n * GRID_SPACING
        self._shape = np.full(3, 2 * n + 1)
        axis = np.arange(2 * n + 1) * GRID_SPACING
        nodes = (self._origin + np.stack(np.meshgrid(axis, axis, axis, indexing="ij"),
                                         axis=-1)).reshape(-1, 3)
        fixed = sorted(set().union(*fixed_of.values())) if fixed_of else []
        column = {f: i for i, f in enumerate(fixed)}
        to_fixed = np.empty((nodes.shape[0], len(fixed)))
        everything = geom_set(model, data, fixed)
        for start in range(0, nodes.shape[0], _NODE_CHUNK):
            chunk = slice(start, start + _NODE_CHUNK)
            to_fixed[chunk] = point_geom_distances(nodes[chunk], everything)
        # One field per distinct set of fixed partners; a geom's spheres look up its set's.
        groups: dict[frozenset[int], int] = {}
        fields, body, centres, radii, field_of, geom_of = [], [], [], [], [], []
        for g in sorted(fixed_of):
            key = frozenset(fixed_of[g])
            if key not in groups:
                groups[key] = len(fields)
                fields.append(to_fixed[:, [column[f] for f in sorted(key)]].min(axis=1))
            c, r = _cover(model, g)
            body += [index[int(model.geom_bodyid[g])]] * len(r)
            centres.append(c)
            radii.append(r)
            field_of += [groups[key]] * len(r)
            geom_of += [slot[g]] * len(r)
        self._fields = np.stack(fields) if fields else np.zeros((0, nodes.shape[0]))
        self._body = np.array(body, dtype=np.int64)
        self._centre = np.concatenate(centres) if centres else np.zeros((0, 3))
        self._radius = np.concatenate(radii) if radii else np.zeros(0)
        self._field = np.array(field_of, dtype=np.int64)
        self._sphere_geom = np.array(geom_of, dtype=np.int64)
        self._n_geoms = len(moving)
        self._has_moving_pair = np.zeros(len(moving), dtype=bool)
        self._has_moving_pair[self._pair_first[self._pair_second >= 0]] = True

    def candidates(self, R_body: np.ndarray, p_body: np.ndarray) -> np.ndarray:
        """The (configuration, pair) entries that may be within the distance, (k, 2) int.

        Pairs index :attr:`pairs`; entries are sorted by configuration.

        Args:
            R_body: World rotations of the moving bodies (m, b, 3, 3).
            p_body: Their world positions (m, b, 3) [m].
        """
        m = p_body.shape[0]
        # Step 1: a geom's bound against all its fixed partners (True: maybe near).
        near = np.ones((m, self._n_geoms), dtype=bool)
        if self._radius.size:
            c = p_body[:, self._body] + np.einsum("mkij,kj->mki", R_body[:, self._body],
                                                  self._centre)
            cell = np.rint((c - self._origin) / GRID_SPACING).astype(np.int64)
            inside = np.all((cell >= 0) & (cell < self._shape), axis=2)
            cell = np.clip(cell, 0, self._shape - 1)
            flat = (cell[..., 0] * self._shape[1] + cell[..., 1]) * self._shape[2] + cell[..., 2]
            node = self._origin + cell * GRID_SPACING
            bound = (self._fields[self._field, flat] - np.linalg.norm(c - node, axis=2)
                     - self._radius)
            clear = inside & (bound > self.distance)
            far = np.ones((m, self._n_geoms), dtype=bool)
            np.logical_and.at(far.T, self._sphere_geom, clear.T)  # every sphere of the geom
            near = ~far
        # Step 2, per pair of a geom step 1 did not clear (and every moving pair):
        # the geom's bounding sphere against the other end's exact shape, or its
        # bounding sphere if it moves too.
        rows, geoms = np.nonzero(near | self._has_moving_pair[None])
        if not rows.size:
            return np.zeros((0, 2), dtype=np.int64)
        start, stop = self._pairs_start[geoms], self._pairs_start[geoms + 1]
        count = stop - start
        entry_row = np.repeat(rows, count)
        offsets = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
        pairs = self._pairs_by_geom[np.repeat(start, count) + offsets]
        second = self._pair_second[pairs]
        keep = (second >= 0) | near[entry_row, self._pair_first[pairs]]
        entry_row, pairs, second = entry_row[keep], pairs[keep], second[keep]
        if not pairs.size:
            return np.zeros((0, 2), dtype=np.int64)
        k1 = self._pair_first[pairs]
        b1 = self.geom_body[k1]
        c1 = p_body[entry_row, b1] + np.einsum("kij,kj->ki", R_body[entry_row, b1],
                                               self.geom_pos[k1])
        other = self._second
        gap = paired_distances(c1, GeomSet(other.pos[pairs], other.R[pairs], other.size[pairs],
                                           other.kind[pairs], other.rbound[pairs]))
        moving2 = second >= 0
        if moving2.any():  # the other end's bounding sphere where it is now
            k2, r2 = second[moving2], entry_row[moving2]
            b2 = self.geom_body[k2]
            c2 = p_body[r2, b2] + np.einsum("kij,kj->ki", R_body[r2, b2], self.geom_pos[k2])
            gap[moving2] = (np.linalg.norm(c1[moving2] - c2, axis=1)
                            - other.rbound[pairs[moving2]])
        bound = gap - self._geom_radius[k1]
        maybe = bound <= self.distance
        out = np.stack([entry_row[maybe], pairs[maybe]], axis=1)
        return out[np.argsort(out[:, 0], kind="stable")]
