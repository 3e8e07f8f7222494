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

Presets (:data:`baselines.grid.presets.PRESETS`; ``--describe`` prints them with their estimated
cost):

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

The estimates (:func:`baselines.grid.estimates.estimate`) use what was measured on this 2-core
machine: SB3 collectors ~70 env steps/s (one gradient step per env step; 63.7-76.6 in the quick
preset's 24 cells, 68.1 and 72.6 in two paper-scale cells, with set-up and evaluations, two at a
time), offline learners ~80 updates/s at 256x256 and batch 256 (83-87 measured in paper-scale cells,
two at a time), PPS 1,000 (the arm) to 7,000 (the car) transitions/s (the paper preset's PPS
cells), an evaluation step costs the env step plus ~0.4 ms for the policy, and each cell ~10 s of
set-up (loading, dataset write). That machine ran one thread's
float32 GEMM at 158.8 GFLOP/s; on another, every estimate (the progress lines', ``--describe``'s) is
divided by :func:`~baselines.grid.estimates.machine_speed`, the ratio of its GEMM rate to that one
(a rough guide), and ``run.json`` records the ratio under ``machine.speed``. With ``--executor ray``
the cells run on the cluster's machines and the estimates are the reference machine's.
``--machine-speed X`` sets the ratio instead of measuring it (a cluster whose speed is known; ``1``
for the reference rates, as the smoke test does so that its estimate does not depend on the machine
it runs on); ``run.json`` then records ``machine.speed_given``. It changes the estimates only.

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

Resuming: every cell's output is written atomically (temporary file, then ``os.replace``), and a
cell is finished when its file exists (collect: its JSON and, for ``ddpg``/``sac``, its direct
curve; offline: its curve CSV). A rerun skips finished cells ("N of M cells already finished,
skipped"); ``--describe`` with ``--preset`` (and the same ``--envs``, ``--seeds``, ``--collectors``,
``--stage``) says beforehand what is finished and what the rest would cost, at the rates below
and at the pace the finished cells kept, all of them and those that ran on a machine like this
one (:func:`~baselines.grid.estimates.describe_progress`,
:func:`~baselines.grid.estimates.measured_paces`). Progress: each stage prints its cell count
and estimated wall time (:func:`~baselines.grid.estimates.schedule_seconds` of the rates below),
each cell a line when it starts (with its estimate) and one when it is done (with its wall time),
and every ``--progress-every`` minutes (default 10; 0: never) each running cell a line on how far it
is: its phase, its steps done, the time left at its pace and its last evaluation's return
(:mod:`baselines.cell_progress`; the workers report in ``<out>/.progress/``). A collect cell that
runs always replaces its dataset (``overwrite=True``), so a half-finished earlier attempt does not
block it. An offline cell whose dataset is not in the local Minari root (a fresh machine: datasets
live in ``MINARI_DATASETS_PATH``, not in the repository) or is not the one its collect record
describes (another size, coverage or digest: another run or another CPU made it) re-runs its collect
cell first. On the same kind of CPU that gives the same dataset: collection is deterministic for a
seed (PPS is bit-deterministic; SB3 on the CPU with one torch thread is deterministic, as the
collect tests check). On another kind of CPU the Acrobot's PPS datasets can differ (JAX and PIQP
pick code by the CPU's vector instructions); the cell's record is then replaced and a warning names
both coverages. ``<out>/preset.json`` records the configuration; an out dir that holds another
configuration of the preset is refused (``--envs``/``--seeds`` may differ: they only add cells).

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
``coverage.md`` (Table 1: median (IQR) over seeds, beside the paper's numbers; then each
dataset's coverage by seed), ``returns.csv`` (every learning curve point; ``kind``
``direct`` or ``indirect``), ``returns.md`` (final returns: median and quartiles, then by
seed),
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
import dataclasses
import importlib.util
import os
import platform
import signal
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from baselines.atomic import atomic_write_json, read_json
from baselines.cli_common import (
    OneLineParser,
    fail,
    non_negative_float,
    non_negative_int,
    positive_float,
    positive_int,
)
from baselines.grid.estimates import describe, describe_progress, estimate, machine_speed
from baselines.grid.executors import LocalExecutor, RayExecutor
from baselines.grid.outputs import draw_figures, write_outputs
from baselines.grid.presets import (
    ALL_COLLECTORS,
    ENVS,
    PRESETS,
    PROG,
    Preset,
    config_differences,
    other_configuration,
)
from baselines.grid.stages import (
    PROGRESS_EVERY_MIN,
    StageReport,
    collect_stage,
    offline_stage,
    say,
)
from pps_explore.provenance import machine_info, package_versions, source_info

