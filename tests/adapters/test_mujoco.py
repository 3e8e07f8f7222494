"""MujocoAdapter: Gymnasium's MuJoCo envs under the linearizable-env contract."""

from __future__ import annotations

import json
import math

import gymnasium as gym
import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco", reason="the [mujoco] extra is not installed")

from pps_explore import MujocoAdapter, PlannerExplorer, as_linearizable  # noqa: E402
from pps_explore.adapters import MujocoStateSpec  # noqa: E402
from pps_explore.planning import affine_discretize  # noqa: E402
from tests.helpers import run_cli, run_python  # noqa: E402

ENVS = ["InvertedPendulum-v5", "Reacher-v5"]


def _adapter(env_id: str, seed: int = 0) -> tuple[gym.Env, MujocoAdapter]:
    env = gym.make(env_id)
    env.reset(seed=seed)
    adapter = as_linearizable(env)
    assert isinstance(adapter, MujocoAdapter)
    return env, adapter


@pytest.mark.parametrize("env_id", ENVS)
def test_state_round_trip_is_exact(env_id: str) -> None:
    env, ad = _adapter(env_id)
    rng = np.random.default_rng(0)
    space = ad.state_space
    for _ in range(5):
        x = rng.uniform(space.low, space.high)
        ad.set_state(x)
        np.testing.assert_array_equal(ad.get_state(), x)


@pytest.mark.parametrize("env_id", ENVS)
def test_steps_equal_gymnasiums_own(env_id: str) -> None:
    # the adapter steps MuJoCoEnv.step itself: same observations and rewards as a
    # plain env driven with the same actions from the same reset
    plain = gym.make(env_id)
    env, ad = _adapter(env_id, seed=3)
    plain.reset(seed=3)
    rng = np.random.default_rng(1)
    for _ in range(40):
        a = rng.uniform(env.action_space.low, env.action_space.high).astype(np.float32)
        o1, r1, t1, _, _ = plain.unwrapped.step(a)
        o2, r2, t2, _, _ = ad.step(a)
        np.testing.assert_allclose(o2, o1, rtol=1e-9, atol=1e-9)
        assert r2 == pytest.approx(r1, rel=1e-9, abs=1e-9)
        assert t1 == t2
        if t1:
            break


@pytest.mark.parametrize("env_id", ENVS)
def test_replay_after_set_state_is_bit_exact(env_id: str) -> None:
    env, ad = _adapter(env_id)
    rng = np.random.default_rng(2)
    states, actions, obs, rewards = [ad.get_state()], [], [], []
    for _ in range(60):
        a = rng.uniform(env.action_space.low, env.action_space.high).astype(np.float32)
        o, r, term, _, _ = ad.step(a)
        states.append(ad.get_state())
        actions.append(a)
        obs.append(o)
        rewards.append(r)
        if term:
            break
    replay_env, replay = _adapter(env_id)  # a second env, same reset: the same goal
    for t in reversed(range(len(actions))):  # any order: each step depends on its state only
        replay.set_state(states[t])
        o, r, _, _, _ = replay.step(actions[t])
        np.testing.assert_array_equal(o, obs[t])
        assert r == rewards[t]
        np.testing.assert_array_equal(replay.get_state(), states[t + 1])


def test_reacher_shoulder_angle_is_folded() -> None:
    env, ad = _adapter("Reacher-v5")
    for _ in range(200):  # full torque on the shoulder spins it past pi
        ad.step(np.array([1.0, 0.0], dtype=np.float32))
    s = ad.get_state()
    assert -math.pi <= s[0] < math.pi
    assert abs(env.unwrapped.data.qpos[0]) < math.pi + 1e-12
    assert ad.state_difference(np.array([3.1, 0, 0, 0]), np.array([-3.1, 0, 0, 0]))[0] == (
        pytest.approx(6.2 - 2 * math.pi)
    )


@pytest.mark.parametrize("env_id", ENVS)
def test_step_model_predicts_nearby_steps(env_id: str) -> None:
    # the linearisation, discretised, predicts the env's step for small deviations
    # with an error that shrinks quadratically (first-order accurate model)
    env, ad = _adapter(env_id)
    rng = np.random.default_rng(4)
    mid = (ad.state_space.low + ad.state_space.high) / 2
    x = mid + 0.1 * (ad.state_space.high - ad.state_space.low) * rng.uniform(-1, 1, mid.shape)
    u = np.zeros(env.action_space.shape)
    a, b, c = ad.linearize(x, u)
    G, H, g = affine_discretize(a, b, c, ad.dt)
    dx = rng.normal(size=x.shape) * (ad.state_space.high - ad.state_space.low) * 1e-3
    du = rng.normal(size=u.shape) * 1e-2
    errors = []
    for scale in (1.0, 0.5):
        ad.set_state(x + scale * dx)
        ad.step((u + scale * du).astype(np.float32))
        actual = ad.state_difference(ad.get_state(), x)
        predicted = g + G @ (scale * dx) + H @ (scale * du).astype(np.float32)
        errors.append(np.abs(actual - predicted).max())
    assert errors[0] < 1e-3
    assert errors[1] < 0.4 * errors[0] + 1e-9


