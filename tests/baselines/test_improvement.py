"""The probability of improvement and the exact rank-sum test, against scipy's."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy import stats

from baselines import improvement
from baselines.improvement import probability_of_improvement, rank_sum_p_value


def _pairs_won(first: list[float], second: list[float]) -> float:
    """Every pair counted by hand: a win 1, a tie 1/2."""
    score = sum(1.0 if x > y else 0.5 if x == y else 0.0 for x in first for y in second)
    return score / (len(first) * len(second))


def _u(x: np.ndarray, y: np.ndarray, axis: int = -1) -> np.ndarray:
    return stats.mannwhitneyu(x, y, axis=axis, method="asymptotic").statistic


@pytest.mark.parametrize("seed", range(6))
def test_probability_of_improvement_counts_every_pair(seed: int) -> None:
    rng = np.random.default_rng(seed)
    first = list(rng.integers(0, 4, size=rng.integers(1, 8)).astype(float))
    second = list(rng.integers(0, 4, size=rng.integers(1, 8)).astype(float))
    assert probability_of_improvement(first, second) == pytest.approx(_pairs_won(first, second))
    u = stats.mannwhitneyu(first, second, method="asymptotic").statistic
    assert probability_of_improvement(first, second) == pytest.approx(
        u / (len(first) * len(second))
    )


def test_probability_of_improvement_edges() -> None:
    assert probability_of_improvement([3.0, 4.0], [1.0, 2.0, 2.5]) == 1.0
    assert probability_of_improvement([1.0], [2.0, 3.0]) == 0.0
    assert probability_of_improvement([0.0, 1.0], [0.0, 1.0]) == 0.5
    assert probability_of_improvement([-0.0], [0.0]) == 0.5  # -0.0 == 0.0: a tie


@pytest.mark.parametrize("n, m", [(3, 3), (4, 9), (6, 4), (9, 10), (1, 5)])
def test_p_value_without_ties_is_scipys_exact_one(n: int, m: int) -> None:
    rng = np.random.default_rng(10 * n + m)
    for shift in (0.0, 0.7, 3.0):
        first = list(rng.normal(shift, 1.0, size=n))
        second = list(rng.normal(0.0, 1.0, size=m))
        want = stats.mannwhitneyu(first, second, method="exact").pvalue
        assert rank_sum_p_value(first, second) == pytest.approx(want, rel=1e-12)


@pytest.mark.parametrize(
    "first, second",
    [
        ([0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0], [1.0, 1.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0]),
        ([1.0, 1.0, 1.0], [0.0, 0.0, 0.0]),
        ([77.3, 77.3, 78.0, 79.0], [0.5, 0.5, 0.5, 1.4, 9.1]),
        ([2.0, 2.0], [2.0, 2.0, 2.0]),
        ([5.0, 1.0, 3.0, 3.0, 2.0], [3.0, 4.0, 4.0, 0.0]),
    ],
)
def test_p_value_with_ties_is_the_exact_permutation_one(
    first: list[float], second: list[float]
) -> None:
    """With ties, scipy's exact ``mannwhitneyu`` does not apply: enumerate the splits."""
    want = stats.permutation_test(
        (first, second),
        _u,
        permutation_type="independent",
        alternative="two-sided",
        n_resamples=np.inf,
    ).pvalue
    assert rank_sum_p_value(first, second) == pytest.approx(min(1.0, want), rel=1e-12)


def test_p_value_floor_is_two_over_the_splits() -> None:
    """Three seeds a side, all won: 2/20, never below 0.05 (the quick preset's case)."""
    assert rank_sum_p_value([4.0, 5.0, 6.0], [1.0, 2.0, 3.0]) == pytest.approx(0.1)
    assert rank_sum_p_value([1.0, 1.0], [1.0, 1.0, 1.0]) == 1.0


def test_p_value_past_the_exact_limit_is_scipys_normal_approximation(monkeypatch) -> None:
    monkeypatch.setattr(improvement, "EXACT_LIMIT", 10)
    first = [0.0, 1.0, 1.0, 2.0, 3.0, 3.0, 5.0]
    second = [1.0, 2.0, 2.0, 4.0, 6.0, 7.0, 7.0, 8.0]
    want = stats.mannwhitneyu(first, second, method="asymptotic", use_continuity=False).pvalue
    assert rank_sum_p_value(first, second) == pytest.approx(want, rel=1e-9)


def test_splits_are_every_subset() -> None:
    splits = improvement._splits(6, 2)
    assert [tuple(s) for s in splits] == list(itertools.combinations(range(6), 2))


@pytest.mark.parametrize("bad", [([], [1.0]), ([1.0], []), ([float("nan")], [1.0])])
def test_bad_input_is_refused(bad: tuple[list[float], list[float]]) -> None:
    with pytest.raises(ValueError, match="need at least one|NaN"):
        probability_of_improvement(*bad)
    with pytest.raises(ValueError, match="need at least one|NaN"):
        rank_sum_p_value(*bad)


def _holm_rejects(p_values: list[float], alpha: float) -> set[int]:
    """Holm's procedure as he states it, to check the adjusted values against.

    Step down the sorted p-values, stop at the first one above ``alpha / (k - i)``,
    reject every one before it.
    """
    order = sorted(range(len(p_values)), key=lambda i: p_values[i])
    rejected: set[int] = set()
    for step, index in enumerate(order):
        if p_values[index] > alpha / (len(p_values) - step):
            break
        rejected.add(index)
    return rejected


def test_holm_adjusted_values_by_hand() -> None:
    # sorted: 0.005 x 4 = 0.02, 0.01 x 3 = 0.03, 0.03 x 2 = 0.06, 0.04 x 1 -> max 0.06
    got = improvement.holm_adjusted([0.01, 0.04, 0.03, 0.005])
    assert got == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert improvement.holm_adjusted([0.4]) == [0.4] and improvement.holm_adjusted([]) == []
    assert improvement.holm_adjusted([0.6, 0.7]) == [1.0, 1.0]  # capped
    for bad in ([0.5, float("nan")], [1.5], [-0.1]):
        with pytest.raises(ValueError, match=r"p-values must be in \[0, 1\]"):
            improvement.holm_adjusted(bad)


@pytest.mark.parametrize("seed", range(8))
def test_holm_adjusted_rejects_what_the_step_down_procedure_rejects(seed: int) -> None:
    """An adjusted p at most alpha is a rejection by Holm's procedure at alpha.

    And only that, at every level below 1, the adjusted values themselves included (the
    edge cases; at 1 every capped value is "rejected", as with any adjustment that caps).
    """
    rng = np.random.default_rng(seed)
    k = int(rng.integers(2, 17))
    p_values = list(rng.choice([0.001, 0.002, 0.01, 0.02, 0.05, 0.2, 1.0], size=k))
    p_values += list(rng.uniform(0, 0.2, size=k))  # ties among the first k, then none
    adjusted = improvement.holm_adjusted(p_values)
    for alpha in (*np.linspace(0.0, 0.99, 100), *(a for a in adjusted if a < 1.0)):
        by_value = {i for i, a in enumerate(adjusted) if a <= alpha}
        assert by_value == _holm_rejects(p_values, alpha), alpha
