"""What the cells cost: the rates measured on the reference machine, this machine's speed."""

from __future__ import annotations

import dataclasses
import functools
import statistics
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from baselines.atomic import read_json
from baselines.cell_progress import minutes_text
from baselines.grid.cells import (
    Cell,
    collect_cells,
    collect_json_path,
    finished_cells,
    is_finished,
    offline_cells,
    offline_curve_path,
)
from baselines.grid.presets import EPISODE_STEPS, PPS_SAMPLERS, Preset, other_configuration
from baselines.grid.workers import missing_datasets
from baselines.torch_threads import torch_on_threads
from pps_explore.provenance import host_info

__all__ = [
    "CELL_SETUP_S",
    "ENV_STEP_S",
    "EVAL_POLICY_S",
    "Estimate",
    "OFFLINE_UPDATES_PER_S",
    "PPS_STEPS_PER_S",
    "REFERENCE_GEMM_GFLOPS",
    "SB3_STEPS_PER_S",
    "cell_seconds",
    "describe",
    "describe_progress",
    "estimate",
    "machine_speed",
    "measured_paces",
    "rates_note",
    "recorded_host",
    "recorded_wall_s",
    "schedule_seconds",
]

# Measured on the reference machine (see baselines.reproduce's docstring); only for estimates
# and the cells' order.
SB3_STEPS_PER_S = 70.0  # 37.5 until 2026-12-15: paper cells under an unrecorded load
OFFLINE_UPDATES_PER_S = 80.0
PPS_STEPS_PER_S = {
    "DoubleIntegrator": 3000.0,
    "PlanarArm": 1000.0,
    "Acrobot-cont": 5000.0,
    "MountainCar-cont": 7000.0,
}
"""PPS collection, transitions per second, per env (other envs: the slowest of these): 10^5
over the median recorded wall time, less :data:`CELL_SETUP_S`, of the paper preset's ten PPS
collect cells of that env (41.9, 109.3, 30.4 and 24.0 s; 38 of the 40 ran on 2026-12-12). The
planner steps the env for every transition, and the arm's step (RK4 with its joint stops) is
the costliest (:data:`ENV_STEP_S`). Until 2026-12-22 one rate, 4,000, for every env, which put
the arm's cells at a third of their time."""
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


# --------------------------------------------------------------------------- estimates


@dataclass(frozen=True)
class Estimate:
    """Estimated cost of a preset (:mod:`baselines.reproduce` says how the rates were measured).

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
        rate = PPS_STEPS_PER_S.get(cell.env, min(PPS_STEPS_PER_S.values()))
        return CELL_SETUP_S + preset.collect_steps / rate
    work = preset.collect_steps / SB3_STEPS_PER_S
    return CELL_SETUP_S + work + _n_evals(preset.collect_steps, preset.eval_every) * episode


def _kind(cell: Cell) -> str:
    """``collect_pps``, ``collect_sb3`` or ``offline``: the estimate's kinds of cell."""
    if cell.stage == "offline":
        return "offline"
    return "collect_pps" if cell.collector in PPS_SAMPLERS else "collect_sb3"


def _record(out: Path, cell: Cell) -> tuple[float | None, dict[str, Any] | None]:
    """The wall time and host the finished ``cell``'s record in ``out`` gives (one read)."""
    if cell.stage == "offline":
        record, key = read_json(offline_curve_path(out, cell).with_suffix(".json")), "wall_time_s"
    else:
        record, key = read_json(collect_json_path(out, cell)), "wall_s"
    if not isinstance(record, dict):
        return None, None
    value, host = record.get(key), record.get("host")
    if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
        value = None
    return (None if value is None else float(value)), (host if isinstance(host, dict) else None)


def recorded_wall_s(out: Path, cell: Cell) -> float | None:
    """The wall time the finished ``cell``'s record in ``out`` gives, ``None`` if none.

    A collect cell's is its JSON's ``wall_s`` (of the collection that made the record: a
    re-collection that gives the same dataset keeps it); an offline cell's is its learner's
    ``wall_time_s`` (setup, training, evaluations; not a re-collection of its dataset).
    """
    return _record(out, cell)[0]


