"""The support pipeline: robot hold, expected human motion, plan, execution in the full scene."""

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from doffsim import geometry
from doffsim.demo.generate import generate_demonstration
from doffsim.demo.subjects import subject_from_name
from doffsim.ergonomics.cost_field import reba_field_angles
from doffsim.ergonomics.posture import PostureExtractor
from doffsim.errors import DoffsimError
from doffsim.evaluate import evaluated
from doffsim.execute.execution import execute_plan
from doffsim.human import names as human_names
from doffsim.human.model import build_human
from doffsim.ik.arm import ArmIK
from doffsim.ik.human_body import OFFSET_NAMES, PERSON_JOINT_SPEEDS
from doffsim.ik.reachability import ReachabilitySettings, build_reachability_map
from doffsim.ik.stance_grid import StanceGrid
from doffsim.metrics.balance import BALANCE_MARGIN, BodyBalance
from doffsim.pipelines import support
from doffsim.pipelines.approach import TOOL_PERSON_GAP, PathCheck, grasp_touch_frames
from doffsim.pipelines.common import BIN_DROP, GRASP_GAP
from doffsim.pipelines.support import UnbalancedMotionError
from doffsim.pipelines.support_cost import WEIGHTS
from doffsim.pipelines.support_robot import RobotPlan, least_intruding
from doffsim.process.processed import process_demonstration
from doffsim.process.setup import present_in_data
from doffsim.scene.build import build_scene
from doffsim.scene.names import HUMAN_PREFIX
from doffsim.scene.tasks import TASK_TOOLS
from doffsim.stance import Stance

SUBJECT = "p50-female"
#: Two stances in front of the robot (the planner's grid has 105; the search
#: itself is tested in test_stance_search.py).
GRID = StanceGrid([0.8, 0.9], [0.0], [math.pi])
#: A coarse reachability map (about a second to build; coarser is looser).
MAP_SETTINGS = ReachabilitySettings(voxel=0.06, directions=60, samples=300_000, dilation=1)
#: Small optimiser budget: the tests check behaviour, not the optimum.
SOLVE = {"population": 16, "iterations": 4, "knots": 6}


@pytest.fixture(scope="module")
def reach_map():
    # Both items use the right arm's suction cup (TASK_TOOLS).
    return build_reachability_map(TASK_TOOLS["goggles"], MAP_SETTINGS, arms=("right",),
                                  cache=False)


@pytest.fixture(scope="module", params=["goggles", "faceshield"])
def built(request, reach_map):
    demo = generate_demonstration(request.param, subject_from_name(SUBJECT))
    processed = process_demonstration(demo)[0]
    setup = support.build_support(processed, grid=GRID, reach_map=reach_map)
    return demo, processed, setup


@pytest.fixture(scope="module")
def solved(built):
    setup = built[2]
    solution = support.solve_support(setup, seed=0, **SOLVE)
    plan = support.support_plan(solution)
    execution = execute_plan(plan, setup=built[1].setup)
    return solution, plan, execution, evaluated(plan, execution)


