"""How a simulated person doffs: a technique per item, habitual face touches, adjustments.

The rates come from one data file, ``models/human/behaviour.csv``, each row
with its source (``BEHAVIOUR_DATA.md``) or marked ``assumption`` with the
reason. :func:`~doffsim.demo.behaviour_rates.load_behaviour_rates` reads
and checks it;
:func:`draw_behaviour` draws one subject's :class:`Behaviour` from it:

* a technique per item, with the file's probabilities;
* face touches per item as a Poisson process of the file's hourly rate over
  :data:`TOUCH_HORIZON` seconds of the item's demonstration, each touch's
  face region and hand drawn with the file's fractions;
* for the goggles and the hood, at most one adjustment (the goggles pushed
  up on the face, the hood straightened, ``doffsim.demo.adjustment``), with
  the file's probability, due at a uniform time in the file's window;
* slips: each of the script's first grasps slips with the file's probability;
* which face touches the person holds back when told not to touch the face
  (the assisted trials), each with probability ``1 - kept_when_told``.

Every draw of an item comes from its own stream,
``SeedSequence(seed, spawn_key=(BEHAVIOUR_STREAM, crc32(item)))``, so it
depends on the subject's seed and the item only: not on the other items, the
file's row order or any other draw of the subject (the motion style, the
demonstration's noise). A ``clean`` behaviour (:meth:`Behaviour.clean`) is
the guideline technique (:data:`~doffsim.demo.techniques.CLEAN_TECHNIQUES`)
and no events: today's flawless subjects.
"""

from __future__ import annotations

import itertools
import math
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np

from doffsim.demo.adjustment import ADJUST_SITES
from doffsim.demo.behaviour_rates import FACE_REGIONS, BehaviourRates, load_behaviour_rates
from doffsim.demo.techniques import CLEAN_TECHNIQUES, TECHNIQUES, check_technique
from doffsim.errors import DoffsimError, InvalidValueError, unknown_name
from doffsim.human.names import SIDES
from doffsim.ppe import PPE_ITEMS
from doffsim.validation import FrozenMap, check_count

#: The behaviour modes of a study (``--behaviour``).
BEHAVIOURS = ("observed", "clean")
#: Face touches are drawn over this much of a demonstration [s]: longer than
#: any scripted demonstration (the coverall's, the longest, takes ~30 s).
TOUCH_HORIZON = 300.0
#: Slips are drawn for a script's first this many new grasps (the scripts
#: make one or two).
SLIP_GRASPS = 4
#: The behaviour's random stream (a spawn key apart from every other draw of a subject).
BEHAVIOUR_STREAM = zlib.crc32(b"doffsim.behaviour")


@dataclass(frozen=True)
class FaceTouch:
    """One habitual face touch: a hand to a face region and back.

    Attributes:
        time: When it is due, from the demonstration's start [s] (it happens at
            the first step boundary after it where a hand is free).
        region: One of :data:`FACE_REGIONS`.
        side: The hand the person would use (``"left"``/``"right"``); the
            other one if that one holds something.
        held_back: Whether the person holds this touch back when told not to
            touch the face (the assisted trials: ``doffsim.process.person_steps``).
    """

    time: float
    region: str
    side: str
    held_back: bool = False

    def __post_init__(self) -> None:
        if (isinstance(self.time, bool) or not isinstance(self.time, (int, float, np.floating))
                or not math.isfinite(self.time) or self.time < 0):
            raise InvalidValueError(f"FaceTouch.time must be a finite number >= 0 [s]; "
                                    f"got {self.time!r}")
        object.__setattr__(self, "time", float(self.time))
        if self.region not in FACE_REGIONS:
            raise unknown_name("face region", self.region, FACE_REGIONS)
        if self.side not in SIDES:
            raise unknown_name("hand", self.side, SIDES)
        if not isinstance(self.held_back, (bool, np.bool_)):
            raise InvalidValueError(f"FaceTouch.held_back must be true or false; "
                                    f"got {self.held_back!r}")
        object.__setattr__(self, "held_back", bool(self.held_back))


