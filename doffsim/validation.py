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


def real_array(name: str, value: object, expected: str) -> np.ndarray:
    """Returns ``value`` as a finite float64 array, or raises naming ``name``.

    Args:
        name: The argument's name, for the message.
        value: Anything numpy can turn into an array.
        expected: What is accepted, e.g. ``"an array (n, 3) of points [m]"``.
    """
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
