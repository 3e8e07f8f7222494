"""Minari datasets to the array layouts offline-RL libraries consume.

The converters read every episode of a :class:`minari.MinariDataset` and give
exactly ``dataset.total_steps`` transitions, with the next observation of step
``t`` equal to Minari's ``observations[t + 1]`` of the same episode.  (d3rlpy 2.8.1's
own ``d3rlpy.datasets.get_minari`` concatenates episodes so that transitions
straddle episode boundaries; these do not.)
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from pps_explore.checks import is_integer

if TYPE_CHECKING:
    import torch


def _as_dataset(dataset: Any) -> Any:
    """``dataset`` itself, or the local Minari dataset with that id (a ``str``)."""
    if isinstance(dataset, str):
        from pps_explore.data.writer import load_local_dataset

        return load_local_dataset(dataset)
    if not hasattr(dataset, "iterate_episodes"):
        raise TypeError(
            "expected a minari.MinariDataset or a local dataset id such as "
            f"'pps/acrobot-cont/aqr-rrt-v0', got {type(dataset).__name__}"
        )
    return dataset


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


def _buffer_size(buffer_size: int | None, n: int) -> int:
    """``buffer_size`` (default ``n``), checked to hold the dataset's ``n`` transitions."""
    size = n if buffer_size is None else buffer_size
    if not is_integer(size) or size < n:
        raise ValueError(
            f"buffer_size must be an integer >= the dataset's {n} transitions, got {size!r}"
        )
    return int(size)


def to_d4rl_dict(dataset: Any) -> dict[str, NDArray[Any]]:
    """A D4RL-style dict of aligned transition arrays.

    The dict has the keys and meaning of ``d4rl.qlearning_dataset(env)``'s result,
    which single-file offline-RL implementations (CORL, jaxrl, ...) load into their
    replay buffers, plus ``timeouts``; terminals are bool, as D4RL's are.  Unlike
    D4RL's, no transition is dropped: ``qlearning_dataset`` skips every time-limit
    step because D4RL's raw arrays lack its next observation, while here each step has
    its true one.  Pass the dict to such code directly, never through
    ``d4rl.qlearning_dataset(env, dataset=...)``, which pairs row ``i`` with row
    ``i + 1`` across episode boundaries.

    Args:
        dataset: A :class:`minari.MinariDataset` with Box observations and actions,
            or the id of a local one (``minari.load_dataset(dataset)``).

    Returns:
        ``observations (N, ...)``, ``actions (N, ...)``, ``rewards (N,)`` (float64),
        ``next_observations (N, ...)``, ``terminals (N,)`` and ``timeouts (N,)``
        (bool), with ``N = dataset.total_steps``; transitions are in episode order.
        Observations and actions keep the dataset's dtypes.

    Raises:
        FileNotFoundError: An id with no local dataset.
        TypeError: Neither a dataset nor an id.
    """
    dataset = _as_dataset(dataset)
    return _transitions(_episodes(dataset))


def _transitions(episodes: list[Any]) -> dict[str, NDArray[Any]]:
    return {
        "observations": np.concatenate([ep.observations[:-1] for ep in episodes]),
        "actions": np.concatenate([ep.actions for ep in episodes]),
        "rewards": np.concatenate([ep.rewards for ep in episodes]).astype(np.float64),
        "next_observations": np.concatenate([ep.observations[1:] for ep in episodes]),
        "terminals": np.concatenate([ep.terminations for ep in episodes]).astype(bool),
        "timeouts": np.concatenate([ep.truncations for ep in episodes]).astype(bool),
    }


def to_d3rlpy_buffer(dataset: Any) -> Any:
    """A d3rlpy ``ReplayBuffer`` with one d3rlpy episode per Minari episode.

    A truncated episode of ``T`` steps is stored with all ``T + 1`` observations (and
    a padding action/reward row that no transition starts from), so its ``T``
    transitions keep their real next observations.  A terminated episode is stored
    with its ``T`` pre-terminal observations and ``terminated=True``: d3rlpy then
    gives its last transition ``terminal = 1`` and, by its own convention, a zero
    next observation (the bootstrap target is masked by the terminal flag).

    Args:
        dataset: A :class:`minari.MinariDataset` with Box observations and actions,
            or the id of a local one (``minari.load_dataset(dataset)``).

    Returns:
        ``d3rlpy.dataset.ReplayBuffer`` (an ``InfiniteBuffer``) with
        ``transition_count == dataset.total_steps``.

    Raises:
        ImportError: With an install hint when d3rlpy is missing.
        FileNotFoundError: An id with no local dataset.
        TypeError: Neither a dataset nor an id.
    """
    dataset = _as_dataset(dataset)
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


