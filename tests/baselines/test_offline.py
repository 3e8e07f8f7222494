"""Offline SAC learners (``baselines.offline``): fixed buffer, paper settings, curves, CLI."""

from __future__ import annotations

import json
import os

import minari
import numpy as np
import pytest

from baselines.curves import read_curve, sidecar_path
from baselines.offline import (
    ENT_COEF,
    LEARNERS,
    D3rlpySAC,
    StepCounter,
    default_curve_path,
    make_learner,
    reward_normalization,
    train_offline,
)
from pps_explore import PlannerExplorer, make_env, to_d4rl_dict
from pps_explore.provenance import source_info
from tests.helpers import REPO, run_module, write_pendulum_dataset

pytestmark = pytest.mark.usefixtures("one_torch_thread")

DI_ID = "test/double-integrator/aqr-rrt-v0"
EPISODE_STEPS = 200  # DoubleIntegrator never terminates; TimeLimit 200
TINY = {"hidden": (16, 16), "eval_every": 50, "eval_episodes": 2}
TINY_STEPS = 120  # not a multiple of eval_every: the last evaluation is at 120


@pytest.fixture(scope="module")
def di_root(tmp_path_factory):
    """A Minari root holding one small PPS DoubleIntegrator dataset (made once)."""
    root = tmp_path_factory.mktemp("offline-minari")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MINARI_DATASETS_PATH", str(root))
        PlannerExplorer(make_env("DoubleIntegrator")).collect(500, dataset_id=DI_ID)
    return root


@pytest.fixture
def di(di_root, minari_root, monkeypatch):
    """The DoubleIntegrator dataset, with ``MINARI_DATASETS_PATH`` pointing at its root."""
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(di_root))
    return minari.load_dataset(DI_ID)


@pytest.fixture(scope="module")
def tiny_runs(di_root, tmp_path_factory):
    """Each learner trained twice with seed 0: ``{learner: (run_a, run_b)}``."""
    out = tmp_path_factory.mktemp("offline-curves")
    runs = {}
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MINARI_DATASETS_PATH", str(di_root))
        for learner in LEARNERS:
            runs[learner] = tuple(
                train_offline(DI_ID, learner, TINY_STEPS, 0, out=out / f"{learner}-{i}.csv", **TINY)
                for i in range(2)
            )
    return runs


def _synthetic(dataset_id: str, *, constant_reward: float | None = None):
    """A Pendulum-v1 dataset (actions in [-2, 2]); episodes 0 and 2 terminate, 3 truncate."""
    return write_pendulum_dataset(
        dataset_id,
        (7, 5, 9, 4, 6),
        (0, 2),
        seed=3,
        constant_reward=constant_reward,
        description="synthetic episodes for the offline learners' buffer tests",
    )


def _d3rlpy_rewards(learner) -> np.ndarray:
    return np.concatenate([ep.rewards[: ep.transition_count, 0] for ep in learner.buffer.episodes])


def _sb3_rewards(learner) -> np.ndarray:
    rb = learner.model.replay_buffer
    return rb.rewards[: rb.size(), 0]


# --------------------------------------------------------------------------- runs


@pytest.mark.parametrize("learner", LEARNERS)
def test_smoke_run_writes_curve_and_sidecar(tiny_runs, learner) -> None:
    run = tiny_runs[learner][0]
    points = read_curve(run.curve_path)
    assert [p.step for p in points] == [0, 50, 100, TINY_STEPS]
    assert all(len(p.returns) == TINY["eval_episodes"] for p in points)
    assert points == list(run.points)
    assert all(np.isfinite(p.mean_return) for p in points)
    info = json.loads(sidecar_path(run.curve_path).read_text())
    assert run.sidecar_path == sidecar_path(run.curve_path)
    assert info["learner"] == learner
    assert info["dataset_id"] == DI_ID
    assert info["dataset_total_steps"] == 500
    assert info["seed"] == 0
    assert info["steps"] == TINY_STEPS
    assert info["hidden"] == [16, 16] and info["activation"] == "tanh"
    assert info["batch_size"] == 256 and info["ent_coef"] == ENT_COEF
    for key in ("reward_mean", "reward_std", "wall_time_s", "updates_per_s"):
        assert np.isfinite(info[key]) and info[key] != 0
    assert info["learner_hyperparameters"]["library"].split()[0] in ("d3rlpy", "stable-baselines3")
    assert info["pps_source"] == source_info()  # the code that trained it


