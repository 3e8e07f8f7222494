"""Learning curves: deterministic evaluation on the real env, and their CSV files.

Both the online collectors (the paper's "direct" DDPG and SAC curves) and the offline
learners (the "indirect" curves) evaluate the same way and write the same CSV, so that
one plotting script reads them all:

``step,mean_return,std_return,n_episodes,returns``

where ``returns`` is a JSON list of the per-episode returns. Next to each CSV a
``.json`` sidecar holds what made it (learner, dataset, seed, hyperparameters, wall
time). Both files are written atomically (temporary file, then ``os.replace``), so a
curve file that exists is complete.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from baselines.atomic import atomic_write_json, atomic_write_text

CURVE_FIELDS = ("step", "mean_return", "std_return", "n_episodes", "returns")

Predict = Callable[[NDArray[Any]], NDArray[Any]]
"""A deterministic policy: one observation in, one action (in the env's scale) out."""


@dataclass(frozen=True)
class CurvePoint:
    """One evaluation: ``returns`` of ``len(returns)`` episodes after ``step`` updates/steps."""

    step: int
    returns: tuple[float, ...]

    @property
    def mean_return(self) -> float:
        """Mean of the episode returns."""
        return float(np.mean(self.returns))

    @property
    def std_return(self) -> float:
        """Population standard deviation of the episode returns."""
        return float(np.std(self.returns))

    def row(self) -> dict[str, Any]:
        """The CSV row."""
        return {
            "step": self.step,
            "mean_return": repr(self.mean_return),
            "std_return": repr(self.std_return),
            "n_episodes": len(self.returns),
            "returns": json.dumps([float(r) for r in self.returns]),
        }


def evaluate(predict: Predict, env: gym.Env, n_episodes: int, seed: int) -> tuple[float, ...]:
    """Run ``n_episodes`` episodes of ``predict`` on ``env`` and return their returns.

    Episodes end at termination or truncation (the env's ``TimeLimit``), as Gymnasium
    defines them. Episode ``i`` is reset with seed ``seed + i``, so the same policy
    gives the same returns.

    Args:
        predict: Deterministic policy, observation -> action in the env's action scale.
        env: A Gymnasium env with a time limit (``gymnasium.make`` adds one for
            registered ids with ``max_episode_steps``).
        n_episodes: Number of episodes (positive).
        seed: Seed of the first episode's reset.

    Returns:
        One return per episode.

    Raises:
        ValueError: If ``n_episodes`` is not positive or an episode returns NaN/inf.
    """
    if n_episodes <= 0:
        raise ValueError(f"n_episodes must be positive, got {n_episodes}")
    returns = []
    for i in range(n_episodes):
        obs, _ = env.reset(seed=seed + i)
        total, done = 0.0, False
        while not done:
            action = np.asarray(predict(obs), dtype=env.action_space.dtype)
            obs, reward, terminated, truncated, _ = env.step(action)
            total += float(reward)
            done = terminated or truncated
        if not math.isfinite(total):
            raise ValueError(f"episode {i} of the evaluation returned {total}")
        returns.append(total)
    return tuple(returns)


def write_curve(path: str | os.PathLike[str], points: Sequence[CurvePoint]) -> Path:
    """Write a learning-curve CSV atomically; returns its path."""
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=CURVE_FIELDS, lineterminator="\n")
    writer.writeheader()
    for point in points:
        writer.writerow(point.row())
    path = Path(path)
    atomic_write_text(path, out.getvalue())
    return path


def read_curve(path: str | os.PathLike[str]) -> list[CurvePoint]:
    """Read a CSV written by :func:`write_curve`."""
    with open(path, newline="") as f:
        return [
            CurvePoint(step=int(row["step"]), returns=tuple(json.loads(row["returns"])))
            for row in csv.DictReader(f)
        ]


def sidecar_path(curve_path: str | os.PathLike[str]) -> Path:
    """``returns.csv`` -> ``returns.json``: where a curve's provenance is stored."""
    return Path(curve_path).with_suffix(".json")


def write_sidecar(curve_path: str | os.PathLike[str], info: Mapping[str, Any]) -> Path:
    """Write the provenance of a curve (JSON) atomically next to it."""
    return atomic_write_json(sidecar_path(curve_path), info)
