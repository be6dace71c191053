"""Bad input anywhere gives a DoffsimError (or one clean CLI line, exit 2), never a traceback."""

import dataclasses
import json
import math
import os
import signal
import stat
import subprocess
import sys
import time

import numpy as np
import pytest

from doffsim import Anthropometry, DoffsimError, Stance, build_scene
from doffsim.cli import main
from doffsim.demo.csv_import import import_csv
from doffsim.demo.generate import generate_demonstration
from doffsim.demo.io import load_demonstration, save_demonstration
from doffsim.demo.subjects import subject_from_name
from doffsim.demo.types import HUMAN_RANGE_TOLERANCE, Demonstration
from doffsim.errors import InvalidValueError
from doffsim.evaluate import choose_plan
from doffsim.execute.execution import execute_plan
from doffsim.human.names import JOINTS
from doffsim.human.tables import joint_limits
from doffsim.ik.stance_grid import StanceGrid
from doffsim.metrics.score import candidate_score
from doffsim.paths import write_text_atomically
from doffsim.pipelines.support import build_support
from doffsim.pipelines.transfer import build_transfer
from doffsim.plan.io import load_plan, save_plan
from doffsim.plan.plan import ROBOT_JOINTS, Plan
from doffsim.planner import PlannerSettings, plan_demonstration, plan_segment
from doffsim.ppe.state import ppe_state
from doffsim.process.processed import process_demonstration
from doffsim.study import StudyConfig, run_study
from doffsim.viz.plots import plot_cost_history
from doffsim.viz.record import SceneRecorder
from doffsim.viz.render import save_png


@pytest.fixture(scope="module")
def demo():
    return generate_demonstration("goggles", subject_from_name("p50-female"))


@pytest.fixture(scope="module")
def demo_file(demo, tmp_path_factory):
    return save_demonstration(demo, tmp_path_factory.mktemp("demo") / "demo.npz")


