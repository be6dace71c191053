"""The transfer pipeline end to end: build, solve, plan, execute in full physics, score."""

import dataclasses
import itertools
import math

import mujoco
import numpy as np
import pytest

from doffsim import geometry
from doffsim.demo.generate import generate_demonstration
from doffsim.demo.subjects import subject_from_name
from doffsim.evaluate import evaluated
from doffsim.execute.execution import execute_plan
from doffsim.execute.safety import REGIONS
from doffsim.ik.stance_grid import StanceGrid
from doffsim.metrics.hands_to_face import DEFAULT_EPS_D
from doffsim.metrics.scene_metrics import hands_to_face_from_trajectory
from doffsim.pipelines.approach import PathCheck
from doffsim.pipelines.common import JOINT_SPEED_LIMITS
from doffsim.pipelines.retime import TOOL_SPEED
from doffsim.pipelines.transfer import (
    build_transfer,
    solve_transfer,
    start_from,
    transfer_plan,
)
from doffsim.process.processed import process_demonstration
from doffsim.robot import names as robot_names
from doffsim.scene.build import build_scene
from doffsim.scene.tasks import TASK_TOOLS
from doffsim.stance import Stance

#: A small grid around the stances the default search picks (keeps the test short).
GRID = StanceGrid([0.8, 0.9, 1.0], [0.0, 0.15], [np.pi])
SOLVE = dict(population=12, iterations=3, knots=6, nthread=2)


@pytest.fixture(scope="module")
def goggles():
    demo = generate_demonstration("goggles", subject_from_name("p50-female"))
    processed = process_demonstration(demo)[0]
    setup = build_transfer(processed, grid=GRID)
    solution = solve_transfer(setup, seed=0, **SOLVE)
    plan = transfer_plan(solution)
    execution = execute_plan(plan, setup=processed.setup)
    return setup, solution, plan, execution


def test_built_problem_can_be_inspected(goggles):
    setup, *_ = goggles
    n = setup.times.size
    assert setup.q_nominal.shape == (n, 7) and setup.arms == ("right",)
    assert {0, setup.changepoint, n - 1} <= set(setup.fixed)
    assert setup.stance_search is not None and setup.stance_search.chosen is not None
    assert setup.planning.model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    # Retimed within Baxter's joint speed limits.
    speed = np.abs(np.diff(setup.q_nominal, axis=0)) / (setup.times[1] - setup.times[0])
    assert (speed / JOINT_SPEED_LIMITS).max() <= 1.0 + 1e-9
    assert setup.joint_speed_ratio <= 1.0 + 1e-9


def test_optimiser_does_not_lose_the_nominal(goggles):
    _, solution, *_ = goggles
    history = [r.best_cost for r in solution.result.history]
    assert all(b <= a + 1e-12 for a, b in itertools.pairwise(history))
    assert np.isfinite(solution.costs["total"])


def test_plan_removes_the_goggles_without_pushing_into_the_person(goggles):
    _, _, plan, execution = goggles
    assert execution.off_body
    assert execution.robot_penetration < 0.01  # [m], the bound
    assert not execution.grasp_failures
    assert not execution.warnings
    # The grasp happens after the approach and the release at the end.
    actions = [(e.grasper, e.action) for e in plan.events]
    assert actions == [("robot/right", "grasp"), ("robot/right", "release")]
    # The left arm (not used) stays at home.
    assert np.ptp(plan.arm_qpos("left"), axis=0).max() < 1e-12


def test_the_plan_keeps_baxters_joint_speeds_after_the_optimiser(goggles):
    # The offsets may speed a joint up; the plan is slowed down again there.
    setup, solution, plan, _ = goggles
    dt = float(setup.times[1] - setup.times[0])
    speed = np.abs(np.diff(plan.robot_qpos, axis=0)) / dt / np.tile(JOINT_SPEED_LIMITS, 2)
    assert speed.max() <= 1.0 + 1e-9
    # Same path: the plan ends where the optimised trajectory ends.
    np.testing.assert_allclose(plan.arm_qpos("right")[-1], solution.q_robot[-1], atol=1e-12)
    assert plan.times.size >= setup.times.size


def test_a_too_fast_optimised_path_is_slowed_down_and_kept(goggles):
    # An optimised path with a 0.3 rad step of the right shoulder in one frame
    # (10 times its speed limit): the plan slows down there, the path stays.
    setup, solution, plan, _ = goggles
    dt = float(setup.times[1] - setup.times[0])
    q = np.array(solution.q_robot)
    k = setup.times.size // 2
    q[k:, 0] += 0.3  # [rad]
    fast = dataclasses.replace(solution, q_robot=q)
    assert (np.abs(np.diff(q, axis=0)) / dt / JOINT_SPEED_LIMITS).max() > 5.0
    slowed = transfer_plan(fast)
    speed = np.abs(np.diff(slowed.robot_qpos, axis=0)) / dt / np.tile(JOINT_SPEED_LIMITS, 2)
    assert speed.max() <= 1.0 + 1e-9
    steps = round(0.3 / (JOINT_SPEED_LIMITS[0] * dt))  # frames the step needs at the limit
    assert slowed.times.size >= plan.times.size + steps - 1
    np.testing.assert_allclose(slowed.arm_qpos("right")[-1], q[-1], atol=1e-12)