def test_build_is_inspectable_without_solving(built):
    demo, processed, setup = built
    n = setup.times.size
    assert setup.task == demo.task and setup.arms == ("right",)
    assert setup.body == processed.body == "head"
    assert setup.stance in [GRID.stance(i) for i in range(len(GRID))]
    assert setup.feasible and setup.path_intrusion == 0.0
    assert setup.stances_tried[-1] == setup.stance
    assert setup.q_nominal.shape == (n, len(human_names.JOINTS))
    assert setup.offset_map.shape == (n, len(human_names.JOINTS), len(OFFSET_NAMES))
    assert setup.T_world_body_target.shape == (n, 4, 4)
    assert setup.fixed[0] == 0 and setup.fixed[-1] == n - 1
    assert 0 < setup.changepoint <= n - 1
    np.testing.assert_array_equal(setup.q_nominal[0], setup.q_human0)
    assert not setup.q_nominal.flags.writeable
    # The person's motion stays within a person's joint speeds.
    speed = np.abs(np.diff(setup.q_nominal, axis=0)) / np.diff(setup.times)[:, None]
    assert (speed <= PERSON_JOINT_SPEEDS * (1 + 1e-6)).all()
    # The nominal follows the support motion (the neck's range limits the goggles' roll).
    assert setup.ik_error < 0.03 and setup.ik_rotation_error < 0.25
    # The target starts where the head is and moves it out of the held item.
    model, handle = build_scene(demo.subject.anthropometry, setup.stance, ppe=demo.task,
                                tools=TASK_TOOLS[demo.task])
    data = mujoco.MjData(model)
    handle.reset(model, data)
    head = handle.human.bodies["head"]
    T_head = np.eye(4)
    T_head[:3, :3], T_head[:3, 3] = data.xmat[head].reshape(3, 3), data.xpos[head]
    assert geometry.pose_error(T_head, setup.T_world_body_target[0]) < 1e-3
    assert geometry.pose_error(T_head, setup.T_world_body_target[-1]) > 0.05
    # The robot's tool holds the part at its grasp site, GRASP_GAP short,
    # where the person's set-up step presents it.
    present_in_data(model, data, processed.setup)
    ik = ArmIK(TASK_TOOLS[demo.task])
    site = handle.ppe_item.grasp_sites[setup.sites["right"]]
    tool = ik.tool_pose("right", setup.q_robot_hold[7:])
    assert abs(np.linalg.norm(tool[:3, 3] - data.site_xpos[site]) - GRASP_GAP) < 2e-3
    # The carry ends over the robot's bin.
    np.testing.assert_allclose(ik.tool_pose("right", setup.q_placement[-1, 7:])[:3, 3], BIN_DROP,
                               atol=2e-3)
    assert setup.item_points[0].shape[1] == 3
    assert setup.item_points[0].shape[0] == setup.item_points[1].shape[0] > 10


def test_offset_map_keeps_the_feet_in_place(built):
    setup = built[2]
    model = build_human(setup.subject.anthropometry)
    data = mujoco.MjData(model)
    i = setup.times.size // 2
    feet = [model.body(f"{side}_foot").id for side in human_names.SIDES]

    def foot_positions(q):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        return data.xpos[feet].copy()

    q = setup.q_nominal[i]
    base = foot_positions(q)
    for k, name in enumerate(OFFSET_NAMES[:2]):  # hips and knees, 0.02 rad
        delta = np.zeros(len(OFFSET_NAMES))
        delta[k] = 0.02
        compensated = foot_positions(q + setup.offset_map[i] @ delta)
        direct = q.copy()
        for side in human_names.SIDES:
            direct[human_names.JOINTS.index(f"{side}_{name}")] += 0.02
        moved = np.abs(foot_positions(direct) - base).max()
        assert moved > 5e-3  # a hip or knee alone moves the foot...
        assert np.abs(compensated - base).max() < 5e-4  # ...the pelvis and ankles put it back


