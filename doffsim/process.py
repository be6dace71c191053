"""Demonstration processing: what each manipulation phase tells the planners (thesis ch. 5, §6.0.2).

For one :class:`~doffsim.segment.Segment` of a demonstration this computes:

* the **target body part** ``b`` (eq. 5.6, as corrected in DESIGN.md): of all
  the human's bodies except the grasping arms (hand, forearm *and* upper arm)
  of the human graspers of the segment (a robot grasper excludes nothing;
  DESIGN.md excludes the hand and forearm, but a two-handed grasp at the neck
  carries the upper arms along with the part too, so they would win for the
  same reason the hand would), the one whose origin has
  the smallest cumulative distance to the PPE part's origin over the
  *attached* frames of the segment, i.e. frames ``0 … changepoint``
  (inclusive). Ties go to the body listed first in
  :data:`doffsim.human.names.BODIES`. Body poses come from forward kinematics
  of the demonstrated human joint values.
* the PPE motion relative to ``b`` (eq. 5.7), ``T^b_ppe,i = (T^0_b,i)⁻¹ T^0_ppe,i``,
  and the **goal state**, its last value;
* the **neutral configuration** ``q_h0``: the human's joint values at the
  segment's first frame;
* the **purified motions** (eqs. 5.8, 5.9): transfer
  ``T_transfer,i = T^0_b,0 T^b_ppe,i`` (the PPE's world pose if the body stayed
  at its first pose) and support ``T_support,i = T^0_ppe,0 (T^b_ppe,i)⁻¹`` (the
  body's world pose if the PPE stayed at its first pose);
* the **removal/placement changepoint** (eq. 6.1): the first frame at which
  the simulated PPE state is no longer "worn" (see :func:`find_state_changepoint`),
  or for a recorded demonstration without state channels the first frame at
  which the part has moved :data:`GEOMETRIC_MARGIN` further from ``b`` than
  at the segment's start (see :func:`find_geometric_changepoint`; ``b`` is
  then first chosen over the whole segment, the changepoint found from it,
  and ``b`` chosen again over the frames up to the changepoint). Without a
  change it is the last index. The removal phase is frames
  ``0 … changepoint``, the placement phase ``changepoint … n_seg − 1``;
  they share the changepoint frame;
* the **critical points** of each phase (eqs. 6.2–6.9, DESIGN.md's sign fix):
  the phase's endpoints plus the interior frames at which the PPE part's
  world path ``t_ppe,i`` (as in the thesis) turns by more than ``eps_a`` or
  its velocity changes by more than ``eps_v``, one frame per run of
  consecutive such frames (see :func:`find_critical_points`).

All indices in a :class:`ProcessedSegment` are *within the segment*: index 0
is the segment's ``start_index`` frame of the demonstration. Transforms are
4×4 homogeneous matrices, positions in metres.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import NamedTuple

import mujoco
import numpy as np

from doffsim.demo.types import Demonstration
from doffsim.errors import InvalidValueError, unknown_name
from doffsim.handle import SceneHandle
from doffsim.human.names import BODIES
from doffsim.metrics.deviation import turning_angles
from doffsim.ppe import available_items, person_ties
from doffsim.ppe.state import COLLAPSED_WITHIN
from doffsim.segment import MIN_DURATION, Segment, segment_demonstration
from doffsim.validation import frozen, real_array, real_scalar

#: Default direction-change threshold ε_a [rad]: 30°. A hand pulling a strap
#: back and then lifting it over the head turns by 60–90° at the corner;
#: frame-to-frame jitter of a smooth scripted or tracked path stays well
#: under 30° once steps shorter than :data:`MIN_STEP` are ignored.
EPS_A = math.radians(30.0)
#: Default speed-change threshold ε_v [m/s]: 0.05 m/s, a tenth of a typical
#: doffing hand speed (~0.5 m/s), so starts, stops and sudden accelerations
#: fire but the smooth speed profile of a reaching motion sampled at 30 Hz or
#: faster does not.
EPS_V = 0.05
#: Default shortest step that has a direction [m]: 1 mm. Where both steps
#: around a frame are at most this long the PPE is at rest and the frame is
#: never critical; a turning angle needs both steps longer than this.
MIN_STEP = 1e-3
#: Geometric changepoint margin [m]: without PPE state channels, the part
#: counts as removed once its origin is this much further from the target
#: body's origin than at the segment's start (5 cm: well beyond the slack of a
#: worn item, well within the first second of pulling it off).
GEOMETRIC_MARGIN = 0.05
#: Shortest loss of contact with the person that counts as the item being off
#: [s]: a worn item sliding over the skin loses contact for a frame or two
#: (one or two 20 ms frames in the scripted goggles demonstration); 0.1 s is
#: 5 frames at 50 Hz, 3 at 30 Hz.
OFF_BODY_MIN_DURATION = 0.1
#: A strap has collapsed once it is shorter than this fraction of its length
#: at the segment's start (a drop of more than 50 %).
STRAP_DROP_FRACTION = 0.5
#: ... or once it is within this of its shortest length in the demonstration
#: [m] (the same 5 mm that :class:`doffsim.ppe.state.PpeStateReader` uses).
STRAP_COLLAPSED_WITHIN = COLLAPSED_WITHIN

ON_BODY = "on_body"
STRAP_EXTENSION = "strap_extension"
TIE_RELEASED_PREFIX = "tie_released:"


class BodyPoses(NamedTuple):
    """World poses of the human's bodies per frame.

    Attributes:
        names: Body names (unprefixed, :data:`doffsim.human.names.BODIES` order), (m,).
        poses: ``T^0_body`` per frame and body, (n, m, 4, 4) [m].
    """

    names: tuple[str, ...]
    poses: np.ndarray


class Purified(NamedTuple):
    """The PPE motion relative to the body and its purified versions (eqs. 5.7–5.9).

    Attributes:
        T_body_part: ``T^b_ppe,i = (T^0_b,i)⁻¹ T^0_ppe,i``, (n, 4, 4).
        T_transfer: ``T^0_b,0 T^b_ppe,i``: the PPE in the world with the body
            held at its first pose, (n, 4, 4).
        T_support: ``T^0_ppe,0 (T^b_ppe,i)⁻¹``: the body in the world with the
            PPE held at its first pose, (n, 4, 4).
    """

    T_body_part: np.ndarray
    T_transfer: np.ndarray
    T_support: np.ndarray


class CriticalPoints(NamedTuple):
    """Critical-point indices of the two phases of a segment (within the segment).

    Attributes:
        removal: Sorted indices in ``0 … changepoint``, both ends included, (r,).
        placement: Sorted indices in ``changepoint … n_seg − 1``, both ends
            included, (p,).
    """

    removal: np.ndarray
    placement: np.ndarray

    def all(self) -> np.ndarray:
        """The union of both phases' critical points, sorted, without repeats."""
        return np.union1d(self.removal, self.placement)


