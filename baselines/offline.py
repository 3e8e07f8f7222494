r"""Offline SAC on a fixed replay buffer: the paper's "indirect" learners and PPS.

Trains Soft Actor-Critic on any Minari dataset without ever stepping the env, and
evaluates the deterministic policy on the real env every ``--eval-every`` learning steps
(paper, Sec. "Susceptibility to local optima"): the replay buffer is the dataset, fixed;
no experience is added or removed. Two implementations of the same learner:

- ``d3rlpy-sac``: d3rlpy's ``SAC``, updated by an explicit ``algo.update(batch)`` loop
  (exact step counts; no ``d3rlpy_logs`` directory, no model files);
- ``sb3-sac``: Stable-Baselines3's ``SAC`` whose replay buffer is filled once from the
  dataset and trained only through ``model.train(gradient_steps, batch_size)``.

Both use the paper's settings: entropy coefficient fixed at 0.1 (no temperature
learning: d3rlpy ``temp_learning_rate=0`` builds no temperature optimizer, SB3 a float
``ent_coef`` builds none either), tanh activations, 256x256 actor and critics, batch
256, rewards normalised to zero mean and unit standard deviation over the dataset by one
function (:func:`reward_normalization`) so both learners see identical rewards; all
other hyperparameters are the libraries' defaults (Adam, learning rates 3e-4, gamma
0.99, tau 0.005, two critics). Each learner is handed the env only for its spaces,
wrapped in :class:`StepCounter`; a run fails if that env was stepped or reset.
Evaluation uses a separate instance, ``dataset.recover_environment(eval_env=True)``
(with its ``TimeLimit``), via :func:`baselines.curves.evaluate`.

Usage::

    python -m baselines.offline --dataset pps/acrobot-cont/aqr-rrt-v0 \
        --learner {d3rlpy-sac,sb3-sac} --steps 2e5 --seed 0 \
        [--eval-every 5000] [--eval-episodes 10] [--out PATH] [--no-progress]

Output: one learning-curve CSV per (env, dataset, learner, seed), by default
``baselines/results/curves/<env>/<dataset-name>--<learner>-seed<S>.csv`` where a
dataset id ``pps/<env>/<dataset-name>`` gives ``<env>`` and ``<dataset-name>``
(``pps/acrobot-cont/aqr-rrt-v0`` -> ``curves/acrobot-cont/aqr-rrt-v0--sb3-sac-seed0.csv``),
and its JSON sidecar (``.json`` next to it) with the learner, dataset id and size, seed,
every hyperparameter, the reward mean/std used for normalisation, wall time,
updates/s and the kind of CPU that ran it. The CSV layout is :mod:`baselines.curves`'s,
shared with the online curves.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from baselines.cli_common import (
    OneLineParser,
    add_eval_arguments,
    fail,
    non_negative_int,
    positive_int,
)
from baselines.curves import CurvePoint, evaluate, write_curve, write_sidecar
from baselines.legacy_gym import import_quietly
from baselines.torch_threads import torch_on_threads
from pps_explore import to_d3rlpy_buffer, to_d4rl_dict, to_sb3_replay_buffer
from pps_explore.checks import check_positive_int, check_seed, is_integer
from pps_explore.data.writer import load_local_dataset
from pps_explore.provenance import host_info, package_versions, source_info

__all__ = [
    "BATCH_SIZE",
    "DEFAULT_EVAL_EPISODES",
    "DEFAULT_EVAL_EVERY",
    "DEFAULT_STEPS",
    "ENT_COEF",
    "HIDDEN",
    "LEARNERS",
    "RESULTS_DIR",
    "D3rlpySAC",
    "OfflineLearner",
    "OfflineResult",
    "RewardNormalization",
    "SB3SAC",
    "StepCounter",
    "default_curve_path",
    "main",
    "make_learner",
    "reward_normalization",
    "train_offline",
]

PROG = "python -m baselines.offline"
LEARNERS = ("d3rlpy-sac", "sb3-sac")
ENT_COEF = 0.1
"""The paper's fixed SAC entropy coefficient (temperature)."""
HIDDEN = (256, 256)
"""Hidden layer sizes of the actor and of each critic."""
ACTIVATION = "tanh"
BATCH_SIZE = 256
DEFAULT_STEPS = 200_000
DEFAULT_EVAL_EVERY = 5_000
DEFAULT_EVAL_EPISODES = 10
UPDATE_CHUNK = 100
"""Learning steps between progress-bar updates (does not change the result)."""
TORCH_THREADS = 1
RESULTS_DIR = Path(__file__).resolve().parent / "results" / "curves"


