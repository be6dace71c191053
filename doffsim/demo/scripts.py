"""Unassisted doffing scripts, item by item (CDC/WHO/MSF steps, DOFFING_PROTOCOLS.md).

Each function returns the steps for one item; targets are relative to the
item's grasp sites and the person's body, so one script fits every subject.
Site frames: z points into the part (the approach direction), so a negative
z offset is "in front of the part, on the approach side".
"""

from __future__ import annotations

import math

from doffsim.demo.coverall_script import coverall
from doffsim.demo.postures import ARMS_DOWN, ARMS_FORWARD, ARMS_RELAXED, arm_posture
from doffsim.demo.script import (
    Grasp,
    Move,
    Release,
    Step,
    Target,
    Wait,
    at_site,
    from_site,
    in_stance,
    on_body,
)
from doffsim.errors import unknown_name
from doffsim.scene import PERSON_BIN_CENTRE

deg = math.radians

#: Where the person lets go of a removed item: above their bin
#: (``doffsim.scene.PERSON_BIN_CENTRE``) [m, stance frame].
BIN = (PERSON_BIN_CENTRE[0], PERSON_BIN_CENTRE[1], 0.85)

#: A right arm raised to reach the back of the head (an IK seed).
RIGHT_ARM_OVERHEAD = {
    "right_shoulder_flexion": deg(150),
    "right_shoulder_abduction": deg(20),
    "right_shoulder_rotation": deg(-30),
    "right_elbow_flexion": deg(110),
}


def _both(target) -> dict[str, Target]:
    """Both hands' targets from ``target(side)``."""
    return {side: target(side) for side in ("left", "right")}


def _held(sites: dict[str, str], offset: tuple[float, float, float], frame: str) -> dict:
    """Both hands moved by the same ``offset`` [m] (in ``frame``'s axes) from the sites they hold.

    Two hands on one rigid part move it without fighting each other.
    """
    return {side: from_site(site, offset, frame) for side, site in sites.items()}


def _strap_over_the_head(site: str, item: str) -> tuple[Step, ...]:
    """Take an elastic strap at the back of the head, lift it over, bring the item forward, bin."""
    return (
        Move({}, {"neck_flexion": deg(15)}, 0.8, "tilt the head forward"),
        Move(
            {"right": at_site(site, (0.0, 0.06, -0.10))},
            {},
            1.2,
            "reach behind the head",
            seed=RIGHT_ARM_OVERHEAD,
        ),
        Move({"right": at_site(site, (0.0, 0.0, -0.03))}, {}, 0.6, "approach the strap"),
        Move({"right": at_site(site)}, {}, 0.4, "hand on the strap"),
        Grasp("right", site),
        Move(
            {"right": on_body("head", (-0.06, 0.0, 0.30))},
            {},
            1.0,
            "lift the strap over the back of the head",
        ),
        Move(
            {"right": on_body("head", (0.18, 0.0, 0.24))},
            {},
            0.9,
            f"bring the {item} forward over the head, clear of the face",
        ),
        Move({"right": in_stance(BIN)}, {"neck_flexion": 0.0}, 1.1, "carry to the bin"),
        Release("right"),
        Wait(0.3, "let go"),
        Move({}, ARMS_DOWN, 1.0, "arm down"),
    )


def goggles() -> tuple[Step, ...]:
    """Goggles (WHO, MSF, generic CDC): strap from behind, up over the head, forward, bin.

    1. Head tilted slightly forward. 2. The right hand takes the strap at the
    back of the head. 3. It lifts the strap up and over the back of the head,
    then brings the goggles forward and away so the lens clears the face.
    4. Into the bin.
    """
    return _strap_over_the_head("strap_back", "goggles")


def faceshield() -> tuple[Step, ...]:
    """Face shield (CDC N95 option): strap up and over the head, the shield falls forward.

    CDC has both hands at the temples; doffsim's shield offers the back of the
    headband (``headband_back``) to the wearer's hand, so one hand lifts the
    band from behind, up over the head and forward, never pushing the visor
    from the front. Into the bin.
    """
    return _strap_over_the_head("headband_back", "face shield")


