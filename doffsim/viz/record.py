"""Rerun recordings (``.rrd``) of a doffing scene: 3D geometry over time, metrics, markers.

A :class:`SceneRecorder` owns its own :class:`rerun.RecordingStream` (never
the global one), so several recordings can be written from one process (and
tests can run in parallel). It logs the model's geometry once, as static
data, then whole trajectories at once with ``send_columns``:

.. code-block:: python

    with SceneRecorder(model, "results/run/goggles.rrd") as rec:
        rec.log_stance(handle.stance)
        rec.log_frames(times, qpos)                      # (n,), (n, nq)
        rec.log_series("hands_to_face", times, d)        # [m]
        rec.log_reference_line("hands_to_face/epsilon_d", 0.1)
        rec.log_series("reba", times, reba)
        rec.log_markers("segments", t_changes, ["grasp", "lift", "release"])

Open the file with ``rerun results/run/goggles.rrd``.

Entity layout (below ``entity_root``, if one is given):

- ``world``: the floor-level world frame of :mod:`doffsim.scene`, z up.
- ``world/robot/<body>``: Baxter's bodies (unprefixed URDF names);
  ``world/human/<body>`` the person's (``human/`` removed);
  ``world/ppe/<item>/<body>`` the PPE item's (``ppe/`` removed);
  ``world/scene/<body>`` everything else (``world/scene/world`` holds the
  floor, ``world/scene/bin/person`` a bin). Every body entity carries the
  body's pose in the world frame: static for bodies welded to the world,
  over the ``time`` timeline for moving ones. The hierarchy is flat: a body's
  entity is not below its parent body's.
- ``<body entity>/<geom>``: one entity per drawn geom (``geom_<id>`` when the
  geom has no name), with the geom's pose in its body as a static
  ``Transform3D`` and the shape as a static Rerun primitive. Collision geoms
  (``collision=True``) go to ``<body entity>/collision/<geom>``.
- ``world/stance``: the person's stance frame on the floor, an arrow along
  its forward (+x) axis.
- ``metrics/<name>``: scalar time series; ``markers/<name>``: text events.

The ``time`` timeline is a duration in seconds of simulated time.
"""

from __future__ import annotations

import math
import os
import uuid
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from doffsim.errors import DoffsimError, InvalidValueError
from doffsim.paths import check_output_path
from doffsim.scene.names import HUMAN_PREFIX, PPE_PREFIX
from doffsim.stance import Stance, stance_to_world

#: The timeline every temporal entity is logged on (a duration, seconds).
TIMELINE = "time"
#: Geom groups drawn by default: MuJoCo's visual group 2 plus the world
#: geoms of groups 0 and 1 (floor, bins). Group 3 is collision-only.
VISUAL_GROUPS = (0, 1, 2)
COLLISION_GROUP = 3
#: Half extent [m] of the box drawn for an infinite MuJoCo plane (size 0).
PLANE_EXTENT = 5.0
#: Thickness [m] of the box that stands in for a plane (its top face is the plane).
PLANE_THICKNESS = 0.002
#: MuJoCo's default geom rgba: a geom with this colour and a material takes
#: the material's rgba (as MuJoCo's renderer does).
_DEFAULT_RGBA = (0.5, 0.5, 0.5, 1.0)
#: Collision geoms are drawn at least this opaque.
_COLLISION_MIN_ALPHA = 0.3

_G = mujoco.mjtGeom


def _rgba8(rgba: np.ndarray) -> np.ndarray:
    return np.round(np.clip(np.asarray(rgba, dtype=float), 0.0, 1.0) * 255).astype(np.uint8)


def _xyzw(wxyz: np.ndarray) -> np.ndarray:
    """MuJoCo quaternions (w, x, y, z) -> Rerun's (x, y, z, w), on the last axis."""
    return np.asarray(wxyz, dtype=float)[..., [1, 2, 3, 0]]


def _path(*parts: str) -> str:
    """An entity path from parts, each of which may hold ``/`` (hierarchy); escaped."""
    pieces = [p for part in parts for p in part.split("/") if p]
    return "/".join(rr.escape_entity_path_part(p) for p in pieces)


