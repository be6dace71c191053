"""Unassisted doffing scripts, item by item and technique by technique (DOFFING_PROTOCOLS.md).

Each function returns the steps for one item and technique
(:mod:`doffsim.demo.steps`); targets are relative to the item's grasp sites
and the person's body, so one script fits every subject. One module per
item: ``eyewear`` (goggles, face shield), ``apron``, ``hood``,
``coverall``; ``common`` holds what they share. The technique names are
those of :data:`doffsim.demo.techniques.TECHNIQUES`.
"""

from __future__ import annotations

from doffsim.demo.scripts.apron import apron, apron_cdc, apron_over_head
from doffsim.demo.scripts.coverall import coverall
from doffsim.demo.scripts.eyewear import (
    faceshield,
    faceshield_front_grab,
    goggles,
    goggles_front_grab,
)
from doffsim.demo.scripts.hood import hood, hood_crown
from doffsim.demo.steps import Step
from doffsim.demo.techniques import CLEAN_TECHNIQUES, TECHNIQUES, check_technique
from doffsim.errors import unknown_name
from doffsim.validation import FrozenMap

#: Item -> technique -> script.
TECHNIQUE_SCRIPTS = FrozenMap({
    "goggles": FrozenMap({"cdc": goggles, "front_grab": goggles_front_grab}),
    "faceshield": FrozenMap({"cdc": faceshield, "front_grab": faceshield_front_grab}),
    "apron": FrozenMap({"cdc": apron_cdc, "waist": apron, "over_head": apron_over_head}),
    "hood": FrozenMap({"crown": hood_crown, "fringe": hood}),
    "coverall": FrozenMap({"over_head": coverall}),
})
#: Item -> its clean technique's script (``CLEAN_TECHNIQUES``).
SCRIPTS = FrozenMap({item: TECHNIQUE_SCRIPTS[item][name]
                     for item, name in CLEAN_TECHNIQUES.items()})
if {i: tuple(s) for i, s in TECHNIQUE_SCRIPTS.items()} != dict(TECHNIQUES):
    raise ImportError("doffsim.demo.scripts and doffsim.demo.techniques name different techniques")


def script_for(task: str, technique: str | None = None) -> tuple[Step, ...]:
    """The unassisted script of one item and technique (default its clean technique).

    Raises:
        UnknownNameError: For an item without a script or an unknown technique.
    """
    if not isinstance(task, str) or task not in TECHNIQUE_SCRIPTS:
        raise unknown_name("doffing script", task, TECHNIQUE_SCRIPTS)
    name = CLEAN_TECHNIQUES[task] if technique is None else check_technique(task, technique)
    return TECHNIQUE_SCRIPTS[task][name]()
