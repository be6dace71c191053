"""Checks of the posture dataclasses' fields (REBA, RULA, the postures measured).

Each check stores the field as its clean type (float, bool, int) on the
frozen dataclass it is called from, or raises
:class:`~doffsim.errors.InvalidValueError` naming the class, the field and
what is accepted.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from doffsim.errors import InvalidValueError

MAX_ABS_ANGLE_DEG = 180.0


def _where(obj: object, name: str) -> str:
    return f"{type(obj).__name__}.{name}"


def _is_real(value: object) -> bool:
    # bool is an Integral, but True as an angle or a load is a caller's mistake.
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def check_angle(obj: object, name: str) -> None:
    """Stores field ``name`` of ``obj`` as a float, or raises if it is no angle."""
    value = getattr(obj, name)
    if not _is_real(value) or not math.isfinite(value) or abs(value) > MAX_ABS_ANGLE_DEG:
        raise InvalidValueError(
            f"{_where(obj, name)} must be a finite angle in "
            f"[-{MAX_ABS_ANGLE_DEG:g}, {MAX_ABS_ANGLE_DEG:g}] deg; got {value!r}"
        )
    object.__setattr__(obj, name, float(value))


def check_flag(obj: object, name: str) -> None:
    """Stores field ``name`` of ``obj`` as a bool, or raises if it is not one."""
    value = getattr(obj, name)
    # NumPy comparisons yield np.bool_, which is a truth value all the same.
    if not isinstance(value, (bool, np.bool_)):
        raise InvalidValueError(f"{_where(obj, name)} must be True or False; got {value!r}")
    object.__setattr__(obj, name, bool(value))


def check_load(obj: object, name: str) -> None:
    """Stores field ``name`` of ``obj`` as a float, or raises if it is no load."""
    value = getattr(obj, name)
    if not _is_real(value) or not math.isfinite(value) or value < 0:
        raise InvalidValueError(f"{_where(obj, name)} must be a finite load >= 0 kg; got {value!r}")
    object.__setattr__(obj, name, float(value))


def check_int(obj: object, name: str, low: int, high: int) -> None:
    """Stores field ``name`` of ``obj`` as an int, or raises if not in [low, high]."""
    value = getattr(obj, name)
    if (
        not isinstance(value, numbers.Integral)
        or isinstance(value, bool)
        or not low <= value <= high
    ):
        raise InvalidValueError(
            f"{_where(obj, name)} must be an integer in [{low}, {high}]; got {value!r}"
        )
    object.__setattr__(obj, name, int(value))
