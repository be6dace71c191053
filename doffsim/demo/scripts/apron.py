"""The apron's unassisted scripts: the neck loop torn (CDC) or lifted over the head; the waist."""

from __future__ import annotations

from doffsim.demo.postures import ARMS_FORWARD, arm_posture
from doffsim.demo.scripts.common import (
    STEP_BACK,
    TOWARD_BIN,
    both_hands,
    deg,
    held,
    toward_bin,
    turn_back_and_rest,
)
from doffsim.demo.steps import Event, Grasp, Move, Release, Step, Wait, at_site
from doffsim.ppe.apron import PINCH_SITES

#: Apron (doffsim choices, in the ranges of DOFFING_PROTOCOLS.md): the trunk
#: leans forward 25 deg (20-30 deg) so that the apron hangs away; the hands
#: take its sides at the waist with the elbows bent (an IK seed and rest
#: posture [deg]).
APRON_LEAN = deg(25)
APRON_REACH = arm_posture(shoulder_abduction=20, elbow_flexion=90)
#: How far the held apron goes on toward the bin once the body has turned,
#: and how much higher [m] (its hem clears the rim), then how far it is
#: lowered into the bin before the hands let go [m] (the hem inside the bin).
#: Lowered 0.25 m, 2 of 23 waist aprons (20 simulated subjects, p5-female,
#: p50-male, p95-male) fell out over the near rim onto the feet; 0.35 m, 1
#: (0.40 m, 1; measured with the forearms let through the panels).
APRON_OVER_BIN = (0.35, 0.15)
APRON_INTO_BIN = 0.35
#: Then the hands push on toward the bin's far side [m], tipping the apron
#: (its hem in the bin) away from the person before they let go. Without it
#: ~1 drop in 10 fell back over the near rim onto the feet (42 subjects).
APRON_TIP = (0.2, 0.0)


def _into_the_bin(sites: dict[str, str]) -> tuple[Step, ...]:
    """The end of both techniques, the apron off and held by both hands.

    Hold it away from the body (the bib and skirt fold about their hinges;
    rigid panels cannot be rolled into a bundle); turn to the bin, hold it
    over it (slowly: the skirt swings on its hinge), lower it in and tip it
    away from the body (so that it falls into the bin, not back out toward
    the feet), let go; arms out of its way and a step back from the bin; turn
    back (the person ends a step back and to the left of where they stood);
    arms down, a little away from the hips.
    """
    return (
        Move(
            held(sites, (0.10, 0.0, 0.20), "stance"),
            {"lumbar_flexion": deg(10)},
            0.8,
            "hold it forward, away from the body",
        ),
        Move({}, {"root_yaw": TOWARD_BIN, "lumbar_flexion": deg(15)}, 1.2, "turn to the bin"),
        Move(held(sites, toward_bin(*APRON_OVER_BIN), "stance"), {}, 1.5, "hold it over the bin"),
        Move(
            held(sites, (0.0, 0.0, -APRON_INTO_BIN), "stance"),
            {"lumbar_flexion": deg(25)},
            1.0,
            "lower it into the bin",
        ),
        Move(held(sites, toward_bin(*APRON_TIP), "stance"), {}, 0.6, "tip it away"),
        Release("left"),
        Release("right"),
        Move(
            {}, {**ARMS_FORWARD, **STEP_BACK}, 0.6, "hands out of its way, step back from the bin"
        ),
        Wait(0.3, "let it fall"),
        *turn_back_and_rest(),
    )


