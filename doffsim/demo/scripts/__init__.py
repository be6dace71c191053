"""Unassisted doffing scripts, item by item (CDC/WHO/MSF steps, DOFFING_PROTOCOLS.md).

Each function returns the steps for one item (:mod:`doffsim.demo.steps`);
targets are relative to the item's grasp sites and the person's body, so
one script fits every subject. One module per item: ``eyewear`` (goggles,
face shield), ``apron``, ``hood``, ``coverall``; ``common`` holds what they
share.
"""

from __future__ import annotations

from doffsim.demo.scripts.apron import apron
from doffsim.demo.scripts.coverall import coverall
from doffsim.demo.scripts.eyewear import faceshield, goggles
from doffsim.demo.scripts.hood import hood
from doffsim.demo.steps import Step
from doffsim.errors import unknown_name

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
    if not isinstance(task, str) or task not in SCRIPTS:
        raise unknown_name("doffing script", task, SCRIPTS)
    return SCRIPTS[task]()
