"""Argument checks shared by the API and the baselines' collectors."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def is_integer(value: Any) -> bool:
    """Whether ``value`` is an integer (Python's or NumPy's), and not a bool."""
    return isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)


def is_real(value: Any) -> bool:
    """Whether ``value`` is a finite real number (int, float or NumPy's), not a bool."""
    return (
        isinstance(value, int | float | np.integer | np.floating)
        and not isinstance(value, bool | np.bool_)
        and math.isfinite(value)
    )


def check_positive_int(name: str, value: Any) -> int:
    """``value`` as an ``int``; ``ValueError`` unless it is an integer >= 1 (not a bool).

    Args:
        name: The argument's name, for the message (``n_steps must be ...``).
        value: What was passed.
    """
    if not is_integer(value) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def check_seed(value: Any, name: str = "seed") -> int:
    """``value`` as an ``int``; ``ValueError`` unless it is an integer >= 0 (not a bool).

    NumPy integers (``np.arange(10)``'s items) are accepted and returned as ``int``, so
    they can go to Gymnasium's ``reset(seed=...)`` and into JSON metadata.

    Args:
        value: What was passed.
        name: The argument's name, for the message (``seed must be ...``).
    """
    if not is_integer(value) or value < 0:
        raise ValueError(f"{name} must be an integer >= 0, got {value!r}")
    return int(value)