def test_on_eval_hears_every_point_as_it_is_made(di_root, tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(di_root))
    heard = []

    def on_eval(point) -> None:  # the curve file is written at the end, after this
        assert not (tmp_path / "c.csv").exists()
        heard.append(point)

    run = train_offline(
        DI_ID, "d3rlpy-sac", 100, 0, out=tmp_path / "c.csv", on_eval=on_eval, **TINY
    )
    assert heard == list(run.points) and [p.step for p in heard] == [0, 50, 100]


@pytest.mark.parametrize("learner", LEARNERS)
def test_env_never_stepped_in_training_but_eval_env_is(tiny_runs, learner) -> None:
    run = tiny_runs[learner][0]
    assert run.env_steps_during_training == 0
    assert run.info["env_steps_during_training"] == 0
    assert run.info["env_resets_during_training"] == 0
    n_evals = len(run.points)
    assert run.eval_env_steps == n_evals * TINY["eval_episodes"] * EPISODE_STEPS
    env = run.learner_object.env
    assert isinstance(env, StepCounter) and env.steps == 0


def test_counter_sits_on_sb3s_env_path_and_a_stepped_env_fails_the_run(
    di, monkeypatch, tmp_path
) -> None:
    learner = make_learner("sb3-sac", di, seed=0, hidden=(8, 8))
    vec_env = learner.model.get_env()
    vec_env.reset()
    vec_env.step(np.zeros((1, 1), dtype=np.float32))
    assert (learner.env.steps, learner.env.resets) == (1, 1)

    def stepping_update(self, n_steps: int) -> None:
        self.env.reset(seed=0)
        self.env.step(self.env.action_space.sample())

    monkeypatch.setattr(D3rlpySAC, "update", stepping_update)
    with pytest.raises(RuntimeError, match="stepped 1 times"):
        train_offline(
            DI_ID, "d3rlpy-sac", 10, 0, eval_every=10, eval_episodes=1, hidden=(8, 8), out=tmp_path
        )


def test_make_learner_refuses_bad_sizes_and_takes_numpy_ones(di) -> None:
    for kwargs, message in (
        ({"hidden": ()}, "hidden must be positive layer sizes"),
        ({"hidden": (8, True)}, r"hidden must be positive layer sizes, got \(8, True\)"),
        ({"hidden": (8, 2.0)}, "hidden must be positive layer sizes"),
        ({"batch_size": True}, "batch_size must be a positive integer, got True"),
        ({"batch_size": 0}, "batch_size must be a positive integer, got 0"),
    ):
        with pytest.raises(ValueError, match=message):
            make_learner("sb3-sac", di, seed=0, **({"hidden": (8, 8)} | kwargs))
    learner = make_learner("sb3-sac", di, seed=0, hidden=np.array([8, 8]), batch_size=np.int64(4))
    assert type(learner.batch_size) is int and learner.batch_size == 4


# --------------------------------------------------------------------------- rewards


def test_reward_normalisation_matches_numpy_and_both_buffers_agree(di) -> None:
    raw = np.concatenate([np.asarray(ep.rewards, dtype=np.float64) for ep in di.iterate_episodes()])
    norm = reward_normalization(to_d4rl_dict(di)["rewards"])
    assert norm.mean == pytest.approx(raw.mean(), rel=1e-12)
    assert norm.std == pytest.approx(np.sqrt(np.mean((raw - raw.mean()) ** 2)), rel=1e-12)
    d3, sb3 = (make_learner(name, di, seed=0, hidden=(8, 8)) for name in LEARNERS)
    for rewards in (_d3rlpy_rewards(d3), _sb3_rewards(sb3)):
        assert len(rewards) == di.total_steps
        assert rewards.mean() == pytest.approx(0.0, abs=1e-6)
        assert rewards.std() == pytest.approx(1.0, abs=1e-5)
        np.testing.assert_allclose(rewards, (raw - raw.mean()) / raw.std(), rtol=1e-6, atol=1e-6)
    np.testing.assert_array_equal(_d3rlpy_rewards(d3), _sb3_rewards(sb3))


