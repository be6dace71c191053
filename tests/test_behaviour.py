"""The behaviour model: rates from the data file, techniques and face touches drawn and executed."""

import dataclasses
import itertools
import math

import mujoco
import numpy as np
import pytest

from doffsim.demo.behaviour import (
    TOUCH_HORIZON,
    Behaviour,
    FaceTouch,
    ItemBehaviour,
    behaviour_for_study,
    behaviour_from_json,
    behaviour_to_json,
    draw_behaviour,
    draw_item_behaviour,
)
from doffsim.demo.behaviour_rates import (
    COLUMNS,
    FACE_REGIONS,
    default_rates_path,
    load_behaviour_rates,
)
from doffsim.demo.generate import generate_demonstration, run_script
from doffsim.demo.io import load_demonstration, save_demonstration
from doffsim.demo.scripts import TECHNIQUE_SCRIPTS, script_for
from doffsim.demo.subjects import simulated_subjects, subject_from_name
from doffsim.demo.techniques import CLEAN_TECHNIQUES, TECHNIQUES, parse_techniques
from doffsim.errors import DoffsimError, InvalidValueError, UnknownNameError
from doffsim.human.model import build_human
from doffsim.ppe import PPE_ITEMS
from doffsim.study.config import StudyConfig


@pytest.fixture(scope="module")
def rates():
    return load_behaviour_rates()


def test_the_file_has_every_scripted_technique_and_a_source_for_every_row(rates):
    assert set(rates.techniques) == set(PPE_ITEMS)
    for item, names in TECHNIQUES.items():
        assert tuple(rates.techniques[item]) == names
        assert math.isclose(sum(rates.techniques[item].values()), 1.0, abs_tol=1e-9)
    assert {i: tuple(s) for i, s in TECHNIQUE_SCRIPTS.items()} == dict(TECHNIQUES)
    for (kind, _, name), (status, source) in rates.sources.items():
        assert status in ("measured", "derived", "assumption") and source.strip(), (kind, name)
    # Kwok et al. 2015: 23 touches an hour, 44 % of them on a mucous membrane.
    assert rates.face_touch_rate == pytest.approx(23.0 / 3600.0)
    assert rates.regions["mouth"] + rates.regions["nose"] + rates.regions["eyes"] == (
        pytest.approx(0.44))


def _write(tmp_path, rows):
    path = tmp_path / "behaviour.csv"
    text = default_rates_path().read_text().splitlines()
    path.write_text("\n".join([text[0], *rows(text[1:])]) + "\n")
    return path


@pytest.mark.parametrize(("rows", "match"), [
    (lambda rows: [r.replace("goggles,front_grab,0.2", "goggles,front_grab,0.3") for r in rows],
     "sum to 1.1"),
    (lambda rows: [r.replace("goggles,front_grab", "goggles,backflip") for r in rows],
     "backflip"),
    (lambda rows: [r for r in rows if ",faceshield,front_grab," not in r], "front_grab"),
    (lambda rows: [r.replace(",measured,", ",guessed,", 1) for r in rows], "guessed"),
    (lambda rows: [r.replace("23.0,per_hour", "nan,per_hour") for r in rows], "finite"),
    (lambda rows: [r.replace("23.0,per_hour", "23.0,per_minute") for r in rows], "per_minute"),
    (lambda rows: [r.replace(",0.56,fraction,", ",0.66,fraction,") for r in rows], "sum to"),
    (lambda rows: [*rows, rows[0]], "twice"),
    (lambda rows: [rows[0].rsplit(",", 1)[0] + ","], "source"),
    (lambda rows: [r for r in rows if not r.startswith("adjustment,*,window")], "window"),
    (lambda rows: [r for r in rows if not r.startswith("slip,*,pause")], "pause"),
    (lambda rows: [r.replace("adjustment,goggles,", "adjustment,faceshield,") for r in rows],
     "faceshield/probability"),
])
def test_a_bad_rates_file_is_refused_naming_the_problem(tmp_path, rows, match):
    with pytest.raises(DoffsimError, match=match):
        load_behaviour_rates(_write(tmp_path, rows))


