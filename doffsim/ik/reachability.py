"""Reachability map of Baxter's tool frames: a fast, conservative IK pre-check.

The stance search (:mod:`doffsim.ik.stance_search`, thesis eq. 5.10) asks, for
tens of thousands of tool poses, "can this arm put its tool here?". Exact IK
(:class:`doffsim.ik.arm.ArmIK`) answers in 0.1–0.3 s per pose; this map answers
in microseconds, and is built so that it (practically) never says "no" where
exact IK would say "yes". The search then runs exact IK only for the stances
the map lets through.

How the map is made, per arm and tool (:func:`build_reachability_map`):

* ``samples`` joint configurations are drawn uniformly inside the arm's
  joint limits (``numpy.random.default_rng(seed)``) and the tool site
  ``<arm>_gripper`` is put through forward kinematics (:class:`ArmKinematics`,
  a vectorised copy of the MuJoCo kinematic chain, checked against MuJoCo in
  the tests). Self-collision is ignored, so the sampled set is a superset of
  what the collision-aware IK can reach.
* Each tool pose is binned by the position of its origin in the robot base
  frame (the ``base`` site, the URDF base frame) on a cubic grid of
  ``voxel`` edge, and by the direction of its z axis (the approach axis)
  among ``directions`` bin centres spread evenly on the unit sphere (a
  Fibonacci lattice; 100 directions are ~20° apart). The roll about the
  approach axis is not binned (a superset again).
* The occupancy is **dilated** by ``dilation`` bins: a cell is marked when a
  sample fell in it *or* in any cell within ``dilation`` voxels (3×3×3 for
  1) and among the direction bins within ``dilation`` neighbour rings (the
  bins closer than ``1.5 × dilation`` mean spacings). Uniform joint sampling
  leaves thin parts of the workspace (the outstretched arm) sparsely hit;
  dilating trades a looser map (more stances go on to exact IK) for never
  rejecting a reachable pose. The tests measure the miss rate on fresh
  samples; the benchmark measures the agreement with exact IK.

The default (:data:`DEFAULT_SETTINGS`: 4 cm voxels, 200 directions ~14°
apart, 8 M samples per arm, one bin of dilation) takes 40–50 s per arm to
build on a 2-core machine (vectorised FK runs at ~1 µs per configuration)
and is cached on disk under ``cache_dir()/reachability/``, one file per arm
and tool (bit-packed and compressed, a few MB), keyed by a hash of the arm's kinematic
parameters (everything the FK reads, so a changed model or tool gives a new
file), the settings and :data:`MAP_VERSION`; files are written atomically
(a temporary file renamed into place) and a damaged file is rebuilt.

Why these numbers (the right arm with the suction cup; the last two
figures are for the goggles' 60-waypoint transfer motion on the 1183-stance
default grid: stances that survive the map, and stances whose first and
last waypoints both pass it):

* 5 cm, 100 directions, 4 M samples, no dilation: 9.3 % of fresh joint
  samples fall in cells no sample hit (the map would reject reachable
  poses); 0 and 0 stances.
* 5 cm, 100 directions, 4 M samples, dilation 1: no fresh sample of
  300 000 missed; 41 and 133 stances.
* 4 cm, 200 directions, 8 M samples, dilation 1 (the default): no miss;
  0 and 1 stances.
* 3 cm, 200 directions, 8 M samples, dilation 1: misses 2e-5 (not
  saturated); 0 and 0 stances.

So one bin of dilation is needed, and 4 cm / 200 directions is the finest
map that stays saturated at 8 M samples.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np
from scipy import ndimage

from doffsim import geometry
from doffsim.errors import InvalidValueError, ModelError, unknown_name
from doffsim.geometry import quat_to_matrix
from doffsim.paths import cache_dir
from doffsim.robot import names
from doffsim.robot.baxter import check_tools, load_baxter_spec
from doffsim.validation import FrozenMap, real_array

#: Bumped whenever the map's construction changes (invalidates cached files).
MAP_VERSION = 1
#: Configurations per vectorised FK pass (the working set stays in the CPU cache).
_FK_CHUNK = 16_384
#: Poses per block of direction binning.
_DIRECTION_CHUNK = 1024
#: Samples per map-building pass (bounds its memory to ~100 MB).
_CHUNK = 262_144


class ReachabilitySettings(NamedTuple):
    """How a reachability map is sampled and binned.

    Attributes:
        voxel: Edge of the position bins [m].
        directions: Number of approach-direction bins on the unit sphere.
        samples: Joint configurations sampled per arm.
        seed: Seed of the joint sampling.
        dilation: Bins of dilation in position and direction (0: none).
    """

    voxel: float = 0.04
    directions: int = 200
    samples: int = 8_000_000
    seed: int = 0
    dilation: int = 1

    def checked(self) -> ReachabilitySettings:
        """Returns the settings if they are valid.

        Raises:
            InvalidValueError: For a non-positive voxel, fewer than 6
                directions or 1 sample, or a negative dilation.
        """
        if not (np.isfinite(self.voxel) and self.voxel > 0.0):
            raise InvalidValueError(f"voxel must be a positive length [m]; got {self.voxel!r}")
        if int(self.directions) < 6:
            raise InvalidValueError(f"directions must be at least 6; got {self.directions!r}")
        if int(self.samples) < 1:
            raise InvalidValueError(f"samples must be at least 1; got {self.samples!r}")
        if int(self.dilation) < 0:
            raise InvalidValueError(f"dilation must be >= 0; got {self.dilation!r}")
        return ReachabilitySettings(
            float(self.voxel),
            int(self.directions),
            int(self.samples),
            int(self.seed),
            int(self.dilation),
        )


#: The map the stance search uses by default (see the module docstring).
DEFAULT_SETTINGS = ReachabilitySettings()


# --------------------------------------------------------------------------
# Vectorised forward kinematics of one arm.


@dataclass(frozen=True)
class ArmKinematics:
    """Forward kinematics and Jacobian of one arm's tool site, vectorised over configurations.

    A copy of the MuJoCo kinematic chain from the world to the site
    ``<arm>_gripper``: every body between the first arm joint and the site
    has at most one hinge (the arm joint), the bodies above it are welded to
    the world. Build with :func:`arm_kinematics`.

    Attributes:
        arm: ``"left"`` or ``"right"``.
        tool: The tool mounted (``"gripper"`` or ``"suction"``).
        T_world_root: Pose of the first jointed body's parent in the world (4, 4).
        link_pos: Offset of body k in its parent (after joint k − 1) (k, 3) [m].
        link_rot: Its rotation (k, 3, 3).
        joint_of_link: Index (0–6) of the arm joint on body k, or −1 (k,).
        joint_pos: Joint anchor in its body (7, 3) [m].
        joint_axis: Joint axis in its body, unit (7, 3).
        joint_ref: Joint angle of the body's rest pose (``qpos0``) (7,) [rad].
        site_pos: Tool site in its body (3,) [m].
        site_rot: Its rotation (3, 3).
        limits: Joint limits (7, 2) [rad].
        T_world_base: Pose of the robot base frame (``base`` site) in the world (4, 4).
    """

    arm: str
    tool: str
    T_world_root: np.ndarray
    link_pos: np.ndarray
    link_rot: np.ndarray
    joint_of_link: np.ndarray
    joint_pos: np.ndarray
    joint_axis: np.ndarray
    joint_ref: np.ndarray
    site_pos: np.ndarray
    site_rot: np.ndarray
    limits: np.ndarray
    T_world_base: np.ndarray

    def _frames(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Site rotation (m, 3, 3), site position (m, 3), joint axes (m, 7, 3), anchors (m, 7, 3).

        Computed component-major (rotations (3, 3, m), vectors (3, m)) so that
        every numpy operation runs over the m configurations in its inner
        loop; products with constant matrices are tensor contractions and the
        joint rotation is Rodrigues' ``R (I + s K + (1 - c) K²)``.
        """
        m = q.shape[0]
        R = np.repeat(self.T_world_root[:3, :3][:, :, None], m, axis=2)
        p = np.repeat(self.T_world_root[:3, 3][:, None], m, axis=1)
        axes = np.empty((7, 3, m))
        anchors = np.empty((7, 3, m))

        def rotate(R: np.ndarray, v: np.ndarray) -> np.ndarray:  # R v, (3, m)
            return R[:, 0] * v[0] + R[:, 1] * v[1] + R[:, 2] * v[2]

        def times(R: np.ndarray, B: np.ndarray) -> np.ndarray:  # R B, (3, 3, m)
            return np.einsum("ikm,kj->ijm", R, B)

        for k in range(len(self.link_pos)):
            p = p + rotate(R, self.link_pos[k])
            R = times(R, self.link_rot[k])
            j = int(self.joint_of_link[k])
            if j >= 0:
                axis = self.joint_axis[j]
                anchor = p + rotate(R, self.joint_pos[j])
                axes[j] = rotate(R, axis)
                anchors[j] = anchor
                K = np.array(
                    [[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]]
                )
                angle = q[:, j] - self.joint_ref[j]
                R = R + np.sin(angle) * times(R, K) + (1.0 - np.cos(angle)) * times(R, K @ K)
                p = anchor - rotate(R, self.joint_pos[j])
        p = p + rotate(R, self.site_pos)
        R = times(R, self.site_rot)
        return (
            R.transpose(2, 0, 1),
            p.T,
            axes.transpose(2, 0, 1),
            anchors.transpose(2, 0, 1),
        )

    def fk(self, q: np.ndarray) -> np.ndarray:
        """T_world_tool (..., 4, 4) at joint angles ``q`` (..., 7) [rad]."""
        return self.fk_jacobian(q, jacobian=False)[0]

    def fk_jacobian(
        self, q: np.ndarray, jacobian: bool = True
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Tool poses and their world-frame Jacobians at joint angles ``q`` (..., 7) [rad].

        Returns:
            ``(T_world_tool (..., 4, 4), J (..., 6, 7))``: rows 0–2 of ``J``
            are the linear velocity of the site origin [m/rad], rows 3–5 the
            angular velocity [rad/rad], both in world axes (as
            ``mj_jacSite``). ``J`` is None when ``jacobian`` is False.
        """
        q = np.asarray(q, dtype=np.float64)
        flat = q.reshape(-1, 7)
        m = flat.shape[0]
        T = np.zeros((m, 4, 4))
        T[:, 3, 3] = 1.0
        J = np.empty((m, 6, 7)) if jacobian else None
        for start in range(0, m, _FK_CHUNK):
            chunk = slice(start, start + _FK_CHUNK)
            R, p, axes, anchors = self._frames(flat[chunk])
            T[chunk, :3, :3], T[chunk, :3, 3] = R, p
            if J is not None:
                J[chunk, :3] = np.cross(axes, p[:, None, :] - anchors).transpose(0, 2, 1)
                J[chunk, 3:] = axes.transpose(0, 2, 1)
        T = T.reshape(*q.shape[:-1], 4, 4)
        return T, (None if J is None else J.reshape(*q.shape[:-1], 6, 7))

    def digest(self) -> str:
        """A hash of every parameter the FK reads (the cache key of maps built from it)."""
        h = hashlib.sha256(f"{self.arm}/{self.tool}".encode())
        for a in (
            self.T_world_root,
            self.link_pos,
            self.link_rot,
            self.joint_of_link,
            self.joint_pos,
            self.joint_axis,
            self.joint_ref,
            self.site_pos,
            self.site_rot,
            self.limits,
            self.T_world_base,
        ):
            # Rounded to 1e-9 so that bit-level noise of a recompiled model keeps the key.
            h.update(np.round(np.asarray(a, dtype=np.float64), 9).tobytes())
        return h.hexdigest()[:20]


def _body_pose(model: mujoco.MjModel, data: mujoco.MjData, body: int) -> np.ndarray:
    return geometry.from_pos_mat(data.xpos[body], data.xmat[body])


def arm_kinematics(model: mujoco.MjModel, arm: str, tool: str = "gripper") -> ArmKinematics:
    """Extracts the kinematic chain of one arm's tool site from a compiled robot model.

    Args:
        model: A model with Baxter in it (e.g. ``ArmIK(tools).model``); the
            world frame of the result is the model's.
        arm: ``"left"`` or ``"right"``.
        tool: The tool the model mounts on that arm (recorded for the cache key).

    Raises:
        UnknownNameError: For an unknown arm.
        ModelError: If the chain has other joints than the arm's seven hinges.
    """
    if arm not in names.ARMS:
        raise unknown_name("arm", arm, names.ARMS)
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, names.tool_site(arm))
    base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, names.BASE_SITE)
    if site < 0 or base < 0:
        raise ModelError(f"the model lacks the sites {names.tool_site(arm)!r} / 'base'")
    joint_names = names.arm_joints(arm)
    joint_ids = [model.joint(n).id for n in joint_names]
    chain = []
    body = int(model.site_bodyid[site])
    while body > 0:
        chain.append(body)
        body = int(model.body_parentid[body])
    chain.reverse()
    first = next(
        (i for i, b in enumerate(chain) if model.body_jntnum[b] > 0),
        None,
    )
    if first is None:
        raise ModelError(f"the chain of {names.tool_site(arm)!r} has no joint")
    links = chain[first:]
    joint_of_link = []
    for b in links:
        n, adr = int(model.body_jntnum[b]), int(model.body_jntadr[b])
        if n == 0:
            joint_of_link.append(-1)
            continue
        if n != 1 or adr not in joint_ids or model.jnt_type[adr] != mujoco.mjtJoint.mjJNT_HINGE:
            raise ModelError(
                f"body {model.body(b).name!r} on the chain of {names.tool_site(arm)!r} has "
                "joints other than one arm hinge"
            )
        joint_of_link.append(joint_ids.index(adr))
    if sorted(j for j in joint_of_link if j >= 0) != list(range(7)):
        raise ModelError(f"the chain of {names.tool_site(arm)!r} lacks some of {joint_names}")
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    T_world_base = geometry.from_pos_mat(data.site_xpos[base], data.site_xmat[base])
    ids = np.array(joint_ids)
    return ArmKinematics(
        arm=arm,
        tool=tool,
        T_world_root=_body_pose(model, data, int(model.body_parentid[links[0]])),
        link_pos=np.array([model.body_pos[b] for b in links]),
        link_rot=np.array([quat_to_matrix(model.body_quat[b]) for b in links]),
        joint_of_link=np.array(joint_of_link),
        joint_pos=model.jnt_pos[ids].copy(),
        joint_axis=model.jnt_axis[ids] / np.linalg.norm(model.jnt_axis[ids], axis=1, keepdims=True),
        joint_ref=model.qpos0[model.jnt_qposadr[ids]].copy(),
        site_pos=model.site_pos[site].copy(),
        site_rot=quat_to_matrix(model.site_quat[site]),
        limits=model.jnt_range[ids].copy(),
        T_world_base=T_world_base,
    )


def robot_kinematics(tools: Mapping[str, str] | None = None) -> Mapping[str, ArmKinematics]:
    """:class:`ArmKinematics` of both arms of the robot-only model with these tools.

    The model is the one :class:`doffsim.ik.arm.ArmIK` solves on (its world frame
    is the scene's).
    """
    chosen = check_tools(tools)
    model = load_baxter_spec(chosen).compile()
    return FrozenMap({arm: arm_kinematics(model, arm, chosen[arm]) for arm in names.ARMS})


# --------------------------------------------------------------------------
# Direction bins.


def sphere_directions(k: int) -> np.ndarray:
    """``k`` unit vectors spread evenly on the sphere (a Fibonacci lattice), (k, 3)."""
    i = np.arange(k) + 0.5
    z = 1.0 - 2.0 * i / k
    r = np.sqrt(np.clip(1.0 - z * z, 0.0, None))
    phi = np.pi * (3.0 - np.sqrt(5.0)) * i
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def direction_neighbours(directions: np.ndarray, rings: int) -> np.ndarray:
    """Boolean (k, k): bins closer than ``1.5 · rings`` mean spacings (each bin is its own)."""
    k = len(directions)
    spacing = np.sqrt(4.0 * np.pi / k)  # [rad], the side of one bin's area
    angles = np.arccos(np.clip(directions @ directions.T, -1.0, 1.0))
    return angles <= 1.5 * rings * spacing + 1e-12


def _direction_bins(z: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Index of the nearest bin centre (largest dot product) of unit vectors ``z`` (m, 3)."""
    out = np.empty(len(z), dtype=np.int64)
    d = np.ascontiguousarray(directions.T)  # (3, k)
    # Small blocks: one BLAS call per block stays single-threaded and in cache.
    for start in range(0, len(z), _DIRECTION_CHUNK):
        out[start : start + _DIRECTION_CHUNK] = np.argmax(
            z[start : start + _DIRECTION_CHUNK] @ d, axis=1
        )
    return out


# --------------------------------------------------------------------------
# The map.


@dataclass(frozen=True)
class ArmReach:
    """The reachability map of one arm.

    Attributes:
        origin: Base-frame position of the corner of voxel (0, 0, 0) (3,) [m].
        occupancy: Reachable cells, (nx, ny, nz, k) bool, read-only:
            voxel (ix, iy, iz) spans ``origin + voxel · [i, i + 1)``.
        raw_cells: Cells hit by a sample before dilation.
    """

    origin: np.ndarray
    occupancy: np.ndarray
    raw_cells: int


@dataclass(frozen=True)
class ReachabilityMap:
    """Conservative reachability of each arm's tool pose (see the module docstring).

    Attributes:
        settings: How it was made.
        tools: Arm -> tool.
        directions: Direction bin centres in the base frame, unit (k, 3).
        T_world_base: Pose of the robot base frame in the world (4, 4).
        arms: Arm -> :class:`ArmReach`.
    """

    settings: ReachabilitySettings
    tools: Mapping[str, str]
    directions: np.ndarray
    T_world_base: np.ndarray
    arms: Mapping[str, ArmReach]

    def cells(self, T_world_tool: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Base-frame positions (..., 3) and direction bins (...,) of world poses (..., 4, 4)."""
        T = np.asarray(T_world_tool, dtype=np.float64)
        R_bw = self.T_world_base[:3, :3].T
        p = (T[..., :3, 3] - self.T_world_base[:3, 3]) @ R_bw.T
        z = T[..., :3, 2] @ R_bw.T
        return p, _direction_bins(z.reshape(-1, 3), self.directions).reshape(z.shape[:-1])

    def reachable(self, arm: str, T_world_tool: object) -> np.ndarray:
        """Whether the map holds tool poses of one arm (vectorised).

        Args:
            arm: ``"left"`` or ``"right"``.
            T_world_tool: Tool-site poses in the world, (..., 4, 4).

        Returns:
            Boolean array (...,): False only where no sampled configuration
            came within the dilation of that cell (the pose is out of reach);
            True means "possibly reachable: ask exact IK".

        Raises:
            UnknownNameError: For an arm the map lacks.
            InvalidValueError: For non-finite or mis-shaped poses.
        """
        if arm not in self.arms:
            raise unknown_name("arm", arm, self.arms)
        T = real_array("T_world_tool", T_world_tool, "tool poses (..., 4, 4)")
        if T.shape[-2:] != (4, 4):
            raise InvalidValueError(f"T_world_tool must have shape (..., 4, 4); got {T.shape}")
        reach = self.arms[arm]
        p, d = self.cells(T)
        idx = np.floor((p - reach.origin) / self.settings.voxel).astype(np.int64)
        shape = np.array(reach.occupancy.shape[:3])
        inside = np.all((idx >= 0) & (idx < shape), axis=-1)
        idx = np.where(inside[..., None], idx, 0)
        return inside & reach.occupancy[idx[..., 0], idx[..., 1], idx[..., 2], d]


def _build_arm(
    kin: ArmKinematics, settings: ReachabilitySettings, directions: np.ndarray
) -> ArmReach:
    """Samples, bins and dilates one arm's map (no cache)."""
    rng = np.random.default_rng(settings.seed)
    lo, hi = kin.limits[:, 0], kin.limits[:, 1]
    R_bw = kin.T_world_base[:3, :3].T
    positions, bins = [], []
    for start in range(0, settings.samples, _CHUNK):
        m = min(_CHUNK, settings.samples - start)
        q = lo + (hi - lo) * rng.random((m, 7))
        T = kin.fk(q)
        positions.append(((T[:, :3, 3] - kin.T_world_base[:3, 3]) @ R_bw.T).astype(np.float64))
        bins.append(_direction_bins(T[:, :3, 2] @ R_bw.T, directions))
    p = np.concatenate(positions)
    d = np.concatenate(bins)
    pad = settings.dilation + 1
    origin = (np.floor(p.min(axis=0) / settings.voxel) - pad) * settings.voxel
    idx = np.floor((p - origin) / settings.voxel).astype(np.int64)
    shape = (*(int(v) for v in idx.max(axis=0) + pad + 1), len(directions))
    occupancy = np.zeros(shape, dtype=bool)
    occupancy[idx[:, 0], idx[:, 1], idx[:, 2], d] = True
    raw = int(occupancy.sum())
    if settings.dilation > 0:
        near = direction_neighbours(directions, settings.dilation)
        dilated = np.zeros_like(occupancy)
        for b in range(len(directions)):
            dilated[..., b] = occupancy[..., near[b]].any(axis=-1)
        size = 2 * settings.dilation + 1
        occupancy = ndimage.binary_dilation(dilated, structure=np.ones((size, size, size, 1)))
    occupancy.setflags(write=False)
    return ArmReach(origin=origin, occupancy=occupancy, raw_cells=raw)


def _cache_path(kin: ArmKinematics, settings: ReachabilitySettings) -> Path:
    key = hashlib.sha256(f"v{MAP_VERSION}/{kin.digest()}/{settings!r}".encode()).hexdigest()[:24]
    return cache_dir() / "reachability" / f"{kin.arm}-{kin.tool}-{key}.npz"


def _load(path: Path, shape_k: int) -> ArmReach | None:
    try:
        with np.load(path) as f:
            shape = tuple(int(v) for v in f["shape"])
            occupancy = np.unpackbits(f["bits"], count=int(np.prod(shape))).astype(bool)
            occupancy = occupancy.reshape(shape)
            reach = ArmReach(np.array(f["origin"]), occupancy, int(f["raw_cells"]))
    except (OSError, KeyError, ValueError):
        return None  # a missing or unreadable file is rebuilt
    if shape[-1] != shape_k:
        return None
    reach.occupancy.setflags(write=False)
    return reach


def _save(path: Path, reach: ArmReach) -> None:
    """Writes atomically: a temporary file in the same folder, renamed into place."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.stem, suffix=".tmp")
    try:
        os.fchmod(fd, 0o644)  # mkstemp makes the file private; the cache is not secret
        with os.fdopen(fd, "wb") as f:
            np.savez_compressed(
                f,
                origin=reach.origin,
                shape=np.array(reach.occupancy.shape),
                bits=np.packbits(reach.occupancy.ravel()),
                raw_cells=np.array(reach.raw_cells),
            )
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def build_reachability_map(
    tools: Mapping[str, str] | None = None,
    settings: ReachabilitySettings = DEFAULT_SETTINGS,
    arms: tuple[str, ...] = names.ARMS,
    cache: bool = True,
) -> ReachabilityMap:
    """Builds (or loads from the cache) the reachability map of Baxter's arms.

    Args:
        tools: Tool per arm (``"gripper"``/``"suction"``), as in the scene.
        settings: Sampling and binning (:data:`DEFAULT_SETTINGS`).
        arms: The arms to map.
        cache: Read and write ``cache_dir()/reachability/`` (each call reads the
            file, ~0.1 s per arm; a run keeps its maps in its
            :class:`doffsim.context.RunContext`).

    Raises:
        InvalidValueError: For bad settings.
        UnknownNameError: For an unknown arm or tool.
    """
    settings = settings.checked()
    chosen = check_tools(tools)
    for arm in arms:
        if arm not in names.ARMS:
            raise unknown_name("arm", arm, names.ARMS)
    kinematics = robot_kinematics(chosen)
    directions = sphere_directions(settings.directions)
    out = {}
    for arm in dict.fromkeys(arms):
        kin = kinematics[arm]
        path = _cache_path(kin, settings)
        reach = _load(path, settings.directions) if cache else None
        if reach is None:
            reach = _build_arm(kin, settings, directions)
            if cache:
                _save(path, reach)
        out[arm] = reach
    directions.setflags(write=False)
    return ReachabilityMap(
        settings=settings,
        tools=FrozenMap({arm: chosen[arm] for arm in out}),
        directions=directions,
        T_world_base=kinematics[names.ARMS[0]].T_world_base.copy(),
        arms=FrozenMap(out),
    )