def test_constant_rewards_are_not_divided_by_zero(minari_root) -> None:
    dataset = _synthetic("test/pendulum/constant-v0", constant_reward=2.5)
    norm = reward_normalization(to_d4rl_dict(dataset)["rewards"])
    assert (norm.mean, norm.std, norm.raw_std) == (2.5, 1.0, 0.0)
    for name in LEARNERS:
        learner = make_learner(name, dataset, seed=0, hidden=(8, 8))
        rewards = _d3rlpy_rewards(learner) if name == "d3rlpy-sac" else _sb3_rewards(learner)
        np.testing.assert_array_equal(rewards, 0.0)
        learner.update(3)
        assert np.all(np.isfinite(learner.predict(np.zeros(3, dtype=np.float32))))


# --------------------------------------------------------------------------- buffers


def test_sb3_buffer_holds_the_dataset(minari_root) -> None:
    dataset = _synthetic("test/pendulum/mixed-v0")
    learner = make_learner("sb3-sac", dataset, seed=0, hidden=(8, 8))
    rb = learner.model.replay_buffer
    assert rb.size() == rb.buffer_size == dataset.total_steps == 31
    episodes = list(dataset.iterate_episodes())
    obs = np.concatenate([ep.observations[:-1] for ep in episodes])
    next_obs = np.concatenate([ep.observations[1:] for ep in episodes])
    actions = np.concatenate([ep.actions for ep in episodes])
    terminations = np.concatenate([ep.terminations for ep in episodes])
    np.testing.assert_array_equal(rb.observations[:, 0], obs)
    np.testing.assert_array_equal(rb.next_observations[:, 0], next_obs)
    ends = np.cumsum([len(ep.actions) for ep in episodes]) - 1
    for ep, end in zip(episodes, ends, strict=True):  # next_obs at each episode's last step
        np.testing.assert_array_equal(rb.next_observations[end, 0], ep.observations[-1])
    # Box(-2, 2) -> [-1, 1]; SB3's float32 scaling is exact to 1.2e-7 absolute (the
    # converter's documented bound), not relative: near 0 it cancels
    np.testing.assert_allclose(rb.actions[:, 0], actions / 2.0, rtol=0, atol=1.2e-7)
    assert np.abs(rb.actions).max() <= 1.0
    truncations = np.concatenate([ep.truncations for ep in episodes])
    np.testing.assert_array_equal(rb.dones[:, 0], terminations | truncations)  # episode ends
    np.testing.assert_array_equal(rb.timeouts[:, 0], truncations & ~terminations)
    assert (rb.dones * (1 - rb.timeouts)).sum() == 2  # what SAC.train bootstraps with
    batch = rb.sample(256)  # what SAC.train bootstraps with
    assert set(np.unique(batch.dones.numpy())) <= {0.0, 1.0}
    assert batch.dones.sum() > 0


def test_transition_table_draws_d3rlpys_batches(minari_root) -> None:
    """The vectorised sampler gives d3rlpy's own batches, and so the same training."""
    import torch

    dataset = _synthetic("test/pendulum/table-v0")  # terminations and truncations
    fields = ("observations", "actions", "rewards", "next_observations", "next_actions")
    fields += ("terminals", "intervals")
    learner = make_learner("d3rlpy-sac", dataset, seed=0, hidden=(8, 8))
    seen_terminal = False
    for _ in range(20):
        state = np.random.get_state()
        ours = learner.sampler.sample_transition_batch(16)
        after = np.random.get_state()[1].copy()
        np.random.set_state(state)
        theirs = learner.buffer.sample_transition_batch(16)
        np.testing.assert_array_equal(np.random.get_state()[1], after)  # same draws
        for name in fields:
            a, b = getattr(ours, name), getattr(theirs, name)
            assert a.dtype == b.dtype == np.float32 and a.tobytes() == b.tobytes(), name
        seen_terminal |= bool(theirs.terminals.any())
    assert seen_terminal  # the zero next observation of a termination is covered

    def trained(sampler: str) -> dict[str, torch.Tensor]:
        model = make_learner("d3rlpy-sac", dataset, seed=1, hidden=(8, 8))
        for _ in range(25):
            model.model.update(getattr(model, sampler).sample_transition_batch(8))
        return model.model.impl.modules.policy.state_dict()

    with_d3rlpy, with_table = trained("buffer"), trained("sampler")
    for key, value in with_d3rlpy.items():
        assert torch.equal(value, with_table[key]), key