__all__ = ["build_parser", "main"]

RESULTS_DIR = Path(__file__).resolve().parent / "results"


STAGES = ("collect", "offline", "all")
EXECUTORS = ("local", "ray")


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


def _check_out_dir(out: Path, preset: Preset) -> None:
    """Refuse an out dir made with another configuration; record ours in a new one."""
    path = out / "preset.json"
    config = preset.config()
    old = read_json(path) if path.exists() else None
    if path.exists() and old is None:
        fail(PROG, f"cannot read {path}; delete it or pass another --out-dir")
    if old is not None and (keys := config_differences(old, config)):
        fail(
            PROG,
            f"{out} holds results of another configuration ({', '.join(keys)} differ); "
            "pass another --out-dir or delete it",
        )
    if old is None:
        try:
            atomic_write_json(path, config)
        except OSError as exc:
            fail(PROG, f"cannot write to {out}: {exc.strerror or exc}")


RUN_SUMMARY_KEYS = (
    "started",
    "ended",
    "wall_s",
    "stage",
    "executor",
    "workers",
    "cells",
    "source",
    "stages",
)
"""What ``run.json`` keeps of each earlier invocation (``earlier_runs``)."""


def _earlier_runs(path: Path) -> list[dict[str, Any]]:
    """The invocations before this one, oldest first, from the ``run.json`` it replaces.

    A grid resumed across sessions keeps the wall time and cell counts of every run; each entry
    holds :data:`RUN_SUMMARY_KEYS` (``stages`` since 2026-12-18, with the cells each ran and
    their measured and estimated times: :class:`~baselines.grid.stages.StageReport`), the
    machine's CPU (model and vector flags, since
    2026-12-18) and CPU count, its speed (:func:`~baselines.grid.estimates.machine_speed`,
    ``None`` before 2026-12-16 and on Ray) and whether it was given by ``--machine-speed``.
    """
    old = read_json(path)
    if old is None:
        return []
    earlier = [r for r in old.get("earlier_runs", []) if isinstance(r, dict)]
    summary = {k: old[k] for k in RUN_SUMMARY_KEYS if k in old}
    machine = old.get("machine", {})
    for key in ("cpu_model", "cpu_vector_flags", "cpu_count", "speed"):
        summary[key] = machine.get(key)
    summary["speed_given"] = machine.get("speed_given", False)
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
    atomic_write_json(out / "run.json", run_info)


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
        if keys := other_configuration(out, preset):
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
    say(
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
            reports["collect"] = collect_stage(preset, out, get_executor, every)
        if args.stage in ("offline", "all"):
            collect = reports.get("collect", StageReport())
            failed_collect = {f["cell"] for f in collect.failures}
            reports["offline"] = offline_stage(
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
        say(f"wrote {paths[name]}")
    if busy:
        say(
            f"{busy} cells not run: another invocation is running them or their datasets "
            "(its outputs will hold them; a rerun after it runs what it left)"
        )
    if failed:
        say(f"{failed} cells failed; a rerun retries them")
    return 1 if failed or busy else 0


if __name__ == "__main__":
    sys.exit(main())
