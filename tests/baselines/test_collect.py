"""``baselines.collect``: online DDPG/SAC whose every transition becomes a Minari dataset."""

import json
import os
from pathlib import Path

import gymnasium as gym
import minari
import numpy as np
import pytest

from baselines import collect as collect_module
from baselines.collect import EpisodeRecorder, collect, default_curve_path
from baselines.curves import read_curve, sidecar_path
from pps_explore.provenance import machine_info, source_info
from tests.helpers import REPO, run_module

WALK_ID = "test_collect/Walk-v0"
TINY = {"policy_kwargs": {"net_arch": [16, 16]}, "algo_kwargs": {"learning_starts": 50}}
SAC_STEPS = 450  # DoubleIntegrator episodes are 200 steps: 200 + 200 + 50 (cut)
DDPG_STEPS = 300


class WalkEnv(gym.Env):
    """A 1-D walk that terminates at ``|x| > 1``; actions in ``[-2, 3]``, not ``[-1, 1]``."""

    def __init__(self):
        """Spaces and the start position."""
        self.observation_space = gym.spaces.Box(-3.0, 3.0, (2,), np.float32)
        self.action_space = gym.spaces.Box(
            np.array([-2.0], np.float32), np.array([3.0], np.float32)
        )
        self.x = 0.0

    def _obs(self):
        return np.array([self.x, self.x**2], dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x = float(self.np_random.uniform(-0.5, 0.5))
        return self._obs(), {}

    def step(self, action):
        a = float(np.clip(np.asarray(action)[0], -2.0, 3.0))
        self.x = float(np.clip(self.x + 0.1 * (a - 0.5), -1.5, 1.5))
        return self._obs(), -abs(self.x - 0.3), abs(self.x) > 1.0, False, {}


if WALK_ID not in gym.registry:
    gym.register(WALK_ID, entry_point=f"{__name__}:WalkEnv", max_episode_steps=40)


def _tiny_run(algo, env, steps, seed, tmp, **kwargs):
    return collect(
        algo,
        env,
        steps,
        seed,
        eval_every=150,
        eval_episodes=1,
        curve_path=tmp / f"{algo}-{seed}-{kwargs.get('dataset_id', 'x').replace('/', '_')}.csv",
        keep_model=True,
        **TINY,
        **kwargs,
    )


@pytest.fixture(scope="module")
def shared_runs(tmp_path_factory):
    """One SAC run on a paper env and one DDPG run on the toy walk, in their own root."""
    root = tmp_path_factory.mktemp("collect-root")
    tmp = tmp_path_factory.mktemp("collect-curves")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MINARI_DATASETS_PATH", str(root))
        runs = {
            "sac": _tiny_run("sac", "DoubleIntegrator", SAC_STEPS, 0, tmp),
            "ddpg": _tiny_run("ddpg", WALK_ID, DDPG_STEPS, 0, tmp),
        }
    return root, runs


@pytest.fixture
def runs(shared_runs, monkeypatch):
    root, runs = shared_runs
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    return runs


def _datasets(root: Path) -> list[str]:
    return sorted(str(p.parent.relative_to(root)) for p in Path(root).rglob("data") if p.is_dir())


def _episodes(dataset_id):
    return list(minari.load_dataset(dataset_id).iterate_episodes())


def _meta(result) -> dict:
    return minari.load_dataset(result.dataset_id).storage.metadata


def _flat(episodes):
    """Transition arrays ``(obs, next_obs, action, reward, terminated, truncated)``."""
    return (
        np.concatenate([ep.observations[:-1] for ep in episodes]),
        np.concatenate([ep.observations[1:] for ep in episodes]),
        np.concatenate([ep.actions for ep in episodes]),
        np.concatenate([ep.rewards for ep in episodes]),
        np.concatenate([ep.terminations for ep in episodes]),
        np.concatenate([ep.truncations for ep in episodes]),
    )


@pytest.mark.parametrize("algo", ["sac", "ddpg"])
def test_smoke_dataset_loads_with_every_step(runs, algo) -> None:
    result = runs[algo]
    steps = SAC_STEPS if algo == "sac" else DDPG_STEPS
    dataset = minari.load_dataset(result.dataset_id)
    assert result.dataset_id == (
        "pps/doubleintegrator/sac-v0" if algo == "sac" else "pps/walk/ddpg-v0"
    )
    assert dataset.total_steps == result.steps == steps
    episodes = list(dataset.iterate_episodes())
    assert len(episodes) == dataset.total_episodes == result.episodes
    assert sum(len(ep.actions) for ep in episodes) == steps
    env = dataset.recover_environment()
    assert env.spec.id == result.env_id
    env.close()
    meta = dataset.storage.metadata
    assert meta["algorithm"] == algo and meta["seed"] == 0 and meta["total_env_steps"] == steps
    assert meta["algo_kwargs"] == {"learning_starts": 50, "policy_kwargs": {"net_arch": [16, 16]}}
    hp = meta["hyperparameters"]
    assert hp["net_arch"] == [16, 16] and hp["learning_starts"] == 50
    assert hp["batch_size"] == 256 and hp["train_freq"] == [1, "step"]
    if algo == "ddpg":
        assert hp["action_noise"] == {"type": "NormalActionNoise", "mean": [0.0], "sigma": [0.1]}
        assert hp["learning_rate"] == 1e-3 and hp["n_critics"] == 1
    else:
        assert hp["action_noise"] is None and hp["ent_coef"] == "auto"
    assert meta["sb3_version"] and meta["pps_version"]
    assert meta["pps_source"] == source_info()
    assert meta["coverage"] == result.coverage and 0 < result.coverage <= 100
    # the last episode was cut by the end of training
    assert episodes[-1].truncations[-1] and not episodes[-1].terminations[-1]
    for ep in episodes:  # done only at the last step of an episode
        done = ep.terminations | ep.truncations
        assert done[-1] and not done[:-1].any()
        assert ep.actions.dtype == np.float32
    if algo == "sac":  # paper env: true states stored, T + 1 rows
        assert [len(ep.actions) for ep in episodes] == [200, 200, 50]
        for ep in episodes:
            assert ep.infos["state"].shape == (len(ep.actions) + 1, 2)
            np.testing.assert_array_equal(ep.infos["state"], ep.observations)
    else:
        assert all(not ep.infos for ep in episodes)
        flat = _flat(episodes)
        assert flat[4].any() and flat[5][:-1].any()  # both terminations and time limits


@pytest.mark.parametrize("algo", ["sac", "ddpg"])
def test_dataset_matches_the_replay_buffer(runs, algo) -> None:
    result = runs[algo]
    model, n = result.model, result.steps
    buf = model.replay_buffer
    assert buf.pos == n and not buf.full and model.num_timesteps == n
    obs, next_obs, actions, rewards, terms, truncs = _flat(_episodes(result.dataset_id))
    np.testing.assert_array_equal(buf.observations[:n, 0], obs)
    # includes the episode ends, where SB3 took infos["terminal_observation"]
    np.testing.assert_array_equal(buf.next_observations[:n, 0], next_obs)
    # the buffer holds actions scaled to [-1, 1]; the dataset what env.step received
    np.testing.assert_allclose(
        buf.actions[:n, 0], model.policy.scale_action(actions), rtol=0, atol=1e-6
    )
    low, high = model.action_space.low, model.action_space.high
    assert np.all(actions >= low) and np.all(actions <= high)
    if algo == "ddpg":  # the walk's actions are not in [-1, 1]: the scales differ
        assert np.abs(actions - buf.actions[:n, 0]).max() > 0.1
    np.testing.assert_array_equal(buf.rewards[:n, 0], rewards.astype(np.float32))
    dones, timeouts = buf.dones[:n, 0].astype(bool), buf.timeouts[:n, 0].astype(bool)
    # the last transition is cut by the end of training, not by the env
    np.testing.assert_array_equal(dones[:-1], (terms | truncs)[:-1])
    np.testing.assert_array_equal(timeouts[:-1], (truncs & ~terms)[:-1])
    assert not dones[-1] and truncs[-1] and not terms[-1]
    assert dones.sum() == len(_episodes(result.dataset_id)) - 1


def test_transitions_replay_on_the_real_env(runs) -> None:
    episodes = _episodes(runs["sac"].dataset_id)
    env = gym.make("pps_explore/DoubleIntegrator-v0").unwrapped
    env.reset(seed=0)
    for ep in episodes:
        states = ep.infos["state"]
        np.testing.assert_array_equal(states[0], [0.0, 0.0])  # the reset state, every episode
        for t in range(len(ep.actions)):
            env.set_state(states[t])
            obs, reward, terminated, _, _ = env.step(ep.actions[t])
            np.testing.assert_array_equal(obs, ep.observations[t + 1])
            np.testing.assert_array_equal(env.get_state(), states[t + 1])
            assert reward == ep.rewards[t] and terminated == ep.terminations[t]


def test_seeded_runs_are_deterministic(runs, tmp_path) -> None:
    def arrays(dataset_id):
        return _flat(_episodes(dataset_id))

    heard = []  # on_eval hears each point as it is made, and changes nothing
    again_sac = _tiny_run(
        "sac",
        "DoubleIntegrator",
        SAC_STEPS,
        0,
        tmp_path,
        dataset_id="re/sac-v0",
        on_eval=heard.append,
    )
    assert heard == list(again_sac.curve) and len(heard) > 2
    again_ddpg = _tiny_run("ddpg", WALK_ID, DDPG_STEPS, 0, tmp_path, dataset_id="re/ddpg-v0")
    other = _tiny_run("ddpg", WALK_ID, DDPG_STEPS, 1, tmp_path, dataset_id="re/ddpg1-v0")
    for first, second in ((runs["sac"], again_sac), (runs["ddpg"], again_ddpg)):
        for a, b in zip(arrays(first.dataset_id), arrays(second.dataset_id), strict=True):
            np.testing.assert_array_equal(a, b)
        assert first.curve == second.curve
    base, changed = arrays(runs["ddpg"].dataset_id), arrays(other.dataset_id)
    assert not np.array_equal(base[2], changed[2])


def test_ddpg_noise_sigma_is_used_and_recorded(runs, tmp_path) -> None:
    quiet = _tiny_run(
        "ddpg", WALK_ID, DDPG_STEPS, 0, tmp_path, dataset_id="noise/quiet-v0", noise_sigma=0
    )
    loud = _tiny_run(
        "ddpg", WALK_ID, DDPG_STEPS, 0, tmp_path, dataset_id="noise/loud-v0", noise_sigma=0.3
    )
    assert quiet.model.action_noise is None
    assert loud.model.action_noise._sigma.tolist() == [0.3]
    hp = {r.dataset_id: _meta(r)["hyperparameters"] for r in (quiet, loud)}
    assert hp[quiet.dataset_id]["action_noise"] is None
    assert hp[loud.dataset_id]["action_noise"]["sigma"] == [0.3]
    default = _flat(_episodes(runs["ddpg"].dataset_id))[2]  # actions at sigma 0.1, seed 0
    for run in (quiet, loud):
        assert not np.array_equal(_flat(_episodes(run.dataset_id))[2], default)


def test_curve_csv_and_sidecar(runs) -> None:
    result = runs["sac"]
    points = read_curve(result.curve_path)
    assert [p.step for p in points] == [0, 150, 300, 450]
    assert all(len(p.returns) == 1 for p in points)
    assert tuple(points) == result.curve
    info = json.loads(sidecar_path(result.curve_path).read_text())
    assert info["curve"] == "direct" and info["learner"] == "sac"
    assert info["dataset_id"] == result.dataset_id and info["seed"] == 0
    assert info["eval"] == {"every": 150, "episodes": 1, "seed": 0}
    assert info["hyperparameters"]["net_arch"] == [16, 16] and info["wall_time_s"] > 0
    # DDPG: 300 is a multiple of 150 -> evaluated once at the end, not twice
    assert [p.step for p in runs["ddpg"].curve] == [0, 150, 300]


def test_default_curve_path() -> None:
    path = default_curve_path("pps_explore/Acrobot-cont-v0", "sac", 3)
    assert path == REPO / "baselines/results/curves/acrobot-cont/sac-direct-seed3.csv"


def test_recorder_cuts_episodes_at_reset_and_finish() -> None:
    rec = EpisodeRecorder(gym.make(WALK_ID), record_state=False)
    rec.reset(seed=0)
    for _ in range(3):
        rec.step(np.array([0.5]))  # x does not move: no termination
    rec.reset()  # mid-episode: stored, cut
    obs, *_ = rec.step(np.array([3.0], dtype=np.float64))
    rec.reset()
    episodes = rec.finish()  # the open episode has one step
    assert [len(ep.actions) for ep in episodes] == [3, 1]
    assert all(ep.truncations[-1] and not ep.terminations.any() for ep in episodes)
    assert episodes[1].actions.dtype == np.float32
    np.testing.assert_array_equal(episodes[1].observations[1], obs)
    rec.reset()
    assert len(rec.finish()) == 2 and rec.total_steps == 4  # an episode without steps is dropped


def test_api_rejects_bad_arguments_before_training(runs, tmp_path, monkeypatch) -> None:
    def no_training(*args, **kwargs):
        raise AssertionError("training started")

    monkeypatch.setattr(collect_module, "_build_model", no_training)
    curve = tmp_path / "c.csv"
    cases = [
        (ValueError, dict(algo="ppo")),
        (ValueError, dict(env_name="NoSuchEnv")),
        (ValueError, dict(steps=0)),
        (ValueError, dict(steps=True)),
        (ValueError, dict(seed=-1)),
        (ValueError, dict(seed=True)),
        (ValueError, dict(eval_seed=-1)),
        (ValueError, dict(eval_every=0)),
        (ValueError, dict(dataset_id="no version")),
        (ValueError, dict(algo_kwargs={"seed": 3})),
        (ValueError, dict(noise_sigma=0.2)),  # SAC takes no action noise
        (ValueError, dict(algo="ddpg", noise_sigma=-0.1)),
        (ValueError, dict(algo="ddpg", noise_sigma=float("nan"))),
        (ValueError, dict(algo="ddpg", noise_sigma=True)),
        (FileExistsError, dict(dataset_id=runs["sac"].dataset_id)),
        (TypeError, dict(env_name="CartPole-v1")),
    ]
    before = _datasets(os.environ["MINARI_DATASETS_PATH"])
    for exc, override in cases:
        kwargs = dict(algo="sac", env_name="DoubleIntegrator", steps=10, curve_path=curve)
        kwargs.update(override)
        with pytest.raises(exc):
            collect(**kwargs)
    with pytest.raises(TypeError, match="paper's version of Acrobot-v1 is the alias Acrobot-cont"):
        collect("ddpg", "Acrobot-v1", 10, curve_path=curve)  # Gymnasium's discrete original
    curve.write_text("")
    with pytest.raises(FileExistsError, match="curve file"):
        collect("sac", "DoubleIntegrator", 10, dataset_id="new/one-v0", curve_path=curve)
    assert _datasets(os.environ["MINARI_DATASETS_PATH"]) == before


def test_failed_training_writes_nothing(minari_root, tmp_path, monkeypatch) -> None:
    calls = []

    def failing_evaluate(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise RuntimeError("boom")
        return (0.0,)

    monkeypatch.setattr(collect_module, "evaluate", failing_evaluate)
    curve = tmp_path / "c.csv"
    with pytest.raises(RuntimeError, match="boom"):
        collect("ddpg", WALK_ID, 300, eval_every=100, eval_episodes=1, curve_path=curve, **TINY)
    assert _datasets(minari_root) == []
    assert not curve.exists() and not sidecar_path(curve).exists()
    assert not [p for p in minari_root.rglob("*") if p.is_dir() and p.name.startswith(".")]


def _cli(args, root):
    return run_module("baselines.collect", args, root)


def test_cli_small_run(minari_root, tmp_path) -> None:
    curve = tmp_path / "curve.csv"
    out = _cli(
        [
            "--algo",
            "ddpg",
            "--env",
            "DoubleIntegrator",
            "--steps",
            "3e2",
            "--seed",
            "2",
            "--dataset-id",
            "cli/di/ddpg-v0",
            "--eval-every",
            "100",
            "--eval-episodes",
            "1",
            "--curve",
            str(curve),
            "--sb2-defaults",
            "--no-progress",
        ],
        minari_root,
    )
    assert out.returncode == 0, out.stderr
    assert out.stderr == ""  # SB3's import of the legacy gym prints its notice unseen
    for word in ("cli/di/ddpg-v0", "env steps     300", "episodes      2", "coverage"):
        assert word in out.stdout
    assert "minari.load_dataset('cli/di/ddpg-v0')" in out.stdout
    assert _datasets(minari_root) == ["cli/di/ddpg-v0"]
    dataset = minari.load_dataset("cli/di/ddpg-v0")
    assert dataset.total_steps == 300 and dataset.storage.metadata["seed"] == 2
    assert dataset.storage.metadata["machine"] == machine_info()  # the CPU it was made on
    assert [p.step for p in read_curve(curve)] == [0, 100, 200, 300]
    hp = dataset.storage.metadata["hyperparameters"]  # --sb2-defaults, no --noise-sigma
    assert hp["net_arch"] == [64, 64] and hp["gradient_steps"] == 50
    assert hp["action_noise"] is None


@pytest.mark.parametrize(
    "args",
    [
        ["--algo", "ppo", "--env", "DoubleIntegrator", "--steps", "100"],
        ["--algo", "sac", "--env", "NoSuchEnv", "--steps", "100"],
        ["--algo", "sac", "--env", "DoubleIntegrator", "--steps", "0"],
        ["--algo", "sac", "--env", "DoubleIntegrator", "--steps", "100", "--eval-every", "0"],
        ["--algo", "sac", "--env", "CartPole-v1", "--steps", "100"],
        ["--algo", "sac", "--env", "DoubleIntegrator", "--steps", "100", "--dataset-id", "EXISTS"],
        ["--algo", "sac", "--env", "DoubleIntegrator", "--steps", "100", "--sb2-defaults"],
        ["--algo", "sac", "--env", "DoubleIntegrator", "--steps", "100", "--noise-sigma", "0.2"],
        ["--algo", "ddpg", "--env", "DoubleIntegrator", "--steps", "100", "--noise-sigma", "-1"],
        ["--algo", "ddpg", "--env", "DoubleIntegrator", "--steps", "300", "--sb2-defaults"]
        + ["--eval-every", "150"],  # SB2 trains every 100 steps: 150 falls inside a rollout
    ],
    ids=[
        "algo",
        "env",
        "steps",
        "eval-every",
        "discrete",
        "exists",
        "sb2-sac",
        "sac-noise",
        "sigma",
        "sb2-eval-every",
    ],
)
def test_cli_bad_input_is_one_line_and_writes_nothing(shared_runs, tmp_path, args) -> None:
    root, runs = shared_runs
    args = [runs["sac"].dataset_id if a == "EXISTS" else a for a in args]
    before = sorted(p for p in root.rglob("*"))
    curve = tmp_path / "curve.csv"
    out = _cli([*args, "--curve", str(curve), "--no-progress"], root)
    assert out.returncode == 2, out.stderr
    assert len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert "error:" in out.stderr and "Traceback" not in out.stderr and out.stdout == ""
    assert sorted(p for p in root.rglob("*")) == before and not curve.exists()
    if runs["sac"].dataset_id in args:
        assert "already exists" in out.stderr and "--overwrite" in out.stderr
