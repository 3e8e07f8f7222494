"""The cells of a preset: one unit of work each, and where it writes its files."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from baselines.cell_progress import PROGRESS_DIR
from baselines.grid.presets import PPS_SAMPLERS, Preset

__all__ = [
    "Cell",
    "collect_cells",
    "collect_json_path",
    "dataset_id",
    "direct_curve_path",
    "env_slug",
    "error_path",
    "finished_cells",
    "is_finished",
    "offline_cells",
    "offline_curve_path",
    "progress_path",
]

# --------------------------------------------------------------------------- cells


@dataclass(frozen=True)
class Cell:
    """One unit of work.

    Attributes:
        stage: ``"collect"`` or ``"offline"``.
        env: Env alias.
        collector: Collector of the dataset (one of :data:`~baselines.grid.presets.ALL_COLLECTORS`).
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


_CELL_FILE = re.compile(r"^(?P<collector>[a-z0-9_-]+?)-s(?P<seed>\d+)(?:--(?P<learner>.+))?$")


def finished_cells(out: Path) -> list[Cell]:
    """Every finished cell whose files are in ``out``, of whatever envs, seeds and collectors.

    Collect cells from ``cells/collect/<env>/*.json``, offline cells from
    ``curves/<env>/*--<learner>.csv`` (not ``--direct``), each as :func:`is_finished` says;
    sorted by stage, env and name.
    """
    cells = []
    for path in (out / "cells" / "collect").glob("*/*.json"):
        m = _CELL_FILE.match(path.stem)
        if m is not None and m["learner"] is None:
            cells.append(Cell("collect", path.parent.name, m["collector"], int(m["seed"])))
    for path in (out / "curves").glob("*/*.csv"):
        m = _CELL_FILE.match(path.stem)
        if m is not None and m["learner"] not in (None, "direct"):
            cell = Cell("offline", path.parent.name, m["collector"], int(m["seed"]), m["learner"])
            cells.append(cell)
    cells = [c for c in cells if is_finished(out, c)]
    return sorted(cells, key=lambda c: (c.stage, c.env, c.name))
