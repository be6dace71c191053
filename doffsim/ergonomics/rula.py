"""RULA, the Rapid Upper Limb Assessment, as published.

Scores one observed posture with the method of L. McAtamney and E. N. Corlett,
"RULA: a survey method for the investigation of work-related upper limb
disorders", Applied Ergonomics 24(2) (1993) 91–99: the posture scores of its
Figs. 1 and 2, the muscle use and force scores, its Tables 1 and 2 (Tables A
and B of the worksheets) and its grand score table (Fig. 6; worksheet Table
C). Where later worksheets differ from the paper, this module follows the
paper:

* muscle use +1 when the posture is mainly static (held > 1 min) or repeated
  > 4 times per minute (one worksheet says "held > 10 minutes");
* force/load: an intermittent load of more than 10 kg scores 2, not 3 (the
  worksheets merge it into "more than 10 kg or repeated or shocks: +3").

Angles are in degrees, flexion positive and extension negative; the elbow
angle is 0 when straight and grows with flexion. "Neutral" and "upright" mean
exactly 0 deg: the scorer does not decide that a measured 2 deg is neutral.

Band edges. The paper writes adjacent bands that share an edge ("10–20°",
"20° or more"); every edge is put in the *lower-scoring* band, i.e. bands are
closed on the side towards neutral:

=============  ==============================================================
Segment        Score (angle ``a``)
=============  ==============================================================
Upper arm      1: -20 <= a <= 20; 2: a < -20 or 20 < a <= 45; 3: 45 < a <= 90;
               4: a > 90; +1 shoulder raised; +1 abducted; -1 supported or
               leaning; at least 1.
Lower arm      1: 60 <= a <= 100; 2: a < 60 or a > 100; +1 working across the
               midline or out to the side.
Wrist          1: a == 0; 2: 0 < |a| <= 15; 3: |a| > 15; +1 deviated.
Wrist twist    1: mainly mid-range; 2: at or near the end of the range.
Neck           1: 0 <= a <= 10; 2: 10 < a <= 20; 3: a > 20; 4: a < 0;
               +1 twisted; +1 side-bent.
Trunk          1: a == 0, or seated and well supported; 2: 0 < |a| <= 20;
               3: 20 < |a| <= 60; 4: |a| > 60; +1 twisted; +1 side-bent.
Legs           1: legs and feet supported and weight evenly balanced; 2: not.
Force/load     0: load < 2 kg; 2 <= load <= 10 kg: 1 intermittent, 2 static
               or repeated; load > 10 kg: 2 intermittent, 3 static or
               repeated; shock or rapid build-up: 3 at any load.
=============  ==============================================================

Where the paper is silent:

* Trunk extension has no band; it is scored by its magnitude in the flexion
  bands, so any departure from upright scores at least 2 (as in REBA).
* "Seated and well supported with a hip–trunk angle of 90° or more" is the
  caller's judgement (``seated_supported``); it sets the trunk base score to 1
  whatever ``trunk_flexion`` is.
* A load under 2 kg held statically or repeatedly has no force band; it
  scores 0 (the posture itself is covered by the muscle use score).
* A supported upper arm in the neutral band would score 1 − 1 = 0; Table A
  has no row 0, so the upper arm score is floored at 1.
* The same muscle use and force scores are added to both group A and group B
  (the paper assesses them per group; one posture here carries one of each).
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass

# The argument checks are shared with REBA so both report bad fields alike.
from doffsim.ergonomics.fields import check_angle, check_flag, check_load
from doffsim.errors import InvalidValueError
from doffsim.validation import require

LOAD_MODES = ("intermittent", "static", "repeated")
"""Accepted values of :attr:`RulaPosture.load_mode`."""

# McAtamney & Corlett (1993), Table 1 (worksheet Table A): rows upper arm
# score 1..6 and, within each, lower arm score 1..3; columns wrist score 1..4
# and, within each, wrist twist 1..2, as printed in the paper. The only
# worksheet text at hand, Cornell's CURULA sheet, prints other values in rows
# (upper arm, lower arm) = (1, 3), (2, *), (3, *), (4, *) and (6, 2); that
# sheet also redraws the paper's upper arm bands (±15° instead of ±20°), so it
# is a modified version and the paper's table is kept.
TABLE_A: tuple[tuple[tuple[tuple[int, ...], ...], ...], ...] = (
    (
        ((1, 2), (2, 2), (2, 3), (3, 3)),
        ((2, 2), (2, 2), (3, 3), (3, 3)),
        ((2, 3), (3, 3), (3, 3), (4, 4)),
    ),
    (
        ((2, 3), (3, 3), (3, 4), (4, 4)),
        ((3, 3), (3, 3), (3, 4), (4, 4)),
        ((3, 4), (4, 4), (4, 4), (5, 5)),
    ),
    (
        ((3, 3), (4, 4), (4, 4), (5, 5)),
        ((3, 4), (4, 4), (4, 4), (5, 5)),
        ((4, 4), (4, 4), (4, 5), (5, 5)),
    ),
    (
        ((4, 4), (4, 4), (4, 5), (5, 5)),
        ((4, 4), (4, 4), (4, 5), (5, 5)),
        ((4, 4), (4, 5), (5, 5), (6, 6)),
    ),
    (
        ((5, 5), (5, 5), (5, 6), (6, 7)),
        ((5, 6), (6, 6), (6, 7), (7, 7)),
        ((6, 6), (6, 7), (7, 7), (7, 8)),
    ),
    (
        ((7, 7), (7, 7), (7, 8), (8, 9)),
        ((8, 8), (8, 8), (8, 9), (9, 9)),
        ((9, 9), (9, 9), (9, 9), (9, 9)),
    ),
)

# McAtamney & Corlett (1993), Table 2 (worksheet Table B): rows neck score
# 1..6; columns trunk score 1..6 and, within each, legs score 1..2, as
# printed. Cross-checked against Cornell's CURULA worksheet, which agrees.
TABLE_B: tuple[tuple[tuple[int, ...], ...], ...] = (
    ((1, 3), (2, 3), (3, 4), (5, 5), (6, 6), (7, 7)),
    ((2, 3), (2, 3), (4, 5), (5, 5), (6, 7), (7, 7)),
    ((3, 3), (3, 4), (4, 5), (5, 6), (6, 7), (7, 7)),
    ((5, 5), (5, 6), (6, 7), (7, 7), (7, 7), (8, 8)),
    ((7, 7), (7, 7), (7, 8), (8, 8), (8, 8), (8, 8)),
    ((8, 8), (8, 8), (8, 8), (8, 9), (9, 9), (9, 9)),
)

# McAtamney & Corlett (1993), grand score table (Fig. 6; worksheet Table C):
# rows score C 1..7 and "8+", columns score D 1..6 and "7+". It meets the
# paper's own check that a grand score of 1 or 2 needs scores C and D <= 2.
TABLE_C: tuple[tuple[int, ...], ...] = (
    (1, 2, 3, 3, 4, 5, 5),
    (2, 2, 3, 4, 4, 5, 5),
    (3, 3, 3, 4, 4, 5, 6),
    (3, 3, 3, 4, 5, 6, 6),
    (4, 4, 4, 5, 6, 7, 7),
    (4, 4, 5, 6, 6, 7, 7),
    (5, 5, 6, 6, 7, 7, 7),
    (5, 5, 6, 7, 7, 7, 7),
)

_ANGLES = (
    "upper_arm_flexion",
    "elbow_flexion",
    "wrist_flexion",
    "neck_flexion",
    "trunk_flexion",
)
_FLAGS = (
    "shoulder_raised",
    "upper_arm_abducted",
    "arm_supported",
    "arm_across_midline_or_out_to_side",
    "wrist_deviated",
    "wrist_twist_near_end",
    "neck_twisted",
    "neck_side_bent",
    "trunk_twisted",
    "trunk_side_bent",
    "seated_supported",
    "legs_supported",
    "muscle_use",
    "shock",
)


@dataclass(frozen=True)
class RulaPosture:
    """One observed posture and task, as RULA describes it.

    The fields are validated on construction; ints and NumPy scalars are
    accepted and stored as float or bool.

    Attributes:
        upper_arm_flexion: Upper arm flexion [deg], + flexion, − extension.
        shoulder_raised: Shoulder raised (+1).
        upper_arm_abducted: Upper arm abducted (+1).
        arm_supported: Arm supported or person leaning (−1).
        elbow_flexion: Elbow flexion [deg]; 0 straight.
        arm_across_midline_or_out_to_side: Lower arm working across the
            midline of the body or out to the side (+1).
        wrist_flexion: Wrist flexion [deg], + flexion, − extension.
        wrist_deviated: Wrist in radial or ulnar deviation (+1).
        wrist_twist_near_end: Wrist twisted at or near the end of its range
            (twist score 2; otherwise mainly mid-range, 1).
        neck_flexion: Neck flexion [deg], + flexion, − extension.
        neck_twisted: Neck twisted (+1).
        neck_side_bent: Neck side-bent (+1).
        trunk_flexion: Trunk flexion [deg], + flexion, − extension; 0 upright.
        trunk_twisted: Trunk twisted (+1).
        trunk_side_bent: Trunk side-bent (+1).
        seated_supported: Sitting, well supported, hip–trunk angle >= 90°
            (trunk base score 1).
        legs_supported: Legs and feet supported and the weight evenly
            balanced (legs score 1; otherwise 2). Defaults to True, neutral.
        muscle_use: Posture mainly static (held > 1 min) or repeated more
            than 4 times per minute (+1 on scores C and D).
        load_kg: Load or force [kg], >= 0.
        load_mode: How the load is borne: ``"intermittent"``, ``"static"``
            or ``"repeated"`` (see :data:`LOAD_MODES`).
        shock: Shock or force with a rapid build-up (force score 3).
    """

    upper_arm_flexion: float = 0.0
    shoulder_raised: bool = False
    upper_arm_abducted: bool = False
    arm_supported: bool = False
    elbow_flexion: float = 0.0
    arm_across_midline_or_out_to_side: bool = False
    wrist_flexion: float = 0.0
    wrist_deviated: bool = False
    wrist_twist_near_end: bool = False
    neck_flexion: float = 0.0
    neck_twisted: bool = False
    neck_side_bent: bool = False
    trunk_flexion: float = 0.0
    trunk_twisted: bool = False
    trunk_side_bent: bool = False
    seated_supported: bool = False
    legs_supported: bool = True
    muscle_use: bool = False
    load_kg: float = 0.0
    load_mode: str = "intermittent"
    shock: bool = False

    def __post_init__(self) -> None:
        for name in _ANGLES:
            check_angle(self, name)
        for name in _FLAGS:
            check_flag(self, name)
        check_load(self, "load_kg")
        if not isinstance(self.load_mode, str) or self.load_mode not in LOAD_MODES:
            raise InvalidValueError(
                f"RulaPosture.load_mode must be one of {', '.join(LOAD_MODES)}; "
                f"got {self.load_mode!r}"
            )


@dataclass(frozen=True)
class RulaResult:
    """Every score of one RULA assessment, in worksheet order.

    Attributes:
        upper_arm: Upper arm score [1..6].
        lower_arm: Lower arm score [1..3].
        wrist: Wrist score [1..4].
        wrist_twist: Wrist twist score [1..2].
        table_a: Posture score A from Table A [1..9].
        muscle_use: Muscle use score [0..1].
        force: Force/load score [0..3].
        score_c: Score C = ``table_a + muscle_use + force`` [1..13]; Table C
            reads values >= 8 in its last row "8+".
        neck: Neck score [1..6].
        trunk: Trunk score [1..6].
        legs: Legs score [1..2].
        table_b: Posture score B from Table B [1..9].
        score_d: Score D = ``table_b + muscle_use + force`` [1..13]; Table C
            reads values >= 7 in its last column "7+".
        grand_score: Grand score from Table C [1..7].
        action_level: Action level [1..4]: 1 (grand score 1–2), 2 (3–4),
            3 (5–6), 4 (7).
    """

    upper_arm: int
    lower_arm: int
    wrist: int
    wrist_twist: int
    table_a: int
    muscle_use: int
    force: int
    score_c: int
    neck: int
    trunk: int
    legs: int
    table_b: int
    score_d: int
    grand_score: int
    action_level: int


def _upper_arm(p: RulaPosture) -> int:
    a = p.upper_arm_flexion
    if -20 <= a <= 20:
        base = 1
    elif a <= 45:  # also every extension beyond 20 deg
        base = 2
    elif a <= 90:
        base = 3
    else:
        base = 4
    score = base + p.shoulder_raised + p.upper_arm_abducted - p.arm_supported
    return max(score, 1)


def _lower_arm(p: RulaPosture) -> int:
    base = 1 if 60 <= p.elbow_flexion <= 100 else 2
    return base + p.arm_across_midline_or_out_to_side


def _wrist(p: RulaPosture) -> int:
    a = abs(p.wrist_flexion)
    if a == 0:
        base = 1
    elif a <= 15:
        base = 2
    else:
        base = 3
    return base + p.wrist_deviated


def _force(p: RulaPosture) -> int:
    if p.shock:
        return 3
    if p.load_kg < 2:
        return 0
    sustained = p.load_mode != "intermittent"
    if p.load_kg <= 10:
        return 2 if sustained else 1
    return 3 if sustained else 2


def _neck(p: RulaPosture) -> int:
    a = p.neck_flexion
    if a < 0:
        base = 4
    elif a <= 10:
        base = 1
    elif a <= 20:
        base = 2
    else:
        base = 3
    return base + p.neck_twisted + p.neck_side_bent


def _trunk(p: RulaPosture) -> int:
    a = abs(p.trunk_flexion)
    if p.seated_supported or a == 0:
        base = 1
    elif a <= 20:
        base = 2
    elif a <= 60:
        base = 3
    else:
        base = 4
    return base + p.trunk_twisted + p.trunk_side_bent


def action_level(grand_score: int) -> int:
    """Maps a RULA grand score to the paper's action level.

    Args:
        grand_score: RULA grand score [1..7].

    Returns:
        1 (grand score 1–2), 2 (3–4), 3 (5–6) or 4 (7).

    Raises:
        InvalidValueError: If ``grand_score`` is not an integer in [1, 7].
    """
    if (
        isinstance(grand_score, bool)
        or not isinstance(grand_score, numbers.Integral)
        or not 1 <= grand_score <= 7
    ):
        raise InvalidValueError(
            f"RULA grand score must be an integer in [1, 7]; got {grand_score!r}"
        )
    return (int(grand_score) + 1) // 2


def rula(p: RulaPosture) -> RulaResult:
    """Scores a posture with RULA (McAtamney & Corlett 1993).

    Segment scores never leave the ranges of Tables A and B, so those are not
    clamped; scores C and D are, into Table C's open-ended last row "8+" and
    last column "7+".

    Args:
        p: The posture and task to score.

    Returns:
        The grand score, its action level and every intermediate score.
    """
    require("p", p, RulaPosture)
    upper_arm, lower_arm, wrist = _upper_arm(p), _lower_arm(p), _wrist(p)
    wrist_twist = 2 if p.wrist_twist_near_end else 1
    table_a = TABLE_A[upper_arm - 1][lower_arm - 1][wrist - 1][wrist_twist - 1]
    muscle_use = int(p.muscle_use)
    force = _force(p)
    score_c = table_a + muscle_use + force

    neck, trunk = _neck(p), _trunk(p)
    legs = 1 if p.legs_supported else 2
    table_b = TABLE_B[neck - 1][trunk - 1][legs - 1]
    score_d = table_b + muscle_use + force

    grand_score = TABLE_C[min(score_c, len(TABLE_C)) - 1][min(score_d, len(TABLE_C[0])) - 1]
    return RulaResult(
        upper_arm=upper_arm,
        lower_arm=lower_arm,
        wrist=wrist,
        wrist_twist=wrist_twist,
        table_a=table_a,
        muscle_use=muscle_use,
        force=force,
        score_c=score_c,
        neck=neck,
        trunk=trunk,
        legs=legs,
        table_b=table_b,
        score_d=score_d,
        grand_score=grand_score,
        action_level=action_level(grand_score),
    )
