r"""Online DDPG and SAC (Stable-Baselines3) whose every transition becomes a Minari dataset.

The paper compares the data PPS collects with the data that online RL collects while it
learns. This module trains SB3's ``DDPG`` or ``SAC`` online for ``N`` env steps
(``model.learn(total_timesteps=N)``) and keeps every transition the learner saw on its
training env, as a Minari dataset ``pps/<env>/<algo>-v0``, like ``pps-explore`` does for
AQR-RRT. While it trains, the deterministic policy is evaluated on a separate env every
``K`` steps: that is the paper's "direct" learning curve, written with
:mod:`baselines.curves`.

Hyperparameters are SB3's defaults, with one exception: DDPG gets Gaussian exploration
noise ``NormalActionNoise(0, 0.1)`` on every action dimension (the paper's "exploration
noise"), because SB3's own default for DDPG is *no* action noise. SB3 adds the noise to
the action scaled to ``[-1, 1]`` and clips, so ``0.1`` is in those normalised units.
SAC explores with its own stochastic policy and gets no added noise. ``noise_sigma``
(``--noise-sigma``) sets DDPG's noise, and ``--sb2-defaults`` runs DDPG with the defaults
of Stable Baselines v2, the library the paper used (:data:`SB2_DDPG_KWARGS`). Both
algorithms run on the CPU with one torch thread, so a seeded run is reproducible.

How transitions are recorded: an :class:`EpisodeRecorder` (a ``gymnasium.Wrapper``) sits
between ``gymnasium.make(...)`` (``TimeLimit`` included) and SB3, which puts its
``Monitor`` and ``DummyVecEnv`` on top. So the recorder sees

- the actions in the env's own scale, exactly as the env receives them (SB3 stores
  *scaled* actions in its replay buffer and unscales them before ``env.step``; the
  recorder casts them to the action space's dtype, float32 for the paper envs, before
  passing them on, so the stored action is bit for bit what the env got);
- the true last observation of each episode (not the reset observation that the
  ``DummyVecEnv`` auto-reset returns in its place);
- one Minari episode per env episode. Training stops after exactly ``N`` steps,
  usually inside an episode: that last episode is stored with its last step truncated.

Infos hold ``{"state": env.unwrapped.get_state()}`` (``T + 1`` rows) when the env has
``get_state`` (the paper envs do); otherwise episodes have no infos. Coverage is PPS's:
:func:`pps_explore.coverage` of the states reached (``infos["state"][1:]`` of every
episode, or ``observations[1:]`` without states) over ``env.unwrapped.state_space``
(else the observation space).

Learning curve: the deterministic policy (``model.predict(obs, deterministic=True)``)
runs ``E`` episodes (:func:`baselines.curves.evaluate`, episode ``i`` reset with seed
``eval_seed + i``) on a separate env whose steps are not recorded, at step 0, after every
``K`` env steps and after the last one (also when ``N`` is not a multiple of ``K``). A
point at step ``s`` is the policy after ``s`` env steps *and* the gradient updates that
follow them. Default curve file:
``baselines/results/curves/<env>/<algo>-direct-seed<S>.csv`` (``<env>`` as in the
dataset id, e.g. ``acrobot-cont``) with its ``.json`` sidecar; ``--curve`` overrides it.

Usage::

    python -m baselines.collect --algo sac --env Acrobot-cont --steps 1e5 --seed 0
    python -m baselines.collect --algo ddpg --env DoubleIntegrator --steps 5000 \
        --eval-every 1000 --eval-episodes 5 --curve /tmp/ddpg.csv --overwrite

Nothing is half-written: the dataset, the curve and its sidecar are written only after
training finished (each atomically), so an interrupted or failed run leaves none of them.
An existing dataset id or curve file is refused *before* training unless ``--overwrite``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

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
from pps_explore import (
    Episode,
    check_new_dataset_id,
    coverage,
    default_dataset_id,
    resolve_env_id,
    write_dataset,
)
from pps_explore.checks import check_positive_int, check_seed, is_real
from pps_explore.envs.registration import gymnasium_counterpart_hint
from pps_explore.provenance import machine_info, source_info

__all__ = [
    "ALGORITHMS",
    "DDPG_NOISE_SIGMA",
    "SB2_DDPG_KWARGS",
    "SB2_DDPG_NOISE_SIGMA",
    "SB2_DDPG_POLICY_KWARGS",
    "DEFAULT_EVAL_EPISODES",
    "DEFAULT_EVAL_EVERY",
    "CollectResult",
    "EpisodeRecorder",
    "build_parser",
    "collect",
    "default_curve_path",
    "hyperparameters",
    "main",
]

PROG = "python -m baselines.collect"
ALGORITHMS = ("ddpg", "sac")
DDPG_NOISE_SIGMA = 0.1
"""Std of DDPG's Gaussian exploration noise, per action dimension, in ``[-1, 1]`` units."""
SB2_DDPG_KWARGS: dict[str, Any] = {
    "learning_rate": 1e-3,
    "buffer_size": 50_000,
    "learning_starts": 100,
    "batch_size": 128,
    "tau": 0.001,
    "gamma": 0.99,
    "train_freq": 100,
    "gradient_steps": 50,
}
"""SB3 ``DDPG`` arguments for the defaults of Stable Baselines (v2), which the paper used.

SB2's ``DDPG`` rolls out ``nb_rollout_steps=100`` env steps, then trains
``nb_train_steps=50`` batches of 128 (``train_freq``, ``gradient_steps``), with
``tau=0.001``, a 50,000-transition buffer, 64x64 networks
(:data:`SB2_DDPG_POLICY_KWARGS`) and no action noise. SB3 has one learning rate for actor
and critic: SB2's critic rate 1e-3 is taken (SB2's actor rate is 1e-4).
"""
SB2_DDPG_POLICY_KWARGS: dict[str, Any] = {"net_arch": [64, 64]}
"""SB3 ``policy_kwargs`` for Stable Baselines v2's DDPG ``MlpPolicy`` (64x64, ReLU)."""
SB2_DDPG_NOISE_SIGMA = 0.0
"""Stable Baselines v2's DDPG adds no action noise by default (``action_noise=None``)."""
DEFAULT_EVAL_EVERY = 5000
DEFAULT_EVAL_EPISODES = 10
RESULTS_DIR = Path(__file__).resolve().parent / "results"
AUTHOR = "pps-explore"
AUTHOR_EMAIL = "pps-explore@users.noreply.github.com"
CODE_PERMALINK = "https://github.com/pps-explore/pps-explore"
RESERVED_KWARGS = frozenset(
    {"policy", "env", "seed", "device", "action_noise", "policy_kwargs", "_init_setup_model"}
)
"""``algo_kwargs`` keys that :func:`collect` sets itself."""


