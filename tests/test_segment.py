"""Manipulation phases from grasp events: bounds, two hands, overlaps, rounding, filtering."""

import itertools
import math
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from doffsim.demo.types import Demonstration, Subject
from doffsim.errors import InvalidValueError
from doffsim.human.anthropometry import Anthropometry
from doffsim.scene.grasp import GraspEvent
from doffsim.segment import MIN_DURATION, Segment, segment_demonstration
from doffsim.stance import Stance

SUBJECT = Subject("s00", Anthropometry.from_percentile(50, "female"))
PARTS = ("goggles", "band")


def _demo(events, n=101, dt=0.01, times=None):
    times = np.arange(n) * dt if times is None else np.asarray(times, dtype=float)
    n = times.shape[0]
    return Demonstration(
        task="goggles",
        subject=SUBJECT,
        stance=Stance(1.0, 0.0, math.pi),
        times=times,
        joint_names=(),
        human_qpos=np.zeros((n, 0)),
        part_names=PARTS,
        part_poses=np.tile(np.eye(4), (n, len(PARTS), 1, 1)),
        grasp_events=tuple(events),
    )


def grasp(t, part="band", grasper="human/right", site="strap_back"):
    return GraspEvent(t, grasper, site, part, "grasp")


def release(t, part="band", grasper="human/right", site="strap_back"):
    return GraspEvent(t, grasper, site, part, "release")


def _bounds(segments):
    return [(s.part, s.start_index, s.end_index) for s in segments]


def test_two_grasps_give_two_phases_with_the_right_bounds():
    events = [
        grasp(0.1, "goggles", "human/left", "frame_front"),
        release(0.3, "goggles", "human/left", "frame_front"),
        grasp(0.5),
        release(0.8),
    ]
    segments = segment_demonstration(_demo(events))
    assert _bounds(segments) == [("goggles", 10, 30), ("band", 50, 80)]
    first, second = segments
    assert first == Segment(10, 30, 0.1, 0.3, "goggles", ("human/left",), ("frame_front",))
    assert second.graspers == ("human/right",) and second.sites == ("strap_back",)
    assert second.start_time == pytest.approx(0.5) and second.end_time == pytest.approx(0.8)
    assert second.n_frames == 31 and second.duration == pytest.approx(0.3)
    times = np.arange(101) * 0.01
    np.testing.assert_array_equal(times[second.frames], times[50:81])


def test_a_two_hand_grasp_of_one_part_is_one_phase():
    events = [
        grasp(0.1, grasper="human/left", site="frame_front"),
        grasp(0.2, grasper="human/right"),
        release(0.4, grasper="human/left", site="frame_front"),
        release(0.6, grasper="human/right"),
    ]
    (segment,) = segment_demonstration(_demo(events))
    assert (segment.start_index, segment.end_index) == (10, 60)
    assert segment.graspers == ("human/left", "human/right")
    assert segment.sites == ("frame_front", "strap_back")  # sorted


def test_regrasping_while_the_other_hand_holds_does_not_split_the_phase():
    events = [
        grasp(0.1, grasper="human/left"),
        grasp(0.2, grasper="human/right"),
        release(0.3, grasper="human/left"),
        grasp(0.35, grasper="human/left"),
        release(0.5, grasper="human/right"),
        release(0.7, grasper="human/left"),
    ]
    assert _bounds(segment_demonstration(_demo(events))) == [("band", 10, 70)]


def test_no_events_no_phases():
    assert segment_demonstration(_demo([])) == ()


def test_a_grasp_held_at_the_end_ends_at_the_last_frame():
    (segment,) = segment_demonstration(_demo([grasp(0.5)]))
    assert (segment.start_index, segment.end_index) == (50, 100)


def _bare_demo(events, n=101, dt=0.01):
    """What segment_demonstration reads, without the Demonstration's validation."""
    return SimpleNamespace(times=np.arange(n) * dt, grasp_events=tuple(events))


def test_events_outside_the_demonstration_are_clipped_to_it():
    events = [grasp(-1.0), release(0.3), grasp(0.9, "goggles"), release(5.0, "goggles")]
    segments = segment_demonstration(_bare_demo(events))
    assert _bounds(segments) == [("band", 0, 30), ("goggles", 90, 100)]


def test_short_phases_are_dropped():
    events = [grasp(0.1), release(0.15), grasp(0.3, "goggles"), release(0.4, "goggles")]
    demo = _demo(events)
    assert pytest.approx(0.1) == MIN_DURATION
    # 0.05 s is dropped, exactly 0.1 s is kept.
    assert _bounds(segment_demonstration(demo)) == [("goggles", 30, 40)]
    assert _bounds(segment_demonstration(demo, min_duration=0.01)) == [
        ("band", 10, 15),
        ("goggles", 30, 40),
    ]
    assert segment_demonstration(demo, min_duration=0.2) == ()


def test_event_times_between_frames_round_inward():
    """Start at the first frame at or after the grasp, end at the last at or before the release."""
    demo = _demo([grasp(0.25), release(0.67)], n=11, dt=0.1)
    (segment,) = segment_demonstration(demo)
    assert (segment.start_index, segment.end_index) == (3, 6)
    assert segment.start_time >= 0.25 and segment.end_time <= 0.67
    assert segment.start_time == pytest.approx(0.3) and segment.end_time == pytest.approx(0.6)


