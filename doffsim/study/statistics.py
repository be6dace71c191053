"""Paired comparisons of unassisted against assisted trials, as a paper would report them.

Per item, the unassisted and assisted values of the subjects that have both
(:func:`compare_paired`): the mean paired difference with a bootstrap 95 %
confidence interval (BCa, ``scipy.stats.bootstrap``, resampling the pairs;
"expanded" for small samples, Hesterberg 2015: the level whose normal
quantile is sqrt(n / (n - 1)) times Student's t quantile, 0.983 for 10
pairs, because a bootstrap interval of a mean is too narrow for few pairs:
measured over 400 normal samples of 10 pairs, the plain BCa interval
covered the true mean 90.0 % of the time, the expanded one 94.5 %),
the Wilcoxon signed-rank test (two-sided; pairs with equal values carry no
sign and are dropped, Wilcoxon's rule) and the matched-pairs rank-biserial
correlation r (Kerby 2014: the signed ranks' share, positive when the first
value is higher) with a bootstrap percentile interval. Across the items of
one table the Wilcoxon p-values are corrected with Holm's step-down method
(:func:`holm`), which keeps the family-wise error rate for any dependence
between the items. Every random draw comes from the seed given.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

from doffsim.errors import InvalidValueError
from doffsim.validation import check_count

#: Bootstrap resamples per interval (scipy's default).
BOOTSTRAP_RESAMPLES = 9999
#: The intervals' confidence level.
CONFIDENCE = 0.95
#: Fewest pairs a bootstrap interval is given for (two pairs have three
#: distinct resample means, and the expanded level of two is 1).
MIN_PAIRS = 3


@dataclass(frozen=True)
class PairedComparison:
    """One item's unassisted-against-assisted comparison (``a`` against ``b``).

    Attributes:
        n: Pairs compared.
        mean_difference: Mean of ``a - b`` [the metric's unit]; NaN without pairs.
        difference_ci: Its bootstrap 95 % interval (low, high), expanded (see
            the module docstring); NaN below :data:`MIN_PAIRS` pairs, the mean
            itself where every difference is the same.
        p: Wilcoxon signed-rank p-value (two-sided); NaN when no pair differs.
        r: Matched-pairs rank-biserial correlation in [-1, 1] (0 when no pair
            differs, NaN without pairs).
        r_ci: Its bootstrap percentile 95 % interval; NaN below :data:`MIN_PAIRS` pairs.
        pairs_used: Pairs with a difference (the Wilcoxon test's n).
    """

    n: int
    mean_difference: float
    difference_ci: tuple[float, float]
    p: float
    r: float
    r_ci: tuple[float, float]
    pairs_used: int


def rank_biserial(d: np.ndarray) -> np.ndarray:
    """Matched-pairs rank-biserial r of differences along the last axis (zeros dropped).

    ``(W+ - W-) / (W+ + W-)`` with the signed ranks of ``|d|`` among the
    non-zero differences; 0 where every difference is 0.
    """
    d = np.asarray(d, dtype=float)
    zeros = np.sum(d == 0, axis=-1, keepdims=True)
    # Zeros tie at the lowest |d|: the others' ranks among the non-zero ones are theirs - zeros.
    ranks = stats.rankdata(np.abs(d), axis=-1) - zeros
    w_plus = np.sum(np.where(d > 0, ranks, 0.0), axis=-1)
    w_minus = np.sum(np.where(d < 0, ranks, 0.0), axis=-1)
    total = w_plus + w_minus
    return np.divide(w_plus - w_minus, total, out=np.zeros_like(total), where=total > 0)


def _mean_interval(d: np.ndarray, n_resamples: int,
                   rng: np.random.Generator) -> tuple[float, float]:
    """The expanded BCa interval of the mean of ``d``; percentile where BCa is undefined.

    BCa needs the jackknife's acceleration, which a sample with few distinct
    values can leave undefined (scipy then warns and gives NaN): the
    percentile interval at the same level stands in.
    """
    for method in ("BCa", "percentile"):
        with warnings.catch_warnings(record=True) as caught, np.errstate(all="ignore"):
            warnings.simplefilter("always")
            result = stats.bootstrap((d,), np.mean, n_resamples=n_resamples,
                                     confidence_level=expanded_level(d.size), method=method,
                                     random_state=rng)
        ci = (float(result.confidence_interval.low), float(result.confidence_interval.high))
        if not caught and all(math.isfinite(v) for v in ci):
            return ci
    return (math.nan, math.nan)


def expanded_level(n: int, confidence: float = CONFIDENCE) -> float:
    """The bootstrap level of an expanded ``confidence`` interval of a mean of ``n`` values.

    ``1 - 2 Φ(-sqrt(n / (n - 1)) t_{n-1}((1 + confidence) / 2))`` (Hesterberg 2015).
    """
    t = stats.t.ppf(0.5 * (1.0 + confidence), n - 1) * math.sqrt(n / (n - 1))
    return float(1.0 - 2.0 * stats.norm.sf(t))


def compare_paired(a: Sequence[float], b: Sequence[float], seed: int,
                   n_resamples: int = BOOTSTRAP_RESAMPLES) -> PairedComparison:
    """The paired comparison of ``a`` against ``b`` (see the module docstring).

    Args:
        a: The first condition's values, one per subject.
        b: The second condition's values, for the same subjects in the same order.
        seed: Seed of the bootstrap resampling.
        n_resamples: Bootstrap resamples.

    Raises:
        InvalidValueError: For sequences of different lengths or values that
            are not finite, or a bad seed or resample count.
    """
    seed = check_count("seed", seed, 0, 2**63 - 1)
    n_resamples = check_count("n_resamples", n_resamples, 100, 10**7)
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if x.ndim != 1 or x.shape != y.shape:
        raise InvalidValueError(f"the paired values must be two sequences of one length; got "
                                f"shapes {x.shape} and {y.shape}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise InvalidValueError("the paired values must be finite numbers")
    d = x - y
    n = int(d.size)
    nan2 = (math.nan, math.nan)
    if n == 0:
        return PairedComparison(0, math.nan, nan2, math.nan, math.nan, nan2, 0)
    mean = float(d.mean())
    used = int(np.count_nonzero(d))
    p = float(stats.wilcoxon(d[d != 0], zero_method="wilcox").pvalue) if used else math.nan
    r = float(rank_biserial(d))
    if n < MIN_PAIRS:
        return PairedComparison(n, mean, nan2, p, r, nan2, used)
    rng = np.random.default_rng(seed)
    # Where every difference is the same, so is every resample: the interval is the point.
    difference_ci = (mean, mean) if np.ptp(d) == 0.0 else _mean_interval(d, n_resamples, rng)
    # r over resampled pairs: its distribution is discrete, so percentile, not BCa.
    resampled = d[rng.integers(0, n, size=(n_resamples, n))]
    low, high = np.percentile(rank_biserial(resampled), [50 * (1 - CONFIDENCE),
                                                         50 * (1 + CONFIDENCE)])
    return PairedComparison(n, mean, difference_ci, p, r, (float(low), float(high)), used)


def holm(p_values: Sequence[float]) -> tuple[float, ...]:
    """Holm's step-down adjusted p-values, in the given order (NaN stays NaN, not counted).

    The k-th smallest of m p-values becomes ``max over j <= k of
    min(1, (m - j + 1) p_(j))`` (Holm 1979).
    """
    p = np.asarray(p_values, dtype=float)
    if p.ndim != 1 or np.any(p[~np.isnan(p)] < 0) or np.any(p[~np.isnan(p)] > 1):
        raise InvalidValueError(f"p-values must be a sequence of numbers in [0, 1] or NaN; "
                                f"got {p_values!r}")
    out = np.full(p.shape, math.nan)
    valid = np.flatnonzero(~np.isnan(p))
    order = valid[np.argsort(p[valid], kind="stable")]
    m = order.size
    adjusted = np.minimum(1.0, (m - np.arange(m)) * p[order])
    out[order] = np.maximum.accumulate(adjusted)
    return tuple(float(v) for v in out)
