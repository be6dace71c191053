"""A run's context: what it keeps, that it keeps it once, and that it changes no number."""

import pickle

import numpy as np
import pytest

from doffsim.context import RunContext
from doffsim.ergonomics.cost_field import COST_FIELD_DIMS, smoothed_reba_cost
from doffsim.errors import InvalidValueError
from doffsim.ik.reachability import build_reachability_map
from doffsim.scene.tasks import TASK_TOOLS
from doffsim.validation import FrozenMap


def test_one_ik_per_tool_choice_with_its_own_memo():
    context = RunContext()
    ik = context.arm_ik(TASK_TOOLS["goggles"])
    assert context.arm_ik({"right": "suction"}) is ik  # the same choice (left: gripper)
    assert context.arm_ik(TASK_TOOLS["hood"]) is not ik
    assert RunContext().arm_ik(TASK_TOOLS["goggles"]) is not ik  # runs share nothing
    T = ik.tool_pose("right", ik.home[[ik.model.joint(f"right_{j}").qposadr[0] for j in
                                       ("s0", "s1", "e0", "e1", "w0", "w1", "w2")]])
    ik.solve("right", T)
    assert len(ik.solves) == 1 and len(context.arm_ik(TASK_TOOLS["hood"]).solves) == 0


def test_maps_and_fields_are_built_once_and_are_what_a_fresh_build_gives():
    context = RunContext()
    tools = TASK_TOOLS["goggles"]
    reach = context.reachability_map(tools, arms=("right",))
    assert context.reachability_map(tools, arms=("right",)) is reach
    fresh = build_reachability_map(tools, arms=("right",))
    np.testing.assert_array_equal(reach.arms["right"].occupancy, fresh.arms["right"].occupancy)
    field = context.reba_cost_field()
    assert context.reba_cost_field(COST_FIELD_DIMS) is field
    angles = np.random.default_rng(0).uniform(-60.0, 120.0, (50, len(COST_FIELD_DIMS)))
    np.testing.assert_array_equal(field.cost(angles), smoothed_reba_cost(angles))


def test_a_bad_capacity_is_refused():
    for capacity in (-1, 1.5, True):
        with pytest.raises(InvalidValueError, match="scene_capacity"):
            RunContext(scene_capacity=capacity)
    context = RunContext(scene_capacity=0)  # keeps nothing: every scene is compiled
    context.scene("p50-female", (1.0, 0.0, np.pi))
    context.scene("p50-female", (1.0, 0.0, np.pi))
    assert context.compiled == 2


def test_frozen_maps_read_like_dicts_refuse_writes_and_pickle():
    m = FrozenMap({"a": 1, "b": 2})
    assert m == {"a": 1, "b": 2} and list(m) == ["a", "b"] and m["a"] == 1
    for write in (lambda: m.__setitem__("c", 3), lambda: m.update(c=3), lambda: m.pop("a"),
                  m.clear, lambda: m.setdefault("c", 3), m.popitem,
                  lambda: m.__delitem__("a")):
        with pytest.raises(TypeError, match="read-only"):
            write()
    back = pickle.loads(pickle.dumps(m))
    assert type(back) is FrozenMap and back == m
    copy = m.copy()
    copy["c"] = 3  # a copy is a plain dict
    assert "c" not in m
