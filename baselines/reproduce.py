r"""One command for the paper's evaluation grid: datasets, coverage, learning curves, figures.

Usage::

    python -m baselines.reproduce --preset {smoke,quick,paper} [--executor local|ray]
        [--workers N] [--ray-address ADDR] [--envs ENV ...] [--seeds S ...]
        [--stage {collect,offline,all}] [--out-dir DIR] [--no-figures] [--describe]
        [--machine-speed X]

The grid follows the paper's protocol (sections "Experimental Evaluation" and "Results"):

- **collect** cells ``(env, collector, seed)``: ``pps`` is
  :class:`pps_explore.PlannerExplorer` with ``default_config(env_id, seed=seed)``;
  ``ddpg`` and ``sac`` are Stable-Baselines3 trained online by
  :func:`baselines.collect.collect`, which records every transition they saw and their
  "direct" learning curve. Only on request (``--collectors``): ``pps-ra`` is ``pps``
  with ``sampler="reward-adaptive"``, and ``ddpg-sb2`` is DDPG with the defaults of
  Stable Baselines v2, the library the paper used
  (:data:`baselines.collect.SB2_DDPG_KWARGS`). Each cell
  writes the Minari dataset ``repro-<preset>/<env-slug>/<collector>-s<seed>-v0`` (e.g.
  ``repro-quick/acrobot-cont/sac-s2-v0``) and ``<out>/cells/collect/<env>/<collector>-s<seed>.json``
  (coverage, steps, episodes, wall time, dataset id, and for the SB3 collectors the direct
  curve ``<out>/curves/<env>/<collector>-s<seed>--direct.csv``).
- **offline** cells ``(env, dataset collector, seed, learner)``: SAC trained on the fixed
  dataset by :func:`baselines.offline.train_offline` (the paper's SAC(D_DDPG), SAC(D_SAC)
  and PPS), curve ``<out>/curves/<env>/<collector>-s<seed>--<learner>.csv`` plus its
  ``.json`` sidecar.

Presets (:data:`PRESETS`; ``--describe`` prints them with their estimated cost):

- ``paper``: the paper. DoubleIntegrator, PlanarArm, Acrobot-cont, MountainCar-cont;
  seeds 0-9; 10^5 transitions per (env, collector) for pps, ddpg, sac (SB3 defaults:
  256x256 SAC, 400x300 DDPG); offline ``d3rlpy-sac`` (256x256, tanh, batch 256, entropy
  0.1) for 2*10^5 updates on each dataset; direct DDPG/SAC curves over their 10^5 online
  steps; evaluation every 5,000 steps, 1 episode; coverage of every dataset. 80 SB3 cells
  (~24 min each), 120 offline cells (~42 min each), 40 PPS cells: about 7,000
  worker-minutes (~117 worker-hours: ~2.4 days with 2 workers, ~7.3 h with 16).
- ``quick``: under 2 hours here with ``--workers 2``. All 4 envs, seeds 0-2, 10^4
  collected transitions, 5,000 offline updates (``d3rlpy-sac`` at the paper's network
  size), evaluation every 1,000 steps, 1 episode. 24 SB3 cells (~2.6 min each), 36
  offline cells (~1.2 min each), 12 PPS cells: about 110 worker-minutes, ~55 minutes
  with 2 workers (it ran 59.8 minutes, sharing the machine with a test run for part of
  the time).
- ``smoke``: minutes (the test runs it). DoubleIntegrator, seed 0, 300 collected
  transitions, 200 offline updates, evaluation every 100 steps, tiny 16x16 networks (SB3
  batch 32, ``learning_starts`` 50; offline batch 32). Measured here: ~30 s with 2
  workers, most of it process start-up and imports.

The estimates (:func:`estimate`) use what was measured on this 2-core machine: SB3
collectors ~70 env steps/s (one gradient step per env step; 63.7-76.6 in the quick
preset's 24 cells, 68.1 and 72.6 in two paper-scale cells, with set-up and evaluations,
two at a time), offline learners ~80 updates/s at 256x256 and batch 256 (83-87 measured
in paper-scale cells, two at a time), PPS ~4,000 steps/s, an evaluation step costs the
env step plus ~0.4 ms for the policy, and each cell ~10 s of set-up (loading, dataset
write). That machine ran one thread's float32 GEMM at 158.8 GFLOP/s; on another, every
estimate (the progress lines', ``--describe``'s) is divided by :func:`machine_speed`, the
ratio of its GEMM rate to that one (a rough guide), and ``run.json`` records the ratio
under ``machine.speed``. With ``--executor ray`` the cells run on the cluster's machines
and the estimates are the reference machine's. ``--machine-speed X`` sets the ratio
instead of measuring it (a cluster whose speed is known; ``1`` for the reference rates,
as the smoke test does so that its estimate does not depend on the machine it runs on);
``run.json`` then records ``machine.speed_given``. It changes the estimates only.

When the quick preset was set, offline learners ran ~50 updates/s (d3rlpy's own batch
sampler, before :class:`baselines.offline.TransitionTable`), and the suggested 10^4
collected steps *and* 10^4 offline updates would have cost ~243 worker-minutes, over the
200 budget; so quick trains 5,000 offline updates, and its committed results are of that
setting.

Why one evaluation episode: the paper envs start every episode in one fixed state, and
the evaluated policy is deterministic (SB3 ``predict(deterministic=True)``, d3rlpy's
mean action), so every episode of one evaluation returns the same value. Checked on all
four envs: five resets with seeds 0-4 give the same initial observation, and a fixed
random tanh network returned one value five times on each (DoubleIntegrator 16.918...,
PlanarArm 26.585..., Acrobot-cont 0.0, MountainCar-cont -0.4654...).

Resuming: every cell's output is written atomically (temporary file, then
``os.replace``), and a cell is finished when its file exists (collect: its JSON and, for
``ddpg``/``sac``, its direct curve; offline: its curve CSV). A rerun skips finished
cells ("N of M cells already finished, skipped"); ``--describe`` with ``--preset`` (and
the same ``--envs``, ``--seeds``, ``--collectors``, ``--stage``) says beforehand what is
finished and what the rest would cost (:func:`describe_progress`). Progress: each stage
prints its cell count and estimated wall time (:func:`schedule_seconds` of the rates
below), each cell a line when it starts (with its estimate) and one when it is done
(with its wall time), and every ``--progress-every`` minutes (default 10; 0: never) each
running cell a line on how far it is: its phase, its steps done, the time left at its
pace and its last evaluation's return (:mod:`baselines.cell_progress`; the workers
report in ``<out>/.progress/``). A collect cell that runs always replaces its dataset
(``overwrite=True``), so a half-finished earlier attempt does not block it. An offline
cell whose dataset is not in the local Minari root (a fresh machine: datasets live in
``MINARI_DATASETS_PATH``, not in the repository) or has another size re-runs its collect
cell first. That gives the same dataset: collection is deterministic for a seed (PPS is
bit-deterministic; SB3 on the CPU with one torch thread is deterministic, as the collect
tests check). ``<out>/preset.json`` records the configuration; an out dir that holds
another configuration of the preset is refused (``--envs``/``--seeds`` may differ: they
only add cells).

Executors: ``local`` runs the cells in a ``ProcessPoolExecutor`` (spawn context; each
worker sets ``torch.set_num_threads(1)`` and OMP/MKL/OpenBLAS to one thread). ``ray`` runs
the same cell function as Ray tasks (one CPU each) on an existing cluster,
``ray.init(address=--ray-address)`` (default ``auto``); ``pip install -e '.[ray]'``. The
workers need this repository and its environment at the same path as the driver, and the
out dir and the Minari root on a shared filesystem (the driver passes
``MINARI_DATASETS_PATH`` and ``PYTHONPATH`` to the tasks). Cells run longest first,
collect before offline. A failing cell is reported in one line (its traceback goes to
``<out>/errors/``) and the others go on; the exit status is then 1.

Outputs, recomputed after every run from all cell files under the out dir (earlier runs
with other ``--envs``/``--seeds`` included): ``coverage.csv``,
``coverage.md`` (Table 1: median (IQR) over seeds, beside the paper's numbers),
``returns.csv`` (every learning curve point; ``kind`` ``direct`` or ``indirect``),
``run.json`` (preset, machine, wall time per stage, cells done/skipped/failed/busy, and a
summary of each earlier invocation in ``earlier_runs``) and the
figures of :mod:`baselines.plots` (``learning_curves.png``, ``coverage_heatmap.png``, PPS
trees); a figure that cannot be drawn is a warning, not a failure. Invocations into one
out dir with other ``--envs``/``--seeds`` can run side by side: each writes these outputs
under a lock on the out dir (``.outputs.lock``), so none is lost from ``earlier_runs``.
Each cell is locked while it runs (``<out>/.locks/``): an invocation whose selection
overlaps a running one's leaves the cells that one holds, and the offline cells on
their datasets, to it (``busy``; exit status 1, as the selection did not finish here),
and skips a cell that one finished meanwhile. Ctrl-C or SIGTERM (``kill PID``; a grid
started by ``nohup ... &`` in a script ignores SIGINT) stops the grid and terminates the
workers of its running cells; finished cells are kept (exit status 130 or 143).
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import dataclasses
import functools
import importlib.util
import io
import json
import logging
import math
import os
import platform
import re
import signal
import statistics
import sys
import threading
import time
import traceback
from collections.abc import Callable, Collection, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import IO, Any

from baselines.atomic import atomic_write_text
from baselines.cell_progress import (
    PROGRESS_DIR,
    ProgressWriter,
    minutes_text,
    progress_line,
    read_progress,
)
from baselines.cli_common import (
    OneLineParser,
    fail,
    non_negative_float,
    non_negative_int,
    positive_float,
    positive_int,
)
from baselines.plots import FEW_SEEDS, few_seeds_label, row_return
from baselines.torch_threads import torch_on_threads
from pps_explore.provenance import machine_info, package_versions, source_info

__all__ = [
    "ALL_COLLECTORS",
    "COLLECTORS",
    "ENVS",
    "PAPER_TABLE1",
    "PPS_SAMPLERS",
    "SB3_COLLECTORS",
    "PRESETS",
    "Cell",
    "Estimate",
    "Preset",
    "build_parser",
    "collect_cells",
    "describe_progress",
    "estimate",
    "main",
    "offline_cells",
    "run_cell",
    "write_outputs",
]

PROG = "python -m baselines.reproduce"
RESULTS_DIR = Path(__file__).resolve().parent / "results"
REPO_ROOT = Path(__file__).resolve().parent.parent

ENVS = ("DoubleIntegrator", "PlanarArm", "Acrobot-cont", "MountainCar-cont")
"""The paper envs (aliases of :data:`pps_explore.ALIASES`), in the paper's order."""
ENV_TITLES = {
    "DoubleIntegrator": "1D Double Integrator",
    "PlanarArm": "2-Link Planar Arm",
    "Acrobot-cont": "Acrobot",
    "MountainCar-cont": "Mountain Car",
}
EPISODE_STEPS = {
    "DoubleIntegrator": 200,
    "PlanarArm": 200,
    "Acrobot-cont": 500,
    "MountainCar-cont": 999,
    "InvertedPendulum-v5": 1000,
    "Reacher-v5": 50,
}
"""``max_episode_steps`` of each env (an evaluation episode's length at most)."""
COLLECTORS = ("pps", "ddpg", "sac")
"""The paper's collectors: what the presets run."""
PPS_SAMPLERS = {"pps": "uniform", "pps-ra": "reward-adaptive"}
"""The PPS collectors and the target sampler of each (all else is ``default_config``)."""
SB3_COLLECTORS: dict[str, tuple[str, bool]] = {
    "ddpg": ("ddpg", False),
    "sac": ("sac", False),
    "ddpg-sb2": ("ddpg", True),
}
"""The SB3 collectors: ``(algorithm, with Stable Baselines v2's defaults)``. Those defaults
(``baselines.collect.SB2_DDPG_*``) are set over the preset's collector settings."""
ALL_COLLECTORS = (*COLLECTORS, "pps-ra", "ddpg-sb2")
"""What ``--collectors`` accepts: the paper's, ``pps-ra`` (the reward-adaptive sampler)
and ``ddpg-sb2`` (DDPG with Stable Baselines v2's defaults)."""
TABLE_COLUMNS = ("ddpg", "sac", "pps")
COLLECTOR_TITLES = {
    "ddpg": "DDPG",
    "sac": "SAC",
    "pps": "PPS",
    "pps-ra": "PPS-RA",
    "ddpg-sb2": "DDPG-SB2",
}
INDIRECT_METHODS = {
    "ddpg": "SAC(D_DDPG)",
    "sac": "SAC(D_SAC)",
    "pps": "PPS",
    "pps-ra": "PPS-RA",
    "ddpg-sb2": "SAC(D_DDPG-SB2)",
}
PAPER_TABLE1: dict[str, dict[str, tuple[float, float]]] = {
    "DoubleIntegrator": {"ddpg": (22.5, 2.4), "sac": (18.9, 4.8), "pps": (93.7, 1.0)},
    "PlanarArm": {"ddpg": (32.1, 3.0), "sac": (9.3, 2.0), "pps": (84.6, 0.5)},
    "Acrobot-cont": {"ddpg": (0.1, 0.5), "sac": (1.8, 3.4), "pps": (15.0, 0.3)},
    "MountainCar-cont": {"ddpg": (52.5, 8.9), "sac": (16.1, 3.9), "pps": (54.4, 1.5)},
}
"""The paper's Table 1: coverage (%) median and IQR over 10 seeds of 10^5 transitions."""
STAGES = ("collect", "offline", "all")
EXECUTORS = ("local", "ray")
THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")

