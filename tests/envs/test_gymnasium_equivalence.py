"""Acrobot-cont and MountainCar-cont against Gymnasium's own code, transition by transition."""

import numpy as np
import pytest
from gymnasium.envs.classic_control import acrobot as gym_acrobot
from gymnasium.envs.classic_control.continuous_mountain_car import Continuous_MountainCarEnv

from pps_explore.envs.acrobot import AcrobotContinuousEnv
from pps_explore.envs.mountain_car import MountainCarContinuousEnv

N_PAIRS = 1500


def _acrobot_reference(env: gym_acrobot.AcrobotEnv, s: np.ndarray, torque: float):
    """Gymnasium AcrobotEnv.step, with its continuous torque instead of AVAIL_TORQUE[a]."""
    ns = gym_acrobot.rk4(env._dsdt, np.append(s, torque), [0, env.dt])
    ns[0] = gym_acrobot.wrap(ns[0], -np.pi, np.pi)
    ns[1] = gym_acrobot.wrap(ns[1], -np.pi, np.pi)
    ns[2] = gym_acrobot.bound(ns[2], -env.MAX_VEL_1, env.MAX_VEL_1)
    ns[3] = gym_acrobot.bound(ns[3], -env.MAX_VEL_2, env.MAX_VEL_2)
    env.state = ns
    return ns, env._terminal()


def test_acrobot_matches_gymnasium() -> None:
    rng = np.random.default_rng(0)
    ref = gym_acrobot.AcrobotEnv()
    ref.reset(seed=0)
    assert ref.book_or_nips == "book" and ref.dt == AcrobotContinuousEnv.dt
    env = AcrobotContinuousEnv()
    low, high = env.state_space.low, env.state_space.high
    n_terminal = 0
    for i in range(N_PAIRS):
        s = rng.uniform(low, high)
        torque = rng.choice([-1.0, 0.0, 1.0]) if i % 5 == 0 else rng.uniform(-1, 1)
        env.set_state(s)
        obs, reward, terminated, truncated, _ = env.step(np.array([torque], dtype=np.float32))
        ns, ref_terminal = _acrobot_reference(ref, s.copy(), float(np.float32(torque)))
        np.testing.assert_allclose(obs, ns, rtol=1e-12, atol=1e-12)
        assert terminated == ref_terminal and not truncated
        assert reward == (1.0 if ref_terminal else 0.0)
        n_terminal += ref_terminal
    assert 0 < n_terminal < N_PAIRS  # both outcomes exercised


def test_acrobot_discrete_actions_through_gymnasium_step() -> None:
    """Gymnasium's own step() for its three torques equals ours at -1, 0, +1."""
    rng = np.random.default_rng(1)
    ref = gym_acrobot.AcrobotEnv()
    ref.reset(seed=0)
    env = AcrobotContinuousEnv()
    for _ in range(300):
        s = rng.uniform(env.state_space.low, env.state_space.high)
        a = int(rng.integers(3))
        ref.state = s.copy()
        _, ref_reward, ref_terminated, _, _ = ref.step(a)
        env.set_state(s)
        _, reward, terminated, _, _ = env.step(np.array([a - 1.0], dtype=np.float32))
        np.testing.assert_allclose(env.get_state(), ref.state, rtol=1e-12, atol=1e-12)
        assert terminated == ref_terminated
        assert reward == ref_reward + 1.0  # Gymnasium: -1 per step, 0 at the goal


def _mountain_car_states(rng: np.random.Generator, n: int, low, high) -> np.ndarray:
    """Uniform states, plus states near the left wall and near the goal to hit every branch."""
    states = rng.uniform(low, high, size=(n, 2))
    third = n // 3
    states[:third, 0] = rng.uniform(-1.2, -1.1, third)
    states[:third, 1] = rng.uniform(-0.07, 0.0, third)
    states[third : 2 * third, 0] = rng.uniform(0.38, 0.6, third)
    return states


def test_mountain_car_matches_gymnasium() -> None:
    rng = np.random.default_rng(2)
    ref = Continuous_MountainCarEnv()
    ref.reset(seed=0)
    env = MountainCarContinuousEnv()
    seen = {"terminated": 0, "left_wall": 0, "speed_clip": 0}
    for s in _mountain_car_states(rng, N_PAIRS, env.state_space.low, env.state_space.high):
        a = np.array([rng.uniform(-1, 1)], dtype=np.float32)
        ref.state = s.copy()  # float64 in, so Gymnasium computes in float64 until its final cast
        ref_obs, ref_reward, ref_terminated, _, _ = ref.step(a.astype(np.float64))
        env.set_state(s)
        obs, reward, terminated, truncated, _ = env.step(a)
        # Gymnasium stores its state as float32; compare at that precision.
        np.testing.assert_allclose(obs, ref_obs, rtol=0, atol=1e-7)
        assert terminated == ref_terminated and not truncated
        assert reward == pytest.approx(ref_reward, abs=1e-12)
        seen["terminated"] += terminated
        seen["left_wall"] += obs[0] == -1.2 and obs[1] == 0.0
        seen["speed_clip"] += abs(obs[1]) == 0.07
    assert all(v > 0 for v in seen.values()), seen


def test_start_states() -> None:
    obs, _ = MountainCarContinuousEnv().reset(seed=0)
    np.testing.assert_array_equal(obs, [-np.pi / 6, 0.0])
    # the valley floor: the track height sin(3x) is lowest there
    xs = np.linspace(-1.2, 0.6, 100001)
    assert abs(xs[np.argmin(np.sin(3 * xs))] - obs[0]) < 1e-4
    obs, _ = AcrobotContinuousEnv().reset(seed=0)
    np.testing.assert_array_equal(obs, np.zeros(4))
