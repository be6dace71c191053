"""REBA, the Rapid Entire Body Assessment, as published.

Scores one observed posture with the method of S. Hignett and L. McAtamney,
"Rapid Entire Body Assessment (REBA)", Applied Ergonomics 31 (2000) 201–205
(its scoring tables for each body segment, load, coupling and activity,
Tables A–C, and its action levels). Where the widely copied worksheets
differ from the paper, this module follows the paper:

* trunk and neck get a single +1 when twisted *or* side-flexed (several
  worksheets give +1 for each);
* the upper arm gets +1 when abducted *or rotated* (worksheets: "abducted").

Angles are in degrees, flexion positive and extension negative; elbow and knee
angles are 0 when straight and grow with flexion. "Upright" and "neutral" mean
exactly 0 deg: the scorer does not decide that a measured 2 deg is neutral.

Band edges. The paper mostly writes bands as "a–b" next to "< a" or "> b",
which settles the edge; where two bands could both claim an edge, it is put
in the *lower-scoring* band, i.e. bands are closed on the side towards
neutral:

=============  ==============================================================
Segment        Score (angle ``a``)
=============  ==============================================================
Trunk          1: a == 0; 2: 0 < |a| <= 20; 3: 20 < a <= 60 or a < -20;
               4: a > 60; +1 twisted or side-flexed.
Neck           1: 0 <= a <= 20; 2: a > 20 or a < 0; +1 twisted or side-flexed.
Legs           1: bilateral weight bearing, walking or sitting; 2: unilateral,
               feather weight bearing or unstable; not sitting: +1 if
               30 <= knee <= 60, +2 if knee > 60.
Upper arm      1: -20 <= a <= 20; 2: a < -20 or 20 < a <= 45; 3: 45 < a <= 90;
               4: a > 90; +1 abducted or rotated; +1 shoulder raised;
               -1 supported, leaning or gravity assisted; at least 1.
Lower arm      1: 60 <= a <= 100; 2: a < 60 or a > 100.
Wrist          1: |a| <= 15; 2: |a| > 15; +1 deviated or twisted.
Load/force     0: load < 5 kg; 1: 5 <= load <= 10 kg; 2: load > 10 kg;
               +1 shock or rapid build-up of force.
=============  ==============================================================

The paper does not say what a supported upper arm in the neutral band scores
(1 − 1 = 0); Table B has no row 0, so the upper arm score is floored at 1.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass

from doffsim.ergonomics.fields import (
    check_angle,
    check_flag,
    check_int,
    check_load,
)
from doffsim.errors import InvalidValueError
from doffsim.validation import require

"""Largest magnitude [deg] accepted for any posture angle."""

# Hignett & McAtamney (2000), Table A: rows trunk score 1..5; within a row,
# neck score 1..3, and within each neck group legs score 1..4, as printed.
# Cross-checked cell by cell against the Ergo-Plus REBA worksheet and the
# worksheet "based on Technical note ... Applied Ergonomics 31 (2000)"
# (printed transposed: legs rows, trunk columns); all three agree.
TABLE_A: tuple[tuple[tuple[int, ...], ...], ...] = (
    ((1, 2, 3, 4), (1, 2, 3, 4), (3, 3, 5, 6)),
    ((2, 3, 4, 5), (3, 4, 5, 6), (4, 5, 6, 7)),
    ((2, 4, 5, 6), (4, 5, 6, 7), (5, 6, 7, 8)),
    ((3, 5, 6, 7), (5, 6, 7, 8), (6, 7, 8, 9)),
    ((4, 6, 7, 8), (6, 7, 8, 9), (7, 8, 9, 9)),
)

# Hignett & McAtamney (2000), Table B: rows upper arm score 1..6; within a
# row, lower arm score 1..2, and within each lower arm group wrist score 1..3.
# Cross-checked cell by cell against the same two worksheets; all agree.
TABLE_B: tuple[tuple[tuple[int, ...], ...], ...] = (
    ((1, 2, 2), (1, 2, 3)),
    ((1, 2, 3), (2, 3, 4)),
    ((3, 4, 5), (4, 5, 5)),
    ((4, 5, 5), (5, 6, 7)),
    ((6, 7, 8), (7, 8, 8)),
    ((7, 8, 8), (8, 9, 9)),
)

# Hignett & McAtamney (2000), Table C: rows score A 1..12, columns score B
# 1..12. Cross-checked against the same two worksheets: every row their text
# shows (1..11 and 1..8) agrees.
TABLE_C: tuple[tuple[int, ...], ...] = (
    (1, 1, 1, 2, 3, 3, 4, 5, 6, 7, 7, 7),
    (1, 2, 2, 3, 4, 4, 5, 6, 6, 7, 7, 8),
    (2, 3, 3, 3, 4, 5, 6, 7, 7, 8, 8, 8),
    (3, 4, 4, 4, 5, 6, 7, 8, 8, 9, 9, 9),
    (4, 4, 4, 5, 6, 7, 8, 8, 9, 9, 9, 9),
    (6, 6, 6, 7, 8, 8, 9, 9, 10, 10, 10, 10),
    (7, 7, 7, 8, 9, 9, 9, 10, 10, 11, 11, 11),
    (8, 8, 8, 9, 10, 10, 10, 10, 10, 11, 11, 11),
    (9, 9, 9, 10, 10, 10, 11, 11, 11, 12, 12, 12),
    (10, 10, 10, 11, 11, 11, 11, 12, 12, 12, 12, 12),
    (11, 11, 11, 11, 12, 12, 12, 12, 12, 12, 12, 12),
    (12, 12, 12, 12, 12, 12, 12, 12, 12, 12, 12, 12),
)

COUPLING_CHOICES = ("good", "fair", "poor", "unacceptable")
"""The paper's names of the coupling scores 0..3, indexed by score."""

