"""Argument checks shared by doffsim's numerical functions, and the containers results use.

Each check returns a clean float or float64 array, or raises
:class:`~doffsim.errors.InvalidValueError` naming the argument, what was
given and what is accepted.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Hashable

import numpy as np

from doffsim.errors import InvalidValueError


def require(name: str, value: object, kind: type | tuple[type, ...], what: str = "") -> None:
    """Raises unless ``value`` is an instance of ``kind``, naming the argument and the type.

    Args:
        name: The argument's name, for the message.
        value: What was passed.
        kind: The accepted type (or types).
        what: How the message names what is accepted (default the type's name),
            e.g. ``"Demonstration (see load_demonstration)"``.

    Raises:
        InvalidValueError: ``"<name> must be a <what>; got <type>"``.
    """
    if not isinstance(value, kind):
        kinds = kind if isinstance(kind, tuple) else (kind,)
        expected = what or " or ".join(k.__name__ for k in kinds)
        raise InvalidValueError(f"{name} must be a {expected}; got {type(value).__name__}")


def check_count(name: str, value: object, lo: int, hi: int, other: str = "") -> int:
    """``value`` as a Python int in [lo, hi] (numpy integers too; a bool is not one).

    Raises:
        InvalidValueError: Naming ``name``, the value and the range.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or not (
            lo <= value <= hi):
        raise InvalidValueError(f"{name} must be {other}an integer in [{lo}, {hi}]; "
                                f"got {value!r}")
    return int(value)


def real_array(name: str, value: object, expected: str) -> np.ndarray:
    """Returns ``value`` as a finite float64 array, or raises naming ``name``.

    Args:
        name: The argument's name, for the message.
        value: Anything numpy can turn into an array.
        expected: What is accepted, e.g. ``"an array (n, 3) of points [m]"``.
    """
    if isinstance(value, np.ma.MaskedArray):  # asarray would drop the mask, keep the values
        raise InvalidValueError(f"{name} must be {expected}; got a masked array (fill it first)")
    try:
        arr = np.asarray(value)
    except ValueError:  # ragged nested sequences
        raise InvalidValueError(f"{name} must be {expected}; got a ragged sequence") from None
    if arr.dtype.kind not in "iuf":
        raise InvalidValueError(f"{name} must be {expected} of real numbers; got dtype {arr.dtype}")
    arr = arr.astype(np.float64, copy=False)
    bad = ~np.isfinite(arr)
    if bad.any():
        where = tuple(int(i) for i in np.argwhere(bad)[0])
        raise InvalidValueError(
            f"{name} must contain only finite values; got {arr[where]} at index {where}"
        )
    return arr


def real_scalar(
    name: str, value: object, accepted: str, minimum: float | None = None, strict: bool = False
) -> float:
    """Returns ``value`` as one finite real float, or raises naming ``name``.

    Args:
        name: The argument's name, for the message.
        value: A number (Python, numpy scalar or 0-d array).
        accepted: What is accepted, for the message.
        minimum: Lowest accepted value, if any.
        strict: Reject ``minimum`` itself (value must be > minimum).
    """
    try:
        arr = np.asarray(value)
    except ValueError:  # ragged nested sequences
        arr = np.asarray(None)
    ok = arr.shape == () and arr.dtype.kind in "iuf" and bool(np.isfinite(arr))
    if ok and minimum is not None:
        ok = bool(arr > minimum) if strict else bool(arr >= minimum)
    if not ok:
        raise InvalidValueError(f"{name} must be {accepted}; got {value!r}")
    return float(arr)


def check_ranges(name: str, values: np.ndarray, columns: tuple[str, ...],
                 limits: dict[str, tuple[float, float]], tolerance: dict[str, float],
                 why: str = "") -> None:
    """Rejects a (n, d) array of joint values outside their ranges by more than a tolerance.

    Args:
        name: The array's name, for the message (``"human_qpos"``).
        values: (n, d) joint values, a column per joint.
        columns: The joint of each column.
        limits: Joint -> (lower, upper) (joints not in it are not checked).
        tolerance: Joint -> how far outside its range a value may lie.
        why: Appended to the message (what the tolerance allows for).

    Raises:
        InvalidValueError: Naming the array, the joint, the first bad frame and its value.
    """
    for j, joint in enumerate(columns):
        if joint not in limits:
            continue
        lo, hi = limits[joint]
        slack = tolerance[joint]
        bad = (values[:, j] < lo - slack) | (values[:, j] > hi + slack)
        if bad.any():
            i = int(np.argmax(bad))
            raise InvalidValueError(
                f"{name}[{i}, {j}] ({joint}, frame {i}) = {float(values[i, j])!r} is outside "
                f"the joint's range [{lo:.4g}, {hi:.4g}] by more than {slack:g}{why}")


#: Shortest and longest accepted interval between two frames [s]: 10 kHz
#: (faster than any motion capture) and 10 s (a gap, not a recording).
FRAME_INTERVAL_RANGE = (1e-4, 10.0)
#: Longest accepted recording [s]: an hour (a doffing takes minutes).
MAX_RECORDING_SECONDS = 3600.0


def check_frame_times(name: str, times: np.ndarray) -> None:
    """Rejects frame times (strictly increasing, finite) of an implausible scale.

    Raises:
        InvalidValueError: Naming the array, the frame and the value, and
            asking whether the unit is right.
    """
    lo, hi = FRAME_INTERVAL_RANGE
    with np.errstate(over="ignore", invalid="ignore"):
        step = times[1:] - times[:-1]
    bad = ~((step >= lo) & (step <= hi))
    if bad.any():
        i = int(np.argmax(bad))
        raise InvalidValueError(
            f"{name}[{i + 1}] - {name}[{i}] = {float(step[i])!r} s; frames must be {lo:g} to "
            f"{hi:g} s apart (are the times in seconds?)")
    duration = float(times[-1]) - float(times[0])
    if not duration <= MAX_RECORDING_SECONDS:
        raise InvalidValueError(
            f"{name} spans {duration!r} s ({name}[0] = {float(times[0])!r}, "
            f"{name}[-1] = {float(times[-1])!r}); at most {MAX_RECORDING_SECONDS:g} s is accepted "
            "(are the times in seconds?)")


def frozen(values: object, dtype: object = None) -> np.ndarray:
    """A read-only copy of ``values`` (as ``dtype`` if given)."""
    out = np.array(values, dtype=dtype, copy=True)
    out.setflags(write=False)
    return out


def frozen64(values: object) -> np.ndarray:
    """A read-only float64 copy of ``values``."""
    return frozen(values, np.float64)


class FrozenMap(dict):
    """A read-only dict: results hand these out where a caller must not change them.

    Unlike ``types.MappingProxyType`` it pickles, so results that hold one
    travel between processes (the planner's variants run in their own).
    Reads are a dict's; every way of writing raises ``TypeError``.
    """

    __slots__ = ()

    def _read_only(self, *args: object, **kwargs: object) -> None:
        raise TypeError(f"{type(self).__name__} is read-only")

    __setitem__ = __delitem__ = __ior__ = _read_only
    clear = pop = popitem = setdefault = update = _read_only

    def __reduce__(self) -> tuple:
        return (type(self), (dict(self),))

    def copy(self) -> dict:
        """A plain, writable dict of the same items."""
        return dict(self)

    def __repr__(self) -> str:
        return f"FrozenMap({dict.__repr__(self)})"


class BoundedMemo:
    """Answers remembered by their question, the least recently used forgotten first.

    The memo of an object a run owns (an IK's solves, a context's scenes),
    never of a module.

    Args:
        capacity: How many are kept (0: none).
    """

    def __init__(self, capacity: int) -> None:
        self.capacity = int(capacity)
        self._items: OrderedDict[Hashable, object] = OrderedDict()

    def __len__(self) -> int:
        return len(self._items)

    def get(self, key: Hashable) -> object | None:
        """The answer remembered for ``key``, or None."""
        if key not in self._items:
            return None
        self._items.move_to_end(key)
        return self._items[key]

    def put(self, key: Hashable, value: object) -> None:
        """Remembers an answer (and forgets the least recently used beyond the capacity)."""
        self._items[key] = value
        self._items.move_to_end(key)
        while len(self._items) > self.capacity:
            self._items.popitem(last=False)

    def clear(self) -> None:
        """Forgets every answer."""
        self._items.clear()
