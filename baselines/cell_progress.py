"""How far a running grid cell is: a file its worker writes and its driver reads.

A cell of the paper preset runs for one to three hours on one core, and the driver of
``python -m baselines.reproduce`` otherwise prints a line only when a cell starts and when
it ends. So the worker writes where the cell is (its phase, the steps done of the total,
the return of the last evaluation) to ``<out>/.progress/<stage>/<env>/<cell>.json``: at
every evaluation of an SB3 collector or an offline learner, and at most every few seconds
while PPS explores. The driver reads it every ``--progress-every`` minutes and prints
:func:`progress_line`. The file is written atomically and removed when the cell ends;
writing it never fails a cell. Where the driver cannot see its workers' files (a Ray
cluster without a shared file system) the line says that no progress was reported.
"""

from __future__ import annotations

import contextlib
import json
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

from baselines.atomic import atomic_write_text, read_json

__all__ = [
    "PROGRESS_DIR",
    "Progress",
    "ProgressWriter",
    "minutes_text",
    "progress_line",
    "read_progress",
]

PROGRESS_DIR = ".progress"
"""The directory of an out dir that holds the running cells' progress files."""


@dataclass(frozen=True)
class Progress:
    """Where a running cell was at its last report.

    Attributes:
        phase: What it is doing: ``"collecting"``, ``"re-collecting its dataset"``
            (an offline cell whose dataset is not in the local Minari root) or
            ``"training"``.
        unit: What ``done`` and ``total`` count: ``"env steps"`` or ``"updates"``.
        done: Steps done in the phase.
        total: Steps the phase takes.
        phase_started: When the phase began (seconds since the epoch).
        time: When this report was written (seconds since the epoch).
        eval_step: The step of the last evaluation in the phase, if any.
        eval_return: Its mean return.
    """

    phase: str
    unit: str
    done: int
    total: int
    phase_started: float
    time: float
    eval_step: int | None = None
    eval_return: float | None = None

    def seconds_left(self, now: float) -> float | None:
        """The phase's remaining time at the pace so far; ``None`` before its first step."""
        if self.done <= 0 or self.time <= self.phase_started:
            return None
        pace = (self.time - self.phase_started) / self.done
        return max(0.0, pace * (self.total - self.done) - max(0.0, now - self.time))


class ProgressWriter:
    """Writes a cell's :class:`Progress` to ``path`` (``None``: writes nothing).

    Args:
        path: The progress file.
        min_interval_s: :meth:`update` writes at most this often, but an evaluation at
            once.
        clock: Seconds since the epoch (tests pass their own).
    """

    def __init__(
        self,
        path: Path | None,
        min_interval_s: float = 5.0,
        clock: Callable[[], float] = time.time,
    ) -> None:
        """Nothing is written before :meth:`start`."""
        self.path = path
        self.min_interval_s = min_interval_s
        self.clock = clock
        self._progress: Progress | None = None
        self._written = -math.inf

    def start(self, phase: str, total: int, unit: str) -> None:
        """Begin a phase of ``total`` ``unit`` (written at once)."""
        now = self.clock()
        self._progress = Progress(phase, unit, 0, int(total), now, now)
        self._write()

    def update(self, done: int, eval_return: float | None = None) -> None:
        """``done`` steps of the phase so far; ``eval_return``: an evaluation at ``done``."""
        if self._progress is None:
            return
        now = self.clock()
        changes: dict[str, Any] = {"done": int(done), "time": now}
        if eval_return is not None:
            changes.update(eval_step=int(done), eval_return=float(eval_return))
        self._progress = replace(self._progress, **changes)
        if eval_return is not None or now - self._written >= self.min_interval_s:
            self._write()

    def point(self, point: Any) -> None:
        """An evaluation (a :class:`baselines.curves.CurvePoint`): written at once."""
        self.update(point.step, point.mean_return)

    def close(self) -> None:
        """Remove the file (the cell ended)."""
        if self.path is not None:
            with contextlib.suppress(OSError):
                self.path.unlink(missing_ok=True)

    def _write(self) -> None:
        if self.path is None or self._progress is None:
            return
        self._written = self.clock()
        with contextlib.suppress(OSError):  # a full disk or a lost mount: no progress
            text = json.dumps(asdict(self._progress)) + "\n"
            atomic_write_text(self.path, text, durable=False)


def read_progress(path: Path) -> Progress | None:
    """The progress in ``path``; ``None`` where there is none (or it cannot be read)."""
    data = read_json(path)
    if not isinstance(data, dict):
        return None
    try:
        return Progress(**data)
    except TypeError:  # another version's fields
        return None


def minutes_text(seconds: float, approx: bool = True) -> str:
    """``<1 min``, ``~12 min`` or ``~2.3 h`` (``approx=False``: without the ``~``)."""
    minutes = seconds / 60.0
    if minutes < 1:
        return "<1 min"
    text = f"{minutes / 60.0:.1f} h" if minutes >= 90 else f"{minutes:.0f} min"
    return f"~{text}" if approx else text


def progress_line(
    label: str, progress: Progress | None, running_s: float, now: float | None = None
) -> str:
    """One line on a running cell, for the driver.

    Args:
        label: The cell's label (``collect Acrobot-cont/ddpg-s2``).
        progress: Its last report, or ``None``.
        running_s: Seconds since the driver started it.
        now: Seconds since the epoch (default: the clock).

    Returns:
        E.g. ``collect Acrobot-cont/ddpg-s2: collecting, 35,000 of 100,000 env steps
        (35 %) in 31 min, ~58 min left at this pace; return -312.4 at step 35,000``.
    """
    if progress is None:
        return (
            f"{label}: running for {minutes_text(running_s, approx=False)}, "
            "no progress reported yet"
        )
    now = time.time() if now is None else now
    share = progress.done / progress.total if progress.total > 0 else 0.0
    line = (
        f"{label}: {progress.phase}, {progress.done:,} of {progress.total:,} "
        f"{progress.unit} ({100 * share:.0f} %) in "
        f"{minutes_text(max(0.0, progress.time - progress.phase_started), approx=False)}"
    )
    left = progress.seconds_left(now)
    if left is not None:
        line += f", {minutes_text(left)} left at this pace"
    if progress.eval_return is not None and progress.eval_step is not None:
        line += f"; return {progress.eval_return:.4g} at step {progress.eval_step:,}"
    return line
