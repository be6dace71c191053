"""How a simulated person doffs: a technique per item, habitual face touches, adjustments.

The rates come from one data file, ``models/human/behaviour.csv``, each row
with its source (``BEHAVIOUR_DATA.md``) or marked ``assumption`` with the
reason. :func:`load_behaviour_rates` reads and checks it;
:func:`draw_behaviour` draws one subject's :class:`Behaviour` from it:

* a technique per item, with the file's probabilities;
* face touches per item as a Poisson process of the file's hourly rate over
  :data:`TOUCH_HORIZON` seconds of the item's demonstration, each touch's
  face region and hand drawn with the file's fractions;
* for the goggles, at most one adjustment (the item
  pushed up on the face, ``doffsim.demo.adjustment``), with the file's
  probability, due at a uniform time in the file's window;
* slips: each of the script's first grasps slips with the file's probability.

Every draw of an item comes from its own stream,
``SeedSequence(seed, spawn_key=(BEHAVIOUR_STREAM, crc32(item)))``, so it
depends on the subject's seed and the item only: not on the other items, the
file's row order or any other draw of the subject (the motion style, the
demonstration's noise). A ``clean`` behaviour (:meth:`Behaviour.clean`) is
the guideline technique (:data:`~doffsim.demo.techniques.CLEAN_TECHNIQUES`)
and no events: today's flawless subjects.
"""

from __future__ import annotations

import csv
import itertools
import math
import os
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from doffsim.demo.adjustment import ADJUST_SITES
from doffsim.demo.techniques import CLEAN_TECHNIQUES, TECHNIQUES, check_technique
from doffsim.errors import DoffsimError, InvalidValueError, unknown_name
from doffsim.human.names import SIDES
from doffsim.paths import check_path_text, models_dir
from doffsim.ppe import PPE_ITEMS
from doffsim.validation import FrozenMap, check_count

#: The behaviour modes of a study (``--behaviour``).
BEHAVIOURS = ("observed", "clean")
#: Where a face touch goes (the face point the hand is sent to: ``doffsim.demo.face_touch``).
FACE_REGIONS = ("mouth", "nose", "eyes", "cheek")
#: Face touches are drawn over this much of a demonstration [s]: longer than
#: any scripted demonstration (the coverall's, the longest, takes ~30 s).
TOUCH_HORIZON = 300.0
#: The behaviour's random stream (a spawn key apart from every other draw of a subject).
BEHAVIOUR_STREAM = zlib.crc32(b"doffsim.behaviour")
#: The file's columns.
COLUMNS = ("kind", "item", "name", "value", "unit", "status", "source")
#: Row kinds, their units, and the ``status`` words a row may carry.
KINDS = ("technique", "face_touch", "adjustment", "slip")
STATUSES = ("measured", "derived", "assumption")
_FACE_TOUCH_ROWS = {"rate": "per_hour", **dict.fromkeys(FACE_REGIONS, "fraction"),
                    "left_hand": "fraction", "reach": "s", "dwell": "s", "back": "s"}
_ADJUSTMENT_ROWS = {"window": "s", "reach": "s", "dwell": "s", "back": "s"}
_SLIP_ROWS = {"probability": "probability", "pause": "s"}
#: Slips are drawn for a script's first this many new grasps (the scripts
#: make one or two).
SLIP_GRASPS = 4
#: Fractions must sum to 1 within this.
SUM_TOLERANCE = 1e-6


def default_rates_path() -> Path:
    """``models/human/behaviour.csv``."""
    return models_dir() / "human" / "behaviour.csv"


@dataclass(frozen=True)
class FaceTouch:
    """One habitual face touch: a hand to a face region and back.

    Attributes:
        time: When it is due, from the demonstration's start [s] (it happens at
            the first step boundary after it where a hand is free).
        region: One of :data:`FACE_REGIONS`.
        side: The hand the person would use (``"left"``/``"right"``); the
            other one if that one holds something.
    """

    time: float
    region: str
    side: str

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