# --------------------------------------------------------------------------- rewards


@dataclass(frozen=True)
class RewardNormalization:
    """The affine map ``r -> (r - mean) / std`` both learners apply to the dataset rewards.

    Attributes:
        mean: Mean reward over all transitions of the dataset.
        std: Population standard deviation of the rewards, or 1.0 where that is 0
            (a constant-reward dataset then gets all-zero rewards).
        raw_std: The standard deviation as computed (0.0 for constant rewards).
    """

    mean: float
    std: float
    raw_std: float

    def apply(self, rewards: NDArray[Any]) -> NDArray[np.float32]:
        """Normalised rewards (computed in float64, returned as float32)."""
        return ((np.asarray(rewards, dtype=np.float64) - self.mean) / self.std).astype(np.float32)


def reward_normalization(rewards: NDArray[Any]) -> RewardNormalization:
    """Mean and standard deviation of ``rewards`` for normalising them.

    Args:
        rewards: Every reward of the dataset, shape ``(N,)``.

    Returns:
        The normalisation; ``std`` is 1.0 when the rewards are constant.

    Raises:
        ValueError: If ``rewards`` is empty or holds NaN/inf.
    """
    rewards = np.asarray(rewards, dtype=np.float64).reshape(-1)
    if rewards.size == 0:
        raise ValueError("cannot normalise an empty reward array")
    if not np.all(np.isfinite(rewards)):
        raise ValueError("the dataset rewards contain NaN or inf")
    mean, std = float(rewards.mean()), float(rewards.std())
    return RewardNormalization(mean=mean, std=std if std > 0.0 else 1.0, raw_std=std)


# --------------------------------------------------------------------------- envs


class StepCounter(gym.Wrapper):
    """Counts ``step`` and ``reset`` calls on the wrapped env.

    Attributes:
        steps: Number of ``step`` calls so far.
        resets: Number of ``reset`` calls so far.
    """

    def __init__(self, env: gym.Env) -> None:
        """Wrap ``env``."""
        super().__init__(env)
        self.steps = 0
        self.resets = 0

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        """Count, then step the wrapped env."""
        self.steps += 1
        return self.env.step(action)

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        """Count, then reset the wrapped env."""
        self.resets += 1
        return self.env.reset(**kwargs)


def _check_dataset(dataset: Any) -> None:
    """Raise ``TypeError``/``ValueError`` unless SAC can learn from ``dataset``."""
    obs_space, act_space = dataset.spec.observation_space, dataset.spec.action_space
    if not isinstance(obs_space, gym.spaces.Box) or len(obs_space.shape) != 1:
        raise TypeError(f"offline SAC needs a flat Box observation space, got {obs_space}")
    if not isinstance(act_space, gym.spaces.Box) or len(act_space.shape) != 1:
        raise TypeError(f"offline SAC needs a flat Box action space, got {act_space}")
    if not (np.all(np.isfinite(act_space.low)) and np.all(np.isfinite(act_space.high))):
        raise ValueError(f"offline SAC needs finite action bounds, got {act_space}")
    if dataset.total_steps == 0:
        raise ValueError(f"dataset {dataset.spec.dataset_id!r} has no transitions")


def _recover_env(dataset: Any, *, eval_env: bool) -> StepCounter:
    env = dataset.recover_environment(eval_env=eval_env)
    for name in ("observation_space", "action_space"):
        if getattr(env, name) != getattr(dataset.spec, name):
            raise ValueError(
                f"the recovered env's {name} {getattr(env, name)} differs from the "
                f"dataset's {getattr(dataset.spec, name)}"
            )
    return StepCounter(env)


def _unit_bounds(space: gym.spaces.Box) -> bool:
    return bool(np.all(space.low == -1.0) and np.all(space.high == 1.0))


def _version(package: str) -> str:
    """The installed version of ``package``, ``"not installed"`` if missing."""
    return package_versions((package,))[package]


# --------------------------------------------------------------------------- learners


class OfflineLearner(Protocol):
    """What :func:`train_offline` needs of a learner."""

    name: str
    model: Any
    """The library object (d3rlpy ``SAC`` or SB3 ``SAC``)."""
    env: StepCounter
    """The env the learner holds (for its spaces only)."""
    normalization: RewardNormalization
    """The reward normalisation its buffer holds."""

    def update(self, n_steps: int) -> None:
        """Take ``n_steps`` gradient steps on batches from the fixed buffer."""
        ...

    def predict(self, obs: NDArray[Any]) -> NDArray[Any]:
        """Deterministic action for one observation, in the env's action scale."""
        ...

    def hyperparameters(self) -> dict[str, Any]:
        """Every hyperparameter of the learner (JSON-serialisable)."""
        ...