def test_a_rates_file_with_other_columns_is_refused(tmp_path):
    path = tmp_path / "behaviour.csv"
    path.write_text("kind,item,name,value\n")
    with pytest.raises(InvalidValueError, match=", ".join(COLUMNS)):
        load_behaviour_rates(path)


def test_technique_frequencies_over_2000_subjects_match_the_file(rates):
    """Each technique's share within 4 binomial standard deviations of its probability."""
    n = 2000
    for item in PPE_ITEMS:
        drawn = [draw_item_behaviour(seed, item, rates).technique for seed in range(n)]
        for technique, p in rates.techniques[item].items():
            share = drawn.count(technique) / n
            assert abs(share - p) <= 4.0 * math.sqrt(p * (1 - p) / n) + 1e-12, (item, technique)


def test_face_touches_are_a_poisson_process_with_the_files_rate_and_regions(rates):
    n = 2000
    draws = [draw_item_behaviour(seed, "goggles", rates).face_touches for seed in range(n)]
    counts = np.array([len(d) for d in draws])
    mean = rates.face_touch_rate * TOUCH_HORIZON  # 1.92 touches in 300 s
    assert abs(counts.mean() - mean) <= 4.0 * math.sqrt(mean / n)
    assert abs(counts.var() - mean) <= 0.15 * mean  # a Poisson count: variance = mean
    touches = [t for d in draws for t in d]
    for region in FACE_REGIONS:
        p = rates.regions[region]
        share = sum(t.region == region for t in touches) / len(touches)
        assert abs(share - p) <= 4.0 * math.sqrt(p * (1 - p) / len(touches)), region
    assert all(0 < t.time <= TOUCH_HORIZON for t in touches)
    assert all(b.time >= a.time for d in draws for a, b in itertools.pairwise(d))


def test_the_touches_held_back_when_told_are_a_thinning_of_the_drawn_ones(rates):
    """Each touch held back with probability 1 - kept_when_told; the rest of the draw unchanged."""
    n = 2000
    touches = [t for seed in range(n) for t in draw_item_behaviour(seed, "apron", rates)
               .face_touches]
    p = 1.0 - rates.kept_when_told
    share = sum(t.held_back for t in touches) / len(touches)
    assert abs(share - p) <= 4.0 * math.sqrt(p * (1 - p) / len(touches))
    # The draw comes last: with every touch kept, the same touches, none held back.
    keep_all = dataclasses.replace(rates, kept_when_told=1.0)
    for seed in range(50):
        a, b = (draw_item_behaviour(seed, "apron", r) for r in (rates, keep_all))
        assert [dataclasses.replace(t, held_back=False) for t in a.face_touches] == list(
            b.face_touches)
        assert (a.technique, a.slips) == (b.technique, b.slips)
        assert not any(t.held_back for t in b.face_touches)
    behaviour = draw_behaviour(11, rates)
    told = behaviour.told_not_to_touch()
    for item in PPE_ITEMS:
        assert told.item(item).face_touches == tuple(
            t for t in behaviour.item(item).face_touches if not t.held_back)
        assert told.item(item).technique == behaviour.item(item).technique
    with pytest.raises(InvalidValueError, match="held_back"):
        FaceTouch(1.0, "mouth", "left", held_back="yes")


def test_draws_are_seeded_per_item_and_subjects_carry_them(rates):
    assert draw_behaviour(7, rates) == draw_behaviour(7, rates)
    assert draw_behaviour(7, rates) != draw_behaviour(8, rates)
    # An item's draws do not depend on another item's rates.
    other = dataclasses.replace(rates, techniques={**rates.techniques,
                                                   "goggles": {"cdc": 0.0, "front_grab": 1.0}})
    assert draw_item_behaviour(7, "hood", other) == draw_item_behaviour(7, "hood", rates)
    assert draw_item_behaviour(7, "goggles", other).technique == "front_grab"
    subjects = simulated_subjects(6, 3)
    assert subjects[:4] == simulated_subjects(4, 3)  # behaviour included
    assert subject_from_name("s05", 3) == subjects[4]
    assert all(s.behaviour == draw_behaviour(s.seed, rates) for s in subjects)
    assert subject_from_name("p50-male").behaviour == Behaviour.clean()


