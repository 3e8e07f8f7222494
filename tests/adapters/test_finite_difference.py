"""FiniteDifferenceAdapter against an independent derivative of the env's own step."""

from __future__ import annotations

import gymnasium as gym
import jax
import numpy as np
import pytest

from pps_explore import FiniteDifferenceAdapter, PlannerExplorer, as_linearizable, make_env
from pps_explore._jax import x64
from pps_explore.planning import affine_discretize


def _step_jacobian(base, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``jax.jacfwd`` of the env's discrete transition (RK4 + wrapping): exact, no FD."""
    f = type(base).transition
    with x64():
        xj, uj = jax.numpy.asarray(x), jax.numpy.asarray(u, dtype=jax.numpy.float64)
        jx, ju = jax.jit(jax.jacfwd(f, argnums=(0, 1)))(xj, uj)
    jx, ju = np.asarray(jx), np.asarray(ju)
    return jx, ju


def _transition(base, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    with x64():
        return np.asarray(type(base).transition(x, np.asarray(u, dtype=np.float64)))


@pytest.mark.parametrize("alias", ["DoubleIntegrator", "PlanarArm", "Acrobot-cont"])
def test_step_model_matches_the_exact_step_jacobian(alias: str) -> None:
    env = make_env(alias)
    env.reset(seed=0)
    base = env.unwrapped
    fd = FiniteDifferenceAdapter(env)
    rng = np.random.default_rng(1)
    space = base.state_space
    # away from the boxes' edges so the step's hard limits do not cut a perturbation
    mid, half = (space.low + space.high) / 2, (space.high - space.low) / 2
    for _ in range(2):
        x = mid + 0.5 * half * rng.uniform(-1, 1, size=mid.shape)
        # the env steps with float32 actions: compare at an action float32 can hold
        u = rng.uniform(-0.8, 0.8, size=env.action_space.shape).astype(np.float32)
        u = u.astype(np.float64)
        a, b, c = fd.linearize(x, u)
        G, H, g = affine_discretize(a, b, c, fd.dt)
        jx, ju = _step_jacobian(base, x, u)
        x_next = _transition(base, x, u)
        np.testing.assert_allclose(G, jx, atol=1e-6)
        np.testing.assert_allclose(H, ju, atol=1e-6)
        np.testing.assert_allclose(g, fd.state_difference(x_next, x), atol=1e-9)
    assert fd.stats.first_order == 0


def test_equals_the_envs_own_linearisation_for_linear_dynamics() -> None:
    # the double integrator's ODE is linear, so the step model's generator is the ODE's
    env = make_env("DoubleIntegrator")
    env.reset(seed=0)
    fd = FiniteDifferenceAdapter(env)
    x, u = np.array([0.3, -0.2]), np.array([0.25])
    for got, want in zip(fd.linearize(x, u), env.unwrapped.linearize(x, u), strict=True):
        np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6)


def test_linearize_leaves_the_env_where_it_was() -> None:
    env = make_env("PlanarArm")
    env.reset(seed=0)
    fd = FiniteDifferenceAdapter(env)
    before = fd.get_state()
    fd.linearize(before + 0.1, np.zeros(env.action_space.shape))
    np.testing.assert_array_equal(fd.get_state(), before)


def test_one_sided_at_an_action_bound() -> None:
    # at u = high a central difference would step with a clipped action
    env = make_env("DoubleIntegrator")
    env.reset(seed=0)
    fd = FiniteDifferenceAdapter(env)
    x = np.zeros(env.unwrapped.state_space.shape)
    high = env.action_space.high.astype(np.float64)
    _, b_edge, _ = fd.linearize(x, high)
    _, b_mid, _ = fd.linearize(x, np.zeros_like(high))
    np.testing.assert_allclose(b_edge, b_mid, rtol=1e-5, atol=1e-8)


class _StateOnly(gym.Env):
    """A pendulum with get/set_state and a state_space but no linearize."""

    dt = 0.05

    def __init__(self) -> None:
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (2,), np.float64)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.state_space = gym.spaces.Box(
            np.array([-np.pi, -8.0]), np.array([np.pi, 8.0]), dtype=np.float64
        )
        self.x = np.zeros(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x = np.array([np.pi, 0.0])
        return self.x.copy(), {}

    def step(self, action):
        th, om = self.x
        om = om + self.dt * (-9.81 * np.sin(th) + 2.0 * float(action[0]))
        th = (th + self.dt * om + np.pi) % (2 * np.pi) - np.pi
        self.x = np.array([th, om])
        return self.x.copy(), float(-(th**2)), False, False, {}

    def get_state(self):
        return self.x.copy()

    def set_state(self, state):
        self.x = np.array(state, dtype=np.float64)


def test_as_linearizable_adapts_an_env_with_state_access_and_explores_it() -> None:
    env = _StateOnly()
    adapted = as_linearizable(env)
    assert isinstance(adapted, FiniteDifferenceAdapter)
    explorer = PlannerExplorer(env)
    steps = sum(ext.length for ext in explorer.explore(300))
    assert steps == 300
    assert explorer.tree_size > 10


def test_missing_state_access_is_a_clear_type_error() -> None:
    env = gym.make("Pendulum-v1")
    with pytest.raises(TypeError, match="get_state.*FiniteDifferenceAdapter"):
        as_linearizable(env)
    with pytest.raises(TypeError, match="needs PendulumEnv.get_state"):
        FiniteDifferenceAdapter(env)


def test_missing_bounds_or_dt_are_named() -> None:
    env = _StateOnly()
    del type(env).dt  # noqa: B018 - exercised below, restored after
    try:
        with pytest.raises(TypeError, match="no dt: pass FiniteDifferenceAdapter"):
            FiniteDifferenceAdapter(env)
    finally:
        _StateOnly.dt = 0.05
    with pytest.raises(ValueError, match="finite bounds"):
        FiniteDifferenceAdapter(
            env, state_space=gym.spaces.Box(-np.inf, np.inf, (2,), dtype=np.float64)
        )
    for bad in (0.0, float("nan"), True, "0.05"):  # one-line ValueErrors, not TypeErrors
        with pytest.raises(ValueError, match="dt must be a positive number of seconds"):
            FiniteDifferenceAdapter(_StateOnly(), dt=bad)
    assert FiniteDifferenceAdapter(_StateOnly(), dt=np.float32(0.05)).dt == np.float32(0.05)
    for bad in (0.0, 0.5, float("nan"), "1e-6"):
        with pytest.raises(ValueError, match=r"eps must be in \(0, 0.01\)"):
            FiniteDifferenceAdapter(_StateOnly(), eps=bad)