@dataclass(frozen=True)
class ItemBehaviour:
    """How a person takes off one item.

    Attributes:
        technique: The technique (``doffsim.demo.techniques.TECHNIQUES[item]``).
        face_touches: The touches due during its demonstration, in time order.
        adjustments: When adjustments of the item are due [s], in time order
            (``doffsim.demo.adjustment``; none for an item without one).
        slips: Which of the script's new grasps slip (0 the first), ascending.
    """

    technique: str
    face_touches: tuple[FaceTouch, ...] = ()
    adjustments: tuple[float, ...] = ()
    slips: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "face_touches", check_touches(self.face_touches))
        object.__setattr__(self, "adjustments", check_due_times(self.adjustments))
        object.__setattr__(self, "slips", check_slips(self.slips))


def check_touches(touches: object) -> tuple[FaceTouch, ...]:
    """``touches`` as a tuple of :class:`FaceTouch` in time order, or raises.

    Raises:
        InvalidValueError: For values that are not FaceTouch or not in time order.
    """
    touches = tuple(touches) if isinstance(touches, (tuple, list)) else touches
    if not isinstance(touches, tuple) or not all(isinstance(t, FaceTouch) for t in touches):
        raise InvalidValueError(f"face touches must be FaceTouch values; got {touches!r}")
    if any(b.time < a.time for a, b in itertools.pairwise(touches)):
        raise InvalidValueError("face touches must be in time order")
    return touches


def check_due_times(times: object) -> tuple[float, ...]:
    """Adjustments' due times as floats >= 0 [s] in order, or raises.

    Raises:
        InvalidValueError: For a time that is not a finite number >= 0, or times out of order.
    """
    times = tuple(times) if isinstance(times, (tuple, list)) else times
    if not isinstance(times, tuple) or any(
            isinstance(t, bool) or not isinstance(t, (int, float, np.floating))
            or not 0 <= t < math.inf for t in times) or list(times) != sorted(times):
        raise InvalidValueError(f"adjustments must be times >= 0 [s] in order; got {times!r}")
    return tuple(float(t) for t in times)


def check_slips(slips: object) -> tuple[int, ...]:
    """Slipping grasp indices as ints >= 0, ascending, each once, or raises.

    Raises:
        InvalidValueError: For an index that is not an integer >= 0, or indices out of order.
    """
    slips = tuple(slips) if isinstance(slips, (tuple, list)) else slips
    if not isinstance(slips, tuple) or any(
            isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 0
            for k in slips) or list(slips) != sorted(set(slips)):
        raise InvalidValueError(f"slips must be grasp indices >= 0, ascending, each once; "
                                f"got {slips!r}")
    return tuple(int(k) for k in slips)


def check_adjustable(item: str, times: tuple[float, ...]) -> None:
    """Refuses adjustments of an item that has none (``doffsim.demo.adjustment``).

    Raises:
        InvalidValueError: Naming the item and the items with one.
    """
    if times and item not in ADJUST_SITES:
        raise InvalidValueError(f"the {item} has no adjustment (items with one: "
                                f"{', '.join(ADJUST_SITES)})")


