"""The hood's support plan: the robot carries the cape off without sweeping the person's head.

The robot holds the cape by the fringe while the person ducks out of the
hood. Its carry used to back away 15 cm level and then head for the bin:
the cape's back rim, 14 cm behind the fringe and level with the top of the
skull, dragged across the forehead and face (100-150 N in the full
simulation; the face's ISO/TS 15066 limit is 65 N). The carry now backs
away and rises until the held cape keeps its clearance all the way.
"""

import math

import mujoco
import numpy as np
import pytest

from doffsim.demo.generate import generate_demonstration
from doffsim.demo.subjects import subject_from_name
from doffsim.ik.arm import ArmIK
from doffsim.ik.stance_grid import StanceGrid
from doffsim.pipelines.capsules import body_geoms
from doffsim.pipelines.departure import (
    ITEM_CLEARANCE,
    geom_points,
    held_item,
    item_clearance,
    person_capsules,
)
from doffsim.pipelines.support import build_support
from doffsim.process.processed import process_demonstration
from doffsim.process.setup import present_in_data
from doffsim.scene.build import build_scene
from doffsim.scene.names import PPE_PREFIX
from doffsim.scene.tasks import TASK_TOOLS

#: A small grid around the stances the planner's search picks.
GRID = StanceGrid([0.9, 1.0], [0.0, 0.15], [math.pi])


@pytest.fixture(scope="module")
def processed():
    demo = generate_demonstration("hood", subject_from_name("p50-female"))
    return process_demonstration(demo)[0]


@pytest.fixture(scope="module")
def setup(processed):
    return build_support(processed, grid=GRID)


def test_the_carried_cape_keeps_clear_of_the_person_who_moved_out(setup, processed):
    assert setup.part == "cape" and len(setup.arms) == 2 and setup.feasible
    # The full scene at the stance: the cape where the robot takes it (as
    # the person's set-up step lifts it), the person in the last posture of
    # their motion out of it.
    tools = dict(TASK_TOOLS["hood"])
    model, handle = build_scene(setup.subject.anthropometry, setup.stance, ppe="hood",
                                tools=tools)
    data = mujoco.MjData(model)
    handle.reset(model, data)
    mujoco.mj_kinematics(model, data)
    present_in_data(model, data, processed.setup)
    cape = model.body(PPE_PREFIX + "cape").id
    points, radius = geom_points(model, data, body_geoms(model, {cape}))
    np.testing.assert_allclose(data.xpos[cape], setup.T_world_part[:3, 3], atol=1e-9)
    data.qpos[handle.human.qpos] = setup.q_nominal[-1]
    mujoco.mj_kinematics(model, data)
    person = person_capsules(model, data)
    # The cape in the frame of the lead tool at the hold, then carried with it
    # (forward kinematics of the planned carry).
    ik = ArmIK(tools)
    lead = setup.arms[-1]
    columns = slice(0, 7) if lead == "left" else slice(7, 14)
    cape_in_tool = held_item(points, radius, ik.tool_pose(lead, setup.q_robot_hold[columns]))
    rows = np.vstack([setup.q_robot_hold, setup.q_placement])[:, columns]
    clearance = item_clearance(cape_in_tool, person, np.array([ik.tool_pose(lead, q)
                                                               for q in rows]))
    # Tolerance 2 mm: the carry's IK is solved every 5th frame (interpolated
    # in joints between) to 20 mm at the drop, most of it within 1 mm.
    assert clearance.min() >= min(ITEM_CLEARANCE, float(clearance[0])) - 2e-3  # [m]
    assert np.isinf(clearance[-1])  # let go over the bin, far from the person
