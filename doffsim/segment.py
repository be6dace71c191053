"""Splits a demonstration into manipulation phases from its grasp events (thesis ch. 5).

A *manipulation phase* is a stretch of the demonstration during which a PPE
part is held in a stable grasp. The thesis cut its demonstrations by hand;
here the phases are read off the demonstration's grasp events:

* **One part, one phase.** A phase on part ``P`` starts when the first
  grasper takes hold of ``P`` and ends when the last grasper holding ``P``
  lets go. Two hands (or a hand and a robot tool) on the same part therefore
  make one phase, whose ``graspers`` lists both; a hand that lets go and
  grasps again while the other hand still holds the part does not split it.
  A hold is one grasper on one grasp site: a release ends the hold of that
  grasper on that site (the demonstration's validation guarantees a
  matching grasp; :func:`segment_demonstration` checks it again).
* **Grasps still held when the demonstration ends** end at its last frame;
  grasps made before its first frame start at its first frame.
* **Overlaps between parts are cut, so phases never overlap in time and come
  out in time order.** At every instant the phase of the part grasped most
  recently (among those held) is the active one: when a second part is
  grasped while the first is still held, the first part's phase ends at that
  moment and the second part's begins; when the second part is released
  while the first is still held, the first part's phase resumes as a new
  phase. The cut instant belongs to both neighbours (see *frames* below).
* **Short phases are dropped.** A grasp phase shorter than ``min_duration``
  (event time, clipped to the demonstration) is dropped *before* overlaps are
  cut, so a brief touch of another part does not split a long phase; after
  cutting, pieces whose frames span less than ``min_duration`` (frame time)
  and pieces that contain no frame are dropped too. Zero-length pieces are
  always dropped.
* **Frames.** Event times rarely fall on frames. A phase starts at the first
  frame at or after its start time and ends at the last frame at or before
  its end time (times within :data:`TIME_TOLERANCE` of a frame count as on
  it); both indices are inclusive. A phase cut at an instant that falls on a
  frame shares that frame with its neighbour.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from doffsim.demo.types import Demonstration
from doffsim.errors import InvalidValueError
from doffsim.scene.grasp import GRASP_ACTIONS, GraspEvent
from doffsim.validation import real_scalar

#: Event times this close to a frame time count as on that frame [s]
#: (absorbs the rounding of times written as decimals or summed in floats).
TIME_TOLERANCE = 1e-9

#: Default shortest phase kept [s]: shorter grasps are fumbles or regrasps,
#: not sub-tasks (3 frames at 30 Hz).
MIN_DURATION = 0.1


class Segment(NamedTuple):
    """One manipulation phase: a stretch of frames with a stable grasp on one PPE part.

    Attributes:
        start_index: First frame of the phase, an index into ``demo.times``
            (inclusive).
        end_index: Last frame of the phase, an index into ``demo.times``
            (inclusive); ``end_index >= start_index``.
        start_time: ``demo.times[start_index]`` [s].
        end_time: ``demo.times[end_index]`` [s].
        part: The PPE part held (unprefixed body name, one of ``demo.part_names``).
        graspers: Who held it during the phase (``"human/left"``, ...), sorted.
        sites: The grasp sites held during the phase, sorted.
    """

    start_index: int
    end_index: int
    start_time: float
    end_time: float
    part: str
    graspers: tuple[str, ...]
    sites: tuple[str, ...]

    @property
    def n_frames(self) -> int:
        """Number of frames in the phase (both ends included)."""
        return self.end_index - self.start_index + 1

    @property
    def duration(self) -> float:
        """``end_time - start_time`` [s]."""
        return self.end_time - self.start_time

    @property
    def frames(self) -> slice:
        """The phase's frames as a slice into per-frame arrays of the demonstration."""
        return slice(self.start_index, self.end_index + 1)


class _Hold(NamedTuple):
    """One grasper's hold on one site of a part, from ``start`` to ``end`` [s]."""

    grasper: str
    site: str
    start: float
    end: float


@dataclass
class _Phase:
    """A part held without interruption from ``start`` to ``end`` [s] (mutable while open)."""

    part: str
    start: float
    end: float = np.inf
    holds: list[_Hold] = field(default_factory=list)
    open_holds: dict[tuple[str, str], float] = field(default_factory=dict)