@dataclass(frozen=True)
class CollectResult:
    """What :func:`collect` made.

    Attributes:
        dataset_id: Minari id of the dataset written.
        env_id: Gymnasium id of the env.
        algo: ``"ddpg"`` or ``"sac"``.
        seed: Seed of the run.
        steps: Env steps taken (= transitions in the dataset).
        episodes: Episodes in the dataset.
        coverage: PPS coverage (percent) of the states reached, ``None`` if the state
            bounds are not finite.
        wall_time_s: Seconds for the whole call (training, evaluation, writing).
        curve_path: The learning-curve CSV.
        curve: Its points.
        model: The trained SB3 model if ``keep_model=True``, else ``None``.
    """

    dataset_id: str
    env_id: str
    algo: str
    seed: int
    steps: int
    episodes: int
    coverage: float | None
    wall_time_s: float
    curve_path: Path
    curve: tuple[CurvePoint, ...]
    model: Any = field(default=None, repr=False, compare=False)


class EpisodeRecorder(gym.Wrapper):
    """Record every transition through this wrapper as :class:`pps_explore.Episode` objects.

    Place it directly on ``gymnasium.make(...)`` and below anything that resets
    automatically. An episode is complete at ``terminated or truncated``; a ``reset``
    in the middle of an episode, or :meth:`finish`, stores the steps taken so far with
    the last one marked truncated (an episode with no step is dropped).

    Args:
        env: The env to record.
        record_state: Store ``infos["state"]`` from ``get_state()`` after every reset
            and step.
        state_source: Whose ``get_state()`` (default ``env.unwrapped``; for a MuJoCo
            env the :func:`pps_explore.as_linearizable` adapter, whose state is PPS's).
    """

    def __init__(self, env: gym.Env, record_state: bool, state_source: Any = None) -> None:
        """Wrap ``env`` (see the class docstring)."""
        super().__init__(env)
        self._state_source = state_source if state_source is not None else env.unwrapped
        if not isinstance(env.action_space, gym.spaces.Box):
            raise TypeError(f"EpisodeRecorder needs a Box action space, got {env.action_space}")
        self.record_state = record_state
        self.episodes: list[Episode] = []
        self.total_steps = 0
        self._reset_buffers()
        self._open = False

    def _reset_buffers(self) -> None:
        self._obs: list[NDArray[Any]] = []
        self._actions: list[NDArray[Any]] = []
        self._rewards: list[float] = []
        self._terminations: list[bool] = []
        self._truncations: list[bool] = []
        self._states: list[NDArray[np.float64]] = []

    def _state(self) -> NDArray[np.float64]:
        return np.array(self._state_source.get_state(), dtype=np.float64)

    def _close(self, cut: bool) -> None:
        """Store the open episode (if it has steps); ``cut`` marks its last step truncated."""
        if self._open and self._actions:
            if cut:
                self._truncations[-1] = True
            space = self.observation_space
            self.episodes.append(
                Episode(
                    observations=np.asarray(self._obs, dtype=space.dtype).reshape(
                        len(self._obs), *space.shape
                    ),
                    actions=np.stack(self._actions),
                    rewards=np.asarray(self._rewards, dtype=np.float64),
                    terminations=np.asarray(self._terminations, dtype=bool),
                    truncations=np.asarray(self._truncations, dtype=bool),
                    infos={"state": np.stack(self._states)} if self.record_state else {},
                )
            )
        self._open = False
        self._reset_buffers()

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        """Reset the env and open a new episode (an unfinished one is stored, cut)."""
        self._close(cut=True)
        obs, info = self.env.reset(**kwargs)
        self._obs.append(np.array(obs, copy=True))
        if self.record_state:
            self._states.append(self._state())
        self._open = True
        return obs, info

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        """Step the env with ``action`` cast to the action space's dtype, and record it."""
        space = self.action_space
        action = np.array(action, dtype=space.dtype).reshape(space.shape)
        obs, reward, terminated, truncated, info = self.env.step(action)
        if self._open:
            self._obs.append(np.array(obs, copy=True))
            self._actions.append(action)
            self._rewards.append(float(reward))
            self._terminations.append(bool(terminated))
            self._truncations.append(bool(truncated))
            if self.record_state:
                self._states.append(self._state())
            self.total_steps += 1
            if terminated or truncated:
                self._close(cut=False)
        return obs, reward, terminated, truncated, info

    def finish(self) -> list[Episode]:
        """Store the open episode (cut at its last step) and return all episodes."""
        self._close(cut=True)
        return self.episodes