class D3rlpySAC:
    """d3rlpy ``SAC`` on the dataset as a d3rlpy ``ReplayBuffer`` (:func:`to_d3rlpy_buffer`).

    The algorithm is built from ``env``'s spaces (``build_with_env``) and updated by
    ``algo.update(batch)``, the body of d3rlpy's own ``fitter`` loop without its logger,
    on the batches ``buffer.sample_transition_batch(batch_size)`` would give, drawn by
    :class:`TransitionTable` (the same draws and arrays, without d3rlpy's Python loop
    over the batch's transitions). Actions go through d3rlpy's
    ``MinMaxActionScaler`` (env bounds) unless the action space already is ``[-1, 1]``.

    Args:
        dataset: The Minari dataset.
        data: Its :func:`to_d4rl_dict` arrays (the rewards to normalise).
        env: The env handed to the learner (only its spaces are read).
        normalization: Reward normalisation applied to the buffer's rewards.
        seed: Seeds ``random``, NumPy and torch (``d3rlpy.seed``).
        hidden: Hidden layer sizes of the actor and the critics.
        batch_size: Transitions per update.
    """

    name = "d3rlpy-sac"

    def __init__(
        self,
        dataset: Any,
        data: Mapping[str, NDArray[Any]],
        env: StepCounter,
        normalization: RewardNormalization,
        *,
        seed: int,
        hidden: Sequence[int] = HIDDEN,
        batch_size: int = BATCH_SIZE,
    ) -> None:
        """Build the buffer and the algorithm (see the class docstring)."""
        import_quietly()
        import d3rlpy
        from d3rlpy.models.encoders import VectorEncoderFactory
        from d3rlpy.preprocessing import MinMaxActionScaler

        d3rlpy.seed(seed)
        self.env = env
        self.batch_size = batch_size
        self.normalization = normalization
        self.buffer = to_d3rlpy_buffer(dataset)
        _normalise_d3rlpy_rewards(self.buffer, data["rewards"], normalization)
        self.sampler: Any = TransitionTable(self.buffer)
        """What ``update`` draws batches from (``sample_transition_batch``)."""
        space = env.action_space
        scaler = (
            None
            if _unit_bounds(space)
            else MinMaxActionScaler(minimum=np.asarray(space.low), maximum=np.asarray(space.high))
        )
        encoder = VectorEncoderFactory(hidden_units=list(hidden), activation=ACTIVATION)
        self.config = d3rlpy.algos.SACConfig(
            batch_size=batch_size,
            actor_encoder_factory=encoder,
            critic_encoder_factory=encoder,
            initial_temperature=ENT_COEF,
            temp_learning_rate=0.0,  # SACConfig builds no temperature optimizer for 0
            action_scaler=scaler,
        )
        self.model = self.config.create(device=False)
        self.model.build_with_env(env)

    def update(self, n_steps: int) -> None:
        """Take ``n_steps`` gradient steps."""
        for _ in range(n_steps):
            self.model.update(self.sampler.sample_transition_batch(self.batch_size))

    def predict(self, obs: NDArray[Any]) -> NDArray[Any]:
        """Deterministic (mean) action, unscaled to the env's bounds by d3rlpy."""
        return self.model.predict(np.asarray(obs, dtype=np.float32)[None])[0]

    @property
    def temperature(self) -> float:
        """The current entropy temperature ``exp(log_temp)``."""
        import torch
        from d3rlpy.models.torch import get_parameter

        with torch.no_grad():
            return float(get_parameter(self.model.impl.modules.log_temp).exp().item())

    def hyperparameters(self) -> dict[str, Any]:
        """d3rlpy's serialised ``SACConfig`` plus how the buffer is sampled."""
        return {
            "library": f"d3rlpy {_version('d3rlpy')}",
            "config": json.loads(self.config.serialize()),
            "temperature_learned": self.model.impl.modules.temp_optim is not None,
            "buffer": "d3rlpy ReplayBuffer(InfiniteBuffer) from pps_explore.to_d3rlpy_buffer",
            "buffer_transitions": self.buffer.transition_count,
            "batches": "ReplayBuffer.sample_transition_batch's draws and arrays, vectorised "
            "(baselines.offline.TransitionTable)",
            "device": "cpu",
        }