COVERAGE_FIELDS = (
    "env",
    "collector",
    "seed",
    "steps",
    "coverage",
    "episodes",
    "wall_s",
    "dataset_id",
)
RETURNS_FIELDS = (
    "env",
    "method",
    "kind",
    "learner",
    "dataset_collector",
    "seed",
    "step",
    "mean_return",
    "returns",
)

# Measured on this 2-core machine (see the module docstring); only for estimates and order.
SB3_STEPS_PER_S = 70.0  # 37.5 until 2026-12-15: paper cells under an unrecorded load
OFFLINE_UPDATES_PER_S = 80.0
PPS_STEPS_PER_S = 4000.0
EVAL_POLICY_S = 4e-4
ENV_STEP_S = {
    "DoubleIntegrator": 2e-4,
    "PlanarArm": 2e-3,
    "Acrobot-cont": 2.5e-4,
    "MountainCar-cont": 1.2e-4,
}
CELL_SETUP_S = 10.0
REFERENCE_GEMM_GFLOPS = 158.8
"""Single-thread float32 GEMM rate of the machine the rates above were measured on
(``baselines/results/throughput.md``, 2026-12-15): :func:`machine_speed` divides by it."""


# --------------------------------------------------------------------------- presets


@dataclass(frozen=True)
class Preset:
    """One configuration of the grid.

    Attributes:
        name: ``smoke``, ``quick`` or ``paper`` (also the dataset namespace
            ``repro-<name>`` and the default out dir).
        summary: One line for ``--help``.
        envs: Env aliases.
        seeds: Seeds; each seeds the collector and the offline learner of its cells.
        collect_steps: Transitions collected per (env, collector, seed).
        offline_steps: Offline learning steps per dataset.
        eval_every: Steps between evaluations, for direct and offline curves.
        eval_episodes: Episodes per evaluation.
        collectors: Collectors (``pps``, ``ddpg``, ``sac``).
        learners: Offline learners (:data:`baselines.offline.LEARNERS`).
        offline_hidden: Hidden layers of the offline actor and critics.
        offline_batch_size: Offline batch size.
        collector_net: SB3 ``net_arch`` of the online collectors; ``None`` keeps SB3's
            defaults.
        collector_kwargs: Further SB3 constructor arguments, as ``(name, value)`` pairs.
    """

    name: str
    summary: str
    envs: tuple[str, ...]
    seeds: tuple[int, ...]
    collect_steps: int
    offline_steps: int
    eval_every: int
    eval_episodes: int = 1
    collectors: tuple[str, ...] = COLLECTORS
    learners: tuple[str, ...] = ("d3rlpy-sac",)
    offline_hidden: tuple[int, ...] = (256, 256)
    offline_batch_size: int = 256
    collector_net: tuple[int, ...] | None = None
    collector_kwargs: tuple[tuple[str, Any], ...] = ()

    def config(self) -> dict[str, Any]:
        """What the results depend on besides the grid's axes (envs, seeds, collectors)."""
        data = dataclasses.asdict(self)
        for key in NOT_CONFIG:
            data.pop(key)
        return json.loads(json.dumps(data))

    def policy_kwargs(self) -> dict[str, Any] | None:
        """SB3 ``policy_kwargs`` of the online collectors."""
        return None if self.collector_net is None else {"net_arch": list(self.collector_net)}

    def algo_kwargs(self) -> dict[str, Any]:
        """SB3 constructor arguments of the online collectors."""
        return dict(self.collector_kwargs)


NOT_CONFIG = ("summary", "envs", "seeds", "collectors")
"""Preset fields outside :meth:`Preset.config`: the grid's axes (an invocation selects
among them) and the description. ``preset.json`` files written before ``--collectors``
selected among the collectors also hold ``collectors``; that is not a difference
(:func:`_config_differences`)."""


PRESETS: dict[str, Preset] = {
    "smoke": Preset(
        name="smoke",
        summary="minutes: DoubleIntegrator, 1 seed, 300 steps, 200 updates, tiny networks",
        envs=("DoubleIntegrator",),
        seeds=(0,),
        collect_steps=300,
        offline_steps=200,
        eval_every=100,
        offline_hidden=(16, 16),
        offline_batch_size=32,
        collector_net=(16, 16),
        collector_kwargs=(("batch_size", 32), ("learning_starts", 50)),
    ),
    "quick": Preset(
        name="quick",
        summary="<2 h with 2 workers: 4 envs, 3 seeds, 1e4 steps, 5e3 offline updates",
        envs=ENVS,
        seeds=(0, 1, 2),
        collect_steps=10_000,
        offline_steps=5_000,
        eval_every=1_000,
    ),
    "mujoco": Preset(
        name="mujoco",
        summary="beyond the paper: InvertedPendulum-v5 and Reacher-v5 (MuJoCo adapter), "
        "PPS vs SB3 SAC, 3 seeds, 1e4 steps, 5e3 offline updates, 5 eval episodes",
        envs=("InvertedPendulum-v5", "Reacher-v5"),
        seeds=(0, 1, 2),
        collect_steps=10_000,
        offline_steps=5_000,
        eval_every=1_000,
        eval_episodes=5,
        collectors=("pps", "sac"),
    ),
    "paper": Preset(
        name="paper",
        summary="the paper: 4 envs, 10 seeds, 1e5 steps, 2e5 offline updates, eval every 5e3",
        envs=ENVS,
        seeds=tuple(range(10)),
        collect_steps=100_000,
        offline_steps=200_000,
        eval_every=5_000,
    ),
}


# --------------------------------------------------------------------------- cells


@dataclass(frozen=True)
class Cell:
    """One unit of work.

    Attributes:
        stage: ``"collect"`` or ``"offline"``.
        env: Env alias.
        collector: Collector of the dataset (one of :data:`ALL_COLLECTORS`).
        seed: Seed.
        learner: Offline learner (offline cells only).
    """

    stage: str
    env: str
    collector: str
    seed: int
    learner: str = ""

    @property
    def name(self) -> str:
        """``<collector>-s<seed>`` (collect) or ``<collector>-s<seed>--<learner>``."""
        base = f"{self.collector}-s{self.seed}"
        return f"{base}--{self.learner}" if self.stage == "offline" else base

    @property
    def label(self) -> str:
        """``collect DoubleIntegrator/sac-s0``: how progress and errors name the cell."""
        return f"{self.stage} {self.env}/{self.name}"

    def collect_cell(self) -> Cell:
        """The collect cell that makes this cell's dataset."""
        return Cell("collect", self.env, self.collector, self.seed)


def collect_cells(preset: Preset) -> list[Cell]:
    """The collect cells of ``preset``, env by env."""
    return [
        Cell("collect", env, collector, seed)
        for env in preset.envs
        for collector in preset.collectors
        for seed in preset.seeds
    ]


def offline_cells(preset: Preset) -> list[Cell]:
    """The offline cells of ``preset``, env by env."""
    return [
        Cell("offline", env, collector, seed, learner)
        for env in preset.envs
        for collector in preset.collectors
        for seed in preset.seeds
        for learner in preset.learners
    ]