def to_sb3_replay_buffer(
    dataset: Any,
    *,
    buffer_size: int | None = None,
    device: torch.device | str = "cpu",
    scale_actions: bool = True,
) -> Any:
    """A Stable-Baselines3 ``ReplayBuffer`` (one env) holding every transition.

    The buffer holds what SB3's own off-policy ``collect_rollouts`` would have stored
    had it collected these episodes through a ``DummyVecEnv``: the true next
    observation of every step (SB3 takes ``infos["terminal_observation"]`` at episode
    ends), ``dones = terminations | truncations``, ``timeouts = truncations &
    ~terminations`` (SB3's ``TimeLimit.truncated``) and ``handle_timeout_termination
    = True``, so that ``sample()`` gives ``done = 1`` exactly at terminations and a
    truncated step still bootstraps.  ``dones`` marks every episode end, so nothing
    that reads episodes from the buffer joins two of them.

    Load it into a model with ``model.replay_buffer = buffer`` and train offline with
    ``model.train(gradient_steps=..., batch_size=...)`` after
    ``model.set_logger(...)``; see ``docs/datasets.md``.

    Args:
        dataset: A :class:`minari.MinariDataset` with Box observations, or the id
            of a local one (``minari.load_dataset(dataset)``).
        buffer_size: Slots in the buffer, at least ``dataset.total_steps`` (the
            default); with more, the buffer is not full and SB3 can add online
            transitions after the dataset's (e.g. ``model.learn`` to fine-tune).
        device: Torch device of the sampled batches; use the model's
            (``model.device``).
        scale_actions: For a Box action space, store actions rescaled from the
            space's ``[low, high]`` to ``[-1, 1]``, as SB3's off-policy algorithms
            do (``OffPolicyAlgorithm._sample_action`` stores
            ``policy.scale_action(action)``): SAC's and TD3's actors are squashed
            to ``[-1, 1]`` and their critics are trained on the buffer's actions
            next to the actor's, so unscaled actions would put two scales into one
            critic.  Needs finite bounds.  ``False`` keeps the env's actions (for
            use outside SB3's algorithms).  Where the bounds already are ``[-1, 1]``
            it changes actions only by float32 rounding (below 1.2e-7), as SB3's own
            ``scale_action`` does; ignored for other action spaces, which SB3 does not
            scale.

    Returns:
        ``stable_baselines3.common.buffers.ReplayBuffer`` with ``n_envs = 1``,
        ``size() == dataset.total_steps`` and its transitions in episode order
        (``observations[i, 0]`` is ``to_d4rl_dict(dataset)["observations"][i]``),
        left as ``dataset.total_steps`` calls of ``add`` would leave it.

    Raises:
        ImportError: With an install hint when stable-baselines3 is missing.
        ValueError: If ``buffer_size`` is smaller than the dataset, or actions are
            to be scaled with infinite bounds.
        FileNotFoundError: An id with no local dataset.
        TypeError: Neither a dataset nor an id.
    """
    dataset = _as_dataset(dataset)
    try:
        from gymnasium import spaces
        from stable_baselines3.common.buffers import ReplayBuffer
    except ImportError as exc:  # pragma: no cover - depends on the installed extras
        raise ImportError(
            "to_sb3_replay_buffer needs stable-baselines3: pip install 'pps-explore[bench]'"
        ) from exc
    data = to_d4rl_dict(dataset)
    n = len(data["rewards"])
    size = _buffer_size(buffer_size, n)
    obs_space, act_space = dataset.observation_space, dataset.action_space
    actions = data["actions"]
    if scale_actions and isinstance(act_space, spaces.Box):
        low, high = act_space.low, act_space.high
        if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
            raise ValueError(
                f"cannot scale actions to [-1, 1] for the unbounded action space {act_space}; "
                "pass scale_actions=False to store them unscaled"
            )
        actions = 2.0 * ((actions - low) / (high - low)) - 1.0  # policy.scale_action
    buffer = ReplayBuffer(
        int(size),
        obs_space,
        act_space,
        device=device,
        n_envs=1,
        optimize_memory_usage=False,
        handle_timeout_termination=True,
    )
    terminals, timeouts = data["terminals"], data["timeouts"]
    buffer.observations[:n, 0] = data["observations"].reshape(n, *buffer.obs_shape)
    buffer.next_observations[:n, 0] = data["next_observations"].reshape(n, *buffer.obs_shape)
    buffer.actions[:n, 0] = np.asarray(actions).reshape(n, buffer.action_dim)
    buffer.rewards[:n, 0] = data["rewards"]
    buffer.dones[:n, 0] = terminals | timeouts
    buffer.timeouts[:n, 0] = timeouts & ~terminals
    buffer.pos, buffer.full = n % buffer.buffer_size, n == buffer.buffer_size
    return buffer


