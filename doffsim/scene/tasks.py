"""The robot's part in each item's removal, after the thesis' Table 7.1: tools and grasp sites.

Suction for the face shield and goggles (one arm; doffsim uses the right),
two parallel grippers for the apron, hood and coverall. The grasp sites are
the items' (``PpeDesign.grasp_sites``); each site's z axis points into the
part, the tool's approach direction. The person faces the robot, so the
wearer's left side is on the robot's right: the right arm takes the
``*_left`` site (the arms never cross).
"""

from __future__ import annotations

from collections.abc import Mapping

from doffsim.validation import FrozenMap

#: Tool per robot arm, per item.
TASK_TOOLS: Mapping[str, Mapping[str, str]] = FrozenMap({
    "goggles": FrozenMap({"left": "gripper", "right": "suction"}),
    "faceshield": FrozenMap({"left": "gripper", "right": "suction"}),
    "apron": FrozenMap({"left": "gripper", "right": "gripper"}),
    "hood": FrozenMap({"left": "gripper", "right": "gripper"}),
    "coverall": FrozenMap({"left": "gripper", "right": "gripper"}),
})

#: The grasp site each robot arm holds, per item; the arms an item lists are
#: the arms its assisted removal uses.
ROBOT_GRASP_SITES: Mapping[str, Mapping[str, str]] = FrozenMap({
    "goggles": FrozenMap({"right": "frame_front"}),
    "faceshield": FrozenMap({"right": "visor_lip"}),
    "apron": FrozenMap({"left": "neck_right", "right": "neck_left"}),
    "hood": FrozenMap({"left": "fringe_right", "right": "fringe_left"}),
    "coverall": FrozenMap({"left": "shoulder_right", "right": "shoulder_left"}),
})

#: The bodies of each item (unprefixed, root first: a demonstration's
#: ``part_names`` are among them), as ``doffsim.ppe`` builds them for every
#: subject (tests/test_scene.py checks them against the built designs).
ITEM_PARTS: Mapping[str, tuple[str, ...]] = FrozenMap({
    "apron": ("apron", "middle", "skirt"),
    "faceshield": ("faceshield", "strap", "band"),
    "goggles": ("goggles", "strap", "band"),
    "hood": ("hood", "cape"),
    "coverall": ("coverall", "front_left", "front_right", "left_sleeve_upper",
                 "left_sleeve_lower", "left_leg_upper", "left_leg_lower", "right_sleeve_upper",
                 "right_sleeve_lower", "right_leg_upper", "right_leg_lower"),
})
#: The grasp sites of each item and the robot tool that takes each (``"hand"``:
#: the person's only), as ``PpeDesign.grasp_sites`` (checked likewise).
ITEM_GRASP_SITES: Mapping[str, Mapping[str, str]] = FrozenMap({
    "apron": FrozenMap({**dict.fromkeys(("neck_left", "neck_right", "waist_left",
                                         "waist_right"), "gripper"),
                        **dict.fromkeys(("pinch_left", "pinch_right"), "hand")}),
    "faceshield": FrozenMap({"visor_lip": "suction", "headband_back": "hand",
                             "visor_edge": "hand"}),
    "goggles": FrozenMap({"strap_back": "hand", "frame_front": "suction", "frame_side": "hand"}),
    "hood": FrozenMap({"crown": "hand", "crown_left": "hand", "crown_right": "hand",
                       "fringe_left": "gripper", "fringe_right": "gripper",
                       "hem_left": "hand", "hem_right": "hand"}),
    "coverall": FrozenMap({**dict.fromkeys(("lapel_left", "lapel_right", "shoulder_left",
                                            "shoulder_right", "cuff_left", "cuff_right"),
                                           "gripper"), "zipper_pull": "hand"}),
})

#: The person's set-up step for the robot's grasp (thesis §7.0.2), per item:
#: hand -> the item's site it holds while presenting the part to the robot's
#: tool(s). The face shield is held by its bottom lip beside the suction cup
#: ("so that the vacuum gripper has a flat surface"); the goggles by the
#: frame's lower edge at the side; the hood's fringes are lifted into the two
#: grippers, one hand each. The apron and the coverall have none: the
#: grippers take the apron's neck strap and the coverall's shoulders where
#: they lie, on the shoulders, in the tools' reach and clear of the face, so
#: holding them out would only bring the hands up to the neck; the
#: coverall's own preparation (the unzipping) is the person's own steps
#: (``doffsim.process.person_steps``).
SETUP_GRIPS: Mapping[str, Mapping[str, str]] = FrozenMap({
    "faceshield": FrozenMap({"right": "visor_edge"}),
    "goggles": FrozenMap({"right": "frame_side"}),
    "hood": FrozenMap({"left": "hem_left", "right": "hem_right"}),
})
#: How far the person brings the held part to the waiting tool(s) in the
#: set-up step [m], along :data:`SETUP_DIRECTION`: the shield and goggles
#: lifted off the face into the cup, the hood's hem lifted into the open
#: jaws. Assumption (the thesis gives no distance): a few
#: centimetres, more than the hand-over's 2 cm reach, so that the hand-over
#: is the person's doing.
SETUP_PRESENT: Mapping[str, float] = FrozenMap({"faceshield": 0.04, "goggles": 0.04,
                                                "hood": 0.03})
#: Which way the part is brought: ``"out"`` along the robot sites' outward
#: direction (the cup's flat surface brought to the waiting cup), ``"up"``
#: (the hood's hem lifted into the jaws waiting above it: the rigid cape
#: cannot tilt out on the head, its back resting on the shoulders, so the
#: hands lift the hood by it).
SETUP_DIRECTION: Mapping[str, str] = FrozenMap({"faceshield": "out", "goggles": "out",
                                                "hood": "up"})
