"""The state of a worn PPE item, read from the simulation (never scripted).

What the item touches comes from MuJoCo's contacts, the strap from its
joint, the ties from their equalities, the graspers from the grasp welds.
Whether the item still surrounds the head or trunk comes from its collision
geometry (:mod:`doffsim.ppe.enclosure`). The thesis' removal/placement changepoint (eq. 6.1) is the
first frame where this state changes from worn.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from doffsim.errors import InvalidValueError, unknown_name
from doffsim.ppe.enclosure import BodyEnclosure
from doffsim.scene.handle import SceneHandle
from doffsim.scene.names import HUMAN_PREFIX, PPE_PREFIX
from doffsim.validation import require

#: A strap within this of its lower limit has collapsed [m].
COLLAPSED_WITHIN = 0.005

#: Names of a demonstration's PPE state channels (``Demonstration.ppe_state``),
#: one value per frame: the item on the body (bool), the strap's length [m],
#: and, per tie, whether it has released (bool; ``TIE_RELEASED_PREFIX + name``).
ON_BODY = "on_body"
STRAP_EXTENSION = "strap_extension"
TIE_RELEASED_PREFIX = "tie_released:"


@dataclass(frozen=True)
class PpeState:
    """What a PPE item is doing at one instant.

    Attributes:
        item: The item's name.
        touching: Human body parts (``"head"``, ``"torso"``...) in contact with it,
            except the hands and forearms of the person's graspers holding it.
        strap_extension: Length of the elastic strap [m], or None.
        strap_collapsed: The strap has snapped back to its lower limit.
        released_ties: Ties that have released (``"neck_loop"``...).
        held_by: Graspers holding it (``"human/left"``, ``"robot/right"``...).
        penetration: Deepest interpenetration with the person [m], >= 0.
        tied_to: Human body parts the item is still tied to (an apron hanging
            away from the chest on its neck loop is still worn), directly or
            through a part they carry (a coverall's shell, by the sleeve
            seam, to the upper arm in the sleeve).
        surrounds: Body parts (``"head"``, ``"torso"``) the item still
            surrounds (see :class:`~doffsim.ppe.enclosure.BodyEnclosure`): a
            hood or coverall lifted over the head, touching nothing, is not
            off until it has cleared the crown.
    """

    item: str
    touching: frozenset[str]
    strap_extension: float | None
    strap_collapsed: bool
    released_ties: frozenset[str]
    held_by: frozenset[str]
    penetration: float
    tied_to: frozenset[str] = frozenset()
    surrounds: frozenset[str] = frozenset()

    @property
    def on_body(self) -> bool:
        """The item still touches the person, is tied to them, or surrounds their head or trunk."""
        return bool(self.touching or self.tied_to or self.surrounds)

    @property
    def off_body(self) -> bool:
        """The item neither touches the person, nor is tied to them, nor surrounds them."""
        return not self.on_body


class PpeStateReader:
    """Reads :class:`PpeState` from a scene's data (ids resolved once).

    Args:
        model: The scene's model.
        item: The scene's handle, or the worn item's name (the ids are then
            found by the scene's naming: ``ppe/``, ``human/``, ``grasp:``).

    Raises:
        InvalidValueError: If the scene has no PPE item.
        UnknownNameError: If the named item is not worn in this scene.
    """

    def __init__(self, model: mujoco.MjModel, item: SceneHandle | str) -> None:
        if isinstance(item, SceneHandle):
            if item.ppe_item is None:
                raise InvalidValueError("the scene has no PPE item (build it with ppe=...)")
            ids = item.ppe_item
            self.name, bodies, self._ties = ids.name, list(ids.bodies), dict(ids.ties)
            self._strap, self._strap_low = ids.strap_qpos, ids.strap_range[0]
            root = int(ids.bodies[0])
        else:
            self.name, bodies, self._ties = _resolve_by_name(model, item)
            root = model.body(PPE_PREFIX + self.name).id
            strap = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, PPE_PREFIX + "strap_length")
            self._strap = int(model.jnt_qposadr[strap]) if strap >= 0 else -1
            self._strap_low = float(model.jnt_range[strap][0]) if strap >= 0 else 0.0
        self._is_item = np.zeros(model.nbody, dtype=bool)
        self._is_item[bodies] = True
        self._human_part = {
            b: model.body(b).name[len(HUMAN_PREFIX) :]
            for b in range(model.nbody)
            if model.body(b).name.startswith(HUMAN_PREFIX)
        }
        # Ties to the person, by eq id: to a human body, or to an item body
        # carried by one (a coverall's shell tied to the sleeve on the arm).
        self._body_ties = {}
        for eq in self._ties.values():
            for obj in (int(model.eq_obj1id[eq]), int(model.eq_obj2id[eq])):
                carrier = _carrier(model, obj, self._human_part)
                if carrier in self._human_part:
                    self._body_ties[eq] = self._human_part[carrier]
        self._welds: dict[str, list[int]] = {}
        for e in range(model.neq):
            name = model.equality(e).name
            if name.startswith("grasp:"):
                self._welds.setdefault(name.split(":")[1], []).append(e)
        self._enclosure = BodyEnclosure(model, root)

    def read(self, model: mujoco.MjModel, data: mujoco.MjData) -> PpeState:
        """The item's state now (contacts must be current, e.g. after mj_step or mj_forward)."""
        touching = set()
        penetration = 0.0
        body_of = model.geom_bodyid
        held = frozenset(g for g, eqs in self._welds.items() if any(data.eq_active[e] for e in eqs))
        # A hand holding the item touches it by holding it: that is not wearing it.
        holding = {f"{g.split('/')[1]}_{part}" for g in held if g.startswith("human/")
                   for part in ("hand", "forearm")}
        for contact in data.contact[: data.ncon]:
            b1, b2 = body_of[contact.geom1], body_of[contact.geom2]
            if self._is_item[b1] == self._is_item[b2]:
                continue
            other = b2 if self._is_item[b1] else b1
            part = self._human_part.get(int(other))
            if part is not None and part not in holding:
                touching.add(part)
                penetration = max(penetration, -float(contact.dist))
        strap = None
        collapsed = False
        if self._strap >= 0:
            strap = float(data.qpos[self._strap])
            collapsed = strap <= self._strap_low + COLLAPSED_WITHIN
        released = frozenset(name for name, eq in self._ties.items() if not data.eq_active[eq])
        tied = frozenset(part for eq, part in self._body_ties.items() if data.eq_active[eq])
        return PpeState(
            self.name, frozenset(touching), strap, collapsed, released, held, penetration, tied,
            self._enclosure.surrounded(data),
        )


def _carrier(model: mujoco.MjModel, body: int, human: dict[int, str]) -> int:
    """The nearest human body at or above ``body``, or 0 (the world) for a free item body."""
    while body > 0 and body not in human:
        body = int(model.body_parentid[body])
    return body


def _resolve_by_name(model: mujoco.MjModel, item: str) -> tuple[str, list[int], dict[str, int]]:
    root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, PPE_PREFIX + str(item))
    if root < 0:
        worn = [
            model.body(b).name[len(PPE_PREFIX) :]
            for b in range(model.nbody)
            if model.body(b).name.startswith(PPE_PREFIX)
            and model.body_parentid[b] == 0
            and model.body_jntnum[b]
            and model.jnt_type[model.body_jntadr[b]] == 0
        ]
        raise unknown_name("worn PPE item", item, worn)
    bodies = [b for b in range(model.nbody) if model.body(b).name.startswith(PPE_PREFIX)]
    ties = {
        model.equality(e).name[len(PPE_PREFIX) :]: e
        for e in range(model.neq)
        if model.equality(e).name.startswith(PPE_PREFIX)
        and model.eq_type[e] == mujoco.mjtEq.mjEQ_CONNECT
    }
    return str(item), bodies, ties


def ppe_state(model: mujoco.MjModel, data: mujoco.MjData, item: SceneHandle | str) -> PpeState:
    """The worn item's state (see :class:`PpeStateReader` for repeated reads).

    Args:
        model: The scene's model.
        data: Its data, with current contacts (after ``mj_step`` or ``mj_forward``).
        item: The scene's handle or the worn item's name (``"goggles"``...).
    """
    require("model", model, mujoco.MjModel)
    require("data", data, mujoco.MjData)
    require("item", item, (SceneHandle, str), "SceneHandle or an item name")
    return PpeStateReader(model, item).read(model, data)
