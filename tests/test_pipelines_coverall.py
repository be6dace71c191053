"""The coverall's transfer: the zipper the person opened carries into the plan; sleeves stay."""

import mujoco
import numpy as np
import pytest

from doffsim.demo.generate import generate_demonstration
from doffsim.demo.subjects import subject_from_name
from doffsim.pipelines.planning_model import CARRIED
from doffsim.pipelines.transfer import build_transfer
from doffsim.process import process_demonstration, ties_opened_before

ZIPPER = ("zipper_bottom", "zipper_middle", "zipper_top")


@pytest.fixture(scope="module")
def coverall():
    demo = generate_demonstration("coverall", subject_from_name("p50-male"))
    return demo, process_demonstration(demo)[0]


def test_ties_opened_before_reads_the_state_channels(coverall):
    demo, processed = coverall
    assert ties_opened_before(demo, 0) == ()  # zipped when worn
    start = processed.segment.start_index
    assert ties_opened_before(demo, start) == ZIPPER  # unzipped before the lapel is taken
    assert set(ties_opened_before(demo, demo.n_frames - 1)) >= {*ZIPPER, "sleeve_left"}


@pytest.fixture(scope="module")
def setup(coverall):
    return build_transfer(*coverall)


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
