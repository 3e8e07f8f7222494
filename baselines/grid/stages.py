"""The collect and offline stages: cells taken under locks, longest first, with progress."""

from __future__ import annotations

import functools
import math
import os
import platform
import sys
import time
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from baselines.atomic import read_json
from baselines.cell_progress import (
    minutes_text,
    progress_line,
    read_progress,
)
from baselines.cli_common import one_line
from baselines.grid.cells import (
    Cell,
    collect_cells,
    collect_json_path,
    error_path,
    is_finished,
    offline_cells,
    progress_path,
)
from baselines.grid.estimates import (
    cell_seconds,
    host_paced_seconds,
    rates_note,
    schedule_seconds,
)
from baselines.grid.presets import PROG, Preset
from baselines.grid.workers import missing_datasets

__all__ = [
    "CELL_LOCKS",
    "PROGRESS_EVERY_MIN",
    "StageReport",
    "collect_stage",
    "offline_stage",
    "run_cells",
    "say",
    "try_cell_lock",
]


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
    """Cells not run because another invocation held them (:func:`try_cell_lock`)."""
    ran: list[dict[str, Any]] = field(default_factory=list)
    """The cells that finished here, in the order they did: ``cell`` (its label), ``wall_s``
    (its record's) and ``estimated_s`` (its estimate at this run's speed, as its progress
    line printed it), so that ``run.json`` keeps each cell's measured/estimated ratio. The
    offline stage's list begins with the collect cells it re-ran (their labels say
    ``collect``); their ``wall_s`` is this run's, which the collect record keeps only where
    the dataset differed from the record's (a record the re-collection matches keeps the
    first collection's time)."""


def say(text: str) -> None:
    """Print a progress line now (the output may be a log file, read while the grid runs)."""
    print(text, flush=True)


PROGRESS_EVERY_MIN = 10.0
"""Default of ``--progress-every``: minutes between the progress lines on running cells."""

CELL_LOCKS = ".locks"
"""The directory of an out dir that holds the cells' lock files (:func:`try_cell_lock`)."""


def _cell_lock_path(out: Path, cell: Cell) -> Path:
    return out / CELL_LOCKS / cell.stage / cell.env / f"{cell.name}.lock"


