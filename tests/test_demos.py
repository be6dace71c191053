"""Scripted unassisted demonstrations: the item comes off, the motion is plausible."""

import numpy as np
import pytest

from doffsim.demo.checks import check_plausibility
from doffsim.demo.generate import generate_demonstration
from doffsim.demo.scripts import SCRIPTS, TECHNIQUE_SCRIPTS
from doffsim.demo.types import MotionStyle, Subject
from doffsim.human.anthropometry import Anthropometry
from doffsim.human.names import JOINTS
from doffsim.process.processed import process_demonstration
from doffsim.segment import segment_demonstration

SUBJECTS = [(5, "female"), (50, "male"), (95, "male")]


def _subject(p, sex, seed=1):
    return Subject(f"p{p}-{sex}", Anthropometry.from_percentile(p, sex), MotionStyle(), seed)


@pytest.fixture(
    scope="module",
    params=[(t, name, p, s) for t in SCRIPTS for name in TECHNIQUE_SCRIPTS[t]
            for p, s in SUBJECTS],
    ids=lambda v: f"{v[0]}-{v[1]}-p{v[2]}-{v[3]}",
)
def demo(request):
    """Every technique of every item (``doffsim.demo.techniques``) for p5 female to p95 male."""
    task, technique, p, sex = request.param
    demo = generate_demonstration(task, _subject(p, sex), technique=technique)
    assert demo.technique == technique
    return demo


def test_item_ends_off_the_body(demo):
    assert not demo.ppe_state["on_body"][-1]
    assert demo.ppe_state["on_body"][0]  # worn at the start
    actions = [e.action for e in demo.grasp_events]
    assert actions.count("grasp") >= 1 and actions.count("grasp") == actions.count("release")


def test_motion_is_plausible(demo):
    check = check_plausibility(demo)
    assert check.worst_joint_excess < 0.02  # [rad]: servo overshoot only
    assert check.worst_penetration < 0.02  # [m]: the bound


def test_recorded_arrays_are_consistent(demo):
    n = demo.n_frames
    assert demo.joint_names == JOINTS
    assert demo.human_qpos.shape == (n, len(JOINTS))
    assert demo.part_poses.shape == (n, len(demo.part_names), 4, 4)
    assert np.all(np.diff(demo.times) > 0)
    R = demo.part_poses[:, :, :3, :3]
    np.testing.assert_allclose(
        R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(3), R.shape), atol=1e-9
    )
    for channel in demo.ppe_state.values():
        assert channel.shape == (n,)


def test_both_hands_lift_the_hood_by_the_fringe_or_the_crown(demo):
    """The hood comes off in one phase with both hands on the technique's sites.

    ``fringe``: both hands on the fringe (the robot's two grippers take it
    there); ``crown``: both hands pinch the dome behind the vertex.
    """
    if demo.task != "hood":
        pytest.skip("the hood only")
    part, sites = {"fringe": ("cape", {"fringe_left", "fringe_right"}),
                   "crown": ("hood", {"crown_left", "crown_right"})}[demo.technique]
    phases = [
        s
        for s in segment_demonstration(demo)
        if s.part == part
        and set(s.graspers) == {"human/left", "human/right"}
        and set(s.sites) == sites
    ]
    assert len(phases) == 1
    on_body = demo.ppe_state["on_body"][phases[0].start_index : phases[0].end_index + 1]
    assert on_body[0] and not on_body[-1]  # it comes off while held


