"""The *linearizable env* contract that :class:`~pps_explore.PlannerExplorer` needs.

An environment meets the contract when its ``unwrapped`` object has:

- ``state_space``: a :class:`gymnasium.spaces.Box` with the planner's state bounds,
  used for sampling targets and for coverage;
- ``get_state() -> np.ndarray`` and ``set_state(state) -> None``: the full simulator
  state, with an exact round trip;
- ``linearize(state, action) -> (A, B, c)``: continuous-time affine dynamics,
  ``d/dt x ≈ A (x - state) + B (u - action) + c`` with ``c = f(state, action)``;
- ``dt``: the control period in seconds (float).

Optionally ``state_difference(a, b)``: ``a - b`` with angles and wrapped positions
folded into their principal range; plain subtraction when absent.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import gymnasium as gym
import numpy as np
from numpy.typing import ArrayLike, NDArray

REQUIRED_MEMBERS: tuple[str, ...] = ("state_space", "get_state", "set_state", "linearize", "dt")
"""The members an env must have, in the order the docs list them."""

_CALLABLE_MEMBERS = frozenset({"get_state", "set_state", "linearize"})


@runtime_checkable
class LinearizableEnv(Protocol):
    """Structural type of an env that the planner can steer."""

    state_space: gym.spaces.Box
    dt: float

    def get_state(self) -> NDArray[np.float64]:
        """Return a copy of the full simulator state."""
        ...

    def set_state(self, state: ArrayLike) -> None:
        """Put the simulator into ``state`` exactly."""
        ...

    def linearize(
        self, state: ArrayLike, action: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Return continuous-time ``(A, B, c)`` of the dynamics at ``(state, action)``."""
        ...


def missing_members(env: Any) -> list[str]:
    """List the contract members that ``env`` (not unwrapped) lacks or has in the wrong form.

    Args:
        env: The object to check.

    Returns:
        Names of missing members; empty when the contract is met.
    """
    missing = []
    for name in REQUIRED_MEMBERS:
        value = getattr(env, name, None)
        if value is None:
            missing.append(name)
        elif name in _CALLABLE_MEMBERS and not callable(value):
            missing.append(name)
        elif name == "state_space" and not isinstance(value, gym.spaces.Box):
            missing.append(name)
    return missing


def require_linearizable(env: gym.Env | Any) -> LinearizableEnv:
    """Return ``env.unwrapped`` if it meets the contract, else raise a clear ``TypeError``.

    Args:
        env: A Gymnasium env, wrapped or not.

    Returns:
        The unwrapped env, typed as :class:`LinearizableEnv`.

    Raises:
        TypeError: If a contract member is missing; the message names each one.
    """
    base = getattr(env, "unwrapped", env)
    missing = missing_members(base)
    if missing:
        raise TypeError(
            f"{type(base).__name__} does not meet the linearizable-env contract: missing "
            f"{', '.join(missing)} (needed: {', '.join(REQUIRED_MEMBERS)}); implement them on the "
            "env as described in docs/environments.md#the-linearizable-env-contract, or give "
            "it get_state/set_state and use pps_explore.FiniteDifferenceAdapter (MuJoCo envs: "
            "pps_explore.MujocoAdapter)"
        )
    return base  # type: ignore[return-value]


def state_difference(env: Any, a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
    """``a - b`` folded by ``env.state_difference`` when the env has one.

    Args:
        env: An env meeting the contract (unwrapped).
        a: States, shape ``(..., n)``.
        b: States, broadcastable against ``a``.

    Returns:
        The differences, shape of the broadcast.
    """
    diff = getattr(env, "state_difference", None)
    if diff is not None:
        return np.asarray(diff(a, b), dtype=np.float64)
    return np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)
