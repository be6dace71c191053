"""The planner: its variants planned side by side give what one process gives."""

import numpy as np
import pytest

from doffsim.context import RunContext
from doffsim.demo.generate import generate_demonstration
from doffsim.demo.subjects import subject_from_name
from doffsim.errors import DoffsimError
from doffsim.planner import PlannerSettings, default_workers, plan_segment
from doffsim.process.processed import process_demonstration


@pytest.fixture(scope="module")
def demo():
    return generate_demonstration("faceshield", subject_from_name("p50-female"))


def test_variants_in_two_processes_equal_one_process(demo):
    processed = process_demonstration(demo)[0]
    runs = {}
    for workers in (1, 2):
        settings = PlannerSettings(population=4, iterations=1, nthread=1, workers=workers)
        # Each run its own context: neither sees the other's scenes or IK solves.
        runs[workers] = plan_segment(processed, 0, settings, show=lambda _: None,
                                     context=RunContext())
    one, two = runs[1], runs[2]
    assert one.candidates, "the face shield gives no plan at all: nothing compared"
    assert [c.variant for c in one.candidates] == [c.variant for c in two.candidates]
    assert dict(one.failures) == dict(two.failures) and one.chosen == two.chosen
    assert set(one.setups) == set(two.setups) and set(one.solutions) == set(two.solutions)
    for a, b in zip(one.candidates, two.candidates, strict=True):
        assert a.scores == b.scores and a.checks == b.checks  # exact
        assert a.safety == b.safety
        np.testing.assert_array_equal(a.robot_qpos, b.robot_qpos)
        np.testing.assert_array_equal(a.human_qpos, b.human_qpos)
    for a, b in zip(one.executions, two.executions, strict=True):
        np.testing.assert_array_equal(a.qpos, b.qpos)
        np.testing.assert_array_equal(a.contact_force, b.contact_force)


@pytest.mark.parametrize("workers", [0, -1, 1.5, "2", True])
def test_a_bad_number_of_workers_is_refused(workers):
    with pytest.raises(DoffsimError, match=r"workers must be an integer in \[1, 256\]"):
        PlannerSettings(workers=workers)


def test_default_workers_one_per_variant_at_most_one_per_cpu():
    assert default_workers(("transfer",)) == 1
    assert 1 <= default_workers(("transfer", "support")) <= 2