def apron() -> tuple[Step, ...]:
    """Apron: taken at the sides of the waist, pulled forward until both ties give, binned.

    A deviation from the CDC's neck-loop pinch (:func:`apron_cdc`): the
    hands take the apron at the waist ties' level and one forward pull
    breaks the waist tie and then the neck loop. (It was the only script
    while the rigid panels collided with the arms: a forearm laid on the bib
    as the hands reached the neck loop pressed it with 30-80 N and broke the
    ties before any grasp; ``doffsim.ppe.apron.ARM_BODIES``.)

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
            both_hands(lambda side: at_site(sites[side], (0.0, 0.0, -0.08), face=False)),
            APRON_REACH,
            0.8,
            "hands to the sides of the apron at the waist",
            seed=APRON_REACH,
        ),
        Move(
            both_hands(lambda side: at_site(sites[side], (0.0, 0.0, -0.01), face=False)),
            APRON_REACH,
            0.5,
            "take the apron at the waist",
            seed=APRON_REACH,
        ),
        Grasp("left", sites["left"]),
        Grasp("right", sites["right"]),
        Move(
            held(sites, (0.20, 0.0, 0.0), "torso"),
            {},
            1.0,
            "pull it forward, away from the body: the ties give",
        ),
        Move(held(sites, (0.08, 0.0, -0.15), "torso"), {}, 0.8, "pull forward and down"),
        *_into_the_bin(sites),
    )


#: CDC technique: the arms first go out to the sides (clear of the skirt's
#: edges, which hands rising from the hips hooked with 16-230 N and broke the
#: ties), then the hands pinch the bib below the neck loop's ends
#: (``doffsim.ppe.apron.PINCH_SITES``), approached from 8 cm in front,
#: elbows bent near their limit (an IK seed and rest posture [deg]).
#: Hand -> the bib site it pinches (both neck-loop techniques).
PINCHES = {"left": PINCH_SITES[0], "right": PINCH_SITES[1]}
APRON_ARMS_OUT = arm_posture(shoulder_abduction=35, elbow_flexion=30)
APRON_NECK_REACH = arm_posture(shoulder_flexion=60, shoulder_abduction=10, elbow_flexion=140)
APRON_NECK_APPROACH = 0.08
#: The sharp pull that tears the neck loop, forward and a little down, then
#: down (the bib folds at the chest as the waist tie gives), then forward,
#: away from the body [m, torso axes].
APRON_TEAR = (0.20, 0.0, -0.05)
APRON_ROLL_DOWN = (0.10, 0.0, -0.25)
APRON_AWAY = (0.15, 0.0, -0.10)


def _pinch_the_neck_loop(sites: dict[str, str]) -> tuple[Step, ...]:
    """The start of both neck-loop techniques: lean, arms out, both hands pinch the bib."""
    return (
        Move({}, {"lumbar_flexion": APRON_LEAN}, 1.0, "lean forward"),
        Move({}, APRON_ARMS_OUT, 0.6, "arms out to the sides, clear of the apron"),
        Move(
            both_hands(lambda side: at_site(sites[side], (0.0, 0.0, -APRON_NECK_APPROACH),
                                            face=False)),
            APRON_NECK_REACH,
            0.8,
            "hands to the neck loop",
            seed=APRON_NECK_REACH,
        ),
        Move(
            both_hands(lambda side: at_site(sites[side], (0.0, 0.0, -0.01), face=False)),
            APRON_NECK_REACH,
            0.5,
            "pinch the neck loop",
            seed=APRON_NECK_REACH,
        ),
        Grasp("left", sites["left"], pinch=True),
        Grasp("right", sites["right"], pinch=True),
    )


def apron_cdc() -> tuple[Step, ...]:
    """Apron, the CDC's way: both hands pinch the neck loop near the shoulders and tear it.

    The model changes it took (``doffsim.ppe.apron``): the panels let the
    person's forearms through (``ARM_BODIES``: a film gives way around a
    forearm; a forearm laid on the rigid bib broke both ties before any
    grasp), and the pinch sites below the loop's ends (``PINCH_SITES``: the
    arm reaches no higher for every body).

    1. Lean forward (the apron hangs away). 2. Arms out to the sides, then
    both hands pinch the bib below the neck loop's ends. 3. A sharp pull
    forward tears the neck loop; pulled on down, the bib folds forward and
    the waist tie gives. 4. Held away from the body (rigid panels fold about
    their hinges; they cannot be rolled). 5. Turn to the bin, hold it over
    it, lower it in and tip it away from the body, let go. 6. Arms out of
    its way and a step back; turn back, arms down.
    """
    sites = PINCHES
    return (
        *_pinch_the_neck_loop(sites),
        Move(held(sites, APRON_TEAR, "torso"), {}, 0.6, "a sharp pull forward: the loop tears"),
        Move(held(sites, APRON_ROLL_DOWN, "torso"), {}, 0.8, "on down: the waist tie gives"),
        Move(held(sites, APRON_AWAY, "torso"), {}, 0.8, "forward, away from the body"),
        *_into_the_bin(sites),
    )


#: The neck loop's named event (``doffsim.ppe.apron.lift_neck_loop``).
LIFT_NECK_LOOP = "doffsim.ppe.apron.lift_neck_loop"
#: Over the head (DOFFING_PROTOCOLS.md, apron step 2: "or lift it over the
#: head"): the fingers close on the loop (0.1 s: the loop leaves the neck
#: after it, so that the removal phase the planners see, from the pinch to
#: the first change of the apron's state, thesis eq. 6.1, spans more than
#: two frames), then the pinched ends are sent 0.15 m up, the trunk straightening to
#: 10 deg, then 0.30 m on up with the head bowed 20 deg: the arm reaches no
#: higher than the forehead or crown (measured: the ends rise to 1.51, 1.65
#: and 1.76 m, for statures of 1.52, 1.76 and 1.87 m, p5 female to p95 male).
#: Then forward and down in front of the face and the chest, ending where the
#: CDC technique's hands end (0.45 m ahead of and 0.40 m below the pinch,
#: torso axes). The waist tie gives 0.2-0.3 s into the lift: a rigid bib
#: cannot rise to the face while the middle panel is tied at the waist
#: [m, rad].
OVER_HEAD_LEAN = deg(10)
OVER_HEAD_LIFT = (0.05, 0.0, 0.15)
OVER_HEAD_UP = (0.10, 0.0, 0.30)
OVER_HEAD_BOW = deg(20)
OVER_HEAD_FORWARD = (0.10, 0.0, -0.10)
OVER_HEAD_DOWN = (0.05, 0.0, -0.65)


def apron_over_head() -> tuple[Step, ...]:
    """Apron, a deviation: the neck loop pinched near the shoulders and lifted over the head.

    DOFFING_PROTOCOLS.md gives it as the alternative to tearing the loop;
    it takes the hands (and the bib's contaminated front) up past the face.
    The loop leaves the neck by the named event
    ``doffsim.ppe.apron.lift_neck_loop`` as the lift begins (a strip lifted
    by both ends holds nothing once off the neck).

    1.-2. As :func:`apron_cdc`: lean forward, arms out, pinch the bib below
    the loop's ends, the fingers close on it. 3. The loop is lifted up the
    back of the neck and over the head (the pinch lets the bib turn in the
    fingers), brought forward
    and down in front of the face and chest. 4.-6. As :func:`apron_cdc`:
    away from the body, into the bin, step back, turn back.
    """
    sites = PINCHES
    return (
        *_pinch_the_neck_loop(sites),
        Wait(0.1, "the fingers close on the loop"),
        Event(LIFT_NECK_LOOP, {}, "the loop leaves the neck"),
        Move(held(sites, OVER_HEAD_LIFT, "torso"), {"lumbar_flexion": OVER_HEAD_LEAN}, 0.8,
             "lift the loop up the back of the neck"),
        Move(held(sites, OVER_HEAD_UP, "torso"), {"neck_flexion": OVER_HEAD_BOW}, 1.0,
             "up over the head, head bowed"),
        Move(held(sites, OVER_HEAD_FORWARD, "torso"), {"neck_flexion": 0.0}, 0.8,
             "forward, in front of the face"),
        Move(held(sites, OVER_HEAD_DOWN, "torso"), {"lumbar_flexion": APRON_LEAN}, 1.2,
             "down in front of the chest"),
        Move(held(sites, APRON_AWAY, "torso"), {}, 0.8, "forward, away from the body"),
        *_into_the_bin(sites),
    )
