"""Probability of improvement of one method over another, and its exact rank test.

With a handful of seeds a side, a median and an IQR say little about whether two methods
differ. The results tables add, for the method the paper is about (PPS) against each
other one, two numbers over every pair of seeds:

- :func:`probability_of_improvement`: the chance that a seed of the first, drawn at
  random, ends above one of the second, ties counting half: the Mann-Whitney U statistic
  over the ``n * m`` pairs (rliable's "probability of improvement", Agarwal et al., 2021).
  0.5 is no difference, 1 is every pair won.
- :func:`rank_sum_p_value`: the two-sided p-value of the test that both samples come from
  one distribution, exact: every way of splitting the ``n + m`` values into ``n`` and
  ``m`` is counted, ties given their mid-ranks (no normal approximation, which a handful
  of seeds does not justify), and the smaller tail doubled, as scipy does (with ties,
  U's distribution can be lopsided, and doubling is the conservative reading). With
  ``n`` and ``m`` seeds it can be no smaller than ``2 / C(n + m, n)``: 0.1 with three
  seeds a side, so the quick preset can never reach 0.05, however far apart its seeds
  are.
- :func:`holm_adjusted`: a table of those p-values, one per env and method, is many
  tests at once; Holm's step-down adjustment of them bounds the chance that any of the
  differences an adjusted ``p`` below a level shows is chance (the family-wise error
  rate) at that level, without assuming the tests independent.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Sequence

import numpy as np
from scipy.stats import rankdata

__all__ = ["EXACT_LIMIT", "holm_adjusted", "probability_of_improvement", "rank_sum_p_value"]

EXACT_LIMIT = 200_000
"""The most splits :func:`rank_sum_p_value` enumerates (``C(20, 10)`` is 184,756: ten
seeds a side, the paper's protocol). Past it, the normal approximation with a tie
correction is used."""


def _check(first: Sequence[float], second: Sequence[float]) -> None:
    if not first or not second:
        raise ValueError(f"need at least one value a side, got {len(first)} and {len(second)}")
    if any(math.isnan(v) for v in (*first, *second)):
        raise ValueError("the values must not be NaN")


def probability_of_improvement(first: Sequence[float], second: Sequence[float]) -> float:
    """P(X > Y) + P(X = Y) / 2 for X drawn from ``first`` and Y from ``second``.

    Raises:
        ValueError: a side is empty, or a value is NaN.
    """
    _check(first, second)
    x = np.asarray(first, dtype=float)[:, None]
    y = np.asarray(second, dtype=float)[None, :]
    wins = np.count_nonzero(x > y)
    ties = np.count_nonzero(x == y)
    return (wins + ties / 2) / (x.size * y.size)


@functools.lru_cache(maxsize=8)  # the largest, C(20, 10) rows of 10, is 15 MB
def _splits(total: int, size: int) -> np.ndarray:
    """Every ``size``-subset of ``range(total)``, one per row."""
    combos = itertools.combinations(range(total), size)
    flat = np.fromiter(itertools.chain.from_iterable(combos), dtype=np.int64)
    return flat.reshape(-1, size)


def rank_sum_p_value(first: Sequence[float], second: Sequence[float]) -> float:
    """Two-sided p-value of the Wilcoxon-Mann-Whitney rank-sum test of no difference.

    Twice the smaller tail: the fraction of the ``C(n + m, n)`` splits of the pooled
    values whose U (ties at mid-ranks) is at least the observed one, or at most it,
    whichever is smaller, doubled and capped at 1 (the convention of
    ``scipy.stats.mannwhitneyu`` and ``scipy.stats.permutation_test``; with ties the
    distribution of U need not be symmetric). 1.0 when the two samples cannot be told
    apart at all. Past :data:`EXACT_LIMIT` splits, the normal approximation with a tie
    correction.

    Raises:
        ValueError: a side is empty, or a value is NaN.
    """
    _check(first, second)
    n, m = len(first), len(second)
    pooled = np.asarray([*first, *second], dtype=float)
    # Twice the mid-ranks are whole numbers, so that the rank sums below compare exactly.
    ranks = np.rint(2 * rankdata(pooled)).astype(np.int64)
    # Twice the rank sum of the first (an integer); 2U is it less n (n + 1), centred on n m.
    observed = int(ranks[:n].sum())
    if math.comb(n + m, n) <= EXACT_LIMIT:
        sums = ranks[_splits(n + m, n)].sum(axis=1)
        tail = min(np.count_nonzero(sums >= observed), np.count_nonzero(sums <= observed))
        return float(min(1.0, 2 * tail / len(sums)))
    observed = abs(observed - n * (n + 1) - n * m)
    _, tie_counts = np.unique(pooled, return_counts=True)
    total = n + m
    variance = n * m / 12 * (total + 1 - (tie_counts**3 - tie_counts).sum() / (total * (total - 1)))
    if variance <= 0:
        return 1.0
    z = observed / 2 / math.sqrt(variance)
    return float(math.erfc(z / math.sqrt(2)))


def holm_adjusted(p_values: Sequence[float]) -> list[float]:
    """Holm's step-down adjustment of a family of p-values, in the order given.

    Sorted ascending, the ``i``-th smallest (from 0) is multiplied by ``k - i`` for ``k``
    p-values, capped at 1, and each adjusted value is the largest of those up to its own
    (so the order of the adjusted values is the order of the raw ones). A hypothesis is
    rejected at level ``alpha`` by Holm's procedure exactly when its adjusted value is at
    most ``alpha`` (Holm, 1979; ``statsmodels``' ``multipletests(method="holm")``).

    Raises:
        ValueError: a p-value is NaN or outside [0, 1].
    """
    values = [float(p) for p in p_values]
    if any(not 0.0 <= p <= 1.0 for p in values):  # NaN fails both comparisons
        raise ValueError(f"p-values must be in [0, 1], got {values}")
    adjusted = [0.0] * len(values)
    running = 0.0
    for rank, index in enumerate(sorted(range(len(values)), key=values.__getitem__)):
        running = max(running, min(1.0, (len(values) - rank) * values[index]))
        adjusted[index] = running
    return adjusted
