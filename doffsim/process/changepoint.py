"""The removal/placement changepoint of a manipulation phase (thesis eq. 6.1).

The first frame at which the simulated PPE state is no longer "worn"
(:func:`find_state_changepoint`), or for a recorded demonstration without
state channels the first frame at which the part has moved
:data:`GEOMETRIC_MARGIN` further from the target body than at the segment's
start (:func:`find_geometric_changepoint`). The state channels are those of
:mod:`doffsim.ppe.state`.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping

import numpy as np

from doffsim.errors import InvalidValueError
from doffsim.ppe.state import COLLAPSED_WITHIN, ON_BODY, STRAP_EXTENSION, TIE_RELEASED_PREFIX
from doffsim.validation import real_array, real_scalar

#: Geometric changepoint margin [m]: without PPE state channels, the part
#: counts as removed once its origin is this much further from the target
#: body's origin than at the segment's start (5 cm: well beyond the slack of a
#: worn item, well within the first second of pulling it off).
GEOMETRIC_MARGIN = 0.05
#: Shortest loss of contact with the person that counts as the item being off
#: [s]: a worn item sliding over the skin loses contact for a frame or two
#: (one or two 20 ms frames in the scripted goggles demonstration); 0.1 s is
#: 5 frames at 50 Hz, 3 at 30 Hz.
OFF_BODY_MIN_DURATION = 0.1
#: A strap has collapsed once it is shorter than this fraction of its length
#: at the segment's start (a drop of more than 50 %).
STRAP_DROP_FRACTION = 0.5
#: ... or once it is within this of its shortest length in the demonstration
#: [m] (the same 5 mm that :class:`doffsim.ppe.state.PpeStateReader` uses).
STRAP_COLLAPSED_WITHIN = COLLAPSED_WITHIN



def _first_true(flags: np.ndarray) -> int | None:
    hits = np.flatnonzero(flags)
    return int(hits[0]) if hits.size else None


def _channel(ppe_state: Mapping[str, object], name: str, n: int) -> np.ndarray:
    values = np.asarray(ppe_state[name])
    if values.ndim != 1 or values.shape[0] != n:
        raise InvalidValueError(
            f"ppe_state[{name!r}] must have shape ({n},) (one value per frame); got {values.shape}"
        )
    if values.dtype.kind not in "biuf":
        raise InvalidValueError(
            f"ppe_state[{name!r}] must hold booleans or numbers; got dtype {values.dtype}"
        )
    return values


def has_state_channels(ppe_state: Mapping[str, object]) -> bool:
    """Whether ``ppe_state`` has a channel :func:`find_state_changepoint` reads."""
    return any(
        name in (ON_BODY, STRAP_EXTENSION) or name.startswith(TIE_RELEASED_PREFIX)
        for name in ppe_state
    )


def _first_lasting(off: np.ndarray, times: np.ndarray, min_duration: float) -> int | None:
    """First frame of a run of True lasting ``min_duration`` [s] (to 1 ns) or reaching the end."""
    edges = np.flatnonzero(np.diff(np.concatenate(([0], off.astype(np.int8), [0]))))
    for start, stop in zip(edges[::2], edges[1::2], strict=True):  # runs [start, stop)
        if stop == off.size or times[stop] - times[start] >= min_duration - 1e-9:
            return int(start)
    return None


def find_state_changepoint(
    ppe_state: Mapping[str, object],
    times: object,
    frames: slice,
    min_off_duration: float = OFF_BODY_MIN_DURATION,
    person_ties: Collection[str] | None = None,
) -> int | None:
    """Finds the first frame of a segment at which the simulated PPE is no longer worn (eq. 6.1).

    The candidates, one per channel (the changepoint is the lowest, as in the
    thesis: "take the point with the lowest value"):

    * ``"on_body"``: the first frame of the first stretch of frames where it
      is False that lasts at least ``min_off_duration`` (from its first False
      frame to the next True one) or runs to the segment's end; shorter
      losses of contact are contact flicker of a worn item sliding over the
      skin, not "no contact with the body left". 0 if the item is already
      off the person when the segment starts;
    * ``"strap_extension"``: the first frame where the strap has collapsed:
      shorter than :data:`STRAP_DROP_FRACTION` of its (positive) length at
      the segment's start, or within :data:`STRAP_COLLAPSED_WITHIN` of its
      shortest length over the whole demonstration. The second test applies
      only when the strap starts the segment more than that above its
      shortest length (otherwise there is nothing to collapse, e.g. a
      demonstration that ends before the strap snaps back);
    * ``"tie_released:<name>"``: the first frame where a tie that was still
      holding at the segment's start is released (a tie released in an
      earlier segment is not a change of this one). Only the ties that
      fasten the item to the person count when ``person_ties`` names them:
      a coverall's sleeve seams tearing as the shell is lifted over the
      head do not take it off.

    Args:
        ppe_state: The demonstration's channels, each (n,) over the whole
            demonstration; other channels are ignored.
        times: The demonstration's frame times, (n,) [s].
        frames: The segment's frames (``segment.frames``).
        min_off_duration: Shortest loss of contact that counts [s], >= 0.
        person_ties: Names of the ties that fasten the item to the person
            (:func:`doffsim.ppe.person_ties`); None: every tie channel counts.

    Returns:
        The changepoint index within the segment, or None if no channel
        changes (or none of the channels above is present).

    Raises:
        InvalidValueError: If a channel read does not have one real or boolean
            value per frame, or for bad ``times`` or ``min_off_duration``.
    """
    t = real_array("times", times, "an array (n,) of frame times [s]")
    if t.ndim != 1:
        raise InvalidValueError(f"times must have shape (n,); got {t.shape}")
    shortest = real_scalar(
        "min_off_duration", min_off_duration, "a finite real number >= 0 [s]", minimum=0.0
    )
    if isinstance(person_ties, str):
        raise InvalidValueError(
            f"person_ties must be a collection of tie names, not the string {person_ties!r}"
        )
    n = t.shape[0]
    seg_times = t[frames]
    candidates: list[int] = []
    for name in ppe_state:
        if not (name in (ON_BODY, STRAP_EXTENSION) or name.startswith(TIE_RELEASED_PREFIX)):
            continue
        if (name.startswith(TIE_RELEASED_PREFIX) and person_ties is not None
                and name[len(TIE_RELEASED_PREFIX):] not in person_ties):
            continue
        values = _channel(ppe_state, name, n)
        seg = values[frames]
        if seg.size == 0:
            continue
        hit = None
        if name == ON_BODY:
            hit = _first_lasting(~seg.astype(bool), seg_times, shortest)
        elif name == STRAP_EXTENSION:
            ext = real_array(f"ppe_state[{name!r}]", seg, "strap lengths [m]")
            lowest = float(np.min(real_array(f"ppe_state[{name!r}]", values, "strap lengths")))
            collapsed = np.zeros(ext.shape, dtype=bool)
            if ext[0] > 0.0:
                collapsed |= ext < STRAP_DROP_FRACTION * ext[0]
            if ext[0] > lowest + STRAP_COLLAPSED_WITHIN:
                collapsed |= ext <= lowest + STRAP_COLLAPSED_WITHIN
            hit = _first_true(collapsed)
        else:
            released = seg.astype(bool)
            if not released[0]:
                hit = _first_true(released)
        if hit is not None:
            candidates.append(hit)
    return min(candidates) if candidates else None


def find_geometric_changepoint(distances: object, margin: float = GEOMETRIC_MARGIN) -> int | None:
    """Finds the first frame where the part has moved ``margin`` away from the body.

    The fallback of eq. 6.1 for recorded demonstrations, which carry no PPE
    state: the item counts as removed at the first frame whose part-to-body
    distance exceeds the distance at the segment's first frame by more than
    ``margin``.

    Args:
        distances: Distance between the part's and the target body's origins
            per frame of the segment, (n,) [m].
        margin: How much further than at the start counts as removed [m], > 0.

    Returns:
        The index within the segment, or None if the part never moves that far.

    Raises:
        InvalidValueError: For a bad array or margin.
    """
    d = real_array("distances", distances, "an array (n,) of distances [m]")
    if d.ndim != 1 or d.size == 0:
        raise InvalidValueError(f"distances must have shape (n,) with n >= 1; got {d.shape}")
    m = real_scalar("margin", margin, "a finite real number > 0 [m]", minimum=0.0, strict=True)
    return _first_true(d > d[0] + m)


def ties_opened_before(ppe_state: Mapping[str, object], frame: int) -> tuple[str, ...]:
    """The item's ties already released at a frame of a demonstration (sorted).

    Read from the ``tie_released:<name>`` state channels (a recorded
    demonstration without them has none): the ties the person opened before
    a segment that starts there, such as the coverall's zipper.
    """
    prefix = TIE_RELEASED_PREFIX
    return tuple(sorted(name[len(prefix):] for name, values in ppe_state.items()
                        if name.startswith(prefix) and bool(np.asarray(values)[frame])))
