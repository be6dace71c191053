"""What an executed plan scored and what its execution achieved, typed.

:class:`Scores` holds λ, E, MS and S (thesis eqs. 4.2, 4.3, 6.14, 5.19),
:class:`ExecutionChecks` what the execution in the full scene achieved, and
the safety report is :class:`doffsim.execute.safety.SafetyReport`. A plan
file keeps each as named numbers (:func:`scores_to_numbers` and back); the
names are the file format's, not an interface between modules.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from doffsim.errors import InvalidValueError
from doffsim.execute.safety import ISO_TS_15066_LIMITS, REGIONS, SafetyReport
from doffsim.validation import FrozenMap, real_scalar


@dataclass(frozen=True)
class Scores:
    """Scores of a motion over its frames: the person's risk and effort, the robot's dexterity.

    Attributes:
        hands_to_face: λ, eq. 4.2 [m·frame at 30 Hz]; lower is safer.
        effort_reba: E with REBA, eq. 4.3 [score·s].
        effort_rula: E with RULA [score·s].
        duration: Last minus first frame time [s].
        manipulability: MS, the robot's manipulability summed over its frames
            and the arms it uses (eq. 6.14); None for a motion without the
            robot (an unassisted demonstration).
        score: S = E_REBA + λ + 1/MS (eq. 5.19); None without MS or where MS
            is 0 (a robot singular all along).
    """

    hands_to_face: float
    effort_reba: float
    effort_rula: float
    duration: float
    manipulability: float | None = None
    score: float | None = None

    def __post_init__(self) -> None:
        # Each is a sum of non-negative terms (thesis eqs. 4.2, 4.3, 5.19, 6.14).
        for name in ("hands_to_face", "effort_reba", "effort_rula", "duration"):
            object.__setattr__(self, name, real_scalar(name, getattr(self, name),
                                                       "a finite real number >= 0", 0.0))
        for name in ("manipulability", "score"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, real_scalar(
                    name, value, "a finite real number >= 0 or None", 0.0))


@dataclass(frozen=True)
class ExecutionChecks:
    """What an executed plan achieved in the full scene.

    Attributes:
        off_body: The item ended off the person.
        robot_penetration: Deepest robot-to-person contact over the run [m], >= 0.
        grasp_failures: Grasp events that could not be carried out (too far).
        mujoco_warnings: MuJoCo warnings raised (none is expected).
        ties_released: Ties that broke.
        closure_position: Largest change of the two tools' relative position
            while both hold the item [m]; None for one arm.
        closure_rotation: The same for their relative rotation [rad]; None for one arm.
    """

    off_body: bool
    robot_penetration: float
    grasp_failures: int = 0
    mujoco_warnings: int = 0
    ties_released: int = 0
    closure_position: float | None = None
    closure_rotation: float | None = None


#: File names of :class:`Scores`' fields.
_SCORE_NUMBERS = (("hands_to_face", "lambda"), ("effort_reba", "E_reba"),
                  ("effort_rula", "E_rula"), ("manipulability", "MS"), ("score", "S"),
                  ("duration", "duration"))
_CHECK_COUNTS = ("grasp_failures", "mujoco_warnings", "ties_released")
_CLOSURE = ("closure_position", "closure_rotation")


def scores_to_numbers(scores: Scores | None) -> dict[str, float]:
    """A plan file's ``scores``: ``"lambda"``, ``"E_reba"``, ``"E_rula"``, ``"MS"``, ``"S"``, ...

    Fields that are None are left out; no scores, no numbers.
    """
    if scores is None:
        return {}
    return {key: float(getattr(scores, name)) for name, key in _SCORE_NUMBERS
            if getattr(scores, name) is not None}


#: Relative agreement a file's S must have with E_REBA + λ + 1/MS (the same
#: float operations give it exactly; a number written by hand does not).
SCORE_TOLERANCE = 1e-9


def _flag(numbers: Mapping[str, float], key: str, where: str) -> bool:
    """A flag a plan file keeps as 1.0 or 0.0."""
    value = numbers[key]
    if value not in (0.0, 1.0):
        raise InvalidValueError(f"{where}: {key} must be 1 (true) or 0 (false); got {value!r}")
    return value == 1.0


def scores_from_numbers(numbers: Mapping[str, float], where: str = "scores") -> Scores | None:
    """The :class:`Scores` a plan file's numbers hold; None for none.

    Raises:
        InvalidValueError: For a partial set, naming what is missing.
    """
    if not numbers:
        return None
    required = ("lambda", "E_reba", "E_rula", "duration")
    missing = [k for k in required if k not in numbers]
    if missing:
        raise InvalidValueError(f"{where} lacks {', '.join(missing)}; it needs "
                                f"{', '.join(required)} (and MS, S where the robot moved)")
    try:
        scores = Scores(**{name: numbers.get(key) for name, key in _SCORE_NUMBERS})
    except InvalidValueError as exc:
        raise InvalidValueError(f"{where}: {exc}") from exc
    if scores.score is not None:
        if not scores.manipulability:
            raise InvalidValueError(f"{where} holds S = {scores.score!r} without an MS > 0")
        expected = scores.effort_reba + scores.hands_to_face + 1.0 / scores.manipulability
        if not math.isclose(scores.score, expected, rel_tol=SCORE_TOLERANCE):
            raise InvalidValueError(
                f"{where} holds S = {scores.score!r}, but E_REBA + λ + 1/MS = {expected!r} "
                "(thesis eq. 5.19)")
    return scores


def checks_to_numbers(checks: ExecutionChecks | None) -> dict[str, float]:
    """A plan file's ``checks``: ``"off_body"`` (1.0/0.0), ``"robot_penetration"`` [m], ..."""
    if checks is None:
        return {}
    out = {"off_body": 1.0 if checks.off_body else 0.0,
           "robot_penetration": float(checks.robot_penetration)}
    out.update({name: float(getattr(checks, name)) for name in _CHECK_COUNTS})
    out.update({name: float(getattr(checks, name)) for name in _CLOSURE
                if getattr(checks, name) is not None})
    return out


