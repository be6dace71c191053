"""Critical points of a phase's PPE path (thesis eqs. 6.2–6.9, with DESIGN.md's sign fix).

The phase's endpoints plus the interior frames at which the PPE part's
world path turns by more than ``eps_a`` or its velocity changes by more
than ``eps_v``, one frame per run of consecutive such frames.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from doffsim.errors import InvalidValueError
from doffsim.metrics.deviation import turning_angles
from doffsim.validation import real_array, real_scalar

#: Default direction-change threshold ε_a [rad]: 30°. A hand pulling a strap
#: back and then lifting it over the head turns by 60–90° at the corner;
#: frame-to-frame jitter of a smooth scripted or tracked path stays well
#: under 30° once steps shorter than :data:`MIN_STEP` are ignored.
EPS_A = math.radians(30.0)
#: Default speed-change threshold ε_v [m/s]: 0.05 m/s, a tenth of a typical
#: doffing hand speed (~0.5 m/s), so starts, stops and sudden accelerations
#: fire but the smooth speed profile of a reaching motion sampled at 30 Hz or
#: faster does not.
EPS_V = 0.05
#: Default shortest step that has a direction [m]: 1 mm. Where both steps
#: around a frame are at most this long the PPE is at rest and the frame is
#: never critical; a turning angle needs both steps longer than this.
MIN_STEP = 1e-3


class CriticalPoints(NamedTuple):
    """Critical-point indices of the two phases of a segment (within the segment).

    Attributes:
        removal: Sorted indices in ``0 … changepoint``, both ends included, (r,).
        placement: Sorted indices in ``changepoint … n_seg − 1``, both ends
            included, (p,).
    """

    removal: np.ndarray
    placement: np.ndarray

    def all(self) -> np.ndarray:
        """The union of both phases' critical points, sorted, without repeats."""
        return np.union1d(self.removal, self.placement)



def find_critical_points(
    points: object,
    times: object,
    eps_a: float = EPS_A,
    eps_v: float = EPS_V,
    min_step: float = MIN_STEP,
    merge_runs: bool = True,
) -> np.ndarray:
    """Finds the critical points of a path (thesis eqs. 6.2–6.9, with DESIGN.md's fix).

    With ``x_prev = p_i − p_{i−1}``, ``x_next = p_{i+1} − p_i``,
    ``v_prev = x_prev / Δt_{i−1}`` and ``v_next = x_next / Δt_i``, interior point
    ``i`` is critical when

    * its turning angle ``ψ_i`` (eqs. 6.2–6.5, from
      :func:`doffsim.metrics.deviation.turning_angles`) exceeds ``eps_a``;
      the angle is taken only where both steps are longer than ``min_step``
      (a point at rest has no direction), or
    * its velocity change ``‖v_next − v_prev‖`` exceeds ``eps_v`` (eq. 6.8
      with ">": the text's "<" is a typo); taken only where at least one of
      the two steps is longer than ``min_step``, so that noise at rest does
      not fire while a stop or a start does.

    The endpoints ``0`` and ``n − 1`` are always critical. Only the
    translational velocity is used (the thesis' equations do not define the
    angular test its text mentions).

    With ``merge_runs`` (the default), consecutive interior frames that all
    fire are one event and only the frame with the largest excess,
    ``max(ψ_i / eps_a, ‖Δv_i‖ / eps_v)`` over the tests it passes, is kept
    (the first on ties). The per-frame speed change of a brisk motion
    exceeds ``eps_v`` on many successive frames (``‖Δv‖ ≈ a·Δt``); without the
    merge every one of them would become a pose constraint.

    Args:
        points: Path positions, (n, d) with n >= 1 [m].
        times: Their times, strictly increasing, (n,) [s].
        eps_a: Direction-change threshold [rad], >= 0.
        eps_v: Speed-change threshold [m/s], >= 0.
        min_step: Steps at most this long count as rest [m], >= 0.
        merge_runs: Keep one frame per run of consecutive critical frames.

    Returns:
        The sorted critical indices, (c,) int.

    Raises:
        InvalidValueError: For bad shapes, non-increasing times or thresholds.
    """
    p = real_array("points", points, "an array (n, d) of positions [m]")
    t = real_array("times", times, "an array (n,) of times [s]")
    if p.ndim != 2 or p.shape[0] == 0 or t.shape != (p.shape[0],):
        raise InvalidValueError(
            f"points (n, d) with n >= 1 and times (n,) must agree; got {p.shape} and {t.shape}"
        )
    a = real_scalar("eps_a", eps_a, "a finite real number >= 0 [rad]", minimum=0.0)
    v = real_scalar("eps_v", eps_v, "a finite real number >= 0 [m/s]", minimum=0.0)
    step_min = real_scalar("min_step", min_step, "a finite real number >= 0 [m]", minimum=0.0)
    dt = np.diff(t)
    if (dt <= 0).any():
        k = int(np.flatnonzero(dt <= 0)[0])
        raise InvalidValueError(
            f"times must be strictly increasing; times[{k + 1}] = {t[k + 1]} <= times[{k}] = {t[k]}"
        )
    n = p.shape[0]
    if n < 3:
        return np.arange(n)
    steps = np.diff(p, axis=0)
    moved = np.linalg.norm(steps, axis=1) > step_min
    velocity = steps / dt[:, None]
    psi = turning_angles(p, step_min)
    dv = np.linalg.norm(velocity[1:] - velocity[:-1], axis=1)
    turned = psi > a
    sped = (dv > v) & (moved[:-1] | moved[1:])
    fired = turned | sped
    if merge_runs:
        tiny = np.finfo(np.float64).tiny
        excess = np.maximum(
            np.where(turned, psi / max(a, tiny), 0.0), np.where(sped, dv / max(v, tiny), 0.0)
        )
        edges = np.flatnonzero(np.diff(np.concatenate(([0], fired.astype(np.int8), [0]))))
        interior = np.array(
            [
                lo + int(np.argmax(excess[lo:hi]))
                for lo, hi in zip(edges[::2], edges[1::2], strict=True)
            ],
            dtype=np.int64,
        )
    else:
        interior = np.flatnonzero(fired)
    return np.concatenate(([0], interior + 1, [n - 1])).astype(np.int64)