def test_d3rlpy_scales_actions_to_the_env_bounds(minari_root) -> None:
    dataset = _synthetic("test/pendulum/mixed-v0")
    learner = make_learner("d3rlpy-sac", dataset, seed=0, hidden=(8, 8))
    assert learner.buffer.transition_count == dataset.total_steps
    scaler = learner.model.config.action_scaler
    np.testing.assert_array_equal(scaler.minimum, [-2.0])
    np.testing.assert_array_equal(scaler.maximum, [2.0])
    learner.update(2)
    observations = np.random.default_rng(0).uniform(-1, 1, (50, 3))
    assert np.all(np.abs([learner.predict(o) for o in observations]) <= 2.0)


def test_d3rlpy_uses_no_action_scaler_for_unit_bounds(di) -> None:
    assert make_learner("d3rlpy-sac", di, seed=0, hidden=(8, 8)).model.config.action_scaler is None


# --------------------------------------------------------------------------- paper settings


def test_entropy_coefficient_stays_fixed(tiny_runs, di) -> None:
    d3 = tiny_runs["d3rlpy-sac"][0].learner_object
    fresh = make_learner("d3rlpy-sac", di, seed=0, hidden=(16, 16))
    assert d3.model.impl.modules.temp_optim is None
    assert d3.temperature == fresh.temperature  # bit for bit after 120 updates
    assert d3.temperature == pytest.approx(0.1, abs=1e-7)
    assert d3.model.config.temp_learning_rate == 0.0
    sb3 = tiny_runs["sb3-sac"][0].model
    assert sb3.ent_coef == 0.1 and isinstance(sb3.ent_coef, float)
    assert sb3.ent_coef_optimizer is None and sb3.log_ent_coef is None
    assert float(sb3.ent_coef_tensor) == pytest.approx(0.1, abs=1e-7)
    assert sb3._n_updates == TINY_STEPS


def test_networks_are_tanh_with_the_requested_sizes(tiny_runs) -> None:
    import torch

    sb3 = tiny_runs["sb3-sac"][0].model
    for net in (sb3.actor, sb3.critic):
        linears = [m for m in net.modules() if isinstance(m, torch.nn.Linear)]
        assert any(m.out_features == 16 for m in linears)
        assert any(isinstance(m, torch.nn.Tanh) for m in net.modules())
        assert not any(isinstance(m, torch.nn.ReLU) for m in net.modules())
    modules = tiny_runs["d3rlpy-sac"][0].model.impl.modules
    for net in (modules.policy, modules.q_funcs):
        assert any(isinstance(m, torch.nn.Tanh) for m in net.modules())
        assert not any(isinstance(m, torch.nn.ReLU) for m in net.modules())


@pytest.mark.parametrize("learner", LEARNERS)
def test_same_seed_same_curve_and_policy(tiny_runs, di, learner) -> None:
    a, b = tiny_runs[learner]
    assert [p.returns for p in a.points] == [p.returns for p in b.points]
    observations = np.random.default_rng(7).uniform([-10, -2.5], [10, 2.5], (20, 2))
    out_a = np.array([a.predict(o) for o in observations])
    np.testing.assert_array_equal(out_a, np.array([b.predict(o) for o in observations]))
    other = make_learner(learner, di, seed=1, hidden=(16, 16))  # the seed matters
    other.update(TINY_STEPS)
    assert not np.array_equal(out_a, np.array([other.predict(o) for o in observations]))