@dataclass(frozen=True)
class ProcessedSegment:
    """Everything the transfer and support pipelines need from one manipulation phase.

    Arrays are read-only copies. Indices are within the segment
    (0 = ``segment.start_index``); ``n_seg = segment.n_frames``.

    Attributes:
        segment: The manipulation phase.
        times: Frame times of the segment [s], (n_seg,).
        body: The target body part ``b`` (unprefixed, e.g. ``"head"``).
        body_distances: Cumulative distance [m] (sum over the attached frames
            of the part-origin to body-origin distance) of every candidate body.
        T_world_body: ``T^0_b,i``, (n_seg, 4, 4).
        T_world_part: ``T^0_ppe,i``, (n_seg, 4, 4).
        T_body_part: ``T^b_ppe,i`` (eq. 5.7), (n_seg, 4, 4).
        goal_T_body_part: The goal state ``T^b_ppe,n``, the last of
            ``T_body_part``, (4, 4).
        joint_names: The human's joints (the scene's order,
            :data:`doffsim.human.names.JOINTS`), (hd,).
        q_neutral: ``q_h0``: the human's joint values at the segment's first
            frame, in ``joint_names`` order; joints the demonstration lacks
            are 0 [rad; m for root slides], (hd,).
        T_transfer: Transfer motion (eq. 5.8), (n_seg, 4, 4).
        T_support: Support motion (eq. 5.9), (n_seg, 4, 4).
        changepoint: Index of the removal/placement changepoint (eq. 6.1);
            ``n_seg − 1`` when the PPE state does not change.
        changepoint_source: How it was found: ``"state"`` (PPE state
            channels), ``"geometric"`` (distance fallback) or ``"none"`` (no
            change found; the last index).
        removal: Indices of the removal phase, ``range(0, changepoint + 1)``.
        placement: Indices of the placement phase,
            ``range(changepoint, n_seg)``; it shares the changepoint frame with
            the removal phase so that both are continuous trajectories.
        critical_points: Critical points of each phase (eqs. 6.2–6.9).
    """

    segment: Segment
    times: np.ndarray
    body: str
    body_distances: Mapping[str, float]
    T_world_body: np.ndarray
    T_world_part: np.ndarray
    T_body_part: np.ndarray
    goal_T_body_part: np.ndarray  # noqa: N815 (maths name, as T_world_body)
    joint_names: tuple[str, ...]
    q_neutral: np.ndarray
    T_transfer: np.ndarray
    T_support: np.ndarray
    changepoint: int
    changepoint_source: str
    removal: range
    placement: range
    critical_points: CriticalPoints


# SE(3) algebra, vectorised over leading axes.


