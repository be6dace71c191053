"""One manipulation phase, processed: the :class:`ProcessedSegment` the pipelines take.

:func:`process_demonstration` (and :func:`process_segment` for one phase)
runs the steps of :mod:`doffsim.process` on a demonstration and hands the
pipelines everything they need from it, so that nothing downstream reads
the demonstration itself. All indices are *within the segment*: index 0 is
the segment's ``start_index`` frame of the demonstration. Transforms are
4×4 homogeneous matrices, positions in metres.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from doffsim import geometry
from doffsim.context import RunContext, context_or_new
from doffsim.demo.types import Demonstration, Subject
from doffsim.errors import InvalidValueError, unknown_name
from doffsim.ppe import available_items
from doffsim.process.changepoint import (
    GEOMETRIC_MARGIN,
    find_geometric_changepoint,
    find_state_changepoint,
    has_state_channels,
    ties_opened_before,
)
from doffsim.process.critical_points import (
    EPS_A,
    EPS_V,
    MIN_STEP,
    CriticalPoints,
    find_critical_points,
)
from doffsim.process.hold import RobotHold, robot_hold
from doffsim.process.person_steps import PersonSteps, person_steps
from doffsim.process.setup import SetupStep, setup_step
from doffsim.process.target_body import (
    BodyPoses,
    _full_configuration,
    _order_bodies,
    choose_target_body,
    compute_body_poses,
)
from doffsim.scene.build import Scene
from doffsim.scene.grasp import GRASPERS
from doffsim.scene.tasks import ITEM_GRASP_SITES
from doffsim.segment import MIN_DURATION, Segment, segment_demonstration
from doffsim.stance import Stance
from doffsim.validation import FrozenMap, frozen, real_array, real_scalar, require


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
        task: The item (``doffsim.ppe.PPE_ITEMS``).
        subject: Who demonstrated it (anthropometry, style, seed).
        demo_stance: Where the demonstration was recorded, in the robot base frame.
        frame_period: The demonstration's frame period (median) [s].
        q_rest: The posture the assisted person holds: the demonstration's
            first frame (standing, the arms at the sides, the item worn; at
            the segment's start a hand is on the item), ``joint_names``
            order, missing joints 0 [rad; m], (hd,).
        T_world_body_rest: The target body's world pose at ``q_rest`` at the
            demonstration's stance (4, 4) [m].
        opened_ties: The item's ties already released when the segment
            starts (the coverall's zipper, opened by the person before), sorted.
        hold: How the robot takes over the item (sites, arms, tools, the part
            it holds and that part's motion); None where the demonstration
            does not record the part the robot holds.
        person_steps: What the assisted person still does before the
            segment (the frames that opened ``opened_ties``,
            :func:`doffsim.process.person_steps.person_steps`); None when
            the segment starts with every tie fastened.
        setup: The person's set-up step for the robot's grasp (the face
            shield, goggles and hood: :mod:`doffsim.process.setup`); the
            planners plan from the pose it presents the part in. None for
            an item the robot takes as worn.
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
    task: str
    subject: Subject
    demo_stance: Stance
    frame_period: float
    q_rest: np.ndarray
    T_world_body_rest: np.ndarray
    opened_ties: tuple[str, ...]
    hold: RobotHold | None
    person_steps: PersonSteps | None = None
    setup: SetupStep | None = None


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
    T_body_part = geometry.inverse(body) @ part
    return Purified(
        T_body_part=T_body_part,
        T_transfer=body[0] @ T_body_part,
        T_support=part[0] @ geometry.inverse(T_body_part),
    )


def _part_index(demo: Demonstration, part: str) -> int:
    try:
        return tuple(demo.part_names).index(part)
    except ValueError:
        raise unknown_name("PPE part", part, demo.part_names) from None


def _process(
    demo: Demonstration,
    segment: Segment,
    scene: Scene,
    body_poses: BodyPoses,
    rest_poses: BodyPoses,
    person_ties: frozenset[str] | None,
    eps_a: float,
    eps_v: float,
    min_step: float,
    margin: float,
    merge_runs: bool,
) -> ProcessedSegment:
    """Processes one segment given the body poses of its frames (n_seg, m, 4, 4) and rest (1, m)."""
    model, handle = scene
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
            ppe_state, demo.times, frames, person_ties=person_ties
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

    T_world_body = frozen(poses[:, names.index(body)])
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
    q = np.asarray(demo.human_qpos, dtype=np.float64)
    part_poses = np.asarray(demo.part_poses)
    hold = robot_hold(demo.task, model, handle,
                      {part: part_poses[:, k] for k, part in enumerate(demo.part_names)},
                      frames, T_world_body)
    rest_body = frozen(rest_poses.poses[0, rest_poses.names.index(body)])
    return ProcessedSegment(
        segment=segment,
        times=frozen(times),
        body=body,
        body_distances=FrozenMap(distances),
        T_world_body=T_world_body,
        T_world_part=frozen(T_world_part),
        T_body_part=frozen(purified.T_body_part),
        goal_T_body_part=frozen(purified.T_body_part[-1]),
        joint_names=tuple(handle.human.joint_names),
        q_neutral=frozen(_full_configuration(handle, demo.joint_names, q[segment.start_index])),
        T_transfer=frozen(purified.T_transfer),
        T_support=frozen(purified.T_support),
        changepoint=int(changepoint),
        changepoint_source=source,
        removal=removal,
        placement=placement,
        critical_points=CriticalPoints(frozen(critical.removal), frozen(critical.placement)),
        task=demo.task,
        subject=demo.subject,
        demo_stance=demo.stance,
        frame_period=float(np.median(np.diff(demo.times))),
        q_rest=frozen(_full_configuration(handle, demo.joint_names, q[0])),
        T_world_body_rest=rest_body,
        opened_ties=ties_opened_before(demo.ppe_state, segment.start_index),
        hold=hold,
        person_steps=person_steps(demo, segment),
        setup=None if hold is None else setup_step(demo.task, hold.sites, hold.part, model,
                                                   handle, body, rest_body),
    )


def _scene(demo: Demonstration, context: RunContext) -> Scene:
    """The demonstration's scene: its subject at its stance, wearing its item (where built)."""
    ppe = demo.task if demo.task in available_items() else None
    return context.scene(demo.subject.anthropometry, demo.stance, ppe=ppe)


