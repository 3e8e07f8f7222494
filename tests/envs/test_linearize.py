"""``linearize`` against finite differences, analytic matrices and the discretisation."""

import gymnasium as gym
import jax
import numpy as np
import pytest
from scipy.linalg import expm

from pps_explore._jax import x64
from pps_explore.envs import PAPER_ENV_IDS
from pps_explore.envs.acrobot import AcrobotContinuousEnv, acrobot_ode
from pps_explore.envs.double_integrator import DoubleIntegratorEnv
from pps_explore.envs.integrators import rk4_step
from pps_explore.envs.mountain_car import MountainCarContinuousEnv, mountain_car_step
from pps_explore.envs.planar_arm import PlanarArmEnv, planar_arm_ode


def _interior_states(env, rng: np.random.Generator, n: int) -> np.ndarray:
    """States well inside the state space (away from clips, wraps and hard stops)."""
    low, high = env.state_space.low, env.state_space.high
    mid, half = (low + high) / 2, (high - low) / 2
    return mid + 0.6 * half * rng.uniform(-1, 1, size=(n, low.shape[0]))


def _central_differences(f, x: np.ndarray, u: np.ndarray, eps: float = 1e-6):
    a = np.column_stack(
        [(f(x + eps * e, u) - f(x - eps * e, u)) / (2 * eps) for e in np.eye(len(x))]
    )
    b = np.column_stack(
        [(f(x, u + eps * e) - f(x, u - eps * e)) / (2 * eps) for e in np.eye(len(u))]
    )
    return a, b


@pytest.mark.parametrize("env_id", PAPER_ENV_IDS)
def test_linearize_equals_central_differences(env_id: str) -> None:
    env = gym.make(env_id).unwrapped
    rng = np.random.default_rng(0)
    m = env.action_space.shape[0]
    for x in _interior_states(env, rng, 20):
        u = rng.uniform(-1, 1, m)
        a, b, c = env.linearize(x, u)
        a_fd, b_fd = _central_differences(env.dynamics, x, u)
        scale = 1.0 + np.abs(a).max()
        np.testing.assert_allclose(a, a_fd, rtol=1e-6, atol=1e-7 * scale)
        np.testing.assert_allclose(b, b_fd, rtol=1e-6, atol=1e-7 * scale)
        assert a.shape == (len(x), len(x)) and b.shape == (len(x), m) and c.shape == (len(x),)
        np.testing.assert_array_equal(c, env.dynamics(x, u))


def test_double_integrator_analytic() -> None:
    env = DoubleIntegratorEnv()
    a, b, c = env.linearize([3.0, -1.5], [0.4])
    np.testing.assert_array_equal(a, [[0, 1], [0, 0]])
    np.testing.assert_array_equal(b, [[0], [1]])
    np.testing.assert_array_equal(c, [-1.5, 0.4])


def _zoh(a: np.ndarray, b: np.ndarray, c: np.ndarray, dt: float):
    """Affine zero-order-hold discretisation by one matrix exponential (Van Loan)."""
    n, m = b.shape
    big = np.zeros((n + m + 1, n + m + 1))
    big[:n, :n], big[:n, n : n + m], big[:n, -1] = a, b, c
    e = expm(big * dt)
    return e[:n, :n], e[:n, n : n + m], e[:n, -1]


def test_double_integrator_step_is_exact_zoh() -> None:
    """The DI step is the exact discretisation: equal to expm of (A, B, c), no error term."""
    env = DoubleIntegratorEnv()
    rng = np.random.default_rng(1)
    for x in _interior_states(env, rng, 50):
        u = rng.uniform(-1, 1, 1)
        g, h, _ = _zoh(*env.linearize(x, u), env.dt)
        env.set_state(x)
        env.step(u.astype(np.float32))
        u32 = u.astype(np.float32).astype(np.float64)
        np.testing.assert_allclose(env.get_state(), g @ x + h @ u32, atol=1e-12)


# (one-step integrator with a dt argument, env class) for the envs whose step is an
# integrator of their ODE; the double integrator's step is exact (tested above).
INTEGRATED = {
    "Acrobot-cont": (lambda x, u, dt: rk4_step(acrobot_ode, x, u, dt), AcrobotContinuousEnv),
    "MountainCar-cont": (mountain_car_step, MountainCarContinuousEnv),
    # away from the stops the arm's step is one RK4 step of its ODE
    "PlanarArm": (lambda x, u, dt: rk4_step(planar_arm_ode, x, u, dt), PlanarArmEnv),
}


@pytest.mark.parametrize("name", sorted(INTEGRATED))
def test_step_jacobian_agrees_with_expm_to_first_order(name: str) -> None:
    """Jacobian of the one-step map minus the expm discretisation is O(dt^2).

    Halving dt divides the difference by ~4 (second-order remainder), so the map and
    the matrix-exponential discretisation of the linearisation agree to first order.
    """
    step, env_cls = INTEGRATED[name]
    env = env_cls()
    rng = np.random.default_rng(3)
    m = env.action_space.shape[0]
    for x in _interior_states(env, rng, 5):
        u = rng.uniform(-1, 1, m)
        a, b, c = env.linearize(x, u)
        errors = []
        for dt in env.dt * np.array([0.25, 0.125, 0.0625, 0.03125]):
            with x64():
                jx, ju = jax.jacfwd(lambda y, v, dt=dt: step(y, v, dt), argnums=(0, 1))(x, u)
            g, h, _ = _zoh(a, b, c, dt)
            errors.append(max(np.abs(np.array(jx) - g).max(), np.abs(np.array(ju) - h).max()))
        ratios = np.array(errors[:-1]) / np.array(errors[1:])
        assert np.all(ratios > 3.0), (errors, ratios)
    # the env's transition is that integrator at the env's dt
    x = _interior_states(env, rng, 1)[0]
    u = np.array([0.3] * m)
    with x64():
        np.testing.assert_array_equal(
            np.array(env_cls.transition(x, u)), np.array(step(x, u, env.dt))
        )