def invert_transforms(T: np.ndarray) -> np.ndarray:
    """Inverts homogeneous transforms ``[R t; 0 1]`` as ``[Rᵀ −Rᵀt; 0 1]``.

    Args:
        T: Rigid transforms, (..., 4, 4).

    Returns:
        Their inverses, (..., 4, 4).
    """
    T = np.asarray(T, dtype=np.float64)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    out = np.zeros_like(T)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def _check_transforms(name: str, value: object, n: int | None = None) -> np.ndarray:
    expected = "an array of homogeneous transforms of shape (n, 4, 4)"
    T = real_array(name, value, expected)
    if T.ndim != 3 or T.shape[1:] != (4, 4) or T.shape[0] == 0:
        raise InvalidValueError(f"{name} must be {expected} with n >= 1; got shape {T.shape}")
    if n is not None and T.shape[0] != n:
        raise InvalidValueError(f"{name} must hold {n} transforms; got {T.shape[0]}")
    return T


def purify_motion(T_world_body: object, T_world_part: object) -> Purified:
    """Computes the relative PPE motion and the transfer and support motions (eqs. 5.7–5.9).

    Args:
        T_world_body: ``T^0_b,i``, the target body's world poses, (n, 4, 4).
        T_world_part: ``T^0_ppe,i``, the PPE part's world poses, (n, 4, 4).

    Returns:
        The :class:`Purified` motions. By construction
        ``(T^0_b,0)⁻¹ T_transfer,i = T^b_ppe,i`` and
        ``T_support,i T^b_ppe,i = T^0_ppe,0``.

    Raises:
        InvalidValueError: If either array is not (n, 4, 4) of finite values or
            their lengths differ.
    """
    body = _check_transforms("T_world_body", T_world_body)
    part = _check_transforms("T_world_part", T_world_part, body.shape[0])
    T_body_part = invert_transforms(body) @ part
    return Purified(
        T_body_part=T_body_part,
        T_transfer=body[0] @ T_body_part,
        T_support=part[0] @ invert_transforms(T_body_part),
    )


# Forward kinematics of the demonstrated human motion.


def compute_body_poses(
    model: mujoco.MjModel,
    handle: SceneHandle,
    joint_names: Sequence[str],
    human_qpos: object,
) -> BodyPoses:
    """Computes the world poses of the human's bodies per frame by forward kinematics.

    The scene is put in its home configuration, every human joint is set to 0
    and the demonstrated joints are written through the scene's joint-name →
    qpos-address mapping; joints missing from ``joint_names`` stay 0.

    Args:
        model: The scene's model (from :func:`doffsim.scene.build_scene`).
        handle: Its handle.
        joint_names: The demonstration's joints, (hd,).
        human_qpos: Their values per frame, (n, hd) [rad; m for root slides].

    Returns:
        The :class:`BodyPoses` of the bodies in ``handle.human.bodies``.

    Raises:
        InvalidValueError: If ``human_qpos`` is not (n, len(joint_names)) finite values.
        UnknownNameError: If a joint is not one of the scene's human joints.
    """
    names = tuple(joint_names)
    q = real_array("human_qpos", human_qpos, "an array (n, hd) of joint values")
    if q.ndim != 2 or q.shape[1] != len(names):
        raise InvalidValueError(
            f"human_qpos must have shape (n, {len(names)}) (one column per joint name); "
            f"got {q.shape}"
        )
    address = dict(zip(handle.human.joint_names, handle.human.qpos, strict=True))
    for name in names:
        if name not in address:
            raise unknown_name("human joint", name, handle.human.joint_names)
    columns = np.array([address[name] for name in names], dtype=np.int64)
    body_names = tuple(handle.human.bodies)
    body_ids = np.array([handle.human.bodies[b] for b in body_names], dtype=np.int64)
    data = mujoco.MjData(model)
    data.qpos[:] = handle.home_qpos
    data.qpos[np.asarray(handle.human.qpos)] = 0.0
    poses = np.tile(np.eye(4), (q.shape[0], len(body_names), 1, 1))
    for i, row in enumerate(q):
        data.qpos[columns] = row
        mujoco.mj_kinematics(model, data)
        poses[i, :, :3, :3] = data.xmat[body_ids].reshape(-1, 3, 3)
        poses[i, :, :3, 3] = data.xpos[body_ids]
    return BodyPoses(body_names, poses)


def _full_configuration(
    handle: SceneHandle, joint_names: Sequence[str], q: np.ndarray
) -> np.ndarray:
    """One demonstrated configuration in the scene's joint order (missing joints 0)."""
    index = {name: k for k, name in enumerate(joint_names)}
    return np.array(
        [float(q[index[name]]) if name in index else 0.0 for name in handle.human.joint_names]
    )


# Target body part (eq. 5.6, corrected).


