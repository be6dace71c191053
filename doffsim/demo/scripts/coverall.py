"""The coverall's unassisted script: unzip, lift it off the shoulders and over the head, drop it.

CDC and WHO (DOFFING_PROTOCOLS.md): unzip with the head tilted back, peel the
coverall off the shoulders down and back, draw the arms out of the sleeves,
roll it down inside out to the ankles and step out of it. doffsim's coverall
(``doffsim.ppe.coverall``) is a rigid shell around the trunk: a back panel
and yoke resting on the shoulders by sphere pads, two front halves on side
hinges, and sleeves and legs that slide on the limbs apart from it once the
sleeve ties give. Measured on the built subjects (p5 female to p95 male), it
allows one way off, which this script takes (a deviation forced by the model,
not a protocol choice):

* Down the body it cannot go: its shoulder pads rest on top of the
  shoulders, inside the body's outline, and dropping it straight down runs
  them 4-6 cm into the trunk, pelvis and thighs. It drops free only from
  10-12 cm behind the shoulders (front halves open), and no hand holding a
  lapel reaches that far back at shoulder height (the human IK misses by
  4-7 cm); peeled forward about the pads instead, the yoke ends up clamped
  around the chest (pads in front, back panel behind).
* Over the head it can go: lifted 0.5-0.6 m with the front halves open, it
  clears the head, and it comes forward and down in front of the person.

So: 1. Head back, the right hand draws the zipper pull from the sternal
notch to the crotch (``open_zipper`` as it passes each tie). 2. Both hands
take the lapels and swing the front halves open. 3. Leaning back a little,
they lift the coverall off the shoulders; the sleeve seams give (ties above
``SLEEVE_TIE_THRESHOLD``). 4. Pinching the lapels (the garment turns in the
fingers), they lift it over the head, bring it forward and down in front,
and let go; the person straightens up and steps back from it. The sleeves
and legs stay on the limbs: once the sleeve ties give, nothing joins them to
the shell, they do not collide (``on_body`` does not see them), and the legs
have no grasp site. Sizes and durations below were measured on the three
test subjects (p5 female, p50 male, p95 male, seeds 1-6).
"""

from __future__ import annotations

import math

from doffsim.demo.postures import ARMS_DOWN, ARMS_FORWARD
from doffsim.demo.steps import (
    Event,
    Grasp,
    Move,
    Release,
    Step,
    Target,
    Wait,
    at_site,
    from_site,
)

deg = math.radians

#: The zipper's named event (``doffsim.ppe.coverall.open_zipper``).
OPEN_ZIPPER = "doffsim.ppe.coverall.open_zipper"
#: The zipper's tie fractions are 0.05, 0.5 and 0.95 of its length: the hand
#: opens it as far as it has drawn the pull (notch 0, crotch 1).
ZIPPER_STARTED, ZIPPER_HALF, ZIPPER_OPEN = 0.05, 0.5, 1.0
#: Head tilted back to see the zipper (CDC) [rad].
HEAD_BACK = deg(-20)
#: The right arm at the zipper: elbow out to the side, so that the forearm
#: stays off the front of the shell (its colliding hull is 20 mm off the
#: skin; a forearm along the chest pushed it with up to 130 N and broke the
#: sleeve ties) [deg].
ZIP_REACH = {
    "shoulder_abduction": 45,
    "shoulder_flexion": 30,
    "elbow_flexion": 110,
    "shoulder_rotation": 20,
}
ZIP_DRAW = {
    "shoulder_abduction": 25,
    "shoulder_flexion": 35,
    "elbow_flexion": 70,
    "shoulder_rotation": 0,
}
#: Where the hand draws the pull: 7-9 cm in front of the zipper (the hand's
#: reach of the pull, and clear of the hull), via a point 25 cm above the
#: crotch end (half way for every subject: the zipper is 0.47-0.58 m long) [m].
PULL_OUT = (0.07, 0.0, -0.02)
PULL_DOWN = (0.08, 0.0, -0.12)
ZIPPER_MIDDLE = (0.09, 0.0, 0.25)
ZIPPER_END = 0.08

LAPELS = {"left": "lapel_left", "right": "lapel_right"}
#: Both arms reaching for the lapels (an IK seed and rest posture) [deg].
LAPEL_REACH = {"shoulder_flexion": 30, "shoulder_abduction": 20, "elbow_flexion": 100}
#: The lapels swung open about the side-seam hinges, in two moves: the
#: lapel's offset [m, torso axes, + outward] and the hand's turn about the
#: vertical [rad] (each lapel is ~0.14 m from its hinge on every subject:
#: 45 then 85 deg open).
OPEN_HALF = ((0.04, 0.10, 0.0), deg(45))
OPEN_WIDE = ((-0.03, 0.09, 0.0), deg(40))
#: Off the shoulders: the hands lift it 8 cm with the trunk leaning back 10
#: deg (its weight then rests on the back panel, not on the back pads, which
#: otherwise jam on the upper back); the sleeve ties give. Then they pinch the
#: lapels and lift it another 22 cm, slowly (1.4 s: quicker, the back pads
#: catch on the back and load the elbows past their range).
FIRST_LIFT = 0.08
LEAN_BACK = deg(-10)
SECOND_LIFT = 0.22
#: Over the head (head bowed, away from it), forward, and down in front [m].
OVER_HEAD = (0.05, 0.0, 0.35)
FORWARD = (0.25, 0.0, 0.0)
#: It is let go of 35 cm in front of where the lapels were over the head,
#: 45 cm lower (closer, the rigid shell tumbles back against the feet in one
#: drop in three; bent over it, the person straightens up into it).
DOWN_IN_FRONT = (0.35, 0.0, -0.45)
HEAD_DOWN = deg(30)
#: A step back from where it falls [m].
STEP_BACK = {"root_x": -0.35}


