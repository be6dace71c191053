"""A REBA cost with a gradient, for planning expected human motion (thesis eqs. 6.21–6.25).

REBA scores a posture with bands of each angle, so the score is constant on
boxes of posture space and gives an optimiser no gradient. The thesis
(section 6.0.5) replaces it, for planning, by the *region boundary distance*:
inside a region that does not have the lowest score, the cost is the
distance to the boundary of the best-scoring neighbouring region; inside an
optimal region it is 0. Following the cost downhill moves the posture toward
a lower REBA score.

Posture space. The field is built over some of the REBA angles
(:data:`COST_FIELD_DIMS`, in degrees, as :class:`~doffsim.ergonomics.reba.RebaPosture`
names them: trunk flexion, neck flexion, upper arm flexion, elbow (lower
arm) flexion, wrist flexion, knee flexion); every flag, load, coupling and
activity, and the angles not in the field, are held fixed by a *context*
posture. Scores are those of :func:`~doffsim.ergonomics.reba.reba` on the
posture after the neutral snapping of :mod:`doffsim.ergonomics.posture`
(trunk, neck and wrist flexion with ``|a| < neutral_tolerance_deg`` count as
0), so that the upright trunk band, a single angle in REBA, is the open
interval ``(−tol, tol)`` here and has a volume an optimiser can enter.

What the words mean here (the thesis' equations leave them loose):

* **Region**: a box of posture space, the product of one REBA band of each
  dimension (:func:`band_edges`; eq. 6.24's ``r_b``: the lower and upper
  bound of each dimension). Its score is the REBA score of any posture in it.
  Optimal regions are those with the lowest score over the field.
* **Neighbouring region**: a region reached by moving along one dimension
  only, in one direction, up to the first region whose score differs from
  the current one (regions of equal score along that line count as one
  subspace, as the thesis' constant-score subspaces do). It is a neighbour
  if its score is lower (eq. 6.22's ``E(r_b) < E(q)``). Because REBA's
  segment scores grow monotonically away from neutral, these are the
  regions one band nearer neutral in one dimension, or further where the
  nearer ones tie. Fig. 6.3's P4: of several neighbours the one with the
  lowest score is the target, whatever the distances; the cost is the
  distance to the nearest target when several share that score.
* **Distance**: the per-dimension distance [deg] from the posture to the
  neighbour's boundary, ``|q[k] − bound|`` in the one dimension ``k`` the
  neighbour differs in (eq. 6.23; dimensions in which the posture already
  lies within the neighbour's bounds do not count, Fig. 6.3's crosses).
* **Plateaus.** Where table saturation makes every single-dimension move
  keep the score although a lower score exists (e.g. high loads and
  activity), no such neighbour exists. The target is then the lowest-scoring
  of the lower-scoring regions fewest bands away (smallest sum of band steps
  over all dimensions), and the distance the Euclidean distance [deg] to
  that box, which for one dimension is the distance above.

Eq. 6.22's literal "0 otherwise" would make every region cost 0 (a region
always has some non-neighbour); it is read as "not a candidate".

Precomputation. The thesis precomputed the field. The field is exactly
determined by the band edges, which form a non-uniform rectilinear grid
(2430 cells for the six default dimensions), so :meth:`RebaCostField.build`
precomputes, per cell, its score and its target boxes, and evaluation finds
the cell with a binary search per dimension and takes the nearest target
box: exact, with no interpolation error. A uniform grid would not do: six
dimensions at 1° need ~10¹³ samples, and interpolating across a region
boundary blends the two sides' costs into a slope that points across the
boundary toward the worse region.

Gradient. ``gradient`` is the analytic gradient of the distance to the
nearest target box (a unit vector in degree space pointing away from that
boundary; 0 in optimal regions); ``method="finite_difference"`` gives eq.
6.25's one-coordinate-at-a-time perturbation (central differences of step
``ε_c``), which agrees inside a region and is meaningless within ``ε_c`` of a
region boundary, where the cost jumps.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from doffsim.ergonomics.posture import DEFAULT_NEUTRAL_TOLERANCE_DEG, SNAPPED_ANGLES
from doffsim.ergonomics.reba import RebaPosture, reba
from doffsim.errors import InvalidValueError, unknown_name
from doffsim.human import names
from doffsim.validation import real_array, real_scalar

COST_FIELD_DIMS = (
    "trunk_flexion",
    "neck_flexion",
    "upper_arm_flexion",
    "elbow_flexion",
    "wrist_flexion",
    "knee_flexion",
)
"""REBA angles [deg] the field can span (RebaPosture field names), the default order."""

GRADIENT_METHODS = ("analytic", "finite_difference")
"""Accepted values of ``RebaCostField.gradient(method=...)``."""

DEFAULT_FD_STEP_DEG = 1e-3
"""Default perturbation ε_c [deg] of the finite-difference gradient (eq. 6.25)."""

#: Margin [deg] beyond the outermost edge where an open-ended band is scored.
_OUTER_MARGIN_DEG = 10.0


def band_edges(
    dim: str, neutral_tolerance_deg: float = DEFAULT_NEUTRAL_TOLERANCE_DEG
) -> tuple[tuple[float, bool], ...]:
    """The REBA band edges of one dimension and which band each edge belongs to.

    Args:
        dim: One of :data:`COST_FIELD_DIMS`.
        neutral_tolerance_deg: Neutral tolerance [deg] of the snapped angles.

    Returns:
        ``((edge_deg, in_upper_band), ...)`` in increasing order: an angle
        equal to an edge lies in the band above it when ``in_upper_band``,
        else in the band below (as ``doffsim.ergonomics.reba`` closes its
        bands, and as snapping puts ``|a| < tol`` at 0).

    Raises:
        UnknownNameError: For a dimension not in :data:`COST_FIELD_DIMS`.
    """
    t = float(neutral_tolerance_deg)
    table = {
        "trunk_flexion": ((-20.0, True), (-t, False), (t, True), (20.0, False), (60.0, False)),
        "neck_flexion": ((-t, False), (20.0, False)),
        "upper_arm_flexion": ((-20.0, True), (20.0, False), (45.0, False), (90.0, False)),
        "elbow_flexion": ((60.0, True), (100.0, False)),
        "wrist_flexion": ((-15.0, True), (15.0, False)),
        "knee_flexion": ((30.0, True), (60.0, False)),
    }
    if dim not in table:
        raise unknown_name("cost field dimension", dim, COST_FIELD_DIMS)
    return table[dim]


def _representatives(edges: np.ndarray) -> np.ndarray:
    """One angle inside each band (midpoints; a margin beyond the outer edges)."""
    inner = 0.5 * (edges[:-1] + edges[1:])
    return np.concatenate([[edges[0] - _OUTER_MARGIN_DEG], inner, [edges[-1] + _OUTER_MARGIN_DEG]])


def _snapped(posture: RebaPosture, tol: float) -> RebaPosture:
    changes = {n: 0.0 for n in SNAPPED_ANGLES if abs(getattr(posture, n)) < tol}
    return replace(posture, **changes) if changes else posture


def _readonly(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class RebaCostField:
    """The smoothed REBA cost over some REBA angles (build with :meth:`build`).

    Attributes:
        dims: The angles spanned, names from :data:`COST_FIELD_DIMS`.
        context: The posture that fixes flags, task factors and the other angles.
        neutral_tolerance_deg: The neutral tolerance the scores use [deg].
        edges: Band edges [deg] per dimension.
        in_upper: Per edge, whether an angle on it lies in the band above.
        scores: REBA score of each region, shape (bands of dim 0, ..., bands of dim d−1).
        target_scores: Score of each region's target neighbour; equal to
            ``scores`` in optimal regions.
        optimal_score: The lowest score in the field.
    """

    dims: tuple[str, ...]
    context: RebaPosture
    neutral_tolerance_deg: float
    edges: tuple[np.ndarray, ...] = field(repr=False)
    in_upper: tuple[np.ndarray, ...] = field(repr=False)
    scores: np.ndarray = field(repr=False)
    target_scores: np.ndarray = field(repr=False)
    optimal_score: int
    # Target boxes per region: lower and upper bounds [deg], (regions, candidates, d),
    # and which candidates exist, (regions, candidates).
    _box_lo: np.ndarray = field(repr=False)
    _box_hi: np.ndarray = field(repr=False)
    _box_valid: np.ndarray = field(repr=False)

    @classmethod
    def build(
        cls,
        dims: Sequence[str] = COST_FIELD_DIMS,
        context: RebaPosture | None = None,
        neutral_tolerance_deg: float = DEFAULT_NEUTRAL_TOLERANCE_DEG,
    ) -> RebaCostField:
        """Precomputes the field: every region's score and target neighbours.

        Args:
            dims: The angles to span (distinct names from :data:`COST_FIELD_DIMS`).
            context: Flags, task factors and the angles outside ``dims``
                (default: the neutral ``RebaPosture()``); its values of
                ``dims`` are ignored.
            neutral_tolerance_deg: Neutral tolerance [deg], in [0, 20): use
                the posture extractor's (default 5°).

        Returns:
            The field.

        Raises:
            UnknownNameError: For an unknown dimension.
            InvalidValueError: For no or repeated dimensions, a context that is
                not a RebaPosture, or a tolerance outside [0, 20).
        """
        dims = (dims,) if isinstance(dims, str) else tuple(dims)
        for dim in dims:
            if dim not in COST_FIELD_DIMS:
                raise unknown_name("cost field dimension", dim, COST_FIELD_DIMS)
        if not dims or len(set(dims)) != len(dims):
            raise InvalidValueError(
                f"dims must be distinct names from {', '.join(COST_FIELD_DIMS)}; got {dims!r}"
            )
        context = RebaPosture() if context is None else context
        if not isinstance(context, RebaPosture):
            raise InvalidValueError(f"context must be a RebaPosture, got {type(context).__name__}")
        tol = real_scalar(
            "neutral_tolerance_deg",
            neutral_tolerance_deg,
            "a finite real number in [0, 20) [deg]",
            minimum=0.0,
        )
        if tol >= 20.0:
            raise InvalidValueError(
                f"neutral_tolerance_deg must be a finite real number in [0, 20) [deg]; got {tol}"
            )
        pairs = [band_edges(dim, tol) for dim in dims]
        edges = tuple(_readonly(np.array([e for e, _ in p])) for p in pairs)
        in_upper = tuple(_readonly(np.array([u for _, u in p])) for p in pairs)
        reps = [_representatives(e) for e in edges]
        shape = tuple(len(r) for r in reps)
        scores = np.empty(shape, dtype=np.int64)
        for index in itertools.product(*(range(n) for n in shape)):
            values = {
                dim: float(reps[k][j]) for k, (dim, j) in enumerate(zip(dims, index, strict=True))
            }
            scores[index] = reba(_snapped(replace(context, **values), tol)).score
        targets, target_scores = _targets(scores)
        lo, hi, valid = _boxes(targets, edges, shape)
        return cls(
            dims=dims,
            context=context,
            neutral_tolerance_deg=tol,
            edges=edges,
            in_upper=in_upper,
            scores=_readonly(scores),
            target_scores=_readonly(target_scores),
            optimal_score=int(scores.min()),
            _box_lo=_readonly(lo),
            _box_hi=_readonly(hi),
            _box_valid=_readonly(valid),
        )

    # Evaluation --------------------------------------------------------------------

    def vector(self, posture: RebaPosture) -> np.ndarray:
        """The field's angles [deg] of a RebaPosture, in ``dims`` order, shape (d,)."""
        if not isinstance(posture, RebaPosture):
            raise InvalidValueError(f"posture must be a RebaPosture, got {type(posture).__name__}")
        return np.array([getattr(posture, dim) for dim in self.dims])

    def _angles(self, angles: object) -> np.ndarray:
        d = len(self.dims)
        expected = f"an array (..., {d}) of angles [deg] in the order {self.dims}"
        q = real_array("angles", angles, expected)
        if q.ndim == 0 and d == 1:
            q = q.reshape(1)
        if q.ndim == 0 or q.shape[-1] != d:
            raise InvalidValueError(f"angles must be {expected}; got shape {q.shape}")
        return q

    def _regions(self, q: np.ndarray) -> np.ndarray:
        """Flat region index of each row of q (n, d)."""
        index = []
        for k, (e, upper) in enumerate(zip(self.edges, self.in_upper, strict=True)):
            x = q[:, k, None]
            index.append(np.where(upper, x >= e, x > e).sum(axis=1))
        return np.ravel_multi_index(tuple(index), self.scores.shape)

    def _nearest(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Distance to the nearest target box, and the closest point of that box."""
        region = self._regions(q)
        lo, hi, valid = self._box_lo[region], self._box_hi[region], self._box_valid[region]
        closest = np.clip(q[:, None, :], lo, hi)
        dist = np.where(valid, np.linalg.norm(q[:, None, :] - closest, axis=2), np.inf)
        best = dist.argmin(axis=1)
        rows = np.arange(q.shape[0])
        d = np.where(valid.any(axis=1), dist[rows, best], 0.0)
        return region, d, closest[rows, best]

    def cost(self, angles: object) -> float | np.ndarray:
        """The region boundary distance BS (eq. 6.21) [deg].

        Args:
            angles: Posture angles [deg] in ``dims`` order, shape (d,) or (..., d).

        Returns:
            The cost, ≥ 0 (0 in optimal regions): a float for one posture,
            else an array of shape (...).

        Raises:
            InvalidValueError: For non-finite angles or a wrong last axis.
        """
        q = self._angles(angles)
        _, dist, _ = self._nearest(q.reshape(-1, q.shape[-1]))
        out = dist.reshape(q.shape[:-1])
        return float(out) if out.ndim == 0 else out

    def gradient(
        self,
        angles: object,
        method: str = "analytic",
        step_deg: float = DEFAULT_FD_STEP_DEG,
    ) -> np.ndarray:
        """The gradient of :meth:`cost` with respect to the angles [deg/deg].

        Args:
            angles: Posture angles [deg], shape (d,) or (..., d).
            method: ``"analytic"`` (exact: unit vector away from the nearest
                target boundary, 0 in optimal regions) or
                ``"finite_difference"`` (eq. 6.25: each angle perturbed alone,
                central differences).
            step_deg: Perturbation ε_c [deg] of the finite differences, > 0.

        Returns:
            The gradient, the shape of ``angles``.

        Raises:
            InvalidValueError: For bad angles, method or step.
        """
        if method not in GRADIENT_METHODS:
            raise InvalidValueError(
                f"method must be one of {', '.join(GRADIENT_METHODS)}; got {method!r}"
            )
        q = self._angles(angles)
        flat = q.reshape(-1, q.shape[-1])
        if method == "finite_difference":
            eps = real_scalar("step_deg", step_deg, "a finite real number > 0 [deg]", 0.0, True)
            grad = np.empty_like(flat)
            for k in range(flat.shape[1]):
                step = np.zeros(flat.shape[1])
                step[k] = eps
                up = self._nearest(flat + step)[1]
                down = self._nearest(flat - step)[1]
                grad[:, k] = (up - down) / (2 * eps)
            return grad.reshape(q.shape)
        _, dist, closest = self._nearest(flat)
        safe = np.where(dist > 0, dist, 1.0)[:, None]
        grad = np.where(dist[:, None] > 0, (flat - closest) / safe, 0.0)
        return grad.reshape(q.shape)

    def region_score(self, angles: object) -> int | np.ndarray:
        """The REBA score of the region each posture lies in (shape (...) or an int)."""
        q = self._angles(angles)
        out = self.scores.reshape(-1)[self._regions(q.reshape(-1, q.shape[-1]))]
        out = out.reshape(q.shape[:-1])
        return int(out) if out.ndim == 0 else out

    def target_score(self, angles: object) -> int | np.ndarray:
        """The score of the region the cost leads toward (the region's own if optimal)."""
        q = self._angles(angles)
        out = self.target_scores.reshape(-1)[self._regions(q.reshape(-1, q.shape[-1]))]
        out = out.reshape(q.shape[:-1])
        return int(out) if out.ndim == 0 else out


def _targets(scores: np.ndarray) -> tuple[list[list[tuple[int, ...]]], np.ndarray]:
    """Per region (flat order): target region multi-indices, and the target score."""
    shape = scores.shape
    best = int(scores.min())
    all_index = np.array(list(itertools.product(*(range(n) for n in shape))))
    flat_scores = scores.reshape(-1)
    targets: list[list[tuple[int, ...]]] = []
    target_scores = scores.copy()
    for index in itertools.product(*(range(n) for n in shape)):
        s = int(scores[index])
        if s == best:
            targets.append([])
            continue
        found: list[tuple[int, int, tuple[int, ...]]] = []
        for k, n in enumerate(shape):
            for direction in (-1, 1):
                j = index[k] + direction
                while 0 <= j < n:
                    other = (*index[:k], j, *index[k + 1 :])
                    if scores[other] != s:
                        if scores[other] < s:
                            found.append((int(scores[other]), k, other))
                        break
                    j += direction
        if not found:  # plateau: lower-scoring regions fewest band steps away
            steps = np.abs(all_index - np.array(index)).sum(axis=1)
            lower = flat_scores < s
            nearest = steps[lower].min()
            for i in np.flatnonzero(lower & (steps == nearest)):
                found.append((int(flat_scores[i]), -1, tuple(int(v) for v in all_index[i])))
        target = min(f[0] for f in found)
        targets.append([f[2] for f in found if f[0] == target])
        target_scores[index] = target
    return targets, target_scores


def _boxes(
    targets: list[list[tuple[int, ...]]], edges: tuple[np.ndarray, ...], shape: tuple[int, ...]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Padded (regions, candidates, d) bounds of the target boxes and their mask."""
    d = len(shape)
    width = max(1, max(len(t) for t in targets))
    lo = np.full((len(targets), width, d), -np.inf)
    hi = np.full((len(targets), width, d), np.inf)
    valid = np.zeros((len(targets), width), dtype=bool)
    for r, boxes in enumerate(targets):
        for c, index in enumerate(boxes):
            valid[r, c] = True
            for k, j in enumerate(index):
                if j > 0:
                    lo[r, c, k] = edges[k][j - 1]
                if j < shape[k] - 1:
                    hi[r, c, k] = edges[k][j]
    return lo, hi, valid


def smoothed_reba_cost(
    angles: object,
    context: RebaPosture | None = None,
    dims: Sequence[str] = COST_FIELD_DIMS,
    neutral_tolerance_deg: float = DEFAULT_NEUTRAL_TOLERANCE_DEG,
) -> float | np.ndarray:
    """The region boundary distance of postures (builds the field, ~0.15 s, for this call).

    To score many batches of postures, build the field once
    (:meth:`RebaCostField.build`, or a run's
    :meth:`doffsim.context.RunContext.reba_cost_field`) and call its
    :meth:`~RebaCostField.cost`.

    Args:
        angles: Posture angles [deg] in ``dims`` order, shape (d,) or (..., d).
        context: Flags, task factors and angles outside ``dims`` (default neutral).
        dims: The angles given (default :data:`COST_FIELD_DIMS`).
        neutral_tolerance_deg: Neutral tolerance [deg].

    Returns:
        The cost [deg], ≥ 0, as :meth:`RebaCostField.cost`.

    Raises:
        InvalidValueError: For bad angles or options.
        UnknownNameError: For an unknown dimension.
    """
    dims = (dims,) if isinstance(dims, str) else tuple(dims)
    context = RebaPosture() if context is None else context
    if not isinstance(context, RebaPosture):
        raise InvalidValueError(f"context must be a RebaPosture, got {type(context).__name__}")
    tol = real_scalar(
        "neutral_tolerance_deg", neutral_tolerance_deg, "a finite real number in [0, 20) [deg]"
    )
    return RebaCostField.build(dims, context, tol).cost(angles)


# Angles of postures, vectorised (the field's inputs from body poses).


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def _angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    c = np.cross(a, b)
    return np.degrees(np.arctan2(np.linalg.norm(c, axis=-1), np.einsum("...i,...i->...", a, b)))


def reba_field_angles(poses: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The smoothed REBA cost's angles [deg] of postures, per arm, from body poses.

    The definitions of :class:`doffsim.ergonomics.posture.PostureExtractor`,
    vectorised over leading axes (candidates, frames).

    Args:
        poses: Body name (:data:`doffsim.human.names.BODIES`) -> world poses (..., 4, 4).

    Returns:
        Side -> angles (..., 6) in :data:`doffsim.ergonomics.cost_field.COST_FIELD_DIMS`
        order: trunk, neck, upper arm, elbow, wrist and knee flexion.
    """
    pelvis, torso, head = poses["pelvis"], poses["torso"], poses["head"]
    forward = pelvis[..., :3, 0].copy()
    forward[..., 2] = 0.0
    forward = _unit(forward)
    t = torso[..., :3, 2]
    trunk = np.degrees(np.arctan2(np.einsum("...i,...i->...", t, forward), t[..., 2]))
    R_torso = torso[..., :3, :3]
    neck_rel = np.swapaxes(R_torso, -1, -2) @ head[..., :3, :3]
    neck = np.degrees(np.arctan2(neck_rel[..., 0, 2], neck_rel[..., 2, 2]))
    knee = np.maximum(*[
        _angle_between(poses[f"{side}_shank"][..., :3, 3] - poses[f"{side}_thigh"][..., :3, 3],
                       poses[f"{side}_foot"][..., :3, 3] - poses[f"{side}_shank"][..., :3, 3])
        for side in names.SIDES])
    out = {}
    for side, s in (("left", 1.0), ("right", -1.0)):
        upper, fore, hand = (poses[f"{side}_{b}"] for b in ("upper_arm", "forearm", "hand"))
        u = _unit(fore[..., :3, 3] - upper[..., :3, 3])
        w = _unit(hand[..., :3, 3] - fore[..., :3, 3])
        u_t = np.einsum("...ji,...j->...i", R_torso, u)
        flexion = np.degrees(np.arctan2(u_t[..., 0], -u_t[..., 2]))
        h_f = np.einsum("...ji,...j->...i", fore[..., :3, :3], -hand[..., :3, 2])
        wrist = np.degrees(np.arctan2(-s * h_f[..., 1], -h_f[..., 2]))
        out[side] = np.stack([trunk, neck, flexion, _angle_between(u, w), wrist, knee], axis=-1)
    return out