def excluded_bodies(graspers: Sequence[str]) -> frozenset[str]:
    """Bodies that cannot be the target: the arms (hand, forearm, upper arm) of human graspers.

    Args:
        graspers: Grasper names (``"human/left"``, ``"robot/right"``, ...); a
            robot grasper excludes nothing.
    """
    out = set()
    for grasper in graspers:
        who, _, side = grasper.partition("/")
        if who == "human":
            out.update((f"{side}_hand", f"{side}_forearm", f"{side}_upper_arm"))
    return frozenset(out)


def choose_target_body(
    part_positions: object,
    body_names: Sequence[str],
    body_positions: object,
    graspers: Sequence[str] = (),
) -> tuple[str, dict[str, float]]:
    """Chooses the target body part b (eq. 5.6, corrected in DESIGN.md).

    ``b = argmin_j Σ_i ‖t_ppe,i − t_body,i,j‖`` over the candidate bodies ``j``:
    every body except the arms of the human graspers. Ties go
    to the candidate listed first in ``body_names``.

    Args:
        part_positions: The PPE part's origin per frame, (n, 3) [m]; pass only
            the frames to sum over (the attached ones).
        body_names: The bodies, (m,).
        body_positions: Their origins per frame, (n, m, 3) [m].
        graspers: The segment's graspers.

    Returns:
        ``(b, distances)``: the chosen body and each candidate's cumulative
        distance [m].

    Raises:
        InvalidValueError: If the shapes disagree or no candidate is left.
    """
    part = real_array("part_positions", part_positions, "an array (n, 3) of positions [m]")
    bodies = real_array("body_positions", body_positions, "an array (n, m, 3) of positions [m]")
    names = tuple(body_names)
    if part.ndim != 2 or part.shape[1] != 3 or bodies.shape != (part.shape[0], len(names), 3):
        raise InvalidValueError(
            f"part_positions (n, 3) and body_positions (n, {len(names)}, 3) must agree; got "
            f"{part.shape} and {bodies.shape}"
        )
    excluded = excluded_bodies(graspers)
    candidates = [k for k, name in enumerate(names) if name not in excluded]
    if not candidates:
        raise InvalidValueError(
            f"no candidate target body: all of {names} are arms of {graspers}"
        )
    total = np.linalg.norm(bodies[:, candidates] - part[:, None, :], axis=-1).sum(axis=0)
    distances = {names[k]: float(d) for k, d in zip(candidates, total, strict=True)}
    return names[candidates[int(np.argmin(total))]], distances


# Removal/placement changepoint (eq. 6.1).


def _first_true(flags: np.ndarray) -> int | None:
    hits = np.flatnonzero(flags)
    return int(hits[0]) if hits.size else None


def _channel(ppe_state: Mapping[str, object], name: str, n: int) -> np.ndarray:
    values = np.asarray(ppe_state[name])
    if values.ndim != 1 or values.shape[0] != n:
        raise InvalidValueError(
            f"ppe_state[{name!r}] must have shape ({n},) (one value per frame); got {values.shape}"
        )
    if values.dtype.kind not in "biuf":
        raise InvalidValueError(
            f"ppe_state[{name!r}] must hold booleans or numbers; got dtype {values.dtype}"
        )
    return values


def has_state_channels(ppe_state: Mapping[str, object]) -> bool:
    """Whether ``ppe_state`` has a channel :func:`find_state_changepoint` reads."""
    return any(
        name in (ON_BODY, STRAP_EXTENSION) or name.startswith(TIE_RELEASED_PREFIX)
        for name in ppe_state
    )


def _first_lasting(off: np.ndarray, times: np.ndarray, min_duration: float) -> int | None:
    """First frame of a run of True lasting ``min_duration`` [s] (to 1 ns) or reaching the end."""
    edges = np.flatnonzero(np.diff(np.concatenate(([0], off.astype(np.int8), [0]))))
    for start, stop in zip(edges[::2], edges[1::2], strict=True):  # runs [start, stop)
        if stop == off.size or times[stop] - times[start] >= min_duration - 1e-9:
            return int(start)
    return None


