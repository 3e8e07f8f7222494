"""Argument parsing shared by the ``python -m baselines.<command>`` entry points.

Every bad argument is one line on stderr and exit status 2, like ``pps-explore``.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path
from typing import NoReturn

from pps_explore.cli import (
    OneLineParser,
    non_negative_float,
    non_negative_int,
    parse_count,
    positive_float,
)

__all__ = [
    "OneLineParser",
    "add_eval_arguments",
    "console_script",
    "emit",
    "fail",
    "non_negative_float",
    "non_negative_int",
    "one_line",
    "parse_count",
    "positive_float",
    "positive_int",
]


def positive_int(text: str) -> int:
    """An integer >= 1 (``argparse`` type); accepts ``1e3``-style counts too.

    Its errors name no example value (``argparse`` puts ``argument --workers:`` before
    them): ``1e5`` is a number of steps, not of workers or repeats.
    """
    return parse_count(text, what="", examples="")


def add_eval_arguments(
    parser: argparse.ArgumentParser, *, every: int, episodes: int, unit: str
) -> None:
    """``--eval-every K`` and ``--eval-episodes N``, as the collectors and learners take them.

    Args:
        parser: The parser to extend.
        every: Default of ``--eval-every``.
        episodes: Default of ``--eval-episodes``.
        unit: What ``K`` counts, e.g. ``"env steps"`` or ``"learning steps"``.
    """
    parser.add_argument(
        "--eval-every",
        type=positive_int,
        default=every,
        help=f"{unit} between evaluations (default {every})",
    )
    parser.add_argument(
        "--eval-episodes",
        type=positive_int,
        default=episodes,
        help=f"episodes per evaluation (default {episodes})",
    )


def console_script(name: str = "pps-explore") -> str:
    """Path of the console script ``name`` installed beside this interpreter.

    A subprocess started with it runs the same installation as the caller even where
    the virtual environment is not activated; falls back to ``name`` (looked up on
    ``PATH``) when this interpreter has no such script.
    """
    return shutil.which(name, path=str(Path(sys.executable).parent)) or name


def fail(prog: str, message: str, code: int = 2) -> NoReturn:
    """Print ``prog: error: message`` on stderr and exit with ``code``."""
    print(f"{prog}: error: {message}", file=sys.stderr)
    raise SystemExit(code)


def emit(text: str, out: Path | None) -> None:
    """Print a report, or write it to ``out`` (creating its directory) and say so."""
    if out is None:
        print(text)
        return
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    print(f"wrote {out}")


def one_line(exc: BaseException) -> str:
    """``TypeName: first line of the message`` (a Ray task's error: its task's exception)."""
    cause = getattr(exc, "cause", None)  # a RayTaskError carries the task's exception
    if isinstance(cause, BaseException):
        exc = cause
    text = str(exc).strip()
    first = text.splitlines()[0] if text else ""
    return f"{type(exc).__name__}: {first}" if first else type(exc).__name__