def default_curve_path(env_id: str, algo: str, seed: int) -> Path:
    """``baselines/results/curves/<env>/<algo>-direct-seed<S>.csv`` (in the source tree)."""
    env_name = default_dataset_id(env_id, collector=algo).split("/")[1]
    return RESULTS_DIR / "curves" / env_name / f"{algo}-direct-seed{seed}.csv"


def _jsonable(value: Any) -> Any:
    """A JSON-friendly form of an SB3 hyperparameter (schedules and classes by name)."""
    if value is None or isinstance(value, bool | int | float | str):
        return value
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, type):
        return value.__name__
    return repr(value)


def hyperparameters(model: Any) -> dict[str, Any]:
    """The hyperparameters an SB3 ``DDPG``/``SAC`` model actually uses, JSON-ready.

    Args:
        model: A constructed SB3 off-policy model.

    Returns:
        Learning rate, buffer, batch, discounting, training frequency, network and
        (for DDPG) the action noise; SAC's entropy settings, TD3-family target settings.
    """
    policy = model.policy
    noise = model.action_noise
    hp: dict[str, Any] = {
        "policy": type(policy).__name__,
        "learning_rate": model.learning_rate,
        "buffer_size": model.buffer_size,
        "learning_starts": model.learning_starts,
        "batch_size": model.batch_size,
        "tau": model.tau,
        "gamma": model.gamma,
        "train_freq": [model.train_freq.frequency, model.train_freq.unit.value],
        "gradient_steps": model.gradient_steps,
        "n_steps": getattr(model, "n_steps", 1),
        "net_arch": policy.net_arch,
        "activation_fn": policy.activation_fn,
        "n_critics": policy.critic_kwargs.get("n_critics"),
        "optimizer": policy.optimizer_class,
        "device": str(model.device),
        "action_noise": None
        if noise is None
        else {
            "type": type(noise).__name__,
            "mean": getattr(noise, "_mu", None),
            "sigma": getattr(noise, "_sigma", None),
        },
    }
    for name in (
        "ent_coef",
        "target_entropy",
        "target_update_interval",
        "use_sde",
        "policy_delay",
        "target_policy_noise",
        "target_noise_clip",
    ):
        if hasattr(model, name):
            hp[name] = getattr(model, name)
    return _jsonable(hp)