_ANGLES = (
    "trunk_flexion",
    "neck_flexion",
    "knee_flexion",
    "upper_arm_flexion",
    "elbow_flexion",
    "wrist_flexion",
)
_FLAGS = (
    "trunk_twisted_or_side_bent",
    "neck_twisted_or_side_bent",
    "legs_unilateral",
    "sitting",
    "shoulder_raised",
    "upper_arm_abducted_or_rotated",
    "arm_supported",
    "wrist_deviated_or_twisted",
    "shock",
)


@dataclass(frozen=True)
class RebaPosture:
    """One observed posture and task, as REBA describes it.

    The fields are validated on construction; ints and NumPy scalars are
    accepted and stored as float, bool or int.

    Attributes:
        trunk_flexion: Trunk flexion [deg], + flexion, − extension; 0 upright.
        trunk_twisted_or_side_bent: Trunk twisted or side-flexed (one +1).
        neck_flexion: Neck flexion [deg], + flexion, − extension.
        neck_twisted_or_side_bent: Neck twisted or side-flexed (one +1).
        knee_flexion: Knee flexion [deg] of the more flexed knee; 0 straight.
        legs_unilateral: Unilateral or feather weight bearing, or an unstable
            posture (legs base score 2 instead of 1).
        sitting: Seated; the knee flexion adjustment does not apply.
        upper_arm_flexion: Upper arm flexion [deg], + flexion, − extension.
        shoulder_raised: Shoulder raised (+1).
        upper_arm_abducted_or_rotated: Upper arm abducted or rotated (+1).
        arm_supported: Arm supported, person leaning or posture gravity
            assisted (−1).
        elbow_flexion: Elbow flexion [deg]; 0 straight.
        wrist_flexion: Wrist flexion [deg], + flexion, − extension.
        wrist_deviated_or_twisted: Wrist deviated or twisted (+1).
        load_kg: Load or force handled [kg], >= 0.
        shock: Shock or rapid build-up of force (+1 on the load score).
        coupling: Hand coupling score [0..3]: 0 good, 1 fair, 2 poor,
            3 unacceptable (see :data:`COUPLING_CHOICES`).
        activity: Activity score [0..3]: the number of these that hold: one
            or more body parts static (held > 1 min); repeated small-range
            actions (> 4 per min, walking excluded); rapid large-range
            changes in posture or an unstable base.
    """

    trunk_flexion: float = 0.0
    trunk_twisted_or_side_bent: bool = False
    neck_flexion: float = 0.0
    neck_twisted_or_side_bent: bool = False
    knee_flexion: float = 0.0
    legs_unilateral: bool = False
    sitting: bool = False
    upper_arm_flexion: float = 0.0
    shoulder_raised: bool = False
    upper_arm_abducted_or_rotated: bool = False
    arm_supported: bool = False
    elbow_flexion: float = 0.0
    wrist_flexion: float = 0.0
    wrist_deviated_or_twisted: bool = False
    load_kg: float = 0.0
    shock: bool = False
    coupling: int = 0
    activity: int = 0

    def __post_init__(self) -> None:
        for name in _ANGLES:
            check_angle(self, name)
        for name in _FLAGS:
            check_flag(self, name)
        check_load(self, "load_kg")
        check_int(self, "coupling", 0, len(COUPLING_CHOICES) - 1)
        check_int(self, "activity", 0, 3)


