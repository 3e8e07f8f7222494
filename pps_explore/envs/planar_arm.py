"""Torque-controlled 2-link planar arm with joint stops and a task-space goal."""

from __future__ import annotations

from math import cos, pi, sin

import jax
import jax.numpy as jnp
import numpy as np
from numpy.typing import ArrayLike, NDArray

from pps_explore.envs.base import JaxODEEnv
from pps_explore.envs.integrators import rk4_step

# Two identical uniform rods (centre of mass at mid-length, moment of inertia m l^2 / 12
# about it), moving in the horizontal plane (no gravity).
LINK_LENGTH_1 = 1.0
LINK_LENGTH_2 = 1.0
LINK_MASS_1 = 1.0
LINK_MASS_2 = 1.0
LINK_COM_POS_1 = 0.5 * LINK_LENGTH_1
LINK_COM_POS_2 = 0.5 * LINK_LENGTH_2
LINK_MOI_1 = LINK_MASS_1 * LINK_LENGTH_1**2 / 12
LINK_MOI_2 = LINK_MASS_2 * LINK_LENGTH_2**2 / 12
MAX_TORQUE = 5.0
"""Torque in N m of a full action ``±1``, the same for both joints."""

# Joint stops (rad) and velocity bounds (rad/s).
Q1_LIMITS = (-pi, 0.5 * pi)
Q2_LIMITS = (-0.85 * pi, 0.1)
MAX_VEL_1 = pi
MAX_VEL_2 = 2 * pi

GOAL_JOINTS = (-0.9 * pi, -0.5 * pi)
"""The one joint configuration inside the limits whose end effector is at the goal."""
GOAL = (
    LINK_LENGTH_1 * cos(GOAL_JOINTS[0]) + LINK_LENGTH_2 * cos(GOAL_JOINTS[0] + GOAL_JOINTS[1]),
    LINK_LENGTH_1 * sin(GOAL_JOINTS[0]) + LINK_LENGTH_2 * sin(GOAL_JOINTS[0] + GOAL_JOINTS[1]),
)
"""Task-space goal in m: distance ``sqrt(2)`` from the base, at angle ``0.85 pi``."""

# numpy, not jnp: a jnp array made at import time would be float32 (x64 is scoped).
_Q_LOW = np.array([Q1_LIMITS[0], Q2_LIMITS[0]])
_Q_HIGH = np.array([Q1_LIMITS[1], Q2_LIMITS[1]])
_V_MAX = np.array([MAX_VEL_1, MAX_VEL_2])


def end_effector(q: ArrayLike) -> jnp.ndarray | NDArray[np.float64]:
    """Forward kinematics: the tip position in m of joint angles ``q`` of shape ``(..., 2)``.

    JAX arrays (and tracers, as in the env's reward) give a JAX array; anything else
    is computed in numpy float64 (a plain ``jnp`` call outside the package's scoped
    x64 mode would be float32).

    Args:
        q: Joint angles ``(q1, q2)`` in rad (extra entries, e.g. velocities, are ignored).

    Returns:
        ``(x, y)`` of the end effector, shape ``(..., 2)``.
    """
    xp = jnp if isinstance(q, jax.Array) else np
    q = xp.asarray(q, dtype=None if xp is jnp else np.float64)
    q1, q12 = q[..., 0], q[..., 0] + q[..., 1]
    return xp.stack(
        [
            LINK_LENGTH_1 * xp.cos(q1) + LINK_LENGTH_2 * xp.cos(q12),
            LINK_LENGTH_1 * xp.sin(q1) + LINK_LENGTH_2 * xp.sin(q12),
        ],
        axis=-1,
    )


def mass_matrix(q: jnp.ndarray) -> jnp.ndarray:
    """Joint-space inertia matrix ``M(q)`` (kg m²) of the two rods, shape ``(2, 2)``."""
    m2, l1, lc1, lc2 = LINK_MASS_2, LINK_LENGTH_1, LINK_COM_POS_1, LINK_COM_POS_2
    c2 = jnp.cos(q[1])
    m22 = m2 * lc2**2 + LINK_MOI_2
    m12 = m22 + m2 * l1 * lc2 * c2
    m11 = LINK_MASS_1 * lc1**2 + LINK_MOI_1 + m2 * (l1**2 + 2 * l1 * lc2 * c2) + m22
    return jnp.array([[m11, m12], [m12, m22]])


