"""Gymnasium's continuous Mountain Car, started in the valley floor."""

from __future__ import annotations

from math import pi

import jax.numpy as jnp

from pps_explore.envs.base import JaxODEEnv

# Gymnasium Continuous_MountainCarEnv's constants.
MIN_POSITION = -1.2
MAX_POSITION = 0.6
MAX_SPEED = 0.07
GOAL_POSITION = 0.45
GOAL_VELOCITY = 0.0
POWER = 0.0015


def mountain_car_ode(x: jnp.ndarray, u: jnp.ndarray) -> jnp.ndarray:
    """``d/dt (x, v) = (v, power u - 0.0025 cos 3x)``, time in Gymnasium steps."""
    return jnp.stack([x[1], u[0] * POWER - 0.0025 * jnp.cos(3 * x[0])])


def mountain_car_step(x: jnp.ndarray, u: jnp.ndarray, dt: float) -> jnp.ndarray:
    """Gymnasium's update as a semi-implicit Euler step of :func:`mountain_car_ode`.

    Velocity first (clipped), then position with the new velocity (clipped), then the
    inelastic left wall.  Gymnasium's environment is this with ``dt = 1``.
    """
    v = jnp.clip(x[1] + dt * mountain_car_ode(x, u)[1], -MAX_SPEED, MAX_SPEED)
    p = jnp.clip(x[0] + dt * v, MIN_POSITION, MAX_POSITION)
    v = jnp.where((p == MIN_POSITION) & (v < 0), 0.0, v)
    return jnp.stack([p, v])


class MountainCarContinuousEnv(JaxODEEnv):
    r"""Gymnasium's ``MountainCarContinuous-v0``, started at the bottom of the valley.

    ## Description
    An under-powered car in a valley must rock back and forth to reach the flag on
    the right hill.  Dynamics and reward are exactly Gymnasium's; as in *Planning
    for Policy Search* the car always starts at the lowest-energy state, which makes
    the task harder to solve by chance.

    ## State / Observation Space
    The observation is the state, ``Box(2,)`` of float64:

    | Num | Observation | Min   | Max  | Unit              |
    |-----|-------------|-------|------|-------------------|
    | 0   | position x  | -1.2  | 0.6  | position units    |
    | 1   | velocity v  | -0.07 | 0.07 | units per step    |

    ## Action Space
    ``Box(-1, 1, (1,), float32)``: the force (values outside are clipped).

    ## Transition Dynamics
    Gymnasium's update, a semi-implicit Euler step of the ODE with ``dt = 1`` (one
    step; Gymnasium's Mountain Car has no physical time unit):
    ``v' = clip(v + 0.0015 u - 0.0025 cos 3x, ±0.07)``, ``x' = clip(x + v', -1.2, 0.6)``,
    and ``v' = 0`` when the car sits on the left wall moving left.

    ## Reward
    ``+100`` on reaching the goal, minus ``0.1 u²`` every step.

    ## Starting State
    ``(-pi/6, 0)``: the valley floor, where the height ``sin 3x`` is lowest.

    ## Episode End
    Terminated when ``x' >= 0.45`` and ``v' >= 0``; truncated after 999 steps.

    ## Version History
    * v0: Initial version.
    """

    dt = 1.0
    state_low = (MIN_POSITION, -MAX_SPEED)
    state_high = (MAX_POSITION, MAX_SPEED)
    wrap_periods = (None, None)
    action_dim = 1
    start_state = (-pi / 6, 0.0)

    ode = staticmethod(mountain_car_ode)

    @staticmethod
    def transition(x: jnp.ndarray, u: jnp.ndarray) -> jnp.ndarray:
        """Gymnasium's step (see :func:`mountain_car_step`) with ``dt = 1``."""
        return mountain_car_step(x, u, MountainCarContinuousEnv.dt)

    @staticmethod
    def reward_terminated(
        x: jnp.ndarray, u: jnp.ndarray, x_next: jnp.ndarray
    ) -> tuple[jnp.ndarray, jnp.ndarray]:
        """Gymnasium's reward and termination."""
        goal = (x_next[0] >= GOAL_POSITION) & (x_next[1] >= GOAL_VELOCITY)
        return jnp.where(goal, 100.0, 0.0) - 0.1 * u[0] ** 2, goal