# Command line ------------------------------------------------------------------------
CLI_CASES = [
    (["demo", "helmet"], "helmet"),
    (["demo", ""], "PPE item ''"),
    (["demo", "goggles", "--subject", "p101-female"], "percentile 101"),
    (["demo", "goggles", "--subject", "s99999"], "s99999"),
    (["demo", "goggles", "--seed", "-1"], "--seed -1"),
    (["demo", "goggles", "--technique", "backflip"], "goggles technique 'backflip' does not "
     "exist. Available: cdc, front_grab"),
    (["experiment", "--behaviour", "sloppy"], "behaviour 'sloppy' does not exist. Available: "
     "clean, observed"),
    (["experiment", "--technique", "hood=cape"], "hood technique 'cape' does not exist. "
     "Available: crown, fringe"),
    (["experiment", "--technique", "goggles"], "ITEM=NAME"),
    (["demo", "goggles", "--out", "/dev/full"], "'/dev/full' is a character device"),
    (["demo", "goggles", "--out", "/dev/null"], "'/dev/null' is a character device"),
    (["demo", "goggles", "--out", ""], "path is empty"),
    (["demo", "goggles", "--out", "/"], "'/' names a folder"),
    (["demo", "goggles", "--out", "."], "'.' names a folder"),
    (["demo", "goggles", "--out", "sub/"], "'sub/' names a folder"),
    (["scene", "--stance", "0.1,0,3.14"], "pedestal"),
    (["scene", "--stance", "a,b"], "stance"),
    (["scene", "--stance", "0.8,0,1e300"], "theta = 1e+300"),
    (["scene", "--stance", "0.8,0"], "three"),
    (["scene", "--stance", "0.8,0,3,1"], "three"),
    (["scene", "--stance", "nan,0,3.14"], "finite"),
    (["scene", "--stance", "30,0,3.14"], "within 3.0 m"),
    (["scene", "--ppe", "helmet"], "helmet"),
    (["scene", "--ppe", ""], "PPE item (--ppe) ''"),
    (["scene", "--tools", "left=hammer"], "hammer"),
    (["scene", "--tools", ",,,"], "item 1 is empty"),
    (["scene", "--tools", ""], "item 1 is empty"),
    (["scene", "--tools", "right=suction,"], "item 2 is empty"),
    (["scene", "--tools", "right=suction,right=gripper"], "right arm is given a tool twice"),
    (["scene", "--tools", "right="], "'right=' is not an arm=tool pair"),
    (["scene", "--tools", "=suction"], "'=suction' is not an arm=tool pair"),
    (["scene", "--tools", "middle=gripper"], "arm 'middle'"),
    (["scene", "--seconds", "inf"], "--seconds inf"),
    (["scene", "--seconds", "nan"], "--seconds nan"),
    (["scene", "--seconds", "-1"], "--seconds -1"),
    (["scene", "--seconds", "1e9"], "[0, 3600]"),
    (["scene", "--render", ""], "picture (--render) path is empty"),
    (["scene", "--render", "/dev/null"], "character device"),
    (["scene", "--render", "/"], "names a folder"),
    (["scene", "--view", "sky"], "view (--view) 'sky'"),
    (["scene", "--width", "0"], "--width 0"),
    (["scene", "--height", "100000"], "--height 100000"),
    (["plan", "missing.npz"], "missing.npz"),
    (["plan", "missing.npz", "--population", "-1"], "population must be an integer in [2, 4096]"),
    (["plan", "missing.npz", "--population", "1"], "population must be an integer in [2, 4096]"),
    (["plan", "missing.npz", "--iterations", "0"], "iterations must be an integer in [1, 1000]"),
    (["plan", "missing.npz", "--workers", "0"], "workers must be an integer in [1, 256]"),
    (["plan", "missing.npz", "--seed", "-3"], "seed must be an integer in [0, "),
    (["plan", "missing.npz", "--variants", ",,"], "item 1 is empty"),
    (["plan", "missing.npz", "--variants", "transfer,transfer"], "appears more than once"),
    (["plan", "missing.npz", "--variants", "teleport"], "'teleport' is not one of"),
    (["plan", "missing.npz", "--out", ""], "plan file (--out) path is empty"),
    (["plan", "missing.npz", "--out", "/dev/null"], "character device"),
    (["replay", "missing.npz", "--rrd", ""], "recording (--rrd) path is empty"),
    (["replay", "missing.npz", "--rrd", "/dev/null"], "character device"),
    (["replay", "missing.npz"], "missing.npz"),
    (["experiment", "--tasks", "helmet"], "helmet"),
    (["experiment", "--tasks", ","], "item 1 is empty"),
    (["experiment", "--tasks", ""], "item 1 is empty"),
    (["experiment", "--tasks", "goggles,goggles"], "'goggles' appears more than once"),
    (["experiment", "--subjects", "0"], "subjects"),
    (["experiment", "--subjects", "1000000000"], "subjects must be an integer in [1, 10000]"),
    (["experiment", "--population", "1"], "population must be an integer in [2, 4096]"),
    (["experiment", "--iterations", "0"], "iterations must be an integer in [1, 1000]"),
    (["experiment", "--budget", "16"], "--budget '16' is not one of plan, quick or"),
    (["experiment", "--budget", "32x0"], "--budget's iterations must be an integer in [1, 1000]"),
    (["experiment", "--sensor", "lidar"], "sensor 'lidar' does not exist. Available: exact"),
    (["experiment", "--seed", "-1"], "seed must be an integer in [0, "),
    (["experiment", "--eps-d", "nan"], "eps_d"),
    (["experiment", "--eps-e", "-1"], "eps_e"),
    (["experiment", "--jobs", "0"], "--jobs 0"),
    (["experiment", "--jobs", "-4"], "--jobs -4"),
    (["experiment", "--out", ""], "--out ''"),
    (["experiment", "--out", "/dev/null"], "not a folder"),
    (["view", "missing.rrd"], "'missing.rrd' is not a Rerun recording"),
    (["baxter-meshes", "--out", ""], "--out ''"),
    # Found by a hostile sweep of the first version of these checks.
    (["demo", "goggles", "--subject", "²"], "'²'"),
    (["demo", "goggles", "--out", "a\nb.npz"], "control character"),
    (["scene", "--render", "out.jpg"], "written as PNG; name it *.png"),
    (["scene", "--render", "a\nb.png"], "control character"),
    (["plan", "missing.npz", "--population", "1000000000000"], "[2, 4096]"),
    (["plan", "a" * 300 + ".npz"], "File name too long"),
    (["replay", "a" * 300 + ".npz"], "File name too long"),
    (["view", "a" * 300 + ".rrd"], "is not a Rerun recording"),
    (["view", "--", "--version"], "'--version' is not a Rerun recording"),
    (["experiment", "--eps-d", "0"], "eps_d must be a number in (0, 2]"),
    (["experiment", "--eps-d", "1e308"], "eps_d must be a number in (0, 2]"),
    (["experiment", "--eps-e", "16"], "eps_e must be a number in [0, 15]"),
    (["experiment", "--population", "1000000000000"], "[2, 4096]"),
    (["demo", "goggles", "--out", "nofolder/demo.npz"], "'nofolder' does not exist"),
    (["plan", "missing.npz", "--out", "nofolder/plan.npz"], "'nofolder' does not exist"),
    (["replay", "missing.npz", "--rrd", "nofolder/x.rrd"], "'nofolder' does not exist"),
]