def recorded_host(out: Path, cell: Cell) -> dict[str, Any] | None:
    """The kind of machine that took the time :func:`recorded_wall_s` gives, if recorded.

    :func:`~pps_explore.provenance.host_info` of the worker; ``None`` for records made
    before cells recorded it (2026-12-18).
    """
    return _record(out, cell)[1]


_Timed = list[tuple[tuple[str, str], float, dict[str, Any] | None]]
"""Each timed finished cell's (kind, env), pace (measured / reference estimate) and host."""


def _timed_cells(preset: Preset, out: Path) -> _Timed:
    """Every finished cell in ``out`` with a recorded time, its record read once."""
    timed: _Timed = []
    for cell in finished_cells(out):
        wall_s, host = _record(out, cell)
        if wall_s is not None:
            ratio = wall_s / _reference_cell_seconds(preset, cell)
            timed.append(((_kind(cell), cell.env), ratio, host))
    return timed


def _paces(
    timed: _Timed, host: Mapping[str, Any] | None = None
) -> dict[tuple[str, str], list[float]]:
    """:func:`measured_paces` of the cells :func:`_timed_cells` gave."""
    paces: dict[tuple[str, str], list[float]] = {}
    for key, ratio, their_host in timed:
        if host is None or their_host == dict(host):
            paces.setdefault(key, []).append(ratio)
    return paces


def measured_paces(
    preset: Preset, out: Path, host: Mapping[str, Any] | None = None
) -> dict[tuple[str, str], list[float]]:
    """Measured over estimated time of every finished cell in ``out`` with a recorded time.

    Keyed by (kind, env) (kinds as :class:`Estimate` counts them); each value is a cell's
    :func:`recorded_wall_s` over its :func:`cell_seconds` at speed 1, that is, how many times
    the reference machine's estimate it took, on whatever machine ran it; with ``host``, only
    the cells whose :func:`recorded_host` is ``host``. All the finished cells in ``out``
    count, not only ``preset``'s envs and seeds (``out`` must hold ``preset``'s
    configuration: :func:`~baselines.grid.presets.other_configuration`).
    """
    return _paces(_timed_cells(preset, out), host)


def host_paced_seconds(
    preset: Preset, out: Path, cells: Sequence[Cell], host: Mapping[str, Any] | None = None
) -> tuple[list[float | None], int]:
    """Each of ``cells``' time at the pace this kind of machine kept on cells like it.

    For each cell, the median :func:`measured_paces` of the finished cells in ``out`` of its
    kind and env that ran on ``host`` (:func:`~pps_explore.provenance.host_info`'s record;
    this machine if ``None``) times its estimate at the reference rates, in ``cells``' order
    (``None`` where no such cell finished: the GEMM-scaled estimate is then all a run can
    say), and how many finished cells those medians rest on. A run's stage line adds it
    where every cell has one, and each cell's start line where it has one, beside that
    estimate, which stays the one ``run.json``'s ``estimated_s`` and each cell's
    measured/estimated use.
    """
    own = _paces(_timed_cells(preset, out), host_info() if host is None else dict(host))
    keys = {(_kind(cell), cell.env) for cell in cells} & own.keys()
    return [_own_seconds(preset, cell, own) for cell in cells], sum(len(own[k]) for k in keys)


def _own_seconds(
    preset: Preset, cell: Cell, own: dict[tuple[str, str], list[float]]
) -> float | None:
    """``cell``'s estimate at the median of ``own``'s paces of its kind and env, or None."""
    mine = own.get((_kind(cell), cell.env))
    return statistics.median(mine) * _reference_cell_seconds(preset, cell) if mine else None


def _paced_seconds(
    preset: Preset, cell: Cell, paces: dict[tuple[str, str], list[float]]
) -> float | None:
    """``cell``'s estimate at the median pace of its kind and env (else of its kind), or None."""
    kind = _kind(cell)
    ratios = paces.get((kind, cell.env)) or [
        r for (k, _), values in paces.items() if k == kind for r in values
    ]
    if not ratios:
        return None
    return statistics.median(ratios) * _reference_cell_seconds(preset, cell)


