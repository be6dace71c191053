"""Running a study: its units, locally or in worker processes, written as they finish; resuming.

A unit of work is one (item, subject) (:func:`doffsim.study.unit.run_unit`).
Each finished unit is written at once, atomically, to
``<out>/units/<item>__<subject>.json``; ``scores.csv`` is rebuilt from the
unit files after every unit, so a killed run loses at most the units in
flight, and ``resume=True`` skips the finished ones. Every random choice
flows from the study seed, so the same configuration gives the same
``scores.csv`` byte for byte, in any order and with any number of jobs.
"""

from __future__ import annotations

import importlib.metadata as md
import json
import multiprocessing
import os
import secrets
from collections.abc import Callable
from pathlib import Path

from doffsim.demo.subjects import simulated_subjects
from doffsim.errors import DoffsimError, InvalidValueError
from doffsim.paths import write_text_atomically
from doffsim.study import report
from doffsim.study.config import UNIT_SECONDS, StudyConfig
from doffsim.study.recordings import merge_recordings
from doffsim.study.rows import StudyRow, unit_path, write_scores, write_unit
from doffsim.study.unit import run_unit


def _versions() -> dict[str, str]:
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


def _work(args: tuple) -> tuple[str, str, list[StudyRow] | str]:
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
            write_scores(out, config.tasks, names)
        if bar is not None:
            bar.update(1)

    if jobs == 1:
        for args in todo:
            finished(_work(args))
    else:
        with multiprocessing.get_context("spawn").Pool(jobs) as pool:
            for result in pool.imap_unordered(_work, todo):
                finished(result)
    if bar is not None:
        bar.close()
    scores = write_scores(out, config.tasks, names)
    if failures:
        write_text_atomically(out / "failures.txt", "\n".join(failures) + "\n")
    report.write_report(out, config)
    if recordings is not None:
        merge_recordings(recordings, out, config.tasks)
    return scores