@dataclass(frozen=True)
class Behaviour:
    """A person's doffing behaviour: every item's technique and face touches.

    Attributes:
        items: Item -> :class:`ItemBehaviour`, every item of ``PPE_ITEMS``.

    Raises:
        InvalidValueError: For a missing item, an unknown technique, touches
            that are not :class:`FaceTouch` or not in time order.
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
            touches = tuple(b.face_touches)
            if not all(isinstance(t, FaceTouch) for t in touches):
                raise InvalidValueError(f"Behaviour.items[{item!r}].face_touches must be "
                                        "FaceTouch values")
            if any(b.time < a.time for a, b in itertools.pairwise(touches)):
                raise InvalidValueError(f"Behaviour.items[{item!r}].face_touches must be in "
                                        "time order")
            times = tuple(b.adjustments)
            if any(isinstance(t, bool) or not isinstance(t, (int, float, np.floating))
                   or not 0 <= t < math.inf for t in times) or list(times) != sorted(times):
                raise InvalidValueError(f"Behaviour.items[{item!r}].adjustments must be times "
                                        f">= 0 [s] in order; got {times!r}")
            slips = tuple(b.slips)
            if any(isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 0
                   for k in slips) or list(slips) != sorted(set(slips)):
                raise InvalidValueError(f"Behaviour.items[{item!r}].slips must be grasp indices "
                                        f">= 0, ascending, each once; got {slips!r}")
            if times and item not in ADJUST_SITES:
                raise InvalidValueError(f"the {item} has no adjustment (items with one: "
                                        f"{', '.join(ADJUST_SITES)})")
        object.__setattr__(self, "items", FrozenMap(
            {i: replace(self.items[i], face_touches=tuple(self.items[i].face_touches),
                        adjustments=tuple(float(t) for t in self.items[i].adjustments),
                        slips=tuple(int(k) for k in self.items[i].slips))
             for i in PPE_ITEMS}))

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

    def with_techniques(self, techniques: Mapping[str, str]) -> Behaviour:
        """The same behaviour with some items' techniques forced (``--technique``).

        Raises:
            UnknownNameError: For an unknown item or technique.
        """
        items = dict(self.items)
        for task, name in techniques.items():
            items[task] = replace(self.item(task), technique=check_technique(task, name))
        return Behaviour(FrozenMap(items))

    def without_events(self) -> Behaviour:
        """The same techniques, no face touches or adjustments."""
        return Behaviour(FrozenMap({i: replace(b, face_touches=(), adjustments=(), slips=())
                                    for i, b in self.items.items()}))


@dataclass(frozen=True)
class BehaviourRates:
    """The contents of ``behaviour.csv``.

    Attributes:
        techniques: Item -> technique -> probability (each item's sum 1).
        face_touch_rate: Face touches per second [1/s] (the file's per hour / 3600).
        regions: Face region -> fraction of touches (sum 1), :data:`FACE_REGIONS` order.
        left_hand: Fraction of touches the left hand would make.
        reach: A touch's reach to the face at nominal speed [s].
        dwell: The hand's rest at the face [s].
        back: The hand's way back [s].
        adjust_probability: Item -> probability of one adjustment in its removal
            (items of ``doffsim.demo.adjustment.ADJUST_SITES``).
        adjust_window: An adjustment is due uniformly in the first this many
            seconds of the demonstration [s].
        adjust_reach: An adjustment's way to the item at nominal speed [s].
        adjust_dwell: The hand's rest on the item after the push [s].
        adjust_back: Its way back [s].
        slip_probability: Item -> probability that a new grasp's grip slips
            (the ``*`` row, or the item's own row where it has one).
        slip_pause: How long the hand waits before it reaches again [s].
        sources: (kind, item, name) -> (status, source) of every row.
    """

    techniques: Mapping[str, Mapping[str, float]]
    face_touch_rate: float
    regions: Mapping[str, float]
    left_hand: float
    reach: float
    dwell: float
    back: float
    adjust_probability: Mapping[str, float]
    adjust_window: float
    adjust_reach: float
    adjust_dwell: float
    adjust_back: float
    slip_probability: Mapping[str, float]
    slip_pause: float
    sources: Mapping[tuple[str, str, str], tuple[str, str]]


def load_behaviour_rates(path: str | os.PathLike[str] = ...) -> BehaviourRates:
    """Reads and checks a behaviour rates file (default :func:`default_rates_path`).

    Checked: the columns of :data:`COLUMNS`; each row's kind, status (one of
    :data:`STATUSES`) and a non-empty source; technique rows name a scripted
    technique of a known item, every scripted technique has a row, and each
    item's probabilities (in [0, 1]) sum to 1; face-touch rows are exactly
    ``rate`` [per_hour], the regions, ``left_hand`` [fraction] and the
    durations ``reach``, ``dwell``, ``back`` [s], with finite values in range
    and the regions summing to 1; no row twice.

    Raises:
        InvalidValueError: Naming the file, the row and the problem.
        UnknownNameError: For an unknown item or technique.
    """
    path = default_rates_path() if path is ... else Path(check_path_text(path, "rates file"))
    where = f"behaviour rates {path}"
    try:
        with open(path, newline="", encoding="utf-8") as handle:
            reader = csv.DictReader(handle)
            if tuple(reader.fieldnames or ()) != COLUMNS:
                raise InvalidValueError(f"{where}: the columns must be {', '.join(COLUMNS)}; got "
                                        f"{', '.join(reader.fieldnames or ()) or '(none)'}")
            rows = list(reader)
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise InvalidValueError(f"{where} cannot be read: {exc}") from exc
    techniques: dict[str, dict[str, float]] = {}
    touch: dict[str, float] = {}
    adjust: dict[str, float] = {}
    adjust_probability: dict[str, float] = {}
    slip: dict[str, float] = {}
    sources: dict[tuple[str, str, str], tuple[str, str]] = {}
    for line, row in enumerate(rows, start=2):
        at = f"{where}, line {line}"
        if None in row or any(v is None for v in row.values()):
            raise InvalidValueError(f"{at}: the row must have {len(COLUMNS)} fields")
        kind, item, name, unit = row["kind"], row["item"], row["name"], row["unit"]
        if kind not in KINDS:
            raise InvalidValueError(f"{at}: kind {kind!r} is not one of {', '.join(KINDS)}")
        if row["status"] not in STATUSES:
            raise InvalidValueError(f"{at}: status {row['status']!r} is not one of "
                                    f"{', '.join(STATUSES)}")
        if not row["source"].strip():
            raise InvalidValueError(f"{at}: every row needs its source (or the "
                                    "assumption's reason)")
        key = (kind, item, name)
        if key in sources:
            raise InvalidValueError(f"{at}: {kind} {item}/{name} appears twice")
        sources[key] = (row["status"], row["source"])
        try:
            value = float(row["value"])
        except ValueError:
            value = math.nan
        if not math.isfinite(value):
            raise InvalidValueError(f"{at}: value {row['value']!r} is not a finite number")
        if kind == "technique":
            check_technique(item, name)
            if unit != "probability" or not 0.0 <= value <= 1.0:
                raise InvalidValueError(f"{at}: a technique's value is a probability in [0, 1] "
                                        f"(unit 'probability'); got {value} {unit!r}")
            techniques.setdefault(item, {})[name] = value
        elif kind == "slip":
            if not ((item == "*" and name in _SLIP_ROWS)
                    or (item in PPE_ITEMS and name == "probability")):
                raise unknown_name(f"{at}: slip row", f"{item}/{name}",
                                   [f"*/{n}" for n in _SLIP_ROWS]
                                   + [f"{i}/probability" for i in PPE_ITEMS])
            if unit != _SLIP_ROWS[name] or value < 0 or (unit == "probability" and value > 1):
                raise InvalidValueError(f"{at}: slip {name} is out of range or not in "
                                        f"{_SLIP_ROWS[name]!r}; got {value} {unit!r}")
            slip[name if item == "*" else f"{item}/{name}"] = value
        elif kind == "adjustment":
            if name == "probability" and item in ADJUST_SITES:
                if unit != "probability" or not 0.0 <= value <= 1.0:
                    raise InvalidValueError(f"{at}: an adjustment's probability is in [0, 1] "
                                            f"(unit 'probability'); got {value} {unit!r}")
                adjust_probability[item] = value
            elif item == "*" and name in _ADJUSTMENT_ROWS:
                if unit != _ADJUSTMENT_ROWS[name] or value < 0:
                    raise InvalidValueError(f"{at}: adjustment {name} is a duration >= 0 "
                                            f"[{_ADJUSTMENT_ROWS[name]}]; got {value} {unit!r}")
                adjust[name] = value
            else:
                raise unknown_name(f"{at}: adjustment row", f"{item}/{name}",
                                   [f"{i}/probability" for i in ADJUST_SITES]
                                   + [f"*/{n}" for n in _ADJUSTMENT_ROWS])
        else:
            if item != "*" or name not in _FACE_TOUCH_ROWS:
                raise unknown_name(f"{at}: face_touch row", f"{item}/{name}",
                                   [f"*/{n}" for n in _FACE_TOUCH_ROWS])
            if unit != _FACE_TOUCH_ROWS[name]:
                raise InvalidValueError(f"{at}: face_touch {name} is in "
                                        f"{_FACE_TOUCH_ROWS[name]!r}; got {unit!r}")
            if value < 0 or (unit == "fraction" and value > 1):
                raise InvalidValueError(f"{at}: face_touch {name} = {value} is out of range "
                                        f"({'[0, 1]' if unit == 'fraction' else '>= 0'})")
            touch[name] = value
    for item in PPE_ITEMS:
        given = techniques.get(item, {})
        missing = [t for t in TECHNIQUES[item] if t not in given]
        if missing:
            raise InvalidValueError(f"{where}: no probability for {item} technique(s) "
                                    f"{', '.join(missing)}")
        if abs(sum(given.values()) - 1.0) > SUM_TOLERANCE:
            raise InvalidValueError(f"{where}: the {item} technique probabilities sum to "
                                    f"{sum(given.values())}, not 1")
    missing = [n for n in _FACE_TOUCH_ROWS if n not in touch]
    if missing:
        raise InvalidValueError(f"{where}: no face_touch row(s) {', '.join(missing)}")
    missing = ([f"{i}/probability" for i in ADJUST_SITES if i not in adjust_probability]
               + [f"*/{n}" for n in _ADJUSTMENT_ROWS if n not in adjust])
    if missing:
        raise InvalidValueError(f"{where}: no adjustment row(s) {', '.join(missing)}")
    missing = [f"*/{n}" for n in _SLIP_ROWS if n not in slip]
    if missing:
        raise InvalidValueError(f"{where}: no slip row(s) {', '.join(missing)}")
    regions = {r: touch[r] for r in FACE_REGIONS}
    if abs(sum(regions.values()) - 1.0) > SUM_TOLERANCE:
        raise InvalidValueError(f"{where}: the face regions' fractions sum to "
                                f"{sum(regions.values())}, not 1")
    return BehaviourRates(
        techniques=FrozenMap({i: FrozenMap({t: techniques[i][t] for t in TECHNIQUES[i]})
                              for i in PPE_ITEMS}),
        face_touch_rate=touch["rate"] / 3600.0,
        regions=FrozenMap(regions),
        left_hand=touch["left_hand"],
        reach=touch["reach"],
        dwell=touch["dwell"],
        back=touch["back"],
        adjust_probability=FrozenMap(adjust_probability),
        adjust_window=adjust["window"],
        adjust_reach=adjust["reach"],
        adjust_dwell=adjust["dwell"],
        adjust_back=adjust["back"],
        slip_probability=FrozenMap({i: slip.get(f"{i}/probability", slip["probability"])
                                    for i in PPE_ITEMS}),
        slip_pause=slip["pause"],
        sources=FrozenMap(sources),
    )


def item_stream(seed: int, item: str) -> np.random.Generator:
    """The random stream of one subject's behaviour for one item (see the module docstring)."""
    key = (BEHAVIOUR_STREAM, zlib.crc32(item.encode()))
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=key))