def test_a_path_into_the_robots_own_links_is_not_feasible(goggles):
    # Over the second half the right arm swung in (s0 = 1 rad) with its
    # elbow folded (e1 = 2.5 rad): the forearm meets the upper shoulder, 8 cm
    # inside SELF_GAP, which only this check sees.
    setup, solution, plan, _ = goggles
    assert setup.feasible and plan.feasible and setup.arms == ("right",)
    q = np.array(solution.q_robot)
    q[setup.times.size // 2:] = [1.0, 0.0, 0.0, 2.5, 0.0, 0.0, 0.0]  # [rad]
    assert robot_names.arm_joints("right")[3].endswith("e1")
    assert not transfer_plan(dataclasses.replace(solution, q_robot=q)).feasible


def test_a_path_check_of_the_robots_own_links_leaves_the_person_out():
    subject = subject_from_name("p50-female")
    model, handle = build_scene(subject.anthropometry, Stance(0.9, 0.0, math.pi), ppe="goggles",
                                tools=dict(TASK_TOOLS["goggles"]))
    check = PathCheck(model, handle, ("right",))
    q_human = handle.home_qpos[handle.human.qpos]
    s0 = {"left": robot_names.arm_joints("left")[0], "right": robot_names.arm_joints("right")[0]}
    assert s0["left"].endswith("s0") and s0["right"].endswith("s0")

    def crossed(angle):  # both arms straight, swung in toward each other [rad]
        q = np.zeros((1, 14))
        q[0, 0], q[0, 7] = -angle, angle
        return q

    # 0.8 rad: the arms reach into the person but clear each other; 1.0 rad: they cross.
    assert check(crossed(0.8), q_human, with_item=False) > 0.0
    assert check(crossed(0.8), q_human, with_item=False, person=False) == 0.0
    assert check(crossed(1.0), q_human, with_item=False, person=False) > 0.01  # [m]
    check.close()


def test_executed_plan_is_scored_with_a_safety_report(goggles):
    _, _, plan, execution = goggles
    assert plan.scores is None and plan.safety is None and plan.checks is None
    assert plan.safe and not plan.off_body and plan.score == math.inf  # before execution
    scored = evaluated(plan, execution)
    assert scored.scores.manipulability > 0 and scored.score == scored.scores.score
    # The plan's time and the set-up step's inside it (the clock stops while
    # the person brings the goggles to the waiting cup and withdraws).
    inserted = execution.plan_times[-1] - execution.plan_times[0] - plan.duration
    assert inserted > 0.0
    assert scored.scores.duration == pytest.approx(plan.duration + inserted)
    # λ comes from the set-up alone: the hand holds the goggles out to the
    # cup; before and after it the person stands with the hands down.
    first, end = execution.setup_frames
    lam = [hands_to_face_from_trajectory(execution.model, execution.handle, execution.times[s],
                                         execution.qpos[s], eps_d=DEFAULT_EPS_D)
           for s in (slice(0, first + 1), slice(first, end), execution.plan_span)]
    assert lam[0] == 0.0 and lam[1] > 0.0
    assert scored.scores.hands_to_face == pytest.approx(lam[2])
    assert lam[2] == pytest.approx(lam[1], rel=0.05)  # resampled to λ's rate (eq. 4.1)
    assert scored.safety is execution.safety
    assert set(scored.safety.min_clearance) == set(scored.safety.peak_force) == set(REGIONS)
    assert scored.checks.off_body and scored.off_body
    assert scored.checks.closure_position is None  # one arm


def test_robot_stays_slow_near_the_face(goggles):
    _, _, _, execution = goggles
    # The removal is retimed to TOOL_SPEED; servo lag and the optimiser's
    # offsets add to it, but a fast sweep past the face would show here.
    assert execution.safety.max_tool_speed_near_head < 4 * TOOL_SPEED


def test_same_seed_same_plan(goggles):
    setup, solution, *_ = goggles
    again = solve_transfer(setup, seed=0, **SOLVE)
    np.testing.assert_array_equal(again.q_robot, solution.q_robot)
    other = solve_transfer(setup, seed=1, **SOLVE)
    assert not np.array_equal(other.q_robot, solution.q_robot)


def test_start_from_moves_the_start_and_fades_out_to_the_end():
    n = 11
    path = np.tile(np.eye(4), (n, 1, 1))
    path[:, 2, 3] = np.linspace(0.0, 0.5, n)  # lifted 0.5 m
    start = np.eye(4)
    start[:3, :3] = geometry.rotation_exp(np.array([0.0, 0.2, 0.0]))
    start[:3, 3] = [0.01, 0.0, 0.0]
    moved = start_from(path, start)
    np.testing.assert_allclose(moved[0], start, atol=1e-12)
    np.testing.assert_allclose(moved[-1], path[-1], atol=1e-12)
    # Half-way: half the correction (0.1 rad about y, 5 mm along x) applied to the path's pose.
    half = np.eye(4)
    half[:3, :3] = geometry.rotation_exp(np.array([0.0, 0.1, 0.0]))
    half[:3, 3] = [0.005, 0.0, 0.0]
    np.testing.assert_allclose(moved[5], half @ path[5], atol=1e-12)
    # A path that already starts there is unchanged.
    np.testing.assert_allclose(start_from(moved, moved[0]), moved, atol=1e-12)
