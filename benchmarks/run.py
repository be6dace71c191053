"""Speed figures of doffsim, printed as `name: value` and written to results.json.

Ratios are measured in one process against a baseline run side by side (the
machines are noisy); nothing here is a pass/fail test. The figures (issue 8;
targets for 2 cores in brackets):

    rollout_efficiency        candidate evaluations/s × steps per candidate ÷ raw
                              ``mujoco.rollout`` steps/s, same planning model and threads [≥ 0.7]
    stance_search_speedup     brute-force exact IK time ÷ doffsim's map-pruned search, full
                              default grid, the goggles transfer's removal motion at 60
                              waypoints [≥ 50] (stance_search_full_transfer_*: the whole
                              demonstrated transfer, out of reach at every stance)
    stance_search_agreement   fraction of stances with the same status [≥ 0.99]
    plan_seconds_median       demonstration → chosen plan (``doffsim plan`` defaults: the
                              variants in parallel processes), median over the items with a
                              script [≤ 5 s]; plan_workers_speedup_<first item>: against
                              one process, side by side
    study_seconds             default study, 10 subjects × 5 items, no recording [≤ 180 s]
                              (``--study``)
    study_scaling_10_to_40    the same with 40 subjects ÷ 10 subjects [≤ 4.4] (``--scaling``)
    optimizer_vs_slsqp        doffsim's CEM time to reach the cost SLSQP reaches on the same
                              transfer problem ÷ SLSQP's time [≤ 0.2]; SLSQP gets
                              forward-difference gradients scored in one batch and a cost
                              alone where it asks for one (cem/slsqp_cost_at_planner_budget:
                              the best cost each found within the planner's candidates)
    ik_iterations_per_second  mink + daqp, one arm and two arms (reference), and
                              ik_speedup_vs_mink: against mink's stock limits and
                              mink.solve_ik, same process (ik_limits_speedup,
                              ik_qp_step_speedup: each change alone)

    python benchmarks/run.py [--study] [--scaling] [--keep-studies DIR] [--skip-stance-search]

Figures not measured in a run keep their last value in results.json; each figure is
stored as it is measured.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout
from scipy import optimize as scipy_optimize

import doffsim
from doffsim.paths import baxter_mjcf_dir, write_text_atomically

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))  # the sibling benchmark scripts
import stance_search  # noqa: E402
from stance_search import show  # noqa: E402

RESULTS = HERE / "results.json"
THREADS = 2  #: Rollout threads (the 2-core machines the targets are for).
SUBJECT = "p50-female"


def _best_of(fn, repeats: int = 3) -> float:
    return min(_timed(fn) for _ in range(repeats))


def _timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def _loop_rate(model: mujoco.MjModel, data: mujoco.MjData, steps: int = 2000) -> float:
    def run() -> None:
        for _ in range(steps):
            mujoco.mj_step(model, data)

    return steps / _best_of(run)


def _raw_rollout_rate(model: mujoco.MjModel, state: np.ndarray, ctrl: np.ndarray,
                      nbatch: int, nstep: int, threads: int = THREADS) -> float:
    """Steps per second of bare ``mujoco.rollout`` from one state, constant controls."""
    states = np.tile(state, (nbatch, 1))
    control = np.tile(ctrl, (nbatch, nstep, 1))
    datas = [mujoco.MjData(model) for _ in range(threads)]
    with rollout.Rollout(nthread=threads) as runner:
        seconds = _best_of(lambda: runner.rollout(model, datas, states, control))
    return nbatch * nstep / seconds


def scene_figures(put) -> None:
    """Scene build and stepping rates (full scene against the robot alone)."""
    put("scene_build_seconds", _best_of(lambda: doffsim.build_scene(SUBJECT, (0.8, 0.0, math.pi))))
    model, handle = doffsim.build_scene(SUBJECT, (0.8, 0.0, math.pi))
    data = mujoco.MjData(model)
    handle.reset(model, data)
    robot = mujoco.MjModel.from_xml_path(str(baxter_mjcf_dir() / "scene.xml"))
    robot_data = mujoco.MjData(robot)
    mujoco.mj_resetDataKeyframe(robot, robot_data, robot.key("home").id)
    robot_rate, scene_rate = _loop_rate(robot, robot_data), _loop_rate(model, data)
    put("robot_only_steps_per_second", robot_rate)
    put("scene_steps_per_second", scene_rate)
    put("scene_vs_robot_only_step_ratio", scene_rate / robot_rate)
    from doffsim.optimize.rollout import full_physics_state

    state = full_physics_state(model, data)
    rate = _raw_rollout_rate(model, state, data.ctrl.copy(), 32, 500)
    put(f"scene_rollout_steps_per_second_{THREADS}_threads", rate)
    put("scene_rollout_vs_loop_ratio", rate / scene_rate)


def ik_figures(put) -> None:
    """mink + daqp iterations per second, one arm and the paired two-arm solve.

    Baselines side by side: the same solves stepped by ``mink.solve_ik``
    instead of ``doffsim.ik.qp`` (``ik_qp_step_speedup``), and, in addition,
    with mink's stock limits (ConfigurationLimit, VelocityLimit,
    CollisionAvoidanceLimit) in place of ``doffsim.ik.limits`` (the same QP
    feasible set with fewer rows; ``ik_limits_speedup``); both changes
    together: ``ik_speedup_vs_mink``.
    """
    import mink

    from doffsim.ik import arm as ik_module
    from doffsim.ik.arm import JOINT_SPEEDS, ArmIK, _collision_pairs
    from doffsim.ik.qp import solve_ik_velocity
    from doffsim.robot import names

    tools = {"left": "gripper", "right": "gripper"}
    ik, stock = ArmIK(tools), ArmIK(tools)
    stock._limits = [
        mink.ConfigurationLimit(stock.model), mink.VelocityLimit(stock.model, JOINT_SPEEDS),
        mink.CollisionAvoidanceLimit(stock.model, _collision_pairs(stock.model),
                                     minimum_distance_from_collisions=0.01,
                                     collision_detection_distance=0.05)]
    q0 = {arm: ik.home_joints(arm) for arm in names.ARMS}
    # A reachable target 1.7 rad of shoulder travel away: the joint speed
    # limit keeps every iteration of the budget busy (no convergence, no stall).
    q_far = q0["right"] + np.array([-1.2, 0.6, 0.0, -0.8, 0.0, 0.0, 0.0])
    far = ik.tool_pose("right", q_far)
    iterations = 60
    apart = ik.tool_pose("right", q0["right"])
    T_lead_other = np.linalg.inv(apart) @ ik.tool_pose("left", q0["left"])

    def mink_step(configuration, tasks, dt, damping, limits):
        return mink.solve_ik(configuration, tasks, dt, "daqp", damping=damping, limits=limits)

    # doffsim: its limits and its QP step; mink_qp: its limits, mink.solve_ik;
    # mink: mink's stock limits and mink.solve_ik.
    setups = {"doffsim": (ik, solve_ik_velocity), "mink_qp": (ik, mink_step),
              "mink": (stock, mink_step)}
    one, two = {}, {}
    try:
        for name, (solver, step) in setups.items():
            ik_module.solve_ik_velocity = step

            def single(solver=solver) -> None:
                solver.forget_solves()  # time the iterations, not the memo
                result = solver.solve("right", far, max_iterations=iterations)
                assert result.iterations == iterations and not result.converged

            one[name] = iterations / _best_of(single)
            two[name] = iterations / _best_of(
                lambda solver=solver: solver.solve_pair("right", far, T_lead_other, q0,
                                                        iterations))
    finally:
        ik_module.solve_ik_velocity = solve_ik_velocity
    for arms, rates in (("one_arm", one), ("two_arms", two)):
        put(f"ik_iterations_per_second_{arms}", rates["doffsim"])
        put(f"ik_iterations_per_second_{arms}_mink_limits", rates["mink"])
        put(f"ik_limits_speedup_{arms}", rates["mink_qp"] / rates["mink"])
        put(f"ik_qp_step_speedup_{arms}", rates["doffsim"] / rates["mink_qp"])
        put(f"ik_speedup_vs_mink_{arms}", rates["doffsim"] / rates["mink"])


def _transfer_setup():
    from doffsim.demo.generate import generate_demonstration
    from doffsim.demo.subjects import subject_from_name
    from doffsim.pipelines.transfer import build_transfer
    from doffsim.process.processed import process_demonstration

    demo = generate_demonstration("goggles", subject_from_name(SUBJECT))
    return build_transfer(process_demonstration(demo)[0])


def optimizer_figures(put) -> None:
    """Rollout efficiency of candidate scoring, and CEM against SLSQP on one transfer problem."""
    from doffsim.optimize import solve_cem
    from doffsim.optimize.rollout import RolloutEvaluator
    from doffsim.pipelines.planning_model import STEPS_PER_FRAME
    from doffsim.pipelines.transfer import build_transfer_problem

    setup = _transfer_setup()
    planning = setup.planning
    with RolloutEvaluator(planning.model, THREADS) as evaluator:
        problem = build_transfer_problem(setup, evaluator)
        rng = np.random.default_rng(0)
        batch = 32
        theta = rng.standard_normal((batch, problem.n_params)) * problem.std[None]
        evaluate = _best_of(lambda: problem.evaluate(theta))
        steps = problem.n_frames * STEPS_PER_FRAME
        raw = _raw_rollout_rate(planning.model, planning.state0, planning.ctrl0, batch, steps)
        put("candidate_evaluations_per_second", batch / evaluate)
        put("steps_per_candidate", steps)
        put("raw_rollout_steps_per_second", raw)
        put("rollout_efficiency", batch / evaluate * steps / raw)

        # SLSQP with forward-difference gradients: a cost alone where SLSQP asks for
        # one (its line search), the n perturbations of a gradient in one batch.
        def total(th: np.ndarray) -> np.ndarray:
            return problem.evaluate(th)[1].total

        h = 1e-4
        known: dict[bytes, float] = {}  # cost of the last points asked for
        trace = []  # (seconds, candidates scored so far, best cost so far)
        scored = [0]
        start = time.perf_counter()

        def note(costs: np.ndarray) -> None:
            scored[0] += costs.size
            best = min(costs.min(), trace[-1][2]) if trace else costs.min()
            trace.append((time.perf_counter() - start, scored[0], float(best)))

        def fun(x: np.ndarray) -> float:
            key = x.tobytes()
            if key not in known:
                cost = total(x[None])
                note(cost)
                known.clear()
                known[key] = float(cost[0])
            return known[key]

        def grad(x: np.ndarray) -> np.ndarray:
            f0 = fun(x)
            costs = total(x + h * np.eye(x.size))
            note(costs)
            return (costs - f0) / h

        result = scipy_optimize.minimize(fun, np.zeros(problem.n_params), jac=grad,
                                         method="SLSQP", options={"maxiter": 50})
        slsqp_s = time.perf_counter() - start
        slsqp_cost = float(total(result.x[None])[0])
        put("slsqp_cost", slsqp_cost)
        put("slsqp_seconds", slsqp_s)
        put("slsqp_iterations", int(result.nit))
        put("slsqp_candidates", scored[0])
        start = time.perf_counter()
        cem = solve_cem(problem, population=32, iterations=60, seed=0,
                        callback=lambda record, _: record.best_cost <= slsqp_cost)
        cem_s = time.perf_counter() - start
        reached = [r.wall_time for r in cem.history if r.best_cost <= slsqp_cost]
        put("cem_cost", float(cem.cost))
        put("cem_seconds_to_slsqp_cost", reached[0] if reached else float("inf"))
        put("cem_seconds", cem_s)
        put("optimizer_vs_slsqp", (reached[0] if reached else float("inf")) / slsqp_s)
        put("cem_cost_vs_slsqp_cost", float(cem.cost) / slsqp_cost)
        # The other way round: how long SLSQP needs to reach what CEM reached.
        hit = [t for t, _, c in trace if c <= cem.cost]
        put("slsqp_seconds_to_cem_cost", hit[0] if hit else float("inf"))
        put("slsqp_to_cem_cost_vs_cem_seconds", (hit[0] if hit else float("inf")) / cem_s)
        # At the planner's budget (PlannerSettings: population x iterations
        # candidates), the best cost each has found.
        settings = doffsim.PlannerSettings()
        budget = settings.population * settings.iterations
        put("planner_budget_candidates", budget)
        put("cem_cost_at_planner_budget",
            min(r.best_cost for r in cem.history if r.evaluations <= budget))
        within = [c for _, k, c in trace if k <= budget]
        put("slsqp_cost_at_planner_budget", within[-1] if within else float("inf"))


def plan_figures(put) -> None:
    """Demonstration → chosen plan for every scripted item (``doffsim plan`` defaults)."""
    from doffsim.demo.generate import generate_demonstration
    from doffsim.demo.scripts import SCRIPTS
    from doffsim.demo.subjects import subject_from_name
    from doffsim.planner import PlannerSettings, default_workers, plan_demonstration

    workers = default_workers()
    put("plan_workers", workers)
    seconds = {}
    first = next(iter(SCRIPTS))
    for task in SCRIPTS:
        demo = generate_demonstration(task, subject_from_name(SUBJECT))
        # Each plan_demonstration makes its own RunContext: every run plans from cold.
        seconds[task] = _timed(lambda demo=demo: plan_demonstration(
            demo, PlannerSettings(workers=workers), show=lambda _: None))
        put(f"plan_seconds_{task}", seconds[task])
        if task == first:  # the variants one after the other, side by side
            serial = _timed(lambda demo=demo: plan_demonstration(
                demo, PlannerSettings(nthread=THREADS), show=lambda _: None))
            put(f"plan_seconds_{task}_one_process", serial)
            put(f"plan_workers_speedup_{task}", serial / seconds[task])
    put("plan_seconds_median", statistics.median(seconds.values()))


def _study_seconds(subjects: int, keep: str | None = None) -> float:
    config = doffsim.StudyConfig(subjects=subjects, record=False)
    with contextlib.ExitStack() as stack:
        if keep is None:
            out = stack.enter_context(tempfile.TemporaryDirectory())
        else:  # a fresh folder whose results stay for inspection
            out = Path(keep) / f"study_{subjects}_subjects"
            if out.exists():
                raise SystemExit(f"{out} exists: --keep-studies wants a folder without it")
        return _timed(lambda: doffsim.run_study(config, out, jobs=os.cpu_count() or 1))


def main() -> None:
    """Measures, prints and stores the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--study", action="store_true", help="time the default study (minutes)")
    parser.add_argument("--scaling", action="store_true",
                        help="also time a 40-subject study (implies --study; tens of minutes)")
    parser.add_argument("--keep-studies", default=None, metavar="DIR",
                        help="write the timed studies' results under DIR (kept)")
    parser.add_argument("--skip-stance-search", action="store_true",
                        help="leave out the brute-force stance search (minutes)")
    args = parser.parse_args()
    results = json.loads(RESULTS.read_text()) if RESULTS.exists() else {}

    def put(name: str, value) -> None:
        # Stored as each figure comes (atomically): a run stopped in its
        # 40-subject study keeps everything measured before it.
        results[name] = value
        show(name, value)
        write_text_atomically(RESULTS, json.dumps(results, indent=2, default=str) + "\n")

    put("cpu_count", os.cpu_count())
    scene_figures(put)
    ik_figures(put)
    optimizer_figures(put)
    plan_figures(put)
    if not args.skip_stance_search:
        stance_search.figures(show=put)
    if args.study or args.scaling:
        ten = _study_seconds(10, args.keep_studies)
        put("study_seconds", ten)
        if args.scaling:
            forty = _study_seconds(40, args.keep_studies)
            put("study_seconds_40_subjects", forty)
            put("study_scaling_10_to_40", forty / ten)


if __name__ == "__main__":
    main()