def _relative_pace(
    own: dict[tuple[str, str], list[float]], paces: dict[tuple[str, str], list[float]]
) -> float:
    """How many times the median pace of all machines one host's cells took (median).

    Each of the host's cells (``own``) over the median of all the cells of its kind and env
    (``paces``, which holds ``own``'s).
    """
    return statistics.median(
        r / statistics.median(paces[key]) for key, values in own.items() for r in values
    )


def _pace_spans(paces: dict[tuple[str, str], list[float]]) -> str:
    """Each kind's range of per-env median paces: ``collect_pps 0.69 to 3.12, ...``."""
    kinds = []
    for kind in ("collect_pps", "collect_sb3", "offline"):
        medians = [statistics.median(v) for (k, _), v in paces.items() if k == kind]
        if medians:
            low, high = min(medians), max(medians)
            span = f"{low:.2f}" if f"{low:.2f}" == f"{high:.2f}" else f"{low:.2f} to {high:.2f}"
            kinds.append(f"{kind} {span}")
    return ", ".join(kinds)


def _host_text(host: Mapping[str, Any]) -> str:
    model = host.get("cpu_model") or "CPU model unknown"
    count = host.get("cpu_count")
    return f"{model}, {count} CPU{'s' * (count != 1)}" if count else model


def estimate(preset: Preset, speed: float = 1.0) -> Estimate:
    """Worker-seconds of every stage of ``preset``, at the measured rates over ``speed``.

    The rates are for the paper's network sizes; the smoke preset's tiny networks run
    faster than estimated. ``speed``: see :func:`machine_speed`.
    """
    cells = {"collect_pps": 0, "collect_sb3": 0, "offline": 0}
    secs = dict.fromkeys(cells, 0.0)
    for cell in collect_cells(preset) + offline_cells(preset):
        key = _kind(cell)
        cells[key] += 1
        secs[key] += cell_seconds(preset, cell, speed)
    return Estimate(cells=cells, worker_s=secs)


