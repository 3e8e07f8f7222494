"""Target samplers: uniform, and the reward-adaptive one (fallback, bias, state, resume)."""

import json
import signal
import subprocess

import minari
import numpy as np
import pytest
from gymnasium import spaces

from pps_explore import PlannerConfig, PlannerExplorer, default_config, make_env
from pps_explore.checkpoint import ExplorationInterrupted, checkpoint_path
from pps_explore.cli import SAMPLER_CHOICES
from pps_explore.planning.config import SAMPLERS
from pps_explore.planning.samplers import (
    RewardAdaptiveSampler,
    Sampler,
    UniformSampler,
    make_sampler,
)
from tests.helpers import assert_same_dataset, interrupt_after, run_cli

BOX = spaces.Box(np.array([-1.0, 0.0, -5.0]), np.array([1.0, 2.0, 5.0]), dtype=np.float64)
DI = "pps_explore/DoubleIntegrator-v0"


def _draws(sampler: Sampler, seed: int, n: int = 200) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.array([sampler.sample(rng) for _ in range(n)])


def _observed(sampler: RewardAdaptiveSampler, n: int = 400, seed: int = 1) -> np.ndarray:
    """Show the sampler ``n`` uniform states with a dense reward peaked at ``PEAK``."""
    rng = np.random.default_rng(seed)
    states = rng.uniform(BOX.low, BOX.high, size=(n, 3))
    for chunk in np.array_split(states, 20):  # in extensions of ~20 states
        sampler.observe(chunk, -np.linalg.norm((chunk - PEAK) / (BOX.high - BOX.low), axis=1))
    return states


PEAK = np.array([0.6, 1.5, -3.0])


# -- uniform fallback --------------------------------------------------------------


@pytest.mark.parametrize("bias", [0.5, 1.0])
def test_uniform_until_something_informative_was_seen(bias: float) -> None:
    ra = RewardAdaptiveSampler(BOX, bias=bias)
    reference = _draws(UniformSampler(BOX), seed=7)
    np.testing.assert_array_equal(_draws(ra, seed=7), reference)  # nothing seen yet
    rng = np.random.default_rng(0)
    for _ in range(5):  # a sparse-reward env before its first success: all rewards equal
        ra.observe(rng.uniform(BOX.low, BOX.high, size=(10, 3)), np.zeros(10))
    assert len(ra.rewards) == 50 and not ra.informative
    np.testing.assert_array_equal(_draws(ra, seed=7), reference)  # bit for bit
    ra.observe(PEAK[None], np.ones(1))  # the first success
    assert ra.informative
    assert not np.array_equal(_draws(ra, seed=7), reference)


def test_sparse_reward_acrobot_run_is_the_uniform_run_before_a_success() -> None:
    """No goal reached in 300 steps: every target, hence every transition, is uniform's."""
    env_id = "pps_explore/Acrobot-cont-v0"
    runs = []
    for sampler in ("uniform", "reward-adaptive"):
        explorer = PlannerExplorer(
            make_env("Acrobot-cont"), default_config(env_id, sampler=sampler)
        )
        runs.append(list(explorer.explore(300)))
    assert not any(e.rewards.any() for e in runs[0])
    for a, b in zip(*runs, strict=True):
        np.testing.assert_array_equal(a.target, b.target)
        np.testing.assert_array_equal(a.states, b.states)
        np.testing.assert_array_equal(a.actions, b.actions)


# -- the bias ----------------------------------------------------------------------


def test_sparse_bias_concentrates_targets_near_the_rewarded_state() -> None:
    ra = RewardAdaptiveSampler(BOX, bias=0.5, noise=0.05)
    rng = np.random.default_rng(3)
    ra.observe(rng.uniform(BOX.low, BOX.high, size=(300, 3)), np.zeros(300))
    ra.observe(PEAK[None], np.ones(1))
    width = BOX.high - BOX.low

    def near(points: np.ndarray) -> float:  # within 4 noise sigmas of the peak, per axis
        return float(np.mean(np.all(np.abs(points - PEAK) <= 0.2 * width, axis=1)))

    # uniform: 0.4^3 = 6.4 % of the box; adaptive: 50 % + 0.5 * 6.4 % = 53.2 % expected
    assert near(_draws(UniformSampler(BOX), seed=11, n=4000)) < 0.1
    assert 0.48 < near(_draws(ra, seed=11, n=4000)) < 0.58