def test_study_switches(rates):
    drawn = draw_behaviour(11, rates)
    assert behaviour_for_study(drawn, "observed") == drawn
    clean = behaviour_for_study(drawn, "clean")
    assert clean == Behaviour.clean()
    assert {i: b.technique for i, b in clean.items.items()} == dict(CLEAN_TECHNIQUES)
    forced = behaviour_for_study(drawn, "observed", parse_techniques("goggles=front_grab"))
    assert forced.item("goggles").technique == "front_grab"
    assert forced.item("goggles").face_touches == drawn.item("goggles").face_touches
    with pytest.raises(UnknownNameError, match="clean, observed"):
        behaviour_for_study(drawn, "sloppy")
    with pytest.raises(UnknownNameError, match="cdc, front_grab"):
        parse_techniques("goggles=backflip")
    with pytest.raises(UnknownNameError, match="helmet"):
        parse_techniques("helmet=cdc")
    with pytest.raises(InvalidValueError, match="ITEM=NAME"):
        parse_techniques("goggles")
    with pytest.raises(InvalidValueError, match="twice"):
        parse_techniques("goggles=cdc,goggles=front_grab")
    config = StudyConfig(subjects=3, behaviour="clean", techniques=(("goggles", "front_grab"),))
    subject = config.subject(1)
    assert subject.behaviour.item("goggles").technique == "front_grab"
    assert subject.behaviour.item("hood").face_touches == ()
    written = config.as_json()
    assert written["behaviour"] == "clean" and written["techniques"] == [["goggles",
                                                                          "front_grab"]]
    assert len(written["behaviour_rates_sha256"]) == 64
    with pytest.raises(UnknownNameError, match="clean, observed"):
        StudyConfig(behaviour="sloppy")


def test_behaviour_round_trips_through_json_and_bad_json_is_named():
    drawn = draw_behaviour(5)
    assert behaviour_from_json(behaviour_to_json(drawn), "here") == drawn
    assert any(t.held_back for b in drawn.items.values() for t in b.face_touches)
    old = behaviour_to_json(drawn)  # before the instruction's draw: [time, region, side]
    old["apron"]["face_touches"] = [[1.0, "mouth", "left"]]
    assert behaviour_from_json(old, "here").item("apron").face_touches == (
        FaceTouch(1.0, "mouth", "left", held_back=False),)
    bad = behaviour_to_json(drawn)
    bad["goggles"]["face_touches"] = [[1.0, "ear", "left"]]
    with pytest.raises(InvalidValueError, match=r"here.*ear"):
        behaviour_from_json(bad, "here")
    with pytest.raises(InvalidValueError, match="every item"):
        behaviour_from_json({"goggles": {}}, "here")
    with pytest.raises(InvalidValueError, match="time"):
        FaceTouch(-1.0, "mouth", "left")
    with pytest.raises(InvalidValueError, match="time order"):
        Behaviour({**Behaviour().items, "apron": ItemBehaviour(
            "waist", (FaceTouch(2.0, "mouth", "left"), FaceTouch(1.0, "nose", "left")))})


def _hand_face_gap(demo, touch) -> float:
    """Least distance of the touching hand's collision geoms to the head's over the touch [m]."""
    model = build_human(demo.subject.anthropometry)
    data = mujoco.MjData(model)
    hand = [g for g in range(model.ngeom) if model.geom_group[g] == 3
            and model.geom_bodyid[g] == model.body(f"{touch.side}_hand").id]
    head = [g for g in range(model.ngeom) if model.geom_group[g] == 3
            and model.geom_bodyid[g] == model.body("head").id]
    address = [model.joint(j).qposadr[0] for j in demo.joint_names]
    first, last = np.searchsorted(demo.times, [touch.start, touch.end])
    fromto, best = np.zeros(6), math.inf
    for frame in range(first, last + 1):
        data.qpos[:] = 0.0
        data.qpos[address] = demo.human_qpos[frame]
        mujoco.mj_kinematics(model, data)
        best = min(best, min(mujoco.mj_geomDistance(model, data, a, b, 0.5, fromto)
                             for a in hand for b in head))
    return best


