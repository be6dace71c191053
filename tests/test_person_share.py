"""The person's share of the assisted procedure and the compared span (issue 20)."""

import numpy as np
import pytest

from doffsim.context import RunContext
from doffsim.demo.generate import generate_demonstration
from doffsim.demo.subjects import subject_from_name
from doffsim.errors import InvalidValueError
from doffsim.execute.execution import execute_plan
from doffsim.human.names import JOINTS
from doffsim.plan.plan import ROBOT_JOINTS, Plan
from doffsim.ppe.state import ON_BODY, TIE_RELEASED_PREFIX
from doffsim.process.person_steps import RETURN_SECONDS, person_steps
from doffsim.robot import names as robot_names
from doffsim.scene.tasks import TASK_TOOLS
from doffsim.segment import segment_demonstration
from doffsim.study.report import table_markdown
from doffsim.study.rows import StudyRow, choose_assisted, first_choice
from doffsim.study.scope import demonstration_span, execution_span, score_procedure

SUBJECT = subject_from_name("p50-male")
ZIPPER = ("zipper_bottom", "zipper_middle", "zipper_top")


@pytest.fixture(scope="module")
def context():
    return RunContext()


@pytest.fixture(scope="module")
def coverall(context):
    demo = generate_demonstration("coverall", SUBJECT, context=context)
    return demo, segment_demonstration(demo)[0]


def test_the_person_still_opens_what_they_opened_before_the_segment(coverall):
    demo, segment = coverall
    steps = person_steps(demo, segment)
    assert steps is not None and steps.ties == ZIPPER
    # The demonstration's own frames, up to the last tie's release, before the segment.
    assert steps.demo_frames <= segment.start_index
    last = steps.demo_frames - 1
    flags = [np.asarray(demo.ppe_state[TIE_RELEASED_PREFIX + t]) for t in ZIPPER]
    assert max(int(np.argmax(f)) for f in flags) == last
    recorded = np.asarray(demo.human_qpos)[: last + 1]
    for k, joint in enumerate(demo.joint_names):  # the servo targets are the recorded joints
        np.testing.assert_array_equal(steps.human_qpos[: last + 1, JOINTS.index(joint)],
                                      recorded[:, k])
    for tie, f in zip(ZIPPER, flags, strict=True):  # released when the demonstration did
        release = next(r for r in steps.tie_releases if r.tie == tie)
        assert release.time == pytest.approx(demo.times[int(np.argmax(f))] - demo.times[0])
    # Then back to the first frame's posture (where the assisted person waits).
    np.testing.assert_allclose(steps.human_qpos[-1], steps.human_qpos[0], atol=1e-12)
    assert steps.duration == pytest.approx(demo.times[last] - demo.times[0] + RETURN_SECONDS,
                                           abs=0.021)
    assert np.all(np.diff(steps.times) > 0)


def test_an_item_opened_by_nothing_has_no_own_steps(context):
    demo = generate_demonstration("goggles", SUBJECT, context=context)
    assert person_steps(demo, segment_demonstration(demo)[0]) is None
    # The compared span ends where the hand lets the goggles go, not at the arm's rest.
    first, last = demonstration_span(demo)
    release = max(e.time for e in demo.grasp_events if e.action == "release")
    assert first == 0 and bool(demo.ppe_state[ON_BODY][0])
    assert demo.times[last] == pytest.approx(release, abs=0.021) and last < demo.n_frames - 1


def _still_plan(context, opened):
    """The robot at home and the person still for 1 s: a plan that only waits."""
    tools = dict(TASK_TOOLS["coverall"])
    _, handle = context.scene(SUBJECT.anthropometry, "0.9,-0.15,3.14159", ppe="coverall",
                                  tools=tools)
    robot = np.concatenate([handle.home_qpos[handle.arms[a].qpos] for a in robot_names.ARMS])
    human = handle.home_qpos[handle.human.qpos]
    n = 51
    return Plan(task="coverall", variant="transfer", subject=SUBJECT, stance=handle.stance,
                tools=tools, segment=0, times=np.linspace(0.0, 1.0, n),
                human_qpos=np.tile(human, (n, 1)),
                robot_qpos=np.tile(robot, (n, 1)).reshape(n, len(ROBOT_JOINTS)),
                opened_ties=opened)


def test_the_assisted_execution_starts_with_the_persons_steps(coverall, context):
    demo, segment = coverall
    steps = person_steps(demo, segment)
    plan = _still_plan(context, ZIPPER)
    execution = execute_plan(plan, context=context, before=steps)
    assert execution.lead_frames == steps.times.size
    assert execution.plan_frames == plan.times.size
    assert np.all(np.diff(execution.times) > 0)
    assert execution.times[0] == 0.0
    # The person opened the zipper in the scene: its ties are released at the end.
    assert set(ZIPPER) <= execution.final.released_ties
    # The compared span starts at the worn frame and covers the person's steps.
    first, last = execution_span(execution)
    assert first == 0 and last == execution.lead_frames + execution.plan_frames - 1
    trial = score_procedure(execution, 0.1, 7.0)
    assert trial.lambda_setup <= trial.scores.hands_to_face + 1e-9
    assert trial.scores.duration == pytest.approx(execution.times[last])
    # A robot that waited at home put nothing in its bin: not a success.
    assert not trial.success
    # Steps that do not open what the plan takes as opened are refused.
    with pytest.raises(InvalidValueError, match="not every tie"):
        execute_plan(_still_plan(context, (*ZIPPER, "sleeve_left")), context=context,
                     before=steps)


def _row(subject, condition, lam, success=True, variant=""):
    """A trial that took the item off safely and, unless it succeeded, missed the bin."""
    return StudyRow("hood", subject, condition, variant, hands_to_face=lam, feasible=True,
                    off_body=True, safe=True, success=success)


def test_a_failed_assisted_trial_is_repeated_then_counted_as_a_failure_never_as_zero():
    transfer = _row("s01", "assisted_transfer", 0.0, success=False, variant="transfer")
    support = _row("s01", "assisted_support", 0.7, variant="support")
    # The lower λ is tried first; it failed, so the trial is repeated with the other variant.
    assert first_choice([transfer, support]) is transfer
    assert choose_assisted([transfer, support]) is support
    failed = _row("s02", "assisted_support", 0.0, success=False, variant="support")
    assert choose_assisted([failed]) is failed
    rows = [_row("s01", "unassisted", 1.0), transfer, support, support.as_assisted(),
            _row("s02", "unassisted", 2.0), failed, failed.as_assisted()]
    table = table_markdown(rows, ["hood"])
    lam = table.split("## λ (hands-to-face)")[1].split("\n## ")[0]
    # n = 1 (s01's repeat), the assisted mean is s01's 0.7, and s02's failure counts apart.
    line = next(ln for ln in lam.splitlines() if ln.startswith("| hood"))
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells[1] == "1" and cells[5] == "0.7" and cells[8] == "1"
    # Without the repeat both first choices failed: no pair, two failures.
    first = table.split("## λ without the repeat")[1].split("\n## ")[0]
    line = next(ln for ln in first.splitlines() if ln.startswith("| hood"))
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells[1] == "0" and cells[8] == "2"
    assert "| hood | 2/2 | 0/1 | 1/2 | 0/2 | 1/2 |" in table