@pytest.mark.parametrize(("argv", "match"), CLI_CASES, ids=[" ".join(a) for a, _ in CLI_CASES])
def test_cli_reports_bad_input_in_one_line(argv, match, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "sub").mkdir()  # a folder for "sub/"
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert match in err
    # A command refused for its arguments writes nothing.
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["sub"]


def test_an_output_path_that_is_a_fifo_or_a_folder_is_refused(tmp_path, capsys):
    fifo = tmp_path / "pipe.npz"
    os.mkfifo(fifo)
    for target, kind in ((fifo, "a FIFO"), (tmp_path, "a folder")):
        assert main(["demo", "goggles", "--out", str(target)]) == 2
        assert kind in capsys.readouterr().err
    assert fifo.exists() and stat.S_ISFIFO(os.stat(fifo).st_mode)  # left as it was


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
def test_a_damaged_config_is_refused_on_resume_and_nothing_changes(tmp_path):
    config = StudyConfig(subjects=1, tasks=("goggles",), record=False)
    out = tmp_path / "study"
    (out / "units").mkdir(parents=True)
    (out / "config.json").write_text("{ not json")
    (out / "units" / "goggles__s01.json").write_text("{}")
    before = sorted(p.name for p in out.rglob("*"))
    with pytest.raises(DoffsimError, match=r"config\.json cannot be read as JSON.*another --out"):
        run_study(config, out, resume=True)
    assert sorted(p.name for p in out.rglob("*")) == before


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


def _end_of_input(prompt):
    raise EOFError