def bias_torques(q: jnp.ndarray, qdot: jnp.ndarray) -> jnp.ndarray:
    """Coriolis and centrifugal torques ``C(q, qdot) qdot`` in N m, shape ``(2,)``."""
    h = LINK_MASS_2 * LINK_LENGTH_1 * LINK_COM_POS_2 * jnp.sin(q[1])
    return jnp.stack([-h * qdot[1] * (2 * qdot[0] + qdot[1]), h * qdot[0] ** 2])


def planar_arm_ode(x: jnp.ndarray, u: jnp.ndarray) -> jnp.ndarray:
    """``d/dt (q, qdot) = (qdot, M(q)^-1 (MAX_TORQUE u - C(q, qdot) qdot))``, no stops."""
    q, qdot = x[:2], x[2:]
    qddot = jnp.linalg.solve(mass_matrix(q), MAX_TORQUE * u - bias_torques(q, qdot))
    return jnp.concatenate([qdot, qddot])


def _locked_ode(x: jnp.ndarray, u: jnp.ndarray, locked: jnp.ndarray) -> jnp.ndarray:
    """The ODE with the ``locked`` joints held by their stops (``qdot = qddot = 0`` there).

    The stop supplies whatever torque holds its joint, so the free joints move as the
    reduced system ``M_FF qddot_F = tau_F - (C qdot)_F``.  With no joint locked this is
    :func:`planar_arm_ode`.
    """
    free = ~locked
    q, qdot = x[:2], jnp.where(locked, 0.0, x[2:])
    m = jnp.where(free[:, None] & free[None, :], mass_matrix(q), jnp.eye(2))
    rhs = jnp.where(free, MAX_TORQUE * u - bias_torques(q, qdot), 0.0)
    return jnp.concatenate([qdot, jnp.linalg.solve(m, rhs)])


def _hit_stops(x: jnp.ndarray, locked: jnp.ndarray, upper: jnp.ndarray) -> jnp.ndarray:
    """Put the ``locked`` joints on their stops and stop them by an inelastic impact.

    The stop's impulse acts on the locked joints only, so the generalised momenta
    ``(M qdot)_F`` of the free joints are conserved: ``M_FF qdot_F' = (M qdot)_F``.
    ``qdot'`` is the projection of ``qdot`` onto ``{qdot_L = 0}`` in the kinetic-energy
    metric, so an impact loses ``T(qdot - qdot') >= 0`` and never adds energy.
    """
    free = ~locked
    q = jnp.where(locked, jnp.where(upper, _Q_HIGH, _Q_LOW), x[:2])
    mass = mass_matrix(q)
    momentum = mass @ x[2:]
    m = jnp.where(free[:, None] & free[None, :], mass, jnp.eye(2))
    qdot = jnp.linalg.solve(m, jnp.where(free, momentum, 0.0))
    return jnp.concatenate([q, qdot])