@pytest.mark.parametrize("region", FACE_REGIONS)
def test_a_face_touch_brings_the_hand_to_the_face_and_changes_nothing_before_it(region):
    subject = subject_from_name("p50-male")
    touch = FaceTouch(0.5, region, "left")
    clean = run_script("apron", subject, script_for("apron", "waist"))
    demo = run_script("apron", subject, script_for("apron", "waist"), touches=(touch,))
    *cut_short, done = demo.face_touches
    assert done.reached and not any(t.reached for t in cut_short)
    assert done.region == region and demo.face_touches[0].start >= touch.time
    # The hand comes within 2 cm of the face's surface (1 cm is the IK's
    # clearance), and every frame before the first attempt is the clean
    # demo's, bit for bit.
    assert _hand_face_gap(demo, done) < 0.02
    before = int(np.searchsorted(demo.times, demo.face_touches[0].start))
    assert before > 0
    np.testing.assert_array_equal(demo.human_qpos[:before], clean.human_qpos[:before])
    np.testing.assert_array_equal(demo.part_poses[:before], clean.part_poses[:before])
    assert not demo.ppe_state["on_body"][-1]


def test_a_touch_waits_for_a_free_hand_and_one_due_after_the_end_never_happens():
    """Both hands hold the hood's fringe from the grasp to the left hand's release."""
    subject = subject_from_name("p50-male")
    clean = run_script("hood", subject, script_for("hood", "fringe"))
    grasps = [e.time for e in clean.grasp_events if e.action == "grasp"]
    first_release = min(e.time for e in clean.grasp_events if e.action == "release")
    due = 0.5 * (max(grasps) + first_release)
    demo = run_script("hood", subject, script_for("hood", "fringe"),
                      touches=(FaceTouch(due, "mouth", "right"),))
    assert [t.reached for t in demo.face_touches][-1]
    assert demo.face_touches[0].start >= first_release - 1e-9
    late = run_script("hood", subject, script_for("hood", "fringe"),
                      touches=(FaceTouch(10 * clean.duration, "mouth", "right"),))
    assert late.face_touches == ()
    np.testing.assert_array_equal(late.human_qpos, clean.human_qpos)


def test_demonstration_files_keep_technique_touches_and_the_subjects_behaviour(tmp_path):
    subject = dataclasses.replace(subject_from_name("p5-female"), behaviour=draw_behaviour(3))
    subject = dataclasses.replace(subject, behaviour=subject.behaviour.with_techniques(
        {"goggles": "front_grab"}))
    behaviour = subject.behaviour.item("goggles")
    subject = dataclasses.replace(subject, behaviour=Behaviour(
        {**subject.behaviour.items,
         "goggles": ItemBehaviour("front_grab", (FaceTouch(0.2, "cheek", "left",
                                                           held_back=True),))}))
    assert behaviour.technique == "front_grab"
    subject = dataclasses.replace(subject, behaviour=Behaviour(
        {**subject.behaviour.items, "goggles": dataclasses.replace(
            subject.behaviour.item("goggles"), adjustments=(0.1,), slips=(0,))}))
    demo = generate_demonstration("goggles", subject)
    assert demo.technique == "front_grab" and len(demo.face_touches) == 1
    assert len(demo.adjustments) == 1 and len(demo.slips) == 1
    back = load_demonstration(save_demonstration(demo, tmp_path / "demo.npz"))
    assert back.technique == demo.technique and back.face_touches == demo.face_touches
    assert back.face_touches[0].held_back
    assert back.adjustments == demo.adjustments and back.slips == demo.slips
    assert back.subject == subject
    np.testing.assert_array_equal(back.human_qpos, demo.human_qpos)


def test_an_unknown_technique_names_the_valid_ones():
    with pytest.raises(UnknownNameError, match="cdc, front_grab"):
        generate_demonstration("goggles", subject_from_name("p50-male"), technique="backflip")
    with pytest.raises(UnknownNameError, match="cdc, over_head, waist"):
        script_for("apron", "outside_roll")


