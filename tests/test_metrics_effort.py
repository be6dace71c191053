import numpy as np
import pytest

from doffsim.errors import InvalidValueError
from doffsim.metrics import EFFORT_RATE_HZ, effort_score


def test_effort_matches_a_hand_computed_example():
    # Excess over 7: 0, 1, 2, 0, 3 -> 6 score-samples at 1/60 s each.
    scores = [5, 8, 9, 7, 10]
    assert effort_score(scores, 1 / EFFORT_RATE_HZ) == pytest.approx(0.1, rel=1e-12)


def test_scores_at_or_below_the_threshold_cost_nothing():
    assert effort_score([1, 3, 7, 7.0, 6.9], 1 / 60) == 0.0
    # Raising the threshold only removes effort.
    scores = np.arange(1, 16)
    efforts = [effort_score(scores, 0.5, eps_e=e) for e in range(0, 16)]
    assert np.all(np.diff(efforts) < 0)
    assert efforts[-1] == 0.0
    assert effort_score(scores, 0.5, eps_e=11) == pytest.approx(0.5 * (1 + 2 + 3 + 4))


def test_effort_is_proportional_to_the_sample_period():
    rng = np.random.default_rng(0)
    scores = rng.integers(1, 16, size=200)
    base = effort_score(scores, 1 / 60)
    assert base > 0
    for k in (0.5, 2.0, 7.0):
        assert effort_score(scores, k / 60) == pytest.approx(k * base, rel=1e-12)


def test_per_sample_durations_match_a_constant_period():
    scores = [9, 10, 2, 12]
    assert effort_score(scores, np.full(4, 0.25)) == pytest.approx(effort_score(scores, 0.25))
    assert effort_score(scores, [1.0, 2.0, 5.0, 0.5]) == pytest.approx(2 + 6 + 0 + 2.5)


@pytest.mark.parametrize(
    ("args", "kwargs", "name"),
    [
        (([[8, 9]], 0.1), {}, "scores"),
        (([], 0.1), {}, "scores"),
        (([8, np.nan], 0.1), {}, "scores"),
        (([8, 9], -0.1), {}, "dt"),
        (([8, 9], 0.0), {}, "dt"),
        (([8, 9], np.nan), {}, "dt"),
        (([8, 9], [0.1, 0.1, 0.1]), {}, "dt"),
        (([8, 9], 0.1), {"eps_e": np.nan}, "eps_e"),
        ((["a", "b"], 0.1), {}, "scores"),
    ],
)
def test_effort_rejects_bad_inputs(args, kwargs, name):
    with pytest.raises(InvalidValueError, match=name):
        effort_score(*args, **kwargs)


def test_efforts_in_one_pass_equal_each_method():
    import numpy as np

    from doffsim.metrics.scene_metrics import effort_from_trajectory, efforts_from_trajectory
    from doffsim.scene.build import build_scene

    model, handle = build_scene("p50-female", (0.8, 0.0, np.pi))
    n = 40
    qpos = np.repeat(handle.home_qpos[None], n, axis=0)
    adr = handle.human.qpos[list(handle.human.joint_names).index("right_shoulder_flexion")]
    qpos[:, adr] = np.linspace(0.0, 2.8, n)  # the arm goes overhead
    trunk = handle.human.qpos[list(handle.human.joint_names).index("lumbar_flexion")]
    qpos[:, trunk] = np.linspace(0.0, 1.0, n)
    times = np.linspace(0.0, 2.0, n)
    both = efforts_from_trajectory(model, handle, times, qpos, eps_e=3.0)
    assert both["reba"] == effort_from_trajectory(model, handle, times, qpos, "reba", eps_e=3.0)
    assert both["rula"] == effort_from_trajectory(model, handle, times, qpos, "rula", eps_e=3.0)
    assert both["reba"] > 0  # the posture gets risky: not a vacuous equality