#: Apron (doffsim choices, in the ranges of DOFFING_PROTOCOLS.md): the trunk
#: leans forward 25 deg (20-30 deg) so that the apron hangs away; the hands
#: take its sides at the waist with the elbows bent (an IK seed and rest
#: posture [deg]).
APRON_LEAN = deg(25)
APRON_REACH = arm_posture(shoulder_abduction=20, elbow_flexion=90)
#: The hands let go of it with the body turned toward the bin (at the
#: person's right front, 45 deg) [rad], then step back and to the left from
#: it [m] (out of reach of anything that slides off the bin's rim).
TOWARD_BIN = math.atan2(PERSON_BIN_CENTRE[1], PERSON_BIN_CENTRE[0])
STEP_BACK = {"root_x": -0.14, "root_y": 0.14}
#: How far the held apron goes on toward the bin once the body has turned,
#: and how much higher [m] (its hem clears the rim), then how far it is
#: lowered into the bin before the hands let go [m] (the hem inside the bin).
APRON_OVER_BIN = (0.35, 0.15)
APRON_INTO_BIN = 0.25
#: Then the hands push on toward the bin's far side [m], tipping the apron
#: (its hem in the bin) away from the person before they let go. Without it
#: ~1 drop in 10 fell back over the near rim onto the feet (42 subjects).
APRON_TIP = (0.2, 0.0)
def _turn_back_and_rest() -> tuple[Step, ...]:
    """The end of a two-hand item: turn back from the bin upright, arms down."""
    return (
        Move(
            {},
            {
                **arm_posture(shoulder_flexion=30, shoulder_abduction=25),
                "root_yaw": 0.0,
                "lumbar_flexion": 0.0,
            },
            1.0,
            "turn back",
        ),
        Move({}, ARMS_RELAXED, 0.8, "arms down"),
    )


def _toward_bin(distance: float, up: float) -> tuple[float, float, float]:
    """An offset [m, stance axes] ``distance`` toward the bin and ``up`` higher."""
    return (distance * math.cos(TOWARD_BIN), distance * math.sin(TOWARD_BIN), up)


def apron() -> tuple[Step, ...]:
    """Apron: taken at the sides of the waist, pulled forward until both ties give, binned.

    CDC/WHO pinch the neck loop near the shoulders first; doffsim's human
    cannot (a deviation forced by the model, not a protocol choice): its hand
    grasp site comes no closer than ~2 cm to the bib's ``neck_left`` and
    ``neck_right`` sites, 13 cm from the shoulder joint, with the elbow at
    its 150 deg limit, and in that pose the forearm lies on the rigid bib and
    presses it with 10-70 N, which breaks the ties before any grasp. So the
    hands take the apron at the waist ties' level and one forward pull breaks
    the waist tie and then the neck loop:

    1. Lean forward (the apron hangs away). 2. Both hands take the apron's
    sides at the waist (``waist_left``, ``waist_right``), approached from
    the front and outside. 3. Pull it forward, away from the body (the waist
    tie gives, then the neck loop as the bib is dragged forward), then down.
    4. Hold it away from the body (the bib and skirt fold about their hinges;
    rigid panels cannot be rolled into a bundle). 5. Turn to the bin, hold it
    over it (slowly: the skirt swings on its hinge), lower it in and tip it
    away from the body (so that it falls into the bin, not back out toward
    the feet), let go. 6. Arms out of its way and a step back from the bin;
    turn back (the person ends a step back and to the left of where they
    stood); arms down, a little away from the hips.
    """
    sites = {"left": "waist_left", "right": "waist_right"}
    return (
        Move({}, {"lumbar_flexion": APRON_LEAN}, 1.0, "lean forward"),
        Move(
            _both(lambda side: at_site(sites[side], (0.0, 0.0, -0.08), face=False)),
            APRON_REACH,
            0.8,
            "hands to the sides of the apron at the waist",
            seed=APRON_REACH,
        ),
        Move(
            _both(lambda side: at_site(sites[side], (0.0, 0.0, -0.01), face=False)),
            APRON_REACH,
            0.5,
            "take the apron at the waist",
            seed=APRON_REACH,
        ),
        Grasp("left", sites["left"]),
        Grasp("right", sites["right"]),
        Move(
            _held(sites, (0.20, 0.0, 0.0), "torso"),
            {},
            1.0,
            "pull it forward, away from the body: the ties give",
        ),
        Move(_held(sites, (0.08, 0.0, -0.15), "torso"), {}, 0.8, "pull forward and down"),
        Move(
            _held(sites, (0.10, 0.0, 0.20), "stance"),
            {"lumbar_flexion": deg(10)},
            0.8,
            "hold it forward, away from the body",
        ),
        Move({}, {"root_yaw": TOWARD_BIN, "lumbar_flexion": deg(15)}, 1.2, "turn to the bin"),
        Move(_held(sites, _toward_bin(*APRON_OVER_BIN), "stance"), {}, 1.5, "hold it over the bin"),
        Move(
            _held(sites, (0.0, 0.0, -APRON_INTO_BIN), "stance"),
            {"lumbar_flexion": deg(25)},
            1.0,
            "lower it into the bin",
        ),
        Move(_held(sites, _toward_bin(*APRON_TIP), "stance"), {}, 0.6, "tip it away"),
        Release("left"),
        Release("right"),
        Move(
            {}, {**ARMS_FORWARD, **STEP_BACK}, 0.6, "hands out of its way, step back from the bin"
        ),
        Wait(0.3, "let it fall"),
        *_turn_back_and_rest(),
    )


