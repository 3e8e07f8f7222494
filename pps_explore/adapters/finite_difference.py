"""Finite-difference linearisation for any env with an exact ``get_state``/``set_state``."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from numpy.typing import ArrayLike, NDArray

from pps_explore.adapters.base import DiscreteTimeAdapter
from pps_explore.checks import is_real


class FiniteDifferenceAdapter(DiscreteTimeAdapter):
    """Give an env with ``get_state``/``set_state`` the contract by finite differences.

    ``linearize(x, u)`` sets the env to perturbed states and steps it with perturbed
    actions: central differences ``(F(x + ε e_i, u) - F(x - ε e_i, u)) / 2ε`` of the
    env's own step ``F`` (one-sided at an action bound, so the env never clips the
    perturbation; for float32 actions at least ``1e-4`` of the action range, divided by
    the difference of the actions as cast), ``2 (n + m) + 1`` steps per call; then the
    step model is turned into continuous time (see :mod:`pps_explore.adapters.base`).
    ``F`` must be a function of ``(state, action)`` alone, which is what an exact
    ``set_state`` means.

    Args:
        env: The env (wrapped or not).  Its ``unwrapped`` object must have
            ``get_state()`` and ``set_state(state)``.
        state_space: The planner's state bounds; default ``unwrapped.state_space``.
        dt: Seconds per step; default ``unwrapped.dt``.
        wrap_periods: Periods of angle-like state coordinates (``None`` entries for the
            others).
        eps: Perturbation, relative to each coordinate's range (state) or to the action
            range.

    Raises:
        TypeError: If the env has no ``get_state``/``set_state``, or no state bounds or
            ``dt`` were given or found.
    """

    def __init__(
        self,
        env: gym.Env,
        *,
        state_space: gym.spaces.Box | None = None,
        dt: float | None = None,
        wrap_periods: tuple[float | None, ...] | None = None,
        eps: float = 1e-6,
    ) -> None:
        """Wrap ``env`` (see the class docstring)."""
        base = env.unwrapped
        missing = [n for n in ("get_state", "set_state") if not callable(getattr(base, n, None))]
        if missing:
            raise TypeError(
                f"FiniteDifferenceAdapter needs {type(base).__name__}.get_state() and "
                f"set_state(state) (missing: {', '.join(missing)}); for a MuJoCo env use "
                "MujocoAdapter"
            )
        state_space = state_space if state_space is not None else getattr(base, "state_space", None)
        if state_space is None:
            raise TypeError(
                f"{type(base).__name__} has no state_space: pass "
                "FiniteDifferenceAdapter(env, state_space=gymnasium.spaces.Box(low, high))"
            )
        dt = dt if dt is not None else getattr(base, "dt", None)
        if dt is None:
            raise TypeError(
                f"{type(base).__name__} has no dt: pass FiniteDifferenceAdapter(env, dt=seconds)"
            )
        if wrap_periods is None:
            wrap_periods = getattr(base, "wrap_periods", None)
        super().__init__(env, state_space, dt, wrap_periods)  # checked there
        if not (is_real(eps) and 0 < eps < 1e-2):
            raise ValueError(f"eps must be in (0, 0.01) (relative), got {eps!r}")
        self.eps = float(eps)
        box = self.action_space
        self._u_low = np.asarray(box.low, dtype=np.float64).reshape(-1)
        self._u_high = np.asarray(box.high, dtype=np.float64).reshape(-1)
        self._act_shape = box.shape
        self._act_dtype = box.dtype

    def get_state(self) -> NDArray[np.float64]:
        """The env's ``get_state()`` as float64."""
        return np.array(self.env.get_state(), dtype=np.float64).reshape(-1)

    def set_state(self, state: ArrayLike) -> None:
        """The env's ``set_state``."""
        self.env.set_state(np.asarray(state, dtype=np.float64))

    def _f(self, x: NDArray[np.float64], u: NDArray[np.float64]) -> NDArray[np.float64]:
        self.set_state(x)
        self.env.step(u.reshape(self._act_shape).astype(self._act_dtype, copy=False))
        return self.get_state()

    def step_jacobians(
        self, state: NDArray[np.float64], action: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Central (or one-sided) differences of the env's step, see the class docstring."""
        n, m = state.shape[0], action.shape[0]
        width = self.state_space.high - self.state_space.low
        x_next = self._f(state, action)
        g_mat = np.empty((n, n))
        for i in range(n):
            h = self.eps * width[i]
            e = np.zeros(n)
            e[i] = h
            plus, minus = self._f(state + e, action), self._f(state - e, action)
            g_mat[:, i] = self.state_difference(plus, minus) / (2 * h)
        h_mat = np.empty((n, m))
        u_width = np.where(np.isfinite(self._u_high - self._u_low), self._u_high - self._u_low, 2.0)
        # float32 actions: a perturbation well above their resolution, and the span
        # measured between the actions really applied (after the cast)
        rel = max(self.eps, 1e-4) if np.dtype(self._act_dtype).itemsize < 8 else self.eps
        for j in range(m):
            h = rel * u_width[j]
            up, down = action.copy(), action.copy()
            up[j] = min(action[j] + h, self._u_high[j])
            down[j] = max(action[j] - h, self._u_low[j])
            up = up.astype(self._act_dtype).astype(np.float64)
            down = down.astype(self._act_dtype).astype(np.float64)
            span = up[j] - down[j]
            plus = self._f(state, up)
            minus = self._f(state, down)
            h_mat[:, j] = self.state_difference(plus, minus) / span
        return g_mat, h_mat, x_next

    def __repr__(self) -> str:
        """``FiniteDifferenceAdapter(<env>)``."""
        return f"FiniteDifferenceAdapter({type(self.env).__name__})"
