"""``pps_explore.data.dataset_digest``: one fingerprint of every array of every episode."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from pps_explore.data import dataset_digest


class _Episodes:
    """Stands in for a Minari dataset: ``iterate_episodes`` over given arrays."""

    def __init__(self, *episodes: dict[str, np.ndarray]) -> None:
        self.episodes = [
            SimpleNamespace(
                observations=e["obs"],
                actions=e["act"],
                rewards=e["rew"],
                terminations=e["term"],
                truncations=e["trunc"],
                infos={"state": e["state"]},
            )
            for e in episodes
        ]

    def iterate_episodes(self):
        return iter(self.episodes)


def _episode(**changed: np.ndarray) -> dict[str, np.ndarray]:
    arrays = {
        "obs": np.zeros((3, 2)),
        "act": np.zeros((2, 1)),
        "rew": np.zeros(2),
        "term": np.zeros(2, dtype=bool),
        "trunc": np.zeros(2, dtype=bool),
        "state": np.zeros((3, 2)),
    }
    return {**arrays, **changed}


def test_the_digest_sees_every_array_of_every_episode() -> None:
    base = dataset_digest(_Episodes(_episode(), _episode()))
    assert len(base) == 64
    assert dataset_digest(_Episodes(_episode(), _episode())) == base
    changed_obs, changed_act = np.zeros((3, 2)), np.zeros((2, 1))
    changed_obs[2, 1], changed_act[1, 0] = 1e-12, 1e-12
    assert dataset_digest(_Episodes(_episode(), _episode(obs=changed_obs))) != base
    assert dataset_digest(_Episodes(_episode(), _episode(act=changed_act))) != base
    for name, value in (
        ("rew", np.array([0.0, 1e-12])),
        ("term", np.array([False, True])),
        ("trunc", np.array([False, True])),
        ("state", changed_obs),
    ):
        assert dataset_digest(_Episodes(_episode(), _episode(**{name: value}))) != base, name
    assert dataset_digest(_Episodes(_episode())) != base
