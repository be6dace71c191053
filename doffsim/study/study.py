"""The study: unassisted against robot-assisted doffing, for simulated subjects and items.

For each simulated subject (``doffsim.demo.subjects.simulated_subjects``)
and item: generate the unassisted demonstration, plan the assisted variants
from it (``doffsim.planner``), execute every condition in the full
simulation (the assisted person follows the expected motion with the
subject's own tremor) and score λ, E (REBA and RULA), duration, MS and S.
As in the thesis (§7.0.2), per subject and item the assisted variant with
the lower λ is the one compared (ties: the lower S), among the feasible
plans that took the item off safely where there are any
(:func:`choose_assisted`).

A unit of work is one (item, subject). Each finished unit is written at
once, atomically, to ``<out>/units/<item>__<subject>.json``; ``scores.csv``
is rebuilt from the unit files after every unit, so a killed run loses at
most the units in flight, and ``resume=True`` skips the finished ones.
Every random choice flows from the study seed, so the same configuration
gives the same ``scores.csv`` byte for byte.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import os
import secrets
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from doffsim.errors import DoffsimError, InvalidValueError, unknown_name
from doffsim.paths import write_text_atomically
from doffsim.ppe import PPE_ITEMS
from doffsim.scene.build import reuse_scenes

#: Conditions of the study, one row each per subject and item.
CONDITIONS = ("unassisted", "assisted_transfer", "assisted_support", "assisted")
#: Columns of ``scores.csv``.
COLUMNS = (
    "task", "subject", "condition", "variant", "lambda", "effort_reba", "effort_rula",
    "duration_s", "manipulability", "score", "feasible", "off_body", "safe",
    "robot_penetration_m", "stance_x", "stance_y", "stance_theta", "note",
)
#: Items whose support variant the thesis does not plan (Table 7.1: the
#: coverall comes off by transfer motions only).
NO_SUPPORT = ("coverall",)
UNIT_SCHEMA = 1
#: The study's default stance grid [m, m, rad]: a 3 × 3 neighbourhood in
#: front of Baxter, facing it; coarser than the planner's default
#: (``doffsim.pipelines.transfer.planning_grid``) so that a 10-subject study
#: stays within minutes.
STUDY_XS = (0.8, 0.9, 1.0)
STUDY_YS = (-0.15, 0.0, 0.15)
STUDY_THETAS = (math.pi,)
#: Rough wall time of one unit per item [s] (``benchmarks/run.py``,
#: ``plan_seconds_<item>``, 2 cores). Only the order of the work uses it:
#: the longest units go first, so no worker is left with a long unit while
#: the other one idles at the end (results do not depend on the order).
UNIT_SECONDS = {"hood": 41.0, "coverall": 38.0, "faceshield": 17.0, "apron": 17.0,
                "goggles": 14.0}


@dataclass(frozen=True)
class StudyConfig:
    """Every parameter of a study run (written to ``config.json``).

    Attributes:
        subjects: Number of simulated subjects.
        tasks: Items, in the order of the tables.
        seed: Population and optimiser seed.
        eps_d: Hands-to-face margin ε_d [m] (thesis 0.1).
        eps_e: Acceptable effort score ε_e (thesis 7).
        population: CEM candidates per iteration.
        iterations: CEM iterations.
        record: Write Rerun recordings.
        stance_xs: Stance grid x values [m] (both pipelines search it).
        stance_ys: Stance grid y values [m].
        stance_thetas: Stance grid yaws [rad].
    """

    subjects: int = 10
    tasks: tuple[str, ...] = PPE_ITEMS
    seed: int = 0
    eps_d: float = 0.1
    eps_e: float = 7.0
    population: int = 16
    iterations: int = 4
    record: bool = True
    stance_xs: tuple[float, ...] = STUDY_XS
    stance_ys: tuple[float, ...] = STUDY_YS
    stance_thetas: tuple[float, ...] = STUDY_THETAS

    def __post_init__(self) -> None:
        object.__setattr__(self, "tasks", tuple(self.tasks))
        for name in ("stance_xs", "stance_ys", "stance_thetas"):
            object.__setattr__(self, name, tuple(float(v) for v in getattr(self, name)))
        for task in self.tasks:
            if task not in PPE_ITEMS:
                raise unknown_name("PPE item", task, PPE_ITEMS)
        if not self.tasks:
            raise InvalidValueError("tasks must name at least one item")
        if len(set(self.tasks)) != len(self.tasks):
            raise InvalidValueError(f"tasks must not repeat; got {self.tasks}")
        for name in ("subjects", "seed", "population", "iterations"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < (
                    0 if name == "seed" else 1):
                raise InvalidValueError(f"{name} must be an integer >= "
                                        f"{0 if name == 'seed' else 1}; got {value!r}")
        for name in ("eps_d", "eps_e"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise InvalidValueError(f"{name} must be a finite number >= 0; got {value!r}")

    def as_json(self) -> dict:
        """The configuration as a JSON object."""
        out = dataclasses.asdict(self)
        for name in ("tasks", "stance_xs", "stance_ys", "stance_thetas"):
            out[name] = list(getattr(self, name))
        return out

    def grid(self):
        """The stance grid both pipelines search (a ``StanceGrid``)."""
        from doffsim.ik.stance_grid import StanceGrid

        return StanceGrid(self.stance_xs, self.stance_ys, self.stance_thetas)


def _number(value: float | None) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return ""
    return repr(round(float(value), 10))


def _row(task: str, subject: str, condition: str, variant: str, scores=None, **extra) -> dict:
    scores = scores or {}
    row = dict.fromkeys(COLUMNS, "")
    row.update(task=task, subject=subject, condition=condition, variant=variant)
    for column, key in (("lambda", "lambda"), ("effort_reba", "E_reba"),
                        ("effort_rula", "E_rula"), ("duration_s", "duration"),
                        ("manipulability", "MS"), ("score", "S")):
        row[column] = _number(scores.get(key))
    for key, value in extra.items():
        row[key] = value if isinstance(value, str) else _number(value)
    return row


def _flag(value: bool) -> str:
    return "true" if value else "false"


def choose_assisted(rows: Sequence[dict]) -> dict | None:
    """The assisted variant compared against the unassisted one, among rows of ``scores.csv``.

    The lower λ (thesis §7.0.2; ties: the lower S), among the feasible plans
    that took the item off safely where there are any, then among the plans
    that took it off safely, then among all scored ones (``Plan.feasible``:
    the pipeline's checks before execution; ``safe`` and ``off_body``: the
    execution's).

    Returns:
        The chosen row, or None if no row has a λ (no variant was executed).
    """
    def took_off(r: dict) -> bool:
        return r["off_body"] == "true" and r["safe"] == "true"

    scored = [r for r in rows if r["lambda"] != ""]
    if not scored:
        return None
    return min(scored, key=lambda r: (not (took_off(r) and r["feasible"] == "true"),
                                      not took_off(r), float(r["lambda"]),
                                      float(r["score"]) if r["score"] else math.inf))


def unassisted_scores(demo, eps_d: float, eps_e: float) -> dict[str, float]:
    """λ, E_REBA, E_RULA and the duration of a demonstration, in its own scene."""
    from doffsim.metrics.scene_metrics import (
        efforts_from_trajectory,
        hands_to_face_from_trajectory,
    )
    from doffsim.scene.build import build_scene

    model, handle = build_scene(demo.subject.anthropometry, demo.stance, ppe=demo.task)
    q = demo.full_qpos()
    efforts = efforts_from_trajectory(model, handle, demo.times, q, eps_e=eps_e)
    return {
        "lambda": hands_to_face_from_trajectory(model, handle, demo.times, q, eps_d=eps_d),
        "E_reba": efforts["reba"],
        "E_rula": efforts["rula"],
        "duration": demo.duration,
    }


@reuse_scenes()  # the unit's conditions build the same few scenes a dozen times
def run_unit(config: StudyConfig, task: str, index: int, recordings: Path | None,
             videos: Path | None = None) -> list[dict]:
    """Every condition of one subject and item: the rows of ``scores.csv``.

    With ``videos``, the first subject's unassisted demonstration and chosen
    assisted execution are also rendered side by side to ``videos/<item>.mp4``.
    """
    from doffsim.demo.generate import generate_demonstration
    from doffsim.demo.subjects import simulated_subjects
    from doffsim.planner import PlannerSettings, plan_segment
    from doffsim.process.processed import process_demonstration

    subject = simulated_subjects(config.subjects, config.seed)[index]
    name = subject.name
    demo = generate_demonstration(task, subject)
    unassisted = unassisted_scores(demo, config.eps_d, config.eps_e)
    off = not bool(demo.ppe_state["on_body"][-1]) if "on_body" in demo.ppe_state else ""
    rows = [_row(task, name, "unassisted", "", unassisted, feasible="true",
                 off_body=_flag(off) if off != "" else "", safe="true",
                 stance_x=demo.stance.x, stance_y=demo.stance.y, stance_theta=demo.stance.theta)]
    variants = tuple(v for v in ("transfer", "support")
                     if not (v == "support" and task in NO_SUPPORT))
    settings = PlannerSettings(variants=variants, population=config.population,
                               iterations=config.iterations, seed=config.seed, nthread=1,
                               style_noise=True, eps_d=config.eps_d, eps_e=config.eps_e,
                               grid=config.grid())
    processed = process_demonstration(demo)
    best: dict[str, tuple] = {}
    notes: dict[str, str] = {}
    if not processed:
        notes = dict.fromkeys(variants, "the demonstration has no manipulation segment")
    else:
        # The assisted procedure plans the first manipulation segment (the
        # item's removal); later segments would start from its end state.
        result = plan_segment(demo, processed[0], 0, settings, pick="best")
        notes.update(result.failures)
        for scored, execution in zip(result.candidates, result.executions, strict=True):
            best[scored.variant] = (scored, dict(scored.scores), execution)
            if recordings is not None:
                _record(recordings / f"{task}__{name}__{scored.variant}.rrd", execution, scored,
                        config.eps_d)
        if len(processed) > 1:
            for v in variants:
                notes[v] = (notes.get(v, "") + f" planned segment 0 of {len(processed)}").strip()
    if recordings is not None:
        _record_demo(recordings / f"{task}__{name}__unassisted.rrd", demo, processed,
                     config.eps_d)
    for variant in ("transfer", "support"):
        condition = f"assisted_{variant}"
        if variant not in variants:
            rows.append(_row(task, name, condition, variant, feasible="false",
                             note="not planned for this item (thesis Table 7.1)"))
        elif variant not in best:
            rows.append(_row(task, name, condition, variant, feasible="false",
                             note=notes.get(variant, "no plan")))
        else:
            plan, scores, execution = best[variant]
            rows.append(_row(task, name, condition, variant, scores,
                             feasible=_flag(plan.feasible),
                             off_body=_flag(execution.off_body), safe=_flag(plan.safe),
                             robot_penetration_m=execution.robot_penetration,
                             stance_x=plan.stance.x, stance_y=plan.stance.y,
                             stance_theta=plan.stance.theta, note=notes.get(variant, "")))
    chosen = choose_assisted(rows[1:])
    if chosen is not None:
        rows.append({**chosen, "condition": "assisted"})
        if videos is not None and index == 0:
            _write_video(videos / f"{task}.mp4", demo, chosen["variant"],
                         best[chosen["variant"]][2])
    else:
        rows.append(_row(task, name, "assisted", "", feasible="false",
                         note="no assisted variant produced a plan"))
    return rows


def record_condition(path: Path, model, handle, times, qpos, *, eps_d: float,
                     markers: dict, stance, part_poses=None) -> Path:
    """One condition as a Rerun recording.

    The scene over time, λ's face distance and the REBA score as series, ε_d
    as a reference line, event markers and the stance.

    Args:
        path: The ``.rrd`` file.
        model: The scene.
        handle: Its handle.
        times: Frame times [s] (n,).
        qpos: Configurations (n, nq).
        eps_d: ε_d [m], drawn as a reference line.
        markers: Name -> (times, labels).
        stance: The person's stance.
        part_poses: ``(body ids, (n, k, 4, 4))`` world poses of PPE parts
            that ``qpos`` does not place (a demonstration's), or None.
    """
    from doffsim.metrics.scene_metrics import effort_series, hands_to_face_series
    from doffsim.viz.record import SceneRecorder

    face = hands_to_face_series(model, handle, times, qpos)
    reba = effort_series(model, handle, times, qpos, "reba")
    with SceneRecorder(model, path, recording_id=path.stem) as recorder:
        recorder.log_frames(times, qpos)
        if part_poses is not None:
            recorder.log_body_poses(times, *part_poses)
        recorder.log_series("hands_to_face/distance", face.times, face.values)
        recorder.log_reference_line("hands_to_face/epsilon_d", eps_d, times=face.times)
        recorder.log_series("effort/reba", reba.times, reba.values)
        for name, (t, labels) in markers.items():
            if len(t):
                recorder.log_markers(name, t, labels)
        recorder.log_stance(stance)
    return path


def _record(path: Path, execution, plan, eps_d: float) -> None:
    markers = {}
    for grasper in sorted({e.grasper for e in plan.events}):
        events = [e for e in plan.events if e.grasper == grasper]
        markers[f"events/{grasper.replace('/', '_')}"] = (
            [e.time for e in events], [f"{e.action} {e.site}" for e in events])
    n = execution.plan_frames
    record_condition(path, execution.model, execution.handle, execution.times[:n],
                     execution.qpos[:n], eps_d=eps_d, markers=markers, stance=plan.stance)


def _record_demo(path: Path, demo, processed, eps_d: float) -> None:
    from doffsim.demo.replay import demonstration_scene

    model, handle, qpos, bodies = demonstration_scene(demo)
    markers = {"events/grasps": ([e.time for e in demo.grasp_events],
                                 [f"{e.grasper} {e.action} {e.site}" for e in demo.grasp_events])}
    seg_t, seg_l = [], []
    for k, p in enumerate(processed):
        seg_t += [p.segment.start_time, float(p.times[p.changepoint]), p.segment.end_time]
        seg_l += [f"segment {k} start", f"segment {k} changepoint", f"segment {k} end"]
    order = np.argsort(seg_t, kind="stable")
    markers["segments"] = ([seg_t[i] for i in order], [seg_l[i] for i in order])
    record_condition(path, model, handle, demo.times, qpos, eps_d=eps_d, markers=markers,
                     stance=demo.stance, part_poses=(bodies, demo.part_poses))


def _write_video(path: Path, demo, variant: str, execution) -> None:
    from doffsim.viz.video import demonstration_clip, execution_clip, write_side_by_side

    try:
        write_side_by_side(path, [demonstration_clip(demo, f"{demo.task}: unassisted"),
                                  execution_clip(execution, f"assisted ({variant})")])
    except DoffsimError as exc:  # a missing GL context must not cost the scores
        print(f"doffsim: no video for {demo.task}: {exc}", file=sys.stderr)


# Files ------------------------------------------------------------------------------
def unit_path(out: Path, task: str, subject: str) -> Path:
    """Where one unit's rows are kept."""
    return out / "units" / f"{task}__{subject}.json"


def write_unit(out: Path, task: str, subject: str, rows: list[dict]) -> Path:
    """Writes one unit's rows atomically."""
    path = unit_path(out, task, subject)
    write_text_atomically(path, json.dumps({"schema": UNIT_SCHEMA, "rows": rows}, indent=1))
    return path


def read_unit(path: Path) -> list[dict]:
    """Rows of a unit file (checked)."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise InvalidValueError(f"unit file {path} cannot be read: {exc}") from exc
    rows = data.get("rows") if isinstance(data, dict) else None
    if data.get("schema") != UNIT_SCHEMA or not isinstance(rows, list) or any(
            not isinstance(r, dict) or set(r) != set(COLUMNS) for r in rows):
        raise InvalidValueError(f"unit file {path} is not a doffsim study unit (schema "
                                f"{UNIT_SCHEMA}, rows with the columns of scores.csv)")
    return rows


def write_scores(out: Path, config: StudyConfig, subjects: Sequence[str]) -> Path:
    """Rebuilds ``scores.csv`` from the finished units, in table order, atomically."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    for task in config.tasks:
        for subject in subjects:
            path = unit_path(out, task, subject)
            if path.exists():
                writer.writerows(read_unit(path))
    path = out / "scores.csv"
    write_text_atomically(path, buffer.getvalue())
    return path


def _versions() -> dict[str, str]:
    import importlib.metadata as md

    out = {}
    for package in ("doffsim", "mujoco", "mink", "numpy", "scipy", "dm-control", "rerun-sdk",
                    "coacd", "trimesh"):
        try:
            out[package] = md.version(package)
        except md.PackageNotFoundError:
            out[package] = "not installed"
    return out


def _check_config(out: Path, config: StudyConfig, resume: bool) -> None:
    path = out / "config.json"
    if path.exists():
        previous = json.loads(path.read_text(encoding="utf-8")).get("study")
        if previous != config.as_json():
            if resume:
                raise InvalidValueError(
                    f"--resume: {out} holds a study with other settings ({previous}); use the "
                    "same options or another --out")
            raise InvalidValueError(f"{out} already holds a study; pass --resume to continue "
                                    "it or choose another --out")
        if not resume and any((out / "units").glob("*.json")):
            raise InvalidValueError(f"{out} already holds results; pass --resume to continue")
    payload = {"study": config.as_json(), "versions": _versions(),
               "planner": "doffsim.planner (transfer and support pipelines)"}
    write_text_atomically(path, json.dumps(payload, indent=1, sort_keys=True))


def _work(args: tuple) -> tuple[str, str, list[dict] | str]:
    config, task, index, name, recordings, videos = args
    try:
        return task, name, run_unit(config, task, index, recordings, videos)
    except DoffsimError as exc:
        return task, name, f"{type(exc).__name__}: {exc}"


def run_study(
    config: StudyConfig,
    out: str | os.PathLike[str],
    jobs: int = 1,
    resume: bool = False,
    progress: Callable | None = None,
    video: bool = False,
) -> Path:
    """Runs (or resumes) a study; returns ``<out>/scores.csv``.

    Args:
        config: The study.
        out: Output folder (created).
        jobs: Local worker processes.
        resume: Skip the units already written under ``out``.
        progress: ``progress(total, initial)`` -> an object with ``update(n)``
            and ``close()`` (e.g. ``tqdm``), or None.
        video: Also render ``videos/<item>.mp4`` per item (the first subject,
            unassisted and the chosen assisted variant side by side).

    Raises:
        InvalidValueError: For a folder holding another study, or bad ``jobs``.
    """
    from doffsim.demo.subjects import simulated_subjects

    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise InvalidValueError(f"jobs must be an integer >= 1; got {jobs!r}")
    out = Path(out)
    recordings = out / "recordings" if config.record else None
    try:
        (out / "units").mkdir(parents=True, exist_ok=True)
        if recordings is not None:
            recordings.mkdir(exist_ok=True)
        probe = out / f".write-test.{secrets.token_hex(4)}"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise InvalidValueError(f"cannot write the study's results to {out}: {exc}") from exc
    _check_config(out, config, resume)
    names = [s.name for s in simulated_subjects(config.subjects, config.seed)]
    videos = out / "videos" if video else None
    todo = [(config, task, i, name, recordings, videos) for task in config.tasks
            for i, name in enumerate(names) if not unit_path(out, task, name).exists()]
    # Longest first (stable: table order among equals).
    todo.sort(key=lambda args: -UNIT_SECONDS.get(args[1], 0.0))
    total = len(config.tasks) * len(names)
    bar = progress(total, total - len(todo)) if progress else None
    failures = []

    def finished(result) -> None:
        task, name, rows = result
        if isinstance(rows, str):
            failures.append(f"{task} {name}: {rows}")
        else:
            write_unit(out, task, name, rows)
            write_scores(out, config, names)
        if bar is not None:
            bar.update(1)

    if jobs == 1:
        for args in todo:
            finished(_work(args))
    else:
        import multiprocessing

        with multiprocessing.get_context("spawn").Pool(jobs) as pool:
            for result in pool.imap_unordered(_work, todo):
                finished(result)
    if bar is not None:
        bar.close()
    scores = write_scores(out, config, names)
    if failures:
        write_text_atomically(out / "failures.txt", "\n".join(failures) + "\n")
    from doffsim.study.report import write_report

    write_report(out, config)
    if recordings is not None:
        merge_recordings(recordings, out, config.tasks)
    return scores


def merge_recordings(recordings: Path, out: Path, tasks: Sequence[str]) -> list[Path]:
    """One ``<item>.rrd`` per item holding every subject and condition as its own recording."""
    import subprocess
    import sys

    merged = []
    for task in tasks:
        parts = sorted(recordings.glob(f"{task}__*.rrd"))
        if not parts:
            continue
        target = out / f"{task}.rrd"
        tmp = target.with_name(f".{target.name}.{secrets.token_hex(6)}.tmp")
        with open(tmp, "wb") as f:
            done = subprocess.run([sys.executable, "-m", "rerun", "rrd", "merge",
                                   *map(str, parts)], stdout=f, stderr=subprocess.PIPE)
        if done.returncode != 0:
            tmp.unlink()
            raise DoffsimError(f"merging the {task} recordings failed: "
                               f"{done.stderr.decode(errors='replace')[-500:]}")
        os.replace(tmp, target)
        merged.append(target)
    return merged