def test_dense_bias_favours_the_best_states_by_rank() -> None:
    ra = RewardAdaptiveSampler(BOX, bias=0.5, noise=0.02, archive=64)
    _observed(ra)
    assert len(ra.rewards) == 64 and np.all(np.diff(ra.rewards) <= 0)  # best 64, best first
    scale = BOX.high - BOX.low

    def dist(points: np.ndarray) -> np.ndarray:
        return np.linalg.norm((points - PEAK) / scale, axis=1)

    uniform = np.median(dist(_draws(UniformSampler(BOX), seed=5, n=4000)))
    adaptive = dist(_draws(ra, seed=5, n=4000))
    # the archive lies within 0.37 of the peak (in box widths): uniform targets are 0.68
    # from it (median), and 9 % of them within 0.3; adaptive ones 51 % (the biased half
    # nearly all)
    assert uniform > 0.6
    assert np.median(adaptive) < 0.4 and np.mean(adaptive < 0.3) > 0.4
    # the best archived state is the one picked most often
    rng = np.random.default_rng(0)
    picks = rng.choice(len(ra._weights), size=20_000, p=ra._weights)
    assert np.bincount(picks).argmax() == 0


def test_equal_rewards_share_their_weight() -> None:
    ra = RewardAdaptiveSampler(BOX)
    ra.observe(np.array([[0.0, 1.0, 0.0], [0.5, 1.0, 0.0], [0.9, 1.0, 0.0]]), np.array([1, 1, 0]))
    np.testing.assert_allclose(ra._weights, [0.5, 0.5])  # the lowest is not a candidate


def test_targets_stay_in_the_box_and_wrap_wrapped_components() -> None:
    wrapped = np.array([True, False, False])
    ra = RewardAdaptiveSampler(BOX, bias=1.0, noise=0.2, wrapped=wrapped)
    ra.observe(np.array([[0.99, 1.99, 4.99], [0.0, 1.0, 0.0]]), np.array([1.0, 0.0]))
    x = _draws(ra, seed=2, n=2000)
    assert np.all(x >= BOX.low) and np.all(x <= BOX.high)
    assert np.mean(x[:, 0] < -0.5) > 0.2  # wrapped past +1 to the other side
    assert np.mean(x[:, 1] == 2.0) > 0.3  # clipped at the bound
    assert not np.any(x[:, 0] == 1.0)


# -- state, determinism, resume ----------------------------------------------------


def test_state_dict_json_round_trip_gives_identical_samples() -> None:
    ra = RewardAdaptiveSampler(BOX, archive=32)
    _observed(ra)
    state = json.loads(json.dumps(ra.state_dict()))
    again = RewardAdaptiveSampler(BOX, archive=32)
    again.load_state_dict(state)
    np.testing.assert_array_equal(again.states, ra.states)
    np.testing.assert_array_equal(_draws(again, seed=9), _draws(ra, seed=9))
    more = np.random.default_rng(4).uniform(BOX.low, BOX.high, size=(10, 3))
    for s in (ra, again):
        s.observe(more, np.linspace(0.0, 1.0, 10))
    np.testing.assert_array_equal(_draws(again, seed=9), _draws(ra, seed=9))
    empty = RewardAdaptiveSampler(BOX)
    empty.load_state_dict(json.loads(json.dumps(RewardAdaptiveSampler(BOX).state_dict())))
    assert not empty.informative
    np.testing.assert_array_equal(_draws(empty, seed=1), _draws(UniformSampler(BOX), seed=1))
    with pytest.raises(ValueError, match="at most archive=4"):
        RewardAdaptiveSampler(BOX, archive=4).load_state_dict(state)


def test_reward_adaptive_run_interrupted_and_resumed_equals_uninterrupted() -> None:
    config = default_config(DI, sampler="reward-adaptive")
    steps = 1500
    PlannerExplorer(make_env("DoubleIntegrator"), config).collect(steps, "ref/ra-v0")
    ckpt = checkpoint_path("res/ra-v0")
    with pytest.raises(ExplorationInterrupted):
        PlannerExplorer(make_env("DoubleIntegrator"), config).collect(
            steps, "res/ra-v0", checkpoint=ckpt, progress=interrupt_after(60, signal.SIGINT)
        )
    PlannerExplorer(make_env("DoubleIntegrator"), config).collect(
        steps, "res/ra-v0", checkpoint=ckpt, resume=True
    )
    assert assert_same_dataset("ref/ra-v0", "res/ra-v0") > 0
    meta = minari.load_dataset("res/ra-v0").storage.metadata
    assert PlannerConfig.from_json(meta["pps_config"]) == config
    adaptive = minari.load_dataset("ref/ra-v0")  # the option acts: not the uniform run
    PlannerExplorer(make_env("DoubleIntegrator"), default_config(DI)).collect(steps, "uni-v0")
    uniform = minari.load_dataset("uni-v0")
    assert adaptive.storage.metadata["coverage"] != uniform.storage.metadata["coverage"]