class PlanarArmEnv(JaxODEEnv):
    r"""A torque-controlled 2-link planar arm whose direct path to the goal is blocked.

    ## Description
    The 2-link planar arm of *Planning for Policy Search* (Hollenstein et al., 2021):
    two links in the horizontal plane with torque-controlled revolute joints, after
    the rigid-body model of Zlajpah (1998), *Simulation of n-R planar manipulators*.
    The state is in joint space, the reward in task space.  The goal lies
    counter-clockwise of the start, but the shoulder's stop at ``q1 = pi/2`` blocks
    that way: following the reward greedily presses the arm against its stops
    (``q = (pi/2, 0.1)``, distance 1.78 m to the goal).  The goal is reached by
    rotating clockwise the long way round, which first moves the end effector away
    from the goal.

    Geometry: links of length 1 m; the end effector is
    ``p(q) = (cos q1 + cos(q1 + q2), sin q1 + sin(q1 + q2))``.  The goal
    ``G = p(-0.9 pi, -pi/2) ≈ (-1.260, 0.642)`` m is ``sqrt(2)`` m from the base at
    angle ``0.85 pi``; ``q = (-0.9 pi, -pi/2)`` is the only joint configuration within
    the limits that reaches it (the mirror elbow ``q2 = +pi/2`` is outside them).

    ## State / Observation Space
    The observation is the state, ``Box(4,)`` of float64:

    | Num | Observation                        | Min      | Max  | Unit  |
    |-----|------------------------------------|----------|------|-------|
    | 0   | q1, shoulder angle (0 = along +x)  | -pi      | pi/2 | rad   |
    | 1   | q2, elbow angle relative to link 1 | -0.85 pi | 0.1  | rad   |
    | 2   | q1dot                              | -pi      | pi   | rad/s |
    | 3   | q2dot                              | -2 pi    | 2 pi | rad/s |

    The angle bounds are hard joint stops, the velocity bounds are clipped.  Angles
    are not wrapped (the shoulder cannot pass ``q1 = ±pi``).

    ## Action Space
    ``Box(-1, 1, (2,), float32)``: the shoulder and elbow torques as fractions of
    ``5`` N m (values outside are clipped).

    ## Transition Dynamics
    Two uniform rods of mass 1 kg (centre of mass at mid-length, moment of inertia
    ``1/12`` kg m² about it), no gravity, no friction:
    ``M(q) qddot + C(q, qdot) qdot = 5 u`` with

    * ``M11 = 5/3 + cos q2``, ``M12 = 1/3 + cos(q2) / 2``, ``M22 = 1/3`` (kg m²),
    * ``C(q, qdot) qdot = (-h qdot2 (2 qdot1 + qdot2), h qdot1²)``, ``h = sin(q2) / 2``.

    One control period is one RK4 step of ``dt = 0.05`` s (``ode`` is this free ODE).
    The stops are inelastic and absorb the torque pressed into them: a joint whose
    free RK4 step would pass its stop is put on the stop, its velocity is removed by
    an impact impulse on that joint alone (the other joint's generalised momentum is
    kept, so impacts never add energy), and the step is redone with the joint locked
    (the other joint then moves as a single link); this repeats until no free joint
    passes a stop.  Finally the velocities are clipped to their bounds.

    ## Reward
    ``1 - tanh(‖p(q') - G‖)`` on the next state, in ``(0, 1]``; about ``0.0026`` at
    the start, ``0.055`` pressed against the stops, ``1`` at the goal.

    ## Starting State
    ``(0, 0, 0, 0)``, always: the arm stretched out along ``+x``, at rest, the end
    effector 3.32 m from the goal.

    ## Episode End
    Never terminates; truncated after 200 steps (10 s) by ``TimeLimit``.

    ## Version History
    * v0: Initial version.
    """

    dt = 0.05
    state_low = (Q1_LIMITS[0], Q2_LIMITS[0], -MAX_VEL_1, -MAX_VEL_2)
    state_high = (Q1_LIMITS[1], Q2_LIMITS[1], MAX_VEL_1, MAX_VEL_2)
    wrap_periods = (None, None, None, None)
    action_dim = 2
    start_state = (0.0, 0.0, 0.0, 0.0)

    ode = staticmethod(planar_arm_ode)

    @staticmethod
    def transition(x: jnp.ndarray, u: jnp.ndarray) -> jnp.ndarray:
        """RK4 over ``dt`` with the stops locking the joints they stop, then velocity clip."""
        dt = PlanarArmEnv.dt
        locked = jnp.zeros(2, dtype=bool)
        upper = jnp.zeros(2, dtype=bool)
        x_next = rk4_step(planar_arm_ode, x, u, dt)
        # Each pass locks at least one more joint or changes nothing: two passes suffice.
        for _ in range(2):
            above, below = x_next[:2] > _Q_HIGH, x_next[:2] < _Q_LOW
            hits = (above | below) & ~locked
            upper = jnp.where(hits, above, upper)
            locked = locked | hits
            x_next = jax.lax.cond(
                hits.any(),
                lambda lk=locked, up=upper: rk4_step(
                    lambda s, a: _locked_ode(s, a, lk), _hit_stops(x, lk, up), u, dt
                ),
                lambda xn=x_next: xn,
            )
        q = jnp.clip(x_next[:2], _Q_LOW, _Q_HIGH)
        qdot = jnp.where(locked, 0.0, x_next[2:])
        return jnp.concatenate([q, jnp.clip(qdot, -_V_MAX, _V_MAX)])

    @staticmethod
    def reward_terminated(
        x: jnp.ndarray, u: jnp.ndarray, x_next: jnp.ndarray
    ) -> tuple[jnp.ndarray, jnp.ndarray]:
        """Task-space reward ``1 - tanh(distance to the goal)`` on the next state."""
        distance = jnp.linalg.norm(end_effector(x_next[:2]) - jnp.asarray(GOAL))
        return 1.0 - jnp.tanh(distance), jnp.asarray(False)