# Wrong types at the public entry points ----------------------------------------------
@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: generate_demonstration("goggles", "p50-female"),
         r"subject must be a Subject \(for a name, use subject_from_name\('p50-female'\)\)"),
        (lambda: generate_demonstration(["goggles"], subject_from_name("p50-female")),
         r"\['goggles'\] does not exist"),
        (lambda: generate_demonstration("goggles", subject_from_name("p50-female"), seed=-1),
         "seed must be an integer >= 0; got -1"),
        (lambda: generate_demonstration("goggles", subject_from_name("p50-female"), stance="x"),
         "stance 'x'"),
        (lambda: build_scene("p50-female", Stance(0.8, 0, "a")), "stance .* three numbers"),
        (lambda: build_scene("p50-female", (0.8, 0.0, True)), "three numbers"),
        (lambda: build_scene("p50-female", (0.8, 0.0, 3.14), tools=["right"]),
         "tools must be a mapping"),
        (lambda: execute_plan("plan.npz"), r"needs a Plan \(load a file with doffsim.load_plan\)"),
        (lambda: execute_plan(_plan(), style_noise="yes"), "style_noise must be True or False"),
        (lambda: PlannerSettings(population=-1), r"population must be .* \[2, 4096\]; got -1"),
        (lambda: PlannerSettings(iterations=0), r"iterations must be an integer in \[1, 1000\]"),
        (lambda: PlannerSettings(variants="transfer"), "variants must be a tuple"),
        (lambda: PlannerSettings(variants=("transfer", "transfer")), "must not repeat"),
        (lambda: PlannerSettings(nthread=0), r"nthread must be None .* in \[1, 1024\]"),
        (lambda: PlannerSettings(time_budget=-1.0), "time_budget"),
        (lambda: PlannerSettings(time_budget=math.inf), "time_budget"),
        (lambda: PlannerSettings(eps_d=math.nan), "eps_d"),
        (lambda: PlannerSettings(grid=[0.9]), "grid must be None or a StanceGrid"),
        (lambda: PlannerSettings(seed=1.5), "seed must be an integer"),
        (lambda: StudyConfig(subjects=10**9), r"subjects must be an integer in \[1, 10000\]"),
        (lambda: StudyConfig(population=1), r"population must be an integer in \[2, 4096\]"),
        (lambda: StudyConfig(tasks="goggles"), "tasks must be a tuple"),
        (lambda: StudyConfig(stance_xs=("near",)), r"stance_xs\[0\] must be a finite number"),
        (lambda: StudyConfig(stance_ys=(0.0, 0.0)), "ys must be strictly increasing"),
        (lambda: StudyConfig(record="no"), "record must be True or False"),
        (lambda: StudyConfig(eps_d=True), "eps_d"),
        (lambda: run_study({"subjects": 1}, "/tmp/never"), "config must be a StudyConfig"),
        (lambda: run_study(StudyConfig(subjects=1), ""), "output folder is empty"),
        (lambda: run_study(StudyConfig(subjects=1), 3), "out must be a folder path"),
        (lambda: run_study(StudyConfig(subjects=1), "/tmp/never", resume="yes"),
         "resume must be True or False"),
        (lambda: build_scene("p50-female", Stance("0.8", 0, 3)), "three numbers"),
        (lambda: choose_plan([_plan()], pick="ask", ask=_end_of_input, show=lambda s: None),
         "the input ended"),
        (lambda: load_demonstration("a" * 5000 + ".npz"), "cannot be read"),
        (lambda: load_demonstration("a\0b.npz"), "control character"),
        (lambda: _plan(tools={}, events=[(0.01, "robot/right", "frame_front", "goggles",
                                          "grasp")]), "names no tool for it"),
        (lambda: _plan(tools={"right": "gripper"},
                       events=[(0.01, "robot/right", "frame_front", "goggles", "grasp")]),
         "taken with a suction"),
        (lambda: _plan(stance=(0.05, 0.0, math.pi)), "pedestal"),
        (lambda: StudyConfig(eps_d=-0.0), "eps_d"),
    ],
    ids=lambda v: "" if callable(v) else v[:40],
)
def test_wrong_arguments_at_the_entry_points(make, match):
    with pytest.raises(DoffsimError, match=match):
        make()


# Writers replace only regular files -------------------------------------------------
def _writers(demo, image):
    return {
        "demonstration": lambda path: save_demonstration(demo, path),
        "plan": lambda path: save_plan(_plan(), path),
        "png": lambda path: save_png(image, path),
        "text": lambda path: write_text_atomically(path, "x"),
        "plot": lambda path: plot_cost_history({"cem": [3.0, 2.0]}, path),
    }


@pytest.mark.parametrize("writer", ["demonstration", "plan", "png", "text", "plot"])
def test_writers_refuse_special_files_and_folders(writer, demo, tmp_path):
    write = _writers(demo, np.zeros((16, 16, 3), np.uint8))[writer]
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    for path, match in ((fifo, "is a FIFO"), ("/dev/null", "is a character device"),
                        (tmp_path, "is a folder"), ("", "path is empty"), ("/", "names a folder"),
                        (str(tmp_path) + "/", "names a folder"), (None, "must be a str"),
                        (tmp_path / "pipe" / "x", "cannot write|not a folder")):
        with pytest.raises(DoffsimError, match=match):
            write(path)
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pipe"]  # no temporary file left
    # A new name and an existing regular file are written.
    write(tmp_path / "out.png")
    write(tmp_path / "out.png")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.png", "pipe"]


def test_a_recording_refuses_special_files(tmp_path):
    model, _, _ = _scene_without_item()
    with pytest.raises(DoffsimError, match="character device"):
        SceneRecorder(model, "/dev/null")
    with pytest.raises(DoffsimError, match="path is empty"):
        SceneRecorder(model, "")