def find_state_changepoint(
    ppe_state: Mapping[str, object],
    times: object,
    frames: slice,
    min_off_duration: float = OFF_BODY_MIN_DURATION,
    person_ties: Collection[str] | None = None,
) -> int | None:
    """Finds the first frame of a segment at which the simulated PPE is no longer worn (eq. 6.1).

    The candidates, one per channel (the changepoint is the lowest, as in the
    thesis: "take the point with the lowest value"):

    * ``"on_body"``: the first frame of the first stretch of frames where it
      is False that lasts at least ``min_off_duration`` (from its first False
      frame to the next True one) or runs to the segment's end; shorter
      losses of contact are contact flicker of a worn item sliding over the
      skin, not "no contact with the body left". 0 if the item is already
      off the person when the segment starts;
    * ``"strap_extension"``: the first frame where the strap has collapsed:
      shorter than :data:`STRAP_DROP_FRACTION` of its (positive) length at
      the segment's start, or within :data:`STRAP_COLLAPSED_WITHIN` of its
      shortest length over the whole demonstration. The second test applies
      only when the strap starts the segment more than that above its
      shortest length (otherwise there is nothing to collapse, e.g. a
      demonstration that ends before the strap snaps back);
    * ``"tie_released:<name>"``: the first frame where a tie that was still
      holding at the segment's start is released (a tie released in an
      earlier segment is not a change of this one). Only the ties that
      fasten the item to the person count when ``person_ties`` names them:
      a coverall's sleeve seams tearing as the shell is lifted over the
      head do not take it off.

    Args:
        ppe_state: The demonstration's channels, each (n,) over the whole
            demonstration; other channels are ignored.
        times: The demonstration's frame times, (n,) [s].
        frames: The segment's frames (``segment.frames``).
        min_off_duration: Shortest loss of contact that counts [s], >= 0.
        person_ties: Names of the ties that fasten the item to the person
            (:func:`doffsim.ppe.person_ties`); None: every tie channel counts.

    Returns:
        The changepoint index within the segment, or None if no channel
        changes (or none of the channels above is present).

    Raises:
        InvalidValueError: If a channel read does not have one real or boolean
            value per frame, or for bad ``times`` or ``min_off_duration``.
    """
    t = real_array("times", times, "an array (n,) of frame times [s]")
    if t.ndim != 1:
        raise InvalidValueError(f"times must have shape (n,); got {t.shape}")
    shortest = real_scalar(
        "min_off_duration", min_off_duration, "a finite real number >= 0 [s]", minimum=0.0
    )
    if isinstance(person_ties, str):
        raise InvalidValueError(
            f"person_ties must be a collection of tie names, not the string {person_ties!r}"
        )
    n = t.shape[0]
    seg_times = t[frames]
    candidates: list[int] = []
    for name in ppe_state:
        if not (name in (ON_BODY, STRAP_EXTENSION) or name.startswith(TIE_RELEASED_PREFIX)):
            continue
        if (name.startswith(TIE_RELEASED_PREFIX) and person_ties is not None
                and name[len(TIE_RELEASED_PREFIX):] not in person_ties):
            continue
        values = _channel(ppe_state, name, n)
        seg = values[frames]
        if seg.size == 0:
            continue
        hit = None
        if name == ON_BODY:
            hit = _first_lasting(~seg.astype(bool), seg_times, shortest)
        elif name == STRAP_EXTENSION:
            ext = real_array(f"ppe_state[{name!r}]", seg, "strap lengths [m]")
            lowest = float(np.min(real_array(f"ppe_state[{name!r}]", values, "strap lengths")))
            collapsed = np.zeros(ext.shape, dtype=bool)
            if ext[0] > 0.0:
                collapsed |= ext < STRAP_DROP_FRACTION * ext[0]
            if ext[0] > lowest + STRAP_COLLAPSED_WITHIN:
                collapsed |= ext <= lowest + STRAP_COLLAPSED_WITHIN
            hit = _first_true(collapsed)
        else:
            released = seg.astype(bool)
            if not released[0]:
                hit = _first_true(released)
        if hit is not None:
            candidates.append(hit)
    return min(candidates) if candidates else None


def find_geometric_changepoint(distances: object, margin: float = GEOMETRIC_MARGIN) -> int | None:
    """Finds the first frame where the part has moved ``margin`` away from the body.

    The fallback of eq. 6.1 for recorded demonstrations, which carry no PPE
    state: the item counts as removed at the first frame whose part-to-body
    distance exceeds the distance at the segment's first frame by more than
    ``margin``.

    Args:
        distances: Distance between the part's and the target body's origins
            per frame of the segment, (n,) [m].
        margin: How much further than at the start counts as removed [m], > 0.

    Returns:
        The index within the segment, or None if the part never moves that far.

    Raises:
        InvalidValueError: For a bad array or margin.
    """
    d = real_array("distances", distances, "an array (n,) of distances [m]")
    if d.ndim != 1 or d.size == 0:
        raise InvalidValueError(f"distances must have shape (n,) with n >= 1; got {d.shape}")
    m = real_scalar("margin", margin, "a finite real number > 0 [m]", minimum=0.0, strict=True)
    return _first_true(d > d[0] + m)


# Critical points (eqs. 6.2–6.9).