#: Hood (doffsim choices): the wearer takes the front of the fringe
#: (``fringe_left``/``fringe_right``) with both hands, approached from 8 cm
#: in front and taken 1 cm short of it; the elbows bent (an IK seed and rest
#: posture [deg]).
HOOD_SITES = {"left": "fringe_left", "right": "fringe_right"}
HOOD_REACH = arm_posture(shoulder_flexion=40, shoulder_abduction=10, elbow_flexion=100)
HOOD_APPROACH = 0.08
HOOD_TAKE = 0.01
#: The head tilts slightly forward (DOFFING_PROTOCOLS.md) [rad].
HOOD_HEAD_TILT = deg(10)
#: The lift along the head's axis, in steps [m]: the hood's every horizontal
#: section contains the head's, so it comes off straight up; it clears the
#: head (and may go forward) once lifted by 0.28 m (p5 female) to 0.33 m
#: (p95 male), measured by sweeping the worn hood up and forward in the scene.
#: 0.38 m in three steps clears every subject by 5-10 cm (0.36 m left the
#: hood on 1 of 27 simulated subjects, more and smaller steps on 5 of 15:
#: each step's target noise wrenches the rigid cape between the hands).
HOOD_LIFT = (0.12, 0.12, 0.14)
#: Then forward off the head, then forward and down away from the face
#: [m, stance axes] (more forward than down: folding the arms closer drove a
#: tall subject's elbow past its 150 deg limit under the load).
HOOD_FORWARD = (0.15, 0.0, 0.02)
HOOD_AWAY = (0.20, 0.0, -0.15)
#: Once the hood is clear the left hand lets go and rests forward and out
#: (not hanging: the arm swung down while the body turns passed through the
#: trunk of small subjects) [deg]; the right hand carries the hood out to the
#: right and forward (away from the body) [m, stance axes].
HOOD_LEFT_ASIDE = {
    joint: value
    for joint, value in arm_posture(
        shoulder_flexion=30,
        shoulder_abduction=25,
        shoulder_rotation=0,
        elbow_flexion=20,
        wrist_flexion=0,
        wrist_deviation=0,
    ).items()
    if joint.startswith("left_")
}
HOOD_OUT = (0.15, -0.20, -0.20)
#: The hood held by one front corner of its fringe hangs 0.1-0.15 m ahead
#: of and beyond the hand (measured, p5-p95): the hand stops this far short
#: of the bin's centre [m, stance axes] so that the hood's centre of mass is
#: over the bin, first higher, then lowered until the fringe is just above the
#: rim (the hood then hangs 0.04-0.10 m above the 0.55 m rim) [m, stance z].
#: The rigid hood (0.33-0.39 m across) is wider than the 0.36 m bin and hangs
#: from one corner in a pose its carry decides: it landed in the bin for 23
#: of 27 subjects (p5-p95 and 24 simulated), outside it otherwise.
HOOD_OVER_BIN = (PERSON_BIN_CENTRE[0] - 0.12, PERSON_BIN_CENTRE[1] + 0.10)
HOOD_CARRY_HEIGHT = 1.05
HOOD_DROP_HEIGHT = 0.93