def env_slug(env: str) -> str:
    """``Acrobot-cont`` -> ``acrobot-cont`` (the env part of the default dataset ids)."""
    name = env.lower()
    return re.sub(r"[^a-z0-9_-]+", "-", name)


def dataset_id(preset: Preset, env: str, collector: str, seed: int) -> str:
    """``repro-<preset>/<env-slug>/<collector>-s<seed>-v0``."""
    return f"repro-{preset.name}/{env_slug(env)}/{collector}-s{seed}-v0"


def collect_json_path(out: Path, cell: Cell) -> Path:
    """``<out>/cells/collect/<env>/<collector>-s<seed>.json``."""
    return out / "cells" / "collect" / cell.env / f"{cell.collector}-s{cell.seed}.json"


def direct_curve_path(out: Path, cell: Cell) -> Path:
    """``<out>/curves/<env>/<collector>-s<seed>--direct.csv`` (online ddpg/sac)."""
    return out / "curves" / cell.env / f"{cell.collector}-s{cell.seed}--direct.csv"


def offline_curve_path(out: Path, cell: Cell) -> Path:
    """``<out>/curves/<env>/<collector>-s<seed>--<learner>.csv``."""
    return out / "curves" / cell.env / f"{cell.name}.csv"


def error_path(out: Path, cell: Cell) -> Path:
    """Where a failed cell's traceback goes."""
    return out / "errors" / cell.stage / cell.env / f"{cell.name}.txt"


def progress_path(out: Path, cell: Cell) -> Path:
    """Where a running cell's worker reports its progress (:mod:`baselines.cell_progress`)."""
    return out / PROGRESS_DIR / cell.stage / cell.env / f"{cell.name}.json"


def is_finished(out: Path, cell: Cell) -> bool:
    """Whether the cell's output files exist (they are written atomically)."""
    if cell.stage == "offline":
        return offline_curve_path(out, cell).is_file()
    path = collect_json_path(out, cell)
    if not path.is_file():
        return False
    return cell.collector in PPS_SAMPLERS or direct_curve_path(out, cell).is_file()


# --------------------------------------------------------------------------- estimates


@dataclass(frozen=True)
class Estimate:
    """Estimated cost of a preset (see the module docstring for the rates).

    Attributes:
        cells: Number of cells per stage.
        worker_s: Worker-seconds per stage.
    """

    cells: dict[str, int]
    worker_s: dict[str, float]

    @property
    def worker_minutes(self) -> float:
        """Total worker-minutes."""
        return sum(self.worker_s.values()) / 60.0

    def wall_minutes(self, workers: int) -> float:
        """A lower bound of the wall time with ``workers`` parallel workers."""
        return self.worker_minutes / max(1, workers)


def _n_evals(steps: int, every: int) -> int:
    return len(range(every, steps, every)) + 2  # step 0, every K, the last step


def cell_seconds(preset: Preset, cell: Cell, speed: float = 1.0) -> float:
    """Estimated seconds of one cell (for the estimate and the longest-first order).

    ``speed`` is the machine's speed relative to the one the rates were measured on
    (:func:`machine_speed`); the estimate is divided by it.
    """
    return _reference_cell_seconds(preset, cell) / speed


def _reference_cell_seconds(preset: Preset, cell: Cell) -> float:
    eval_step = ENV_STEP_S.get(cell.env, 5e-4) + EVAL_POLICY_S
    episode = EPISODE_STEPS.get(cell.env, 1000) * preset.eval_episodes * eval_step
    if cell.stage == "offline":
        work = preset.offline_steps / OFFLINE_UPDATES_PER_S
        return CELL_SETUP_S + work + _n_evals(preset.offline_steps, preset.eval_every) * episode
    if cell.collector in PPS_SAMPLERS:
        return CELL_SETUP_S + preset.collect_steps / PPS_STEPS_PER_S
    work = preset.collect_steps / SB3_STEPS_PER_S
    return CELL_SETUP_S + work + _n_evals(preset.collect_steps, preset.eval_every) * episode


def estimate(preset: Preset, speed: float = 1.0) -> Estimate:
    """Worker-seconds of every stage of ``preset``, at the measured rates over ``speed``.

    The rates are for the paper's network sizes; the smoke preset's tiny networks run
    faster than estimated. ``speed``: see :func:`machine_speed`.
    """
    cells = {"collect_pps": 0, "collect_sb3": 0, "offline": 0}
    secs = dict.fromkeys(cells, 0.0)
    for cell in collect_cells(preset) + offline_cells(preset):
        key = (
            "offline"
            if cell.stage == "offline"
            else ("collect_pps" if cell.collector in PPS_SAMPLERS else "collect_sb3")
        )
        cells[key] += 1
        secs[key] += cell_seconds(preset, cell, speed)
    return Estimate(cells=cells, worker_s=secs)


def schedule_seconds(seconds: Sequence[float], workers: int) -> float:
    """Estimated wall time of cells of ``seconds`` each, longest first on ``workers``.

    Each cell starts on the worker that frees up first, as :func:`run_cells` runs them;
    unlike :meth:`Estimate.wall_minutes` this counts the last, partly idle round.
    """
    loads = [0.0] * max(1, workers)
    for secs in sorted(seconds, reverse=True):
        loads[loads.index(min(loads))] += secs
    return max(loads)


@functools.cache
def machine_speed() -> float:
    """This machine's single-thread speed relative to the one the rates were measured on.

    The ratio of one thread's float32 GEMM rate (:func:`baselines.bench_throughput.
    gemm_gflops`, the median of three 0.1 s runs) to :data:`REFERENCE_GEMM_GFLOPS`,
    clipped to [0.05, 20]; measured once per process, as things stand (cells already
    running beside it count). A rough guide: the cells are small-network updates with
    Python around them, and their time follows the GEMM rate only loosely. On 2026-12-16
    one machine read 0.35 to 0.56 in five idle runs (``baselines/results/machine_speed/``),
    while its DDPG and SAC collect cells on the double integrator ran 3.1 and 3.4 times
    as long as the reference machine's (sharing it with test runs for part of the time;
    docs/reproduction.md).
    """
    from baselines.bench_throughput import gemm_gflops

    with torch_on_threads(1):
        gflops = statistics.median(gemm_gflops(seconds=0.1) for _ in range(3))
    return min(max(gflops / REFERENCE_GEMM_GFLOPS, 0.05), 20.0)


def _rates_note(speed: float, given: bool = False) -> str:
    """How an estimate was made, for the progress and ``--describe`` lines.

    ``given``: ``speed`` came from ``--machine-speed`` rather than :func:`machine_speed`.
    """
    if speed == 1.0:
        return "at the reference machine's measured rates"
    source = "--machine-speed" if given else "this machine's speed"
    return f"at the reference machine's measured rates x{speed:.2f} ({source})"


def describe(preset: Preset, speed: float = 1.0, speed_given: bool = False) -> str:
    """The preset's settings and estimated cost, for ``--describe``.

    ``speed`` is this machine's (:func:`machine_speed`, or ``--machine-speed`` where
    ``speed_given``); the estimates divide by it.
    """
    est = estimate(preset, speed)
    lines = [f"preset {preset.name}: {preset.summary}"]
    for key, value in dataclasses.asdict(preset).items():
        if key not in ("name", "summary"):
            lines.append(f"  {key:20s} {value}")
    for key, n in est.cells.items():
        if n:
            each = est.worker_s[key] / n / 60.0
            lines.append(f"  {key:20s} {n} cells, ~{each:.1f} min each")
    lines.append(
        f"  estimate             ~{est.worker_minutes:,.0f} worker-minutes "
        f"(~{est.wall_minutes(2):,.0f} min with 2 workers), "
        f"{_rates_note(speed, speed_given)}"
    )
    return "\n".join(lines)


def describe_progress(
    preset: Preset,
    out: Path,
    stage: str,
    workers: int,
    speed: float = 1.0,
    speed_given: bool = False,
) -> str:
    """What a run of ``preset`` (its envs, seeds, collectors) would still do in ``out``.

    Per stage: the cells already finished and those to run, with their estimated
    worker-minutes; for the offline stage also the datasets that are not in the local
    Minari root, which it re-collects first (collection is deterministic). The wall time
    is :func:`schedule_seconds` of each stage on ``workers``, the stages one after the
    other, as :func:`main` runs them. Reads ``out`` and the Minari root; writes nothing.

    Args:
        preset: The preset with the grid's axes as selected (``--envs`` etc.).
        out: The results directory.
        stage: ``collect``, ``offline`` or ``all``.
        workers: Cells at once.
        speed: This machine's speed (:func:`machine_speed`); the estimates divide by it.
        speed_given: ``speed`` came from ``--machine-speed`` (said so in the last line).
    """
    lines = [f"progress in {out} (stage {stage}, {workers} workers):"]
    if keys := _other_configuration(out, preset):
        return "\n".join(
            [*lines, f"  holds results of another configuration ({', '.join(keys)} differ)"]
        )
    stages: list[tuple[str, list[Cell], list[Cell]]] = []
    collect_todo: list[Cell] = []
    if stage in ("collect", "all"):
        cells = collect_cells(preset)
        collect_todo = [c for c in cells if not is_finished(out, c)]
        stages.append(("collect", cells, collect_todo))
    if stage in ("offline", "all"):
        cells = offline_cells(preset)
        todo = [c for c in cells if not is_finished(out, c)]
        # the collect stage, when it runs first, makes the datasets of its own cells
        recollect = _missing_datasets(
            preset, [c for c in todo if c.collect_cell() not in collect_todo]
        )
        stages += [("re-collect", recollect, recollect), ("offline", cells, todo)]
    total_s = wall_s = 0.0
    for name, cells, todo in stages:
        seconds = [cell_seconds(preset, c, speed) for c in todo]
        total_s += sum(seconds)
        wall_s += schedule_seconds(seconds, workers)
        if name == "re-collect":
            if todo:
                lines.append(
                    f"  {name:12s} {len(todo)} dataset{'s' * (len(todo) != 1)} not in the "
                    "local Minari root, "
                    f"collected again first (~{sum(seconds) / 60:,.0f} worker-minutes)"
                )
            continue
        lines.append(
            f"  {name:12s} {len(cells) - len(todo)} of {len(cells)} cells finished, "
            f"{len(todo)} to run (~{sum(seconds) / 60:,.0f} worker-minutes)"
        )
    lines.append(
        f"  {'remaining':12s} ~{total_s / 60:,.0f} worker-minutes, "
        f"{minutes_text(wall_s)} with {workers} workers, {_rates_note(speed, speed_given)}"
    )
    return "\n".join(lines)