def test_centred_differences_equal_mjd_transition_fd() -> None:
    # MuJoCo's own mjd_transitionFD, where it applies (not RK4), is the reference
    env = gym.make("InvertedPendulum-v5")
    env.reset(seed=0)
    env.unwrapped.model.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    ad = MujocoAdapter(env)
    x, u = np.array([0.1, 0.05, -0.3, 0.4]), np.array([0.7])
    g1, h1 = ad._centred_differences(x, u)
    g2, h2 = ad._transition_fd(x, u)
    np.testing.assert_allclose(g1, g2, atol=1e-6)
    np.testing.assert_allclose(h1, h2, atol=1e-6)
    # and linearize() takes the mjd_transitionFD path for this integrator
    a, b, c = ad.linearize(x, u)
    G, H, _ = affine_discretize(a, b, c, ad.dt)
    np.testing.assert_allclose(G, g2, atol=1e-9)
    np.testing.assert_allclose(H, h2, atol=1e-9)


def test_unknown_env_needs_bounds_and_free_joints_are_refused() -> None:
    with pytest.raises(TypeError, match="no state bounds known for HalfCheetahEnv"):
        MujocoAdapter(gym.make("HalfCheetah-v5"))
    with pytest.raises(TypeError, match="nq == nv"):
        MujocoAdapter(gym.make("Ant-v5"))  # a free joint: quaternion, nq = nv + 1
    spec = MujocoStateSpec(low=(-1.0,) * 18, high=(1.0,) * 18)
    ad = MujocoAdapter(gym.make("HalfCheetah-v5"), state_spec=spec)
    assert ad.state_space.shape == (18,)


@pytest.mark.parametrize("env_id", ENVS)
def test_explorer_dataset_replays_in_a_fresh_process(env_id: str, minari_root) -> None:
    env = gym.make(env_id)
    dataset_id = f"test/{env_id.lower()}/aqr-rrt-v0"
    explorer = PlannerExplorer(env)
    dataset = explorer.collect(600, dataset_id=dataset_id)
    assert dataset.total_steps == 600
    ep = next(dataset.iterate_episodes())
    assert ep.observations.shape[1:] == env.observation_space.shape
    assert ep.infos["state"].shape[1] == explorer.base.state_space.shape[0]
    code = (
        "import json, minari\n"
        f"ds = minari.load_dataset({dataset_id!r})\n"
        "env = ds.recover_environment()\n"
        "print(json.dumps([env.spec.id, ds.total_steps]))\n"
    )
    out = run_python(code, minari_root, check=True)
    assert json.loads(out.stdout.strip().splitlines()[-1]) == [env_id, 600]
    check = run_cli(["validate", dataset_id], minari_root)
    assert check.returncode == 0, check.stdout + check.stderr


def test_replay_is_exact_with_a_joint_limit_active() -> None:
    # Reacher's elbow pressed into its limit: the constraint solver runs, and its warm
    # start (which set_state keeps) would make plain set_state + step differ in the
    # last bits; the adapter zeroes it, so the replay is exact
    env, ad = _adapter("Reacher-v5")
    states, actions, results = [], [], []
    for t in range(120):
        a = np.array([0.3 * math.sin(t / 5), 1.0], dtype=np.float32)
        states.append(ad.get_state())
        ad.step(a)
        actions.append(a)
        results.append(ad.get_state())
    assert env.unwrapped.data.nefc > 0  # the limit is active
    _, replay = _adapter("Reacher-v5")
    for s, a, want in zip(states, actions, results, strict=True):
        replay.set_state(s)
        replay.step(a)
        np.testing.assert_array_equal(replay.get_state(), want)


def test_cli_explores_a_mujoco_env_as_a_user_types_it(minari_root) -> None:
    out = run_cli(["--env", "InvertedPendulum-v5", "--steps", "500", "--no-progress"], minari_root)
    assert out.returncode == 0, out.stderr
    assert "pps/invertedpendulum/aqr-rrt-v0" in out.stdout
    assert "coverage" in out.stdout


def test_cli_without_mujoco_says_what_to_install(minari_root) -> None:
    code = (
        "import sys\n"
        "sys.modules['mujoco'] = None  # as if the [mujoco] extra were not installed\n"
        "from pps_explore.cli import main\n"
        "main(['--env', 'Reacher-v5', '--steps', '100'])\n"
    )
    out = run_python(code, minari_root)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert "pip install 'pps-explore[mujoco]'" in lines[0]
    assert not list(minari_root.iterdir())