class TransitionTable:
    """d3rlpy's ``ReplayBuffer.sample_transition_batch``, vectorised: the same batches.

    d3rlpy 2.8 draws a batch as ``batch_size`` calls of ``np.random.randint(n)``, each
    followed by a Python lookup of the episode and a ``Transition`` built by the buffer's
    transition picker; then it stacks them. At batch 256 that loop costs ~3.4 ms per
    update. This table applies the buffer's own picker once to every transition, stacked
    as d3rlpy stacks a batch (``TransitionMiniBatch.from_transitions``), and a batch is
    one ``np.random.randint(n, size=batch_size)`` (the same draws from NumPy's global
    generator as the scalar calls) indexing those arrays: the same float32 values
    (checked against d3rlpy's sampler by a test). ``transitions`` is left empty; d3rlpy
    reads it only for returns-to-go, which SAC does not use.

    Args:
        buffer: A d3rlpy ``ReplayBuffer`` (its rewards final: normalise them first).
    """

    def __init__(self, buffer: Any) -> None:
        """Stack every transition of ``buffer`` (see the class docstring)."""
        from d3rlpy.dataset import TransitionMiniBatch

        picker = buffer.transition_picker
        self.size = int(buffer.transition_count)
        self._all = TransitionMiniBatch.from_transitions(
            [picker(*buffer.buffer[i]) for i in range(self.size)]
        )
        if not isinstance(self._all.observations, np.ndarray):
            raise TypeError("TransitionTable needs array observations, not tuples")

    def sample_transition_batch(self, batch_size: int) -> Any:
        """A ``TransitionMiniBatch`` of ``batch_size`` transitions drawn uniformly."""
        from d3rlpy.dataset import TransitionMiniBatch

        idx = np.random.randint(self.size, size=batch_size)
        a = self._all
        return TransitionMiniBatch(
            observations=a.observations[idx],
            actions=a.actions[idx],
            rewards=a.rewards[idx],
            next_observations=a.next_observations[idx],
            next_actions=a.next_actions[idx],
            terminals=a.terminals[idx],
            intervals=a.intervals[idx],
            transitions=[],
        )


def _normalise_d3rlpy_rewards(
    buffer: Any, raw_rewards: NDArray[Any], normalization: RewardNormalization
) -> None:
    """Overwrite the transition rewards of a d3rlpy buffer with normalised ones, in place.

    The rewards come from the D4RL dict (float64), so the d3rlpy and SB3 buffers hold
    the same float32 values; episode order is the same in both converters (checked).
    """
    normalised = normalization.apply(raw_rewards)
    offset = 0
    for episode in buffer.episodes:
        n = episode.transition_count
        stored = episode.rewards[:n, 0]
        if not np.array_equal(stored, raw_rewards[offset : offset + n].astype(np.float32)):
            raise RuntimeError("the d3rlpy buffer and the D4RL dict disagree on the rewards")
        episode.rewards[:n, 0] = normalised[offset : offset + n]
        offset += n
    if offset != len(raw_rewards):
        raise RuntimeError(
            f"the d3rlpy buffer has {offset} transitions, expected {len(raw_rewards)}"
        )