def hood() -> tuple[Step, ...]:
    """Hood: both hands turn up the front of the fringe and lift it straight up off the head.

    CDC (N95-option surgical hood) has both hands take the hood at the top or
    back of the crown and pull it forward off the head. doffsim's hood is
    rigid (``doffsim.ppe.hood``) and cannot be removed so (a deviation forced
    by the model, not a protocol choice): it clears the head only if lifted
    0.28-0.33 m along the head's axis while staying within ~4 deg of the
    head's orientation (a 5 deg tilt keeps it on the head up to 0.2-0.25 m of
    lift, a 10 deg tilt to 0.24-0.35 m), and a hand welded to the crown turns
    ~10 deg per 5 cm of lift (the IK's free hand orientation); held fixed, the
    arm (6 DOF, no forearm pronation) stalls after 5-10 cm at its wrist
    limits. Taking the fringe with both hands (the thesis' assisted removal,
    where the wearer turns the fringe up for the robot's grippers) lifts the
    cape and the dome, which rides on its ball joint, straight up:

    1. Tilt the head slightly forward. 2. Both hands take the front of the
    fringe. 3. Lift it straight up along the head's axis until the whole
    hood is above the head, never touching the face. 4. Bring it forward off
    the head and down, away from the face. 5. The left hand lets go; the
    right carries it out to the right, turns to the bin, holds it over it and
    lowers it until the fringe is just above the rim, lets go. 6. Turn back,
    arms down.
    """
    sites = HOOD_SITES
    over_bin = (*HOOD_OVER_BIN, HOOD_CARRY_HEIGHT)
    drop = (*HOOD_OVER_BIN, HOOD_DROP_HEIGHT)
    lift = tuple(
        Move(_held(sites, (0.0, 0.0, dz), "head"), {}, 0.8, "lift it straight up off the head")
        for dz in HOOD_LIFT
    )
    return (
        Move({}, {"neck_flexion": HOOD_HEAD_TILT, **ARMS_RELAXED}, 0.6, "tilt the head forward"),
        Move(
            _both(lambda side: at_site(sites[side], (0.0, 0.0, -HOOD_APPROACH), face=False)),
            HOOD_REACH,
            0.8,
            "hands to the front of the fringe",
            seed=HOOD_REACH,
        ),
        Move(
            _both(lambda side: at_site(sites[side], (0.0, 0.0, -HOOD_TAKE), face=False)),
            {},
            0.5,
            "take the fringe",
        ),
        Grasp("left", sites["left"]),
        Grasp("right", sites["right"]),
        *lift,
        Move(
            _held(sites, HOOD_FORWARD, "stance"), {"neck_flexion": 0.0}, 0.8, "forward off the head"
        ),
        Move(_held(sites, HOOD_AWAY, "stance"), {}, 0.8, "forward and down, away from the face"),
        Release("left"),
        Move(
            {"right": from_site(sites["right"], HOOD_OUT, "stance")},
            HOOD_LEFT_ASIDE,
            0.8,
            "out to the right, away from the body",
        ),
        Move(
            {"right": in_stance(over_bin)},
            {"root_yaw": TOWARD_BIN, "lumbar_flexion": deg(15)},
            1.2,
            "turn to the bin, hold it over it",
        ),
        Move({"right": in_stance(drop)}, {"lumbar_flexion": deg(20)}, 0.8, "lower it over the bin"),
        Release("right"),
        Wait(0.4, "let it fall"),
        *_turn_back_and_rest(),
    )


SCRIPTS = {
    "goggles": goggles,
    "faceshield": faceshield,
    "apron": apron,
    "hood": hood,
    "coverall": coverall,
}


def script_for(task: str) -> tuple[Step, ...]:
    """The unassisted script of one item.

    Raises:
        UnknownNameError: For an item without a script.
    """
    if task not in SCRIPTS:
        raise unknown_name("doffing script", task, SCRIPTS)
    return SCRIPTS[task]()