def to_torchrl_replay_buffer(
    dataset: Any,
    *,
    batch_size: int | None = None,
    buffer_size: int | None = None,
    device: torch.device | str = "cpu",
    float32: bool = True,
) -> Any:
    """A TorchRL ``TensorDictReplayBuffer`` holding every transition, in TorchRL's layout.

    The layout is that of ``torchrl.data.datasets.MinariExperienceReplay`` (TorchRL's
    "TED" format): ``observation`` and ``action`` of the step, ``episode`` (the Minari
    episode id), and under ``next`` the step's ``reward``, ``terminated``,
    ``truncated``, ``done = terminated | truncated`` (each ``(N, 1)``) and the true
    next ``observation``.  TorchRL's value estimators bootstrap through ``("next",
    "terminated")`` and end trajectories at ``("next", "done")``, so a truncated step
    keeps its bootstrap.  ``MinariExperienceReplay(dataset_id,
    load_from_local_minari=True)`` reads a local PPS dataset into the same layout,
    correctly in torchrl 0.10.1, but from 0.11 to 0.14.1 (the newest, checked) it
    stores the data through ``memmap_like``, which keeps shapes and drops values:
    every field reads back as zeros.  This converter copies the arrays itself (no
    memory-mapped copy on disk); infos are left out.

    Args:
        dataset: A :class:`minari.MinariDataset` with Box observations and actions,
            or the id of a local one (``minari.load_dataset(dataset)``).
        batch_size: Default batch size of ``sample()`` (TorchRL's argument).
        buffer_size: Capacity, at least ``dataset.total_steps`` (the default); more
            leaves room to ``extend`` with online transitions.
        device: Torch device of the storage.
        float32: Store floating-point observations, actions and rewards as float32,
            the dtype of torch modules (PPS observations and all rewards are
            float64 in the dataset); ``False`` keeps :func:`to_d4rl_dict`'s dtypes,
            as ``MinariExperienceReplay`` does.

    Returns:
        ``torchrl.data.TensorDictReplayBuffer`` on a ``LazyTensorStorage``, with
        ``len(buffer) == dataset.total_steps`` and its transitions in episode order
        (``buffer[i]["observation"]`` is ``to_d4rl_dict(dataset)["observations"][i]``).

    Raises:
        ImportError: With an install hint when torchrl is missing.
        FileNotFoundError: An id with no local dataset.
        TypeError: Neither a dataset nor an id.
        ValueError: If ``buffer_size`` is smaller than the dataset.
    """
    dataset = _as_dataset(dataset)
    try:
        import torch
        from tensordict import TensorDict
        from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
    except ImportError as exc:  # pragma: no cover - depends on the installed extras
        raise ImportError(
            "to_torchrl_replay_buffer needs torchrl: pip install 'pps-explore[torchrl]'"
        ) from exc
    episodes = _episodes(dataset)
    data = _transitions(episodes)
    n = len(data["rewards"])
    size = _buffer_size(buffer_size, n)
    ids = np.repeat([int(ep.id) for ep in episodes], [len(ep.actions) for ep in episodes])
    terminated, truncated = data["terminals"][:, None], data["timeouts"][:, None]

    def tensor(array: NDArray[Any]) -> torch.Tensor:
        if float32 and np.issubdtype(array.dtype, np.floating):
            array = array.astype(np.float32)
        return torch.as_tensor(array)

    transitions = TensorDict(
        {
            "observation": tensor(data["observations"]),
            "action": tensor(data["actions"]),
            "episode": torch.as_tensor(ids, dtype=torch.int64),
            "next": {
                "observation": tensor(data["next_observations"]),
                "reward": tensor(data["rewards"][:, None]),
                "terminated": torch.as_tensor(terminated),
                "truncated": torch.as_tensor(truncated),
                "done": torch.as_tensor(terminated | truncated),
            },
        },
        batch_size=[n],
    )
    buffer = TensorDictReplayBuffer(
        storage=LazyTensorStorage(int(size), device=device), batch_size=batch_size
    )
    buffer.extend(transitions)
    return buffer