class SB3SAC:
    """Stable-Baselines3 ``SAC`` whose replay buffer holds the dataset, never the env's steps.

    The buffer is :func:`~pps_explore.data.converters.to_sb3_replay_buffer`'s, with
    exactly ``dataset.total_steps`` slots and normalised rewards: actions scaled into
    ``[-1, 1]`` as ``policy.scale_action`` does (SB3's convention for squashed policies),
    the real next observation of every transition (also at episode ends), and
    truncations stored as SB3's timeouts, so that sampled ``dones`` are terminations only
    (a truncation is no terminal for bootstrapping). Training is
    ``model.train(gradient_steps, batch_size)``
    with a logger that writes nothing; ``model.learn`` (which steps the env) is never
    called.

    Args:
        dataset: The Minari dataset.
        data: Its :func:`to_d4rl_dict` arrays, copied into the replay buffer.
        env: The env handed to SB3 (for its spaces; SB3 wraps it in ``Monitor`` and
            ``DummyVecEnv`` but never steps it here).
        normalization: Reward normalisation applied to the buffer's rewards.
        seed: SB3's ``seed`` (``random``, NumPy, torch, action space).
        hidden: Hidden layer sizes of the actor and the critics.
        batch_size: Transitions per gradient step.
    """

    name = "sb3-sac"

    def __init__(
        self,
        dataset: Any,
        data: Mapping[str, NDArray[Any]],
        env: StepCounter,
        normalization: RewardNormalization,
        *,
        seed: int,
        hidden: Sequence[int] = HIDDEN,
        batch_size: int = BATCH_SIZE,
    ) -> None:
        """Build the model and fill its buffer (see the class docstring)."""
        import torch

        import_quietly()
        from stable_baselines3 import SAC
        from stable_baselines3.common.logger import Logger

        n = len(data["rewards"])
        if n != dataset.total_steps:
            raise ValueError(f"got {n} transitions for a dataset of {dataset.total_steps}")
        self.env = env
        self.batch_size = batch_size
        self.normalization = normalization
        self.policy_kwargs: dict[str, Any] = {
            "net_arch": list(hidden),
            "activation_fn": torch.nn.Tanh,
        }
        self.model = SAC(
            "MlpPolicy",
            env,
            buffer_size=n,
            batch_size=batch_size,
            ent_coef=ENT_COEF,
            policy_kwargs=self.policy_kwargs,
            seed=seed,
            device="cpu",
            verbose=0,
        )
        self.model.set_logger(Logger(folder=None, output_formats=[]))
        buffer = to_sb3_replay_buffer(dataset, device=self.model.device)
        buffer.rewards[:, 0] = normalization.apply(data["rewards"])
        self.model.replay_buffer = buffer

    def update(self, n_steps: int) -> None:
        """Take ``n_steps`` gradient steps (``model.train``)."""
        self.model.train(gradient_steps=n_steps, batch_size=self.batch_size)

    def predict(self, obs: NDArray[Any]) -> NDArray[Any]:
        """Deterministic action; SB3 unscales it from ``[-1, 1]`` to the env's bounds."""
        return self.model.predict(obs, deterministic=True)[0]

    def hyperparameters(self) -> dict[str, Any]:
        """The SB3 arguments that matter for ``train`` (the rest only act in ``learn``)."""
        m = self.model
        return {
            "library": f"stable-baselines3 {_version('stable-baselines3')}",
            "policy": "MlpPolicy",
            "policy_kwargs": {
                "net_arch": list(self.policy_kwargs["net_arch"]),
                "activation_fn": "Tanh",
            },
            "learning_rate": float(m.lr_schedule(1.0)),
            "optimizer": type(m.actor.optimizer).__name__,
            "buffer_size": m.buffer_size,
            "batch_size": self.batch_size,
            "gamma": m.gamma,
            "tau": m.tau,
            "ent_coef": m.ent_coef,
            "ent_coef_learned": m.ent_coef_optimizer is not None,
            "target_update_interval": m.target_update_interval,
            "n_critics": m.critic.n_critics,
            "share_features_extractor": m.critic.share_features_extractor,
            "use_sde": m.use_sde,
            "handle_timeout_termination": "dones = episode ends; timeouts = truncations",
            "device": str(m.device),
        }


def make_learner(
    learner: str,
    dataset: Any,
    *,
    seed: int,
    hidden: Sequence[int] = HIDDEN,
    batch_size: int = BATCH_SIZE,
    normalization: RewardNormalization | None = None,
) -> D3rlpySAC | SB3SAC:
    """Build a learner on ``dataset`` with the paper's settings.

    Args:
        learner: ``"d3rlpy-sac"`` or ``"sb3-sac"``.
        dataset: A :class:`minari.MinariDataset` with flat Box spaces.
        seed: Seed of the learner's networks and batch sampling.
        hidden: Hidden layer sizes (the paper: 256, 256).
        batch_size: Transitions per update (the paper: 256).
        normalization: Reward normalisation; by default that of the dataset's rewards.

    Returns:
        The learner, holding a fresh env (a :class:`StepCounter`) for its spaces.
        Its ``update`` runs on torch's current thread count (:func:`train_offline`
        sets one thread; on a busy machine more threads can be many times slower).

    Raises:
        ValueError: For an unknown learner or an unusable dataset.
        TypeError: For non-Box spaces.
    """
    if learner not in LEARNERS:
        raise ValueError(f"unknown learner {learner!r}; choose from {', '.join(LEARNERS)}")
    hidden = tuple(hidden)
    if not hidden or not all(is_integer(h) and h > 0 for h in hidden):
        raise ValueError(f"hidden must be positive layer sizes, got {hidden!r}")
    hidden = tuple(int(h) for h in hidden)
    batch_size = check_positive_int("batch_size", batch_size)
    _check_dataset(dataset)
    data = to_d4rl_dict(dataset)
    if normalization is None:
        normalization = reward_normalization(data["rewards"])
    cls = D3rlpySAC if learner == "d3rlpy-sac" else SB3SAC
    return cls(
        dataset,
        data,
        _recover_env(dataset, eval_env=False),
        normalization,
        seed=seed,
        hidden=tuple(int(h) for h in hidden),
        batch_size=int(batch_size),
    )


