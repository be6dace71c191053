"""The behaviour model's rates: ``models/human/behaviour.csv``, read and checked.

One row per figure (``kind,item,name,value,unit,status,source``): each
item's technique probabilities, the face touches' rate, regions, hand and
durations, the goggles' adjustment and the slips. Every row is ``measured``,
``derived`` or ``assumption`` and names its source or reason
(``BEHAVIOUR_DATA.md``). :func:`load_behaviour_rates` refuses a file that
is not complete and consistent, naming the line; ``doffsim.demo.behaviour``
draws subjects' behaviour from the result.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from doffsim.demo.adjustment import ADJUST_SITES
from doffsim.demo.techniques import TECHNIQUES, check_technique
from doffsim.errors import InvalidValueError, unknown_name
from doffsim.paths import check_path_text, models_dir
from doffsim.ppe import PPE_ITEMS
from doffsim.validation import FrozenMap

#: Where a face touch goes (the face point the hand is sent to: ``doffsim.demo.face_touch``).
FACE_REGIONS = ("mouth", "nose", "eyes", "cheek")
#: The file's columns.
COLUMNS = ("kind", "item", "name", "value", "unit", "status", "source")
#: Row kinds, their units, and the ``status`` words a row may carry.
KINDS = ("technique", "face_touch", "adjustment", "slip")
STATUSES = ("measured", "derived", "assumption")
_FACE_TOUCH_ROWS = {"rate": "per_hour", **dict.fromkeys(FACE_REGIONS, "fraction"),
                    "left_hand": "fraction", "reach": "s", "dwell": "s", "back": "s",
                    "kept_when_told": "fraction"}
_ADJUSTMENT_ROWS = {"window": "s", "reach": "s", "dwell": "s", "back": "s"}
_SLIP_ROWS = {"probability": "probability", "pause": "s"}
#: Fractions must sum to 1 within this.
SUM_TOLERANCE = 1e-6



def default_rates_path() -> Path:
    """``models/human/behaviour.csv``."""
    return models_dir() / "human" / "behaviour.csv"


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
        kept_when_told: Fraction of the touches a person still makes when told
            not to touch the face (the assisted trials' instruction); each
            touch is held back with probability ``1 - kept_when_told``
            (``doffsim.demo.behaviour``).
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
    kept_when_told: float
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
    ``rate`` [per_hour], the regions, ``left_hand`` and ``kept_when_told``
    [fraction] and the durations ``reach``, ``dwell``, ``back`` [s], with finite values in range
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
        kept_when_told=touch["kept_when_told"],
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
