"""1D double integrator with two goals (the paper's Table 3)."""

from __future__ import annotations

import jax.numpy as jnp

from pps_explore.envs.base import JaxODEEnv

POSITION_LIMIT = 10.0
VELOCITY_LIMIT = 2.5
GOAL_1 = (-2.5, 0.0)
GOAL_2 = (6.0, 0.0)


def _wrap_position(x: jnp.ndarray) -> jnp.ndarray:
    return jnp.mod(x + POSITION_LIMIT, 2 * POSITION_LIMIT) - POSITION_LIMIT


def double_integrator_ode(x: jnp.ndarray, u: jnp.ndarray) -> jnp.ndarray:
    """``d/dt (p, v) = (v, u)``."""
    return jnp.stack([x[1], u[0]])


class DoubleIntegratorEnv(JaxODEEnv):
    r"""A force-controlled point mass on a line that wraps around, with two goals.

    ## Description
    The 1D double integrator of *Planning for Policy Search* (Hollenstein et al.,
    2021, Table 3).  The agent starts between two goals: a near, low-reward goal
    ``G1`` at ``p = -2.5`` and a far, high-reward goal ``G2`` at ``p = 6``.  Greedy
    reward following leads to ``G1``, a local optimum.

    ## State / Observation Space
    The observation is the state, ``Box(2,)`` of float64:

    | Num | Observation | Min  | Max | Unit |
    |-----|-------------|------|-----|------|
    | 0   | position p  | -10  | 10  | m    |
    | 1   | velocity v  | -2.5 | 2.5 | m/s  |

    The position wraps around: ``p`` lives in ``[-10, 10)``, and ``10`` is ``-10``.

    ## Action Space
    ``Box(-1, 1, (1,), float32)``: the force ``u`` in N on a unit mass (values outside
    are clipped).

    ## Transition Dynamics
    ``d/dt (p, v) = (v, u)``, integrated exactly under zero-order hold over
    ``dt = 0.1`` s: ``p' = p + v dt + u dt²/2``, ``v' = v + u dt``; then ``p'`` is
    wrapped into ``[-10, 10)`` and ``v'`` clipped to ``[-2.5, 2.5]``.

    ## Reward
    ``max(1 - tanh‖X' - G1‖, 2 (1 - tanh‖X' - G2‖))`` on the next state ``X' = (p', v')``,
    with ``G1 = (-2.5, 0)``, ``G2 = (6, 0)`` and the position difference wrapped.

    ## Starting State
    ``(0, 0)``, always.

    ## Episode End
    Never terminates; truncated after 200 steps (20 s) by ``TimeLimit``.

    ## Version History
    * v0: Initial version.
    """

    dt = 0.1
    state_low = (-POSITION_LIMIT, -VELOCITY_LIMIT)
    state_high = (POSITION_LIMIT, VELOCITY_LIMIT)
    wrap_periods = (2 * POSITION_LIMIT, None)
    action_dim = 1
    start_state = (0.0, 0.0)

    ode = staticmethod(double_integrator_ode)

    @staticmethod
    def transition(x: jnp.ndarray, u: jnp.ndarray) -> jnp.ndarray:
        """Exact zero-order-hold step, then position wrap and velocity clip."""
        dt = DoubleIntegratorEnv.dt
        p = x[0] + x[1] * dt + 0.5 * u[0] * dt**2
        v = x[1] + u[0] * dt
        return jnp.stack([_wrap_position(p), jnp.clip(v, -VELOCITY_LIMIT, VELOCITY_LIMIT)])

    @staticmethod
    def reward_terminated(
        x: jnp.ndarray, u: jnp.ndarray, x_next: jnp.ndarray
    ) -> tuple[jnp.ndarray, jnp.ndarray]:
        """Two-goal shaped reward on the next state; never terminates."""

        def distance(goal: tuple[float, float]) -> jnp.ndarray:
            dp = _wrap_position(x_next[0] - goal[0])
            return jnp.sqrt(dp**2 + (x_next[1] - goal[1]) ** 2)

        reward = jnp.maximum(1 - jnp.tanh(distance(GOAL_1)), 2 * (1 - jnp.tanh(distance(GOAL_2))))
        return reward, jnp.asarray(False)