def _per_side(angles: dict[str, float], side: str) -> dict[str, float]:
    """One arm's joint angles [deg] as a posture [rad]."""
    return {f"{side}_{kind}": deg(v) for kind, v in angles.items()}


def _lapels(offset: tuple[float, float, float], turn: float | None = 0.0) -> dict[str, Target]:
    """Both hands moved by ``offset`` [m, torso axes, y outward] from the lapels they hold.

    With ``turn`` [rad] each hand also turns about the vertical, outward
    (a firm grip swings its front half about the hinge); None: a pinch,
    orientation free.
    """
    targets = {}
    for side, s in (("left", 1.0), ("right", -1.0)):
        x, y, z = offset
        spin = None if turn is None else (0.0, 0.0, s * turn)
        targets[side] = from_site(LAPELS[side], (x, s * y, z), "torso", turn=spin)
    return targets


def _unzip() -> tuple[Step, ...]:
    """Head back; the right hand draws the pull from the notch to the crotch."""
    reach, draw = _per_side(ZIP_REACH, "right"), _per_side(ZIP_DRAW, "right")
    pull = "zipper_pull"
    return (
        Move({}, {"neck_flexion": HEAD_BACK}, 0.6, "tilt the head back"),
        Move(
            {"right": at_site(pull, (0.0, 0.0, -0.08), face=False)},
            reach,
            1.0,
            "hand to the zipper pull",
            seed=reach,
        ),
        Move({"right": at_site(pull, (0.0, 0.0, -0.015), face=False)}, reach, 0.5, "on the pull"),
        Event(OPEN_ZIPPER, {"down_to": ZIPPER_STARTED}, "the pull starts down"),
        Move({"right": from_site(pull, PULL_OUT)}, reach, 0.4, "draw the pull out and down"),
        Move({"right": from_site(pull, PULL_DOWN)}, draw, 0.5, "draw the pull down"),
        Move({"right": from_site("zipper_bottom", ZIPPER_MIDDLE)}, draw, 0.6, "down to the navel"),
        Event(OPEN_ZIPPER, {"down_to": ZIPPER_HALF}, "half open"),
        Move(
            {"right": at_site("zipper_bottom", (0.0, 0.0, -ZIPPER_END), face=False)},
            draw,
            0.6,
            "down to the crotch",
        ),
        Event(OPEN_ZIPPER, {"down_to": ZIPPER_OPEN}, "zipper open"),
        Move(
            {"right": from_site("zipper_bottom", (0.15, -0.1, 0.1))},
            {"neck_flexion": 0.0},
            0.6,
            "head up, hand away",
        ),
    )


def _off_the_shoulders() -> tuple[Step, ...]:
    """Take the lapels, open the front, lift it off the shoulders (the sleeve seams give)."""
    reach = {**_per_side(LAPEL_REACH, "left"), **_per_side(LAPEL_REACH, "right")}

    def at_lapels(out: float) -> dict[str, Target]:
        return {s: at_site(LAPELS[s], (0.0, 0.0, -out), face=False) for s in LAPELS}

    return (
        Move(at_lapels(0.08), reach, 0.9, "hands to the lapels", seed=reach),
        Move(at_lapels(0.01), reach, 0.5, "take the lapels"),
        Grasp("left", LAPELS["left"]),
        Grasp("right", LAPELS["right"]),
        Move(_lapels(*OPEN_HALF), {}, 0.6, "open the front"),
        Move(_lapels(*OPEN_WIDE), {}, 0.6, "open the front wide"),
        Move(
            _lapels((0.0, 0.0, FIRST_LIFT)),
            {"lumbar_flexion": LEAN_BACK},
            0.8,
            "lean back, lift it off the shoulders: the sleeve seams give",
        ),
        Grasp("left", LAPELS["left"], pinch=True),
        Grasp("right", LAPELS["right"], pinch=True),
        Move(_lapels((0.0, 0.0, SECOND_LIFT), None), {}, 1.4, "lift it up the back of the head"),
    )


def coverall() -> tuple[Step, ...]:
    """Coverall: unzip, open the front, lift it off the shoulders and over the head, drop it.

    See the module docstring for why it goes over the head rather than down
    to the ankles (the rigid shell's shoulder pads).
    """
    return (
        *_unzip(),
        *_off_the_shoulders(),
        Move(_lapels(OVER_HEAD, None), {"neck_flexion": HEAD_DOWN}, 1.0, "up over the head"),
        Move(_lapels(FORWARD, None), {}, 1.0, "forward over the head"),
        Move(
            _lapels(DOWN_IN_FRONT, None),
            {"neck_flexion": 0.0, "lumbar_flexion": 0.0},
            1.2,
            "upright again, down in front",
        ),
        Release("left"),
        Release("right"),
        Move({}, ARMS_FORWARD, 0.5, "hands out of its way"),
        Wait(0.5, "it falls"),
        Move({}, {"lumbar_flexion": 0.0, **STEP_BACK}, 1.2, "straighten up, step back from it"),
        Move({}, ARMS_DOWN, 0.8, "arms down"),
    )