def _build_model(
    algo: str,
    env: gym.Env,
    seed: int,
    policy_kwargs: Mapping[str, Any] | None,
    algo_kwargs: Mapping[str, Any],
    noise_sigma: float = DDPG_NOISE_SIGMA,
) -> Any:
    from stable_baselines3 import DDPG, SAC
    from stable_baselines3.common.noise import NormalActionNoise

    kwargs: dict[str, Any] = dict(algo_kwargs)
    if policy_kwargs is not None:
        kwargs["policy_kwargs"] = dict(policy_kwargs)
    if algo == "ddpg":
        n = int(np.prod(env.action_space.shape))
        noise = (
            NormalActionNoise(mean=np.zeros(n), sigma=np.full(n, noise_sigma))
            if noise_sigma > 0
            else None  # as Stable Baselines (v2) and SB3 by default: the policy alone
        )
        return DDPG("MlpPolicy", env, action_noise=noise, seed=seed, device="cpu", **kwargs)
    return SAC("MlpPolicy", env, seed=seed, device="cpu", **kwargs)


def _callbacks(
    model: Any,
    eval_env: gym.Env,
    eval_every: int,
    eval_episodes: int,
    eval_seed: int,
    bar: Any,
    on_eval: Callable[[CurvePoint], None] | None = None,
) -> tuple[list[Any], list[CurvePoint], dict[str, float]]:
    """The evaluation callback (and a tqdm one if ``bar``); fills the returned list.

    ``on_eval`` is called with each point as it is made.
    """
    from stable_baselines3.common.callbacks import BaseCallback

    points: list[CurvePoint] = []
    timing = {"eval_s": 0.0}

    def predict(obs: NDArray[Any]) -> NDArray[Any]:
        return model.predict(obs, deterministic=True)[0]

    class EvalCallback(BaseCallback):
        """Evaluate at step 0, whenever ``num_timesteps % eval_every == 0``, and at the end.

        Rollouts start after the gradient updates of the previous step, so a point at
        step ``s`` is the policy trained on ``s`` env steps.
        """

        def _evaluate(self) -> None:
            start = time.perf_counter()
            returns = evaluate(predict, eval_env, eval_episodes, eval_seed)
            points.append(CurvePoint(step=int(self.num_timesteps), returns=returns))
            timing["eval_s"] += time.perf_counter() - start
            if on_eval is not None:
                on_eval(points[-1])

        def _on_rollout_start(self) -> None:
            if self.num_timesteps % eval_every == 0 and (
                not points or points[-1].step != self.num_timesteps
            ):
                self._evaluate()

        def _on_step(self) -> bool:
            return True

        def _on_training_end(self) -> None:
            if not points or points[-1].step != self.num_timesteps:
                self._evaluate()

    class ProgressCallback(BaseCallback):
        """Advance a tqdm bar by one per env step."""

        def _on_step(self) -> bool:
            bar.update(1)
            return True

    callbacks: list[Any] = [EvalCallback()]
    if bar is not None:
        callbacks.append(ProgressCallback())
    return callbacks, points, timing


@dataclass(frozen=True)
class _Plan:
    """A validated :func:`collect` call: everything checked before training starts."""

    algo: str
    env_id: str
    steps: int
    seed: int
    dataset_id: str
    overwrite: bool
    eval_every: int
    eval_episodes: int
    eval_seed: int
    curve_path: Path
    policy_kwargs: dict[str, Any] | None
    algo_kwargs: dict[str, Any]
    noise_sigma: float = DDPG_NOISE_SIGMA