def test_the_recording_marks_each_face_touch(tmp_path):
    import rerun as rr

    from doffsim.process.processed import process_demonstration
    from doffsim.study.recordings import record_demonstration

    subject = subject_from_name("p50-male")
    demo = run_script("goggles", subject, script_for("goggles"),
                      touches=(FaceTouch(0.2, "nose", "left"),))
    path = tmp_path / "g.rrd"
    record_demonstration(path, demo, process_demonstration(demo), 0.1)
    texts = []
    for chunk in rr.chunk.RrdReader(path).stream().to_chunks():
        if chunk.entity_path == "/markers/events/face_touches":
            batch = chunk.to_record_batch()
            texts += [row[0] for row in batch.column("TextLog:text").to_pylist()]
    (touch,) = demo.face_touches
    assert texts == ["face touch: left hand to the nose", "face touch: left hand back"]
    assert touch.reached


def test_an_assisted_trial_counts_the_touches_its_own_steps_replay():
    """The coverall's unzipping is replayed in the assisted trial, a touch before it too."""
    from doffsim.process.processed import process_demonstration
    from doffsim.study.unit import replayed_events

    subject = subject_from_name("p50-male")
    demo = run_script("coverall", subject, script_for("coverall"),
                      touches=(FaceTouch(0.3, "mouth", "left"),))
    assert demo.face_touches[-1].reached
    steps = process_demonstration(demo)[0].person_steps
    assert steps is not None and demo.times[steps.demo_frames - 1] > demo.face_touches[-1].end
    assert replayed_events(demo, steps).face_touches == 1
    assert replayed_events(demo, None) is None


def test_the_assisted_person_told_not_to_touch_the_face_holds_the_touch_back():
    """Own steps from the demonstration made again without the held-back touch, in physics."""
    from doffsim.context import RunContext
    from doffsim.process.processed import process_demonstration
    from doffsim.study.unit import replayed_events, told_person_steps

    context = RunContext()
    base = subject_from_name("p50-male")
    results = {}
    for held_back in (False, True):
        items = dict(base.behaviour.items)
        items["coverall"] = ItemBehaviour("over_head", (FaceTouch(0.3, "mouth", "left",
                                                                  held_back=held_back),))
        subject = dataclasses.replace(base, behaviour=Behaviour(items))
        demo = generate_demonstration("coverall", subject, context=context)
        (touch,) = demo.face_touches
        assert touch.reached and touch.held_back == held_back
        processed = process_demonstration(demo, context=context)
        steps, told, note = told_person_steps("coverall", subject, demo, processed[0], context)
        assert note == "" and steps.ties == processed[0].person_steps.ties
        results[held_back] = (demo, processed[0].person_steps, steps, told)
        assert replayed_events(told, steps).face_touches == (0 if held_back else 1)
    demo, original, steps, told = results[False]
    assert steps is original and told is demo  # a touch the person makes anyway stays
    demo, original, steps, told = results[True]
    (touch,) = demo.face_touches
    assert told.face_touches == ()
    # The same motion up to the touch, then the script goes on at once: shorter, by at most
    # the touch's length (less where the touch overlapped a pause of the script).
    first = int(np.searchsorted(demo.times, touch.start))
    np.testing.assert_array_equal(told.human_qpos[:first], demo.human_qpos[:first])
    assert 0.5 < original.duration - steps.duration <= touch.end - touch.start + 1e-9
    assert [e.action for e in steps.events] == [e.action for e in original.events]


def test_an_adjustment_pushes_the_goggles_up_and_leaves_the_grasps_alone():
    """The hand pushes the worn goggles up on the face by contact, with no grasp event."""
    subject = subject_from_name("p50-male")
    clean = run_script("goggles", subject, script_for("goggles"))
    demo = run_script("goggles", subject, script_for("goggles"), adjustments=(0.5,))
    (done,) = demo.adjustments
    assert done.reached and done.site == "frame_side" and done.side == "right"
    first, last = np.searchsorted(demo.times, [done.start, done.end])
    lift = demo.part_poses[first:last + 1, 0, 2, 3] - demo.part_poses[first, 0, 2, 3]
    assert lift.max() > 0.005  # [m]: the contact carried the goggles up
    assert demo.ppe_state["on_body"][last]  # still worn after it
    assert not demo.ppe_state["on_body"][-1]
    assert [(e.grasper, e.site, e.action) for e in demo.grasp_events] == [
        (e.grasper, e.site, e.action) for e in clean.grasp_events]
    np.testing.assert_array_equal(demo.human_qpos[:first], clean.human_qpos[:first])
    with pytest.raises(InvalidValueError, match="no adjustment"):
        run_script("faceshield", subject, script_for("faceshield"), adjustments=(0.5,))