def find_critical_points(
    points: object,
    times: object,
    eps_a: float = EPS_A,
    eps_v: float = EPS_V,
    min_step: float = MIN_STEP,
    merge_runs: bool = True,
) -> np.ndarray:
    """Finds the critical points of a path (thesis eqs. 6.2–6.9, with DESIGN.md's fix).

    With ``x_prev = p_i − p_{i−1}``, ``x_next = p_{i+1} − p_i``,
    ``v_prev = x_prev / Δt_{i−1}`` and ``v_next = x_next / Δt_i``, interior point
    ``i`` is critical when

    * its turning angle ``ψ_i`` (eqs. 6.2–6.5, from
      :func:`doffsim.metrics.deviation.turning_angles`) exceeds ``eps_a``;
      the angle is taken only where both steps are longer than ``min_step``
      (a point at rest has no direction), or
    * its velocity change ``‖v_next − v_prev‖`` exceeds ``eps_v`` (eq. 6.8
      with ">": the text's "<" is a typo); taken only where at least one of
      the two steps is longer than ``min_step``, so that noise at rest does
      not fire while a stop or a start does.

    The endpoints ``0`` and ``n − 1`` are always critical. Only the
    translational velocity is used (the thesis' equations do not define the
    angular test its text mentions).

    With ``merge_runs`` (the default), consecutive interior frames that all
    fire are one event and only the frame with the largest excess,
    ``max(ψ_i / eps_a, ‖Δv_i‖ / eps_v)`` over the tests it passes, is kept
    (the first on ties). The per-frame speed change of a brisk motion
    exceeds ``eps_v`` on many successive frames (``‖Δv‖ ≈ a·Δt``); without the
    merge every one of them would become a pose constraint.

    Args:
        points: Path positions, (n, d) with n >= 1 [m].
        times: Their times, strictly increasing, (n,) [s].
        eps_a: Direction-change threshold [rad], >= 0.
        eps_v: Speed-change threshold [m/s], >= 0.
        min_step: Steps at most this long count as rest [m], >= 0.
        merge_runs: Keep one frame per run of consecutive critical frames.

    Returns:
        The sorted critical indices, (c,) int.

    Raises:
        InvalidValueError: For bad shapes, non-increasing times or thresholds.
    """
    p = real_array("points", points, "an array (n, d) of positions [m]")
    t = real_array("times", times, "an array (n,) of times [s]")
    if p.ndim != 2 or p.shape[0] == 0 or t.shape != (p.shape[0],):
        raise InvalidValueError(
            f"points (n, d) with n >= 1 and times (n,) must agree; got {p.shape} and {t.shape}"
        )
    a = real_scalar("eps_a", eps_a, "a finite real number >= 0 [rad]", minimum=0.0)
    v = real_scalar("eps_v", eps_v, "a finite real number >= 0 [m/s]", minimum=0.0)
    step_min = real_scalar("min_step", min_step, "a finite real number >= 0 [m]", minimum=0.0)
    dt = np.diff(t)
    if (dt <= 0).any():
        k = int(np.flatnonzero(dt <= 0)[0])
        raise InvalidValueError(
            f"times must be strictly increasing; times[{k + 1}] = {t[k + 1]} <= times[{k}] = {t[k]}"
        )
    n = p.shape[0]
    if n < 3:
        return np.arange(n)
    steps = np.diff(p, axis=0)
    moved = np.linalg.norm(steps, axis=1) > step_min
    velocity = steps / dt[:, None]
    psi = turning_angles(p, step_min)
    dv = np.linalg.norm(velocity[1:] - velocity[:-1], axis=1)
    turned = psi > a
    sped = (dv > v) & (moved[:-1] | moved[1:])
    fired = turned | sped
    if merge_runs:
        tiny = np.finfo(np.float64).tiny
        excess = np.maximum(
            np.where(turned, psi / max(a, tiny), 0.0), np.where(sped, dv / max(v, tiny), 0.0)
        )
        edges = np.flatnonzero(np.diff(np.concatenate(([0], fired.astype(np.int8), [0]))))
        interior = np.array(
            [
                lo + int(np.argmax(excess[lo:hi]))
                for lo, hi in zip(edges[::2], edges[1::2], strict=True)
            ],
            dtype=np.int64,
        )
    else:
        interior = np.flatnonzero(fired)
    return np.concatenate(([0], interior + 1, [n - 1])).astype(np.int64)


# The whole segment.


def _check_scene(model: mujoco.MjModel | None, handle: SceneHandle | None) -> None:
    if (model is None) != (handle is None):
        raise InvalidValueError(
            "give both model and handle (from doffsim.scene.build_scene) or neither"
        )


def _build_scene(demo: Demonstration) -> tuple[mujoco.MjModel, SceneHandle]:
    from doffsim.scene import build_scene

    return build_scene(demo.subject.anthropometry, demo.stance)


def _person_ties(demo: Demonstration) -> frozenset[str] | None:
    """The ties of the demonstrated item that fasten it to the person; None if not a built item."""
    if demo.task not in available_items():
        return None
    return person_ties(demo.task, demo.subject.anthropometry)


def _part_index(demo: Demonstration, part: str) -> int:
    try:
        return tuple(demo.part_names).index(part)
    except ValueError:
        raise unknown_name("PPE part", part, demo.part_names) from None


