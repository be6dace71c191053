"""The coverall's transfer: the zipper the person opened carries into the plan; sleeves stay."""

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


def test_the_transfer_carries_the_root_and_the_opened_zipper(coverall):
    demo, processed = coverall
    setup = build_transfer(demo, processed)
    assert setup.part == "coverall"  # both robot sites on the yoke, one rigid part
    assert setup.opened_ties == ZIPPER
    model = setup.planning.model
    names = [model.body(b).name for b in range(model.nbody)]
    # The carried shell is in the planning model; the sleeves mounted on the
    # person's arms are not (the person is static capsules there).
    assert CARRIED + "ppe/coverall" in names
    assert not any("sleeve" in n for n in names)