# --------------------------------------------------------------------------- training


@dataclass(frozen=True)
class OfflineResult:
    """What one offline run produced.

    Attributes:
        learner: ``"d3rlpy-sac"`` or ``"sb3-sac"``.
        dataset_id: The Minari id trained on.
        seed: The run's seed.
        steps: Learning steps taken.
        points: The learning curve (evaluation after 0, K, 2K, ..., ``steps`` updates).
        curve_path: The CSV written.
        sidecar_path: Its JSON sidecar.
        info: The sidecar's contents.
        env_steps_during_training: ``step`` calls on the learner's env (always 0).
        eval_env_steps: ``step`` calls on the separate evaluation env.
        updates_per_s: Learning steps per second of update time (evaluation excluded).
        learner_object: The trained learner (``.model`` is the library's object,
            ``.predict`` the deterministic policy).
    """

    learner: str
    dataset_id: str
    seed: int
    steps: int
    points: tuple[CurvePoint, ...]
    curve_path: Path
    sidecar_path: Path
    info: Mapping[str, Any] = field(repr=False)
    env_steps_during_training: int
    eval_env_steps: int
    updates_per_s: float
    learner_object: Any = field(repr=False, compare=False)

    @property
    def model(self) -> Any:
        """The trained library object (d3rlpy ``SAC`` or SB3 ``SAC``)."""
        return self.learner_object.model

    def predict(self, obs: NDArray[Any]) -> NDArray[Any]:
        """The trained deterministic policy (env action scale)."""
        return self.learner_object.predict(obs)


def _dataset_parts(dataset_id: str) -> tuple[str, str]:
    parts = [p for p in dataset_id.split("/") if p]
    env = parts[-2] if len(parts) >= 2 else "misc"
    return env, parts[-1] if parts else "dataset"


def default_curve_path(dataset_id: str, learner: str, seed: int) -> Path:
    """``baselines/results/curves/<env>/<dataset-name>--<learner>-seed<S>.csv``.

    ``<env>`` and ``<dataset-name>`` are the last two parts of the id
    (``pps/acrobot-cont/aqr-rrt-v0`` -> ``acrobot-cont``, ``aqr-rrt-v0``); an id
    without a namespace goes under ``misc``.
    """
    env, name = _dataset_parts(dataset_id)
    return RESULTS_DIR / env / f"{name}--{learner}-seed{seed}.csv"


def _eval_steps(steps: int, eval_every: int) -> list[int]:
    return [*range(eval_every, steps, eval_every), steps]


