"""State-space coverage, the paper's exploration measure (Section "Comparing data generation").

The state space is cut into uniform bins, the same number of divisions along every
dimension, ``divisions = ceil((N / 5) ** (1 / d))`` for ``N`` points in ``d``
dimensions, so that uniformly spread data would put five points in a bin on average.
Coverage is the percentage of non-empty bins, scaled by ``max(n_bins / N, 1)`` to
compensate for the ceiling making ``n_bins = divisions ** d`` exceed ``N``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

POINTS_PER_BIN = 5
"""Expected points per bin for uniformly spread data (the paper's choice)."""


def coverage_divisions(n_points: int, n_dims: int) -> int:
    """``ceil((N / 5) ** (1 / d))``: divisions per dimension.

    Args:
        n_points: Number of points ``N`` (positive).
        n_dims: Dimension ``d`` of the state space (positive).

    Returns:
        The number of divisions along each dimension (at least 1).
    """
    if n_points <= 0 or n_dims <= 0:
        raise ValueError(f"need n_points > 0 and n_dims > 0, got {n_points} and {n_dims}")
    ratio = n_points / POINTS_PER_BIN
    divisions = math.ceil(ratio ** (1.0 / n_dims))
    # guard the float root against round-off (e.g. 1000 ** (1/3) = 9.999999999999998)
    rounded = round(ratio ** (1.0 / n_dims))
    if rounded**n_dims >= ratio and rounded < divisions:
        divisions = rounded
    return max(divisions, 1)


def bin_indices(
    points: ArrayLike, low: ArrayLike, high: ArrayLike, divisions: int
) -> NDArray[np.int64]:
    """Per-dimension bin index of each point; the upper bound falls in the last bin.

    Args:
        points: Shape ``(N, d)``.
        low: Lower bounds, shape ``(d,)`` (finite).
        high: Upper bounds, shape ``(d,)`` (finite, ``> low``).
        divisions: Bins per dimension.

    Returns:
        Integer array ``(N, d)`` with values in ``[0, divisions - 1]``; points outside
        the box are put in the nearest edge bin.
    """
    x = np.asarray(points, dtype=np.float64)
    lo = np.asarray(low, dtype=np.float64)
    hi = np.asarray(high, dtype=np.float64)
    idx = np.floor((x - lo) / (hi - lo) * divisions).astype(np.int64)
    return np.clip(idx, 0, divisions - 1)


def coverage(points: ArrayLike, low: ArrayLike, high: ArrayLike) -> float:
    """The paper's coverage, in percent, of ``points`` over the box ``[low, high]``.

    Args:
        points: Visited states, shape ``(N, d)``.
        low: Lower state bounds, shape ``(d,)``.
        high: Upper state bounds, shape ``(d,)``.

    Returns:
        ``100 * non_empty / n_bins * max(n_bins / N, 1)``.

    Raises:
        ValueError: For empty input, shape mismatches, or bounds that are not finite
            with ``high > low``.
    """
    x = np.asarray(points, dtype=np.float64)
    lo = np.asarray(low, dtype=np.float64).reshape(-1)
    hi = np.asarray(high, dtype=np.float64).reshape(-1)
    if x.ndim != 2 or x.shape[0] == 0:
        raise ValueError(f"coverage needs a non-empty (N, d) array of points, got shape {x.shape}")
    if lo.shape != hi.shape or x.shape[1] != lo.shape[0]:
        raise ValueError(
            f"points have {x.shape[1]} dimensions but the bounds have {lo.shape[0]} and "
            f"{hi.shape[0]}"
        )
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(hi > lo)):
        raise ValueError(f"coverage needs finite bounds with high > low, got {lo} and {hi}")
    n, d = x.shape
    divisions = coverage_divisions(n, d)
    n_bins = divisions**d
    idx = bin_indices(x, lo, hi, divisions)
    if n_bins < 2**62:
        flat = np.ravel_multi_index(idx.T, (divisions,) * d)
        non_empty = np.unique(flat).shape[0]
    else:  # too many bins for one int64 index: count distinct rows instead
        non_empty = np.unique(idx, axis=0).shape[0]
    return 100.0 * non_empty / n_bins * max(n_bins / n, 1.0)
