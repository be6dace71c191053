"""Rethink's Baxter meshes for nicer renders (optional; never needed by tests).

``convert_baxter_meshes`` reads the DAE meshes of ``example-robot-data``
(``pip install 'doffsim[meshes]'``) with trimesh + pycollada, writes them as
binary STL into a cache folder with a ``manifest.json`` of where each sits
on which link (the URDF's visual origins and colours), and
``apply_baxter_meshes`` swaps the primitive visual geoms of a Baxter MjSpec
for them. Collision geometry stays the fitted primitives.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from doffsim.errors import DoffsimError
from doffsim.paths import cache_dir, write_text_atomically
from doffsim.robot import names
from doffsim.robot.reference import baxter_mesh_dir, baxter_urdf_path

MANIFEST = "manifest.json"
_SUBDIR = "baxter_meshes"

# doffsim body (without the arm prefix) -> URDF links whose visuals it carries,
# with the link's fixed offset from the body frame [m].
_ARM_LINKS = {
    "upper_shoulder": [("upper_shoulder", (0, 0, 0))],
    "lower_shoulder": [("lower_shoulder", (0, 0, 0))],
    "upper_elbow": [("upper_elbow", (0, 0, 0))],
    "lower_elbow": [("lower_elbow", (0, 0, 0))],
    "upper_forearm": [("upper_forearm", (0, 0, 0))],
    "lower_forearm": [("lower_forearm", (0, 0, 0))],
    "wrist": [("wrist", (0, 0, 0))],
    "gripper_base": [("gripper_base_link", (0, 0, 0))],
    # URDF l_gripper_l_finger(_tip): finger on +y; the tip is fixed at
    # (0, 0.01725, 0.1127) on the finger.
    "gripper_l_finger": [("l_finger", (0, 0, 0)), ("l_finger_tip", (0, 0.01725, 0.1127))],
    "gripper_r_finger": [("r_finger", (0, 0, 0)), ("r_finger_tip", (0, -0.01725, 0.1127))],
}
_STATIC_LINKS = {"torso": "torso", "pedestal": "pedestal", "head": "head", "screen": "screen"}


def _urdf_link(body: str) -> str:
    """The left arm's URDF link name for a doffsim link name."""
    if body in ("l_finger", "r_finger", "l_finger_tip", "r_finger_tip"):
        return f"l_gripper_{body}"
    return f"left_{body}"


def _origin(element: ET.Element | None) -> tuple[list[float], list[float]]:
    """URDF origin -> (pos, quat wxyz)."""
    if element is None:
        return [0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]
    xyz = [float(v) for v in element.get("xyz", "0 0 0").split()]
    rpy = [float(v) for v in element.get("rpy", "0 0 0").split()]
    x, y, z, w = Rotation.from_euler("xyz", rpy).as_quat()
    return xyz, [w, x, y, z]


def convert_baxter_meshes(out: str | Path | None = None) -> Path:
    """Converts the Baxter DAE meshes to STL in a cache folder; returns the manifest path.

    Raises:
        DoffsimError: If example-robot-data or pycollada is missing.
    """
    try:
        import collada  # noqa: F401  (trimesh's DAE reader)
        import trimesh
    except ImportError as exc:
        raise DoffsimError(
            "converting Baxter's meshes needs pycollada: pip install 'doffsim[meshes]'"
        ) from exc
    mesh_dir = baxter_mesh_dir()
    folder = Path(out) if out else cache_dir() / _SUBDIR
    folder.mkdir(parents=True, exist_ok=True)
    links = {
        link.get("name"): link for link in ET.parse(baxter_urdf_path()).getroot().findall("link")
    }
    manifest: dict[str, list[dict]] = {}
    bodies = dict(_ARM_LINKS)
    bodies.update({b: [(link, (0, 0, 0))] for b, link in _STATIC_LINKS.items()})
    for body, parts in bodies.items():
        entries = []
        for part, offset in parts:
            urdf_name = part if body in _STATIC_LINKS else _urdf_link(part)
            visual = links[urdf_name].find("visual")
            mesh = visual.find("geometry/mesh")
            if mesh is None:
                continue
            relative = mesh.get("filename").split("meshes/", 1)[1]
            stl = folder / (relative.replace("/", "_").rsplit(".", 1)[0] + ".stl")
            if not stl.exists():
                geometry = trimesh.load(mesh_dir / relative, force="scene").to_geometry()
                geometry.export(stl)
            pos, quat = _origin(visual.find("origin"))
            colour = visual.find("material/color")
            rgba = [float(v) for v in colour.get("rgba").split()] if colour is not None else None
            entries.append(
                {
                    "file": stl.name,
                    "pos": list(np.add(pos, offset)),
                    "quat": quat,
                    "rgba": rgba,
                }
            )
        manifest[body] = entries
    path = folder / MANIFEST
    return write_text_atomically(path, json.dumps(manifest, indent=1), "mesh manifest")


def apply_baxter_meshes(spec: mujoco.MjSpec, folder: str | Path | None = None) -> None:
    """Replaces Baxter's primitive visual geoms in ``spec`` by the converted meshes.

    Raises:
        DoffsimError: If the meshes were not converted yet.
    """
    folder = Path(folder) if folder else cache_dir() / _SUBDIR
    manifest_path = folder / MANIFEST
    if not manifest_path.is_file():
        raise DoffsimError(
            f"no converted Baxter meshes in {folder}; run `doffsim baxter-meshes` first"
        )
    manifest = json.loads(manifest_path.read_text())
    targets = [(b, b) for b in _STATIC_LINKS] + [
        (f"{arm}_{b}", b) for arm in names.ARMS for b in _ARM_LINKS
    ]
    added: set[str] = set()
    for body_name, key in targets:
        body = spec.body(body_name)
        if body is None:  # e.g. the gripper of an arm that carries the suction tool
            continue
        for geom in list(body.geoms):
            if geom.group == 2:
                spec.delete(geom)
        for entry in manifest.get(key, []):
            mesh_name = "baxter_" + entry["file"].rsplit(".", 1)[0]
            if mesh_name not in added:
                spec.add_mesh(name=mesh_name, file=str(folder / entry["file"]))
                added.add(mesh_name)
            body.add_geom(
                type=mujoco.mjtGeom.mjGEOM_MESH,
                meshname=mesh_name,
                pos=entry["pos"],
                quat=entry["quat"],
                group=2,
                contype=0,
                conaffinity=0,
                density=0.0,
                rgba=entry["rgba"] or [0.62, 0.08, 0.08, 1.0],
            )
