"""Minari datasets to the array layouts offline-RL libraries consume.

Both converters read every episode of a :class:`minari.MinariDataset` and give
exactly ``dataset.total_steps`` transitions, with the next observation of step
``t`` equal to Minari's ``observations[t + 1]`` of the same episode.  (d3rlpy 2.8.1's
own ``d3rlpy.datasets.get_minari`` concatenates episodes so that transitions
straddle episode boundaries; these do not.)
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray


def _episodes(dataset: Any) -> list[Any]:
    episodes = list(dataset.iterate_episodes())
    if not episodes:
        raise ValueError(f"dataset {dataset.spec.dataset_id!r} has no episodes")
    for ep in episodes:
        if not isinstance(ep.observations, np.ndarray):
            raise TypeError(
                "the converters support Box observations only (flat arrays); "
                f"episode {ep.id} has {type(ep.observations).__name__} observations"
            )
    return episodes


def to_d4rl_dict(dataset: Any) -> dict[str, NDArray[Any]]:
    """A D4RL-style dict of aligned transition arrays.

    Args:
        dataset: A :class:`minari.MinariDataset` with Box observations and actions.

    Returns:
        ``observations (N, ...)``, ``actions (N, ...)``, ``rewards (N,)``,
        ``next_observations (N, ...)``, ``terminals (N,)`` and ``timeouts (N,)``
        (bool), with ``N = dataset.total_steps``; transitions are in episode order.
    """
    episodes = _episodes(dataset)
    out = {
        "observations": np.concatenate([ep.observations[:-1] for ep in episodes]),
        "actions": np.concatenate([ep.actions for ep in episodes]),
        "rewards": np.concatenate([ep.rewards for ep in episodes]).astype(np.float64),
        "next_observations": np.concatenate([ep.observations[1:] for ep in episodes]),
        "terminals": np.concatenate([ep.terminations for ep in episodes]).astype(bool),
        "timeouts": np.concatenate([ep.truncations for ep in episodes]).astype(bool),
    }
    return out


def to_d3rlpy_buffer(dataset: Any) -> Any:
    """A d3rlpy ``ReplayBuffer`` with one d3rlpy episode per Minari episode.

    A truncated episode of ``T`` steps is stored with all ``T + 1`` observations (and
    a padding action/reward row that no transition starts from), so its ``T``
    transitions keep their real next observations.  A terminated episode is stored
    with its ``T`` pre-terminal observations and ``terminated=True``: d3rlpy then
    gives its last transition ``terminal = 1`` and, by its own convention, a zero
    next observation (the bootstrap target is masked by the terminal flag).

    Args:
        dataset: A :class:`minari.MinariDataset` with Box observations and actions.

    Returns:
        ``d3rlpy.dataset.ReplayBuffer`` (an ``InfiniteBuffer``) with
        ``transition_count == dataset.total_steps``.

    Raises:
        ImportError: With an install hint when d3rlpy is missing.
    """
    try:
        from d3rlpy.constants import ActionSpace
        from d3rlpy.dataset import Episode, InfiniteBuffer, ReplayBuffer
    except ImportError as exc:  # pragma: no cover - depends on the installed extras
        raise ImportError(
            "to_d3rlpy_buffer needs d3rlpy: pip install 'pps-explore[bench]'"
        ) from exc
    d3_episodes = []
    for ep in _episodes(dataset):
        steps = len(ep.actions)
        terminated = bool(ep.terminations[-1])
        actions = np.asarray(ep.actions, dtype=np.float32).reshape(steps, -1)
        rewards = np.asarray(ep.rewards, dtype=np.float32).reshape(steps, 1)
        if terminated:
            observations = ep.observations[:steps]
        else:
            observations = ep.observations
            actions = np.concatenate([actions, np.zeros_like(actions[:1])])
            rewards = np.concatenate([rewards, np.zeros_like(rewards[:1])])
        d3_episodes.append(
            Episode(
                observations=np.asarray(observations, dtype=np.float32),
                actions=actions,
                rewards=rewards,
                terminated=terminated,
            )
        )
    # Say that actions are continuous: d3rlpy would otherwise guess from the first
    # episode, and PPS actions at exactly +-1 make it guess DISCRETE.
    action_size = int(np.prod(dataset.action_space.shape))
    buffer = ReplayBuffer(
        InfiniteBuffer(),
        episodes=d3_episodes,
        action_space=ActionSpace.CONTINUOUS,
        action_size=action_size,
    )
    return buffer
