"""PPE items as articulated rigid bodies, fitted to a subject (thesis §6.0.1)."""

from __future__ import annotations

import importlib
import importlib.util

from doffsim.errors import InvalidValueError
from doffsim.human.anthropometry import Anthropometry
from doffsim.ppe.item import Mount, PpeDesign, Tie
from doffsim.scene.names import HUMAN_PREFIX

#: The five items of the thesis' study, in its order (Table 7.2).
PPE_ITEMS = ("apron", "faceshield", "goggles", "hood", "coverall")


def _module(name: str) -> str:
    return f"doffsim.ppe.{name}"


def available_items() -> tuple[str, ...]:
    """The PPE items this installation can build (each is a module ``doffsim.ppe.<item>``)."""
    return tuple(n for n in PPE_ITEMS if importlib.util.find_spec(_module(n)) is not None)


def build_ppe(name: str, anthropometry: Anthropometry) -> PpeDesign:
    """Builds one PPE item fitted to a subject (``doffsim.ppe.<name>.build_<name>``).

    Raises:
        InvalidValueError: If ``name`` is not an item, or not built by this version.
    """
    _check_item(name)
    return getattr(importlib.import_module(_module(name)), f"build_{name}")(anthropometry)


def _check_item(name: str) -> None:
    if name not in PPE_ITEMS:
        raise InvalidValueError(f"PPE item {name!r} does not exist. Valid: {', '.join(PPE_ITEMS)}")
    if name not in available_items():
        raise InvalidValueError(
            f"PPE item {name!r} is not built by this version of doffsim. "
            f"Available: {', '.join(available_items())}"
        )


def person_ties(design: PpeDesign) -> frozenset[str]:
    """The item's ties that fasten it to the person (not those joining its own parts).

    An apron's neck loop and waist tie hold it on the body; a coverall's
    zipper and sleeve seams join its parts to each other, and releasing them
    does not take it off.

    Args:
        design: The item fitted to a subject (:func:`build_ppe`).
    """
    return frozenset(t.name for t in design.ties if t.other_body.startswith(HUMAN_PREFIX))


__all__ = [
    "PPE_ITEMS", "Mount", "PpeDesign", "Tie", "available_items", "build_ppe", "person_ties",
]