def _person_ties(demo: Demonstration, context: RunContext) -> frozenset[str] | None:
    """The ties of the demonstrated item that fasten it to the person; None if not a built item."""
    if demo.task not in available_items():
        return None
    return context.person_ties(demo.task, demo.subject.anthropometry)


def _check_segment(demo: Demonstration, segment: Segment) -> None:
    """Refuses a segment that is not one of this demonstration's phases."""
    require("segment", segment, Segment, "Segment (from segment_demonstration)")
    start, end = segment.start_index, segment.end_index
    for value in (start, end):
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
            raise InvalidValueError(f"segment frames must be integer indices; got {value!r}")
    if not 0 <= start <= end < demo.n_frames:
        raise InvalidValueError(
            f"segment frames {start}..{end} must lie within the demonstration's "
            f"{demo.n_frames} frames"
        )
    times = (float(demo.times[start]), float(demo.times[end]))
    if (segment.start_time, segment.end_time) != times:
        raise InvalidValueError(
            f"segment times {segment.start_time!r}..{segment.end_time!r} s are not its frames' "
            f"{times[0]!r}..{times[1]!r} s: is it another demonstration's segment?")
    if segment.part not in demo.part_names:
        raise unknown_name("PPE part (of the segment; the demonstration's parts)", segment.part,
                           demo.part_names)
    for grasper in segment.graspers:
        if grasper not in GRASPERS:
            raise unknown_name("segment grasper", grasper, GRASPERS)
    for site in segment.sites:
        if site not in ITEM_GRASP_SITES[demo.task]:
            raise unknown_name(f"segment site (a grasp site of the {demo.task})", site,
                               ITEM_GRASP_SITES[demo.task])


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
    context: RunContext | None = None,
    eps_a: float = EPS_A,
    eps_v: float = EPS_V,
    *,
    min_step: float = MIN_STEP,
    margin: float = GEOMETRIC_MARGIN,
    merge_runs: bool = True,
) -> ProcessedSegment:
    """Processes one manipulation phase of a demonstration (see :mod:`doffsim.process`).

    Args:
        demo: The demonstration.
        segment: One of its phases (from :func:`doffsim.segment.segment_demonstration`).
        context: The run's caches (its scene of the demonstration: subject,
            stance, item); default a fresh one.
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
            demonstration, malformed poses or state channels.
        UnknownNameError: For a part or joint the demonstration or scene lacks.
    """
    context = context_or_new(context)
    _check_thresholds(eps_a, eps_v, min_step, margin)
    _check_segment(demo, segment)
    scene = _scene(demo, context)
    q = _demo_qpos(demo)
    poses = compute_body_poses(*scene, demo.joint_names, q[segment.frames])
    rest = compute_body_poses(*scene, demo.joint_names, q[:1])
    return _process(demo, segment, scene, poses, rest, _person_ties(demo, context), eps_a,
                    eps_v, min_step, margin, merge_runs)


def process_demonstration(
    demo: Demonstration,
    segments: Sequence[Segment] | None = None,
    context: RunContext | None = None,
    eps_a: float = EPS_A,
    eps_v: float = EPS_V,
    *,
    min_duration: float = MIN_DURATION,
    min_step: float = MIN_STEP,
    margin: float = GEOMETRIC_MARGIN,
    merge_runs: bool = True,
) -> tuple[ProcessedSegment, ...]:
    """Processes every manipulation phase of a demonstration.

    The human's body poses are computed once for the whole demonstration.

    Args:
        demo: The demonstration.
        segments: Its phases; found with
            ``segment_demonstration(demo, min_duration)`` when omitted.
        context: See :func:`process_segment`.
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
    require("demo", demo, Demonstration, "Demonstration (see load_demonstration)")
    context = context_or_new(context)
    _check_thresholds(eps_a, eps_v, min_step, margin)
    if segments is None:
        segments = segment_demonstration(demo, min_duration)
    if isinstance(segments, (str, bytes)) or not isinstance(segments, Sequence):
        raise InvalidValueError(f"segments must be None or a sequence of Segment; got "
                                f"{type(segments).__name__}")
    if not segments:
        return ()
    for segment in segments:
        _check_segment(demo, segment)
    if len(set(segments)) != len(segments):
        raise InvalidValueError("segments holds one segment more than once")
    scene = _scene(demo, context)
    poses = compute_body_poses(*scene, demo.joint_names, _demo_qpos(demo))
    rest = BodyPoses(poses.names, poses.poses[:1])
    ties = _person_ties(demo, context)
    return tuple(
        _process(demo, segment, scene, BodyPoses(poses.names, poses.poses[segment.frames]), rest,
                 ties, eps_a, eps_v, min_step, margin, merge_runs)
        for segment in segments
    )
