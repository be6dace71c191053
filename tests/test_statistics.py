"""The study's paired statistics: Holm's correction, the rank-biserial r, bootstrap intervals."""

import math

import numpy as np
import pytest
from scipy import stats

from doffsim.errors import InvalidValueError
from doffsim.study.statistics import compare_paired, expanded_level, holm, rank_biserial


def test_holm_adjusts_step_down_in_the_given_order_and_skips_nan():
    # Sorted 0.005, 0.01, 0.03, 0.04 -> x4, x3, x2, x1 = 0.02, 0.03, 0.06, 0.04 -> running max.
    assert holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx((0.03, 0.06, 0.06, 0.02), abs=1e-12)
    adjusted = holm([0.5, math.nan, 0.2])  # m = 2: NaN is not a test
    assert adjusted[0] == pytest.approx(0.5) and math.isnan(adjusted[1])
    assert adjusted[2] == pytest.approx(0.4)
    assert holm([0.9, 0.8]) == (1.0, 1.0)  # 0.8 x 2 capped at 1; 0.9 x 1 raised to it
    with pytest.raises(InvalidValueError, match=r"\[0, 1\]"):
        holm([0.5, 1.5])


def test_the_rank_biserial_r_drops_zeros_and_follows_the_signed_ranks():
    # |d| ranks among the non-zero ones: 1 -> 1, 2 -> 2, 3 -> 3; W+ = 4, W- = 2.
    assert float(rank_biserial(np.array([0.0, 1.0, -2.0, 3.0]))) == pytest.approx(1 / 3)
    assert float(rank_biserial(np.array([0.0, 0.0]))) == 0.0
    batch = rank_biserial(np.array([[1.0, 2.0], [-1.0, -2.0], [1.0, -2.0]]))
    np.testing.assert_allclose(batch, [1.0, -1.0, -1 / 3], atol=1e-12)


def test_a_one_signed_comparison_has_wilcoxons_smallest_p_and_r_one():
    a, b = [1.0, 2.0, 3.0, 4.0, 5.0], [0.0, 0.0, 0.0, 0.0, 0.0]
    c = compare_paired(a, b, seed=3)
    assert c.n == 5 and c.pairs_used == 5 and c.mean_difference == pytest.approx(3.0)
    assert c.p == pytest.approx(2 / 2**5)  # the exact test's two-sided minimum
    assert c.r == 1.0 and c.r_ci == (1.0, 1.0)
    assert c.difference_ci[0] <= 3.0 <= c.difference_ci[1]
    assert compare_paired(a, b, seed=3) == c  # seeded
    d = compare_paired([0.3, -1.2, 2.0, 0.1, 0.9, -0.4], [0.0] * 6, seed=1)
    assert d.p == pytest.approx(stats.wilcoxon([0.3, -1.2, 2.0, 0.1, 0.9, -0.4]).pvalue)


def test_degenerate_comparisons_are_reported_not_raised():
    none = compare_paired([], [], seed=0)
    assert none.n == 0 and math.isnan(none.mean_difference) and math.isnan(none.r)
    equal = compare_paired([1.0, 1.0, 1.0], [1.0, 1.0, 1.0], seed=0)
    assert math.isnan(equal.p) and equal.r == 0.0 and equal.difference_ci == (0.0, 0.0)
    one = compare_paired([2.0], [1.0], seed=0)
    assert one.mean_difference == 1.0 and all(math.isnan(v) for v in one.difference_ci)
    two = compare_paired([2.0, 0.5], [1.0, 1.0], seed=0)  # too few pairs for an interval
    assert all(math.isnan(v) for v in two.difference_ci + two.r_ci)
    few = compare_paired([1.0, 1.0, 3.0], [0.0, 0.0, 0.0], seed=0)  # two distinct values
    assert few.difference_ci[0] <= few.mean_difference <= few.difference_ci[1]
    with pytest.raises(InvalidValueError, match="one length"):
        compare_paired([1.0, 2.0], [1.0], seed=0)
    with pytest.raises(InvalidValueError, match="finite"):
        compare_paired([1.0, math.nan], [1.0, 2.0], seed=0)


def test_the_expanded_level_widens_small_samples_toward_the_nominal_one():
    assert expanded_level(10) == pytest.approx(0.9829, abs=1e-4)
    assert 0.95 < expanded_level(1000) < 0.951


def test_the_bootstrap_interval_covers_the_true_mean_difference():
    """≥ 93 % of 200 synthetic paired samples (10 pairs, the study's, true difference 0.3)."""
    rng = np.random.default_rng(20261224)
    covered = 0
    for k in range(200):
        b = rng.normal(1.0, 0.5, 10)
        a = b + rng.normal(0.3, 1.0, 10)
        low, high = compare_paired(a, b, seed=k, n_resamples=2000).difference_ci
        covered += low <= 0.3 <= high
    assert covered >= 186