def try_cell_lock(out: Path, cell: Cell) -> tuple[IO[str] | None, str]:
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

    A first line says how many and their estimated wall time (:func:`cell_seconds` at the
    executor's speed), and, on a local executor, at the pace this kind of machine kept where
    every cell has finished cells of its kind and env from one (:func:`host_paced_seconds`);
    each cell's start line likewise, where its kind and env have some.
    Failures are printed in one line each and recorded in ``report``; the other cells go on. Each
    cell is locked while it runs (:func:`try_cell_lock`): one that another invocation holds is not
    run here (``report.busy``), and one that ``finished`` says is done once its lock is taken
    (default :func:`~baselines.grid.cells.is_finished`: another invocation finished it since the
    to-do list was made) is skipped. Every ``progress_every`` seconds (``None`` or 0: never) each
    running cell gets a line on how far it is (:func:`baselines.cell_progress.progress_line`), and
    each finished one a line with its wall time beside its estimate (their ratio: above 1, the
    cell took longer than estimated), so that a run shows how far the estimates hold here.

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
    used = min(executor.workers, len(queue))  # no more run at once than there are cells
    here = ""  # the GEMM ratio holds loosely: cells this machine ran give a second estimate
    own: dict[Cell, float | None] = {}  # each cell's own-pace estimate, for its start line
    if getattr(executor, "local", False):
        seconds, n = host_paced_seconds(preset, out, queue)
        own = dict(zip(queue, seconds, strict=True))
        known = [s for s in seconds if s is not None]
        if len(known) == len(seconds):
            here = (
                f"; {minutes_text(schedule_seconds(known, executor.workers))} at the pace of "
                f"the {n} finished cell{'s' * (n != 1)} of "
                f"{'their' if len(queue) != 1 else 'its'} kind and env that ran on a machine "
                "like this one"
            )
    say(
        f"{title}: running {len(queue)} cell{'s' * (len(queue) != 1)} on {used} "
        f"{executor.description if used != 1 else executor.description_one}, "
        f"{minutes_text(wall)} {rates_note(speed, getattr(executor, 'speed_given', False))}"
        f"{here}"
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
                mine = own.get(cell)
                pace = "" if mine is None else f"; {minutes_text(mine)} at this machine's pace"
                say(f"[{title}] started {cell.label} ({minutes_text(secs[cell])}{pace})")
            if not running:
                continue
            if time.monotonic() >= next_report:
                for cell in running.values():
                    line = progress_line(
                        cell.label,
                        read_progress(progress_path(out, cell)),
                        time.monotonic() - started[cell],
                    )
                    say(f"[{title}] {line}")
                next_report = time.monotonic() + every
            timeout = None if math.isinf(next_report) else max(0.0, next_report - time.monotonic())
            for handle, result, exc in executor.wait(list(running), timeout=timeout):
                cell = running.pop(handle)
                started.pop(cell)
                locks.pop(cell).close()
                n_done += 1
                if exc is not None:
                    report.failed += 1
                    message = one_line(exc)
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
                wall_s = float(result.get("wall_s", 0.0))
                report.worker_s += wall_s
                report.ran.append({"cell": cell.label, "wall_s": wall_s, "estimated_s": secs[cell]})
                extra = ""
                if result.get("coverage") is not None:
                    extra = f", coverage {result['coverage']:.1f} %"
                elif "final_return" in result:
                    extra = f", final return {result['final_return']:.4g}"
                say(
                    f"[{title} {n_done}/{len(cells)}] {cell.label} done in {wall_s:.1f} s "
                    f"(estimated {minutes_text(secs[cell])}, measured/estimated "
                    f"{wall_s / secs[cell]:.2f}){extra}"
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
    lock, holder = try_cell_lock(out, cell)
    if lock is None:
        report.busy.append(cell.label)
        say(f"[{title}] {cell.label} is running in another invocation ({holder}): not run here")
        return False
    if finished(cell):
        lock.close()
        report.skipped += 1
        say(f"[{title}] {cell.label} was finished by another invocation meanwhile: skipped")
        return False
    locks[cell] = lock
    return True


def _to_run(cells: Sequence[Cell], out: Path, report: StageReport, title: str) -> list[Cell]:
    """The stage's ``cells`` not finished in ``out``; counts the others into ``report``."""
    todo = [c for c in cells if not is_finished(out, c)]
    report.cells, report.skipped = len(cells), len(cells) - len(todo)
    say(f"{title}: {report.skipped} of {report.cells} cells already finished, skipped")
    return todo


def collect_stage(
    preset: Preset,
    out: Path,
    get_executor: Callable[[], Any],
    progress_every: float | None = None,
) -> StageReport:
    """The collect cells not finished in ``out``.

    ``progress_every``: as :func:`run_cells` takes it.
    """
    report = StageReport()
    start = time.perf_counter()
    todo = _to_run(collect_cells(preset), out, report, "collect")
    run_cells(todo, preset, out, get_executor, report, "collect", progress_every=progress_every)
    report.wall_s = time.perf_counter() - start
    return report


def _not_run_busy(report: StageReport, cell: Cell, what: str) -> None:
    """Record an offline cell left alone because another invocation runs ``what``."""
    report.busy.append(cell.label)
    say(f"[offline] {cell.label} not run: {what} is running in another invocation")


def offline_stage(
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
    todo = _to_run(offline_cells(preset), out, report, "offline")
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
    missing = missing_datasets(preset, runnable, out)
    if missing:
        if len(missing) == 1:
            words = ("dataset is", "its record describes it", "its collect cell")
        else:
            words = ("datasets are", "their records describe them", "their collect cells")
        say(
            f"offline: {len(missing)} {words[0]} not in the local Minari root as {words[1]}; "
            f"re-running {words[2]} first (collection is deterministic on one kind of CPU)"
        )
        old = {c: read_json(collect_json_path(out, c)) for c in missing}
        sub = StageReport()
        results = run_cells(
            missing,
            preset,
            out,
            get_executor,
            sub,
            "re-collect",
            finished=lambda c: not missing_datasets(preset, [c], out),  # collected elsewhere
            progress_every=progress_every,
        )
        report.recollected = sub.done
        report.worker_s += sub.worker_s
        report.ran += sub.ran
        for cell, result in results.items():
            before = (old.get(cell) or {}).get("coverage")
            if before is not None and before != result.get("coverage"):
                change = f"coverage {result.get('coverage')} this time, {before} before"
            elif result.get("curve_changed"):
                change = f"another online curve this time, at its record's coverage {before}"
            else:
                continue
            print(
                f"{PROG}: warning: {cell.label} gave {change} (made on another kind of CPU? "
                "docs/getting-started.md)",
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
