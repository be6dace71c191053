"""Hands-to-face safety metric λ (thesis eqs. 4.1–4.2).

During doffing the contaminated outer surface of the PPE must stay away from
the face. For each frame ``f`` the face distance ``FD(f)`` is the smallest
distance between any face point and any hand point, and the metric sums how
far each frame intrudes into a safety margin ``ε_d``::

    λ = Σ_f max(ε_d − FD(f), 0)

λ is a sum over frames, not a time integral, so its value depends on the
sampling rate: the thesis samples at :data:`HANDS_TO_FACE_RATE_HZ` (30 Hz).
Use :func:`resample_uniform` to bring a series recorded at other times to that
rate before scoring it. In a scene, FD is measured between the face region's
surface and the hands' geometry (:mod:`doffsim.metrics.face_region`);
:func:`face_hand_distances` is eq. 4.1 on two given point clouds. Lower λ is
safer; λ = 0 means the hands never came within ``ε_d`` of the face.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.spatial.distance import cdist

from doffsim.errors import InvalidValueError
from doffsim.validation import real_array, real_scalar

HANDS_TO_FACE_RATE_HZ = 30.0
"""Frame rate [Hz] at which the thesis samples ``FD(f)``."""

DEFAULT_EPS_D = 0.1
"""Safety margin ε_d [m] of the thesis."""


class UniformSeries(NamedTuple):
    """A series resampled at a uniform rate.

    Attributes:
        times: Sample times [s], shape (m,), spaced ``1 / rate_hz`` apart and
            starting at the first input time.
        values: Linearly interpolated values, shape (m, ...) (the trailing
            shape of the input values).
    """

    times: np.ndarray
    values: np.ndarray


def face_hand_distances(face_points: object, hand_points: object) -> np.ndarray:
    """Computes the per-frame face distance ``FD(f)`` (thesis eq. 4.1).

    Args:
        face_points: Face points [m], shape (n_frames, n_face, 3).
        hand_points: Hand points [m], shape (n_frames, n_hand, 3), in the same
            frame of reference as ``face_points``.

    Returns:
        The smallest face-to-hand Euclidean distance of each frame [m], shape
        (n_frames,).

    Raises:
        InvalidValueError: If a point set is not a non-empty (n_frames, n, 3)
            array of finite values, or the two frame counts differ.
    """
    expected = "a non-empty array of shape (n_frames, n_points, 3) [m]"
    face = real_array("face_points", face_points, expected)
    hand = real_array("hand_points", hand_points, expected)
    for name, arr in (("face_points", face), ("hand_points", hand)):
        if arr.ndim != 3 or arr.shape[2] != 3 or 0 in arr.shape:
            raise InvalidValueError(f"{name} must be {expected}; got shape {arr.shape}")
    if face.shape[0] != hand.shape[0]:
        raise InvalidValueError(
            "face_points and hand_points must have the same number of frames; got "
            f"{face.shape[0]} and {hand.shape[0]}"
        )
    # One cdist per frame keeps memory at n_face·n_hand, not n_frames times that.
    return np.array([cdist(f, h).min() for f, h in zip(face, hand, strict=True)])


def hands_to_face_score(distances: object, eps_d: float = DEFAULT_EPS_D) -> float:
    """Computes the hands-to-face metric λ (thesis eq. 4.2).

    Args:
        distances: Per-frame face distances ``FD(f)`` [m], shape (n_frames,),
            sampled at :data:`HANDS_TO_FACE_RATE_HZ`. Signed distances are
            accepted: a negative value (hand inside the face, as MuJoCo's
            signed distances report penetration) counts as a deeper intrusion.
        eps_d: Safety margin ε_d [m], > 0.

    Returns:
        λ = Σ_f max(ε_d − FD(f), 0) [m·frame], ≥ 0; lower is safer.

    Raises:
        InvalidValueError: If ``distances`` is not a non-empty 1-D array of
            finite values, or ``eps_d`` is not a finite number > 0.
    """
    expected = "a non-empty 1-D array (n_frames,) of distances [m]"
    dist = real_array("distances", distances, expected)
    if dist.ndim != 1 or dist.size == 0:
        raise InvalidValueError(f"distances must be {expected}; got shape {dist.shape}")
    eps = real_scalar("eps_d", eps_d, "a finite real number > 0 [m]", minimum=0.0, strict=True)
    return float(np.maximum(eps - dist, 0.0).sum())


def resample_uniform(times: object, values: object, rate_hz: float) -> UniformSeries:
    """Resamples a series to a uniform rate by linear interpolation.

    The output starts at ``times[0]`` and holds every multiple of
    ``1 / rate_hz`` up to ``times[-1]`` (no extrapolation), e.g. to bring
    simulation samples to the 30 Hz of λ or the 60 Hz of the effort metric.

    Args:
        times: Sample times [s], shape (n,), strictly increasing, n ≥ 1.
        values: Samples, shape (n, ...); each trailing component is
            interpolated independently.
        rate_hz: Output rate [Hz], > 0.

    Returns:
        The resampled :class:`UniformSeries`.

    Raises:
        InvalidValueError: If ``times`` is not a non-empty, strictly
            increasing 1-D array of finite values, ``values`` does not have
            ``len(times)`` rows or holds non-finite values, or ``rate_hz`` is
            not a finite number > 0.
    """
    t_expected = "a non-empty, strictly increasing 1-D array (n,) of times [s]"
    t = real_array("times", times, t_expected)
    if t.ndim != 1 or t.size == 0:
        raise InvalidValueError(f"times must be {t_expected}; got shape {t.shape}")
    steps = np.diff(t)
    if (steps <= 0).any():
        i = int(np.argmax(steps <= 0))
        raise InvalidValueError(
            f"times must be {t_expected}; got times[{i}] = {t[i]} followed by "
            f"times[{i + 1}] = {t[i + 1]}"
        )
    v_expected = f"an array of shape ({t.size}, ...) with one row per time"
    v = real_array("values", values, v_expected)
    if v.ndim == 0 or v.shape[0] != t.size:
        raise InvalidValueError(f"values must be {v_expected}; got shape {v.shape}")
    rate = real_scalar(
        "rate_hz", rate_hz, "a finite real number > 0 [Hz]", minimum=0.0, strict=True
    )
    # The slack keeps the last sample when (t_end − t0)·rate is an integer that
    # rounding put just below itself; np.interp clamps the overshoot to values[-1].
    count = int(np.floor((t[-1] - t[0]) * rate + 1e-9)) + 1
    out_t = t[0] + np.arange(count) / rate
    flat = v.reshape(t.size, -1)
    out_v = np.column_stack([np.interp(out_t, t, col) for col in flat.T])
    return UniformSeries(out_t, out_v.reshape((count, *v.shape[1:])))
