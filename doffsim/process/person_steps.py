"""The person's own steps before the robot's segment, cut from the demonstration.

In an assisted condition the robot takes over the demonstration's
manipulation segment, but what the person did before it and the robot does
not do, the person still does: the coverall's zipper, opened before the
lapels are taken. :func:`person_steps` cuts those frames out of the
demonstration: from its first frame (the item worn) to the frame at which
the last tie released before the segment is recorded released, followed by
a return to the first frame's posture (:data:`RETURN_SECONDS`, minimum jerk), where the assisted
person waits for the robot.

Executed in the full scene (:func:`doffsim.execute.execution.execute_plan`
with ``before=``), the recorded joints are the person's servo targets, the
demonstration's grasps in the span are made and released at their times,
and each tie is released at the instant the demonstration recorded it
released (the script's event, ``doffsim.ppe.coverall.open_zipper``, opened
it then, as the hand passed it). A demonstration that opens nothing before
its segment has no own steps (None): the robot's segment starts at once.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from doffsim.demo.types import Demonstration
from doffsim.ppe.state import TIE_RELEASED_PREFIX
from doffsim.scene.grasp import GraspEvent
from doffsim.segment import Segment
from doffsim.validation import frozen

#: The person's return from the last own step to the waiting posture [s]
#: (a relaxed arm movement of ~0.5 m; a doffsim choice).
RETURN_SECONDS = 1.0


class TieRelease(NamedTuple):
    """A tie the person released: when [s, the steps' clock] and which (unprefixed)."""

    time: float
    tie: str


@dataclass(frozen=True, eq=False)
class PersonSteps:
    """What the assisted person does before the robot's segment (see the module docstring).

    Arrays are read-only.

    Attributes:
        times: Frame times from 0 [s], (k,).
        human_qpos: The person's joints at each frame, the servo targets of
            the execution, in :data:`doffsim.human.names.JOINTS` order
            [rad; m for the root slides], (k, 28).
        tie_releases: The ties released, in time order.
        events: The demonstration's grasps and releases in the span, each
            grasp released by the end.
        demo_frames: How many of the frames are the demonstration's (the
            rest return to the waiting posture).
        demo_end: The demonstration's time of the last of them [s, its clock].
    """

    times: np.ndarray
    human_qpos: np.ndarray
    tie_releases: tuple[TieRelease, ...]
    events: tuple[GraspEvent, ...]
    demo_frames: int
    demo_end: float = 0.0

    @property
    def duration(self) -> float:
        """From the first frame to the last [s]."""
        return float(self.times[-1] - self.times[0])

    @property
    def ties(self) -> tuple[str, ...]:
        """The ties the steps release, sorted."""
        return tuple(sorted(r.tie for r in self.tie_releases))


def person_steps(demo: Demonstration, segment: Segment) -> PersonSteps | None:
    """The person's own steps before ``segment``: the frames that opened its ties, and back.

    Args:
        demo: The demonstration.
        segment: One of its segments (``doffsim.segment_demonstration``).

    Returns:
        The steps, or None when no tie was released before the segment starts.
    """
    start = int(segment.start_index)
    released = {}
    for channel, values in demo.ppe_state.items():
        if not channel.startswith(TIE_RELEASED_PREFIX):
            continue
        flags = np.asarray(values, dtype=bool)[: start + 1]
        if flags.any() and not flags[0]:  # released by the person, in these frames
            released[channel[len(TIE_RELEASED_PREFIX):]] = int(np.argmax(flags))
    if not released:
        return None
    last = max(released.values())
    times = np.asarray(demo.times, dtype=np.float64)
    q = demo.full_qpos()
    period = float(np.median(np.diff(times)))
    ticks = max(1, round(RETURN_SECONDS / period))
    tau = np.arange(1, ticks + 1) / ticks
    tau = (tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2))[:, None]  # minimum jerk, vectorised
    back = q[last] + tau * (q[0] - q[last])
    t0 = times[0]
    step_times = np.concatenate([times[: last + 1] - t0,
                                 times[last] - t0 + period * np.arange(1, ticks + 1)])
    events = [e._replace(time=e.time - t0) for e in demo.grasp_events
              if e.time - t0 <= step_times[last] + 1e-9]
    held = {}
    for e in events:
        key = (e.grasper, e.part)
        if e.action == "grasp":
            held[key] = e
        else:
            held.pop(key, None)
    events += [e._replace(time=float(step_times[last]), action="release")
               for e in held.values()]
    # A tie recorded released at frame k was released during the step that led to it.
    ties = sorted((TieRelease(float(times[k] - t0), tie) for tie, k in released.items()),
                  key=lambda r: (r.time, r.tie))
    return PersonSteps(
        times=frozen(step_times),
        human_qpos=frozen(np.concatenate([q[: last + 1], back])),
        tie_releases=tuple(ties),
        events=tuple(events),
        demo_frames=last + 1,
        demo_end=float(times[last]),
    )