@dataclass(frozen=True)
class Behaviour:
    """A person's doffing behaviour: every item's technique and events.

    Attributes:
        items: Item -> :class:`ItemBehaviour`, every item of ``PPE_ITEMS``.

    Raises:
        InvalidValueError: For a missing item, an unknown technique, or
            adjustments of an item that has none.
    """

    items: Mapping[str, ItemBehaviour] = field(
        default_factory=lambda: FrozenMap(
            {i: ItemBehaviour(t) for i, t in CLEAN_TECHNIQUES.items()}))

    def __post_init__(self) -> None:
        if not isinstance(self.items, Mapping) or set(self.items) != set(PPE_ITEMS):
            got = sorted(self.items) if isinstance(self.items, Mapping) else self.items
            raise InvalidValueError(f"Behaviour.items must map every item "
                                    f"({', '.join(PPE_ITEMS)}) to an ItemBehaviour; got {got!r}")
        for item, b in self.items.items():
            if not isinstance(b, ItemBehaviour):
                raise InvalidValueError(f"Behaviour.items[{item!r}] must be an ItemBehaviour; "
                                        f"got {type(b).__name__}")
            check_technique(item, b.technique)
            check_adjustable(item, b.adjustments)
        object.__setattr__(self, "items", FrozenMap({i: self.items[i] for i in PPE_ITEMS}))

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Behaviour) and dict(self.items) == dict(other.items)

    def __hash__(self) -> int:
        return hash(tuple(self.items.items()))

    @classmethod
    def clean(cls) -> Behaviour:
        """The guideline technique of every item and no events."""
        return cls()

    def item(self, task: str) -> ItemBehaviour:
        """One item's behaviour.

        Raises:
            UnknownNameError: For an unknown item.
        """
        if task not in self.items:
            raise unknown_name("PPE item", task, PPE_ITEMS)
        return self.items[task]

    def told_not_to_touch(self) -> Behaviour:
        """The same behaviour without the touches held back when told not to touch the face."""
        return Behaviour(FrozenMap({
            item: replace(b, face_touches=tuple(t for t in b.face_touches if not t.held_back))
            for item, b in self.items.items()}))

    def with_techniques(self, techniques: Mapping[str, str]) -> Behaviour:
        """The same behaviour with some items' techniques forced (``--technique``).

        Raises:
            UnknownNameError: For an unknown item or technique.
        """
        items = dict(self.items)
        for task, name in techniques.items():
            items[task] = replace(self.item(task), technique=check_technique(task, name))
        return Behaviour(FrozenMap(items))


def item_stream(seed: int, item: str) -> np.random.Generator:
    """The random stream of one subject's behaviour for one item (see the module docstring)."""
    key = (BEHAVIOUR_STREAM, zlib.crc32(item.encode()))
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=key))


def draw_item_behaviour(seed: int, item: str, rates: BehaviourRates) -> ItemBehaviour:
    """One item's technique and events for the subject of ``seed``.

    The draws, in this order from :func:`item_stream`: one uniform double for
    the technique (inverse CDF over ``TECHNIQUES[item]`` order); then per
    touch an exponential gap (rate ``face_touch_rate``) until past
    :data:`TOUCH_HORIZON`, a uniform double for the region (inverse CDF over
    :data:`FACE_REGIONS`) and one for the hand (left below ``left_hand``);
    then, for an item with an adjustment, two uniform doubles: one adjustment
    if the first is below its probability, due at the second times
    ``adjust_window``; then :data:`SLIP_GRASPS` uniform doubles, grasp k
    slipping if the k-th is below ``slip_probability``; then one uniform
    double per touch, the touch held back when told (``FaceTouch.held_back``)
    unless it is below ``kept_when_told``. (Each kind's draws
    come after the earlier kinds', so adding a kind changes none of them.)
    """
    seed = check_count("seed", seed, 0, 2**63 - 1)
    if item not in TECHNIQUES:
        raise unknown_name("PPE item", item, PPE_ITEMS)
    if not isinstance(rates, BehaviourRates):
        raise InvalidValueError(f"rates must be BehaviourRates (load_behaviour_rates()); got "
                                f"{type(rates).__name__}")
    rng = item_stream(seed, item)
    names = TECHNIQUES[item]
    cdf = np.cumsum([rates.techniques[item][t] for t in names])
    technique = names[min(int(np.searchsorted(cdf, rng.random(), side="right")), len(names) - 1)]
    touches = []
    if rates.face_touch_rate > 0:
        region_cdf = np.cumsum([rates.regions[r] for r in FACE_REGIONS])
        t = 0.0
        while True:
            t += float(rng.exponential(1.0 / rates.face_touch_rate))
            if t > TOUCH_HORIZON:
                break
            k = min(int(np.searchsorted(region_cdf, rng.random(), side="right")),
                    len(FACE_REGIONS) - 1)
            side = "left" if rng.random() < rates.left_hand else "right"
            touches.append(FaceTouch(t, FACE_REGIONS[k], side))
    adjustments: tuple[float, ...] = ()
    if item in ADJUST_SITES:
        happens, when = rng.random(), rng.random()
        if happens < rates.adjust_probability[item]:
            adjustments = (when * rates.adjust_window,)
    slips = tuple(k for k, u in enumerate(rng.random(SLIP_GRASPS))
                  if u < rates.slip_probability[item])
    kept = rng.random(len(touches)) < rates.kept_when_told
    touches = [replace(t, held_back=not k) for t, k in zip(touches, kept, strict=True)]
    return ItemBehaviour(technique, tuple(touches), adjustments, slips)


