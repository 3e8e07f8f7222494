import math

import numpy as np
import pytest

from pps_explore.metrics import bin_indices, coverage, coverage_divisions


def _coverage_by_hand(points, low, high):
    """Independent re-computation: Python integers, a set of bin tuples."""
    n, d = len(points), len(low)
    div = 1
    while div**d < n / 5:  # smallest div with div^d >= N/5, i.e. ceil((N/5)^(1/d))
        div += 1
    bins = set()
    for p in points:
        key = []
        for x, lo, hi in zip(p, low, high, strict=True):
            i = int(math.floor((x - lo) / (hi - lo) * div))
            key.append(min(max(i, 0), div - 1))
        bins.add(tuple(key))
    return 100.0 * len(bins) / div**d * max(div**d / n, 1.0)


@pytest.mark.parametrize(
    ("n", "d", "expected"),
    [(100_000, 2, 142), (100_000, 4, 12), (1000, 3, 6), (5000, 3, 10), (1280, 4, 4), (3, 2, 1)],
)
def test_divisions(n: int, d: int, expected: int) -> None:
    assert coverage_divisions(n, d) == expected
    assert expected**d >= n / 5 and (expected - 1) ** d < n / 5 or expected == 1


@pytest.mark.parametrize("seed", range(5))
def test_coverage_matches_independent_computation(seed: int) -> None:
    rng = np.random.default_rng(seed)
    d = int(rng.integers(1, 5))
    n = int(rng.integers(10, 3000))
    low = rng.uniform(-5, 0, d)
    high = low + rng.uniform(0.5, 5, d)
    # clustered points, some on the bounds, some outside
    points = rng.normal((low + high) / 2, (high - low) / 6, size=(n, d))
    points[: n // 10] = high
    points[n // 10 : n // 5] = low
    assert coverage(points, low, high) == pytest.approx(_coverage_by_hand(points, low, high))


def test_upper_bound_is_in_last_bin() -> None:
    idx = bin_indices(np.array([[1.0, 0.0], [0.999, 0.5]]), [0, 0], [1, 1], 4)
    np.testing.assert_array_equal(idx, [[3, 0], [3, 2]])


def test_uniform_data_covers_nearly_everything() -> None:
    points = np.random.default_rng(0).uniform(0, 1, (100_000, 2))
    # 142^2 bins, ~4.96 points each: P(empty) = exp(-4.96) = 0.7 %
    assert coverage(points, [0, 0], [1, 1]) == pytest.approx(100 * (1 - np.exp(-4.96)), abs=0.3)


def test_one_bin_and_scaling() -> None:
    # 1,000 points in one corner: one of 6^3 = 216 bins, 216 < N so no scaling
    points = np.zeros((1000, 3))
    assert coverage(points, [0, 0, 0], [1, 1, 1]) == pytest.approx(100 / 216)
    # 10 distinct points in 4-D: 2^4 = 16 bins > N = 10, scaled by 16/10
    corners = np.array([[i >> k & 1 for k in range(4)] for i in range(10)], dtype=float)
    assert coverage(corners, [0] * 4, [1] * 4) == pytest.approx(100 * 10 / 16 * 16 / 10)


@pytest.mark.parametrize(
    ("points", "low", "high", "match"),
    [
        (np.zeros((0, 2)), [0, 0], [1, 1], "non-empty"),
        (np.zeros((5, 3)), [0, 0], [1, 1], "dimensions"),
        (np.zeros((5, 2)), [0, -np.inf], [1, 1], "finite"),
        (np.zeros((5, 2)), [0, 1], [1, 1], "high > low"),
    ],
)
def test_bad_input(points, low, high, match) -> None:
    with pytest.raises(ValueError, match=match):
        coverage(points, low, high)
