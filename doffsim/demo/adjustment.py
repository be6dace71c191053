"""Adjustments and slips: a free hand pushes the worn item up; a grip lost and taken again.

People adjust their PPE while they doff (a commonly listed doffing error,
``BEHAVIOUR_DATA.md``: "adjusting an item during removal"): they push the
goggles up on the nose and straighten the hood. An
adjustment (due at a time drawn in ``doffsim.demo.behaviour``) is carried out
by the script runner like a face touch (``doffsim.demo.excursion``): at the
first step boundary after it is due where its hand is free and the item is
still worn, the hand goes by the via posture to :data:`TOUCH_OFF` in front of
the item's site, onto it (the palm on the item, as the scripts' grasps
approach), pushes it :data:`ADJUST_PUSHES` along the head's z axis (the
contact carries the item with the hand), rests, and goes back the same way.
No grasp is made: the item moves only by the contact, and the
demonstration's grasp events are unchanged.

A slip (its grasps drawn in ``doffsim.demo.behaviour``) happens as a script's
new grasp is made: the part slips out of the fingers in the first control
period of the pull (the grasp is released and recorded so, shorter than
``doffsim.segment.MIN_DURATION``: the planners see one phase), the hand
waits, then reaches for the site again with the script's corrections and
takes it (:class:`SlipRecord`).

The goggles are pushed up by their frame; the hood is straightened by the
front of its fringe on the right, pressed down (a hood settled back onto the
head). Measured, the ways the hood could not take: pushed up by its
``crown_right`` pinch site, the rigid hood was knocked off the head and fell
0.72 m (p50 male); pressed down there, the arm's way was never clear of the
worn hood before its removal (p5 female to p95 male, both techniques). The
face shield has none: its lower edge pushed up 1.5 cm at ``visor_edge``
knocked the rigid shield off its forehead pads for 4 of 6 demonstrations (p5
female and p50 male, both techniques), where a real shield's elastic would
hold it. The apron and coverall have no site a hand pushes them by.
"""

from __future__ import annotations

from typing import NamedTuple

from doffsim.validation import FrozenMap

#: Item -> (hand, site) of its adjustment: the goggles' frame on the
#: wearer's right (the site the set-up step's hand holds,
#: ``doffsim.scene.tasks.SETUP_GRIPS``); the hood's fringe on the right.
ADJUST_SITES = FrozenMap({"goggles": ("right", "frame_side"), "hood": ("right", "fringe_right")})
#: Item -> how far the hand pushes it along the head's z axis [m], + up (a
#: doffsim choice: a nudge of the goggles up the nose; the hood's fringe
#: pressed down as much).
ADJUST_PUSHES = FrozenMap({"goggles": 0.015, "hood": -0.015})
#: The palm comes to this far short of the site along its approach axis [m]
#: (the scripts' grasps take the site 1 cm short of it).
ADJUST_SHORT = 0.01
#: The shares of the reach of its four legs: to the via posture, off the
#: item, onto it, the push. A doffsim choice.
ADJUST_LEGS = (0.4, 0.2, 0.2, 0.2)


class AdjustmentRecord(NamedTuple):
    """An adjustment as it happened in a demonstration.

    Attributes:
        start: When the hand left for the item [s, demonstration time].
        end: When it was back [s].
        site: The item's site the hand pushed (:data:`ADJUST_SITES`).
        side: The hand (``"left"``/``"right"``).
        reached: False for an attempt the item cut short on the arm's way out.
    """

    start: float
    end: float
    site: str
    side: str
    reached: bool = True


class SlipRecord(NamedTuple):
    """A grip that slipped: the hand lost the part as it began to pull and took it again.

    Attributes:
        time: When the grip slipped [s, demonstration time].
        side: The hand (``"left"``/``"right"``).
        site: The grasp site it had taken (and took again).
    """

    time: float
    side: str
    site: str