# Values that load but cannot be -------------------------------------------------------
def _rewrite(source, target, change_arrays=None, change_header=None):
    with np.load(source, allow_pickle=False) as f:
        entries = {k: f[k] for k in f.files}
    header = json.loads(entries["header.json"].tobytes().decode("utf-8"))
    if change_arrays:
        change_arrays(entries)
    if change_header:
        change_header(header)
    entries["header.json"] = np.frombuffer(json.dumps(header).encode("utf-8"), dtype=np.uint8)
    np.savez_compressed(target, **entries)
    return target


def _set_elbow(entries):
    q = entries["human_qpos"].copy()
    q[200:, JOINTS.index("left_elbow_flexion")] = 1e6
    entries["human_qpos"] = q


def _scale_times(entries):
    entries["times"] = entries["times"] * 1e300


def _to_faceshield(header):
    header["task"] = "faceshield"


def _unknown_site(header):
    header["grasp_events"][1]["site"] = "nose"


def _far_parts(entries):
    poses = entries["part_poses"].copy()
    poses[..., :3, 3] += 1e6
    entries["part_poses"] = poses


def _flag_of_seven(entries):
    entries["ppe_state_0"] = entries["ppe_state_0"].astype(np.int64) * 7


def _renamed_channel(header):
    header["ppe_state"][0]["name"] = "worn"


def _on_the_pedestal(header):
    header["stance"] = {"x": 0.05, "y": 0.0, "theta": 3.14}


def _bad_subject_name(header):
    header["subject"]["name"] = "a\nb"


@pytest.mark.parametrize(
    ("arrays", "header", "match"),
    [
        (_far_parts, None, r"part_poses\[0, 0\] .* further than 10.0 m .*in metres"),
        (_flag_of_seven, lambda header: header["ppe_state"][0].update(dtype="int64"),
         r"ppe_state\['on_body'\] is a flag .* got 7"),
        (None, _renamed_channel, "channel 'worn' doffsim does not know"),
        (None, _on_the_pedestal, "pedestal"),
        (None, _bad_subject_name, "control characters"),
        (_set_elbow, None,
         r"human_qpos\[200, \d+\] \(left_elbow_flexion, frame 200\) = 1000000.0 is outside"),
        (_scale_times, None, r"times\[1\] - times\[0\] = .*e\+29\d s; .*in seconds"),
        (None, _to_faceshield, "'goggles', which is not a part of the faceshield.*task right"),
        (None, _unknown_site, r"grasp_events\[1\].site 'nose' is not a grasp site of the goggles"),
    ],
    ids=["parts-1e6-m", "flag-7", "unknown-channel", "stance-on-pedestal", "name-newline",
         "elbow-1e6-rad", "times-1e300", "header-task-changed", "unknown-site"],
)
def test_a_demonstration_file_that_cannot_be(demo_file, tmp_path, arrays, header, match):
    path = _rewrite(demo_file, tmp_path / "bad.npz", arrays, header)
    with pytest.raises(DoffsimError, match=match):
        load_demonstration(path)


def test_a_plan_file_with_an_impossible_robot_joint(tmp_path):
    path = save_plan(_plan(), tmp_path / "plan.npz")

    def far(entries):
        q = entries["robot_qpos"].copy()
        q[:, ROBOT_JOINTS.index("left_s1")] = 100.0
        entries["robot_qpos"] = q

    bad = _rewrite(path, tmp_path / "bad.npz", far)
    with pytest.raises(DoffsimError, match=r"robot_qpos\[0, 1\] \(left_s1, frame 0\) = 100.0"):
        load_plan(bad)


@pytest.mark.parametrize(
    ("numbers", "match"),
    [
        ({"scores": {"lambda": 0.0, "E_reba": 1.0, "E_rula": 1.0, "duration": 1.0, "MS": 2.0,
                     "S": 123.0}}, r"S = 123.0, but E_REBA \+ λ \+ 1/MS = 1.5"),
        ({"scores": {"lambda": 0.0, "E_reba": 1.0, "E_rula": 1.0, "duration": 1.0, "MS": 2.0,
                     "S": -5.0}}, "score must be a finite real number >= 0"),
        ({"checks": {"off_body": 3.0, "robot_penetration": 0.0}}, "off_body must be 1"),
    ],
    ids=["S-not-eq-5.19", "S-negative", "flag-3"],
)
def test_a_plan_file_with_impossible_numbers(tmp_path, numbers, match):
    path = save_plan(_plan(), tmp_path / "plan.npz")
    bad = _rewrite(path, tmp_path / "bad.npz", None, lambda header: header.update(numbers))
    with pytest.raises(DoffsimError, match=match):
        load_plan(bad)


