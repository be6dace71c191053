"""Speed of the transfer planner's pieces, printed as `name: value` (no pass/fail).

Which rollout scores the candidates? The full scene (contacts, 2 ms steps)
against the planning model (the moving side only, no contacts, 10 ms steps,
capsule distances in numpy): both are measured here in one process, as
simulated seconds per wall second, so their ratio is the speed-up of scoring
candidates by the cheap rollout (the chosen plan is then verified in full
physics, ``doffsim.execute.execution``).

    python benchmarks/planning.py
"""

from __future__ import annotations

import time

import mujoco
import numpy as np

from doffsim.demo.generate import generate_demonstration
from doffsim.demo.subjects import subject_from_name
from doffsim.execute.execution import execute_plan
from doffsim.optimize.rollout import RolloutEvaluator
from doffsim.pipelines.transfer import build_transfer, solve_transfer, transfer_plan
from doffsim.process.processed import process_demonstration
from doffsim.scene.build import build_scene


def _timed(fn):
    start = time.perf_counter()
    value = fn()
    return value, time.perf_counter() - start


def main() -> None:
    """Measures and prints the figures."""
    results = {}
    demo, results["demo_generation_s"] = _timed(
        lambda: generate_demonstration("goggles", subject_from_name("p50-female")))
    processed = process_demonstration(demo)[0]
    setup, results["transfer_build_s (stance search + IK)"] = _timed(
        lambda: build_transfer(processed))
    solution, results["transfer_solve_s (CEM 32 x 10)"] = _timed(
        lambda: solve_transfer(setup, population=32, iterations=10))
    plan = transfer_plan(solution)
    _, results["execute_full_physics_s"] = _timed(lambda: execute_plan(plan))
    results["plan_duration_s"] = plan.duration

    # Simulated seconds per wall second: planning model against the full scene.
    planning = setup.planning
    n = setup.q_nominal.shape[0] * 2
    batch = 16
    controls = np.broadcast_to(planning.ctrl0, (batch, n, planning.ctrl0.size)).copy()
    with RolloutEvaluator(planning.model, 1) as evaluator:
        _, wall = _timed(lambda: evaluator.run(planning.state0, controls))
    results["planning_rollout_sim_s_per_wall_s_1_thread"] = (
        batch * n * planning.model.opt.timestep / wall)
    model, handle = build_scene(demo.subject.anthropometry, setup.stance, ppe="goggles")
    data = mujoco.MjData(model)
    handle.reset(model, data)
    steps = 2000
    _, wall = _timed(lambda: [mujoco.mj_step(model, data) for _ in range(steps)])
    results["full_scene_sim_s_per_wall_s_1_thread"] = steps * model.opt.timestep / wall
    results["planning_vs_full_ratio"] = (results["planning_rollout_sim_s_per_wall_s_1_thread"]
                                         / results["full_scene_sim_s_per_wall_s_1_thread"])
    results["cem_cost_first_to_last"] = (solution.result.history[0].best_cost
                                         / solution.result.history[-1].best_cost)
    for name, value in results.items():
        print(f"{name}: {value:.4g}")


if __name__ == "__main__":
    main()
