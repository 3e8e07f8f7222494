"""State access, determinism and wrap-around."""

import gymnasium as gym
import numpy as np
import pytest

from pps_explore.envs import PAPER_ENV_IDS
from pps_explore.envs.acrobot import AcrobotContinuousEnv
from pps_explore.envs.double_integrator import DoubleIntegratorEnv


@pytest.mark.parametrize("env_id", PAPER_ENV_IDS)
def test_get_set_state_round_trip(env_id: str) -> None:
    env = gym.make(env_id).unwrapped
    other = gym.make(env_id).unwrapped
    rng = np.random.default_rng(0)
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    for _ in range(50):
        s = rng.uniform(env.state_space.low, env.state_space.high)
        env.set_state(s)
        got = env.get_state()
        np.testing.assert_array_equal(got, s)
        got[0] += 1.0  # a copy, not a view
        np.testing.assert_array_equal(env.get_state(), s)
        # stepping from a set state is the same as stepping a fresh env set to it
        other.reset(seed=1)
        other.set_state(s)
        a = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
        action[:] = a
        r1 = env.step(action)
        r2 = other.step(action)
        np.testing.assert_array_equal(r1[0], r2[0])
        assert r1[1:3] == r2[1:3]


@pytest.mark.parametrize("env_id", PAPER_ENV_IDS)
def test_set_state_rejects_bad_input(env_id: str) -> None:
    env = gym.make(env_id).unwrapped
    n = env.state_space.shape[0]
    with pytest.raises(ValueError, match="shape"):
        env.set_state(np.zeros(n + 1))
    with pytest.raises(ValueError, match="non-finite"):
        env.set_state(np.full(n, np.nan))


@pytest.mark.parametrize("env_id", PAPER_ENV_IDS)
def test_seeded_determinism(env_id: str) -> None:
    def rollout(seed: int) -> np.ndarray:
        env = gym.make(env_id)
        obs, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        traj = [obs]
        for _ in range(100):
            obs, reward, *_ = env.step(env.action_space.sample())
            traj.append(np.append(obs, reward))
        return np.concatenate(traj)

    np.testing.assert_array_equal(rollout(7), rollout(7))
    assert not np.array_equal(rollout(7), rollout(8))


def test_reset_options_state() -> None:
    env = DoubleIntegratorEnv()
    obs, _ = env.reset(options={"state": [1.0, -0.5]})
    np.testing.assert_array_equal(obs, [1.0, -0.5])


def test_double_integrator_wraps_position() -> None:
    env = DoubleIntegratorEnv()
    env.set_state([9.95, 2.0])
    obs, *_ = env.step(np.array([1.0], dtype=np.float32))
    expected_p = 9.95 + 2.0 * 0.1 + 0.5 * 0.1**2 - 20.0
    np.testing.assert_allclose(obs, [expected_p, 2.1 if 2.1 <= 2.5 else 2.5], atol=1e-12)
    env.set_state([-9.99, -1.0])
    obs, *_ = env.step(np.array([0.0], dtype=np.float32))
    np.testing.assert_allclose(obs[0], -9.99 - 0.1 + 20.0, atol=1e-12)
    # velocity is clipped
    env.set_state([0.0, 2.45])
    obs, *_ = env.step(np.array([1.0], dtype=np.float32))
    assert obs[1] == 2.5
    # the state difference folds the position: 9.5 and -9.5 are 1 apart
    np.testing.assert_allclose(env.state_difference([9.5, 0.0], [-9.5, 0.0]), [-1.0, 0.0])
    np.testing.assert_allclose(
        env.state_difference(np.array([[9.5, 1.0], [0.5, 0.0]]), [-9.5, 0.0]),
        [[-1.0, 1.0], [10.0 - 20.0, 0.0]],
    )


def test_double_integrator_reward_uses_wrapped_distance() -> None:
    env = DoubleIntegratorEnv()
    # At G2 = (6, 0) the reward is 2; at G1 = (-2.5, 0) it is max(1, 2(1 - tanh 8.5)).
    for state, expected in [
        ((6.0, 0.0), 2.0),
        ((-2.5, 0.0), max(1.0, 2 * (1 - np.tanh(8.5)))),
        # p = -10 is 4 from G2 through the wrap (not 16)
        ((-10.0, 0.0), max(1 - np.tanh(7.5), 2 * (1 - np.tanh(4.0)))),
    ]:
        env.set_state(np.array(state) - [0.0, 0.0])
        # a zero-velocity zero-force step leaves the state unchanged
        _, reward, terminated, _, _ = env.step(np.array([0.0], dtype=np.float32))
        assert reward == pytest.approx(expected, abs=1e-12)
        assert not terminated


def test_acrobot_wraps_angles() -> None:
    env = AcrobotContinuousEnv()
    env.set_state([np.pi - 0.01, 0.0, 3.0, 0.0])
    obs, *_ = env.step(np.array([0.0], dtype=np.float32))
    assert -np.pi <= obs[0] < 0  # crossed +pi, came back at -pi + ...
    assert env.state_space.contains(obs)
    np.testing.assert_allclose(
        env.state_difference(
            [np.pi - 0.1, -np.pi + 0.2, 1.0, 1.0], [-np.pi + 0.1, np.pi - 0.2, 0, 0]
        ),
        [-0.2, 0.4, 1.0, 1.0],
        atol=1e-12,
    )