def test_planning_a_demonstration_into_itself_is_refused(demo_file, tmp_path, capsys):
    path = tmp_path / "d.npz"
    path.write_bytes(demo_file.read_bytes())
    assert main(["plan", str(path), "--out", str(path)]) == 2
    assert "is the demonstration being planned" in capsys.readouterr().err
    assert path.read_bytes() == demo_file.read_bytes()


def test_an_output_link_is_written_through(demo, tmp_path):
    target = tmp_path / "real.npz"
    target.write_bytes(b"old")
    link = tmp_path / "link.npz"
    link.symlink_to(target)
    save_demonstration(demo, link)
    assert link.is_symlink() and load_demonstration(target).task == demo.task


def test_numpy_integers_are_counts():
    config = StudyConfig(subjects=np.int64(2), population=np.int32(4))
    assert type(config.subjects) is int and json.dumps(config.as_json())
    assert PlannerSettings(population=np.int64(4)).population == 4


def test_ranges_keep_their_tolerance():
    # A value just inside the tolerance loads; just beyond, it does not.
    hi = joint_limits()["left_elbow_flexion"][1]
    column = JOINTS.index("left_elbow_flexion")
    for excess, ok in ((HUMAN_RANGE_TOLERANCE["left_elbow_flexion"] - 1e-6, True),
                       (HUMAN_RANGE_TOLERANCE["left_elbow_flexion"] + 1e-6, False)):
        q = np.zeros((3, len(JOINTS)))
        q[:, column] = hi + excess
        if ok:
            _plan(human_qpos=q)
        else:
            with pytest.raises(DoffsimError, match="left_elbow_flexion"):
                _plan(human_qpos=q)


# Interrupts --------------------------------------------------------------------------
def test_ctrl_c_in_the_cli_is_one_line_and_exit_130(monkeypatch, capsys, tmp_path):
    from doffsim import cli

    def interrupted(*args, **kwargs):
        (tmp_path / "study" / "units").mkdir(parents=True)
        (tmp_path / "study" / "units" / "goggles__s01.json").write_text("{}")
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "run_study", interrupted)
    assert main(["experiment", "--subjects", "1", "--tasks", "goggles",
                 "--out", str(tmp_path / "study")]) == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "1 finished unit(s)" in err[0] and "--resume" in err[0]