def train_offline(
    dataset_id: str,
    learner: str,
    steps: int,
    seed: int,
    *,
    eval_every: int = DEFAULT_EVAL_EVERY,
    eval_episodes: int = DEFAULT_EVAL_EPISODES,
    out: str | os.PathLike[str] | None = None,
    hidden: Sequence[int] = HIDDEN,
    batch_size: int = BATCH_SIZE,
    progress: bool = False,
    eval_seed: int | None = None,
    on_eval: Callable[[CurvePoint], None] | None = None,
) -> OfflineResult:
    """Train ``learner`` on the fixed dataset ``dataset_id`` and write its learning curve.

    Evaluates the deterministic policy for ``eval_episodes`` episodes on a fresh
    ``dataset.recover_environment(eval_env=True)`` before training and after every
    ``eval_every`` learning steps, and after the last step. Torch runs on one thread
    while this runs (restored afterwards).

    Args:
        dataset_id: A local Minari dataset id (read with
            :func:`~pps_explore.data.writer.load_local_dataset`).
        learner: ``"d3rlpy-sac"`` or ``"sb3-sac"``.
        steps: Learning (gradient) steps, positive.
        seed: Seed of the learner (networks and batch sampling).
        eval_every: Learning steps between evaluations, positive.
        eval_episodes: Episodes per evaluation, positive.
        out: The curve CSV; default :func:`default_curve_path`.
        hidden: Hidden layer sizes of actor and critics (tests use tiny ones).
        batch_size: Transitions per update.
        progress: Show a tqdm bar over the learning steps (stderr).
        eval_seed: Evaluation episode ``i`` is reset with seed ``eval_seed + i`` at every
            evaluation; default ``seed`` (as ``baselines.collect`` does for the online
            curves).
        on_eval: Called with each learning-curve point as soon as it is evaluated (its
            ``step`` counts the learning steps so far), e.g. to report progress.

    Returns:
        The :class:`OfflineResult`.

    Raises:
        FileNotFoundError: If the dataset is not in the local Minari root.
        ValueError: For a bad argument (an id without its version included) or an
            unusable dataset.
        TypeError: For non-Box spaces.
        RuntimeError: If the learner's env was stepped or reset during training.
    """
    steps = check_positive_int("steps", steps)
    eval_every = check_positive_int("eval_every", eval_every)
    eval_episodes = check_positive_int("eval_episodes", eval_episodes)
    seed = check_seed(seed)
    eval_seed = seed if eval_seed is None else check_seed(eval_seed, "eval_seed")
    if learner not in LEARNERS:
        raise ValueError(f"unknown learner {learner!r}; choose from {', '.join(LEARNERS)}")
    dataset = load_local_dataset(dataset_id)
    return _train(
        dataset,
        learner,
        steps,
        seed,
        eval_every=eval_every,
        eval_episodes=eval_episodes,
        out=Path(out) if out is not None else default_curve_path(dataset_id, learner, seed),
        hidden=tuple(hidden),
        batch_size=batch_size,
        progress=progress,
        eval_seed=eval_seed,
        on_eval=on_eval,
    )


def _train(
    dataset: Any,
    learner_name: str,
    steps: int,
    seed: int,
    *,
    eval_every: int,
    eval_episodes: int,
    out: Path,
    hidden: tuple[int, ...],
    batch_size: int,
    progress: bool,
    eval_seed: int,
    on_eval: Callable[[CurvePoint], None] | None = None,
) -> OfflineResult:
    from tqdm import tqdm

    start = time.perf_counter()
    with torch_on_threads(TORCH_THREADS):
        learner = make_learner(
            learner_name, dataset, seed=seed, hidden=hidden, batch_size=batch_size
        )
        norm = learner.normalization
        eval_env = _recover_env(dataset, eval_env=True)  # a new instance, not the learner's
        setup_s = time.perf_counter() - start

        def run_eval(step: int) -> CurvePoint:
            returns = evaluate(learner.predict, eval_env, eval_episodes, eval_seed)
            point = CurvePoint(step=step, returns=returns)
            if on_eval is not None:
                on_eval(point)
            return point

        train_s = eval_s = 0.0
        t0 = time.perf_counter()
        points = [run_eval(0)]
        eval_s += time.perf_counter() - t0
        done = 0
        bar = tqdm(
            total=steps,
            disable=not progress,
            desc=f"{learner_name} {dataset.spec.dataset_id} seed {seed}",
            unit="step",
            dynamic_ncols=True,
        )
        with bar:
            bar.set_postfix(ret=f"{points[-1].mean_return:.4g}")
            for target in _eval_steps(steps, eval_every):
                while done < target:
                    n = min(UPDATE_CHUNK, target - done)
                    t0 = time.perf_counter()
                    learner.update(n)
                    train_s += time.perf_counter() - t0
                    done += n
                    bar.update(n)
                if learner.env.steps or learner.env.resets:
                    raise RuntimeError(
                        f"the learner's env was stepped {learner.env.steps} times and reset "
                        f"{learner.env.resets} times during offline training"
                    )
                t0 = time.perf_counter()
                points.append(run_eval(done))
                eval_s += time.perf_counter() - t0
                bar.set_postfix(ret=f"{points[-1].mean_return:.4g}")
        wall_s = time.perf_counter() - start
        updates_per_s = steps / train_s if train_s > 0 else math.inf
        info = {
            "learner": learner_name,
            "dataset_id": dataset.spec.dataset_id,
            "dataset_total_steps": int(dataset.total_steps),
            "dataset_total_episodes": int(dataset.total_episodes),
            "env_id": dataset.spec.env_spec.id if dataset.spec.env_spec is not None else None,
            "seed": seed,
            "steps": steps,
            "eval_every": eval_every,
            "eval_episodes": eval_episodes,
            "eval_seed": eval_seed,
            "eval_env": "dataset.recover_environment(eval_env=True), a separate instance",
            "eval_policy": "deterministic",
            "hidden": list(hidden),
            "activation": ACTIVATION,
            "batch_size": batch_size,
            "ent_coef": ENT_COEF,
            "ent_coef_fixed": True,
            "reward_normalization": "(r - mean) / std over the dataset's transitions",
            "reward_mean": norm.mean,
            "reward_std": norm.std,
            "reward_std_raw": norm.raw_std,
            "learner_hyperparameters": learner.hyperparameters(),
            "torch_threads": TORCH_THREADS,
            "env_steps_during_training": learner.env.steps,
            "env_resets_during_training": learner.env.resets,
            "eval_env_steps": eval_env.steps,
            "wall_time_s": wall_s,
            "setup_time_s": setup_s,
            "train_time_s": train_s,
            "eval_time_s": eval_s,
            "updates_per_s": updates_per_s,
            "versions": package_versions(
                (
                    "pps-explore",
                    "d3rlpy",
                    "stable-baselines3",
                    "torch",
                    "gymnasium",
                    "minari",
                    "numpy",
                )
            ),
            "pps_source": source_info(),
            "python": platform.python_version(),
            "machine": platform.machine(),
            "host": host_info(),
        }
    curve_path = write_curve(out, points)
    side = write_sidecar(curve_path, info)
    return OfflineResult(
        learner=learner_name,
        dataset_id=dataset.spec.dataset_id,
        seed=seed,
        steps=steps,
        points=tuple(points),
        curve_path=curve_path,
        sidecar_path=side,
        info=info,
        env_steps_during_training=learner.env.steps,
        eval_env_steps=eval_env.steps,
        updates_per_s=updates_per_s,
        learner_object=learner,
    )