def draw_item_behaviour(seed: int, item: str, rates: BehaviourRates) -> ItemBehaviour:
    """One item's technique and face touches for the subject of ``seed``.

    The draws, in this order from :func:`item_stream`: one uniform double for
    the technique (inverse CDF over ``TECHNIQUES[item]`` order); then per
    touch an exponential gap (rate ``face_touch_rate``) until past
    :data:`TOUCH_HORIZON`, a uniform double for the region (inverse CDF over
    :data:`FACE_REGIONS`) and one for the hand (left below ``left_hand``);
    then, for an item with an adjustment, two uniform doubles: one adjustment
    if the first is below its probability, due at the second times
    ``adjust_window``; then :data:`SLIP_GRASPS` uniform doubles, grasp k
    slipping if the k-th is below ``slip_probability``. (Each kind's draws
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
    slips: tuple[int, ...] = ()
    if item in ADJUST_SITES:
        happens, when = rng.random(), rng.random()
        if happens < rates.adjust_probability[item]:
            adjustments = (when * rates.adjust_window,)
    slips = tuple(k for k, u in enumerate(rng.random(SLIP_GRASPS))
                  if u < rates.slip_probability[item])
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
                   "face_touches": [[t.time, t.region, t.side] for t in b.face_touches],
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
                                        "'face_touches' and 'adjustments'")
            adjustments, slips = entry.get("adjustments", []), entry.get("slips", [])
            if not isinstance(adjustments, list) or not isinstance(slips, list):
                raise InvalidValueError(f"behaviour.{item}.adjustments and .slips must be lists")
            touches = entry["face_touches"]
            if not isinstance(touches, list) or not all(
                    isinstance(t, list) and len(t) == 3 for t in touches):
                raise InvalidValueError(f"behaviour.{item}.face_touches must be a list of "
                                        "[time, region, side]")
            items[item] = ItemBehaviour(entry["technique"],
                                        tuple(FaceTouch(*t) for t in touches), tuple(adjustments),
                                        tuple(slips))
        return Behaviour(FrozenMap(items))
    except DoffsimError as exc:
        raise InvalidValueError(f"{where}: {exc}") from exc
