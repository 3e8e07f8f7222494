"""Acrobot with a continuous torque and a sparse goal reward (Gymnasium's "book" dynamics)."""

from __future__ import annotations

from math import pi

import jax.numpy as jnp

from pps_explore.envs.base import JaxODEEnv
from pps_explore.envs.integrators import rk4_step, wrap_interval

# Gymnasium AcrobotEnv's constants (gymnasium/envs/classic_control/acrobot.py).
LINK_LENGTH_1 = 1.0
LINK_MASS_1 = 1.0
LINK_MASS_2 = 1.0
LINK_COM_POS_1 = 0.5
LINK_COM_POS_2 = 0.5
LINK_MOI = 1.0
GRAVITY = 9.8
MAX_VEL_1 = 4 * pi
MAX_VEL_2 = 9 * pi


def acrobot_ode(x: jnp.ndarray, u: jnp.ndarray) -> jnp.ndarray:
    """Gymnasium ``AcrobotEnv._dsdt`` with ``book_or_nips="book"``, torque ``u[0]``."""
    m1, m2, l1 = LINK_MASS_1, LINK_MASS_2, LINK_LENGTH_1
    lc1, lc2, i1, i2, g = LINK_COM_POS_1, LINK_COM_POS_2, LINK_MOI, LINK_MOI, GRAVITY
    a = u[0]
    theta1, theta2, dtheta1, dtheta2 = x[0], x[1], x[2], x[3]
    d1 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * jnp.cos(theta2)) + i1 + i2
    d2 = m2 * (lc2**2 + l1 * lc2 * jnp.cos(theta2)) + i2
    phi2 = m2 * lc2 * g * jnp.cos(theta1 + theta2 - pi / 2.0)
    phi1 = (
        -m2 * l1 * lc2 * dtheta2**2 * jnp.sin(theta2)
        - 2 * m2 * l1 * lc2 * dtheta2 * dtheta1 * jnp.sin(theta2)
        + (m1 * lc1 + m2 * l1) * g * jnp.cos(theta1 - pi / 2)
        + phi2
    )
    ddtheta2 = (a + d2 / d1 * phi1 - m2 * l1 * lc2 * dtheta1**2 * jnp.sin(theta2) - phi2) / (
        m2 * lc2**2 + i2 - d2**2 / d1
    )
    ddtheta1 = -(d2 * ddtheta2 + phi1) / d1
    return jnp.stack([dtheta1, dtheta2, ddtheta1, ddtheta2])


class AcrobotContinuousEnv(JaxODEEnv):
    r"""Gymnasium's Acrobot with a continuous torque, angle state and a sparse goal reward.

    ## Description
    Two links in a vertical plane, joined by an actuated elbow; the shoulder is
    passive.  The goal is to swing the tip above a line one link length above the
    shoulder.  The dynamics are exactly Gymnasium's ``Acrobot-v1`` ("book"
    variant); as in *Planning for Policy Search* the action is a continuous torque,
    the state is angles and angular velocities, and the start is the lowest-energy
    state (hanging down, at rest).

    ## State / Observation Space
    The observation is the state, ``Box(4,)`` of float64:

    | Num | Observation                          | Min   | Max  | Unit  |
    |-----|--------------------------------------|-------|------|-------|
    | 0   | theta1, shoulder angle (0 = down)    | -pi   | pi   | rad   |
    | 1   | theta2, elbow angle relative to link 1 | -pi | pi   | rad   |
    | 2   | theta1dot                            | -4 pi | 4 pi | rad/s |
    | 3   | theta2dot                            | -9 pi | 9 pi | rad/s |

    Angles wrap around (Gymnasium's ``wrap``); velocities are clipped (``bound``).

    ## Action Space
    ``Box(-1, 1, (1,), float32)``: the elbow torque in N m (values outside are clipped).
    Gymnasium's three discrete torques ``{-1, 0, 1}`` are its corners and centre.

    ## Transition Dynamics
    Gymnasium's ``_dsdt`` ODE integrated by one RK4 step of ``dt = 0.2`` s, then the
    angles wrapped into ``[-pi, pi]`` and the velocities clipped.

    ## Reward
    ``1`` on the step that reaches the goal ``-cos(theta1) - cos(theta1 + theta2) > 1``
    (Gymnasium's termination test, on the next state), ``0`` otherwise.

    ## Starting State
    Exactly ``(0, 0, 0, 0)``.

    ## Episode End
    Terminated when the goal is reached; truncated after 500 steps by ``TimeLimit``.

    ## Version History
    * v0: Initial version.
    """

    dt = 0.2
    state_low = (-pi, -pi, -MAX_VEL_1, -MAX_VEL_2)
    state_high = (pi, pi, MAX_VEL_1, MAX_VEL_2)
    wrap_periods = (2 * pi, 2 * pi, None, None)
    action_dim = 1
    start_state = (0.0, 0.0, 0.0, 0.0)

    ode = staticmethod(acrobot_ode)

    @staticmethod
    def transition(x: jnp.ndarray, u: jnp.ndarray) -> jnp.ndarray:
        """RK4 over ``dt``, then Gymnasium's wrap of the angles and bound of the velocities."""
        ns = rk4_step(acrobot_ode, x, u, AcrobotContinuousEnv.dt)
        return jnp.stack(
            [
                wrap_interval(ns[0], -pi, pi),
                wrap_interval(ns[1], -pi, pi),
                jnp.clip(ns[2], -MAX_VEL_1, MAX_VEL_1),
                jnp.clip(ns[3], -MAX_VEL_2, MAX_VEL_2),
            ]
        )

    @staticmethod
    def reward_terminated(
        x: jnp.ndarray, u: jnp.ndarray, x_next: jnp.ndarray
    ) -> tuple[jnp.ndarray, jnp.ndarray]:
        """Sparse goal reward and Gymnasium's termination test on the next state."""
        goal = -jnp.cos(x_next[0]) - jnp.cos(x_next[1] + x_next[0]) > 1.0
        return jnp.where(goal, 1.0, 0.0), goal
