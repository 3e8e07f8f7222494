"""Minari storage overhead per episode: Minari's HDF5 and Arrow writers vs pps-explore's.

PPS datasets have one episode per tree extension, so a 10^5-transition dataset has
10^4 episodes at horizon 10. This measures, for synthetic Acrobot-shaped episodes
(4-D float64 observations and infos["state"], 1-D float32 actions):

- write time and on-disk size with ``minari.create_dataset_from_buffers`` (HDF5 and Arrow);
- the same with :func:`pps_explore.data.writer.write_dataset` (Minari's HDF5 layout,
  written with h5py directly);
- the time to read every episode back with ``minari.load_dataset(...).iterate_episodes()``.

Usage: ``python -m baselines.bench_storage [--out baselines/results/storage.md]``.
Each configuration runs in this process once (the slow ones take minutes).
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from baselines.env_vars import env_vars_set

CASES = [  # (writer, episodes, steps per episode)
    ("pps-hdf5", 10_000, 10),
    ("pps-hdf5", 5_000, 20),
    ("pps-hdf5", 100_000, 10),
    ("minari-hdf5", 10_000, 10),
    ("minari-hdf5", 5_000, 20),
    ("minari-arrow", 1_000, 10),
    ("minari-arrow", 3_000, 10),
    # ("minari-arrow", 10_000, 10) was stopped after 25 minutes (2026-12-12): Arrow's
    # per-episode cost grows with the number of episodes already written.
]


def _episodes(n: int, h: int, rng: np.random.Generator):
    from pps_explore.data.writer import Episode

    for _ in range(n):
        obs = rng.normal(size=(h + 1, 4))
        trunc = np.zeros(h, dtype=bool)
        trunc[-1] = True
        yield Episode(
            observations=obs,
            actions=rng.uniform(-1, 1, (h, 1)).astype(np.float32),
            rewards=np.zeros(h),
            terminations=np.zeros(h, dtype=bool),
            truncations=trunc,
            infos={"state": obs.copy()},
        )


def _size(path: Path) -> int:
    return sum(f.stat().st_size for f in path.rglob("*") if f.is_file())


def run_case(writer: str, n: int, h: int) -> dict:
    """Write one dataset in a fresh Minari root and measure it.

    The root is a temporary directory, removed after; ``MINARI_DATASETS_PATH`` points at
    it during the case and is put back as it was after.
    """
    with (
        tempfile.TemporaryDirectory(prefix="pps-bench-") as tmp,
        env_vars_set({"MINARI_DATASETS_PATH": tmp}),
    ):
        return _measure_case(writer, n, h, Path(tmp))


def _measure_case(writer: str, n: int, h: int, root: Path) -> dict:
    """:func:`run_case` in the Minari root ``root`` (``MINARI_DATASETS_PATH`` is set)."""
    import gymnasium as gym
    import minari
    from minari.data_collector.episode_buffer import EpisodeBuffer

    import pps_explore  # noqa: F401 - registers the env
    from pps_explore.data.writer import write_dataset

    env = gym.make("pps_explore/Acrobot-cont-v0")
    rng = np.random.default_rng(0)
    eps = list(_episodes(n, h, rng))
    dataset_id = f"bench/{writer}-v0"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        meta = dict.fromkeys(
            ("algorithm_name", "author", "author_email", "code_permalink", "description"), "bench"
        )
        start = time.perf_counter()
        if writer == "pps-hdf5":
            write_dataset(dataset_id, eps, env=env, **meta)
        else:
            buffers = [
                EpisodeBuffer(
                    id=i,
                    observations=e.observations,
                    actions=e.actions,
                    rewards=e.rewards,
                    terminations=e.terminations,
                    truncations=e.truncations,
                    infos=dict(e.infos),
                )
                for i, e in enumerate(eps)
            ]
            minari.create_dataset_from_buffers(
                dataset_id,
                buffers,
                env=env,
                data_format=writer.split("-")[1],
                **meta,
            )
        write_s = time.perf_counter() - start
        start = time.perf_counter()
        steps = sum(len(ep.actions) for ep in minari.load_dataset(dataset_id).iterate_episodes())
        read_s = time.perf_counter() - start
    assert steps == n * h
    arrays = sum(
        e.observations.nbytes
        + e.actions.nbytes
        + e.rewards.nbytes
        + e.terminations.nbytes
        + e.truncations.nbytes
        + e.infos["state"].nbytes
        for e in eps
    )
    size = _size(root)
    return {
        "writer": writer,
        "episodes": n,
        "steps": h,
        "transitions": n * h,
        "write_s": write_s,
        "episodes_per_s": n / write_s,
        "read_s": read_s,
        "size_mb": size / 1e6,
        "arrays_mb": arrays / 1e6,
        "ratio": size / arrays,
    }


def main() -> None:
    """Run all cases and write a Markdown table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="baselines/results/storage.md")
    args = parser.parse_args()
    rows = []
    for case in CASES:
        row = run_case(*case)
        rows.append(row)
        print(row, flush=True)
    lines = [
        "# Minari storage overhead per episode",
        "",
        f"`python -m baselines.bench_storage` on {platform.node()} "
        f"({os.cpu_count()} cores), {time.strftime('%Y-%m-%d')}. One run per row.",
        "Episodes of Acrobot shape (4-D float64 observations and infos['state'], float32 actions).",
        "",
        "| writer | episodes | steps/episode | transitions | write (s) | episodes/s | read all (s) "
        "| size (MB) | arrays (MB) | size / arrays |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['writer']} | {r['episodes']} | {r['steps']} | {r['transitions']} | "
            f"{r['write_s']:.2f} | {r['episodes_per_s']:.0f} | {r['read_s']:.2f} | "
            f"{r['size_mb']:.1f} | {r['arrays_mb']:.1f} | {r['ratio']:.1f} |"
        )
    Path(args.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