def _order_bodies(names: tuple[str, ...]) -> list[int]:
    """Indices of ``names`` in :data:`BODIES` order (unknown names last), for tie-breaking."""
    rank = {name: k for k, name in enumerate(BODIES)}
    return sorted(range(len(names)), key=lambda k: (rank.get(names[k], len(BODIES)), k))


def _process(
    demo: Demonstration,
    segment: Segment,
    handle: SceneHandle,
    body_poses: BodyPoses,
    eps_a: float,
    eps_v: float,
    min_step: float,
    margin: float,
    merge_runs: bool,
) -> ProcessedSegment:
    """Processes one segment given the body poses of its frames (n_seg, m, 4, 4)."""
    frames = segment.frames
    n_seg = segment.n_frames
    T_world_part = _check_transforms(
        f"demo.part_poses[:, {segment.part!r}]",
        np.asarray(demo.part_poses)[frames, _part_index(demo, segment.part)],
        n_seg,
    )
    order = _order_bodies(body_poses.names)
    names = tuple(body_poses.names[k] for k in order)
    poses = body_poses.poses[:, order]
    if poses.shape[0] != n_seg:
        raise InvalidValueError(
            f"body poses cover {poses.shape[0]} frames; the segment has {n_seg}"
        )
    part_t = T_world_part[:, :3, 3]
    body_t = poses[:, :, :3, 3]

    ppe_state = dict(demo.ppe_state)
    source = "none"
    if has_state_channels(ppe_state):
        changepoint = find_state_changepoint(
            ppe_state, demo.times, frames, person_ties=_person_ties(demo)
        )
        if changepoint is not None:
            source = "state"
        attached = n_seg if changepoint is None else changepoint + 1
        body, distances = choose_target_body(
            part_t[:attached], names, body_t[:attached], segment.graspers
        )
    else:
        # The attached frames depend on the body and the body on them: choose
        # over the whole segment, find the changepoint from that body, then
        # choose again over the frames up to it.
        body, _ = choose_target_body(part_t, names, body_t, segment.graspers)
        gap = np.linalg.norm(part_t - body_t[:, names.index(body)], axis=1)
        changepoint = find_geometric_changepoint(gap, margin)
        attached = n_seg if changepoint is None else changepoint + 1
        body, distances = choose_target_body(
            part_t[:attached], names, body_t[:attached], segment.graspers
        )
        if changepoint is not None:
            source = "geometric"
    if changepoint is None:
        changepoint = n_seg - 1

    T_world_body = poses[:, names.index(body)]
    purified = purify_motion(T_world_body, T_world_part)
    times = np.asarray(demo.times, dtype=np.float64)[frames]
    removal = range(0, changepoint + 1)
    placement = range(changepoint, n_seg)
    removal_cps = find_critical_points(
        part_t[removal], times[removal], eps_a, eps_v, min_step, merge_runs
    )
    placement_cps = find_critical_points(
        part_t[placement], times[placement], eps_a, eps_v, min_step, merge_runs
    )
    critical = CriticalPoints(removal_cps, changepoint + placement_cps)
    q0 = np.asarray(demo.human_qpos, dtype=np.float64)[segment.start_index]
    return ProcessedSegment(
        segment=segment,
        times=frozen(times),
        body=body,
        body_distances=MappingProxyType(distances),
        T_world_body=frozen(T_world_body),
        T_world_part=frozen(T_world_part),
        T_body_part=frozen(purified.T_body_part),
        goal_T_body_part=frozen(purified.T_body_part[-1]),
        joint_names=tuple(handle.human.joint_names),
        q_neutral=frozen(_full_configuration(handle, demo.joint_names, q0)),
        T_transfer=frozen(purified.T_transfer),
        T_support=frozen(purified.T_support),
        changepoint=int(changepoint),
        changepoint_source=source,
        removal=removal,
        placement=placement,
        critical_points=CriticalPoints(frozen(critical.removal), frozen(critical.placement)),
    )


def _check_segment(demo: Demonstration, segment: Segment) -> None:
    if not 0 <= segment.start_index <= segment.end_index < demo.n_frames:
        raise InvalidValueError(
            f"segment frames {segment.start_index}..{segment.end_index} must lie within the "
            f"demonstration's {demo.n_frames} frames"
        )


def _demo_qpos(demo: Demonstration) -> np.ndarray:
    q = np.asarray(demo.human_qpos)
    if q.ndim != 2 or q.shape[0] != demo.n_frames:
        raise InvalidValueError(
            f"demo.human_qpos must have shape ({demo.n_frames}, hd); got {q.shape}"
        )
    return q


