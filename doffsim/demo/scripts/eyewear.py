"""The goggles' and the face shield's unassisted scripts, strap or front.

``cdc``: the strap lifted from behind the head; ``front_grab``: the item
taken at its front and pulled over the face.
"""

from __future__ import annotations

from doffsim.demo.postures import ARMS_DOWN
from doffsim.demo.scripts.common import BIN, RIGHT_ARM_OVERHEAD, deg
from doffsim.demo.steps import (
    Grasp,
    Move,
    Release,
    Step,
    Wait,
    at_site,
    from_site,
    in_stance,
    on_body,
)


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


#: Front grab (an observed deviation, BEHAVIOUR_DATA.md: people touch the
#: item's outer surface): the hand comes to the front from this far [m, along
#: the site's approach axis], pulls the item this far forward off the face,
#: then this far up over the brow [m, head axes] (doffsim choices; the strap
#: stretches behind the head as it would).
FRONT_APPROACH = 0.08
FRONT_PULL = 0.08
FRONT_LIFT = (0.04, 0.0, 0.15)


def front_grab(site: str, item: str) -> tuple[Step, ...]:
    """Take the item at its front, pull it forward off the face, up over the head, bin."""
    return (
        Move({"right": at_site(site, (0.0, 0.0, -FRONT_APPROACH))}, {}, 1.0,
             f"hand to the front of the {item}"),
        Move({"right": at_site(site, (0.0, 0.0, -0.01))}, {}, 0.5, f"hand on the {item}"),
        Grasp("right", site),
        Move({"right": from_site(site, (FRONT_PULL, 0.0, 0.0), "head")}, {}, 0.8,
             "pull it forward off the face"),
        Move({"right": from_site(site, FRONT_LIFT, "head")}, {"neck_flexion": deg(15)}, 1.0,
             "up over the face and the brow"),
        Move({"right": on_body("head", (0.10, 0.0, 0.32))}, {}, 1.0,
             "over the top of the head: the strap comes off"),
        Move({"right": on_body("head", (0.22, 0.0, 0.20))}, {}, 0.9,
             f"bring the {item} forward, away from the face"),
        Move({"right": in_stance(BIN)}, {"neck_flexion": 0.0}, 1.1, "carry to the bin"),
        Release("right"),
        Wait(0.3, "let go"),
        Move({}, ARMS_DOWN, 1.0, "arm down"),
    )


def goggles_front_grab() -> tuple[Step, ...]:
    """Goggles taken by the frame at the front (``frame_side``) and pulled forward over the face."""
    return front_grab("frame_side", "goggles")


def faceshield_front_grab() -> tuple[Step, ...]:
    """Face shield taken by the visor's front edge (``visor_edge``) and lifted over the face."""
    return front_grab("visor_edge", "face shield")