def _plan(
    algo: str,
    env_name: str,
    steps: int,
    seed: int,
    *,
    dataset_id: str | None,
    overwrite: bool,
    eval_every: int,
    eval_episodes: int,
    eval_seed: int | None,
    curve_path: str | os.PathLike[str] | None,
    policy_kwargs: Mapping[str, Any] | None,
    algo_kwargs: Mapping[str, Any] | None,
    noise_sigma: float | None = None,
) -> _Plan:
    """Check the arguments of :func:`collect` (see there for the exceptions)."""
    if algo not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {algo!r}: use one of {', '.join(ALGORITHMS)}")
    steps = check_positive_int("steps", steps)
    eval_every = check_positive_int("eval_every", eval_every)
    eval_episodes = check_positive_int("eval_episodes", eval_episodes)
    seed = check_seed(seed)
    eval_seed = seed if eval_seed is None else check_seed(eval_seed, "eval_seed")
    if noise_sigma is not None and algo != "ddpg":
        raise ValueError(
            f"noise_sigma is DDPG's exploration noise; {algo.upper()} explores with its "
            "stochastic policy and takes none"
        )
    sigma = DDPG_NOISE_SIGMA if noise_sigma is None else noise_sigma
    if not (is_real(sigma) and sigma >= 0):
        raise ValueError(f"noise_sigma must be a finite number >= 0, got {noise_sigma!r}")
    extra = dict(algo_kwargs or {})
    reserved = sorted(RESERVED_KWARGS.intersection(extra))
    if reserved:
        raise ValueError(f"algo_kwargs may not set {', '.join(reserved)} (collect sets them)")
    freq = extra.get("train_freq", 1)
    steps_per_rollout = freq if isinstance(freq, int) else None
    if isinstance(freq, tuple | list) and len(freq) == 2 and freq[1] == "step":
        steps_per_rollout = freq[0]
    if isinstance(steps_per_rollout, int) and steps_per_rollout > 0:
        if eval_every % steps_per_rollout:
            raise ValueError(
                f"eval_every ({eval_every}) must be a multiple of train_freq "
                f"({steps_per_rollout} steps): evaluations happen between rollouts, where "
                "the policy changes"
            )
    pkw = None if policy_kwargs is None else dict(policy_kwargs)
    try:
        json.dumps({"algo_kwargs": extra, "policy_kwargs": pkw})
    except TypeError as exc:
        raise ValueError(f"algo_kwargs and policy_kwargs must be JSON values: {exc}") from None
    env_id = resolve_env_id(env_name)
    dataset_id = dataset_id or default_dataset_id(env_id, collector=algo)
    check_new_dataset_id(dataset_id, overwrite)
    curve = Path(curve_path) if curve_path is not None else default_curve_path(env_id, algo, seed)
    if curve.exists() and not overwrite:
        raise FileExistsError(
            f"curve file {curve} already exists; pass overwrite=True (CLI: --overwrite) "
            "or choose another curve path"
        )
    env = _make(env_id)
    try:
        for name in ("action_space", "observation_space"):
            space = getattr(env, name)
            if not isinstance(space, gym.spaces.Box):
                raise TypeError(
                    f"{algo.upper()} needs a Box {name.replace('_', ' ')}, got {space} for {env_id}"
                    + gymnasium_counterpart_hint(env_id)
                )
    finally:
        env.close()
    return _Plan(
        algo=algo,
        env_id=env_id,
        steps=steps,
        seed=seed,
        dataset_id=dataset_id,
        overwrite=overwrite,
        eval_every=eval_every,
        eval_episodes=eval_episodes,
        eval_seed=eval_seed,
        curve_path=curve,
        policy_kwargs=pkw,
        algo_kwargs=extra,
        noise_sigma=float(sigma),
    )


def _state_source(env: gym.Env) -> Any:
    """What gives PPS's state of ``env``: its adapter when it has one, else ``unwrapped``."""
    from pps_explore import as_linearizable

    try:
        return as_linearizable(env)
    except TypeError:  # no state access: coverage of observations instead
        return env.unwrapped


def _make(env_id: str) -> gym.Env:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Gymnasium's checker on envs without render modes
        return gym.make(env_id)