def draw_behaviour(seed: int, rates: BehaviourRates | None = None) -> Behaviour:
    """A subject's behaviour from the rates (default the shipped file) and its seed.

    Raises:
        InvalidValueError: For a seed that is not an integer >= 0, or rates
            that are not :class:`BehaviourRates`.
    """
    seed = check_count("seed", seed, 0, 2**63 - 1)
    rates = load_behaviour_rates() if rates is None else rates
    return Behaviour(FrozenMap({i: draw_item_behaviour(seed, i, rates) for i in PPE_ITEMS}))


def behaviour_for_study(behaviour: Behaviour, mode: str,
                        techniques: Mapping[str, str] = FrozenMap()) -> Behaviour:
    """A subject's behaviour under a study's ``--behaviour`` mode and ``--technique`` switch.

    ``observed`` keeps the drawn behaviour, ``clean`` replaces it by
    :meth:`Behaviour.clean`; the forced techniques then replace the items'
    techniques (the touches stay).

    Raises:
        UnknownNameError: For an unknown mode, item or technique.
    """
    if mode not in BEHAVIOURS:
        raise unknown_name("behaviour", mode, BEHAVIOURS)
    base = behaviour if mode == "observed" else Behaviour.clean()
    return base.with_techniques(techniques) if techniques else base


def behaviour_to_json(behaviour: Behaviour) -> dict:
    """The behaviour as a JSON object (files' subject headers)."""
    return {item: {"technique": b.technique,
                   "face_touches": [[t.time, t.region, t.side, t.held_back]
                                    for t in b.face_touches],
                   "adjustments": list(b.adjustments), "slips": list(b.slips)}
            for item, b in behaviour.items.items()}


def behaviour_from_json(obj: object, where: str) -> Behaviour:
    """The behaviour of :func:`behaviour_to_json`'s object.

    Raises:
        InvalidValueError: Naming ``where`` and what is wrong.
    """
    if not isinstance(obj, dict) or set(obj) != set(PPE_ITEMS):
        raise InvalidValueError(f"{where}: the behaviour must be an object with every item "
                                f"({', '.join(PPE_ITEMS)})")
    items = {}
    try:
        for item in PPE_ITEMS:
            entry = obj[item]
            if not isinstance(entry, dict) or not {"technique", "face_touches"} <= set(
                    entry) <= {"technique", "face_touches", "adjustments", "slips"}:
                raise InvalidValueError(f"behaviour.{item} must be an object with 'technique', "
                                        "'face_touches', 'adjustments' and 'slips'")
            adjustments, slips = entry.get("adjustments", []), entry.get("slips", [])
            if not isinstance(adjustments, list) or not isinstance(slips, list):
                raise InvalidValueError(f"behaviour.{item}.adjustments and .slips must be lists")
            touches = entry["face_touches"]
            # [time, region, side] in files before the instruction's draw.
            if not isinstance(touches, list) or not all(
                    isinstance(t, list) and len(t) in (3, 4) for t in touches):
                raise InvalidValueError(f"behaviour.{item}.face_touches must be a list of "
                                        "[time, region, side, held_back]")
            items[item] = ItemBehaviour(entry["technique"],
                                        tuple(FaceTouch(*t) for t in touches), tuple(adjustments),
                                        tuple(slips))
        return Behaviour(FrozenMap(items))
    except DoffsimError as exc:
        raise InvalidValueError(f"{where}: {exc}") from exc