def test_event_times_on_frames_up_to_float_rounding_count_as_on_them():
    times = np.cumsum(np.full(11, 0.1)) - 0.1  # float sums: times[3] != 0.3 exactly
    assert times[3] != 0.3 or times[7] != 0.7
    (segment,) = segment_demonstration(_demo([grasp(0.3), release(0.7)], times=times))
    assert (segment.start_index, segment.end_index) == (3, 7)


def test_a_phase_between_two_frames_is_dropped():
    demo = _demo([grasp(0.31), release(0.39)], n=11, dt=0.1)
    assert segment_demonstration(demo, min_duration=0.0) == ()


def test_overlapping_grasps_on_two_parts_are_cut_at_the_later_grasp():
    events = [
        grasp(0.1, "goggles", "human/left", "frame_front"),
        grasp(0.3, "band", "human/right", "strap_back"),
        release(0.5, "goggles", "human/left", "frame_front"),
        release(0.8, "band", "human/right", "strap_back"),
    ]
    first, second = segment_demonstration(_demo(events))
    assert _bounds((first, second)) == [("goggles", 10, 30), ("band", 30, 80)]
    assert first.graspers == ("human/left",) and second.graspers == ("human/right",)


def test_a_nested_grasp_splits_the_outer_phase_and_the_outer_resumes():
    events = [
        grasp(0.1, "goggles", "human/left"),
        grasp(0.3, "band", "human/right"),
        release(0.5, "band", "human/right"),
        release(0.8, "goggles", "human/left"),
    ]
    segments = segment_demonstration(_demo(events))
    assert _bounds(segments) == [("goggles", 10, 30), ("band", 30, 50), ("goggles", 50, 80)]


def test_a_brief_touch_of_another_part_does_not_split_a_phase():
    events = [
        grasp(0.1, "goggles", "human/left"),
        grasp(0.3, "band", "human/right"),
        release(0.33, "band", "human/right"),
        release(0.8, "goggles", "human/left"),
    ]
    assert _bounds(segment_demonstration(_demo(events))) == [("goggles", 10, 80)]


def test_events_are_read_in_time_order():
    events = [release(0.6), grasp(0.2)]
    assert _bounds(segment_demonstration(_bare_demo(events))) == [("band", 20, 60)]


def test_a_release_without_a_grasp_is_rejected():
    # Demonstration's validation already refuses these; segment checks again.
    with pytest.raises(InvalidValueError, match="does not hold it"):
        segment_demonstration(_bare_demo([release(0.3)]))
    with pytest.raises(InvalidValueError, match="does not hold it"):
        segment_demonstration(_bare_demo([grasp(0.1), release(0.3, grasper="human/left")]))
    with pytest.raises(InvalidValueError, match="does not hold it"):
        segment_demonstration(_bare_demo([grasp(0.1), release(0.3, site="frame_front")]))


def test_one_grasper_on_two_sites_holds_until_both_are_released():
    events = [
        grasp(0.1),
        grasp(0.2, site="frame_front"),
        release(0.3),
        release(0.6, site="frame_front"),
    ]
    (segment,) = segment_demonstration(_demo(events))
    assert (segment.start_index, segment.end_index) == (10, 60)
    assert segment.sites == ("frame_front", "strap_back")  # sorted


def test_bad_arguments_are_rejected():
    with pytest.raises(InvalidValueError, match="action"):
        segment_demonstration(_bare_demo([GraspEvent(0.1, "human/left", "s", "band", "hold")]))
    with pytest.raises(InvalidValueError, match="min_duration"):
        segment_demonstration(_demo([grasp(0.1)]), min_duration=-0.1)


@st.composite
def _grasp_schedules(draw):
    """Random valid schedules: per grasper, a sequence of non-overlapping holds."""
    events, holds = [], []
    for grasper in ("human/left", "human/right", "robot/right"):
        t = draw(st.floats(0.0, 1.0))
        for _ in range(draw(st.integers(0, 3))):
            part = draw(st.sampled_from(PARTS))
            end = min(t + draw(st.floats(0.0, 0.6)), 1.0)
            events += [grasp(t, part, grasper), release(end, part, grasper)]
            holds.append((part, grasper, t, end))
            t = min(end + draw(st.floats(0.0, 0.3)), 1.0)
    # Time order, as a Demonstration requires (stable: a grasp stays before its release).
    return sorted(events, key=lambda e: e.time), holds


@settings(max_examples=60, deadline=None)
@given(_grasp_schedules(), st.floats(0.0, 0.3))
def test_phases_are_ordered_disjoint_held_and_long_enough(schedule, min_duration):
    events, holds = schedule
    demo = _demo(events)
    segments = segment_demonstration(demo, min_duration)
    for a, b in itertools.pairwise(segments):
        assert a.end_index <= b.start_index  # at most the cut frame is shared
    for s in segments:
        assert 0 <= s.start_index <= s.end_index < demo.n_frames
        assert s.duration >= min_duration - 1e-9
        assert s.graspers
        # Every frame lies within a hold of the segment's part by one of its graspers.
        mine = [(lo, hi) for part, g, lo, hi in holds if part == s.part and g in s.graspers]
        for t in demo.times[s.frames]:
            assert any(lo - 1e-9 <= t <= hi + 1e-9 for lo, hi in mine)