def _check_name(name: object, what: str) -> str:
    if not isinstance(name, str) or not name.strip("/") or "//" in name.strip("/"):
        raise InvalidValueError(
            f"{what} name must be a non-empty string like 'hands_to_face' or "
            f"'hands_to_face/epsilon_d', got {name!r}"
        )
    return name.strip("/")


def _check_times(times: object, what: str, *, increasing: bool = True) -> np.ndarray:
    try:
        t = np.asarray(times, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidValueError(f"{what} must be numbers [s], got {times!r:.80}") from exc
    if t.ndim != 1 or t.size == 0:
        raise InvalidValueError(f"{what} must be a non-empty 1-D array [s], got shape {t.shape}")
    if not np.isfinite(t).all():
        raise InvalidValueError(f"{what} must be finite; index {int(np.argmin(np.isfinite(t)))}")
    if increasing and t.size > 1:
        bad = np.flatnonzero(np.diff(t) <= 0)
        if bad.size:
            k = int(bad[0])
            raise InvalidValueError(
                f"{what} must be strictly increasing: {what}[{k}] = {t[k]} is followed by "
                f"{what}[{k + 1}] = {t[k + 1]}"
            )
    return t


def _check_array(values: object, what: str, shape: tuple[int | None, ...]) -> np.ndarray:
    """A finite float array of the given shape (None: any size on that axis)."""
    try:
        a = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidValueError(f"{what} must be numbers, got {type(values).__name__}") from exc
    if a.ndim != len(shape) or any(
        s is not None and n != s for n, s in zip(a.shape, shape, strict=True)
    ):
        dims = ["k" if s is None else str(s) for s in shape]
        want = f"({dims[0]},)" if len(dims) == 1 else "(" + ", ".join(dims) + ")"
        raise InvalidValueError(f"{what} must have shape {want}, got {a.shape}")
    if not np.isfinite(a).all():
        raise InvalidValueError(f"{what} must be finite (it holds NaN or inf)")
    return a


def _body_roles(model: mujoco.MjModel, ppe_item: str | None) -> list[tuple[str, str]]:
    """(role path, body path) per body: ``("robot", "left_hand")``, ``("ppe/goggles", "band")``."""
    names = [model.body(b).name for b in range(model.nbody)]
    parent = model.body_parentid
    # The PPE item of a ``ppe/`` body: the root ``ppe/`` body below the world
    # it hangs from; mounts (``ppe/`` bodies on the person's limbs) belong to
    # the one item if there is one.
    roots = [
        n[len(PPE_PREFIX) :]
        for b, n in enumerate(names)
        if b > 0 and parent[b] == 0 and n.startswith(PPE_PREFIX)
    ]
    out = []
    for b, name in enumerate(names):
        if b == 0:
            out.append(("scene", name or "world"))
        elif name.startswith(HUMAN_PREFIX):
            out.append(("human", name[len(HUMAN_PREFIX) :]))
        elif name.startswith(PPE_PREFIX):
            item = ppe_item
            if item is None:
                top = b
                while parent[top] > 0 and names[parent[top]].startswith(PPE_PREFIX):
                    top = parent[top]
                if parent[top] == 0:
                    item = names[top][len(PPE_PREFIX) :]
                elif len(roots) == 1:
                    item = roots[0]
                else:
                    item = "item"
            out.append((f"ppe/{item}", name[len(PPE_PREFIX) :]))
        elif "/" in name or not name:
            out.append(("scene", name or f"body_{b}"))
        else:
            out.append(("robot", name))
    return out


def _vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals of a triangle mesh."""
    tri = vertices[faces]
    face_normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normals = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(normals, faces[:, k], face_normals)
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    return normals / np.where(length > 0, length, 1.0)


class SceneRecorder:
    """Writes one Rerun recording of a MuJoCo scene to an ``.rrd`` file.

    The geometry is logged when the recorder is made; trajectories, metrics
    and markers are added with the ``log_*`` methods. The file appears at
    ``path`` only on :meth:`close` (or on leaving a ``with`` block without an
    exception): data go to a temporary file next to it, which is then
    renamed with :func:`os.replace`. Leaving a ``with`` block by an exception
    discards the recording (:meth:`abort`).

    Args:
        model: The compiled scene (e.g. from :func:`doffsim.scene.build.build_scene`).
        path: The ``.rrd`` file to write; its folder must exist. An existing
            file is replaced on close.
        application_id: Rerun application id (the viewer groups recordings by it).
        recording_id: Rerun recording id; a fresh random one by default.
        entity_root: Prefix of every entity path (e.g. ``"assisted"``), to put
            several scenes side by side in the viewer; empty: none.
        collision: Also draw collision geoms (group 3), under ``.../collision/``.
        ppe_item: Item name for ``world/ppe/<item>/...``; by default the name
            of the free ``ppe/`` root body.
        blueprint: Send a default viewer layout on close: the 3D scene, one
            plot per top-level metric, the markers' text log.

    Attributes:
        path: The final ``.rrd`` path.
        recording: The underlying :class:`rerun.RecordingStream`.
        body_paths: Body id -> entity path.
        moving_bodies: Ids of the bodies whose pose :meth:`log_frames` logs.
        skipped_geoms: Ids of drawn-group geoms that have no Rerun shape
            (height fields, SDFs) or are fully transparent.

    Raises:
        InvalidValueError: For a path that cannot be written or a bad name.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        path: str | os.PathLike[str],
        application_id: str = "doffsim",
        recording_id: str | None = None,
        entity_root: str = "",
        *,
        collision: bool = False,
        ppe_item: str | None = None,
        blueprint: bool = True,
    ) -> None:
        if not isinstance(model, mujoco.MjModel):
            raise InvalidValueError(f"model must be a mujoco.MjModel, got {type(model).__name__}")
        if not isinstance(application_id, str) or not application_id:
            raise InvalidValueError(
                f"application_id must be a non-empty string, got {application_id!r}"
            )
        if not isinstance(entity_root, str):
            raise InvalidValueError(f"entity_root must be a string, got {entity_root!r}")
        self.model = model
        self.path = self._check_path(path)
        self._tmp = self.path.with_name(f".{self.path.name}.{uuid.uuid4().hex}.tmp")
        try:
            with open(self._tmp, "xb"):
                pass
        except OSError as exc:
            raise InvalidValueError(
                f"cannot write the recording next to {str(self.path)!r}: {exc.strerror or exc}"
            ) from exc
        self._root = entity_root.strip("/")
        self._blueprint = blueprint
        self._closed = False
        self._series: list[str] = []
        self._markers: list[str] = []
        self._span: tuple[float, float] | None = None
        self.recording = rr.RecordingStream(application_id, recording_id=recording_id)
        self.recording.save(self._tmp)
        self._data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, self._data)

        roles = _body_roles(model, ppe_item)
        self.body_paths = {
            b: self._entity("world", role, body) for b, (role, body) in enumerate(roles)
        }
        on_mocap = np.zeros(model.nbody, dtype=bool)
        for b in range(1, model.nbody):
            on_mocap[b] = model.body_mocapid[b] >= 0 or on_mocap[model.body_parentid[b]]
        moving = (model.body_weldid != 0) | on_mocap
        moving[0] = False
        self.moving_bodies = np.flatnonzero(moving)
        self._moving_paths = [self.body_paths[int(b)] for b in self.moving_bodies]
        self.skipped_geoms: list[int] = []
        self._log_static(collision)

    # -- set-up ---------------------------------------------------------------

    @staticmethod
    def _check_path(path: object) -> Path:
        p = check_output_path(path, "recording")
        folder = p.parent
        if not folder.is_dir():
            why = "is not a folder" if folder.exists() else "does not exist"
            raise InvalidValueError(f"cannot write {str(p)!r}: {str(folder)!r} {why}")
        if not os.access(folder, os.W_OK):
            raise InvalidValueError(
                f"cannot write {str(p)!r}: folder {str(folder)!r} is not writable"
            )
        return p

    def _entity(self, *parts: str) -> str:
        return _path(self._root, *parts)

    def _geom_rgba(self, g: int) -> np.ndarray:
        m = self.model
        rgba = m.geom_rgba[g]
        mat = m.geom_matid[g]
        if mat >= 0 and np.allclose(rgba, _DEFAULT_RGBA):
            rgba = m.mat_rgba[mat]
        return np.array(rgba, dtype=float)

    def _shape(self, g: int, rgba: np.ndarray) -> rr.AsComponents | None:
        """The Rerun primitive for geom ``g``, in the geom's own frame (None: none)."""
        m = self.model
        kind, size = m.geom_type[g], m.geom_size[g]
        color = [_rgba8(rgba)]
        if kind == _G.mjGEOM_BOX:
            return rr.Boxes3D(half_sizes=[size], colors=color, fill_mode="solid")
        if kind == _G.mjGEOM_SPHERE:
            return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=color, fill_mode="solid")
        if kind == _G.mjGEOM_ELLIPSOID:
            return rr.Ellipsoids3D(half_sizes=[size], colors=color, fill_mode="solid")
        if kind == _G.mjGEOM_CAPSULE:
            # Rerun's capsule runs from its origin along +z; MuJoCo's is centred.
            return rr.Capsules3D(
                lengths=[2 * size[1]],
                radii=[size[0]],
                translations=[[0.0, 0.0, -size[1]]],
                colors=color,
                fill_mode="solid",
            )
        if kind == _G.mjGEOM_CYLINDER:  # centred on its origin along +z in both
            return rr.Cylinders3D(
                lengths=[2 * size[1]], radii=[size[0]], colors=color, fill_mode="solid"
            )
        if kind == _G.mjGEOM_PLANE:
            hx = size[0] if size[0] > 0 else PLANE_EXTENT
            hy = size[1] if size[1] > 0 else PLANE_EXTENT
            h = 0.5 * PLANE_THICKNESS
            return rr.Boxes3D(
                half_sizes=[[hx, hy, h]], centers=[[0, 0, -h]], colors=color, fill_mode="solid"
            )
        if kind == _G.mjGEOM_MESH:
            mesh = m.geom_dataid[g]
            v0, nv = m.mesh_vertadr[mesh], m.mesh_vertnum[mesh]
            f0, nf = m.mesh_faceadr[mesh], m.mesh_facenum[mesh]
            vertices = np.array(m.mesh_vert[v0 : v0 + nv], dtype=np.float32)
            faces = np.array(m.mesh_face[f0 : f0 + nf], dtype=np.uint32)
            return rr.Mesh3D(
                vertex_positions=vertices,
                triangle_indices=faces,
                vertex_normals=_vertex_normals(vertices, faces),
                albedo_factor=color[0],
            )
        return None

    def _log_static(self, collision: bool) -> None:
        m, d, rec = self.model, self._data, self.recording
        rec.log(self._entity("world"), rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        moving = set(self.moving_bodies.tolist())
        for b in range(1, m.nbody):
            if b not in moving:
                rec.log(
                    self.body_paths[b],
                    rr.Transform3D(translation=d.xpos[b], quaternion=_xyzw(d.xquat[b])),
                    static=True,
                )
        groups = (*VISUAL_GROUPS, COLLISION_GROUP) if collision else VISUAL_GROUPS
        taken = set(self.body_paths.values())
        for g in range(m.ngeom):
            group = int(m.geom_group[g])
            if group not in groups:
                continue
            rgba = self._geom_rgba(g)
            if group == COLLISION_GROUP:
                rgba[3] = max(rgba[3], _COLLISION_MIN_ALPHA)
            elif rgba[3] <= 0:
                self.skipped_geoms.append(g)
                continue
            shape = self._shape(g, rgba)
            if shape is None:
                self.skipped_geoms.append(g)
                continue
            body = int(m.geom_bodyid[g])
            name = m.geom(g).name
            for prefix in (HUMAN_PREFIX, PPE_PREFIX):
                if name.startswith(prefix):
                    name = name[len(prefix) :]
            sub = ("collision",) if group == COLLISION_GROUP else ()
            path = _path(self.body_paths[body], *sub, name.replace("/", "_") or f"geom_{g}")
            if path in taken:
                path = _path(self.body_paths[body], *sub, f"geom_{g}")
            taken.add(path)
            rec.log(
                path,
                rr.Transform3D(translation=m.geom_pos[g], quaternion=_xyzw(m.geom_quat[g])),
                shape,
                static=True,
            )

    # -- logging --------------------------------------------------------------

    def _check_open(self) -> None:
        if self._closed:
            raise DoffsimError(f"the recorder of {str(self.path)!r} is closed")

    def _widen_span(self, times: np.ndarray) -> None:
        lo, hi = float(times.min()), float(times.max())
        if self._span is not None:
            lo, hi = min(lo, self._span[0]), max(hi, self._span[1])
        self._span = (lo, hi)

    @property
    def time_span(self) -> tuple[float, float] | None:
        """(first, last) time [s] logged so far by frames or series; None before any."""
        return self._span

    def body_poses(
        self,
        qpos: np.ndarray,
        mocap_pos: np.ndarray | None = None,
        mocap_quat: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """World poses of the moving bodies by forward kinematics, per frame.

        Args:
            qpos: Full configurations, (n, nq).
            mocap_pos: Mocap body positions, (n, nmocap, 3); default: the model's.
            mocap_quat: Mocap body quaternions (w, x, y, z), (n, nmocap, 4).

        Returns:
            ``(xpos, xquat)``: (n, nb, 3) positions and (n, nb, 4) quaternions
            in MuJoCo's (w, x, y, z) order, for the bodies ``moving_bodies``.
        """
        m, d = self.model, self._data
        n = qpos.shape[0]
        moving = self.moving_bodies
        xpos = np.empty((n, moving.size, 3))
        xquat = np.empty((n, moving.size, 4))
        mujoco.mj_resetData(m, d)
        for i in range(n):
            d.qpos[:] = qpos[i]
            if mocap_pos is not None:
                d.mocap_pos[:] = mocap_pos[i]
            if mocap_quat is not None:
                d.mocap_quat[:] = mocap_quat[i]
            mujoco.mj_kinematics(m, d)
            xpos[i] = d.xpos[moving]
            xquat[i] = d.xquat[moving]
        return xpos, xquat

    def log_frames(
        self,
        times: Sequence[float] | np.ndarray,
        qpos: np.ndarray,
        *,
        mocap_pos: np.ndarray | None = None,
        mocap_quat: np.ndarray | None = None,
    ) -> None:
        """Logs the pose of every moving body at each frame, over the ``time`` timeline.

        Body poses come from forward kinematics (``mj_kinematics``) of each
        row of ``qpos``; each body's trajectory is sent in one columnar call.
        May be called more than once (e.g. per segment) with later times.

        Args:
            times: Frame times [s], (n,), strictly increasing.
            qpos: Full configurations, (n, nq).
            mocap_pos: Mocap body positions, (n, nmocap, 3); default: the model's.
            mocap_quat: Mocap body quaternions (w, x, y, z), (n, nmocap, 4).

        Raises:
            InvalidValueError: For times that are not strictly increasing or
                finite, or arrays of the wrong shape.
            DoffsimError: If the recorder is closed.
        """
        self._check_open()
        m = self.model
        t = _check_times(times, "times")
        q = _check_array(qpos, "qpos", (t.size, m.nq))
        mp = mq = None
        if mocap_pos is not None:
            mp = _check_array(mocap_pos, "mocap_pos", (t.size, m.nmocap, 3))
        if mocap_quat is not None:
            mq = _check_array(mocap_quat, "mocap_quat", (t.size, m.nmocap, 4))
        xpos, xquat = self.body_poses(q, mp, mq)
        quat = _xyzw(xquat)
        index = [rr.TimeColumn(TIMELINE, duration=t)]
        for k, path in enumerate(self._moving_paths):
            self.recording.send_columns(
                path,
                indexes=index,
                columns=rr.Transform3D.columns(translation=xpos[:, k], quaternion=quat[:, k]),
            )
        self._widen_span(t)

    def log_body_poses(
        self,
        times: Sequence[float] | np.ndarray,
        bodies: Sequence[int],
        T_world_body: np.ndarray,
    ) -> None:
        """Logs given world poses of some bodies (e.g. PPE parts of a demonstration).

        For bodies whose poses are known but not their joint values: call after
        :meth:`log_frames`, whose poses of these bodies they replace.

        Args:
            times: Frame times [s], (n,), strictly increasing.
            bodies: Body ids, (k,).
            T_world_body: Their poses, (n, k, 4, 4) [m].

        Raises:
            InvalidValueError: For bad times, ids or poses.
        """
        self._check_open()
        t = _check_times(times, "times")
        ids = [int(b) for b in bodies]
        for b in ids:
            if b not in self.body_paths:
                raise InvalidValueError(
                    f"body id {b} is not in the model (0..{self.model.nbody - 1})")
        T = _check_array(T_world_body, "T_world_body", (t.size, len(ids), 4, 4))
        index = [rr.TimeColumn(TIMELINE, duration=t)]
        for k, b in enumerate(ids):
            quat = np.empty((t.size, 4))
            for i in range(t.size):
                mujoco.mju_mat2Quat(quat[i], np.ascontiguousarray(T[i, k, :3, :3]).reshape(9))
            self.recording.send_columns(
                self.body_paths[b],
                indexes=index,
                columns=rr.Transform3D.columns(translation=T[:, k, :3, 3], quaternion=_xyzw(quat)),
            )
        self._widen_span(t)

    def log_series(
        self,
        name: str,
        times: Sequence[float] | np.ndarray,
        values: Sequence[float] | np.ndarray,
        *,
        labels: str | Sequence[str] | None = None,
        colors: Sequence[Sequence[int]] | None = None,
        width: float | None = None,
    ) -> str:
        """Logs a scalar time series under ``metrics/<name>``, in one columnar call.

        Args:
            name: Series name, e.g. ``"hands_to_face"``; ``/`` nests
                (``"hands_to_face/left"``).
            times: Sample times [s], (n,), strictly increasing.
            values: Samples, (n,), or (n, k) for k series on one entity.
            labels: Legend name(s); default: the last part of ``name``.
            colors: RGB(A) 0-255 colour per series.
            width: Line width [ui points].

        Returns:
            The entity path.

        Raises:
            InvalidValueError: For bad times, values or name.
        """
        self._check_open()
        name = _check_name(name, "series")
        t = _check_times(times, "times")
        v = _check_array(values, "values", (t.size,) if np.ndim(values) == 1 else (t.size, None))
        path = self._entity("metrics", name)
        k = 1 if v.ndim == 1 else v.shape[1]
        if labels is None:
            labels = [name.rsplit("/", 1)[-1]] if k == 1 else [f"{name}[{j}]" for j in range(k)]
        elif isinstance(labels, str):
            labels = [labels]
        if len(labels) != k:
            raise InvalidValueError(f"series {name!r} has {k} columns but {len(labels)} labels")
        style = {"names": list(labels)}
        if colors is not None:
            style["colors"] = colors
        if width is not None:
            style["widths"] = [float(width)] * k
        self.recording.log(path, rr.SeriesLines(**style), static=True)
        self.recording.send_columns(
            path,
            indexes=[rr.TimeColumn(TIMELINE, duration=t)],
            columns=rr.Scalars.columns(scalars=v),
        )
        self._series.append(name)
        self._widen_span(t)
        return path

    def log_reference_line(
        self,
        name: str,
        value: float,
        *,
        times: Sequence[float] | np.ndarray | None = None,
        label: str | None = None,
        color: Sequence[int] = (150, 150, 150),
    ) -> str:
        """Logs a constant (a threshold such as ε_d = 0.1 m) as a flat series.

        In the viewer it is a horizontal line in the time-series plot of
        ``metrics/<name>`` from the first to the last time (two samples,
        joined). Give it a name below the series it belongs to, e.g.
        ``"hands_to_face/epsilon_d"``, to draw it in that series' plot.

        Args:
            name: Series name under ``metrics/``.
            value: The constant.
            times: Its time span (only the first and last are used); default:
                the span of the frames and series logged so far.
            label: Legend name; default: the last part of ``name``.
            color: RGB(A) 0-255.

        Returns:
            The entity path.

        Raises:
            InvalidValueError: For a non-finite value, or no time span (no
                ``times`` and nothing logged yet).
        """
        self._check_open()
        name = _check_name(name, "reference line")
        if not isinstance(value, (int, float, np.floating, np.integer)) or not math.isfinite(value):
            raise InvalidValueError(f"reference value must be a finite number, got {value!r}")
        if times is not None:
            t = _check_times(times, "times", increasing=False)
            span = (float(t.min()), float(t.max()))
        elif self._span is not None:
            span = self._span
        else:
            raise InvalidValueError(
                f"reference line {name!r} needs a time span: give times= or log frames or a "
                "series first"
            )
        t = np.array(sorted(set(span)))
        path = self._entity("metrics", name)
        self.recording.log(
            path,
            rr.SeriesLines(names=[label or name.rsplit("/", 1)[-1]], colors=[color], widths=[1.0]),
            static=True,
        )
        self.recording.send_columns(
            path,
            indexes=[rr.TimeColumn(TIMELINE, duration=t)],
            columns=rr.Scalars.columns(scalars=np.full(t.size, float(value))),
        )
        self._series.append(name)
        return path

    def log_markers(
        self,
        name: str,
        times: Sequence[float] | np.ndarray,
        labels: Sequence[str],
        *,
        level: str = "INFO",
    ) -> str:
        """Logs events (segment boundaries, changepoints) as text under ``markers/<name>``.

        In the viewer they are rows of a text-log view and ticks on the
        timeline; selecting one moves the time cursor there.

        Args:
            name: Marker set, e.g. ``"segments"`` or ``"changepoints"``.
            times: Event times [s], (n,), finite (need not be sorted).
            labels: Text per event, (n,).
            level: Rerun log level shown (``"INFO"``, ``"WARN"``, ...).

        Returns:
            The entity path.

        Raises:
            InvalidValueError: For bad times, labels or name.
        """
        self._check_open()
        name = _check_name(name, "marker")
        t = _check_times(times, "marker times", increasing=False)
        if isinstance(labels, str) or len(labels) != t.size:
            raise InvalidValueError(
                f"markers {name!r}: need one label per time ({t.size}), got {labels!r:.80}"
            )
        labels = [str(s) for s in labels]
        path = self._entity("markers", name)
        self.recording.send_columns(
            path,
            indexes=[rr.TimeColumn(TIMELINE, duration=t)],
            columns=rr.TextLog.columns(text=labels, level=[level] * t.size),
        )
        self._markers.append(name)
        return path

    def log_body_points(self, body: int, name: str, points_body: np.ndarray,
                        rgba: Sequence[float] = (0.85, 0.1, 0.1, 1.0),
                        radius: float = 0.0012) -> str:
        """Logs points fixed to a body (static, in the body's frame), e.g. the face region.

        They move with the body: the entity sits below the body's entity.

        Args:
            body: The body id.
            name: The entity's name below the body's.
            points_body: Points in the body's frame [m], (n, 3).
            rgba: Their colour.
            radius: Their radius [m].

        Returns:
            The entity path.
        """
        self._check_open()
        name = _check_name(name, "points")
        if body not in self.body_paths:
            raise InvalidValueError(f"body {body!r} is not a body of the recorded scene")
        p = _check_array(points_body, f"points {name!r}", (None, 3))
        path = f"{self.body_paths[body]}/{rr.escape_entity_path_part(name)}"
        self.recording.log(path, rr.Points3D(p, radii=radius,
                                             colors=_rgba8(np.asarray(rgba, float))),
                           static=True)
        return path

    def log_stance(
        self, stance: Stance | str | tuple[float, float, float], *, arrow_length: float = 0.4
    ) -> str:
        """Logs the person's stance frame on the floor as ``world/stance`` (static).

        The entity's transform is the stance frame (at ``(x, y)`` on the
        floor, yawed by theta); an arrow shows its +x axis, the direction the
        person faces.

        Args:
            stance: ``Stance``, ``"x,y,theta"`` or a 3-sequence (robot base frame).
            arrow_length: Arrow length [m].

        Returns:
            The entity path.
        """
        self._check_open()
        stance = Stance.parse(stance)
        T = stance_to_world(stance)
        half = 0.5 * stance.theta
        path = self._entity("world", "stance")
        self.recording.log(
            path,
            rr.Transform3D(
                translation=T[:3, 3], quaternion=[0.0, 0.0, math.sin(half), math.cos(half)]
            ),
            rr.Arrows3D(
                vectors=[[arrow_length, 0.0, 0.0]],
                colors=[[230, 60, 60]],
                radii=[0.01],
                labels=[f"stance ({stance.x:.2f}, {stance.y:.2f}, {stance.theta:.2f})"],
            ),
            static=True,
        )
        return path

    # -- closing --------------------------------------------------------------

    def _default_blueprint(self) -> rrb.Blueprint:
        root = "/" + self._root if self._root else ""
        groups = sorted({s.split("/", 1)[0] for s in self._series})
        side: list[rrb.View] = [
            rrb.TimeSeriesView(origin=f"{root}/metrics/{_path(g)}", name=g) for g in groups
        ]
        if self._markers:
            side.append(rrb.TextLogView(origin=f"{root}/markers", name="markers"))
        scene = rrb.Spatial3DView(origin=f"{root}/world", name="scene")
        layout = rrb.Horizontal(scene, rrb.Vertical(*side), column_shares=[2, 1]) if side else scene
        return rrb.Blueprint(layout, collapse_panels=False)

    def close(self) -> Path:
        """Flushes the recording and moves it to ``path`` (atomically). Idempotent.

        Returns:
            The path of the written ``.rrd`` file.

        Raises:
            DoffsimError: If the file cannot be written.
        """
        if self._closed:
            return self.path
        self._closed = True
        try:
            if self._blueprint:
                self.recording.send_blueprint(self._default_blueprint())
            self.recording.flush()
            self.recording.disconnect()
            os.replace(self._tmp, self.path)
        except Exception as exc:
            self._tmp.unlink(missing_ok=True)
            raise DoffsimError(f"could not write the recording {str(self.path)!r}: {exc}") from exc
        return self.path

    def abort(self) -> None:
        """Discards the recording: nothing is written at ``path``. Idempotent."""
        if self._closed:
            return
        self._closed = True
        try:
            self.recording.disconnect()
        finally:
            self._tmp.unlink(missing_ok=True)

    def __enter__(self) -> SceneRecorder:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def record_scene(
    model: mujoco.MjModel,
    path: str | os.PathLike[str],
    times: Sequence[float] | np.ndarray,
    qpos: np.ndarray,
    series: Mapping[str, np.ndarray | tuple[np.ndarray, np.ndarray]] | None = None,
    markers: Mapping[str, tuple[Sequence[float], Sequence[str]]] | None = None,
    *,
    stance: Stance | str | tuple[float, float, float] | None = None,
    reference_lines: Mapping[str, float] | None = None,
    **recorder_options: object,
) -> Path:
    """Writes a whole recording in one call: geometry, frames, series, markers.

    Args:
        model: The compiled scene.
        path: The ``.rrd`` file to write.
        times: Frame times [s], (n,), strictly increasing.
        qpos: Full configurations, (n, nq).
        series: Name -> values at ``times`` ((n,) or (n, k)), or name ->
            ``(times, values)`` (a tuple) for a series sampled differently.
        markers: Name -> ``(times, labels)``.
        stance: The person's stance, drawn as ``world/stance``.
        reference_lines: Name -> constant, e.g. ``{"hands_to_face/epsilon_d": 0.1}``.
        **recorder_options: Passed to :class:`SceneRecorder`.

    Returns:
        The path of the written file.

    Raises:
        InvalidValueError: For bad inputs (nothing is written then).
    """
    with SceneRecorder(model, path, **recorder_options) as rec:  # type: ignore[arg-type]
        if stance is not None:
            rec.log_stance(stance)
        rec.log_frames(times, qpos)
        for name, value in (series or {}).items():
            if isinstance(value, tuple):
                if len(value) != 2:
                    raise InvalidValueError(f"series {name!r}: a tuple must be (times, values)")
                rec.log_series(name, value[0], value[1])
            else:
                rec.log_series(name, times, value)
        for name, value in (reference_lines or {}).items():
            rec.log_reference_line(name, value)
        for name, value in (markers or {}).items():
            if not isinstance(value, (tuple, list)) or len(value) != 2:
                raise InvalidValueError(f"markers {name!r} must be (times, labels)")
            rec.log_markers(name, value[0], value[1])
    return rec.path