def _check_thresholds(eps_a: float, eps_v: float, min_step: float, margin: float) -> None:
    real_scalar("eps_a", eps_a, "a finite real number >= 0 [rad]", minimum=0.0)
    real_scalar("eps_v", eps_v, "a finite real number >= 0 [m/s]", minimum=0.0)
    real_scalar("min_step", min_step, "a finite real number >= 0 [m]", minimum=0.0)
    real_scalar("margin", margin, "a finite real number > 0 [m]", minimum=0.0, strict=True)


def process_segment(
    demo: Demonstration,
    segment: Segment,
    model: mujoco.MjModel | None = None,
    handle: SceneHandle | None = None,
    eps_a: float = EPS_A,
    eps_v: float = EPS_V,
    *,
    min_step: float = MIN_STEP,
    margin: float = GEOMETRIC_MARGIN,
    merge_runs: bool = True,
) -> ProcessedSegment:
    """Processes one manipulation phase of a demonstration (see the module docstring).

    Args:
        demo: The demonstration.
        segment: One of its phases (from :func:`doffsim.segment.segment_demonstration`).
        model: A scene of the demonstration's subject (no PPE needed); built
            with ``build_scene(demo.subject.anthropometry, demo.stance)`` when
            omitted, together with ``handle``.
        handle: The scene's handle.
        eps_a: Direction-change threshold of the critical points [rad].
        eps_v: Speed-change threshold of the critical points [m/s].
        min_step: Steps at most this long count as rest [m].
        margin: Geometric changepoint margin [m] (recorded demonstrations only).
        merge_runs: Keep one critical point per run of consecutive critical
            frames (see :func:`find_critical_points`); False gives the thesis'
            per-frame test.

    Returns:
        The :class:`ProcessedSegment`.

    Raises:
        InvalidValueError: For bad thresholds, a segment outside the
            demonstration, malformed poses or state channels, or only one of
            ``model`` and ``handle``.
        UnknownNameError: For a part or joint the demonstration or scene lacks.
    """
    _check_scene(model, handle)
    _check_thresholds(eps_a, eps_v, min_step, margin)
    if model is None:
        model, handle = _build_scene(demo)
    _check_segment(demo, segment)
    q = _demo_qpos(demo)
    poses = compute_body_poses(model, handle, demo.joint_names, q[segment.frames])
    return _process(demo, segment, handle, poses, eps_a, eps_v, min_step, margin, merge_runs)


def process_demonstration(
    demo: Demonstration,
    segments: Sequence[Segment] | None = None,
    model: mujoco.MjModel | None = None,
    handle: SceneHandle | None = None,
    eps_a: float = EPS_A,
    eps_v: float = EPS_V,
    *,
    min_duration: float = MIN_DURATION,
    min_step: float = MIN_STEP,
    margin: float = GEOMETRIC_MARGIN,
    merge_runs: bool = True,
) -> tuple[ProcessedSegment, ...]:
    """Processes every manipulation phase of a demonstration.

    The scene is built once (when not given) and the human's body poses are
    computed once for the whole demonstration.

    Args:
        demo: The demonstration.
        segments: Its phases; found with
            ``segment_demonstration(demo, min_duration)`` when omitted.
        model: See :func:`process_segment`.
        handle: See :func:`process_segment`.
        eps_a: Direction-change threshold [rad].
        eps_v: Speed-change threshold [m/s].
        min_duration: Shortest phase kept when segmenting [s].
        min_step: Steps at most this long count as rest [m].
        margin: Geometric changepoint margin [m].
        merge_runs: See :func:`process_segment`.

    Returns:
        One :class:`ProcessedSegment` per phase, in order; ``()`` without phases.

    Raises:
        InvalidValueError, UnknownNameError: As :func:`process_segment` and
            :func:`doffsim.segment.segment_demonstration`.
    """
    _check_scene(model, handle)
    _check_thresholds(eps_a, eps_v, min_step, margin)
    if segments is None:
        segments = segment_demonstration(demo, min_duration)
    if not segments:
        return ()
    if model is None:
        model, handle = _build_scene(demo)
    for segment in segments:
        _check_segment(demo, segment)
    poses = compute_body_poses(model, handle, demo.joint_names, _demo_qpos(demo))
    return tuple(
        _process(
            demo,
            segment,
            handle,
            BodyPoses(poses.names, poses.poses[segment.frames]),
            eps_a,
            eps_v,
            min_step,
            margin,
            merge_runs,
        )
        for segment in segments
    )


def ties_opened_before(demo: Demonstration, frame: int) -> tuple[str, ...]:
    """The item's ties already released at a frame of a demonstration (sorted).

    Read from the ``tie_released:<name>`` state channels (a recorded
    demonstration without them has none): the ties the person opened before
    a segment that starts there, such as the coverall's zipper.
    """
    prefix = "tie_released:"
    return tuple(sorted(name[len(prefix):] for name, values in demo.ppe_state.items()
                        if name.startswith(prefix) and bool(np.asarray(values)[frame])))