@pytest.mark.skipif(not hasattr(signal, "SIGINT") or os.name != "posix", reason="POSIX signals")
@pytest.mark.parametrize("after", [1.0, 4.0])  # the workers still starting; at work
def test_ctrl_c_during_a_study_with_workers_prints_no_traceback(tmp_path, after):
    out = tmp_path / "study"
    command = [sys.executable, "-m", "doffsim.cli", "experiment", "--subjects", "2", "--tasks",
               "goggles", "--jobs", "2", "--no-record", "--population", "2", "--iterations", "1",
               "--out", str(out)]
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    # Ctrl-C's default action in the study, as in a terminal, even where the
    # tests run as a background job (which starts with SIGINT ignored).
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               start_new_session=True, env=env,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    while not (out / "config.json").exists() and time.monotonic() < deadline:
        time.sleep(0.2)
    time.sleep(after)  # the two workers are spawned and importing doffsim, or at work
    os.killpg(process.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the whole group
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    last = err.strip().splitlines()[-1]
    assert "interrupted" in last and f"--resume --out {out}" in last


def _public_functions():
    import inspect

    import doffsim

    for name in doffsim.__all__:
        obj = getattr(doffsim, name)
        if inspect.isfunction(obj):
            yield name, obj


@pytest.mark.parametrize("wrong", ["wrong", None], ids=["a-string", "none"])
@pytest.mark.parametrize(("name", "function"), list(_public_functions()),
                         ids=[n for n, _ in _public_functions()])
def test_every_public_function_says_what_it_takes(name, function, wrong):
    # Every required argument of the wrong type: a DoffsimError, never an
    # AttributeError or TypeError from inside numpy or MuJoCo.
    import inspect

    required = [p for p in inspect.signature(function).parameters.values()
                if p.default is p.empty and p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    with pytest.raises(DoffsimError):
        function(*[wrong] * max(1, len(required)))


# Found by a second hostile sweep ----------------------------------------------------
def _csv(tmp_path, text):
    path = tmp_path / "frames.csv"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda tmp: import_csv(_csv(tmp, "time\n0\n1\n"), "goggles", "p50-female",
                                (1.25, 0, math.pi), angle_unit=["rad"]), "angle_unit"),
        (lambda tmp: import_csv(None, "goggles", "p50-female", (1.25, 0, math.pi)),
         "path must be a str"),
        (lambda tmp: import_csv(_fifo(tmp), "goggles", "p50-female", (1.25, 0, math.pi)),
         "not a regular file"),
        (lambda tmp: import_csv("/dev/zero", "goggles", "p50-female", (1.25, 0, math.pi)),
         "not a regular file"),
        (lambda tmp: import_csv(_csv(tmp, '"ti\nme",x\n0,1\n'), "goggles", "p50-female",
                                (1.25, 0, math.pi)), r"'ti\\nme'"),
        (lambda tmp: import_csv(_csv(tmp, "time,root_x\n0,0\n\u0661,0\n"), "goggles",
                                "p50-female", (1.25, 0, math.pi)), "is not a finite number"),
    ],
    ids=["unit-list", "path-none", "fifo", "dev-zero", "newline-column", "arabic-digit"],
)
def test_bad_csv_imports(tmp_path, make, match):
    with pytest.raises(DoffsimError, match=match):
        make(tmp_path)


def _fifo(tmp_path):
    path = tmp_path / "fifo.csv"
    os.mkfifo(path)
    return path


def test_processing_refuses_segments_of_another_demonstration(demo):
    from doffsim.segment import segment_demonstration

    segments = segment_demonstration(demo)
    first = segments[0]
    for bad, match in (
        ([(1, 5)], "Segment"),
        ("ab", "sequence of Segment"),
        ((s for s in segments), "sequence of Segment"),
        ([first._replace(start_index=float(first.start_index))], "integer indices"),
        ([first, first], "more than once"),
        ([first._replace(start_time=99.0)], "another demonstration's segment"),
        ([first._replace(part="visor")], "visor"),
        ([first._replace(graspers=("robot/middle",))], "robot/middle"),
        ([first._replace(sites=("nose",))], "nose"),
    ):
        with pytest.raises(DoffsimError, match=match):
            process_demonstration(demo, segments=bad)


def test_planning_refuses_a_bad_segment_index_settings_or_pick(demo):
    processed = process_demonstration(demo)[0]
    for args, kwargs, match in (
        ((processed, 0, {"population": 2}), {}, "settings must be a PlannerSettings"),
        ((processed, -1), {}, "segment must be an integer"),
        ((processed, "a"), {}, "segment must be an integer"),
        ((processed, 0), {"pick": "worst"}, "pick must be one of best, ask"),
    ):
        with pytest.raises(DoffsimError, match=match):
            plan_segment(*args, **kwargs)
    with pytest.raises(DoffsimError, match="pick must be one of"):
        plan_demonstration(demo, pick="worst")
    for segment in ("a", None, math.inf, 1e300, -1):
        with pytest.raises(DoffsimError, match="segment must be an index"):
            _plan(segment=segment)


def test_a_huge_stance_grid_or_a_masked_array_is_refused():
    with pytest.raises(DoffsimError, match="at most 100000"):
        StanceGrid(np.linspace(0.5, 2, 1000), np.linspace(-1, 1, 1000), np.linspace(0, 6, 1000))
    with pytest.raises(DoffsimError, match="masked array"):
        _plan(times=np.ma.masked_array(np.arange(3) * 0.02, mask=[True, False, False]))
    with pytest.raises(DoffsimError, match=r"array of shape \(3, 1\)"):
        Stance.parse(np.array([[0.9], [0.0], [3.14]]))
