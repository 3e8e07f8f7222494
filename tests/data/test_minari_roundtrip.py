"""PPS datasets through Minari (in a fresh process) and through both converters."""

import json
import textwrap

import gymnasium as gym
import minari
import numpy as np
import pytest

from pps_explore.data import dataset_digest
from pps_explore.data.converters import to_d3rlpy_buffer, to_d4rl_dict
from pps_explore.explorer import PlannerExplorer
from pps_explore.metrics import coverage
from pps_explore.planning.config import PlannerConfig, default_config
from pps_explore.provenance import machine_info, source_info
from tests.helpers import run_python

ENV_ID = "pps_explore/MountainCar-cont-v0"
DATASET_ID = "test/mountaincar/aqr-rrt-v0"
STEPS = 2500


@pytest.fixture(scope="module")
def collected(tmp_path_factory):
    root = tmp_path_factory.mktemp("minari-module")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MINARI_DATASETS_PATH", str(root))
        explorer = PlannerExplorer(gym.make(ENV_ID), default_config(ENV_ID, seed=1))
        dataset = explorer.collect(STEPS, DATASET_ID)
        yield root, explorer, dataset


@pytest.fixture
def root(collected, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(collected[0]))
    return collected[0]


def test_episodes_follow_the_mapping(collected, root) -> None:
    _, explorer, dataset = collected
    assert dataset.total_steps == STEPS
    assert dataset.total_episodes == explorer.stats.extensions
    metas = list(dataset.storage.get_episode_metadata(range(dataset.total_episodes)))
    n_terminated = 0
    for ep, meta in zip(dataset.iterate_episodes(), metas, strict=True):
        t = len(ep.actions)
        assert ep.observations.shape == (t + 1, 2) and ep.observations.dtype == np.float64
        assert ep.infos["state"].shape == (t + 1, 2)
        np.testing.assert_array_equal(ep.infos["state"], ep.observations)
        assert not ep.terminations[:-1].any() and not ep.truncations[:-1].any()
        assert ep.terminations[-1] != ep.truncations[-1]  # truncated unless terminated
        n_terminated += bool(ep.terminations[-1])
        assert {"parent_node", "node", "target", "aqr_cost", "aqr_horizon", "status"} <= set(meta)
        assert 0 <= meta["parent_node"] < meta["node"] and len(meta["target"]) == 2
    assert n_terminated == explorer.stats.terminated > 0


def test_dataset_metadata(collected, root) -> None:
    _, explorer, dataset = collected
    meta = dataset.storage.metadata
    assert meta["algorithm_name"] == "AQR-RRT"
    assert PlannerConfig.from_json(meta["pps_config"]) == explorer.config
    assert meta["seed"] == 1 and meta["pps_version"]
    reached = np.concatenate([ep.infos["state"][1:] for ep in dataset.iterate_episodes()])
    space = explorer.base.state_space
    assert meta["coverage"] == pytest.approx(coverage(reached, space.low, space.high))
    assert meta["tree_nodes"] == explorer.tree_size
    assert json.loads(meta["env_spec"])["id"] == ENV_ID
    assert meta["machine"] == machine_info()  # the CPU and numerical stack it was made on
    assert meta["pps_source"] == source_info()  # and the code: commit, changes


def test_stored_transitions_replay(collected, root) -> None:
    _, _, dataset = collected
    env = dataset.recover_environment().unwrapped
    rng = np.random.default_rng(0)
    episodes = list(dataset.iterate_episodes())
    for i in rng.choice(len(episodes), 40, replace=False):
        ep = episodes[i]
        for t in range(len(ep.actions)):
            env.set_state(ep.infos["state"][t])
            obs, reward, terminated, _, _ = env.step(ep.actions[t])
            np.testing.assert_array_equal(obs, ep.observations[t + 1])
            assert reward == ep.rewards[t] and terminated == ep.terminations[t]


def test_loads_in_a_fresh_process_elsewhere(collected, root, tmp_path) -> None:
    code = textwrap.dedent(
        f"""
        import json, minari
        ds = minari.load_dataset({DATASET_ID!r})
        env = ds.recover_environment()
        obs, _ = env.reset(seed=0)
        spec = env.spec
        seen = [ds.total_steps, ds.total_episodes, spec.id, spec.reward_threshold, obs.tolist()]
        print(json.dumps(seen))
        """
    )
    out = run_python(code, root, cwd=tmp_path, check=True)
    steps, episodes, env_id, threshold, obs = json.loads(out.stdout.strip().splitlines()[-1])
    assert (steps, episodes, env_id) == (STEPS, collected[2].total_episodes, ENV_ID)
    assert obs == pytest.approx([-np.pi / 6, 0.0])
    assert threshold == gym.spec(ENV_ID).reward_threshold == 90.0  # the spec travels whole