# --------------------------------------------------------------------------- CLI


def _parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog=PROG,
        description="Offline SAC (d3rlpy or Stable-Baselines3) on a fixed Minari dataset, "
        "with learning curves evaluated on the real env.",
    )
    parser.add_argument("--dataset", required=True, help="local Minari dataset id")
    parser.add_argument("--learner", required=True, choices=LEARNERS)
    parser.add_argument(
        "--steps", type=positive_int, default=DEFAULT_STEPS, help="learning steps (default 2e5)"
    )
    parser.add_argument("--seed", type=non_negative_int, default=0)
    add_eval_arguments(
        parser, every=DEFAULT_EVAL_EVERY, episodes=DEFAULT_EVAL_EPISODES, unit="learning steps"
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="curve CSV (default baselines/results/curves/<env>/<dataset-name>--<learner>-"
        "seed<S>.csv); the JSON sidecar goes next to it",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def _quiet_d3rlpy_info_logs() -> None:
    """Keep d3rlpy's structlog warnings but drop its info lines (CLI output only)."""
    import logging

    import structlog

    structlog.configure(wrapper_class=structlog.make_filtering_bound_logger(logging.WARNING))


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m baselines.offline``: train, write the curve, print where it went."""
    args = _parser().parse_args(argv)
    try:
        dataset = load_local_dataset(args.dataset)
    except FileNotFoundError:
        root = os.environ.get("MINARI_DATASETS_PATH", "~/.minari/datasets")
        fail(
            PROG,
            f"no local Minari dataset {args.dataset!r} in {root} (see `minari list local`; "
            "make one with `pps-explore --env <Env> --steps 1e5` or "
            "`python -m baselines.collect --algo sac --env <Env> --steps 1e5`)",
        )
    except (ValueError, OSError) as exc:
        fail(PROG, f"cannot load dataset {args.dataset!r}: {exc}")
    try:
        _check_dataset(dataset)
    except (TypeError, ValueError) as exc:
        fail(PROG, str(exc))
    if args.learner == "d3rlpy-sac":
        _quiet_d3rlpy_info_logs()
    out = args.out or default_curve_path(args.dataset, args.learner, args.seed)
    result = _train(
        dataset,
        args.learner,
        args.steps,
        args.seed,
        eval_every=args.eval_every,
        eval_episodes=args.eval_episodes,
        out=out,
        hidden=HIDDEN,
        batch_size=BATCH_SIZE,
        progress=not args.no_progress,
        eval_seed=args.seed,
    )
    last = result.points[-1]
    print(
        f"{result.learner} on {result.dataset_id} (seed {result.seed}): {result.steps} steps at "
        f"{result.updates_per_s:.0f} updates/s, final return {last.mean_return:.4g} "
        f"+- {last.std_return:.3g} over {len(last.returns)} episodes"
    )
    print(f"curve: {result.curve_path}")
    print(f"sidecar: {result.sidecar_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