@dataclass(frozen=True)
class RebaResult:
    """Every score of one REBA assessment, in worksheet order.

    Attributes:
        trunk: Trunk score [1..5].
        neck: Neck score [1..3].
        legs: Legs score [1..4].
        table_a: Posture score from Table A [1..9].
        load: Load/force score [0..3].
        score_a: Score A = ``table_a + load`` [1..12].
        upper_arm: Upper arm score [1..6].
        lower_arm: Lower arm score [1..2].
        wrist: Wrist score [1..3].
        table_b: Posture score from Table B [1..9].
        coupling: Coupling score [0..3].
        score_b: Score B = ``table_b + coupling`` [1..12].
        table_c: Score from Table C [1..12].
        activity: Activity score [0..3].
        score: REBA score = ``table_c + activity`` [1..15].
        risk_level: REBA action level [0..4]: 0 negligible (score 1), 1 low
            (2–3), 2 medium (4–7), 3 high (8–10), 4 very high (11–15).
    """

    trunk: int
    neck: int
    legs: int
    table_a: int
    load: int
    score_a: int
    upper_arm: int
    lower_arm: int
    wrist: int
    table_b: int
    coupling: int
    score_b: int
    table_c: int
    activity: int
    score: int
    risk_level: int


def _trunk(p: RebaPosture) -> int:
    a = p.trunk_flexion
    if a == 0:
        base = 1
    elif abs(a) <= 20:
        base = 2
    elif a <= 60:  # also every extension beyond 20 deg
        base = 3
    else:
        base = 4
    return base + p.trunk_twisted_or_side_bent


def _neck(p: RebaPosture) -> int:
    base = 1 if 0 <= p.neck_flexion <= 20 else 2
    return base + p.neck_twisted_or_side_bent


def _legs(p: RebaPosture) -> int:
    score = 2 if p.legs_unilateral else 1
    if not p.sitting:
        if p.knee_flexion > 60:
            score += 2
        elif p.knee_flexion >= 30:
            score += 1
    return score


def _load(p: RebaPosture) -> int:
    if p.load_kg < 5:
        score = 0
    elif p.load_kg <= 10:
        score = 1
    else:
        score = 2
    return score + p.shock


def _upper_arm(p: RebaPosture) -> int:
    a = p.upper_arm_flexion
    if -20 <= a <= 20:
        base = 1
    elif a <= 45:  # also every extension beyond 20 deg
        base = 2
    elif a <= 90:
        base = 3
    else:
        base = 4
    score = base + p.upper_arm_abducted_or_rotated + p.shoulder_raised - p.arm_supported
    return max(score, 1)


def _lower_arm(p: RebaPosture) -> int:
    return 1 if 60 <= p.elbow_flexion <= 100 else 2


def _wrist(p: RebaPosture) -> int:
    base = 1 if abs(p.wrist_flexion) <= 15 else 2
    return base + p.wrist_deviated_or_twisted


def risk_level(score: int) -> int:
    """Maps a REBA score to the paper's action (risk) level.

    Args:
        score: REBA score [1..15].

    Returns:
        0 negligible (1), 1 low (2–3), 2 medium (4–7), 3 high (8–10),
        4 very high (11–15).

    Raises:
        InvalidValueError: If ``score`` is not an integer in [1, 15].
    """
    if isinstance(score, bool) or not isinstance(score, numbers.Integral) or not 1 <= score <= 15:
        raise InvalidValueError(f"REBA score must be an integer in [1, 15]; got {score!r}")
    if score == 1:
        return 0
    if score <= 3:
        return 1
    if score <= 7:
        return 2
    if score <= 10:
        return 3
    return 4


def reba(p: RebaPosture) -> RebaResult:
    """Scores a posture with REBA (Hignett & McAtamney 2000).

    No index needs clamping: the segment scores never leave the ranges of
    Tables A and B, and scores A and B (at most 9 + 3) never leave Table C.

    Args:
        p: The posture and task to score.

    Returns:
        The score, its action level and every intermediate score.
    """
    require("p", p, RebaPosture)
    trunk, neck, legs = _trunk(p), _neck(p), _legs(p)
    table_a = TABLE_A[trunk - 1][neck - 1][legs - 1]
    load = _load(p)
    score_a = table_a + load

    upper_arm, lower_arm, wrist = _upper_arm(p), _lower_arm(p), _wrist(p)
    table_b = TABLE_B[upper_arm - 1][lower_arm - 1][wrist - 1]
    score_b = table_b + p.coupling

    table_c = TABLE_C[score_a - 1][score_b - 1]
    score = table_c + p.activity
    return RebaResult(
        trunk=trunk,
        neck=neck,
        legs=legs,
        table_a=table_a,
        load=load,
        score_a=score_a,
        upper_arm=upper_arm,
        lower_arm=lower_arm,
        wrist=wrist,
        table_b=table_b,
        coupling=p.coupling,
        score_b=score_b,
        table_c=table_c,
        activity=p.activity,
        score=score,
        risk_level=risk_level(score),
    )
