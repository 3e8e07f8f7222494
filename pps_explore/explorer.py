"""PlannerExplorer: a Gymnasium env in, AQR-RRT transitions and Minari datasets out."""

from __future__ import annotations

import contextlib
import os
import re
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from threadpoolctl import threadpool_limits

from pps_explore.adapters import as_linearizable
from pps_explore.checkpoint import (
    DeferredSignals,
    ExplorationInterrupted,
    checkpoint_path,
    load_checkpoint,
    save_checkpoint,
)
from pps_explore.checks import check_positive_int, is_real
from pps_explore.data.writer import (
    Episode,
    check_new_dataset_id,
    estimated_size,
    write_dataset,
)
from pps_explore.envs.registration import gymnasium_counterpart_hint
from pps_explore.metrics import coverage
from pps_explore.planning.config import PlannerConfig, default_config
from pps_explore.planning.rrt import AQRRRT, Extension, PlannerStats
from pps_explore.provenance import machine_differences, machine_info, source_info

ALGORITHM_NAME = "AQR-RRT"
CODE_PERMALINK = "https://github.com/pps-explore/pps-explore"
MAX_CONSECUTIVE_EMPTY = 10_000
"""Targets in a row that yield no transition before the run is declared stuck."""


def default_dataset_id(env_id: str, collector: str = "aqr-rrt", version: int = 0) -> str:
    """``pps/<env>/<collector>-v<N>``, e.g. ``pps/acrobot-cont/aqr-rrt-v0``.

    The env part is the Gymnasium id without namespace and version, lower-cased.
    """
    name = env_id.split("/")[-1]
    name = re.sub(r"-v\d+$", "", name).lower()
    name = re.sub(r"[^a-z0-9_-]+", "-", name)
    return f"pps/{name}/{collector}-v{version}"


