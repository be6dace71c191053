"""The hood's unassisted scripts: by the crown (the CDC's grip), or by the fringe straight up."""

from __future__ import annotations

from doffsim.demo.postures import ARMS_RELAXED, arm_posture
from doffsim.demo.scripts.common import TOWARD_BIN, both_hands, deg, held, turn_back_and_rest
from doffsim.demo.steps import Grasp, Move, Release, Step, Wait, at_site, from_site, in_stance
from doffsim.scene.build import PERSON_BIN_CENTRE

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


def _right_hand_to_the_bin(
    site: str, out: tuple[float, float, float], posture: dict, over_bin: tuple, drop: tuple,
    settle: float = 0.0,
) -> tuple[Step, ...]:
    """The end of both techniques, the hood off the head and held by both hands.

    The left hand lets go and goes aside (``posture``); the right carries the
    hood ``out`` [m, stance axes] from ``site``, turns to the bin with it,
    holds it at ``over_bin`` and lowers it to ``drop`` [m, stance frame],
    holds still ``settle`` [s] (none by default), lets go; turn back, arms
    down.
    """
    return (
        Release("left"),
        Move({"right": from_site(site, out, "stance")}, posture, 0.8,
             "out to the right, away from the body"),
        Move(
            {"right": in_stance(over_bin)},
            {"root_yaw": TOWARD_BIN, "lumbar_flexion": deg(15)},
            1.2,
            "turn to the bin, hold it over it",
        ),
        Move({"right": in_stance(drop)}, {"lumbar_flexion": deg(20)}, 0.8, "lower it over the bin"),
        *((Wait(settle, "let it stop swinging"),) if settle > 0 else ()),
        Release("right"),
        Wait(0.4, "let it fall"),
        *turn_back_and_rest(),
    )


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
        Move(held(sites, (0.0, 0.0, dz), "head"), {}, 0.8, "lift it straight up off the head")
        for dz in HOOD_LIFT
    )
    return (
        Move({}, {"neck_flexion": HOOD_HEAD_TILT, **ARMS_RELAXED}, 0.6, "tilt the head forward"),
        Move(
            both_hands(lambda side: at_site(sites[side], (0.0, 0.0, -HOOD_APPROACH), face=False)),
            HOOD_REACH,
            0.8,
            "hands to the front of the fringe",
            seed=HOOD_REACH,
        ),
        Move(
            both_hands(lambda side: at_site(sites[side], (0.0, 0.0, -HOOD_TAKE), face=False)),
            {},
            0.5,
            "take the fringe",
        ),
        Grasp("left", sites["left"]),
        Grasp("right", sites["right"]),
        *lift,
        Move(
            held(sites, HOOD_FORWARD, "stance"), {"neck_flexion": 0.0}, 0.8, "forward off the head"
        ),
        Move(held(sites, HOOD_AWAY, "stance"), {}, 0.8, "forward and down, away from the face"),
        *_right_hand_to_the_bin(sites["right"], HOOD_OUT, HOOD_LEFT_ASIDE, over_bin, drop),
    )


#: Crown technique (CDC N95-option surgical hood, DOFFING_PROTOCOLS.md): both
#: hands pinch the dome at ``crown_left``/``crown_right`` (behind the vertex,
#: one each side), approached from 8 cm off the surface and taken 1 cm off
#: it, with the arms raised over the head (an IK seed and rest posture [deg]).
CROWN_SITES = {"left": "crown_left", "right": "crown_right"}
CROWN_REACH = arm_posture(shoulder_flexion=150, shoulder_abduction=30, shoulder_rotation=-30,
                          elbow_flexion=110)
#: The head tilts forward 30 deg (the CDC's "tilt the head forward"; within
#: the 45 deg cervical flexion of joint_ranges.csv), so the pull along the
#: head's axis goes up and forward (doffsim choice). A trunk lean as well put
#: the crown out of a p5 female's reach (the hand stopped 5 cm short of it).
CROWN_HEAD_TILT = deg(30)
#: Then forward and down, away from the face [m, stance axes], and the right
#: hand carries it out to the right [m, stance axes].
CROWN_AWAY = (0.15, 0.0, -0.10)
CROWN_OUT = (0.15, -0.20, -0.10)
#: The hood hangs below the pinching hand from its crown, its hem 0.3-0.4 m
#: below the hand: the hand is carried over the bin's centre and lowered to
#: this height [m, stance z] and holds still while the hood stops swinging
#: [s] (held by one point, it swings) before letting go. The hood's hem is
#: 0.33-0.39 m across, the bin 0.36 m: a wide hood may come to rest on the rim.
CROWN_CARRY_HEIGHT = 1.10
CROWN_DROP_HEIGHT = 0.80
CROWN_SETTLE = 0.5


def hood_crown() -> tuple[Step, ...]:
    """Hood, the CDC's way: both hands at the back of the crown pull it forward off the head.

    The rigid hood comes off only along the head's axis within a few degrees
    (see :func:`hood`); two pinches (``Grasp(pinch=True)``: each a point the
    dome turns about) let the head guide it, where a firm grip turns it with
    the hand. The model change it took: two grasp sites on the dome behind
    the vertex (``doffsim.ppe.hood.CROWN_GRIP``).

    1. Tilt the head forward. 2. Both hands reach over the head and pinch the
    crown on either side. 3. Pull it along the head's axis (up and forward)
    until it is clear of the head, never touching the face. 4. Forward and
    down, away from the face. 5. The left hand lets go; the right carries it
    out to the right, turns to the bin, lowers it over the bin, lets it
    settle and lets go. 6. Turn back, arms down.
    """
    sites = CROWN_SITES
    over_bin = (PERSON_BIN_CENTRE[0], PERSON_BIN_CENTRE[1], CROWN_CARRY_HEIGHT)
    drop = (PERSON_BIN_CENTRE[0], PERSON_BIN_CENTRE[1], CROWN_DROP_HEIGHT)
    pull = tuple(
        Move(held(sites, (0.0, 0.0, dz), "head"), {}, 0.8, "pull it along the head's axis")
        for dz in HOOD_LIFT
    )
    return (
        Move({}, {"neck_flexion": CROWN_HEAD_TILT, **ARMS_RELAXED}, 1.0, "tilt the head forward"),
        Move(
            both_hands(lambda side: at_site(sites[side], (0.0, 0.0, -HOOD_APPROACH), face=False)),
            CROWN_REACH,
            0.9,
            "hands over the head to the crown",
            seed=CROWN_REACH,
        ),
        Move(
            both_hands(lambda side: at_site(sites[side], (0.0, 0.0, -HOOD_TAKE), face=False)),
            {},
            0.5,
            "take the crown",
        ),
        # Firm first, so that the second hand's touch cannot turn the dome
        # about the first hand's pinch; then both loosen to pinches.
        Grasp("right", sites["right"]),
        Grasp("left", sites["left"]),
        Grasp("right", sites["right"], pinch=True),
        Grasp("left", sites["left"], pinch=True),
        *pull,
        Move(held(sites, CROWN_AWAY, "stance"), {}, 0.8, "forward and down, away from the face"),
        *_right_hand_to_the_bin(sites["right"], CROWN_OUT, {**HOOD_LEFT_ASIDE, "neck_flexion": 0.0},
                                over_bin, drop, settle=CROWN_SETTLE),
    )
