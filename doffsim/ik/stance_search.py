"""Where should the person stand? The transfer pipeline's stance search (thesis §5, eq. 5.10).

The transfer motion of a manipulation phase (``ProcessedSegment.T_transfer``,
eq. 5.8) is the PPE part's world path with the body held still, recorded
with the person at the demonstration's stance. Letting the robot carry it
instead, the person may stand anywhere in front of the robot: moving the
stance frame moves the whole path rigidly with it. This module searches a
grid of stances ``(x, y, θ)`` (the person's stance frame in the robot base
frame, :class:`doffsim.stance.Stance`) for those at which the robot can
follow the path.

Build (:func:`transfer_targets`, :class:`StanceGrid`,
:func:`doffsim.ik.reachability.build_reachability_map`) is separate from solve
(:func:`search_stances`):

1. **Targets.** :func:`transfer_targets` turns the transfer motion into tool
   targets per arm in the *demonstration's stance frame*:
   ``T_stance_tool,i = T_world_stance(demo)⁻¹ · T_transfer,i · T_part_site``,
   where the site is the grasp site the arm holds (:data:`ROBOT_GRASP_SITES`)
   and the tool frame (the site ``<arm>_gripper``, z = approach) is put on
   the site frame (z into the part), so the tool approaches along the site's
   z axis; the roll about it is the site's.
2. **Displacement** (eq. 5.10 with ``T_disp`` the new stance):
   ``T_world_tool,i = T_world_stance(new) · T_stance_tool,i``
   (:func:`world_targets`).
3. **Pruning.** The reachability map (:mod:`doffsim.ik.reachability`) rejects
   stances at which some waypoint lies in a cell no joint sample reached
   (it is dilated to be conservative: it lets through what exact IK might
   solve, and rejects what it cannot).
4. **Exact IK** (:class:`doffsim.ik.arm.ArmIK`: mink, joint, velocity and
   self-collision limits, 1 mm / 0.01 rad) on the survivors: the first
   waypoint from Baxter's home pose, each next one warm-started from the
   previous solution; a stance fails at its first waypoint without a
   solution (and, for two arms, at the first arm that fails). A stance is
   **feasible** when every waypoint of every arm the task uses converges.
   With many stances (:data:`BATCH_MIN_STANCES`) :func:`search_stances`
   tracks all the surviving stances' chains at once
   (:class:`doffsim.ik.batch.BatchArmIK`: the same iterations, the QPs solved
   side by side; equal to ArmIK's solves up to rounding, see that module);
   the brute force solves them one by one with ArmIK.
   ArmIK is local: from home it misses some reachable first waypoints (an
   arm stuck at a joint limit). ``extra_seeds=k`` retries a failed chain
   from the k configurations of a fixed seed library whose tool poses are
   nearest the first waypoint (:func:`seed_library`); the default is home
   only, as in the brute force unless told otherwise.
5. **Closest fit.** Only when *no* stance is feasible (the thesis): every
   stance whose first and last waypoints both have exact IK solutions from
   home (or a seed, for every arm; the map prunes these checks too) gets a
   closest-fit trajectory by damped least-squares IK
   (``q ← q + Jᵀ(JJᵀ + λ²I)⁻¹ e``, :data:`DLS_DAMPING`, up to
   :data:`DLS_ITERATIONS` per waypoint, warm-started along the path from
   the exact first-waypoint solution, joint limits by clipping with joint
   clamping), status ``"closest_fit"`` (infeasible), batched over stances
   on the vectorised kinematics of :mod:`doffsim.ik.reachability`.
6. **Choice.** Among feasible stances the highest score: the mean Yoshikawa
   manipulability ``sqrt(det(J Jᵀ))`` (6×7 tool Jacobian) along the
   trajectory, summed over the arms (DESIGN.md, eqs. 6.13/6.14 per
   waypoint); ties within :data:`SCORE_TIE` go to the stance nearest the
   reference (demo) stance (planar distance, then |Δθ|). Without feasible
   stances, the closest-fit stance with the smallest worst position error.
   The planner may re-rank: every feasible stance keeps its trajectory.

:func:`search_stances_brute_force` runs the same exact IK at every stance
without the map; it is the reference the map-pruned search must agree with.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from doffsim.errors import InvalidValueError, unknown_name
from doffsim.ik.arm import ArmIK, IkResult
from doffsim.ik.batch import BatchArmIK
from doffsim.ik.closest_fit import ArmTrajectory, closest_fit
from doffsim.ik.reachability import (
    ArmKinematics,
    ReachabilityMap,
    arm_kinematics,
    build_reachability_map,
)
from doffsim.ik.stance_grid import StanceGrid
from doffsim.ik.stance_targets import _check_targets, world_targets
from doffsim.metrics.manipulability import manipulability_sum
from doffsim.robot.baxter import check_tools
from doffsim.stance import DEMO_STANCE, Stance
from doffsim.validation import FrozenMap, frozen

FEASIBLE = "feasible"
CLOSEST_FIT = "closest_fit"
UNREACHABLE = "unreachable"
STATUSES = (FEASIBLE, CLOSEST_FIT, UNREACHABLE)

#: Exact IK budget for the first waypoint (from home) and for each tracked
#: waypoint (warm-started; 100 iterations move a shoulder joint 1.5 rad under
#: ArmIK's velocity limit, far more than one waypoint step needs).
MAX_ITERATIONS = 300
TRACKING_ITERATIONS = 100
#: Seed library for ``extra_seeds`` (:func:`seed_library`): its size and RNG
#: seed, and the weight of the approach-axis angle against the position
#: distance when picking the seeds nearest a waypoint [m/rad].
SEED_LIBRARY_SIZE = 256
SEED_LIBRARY_SEED = 0
SEED_ANGLE_WEIGHT = 0.2
#: search_stances tracks the chains of this many stances or more at once
#: (doffsim.ik.batch), fewer one after the other. Batching pays with many
#: chains: the goggles removal on the full default grid (950 stances past the
#: map, benchmarks/stance_search.py) took 18 s batched against 39 s one by
#: one, while on the planner's 90-stance grid the batched search took 3.0 s
#: against the brute force's 4.1 s for the goggles and 4.6 s against 3.8 s
#: for the apron, map pruning included.
BATCH_MIN_STANCES = 200
#: Relative score difference below which two stances tie.
SCORE_TIE = 1e-9


# --------------------------------------------------------------------------
# Results.


@dataclass(frozen=True)
class StanceSearchResult:
    """The outcome of a stance search; per-stance arrays follow ``grid.stances``.

    Attributes:
        grid: The grid searched.
        arms: The arms the task uses.
        status: ``"feasible"``, ``"closest_fit"`` or ``"unreachable"`` per stance, (m,).
        feasible: Whether any stance is feasible (else the closest fits are
            the output, flagged infeasible).
        first_failure: First waypoint found without a solution (by the map
            or exact IK), −1 where every waypoint was solved, (m,).
        pruned: The map rejected at least one waypoint, so no exact IK
            ran along the trajectory (only, when closest fits are sought,
            at its first and last waypoints), (m,) bool.
        position_error: Worst tool-to-target distance over the waypoints
            solved (all of them for feasible and closest-fit stances; up to
            the failure otherwise), NaN where no IK ran, (m,) [m].
        rotation_error: Same for the angle, (m,) [rad].
        score: Mean manipulability along the trajectory summed over arms,
            for feasible and closest-fit stances, NaN otherwise, (m,).
        trajectories: Stance index -> arm -> :class:`ArmTrajectory`, for the
            feasible and closest-fit stances.
        chosen: Index of the chosen stance (see the module docstring), or
            None when no stance is feasible or a closest fit.
        ik_solves: Exact IK problems solved.
        ik_iterations: Exact IK iterations run (the search's cost).
    """

    grid: StanceGrid
    arms: tuple[str, ...]
    status: np.ndarray
    feasible: bool
    first_failure: np.ndarray
    pruned: np.ndarray
    position_error: np.ndarray
    rotation_error: np.ndarray
    score: np.ndarray
    trajectories: Mapping[int, Mapping[str, ArmTrajectory]]
    chosen: int | None
    ik_solves: int
    ik_iterations: int

    @property
    def chosen_stance(self) -> Stance | None:
        """The chosen stance, or None."""
        return None if self.chosen is None else self.grid.stance(self.chosen)

    def indices(self, status: str) -> np.ndarray:
        """Indices of the stances with one status."""
        if status not in STATUSES:
            raise unknown_name("status", status, STATUSES)
        return np.flatnonzero(self.status == status)


# --------------------------------------------------------------------------
# Solving.


class _Chain(NamedTuple):
    ok: bool
    q: np.ndarray  # (k, 7), the waypoints solved
    position_error: np.ndarray  # (k,)
    rotation_error: np.ndarray  # (k,)
    failed: int  # first waypoint without a solution, -1 if none


def seed_library(kinematics: ArmKinematics, count: int = SEED_LIBRARY_SIZE) -> np.ndarray:
    """Fixed IK start configurations of one arm (seeded, deterministic), (count, 7) [rad].

    Uniform in the joint limits with the elbow ``e1`` bent between 0.3 and
    2.3 rad (away from the straight-arm singularity and the folded arm).
    """
    rng = np.random.default_rng(SEED_LIBRARY_SEED)
    lo, hi = kinematics.limits[:, 0].copy(), kinematics.limits[:, 1].copy()
    lo[3], hi[3] = max(lo[3], 0.3), min(hi[3], 2.3)
    return lo + (hi - lo) * rng.random((count, 7))


class _Solver:
    """Exact IK with counters, a seed library and a memo of first-waypoint solves.

    Seed 0 is Baxter's home pose; seeds 1 … ``extra_seeds`` are the
    library configurations whose tool poses are nearest the waypoint
    (position distance + :data:`SEED_ANGLE_WEIGHT` × approach-axis angle).
    """

    def __init__(
        self,
        ik: ArmIK,
        kinematics: Mapping[str, ArmKinematics],
        max_iterations: int,
        tracking_iterations: int,
        extra_seeds: int,
    ) -> None:
        self.ik = ik
        self.max_iterations = max_iterations
        self.tracking_iterations = tracking_iterations
        self.extra_seeds = extra_seeds
        self.solves = 0
        self.iterations = 0
        self._memo: dict[tuple[int, str, int, int], object] = {}
        self._batch: dict[str, BatchArmIK] = {}
        self._library = {}
        if extra_seeds:
            for arm, kin in kinematics.items():
                q = seed_library(kin)
                self._library[arm] = (q, kin.fk(q))

    def _solve(self, arm: str, T: np.ndarray, q: np.ndarray | None, budget: int):
        result = self.ik.solve(arm, T, q, budget)
        self.solves += 1
        self.iterations += result.iterations
        return result

    def seeds(self, arm: str, T: np.ndarray) -> list[np.ndarray | None]:
        """Start configurations for a waypoint T (4, 4): home (None), then the nearest seeds."""
        if not self.extra_seeds:
            return [None]
        q, poses = self._library[arm]
        cos = np.clip(poses[:, :3, 2] @ T[:3, 2], -1.0, 1.0)
        d = np.linalg.norm(poses[:, :3, 3] - T[:3, 3], axis=1) + SEED_ANGLE_WEIGHT * np.arccos(cos)
        return [None, *q[np.argsort(d, kind="stable")[: self.extra_seeds]]]

    def start(self, stance: int, arm: str, waypoint: int, T: np.ndarray, seed: int, q0):
        """The solve of one waypoint from one seed (memoised)."""
        key = (stance, arm, waypoint, seed)
        if key not in self._memo:
            self._memo[key] = self._solve(arm, T, q0, self.max_iterations)
        return self._memo[key]

    def reachable(self, stance: int, arm: str, waypoint: int, T: np.ndarray):
        """The first converged solve of a waypoint over the seeds, else the last attempt."""
        for k, q0 in enumerate(self.seeds(arm, T)):
            result = self.start(stance, arm, waypoint, T, k, q0)
            if result.converged:
                break
        return result

    def track(self, stances: np.ndarray, arm: str, T: np.ndarray) -> list[_Chain]:
        """The chains from home at some stances (m,), along their paths T (m, n, 4, 4), at once.

        :mod:`doffsim.ik.batch`; each first solve is remembered as :meth:`start`'s.
        """
        if arm not in self._batch:
            self._batch[arm] = BatchArmIK(self.ik, arm)
        batch = self._batch[arm].track(T, self.max_iterations, self.tracking_iterations)
        self.solves += batch.solves
        self.iterations += batch.iterations
        chains = []
        for k, failed in enumerate(batch.failed):
            self._memo[(int(stances[k]), arm, 0, 0)] = IkResult(
                batch.q[k, 0].copy(), bool(failed != 0), float(batch.position_error[k, 0]),
                float(batch.rotation_error[k, 0]), int(batch.first_iterations[k]))
            end = T.shape[1] if failed < 0 else int(failed) + 1
            chains.append(_Chain(bool(failed < 0), batch.q[k, :end],
                                 batch.position_error[k, :end], batch.rotation_error[k, :end],
                                 int(failed)))
        return chains

    def chain(self, stance: int, arm: str, T: np.ndarray, home: _Chain | None = None) -> _Chain:
        """Tracks the waypoints T (n, 4, 4), stopping at the first failure.

        From each seed in turn (home first) whose first-waypoint solve
        converges; returns the first chain that reaches the end, else the one
        that got furthest (the earliest seed among equals). ``home``: the
        chain from home, if it was tracked already (:meth:`track`).
        """
        best = None
        for k, q0 in enumerate(self.seeds(arm, T[0])):
            if k == 0 and home is not None:
                chain = home
            else:
                chain = self._track(arm, T, self.start(stance, arm, 0, T[0], k, q0))
            if chain.ok:
                return chain
            if best is None or chain.failed > best.failed:
                best = chain
        return best

    def _track(self, arm: str, T: np.ndarray, result) -> _Chain:
        n = len(T)
        q = np.empty((n, 7))
        pe, re = np.empty(n), np.empty(n)
        for i in range(n):
            if i > 0:
                result = self._solve(arm, T[i], q[i - 1], self.tracking_iterations)
            q[i], pe[i], re[i] = result.q, result.position_error, result.rotation_error
            if not result.converged:
                return _Chain(False, q[: i + 1], pe[: i + 1], re[: i + 1], i)
        return _Chain(True, q, pe, re, -1)


def _mean_manipulability(kinematics: ArmKinematics, q: np.ndarray) -> float:
    _, J = kinematics.fk_jacobian(q)
    return manipulability_sum(J) / len(q)


def _check_positive_int(name: str, value: object) -> int:
    if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or value < 1:
        raise InvalidValueError(f"{name} must be a positive integer; got {value!r}")
    return int(value)


def _search(
    targets: Mapping[str, np.ndarray],
    grid: StanceGrid,
    tools: Mapping[str, str] | None,
    reach_map: ReachabilityMap | None,
    use_map: bool,
    ik: ArmIK | None,
    max_iterations: int,
    tracking_iterations: int,
    closest_fits: bool,
    reference: Stance | None,
    extra_seeds: int,
    batched: bool | None,
) -> StanceSearchResult:
    if not isinstance(grid, StanceGrid):
        raise InvalidValueError(f"grid must be a StanceGrid; got {type(grid).__name__}")
    arms, _ = _check_targets(targets)
    chosen_tools = check_tools(tools)
    max_iterations = _check_positive_int("max_iterations", max_iterations)
    tracking_iterations = _check_positive_int("tracking_iterations", tracking_iterations)
    if not isinstance(extra_seeds, (int, np.integer)) or isinstance(extra_seeds, bool):
        raise InvalidValueError(f"extra_seeds must be an integer >= 0; got {extra_seeds!r}")
    if batched is not None and not isinstance(batched, (bool, np.bool_)):
        raise InvalidValueError(f"batched must be True, False or None; got {batched!r}")
    if not 0 <= extra_seeds <= SEED_LIBRARY_SIZE:
        raise InvalidValueError(
            f"extra_seeds must be in [0, {SEED_LIBRARY_SIZE}]; got {extra_seeds!r}"
        )
    if ik is None:
        ik = ArmIK(chosen_tools)
    elif dict(ik.tools) != chosen_tools:
        raise InvalidValueError(f"ik was built for tools {dict(ik.tools)}, not {chosen_tools}")
    if use_map:
        if reach_map is None:
            reach_map = build_reachability_map(chosen_tools, arms=arms)
        for arm in arms:
            if arm not in reach_map.arms or reach_map.tools[arm] != chosen_tools[arm]:
                raise InvalidValueError(
                    f"the reachability map has no {chosen_tools[arm]} map of the {arm} arm"
                )
    kin = {arm: arm_kinematics(ik.model, arm, chosen_tools[arm]) for arm in arms}
    T_world = world_targets(targets, grid)  # arm -> (m, n, 4, 4)
    m, n = len(grid), next(iter(T_world.values())).shape[1]

    # Map verdicts: reach[arm] (m, n) bool; without the map everything passes.
    if use_map:
        reach = {arm: reach_map.reachable(arm, T_world[arm]) for arm in arms}
    else:
        reach = {arm: np.ones((m, n), dtype=bool) for arm in arms}
    all_reach = np.logical_and.reduce([reach[arm] for arm in arms])  # (m, n)

    status = np.full(m, UNREACHABLE, dtype=object)
    first_failure = np.full(m, -1, dtype=np.int64)
    pruned = ~all_reach.all(axis=1)
    pos_err = np.full(m, np.nan)
    rot_err = np.full(m, np.nan)
    score = np.full(m, np.nan)
    trajectories: dict[int, Mapping[str, ArmTrajectory]] = {}
    first_failure[pruned] = np.argmin(all_reach[pruned], axis=1)
    solver = _Solver(ik, kin, max_iterations, tracking_iterations, extra_seeds)

    survivors = np.flatnonzero(~pruned)
    if batched is None:
        batched = survivors.size >= BATCH_MIN_STANCES
    tracked = {int(s): {} for s in survivors}
    remaining = survivors
    for arm in arms:  # every arm's chains, the next arm only where the last one got through
        if batched and remaining.size:
            homes = solver.track(remaining, arm, T_world[arm][remaining])
        for k, s in enumerate(remaining.tolist()):
            tracked[s][arm] = solver.chain(s, arm, T_world[arm][s],
                                           home=homes[k] if batched else None)
        remaining = np.array([s for s in remaining if tracked[int(s)][arm].ok], dtype=np.int64)
    for s in survivors:
        chains = tracked[int(s)]
        pos_err[s] = max(float(c.position_error.max()) for c in chains.values())
        rot_err[s] = max(float(c.rotation_error.max()) for c in chains.values())
        failed = [c.failed for c in chains.values() if not c.ok]
        if failed:
            first_failure[s] = failed[0]
            continue
        status[s] = FEASIBLE
        trajectories[int(s)] = FrozenMap(
            {
                arm: ArmTrajectory(*(frozen(a) for a in (c.q, c.position_error, c.rotation_error)))
                for arm, c in chains.items()
            }
        )
        score[s] = sum(_mean_manipulability(kin[arm], chains[arm].q) for arm in arms)

    feasible = bool((status == FEASIBLE).any())
    if not feasible and closest_fits:
        # Stances whose first and last waypoints have exact IK solutions from home.
        candidates = np.flatnonzero(all_reach[:, 0] & all_reach[:, -1])
        starts: dict[str, list[np.ndarray]] = {arm: [] for arm in arms}
        fits = []
        for s in candidates:
            ends_ok = True
            q0 = {}
            for arm in arms:
                first = solver.reachable(int(s), arm, 0, T_world[arm][s, 0])
                if not first.converged:
                    ends_ok = False
                    break
                last = solver.reachable(int(s), arm, n - 1, T_world[arm][s, -1])
                if not last.converged:
                    ends_ok = False
                    break
                q0[arm] = first.q
            if ends_ok:
                fits.append(int(s))
                for arm in arms:
                    starts[arm].append(q0[arm])
        if fits:
            idx = np.array(fits)
            results = {
                arm: closest_fit(kin[arm], T_world[arm][idx], np.array(starts[arm])) for arm in arms
            }
            for k, s in enumerate(fits):
                per_arm = {
                    arm: ArmTrajectory(
                        frozen(r.q[k]), frozen(r.position_error[k]), frozen(r.rotation_error[k])
                    )
                    for arm, r in results.items()
                }
                status[s] = CLOSEST_FIT
                trajectories[s] = FrozenMap(per_arm)
                pos_err[s] = max(float(t.position_error.max()) for t in per_arm.values())
                rot_err[s] = max(float(t.rotation_error.max()) for t in per_arm.values())
                score[s] = sum(_mean_manipulability(kin[arm], per_arm[arm].q) for arm in arms)

    chosen = _choose(grid, status, score, pos_err, rot_err, reference)
    for a in (first_failure, pruned, pos_err, rot_err, score):
        a.setflags(write=False)
    status = status.astype(str)
    status.setflags(write=False)
    return StanceSearchResult(
        grid=grid,
        arms=arms,
        status=status,
        feasible=feasible,
        first_failure=first_failure,
        pruned=pruned,
        position_error=pos_err,
        rotation_error=rot_err,
        score=score,
        trajectories=FrozenMap(dict(sorted(trajectories.items()))),
        chosen=chosen,
        ik_solves=solver.solves,
        ik_iterations=solver.iterations,
    )


def _choose(
    grid: StanceGrid,
    status: np.ndarray,
    score: np.ndarray,
    pos_err: np.ndarray,
    rot_err: np.ndarray,
    reference: Stance | None,
) -> int | None:
    """The chosen stance (module docstring, step 6), or None."""
    ref = DEMO_STANCE if reference is None else Stance.parse(reference)
    s = grid.stances
    distance = np.hypot(s[:, 0] - ref.x, s[:, 1] - ref.y)
    dtheta = np.abs((s[:, 2] - ref.theta + np.pi) % (2 * np.pi) - np.pi)
    feasible = np.flatnonzero(status == FEASIBLE)
    if feasible.size:
        best = score[feasible].max()
        tied = feasible[score[feasible] >= best - SCORE_TIE * max(abs(best), 1.0)]
        return int(tied[np.lexsort((tied, dtheta[tied], distance[tied]))[0]])
    fits = np.flatnonzero(status == CLOSEST_FIT)
    if fits.size:
        return int(fits[np.lexsort((fits, -score[fits], rot_err[fits], pos_err[fits]))[0]])
    return None


def search_stances(
    targets: Mapping[str, np.ndarray],
    grid: StanceGrid,
    tools: Mapping[str, str] | None = None,
    reach_map: ReachabilityMap | None = None,
    *,
    ik: ArmIK | None = None,
    max_iterations: int = MAX_ITERATIONS,
    tracking_iterations: int = TRACKING_ITERATIONS,
    closest_fits: bool = True,
    reference: Stance | None = None,
    extra_seeds: int = 0,
    batched: bool | None = None,
) -> StanceSearchResult:
    """Searches a stance grid for stances at which the robot can follow a transfer motion.

    See the module docstring for the method.

    Args:
        targets: Arm -> tool targets (n, 4, 4) in the demonstration's stance
            frame (:func:`transfer_targets`); the arms the task uses.
        grid: The stances to try (:func:`default_grid`).
        tools: Tool per arm, as in the scene (``TASK_TOOLS[task]``).
        reach_map: The reachability map; default the cached default map
            (:func:`doffsim.ik.reachability.build_reachability_map`).
        ik: The exact IK (default ``ArmIK(tools)``); pass one to reuse it.
        max_iterations: Exact IK budget of a waypoint solved from home.
        tracking_iterations: Exact IK budget of a warm-started waypoint.
        closest_fits: Compute closest fits when no stance is feasible.
        reference: The stance that ties go to (default the demo stance
            :data:`doffsim.demo.generate.DEMO_STANCE`).
        extra_seeds: Besides home, try this many library seeds
            (:func:`seed_library`, the nearest to the first waypoint) when
            the chain from home fails, and for the closest-fit endpoint checks;
            0 (default): home only.
        batched: Track the chains from home of all stances the map lets
            through at once (:class:`doffsim.ik.batch.BatchArmIK`, equal to
            ArmIK's solves up to rounding) or one stance after the other
            with ArmIK; default: at once from :data:`BATCH_MIN_STANCES`
            stances on.

    Returns:
        The :class:`StanceSearchResult`.

    Raises:
        InvalidValueError: For malformed or non-finite targets, a grid that
            is not a :class:`StanceGrid`, a map or IK for other tools, bad
            iteration budgets, or a ``batched`` that is not True, False or None.
        UnknownNameError: For an unknown arm or tool.
    """
    return _search(
        targets,
        grid,
        tools,
        reach_map,
        True,
        ik,
        max_iterations,
        tracking_iterations,
        closest_fits,
        reference,
        extra_seeds,
        batched,
    )


def search_stances_brute_force(
    targets: Mapping[str, np.ndarray],
    grid: StanceGrid,
    tools: Mapping[str, str] | None = None,
    *,
    ik: ArmIK | None = None,
    max_iterations: int = MAX_ITERATIONS,
    tracking_iterations: int = TRACKING_ITERATIONS,
    closest_fits: bool = True,
    reference: Stance | None = None,
    extra_seeds: int = 0,
) -> StanceSearchResult:
    """:func:`search_stances` without the map: exact IK at every stance (the reference).

    Same arguments (less ``reach_map``), same early exits, same result type.
    """
    return _search(
        targets,
        grid,
        tools,
        None,
        False,
        ik,
        max_iterations,
        tracking_iterations,
        closest_fits,
        reference,
        extra_seeds,
        False,
    )
