"""Curved PPE parts as trimesh meshes, with convex collision hulls from coacd.

Each part is made once at a reference size, decomposed once by coacd (the
hulls are cached on disk under ``doffsim.paths.cache_dir()/hulls``, keyed by
the mesh and the settings), and scaled per subject with MuJoCo's mesh
``scale`` (a scaled convex hull stays convex). Nothing is decomposed by hand.
"""

from __future__ import annotations

import hashlib
import io
import logging
from typing import NamedTuple

import coacd
import mujoco
import numpy as np
import trimesh

from doffsim.paths import cache_dir

log = logging.getLogger(__name__)

#: CoACD's own log level while it decomposes (``coacd.set_log_level``).
COACD_LOG_LEVEL = "error"
#: coacd concavity threshold: smaller gives more, tighter hulls.
COACD_THRESHOLD = 0.05
COACD_SEED = 0


class MeshPart(NamedTuple):
    """A mesh and its convex decomposition, in the part's own frame [m].

    Attributes:
        visual: The mesh drawn (group 2).
        hulls: Convex pieces (vertices (k, 3), faces (m, 3)) for collision (group 3).
    """

    visual: trimesh.Trimesh
    hulls: tuple[tuple[np.ndarray, np.ndarray], ...]


def curved_shell(
    radius: float, half_angle: float, height: float, thickness: float, segments: int = 24
) -> trimesh.Trimesh:
    """A watertight sector of a vertical cylindrical shell, opening toward -x.

    The shell's outer surface passes through (radius, 0, 0) at its middle; the
    axis is z through the origin; it spans +-half_angle about +x.

    Args:
        radius: Outer radius [m].
        half_angle: Half of the angular span [rad].
        height: Extent along z, centred on 0 [m].
        thickness: Wall thickness [m].
        segments: Facets along the arc.
    """
    angles = np.linspace(-half_angle, half_angle, segments + 1)
    rings = []
    for r in (radius, radius - thickness):
        for z in (-0.5 * height, 0.5 * height):
            rings.append(
                np.column_stack([r * np.cos(angles), r * np.sin(angles), np.full_like(angles, z)])
            )
    vertices = np.vstack(rings)  # outer-bottom, outer-top, inner-bottom, inner-top
    n = segments + 1
    ob, ot, ib, it = (np.arange(n) + k * n for k in range(4))
    faces = []
    for a, b in ((ob, ot), (ot, it), (it, ib), (ib, ob)):  # outer, top, inner, bottom
        for i in range(segments):
            faces += [[a[i], a[i + 1], b[i + 1]], [a[i], b[i + 1], b[i]]]
    # End caps, wound so that their normals point out along the arc.
    faces += [[ob[0], it[0], ib[0]], [ob[0], ot[0], it[0]]]
    faces += [[ob[-1], ib[-1], it[-1]], [ob[-1], it[-1], ot[-1]]]
    return trimesh.Trimesh(vertices, np.array(faces), process=True)


def decompose(mesh: trimesh.Trimesh, threshold: float = COACD_THRESHOLD) -> MeshPart:
    """Convex decomposition by coacd, cached on disk by mesh content and settings."""
    digest = hashlib.sha256()
    digest.update(np.ascontiguousarray(mesh.vertices, dtype=np.float64).tobytes())
    digest.update(np.ascontiguousarray(mesh.faces, dtype=np.int64).tobytes())
    digest.update(f"coacd threshold={threshold} seed={COACD_SEED}".encode())
    path = cache_dir() / "hulls" / f"{digest.hexdigest()[:24]}.npz"
    if path.is_file():
        stored = np.load(path)
        count = int(stored["count"])
        hulls = tuple((stored[f"v{i}"], stored[f"f{i}"]) for i in range(count))
    else:
        log.info("coacd: decomposing a %d-face mesh (cached afterwards)", len(mesh.faces))
        # CoACD's own log (about 50 lines a mesh, straight to the terminal's stdout) would
        # run over the study's progress bar: its errors only; doffsim logs the line above.
        coacd.set_log_level(COACD_LOG_LEVEL)
        pieces = coacd.run_coacd(
            coacd.Mesh(mesh.vertices, mesh.faces), threshold=threshold, seed=COACD_SEED
        )
        hulls = tuple((np.asarray(v, float), np.asarray(f, np.int64)) for v, f in pieces)
        path.parent.mkdir(parents=True, exist_ok=True)
        buffer = io.BytesIO()
        arrays = {f"v{i}": v for i, (v, _) in enumerate(hulls)}
        arrays.update({f"f{i}": f for i, (_, f) in enumerate(hulls)})
        np.savez(buffer, count=len(hulls), **arrays)
        tmp = path.with_suffix(".tmp")
        tmp.write_bytes(buffer.getvalue())
        tmp.replace(path)  # atomic: a parallel build never reads half a file
    return MeshPart(mesh, hulls)


def add_mesh_part(
    spec: mujoco.MjSpec,
    body: mujoco.MjsBody,
    name: str,
    part: MeshPart,
    visual: mujoco.MjsDefault,
    collision: mujoco.MjsDefault,
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0),
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0),
    rgba: tuple[float, float, float, float] | None = None,
) -> None:
    """Adds a mesh part to a body: one visual mesh geom and one geom per hull.

    Args:
        spec: The spec that receives the mesh assets.
        body: The body that carries the part.
        name: Prefix of the asset and geom names.
        part: The part.
        visual: Default class of the visual geom.
        collision: Default class of the hull geoms.
        scale: Per-axis scale of the reference part (the subject's size).
        pos: Where the part's frame sits in the body [m].
        rgba: Colour of the visual geom.
    """
    v = part.visual
    spec.add_mesh(
        name=f"{name}_visual",
        uservert=v.vertices.ravel().tolist(),
        userface=v.faces.ravel().tolist(),
        scale=list(scale),
    )
    kwargs = {"rgba": list(rgba)} if rgba is not None else {}
    body.add_geom(
        default=visual,
        type=mujoco.mjtGeom.mjGEOM_MESH,
        meshname=f"{name}_visual",
        pos=list(pos),
        **kwargs,
    )
    for i, (hv, hf) in enumerate(part.hulls):
        spec.add_mesh(
            name=f"{name}_hull{i}",
            uservert=hv.ravel().tolist(),
            userface=hf.ravel().tolist(),
            scale=list(scale),
        )
        body.add_geom(
            default=collision,
            name=f"{name}_hull{i}",
            type=mujoco.mjtGeom.mjGEOM_MESH,
            meshname=f"{name}_hull{i}",
            pos=list(pos),
        )
