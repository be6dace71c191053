"""One unit of the study: one subject and one item, every condition, as typed rows.

:func:`run_unit` makes the run's :class:`~doffsim.context.RunContext`,
generates the subject's unassisted demonstration, scores it, processes it,
plans both assisted variants of its first manipulation segment (the
item's removal; later segments would start from its end state), each
executed as the whole assisted procedure (the person's own steps, then the
robot's segment) and returns the rows of ``scores.csv``: unassisted, each
variant, and the compared ``assisted`` one
(:func:`doffsim.study.rows.choose_assisted`). Every row is scored over
the same span (:mod:`doffsim.study.scope`).
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import NamedTuple

from doffsim.context import RunContext
from doffsim.demo.generate import generate_demonstration
from doffsim.demo.types import Demonstration, Subject
from doffsim.errors import DoffsimError
from doffsim.metrics.depth_sensor import depth_sensor
from doffsim.planner import PlannerSettings, plan_segment
from doffsim.process.person_steps import PersonSteps, person_steps
from doffsim.process.processed import ProcessedSegment, process_demonstration
from doffsim.segment import segment_demonstration
from doffsim.study.config import NO_SUPPORT, StudyConfig
from doffsim.study.recordings import record_demonstration, record_execution, write_video
from doffsim.study.rows import StudyRow, choose_assisted
from doffsim.study.scope import score_demonstration, score_procedure


class EventCounts(NamedTuple):
    """A trial's behaviour events (``doffsim.demo.behaviour``) as ``scores.csv`` counts them.

    Attributes:
        face_touches: Face touches that reached the face.
        adjustments: Adjustments made.
        slips: Grips that slipped and were taken again.
    """

    face_touches: int
    adjustments: int
    slips: int


def demonstration_events(demo: Demonstration, until: float = math.inf) -> EventCounts:
    """The demonstration's events that ended by ``until`` [s, its clock] (default all)."""
    return EventCounts(sum(t.reached and t.end <= until for t in demo.face_touches),
                       sum(a.reached and a.end <= until for a in demo.adjustments),
                       sum(sl.time <= until for sl in demo.slips))


def replayed_events(demo: Demonstration, steps: PersonSteps | None) -> EventCounts | None:
    """The demonstration's events an assisted trial replays in the person's own steps.

    The own steps (the coverall's unzipping) are the frames of ``demo``, the
    demonstration they were cut from (:func:`told_person_steps`: without the
    touches the person held back when told not to touch the face), replayed
    as servo targets, its events included; the rest of an assisted trial
    simulates none yet, so a trial without own steps has None (not
    simulated), not 0.
    """
    if steps is None:
        return None
    return demonstration_events(demo, steps.demo_end)


def told_person_steps(task: str, subject: Subject, demo: Demonstration,
                      processed: ProcessedSegment,
                      context: RunContext) -> tuple[PersonSteps | None, Demonstration, str]:
    """The own steps of the assisted person, who was told not to touch the face.

    The thesis told its assisted subjects so. Where the demonstration's own
    steps hold a touch the subject holds back when told
    (:attr:`doffsim.demo.behaviour.FaceTouch.held_back`), the subject's
    demonstration is made again without those touches (the same script,
    seed and other events, in the physics) and the own steps are cut from
    it before the same phase; otherwise they are ``processed``'s.

    Returns:
        The steps, the demonstration they come from and a note (empty, or
        why the steps are the demonstration's own: the told one failed or
        lost the phase).
    """
    steps = processed.person_steps
    if steps is None or not any(t.held_back and t.start <= steps.demo_end
                                for t in demo.face_touches):
        return steps, demo, ""
    told_subject = replace(subject, behaviour=subject.behaviour.told_not_to_touch())
    try:
        told = generate_demonstration(task, told_subject, context=context)
    except DoffsimError as exc:
        return steps, demo, f"own steps with the held-back touches: told demonstration: {exc}"
    segments = segment_demonstration(told)
    here = processed.segment
    if not segments or (segments[0].part, segments[0].graspers) != (here.part, here.graspers):
        return steps, demo, ("own steps with the held-back touches: told demonstration lost "
                             "the phase")
    return person_steps(told, segments[0]), told, ""