# --------------------------------------------------------------------------- workers


def init_worker() -> None:
    """Process initializer: one thread for torch, BLAS and OpenMP; quiet libraries."""
    import warnings

    for var in THREAD_VARS:
        os.environ[var] = "1"
    import torch
    from threadpoolctl import threadpool_limits

    torch.set_num_threads(1)
    threadpool_limits(1)
    warnings.simplefilter("ignore")
    if "gym" not in sys.modules:  # SB3 and d3rlpy import the legacy gym, which prints a notice
        with contextlib.redirect_stderr(io.StringIO()), contextlib.suppress(ImportError):
            import gym  # noqa: F401
    with contextlib.suppress(ImportError):
        import structlog

        structlog.configure(wrapper_class=structlog.make_filtering_bound_logger(logging.WARNING))
    # The workers draw no bars, but a tqdm instance (the offline learners' disabled one)
    # makes tqdm's default write lock, a multiprocessing semaphore; a worker terminated by
    # an interrupt leaves it to the resource tracker, which then warns of it on stderr,
    # after the driver's one-line message.
    from tqdm import tqdm

    tqdm.set_lock(threading.RLock())


def _atomic_json(path: Path, data: Mapping[str, Any]) -> None:
    atomic_write_text(path, json.dumps(dict(data), indent=2, sort_keys=True, default=str) + "\n")


def _rel(out: Path, path: Path) -> str:
    try:
        return str(path.relative_to(out))
    except ValueError:
        return str(path)


def _dataset_ready(ds_id: str, steps: int) -> bool:
    """Whether the local Minari root holds ``ds_id`` with ``steps`` transitions."""
    import warnings

    import minari

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return int(minari.load_dataset(ds_id).total_steps) == steps
    except Exception:  # missing, half-written or unreadable: collect it again
        return False


def _missing_datasets(preset: Preset, cells: Sequence[Cell]) -> list[Cell]:
    """The collect cells of the datasets ``cells`` train on that the local root lacks.

    A dataset counts as missing when :func:`_dataset_ready` says so (absent, unreadable
    or of another size); each collect cell is listed once, in the order of ``cells``.
    """
    needed = _dedupe([c.collect_cell() for c in cells])
    return [
        c
        for c in needed
        if not _dataset_ready(dataset_id(preset, c.env, c.collector, c.seed), preset.collect_steps)
    ]


def _collect(
    preset: Preset,
    cell: Cell,
    out: Path,
    progress: ProgressWriter,
    phase: str = "collecting",
) -> dict[str, Any]:
    """Run one collect cell and write its JSON (always replaces its dataset).

    ``progress`` hears of its env steps as the phase ``phase``.
    """
    progress.start(phase, preset.collect_steps, "env steps")
    import warnings

    from pps_explore import resolve_env_id

    started = time.perf_counter()
    env_id = resolve_env_id(cell.env)
    ds_id = dataset_id(preset, cell.env, cell.collector, cell.seed)
    result: dict[str, Any] = {
        "env": cell.env,
        "env_id": env_id,
        "collector": cell.collector,
        "seed": cell.seed,
        "preset": preset.name,
        "dataset_id": ds_id,
        "config": preset.config(),
    }
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if cell.collector in PPS_SAMPLERS:
            from pps_explore import PlannerExplorer, default_config, make_env

            env = make_env(cell.env)
            sampler = PPS_SAMPLERS[cell.collector]
            try:
                config = default_config(env_id, seed=cell.seed, sampler=sampler)
                explorer = PlannerExplorer(env, config)
                dataset = explorer.collect(
                    preset.collect_steps,
                    dataset_id=ds_id,
                    overwrite=True,
                    progress=lambda _: progress.update(explorer.stats.transitions),
                )
            finally:
                env.close()
            result.update(
                steps=int(dataset.total_steps),
                episodes=int(dataset.total_episodes),
                coverage=explorer.last_coverage,
                tree_nodes=explorer.tree_size,
                curve=None,
            )
        else:
            from baselines.collect import (
                SB2_DDPG_KWARGS,
                SB2_DDPG_NOISE_SIGMA,
                SB2_DDPG_POLICY_KWARGS,
                collect,
            )

            curve = direct_curve_path(out, cell)
            if cell.collector not in SB3_COLLECTORS:
                raise ValueError(
                    f"unknown collector {cell.collector!r}: use one of {', '.join(ALL_COLLECTORS)}"
                )
            algo, sb2 = SB3_COLLECTORS[cell.collector]
            res = collect(
                algo,
                cell.env,
                preset.collect_steps,
                cell.seed,
                dataset_id=ds_id,
                overwrite=True,
                eval_every=preset.eval_every,
                eval_episodes=preset.eval_episodes,
                curve_path=curve,
                policy_kwargs=SB2_DDPG_POLICY_KWARGS if sb2 else preset.policy_kwargs(),
                algo_kwargs={**preset.algo_kwargs(), **(SB2_DDPG_KWARGS if sb2 else {})},
                noise_sigma=SB2_DDPG_NOISE_SIGMA if sb2 else None,
                torch_threads=1,
                on_eval=progress.point,
            )
            result.update(
                steps=res.steps,
                episodes=res.episodes,
                coverage=res.coverage,
                curve=_rel(out, curve),
            )
    result["wall_s"] = time.perf_counter() - started
    path = collect_json_path(out, cell)
    if not _same_but_wall_s(_read_json(path), result):
        _atomic_json(path, result)
    return result


def _same_but_wall_s(old: Mapping[str, Any] | None, new: Mapping[str, Any]) -> bool:
    """Whether a collect record on disk says all ``new`` says but for its wall time.

    A re-collection (a fresh Minari root) that gives the same dataset keeps the record of
    the first collection, so committed results do not change with each machine.
    """
    if old is None:
        return False
    fresh = json.loads(json.dumps(dict(new), sort_keys=True, default=str))
    return {k: v for k, v in old.items() if k != "wall_s"} == {
        k: v for k, v in fresh.items() if k != "wall_s"
    }


def _offline(preset: Preset, cell: Cell, out: Path, progress: ProgressWriter) -> dict[str, Any]:
    """Run one offline cell (its collect cell first if the dataset is missing)."""
    import warnings

    from baselines.offline import train_offline

    started = time.perf_counter()
    ds_id = dataset_id(preset, cell.env, cell.collector, cell.seed)
    recollected = False
    if not _dataset_ready(ds_id, preset.collect_steps):
        _collect(preset, cell.collect_cell(), out, progress, "re-collecting its dataset")
        recollected = True
    progress.start("training", preset.offline_steps, "updates")
    curve = offline_curve_path(out, cell)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = train_offline(
            ds_id,
            cell.learner,
            preset.offline_steps,
            cell.seed,
            eval_every=preset.eval_every,
            eval_episodes=preset.eval_episodes,
            out=curve,
            hidden=preset.offline_hidden,
            batch_size=preset.offline_batch_size,
            on_eval=progress.point,
        )
    return {
        "curve": _rel(out, curve),
        "final_return": res.points[-1].mean_return,
        "updates_per_s": res.updates_per_s,
        "recollected": recollected,
        "wall_s": time.perf_counter() - started,
    }


def run_cell(preset: Preset, cell: Cell, out_dir: str) -> dict[str, Any]:
    """Run one cell in a worker; a failure leaves its traceback in ``<out>/errors/``.

    Args:
        preset: The preset.
        cell: The cell.
        out_dir: The out dir (a string: it crosses process and machine boundaries).

    Returns:
        A summary of what the cell did (``wall_s`` included).
    """
    out = Path(out_dir)
    err = error_path(out, cell)
    progress = ProgressWriter(progress_path(out, cell))
    try:
        result = (_offline if cell.stage == "offline" else _collect)(preset, cell, out, progress)
    except BaseException:
        with contextlib.suppress(OSError):
            atomic_write_text(err, traceback.format_exc())
        raise
    finally:
        progress.close()
    err.unlink(missing_ok=True)
    return result


def _ray_cell(preset: Preset, cell: Cell, out_dir: str) -> dict[str, Any]:
    """:func:`run_cell` in a Ray task (the task sets its threads first)."""
    init_worker()
    return run_cell(preset, cell, out_dir)


# --------------------------------------------------------------------------- executors


def _one_line(exc: BaseException) -> str:
    cause = getattr(exc, "cause", None)  # a RayTaskError carries the task's exception
    if isinstance(cause, BaseException):
        exc = cause
    text = str(exc).strip()
    first = text.splitlines()[0] if text else ""
    return f"{type(exc).__name__}: {first}" if first else type(exc).__name__


@contextlib.contextmanager
def _single_thread_env() -> Iterator[None]:
    """Thread variables set to 1 while worker processes are spawned (they inherit them)."""
    old = {var: os.environ.get(var) for var in THREAD_VARS}
    os.environ.update(dict.fromkeys(THREAD_VARS, "1"))
    try:
        yield
    finally:
        for var, value in old.items():
            if value is None:
                os.environ.pop(var, None)
            else:
                os.environ[var] = value