def collect(
    algo: str,
    env_name: str,
    steps: int,
    seed: int = 0,
    *,
    dataset_id: str | None = None,
    overwrite: bool = False,
    eval_every: int = DEFAULT_EVAL_EVERY,
    eval_episodes: int = DEFAULT_EVAL_EPISODES,
    eval_seed: int | None = None,
    curve_path: str | os.PathLike[str] | None = None,
    policy_kwargs: Mapping[str, Any] | None = None,
    algo_kwargs: Mapping[str, Any] | None = None,
    noise_sigma: float | None = None,
    progress: bool = False,
    keep_model: bool = False,
    torch_threads: int | None = 1,
    on_eval: Callable[[CurvePoint], None] | None = None,
) -> CollectResult:
    """Train SB3 DDPG or SAC online and write every transition it saw as a Minari dataset.

    All arguments are checked, and an existing dataset or curve refused, before training.

    Args:
        algo: ``"ddpg"`` or ``"sac"``.
        env_name: Alias (``Acrobot-cont``, ...) or registered Gymnasium id with Box
            observation and action spaces.
        steps: Env steps to train for, ``model.learn(total_timesteps=steps)``.
        seed: Seed of SB3 (NumPy, torch, the action space and the first reset).
        dataset_id: Minari id; default ``pps/<env>/<algo>-v0``.
        overwrite: Replace an existing dataset and curve file.
        eval_every: Evaluate the deterministic policy every this many env steps.
        eval_episodes: Episodes per evaluation.
        eval_seed: Reset seed of the first evaluation episode (episode ``i`` gets
            ``eval_seed + i``); default ``seed``.
        curve_path: Learning-curve CSV; default :func:`default_curve_path`.
        policy_kwargs: SB3 ``policy_kwargs``, e.g. ``{"net_arch": [16, 16]}``.
        algo_kwargs: Further keyword arguments of the SB3 constructor (JSON values,
            e.g. ``{"learning_starts": 50}``); recorded in the metadata.
        noise_sigma: DDPG only: the standard deviation of its Gaussian action noise,
            in SB3's ``[-1, 1]`` action units; ``None`` is :data:`DDPG_NOISE_SIGMA`,
            ``0`` no added noise (the default of SB3 and of Stable Baselines v2, where
            the drifting deterministic policy alone explores).
        progress: Show a tqdm bar over env steps (on stderr).
        keep_model: Return the trained model in :attr:`CollectResult.model`.
        torch_threads: torch intra-op threads while training (restored afterwards);
            ``None`` leaves torch's setting alone.
        on_eval: Called with each learning-curve point as soon as it is evaluated (its
            ``step`` counts the env steps so far), e.g. to report progress.

    Returns:
        A :class:`CollectResult`.

    Raises:
        ValueError: For an unknown algorithm or env, a bad count or seed, an invalid
            dataset id, ``algo_kwargs`` that :func:`collect` sets itself or that are
            not JSON values, or a ``noise_sigma`` that is negative, not finite or given
            to SAC.
        FileExistsError: If the dataset or the curve file exists and ``overwrite`` is
            false.
        TypeError: If the env's action or observation space is not a Box.
    """
    started = time.perf_counter()
    plan = _plan(
        algo,
        env_name,
        steps,
        seed,
        dataset_id=dataset_id,
        overwrite=overwrite,
        eval_every=eval_every,
        eval_episodes=eval_episodes,
        eval_seed=eval_seed,
        curve_path=curve_path,
        policy_kwargs=policy_kwargs,
        algo_kwargs=algo_kwargs,
        noise_sigma=noise_sigma,
    )
    return _run(
        plan,
        started,
        progress=progress,
        keep_model=keep_model,
        torch_threads=torch_threads,
        on_eval=on_eval,
    )


