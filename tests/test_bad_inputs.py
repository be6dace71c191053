"""Bad input anywhere gives a DoffsimError (or one clean CLI line, exit 2), never a traceback."""

import dataclasses
import json
import math

import numpy as np
import pytest

from doffsim import Anthropometry, DoffsimError, Stance, build_scene
from doffsim.cli import main
from doffsim.demo.generate import generate_demonstration
from doffsim.demo.io import load_demonstration, save_demonstration
from doffsim.demo.subjects import subject_from_name
from doffsim.demo.types import Demonstration
from doffsim.errors import InvalidValueError
from doffsim.evaluate import choose_plan
from doffsim.execute.execution import execute_plan
from doffsim.human.names import JOINTS
from doffsim.ik.stance_grid import StanceGrid
from doffsim.metrics.score import candidate_score
from doffsim.pipelines.support import build_support
from doffsim.pipelines.transfer import build_transfer
from doffsim.plan.io import load_plan
from doffsim.plan.plan import ROBOT_JOINTS, Plan
from doffsim.planner import PlannerSettings, plan_demonstration, plan_segment
from doffsim.ppe.state import ppe_state
from doffsim.process.processed import process_demonstration
from doffsim.study import StudyConfig, run_study


@pytest.fixture(scope="module")
def demo():
    return generate_demonstration("goggles", subject_from_name("p50-female"))


@pytest.fixture(scope="module")
def demo_file(demo, tmp_path_factory):
    return save_demonstration(demo, tmp_path_factory.mktemp("demo") / "demo.npz")


# Command line ------------------------------------------------------------------------
CLI_CASES = [
    (["demo", "helmet"], "helmet"),
    (["demo", "goggles", "--subject", "p101-female"], "percentile 101"),
    (["demo", "goggles", "--subject", "s99999"], "s99999"),
    (["scene", "--stance", "0.1,0,3.14"], "pedestal"),
    (["scene", "--stance", "a,b"], "stance"),
    (["scene", "--ppe", "helmet"], "helmet"),
    (["scene", "--tools", "left=hammer"], "hammer"),
    (["plan", "missing.npz"], "missing.npz"),
    (["experiment", "--tasks", "helmet"], "helmet"),
    (["experiment", "--subjects", "0"], "subjects"),
]


@pytest.mark.parametrize(("argv", "match"), CLI_CASES, ids=[" ".join(a) for a, _ in CLI_CASES])
def test_cli_reports_bad_input_in_one_line(argv, match, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert match in err


def test_cli_rejects_a_text_file_as_a_demonstration(tmp_path, capsys):
    path = tmp_path / "notes.npz"
    path.write_text("not a zip file")
    assert main(["plan", str(path)]) == 2
    assert "not a demonstration" in capsys.readouterr().err


def test_cli_rejects_a_demonstration_given_as_a_plan(demo_file, capsys):
    assert main(["replay", str(demo_file)]) == 2
    assert "schema" in capsys.readouterr().err


def test_cli_rejects_an_unknown_variant(demo_file, capsys):
    assert main(["plan", str(demo_file), "--variants", "teleport"]) == 2
    assert "teleport" in capsys.readouterr().err


def test_cli_rejects_an_unwritable_output_folder(tmp_path, capsys):
    blocked = tmp_path / "file"
    blocked.write_text("")
    assert main(["experiment", "--subjects", "1", "--tasks", "goggles",
                 "--out", str(blocked / "results")]) == 2
    assert "results" in capsys.readouterr().err


# Bodies, scenes, stances ------------------------------------------------------------
def _scene_without_item():
    import mujoco

    model, handle = build_scene("p50-female", (0.8, 0.0, math.pi))
    return model, mujoco.MjData(model), handle


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: Anthropometry.from_percentile(150, "female"), "150"),
        (lambda: Anthropometry.from_percentile(50, "robot"), "robot"),
        (lambda: dataclasses.replace(Anthropometry.from_percentile(50, "male"), stature=-1.7),
         "stature"),
        (lambda: build_scene("p50-female", (0.8, 0.0, math.pi), ppe="helmet"), "helmet"),
        (lambda: Stance.parse((0.8, math.nan, math.pi)), "finite"),
        (lambda: StanceGrid([], [0.0], [math.pi]), "empty"),
        (lambda: ppe_state(*_scene_without_item()), "no PPE item"),
        (lambda: candidate_score(-1.0, 0.0, 1.0), "effort"),
    ],
    ids=["percentile", "sex", "stature", "ppe", "stance-nan", "empty-grid", "no-item",
         "negative-effort"],
)
def test_bad_bodies_scenes_and_scores(make, match):
    with pytest.raises(DoffsimError, match=match):
        make()