class LocalExecutor:
    """Cells in a spawn-context ``ProcessPoolExecutor`` with :func:`init_worker`.

    A pool whose worker died (``BrokenProcessPool``) fails the cells it was running and
    is replaced for the rest.

    Args:
        workers: Worker processes.
    """

    description = "local processes"

    def __init__(self, workers: int, speed: float = 1.0, speed_given: bool = False) -> None:
        """Remember the size; the pool starts with the first cell.

        ``speed`` scales the estimates of the cells it runs (:func:`machine_speed`, or
        ``--machine-speed`` where ``speed_given``).
        """
        self.workers = workers
        self.speed = speed
        self.speed_given = speed_given
        self._pool: Any = None
        self._pool_of: dict[Any, Any] = {}

    def _ensure_pool(self) -> Any:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        if self._pool is None:
            with _single_thread_env():
                self._pool = ProcessPoolExecutor(
                    max_workers=self.workers,
                    mp_context=multiprocessing.get_context("spawn"),
                    initializer=init_worker,
                )
        return self._pool

    def submit(self, preset: Preset, cell: Cell, out: Path) -> Any:
        """Start ``cell``; returns its future."""
        with _single_thread_env():  # the pool spawns its processes on submit
            pool = self._ensure_pool()
            future = pool.submit(run_cell, preset, cell, str(out))
        self._pool_of[future] = pool
        return future

    def wait(
        self, handles: Sequence[Any], timeout: float | None = None
    ) -> list[tuple[Any, Any, BaseException | None]]:
        """Block until one or more cells finished: ``(handle, result, error)`` each.

        ``timeout``: return after this many seconds even if none finished (``[]``).
        """
        from concurrent.futures import FIRST_COMPLETED
        from concurrent.futures import wait as wait_futures
        from concurrent.futures.process import BrokenProcessPool

        done, _ = wait_futures(handles, timeout=timeout, return_when=FIRST_COMPLETED)
        finished = []
        for fut in done:
            pool = self._pool_of.pop(fut, None)
            exc = fut.exception()
            if isinstance(exc, BrokenProcessPool):
                if pool is not None and pool is self._pool:  # the next submit starts a new one
                    pool.shutdown(wait=False, cancel_futures=True)
                    self._pool = None
                exc = RuntimeError("a worker process died (killed or out of memory?)")
            finished.append((fut, None if exc else fut.result(), exc))
        return finished

    def close(self, cancel: bool = False) -> None:
        """Shut the pool down.

        ``cancel`` (an interrupt): drop the cells not started yet and terminate the
        workers of the running ones, which would otherwise go on without the driver and
        its cell locks, and race a rerun that runs the same cells.
        """
        if self._pool is None:
            return
        if cancel:
            terminate = getattr(self._pool, "terminate_workers", None)  # Python >= 3.14
            if terminate is not None:
                terminate()
            else:
                processes = list((getattr(self._pool, "_processes", None) or {}).values())
                for process in processes:
                    process.terminate()
                for process in processes:
                    process.join(timeout=30)
        self._pool.shutdown(wait=not cancel, cancel_futures=cancel)
        self._pool = None


def _probe(address: str | None) -> None:
    """Fail fast for a ``HOST:PORT`` that nothing listens on (``ray.init`` retries for minutes).

    Raises:
        RuntimeError: If a TCP connection to the address fails within 5 s.
    """
    import socket

    match = re.fullmatch(r"\[?([^\]/]+?)\]?:(\d+)", address or "")
    if match is None:  # "auto", "ray://...", a bare host: left to Ray
        return
    try:
        socket.create_connection((match[1], int(match[2])), timeout=5).close()
    except OSError as exc:
        raise RuntimeError(
            f"cannot connect to Ray at {address}: {exc.strerror or exc} "
            "(is the cluster running? `ray status` shows its address)"
        ) from None


class RayExecutor:
    """Cells as Ray tasks (one CPU each) on an existing cluster.

    Args:
        address: ``ray.init(address=...)``: ``auto``, ``HOST:PORT`` or ``ray://...``.
        workers: Cells in flight at once; ``None``: the cluster's CPUs.

    Raises:
        RuntimeError: If Ray is not installed or the cluster cannot be reached.
    """

    description = "Ray tasks"

    def __init__(
        self, address: str | None, workers: int | None, speed: float | None = None
    ) -> None:
        """Connect to the cluster.

        ``speed``: the cluster machines' speed from ``--machine-speed``; ``None`` (the
        driver cannot measure them) keeps the reference machine's rates.
        """
        self.speed = speed
        self.speed_given = speed is not None
        try:
            import ray
        except ImportError:
            raise RuntimeError(
                "the ray executor needs Ray: pip install -e '.[ray]' (or pip install ray)"
            ) from None
        self.ray = ray
        env_vars = dict.fromkeys(THREAD_VARS, "1")
        env_vars["PYTHONPATH"] = os.pathsep.join(
            p for p in (str(REPO_ROOT), os.environ.get("PYTHONPATH", "")) if p
        )
        minari_root = os.environ.get("MINARI_DATASETS_PATH")
        if minari_root:
            env_vars["MINARI_DATASETS_PATH"] = str(Path(minari_root).resolve())
        _probe(address)
        try:
            ray.init(
                address=address or "auto",
                runtime_env={"env_vars": env_vars},
                log_to_driver=False,  # workers' output stays in Ray's logs; errors come back
                logging_level=logging.WARNING,
            )
        except Exception as exc:
            raise RuntimeError(
                f"cannot connect to Ray at {address or 'auto'}: {_one_line(exc)}"
            ) from None
        cpus = int(ray.cluster_resources().get("CPU", 1))
        self.workers = workers or max(1, cpus)
        self._task = ray.remote(num_cpus=1, max_retries=1)(_ray_cell)
        self._running: set[Any] = set()

    def submit(self, preset: Preset, cell: Cell, out: Path) -> Any:
        """Start ``cell``; returns its object ref."""
        ref = self._task.remote(preset, cell, str(out))
        self._running.add(ref)
        return ref

    def wait(
        self, handles: Sequence[Any], timeout: float | None = None
    ) -> list[tuple[Any, Any, BaseException | None]]:
        """Block until one cell finished: ``[(handle, result, error)]``.

        ``timeout``: return after this many seconds even if none finished (``[]``).
        """
        done, _ = self.ray.wait(list(handles), num_returns=1, timeout=timeout)
        finished = []
        for ref in done:
            self._running.discard(ref)
            try:
                finished.append((ref, self.ray.get(ref), None))
            except Exception as exc:
                finished.append((ref, None, exc))
        return finished

    def close(self, cancel: bool = False) -> None:
        """Disconnect (the cluster keeps running); ``cancel``: cancel the running cells."""
        if cancel:
            for ref in self._running:
                with contextlib.suppress(Exception):
                    self.ray.cancel(ref)
        self.ray.shutdown()


@dataclass
class StageReport:
    """What one stage did (for ``run.json``)."""

    cells: int = 0
    skipped: int = 0
    done: int = 0
    failed: int = 0
    recollected: int = 0
    wall_s: float = 0.0
    worker_s: float = 0.0
    failures: list[dict[str, str]] = field(default_factory=list)
    busy: list[str] = field(default_factory=list)
    """Cells not run because another invocation held them (:func:`_try_cell_lock`)."""


def _say(text: str) -> None:
    print(text, flush=True)


PROGRESS_EVERY_MIN = 10.0
"""Default of ``--progress-every``: minutes between the progress lines on running cells."""

CELL_LOCKS = ".locks"
"""The directory of an out dir that holds the cells' lock files (:func:`_try_cell_lock`)."""


def _cell_lock_path(out: Path, cell: Cell) -> Path:
    return out / CELL_LOCKS / cell.stage / cell.env / f"{cell.name}.lock"


def _try_cell_lock(out: Path, cell: Cell) -> tuple[IO[str] | None, str]:
    """Take ``cell`` for this invocation, without waiting.

    An advisory ``flock`` on ``<out>/.locks/<stage>/<env>/<cell>.lock``, held by the
    driver while the cell runs and released when it ends, or when the driver exits
    however it exits. Two invocations into one out dir (side by side, or a second one
    started by mistake) so never run one cell twice, which would write its dataset and
    files twice at once. Where there is no ``flock`` (Windows) every cell is free.

    Returns:
        ``(the open lock file, "")``; close it to release the cell. Or ``(None, holder)``
        where another process holds it: ``holder`` is what it wrote, ``pid N on HOST``.
    """
    path = _cell_lock_path(out, cell)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle = open(path, "a+")  # noqa: SIM115 - held while the cell runs
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        return handle, ""
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        handle.seek(0)
        holder = handle.read().strip() or "another process"
        handle.close()
        return None, holder
    handle.seek(0)
    handle.truncate()
    handle.write(f"pid {os.getpid()} on {platform.node()}\n")
    handle.flush()
    return handle, ""


def run_cells(
    cells: Sequence[Cell],
    preset: Preset,
    out: Path,
    get_executor: Callable[[], Any],
    report: StageReport,
    title: str,
    finished: Callable[[Cell], bool] | None = None,
    progress_every: float | None = None,
) -> dict[Cell, dict[str, Any]]:
    """Run ``cells`` longest first, at most ``executor.workers`` at a time.

    Failures are printed in one line each and recorded in ``report``; the other cells go
    on. Each cell is locked while it runs (:func:`_try_cell_lock`): one that another
    invocation holds is not run here (``report.busy``), and one that ``finished`` says
    is done once its lock is taken (default :func:`is_finished`: another invocation
    finished it since the to-do list was made) is skipped. Every ``progress_every``
    seconds (``None`` or 0: never) each running cell gets a line on how far it is
    (:func:`baselines.cell_progress.progress_line`).

    Returns:
        The results of the cells that finished.
    """
    if not cells:
        return {}
    executor = get_executor()
    speed = getattr(executor, "speed", None) or 1.0
    secs = {cell: cell_seconds(preset, cell, speed) for cell in cells}
    queue = sorted(cells, key=lambda c: -secs[c])  # stable: grid order
    wall = schedule_seconds(list(secs.values()), executor.workers)
    _say(
        f"{title}: running {len(queue)} cells on {executor.workers} {executor.description}, "
        f"{minutes_text(wall)} {_rates_note(speed, getattr(executor, 'speed_given', False))}"
    )
    if finished is None:
        finished = functools.partial(is_finished, out)
    results: dict[Cell, dict[str, Any]] = {}
    running: dict[Any, Cell] = {}
    started: dict[Cell, float] = {}
    locks: dict[Cell, IO[str]] = {}
    n_done = 0
    every = progress_every or math.inf  # seconds between the progress lines
    next_report = time.monotonic() + every
    try:
        while queue or running:
            while queue and len(running) < executor.workers:
                cell = queue.pop(0)
                if not _take_cell(out, cell, finished, report, title, locks):
                    n_done += 1
                    continue
                error_path(out, cell).unlink(missing_ok=True)  # from an earlier failure
                progress_path(out, cell).unlink(missing_ok=True)  # from a killed run
                running[executor.submit(preset, cell, out)] = cell
                started[cell] = time.monotonic()
                _say(f"[{title}] started {cell.label} ({minutes_text(secs[cell])})")
            if not running:
                continue
            if time.monotonic() >= next_report:
                for cell in running.values():
                    line = progress_line(
                        cell.label,
                        read_progress(progress_path(out, cell)),
                        time.monotonic() - started[cell],
                    )
                    _say(f"[{title}] {line}")
                next_report = time.monotonic() + every
            timeout = None if math.isinf(next_report) else max(0.0, next_report - time.monotonic())
            for handle, result, exc in executor.wait(list(running), timeout=timeout):
                cell = running.pop(handle)
                started.pop(cell)
                locks.pop(cell).close()
                n_done += 1
                if exc is not None:
                    report.failed += 1
                    message = _one_line(exc)
                    report.failures.append({"cell": cell.label, "error": message})
                    err = error_path(out, cell)
                    where = f" (traceback: {err})" if err.is_file() else ""
                    print(
                        f"{PROG}: cell {cell.label} failed: {message}{where}",
                        file=sys.stderr,
                        flush=True,
                    )
                    continue
                results[cell] = result
                report.done += 1
                report.worker_s += float(result.get("wall_s", 0.0))
                extra = ""
                if result.get("coverage") is not None:
                    extra = f", coverage {result['coverage']:.1f} %"
                elif "final_return" in result:
                    extra = f", final return {result['final_return']:.4g}"
                _say(
                    f"[{title} {n_done}/{len(cells)}] {cell.label} done in "
                    f"{result.get('wall_s', 0.0):.1f} s{extra}"
                )
    finally:
        for lock in locks.values():
            lock.close()
        for cell in running.values():  # interrupted: its worker is terminated, not cleaned up
            progress_path(out, cell).unlink(missing_ok=True)
    return results