def checks_from_numbers(numbers: Mapping[str, float],
                        where: str = "checks") -> ExecutionChecks | None:
    """The :class:`ExecutionChecks` a plan file's numbers hold; None for none.

    Raises:
        InvalidValueError: For a missing ``off_body`` or ``robot_penetration``,
            or a count that is not a whole number >= 0.
    """
    if not numbers:
        return None
    for key in ("off_body", "robot_penetration"):
        if key not in numbers:
            raise InvalidValueError(f"{where} lacks {key!r}")
    counts = {}
    for name in _CHECK_COUNTS:
        value = float(numbers.get(name, 0.0))
        if value < 0 or value != math.floor(value):
            raise InvalidValueError(f"{where}: {name} must be a whole number >= 0; got {value}")
        counts[name] = int(value)
    return ExecutionChecks(off_body=_flag(numbers, "off_body", where),
                           robot_penetration=float(numbers["robot_penetration"]), **counts,
                           **{name: numbers.get(name) for name in _CLOSURE})


def safety_to_numbers(report: SafetyReport | None) -> dict[str, float]:
    """A plan file's ``safety``: ``"min_clearance:<region>"`` [m], ``"peak_force:<region>"`` [N],
    ``"max_tool_speed_near_head"`` [m/s] and ``"safe"`` (1.0/0.0).
    """  # noqa: D205
    if report is None:
        return {}
    out = {f"min_clearance:{r}": v for r, v in report.min_clearance.items()}
    out.update({f"peak_force:{r}": v for r, v in report.peak_force.items()})
    out["max_tool_speed_near_head"] = report.max_tool_speed_near_head
    out["safe"] = 1.0 if report.safe else 0.0
    return out


def safety_from_numbers(numbers: Mapping[str, float],
                        where: str = "safety") -> SafetyReport | None:
    """The :class:`SafetyReport` a plan file's numbers hold; None for none.

    The unsafe regions are those whose peak force exceeds its ISO/TS 15066
    limit, as the monitor decides.

    Raises:
        InvalidValueError: For a missing region or speed, or a ``"safe"``
            that disagrees with the forces.
    """
    if not numbers:
        return None
    missing = [f"{kind}:{r}" for kind in ("min_clearance", "peak_force") for r in REGIONS
               if f"{kind}:{r}" not in numbers]
    if "max_tool_speed_near_head" not in numbers:
        missing.append("max_tool_speed_near_head")
    if missing:
        raise InvalidValueError(f"{where} lacks {', '.join(missing)}")
    peak = FrozenMap({r: float(numbers[f"peak_force:{r}"]) for r in REGIONS})
    report = SafetyReport(
        min_clearance=FrozenMap({r: float(numbers[f"min_clearance:{r}"]) for r in REGIONS}),
        peak_force=peak, limits=ISO_TS_15066_LIMITS,
        max_tool_speed_near_head=float(numbers["max_tool_speed_near_head"]),
        unsafe_regions=tuple(r for r in REGIONS if peak[r] > ISO_TS_15066_LIMITS[r]))
    if "safe" in numbers and _flag(numbers, "safe", where) != report.safe:
        raise InvalidValueError(
            f"{where} holds safe = {numbers['safe']}, but the peak forces say "
            f"{'safe' if report.safe else 'unsafe: ' + ', '.join(report.unsafe_regions)}")
    return report
