import dataclasses
import json

import gymnasium as gym
import numpy as np
import pytest

from pps_explore.explorer import PlannerExplorer, default_dataset_id
from pps_explore.planning.config import PlannerConfig, default_config


def test_env_without_contract_is_a_type_error() -> None:
    with pytest.raises(TypeError, match="linearize") as info:
        PlannerExplorer(gym.make("Pendulum-v1"))
    assert "paper's version" not in str(info.value)  # no counterpart among the paper's envs


def test_discrete_env_is_refused_for_its_actions_not_the_contract() -> None:
    """No adapter makes a discrete env steerable: the error says so first."""
    with pytest.raises(TypeError, match=r"action space Discrete\(2\).*needs a Box") as info:
        PlannerExplorer(gym.make("CartPole-v1"))
    assert "contract" not in str(info.value)


@pytest.mark.parametrize(
    ("env_id", "alias"),
    [
        ("Acrobot-v1", "Acrobot-cont"),
        ("MountainCar-v0", "MountainCar-cont"),
        ("MountainCarContinuous-v0", "MountainCar-cont"),
    ],
)
def test_gymnasium_originals_of_paper_envs_name_the_alias(env_id, alias) -> None:
    with pytest.raises(TypeError, match=f"paper's version of {env_id} is the alias {alias} "):
        PlannerExplorer(gym.make(env_id))
    PlannerExplorer(gym.make(f"pps_explore/{alias}-v0"))  # and the alias is what works


@pytest.mark.parametrize("n_steps", [0, -5, 2.5, "100", float("nan"), True, np.int64(0)])
def test_bad_step_counts_are_refused_before_exploring(n_steps, minari_root) -> None:
    """``collect(0)`` used to explore nothing and fail in numpy's concatenate."""
    explorer = PlannerExplorer(gym.make("pps_explore/DoubleIntegrator-v0"))
    with pytest.raises(ValueError, match=r"n_steps must be a positive integer, got "):
        explorer.collect(n_steps, dataset_id="bad/steps-v0")
    with pytest.raises(ValueError, match="n_steps must be a positive integer"):
        next(explorer.explore(n_steps))
    assert not explorer._started  # the env was not even reset
    assert not any(minari_root.rglob("*"))


@pytest.mark.parametrize("every", [0, -1.0, float("nan"), float("inf"), "60", True])
def test_bad_checkpoint_intervals_are_refused_before_exploring(every, minari_root) -> None:
    explorer = PlannerExplorer(gym.make("pps_explore/DoubleIntegrator-v0"))
    with pytest.raises(ValueError, match="checkpoint_every must be a positive number"):
        explorer.collect(100, dataset_id="bad/every-v0", checkpoint_every=every)
    assert not explorer._started
    assert not any(minari_root.rglob("*"))


def test_explore_takes_exactly_n_steps_and_builds_a_tree() -> None:
    env = gym.make("pps_explore/DoubleIntegrator-v0")
    explorer = PlannerExplorer(env, default_config(env.spec.id, horizon=7))
    extensions = list(explorer.explore(500))
    assert sum(e.length for e in extensions) == 500
    assert extensions[-1].length == 500 - 7 * (len(extensions) - 1)  # cut to the budget
    assert extensions[-1].status == "budget"
    tree = explorer.planner.tree
    assert len(tree) == len(extensions) + 1 == explorer.tree_size
    space = explorer.base.state_space
    for e in extensions:
        assert e.parent < e.node
        np.testing.assert_array_equal(e.states[0], tree.states[e.parent])
        np.testing.assert_array_equal(e.states[-1], tree.states[e.node])
        assert tree.parent[e.node] == e.parent
        assert np.all(np.abs(e.actions) <= 1.0) and e.actions.dtype == np.float32
        assert all(space.contains(s) for s in e.states)
        np.testing.assert_array_equal(e.observations, e.states)  # paper envs: obs is the state
    # the planner really explores: it leaves the start's neighbourhood in both directions
    positions = np.concatenate([e.states[:, 0] for e in extensions])
    assert positions.min() < -5 and positions.max() > 5


def test_extensions_replay_on_a_fresh_env() -> None:
    env = gym.make("pps_explore/Acrobot-cont-v0")
    replay = gym.make("pps_explore/Acrobot-cont-v0").unwrapped
    for ext in PlannerExplorer(env).explore(300):
        for t in range(ext.length):
            replay.set_state(ext.states[t])
            obs, reward, terminated, _, _ = replay.step(ext.actions[t])
            np.testing.assert_array_equal(obs, ext.observations[t + 1])
            assert reward == ext.rewards[t]
            assert terminated == (ext.terminated and t == ext.length - 1)