def test_default_curve_path() -> None:
    path = default_curve_path("pps/acrobot-cont/aqr-rrt-v0", "sb3-sac", 3)
    assert path == REPO / "baselines/results/curves/acrobot-cont/aqr-rrt-v0--sb3-sac-seed3.csv"
    assert default_curve_path("local-v1", "d3rlpy-sac", 0).parent.name == "misc"


def test_api_rejects_bad_arguments(di) -> None:
    with pytest.raises(ValueError, match="steps"):
        train_offline(DI_ID, "sb3-sac", 0, 0)
    with pytest.raises(ValueError, match="steps must be a positive integer, got True"):
        train_offline(DI_ID, "sb3-sac", True, 0)  # as collect and the explorer refuse it
    with pytest.raises(ValueError, match="unknown learner"):
        train_offline(DI_ID, "cql", 10, 0)
    with pytest.raises(ValueError, match="seed"):
        train_offline(DI_ID, "sb3-sac", 10, -1)
    with pytest.raises(ValueError, match="seed must be an integer >= 0, got True"):
        train_offline(DI_ID, "sb3-sac", 10, True)
    with pytest.raises(ValueError, match="eval_seed must be an integer >= 0, got -1"):
        train_offline(DI_ID, "sb3-sac", 10, 0, eval_seed=-1)
    with pytest.raises(ValueError, match="hidden"):
        train_offline(DI_ID, "sb3-sac", 10, 0, hidden=())
    with pytest.raises(FileNotFoundError):
        train_offline("test/nothing/here-v0", "sb3-sac", 10, 0)
    with pytest.raises(ValueError, match="needs a version suffix"):
        train_offline("test/nothing/here", "sb3-sac", 10, 0)


# --------------------------------------------------------------------------- CLI


def _cli(args, root):
    return run_module("baselines.offline", args, root)


def _logs() -> set[str]:
    logs = REPO / "d3rlpy_logs"
    return set(os.listdir(logs)) if logs.is_dir() else set()


@pytest.mark.parametrize(("learner", "progress"), [("d3rlpy-sac", False), ("sb3-sac", True)])
def test_cli_tiny_run(di_root, tmp_path, learner, progress) -> None:
    out = tmp_path / "curve.csv"
    logs = _logs()
    args = ["--dataset", DI_ID, "--learner", learner, "--steps", "2e1", "--seed", "1"]
    args += ["--eval-every", "10", "--eval-episodes", "1", "--out", str(out)]
    run = _cli(args if progress else [*args, "--no-progress"], di_root)
    assert run.returncode == 0, run.stderr
    if progress:  # the tqdm bar, and nothing else
        assert "20/20" in run.stderr and "Traceback" not in run.stderr
        assert "Gym has been unmaintained" not in run.stderr
    else:
        assert run.stderr == ""
    assert "Signatures have been" not in run.stdout  # d3rlpy's info logs are dropped
    assert f"curve: {out}" in run.stdout
    assert [p.step for p in read_curve(out)] == [0, 10, 20]
    info = json.loads(sidecar_path(out).read_text())
    assert info["learner"] == learner and info["seed"] == 1
    assert info["hidden"] == [256, 256] and info["batch_size"] == 256
    assert info["env_steps_during_training"] == 0
    assert _logs() == logs  # no d3rlpy log directory made


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--dataset", DI_ID, "--learner", "cql", "--steps", "10"], "invalid choice: 'cql'"),
        (["--dataset", "test/nothing/here-v0", "--learner", "sb3-sac"], "minari list local"),
        (["--dataset", "test/nothing/here", "--learner", "sb3-sac"], "e.g. test/nothing/here-v0"),
        (["--dataset", DI_ID, "--learner", "sb3-sac", "--steps", "0"], "--steps"),
    ],
)
def test_cli_errors_are_one_line(di_root, args, message) -> None:
    run = _cli(args, di_root)
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1, run.stderr
    assert message in lines[0] and "Traceback" not in run.stderr
    assert lines[0].startswith("python -m baselines.offline: error:")