def _take_cell(
    out: Path,
    cell: Cell,
    finished: Callable[[Cell], bool],
    report: StageReport,
    title: str,
    locks: dict[Cell, IO[str]],
) -> bool:
    """Lock ``cell`` into ``locks`` for :func:`run_cells`; ``False`` where it is not to run."""
    lock, holder = _try_cell_lock(out, cell)
    if lock is None:
        report.busy.append(cell.label)
        _say(f"[{title}] {cell.label} is running in another invocation ({holder}): not run here")
        return False
    if finished(cell):
        lock.close()
        report.skipped += 1
        _say(f"[{title}] {cell.label} was finished by another invocation meanwhile: skipped")
        return False
    locks[cell] = lock
    return True


# --------------------------------------------------------------------------- outputs


def _read_json(path: Path) -> dict[str, Any] | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _env_order(env: str) -> tuple[int, str]:
    return (ENVS.index(env) if env in ENVS else len(ENVS), env)


def _collector_order(collector: str) -> tuple[int, str]:
    known = ALL_COLLECTORS
    return (known.index(collector) if collector in known else len(known), collector)


def _collect_records(out: Path) -> list[dict[str, Any]]:
    records = []
    for path in sorted((out / "cells" / "collect").glob("*/*.json")):
        data = _read_json(path)
        if data is not None and {"env", "collector", "seed"} <= set(data):
            records.append(data)
    records.sort(
        key=lambda r: (_env_order(r["env"]), _collector_order(r["collector"]), int(r["seed"]))
    )
    return records


def _write_csv(path: Path, fields: Sequence[str], rows: Sequence[Mapping[str, Any]]) -> None:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(fields), lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: row.get(k, "") for k in fields})
    atomic_write_text(path, buf.getvalue())


def _fmt(value: float | None, digits: int = 3) -> str:
    return "" if value is None else f"{value:.{digits}f}"


def _quartiles(values: Sequence[float]) -> tuple[float, float, float]:
    """25 %, median and 75 % of two or more values (linear, as ``numpy.percentile``)."""
    q1, _, q3 = statistics.quantiles(values, n=4, method="inclusive")
    return q1, statistics.median(values), q3


def _coverage_cell(values: Sequence[float] | None, seeds: list[int]) -> str:
    """``median (IQR)`` of one table cell, or ``-``; counts its seeds into ``seeds``.

    Few seeds (:func:`baselines.plots.few_seeds_label`) show their values instead of an IQR.
    """
    if not values:
        return "-"
    seeds.append(len(values))
    few = few_seeds_label(values)
    if few is not None:
        return few
    q1, med, q3 = _quartiles(values)
    return f"{med:.1f} ({q3 - q1:.1f})"


def coverage_markdown(records: Sequence[Mapping[str, Any]], preset: Preset) -> str:
    """Table 1 of the paper from the collect records, with the paper's numbers beside."""
    by_cell: dict[tuple[str, str], list[float]] = {}
    steps: set[int] = set()
    for r in records:
        if r.get("coverage") is not None:
            by_cell.setdefault((r["env"], r["collector"]), []).append(float(r["coverage"]))
            steps.add(int(r["steps"]))
    envs = sorted({env for env, _ in by_cell}, key=_env_order)
    n_steps = ", ".join(f"{s:,}" for s in sorted(steps)) or "?"
    present = {c for _, c in by_cell}
    extra = [c for c in ALL_COLLECTORS if c in present and c not in TABLE_COLUMNS]
    head = ["Environment"]
    for c in TABLE_COLUMNS:
        head += [COLLECTOR_TITLES[c], f"{COLLECTOR_TITLES[c]} (paper)"]
    head += [COLLECTOR_TITLES[c] for c in extra]  # not in the paper: no paper column
    head.append("seeds")
    lines = [
        f"# State-space coverage (%), preset `{preset.name}`",
        "",
        f"Median (IQR) over seeds of the coverage of each collector's {n_steps} "
        "transitions, computed as in the paper (percentage of non-empty bins); a cell of "
        f"up to {FEW_SEEDS} seeds lists their values instead of an IQR. The paper's "
        "Table 1 (median (IQR) of 10 seeds of 100,000 transitions) is beside ours; the bin "
        "count depends on the number of transitions, so other step counts are not directly "
        "comparable with it.",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
    ]
    for env in envs:
        row = [ENV_TITLES.get(env, env)]
        seeds = []
        for c in TABLE_COLUMNS:
            row.append(_coverage_cell(by_cell.get((env, c)), seeds))
            paper = PAPER_TABLE1.get(env, {}).get(c)
            row.append("-" if paper is None else f"{paper[0]:.1f} (±{paper[1]:.1f})")
        for c in extra:
            row.append(_coverage_cell(by_cell.get((env, c)), seeds))
        row.append("/".join(str(n) for n in seeds) if len(set(seeds)) > 1 else str(max(seeds)))
        lines.append("| " + " | ".join(row) + " |")
    others = sorted(present - set(TABLE_COLUMNS) - set(extra))
    if others:
        lines += ["", f"Other collectors (not in the table): {', '.join(others)}."]
    return "\n".join(lines) + "\n"


_OFFLINE_CURVE = re.compile(r"^(?P<collector>[a-z0-9_-]+?)-s(?P<seed>\d+)--(?P<learner>.+)\.csv$")


def _curve_rows(path: Path, base: dict[str, Any]) -> list[dict[str, Any]]:
    from baselines.curves import read_curve

    rows = []
    for point in read_curve(path):
        rows.append(
            {
                **base,
                "step": point.step,
                "mean_return": repr(point.mean_return),
                "returns": json.dumps([float(r) for r in point.returns]),
            }
        )
    return rows


