"""One cell in a worker process: collect a dataset, or train a learner offline on one."""

from __future__ import annotations

import contextlib
import io
import json
import logging
import os
import sys
import threading
import time
import traceback
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from baselines.atomic import atomic_write_json, atomic_write_text, read_json
from baselines.cell_progress import ProgressWriter
from baselines.grid.cells import (
    Cell,
    collect_json_path,
    dataset_id,
    direct_curve_path,
    error_path,
    offline_curve_path,
    progress_path,
)
from baselines.grid.presets import ALL_COLLECTORS, PPS_SAMPLERS, SB3_COLLECTORS, Preset
from pps_explore.provenance import host_info

__all__ = [
    "DIGEST_KEY",
    "REPLACED_KEYS",
    "THREAD_VARS",
    "TIMING_KEYS",
    "dataset_ready",
    "init_worker",
    "missing_datasets",
    "ray_cell",
    "recorded_coverage",
    "recorded_digest",
    "replaced_summary",
    "run_cell",
]

THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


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


def _rel(out: Path, path: Path) -> str:
    try:
        return str(path.relative_to(out))
    except ValueError:
        return str(path)


def dataset_ready(
    ds_id: str, steps: int, coverage: float | None = None, digest: str | None = None
) -> bool:
    """Whether the local Minari root holds ``ds_id`` with ``steps`` transitions.

    With ``coverage`` (what the dataset's collect record says), the dataset's own
    ``coverage`` metadata must also be that: a dataset of the right size that another
    machine's arithmetic made otherwise (or another run left in the root) is not the one
    the record describes, and an offline cell must not train on it under that record.
    A dataset whose metadata has no coverage is taken by its size alone. With ``digest``
    (the record's :data:`DIGEST_KEY`), the dataset's
    :func:`~pps_explore.data.dataset_digest` must be that too, which tells apart what size
    and coverage cannot: another run that filled the same coverage cells (the car's
    seed-2 DDPG on the eleventh machine of docs/reproduction.md). Records made before
    the digest was recorded have none; their datasets are taken by size and coverage.
    """
    import warnings

    import minari

    from pps_explore.data import dataset_digest

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            dataset = minari.load_dataset(ds_id)
            if int(dataset.total_steps) != steps:
                return False
            stored = (dataset.storage.metadata or {}).get("coverage")
            if coverage is not None and stored is not None and float(stored) != float(coverage):
                return False
            return digest is None or dataset_digest(dataset) == digest
    except Exception:  # missing, half-written or unreadable: collect it again
        return False


def _recorded_dataset(out: Path | None, cell: Cell) -> tuple[float | None, str | None]:
    """The record's coverage and :data:`DIGEST_KEY`, what :func:`dataset_ready` takes.

    From one read of the record of collect cell ``cell`` in ``out``; each ``None`` where
    it has none.
    """
    record = read_json(collect_json_path(out, cell)) if out is not None else None
    record = record if isinstance(record, dict) else {}
    coverage, digest = record.get("coverage"), record.get(DIGEST_KEY)
    return (
        float(coverage) if isinstance(coverage, (int, float)) else None,
        digest if isinstance(digest, str) and digest else None,
    )


def recorded_coverage(out: Path | None, cell: Cell) -> float | None:
    """The coverage the committed record of collect cell ``cell`` in ``out`` says, if any."""
    return _recorded_dataset(out, cell)[0]


def recorded_digest(out: Path | None, cell: Cell) -> str | None:
    """The :data:`DIGEST_KEY` of the record of collect cell ``cell`` in ``out``, if any."""
    return _recorded_dataset(out, cell)[1]


def missing_datasets(preset: Preset, cells: Sequence[Cell], out: Path | None = None) -> list[Cell]:
    """The collect cells of the datasets ``cells`` train on that the local root lacks.

    A dataset counts as missing when :func:`dataset_ready` says so (absent, unreadable,
    of another size or, with ``out``, of another coverage or digest than its record in
    ``out`` says); each collect cell is listed once, in the order of ``cells``.
    """
    needed = dict.fromkeys(c.collect_cell() for c in cells)  # once each, in order
    return [
        c
        for c in needed
        if not dataset_ready(
            dataset_id(preset, c.env, c.collector, c.seed),
            preset.collect_steps,
            *_recorded_dataset(out, c),
        )
    ]