def _grasp_phases(events: tuple[GraspEvent, ...], t_first: float, t_last: float) -> list[_Phase]:
    """Pairs grasps with releases into uninterrupted phases per part, clipped to the demo."""
    ordered = sorted(enumerate(events), key=lambda item: (float(item[1].time), item[0]))
    open_phases: dict[str, _Phase] = {}
    phases: list[_Phase] = []
    for index, event in ordered:
        if event.action not in GRASP_ACTIONS:
            raise InvalidValueError(
                f"grasp_events[{index}].action must be one of {GRASP_ACTIONS}; got {event.action!r}"
            )
        t = min(max(float(event.time), t_first), t_last)
        phase = open_phases.get(event.part)
        key = (event.grasper, event.site)
        if event.action == "grasp":
            if phase is None:
                phase = open_phases[event.part] = _Phase(event.part, t)
            phase.open_holds.setdefault(key, t)  # a repeated grasp keeps the first
            continue
        if phase is None or key not in phase.open_holds:
            raise InvalidValueError(
                f"grasp_events[{index}] releases {event.part}/{event.site} from "
                f"{event.grasper!r} at t = {event.time} s, but {event.grasper!r} does not hold "
                "it then"
            )
        phase.holds.append(_Hold(*key, phase.open_holds.pop(key), t))
        if not phase.open_holds:
            phase.end = t
            phases.append(open_phases.pop(event.part))
    for phase in open_phases.values():  # still held at the end of the demonstration
        phase.holds += [_Hold(*key, since, t_last) for key, since in phase.open_holds.items()]
        phase.end = t_last
        phases.append(phase)
    return phases


class _Piece(NamedTuple):
    """A time interval [s] of one phase after the overlaps are cut."""

    phase: _Phase
    start: float
    end: float


def _cut_overlaps(phases: list[_Phase]) -> list[_Piece]:
    """Cuts time into pieces owned by the most recently grasped part still held."""
    # Ends sort before starts at the same instant: a hand-over at t closes
    # the old phase before the new one opens.
    marks = sorted(
        [(p.start, 1, i) for i, p in enumerate(phases)]
        + [(p.end, 0, i) for i, p in enumerate(phases)]
    )
    stack: list[int] = []  # open phases, most recent grasp last
    pieces: list[_Piece] = []
    piece_start = 0.0
    for t, is_start, i in marks:
        active = stack[-1] if stack else None
        if is_start:
            stack.append(i)
        else:
            stack.remove(i)
        now = stack[-1] if stack else None
        if now != active:
            if active is not None and t > piece_start:
                pieces.append(_Piece(phases[active], piece_start, t))
            piece_start = t
    return pieces


def _segment_of(piece: _Piece, times: np.ndarray) -> Segment | None:
    """The frames of a piece (None when no frame lies inside it)."""
    start = int(np.searchsorted(times, piece.start - TIME_TOLERANCE, side="left"))
    end = int(np.searchsorted(times, piece.end + TIME_TOLERANCE, side="right")) - 1
    if start > end:
        return None
    holds = [h for h in piece.phase.holds if h.start < piece.end and h.end > piece.start]
    return Segment(
        start_index=start,
        end_index=end,
        start_time=float(times[start]),
        end_time=float(times[end]),
        part=piece.phase.part,
        graspers=tuple(sorted({h.grasper for h in holds})),
        sites=tuple(sorted({h.site for h in holds})),
    )


def segment_demonstration(
    demo: Demonstration, min_duration: float = MIN_DURATION
) -> tuple[Segment, ...]:
    """Finds the manipulation phases of a demonstration from its grasp events.

    See the module docstring for the rules: one phase per uninterrupted grasp
    of a part (however many graspers), overlaps between parts cut at the
    later grasp, short phases dropped, event times rounded inward to frames.

    Args:
        demo: The demonstration; its ``grasp_events`` are read in time order
            (events at the same time keep their given order).
        min_duration: Shortest phase kept [s], >= 0.

    Returns:
        The phases in time order; ``()`` when there are no grasp events or no
        frames.

    Raises:
        InvalidValueError: If ``min_duration`` is not a finite number >= 0,
            an event's action is neither ``"grasp"`` nor ``"release"``, or a
            grasper releases a part it does not hold.
    """
    if not (hasattr(demo, "times") and hasattr(demo, "grasp_events")):
        raise InvalidValueError(f"demo must be a Demonstration (see load_demonstration); got "
                                f"{type(demo).__name__}")
    shortest = real_scalar(
        "min_duration", min_duration, "a finite real number >= 0 [s]", minimum=0.0
    )
    times = np.asarray(demo.times, dtype=np.float64)
    if times.ndim != 1:
        raise InvalidValueError(f"demo.times must have shape (n,); got {times.shape}")
    if not demo.grasp_events or times.size == 0:
        return ()
    t_first, t_last = float(times[0]), float(times[-1])
    phases = [
        p
        for p in _grasp_phases(tuple(demo.grasp_events), t_first, t_last)
        if p.end - p.start > 0.0 and p.end - p.start >= shortest - TIME_TOLERANCE
    ]
    segments = (_segment_of(piece, times) for piece in _cut_overlaps(phases))
    return tuple(s for s in segments if s is not None and s.duration >= shortest - TIME_TOLERANCE)