def test_terminal_nodes_are_never_extended() -> None:
    env = gym.make("pps_explore/MountainCar-cont-v0")
    explorer = PlannerExplorer(env)
    extensions = list(explorer.explore(4000))
    tree = explorer.planner.tree
    terminated = [e for e in extensions if e.terminated]
    assert terminated, "the test needs runs that reach the goal"
    assert all(tree.terminal[e.node] for e in terminated)
    assert not any(tree.terminal[e.parent] for e in extensions)
    assert all(e.rewards[-1] > 99 for e in terminated)


def test_same_seed_same_extensions_other_seed_differs() -> None:
    def run(seed: int) -> np.ndarray:
        env = gym.make("pps_explore/PlanarArm-v0")
        exts = PlannerExplorer(env, default_config(env.spec.id, seed=seed)).explore(300)
        return np.concatenate([np.r_[e.states.ravel(), e.actions.ravel()] for e in exts])

    np.testing.assert_array_equal(run(3), run(3))
    assert not np.array_equal(run(3), run(4))


def test_default_dataset_id() -> None:
    assert default_dataset_id("pps_explore/Acrobot-cont-v0") == "pps/acrobot-cont/aqr-rrt-v0"
    assert default_dataset_id("InvertedPendulum-v5", "sac") == "pps/invertedpendulum/sac-v0"


def test_config_json_round_trip_and_validation() -> None:
    config = PlannerConfig(horizon=12, q_diag=(1.0, 2.0), seed=5)
    assert PlannerConfig.from_json(config.to_json()) == config
    for bad in (
        {"horizon": 0},
        {"horizon": 2.5},
        {"aqr_r": -1.0},
        {"sampler": "nope"},
        {"r_diag": (0.0,)},
        {"seed": -1},
        {"seed": True},  # a bool is not a seed (as collect and train_offline say)
        {"seed": 2.0},
        {"q_terminal_factor": float("nan")},
        {"q_terminal_factor": True},
        {"qp_max_iter": True},  # bools are ints to Python, not to a user
        {"aqr_num_horizons": True},
        {"aqr_t_max": True},
        {"add_intermediate_nodes": 1},
        {"add_intermediate_nodes": "yes"},
    ):
        with pytest.raises(ValueError):
            PlannerConfig(**bad)
    # each a one-line ValueError, not a TypeError from inside a check
    for bad, message in (
        ({"aqr_t_max": "2"}, "aqr_t_max must be a finite number > 0 or None, got '2'"),
        ({"q_diag": (1.0, "a")}, r"q_diag must be a non-empty tuple .*, got \(1.0, 'a'\)"),
        ({"q_diag": [[1.0], [2.0, 3.0]]}, "q_diag must be a non-empty tuple"),
        ({"r_diag": "ab"}, "r_diag must be a non-empty tuple"),
        ({"r_diag": np.eye(2)}, r"r_diag .*, got an array of shape \(2, 2\)$"),
        ({"q_diag": ()}, "q_diag must be a non-empty tuple"),
    ):
        with pytest.raises(ValueError, match=message):
            PlannerConfig(**bad)
    # a sweep over NumPy values: stored as plain Python, so JSON and hashing work
    swept = PlannerConfig(
        horizon=np.arange(30)[20],
        q_diag=np.array([1.0, 2.0]),
        r_diag=[0.5],
        aqr_r=np.float32(2.0),
        aqr_t_max=np.float64(1.5),
        qp_max_iter=np.int32(50),
        sampler="reward-adaptive",
        sampler_bias=np.linspace(0, 1, 5)[1],
        sampler_archive=np.int64(64),
        add_intermediate_nodes=np.bool_(True),
    )
    assert swept == PlannerConfig(
        horizon=20,
        q_diag=(1.0, 2.0),
        r_diag=(0.5,),
        aqr_r=2.0,
        aqr_t_max=1.5,
        qp_max_iter=50,
        sampler="reward-adaptive",
        sampler_bias=0.25,
        sampler_archive=64,
        add_intermediate_nodes=True,
    )
    assert hash(swept) == hash(PlannerConfig.from_json(swept.to_json()))
    plain = (int, float, bool, str, tuple, type(None))
    for f in dataclasses.fields(swept):
        value = getattr(swept, f.name)
        assert type(value) in plain, (f.name, type(value))
        assert all(type(v) is float for v in value) if isinstance(value, tuple) else True
    numpy_seed = PlannerConfig(seed=np.arange(10)[3])  # a loop over np.arange's seeds
    assert type(numpy_seed.seed) is int and numpy_seed == PlannerConfig(seed=3)
    assert json.loads(numpy_seed.to_json())["seed"] == 3
    with pytest.raises(TypeError, match="unknown"):
        PlannerConfig.from_dict({"horizon": 3, "bogus": 1})
