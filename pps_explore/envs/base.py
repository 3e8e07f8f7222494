"""A Gymnasium env whose dynamics are one pure JAX ODE, with exact state access.

Subclasses write the physics once, as static JAX functions:

- ``ode(x, u) -> dx/dt``: the continuous-time dynamics (no clipping, no wrapping);
- ``transition(x, u) -> x_next``: one control period, i.e. the reference integrator
  applied to ``ode`` followed by wrapping and hard limits;
- ``reward_terminated(x, u, x_next) -> (reward, terminated)``.

From these the base class builds one jitted float64 step (transition, reward and
termination in a single call) and ``linearize`` from ``jax.jacfwd`` of ``ode``; the
compiled functions are shared by all instances of a class.

The functions are traced in float64 (see :mod:`pps_explore._jax`). Constants of a
subclass module should be Python floats or NumPy arrays, not ``jnp`` arrays: a
``jnp.array`` made at import time is float32 and silently lowers the precision.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any, ClassVar

import gymnasium as gym
import jax
import jax.numpy as jnp
import numpy as np
from gymnasium import spaces
from numpy.typing import ArrayLike, NDArray

from pps_explore._jax import jit_x64


class JaxODEEnv(gym.Env[NDArray[np.float64], NDArray[np.float32]]):
    """Base class of the paper environments (see the module docstring).

    Class attributes to set in a subclass:
        dt: Control period in seconds.
        state_low: Lower state bounds (the state space, also the observation space).
        state_high: Upper state bounds.
        wrap_periods: Per state dimension, the period of a wrapped coordinate, or
            ``None`` for an ordinary one.
        action_dim: Number of action components; actions live in ``[-1, 1]``.
        start_state: The state ``reset`` returns.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}

    dt: ClassVar[float]
    state_low: ClassVar[tuple[float, ...]]
    state_high: ClassVar[tuple[float, ...]]
    wrap_periods: ClassVar[tuple[float | None, ...]]
    action_dim: ClassVar[int]
    start_state: ClassVar[tuple[float, ...]]

    # Pure JAX functions, provided by subclasses as staticmethods.
    ode: ClassVar[Callable[[jnp.ndarray, jnp.ndarray], jnp.ndarray]]
    transition: ClassVar[Callable[[jnp.ndarray, jnp.ndarray], jnp.ndarray]]
    reward_terminated: ClassVar[
        Callable[[jnp.ndarray, jnp.ndarray, jnp.ndarray], tuple[jnp.ndarray, jnp.ndarray]]
    ]

    def __init__(self, render_mode: str | None = None) -> None:
        """Create the env.

        Args:
            render_mode: Must be ``None``; these envs do not render.

        Raises:
            ValueError: If a render mode is requested.
        """
        if render_mode is not None:
            raise ValueError(
                f"render_mode={render_mode!r} is not supported by {type(self).__name__}; "
                "use render_mode=None"
            )
        self.render_mode = render_mode
        low = np.asarray(self.state_low, dtype=np.float64)
        high = np.asarray(self.state_high, dtype=np.float64)
        self.state_space = spaces.Box(low, high, dtype=np.float64)
        self.observation_space = spaces.Box(low.copy(), high.copy(), dtype=np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(self.action_dim,), dtype=np.float32)
        periods = [np.nan if p is None else float(p) for p in self.wrap_periods]
        self._periods = np.asarray(periods, dtype=np.float64)
        self._wrapped = ~np.isnan(self._periods)
        self._fold = [(int(j), float(self._periods[j])) for j in np.flatnonzero(self._wrapped)]
        self._n = low.shape[0]
        self._step_fn, self._linearize_fn, self._ode_fn = _compiled(type(self))
        self._state: NDArray[np.float64] | None = None

    # --- Gymnasium API -------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float64], dict[str, Any]]:
        """Reset to the start state (deterministic; ``options={"state": s}`` overrides it).

        Args:
            seed: Seeds ``self.np_random`` (the dynamics themselves are deterministic).
            options: Optional ``{"state": array}`` to start from a given state.

        Returns:
            The first observation (the state) and an empty info dict.
        """
        super().reset(seed=seed)
        start = (options or {}).get("state", self.start_state)
        self.set_state(start)
        return self._observation(), {}

    def step(
        self, action: ArrayLike
    ) -> tuple[NDArray[np.float64], float, bool, bool, dict[str, Any]]:
        """Advance one control period.

        Args:
            action: Array of shape ``(action_dim,)``; values are clipped to ``[-1, 1]``.

        Returns:
            ``(observation, reward, terminated, truncated, info)``; ``truncated`` is
            always ``False`` here (the ``TimeLimit`` wrapper truncates).

        Raises:
            gymnasium.error.ResetNeeded: If called before ``reset``.
        """
        if self._state is None:
            raise gym.error.ResetNeeded("Call reset() before step().")
        u = self._action(action)
        out = np.array(self._step_fn(self._state, u))
        self._state = out[: self._n]
        return self._observation(), float(out[self._n]), bool(out[self._n + 1]), False, {}

    # --- linearizable-env contract ----------------------------------------------------

    def get_state(self) -> NDArray[np.float64]:
        """Return a copy of the full state (float64)."""
        if self._state is None:
            raise gym.error.ResetNeeded("Call reset() or set_state() before get_state().")
        return self._state.copy()

    def set_state(self, state: ArrayLike) -> None:
        """Set the full state exactly.

        Args:
            state: Array of shape ``(n,)``.

        Raises:
            ValueError: If the shape is wrong or a value is not finite.
        """
        x = np.array(state, dtype=np.float64)
        if x.shape != (self._n,):
            raise ValueError(
                f"{type(self).__name__}.set_state expects a state of shape ({self._n},), "
                f"got shape {x.shape}"
            )
        if not np.all(np.isfinite(x)):
            raise ValueError(f"{type(self).__name__}.set_state got a non-finite state {x}")
        self._state = x

    def linearize(
        self, state: ArrayLike, action: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Continuous-time affine dynamics at ``(state, action)``.

        ``d/dt x ≈ A (x - state) + B (u - action) + c``, with ``A = ∂f/∂x``,
        ``B = ∂f/∂u`` from ``jax.jacfwd`` and ``c = f(state, action)``.

        Args:
            state: Shape ``(n,)``.
            action: Shape ``(action_dim,)``.

        Returns:
            ``(A, B, c)`` with shapes ``(n, n)``, ``(n, action_dim)``, ``(n,)``.
        """
        x = np.asarray(state, dtype=np.float64).reshape(self._n)
        u = np.asarray(action, dtype=np.float64).reshape(self.action_dim)
        a, b, c = self._linearize_fn(x, u)
        return np.array(a), np.array(b), np.array(c)

    def dynamics(self, state: ArrayLike, action: ArrayLike) -> NDArray[np.float64]:
        """Evaluate the continuous-time ODE ``f(state, action)`` (no clipping)."""
        x = np.asarray(state, dtype=np.float64).reshape(self._n)
        u = np.asarray(action, dtype=np.float64).reshape(self.action_dim)
        return np.array(self._ode_fn(x, u))

    def state_difference(self, a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
        """``a - b`` with wrapped coordinates folded into ``[-period/2, period/2)``.

        Args:
            a: States, shape ``(..., n)``.
            b: States, broadcastable against ``a``.

        Returns:
            The differences.
        """
        d = np.subtract(a, b, dtype=np.float64)  # a new array: folded in place below
        for j, period in self._fold:  # in place, one wrapped column at a time
            col = d[..., j]
            col -= period * np.floor(col * (1.0 / period) + 0.5)
        return d

    # --- helpers ---------------------------------------------------------------------

    def _action(self, action: ArrayLike) -> NDArray[np.float64]:
        u = np.asarray(action, dtype=np.float64)
        if u.size != self.action_dim:
            raise ValueError(
                f"{type(self).__name__} expects an action of shape ({self.action_dim},), "
                f"got shape {u.shape}"
            )
        return np.clip(u.reshape(self.action_dim), -1.0, 1.0)

    def _observation(self) -> NDArray[np.float64]:
        assert self._state is not None
        return self._state.copy()


@functools.cache
def _compiled(
    cls: type[JaxODEEnv],
) -> tuple[Callable[..., Any], Callable[..., Any], Callable[..., Any]]:
    """Build (once per class) the jitted step, linearization and ODE of ``cls``."""
    ode, transition, reward_terminated = cls.ode, cls.transition, cls.reward_terminated

    def step(x: jnp.ndarray, u: jnp.ndarray) -> jnp.ndarray:
        x_next = transition(x, u)
        reward, terminated = reward_terminated(x, u, x_next)
        return jnp.concatenate(
            [x_next, jnp.stack([jnp.asarray(reward, x.dtype), jnp.asarray(terminated, x.dtype)])]
        )

    def linearize(x: jnp.ndarray, u: jnp.ndarray) -> tuple[jnp.ndarray, ...]:
        a, b = jax.jacfwd(ode, argnums=(0, 1))(x, u)
        return a, b, ode(x, u)

    return jit_x64(step), jit_x64(linearize), jit_x64(ode)