def _run(
    plan: _Plan,
    started: float,
    *,
    progress: bool,
    keep_model: bool,
    torch_threads: int | None,
    on_eval: Callable[[CurvePoint], None] | None = None,
) -> CollectResult:
    """Train, record, evaluate, then write the dataset, the curve and its sidecar."""
    import_quietly()  # before SB3, which imports the legacy gym
    import stable_baselines3
    import torch

    from pps_explore import __version__

    env = _make(plan.env_id)
    eval_env = _make(plan.env_id)
    base = _state_source(env)
    has_state = callable(getattr(base, "get_state", None))
    recorder = EpisodeRecorder(env, record_state=has_state, state_source=base)

    bar = None
    with torch_on_threads(torch_threads):
        try:
            model = _build_model(
                plan.algo,
                recorder,
                plan.seed,
                plan.policy_kwargs,
                plan.algo_kwargs,
                plan.noise_sigma,
            )
            if progress:
                from tqdm import tqdm

                bar = tqdm(
                    total=plan.steps,
                    unit="step",
                    unit_scale=True,
                    dynamic_ncols=True,
                    desc=f"{plan.algo.upper()} {plan.env_id}",
                )
            callbacks, points, timing = _callbacks(
                model,
                eval_env,
                plan.eval_every,
                plan.eval_episodes,
                plan.eval_seed,
                bar,
                on_eval,
            )
            train_start = time.perf_counter()
            model.learn(total_timesteps=plan.steps, callback=callbacks, progress_bar=False)
            train_s = time.perf_counter() - train_start
        finally:
            if bar is not None:
                bar.close()

    episodes = recorder.finish()
    total = sum(ep.total_steps for ep in episodes)
    if total != model.num_timesteps:  # the recorder must have seen every step SB3 took
        raise RuntimeError(f"recorded {total} transitions but SB3 took {model.num_timesteps}")

    space = getattr(base, "state_space", None)
    if not isinstance(space, gym.spaces.Box):
        space = env.observation_space
    low = np.asarray(space.low, dtype=np.float64).reshape(-1)
    high = np.asarray(space.high, dtype=np.float64).reshape(-1)
    if has_state:
        reached = np.concatenate([ep.infos["state"][1:] for ep in episodes])
        points_desc = "states reached by the transitions (infos['state'][1:])"
    else:
        reached = np.concatenate([ep.observations[1:] for ep in episodes])
        points_desc = "observations reached by the transitions (observations[1:])"
    reached = reached.reshape(len(reached), -1)
    finite = bool(np.all(np.isfinite(low)) and np.all(np.isfinite(high)))
    cov = coverage(reached, low, high) if finite else None

    algo_kwargs = dict(plan.algo_kwargs)
    if plan.policy_kwargs is not None:
        algo_kwargs["policy_kwargs"] = plan.policy_kwargs
    run_info = {
        "algorithm": plan.algo,
        "env_id": plan.env_id,
        "seed": plan.seed,
        "total_env_steps": total,
        "hyperparameters": hyperparameters(model),
        "algo_kwargs": algo_kwargs,
        "pps_version": __version__,
        "pps_source": source_info(),
        "sb3_version": stable_baselines3.__version__,
        "torch_version": torch.__version__,
        "torch_threads": torch_threads,
        "machine": machine_info(),
    }
    eval_info = {"every": plan.eval_every, "episodes": plan.eval_episodes, "seed": plan.eval_seed}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Minari's reminders about optional metadata
        write_dataset(
            plan.dataset_id,
            episodes,
            env=env,
            algorithm_name=f"SB3-{plan.algo.upper()}",
            author=AUTHOR,
            author_email=AUTHOR_EMAIL,
            code_permalink=CODE_PERMALINK,
            description=(
                f"Every transition of online Stable-Baselines3 {plan.algo.upper()} training "
                f"on {plan.env_id}: {total} env steps, seed {plan.seed}, one episode per env "
                "episode (the last one truncated where training stopped)."
            ),
            metadata={
                **run_info,
                "coverage": cov,
                "coverage_points": points_desc,
                "state_space_low": low.tolist(),
                "state_space_high": high.tolist(),
                "learning_curve": str(plan.curve_path),
                "eval": eval_info,
            },
            overwrite=plan.overwrite,
        )
    write_curve(plan.curve_path, points)
    wall = time.perf_counter() - started
    write_sidecar(
        plan.curve_path,
        {
            **run_info,
            "learner": plan.algo,
            "curve": "direct",
            "dataset_id": plan.dataset_id,
            "eval": eval_info,
            "coverage": cov,
            "wall_time_s": wall,
            "train_time_s": train_s,
            "eval_time_s": timing["eval_s"],
        },
    )
    return CollectResult(
        dataset_id=plan.dataset_id,
        env_id=plan.env_id,
        algo=plan.algo,
        seed=plan.seed,
        steps=total,
        episodes=len(episodes),
        coverage=cov,
        wall_time_s=wall,
        curve_path=plan.curve_path,
        curve=tuple(points),
        model=model if keep_model else None,
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``python -m baselines.collect``."""
    parser = OneLineParser(
        prog=PROG,
        description="Train Stable-Baselines3 DDPG or SAC online and write every transition "
        "it took on its training env into a Minari dataset; the evaluation returns during "
        "training are saved as a learning curve.",
    )
    parser.add_argument("--algo", required=True, choices=ALGORITHMS, help="the online learner")
    parser.add_argument(
        "--env",
        required=True,
        help="alias (DoubleIntegrator, PlanarArm, Acrobot-cont, MountainCar-cont) or a "
        "registered Gymnasium id with a Box action space",
    )
    parser.add_argument("--steps", required=True, type=positive_int, help="env steps, e.g. 1e5")
    parser.add_argument("--seed", type=non_negative_int, default=0, help="seed (default 0)")
    parser.add_argument(
        "--dataset-id", default=None, help="Minari dataset id (default pps/<env>/<algo>-v0)"
    )
    parser.add_argument(
        "--overwrite",
        action="store_true",
        help="replace an existing dataset and curve file",
    )
    add_eval_arguments(
        parser, every=DEFAULT_EVAL_EVERY, episodes=DEFAULT_EVAL_EPISODES, unit="env steps"
    )
    parser.add_argument(
        "--curve",
        default=None,
        help="learning-curve CSV (default baselines/results/curves/<env>/"
        "<algo>-direct-seed<S>.csv)",
    )
    parser.add_argument(
        "--noise-sigma",
        type=float,
        default=None,
        metavar="SIGMA",
        help=f"DDPG only: Gaussian action noise in [-1, 1] action units (default "
        f"{DDPG_NOISE_SIGMA}; 0: none, as SB3's and Stable Baselines v2's default)",
    )
    parser.add_argument(
        "--sb2-defaults",
        action="store_true",
        help="DDPG only: Stable Baselines v2's defaults, as the paper ran it (64x64, 50 "
        "updates of batch 128 per 100 steps, tau 0.001, no noise unless --noise-sigma)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def _first_line(exc: BaseException) -> str:
    text = str(exc)
    return text.splitlines()[0] if text else type(exc).__name__


def _cli_noise(args: argparse.Namespace) -> float | None:
    """``--noise-sigma``; with ``--sb2-defaults`` (DDPG only) and no sigma given, none."""
    if args.sb2_defaults and args.algo != "ddpg":
        fail(PROG, "--sb2-defaults is DDPG's (use it with --algo ddpg)")
    if args.sb2_defaults and args.noise_sigma is None:
        return SB2_DDPG_NOISE_SIGMA
    return args.noise_sigma


def main(argv: list[str] | None = None) -> None:
    """Run the command (see the module docstring)."""
    args = build_parser().parse_args(argv)
    started = time.perf_counter()
    try:  # every argument, the env and the output paths, before any training
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            plan = _plan(
                args.algo,
                args.env,
                args.steps,
                args.seed,
                dataset_id=args.dataset_id,
                overwrite=args.overwrite,
                eval_every=args.eval_every,
                eval_episodes=args.eval_episodes,
                eval_seed=None,
                curve_path=args.curve,
                policy_kwargs=SB2_DDPG_POLICY_KWARGS if args.sb2_defaults else None,
                algo_kwargs=SB2_DDPG_KWARGS if args.sb2_defaults else None,
                noise_sigma=_cli_noise(args),
            )
    except (ValueError, TypeError, FileExistsError, gym.error.Error) as exc:
        fail(PROG, _first_line(exc))
    except OSError as exc:  # e.g. a Minari root that cannot be created
        fail(
            PROG,
            f"cannot use the Minari dataset root ({exc.strerror or exc}: {exc.filename}); "
            "set MINARI_DATASETS_PATH to a writable directory",
        )
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = _run(
                plan, started, progress=not args.no_progress, keep_model=False, torch_threads=1
            )
    except KeyboardInterrupt:
        fail(PROG, "interrupted; no dataset was written", 130)
    except (OSError, ValueError, RuntimeError) as exc:
        fail(PROG, f"{type(exc).__name__}: {_first_line(exc)}", 1)
    rate = result.steps / result.wall_time_s if result.wall_time_s > 0 else math.inf
    last = result.curve[-1]
    cov = "n/a (unbounded state space)" if result.coverage is None else f"{result.coverage:.1f} %"
    lines = [
        f"dataset       {result.dataset_id}",
        f"algorithm     SB3 {result.algo.upper()} on {result.env_id}, seed {result.seed}",
        f"env steps     {result.steps}",
        f"episodes      {result.episodes}",
        f"coverage      {cov} of state-space bins",
        f"curve         {result.curve_path} ({len(result.curve)} points, return at step "
        f"{last.step}: {last.mean_return:.2f} ± {last.std_return:.2f})",
        f"wall time     {result.wall_time_s:.1f} s ({rate:.0f} env steps/s, evaluation included)",
        'load it with  python -c "import minari; '
        f"ds = minari.load_dataset('{result.dataset_id}'); print(ds)\"",
    ]
    print("\n".join(lines))
    sys.stdout.flush()


if __name__ == "__main__":
    main()
