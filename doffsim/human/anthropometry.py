"""Body measurements of a simulated subject, from the ANSUR II population tables.

Sources (tables in ``models/human/``, see its README):

* ANSUR II, the 2012 US Army anthropometric survey (Gordon et al. 2014,
  NATICK/TR-15/007): per-sex summary statistics and linear regressions on
  stature, computed (unweighted) from the public working databases of 4,082
  men and 1,986 women.
* Joint centres follow ANSUR landmarks: ankle = lateral malleolus, knee =
  lateral femoral epicondyle, hip = trochanterion, lumbar joint = iliocristale,
  shoulder = acromion, neck base = cervicale, head joint = 25 mm below the
  tragion (ear canal).

All lengths are in metres, mass in kilograms.
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import math
from dataclasses import dataclass
from statistics import NormalDist

from doffsim.errors import InvalidValueError, unknown_name
from doffsim.paths import models_dir

SEXES = ("female", "male")
_SEX_CODE = {"female": "F", "male": "M"}

#: Head joint (atlanto-occipital, the model's neck pivot) below the tragion [m].
#: An engineering choice: the occipital condyles lie 2–3 cm below the ear canal.
HEAD_JOINT_BELOW_TRAGION = 0.025

#: Ankle joint centre ahead of the heel, as a fraction of foot length
#: (UNVERIFIED engineering estimate; not an ANSUR II dimension).
ANKLE_FROM_HEEL_FRACTION = 0.23

#: Accepted range of every field [m] or [kg]: the ANSUR II minimum–maximum of
#: the matching dimension over both sexes, widened by about 10 % (lengths
#: derived from two landmarks use the difference of those landmarks' ranges).
FIELD_RANGES: dict[str, tuple[float, float]] = {
    "stature": (1.27, 2.20),
    "mass": (32.0, 160.0),
    "shoulder_breadth": (0.25, 0.54),
    "hip_breadth": (0.24, 0.52),
    "upper_arm_length": (0.22, 0.43),
    "forearm_length": (0.15, 0.36),
    "hand_length": (0.13, 0.26),
    "hand_breadth": (0.06, 0.116),
    "thigh_length": (0.25, 0.55),
    "shank_length": (0.25, 0.56),
    "ankle_height": (0.038, 0.10),
    "foot_length": (0.18, 0.36),
    "foot_breadth": (0.07, 0.14),
    "pelvis_height": (0.04, 0.25),
    "trunk_length": (0.35, 0.75),
    "shoulder_to_neck_base": (0.02, 0.14),
    "neck_length": (0.03, 0.20),
    "head_breadth": (0.118, 0.198),
    "head_length": (0.151, 0.248),
    "head_height": (0.17, 0.29),
    "vertex_to_tragion": (0.094, 0.165),
    "vertex_to_eye": (0.075, 0.150),
    "face_length": (0.082, 0.172),
    "chest_breadth": (0.19, 0.40),
    "chest_depth": (0.15, 0.42),
    "waist_breadth": (0.19, 0.51),
    "waist_depth": (0.12, 0.45),
    "neck_circumference": (0.245, 0.565),
    "upper_arm_circumference": (0.19, 0.54),
    "forearm_circumference": (0.18, 0.44),
    "thigh_circumference": (0.37, 0.96),
    "calf_circumference": (0.24, 0.58),
}

#: Accepted body-mass index [kg/m²]: ANSUR II spans about 14–46.
BMI_RANGE = (13.0, 50.0)

# Vertex-to-eye (ectocanthus) distance, sex means of sitting height minus eye
# height sitting, ANSUR II (HUMAN_DATA.md §1b; does not scale with stature).
_VERTEX_TO_EYE_MM = {"M": 113.8, "F": 108.9}


@dataclass(frozen=True)
class Anthropometry:
    """Body measurements of one subject. Lengths [m], mass [kg].

    Attributes:
        sex: ``"female"`` or ``"male"``; selects the face template and the
            segment mass fractions.
        stature: Standing height, floor to vertex [m].
        mass: Body mass [kg].
        shoulder_breadth: Biacromial breadth, acromion to acromion [m].
        hip_breadth: Standing hip breadth [m].
        upper_arm_length: Acromion–radiale length (shoulder to elbow) [m].
        forearm_length: Radiale–stylion length (elbow to wrist) [m].
        hand_length: Wrist crease to the tip of the middle finger [m].
        hand_breadth: Breadth across the metacarpals [m].
        thigh_length: Hip to knee joint centre: trochanterion height minus
            lateral femoral epicondyle height [m].
        shank_length: Knee to ankle joint centre: lateral femoral epicondyle
            height minus lateral malleolus height [m].
        ankle_height: Lateral malleolus height above the floor [m].
        foot_length: Heel to the tip of the longest toe [m].
        foot_breadth: Horizontal foot breadth [m].
        pelvis_height: Hip joint centre to the lumbar (L4/L5) joint:
            iliocristale height minus trochanterion height [m].
        trunk_length: Hip joint centre to shoulder: acromial height minus
            trochanterion height [m].
        shoulder_to_neck_base: Cervicale height minus acromial height [m].
        neck_length: Neck base (cervicale) to the head joint, which sits
            ``HEAD_JOINT_BELOW_TRAGION`` below the ear canal [m]. The
            vertical chain ankle + shank + thigh + trunk + shoulder-to-neck +
            neck + head joint-to-tragion + tragion-to-vertex must add up to
            the stature (within 5 mm).
        head_breadth: Maximum head breadth [m].
        head_length: Glabella–opisthocranion length [m].
        head_height: Vertex to menton (chin) [m].
        vertex_to_tragion: Tragion–top of head, vertical [m].
        vertex_to_eye: Vertex to the outer eye corner, vertical [m].
        face_length: Menton–sellion length [m].
        chest_breadth: Chest breadth at the nipples [m].
        chest_depth: Chest depth at the nipples [m].
        waist_breadth: Waist breadth at the omphalion [m].
        waist_depth: Waist depth at the omphalion [m].
        neck_circumference: Neck circumference [m].
        upper_arm_circumference: Biceps circumference, flexed [m].
        forearm_circumference: Forearm circumference, flexed [m].
        thigh_circumference: Thigh circumference [m].
        calf_circumference: Calf circumference [m].
    """

    sex: str
    stature: float
    mass: float
    shoulder_breadth: float
    hip_breadth: float
    upper_arm_length: float
    forearm_length: float
    hand_length: float
    hand_breadth: float
    thigh_length: float
    shank_length: float
    ankle_height: float
    foot_length: float
    foot_breadth: float
    pelvis_height: float
    trunk_length: float
    shoulder_to_neck_base: float
    neck_length: float
    head_breadth: float
    head_length: float
    head_height: float
    vertex_to_tragion: float
    vertex_to_eye: float
    face_length: float
    chest_breadth: float
    chest_depth: float
    waist_breadth: float
    waist_depth: float
    neck_circumference: float
    upper_arm_circumference: float
    forearm_circumference: float
    thigh_circumference: float
    calf_circumference: float

    def __post_init__(self) -> None:
        if not isinstance(self.sex, str) or self.sex not in SEXES:
            raise InvalidValueError(f"sex {self.sex!r} is not valid. Valid: {', '.join(SEXES)}")
        for name, (lo, hi) in FIELD_RANGES.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InvalidValueError(f"{name} must be a number, got {value!r}")
            if not math.isfinite(value) or not lo <= value <= hi:
                raise InvalidValueError(
                    f"{name} = {value!r} is outside the accepted range [{lo}, {hi}] "
                    f"({'kg' if name == 'mass' else 'm'})"
                )
        bmi = self.mass / self.stature**2
        if not BMI_RANGE[0] <= bmi <= BMI_RANGE[1]:
            raise InvalidValueError(
                f"mass {self.mass} kg at stature {self.stature} m gives a body-mass index of "
                f"{bmi:.1f} kg/m², outside the accepted range {BMI_RANGE}"
            )
        mismatch = self.vertex_height - self.stature
        if abs(mismatch) > 0.005:
            raise InvalidValueError(
                f"the vertical segments add up to {self.vertex_height:.4f} m but stature is "
                f"{self.stature:.4f} m (ankle_height + shank_length + thigh_length + "
                f"trunk_length + shoulder_to_neck_base + neck_length + "
                f"{HEAD_JOINT_BELOW_TRAGION} + vertex_to_tragion must equal the stature "
                "within 5 mm)"
            )
        if self.pelvis_height >= self.trunk_length:
            raise InvalidValueError(
                f"pelvis_height {self.pelvis_height} must be shorter than trunk_length "
                f"{self.trunk_length}"
            )

    # Standing heights of the joint centres above the floor [m].
    @property
    def knee_height(self) -> float:
        """Knee joint centre above the floor, standing [m]."""
        return self.ankle_height + self.shank_length

    @property
    def hip_height(self) -> float:
        """Hip joint centre above the floor, standing [m]."""
        return self.knee_height + self.thigh_length

    @property
    def shoulder_height(self) -> float:
        """Shoulder (acromion) above the floor, standing [m]."""
        return self.hip_height + self.trunk_length

    @property
    def head_joint_height(self) -> float:
        """Head joint above the floor, standing [m]."""
        return self.shoulder_height + self.shoulder_to_neck_base + self.neck_length

    @property
    def vertex_height(self) -> float:
        """Top of the head above the floor implied by the segments [m]."""
        return self.head_joint_height + HEAD_JOINT_BELOW_TRAGION + self.vertex_to_tragion

    @property
    def arm_length(self) -> float:
        """Shoulder (acromion) to wrist (stylion) [m]."""
        return self.upper_arm_length + self.forearm_length

    @property
    def sex_code(self) -> str:
        """``"F"`` or ``"M"``, the sex code of the ANSUR II tables."""
        return _SEX_CODE[self.sex]

    # Construction ---------------------------------------------------------
    @classmethod
    def from_percentile(cls, percentile: float, sex: str) -> Anthropometry:
        """A subject whose stature is at ``percentile`` of ANSUR II for ``sex``.

        The stature comes from the normal approximation of the sex's stature
        distribution; every other dimension is the population regression on
        that stature (the percentile describes the stature, not each
        dimension).

        Args:
            percentile: Stature percentile in [1, 99].
            sex: ``"female"`` or ``"male"``.

        Raises:
            InvalidValueError: For a percentile outside [1, 99] or an unknown sex.
        """
        _check_sex(sex)
        if isinstance(percentile, bool) or not isinstance(percentile, (int, float)):
            raise InvalidValueError(f"percentile must be a number in [1, 99], got {percentile!r}")
        if not (math.isfinite(percentile) and 1 <= percentile <= 99):
            raise InvalidValueError(
                f"percentile {percentile!r} is outside the accepted range [1, 99]"
            )
        mean, sd = _summary()[("stature", _SEX_CODE[sex])][:2]
        stature_mm = NormalDist(mean, sd).inv_cdf(percentile / 100.0)
        return cls.from_measurements(stature=stature_mm / 1000.0, sex=sex)

    @classmethod
    def from_measurements(
        cls,
        stature: float,
        sex: str = "male",
        *,
        mass: float | None = None,
        shoulder_breadth: float | None = None,
        arm_length: float | None = None,
        **overrides: float,
    ) -> Anthropometry:
        """A subject from a few measured values, the rest predicted from stature.

        The thesis measured stature, shoulder width and arm length. Every
        field not given is predicted from ANSUR II regressions on stature
        for the sex (or the mean ratio to stature, or the sex mean for head
        and face dimensions). ``neck_length`` absorbs the difference so that
        the segments add up to the stature.

        Args:
            stature: Standing height [m].
            sex: ``"female"`` or ``"male"``.
            mass: Body mass [kg].
            shoulder_breadth: Biacromial breadth [m].
            arm_length: Acromion to wrist (stylion) [m]; upper arm and
                forearm are scaled to it in their predicted proportion.
            **overrides: Any other field of :class:`Anthropometry` [m].

        Raises:
            InvalidValueError: For values outside their accepted range or an
                inconsistent set of measurements.
            UnknownNameError: For an override that is not a field.
        """
        _check_sex(sex)
        if isinstance(stature, bool) or not isinstance(stature, (int, float)):
            raise InvalidValueError(f"stature must be a number [m], got {stature!r}")
        lo, hi = FIELD_RANGES["stature"]
        if not (math.isfinite(stature) and lo <= stature <= hi):
            raise InvalidValueError(
                f"stature = {stature!r} is outside the accepted range [{lo}, {hi}] (m)"
            )
        fields = {f.name for f in dataclasses.fields(cls)} - {"sex", "stature"}
        for name in overrides:
            if name not in fields:
                raise unknown_name("Anthropometry field", name, fields)
        values = _predict(stature, _SEX_CODE[sex])
        if mass is not None:
            values["mass"] = mass
        if shoulder_breadth is not None:
            values["shoulder_breadth"] = shoulder_breadth
        if arm_length is not None:
            predicted = values["upper_arm_length"] + values["forearm_length"]
            for name in ("upper_arm_length", "forearm_length"):
                values[name] *= arm_length / predicted
        values.update(overrides)
        if "neck_length" not in overrides:
            values["neck_length"] = stature - (
                values["ankle_height"]
                + values["shank_length"]
                + values["thigh_length"]
                + values["trunk_length"]
                + values["shoulder_to_neck_base"]
                + HEAD_JOINT_BELOW_TRAGION
                + values["vertex_to_tragion"]
            )
            lo, hi = FIELD_RANGES["neck_length"]
            if not lo <= values["neck_length"] <= hi:
                raise InvalidValueError(
                    f"the lengths do not add up to a stature of {stature} m: ankle_height, "
                    "shank_length, thigh_length, trunk_length, shoulder_to_neck_base and "
                    f"vertex_to_tragion leave {values['neck_length']:.3f} m for the neck "
                    f"(accepted [{lo}, {hi}] m); check the lengths given"
                )
        return cls(sex=sex, stature=float(stature), **values)

    def replace(self, **changes: float) -> Anthropometry:
        """A copy with some fields changed (validated like a new subject)."""
        return dataclasses.replace(self, **changes)


def _check_sex(sex: object) -> None:
    if sex not in SEXES:
        raise InvalidValueError(f"sex {sex!r} is not valid. Valid: {', '.join(SEXES)}")


@functools.cache
def _summary() -> dict[tuple[str, str], tuple[float, float, float]]:
    """ANSUR II (var, sex) -> (mean, sd, mean ratio to stature) [mm]."""
    out = {}
    with open(models_dir() / "human" / "ansur2_summary_by_sex.csv", newline="") as f:
        for row in csv.DictReader(f):
            ratio = float(row["ratio_to_stature"]) if row["ratio_to_stature"] else math.nan
            out[(row["var"], row["sex"])] = (float(row["mean"]), float(row["sd"]), ratio)
    return out


@functools.cache
def _regressions() -> dict[tuple[str, str], tuple[float, float]]:
    """ANSUR II (var, sex) -> (intercept [mm or kg], slope per mm of stature)."""
    out = {}
    with open(models_dir() / "human" / "ansur2_regressions_on_stature.csv", newline="") as f:
        for row in csv.DictReader(f):
            out[(row["var"], row["sex"])] = (
                float(row["intercept_mm"]),
                float(row["slope_per_mm_stature"]),
            )
    return out


def _dimension(var: str, sex: str, stature_mm: float) -> float:
    """One ANSUR II dimension predicted at a stature [mm; kg for weightkg].

    The regression on stature where the table has one, else the mean ratio to
    stature times the stature.
    """
    regression = _regressions().get((var, sex))
    if regression is not None:
        return regression[0] + regression[1] * stature_mm
    return _summary()[(var, sex)][2] * stature_mm


def _predict(stature: float, sex: str) -> dict[str, float]:
    """Every field but sex, stature and neck length, predicted at a stature [m]."""
    s = stature * 1000.0

    def mm(var: str) -> float:
        return _dimension(var, sex, s) / 1000.0

    ankle = mm("lateralmalleolusheight")
    knee = mm("lateralfemoralepicondyleheight")
    hip = mm("trochanterionheight")
    shoulder = mm("acromialheight")
    face = mm("mentonsellionlength")
    vertex_to_eye = _VERTEX_TO_EYE_MM[sex] / 1000.0
    # Sellion lies 5 mm (scaled by face length) above eye level (HUMAN_DATA.md
    # §4d, assumption A1); the chin lies a face length below the sellion.
    sellion_above_eye = 0.005 * face / 0.1227
    return {
        "mass": _dimension("weightkg", sex, s),
        "shoulder_breadth": mm("biacromialbreadth"),
        "hip_breadth": mm("hipbreadth"),
        "upper_arm_length": mm("acromionradialelength"),
        "forearm_length": mm("radialestylionlength"),
        "hand_length": mm("handlength"),
        "hand_breadth": mm("handbreadth"),
        "thigh_length": hip - knee,
        "shank_length": knee - ankle,
        "ankle_height": ankle,
        "foot_length": mm("footlength"),
        "foot_breadth": mm("footbreadthhorizontal"),
        "pelvis_height": mm("iliocristaleheight") - hip,
        "trunk_length": shoulder - hip,
        "shoulder_to_neck_base": mm("cervicaleheight") - shoulder,
        "head_breadth": mm("headbreadth"),
        "head_length": mm("headlength"),
        "head_height": vertex_to_eye - sellion_above_eye + face,
        "vertex_to_tragion": mm("tragiontopofhead"),
        "vertex_to_eye": vertex_to_eye,
        "face_length": face,
        "chest_breadth": mm("chestbreadth"),
        "chest_depth": mm("chestdepth"),
        "waist_breadth": mm("waistbreadth"),
        "waist_depth": mm("waistdepth"),
        "neck_circumference": mm("neckcircumference"),
        "upper_arm_circumference": mm("bicepscircumferenceflexed"),
        "forearm_circumference": mm("forearmcircumferenceflexed"),
        "thigh_circumference": mm("thighcircumference"),
        "calf_circumference": mm("calfcircumference"),
    }


def parse_subject(text: str) -> Anthropometry:
    """Parses a subject name such as ``"p50-female"`` or ``"p95-male"``.

    Raises:
        InvalidValueError: If the text is not ``p<percentile>-<sex>``.
    """
    head, _, sex = str(text).strip().lower().partition("-")
    if not (head.startswith("p") and sex):
        raise InvalidValueError(
            f"subject {text!r} is not valid. Use p<percentile>-<sex>, e.g. p50-female, p95-male"
        )
    try:
        percentile = float(head[1:])
    except ValueError as exc:
        raise InvalidValueError(
            f"subject {text!r}: {head[1:]!r} is not a percentile. Use e.g. p5-female, p95-male"
        ) from exc
    return Anthropometry.from_percentile(percentile, sex)
