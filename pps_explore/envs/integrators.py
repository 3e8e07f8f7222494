"""One-step integrators for continuous-time JAX ODEs ``f(x, u) -> dx/dt``.

Each integrator holds the action constant over the step (zero-order hold), the
way the reference environments do.
"""

from __future__ import annotations

from collections.abc import Callable

import jax.numpy as jnp

ODE = Callable[[jnp.ndarray, jnp.ndarray], jnp.ndarray]


def rk4_step(f: ODE, x: jnp.ndarray, u: jnp.ndarray, dt: float) -> jnp.ndarray:
    """One classical Runge-Kutta step of length ``dt``.

    The same stages, in the same order, as ``gymnasium.envs.classic_control.acrobot.rk4``
    for a single interval ``[0, dt]``.

    Args:
        f: Continuous-time dynamics.
        x: State at the start of the step.
        u: Action, held constant.
        dt: Step length in seconds.

    Returns:
        The state after ``dt`` seconds.
    """
    dt2 = dt / 2.0
    k1 = f(x, u)
    k2 = f(x + dt2 * k1, u)
    k3 = f(x + dt2 * k2, u)
    k4 = f(x + dt * k3, u)
    return x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)


def wrap_interval(x: jnp.ndarray, low: float, high: float) -> jnp.ndarray:
    """Wrap ``x`` into ``[low, high]`` like Gymnasium's ``acrobot.wrap``.

    Gymnasium subtracts (or adds) the period until ``low <= x <= high``; this is
    the same count of periods in closed form, so values already inside (the bounds
    included) are returned unchanged.

    Args:
        x: Values to wrap.
        low: Lower end of the interval.
        high: Upper end of the interval.

    Returns:
        The wrapped values.
    """
    period = high - low
    above = x - period * jnp.ceil((x - high) / period)
    below = x + period * jnp.ceil((low - x) / period)
    return jnp.where(x > high, above, jnp.where(x < low, below, x))
