"""Point-to-capsule distances of the planning costs: known answers and the two forms agree."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from doffsim.pipelines.capsules import (
    Capsules,
    nearest_capsule_distance,
    nearest_capsule_distance_within,
    point_capsule_distance,
)


def _capsules(a, b, r):
    a, b = np.atleast_2d(a).astype(float), np.atleast_2d(b).astype(float)
    return Capsules(a, b, np.atleast_1d(np.asarray(r, dtype=float)),
                    np.zeros(len(a), dtype=np.int64))


def test_known_distances_to_one_capsule():
    # A capsule along x from 0 to 1, radius 0.1.
    caps = _capsules([0, 0, 0], [1, 0, 0], 0.1)
    points = np.array([[0.5, 0.3, 0.0],   # beside the segment: 0.3 - 0.1
                       [-0.4, 0.0, 0.3],  # beyond the end a: 0.5 - 0.1
                       [1.0, 0.0, 0.05]])  # inside: -0.05
    expected = np.array([0.2, 0.4, -0.05])
    np.testing.assert_allclose(point_capsule_distance(points, caps)[:, 0], expected, atol=1e-12)
    np.testing.assert_allclose(nearest_capsule_distance(points, caps), expected, atol=1e-12)


def test_nearest_picks_the_closest_capsule_and_a_point_capsule_is_a_sphere():
    caps = _capsules([[0, 0, 0], [2, 0, 0]], [[0, 0, 1], [2, 0, 0]], [0.1, 0.2])
    points = np.array([[1.5, 0.0, 0.0], [0.3, 0.0, 0.5]])
    np.testing.assert_allclose(nearest_capsule_distance(points, caps), [0.3, 0.2], atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), m=st.integers(1, 8))
def test_nearest_equals_the_minimum_of_the_batched_form(seed, m):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(m, 3))
    b = a + rng.normal(size=(m, 3)) * rng.choice([0.0, 0.3], size=(m, 1))  # some degenerate
    caps = _capsules(a, b, rng.uniform(0.01, 0.2, m))
    points = rng.normal(size=(3, 5, 4, 3))
    np.testing.assert_allclose(nearest_capsule_distance(points, caps),
                               point_capsule_distance(points, caps).min(axis=-1),
                               atol=1e-9)  # [m]: the two expansions round differently


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), m=st.integers(1, 8),
       within=st.floats(0.0, 1.0))
def test_within_is_exact_below_the_margin_and_far_above_it(seed, m, within):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(m, 3)) * 0.3
    b = a + rng.normal(size=(m, 3)) * 0.2
    caps = _capsules(a, b, rng.uniform(0.01, 0.2, m))
    points = rng.normal(size=(4, 50, 3)) * 1.5  # many well outside the capsules' box
    full = nearest_capsule_distance(points, caps)
    near = nearest_capsule_distance_within(points, caps, within)
    below = full < within
    np.testing.assert_array_equal(near[below], full[below])  # the same numbers, bit for bit
    skipped = np.isinf(near)
    assert np.all(full[skipped] >= within)  # only points at or beyond the margin are skipped
    np.testing.assert_array_equal(near[~skipped], full[~skipped])
