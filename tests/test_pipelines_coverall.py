"""The coverall's transfer: the zipper the person opened carries into the plan; sleeves stay;
the two tools keep their closure."""

import mujoco
import numpy as np
import pytest

from doffsim.demo.generate import generate_demonstration
from doffsim.demo.subjects import subject_from_name
from doffsim.evaluate import both_holding_frames
from doffsim.ik.arm import ArmIK
from doffsim.metrics.deviation import closure_residual
from doffsim.pipelines.planning_model import CARRIED
from doffsim.pipelines.transfer import build_transfer, solve_transfer, transfer_plan
from doffsim.process.changepoint import ties_opened_before
from doffsim.process.processed import process_demonstration

ZIPPER = ("zipper_bottom", "zipper_middle", "zipper_top")


@pytest.fixture(scope="module")
def coverall():
    demo = generate_demonstration("coverall", subject_from_name("p50-male"))
    return demo, process_demonstration(demo)[0]


def test_ties_opened_before_reads_the_state_channels(coverall):
    demo, processed = coverall
    assert ties_opened_before(demo.ppe_state, 0) == ()  # zipped when worn
    start = processed.segment.start_index
    assert ties_opened_before(demo.ppe_state, start) == ZIPPER  # unzipped before the lapel is taken
    assert set(ties_opened_before(demo.ppe_state, demo.n_frames - 1)) >= {*ZIPPER, "sleeve_left"}
    assert processed.opened_ties == ZIPPER  # what the pipelines read


@pytest.fixture(scope="module")
def setup(coverall):
    return build_transfer(coverall[1])


def test_the_transfer_carries_the_root_and_the_opened_zipper(setup):
    assert setup.part == "coverall"  # both robot sites on the yoke, one rigid part
    assert setup.opened_ties == ZIPPER
    model = setup.planning.model
    names = [model.body(b).name for b in range(model.nbody)]
    # The carried shell is in the planning model; the sleeves mounted on the
    # person's arms are not (the person is static capsules there).
    assert CARRIED + "ppe/coverall" in names
    assert not any("sleeve" in n for n in names)


def test_the_garment_is_let_go_low_in_front_of_the_robot_not_over_the_head(setup):
    # Lifted over the head, the shell is carried toward the robot and let go
    # no higher than 1.3 m (tilting the tools down where the pair cannot reach
    # the drop holding them as they lifted): let go over the head, it falls
    # onto the person's feet.
    planning = setup.planning
    model, data = planning.model, mujoco.MjData(planning.model)
    mujoco.mj_setState(model, data, planning.state0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    for k, arm in enumerate(setup.arms):
        data.qpos[planning.arm_qpos[arm]] = setup.q_nominal[-1, 7 * k : 7 * k + 7]
    mujoco.mj_kinematics(model, data)
    middle = np.mean([data.site_xpos[planning.tool_sites[a]] for a in setup.arms], axis=0)
    assert middle[2] < 1.3  # [m]
    assert middle[0] < setup.stance.x - 0.25  # [m] toward the robot from the person's feet


def test_the_planned_two_arm_closure_holds_to_5_mm_and_0_05_rad(setup):
    # Issue 6: while both tools hold the yoke, their relative pose stays
    # within 5 mm and 0.05 rad of where it was at the second grasp (the plan's
    # kinematics; what the servos do under load is the execution's business).
    solution = solve_transfer(setup, seed=0, population=4, iterations=1, nthread=1)
    plan = transfer_plan(solution, segment=0)
    start, end = both_holding_frames(plan)
    assert end - start > 100  # frames: the lift and the carry, not a blip
    ik = ArmIK(dict(plan.tools))
    q = plan.robot_qpos[start : end + 1]
    T_left = np.array([ik.tool_pose("left", row[:7]) for row in q])
    T_right = np.array([ik.tool_pose("right", row[7:]) for row in q])
    residual = closure_residual(T_left, T_right)
    assert residual.translation.max() < 5e-3  # [m]
    assert residual.rotation.max() < 0.05  # [rad]