def schedule_seconds(seconds: Sequence[float], workers: int) -> float:
    """Estimated wall time of cells of ``seconds`` each, longest first on ``workers``.

    Each cell starts on the worker that frees up first, as
    :func:`baselines.grid.stages.run_cells` runs them; unlike :meth:`Estimate.wall_minutes`
    this counts the last, partly idle round.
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


def rates_note(speed: float, given: bool = False) -> str:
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
        f"{rates_note(speed, speed_given)}"
    )
    return "\n".join(lines)


def describe_progress(
    preset: Preset,
    out: Path,
    stage: str,
    workers: int,
    speed: float = 1.0,
    speed_given: bool = False,
    host: Mapping[str, Any] | None = None,
) -> str:
    """What a run of ``preset`` (its envs, seeds, collectors) would still do in ``out``.

    Per stage: the cells already finished and those to run, with their estimated worker-minutes; for
    the offline stage also the datasets that are not in the local Minari root as their collect
    records describe them (absent, or of another size, coverage or digest), which it re-collects
    first (collection is deterministic on one kind of CPU). The wall time is
    :func:`schedule_seconds` of each stage on ``workers``, the stages one after the other, as
    :func:`baselines.reproduce.main` runs them.
    Where finished cells in ``out`` recorded their wall times, a last line gives the same
    remainder at the pace they kept (:func:`measured_paces`: each cell at the median of its kind
    and env, else of its kind, else at ``speed``'s rates). Where some of them ran on a machine
    like this one (the same :func:`~pps_explore.provenance.host_info`), one more line gives it
    at their pace: each cell at the median of this host's cells of its kind and env, else at
    the line before's pace times the median of this host's cells over the pace of all the
    cells of their kind and env. Reads ``out`` and the Minari root; writes nothing.

    Args:
        preset: The preset with the grid's axes as selected (``--envs`` etc.).
        out: The results directory.
        stage: ``collect``, ``offline`` or ``all``.
        workers: Cells at once.
        speed: This machine's speed (:func:`machine_speed`); the estimates divide by it.
        speed_given: ``speed`` came from ``--machine-speed`` (said so in the last line).
        host: The machine to give the pace of (:func:`~pps_explore.provenance.host_info`'s
            record); this one if ``None``.
    """
    lines = [f"progress in {out} (stage {stage}, {workers} workers):"]
    if keys := other_configuration(out, preset):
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
        recollect = missing_datasets(
            preset, [c for c in todo if c.collect_cell() not in collect_todo], out
        )
        stages += [("re-collect", recollect, recollect), ("offline", cells, todo)]
    timed = _timed_cells(preset, out)  # each record read once, for both lines
    paces = _paces(timed)
    here = host_info() if host is None else dict(host)
    own = _paces(timed, here)
    relative = _relative_pace(own, paces) if own else 1.0
    total_s = wall_s = 0.0
    paced_total_s = paced_wall_s = own_total_s = own_wall_s = 0.0
    unpaced = borrowed = 0
    for name, cells, todo in stages:
        seconds = [cell_seconds(preset, c, speed) for c in todo]
        total_s += sum(seconds)
        wall_s += schedule_seconds(seconds, workers)
        paced = [_paced_seconds(preset, c, paces) for c in todo]
        unpaced += sum(p is None for p in paced)
        paced_s = [s if p is None else p for p, s in zip(paced, seconds, strict=True)]
        paced_total_s += sum(paced_s)
        paced_wall_s += schedule_seconds(paced_s, workers)
        own_s = []
        for cell, secs, p in zip(todo, paced_s, paced, strict=True):
            mine = _own_seconds(preset, cell, own)
            if mine is not None:
                own_s.append(mine)
            else:
                borrowed += p is not None
                own_s.append(secs if p is None else relative * secs)
        own_total_s += sum(own_s)
        own_wall_s += schedule_seconds(own_s, workers)
        if name == "re-collect":
            if todo:
                lines.append(
                    f"  {name:12s} {len(todo)} dataset{'s' * (len(todo) != 1)} not in the "
                    "local Minari root as recorded, "
                    f"collected again first (~{sum(seconds) / 60:,.0f} worker-minutes)"
                )
            continue
        lines.append(
            f"  {name:12s} {len(cells) - len(todo)} of {len(cells)} cells finished, "
            f"{len(todo)} to run (~{sum(seconds) / 60:,.0f} worker-minutes)"
        )
    lines.append(
        f"  {'remaining':12s} ~{total_s / 60:,.0f} worker-minutes, "
        f"{minutes_text(wall_s)} with {workers} workers, {rates_note(speed, speed_given)}"
    )
    if not paces:
        return "\n".join(lines)
    rest = ""
    if unpaced:
        rest = f"; {unpaced} cell{'s' * (unpaced != 1)} with no finished cell of their kind at"
        rest += " the rates above"
    lines.append(
        f"  {'at the pace':12s} ~{paced_total_s / 60:,.0f} worker-minutes, "
        f"{minutes_text(paced_wall_s)} with {workers} workers, at the pace of the "
        f"{sum(map(len, paces.values()))} finished cells here, on whatever machines ran them "
        f"(recorded time / reference estimate, median per env: {_pace_spans(paces)}){rest}"
    )
    if own:
        rest = ""
        if borrowed:
            rest = (
                f"; {borrowed} cell{'s' * (borrowed != 1)} of a kind or env this host has not "
                f"run at the pace above x{relative:.2f} (its cells' median against all cells')"
            )
        if unpaced:
            rest += f"; {unpaced} at the rates above"
        lines.append(
            f"  {'on this host':12s} ~{own_total_s / 60:,.0f} worker-minutes, "
            f"{minutes_text(own_wall_s)} with {workers} workers, at the pace of the "
            f"{sum(map(len, own.values()))} of them that ran on a machine like this one "
            f"({_host_text(here)}; median per env: {_pace_spans(own)}){rest}"
        )
    return "\n".join(lines)
