"""The doffing techniques of each item: the guideline one and the observed deviations.

A technique is a named way of taking an item off, each a scripted
demonstration (``doffsim.demo.scripts``). The names follow issue 21 and
``BEHAVIOUR_DATA.md``: ``cdc`` is the guideline (CDC/WHO) technique;
deviations are named for what the hands do (``front_grab``: the item taken
at its front and pulled over the face).

The hood's guideline technique is ``crown`` (the thesis' unassisted grip).
The rigid coverall cannot be peeled (``doffsim.demo.scripts.coverall``
measures why): its only technique is today's script, named for what it
does (``over_head``). A ``clean`` subject uses the first technique of
each item (:data:`CLEAN_TECHNIQUES`).
"""

from __future__ import annotations

from collections.abc import Mapping

from doffsim.errors import InvalidValueError, unknown_name
from doffsim.ppe import PPE_ITEMS
from doffsim.validation import FrozenMap

#: The scripted techniques of each item, the clean one first.
TECHNIQUES: Mapping[str, tuple[str, ...]] = FrozenMap({
    "goggles": ("cdc", "front_grab"),
    "faceshield": ("cdc", "front_grab"),
    "apron": ("cdc", "waist", "over_head"),
    "hood": ("crown", "fringe"),
    "coverall": ("over_head",),
})
#: The technique of a flawless subject (``--behaviour clean``): the guideline
#: technique where it is scripted, else the item's only script.
CLEAN_TECHNIQUES: Mapping[str, str] = FrozenMap({item: TECHNIQUES[item][0] for item in PPE_ITEMS})


def check_technique(item: str, technique: object) -> str:
    """Returns ``technique`` if it is one of ``item``'s, else raises listing the valid ones.

    Raises:
        UnknownNameError: For an unknown item or technique.
    """
    if not isinstance(item, str) or item not in TECHNIQUES:
        raise unknown_name("PPE item", item, PPE_ITEMS)
    if not isinstance(technique, str) or technique not in TECHNIQUES[item]:
        raise unknown_name(f"{item} technique", technique, TECHNIQUES[item])
    return technique


def parse_techniques(text: str) -> FrozenMap:
    """``"ITEM=NAME[,ITEM=NAME]"`` as item -> technique (the ``--technique`` switch).

    Raises:
        InvalidValueError: For a part without ``=`` or an item named twice.
        UnknownNameError: For an unknown item or technique, listing the valid ones.
    """
    if not isinstance(text, str) or not text.strip():
        raise InvalidValueError(f"--technique needs ITEM=NAME[,ITEM=NAME] (items: "
                                f"{', '.join(PPE_ITEMS)}); got {text!r}")
    out: dict[str, str] = {}
    for part in text.split(","):
        item, sep, name = (s.strip() for s in part.partition("="))
        if not sep or not item or not name:
            raise InvalidValueError(f"--technique part {part.strip()!r} is not ITEM=NAME "
                                    f"(e.g. goggles=front_grab)")
        if item in out:
            raise InvalidValueError(f"--technique names {item!r} twice")
        out[item] = check_technique(item, name)
    return FrozenMap(out)
