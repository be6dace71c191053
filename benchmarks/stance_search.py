"""Stance search (eq. 5.10): doffsim's map-pruned search against brute-force exact IK.

Prints `name: value` lines. The headline motion is the transfer's removal
phase of the scripted p50-female goggles demonstration (face → off the
head, the motion the transfer pipeline searches stances for), resampled to
60 waypoints, on the full default grid (~1180 stances): many stances are
feasible there, and exact IK has to run on them whatever prunes the rest.
The whole demonstrated transfer (face → over the head → down to the
person's own bin, ``stance_search_full_transfer_*``) is out of Baxter's
reach at every stance, so there the map prunes everything and its speedup
measures pruning alone.

    stance_search_speedup    brute-force time / doffsim time (same process, same IK object)
    stance_search_agreement  fraction of stances whose status is the same in both

doffsim's search tracks the chains of all stances the map lets through at
once (doffsim.ik.batch, from stance_search.BATCH_MIN_STANCES on: here); the
brute force solves them one by one with ArmIK.

The reachability map is built once and cached (its build time is printed
separately, not counted in the search). doffsim's time is the best of
three runs, the brute force runs once between them. Nothing here is a
pass/fail test.

    python benchmarks/stance_search.py [--plot DIR]
"""

from __future__ import annotations

import argparse
import collections
import time
from pathlib import Path

import numpy as np

from doffsim.demo.generate import generate_demonstration
from doffsim.demo.types import Subject
from doffsim.human.anthropometry import Anthropometry
from doffsim.ik.arm import ArmIK
from doffsim.ik.reachability import DEFAULT_SETTINGS, build_reachability_map, robot_kinematics
from doffsim.ik.stance_grid import default_grid
from doffsim.ik.stance_search import FEASIBLE, search_stances, search_stances_brute_force
from doffsim.ik.stance_targets import resample_waypoints, transfer_targets
from doffsim.process.processed import process_demonstration
from doffsim.scene.build import build_scene
from doffsim.scene.tasks import TASK_TOOLS
from doffsim.stance import DEMO_STANCE
from doffsim.viz.plots import plot_stance_grid

WAYPOINTS = 60
TASK = "goggles"


def show(name: str, value) -> None:
    """Prints one figure as ``name: value`` (floats to 4 significant digits)."""
    if isinstance(value, float):
        value = f"{value:.4g}"
    print(f"{name}: {value}", flush=True)


def compare(name: str, targets, grid, tools, reach_map, ik, plot_dir: Path | None = None) -> dict:
    """doffsim's search against brute force on one motion: ``name_<figure>`` -> value."""
    runs = []
    fast = None
    for _ in range(2):
        ik.forget_solves()  # every run solves from cold
        start = time.perf_counter()
        fast = search_stances(targets, grid, tools, reach_map, ik=ik)
        runs.append(time.perf_counter() - start)
    ik.forget_solves()
    start = time.perf_counter()
    slow = search_stances_brute_force(targets, grid, tools, ik=ik)
    brute = time.perf_counter() - start
    ik.forget_solves()
    start = time.perf_counter()
    again = search_stances(targets, grid, tools, reach_map, ik=ik)
    runs.append(time.perf_counter() - start)
    if not np.array_equal(again.status, fast.status):
        raise RuntimeError("the stance search is not deterministic")
    doffsim = min(runs)
    out = {
        f"{name}_speedup": brute / doffsim,
        f"{name}_agreement": float(np.mean(fast.status == slow.status)),
        f"{name}_feasible_agreement": float(
            np.mean((fast.status == FEASIBLE) == (slow.status == FEASIBLE))),
        f"{name}_doffsim_s": doffsim,
        f"{name}_brute_force_s": brute,
        f"{name}_ik_iteration_ratio": slow.ik_iterations / max(fast.ik_iterations, 1),
        f"{name}_map_pruned_fraction": float(fast.pruned.mean()),
        # The map must never reject a stance exact IK accepts.
        f"{name}_map_false_rejections": int(np.sum(fast.pruned & (slow.status == FEASIBLE))),
        f"{name}_feasible_stances": int(np.sum(slow.status == FEASIBLE)),
        # Batched chains are ArmIK's up to (amplified) rounding: the largest joint difference [rad].
        f"{name}_max_joint_difference": max((float(np.abs(
            fast.trajectories[s][arm].q - slow.trajectories[s][arm].q).max())
            for s in fast.indices(FEASIBLE) if s in slow.trajectories
            for arm in fast.trajectories[s]), default=0.0),
        f"{name}_statuses_brute_force": dict(sorted(
            collections.Counter(str(s) for s in slow.status).items())),
        f"{name}_statuses_doffsim": dict(sorted(
            collections.Counter(str(s) for s in fast.status).items())),
        f"{name}_chosen": None if fast.chosen_stance is None else tuple(
            float(v) for v in fast.chosen_stance),
    }
    if plot_dir is not None:
        plot_stance_grid(fast, plot_dir / f"{name}.png")
    return out


def figures(plot_dir: Path | None = None, show=show) -> dict:
    """Every figure of this benchmark (``show`` prints each as it is measured)."""
    results = {}

    def put(name, value):
        results[name] = value
        show(name, value)

    tools = TASK_TOOLS[TASK]
    subject = Subject("p50-female", Anthropometry.from_percentile(50, "female"))
    demo = generate_demonstration(TASK, subject)
    (processed,) = process_demonstration(demo)
    model, handle = build_scene(subject.anthropometry, DEMO_STANCE, ppe=TASK)
    targets = transfer_targets(processed, model, handle, demo=demo)
    full = resample_waypoints(targets, WAYPOINTS)
    removal = resample_waypoints(
        {arm: T[: processed.changepoint + 1] for arm, T in targets.items()}, WAYPOINTS
    )
    grid = default_grid()
    put("stance_search_grid_stances", len(grid))
    put("stance_search_waypoints", len(next(iter(removal.values()))))

    start = time.perf_counter()
    reach_map = build_reachability_map(tools, arms=tuple(full))
    put("reachability_map_s", time.perf_counter() - start)
    put("reachability_map_settings", dict(DEFAULT_SETTINGS._asdict())
        if hasattr(DEFAULT_SETTINGS, "_asdict") else str(DEFAULT_SETTINGS))
    rng = np.random.default_rng(2024)
    for arm, kin in robot_kinematics(tools).items():
        if arm not in full:
            continue
        q = kin.limits[:, 0] + (kin.limits[:, 1] - kin.limits[:, 0]) * rng.random((200_000, 7))
        put(f"reachability_map_miss_rate_{arm}",
            float(1.0 - reach_map.reachable(arm, kin.fk(q)).mean()))

    ik = ArmIK(tools)
    if plot_dir is not None:
        plot_dir.mkdir(parents=True, exist_ok=True)
    for name, motion in (("stance_search", removal), ("stance_search_full_transfer", full)):
        for key, value in compare(name, motion, grid, tools, reach_map, ik, plot_dir).items():
            put(key, value)
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plot", type=Path, default=None, help="folder for the grid plots")
    figures(parser.parse_args().plot)


if __name__ == "__main__":
    main()