# Demonstrations ---------------------------------------------------------------------
def _demo_with(demo, **changes):
    fields = {f.name: getattr(demo, f.name) for f in dataclasses.fields(demo)}
    fields.update(changes)
    return Demonstration(**fields)


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda d: {"times": d.times[:1], "human_qpos": d.human_qpos[:1],
                    "part_poses": d.part_poses[:1],
                    "ppe_state": {k: v[:1] for k, v in d.ppe_state.items()},
                    "grasp_events": ()}, "at least 2 frames"),
        (lambda d: {"human_qpos": np.where(np.arange(d.n_frames)[:, None] == 3, np.nan,
                                           d.human_qpos)}, "finite"),
        (lambda d: {"times": d.times[::-1].copy()}, "increas"),
        (lambda d: {"joint_names": ("elbow_of_doom", *d.joint_names[1:])}, "elbow_of_doom"),
        (lambda d: {"task": "helmet"}, "helmet"),
    ],
    ids=["one-frame", "nan", "time-backwards", "joint", "task"],
)
def test_bad_demonstrations(demo, change, match):
    with pytest.raises(DoffsimError, match=match):
        _demo_with(demo, **change(demo))


def test_truncated_and_headerless_files(demo_file, tmp_path):
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(demo_file.read_bytes()[:2000])
    with pytest.raises(DoffsimError, match="truncated"):
        load_demonstration(truncated)
    bare = tmp_path / "bare.npz"
    np.savez(bare, times=np.arange(3.0))
    with pytest.raises(DoffsimError, match="header"):
        load_demonstration(bare)


def test_a_demonstration_without_grasps_has_nothing_to_plan(demo):
    still = _demo_with(demo, grasp_events=())
    with pytest.raises(DoffsimError, match="no manipulation segment"):
        plan_demonstration(still)


# Plans and planning -----------------------------------------------------------------
def _plan(**changes):
    n = 3
    fields = dict(task="goggles", variant="transfer", subject=subject_from_name("p50-female"),
                  stance=(0.9, 0.0, math.pi), tools={"right": "suction"}, segment=0,
                  times=np.arange(n) * 0.02, human_qpos=np.zeros((n, len(JOINTS))),
                  robot_qpos=np.zeros((n, len(ROBOT_JOINTS))))
    fields.update(changes)
    return Plan(**fields)


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"costs": {"total": math.nan}}, "costs"),
        ({"variant": "teleport"}, "teleport"),
        ({"robot_qpos": np.zeros((3, 7))}, "robot_qpos"),
        ({"tools": {"middle": "gripper"}}, "middle"),
    ],
    ids=["nan-cost", "variant", "robot-shape", "arm"],
)
def test_bad_plans(changes, match):
    with pytest.raises(DoffsimError, match=match):
        _plan(**changes)


def test_an_unknown_opened_tie_is_refused_when_executed():
    plan = _plan(opened_ties=("shoelace",))
    with pytest.raises(DoffsimError, match=r"tie.*'shoelace'"):
        execute_plan(plan)


def test_bad_planner_settings_and_choices():
    with pytest.raises(DoffsimError, match="teleport"):
        PlannerSettings(variants=("teleport",))
    with pytest.raises(DoffsimError, match="no candidate"):
        choose_plan([])


def test_an_unreachable_task_is_reported_not_crashed(demo):
    # Every stance of this grid faces away from the robot, 1.2 m out.
    grid = StanceGrid([1.2], [0.4], [0.0])
    processed = process_demonstration(demo)[0]
    result = plan_segment(processed, 0,
                          PlannerSettings(variants=("transfer",), grid=grid, population=4,
                                          iterations=1))
    assert result.plan is None and not result.candidates
    assert "stance" in result.failures["transfer"]


def test_a_plan_file_that_is_not_one(tmp_path):
    path = tmp_path / "plan.npz"
    path.write_bytes(b"\x00" * 100)
    with pytest.raises(DoffsimError, match="plan"):
        load_plan(path)


# The study ---------------------------------------------------------------------------
def test_a_corrupted_results_folder_is_refused_on_resume(tmp_path):
    config = StudyConfig(subjects=1, tasks=("goggles",), record=False)
    out = tmp_path / "study"
    (out / "units").mkdir(parents=True)
    (out / "config.json").write_text(json.dumps({"study": config.as_json()}))
    (out / "units" / "goggles__s01.json").write_text("{ not json")
    with pytest.raises(DoffsimError, match=r"goggles__s01\.json"):
        run_study(config, out, resume=True)


def test_bad_study_settings():
    with pytest.raises(DoffsimError, match="eps_e"):
        StudyConfig(eps_e=math.nan)
    with pytest.raises(DoffsimError, match="jobs"):
        run_study(StudyConfig(subjects=1, tasks=("goggles",)), "/tmp/never", jobs=0)


def test_a_pipeline_given_a_demonstration_says_what_it_takes(demo):
    # The pipelines take the processed segment (the old calls passed the demonstration too).
    with pytest.raises(InvalidValueError, match=r"ProcessedSegment.*got Demonstration"):
        build_transfer(demo)
    with pytest.raises(InvalidValueError, match=r"ProcessedSegment.*got Demonstration"):
        build_support(demo)
    with pytest.raises(InvalidValueError, match=r"ProcessedSegment.*got Demonstration"):
        plan_segment(demo, 0)