def run_unit(config: StudyConfig, task: str, index: int, recordings: Path | None,
             videos: Path | None = None) -> list[StudyRow]:
    """Every condition of one subject and item: the rows of ``scores.csv``.

    The unit's scenes, IK and maps live in one context, made here and
    dropped at the end.

    Args:
        config: The study.
        task: The item.
        index: The subject's place in the study's population.
        recordings: Folder for each condition's Rerun recording, or None.
        videos: With it, the first subject's unassisted demonstration and
            chosen assisted execution are rendered side by side to
            ``videos/<item>.mp4``.
    """
    context = RunContext()
    subject = config.subject(index)
    name = subject.name
    demo = generate_demonstration(task, subject, context=context)
    technique = demo.technique
    sensor = depth_sensor(config.sensor)
    rows = [StudyRow.scored(task, name, "unassisted", "",
                            score_demonstration(demo, config.eps_d, config.eps_e, context, sensor,
                                                config.sensor_seed(task, index, "unassisted")),
                            feasible=True, stance=demo.stance, technique=technique,
                            **demonstration_events(demo)._asdict())]
    variants = tuple(v for v in ("transfer", "support")
                     if not (v == "support" and task in NO_SUPPORT))
    settings = PlannerSettings(variants=variants, population=config.population,
                               iterations=config.iterations, seed=config.seed, nthread=1,
                               style_noise=True, eps_d=config.eps_d, eps_e=config.eps_e,
                               grid=config.grid())
    processed = process_demonstration(demo, context=context)
    told_note = ""
    if processed:  # the assisted person's own steps, told not to touch the face
        steps, told, told_note = told_person_steps(task, subject, demo, processed[0], context)
        processed = (replace(processed[0], person_steps=steps), *processed[1:])
        replayed = replayed_events(told, steps)
    else:
        replayed = None
    replayed_counts = dict.fromkeys(EventCounts._fields) if replayed is None else (
        replayed._asdict())
    best: dict[str, tuple] = {}
    notes: dict[str, str] = {}
    if not processed:
        notes = dict.fromkeys(variants, "the demonstration has no manipulation segment")
    else:
        result = plan_segment(processed[0], 0, settings, pick="best", context=context)
        notes.update(result.failures)
        for scored, execution in zip(result.candidates, result.executions, strict=True):
            best[scored.variant] = (scored, execution)
            if recordings is not None:
                record_execution(recordings / f"{task}__{name}__{scored.variant}.rrd",
                                 execution, scored, config.eps_d)
        if len(processed) > 1:
            for v in variants:
                notes[v] = (notes.get(v, "") + f" planned segment 0 of {len(processed)}").strip()
        if told_note:
            for v in variants:
                notes[v] = f"{notes.get(v, '')} {told_note}".strip()
    if recordings is not None:
        record_demonstration(recordings / f"{task}__{name}__unassisted.rrd", demo, processed,
                             config.eps_d, context)
    for variant in ("transfer", "support"):
        condition = f"assisted_{variant}"
        if variant not in variants:
            rows.append(StudyRow(task, name, condition, variant, technique, feasible=False,
                                 note="not planned for this item (thesis Table 7.1)"))
        elif variant not in best:
            rows.append(StudyRow(task, name, condition, variant, technique, feasible=False,
                                 note=notes.get(variant, "no plan")))
        else:
            plan, execution = best[variant]
            trial = score_procedure(execution, config.eps_d, config.eps_e, sensor,
                                    config.sensor_seed(task, index, condition))
            rows.append(StudyRow.scored(
                task, name, condition, variant, trial, plan.scores, feasible=plan.feasible,
                robot_penetration=execution.robot_penetration, stance=plan.stance,
                technique=technique, **replayed_counts, note=notes.get(variant, "")))
    chosen = choose_assisted(rows[1:])
    if chosen is not None:
        rows.append(chosen.as_assisted())
        if videos is not None and index == 0:
            write_video(videos / f"{task}.mp4", demo, chosen.variant, best[chosen.variant][1],
                        context)
    else:
        rows.append(StudyRow(task, name, "assisted", "", technique, feasible=False,
                             note="no assisted variant produced a plan"))
    return rows
