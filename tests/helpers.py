"""What several test modules share: subprocess runs and dataset comparisons.

The installed CLI, a fresh interpreter or a ``baselines`` module is run as a subprocess
against a given Minari root; two datasets are compared array for array. Fixtures live
in ``conftest.py``; this module holds plain functions (``from tests.helpers import``).
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import minari
import numpy as np

from baselines.cli_common import console_script

REPO = Path(__file__).resolve().parents[1]
"""The repository root (``cwd`` of the ``python -m baselines...`` runs)."""

EXE = console_script()
"""The ``pps-explore`` console script of the interpreter that runs the tests."""

EPISODE_META = ("parent_node", "node", "target", "aqr_cost", "aqr_horizon", "status")
"""Per-episode HDF5 attributes PPS writes (its tree), compared by ``assert_same_dataset``."""


def subprocess_env(root: Path | str, **extra: str) -> dict[str, str]:
    """This process's environment with ``MINARI_DATASETS_PATH=root`` and ``extra``."""
    return {**os.environ, "MINARI_DATASETS_PATH": str(root), **extra}


def run(
    argv: Sequence[str], root: Path | str, *, timeout: float = 300, **kwargs: Any
) -> subprocess.CompletedProcess:
    """Run ``argv`` to the end with datasets under ``root``; text stdout/stderr captured."""
    return subprocess.run(
        list(argv),
        capture_output=True,
        text=True,
        timeout=timeout,
        env=subprocess_env(root),
        **kwargs,
    )


def run_cli(args: Sequence[str], root: Path | str, **kwargs: Any) -> subprocess.CompletedProcess:
    """``pps-explore *args``, as a user types it."""
    return run([EXE, *args], root, **kwargs)


def run_python(code: str, root: Path | str, **kwargs: Any) -> subprocess.CompletedProcess:
    """``python -c code`` in a fresh interpreter (nothing imported or cached from the tests)."""
    return run([sys.executable, "-c", code], root, **kwargs)


def run_module(
    module: str, args: Sequence[str], root: Path | str, **kwargs: Any
) -> subprocess.CompletedProcess:
    """``python -m module *args`` from the repository root."""
    kwargs.setdefault("cwd", REPO)
    return run([sys.executable, "-m", module, *args], root, **kwargs)


def popen(argv: Sequence[str], root: Path | str, **kwargs: Any) -> subprocess.Popen:
    """Start ``argv`` with datasets under ``root`` (for tests that signal or kill it)."""
    return subprocess.Popen(list(argv), env=subprocess_env(root), **kwargs)


def assert_same_dataset(id_a: str, id_b: str) -> int:
    """Assert two datasets are equal array for array; return the episodes compared.

    Compares every array of every episode, the PPS metadata (coverage, tree size,
    planner counters, config, seed) and the tree attributes of three episodes.
    """
    a, b = minari.load_dataset(id_a), minari.load_dataset(id_b)
    assert a.total_steps == b.total_steps and a.total_episodes == b.total_episodes
    for key in ("coverage", "tree_nodes", "planner_stats", "pps_config", "seed"):
        assert a.storage.metadata[key] == b.storage.metadata[key], key
    n = 0
    for ea, eb in zip(a.iterate_episodes(), b.iterate_episodes(), strict=True):
        for name in ("observations", "actions", "rewards", "terminations", "truncations"):
            np.testing.assert_array_equal(getattr(ea, name), getattr(eb, name), err_msg=name)
        np.testing.assert_array_equal(ea.infos["state"], eb.infos["state"])
        n += 1
    with _h5(a) as fa, _h5(b) as fb:
        for i in (0, n // 2, n - 1):
            for key in EPISODE_META:
                va, vb = fa[f"episode_{i}"].attrs[key], fb[f"episode_{i}"].attrs[key]
                np.testing.assert_array_equal(va, vb, err_msg=f"episode {i} {key}")
    return n


def _h5(dataset: minari.MinariDataset):
    import h5py

    return h5py.File(os.path.join(dataset.storage.data_path, "main_data.hdf5"), "r")


def interrupt_after(n_extensions: int, signum: int) -> Callable[[Any], None]:
    """A progress callback that sends ``signum`` to this process at extension ``n``."""
    seen = [0]

    def progress(ext: Any) -> None:
        seen[0] += 1
        if seen[0] == n_extensions:
            os.kill(os.getpid(), signum)

    return progress


def write_pendulum_dataset(
    dataset_id: str,
    lengths: Sequence[int],
    terminated: Sequence[int],
    *,
    seed: int,
    constant_reward: float | None = None,
    description: str = "synthetic episodes that terminate and are truncated",
    metadata: dict[str, object] | None = None,
) -> minari.MinariDataset:
    """A synthetic Pendulum-v1 dataset whose episodes end in both ways.

    Episode ``i`` has ``lengths[i]`` random transitions (observations in [-1, 1],
    actions in Pendulum's [-2, 2], normal rewards or ``constant_reward``) and ends in a
    termination when ``i`` is in ``terminated``, else in a truncation. ``metadata`` goes
    into the dataset's metadata (``write_dataset``'s).
    """
    import gymnasium as gym

    from pps_explore import Episode, write_dataset

    rng = np.random.default_rng(seed)
    episodes = []
    for i, length in enumerate(lengths):
        observations = rng.uniform(-1, 1, (length + 1, 3)).astype(np.float32)
        actions = rng.uniform(-2, 2, (length, 1)).astype(np.float32)
        rewards = (
            rng.normal(size=length) if constant_reward is None else np.full(length, constant_reward)
        )
        terminations = np.zeros(length, dtype=bool)
        truncations = np.zeros(length, dtype=bool)
        (terminations if i in terminated else truncations)[-1] = True
        episodes.append(Episode(observations, actions, rewards, terminations, truncations))
    return write_dataset(
        dataset_id,
        episodes,
        env=gym.make("Pendulum-v1"),
        algorithm_name="synthetic",
        author="tests",
        author_email="tests@example.com",
        code_permalink="https://example.com",
        description=description,
        metadata=metadata,
    )