def test_reba_angles_match_the_posture_extractor(built):
    demo, _, setup = built
    model, handle = build_scene(demo.subject.anthropometry, setup.stance)
    extractor = PostureExtractor(model, handle)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(3)
    for q in setup.q_nominal[:: max(setup.times.size // 4, 1)]:
        q = q.copy()
        q[4:22] += rng.uniform(-0.3, 0.3, 18)  # trunk, neck, arms
        q[human_names.JOINTS.index("left_elbow_flexion")] = 0.8
        angles = extractor.measure(q)
        data.qpos[:] = handle.home_qpos
        data.qpos[handle.human.qpos] = q
        mujoco.mj_kinematics(model, data)
        poses = {}
        for name, body in handle.human.bodies.items():
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = data.xmat[body].reshape(3, 3), data.xpos[body]
            poses[name] = T
        ours = reba_field_angles(poses)
        for side in human_names.SIDES:
            arm = angles.arm(side)
            expected = [angles.trunk_flexion, angles.neck_flexion, arm.upper_arm_flexion,
                        arm.elbow_flexion, arm.wrist_flexion,
                        max(angles.knee_flexion_left, angles.knee_flexion_right)]
            np.testing.assert_allclose(ours[side], expected, atol=1e-6)


def test_the_optimiser_lowers_the_cost_from_the_nominal(solved):
    solution = solved[0]
    history = [r.best_cost for r in solution.result.history]
    assert solution.costs["total"] < solution.costs["nominal_total"]
    assert history == sorted(history, reverse=True)
    assert set(WEIGHTS) <= set(solution.costs)
    assert all(np.isfinite(v) for v in solution.costs.values())
    # The offsets vanish at the critical points: the person starts in the
    # neutral posture and ends where the nominal ends.
    np.testing.assert_array_equal(solution.q_human[0], solution.setup.q_human0)
    np.testing.assert_allclose(solution.q_human[-1], solution.setup.q_nominal[-1])


def test_the_plan_holds_the_item_while_the_person_moves(solved):
    solution, plan = solved[0], solved[1]
    setup = solution.setup
    assert plan.variant == "support" and plan.arms == ("right",)
    grasp, release = plan.events
    assert (grasp.action, release.action) == ("grasp", "release")
    assert grasp.grasper == release.grasper == "robot/right"
    i_grasp = int(np.searchsorted(plan.times, grasp.time - 1e-9))
    i_release = int(np.searchsorted(plan.times, release.time - 1e-9))
    # The person holds still while the robot approaches...
    np.testing.assert_allclose(plan.human_qpos[: i_grasp + 1], setup.q_human0[None].repeat(
        i_grasp + 1, 0))
    # ...the robot holds still while the person moves out...
    n = setup.times.size
    moving = plan.robot_qpos[i_grasp: i_grasp + n]
    np.testing.assert_allclose(moving, moving[:1].repeat(n, 0))
    np.testing.assert_allclose(plan.human_qpos[i_grasp: i_grasp + n], solution.q_human)
    # ...the person holds still while the robot carries the item off, then
    # returns to the neutral posture.
    np.testing.assert_allclose(plan.human_qpos[i_grasp + n - 1: i_release + 1],
                               solution.q_human[-1:].repeat(i_release - i_grasp - n + 2, 0))
    np.testing.assert_allclose(plan.human_qpos[-1], setup.q_human0, atol=1e-12)


def test_every_frame_of_the_plan_keeps_the_person_standing(solved):
    solution, plan = solved[0], solved[1]
    balance = BodyBalance(build_human(plan.subject.anthropometry))
    check = balance.check(plan.human_qpos)
    assert check.balanced, check.reason()
    assert check.worst_margin >= BALANCE_MARGIN
    assert solution.balance.balanced and solution.setup.nominal_balance.balanced
    assert 0.0 <= solution.blend <= 1.0
    # The executed person stood too (servo lag, the set-up step's reach).
    execution = solved[2]
    executed = balance.check(execution.qpos[:, np.asarray(execution.handle.human.qpos)])
    assert executed.worst_margin > 0.0, executed.reason()


def test_a_plan_that_would_not_stand_is_refused(solved):
    solution = solved[0]
    q = np.array(solution.q_human)
    lumbar = human_names.JOINTS.index("lumbar_flexion")
    q[1:-1, lumbar] = -0.5  # the trunk 29° back over the heels, the feet where they stand
    leaning = dataclasses.replace(solution, q_human=q)
    with pytest.raises(UnbalancedMotionError, match="would not keep the person standing"):
        support.support_plan(leaning)


def test_replaying_the_plan_removes_the_item(solved):
    plan, execution, scored = solved[1], solved[2], solved[3]
    assert scored.checks.off_body and execution.off_body
    assert not execution.final.touching
    assert scored.checks.robot_penetration < 0.01
    assert scored.checks.grasp_failures == 0
    assert scored.checks.mujoco_warnings == 0
    for name in ("effort_reba", "effort_rula", "hands_to_face", "manipulability", "score"):
        assert np.isfinite(getattr(scored.scores, name))
    assert scored.scores.manipulability > 0
    # The plan's time and the set-up step's (the clock stops while the person
    # brings the part to the waiting tool, and while they withdraw).
    first, end = execution.setup_frames
    setup_time = execution.times[end - 1] - execution.times[first]
    inserted = execution.plan_times[-1] - execution.plan_times[0] - plan.duration
    assert 0.0 < inserted <= setup_time + 0.021
    assert scored.scores.duration == pytest.approx(plan.duration + inserted)


def test_same_seed_gives_the_same_plan(built, solved):
    setup = built[2]
    if setup.task != "goggles":
        pytest.skip("one item is enough")
    again = support.support_plan(support.solve_support(setup, seed=0, **SOLVE))
    plan = solved[1]
    np.testing.assert_array_equal(again.times, plan.times)
    np.testing.assert_array_equal(again.human_qpos, plan.human_qpos)
    np.testing.assert_array_equal(again.robot_qpos, plan.robot_qpos)
    assert again.events == plan.events
    other = support.solve_support(setup, seed=1, **SOLVE)
    assert not np.array_equal(other.q_human, solved[0].q_human)


def test_a_given_stance_skips_the_search(built):
    demo, processed, _ = built
    if demo.task != "goggles":
        pytest.skip("one item is enough")
    # (0.95 m: the person presents the goggles 4 cm toward the robot first.)
    setup = support.build_support(processed, stance=Stance(0.95, 0.05, math.pi))
    assert setup.stance == Stance(0.95, 0.05, math.pi)
    assert setup.stance_search is None and setup.stances_tried == (setup.stance,)
    assert setup.feasible
    # 5 cm closer, the robot's forearm sweeps through the person's arm on its
    # way to the grasp (the joint-space approach does not see the person).
    close = support.build_support(processed, stance=Stance(0.8, 0.0, math.pi))
    assert close.path_intrusion > 0.01 and not close.feasible


def test_a_segment_without_a_removal_phase_has_no_support_motion(built):
    demo, processed, _ = built
    if demo.task != "goggles":
        pytest.skip("one item is enough")
    with pytest.raises(DoffsimError, match="changepoint"):
        support.build_support(dataclasses.replace(processed, changepoint_source="none"))
    with pytest.raises(DoffsimError, match="three"):
        support.build_support(dataclasses.replace(processed, changepoint=1))


def test_a_planning_model_measures_the_person_only(built):
    setup = built[2]
    model = setup.planning.model
    assert setup.planning.moving == "human"
    assert model.nq == len(human_names.JOINTS)
    assert {model.joint(j).name for j in range(model.njnt)} == {
        HUMAN_PREFIX + j for j in human_names.JOINTS}


def test_the_least_intruding_stance_counts_its_carry():
    # Stance 0's approach barely intruded (its carry unplanned: a lower
    # bound); stance 1 intruded 1 mm with its carry. Planning stance 0's
    # carry shows 30 mm: stance 1 is the least intruding, not stance 0.
    def plan(i, intrusion, carried):
        return RobotPlan(Stance(0.8 + 0.1 * i, 0.0, math.pi), None, None, None, None,
                                  np.zeros((1, 14)) if carried else None, 0.0, 0.0, intrusion)

    replanned = []

    def replan(robot):
        replanned.append(robot.stance)
        return plan(0, 0.03, True)  # [m]

    tried = [plan(0, 1e-5, False), plan(1, 1e-3, True), plan(2, 0.02, False)]
    best = least_intruding(tried, replan)
    assert best.stance == Stance(0.9, 0.0, math.pi) and best.intrusion == 1e-3
    assert replanned == [Stance(0.8, 0.0, math.pi)]  # stance 2's bound (20 mm) was never lower
    # Where the replanned carry adds nothing, the first stance stays the least.
    tried = [plan(0, 1e-5, False), plan(1, 1e-3, True)]
    again = least_intruding(tried, lambda r: r._replace(placement=np.zeros((1, 14))))
    assert again.stance == Stance(0.8, 0.0, math.pi) and again.intrusion == 1e-5


def test_a_finger_may_pass_between_an_apron_and_the_body_at_the_grasp():
    # The apron lies on the torso: at the waist grasp a finger comes 2-3 mm
    # from the body, inside the 5 mm tools otherwise keep. Only within 1 cm
    # of the grasp does that count as clear (the finger never enters the body).
    subject = subject_from_name(SUBJECT)
    demo = generate_demonstration("apron", subject, technique="waist")
    stance = Stance(0.9, 0.0, math.pi)
    setup = support.build_support(process_demonstration(demo)[0], stance=stance)
    assert setup.feasible and setup.path_intrusion == 0.0
    model, handle = build_scene(subject.anthropometry, stance, ppe="apron",
                                tools=dict(TASK_TOOLS["apron"]))
    check = PathCheck(model, handle, setup.arms)
    approach = np.asarray(setup.q_approach)
    gap = TOOL_PERSON_GAP - check(approach, setup.q_human0, with_item=True)  # [m]
    assert 0.0 < gap < TOOL_PERSON_GAP
    dt = float(np.median(np.diff(demo.times)))
    assert check(approach, setup.q_human0, with_item=True,
                 at_grasp=(0, grasp_touch_frames(dt))) == 0.0
    # Excusing only the last 5 frames, the finger still intrudes further out.
    assert check(approach, setup.q_human0, with_item=True, at_grasp=(0, 5)) > 0.0
    check.close()