def test_coverall_is_unzipped_then_lifted_off_by_both_lapels(demo):
    """Zipper open (item event) before the sleeve seams give, both hands on the lapels then."""
    if demo.task != "coverall":
        pytest.skip("the coverall only")
    state, t = demo.ppe_state, demo.times

    def released_at(tie):
        channel = state[f"tie_released:{tie}"]
        assert channel[-1] and not channel[0]
        return t[np.argmax(channel)]

    zipper = max(released_at(f"zipper_{k}") for k in ("top", "middle", "bottom"))
    seams = [released_at(f"sleeve_{side}") for side in ("left", "right")]
    holds = {e.grasper: [] for e in demo.grasp_events if e.site in ("lapel_left", "lapel_right")}
    for e in demo.grasp_events:
        if e.grasper in holds:
            holds[e.grasper].append(e.time)
    assert set(holds) == {"human/left", "human/right"}
    start = max(times[0] for times in holds.values())
    end = min(times[-1] for times in holds.values())
    assert zipper < start < min(seams) and max(seams) < end  # the seams give while both hold it


def test_the_apron_neck_loop_is_torn_or_lifted_over_the_face(demo):
    """cdc: the pull tears the loop; over_head: it leaves the neck as the lift begins.

    The removal phase (pinch to the first tie's release) spans at least three frames.

    Both pinch the bib below the loop's ends. Lifted, the ends rise past the
    eyes (the bib's front passes the face); torn, they stay below the chin.
    """
    if demo.task != "apron" or demo.technique == "waist":
        pytest.skip("the apron's neck-loop techniques")
    (phase,) = segment_demonstration(demo)
    assert set(phase.sites) == {"pinch_left", "pinch_right"}
    loop = int(np.argmax(demo.ppe_state["tie_released:neck_loop"]))
    waist = int(np.argmax(demo.ppe_state["tie_released:waist_tie"]))
    assert phase.start_index < loop <= waist
    a = demo.subject.anthropometry
    bib = demo.part_poses[phase.frames, demo.part_names.index("apron"), 2, 3]
    rise = bib.max() - bib[0]  # the bib's top edge [m]
    if demo.technique == "over_head":
        # The event lets it go before the lift (the tie holds while the fingers close).
        assert phase.start_index + 3 <= loop and bib[loop - phase.start_index] - bib[0] < 0.01
        assert bib.max() > a.stature - a.vertex_to_eye  # [m]: past the eyes
    else:
        assert rise < 0.05  # [m]: pulled forward and down, never up to the face


def test_items_off_over_the_head_change_once_lifted_over_it(demo):
    """The hood's and coverall's removal ends when they have cleared the head, not before.

    Their contacts flicker and the coverall's sleeve seams give while they
    are still around the person (``PpeState.surrounds``): the changepoint
    comes only once the lifted part has travelled at least the head's height
    (vertex to menton). Its collar surrounds the face below the chin, so it
    cannot clear the vertex before, whichever way it is pulled (straight up
    by the fringe or the lapels, up and forward along the tilted head's axis
    by the crown).
    """
    if demo.task not in ("hood", "coverall"):
        pytest.skip("the items that come off over the head")
    processed = process_demonstration(demo)[0]
    assert processed.changepoint_source == "state"
    z = demo.part_poses[processed.segment.frames, demo.part_names.index(processed.segment.part)]
    rise = z[:, 2, 3] - z[0, 2, 3]
    assert rise.max() > 0.25  # [m]: lifted over the head
    travel = np.linalg.norm(z[:, :3, 3] - z[0, :3, 3], axis=1)
    assert travel[processed.changepoint] >= demo.subject.anthropometry.head_height


def test_an_event_outside_the_item_modules_is_refused():
    from doffsim.demo.generate import ScriptError, run_script
    from doffsim.demo.steps import Event

    with pytest.raises(ScriptError, match="not in a PPE item module"):
        run_script("goggles", _subject(50, "male"), (Event("os.getcwd"),))


def test_same_seed_same_demonstration():
    task = next(iter(SCRIPTS))
    a = generate_demonstration(task, _subject(50, "female", seed=7))
    b = generate_demonstration(task, _subject(50, "female", seed=7))
    c = generate_demonstration(task, _subject(50, "female", seed=8))
    np.testing.assert_array_equal(a.human_qpos, b.human_qpos)
    np.testing.assert_array_equal(a.part_poses, b.part_poses)
    assert not np.array_equal(a.human_qpos, c.human_qpos)  # the style noise differs
