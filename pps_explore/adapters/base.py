"""What every adapter shares: the contract built on a discrete-time step model.

An adapter holds an env's ``unwrapped`` object and gives the planner the
linearizable-env contract (``state_space``, ``dt``, ``get_state``, ``set_state``,
``linearize``, ``state_difference``) plus ``step``.  Subclasses supply the one-step
Jacobians ``(G, H)`` of the env's own transition; this class turns them and the step's
drift into the continuous-time ``(A, B, c)`` with
:func:`~pps_explore.planning.linear.affine_continuize`, so that the MPC, which
discretises ``(A, B, c)`` again, predicts with exactly the env's step model.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import ArrayLike, NDArray

from pps_explore.checks import is_real
from pps_explore.planning.linear import affine_continuize


@dataclass
class AdapterStats:
    """Counters of an adapter.

    Attributes:
        linearizations: ``linearize`` calls.
        first_order: Calls whose step model had no exact continuous-time generator
            (see :func:`~pps_explore.planning.linear.affine_continuize`), so the
            first-order one was used.
    """

    linearizations: int = 0
    first_order: int = 0


class DiscreteTimeAdapter:
    """Base of the adapters (see the module docstring).

    Args:
        env: The env (wrapped or not); its ``unwrapped`` object is stepped.
        state_space: The planner's state bounds (finite), one entry per state coordinate.
        dt: Seconds per env step.
        wrap_periods: Per state coordinate, the period of an angle-like coordinate or
            ``None``; ``state_difference`` folds those.
    """

    def __init__(
        self,
        env: gym.Env,
        state_space: gym.spaces.Box,
        dt: float,
        wrap_periods: tuple[float | None, ...] | None = None,
    ) -> None:
        """Set up the shared parts (see the class docstring)."""
        self.env = env.unwrapped
        self.action_space = env.action_space
        self.observation_space = env.observation_space
        if not isinstance(state_space, gym.spaces.Box):
            raise TypeError(f"state_space must be a gymnasium.spaces.Box, got {state_space!r}")
        low = np.asarray(state_space.low, dtype=np.float64)
        high = np.asarray(state_space.high, dtype=np.float64)
        if not (np.isfinite(low).all() and np.isfinite(high).all() and (high > low).all()):
            raise ValueError(
                f"state_space needs finite bounds with high > low, got low={low}, high={high}"
            )
        self.state_space = gym.spaces.Box(low, high, dtype=np.float64)
        if not (is_real(dt) and dt > 0):
            raise ValueError(f"dt must be a positive number of seconds, got {dt!r}")
        self.dt = float(dt)
        n = low.shape[0]
        periods = wrap_periods if wrap_periods is not None else (None,) * n
        if len(periods) != n:
            raise ValueError(f"wrap_periods needs {n} entries (one per state), got {len(periods)}")
        self.wrap_periods = tuple(periods)
        self._fold = [(j, float(p)) for j, p in enumerate(periods) if p is not None]
        self.stats = AdapterStats()

    # --- what subclasses provide ---------------------------------------------------

    def get_state(self) -> NDArray[np.float64]:
        """The env's state (a copy)."""
        raise NotImplementedError

    def set_state(self, state: ArrayLike) -> None:
        """Put the env into ``state`` exactly."""
        raise NotImplementedError

    def step_jacobians(
        self, state: NDArray[np.float64], action: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """``(G, H, x_next)``: one env step's Jacobians at ``(state, action)`` and its result.

        Called with the env in any state; the caller restores it afterwards.
        """
        raise NotImplementedError

    # --- the contract --------------------------------------------------------------

    def step(self, action: ArrayLike) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """One env step (the unwrapped env's ``step``)."""
        return self.env.step(action)

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        """The unwrapped env's ``reset``."""
        return self.env.reset(**kwargs)

    def state_difference(self, a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
        """``a - b`` with wrapped coordinates folded into ``[-period/2, period/2)``."""
        d = np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)
        if self._fold:
            d = np.array(d, copy=True)
            for j, p in self._fold:
                d[..., j] = (d[..., j] + p / 2) % p - p / 2
        return d

    def linearize(
        self, state: ArrayLike, action: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Continuous-time ``(A, B, c)`` at ``(state, action)`` from the env's step model.

        The env is left in the state it was in before the call.
        """
        x = np.asarray(state, dtype=np.float64).reshape(-1)
        u = np.asarray(action, dtype=np.float64).reshape(-1)
        saved = self.get_state()
        try:
            g_mat, h_mat, x_next = self.step_jacobians(x, u)
        finally:
            self.set_state(saved)
        drift = self.state_difference(x_next, x)
        a_mat, b_mat, c_vec, exact = affine_continuize(g_mat, h_mat, drift, self.dt)
        self.stats.linearizations += 1
        self.stats.first_order += not exact
        return a_mat, b_mat, c_vec