def _collect(
    preset: Preset,
    cell: Cell,
    out: Path,
    progress: ProgressWriter,
    phase: str = "collecting",
) -> dict[str, Any]:
    """Run one collect cell and write its JSON (always replaces its dataset).

    ``progress`` hears of its env steps as the phase ``phase``. A record already there
    is kept where the collection made what it says (wall time and host aside), with the
    online curve's provenance sidecar as it was (it names the run that made them), and
    replaced, its summary kept in ``replaced``, where it did not: another size or
    coverage, or for DDPG and SAC another online curve than the one the record names
    (the returned summary then says ``curve_changed``), as a run on another kind of CPU
    can give at the record's coverage.
    """
    progress.start(phase, preset.collect_steps, "env steps")
    import warnings

    import minari

    from pps_explore import resolve_env_id
    from pps_explore.data import dataset_digest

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
    curve_changed = False  # a PPS cell has no online curve
    side, side_before = None, None  # nor its provenance sidecar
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
            result[DIGEST_KEY] = dataset_digest(dataset)
        else:
            from baselines.collect import (
                SB2_DDPG_KWARGS,
                SB2_DDPG_NOISE_SIGMA,
                SB2_DDPG_POLICY_KWARGS,
                collect,
            )
            from baselines.curves import sidecar_path

            curve = direct_curve_path(out, cell)
            # the online curve the record was made with: a run can give another one at the
            # record's coverage (the car's DDPG never leaves the valley floor), and that
            # curve is then not the record's
            before = curve.read_bytes() if curve.is_file() else None
            side = sidecar_path(curve)
            side_before = side.read_text() if side.is_file() else None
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
            result[DIGEST_KEY] = dataset_digest(minari.load_dataset(ds_id))
            curve_changed = before is not None and curve.read_bytes() != before
    result["wall_s"] = time.perf_counter() - started
    result["host"] = host_info()
    path = collect_json_path(out, cell)
    old = read_json(path)
    if curve_changed or not _same_but_timing(old, result):
        if old is not None:
            result["replaced"] = [*old.get("replaced", []), replaced_summary(old)]
        atomic_write_json(path, result)
    elif side is not None and side_before is not None:
        # the same dataset and online curve: the curve's sidecar goes on naming the run
        # that made them (its wall time, host and commit), as the kept record does
        atomic_write_text(side, side_before)
    return {**result, "curve_changed": True} if curve_changed and old is not None else result


TIMING_KEYS = ("wall_s", "host")
"""A collect record's keys that say how long it took and on what, not what it made."""

DIGEST_KEY = "dataset_sha256"
"""A collect record's key for its dataset's :func:`~pps_explore.data.dataset_digest`.

Records made before 2026-12-25 lack it; :func:`dataset_ready` then goes by size and
coverage, and a re-collection that gives what such a record says keeps it as it is."""

REPLACED_KEYS = ("steps", "episodes", "coverage", "tree_nodes", DIGEST_KEY, "wall_s", "host")
"""What a collect record keeps, in its ``replaced`` list, of each record it replaced."""


def replaced_summary(old: Mapping[str, Any]) -> dict[str, Any]:
    """The :data:`REPLACED_KEYS` of a collect record that a new collection replaces.

    A re-collection that gives another dataset (on another kind of CPU the Acrobot's PPS
    datasets can differ) replaces the cell's record; the new record's ``replaced`` list
    keeps, oldest first, what each earlier record said it made, how long it took and on
    what, so the numbers an earlier table was made of stay in the record.
    """
    return {k: old[k] for k in REPLACED_KEYS if k in old}


def _same_but_timing(old: Mapping[str, Any] | None, new: Mapping[str, Any]) -> bool:
    """Whether a collect record on disk says all ``new`` says but for its :data:`TIMING_KEYS`.

    A re-collection (a fresh Minari root) that gives the same dataset keeps the record of
    the first collection, its wall time and host with it (and its ``replaced`` list), so
    committed results do not change with each machine. A record made before datasets'
    digests were recorded (no :data:`DIGEST_KEY`) is compared without it and kept as it
    is: the new digest is of this machine's dataset, which the old record cannot vouch for.
    """
    if old is None:
        return False
    fresh = json.loads(json.dumps(dict(new), sort_keys=True, default=str))
    ignored = (*TIMING_KEYS, "replaced", *(() if DIGEST_KEY in old else (DIGEST_KEY,)))
    return {k: v for k, v in old.items() if k not in ignored} == {
        k: v for k, v in fresh.items() if k not in ignored
    }


def _offline(preset: Preset, cell: Cell, out: Path, progress: ProgressWriter) -> dict[str, Any]:
    """Run one offline cell (its collect cell first if the dataset is missing)."""
    import warnings

    from baselines.offline import train_offline

    started = time.perf_counter()
    ds_id = dataset_id(preset, cell.env, cell.collector, cell.seed)
    recollected = False
    collect = cell.collect_cell()
    if not dataset_ready(ds_id, preset.collect_steps, *_recorded_dataset(out, collect)):
        _collect(preset, collect, out, progress, "re-collecting its dataset")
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


def ray_cell(preset: Preset, cell: Cell, out_dir: str) -> dict[str, Any]:
    """:func:`run_cell` in a Ray task (the task sets its threads first)."""
    init_worker()
    return run_cell(preset, cell, out_dir)
