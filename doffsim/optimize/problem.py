"""The shooting problem: a nominal trajectory, its offset spline, bounds and a batched cost.

A :class:`ShootingProblem` is what the shooting optimiser
(:func:`doffsim.optimize.solve_cem`) searches: candidate trajectories are the
nominal trajectory plus a smooth offset (:class:`~doffsim.optimize.OffsetSpline`)
of a parameter vector θ, clipped to per-dimension bounds, and each candidate is
scored by a caller-supplied, *batched* cost function (the transfer and support
pipelines supply MuJoCo-rollout-based ones, see
:class:`~doffsim.optimize.RolloutEvaluator`). The problem object only holds
that function; build (:func:`build_problem`) and solve are separate.

Cost function contract
    ``cost_fn(trajectories)`` receives a read-only array
    ``(batch, n_frames, dim)`` and returns the *raw, unweighted* cost terms:
    a mapping ``name -> (batch,)`` array (or one ``(batch,)`` array, which is
    the single term ``"cost"``). :meth:`ShootingProblem.cost` checks the
    shapes and names, weights the terms and sums them.

Non-finite costs
    A candidate whose weighted total is not finite -- any term NaN or ±inf,
    or ``0 · inf`` -- gets the total ``+inf``: it is never better than a
    finite candidate, so the optimiser never picks it while a finite one
    exists. Its raw terms are reported as returned (NaN stays NaN), so the
    caller can see what failed.

Bounds
    Trajectory values are **clipped** to ``[lower, upper]`` per dimension
    (e.g. joint limits) after the offset is added. The nominal trajectory must
    lie inside the bounds, so the anchor frames (zero offset) stay exactly on
    the nominal. Clipping makes the cost flat beyond a bound; with
    ``bound_weight > 0`` the problem also adds a term ``"bound_excess"``, the
    squared amount clipped away summed over frames and dimensions [units²],
    which pulls θ back towards the feasible region without changing any
    feasible trajectory's cost.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from doffsim.errors import InvalidValueError
from doffsim.optimize.spline import OffsetSpline
from doffsim.validation import FrozenMap, real_array, real_scalar

#: Name of the problem's own bound penalty term (only with ``bound_weight > 0``).
BOUND_TERM = "bound_excess"

#: Default initial sampling std: this fraction of the bound range per dimension.
DEFAULT_STD_FRACTION = 0.1

CostFunction = Callable[[np.ndarray], "Mapping[str, np.ndarray] | np.ndarray"]


class CostTerms(NamedTuple):
    """Costs of a batch of candidate trajectories.

    Attributes:
        total: Weighted sum of the terms (batch,); ``+inf`` where it is not
            finite (see the module docstring).
        terms: Raw, unweighted terms, name -> (batch,) array, in the order the
            cost function returned them (plus ``"bound_excess"`` if enabled).
    """

    total: np.ndarray
    terms: Mapping[str, np.ndarray]


@dataclass(frozen=True, eq=False)
class ShootingProblem:
    """A trajectory-offset search problem with a batched cost (build with :func:`build_problem`).

    Attributes:
        nominal: Nominal trajectory (n_frames, dim), read-only, inside the bounds.
        spline: The offset parameterisation; θ has ``spline.n_params`` entries.
        lower: Lower bound per dimension (dim,); ``-inf`` for none.
        upper: Upper bound per dimension (dim,); ``+inf`` for none.
        std: Initial sampling standard deviation per parameter (n_params,) > 0,
            in trajectory units (θ are offsets at the knots).
        initial_theta: Starting parameters (n_params,) (zeros: the nominal).
        cost_fn: The caller's batched cost function (module docstring).
        weights: Weight per term name (>= 0); ``None`` weights every term 1.
        bound_weight: Weight of the ``"bound_excess"`` penalty (0: clip only).
    """

    nominal: np.ndarray
    spline: OffsetSpline
    lower: np.ndarray
    upper: np.ndarray
    std: np.ndarray
    initial_theta: np.ndarray
    cost_fn: CostFunction
    weights: Mapping[str, float] | None
    bound_weight: float
    _lower_flat: np.ndarray = field(init=False, repr=False)
    _upper_flat: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        # Bounds tiled over the frames: clipping a (batch, n_frames * dim) view
        # against them is several times faster than broadcasting over a short
        # last axis.
        shape = (self.spline.n_frames, self.spline.dim)
        object.__setattr__(self, "_lower_flat", np.broadcast_to(self.lower, shape).ravel())
        object.__setattr__(self, "_upper_flat", np.broadcast_to(self.upper, shape).ravel())

    def _clip(self, raw: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        flat = raw.reshape(*raw.shape[:-2], -1)
        target = None if out is None else out.reshape(flat.shape)
        return np.clip(flat, self._lower_flat, self._upper_flat, out=target).reshape(raw.shape)

    @property
    def n_params(self) -> int:
        """Length of θ."""
        return self.spline.n_params

    @property
    def n_frames(self) -> int:
        """Frames per trajectory."""
        return self.spline.n_frames

    @property
    def dim(self) -> int:
        """Dimensions per frame."""
        return self.spline.dim

    def _theta(self, theta: object) -> np.ndarray:
        theta = np.asarray(theta, dtype=np.float64)
        if theta.ndim not in (1, 2) or theta.shape[-1] != self.n_params:
            raise InvalidValueError(
                f"theta must have shape ({self.n_params},) or (batch, {self.n_params}); "
                f"got {theta.shape}"
            )
        return theta

    def _unclipped(self, theta: np.ndarray) -> np.ndarray:
        out = self.spline.offsets(theta)  # a fresh array
        with np.errstate(over="ignore", invalid="ignore"):
            out += self.nominal
        return out

    def trajectory(self, theta: object) -> np.ndarray:
        """Maps parameters to trajectories: nominal + offsets, clipped to the bounds.

        Args:
            theta: (n_params,) or (batch, n_params).

        Returns:
            (n_frames, dim) or (batch, n_frames, dim).
        """
        raw = self._unclipped(self._theta(theta))
        return self._clip(raw, out=raw)

    def cost(self, trajectories: object) -> CostTerms:
        """Scores a batch of trajectories with the cost function and the weights.

        Args:
            trajectories: (batch, n_frames, dim).

        Returns:
            The weighted totals and the raw terms.

        Raises:
            InvalidValueError: ``trajectories`` has the wrong shape, or the
                cost function returned a term of the wrong shape, a term name
                without a weight, or misses a weighted term.
        """
        traj = np.asarray(trajectories, dtype=np.float64)
        if traj.ndim != 3 or traj.shape[1:] != (self.n_frames, self.dim):
            raise InvalidValueError(
                f"trajectories must have shape (batch, {self.n_frames}, {self.dim}); "
                f"got {traj.shape}"
            )
        return self._score(traj, {})

    def evaluate(self, theta: object) -> tuple[np.ndarray, CostTerms]:
        """Builds and scores the trajectories of a batch of parameters.

        Args:
            theta: (batch, n_params).

        Returns:
            The trajectories (batch, n_frames, dim) and their costs (with the
            ``"bound_excess"`` term when ``bound_weight > 0``).
        """
        theta = self._theta(theta)
        if theta.ndim != 2:
            raise InvalidValueError(
                f"theta must have shape (batch, {self.n_params}); got {theta.shape}"
            )
        raw = self._unclipped(theta)
        if self.bound_weight == 0:
            traj = self._clip(raw, out=raw)
            return traj, self._score(traj, {})
        traj = self._clip(raw)
        with np.errstate(over="ignore", invalid="ignore"):
            excess = np.sum((raw - traj) ** 2, axis=(1, 2))
        return traj, self._score(traj, {BOUND_TERM: excess})

    def _score(self, traj: np.ndarray, extra: dict[str, np.ndarray]) -> CostTerms:
        batch = traj.shape[0]
        view = traj.view()
        view.flags.writeable = False
        returned = self.cost_fn(view)
        if isinstance(returned, Mapping):
            raw_terms = dict(returned)
        elif isinstance(returned, np.ndarray):
            raw_terms = {"cost": returned}
        else:
            raise InvalidValueError(
                "the cost function must return a mapping name -> (batch,) array or one "
                f"(batch,) array; got {type(returned).__name__}"
            )
        if not raw_terms:
            raise InvalidValueError("the cost function returned no cost terms")
        terms: dict[str, np.ndarray] = {}
        for name, value in raw_terms.items():
            arr = np.asarray(value)
            if arr.dtype.kind not in "biuf":
                raise InvalidValueError(
                    f"cost term {name!r} must be real numbers; got dtype {arr.dtype}"
                )
            if arr.shape != (batch,):
                raise InvalidValueError(
                    f"cost term {name!r} must have shape ({batch},) (one value per candidate); "
                    f"got {arr.shape}"
                )
            terms[str(name)] = arr.astype(np.float64)
        if self.weights is not None:
            missing = sorted(set(self.weights) - set(terms))
            unknown = sorted(set(terms) - set(self.weights))
            if missing or unknown:
                raise InvalidValueError(
                    f"the cost function's terms {sorted(terms)} do not match the weighted terms "
                    f"{sorted(self.weights)} (missing: {missing}, without a weight: {unknown})"
                )
        for name, value in extra.items():
            if name in terms:
                raise InvalidValueError(
                    f"cost term name {name!r} is reserved for the problem's bound penalty"
                )
            terms[name] = value
        total = np.zeros(batch)
        with np.errstate(over="ignore", invalid="ignore"):
            for name, value in terms.items():
                weight = (
                    self.bound_weight
                    if name in extra
                    else (1.0 if self.weights is None else self.weights[name])
                )
                total += weight * value
        total[~np.isfinite(total)] = np.inf
        return CostTerms(total, FrozenMap(terms))


def _per_dim(name: str, value: object, dim: int, default: float) -> np.ndarray:
    if value is None:
        return np.full(dim, default)
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        arr = np.full(dim, float(arr))
    if arr.shape != (dim,) or np.isnan(arr).any():
        raise InvalidValueError(
            f"{name} must be a number or an array ({dim},) (one per dimension); "
            f"got {np.asarray(value).tolist()}"
        )
    return arr


def build_problem(
    nominal: object,
    spline: OffsetSpline,
    cost_fn: CostFunction,
    *,
    weights: Mapping[str, float] | None = None,
    lower: object = None,
    upper: object = None,
    std: object = None,
    initial_theta: object = None,
    bound_weight: float = 0.0,
) -> ShootingProblem:
    """Builds a :class:`ShootingProblem` and checks its parts.

    Args:
        nominal: Nominal trajectory (n_frames, dim), e.g. joint angles [rad]
            per frame from differential IK; must lie inside the bounds.
        spline: Offset parameterisation with the same ``n_frames`` and ``dim``.
        cost_fn: Batched cost function ``(batch, n_frames, dim) -> {name: (batch,)}``
            (see the module docstring).
        weights: Weight (finite, >= 0) per term name; every term the cost
            function returns must have one and vice versa. ``None``: every
            term weighs 1.
        lower: Lower bound per dimension, a number or (dim,); ``None``: none.
        upper: Upper bound per dimension, a number or (dim,); ``None``: none.
        std: Initial sampling std, > 0: a number, (dim,) (repeated over the
            knots) or (n_params,). ``None``: 10 % of ``upper - lower`` per
            dimension (needs finite bounds).
        initial_theta: Starting parameters (n_params,); ``None``: zeros.
        bound_weight: Weight (>= 0) of the ``"bound_excess"`` penalty.

    Returns:
        The problem.

    Raises:
        InvalidValueError: A shape, a bound, a weight or the std is invalid,
            or the nominal leaves the bounds.
    """
    if not isinstance(spline, OffsetSpline):
        raise InvalidValueError(f"spline must be an OffsetSpline; got {type(spline).__name__}")
    if not callable(cost_fn):
        raise InvalidValueError(f"cost_fn must be callable; got {cost_fn!r}")
    shape = (spline.n_frames, spline.dim)
    nom = real_array("nominal", nominal, f"an array {shape} (n_frames, dim)")
    if nom.shape != shape:
        raise InvalidValueError(
            f"nominal must have the spline's shape {shape} (n_frames, dim); got {nom.shape}"
        )
    lo = _per_dim("lower", lower, spline.dim, -np.inf)
    hi = _per_dim("upper", upper, spline.dim, np.inf)
    if np.any(lo > hi) or np.any(lo == np.inf) or np.any(hi == -np.inf):
        raise InvalidValueError(
            f"bounds must satisfy lower <= upper with lower < inf and upper > -inf; "
            f"got lower={lo.tolist()}, upper={hi.tolist()}"
        )
    outside = (nom < lo) | (nom > hi)
    if outside.any():
        t, d = (int(i) for i in np.argwhere(outside)[0])
        raise InvalidValueError(
            f"nominal[{t}, {d}] = {nom[t, d]} is outside the bounds [{lo[d]}, {hi[d]}]; "
            "clip the nominal trajectory to the bounds first"
        )
    n_params = spline.n_params
    if std is None:
        span = hi - lo
        if not np.all(np.isfinite(span)) or np.any(span <= 0):
            raise InvalidValueError(
                "std must be given when a dimension has no finite, non-empty bound range; "
                f"got lower={lo.tolist()}, upper={hi.tolist()}"
            )
        sd = np.tile(DEFAULT_STD_FRACTION * span, spline.n_knots)
    else:
        sd = np.asarray(std, dtype=np.float64)
        if sd.ndim == 0:
            sd = np.full(n_params, float(sd))
        elif sd.shape == (spline.dim,):
            sd = np.tile(sd, spline.n_knots)
        if sd.shape != (n_params,):
            raise InvalidValueError(
                f"std must be a number, ({spline.dim},) or ({n_params},); got shape {sd.shape}"
            )
    if not np.all(np.isfinite(sd)) or np.any(sd <= 0):
        raise InvalidValueError(f"std must be finite and > 0; got {sd.tolist()}")
    if initial_theta is None:
        theta0 = np.zeros(n_params)
    else:
        theta0 = real_array("initial_theta", initial_theta, f"an array ({n_params},)")
        if theta0.shape != (n_params,):
            raise InvalidValueError(
                f"initial_theta must have shape ({n_params},); got {theta0.shape}"
            )
    if weights is not None:
        if not isinstance(weights, Mapping) or not weights:
            raise InvalidValueError(
                f"weights must be a non-empty mapping name -> weight; got {weights!r}"
            )
        weights = FrozenMap(
            {
                str(k): real_scalar(f"weight of {k!r}", v, "a finite number >= 0", minimum=0.0)
                for k, v in weights.items()
            }
        )
    bw = real_scalar("bound_weight", bound_weight, "a finite number >= 0", minimum=0.0)
    arrays = [nom.copy(), lo, hi, sd, theta0.copy()]
    for a in arrays:
        a.flags.writeable = False
    nom, lo, hi, sd, theta0 = arrays
    return ShootingProblem(
        nominal=nom,
        spline=spline,
        lower=lo,
        upper=hi,
        std=sd,
        initial_theta=theta0,
        cost_fn=cost_fn,
        weights=weights,
        bound_weight=bw,
    )