def test_an_adjustment_straightens_the_hood_by_its_fringe_and_leaves_it_on():
    """The right hand presses the worn hood's fringe down by contact, no grasp event."""
    subject = subject_from_name("p95-male")
    clean = run_script("hood", subject, script_for("hood", "fringe"))
    demo = run_script("hood", subject, script_for("hood", "fringe"), adjustments=(0.5,))
    (done,) = demo.adjustments
    assert done.reached and done.site == "fringe_right" and done.side == "right"
    first, last = np.searchsorted(demo.times, [done.start, done.end])
    hood = demo.part_names.index("hood")
    moved = demo.part_poses[first:last + 1, hood, :3, 3] - demo.part_poses[first, hood, :3, 3]
    assert np.linalg.norm(moved, axis=1).max() > 0.005  # [m]: the contact moved it (the head
    assert moved[:, 2].min() < -0.001  # holds it up: it sinks a little and shifts back)
    assert demo.ppe_state["on_body"][last] and not demo.ppe_state["on_body"][-1]
    assert [(e.grasper, e.site, e.action) for e in demo.grasp_events] == [
        (e.grasper, e.site, e.action) for e in clean.grasp_events]
    np.testing.assert_array_equal(demo.human_qpos[:first], clean.human_qpos[:first])


def test_adjustments_are_drawn_with_the_files_probability(rates):
    n = 2000
    drawn = [draw_item_behaviour(seed, "goggles", rates).adjustments for seed in range(n)]
    p = rates.adjust_probability["goggles"]
    share = sum(bool(d) for d in drawn) / n
    assert abs(share - p) <= 4.0 * math.sqrt(p * (1 - p) / n)
    assert all(0.0 <= t <= rates.adjust_window for d in drawn for t in d)
    assert all(not draw_item_behaviour(seed, "faceshield", rates).adjustments
               for seed in range(50))


@pytest.mark.parametrize(("task", "technique", "slip"),
                         [("goggles", "cdc", 0), ("hood", "fringe", 1), ("hood", "crown", 1)])
def test_a_slip_loses_the_grip_and_takes_it_again_in_one_phase(task, technique, slip):
    """The part slips out as the pull begins and is taken again: one phase for the planners."""
    from doffsim.segment import MIN_DURATION, segment_demonstration

    subject = subject_from_name("p50-male")
    clean = run_script(task, subject, script_for(task, technique))
    demo = run_script(task, subject, script_for(task, technique), slips=(slip,))
    (slipped,) = demo.slips
    grasps = [e for e in clean.grasp_events if e.action == "grasp"]
    assert slipped.site == grasps[slip].site and slipped.side == grasps[slip].grasper[6:]
    events = [(e.grasper, e.site, e.action) for e in demo.grasp_events]
    grasper = f"human/{slipped.side}"
    # Its grasp, the release as it slips (one control period later), the grasp again.
    k = events.index((grasper, slipped.site, "release"))
    assert (grasper, slipped.site, "grasp") in events[:k]
    assert (grasper, slipped.site, "grasp") in events[k + 1:]
    taken = [e.time for e in demo.grasp_events if e.grasper == grasper and e.action == "grasp"]
    assert taken[0] < slipped.time < taken[1] and slipped.time - taken[0] < MIN_DURATION
    assert len(segment_demonstration(demo)) == len(segment_demonstration(clean)) == 1
    assert not demo.ppe_state["on_body"][-1]


def test_slips_are_drawn_per_grasp_with_the_files_probability(rates):
    n = 2000
    drawn = [draw_item_behaviour(seed, "apron", rates).slips for seed in range(n)]
    p = rates.slip_probability["apron"]
    share = sum(0 in d for d in drawn) / n
    assert abs(share - p) <= 4.0 * math.sqrt(p * (1 - p) / n)
    assert rates.slip_probability["coverall"] == 0.0
    assert all(not draw_item_behaviour(seed, "coverall", rates).slips for seed in range(50))