def test_same_seed_same_dataset(collected, root) -> None:
    _, _, dataset = collected
    again = PlannerExplorer(gym.make(ENV_ID), default_config(ENV_ID, seed=1)).collect(
        STEPS, "test/mountaincar/again-v0"
    )
    other = PlannerExplorer(gym.make(ENV_ID), default_config(ENV_ID, seed=2)).collect(
        STEPS, "test/mountaincar/other-v0"
    )
    assert dataset_digest(again) == dataset_digest(dataset)
    assert dataset_digest(other) != dataset_digest(dataset)


def test_existing_id_refused_before_exploring_and_overwrite(collected, root) -> None:
    explorer = PlannerExplorer(gym.make(ENV_ID))
    with pytest.raises(FileExistsError, match="already exists"):
        explorer.collect(100, DATASET_ID)
    assert explorer.tree_size == 0  # nothing was explored
    replaced = explorer.collect(100, "test/mountaincar/replace-v0")
    replaced = explorer.collect(50, "test/mountaincar/replace-v0", overwrite=True)
    assert replaced.total_steps == 50
    assert minari.load_dataset("test/mountaincar/replace-v0").total_steps == 50
    leftovers = [p.name for p in root.iterdir() if p.name.startswith(".pps-staging")]
    assert leftovers == []


def test_d4rl_dict(collected, root) -> None:
    _, _, dataset = collected
    d = to_d4rl_dict(dataset)
    assert {k: len(v) for k, v in d.items()} == dict.fromkeys(d, STEPS)
    row = 0
    for ep in dataset.iterate_episodes():
        t = len(ep.actions)
        np.testing.assert_array_equal(d["observations"][row : row + t], ep.observations[:-1])
        np.testing.assert_array_equal(d["next_observations"][row : row + t], ep.observations[1:])
        np.testing.assert_array_equal(d["actions"][row : row + t], ep.actions)
        np.testing.assert_array_equal(d["rewards"][row : row + t], ep.rewards)
        np.testing.assert_array_equal(d["terminals"][row : row + t], ep.terminations)
        np.testing.assert_array_equal(d["timeouts"][row : row + t], ep.truncations)
        row += t
    assert d["terminals"].any() and d["timeouts"].any()


def test_d3rlpy_buffer(collected, root) -> None:
    _, _, dataset = collected
    buffer = to_d3rlpy_buffer(dataset)
    assert buffer.transition_count == STEPS
    d = to_d4rl_dict(dataset)
    picker = buffer.transition_picker
    row = 0
    for ep3 in buffer.episodes:
        for t in range(ep3.transition_count):
            tr = picker(ep3, t)
            np.testing.assert_allclose(tr.observation, d["observations"][row], rtol=1e-6)
            np.testing.assert_allclose(tr.action, d["actions"][row])
            np.testing.assert_allclose(tr.reward, [d["rewards"][row]], rtol=1e-6)
            assert tr.terminal == float(d["terminals"][row])
            if not d["terminals"][row]:  # d3rlpy zero-fills the next obs of terminal steps
                np.testing.assert_allclose(
                    tr.next_observation, d["next_observations"][row], rtol=1e-6
                )
            row += 1
    assert row == STEPS


def test_d3rlpy_buffer_is_continuous_even_with_actions_at_the_bounds(root) -> None:
    """PPS actions are often exactly +-1; d3rlpy must not take them for discrete ones."""
    import d3rlpy
    from d3rlpy.constants import ActionSpace

    PlannerExplorer(gym.make("pps_explore/DoubleIntegrator-v0")).collect(300, "conv/di-v0")
    dataset = minari.load_dataset("conv/di-v0")
    assert np.isin(to_d4rl_dict(dataset)["actions"], [-1.0, 1.0]).mean() > 0.5
    buffer = to_d3rlpy_buffer(dataset)
    assert buffer.dataset_info.action_space == ActionSpace.CONTINUOUS
    assert buffer.dataset_info.action_size == 1
    sac = d3rlpy.algos.SACConfig(batch_size=8).create(device="cpu:0")
    sac.fit(
        buffer,
        n_steps=2,
        n_steps_per_epoch=2,
        show_progress=False,
        save_interval=10**9,
        logger_adapter=d3rlpy.logging.NoopAdapterFactory(),
    )
    assert sac.predict(to_d4rl_dict(dataset)["observations"][:1].astype(np.float32)).shape == (1, 1)
