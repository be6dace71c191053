"""What every PPE item provides to the scene: a model, a worn pose, grasp sites, ties."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import mujoco
import numpy as np

from doffsim import contacts
from doffsim.validation import FrozenMap

#: Contact settings that kept worn items within 2 mm of the skin in MuJoCo 4
#: (STACK_NOTES.md): stiff solref, hard solimp, no margin.
PPE_SOLREF = (0.005, 1.0)
PPE_SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)


class Tie(NamedTuple):
    """A releasable join: a ``connect`` equality that breaks under load.

    The scene adds it as the equality ``ppe/<name>`` between an item body and
    a human body (or another item body), at the point ``anchor`` of the item
    body, as the two are placed when worn.

    Attributes:
        name: Tie name (e.g. ``"neck_loop"``).
        item_body: Item body holding the tie (unprefixed).
        other_body: ``"human/<body>"`` or ``"ppe/<body>"``: what it ties to.
        anchor: The tie point in the item body's frame [m].
        threshold: Constraint force above which it releases [N].
        hold_steps: Consecutive steps above the threshold before it releases.
    """

    name: str
    item_body: str
    other_body: str
    anchor: tuple[float, float, float]
    threshold: float
    hold_steps: int = 5


class Mount(NamedTuple):
    """An item body carried by a human body instead of floating free.

    Sleeves and legs ride on the limbs (a slide joint along the limb inside
    the limb's subtree, STACK_NOTES.md); the scene attaches such a body under
    ``human/<human_body>`` at ``T_human_part``.

    Attributes:
        body: The item body (a root body of the item's spec, unprefixed).
        human_body: The human body that carries it (unprefixed).
        T_human_part: The body's pose in the human body's frame (4, 4).
    """

    body: str
    human_body: str
    T_human_part: np.ndarray


@dataclass(frozen=True)
class PpeDesign:
    """A PPE item built for one subject, not yet attached to a scene.

    Attributes:
        name: Item name (``"goggles"``, ...).
        spec: MjSpec whose world body holds the item's root body ``name`` with
            a free joint; names inside are unprefixed (the scene adds ``ppe/``).
        anchor: Human body the worn pose is expressed in (``"head"``, ``"torso"``).
        T_anchor_item: Worn pose of the root body in the anchor's frame (4, 4).
        joint_qpos: Worn values of the item's own joints, by joint name.
        grasp_sites: Site name -> who grasps there, e.g. {"strap_back": "hand"}.
        ties: Releasable constraints.
        strap_joint: The elastic strap's slide joint, if the item has one.
        mounts: Item bodies carried by human bodies (the root floats free).
        excludes: Item body (unprefixed) and human body (``"human/<body>"``)
            pairs that never collide: a thin sheet that gives way around a
            limb where a rigid part cannot.
        notes: Free-text remarks (sources, simplifications) for the record.
    """

    name: str
    spec: mujoco.MjSpec
    anchor: str
    T_anchor_item: np.ndarray
    joint_qpos: FrozenMap
    grasp_sites: FrozenMap
    ties: tuple[Tie, ...] = ()
    strap_joint: str | None = None
    mounts: tuple[Mount, ...] = ()
    excludes: tuple[tuple[str, str], ...] = ()
    notes: tuple[str, ...] = field(default=())


class PpeClasses(NamedTuple):
    """An item's default classes (visual group 2, collision group 3, PPE bit)."""

    visual: mujoco.MjsDefault
    collision: mujoco.MjsDefault


def new_item_spec(name: str) -> tuple[mujoco.MjSpec, PpeClasses]:
    """An empty spec with the PPE default classes."""
    spec = mujoco.MjSpec()
    spec.modelname = name
    spec.compiler.degree = False
    top = spec.add_default(name, spec.default)
    visual = spec.add_default(f"{name}_visual", top)
    visual.geom.group = 2
    visual.geom.contype = 0
    visual.geom.conaffinity = 0
    visual.geom.density = 0.0
    collision = spec.add_default(f"{name}_collision", top)
    collision.geom.group = 3
    collision.geom.contype = contacts.PPE
    collision.geom.conaffinity = contacts.affinity(contacts.PPE)
    collision.geom.density = 0.0
    collision.geom.rgba = [0.9, 0.6, 0.2, 0.4]
    collision.geom.solref = list(PPE_SOLREF)
    collision.geom.solimp = list(PPE_SOLIMP)
    collision.geom.margin = 0.0
    return spec, PpeClasses(visual, collision)


def pose(position: np.ndarray, rotation: np.ndarray | None = None) -> np.ndarray:
    """A homogeneous transform (4, 4) from a position [m] and a rotation matrix."""
    T = np.eye(4)
    T[:3, 3] = position
    if rotation is not None:
        T[:3, :3] = rotation
    return T


def box_inertia(mass: float, size: np.ndarray) -> list[float]:
    """Principal moments [kg·m²] of a solid box of full extents ``size`` [m]."""
    x, y, z = np.asarray(size, float)
    return [mass * (y * y + z * z) / 12, mass * (x * x + z * z) / 12, mass * (x * x + y * y) / 12]