class PlannerExplorer:
    """Explore an env with AQR-RRT and keep every transition taken on the real env.

    Example::

        env = gymnasium.make("pps_explore/Acrobot-cont-v0")
        dataset = PlannerExplorer(env).collect(100_000, dataset_id="pps/acrobot-cont/aqr-rrt-v0")

    Args:
        env: A Gymnasium env, wrapped or not, that meets the linearizable-env
            contract or gets it from an adapter (:func:`~pps_explore.adapters.as_linearizable`:
            a Gymnasium MuJoCo env, or an env with ``get_state``/``set_state``). The
            planner steps ``env.unwrapped`` (through the adapter): it moves the simulator
            between tree nodes with ``set_state``, so episode wrappers such as
            ``TimeLimit`` do not apply.
        config: Planner configuration; ``None`` takes the tuned defaults for the
            env's id (:func:`~pps_explore.planning.config.default_config`).
        blas_threads: BLAS threads while :meth:`explore` runs (``None``: leave them
            alone). The planner's matrices are tiny, and multithreaded BLAS makes its
            ``expm`` calls 10x slower on a busy machine, so the default is 1.

    Raises:
        TypeError: If the env does not meet the contract and no adapter applies (the
            message names the missing members).
    """

    def __init__(
        self, env: gym.Env, config: PlannerConfig | None = None, *, blas_threads: int | None = 1
    ) -> None:
        """Wrap ``env`` (see the class docstring)."""
        env_id = env.spec.id if env.spec is not None else None
        hint = gymnasium_counterpart_hint(env_id)
        if not isinstance(env.action_space, gym.spaces.Box):
            # checked first: no adapter can give a discrete env what the planner needs
            raise TypeError(
                f"{type(env.unwrapped).__name__} has the action space {env.action_space}: the "
                f"planner steers with continuous actions and needs a Box action space{hint}"
            )
        try:
            self.base = as_linearizable(env)
        except TypeError as exc:
            if not hint:
                raise
            raise TypeError(f"{exc}{hint}") from None
        self.env = env
        self.config = config if config is not None else default_config(env_id)
        self.planner = AQRRRT(self.base, env.action_space, self.config)
        self.blas_threads = blas_threads
        self.wall_time = 0.0
        """Seconds spent in planning and env steps so far."""
        self.last_coverage: float | None = None
        """Coverage (percent) of the last :meth:`collect`."""
        self.timings: dict[str, float] = {}
        """Seconds of the last :meth:`collect` by phase (explore, coverage, write)."""
        self._started = False
        self.machines: list[dict[str, Any]] = []
        """The kinds of machine the run explored on (:func:`~pps_explore.provenance.
        machine_info` records, one per kind by :func:`~pps_explore.provenance.
        machine_differences` with ``planning=True``, in the order the run met them;
        more than one only for a run resumed elsewhere, whose dataset then records
        them as ``explored_on_machines``)."""

    @property
    def stats(self) -> PlannerStats:
        """Counters of the exploration so far."""
        return self.planner.stats

    @property
    def tree_size(self) -> int:
        """Number of tree nodes (the root included)."""
        return 0 if self.planner.tree is None else len(self.planner.tree)

    def _start(self) -> None:
        obs, _ = self.env.reset(seed=self.config.seed)
        self.planner.reset(obs)
        self._started = True

    def explore(self, n_steps: int) -> Iterator[Extension]:
        """Yield tree extensions until ``n_steps`` transitions were taken (exactly).

        The first call resets the env with ``config.seed`` and plants the root; later
        calls keep growing the same tree. While the generator runs, BLAS is limited to
        ``blas_threads`` threads (also in the caller's code between items).

        Args:
            n_steps: Number of transitions to take (positive).

        Yields:
            One :class:`~pps_explore.planning.rrt.Extension` per Steer call.

        Raises:
            RuntimeError: If ``MAX_CONSECUTIVE_EMPTY`` targets in a row give no step.
        """
        check_positive_int("n_steps", n_steps)
        if not self._started:
            self._start()
        limit = (
            threadpool_limits(self.blas_threads, user_api="blas")
            if self.blas_threads is not None
            else contextlib.nullcontext()
        )
        remaining, empty = int(n_steps), 0
        with limit:
            while remaining > 0:
                start = time.perf_counter()
                ext = self.planner.extend(max_steps=remaining)
                self.wall_time += time.perf_counter() - start
                if ext is None:
                    empty += 1
                    if empty >= MAX_CONSECUTIVE_EMPTY:
                        raise RuntimeError(
                            f"{empty} targets in a row gave no transition (QP failures: "
                            f"{self.stats.qp_status}); check the env's bounds and linearize()"
                        )
                    continue
                empty = 0
                remaining -= ext.length
                yield ext

    def estimated_dataset_bytes(self, n_steps: int, n_episodes: int | None = None) -> int:
        """Disk space a dataset of ``n_steps`` transitions takes (an estimate, for checks).

        Args:
            n_steps: Transitions.
            n_episodes: Episodes; default one per full-horizon extension.
        """
        if n_episodes is None:
            n_episodes = -(-n_steps // self.config.horizon)
        obs, act = self.env.observation_space, self.env.action_space
        per_step = (
            int(np.prod(obs.shape)) * np.dtype(obs.dtype).itemsize
            + int(np.prod(act.shape)) * np.dtype(act.dtype).itemsize
            + self.base.state_space.shape[0] * 8  # infos["state"], float64
            + 8  # reward
            + 2  # terminated, truncated
        )
        return estimated_size(n_steps, n_episodes, per_step)

    def to_episode(self, ext: Extension) -> Episode:
        """The Minari episode of one extension (the mapping of DESIGN.md)."""
        length = ext.length
        terminations = np.zeros(length, dtype=bool)
        truncations = np.zeros(length, dtype=bool)
        if ext.terminated:
            terminations[-1] = True
        else:
            truncations[-1] = True
        obs_space = self.env.observation_space
        return Episode(
            observations=ext.observations.reshape(length + 1, *obs_space.shape).astype(
                obs_space.dtype, copy=False
            ),
            actions=ext.actions.reshape(length, *self.env.action_space.shape),
            rewards=ext.rewards,
            terminations=terminations,
            truncations=truncations,
            infos={"state": ext.states},
            metadata={
                "parent_node": ext.parent,
                "node": ext.node,
                "target": ext.target,
                "aqr_cost": ext.aqr_cost,
                "aqr_horizon": ext.aqr_horizon,
                "status": ext.status,
            },
        )

    def collect(
        self,
        n_steps: int,
        dataset_id: str | None = None,
        *,
        overwrite: bool = False,
        author: str = "pps-explore",
        author_email: str = "pps-explore@users.noreply.github.com",
        description: str | None = None,
        progress: Callable[[Extension], None] | None = None,
        checkpoint: str | os.PathLike[str] | None = None,
        resume: bool = False,
        checkpoint_every: float | None = None,
    ) -> Any:
        """Explore for ``n_steps`` transitions and write them as a Minari dataset.

        With ``checkpoint`` (or ``resume`` / ``checkpoint_every``, which imply the
        default :func:`~pps_explore.checkpoint.checkpoint_path`), SIGINT and SIGTERM
        no longer abort the run at once: the current extension is finished, a
        checkpoint is saved and :class:`~pps_explore.checkpoint.ExplorationInterrupted`
        is raised. ``resume=True`` continues from that checkpoint; the dataset then
        equals the one an uninterrupted run writes, array for array. The checkpoint
        is removed once the dataset is written.

        Args:
            n_steps: Number of transitions.
            dataset_id: Minari id; default ``pps/<env>/aqr-rrt-v0``.
            overwrite: Replace an existing dataset with that id.
            author: Minari ``author``.
            author_email: Minari ``author_email``.
            description: Minari ``description`` (a default names env, steps and seed).
            progress: Called after every extension (e.g. to advance a progress bar;
                ``explorer.stats.transitions`` counts the steps so far, restored ones
                included).
            checkpoint: Checkpoint file (``.npz``).
            resume: Continue from the checkpoint (made with the same env, config and
                at most ``n_steps`` steps) instead of starting afresh.
            checkpoint_every: Also save the checkpoint every this many seconds of
                exploration (against ``kill -9`` or a lost machine).

        Returns:
            The :class:`minari.MinariDataset`, re-read from disk.

        Raises:
            FileExistsError: If the dataset exists and ``overwrite`` is false (checked
                before exploring).
            FileNotFoundError: ``resume`` without a checkpoint.
            ValueError: ``n_steps`` not a positive integer, ``checkpoint_every`` not a
                positive number of seconds, ``resume`` from a checkpoint of another env
                or config, or of more steps than ``n_steps`` (all checked before
                exploring).
            ExplorationInterrupted: SIGINT/SIGTERM with checkpointing on.
        """
        from pps_explore import __version__

        check_positive_int("n_steps", n_steps)
        if checkpoint_every is not None and not (
            is_real(checkpoint_every) and checkpoint_every > 0
        ):
            raise ValueError(
                "checkpoint_every must be a positive number of seconds (or None), "
                f"got {checkpoint_every!r}"
            )

        env_id = self.env.spec.id if self.env.spec is not None else type(self.base).__name__
        dataset_id = dataset_id or default_dataset_id(env_id)
        check_new_dataset_id(dataset_id, overwrite)  # before exploring, not after
        if checkpoint is None and (resume or checkpoint_every is not None):
            checkpoint = checkpoint_path(dataset_id)
        extensions: list[Extension] = []
        if resume:
            if self._started:
                raise RuntimeError("resume needs a fresh PlannerExplorer (this one has explored)")
            saved = load_checkpoint(checkpoint)
            saved.check_matches(env_id=env_id, config_json=self.config.to_json(), n_steps=n_steps)
            self._start()
            self.planner.restore(saved.tree, saved.planner)
            self.wall_time = float(saved.header["wall_time"])
            self.machines = [dict(m) for m in saved.header.get("machines", [])]
            extensions = list(saved.extensions)
        here = machine_info()
        if all(machine_differences(m, here, planning=True) for m in self.machines):
            self.machines.append(here)

        def save() -> Path:
            arrays, info = self.planner.snapshot()
            header = {
                "env_id": env_id,
                "dataset_id": dataset_id,
                "config": self.config.to_json(),
                "n_steps": n_steps,
                "steps_done": self.stats.transitions,
                "wall_time": self.wall_time,
                "pps_version": __version__,
                "machines": self.machines,
            }
            return save_checkpoint(
                checkpoint, header=header, tree=arrays, planner=info, extensions=extensions
            )

        remaining = n_steps - self.stats.transitions if resume else n_steps
        signals = DeferredSignals(enabled=checkpoint is not None)
        with signals:
            last_save = time.monotonic()
            steps = self.explore(remaining) if remaining > 0 else iter(())
            for ext in steps:
                extensions.append(ext)
                if progress is not None:
                    progress(ext)
                if checkpoint is None:
                    continue
                if signals.received is not None:
                    steps.close()
                    path = save()
                    raise ExplorationInterrupted(
                        signals.received, self.stats.transitions, n_steps, path
                    )
                if (
                    checkpoint_every is not None
                    and time.monotonic() - last_save >= checkpoint_every
                ):
                    save()
                    last_save = time.monotonic()
            dataset = self._write(
                extensions,
                n_steps,
                dataset_id,
                env_id,
                overwrite,
                author,
                author_email,
                description,
            )
        if checkpoint is not None:
            Path(checkpoint).unlink(missing_ok=True)
        return dataset

    def _write(
        self,
        extensions: list[Extension],
        n_steps: int,
        dataset_id: str,
        env_id: str,
        overwrite: bool,
        author: str,
        author_email: str,
        description: str | None,
    ) -> Any:
        """Coverage, metadata and the atomic Minari write of :meth:`collect`."""
        from pps_explore import __version__

        self.timings = {"explore_s": self.wall_time}
        start = time.perf_counter()
        reached = np.concatenate([e.states[1:] for e in extensions])
        cov = coverage(reached, self.base.state_space.low, self.base.state_space.high)
        self.last_coverage = cov
        metadata = {
            "pps_version": __version__,
            "pps_source": source_info(),
            "pps_config": self.config.to_json(),
            "seed": self.config.seed,
            "coverage": cov,
            "coverage_points": "states reached by the transitions (infos['state'][1:])",
            "tree_nodes": self.tree_size,
            "planner_stats": self.stats.to_dict(),
            "state_space_low": np.asarray(self.base.state_space.low).tolist(),
            "state_space_high": np.asarray(self.base.state_space.high).tolist(),
            "machine": machine_info(),
        }
        if len(self.machines) > 1:
            metadata["explored_on_machines"] = self.machines
        self.timings["coverage_s"] = time.perf_counter() - start
        start = time.perf_counter()
        dataset = write_dataset(
            dataset_id,
            (self.to_episode(e) for e in extensions),
            env=self.env,
            algorithm_name=ALGORITHM_NAME,
            author=author,
            author_email=author_email,
            code_permalink=CODE_PERMALINK,
            description=description
            or (
                f"AQR-RRT exploration (Planning for Policy Search) of {env_id}: {n_steps} "
                f"transitions, seed {self.config.seed}, one episode per tree extension."
            ),
            metadata=metadata,
            overwrite=overwrite,
            expected_bytes=self.estimated_dataset_bytes(
                sum(e.length for e in extensions), len(extensions)
            ),
        )
        self.timings["write_s"] = time.perf_counter() - start
        return dataset
