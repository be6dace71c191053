"""Whether a PPE item still surrounds the person's head or trunk, from its collision geometry.

A hood or a coverall drawn up over the head can float clear of the skin for a
while (the contacts flicker) and is still worn: the person is inside it. The
test cuts the item's free collision geometry with a band of a body part and
asks whether, seen along the part's axis, the axis passes inside the outline
of that cut. Two bands: the head's, from the crown down to the mouth (the
eyes, nose and mouth that doffing must keep clear), and the trunk's, from
the neck joint down to the lumbar joint. An item hanging in front of the
person cuts the bands in front of them only; one lifted clear of the crown
does not cut them at all.
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np
from scipy.spatial import ConvexHull, QhullError

from doffsim.scene.names import HUMAN_PREFIX

#: Head body and its sites bounding the head's band (``doffsim.human.model``).
HEAD_BODY, CROWN_SITE, MOUTH_SITE = "head", "vertex", "mouth"
#: Trunk body: its band runs from its origin (the lumbar joint) up to the
#: head's origin (the neck joint), around its frame's z axis.
TRUNK_BODY = "torso"

_BOX_CORNERS = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1], indexing="ij")).reshape(3, -1).T
#: The 12 edges of a box whose corners are ``_BOX_CORNERS`` (corners one sign flip apart).
_BOX_EDGES = np.array(
    [(i, j) for i in range(8) for j in range(i + 1, 8)
     if np.count_nonzero(_BOX_CORNERS[i] != _BOX_CORNERS[j]) == 1]
)


def band_outline(points: np.ndarray, edges: np.ndarray, low: float, high: float) -> np.ndarray:
    """The xy points bounding where a polyhedral surface crosses the band ``low <= z <= high``.

    Args:
        points: Vertices (n, 3) [m].
        edges: Vertex index pairs (m, 2) of the surface's edges.
        low: Band bottom [m].
        high: Band top [m], >= ``low``.

    Returns:
        The vertices inside the band and the crossings of edges with its two
        planes, as (k, 2) xy points; their convex hull is the outline, seen
        along z, of the surface's convex pieces cut by the band.
    """
    z = points[:, 2]
    inside = points[(z >= low) & (z <= high), :2]
    cuts = [inside]
    a, b = points[edges[:, 0]], points[edges[:, 1]]
    for level in (low, high):
        crosses = (a[:, 2] - level) * (b[:, 2] - level) < 0.0
        pa, pb = a[crosses], b[crosses]
        t = (level - pa[:, 2]) / (pb[:, 2] - pa[:, 2])
        cuts.append(pa[:, :2] + t[:, None] * (pb[:, :2] - pa[:, :2]))
    return np.concatenate(cuts)


def outline_contains_origin(xy: np.ndarray) -> bool:
    """Whether the origin is inside the convex hull of xy points (k, 2) (False if degenerate)."""
    if xy.shape[0] < 3:
        return False
    try:
        hull = ConvexHull(xy)
    except QhullError:  # collinear points: a strip seen edge-on encloses nothing
        return False
    # Facet planes n·p + c <= 0 inside: the origin is inside when every c <= 0.
    return bool(np.all(hull.equations[:, 2] <= 0.0))


class _Band(NamedTuple):
    body: int  # human body id
    top: np.ndarray  # the band's top on the axis, in the body frame [m]
    depth: float  # its depth down the body's z axis [m]


class BodyEnclosure:
    """Tests which of the person's head and trunk an item's free geometry surrounds (ids once).

    Free geometry is the collision geoms (group 3) of the bodies under the
    item's floating root; sleeves and legs carried by the limbs are not.
    Each geom is reduced once to a polyhedron in its own frame: a mesh's
    vertices and edges, or a primitive's bounding box.

    Args:
        model: The scene's model.
        root: Body id of the item's floating root.
    """

    def __init__(self, model: mujoco.MjModel, root: int) -> None:
        def find(kind: mujoco.mjtObj, name: str) -> int:
            return mujoco.mj_name2id(model, kind, HUMAN_PREFIX + name)

        body, site = mujoco.mjtObj.mjOBJ_BODY, mujoco.mjtObj.mjOBJ_SITE
        head, trunk = find(body, HEAD_BODY), find(body, TRUNK_BODY)
        crown, mouth = find(site, CROWN_SITE), find(site, MOUTH_SITE)
        geoms = [
            g for g in range(model.ngeom)
            if model.geom_group[g] == 3 and model.body_rootid[model.geom_bodyid[g]] == root
        ]
        self._bands: dict[str, _Band] = {}
        if geoms and min(head, crown, mouth) >= 0:
            top = model.site_pos[crown].copy()
            self._bands[HEAD_BODY] = _Band(head, top, float(top[2] - model.site_pos[mouth][2]))
        if geoms and min(head, trunk) >= 0 and model.body_parentid[head] == trunk:
            neck = model.body_pos[head].copy()
            self._bands[TRUNK_BODY] = _Band(trunk, neck, float(neck[2]))
        # All geoms' vertices in one array (edges index into it), each row
        # tagged with its geom: one batched transform per read.
        points, edges, owner = [np.zeros((0, 3))], [np.zeros((0, 2), int)], [np.zeros(0, int)]
        for g in geoms:
            p, e = _geom_polyhedron(model, g)
            edges.append(e + sum(len(q) for q in points))
            points.append(p)
            owner.append(np.full(len(p), g))
        self._points, self._edges, self._owner = (np.concatenate(a) for a in (points, edges, owner))

    @property
    def parts(self) -> tuple[str, ...]:
        """The body parts tested (unprefixed)."""
        return tuple(self._bands)

    def surrounded(self, data: mujoco.MjData) -> frozenset[str]:
        """The body parts whose axis passes inside the item's cut by their band."""
        if not self._bands:
            return frozenset()
        R_world_geom = data.geom_xmat[self._owner].reshape(-1, 3, 3)
        p_world = data.geom_xpos[self._owner] + np.einsum("nij,nj->ni", R_world_geom, self._points)
        found = []
        for part, band in self._bands.items():
            R_world_body = data.xmat[band.body].reshape(3, 3)
            p_top = data.xpos[band.body] + R_world_body @ band.top
            p_band = (p_world - p_top) @ R_world_body  # body axes, origin at the band's top
            if outline_contains_origin(band_outline(p_band, self._edges, -band.depth, 0.0)):
                found.append(part)
        return frozenset(found)


def _geom_polyhedron(model: mujoco.MjModel, g: int) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (n, 3) in geom ``g``'s frame and edges (m, 2): a mesh, or a primitive's box."""
    kind, size = int(model.geom_type[g]), model.geom_size[g]
    if kind == mujoco.mjtGeom.mjGEOM_MESH:
        mesh = int(model.geom_dataid[g])
        v0, nv = int(model.mesh_vertadr[mesh]), int(model.mesh_vertnum[mesh])
        f0, nf = int(model.mesh_faceadr[mesh]), int(model.mesh_facenum[mesh])
        faces = np.asarray(model.mesh_face[f0 : f0 + nf], dtype=int)
        pairs = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
        return np.array(model.mesh_vert[v0 : v0 + nv], dtype=float), np.unique(pairs, axis=0)
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        half = np.full(3, size[0])
    elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        half = np.array([size[0], size[0], size[1] + size[0]])
    elif kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        half = np.array([size[0], size[0], size[1]])
    else:  # box, ellipsoid: half-sizes
        half = np.array(size[:3], dtype=float)
    return _BOX_CORNERS * half, _BOX_EDGES
