"""From a demonstration to chosen plans: every variant, every segment, scored and chosen.

``plan_demonstration`` processes a demonstration into its manipulation
segments (``doffsim.process``) and, for each segment and each assistance
variant (transfer, support), builds and solves the planning problem
(``doffsim.pipelines.transfer`` / ``support``), executes the resulting plan
in the full simulation (``doffsim.execute.execution``), scores it
(``doffsim.evaluate``) and picks the candidate to use. A variant
that cannot produce a plan (no reachable stance...) is reported with its
reason, never silently dropped.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from doffsim.context import RunContext, context_or_new
from doffsim.demo.types import Demonstration
from doffsim.errors import DoffsimError, InvalidValueError, unknown_name
from doffsim.evaluate import candidate_table, check_pick, choose_plan, evaluated
from doffsim.execute.execution import execute_plan
from doffsim.ik.stance_grid import StanceGrid
from doffsim.metrics.effort import DEFAULT_EPS_E
from doffsim.metrics.hands_to_face import DEFAULT_EPS_D
from doffsim.pipelines.support import build_support, solve_support, support_plan
from doffsim.pipelines.transfer import build_transfer, solve_transfer, transfer_plan
from doffsim.plan.plan import MAX_SEGMENT, VARIANTS, Plan
from doffsim.process.processed import ProcessedSegment, process_demonstration
from doffsim.processes import spawned_pool
from doffsim.validation import FrozenMap, check_count, real_scalar, require


@dataclass(frozen=True)
class PlannerSettings:
    """How hard the planner works (defaults: the main study's settings).

    Attributes:
        variants: Assistance variants to plan.
        population: CEM candidates per iteration.
        iterations: CEM iterations at most.
        knots: Spline knots of the trajectory offsets.
        seed: Seed of the optimisers (the only random choice).
        nthread: Rollout threads (None: all CPUs).
        time_budget: Wall-clock budget per optimisation [s], or None.
        grid: Stance grid (``doffsim.ik.stance_grid.StanceGrid``), None: the
            pipelines' default.
        style_noise: Execute candidates with the person's own tremor
            (``doffsim.execute.execution.execute_plan``).
        eps_d: Hands-to-face margin ε_d of the scores [m].
        eps_e: Acceptable effort score ε_e.
        workers: Processes that plan the variants side by side (1: one after
            the other in this process). The results are the same bit for bit.
            The extra processes are spawned: a script that asks for more than
            one needs the ``if __name__ == "__main__":`` guard.
    """

    variants: tuple[str, ...] = VARIANTS
    population: int = 32
    iterations: int = 10
    knots: int = 8
    seed: int = 0
    nthread: int | None = None
    time_budget: float | None = None
    grid: StanceGrid | None = None
    style_noise: bool = False
    eps_d: float = DEFAULT_EPS_D
    eps_e: float = DEFAULT_EPS_E
    workers: int = 1

    def __post_init__(self) -> None:
        if isinstance(self.variants, str) or not isinstance(self.variants, (tuple, list)):
            raise InvalidValueError(f"variants must be a tuple of names (of {', '.join(VARIANTS)});"
                                    f" got {self.variants!r}")
        object.__setattr__(self, "variants", tuple(self.variants))
        for variant in self.variants:
            if variant not in VARIANTS:
                raise unknown_name("plan variant", variant, VARIANTS)
        if not self.variants:
            raise InvalidValueError("variants must name at least one of " + ", ".join(VARIANTS))
        if len(set(self.variants)) != len(self.variants):
            raise InvalidValueError(f"variants must not repeat; got {self.variants}")
        for name, (lo, hi) in SETTING_RANGES.items():
            if name != "nthread" or self.nthread is not None:
                object.__setattr__(self, name, check_count(
                    name, getattr(self, name), lo, hi, "None (every CPU) or "
                    if name == "nthread" else ""))
        if self.time_budget is not None:
            real_scalar("time_budget", self.time_budget, "None or a number of seconds > 0",
                        0.0, strict=True)
        if self.grid is not None and not isinstance(self.grid, StanceGrid):
            raise InvalidValueError(f"grid must be None or a StanceGrid; got "
                                    f"{type(self.grid).__name__}")
        if not isinstance(self.style_noise, bool):
            raise InvalidValueError(f"style_noise must be True or False; got {self.style_noise!r}")
        object.__setattr__(self, "eps_d", check_margin("eps_d", self.eps_d))
        object.__setattr__(self, "eps_e", check_margin("eps_e", self.eps_e))


#: Accepted range of each count of :class:`PlannerSettings` (and the study's).
#: CEM keeps at least 2 elites (doffsim.optimize.cem), so it needs 2
#: candidates; the upper bounds keep a typo from asking for terabytes (a
#: population is one batch of rollouts) or days of work.
SETTING_RANGES = {"population": (2, 4096), "iterations": (1, 1000), "knots": (1, 64),
                  "seed": (0, 2**63 - 1), "workers": (1, 256), "nthread": (1, 1024)}
#: Accepted ε_d [m] and ε_e [score]: a margin of up to 2 m about the face
#: (more counts every frame), an effort level up to REBA's highest score, 15.
MARGIN_RANGES = {"eps_d": (0.0, 2.0), "eps_e": (0.0, 15.0)}


def check_margin(name: str, value: object) -> float:
    """ε_d (> 0, [m]) or ε_e (>= 0) as a float within :data:`MARGIN_RANGES`.

    Raises:
        InvalidValueError: Naming the margin, the value and the range.
    """
    lo, hi = MARGIN_RANGES[name]
    strict = name == "eps_d"  # λ divides by ε_d (eq. 4.1)
    ok = not isinstance(value, (bool, np.bool_)) and isinstance(value, (int, float, np.number))
    number = float(value) if ok else math.nan
    if not (math.isfinite(number) and (lo < number if strict else lo <= number) and number <= hi):
        raise InvalidValueError(f"{name} must be a number in {'(' if strict else '['}{lo:g}, "
                                f"{hi:g}]; got {value!r}")
    return number


@dataclass(frozen=True, eq=False)
class SegmentPlans:
    """The candidates of one segment and the choice among them.

    Attributes:
        segment: Index of the segment.
        candidates: Executed and scored plans.
        executions: Their executions (same order).
        chosen: Index into ``candidates`` of the plan to use, or None.
        failures: Variant -> why it produced no plan.
        setups: Variant -> the built problem (stance search, nominal...).
        solutions: Variant -> the solution (optimiser history...).
    """

    segment: int
    candidates: tuple[Plan, ...]
    executions: tuple
    chosen: int | None
    failures: Mapping[str, str] = field(default_factory=lambda: FrozenMap({}))
    setups: Mapping[str, object] = field(default_factory=lambda: FrozenMap({}))
    solutions: Mapping[str, object] = field(default_factory=lambda: FrozenMap({}))

    @property
    def plan(self) -> Plan | None:
        """The chosen plan."""
        return None if self.chosen is None else self.candidates[self.chosen]


class _Pipeline(NamedTuple):
    """One variant's build, solve and plan (``doffsim.pipelines``)."""

    build: Callable
    solve: Callable
    plan: Callable


_PIPELINES = {
    "transfer": _Pipeline(build_transfer, solve_transfer, transfer_plan),
    "support": _Pipeline(build_support, solve_support,
                         lambda solution, segment, context: support_plan(solution, segment)),
}


def default_workers(variants: tuple[str, ...] = VARIANTS) -> int:
    """``doffsim plan``'s processes: one per variant, at most one per CPU."""
    return max(1, min(len(variants), os.cpu_count() or 1))


class _VariantResult(NamedTuple):
    """What planning one variant gave: whatever it got to, and why it stopped short."""

    setup: object = None
    solution: object = None
    candidate: Plan | None = None
    execution: object = None
    failure: str | None = None


def _plan_variant(processed: ProcessedSegment, segment: int, settings: PlannerSettings,
                  variant: str, nthread: int | None,
                  context: RunContext | None = None) -> _VariantResult:
    """Builds, solves, executes and scores one variant of one segment.

    ``context``: the run's, when the variant runs in the run's process;
    None in a process of its own, which makes its own.
    """
    context = context_or_new(context)
    pipeline = _PIPELINES[variant]
    setup = solution = None
    try:
        setup = pipeline.build(processed, grid=settings.grid, context=context)
        solution = pipeline.solve(setup, seed=settings.seed, population=settings.population,
                                  iterations=settings.iterations, knots=settings.knots,
                                  nthread=nthread, time_budget=settings.time_budget,
                                  context=context)
        plan = pipeline.plan(solution, segment=segment, context=context)
        execution = execute_plan(plan, style_noise=settings.style_noise, context=context,
                                 before=processed.person_steps, setup=processed.setup)
        candidate = evaluated(plan, execution, settings.eps_d, settings.eps_e)
    except DoffsimError as exc:
        return _VariantResult(setup, solution, failure=str(exc))
    return _VariantResult(setup, solution, candidate, execution)


def _plan_variants(processed: ProcessedSegment, segment: int, settings: PlannerSettings,
                   context: RunContext) -> list[_VariantResult]:
    """Every variant, in ``settings.variants`` order; side by side with ``settings.workers``."""
    variants = settings.variants
    workers = min(settings.workers, len(variants))
    if workers == 1:
        return [_plan_variant(processed, segment, settings, v, settings.nthread, context)
                for v in variants]
    # Rollout threads shared out between the processes (the CPUs, by default).
    nthread = settings.nthread or max(1, (os.cpu_count() or 1) // workers)
    # The first variant runs here while the others run in fresh processes
    # (spawned: a forked copy of a process running rollout threads can hang),
    # each with a context of its own. Leaving the block terminates them (a
    # Ctrl-C here stops the run at once; the workers ignore SIGINT).
    with spawned_pool(workers - 1) as pool:
        futures = [pool.apply_async(_plan_variant, (processed, segment, settings, v, nthread))
                   for v in variants[1:]]
        first = _plan_variant(processed, segment, settings, variants[0], nthread, context)
        return [first, *(f.get() for f in futures)]


def plan_segment(
    processed: ProcessedSegment,
    segment: int,
    settings: PlannerSettings = PlannerSettings(),
    pick: str = "best",
    ask: Callable[[str], str] = input,
    show: Callable[[str], None] = print,
    *,
    context: RunContext | None = None,
) -> SegmentPlans:
    """Plans, executes, scores and chooses the candidates of one processed segment.

    Args:
        processed: The segment (``doffsim.process.process_demonstration(demo)[segment]``).
        segment: Its index among the demonstration's segments.
        settings: How hard the planner works.
        pick: ``"best"`` or ``"ask"`` (:func:`doffsim.evaluate.choose_plan`).
        ask: Reads the operator's answer (``pick="ask"``).
        show: Shows the operator the candidates.
        context: The run's caches (default a fresh one).
    """
    if not isinstance(processed, ProcessedSegment):
        raise InvalidValueError(
            "plan_segment takes a ProcessedSegment (doffsim.process_demonstration(demo)[k]); "
            f"got {type(processed).__name__}")
    require("settings", settings, PlannerSettings)
    segment = check_count("segment", segment, 0, MAX_SEGMENT)
    check_pick(pick)
    context = context_or_new(context)
    candidates, executions, failures, setups, solutions = [], [], {}, {}, {}
    for variant, result in zip(settings.variants,
                               _plan_variants(processed, segment, settings, context),
                               strict=True):
        if result.setup is not None:
            setups[variant] = result.setup
        if result.solution is not None:
            solutions[variant] = result.solution
        if result.failure is not None:
            failures[variant] = result.failure
        else:
            candidates.append(result.candidate)
            executions.append(result.execution)
    chosen = choose_plan(candidates, pick, ask=ask, show=show) if candidates else None
    return SegmentPlans(segment, tuple(candidates), tuple(executions), chosen,
                        FrozenMap(failures),
                        FrozenMap(setups), FrozenMap(solutions))


def plan_demonstration(
    demo: Demonstration,
    settings: PlannerSettings = PlannerSettings(),
    pick: str = "best",
    ask: Callable[[str], str] = input,
    show: Callable[[str], None] = print,
    *,
    context: RunContext | None = None,
) -> tuple[SegmentPlans, ...]:
    """Plans every manipulation segment of a demonstration (see the module docstring).

    The run's scenes, IK and maps live in one :class:`~doffsim.context.RunContext`
    (``context``, or one made here) that every stage gets.

    Raises:
        DoffsimError: If the demonstration has no manipulation segment.
    """
    require("demo", demo, Demonstration, "Demonstration (see load_demonstration)")
    require("settings", settings, PlannerSettings)
    check_pick(pick)
    context = context_or_new(context)
    processed = process_demonstration(demo, context=context)
    if not processed:
        raise DoffsimError(f"the {demo.task} demonstration has no manipulation segment to plan")
    return tuple(plan_segment(p, k, settings, pick, ask, show, context=context)
                 for k, p in enumerate(processed))


def segment_paths(out: Path, count: int) -> list[Path]:
    """Where the chosen plans of ``count`` segments go: ``out``, then ``<stem>.seg<k><suffix>``."""
    out = Path(out)
    return [out if k == 0 else out.with_name(f"{out.stem}.seg{k}{out.suffix}")
            for k in range(count)]


def summary(results: tuple[SegmentPlans, ...]) -> str:
    """A terminal report of every segment's candidates, failures and choice."""
    lines = []
    for r in results:
        lines.append(f"segment {r.segment}:")
        if r.candidates:
            lines.append(candidate_table(r.candidates))
            lines.append(f"chosen: #{r.chosen} ({r.plan.variant})")
        for variant, why in r.failures.items():
            lines.append(f"{variant}: no plan: {why}")
    return "\n".join(lines)