def returns_rows(out: Path, records: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Every learning-curve point under ``out``: direct (online) and indirect (offline)."""
    rows: list[dict[str, Any]] = []
    for r in records:
        if r.get("curve") and r["collector"] in SB3_COLLECTORS:
            path = out / r["curve"]
            if path.is_file():
                base = {
                    "env": r["env"],
                    "method": COLLECTOR_TITLES[r["collector"]],
                    "kind": "direct",
                    "learner": f"sb3-{r['collector']}",  # sb3-ddpg-sb2: DDPG, SB2 settings
                    "dataset_collector": "",
                    "seed": int(r["seed"]),
                }
                rows += _curve_rows(path, base)
    offline = []
    for path in (out / "curves").glob("*/*.csv"):
        m = _OFFLINE_CURVE.match(path.name)
        if m is None or m["learner"] == "direct":
            continue
        offline.append((path.parent.name, m["collector"], int(m["seed"]), m["learner"], path))
    offline.sort(key=lambda t: (_env_order(t[0]), _collector_order(t[1]), t[2], t[3]))
    for env, collector, seed, learner, path in offline:
        base = {
            "env": env,
            "method": INDIRECT_METHODS.get(collector, f"SAC(D_{collector})"),
            "kind": "indirect",
            "learner": learner,
            "dataset_collector": collector,
            "seed": seed,
        }
        rows += _curve_rows(path, base)
    kind_order = {"direct": 0, "indirect": 1}
    rows.sort(
        key=lambda row: (
            _env_order(row["env"]),
            kind_order[row["kind"]],
            _collector_order(row["dataset_collector"] or row["learner"].removeprefix("sb3-")),
            row["learner"],
            row["seed"],
            row["step"],
        )
    )
    return rows


FINAL_METHODS = (*(COLLECTOR_TITLES[c] for c in SB3_COLLECTORS), *INDIRECT_METHODS.values())
"""Column order of ``returns.md``: the direct methods, then the indirect ones; a method not
listed follows them, never dropped."""


def returns_markdown(rows: Sequence[Mapping[str, Any]], preset: Preset) -> str:
    """The final evaluation return of each (env, method): median (25-75 %) over seeds.

    Few seeds (:func:`baselines.plots.few_seeds_label`) show their values instead of quartiles.

    "Final" is each seed's last evaluation: after the online budget for the direct
    methods, after the last offline update for the indirect ones. Rows whose
    ``mean_return`` is empty or NaN are ignored, as the learning-curve figure ignores
    them (:func:`baselines.plots.row_return`): a seed's final return is its last one.
    """
    last: dict[tuple[str, str], dict[int, tuple[int, float]]] = {}
    for row in rows:
        value = row_return(row)
        if value is None:
            continue
        seeds = last.setdefault((row["env"], row["method"]), {})
        step, seed = int(row["step"]), int(row["seed"])
        if step >= seeds.get(seed, (-1, 0.0))[0]:
            seeds[seed] = (step, value)
    envs = sorted({env for env, _ in last}, key=_env_order)
    present = {m for _, m in last}
    methods = [m for m in FINAL_METHODS if m in present] + sorted(present - set(FINAL_METHODS))
    lines = [
        f"# Final evaluation returns, preset `{preset.name}`",
        "",
        "Median (25-75 %) over seeds of each seed's last evaluation return: DDPG and SAC "
        f"after their {preset.collect_steps:,} online steps (direct), SAC(D_DDPG), "
        f"SAC(D_SAC) and PPS after {preset.offline_steps:,} offline updates on the fixed "
        f"dataset (indirect); a cell of up to {FEW_SEEDS} seeds lists their values instead "
        "of quartiles. From `returns.csv`; the curves are in `learning_curves.png`.",
        "",
        "| env | " + " | ".join(methods) + " |",
        "|" + "---|" * (len(methods) + 1),
    ]
    for env in envs:
        cells = []
        for method in methods:
            values = sorted(v for _, v in last.get((env, method), {}).values())
            if not values:
                cells.append("-")
                continue
            few = few_seeds_label(values)
            if few is not None:  # as in coverage.md
                cells.append(few)
                continue
            q1, med, q3 = _quartiles(values)
            cells.append(f"{med:.1f} ({q1:.1f} to {q3:.1f})")
        lines.append(f"| {ENV_TITLES.get(env, env)} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_outputs(out: Path, preset: Preset) -> dict[str, Path]:
    """``coverage.csv``/``.md`` and ``returns.csv``/``.md`` from the cell files under ``out``.

    Returns:
        The paths written, by name.
    """
    records = _collect_records(out)
    cov_rows = [
        {
            "env": r["env"],
            "collector": r["collector"],
            "seed": int(r["seed"]),
            "steps": r.get("steps", ""),
            "coverage": _fmt(r.get("coverage")),
            "episodes": r.get("episodes", ""),
            "wall_s": _fmt(r.get("wall_s"), 2),
            "dataset_id": r.get("dataset_id", ""),
        }
        for r in records
    ]
    paths = {
        "coverage_csv": out / "coverage.csv",
        "coverage_md": out / "coverage.md",
        "returns_csv": out / "returns.csv",
        "returns_md": out / "returns.md",
    }
    _write_csv(paths["coverage_csv"], COVERAGE_FIELDS, cov_rows)
    atomic_write_text(paths["coverage_md"], coverage_markdown(records, preset))
    curve_rows = returns_rows(out, records)
    _write_csv(paths["returns_csv"], RETURNS_FIELDS, curve_rows)
    atomic_write_text(paths["returns_md"], returns_markdown(curve_rows, preset))
    return paths


def draw_figures(out: Path) -> None:
    """The figures of :mod:`baselines.plots`; each failure is one warning line."""
    try:
        from baselines.plots import plot_coverage_heatmap, plot_learning_curves, plot_trees
    except Exception as exc:
        print(f"{PROG}: warning: no figures: {_one_line(exc)}", file=sys.stderr)
        return
    jobs: list[tuple[str, Callable[[], Any]]] = [
        (
            "learning_curves.png",
            lambda: plot_learning_curves(out / "returns.csv", out / "learning_curves.png"),
        ),
        (
            "coverage_heatmap.png",
            lambda: plot_coverage_heatmap(out / "coverage.csv", out / "coverage_heatmap.png"),
        ),
        ("PPS trees", lambda: plot_trees(out / "coverage.csv", out)),
    ]
    for name, job in jobs:
        try:
            job()
        except Exception as exc:
            print(f"{PROG}: warning: {name} not drawn: {_one_line(exc)}", file=sys.stderr)


def _versions() -> dict[str, str]:
    return package_versions(
        ("pps-explore", "stable-baselines3", "d3rlpy", "torch", "minari", "ray")
    )


def _machine() -> dict[str, Any]:
    return {**machine_info(), "processor": platform.processor()}


# --------------------------------------------------------------------------- CLI


def _help_epilog() -> str:
    lines = ["presets (--describe prints their settings and estimated cost):"]
    for p in PRESETS.values():
        est = estimate(p)
        lines.append(f"  {p.name:6s} {p.summary} (~{est.worker_minutes:,.0f} worker-minutes)")
    lines.append("default out dir: baselines/results/<preset>/")
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``python -m baselines.reproduce``."""
    parser = OneLineParser(
        prog=PROG,
        description="Reproduce the paper's evaluation grid: collect PPS, DDPG and SAC "
        "datasets, train offline SAC on each, and write coverage, learning curves and "
        "figures. Resumable: a rerun skips finished cells.",
        epilog=_help_epilog(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--preset", choices=list(PRESETS), help="grid configuration")
    parser.add_argument(
        "--describe",
        action="store_true",
        help="print the preset(s) and their cost, then exit; with --preset, also what is "
        "finished in the out dir and what the selected cells still cost",
    )
    parser.add_argument("--executor", choices=EXECUTORS, default="local")
    parser.add_argument(
        "--workers",
        type=positive_int,
        default=None,
        help="cells at once (default: the CPU count; with ray: the cluster's CPUs)",
    )
    parser.add_argument(
        "--ray-address", default=None, help="Ray cluster address (default auto; ray only)"
    )
    parser.add_argument(
        "--envs", nargs="+", default=None, metavar="ENV", help="envs (default: the preset's)"
    )
    parser.add_argument(
        "--seeds",
        nargs="+",
        type=non_negative_int,
        default=None,
        metavar="S",
        help="seeds (default: the preset's)",
    )
    parser.add_argument(
        "--collectors",
        nargs="+",
        choices=ALL_COLLECTORS,
        default=None,
        help="collectors (default: the preset's), e.g. --collectors pps for PPS coverage "
        "alone; not in the presets: pps-ra (PPS with the reward-adaptive target sampler) "
        "and ddpg-sb2 (DDPG with Stable Baselines v2's defaults, as the paper ran it)",
    )
    parser.add_argument("--stage", choices=STAGES, default="all")
    parser.add_argument(
        "--out-dir", type=Path, default=None, help="default baselines/results/<preset>/"
    )
    parser.add_argument("--no-figures", action="store_true", help="skip the figures")
    parser.add_argument(
        "--machine-speed",
        type=positive_float,
        default=None,
        metavar="X",
        help="the speed of the machines the cells run on, relative to the reference "
        "machine's (1), to scale the estimates by instead of measuring this machine's "
        "(e.g. a Ray cluster's, or 1 for the reference rates); it changes no result",
    )
    parser.add_argument(
        "--progress-every",
        type=non_negative_float,
        default=PROGRESS_EVERY_MIN,
        metavar="MIN",
        help="every MIN minutes, print how far each running cell is: its steps done, the "
        f"time left at its pace, its last evaluation's return (default {PROGRESS_EVERY_MIN:g}; "
        "0: never)",
    )
    return parser


def _canonical_env(name: str) -> str:
    from pps_explore import ALIASES

    by_key = {alias.lower(): alias for alias in ALIASES}
    by_key.update({env_id.lower(): alias for alias, env_id in ALIASES.items()})
    alias = by_key.get(name.lower())
    if alias is not None:
        return alias
    import gymnasium as gym

    if name in gym.registry:  # e.g. InvertedPendulum-v5, through pps_explore's adapters
        return name
    raise ValueError(
        f"unknown env {name!r}: use one of {', '.join(ENVS)} or a registered Gymnasium id "
        "such as InvertedPendulum-v5"
    )


def _dedupe(items: Sequence[Any]) -> tuple[Any, ...]:
    return tuple(dict.fromkeys(items))


def _config_differences(old: Mapping[str, Any], config: Mapping[str, Any]) -> list[str]:
    """The keys in which a recorded ``preset.json`` and a preset's ``config()`` differ.

    A key that only one of them holds differs, even if the other's value is ``None``, so
    the list is empty exactly when the two are equal, but for the grid's axes
    (:data:`NOT_CONFIG`), which older records hold and which are not configuration.
    """
    absent = object()
    keys = (set(old) | set(config)) - set(NOT_CONFIG)
    return sorted(k for k in keys if old.get(k, absent) != config.get(k, absent))


def _other_configuration(out: Path, preset: Preset) -> list[str]:
    """The config keys in which ``out``'s recorded preset differs from ``preset``'s.

    ``[]`` where ``out`` records none or it cannot be read (:func:`_check_out_dir` says).
    """
    old = _read_json(out / "preset.json")
    return [] if old is None else _config_differences(old, preset.config())


def _check_out_dir(out: Path, preset: Preset) -> None:
    """Refuse an out dir made with another configuration; record ours in a new one."""
    path = out / "preset.json"
    config = preset.config()
    old = _read_json(path) if path.exists() else None
    if path.exists() and old is None:
        fail(PROG, f"cannot read {path}; delete it or pass another --out-dir")
    if old is not None and (keys := _config_differences(old, config)):
        fail(
            PROG,
            f"{out} holds results of another configuration ({', '.join(keys)} differ); "
            "pass another --out-dir or delete it",
        )
    if old is None:
        try:
            _atomic_json(path, config)
        except OSError as exc:
            fail(PROG, f"cannot write to {out}: {exc.strerror or exc}")


RUN_SUMMARY_KEYS = ("started", "ended", "wall_s", "stage", "executor", "workers", "cells", "source")
"""What ``run.json`` keeps of each earlier invocation (``earlier_runs``)."""


def _earlier_runs(path: Path) -> list[dict[str, Any]]:
    """The invocations before this one, oldest first, from the ``run.json`` it replaces.

    A grid resumed across sessions keeps the wall time and cell counts of every run;
    each entry holds :data:`RUN_SUMMARY_KEYS` and the machine's CPU count and speed
    (:func:`machine_speed`, ``None`` before 2026-12-16 and on Ray) and whether it was
    given by ``--machine-speed``.
    """
    old = _read_json(path)
    if old is None:
        return []
    earlier = [r for r in old.get("earlier_runs", []) if isinstance(r, dict)]
    summary = {k: old[k] for k in RUN_SUMMARY_KEYS if k in old}
    summary["cpu_count"] = old.get("machine", {}).get("cpu_count")
    summary["speed"] = old.get("machine", {}).get("speed")
    summary["speed_given"] = old.get("machine", {}).get("speed_given", False)
    return [*earlier, summary]


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


OUT_LOCK = ".outputs.lock"
"""The file in an out dir that :func:`_out_dir_lock` locks."""


@contextlib.contextmanager
def _out_dir_lock(out: Path) -> Iterator[None]:
    """Hold an exclusive lock on ``out`` while an invocation writes its outputs.

    Two invocations into one out dir (other ``--envs`` or ``--seeds``, side by side) that
    end at the same moment would otherwise both read the old ``run.json``, and one's
    summary would be lost from ``earlier_runs``; under the lock each reads what the other
    wrote. An advisory ``flock``; where there is none (Windows), no lock.
    """
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    with open(out / OUT_LOCK, "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _record_run(out: Path, run_info: dict[str, Any]) -> None:
    """Write ``run.json``: this invocation, with the earlier ones in ``earlier_runs``."""
    run_info["earlier_runs"] = _earlier_runs(out / "run.json")
    _atomic_json(out / "run.json", run_info)


def _speed(args: argparse.Namespace) -> tuple[float, bool]:
    """The speed the estimates scale by, and whether it was given (``--machine-speed``).

    For ``--describe`` and the local executor alike. Without ``--machine-speed``: this
    machine's, or 1 for Ray's cluster, whose machines the driver cannot measure.
    """
    if args.machine_speed is not None:
        return args.machine_speed, True
    return (machine_speed() if args.executor == "local" else 1.0), False


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command (see the module docstring); returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.describe and args.preset is None:
        speed, given = _speed(args)
        print("\n\n".join(describe(p, speed, given) for p in PRESETS.values()))
        return 0
    if args.preset is None:
        parser.error("the following arguments are required: --preset")
    if args.ray_address is not None and args.executor != "ray":
        parser.error("--ray-address needs --executor ray")
    if args.executor == "ray" and importlib.util.find_spec("ray") is None:
        fail(PROG, "the ray executor needs Ray: pip install -e '.[ray]' (or pip install ray)")
    preset = PRESETS[args.preset]
    try:
        envs = _dedupe([_canonical_env(e) for e in args.envs]) if args.envs else preset.envs
    except ValueError as exc:
        parser.error(str(exc))
    seeds = _dedupe(args.seeds) if args.seeds else preset.seeds
    collectors = _dedupe(args.collectors) if args.collectors else preset.collectors
    preset = dataclasses.replace(preset, envs=envs, seeds=seeds, collectors=collectors)
    out = (args.out_dir or RESULTS_DIR / preset.name).resolve()
    if args.describe:
        workers = args.workers or os.cpu_count() or 1
        speed, given = _speed(args)
        progress = describe_progress(preset, out, args.stage, workers, speed, given)
        print(describe(preset, speed, given) + "\n\n" + progress)
        if keys := _other_configuration(out, preset):
            fail(  # what a run there would do: refuse
                PROG,
                f"{out} holds results of another configuration ({', '.join(keys)} differ); "
                "a run there would be refused: pass another --out-dir or delete it",
            )
        return 0
    _check_out_dir(out, preset)

    started_at, t_start = _now(), time.perf_counter()
    executor: Any = None

    def get_executor() -> Any:
        nonlocal executor
        if executor is None:
            if args.executor == "ray":
                try:
                    executor = RayExecutor(args.ray_address, args.workers, args.machine_speed)
                except RuntimeError as exc:
                    fail(PROG, str(exc))
            else:
                executor = LocalExecutor(args.workers or os.cpu_count() or 1, *_speed(args))
        return executor

    reports: dict[str, StageReport] = {}
    _say(
        f"preset {preset.name}: {len(envs)} envs x {len(preset.collectors)} collectors x "
        f"{len(seeds)} seeds, stage {args.stage}, out {out}"
    )
    stopped_by: list[int] = []

    def stop(signum: int, frame: Any) -> None:
        stopped_by.append(signum)
        raise KeyboardInterrupt

    # `kill PID` (SIGTERM) stops a grid as Ctrl-C does: a grid started in the background
    # by a non-interactive shell (`nohup ... &`) ignores SIGINT
    in_main_thread = threading.current_thread() is threading.main_thread()
    old_term = signal.signal(signal.SIGTERM, stop) if in_main_thread else None
    every = 60.0 * args.progress_every
    try:
        if args.stage in ("collect", "all"):
            reports["collect"] = _collect_stage(preset, out, get_executor, every)
        if args.stage in ("offline", "all"):
            collect = reports.get("collect", StageReport())
            failed_collect = {f["cell"] for f in collect.failures}
            reports["offline"] = _offline_stage(
                preset, out, get_executor, failed_collect, set(collect.busy), every
            )
    except KeyboardInterrupt:
        if in_main_thread:  # a second SIGTERM must not cut the clean-up short
            signal.signal(signal.SIGTERM, signal.SIG_IGN)
        if executor is not None:
            executor.close(cancel=True)
        code = 128 + (stopped_by[0] if stopped_by else signal.SIGINT)
        fail(PROG, "interrupted; finished cells are kept and a rerun resumes", code)
    finally:
        if in_main_thread:
            signal.signal(signal.SIGTERM, old_term)
    if executor is not None:
        executor.close()

    # one invocation at a time writes the outputs and run.json (_out_dir_lock)
    with _out_dir_lock(out):
        t0 = time.perf_counter()
        paths = write_outputs(out, preset)
        if not args.no_figures:
            draw_figures(out)
        outputs_s = time.perf_counter() - t0
        failed = sum(r.failed for r in reports.values())
        busy = sum(len(r.busy) for r in reports.values())
        run_info = {
            "preset": dataclasses.asdict(preset),
            "stage": args.stage,
            "executor": args.executor,
            "workers": None if executor is None else executor.workers,
            # speed: machine_speed() where the cells ran here, None on Ray's cluster, or
            # what --machine-speed said (speed_given)
            "machine": {
                **_machine(),
                "speed": getattr(executor, "speed", None),
                "speed_given": getattr(executor, "speed_given", False),
            },
            "versions": _versions(),
            "source": source_info(),
            "started": started_at,
            "ended": _now(),
            "wall_s": time.perf_counter() - t_start,
            "stages": {name: dataclasses.asdict(r) for name, r in reports.items()},
            "outputs_wall_s": outputs_s,
            "cells": {
                "done": sum(r.done for r in reports.values()),
                "skipped": sum(r.skipped for r in reports.values()),
                "failed": failed,
                "busy": busy,
            },
        }
        _record_run(out, run_info)
    for name in ("coverage_md", "coverage_csv", "returns_md", "returns_csv"):
        _say(f"wrote {paths[name]}")
    if busy:
        _say(
            f"{busy} cells not run: another invocation is running them or their datasets "
            "(its outputs will hold them; a rerun after it runs what it left)"
        )
    if failed:
        _say(f"{failed} cells failed; a rerun retries them")
    return 1 if failed or busy else 0


def _skip_message(title: str, skipped: int, total: int) -> None:
    _say(f"{title}: {skipped} of {total} cells already finished, skipped")


def _collect_stage(
    preset: Preset,
    out: Path,
    get_executor: Callable[[], Any],
    progress_every: float | None = None,
) -> StageReport:
    report = StageReport()
    start = time.perf_counter()
    cells = collect_cells(preset)
    todo = [c for c in cells if not is_finished(out, c)]
    report.cells, report.skipped = len(cells), len(cells) - len(todo)
    _skip_message("collect", report.skipped, report.cells)
    run_cells(todo, preset, out, get_executor, report, "collect", progress_every=progress_every)
    report.wall_s = time.perf_counter() - start
    return report


def _not_run_busy(report: StageReport, cell: Cell, what: str) -> None:
    """Record an offline cell left alone because another invocation runs ``what``."""
    report.busy.append(cell.label)
    _say(f"[offline] {cell.label} not run: {what} is running in another invocation")


def _offline_stage(
    preset: Preset,
    out: Path,
    get_executor: Callable[[], Any],
    failed_collect: set[str],
    busy_collect: Collection[str] = (),
    progress_every: float | None = None,
) -> StageReport:
    """The offline cells, after re-collecting the datasets the local root lacks.

    ``failed_collect``/``busy_collect``: labels of the collect cells that failed, or that
    another invocation was running, in this invocation's collect stage; the cells on
    their datasets are not run. ``progress_every``: as :func:`run_cells` takes it.
    """
    report = StageReport()
    start = time.perf_counter()
    cells = offline_cells(preset)
    todo = [c for c in cells if not is_finished(out, c)]
    report.cells, report.skipped = len(cells), len(cells) - len(todo)
    _skip_message("offline", report.skipped, report.cells)
    runnable = []
    for cell in todo:
        if cell.collect_cell().label in busy_collect:
            _not_run_busy(report, cell, "its dataset's collect cell")
        elif cell.collect_cell().label in failed_collect:
            report.failed += 1
            message = "not run: its dataset's collect cell failed"
            report.failures.append({"cell": cell.label, "error": message})
            print(f"{PROG}: cell {cell.label} failed: {message}", file=sys.stderr, flush=True)
        else:
            runnable.append(cell)
    missing = _missing_datasets(preset, runnable)
    if missing:
        _say(
            f"offline: {len(missing)} datasets are not in the local Minari root; "
            "re-running their collect cells first (collection is deterministic)"
        )
        old = {c: _read_json(collect_json_path(out, c)) for c in missing}
        sub = StageReport()
        results = run_cells(
            missing,
            preset,
            out,
            get_executor,
            sub,
            "re-collect",
            finished=lambda c: not _missing_datasets(preset, [c]),  # collected elsewhere
            progress_every=progress_every,
        )
        report.recollected = sub.done
        report.worker_s += sub.worker_s
        for cell, result in results.items():
            before = (old.get(cell) or {}).get("coverage")
            if before is not None and before != result.get("coverage"):
                print(
                    f"{PROG}: warning: {cell.label} gave coverage {result.get('coverage')} "
                    f"this time, {before} before (collection not deterministic here?)",
                    file=sys.stderr,
                )
        lost = {f["cell"] for f in sub.failures}
        for cell in [c for c in runnable if c.collect_cell().label in lost]:
            runnable.remove(cell)
            report.failed += 1
            message = "not run: re-collecting its dataset failed"
            report.failures.append({"cell": cell.label, "error": message})
            print(f"{PROG}: cell {cell.label} failed: {message}", file=sys.stderr, flush=True)
        for cell in [c for c in runnable if c.collect_cell().label in sub.busy]:
            runnable.remove(cell)
            _not_run_busy(report, cell, "re-collecting its dataset")
        report.failures += sub.failures
        report.failed += sub.failed
        report.busy += sub.busy
    run_cells(runnable, preset, out, get_executor, report, "offline", progress_every=progress_every)
    report.wall_s = time.perf_counter() - start
    return report


if __name__ == "__main__":
    # Import the module under its own name, so that the cell functions and dataclasses
    # pickle as ``baselines.reproduce.*`` (not ``__main__.*``) for workers and Ray.
    from baselines.reproduce import main as _main

    sys.exit(_main())
