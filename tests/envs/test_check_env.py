import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import pps_explore
from pps_explore.envs import ALIASES, PAPER_ENV_IDS, make_env, require_linearizable, resolve_env_id

MAX_STEPS = {
    "pps_explore/DoubleIntegrator-v0": 200,
    "pps_explore/PlanarArm-v0": 200,
    "pps_explore/Acrobot-cont-v0": 500,
    "pps_explore/MountainCar-cont-v0": 999,
}


@pytest.mark.parametrize("env_id", PAPER_ENV_IDS)
def test_check_env(env_id: str) -> None:
    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.spec is not None and env.spec.max_episode_steps == MAX_STEPS[env_id]


@pytest.mark.parametrize("env_id", PAPER_ENV_IDS)
def test_meets_contract_and_observation_is_float64_state(env_id: str) -> None:
    env = gym.make(env_id)
    base = require_linearizable(env)
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.float64
    np.testing.assert_array_equal(obs, base.get_state())
    assert base.state_space == env.observation_space
    assert isinstance(base.dt, float) and base.dt > 0


@pytest.mark.parametrize("env_id", PAPER_ENV_IDS)
def test_time_limit_truncates(env_id: str) -> None:
    env = gym.make(env_id)
    env.reset(seed=0)
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    for t in range(MAX_STEPS[env_id]):
        _, _, terminated, truncated, _ = env.step(zero)
        assert not terminated
        assert truncated == (t == MAX_STEPS[env_id] - 1)


def test_aliases_resolve() -> None:
    assert set(ALIASES) == {"DoubleIntegrator", "PlanarArm", "Acrobot-cont", "MountainCar-cont"}
    for alias, env_id in ALIASES.items():
        assert resolve_env_id(alias) == env_id
        assert resolve_env_id(alias.lower()) == env_id
        assert resolve_env_id(env_id) == env_id
    assert resolve_env_id("Pendulum-v1") == "Pendulum-v1"
    assert make_env("Acrobot-cont").spec.id == "pps_explore/Acrobot-cont-v0"


def test_unknown_env_lists_aliases() -> None:
    with pytest.raises(ValueError, match="Acrobot-cont") as info:
        resolve_env_id("Acrobat")
    assert "\n" not in str(info.value)


def test_require_linearizable_names_missing_members() -> None:
    with pytest.raises(TypeError, match="linearize") as info:
        require_linearizable(gym.make("Pendulum-v1"))
    for name in ("state_space", "get_state", "set_state", "dt"):
        assert name in str(info.value)


def test_import_and_make() -> None:
    assert pps_explore.__version__
    env = gym.make("pps_explore/Acrobot-cont-v0")
    obs, _ = env.reset(seed=1)
    np.testing.assert_array_equal(obs, np.zeros(4))


# --- reward thresholds: the return only a policy past the env's local optimum gets -----


def _episode_return(env_id: str, policy, state=None) -> float:
    """The return of one episode of ``policy(obs) -> action``, from ``state`` if given."""
    env = gym.make(env_id)
    obs, _ = env.reset(seed=0)
    if state is not None:
        require_linearizable(env).set_state(state)
        obs = np.asarray(state, dtype=np.float64)
    total, done = 0.0, False
    while not done:
        obs, reward, terminated, truncated, _ = env.step(policy(obs))
        total, done = total + float(reward), terminated or truncated
    return total


def _pd_to(position: float):
    """A PD law that drives the double integrator to ``position`` and holds it there."""
    return lambda obs: np.clip([-2.0 * (obs[0] - position) - 2.5 * obs[1]], -1, 1).astype(
        np.float32
    )


def test_every_paper_env_registers_a_reward_threshold() -> None:
    for env_id in PAPER_ENV_IDS:
        assert isinstance(gym.spec(env_id).reward_threshold, float), env_id


def test_double_integrator_threshold_is_more_than_the_near_goal_gives() -> None:
    env_id = "pps_explore/DoubleIntegrator-v0"
    threshold = gym.spec(env_id).reward_threshold
    near = _episode_return(env_id, _pd_to(-2.5))  # G1, reward at most 1 a step
    far = _episode_return(env_id, _pd_to(6.0))  # G2, reward up to 2
    assert near < threshold < far
    assert threshold == MAX_STEPS[env_id] * 1.0  # G1's best reward on every step


def test_car_threshold_is_gymnasiums_and_acrobot_threshold_is_the_goals_reward() -> None:
    car = gym.spec("pps_explore/MountainCar-cont-v0").reward_threshold
    assert car == gym.spec("MountainCarContinuous-v0").reward_threshold
    acrobot = "pps_explore/Acrobot-cont-v0"
    zero = np.zeros(1, dtype=np.float32)
    at_goal = _episode_return(acrobot, lambda obs: zero, state=[np.pi, 0.0, 0.0, 0.0])
    assert _episode_return(acrobot, lambda obs: zero) == 0.0  # hanging at rest: never
    assert at_goal == gym.spec(acrobot).reward_threshold == 1.0
