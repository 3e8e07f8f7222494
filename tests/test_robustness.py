"""Determinism across processes, and NaN/inf from the env or linearize (dropped, counted)."""

import gymnasium as gym
import numpy as np

from pps_explore import PlannerExplorer, default_config
from tests.helpers import run_cli, run_python

HASH = """
import minari
from pps_explore.data import dataset_digest
print(dataset_digest(minari.load_dataset({id!r})))
"""


def test_same_seed_same_dataset_across_processes(minari_root, tmp_path) -> None:
    digests = []
    for i, seed in enumerate([5, 5, 6]):
        dataset_id = f"det/acrobot/run{i}-v0"
        args = ["--env", "Acrobot-cont", "--steps", "600", "--seed", str(seed)]
        run_cli(
            [*args, "--dataset-id", dataset_id, "--no-progress"],
            minari_root,
            check=True,
            cwd=tmp_path,
        )
        out = run_python(HASH.format(id=dataset_id), minari_root, check=True, cwd=tmp_path)
        digests.append(out.stdout.strip())
    assert digests[0] == digests[1] != digests[2]


class _PoisonedLinearize(gym.Wrapper):
    """Returns NaN from linearize for targets with positive position, like a broken model."""

    def __init__(self, env):
        super().__init__(env)
        self.calls = 0

    @property
    def unwrapped(self):
        return self

    def __getattr__(self, name):
        return getattr(self.env.unwrapped, name)

    def step(self, action):  # the base env's step, as the planner would call it
        return self.env.unwrapped.step(action)

    def linearize(self, state, action):
        self.calls += 1
        a, b, c = self.env.unwrapped.linearize(state, action)
        if state[0] > 0:
            a = a * np.nan
        return a, b, c


class _PoisonedStep(_PoisonedLinearize):
    """The env's step returns an infinite observation near x = 5."""

    def linearize(self, state, action):
        return self.env.unwrapped.linearize(state, action)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.unwrapped.step(action)
        if 4.0 < obs[0] < 6.0:
            obs = obs.copy()
            obs[1] = np.inf
        return obs, reward, terminated, truncated, info


def test_nonfinite_linearize_is_dropped_and_counted() -> None:
    env = _PoisonedLinearize(gym.make("pps_explore/DoubleIntegrator-v0"))
    explorer = PlannerExplorer(env, default_config(horizon=5))
    extensions = list(explorer.explore(300))
    assert sum(e.length for e in extensions) == 300
    assert explorer.stats.nonfinite_dropped > 0
    assert all(e.target[0] <= 0 for e in extensions)  # the poisoned targets gave nothing


def test_nonfinite_env_output_drops_the_extension() -> None:
    env = _PoisonedStep(gym.make("pps_explore/DoubleIntegrator-v0"))
    explorer = PlannerExplorer(env, default_config(horizon=5))
    extensions = list(explorer.explore(1500))
    assert explorer.stats.nonfinite_dropped > 0
    for e in extensions:
        assert np.isfinite(e.observations).all() and np.isfinite(e.states).all()
    assert sum(e.length for e in extensions) == 1500  # the run went on past the drops
    reached = np.concatenate([e.states[:, 0] for e in extensions])
    assert not np.any((reached > 4.0) & (reached < 6.0))  # nothing from the poisoned region