# -- config, factory, CLI ----------------------------------------------------------


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"sampler": "goal"}, "unknown sampler 'goal'; known: uniform, reward-adaptive"),
        ({"sampler_bias": 1.5}, r"sampler_bias must be a probability in \[0, 1\], got 1.5"),
        ({"sampler_bias": True}, "sampler_bias must be a probability"),
        ({"sampler_noise": 0.0}, r"sampler_noise must be a fraction .* in \(0, 1\], got 0.0"),
        ({"sampler_noise": float("nan")}, "sampler_noise must be a fraction"),
        ({"sampler_archive": 0}, r"sampler_archive must be an integer in \[1, 100000\]"),
        ({"sampler_archive": 2.5}, "sampler_archive must be an integer"),
    ],
)
def test_config_validation(changes: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        PlannerConfig(**changes)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"bias": "0.5"}, r"bias must be a probability in \[0, 1\], got '0.5'"),
        ({"bias": True}, "bias must be a probability"),
        ({"noise": "0.1"}, "noise must be a finite fraction of the range > 0, got '0.1'"),
        ({"archive": True}, "archive must be an integer >= 1 states, got True"),
        ({"archive": 2.0}, "archive must be an integer >= 1 states, got 2.0"),
    ],
)
def test_reward_adaptive_sampler_refuses_bad_arguments(kwargs: dict, message: str) -> None:
    """One-line ``ValueError``s, not a ``TypeError`` from comparing a string."""
    with pytest.raises(ValueError, match=message):
        RewardAdaptiveSampler(BOX, **kwargs)
    ok = RewardAdaptiveSampler(
        BOX, bias=np.float32(0.25), noise=np.float64(0.1), archive=np.int64(8)
    )
    assert (ok.bias, ok.noise, ok.archive_size) == (0.25, 0.1, 8)


def test_config_json_of_a_uniform_run_is_unchanged() -> None:
    config = default_config(DI)
    assert not any(k.startswith("sampler_") for k in json.loads(config.to_json()))
    assert PlannerConfig.from_json(config.to_json()) == config
    for other in (
        config.replace(sampler="reward-adaptive"),
        config.replace(sampler_bias=0.25),  # not a default: kept, even if it does not act
    ):
        data = json.loads(other.to_json())
        assert "sampler_bias" in data and PlannerConfig.from_json(other.to_json()) == other


def test_make_sampler_and_constructor_checks() -> None:
    assert isinstance(make_sampler(PlannerConfig(), BOX), UniformSampler)
    ra = make_sampler(PlannerConfig(sampler="reward-adaptive", sampler_bias=0.3), BOX)
    assert isinstance(ra, RewardAdaptiveSampler) and isinstance(ra, Sampler)
    assert (ra.bias, ra.noise, ra.archive_size) == (0.3, 0.05, 256)
    assert SAMPLER_CHOICES == SAMPLERS
    unbounded = spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float64)
    with pytest.raises(ValueError, match="reward-adaptive sampling needs a bounded"):
        RewardAdaptiveSampler(unbounded)
    with pytest.raises(ValueError, match="one flag per state component"):
        RewardAdaptiveSampler(BOX, wrapped=np.array([True]))
    with pytest.raises(ValueError, match=r"states of shape \(L, 3\) and L rewards"):
        RewardAdaptiveSampler(BOX).observe(np.zeros((2, 3)), np.zeros(3))


def _cli(args: list[str], root) -> subprocess.CompletedProcess:
    return run_cli([*args, "--no-progress"], root)


def test_cli_sampler_option_and_resume_with_another_sampler_refused(minari_root) -> None:
    out = _cli(
        ["--env", "DoubleIntegrator", "--steps", "2000", "--sampler", "reward-adaptive"],
        minari_root,
    )
    assert out.returncode == 0, out.stderr
    meta = minari.load_dataset("pps/doubleintegrator/aqr-rrt-v0").storage.metadata
    config = json.loads(meta["pps_config"])
    assert config["sampler"] == "reward-adaptive" and config["sampler_bias"] == 0.5

    ckpt = checkpoint_path("cli/ra-v0")  # a uniform run, interrupted
    with pytest.raises(ExplorationInterrupted):
        PlannerExplorer(make_env("DoubleIntegrator")).collect(
            500, "cli/ra-v0", checkpoint=ckpt, progress=interrupt_after(10, signal.SIGINT)
        )
    args = ["--env", "DoubleIntegrator", "--steps", "500", "--dataset-id", "cli/ra-v0"]
    refused = _cli([*args, "--resume", "--sampler", "reward-adaptive"], minari_root)
    assert refused.returncode == 2
    lines = refused.stderr.strip().splitlines()
    assert len(lines) == 1 and "sampler='uniform' (now 'reward-adaptive')" in lines[0]
    assert ckpt.exists()
    bad = _cli([*args, "--sampler", "greedy"], minari_root)
    assert bad.returncode == 2 and "invalid choice: 'greedy'" in bad.stderr
