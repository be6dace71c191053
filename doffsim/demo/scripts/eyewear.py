"""The goggles' and the face shield's unassisted scripts: the strap lifted from behind the head."""

from __future__ import annotations

from doffsim.demo.postures import ARMS_DOWN
from doffsim.demo.scripts.common import BIN, RIGHT_ARM_OVERHEAD, deg
from doffsim.demo.steps import Grasp, Move, Release, Step, Wait, at_site, in_stance, on_body


def strap_over_the_head(site: str, item: str) -> tuple[Step, ...]:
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
    return strap_over_the_head("strap_back", "goggles")


def faceshield() -> tuple[Step, ...]:
    """Face shield (CDC N95 option): strap up and over the head, the shield falls forward.

    CDC has both hands at the temples; doffsim's shield offers the back of the
    headband (``headband_back``) to the wearer's hand, so one hand lifts the
    band from behind, up over the head and forward, never pushing the visor
    from the front. Into the bin.
    """
    return strap_over_the_head("headband_back", "face shield")
