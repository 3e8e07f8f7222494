"""Figures of the paper reproduction: learning curves, coverage heatmap and PPS trees.

Reads the runner's CSV files and the PPS Minari datasets and writes PNG files:

- :func:`plot_learning_curves`: the paper's learning-curve figure from ``returns.csv``
  (median over seeds and interquartile band per method, one panel per env);
- :func:`plot_coverage_heatmap`: Table 1 as an env x collector heatmap from
  ``coverage.csv``, next to the paper's values on the same color scale;
- :func:`plot_tree` / :func:`plot_trees`: the AQR-RRT tree of a PPS dataset drawn over
  the state space (one Minari episode per tree edge).

Input formats (written by the runner):

- ``coverage.csv``: ``env, collector, seed, steps, coverage, episodes, wall_s, dataset_id``
  (``collector`` in ``pps``, ``ddpg``, ``sac``; ``coverage`` in percent);
- ``returns.csv``: ``env, method, kind, learner, dataset_collector, seed, step,
  mean_return, returns`` (``kind`` is ``direct`` for online DDPG/SAC, where ``step``
  counts env steps = learning steps, or ``indirect`` for SAC(D_DDPG), SAC(D_SAC) and
  PPS trained from a fixed buffer, where ``step`` counts learning steps).

Usage::

    python -m baselines.plots --returns returns.csv --coverage coverage.csv --out-dir figs

Figures are drawn on :class:`matplotlib.figure.Figure` objects with the Agg canvas (no
``pyplot`` state, no GUI backend) and written atomically.
"""

from __future__ import annotations

import csv
import math
import os
import re
import textwrap
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baselines.cli_common import OneLineParser, fail, non_negative_int, positive_int

PROG = "python -m baselines.plots"
DPI = 150
"""Default resolution of the PNG files (dots per inch)."""

ENV_ORDER = ("DoubleIntegrator", "PlanarArm", "Acrobot-cont", "MountainCar-cont")
"""Panel / row order: the paper's; other envs follow in order of appearance."""

METHOD_ORDER = ("DDPG", "SAC", "DDPG-SB2", "SAC(D_DDPG)", "SAC(D_SAC)", "SAC(D_DDPG-SB2)", "PPS")
DIRECT_METHODS = frozenset({"DDPG", "SAC"})
"""Methods that learn online (used when a row's ``kind`` is empty)."""

METHOD_COLORS = {
    "DDPG": "#1f77b4",
    "SAC": "#ff7f0e",
    "SAC(D_DDPG)": "#2ca02c",
    "SAC(D_SAC)": "#9467bd",
    "PPS": "#d62728",
}
_EXTRA_COLORS = ("#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf")

METHOD_LABELS = {
    "SAC(D_DDPG)": r"SAC($\mathcal{D}_\mathrm{DDPG}$)",
    "SAC(D_SAC)": r"SAC($\mathcal{D}_\mathrm{SAC}$)",
    "SAC(D_DDPG-SB2)": r"SAC($\mathcal{D}_\mathrm{DDPG\text{-}SB2}$)",
    "PPS": "PPS (ours)",
}

COLLECTOR_ORDER = ("ddpg", "sac", "pps")

PAPER_COVERAGE: dict[str, dict[str, float]] = {
    "DoubleIntegrator": {"ddpg": 22.5, "sac": 18.9, "pps": 93.7},
    "PlanarArm": {"ddpg": 32.1, "sac": 9.3, "pps": 84.6},
    "Acrobot-cont": {"ddpg": 0.1, "sac": 1.8, "pps": 15.0},
    "MountainCar-cont": {"ddpg": 52.5, "sac": 16.1, "pps": 54.4},
}
"""The paper's Table 1: median state-space coverage (%) of ten runs after 10^5 steps."""

PAPER_COVERAGE_IQR: dict[str, dict[str, float]] = {
    "DoubleIntegrator": {"ddpg": 2.4, "sac": 4.8, "pps": 1.0},
    "PlanarArm": {"ddpg": 3.0, "sac": 2.0, "pps": 0.5},
    "Acrobot-cont": {"ddpg": 0.5, "sac": 3.4, "pps": 0.3},
    "MountainCar-cont": {"ddpg": 8.9, "sac": 3.9, "pps": 1.5},
}
"""The interquartile ranges of Table 1 (the "(± x %)" entries)."""

STATE_NAMES: dict[str, tuple[str, ...]] = {
    "pps_explore/DoubleIntegrator-v0": ("position $p$ (m)", "velocity $v$ (m/s)"),
    "pps_explore/PlanarArm-v0": (
        r"$q_1$ (rad)",
        r"$q_2$ (rad)",
        r"$\dot q_1$ (rad/s)",
        r"$\dot q_2$ (rad/s)",
    ),
    "pps_explore/Acrobot-cont-v0": (
        r"$\theta_1$ (rad)",
        r"$\theta_2$ (rad)",
        r"$\dot\theta_1$ (rad/s)",
        r"$\dot\theta_2$ (rad/s)",
    ),
    "pps_explore/MountainCar-cont-v0": ("position $x$", "velocity $v$"),
}
"""Axis labels of the paper envs' states (from their docstrings); an env with a
``state_names`` attribute of its own overrides these."""

RETURNS_COLUMNS = ("env", "method", "kind", "seed", "step", "mean_return")
COVERAGE_COLUMNS = ("env", "collector", "seed", "coverage")

PANEL_SIZE = (4.2, 3.2)
"""Inches of one learning-curve or tree panel."""
LEGEND_HEIGHT = 1.0
"""Inches below the learning-curve panels for the legend."""

Curve = tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]
"""``(steps, median, q25, q75)`` of one method."""


# --------------------------------------------------------------------------- reading


def read_rows(path: str | os.PathLike[str], required: Sequence[str] = ()) -> list[dict[str, str]]:
    """Read a CSV file into dicts, checking that it has the ``required`` columns.

    Args:
        path: The CSV file.
        required: Column names that must be in the header.

    Returns:
        One dict per row (values are strings).

    Raises:
        FileNotFoundError: If the file does not exist.
        ValueError: If a required column is missing.
    """
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        header = reader.fieldnames or []
        missing = [c for c in required if c not in header]
        if missing:
            raise ValueError(
                f"{path}: missing column(s) {', '.join(missing)} (has: {', '.join(header)})"
            )
        return list(reader)


def _env_alias(env: str) -> str:
    """The alias of a paper env given by Gymnasium id (other names unchanged)."""
    from pps_explore import ALIASES

    by_id = {env_id: alias for alias, env_id in ALIASES.items()}
    return by_id.get(env, env)


def reward_threshold(env: str) -> float | None:
    """The ``reward_threshold`` Gymnasium registers for ``env`` (an alias or an id), if any.

    The paper envs register theirs (``pps_explore.envs.registration``); ``None`` for an
    env without one, or one this process cannot resolve.
    """
    import gymnasium as gym

    from pps_explore.envs import resolve_env_id

    try:
        return gym.spec(resolve_env_id(env)).reward_threshold
    except (ValueError, gym.error.Error):
        return None


def _ordered(names: Iterable[str], order: Sequence[str]) -> list[str]:
    """Distinct ``names``: those in ``order`` first (in that order), then the rest as met."""
    seen = list(dict.fromkeys(names))
    return [n for n in order if n in seen] + [n for n in seen if n not in order]


def _ordered_envs(rows: Iterable[Mapping[str, Any]]) -> list[str]:
    return _ordered((str(r["env"]) for r in rows), ENV_ORDER)


def _step(value: Any) -> int:
    return int(float(value)) if isinstance(value, str) else int(value)


# ----------------------------------------------------------------- learning curves


def row_return(row: Mapping[str, Any]) -> float | None:
    """A row's ``mean_return`` as a float; ``None`` where it is empty or NaN."""
    text = row["mean_return"]
    if isinstance(text, str) and not text.strip():
        return None
    value = float(text)
    return None if math.isnan(value) else value


def legend_labels(rows: Iterable[Mapping[str, Any]], methods: Sequence[str]) -> list[str]:
    """Legend labels of ``methods``, with their seed counts where the methods differ.

    A figure whose methods have different numbers of seeds (the paper grid while it
    runs: PPS at two seeds, DDPG at one) says so in each label, ``PPS (ours), 2 seeds``;
    a count that differs between envs reads ``1-2 seeds``. Methods with one common
    count keep their plain labels. A seed counts where it has a return: one whose rows
    are all empty or NaN draws no curve (:func:`summarise_curves` ignores them), so it
    is not in the count either.

    Args:
        rows: ``returns.csv`` rows (``env``, ``method``, ``seed``, ``mean_return``).
        methods: The methods, in legend order.
    """
    seeds: dict[str, dict[str, set[str]]] = {}
    for r in rows:
        if row_return(r) is None:
            continue
        seeds.setdefault(str(r["method"]), {}).setdefault(str(r["env"]), set()).add(str(r["seed"]))
    counts = {m: sorted({len(s) for s in seeds.get(m, {}).values()}) for m in methods}
    labels = [METHOD_LABELS.get(m, m) for m in methods]
    if len({tuple(c) for c in counts.values()}) <= 1:
        return labels
    out = []
    for m, label in zip(methods, labels, strict=True):
        c = counts[m]
        n = "?" if not c else str(c[0]) if len(c) == 1 else f"{c[0]}-{c[-1]}"
        out.append(f"{label}, {n} seed{'' if n == '1' else 's'}")
    return out


def summarise_curves(
    rows: Iterable[Mapping[str, Any]], *, env: str | None = None
) -> dict[str, Curve]:
    """Median and interquartile range over seeds of each method's evaluation returns.

    Seeds may be evaluated at different steps: the steps of a method are the union of
    its seeds' steps, and the statistics at a step use the seeds evaluated there (one
    seed: the band collapses onto the median). Rows of the same method, seed and step
    are averaged first; rows whose ``mean_return`` is empty or NaN are ignored.

    Args:
        rows: ``returns.csv`` rows (``method``, ``seed``, ``step``, ``mean_return``;
            strings or numbers), all of one env unless ``env`` selects one.
        env: Keep only the rows of this env.

    Returns:
        ``{method: (steps, median, q25, q75)}``, methods in :data:`METHOD_ORDER` first;
        ``np.median`` and ``np.percentile`` (linear interpolation) over seeds.

    Raises:
        ValueError: If the rows hold several envs and ``env`` is not given.
    """
    rows = [r for r in rows if env is None or str(r["env"]) == env]
    envs = {str(r["env"]) for r in rows if "env" in r}
    if len(envs) > 1:
        raise ValueError(f"rows of several envs ({', '.join(sorted(envs))}): pass env=")
    # method -> seed -> step -> returns
    values: dict[str, dict[str, dict[int, list[float]]]] = {}
    for r in rows:
        value = row_return(r)
        if value is None:
            continue
        by_step = values.setdefault(str(r["method"]), {}).setdefault(str(r["seed"]), {})
        by_step.setdefault(_step(r["step"]), []).append(value)
    curves: dict[str, Curve] = {}
    for method in _ordered(values, METHOD_ORDER):
        seeds = {s: {k: float(np.mean(v)) for k, v in d.items()} for s, d in values[method].items()}
        steps = np.array(sorted({k for d in seeds.values() for k in d}), dtype=np.int64)
        med, q25, q75 = (np.empty(len(steps)) for _ in range(3))
        for i, step in enumerate(steps.tolist()):
            at = np.array([d[step] for d in seeds.values() if step in d])
            med[i] = np.median(at)
            q25[i], q75[i] = np.percentile(at, [25, 75])
        curves[method] = (steps, med, q25, q75)
    return curves


def method_kinds(rows: Iterable[Mapping[str, Any]]) -> dict[str, str]:
    """``{method: "direct" | "indirect"}`` from the ``kind`` column.

    A method whose rows have no ``kind`` is ``direct`` if it is DDPG or SAC.
    """
    kinds: dict[str, str] = {}
    for r in rows:
        method = str(r["method"])
        kind = str(r.get("kind") or "").strip().lower()
        if kind:
            kinds[method] = kind
        else:
            kinds.setdefault(method, "direct" if method in DIRECT_METHODS else "indirect")
    return kinds


def method_colors(methods: Iterable[str]) -> dict[str, str]:
    """A fixed color per method: the paper's methods always get the same one."""
    colors = {}
    extra = 0
    for m in _ordered(methods, METHOD_ORDER):
        if m in METHOD_COLORS:
            colors[m] = METHOD_COLORS[m]
        else:
            colors[m] = _EXTRA_COLORS[extra % len(_EXTRA_COLORS)]
            extra += 1
    return colors


def panel_grid(n_panels: int) -> tuple[int, int]:
    """``(rows, columns)`` of panels: one row up to 3, 2x2 for 4, else 3 columns."""
    if n_panels <= 0:
        raise ValueError(f"need at least one panel, got {n_panels}")
    if n_panels <= 3:
        return 1, n_panels
    if n_panels == 4:
        return 2, 2
    return math.ceil(n_panels / 3), 3


def learning_curves_figsize(n_envs: int) -> tuple[float, float]:
    """Inches ``(width, height)`` of :func:`plot_learning_curves` for ``n_envs`` panels."""
    nrows, ncols = panel_grid(n_envs)
    return PANEL_SIZE[0] * ncols, PANEL_SIZE[1] * nrows + LEGEND_HEIGHT


def plot_learning_curves(
    returns_csv: str | os.PathLike[str],
    out_png: str | os.PathLike[str],
    *,
    title: str | None = None,
    dpi: int = DPI,
) -> Path:
    """The paper's learning-curve figure from ``returns.csv``.

    One panel per env (a row, or 2x2 for four envs); x: learning steps, y: evaluation
    return. Per method the median over seeds is a line and the 25-75 % range a shaded
    band (:func:`summarise_curves`); a method of two to :data:`FEW_SEEDS` seeds in a
    panel gets a thinner line per seed instead, as the tables list their values (the
    median of two curves is a curve neither seed follows); direct methods (online DDPG,
    SAC) are dashed, indirect ones (SAC(D_DDPG), SAC(D_SAC), PPS, from a fixed buffer)
    solid, each method in the same color in every panel. A dotted vertical line marks
    the largest step of the direct curves: their online interaction budget, where they
    stop (the paper's center line); a dash-dotted horizontal one the env's reward
    threshold (:func:`reward_threshold`), where it registers one.

    Args:
        returns_csv: The runner's ``returns.csv``.
        out_png: Output file (parent directories are created).
        title: Figure title (default: "Learning curves").
        dpi: Resolution.

    Returns:
        The written path.

    Raises:
        FileNotFoundError: If ``returns_csv`` does not exist.
        ValueError: If it lacks a column or has no rows.
    """
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    rows = read_rows(returns_csv, RETURNS_COLUMNS)
    if not rows:
        raise ValueError(f"{returns_csv}: no rows")
    envs = _ordered_envs(rows)
    kinds = method_kinds(rows)
    colors = method_colors(kinds)
    nrows, ncols = panel_grid(len(envs))
    fig = Figure(figsize=learning_curves_figsize(len(envs)), dpi=dpi, layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False)
    seen: list[str] = []
    budget_drawn = few_drawn = threshold_drawn = False
    for k, env in enumerate(envs):
        ax = axes[k // ncols][k % ncols]
        env_rows = [r for r in rows if r["env"] == env]
        for method, (steps, med, q25, q75) in summarise_curves(env_rows).items():
            style = "--" if kinds.get(method) == "direct" else "-"
            color = colors[method]
            mine = [r for r in env_rows if r["method"] == method]
            per_seed = [  # a seed of only empty or NaN returns has no curve
                curve
                for seed in sorted({str(r["seed"]) for r in mine})
                if (curve := summarise_curves([r for r in mine if str(r["seed"]) == seed]))
            ]
            if 1 < len(per_seed) <= FEW_SEEDS:  # each seed's curve: no median of two
                for curve in per_seed:
                    s_steps, s_med, _, _ = curve[method]
                    ax.plot(s_steps, s_med, style, color=color, lw=1.1)
                few_drawn = True
            else:
                marker = "o" if len(steps) == 1 else None
                ax.plot(steps, med, style, color=color, lw=1.6, marker=marker)
                ax.fill_between(steps, q25, q75, color=color, alpha=0.2, lw=0)
            if method not in seen:
                seen.append(method)
        threshold = reward_threshold(env)
        if threshold is not None:
            ax.axhline(threshold, color="0.35", lw=0.9, ls="-.", zorder=0)
            threshold_drawn = True
        direct_steps = [_step(r["step"]) for r in env_rows if kinds.get(r["method"]) == "direct"]
        if direct_steps:
            ax.axvline(max(direct_steps), color="0.35", lw=0.9, ls=":", zorder=0)
            budget_drawn = True
        ax.set_title(env)
        ax.set_xlabel("learning steps")
        if k % ncols == 0:
            ax.set_ylabel("evaluation return")
        ax.ticklabel_format(axis="x", style="sci", scilimits=(-3, 4))
        ax.grid(alpha=0.3, lw=0.5)
    for k in range(len(envs), nrows * ncols):
        axes[k // ncols][k % ncols].set_visible(False)
    handles = [
        Line2D([], [], color=colors[m], ls="--" if kinds.get(m) == "direct" else "-", lw=1.6)
        for m in _ordered(seen, METHOD_ORDER)
    ]
    labels = legend_labels(rows, _ordered(seen, METHOD_ORDER))
    note = "median over seeds, shaded: 25-75 %"
    if few_drawn:
        note += f" (up to {FEW_SEEDS} seeds: a line per seed)"
    note += "; dashed: direct (online)"
    if budget_drawn:
        note += ", stopping at their interaction budget (dotted line)"
    note += "; solid: indirect (fixed buffer)"
    if threshold_drawn:
        note += "; dash-dotted: the env's reward threshold"
    fig.legend(  # as wide as the panels: 2 entries and ~50 characters of note per panel
        handles,
        labels,
        loc="outside lower center",
        ncols=min(len(handles), 5, 2 * ncols),
        title=textwrap.fill(note, width=50 * ncols),
        title_fontsize="small",
        frameon=False,
    )
    fig.suptitle(title or "Learning curves")
    return _save(fig, out_png)


# -------------------------------------------------------------------------- coverage


FEW_SEEDS = 2
"""Up to this many seeds a table or heatmap cell lists each seed's value, not quartiles."""


def few_seeds_label(values: Sequence[float], sep: str = " ") -> str | None:
    """``value (1 seed)`` or ``median (2 seeds: a, b)``; ``None`` past :data:`FEW_SEEDS`.

    One seed has no spread to show, and the quartiles of two values would read as the
    spread of a distribution, so a cell of few seeds lists their values (ascending).

    Args:
        values: One cell's values, one per seed (at least one).
        sep: What separates the median from the parenthesis (a newline in a heatmap).
    """
    if len(values) == 1:
        return f"{values[0]:.1f}{sep}(1 seed)"
    if len(values) <= FEW_SEEDS:
        ordered = ", ".join(f"{v:.1f}" for v in sorted(values))
        return f"{float(np.median(values)):.1f}{sep}({len(values)} seeds: {ordered})"
    return None


def _coverage_values(rows: Iterable[Mapping[str, Any]]) -> dict[str, dict[str, list[float]]]:
    """``{env: {collector: [coverage of each row]}}`` (collectors lower-cased, blanks skipped)."""
    values: dict[str, dict[str, list[float]]] = {}
    for r in rows:
        text = r["coverage"]
        if isinstance(text, str) and not text.strip():
            continue
        env = values.setdefault(str(r["env"]), {})
        env.setdefault(str(r["collector"]).lower(), []).append(float(text))
    return values


def summarise_coverage(
    rows: Iterable[Mapping[str, Any]],
) -> dict[str, dict[str, tuple[float, float, float, int]]]:
    """Median, 25 % and 75 % quantiles and count over seeds of each (env, collector).

    Args:
        rows: ``coverage.csv`` rows (``env``, ``collector``, ``coverage``).

    Returns:
        ``{env: {collector: (median, q25, q75, n_seeds)}}`` (collectors lower-cased).
    """
    return _coverage_stats(_coverage_values(rows))


def _coverage_stats(
    values: Mapping[str, Mapping[str, list[float]]],
) -> dict[str, dict[str, tuple[float, float, float, int]]]:
    """:func:`summarise_coverage` of the values :func:`_coverage_values` gathered."""
    out: dict[str, dict[str, tuple[float, float, float, int]]] = {}
    for env, by_collector in values.items():
        out[env] = {}
        for collector, v in by_collector.items():
            q25, q75 = np.percentile(v, [25, 75])
            out[env][collector] = (float(np.median(v)), float(q25), float(q75), len(v))
    return out


def coverage_figsize(n_envs: int, n_collectors: int, paper_panel: bool) -> tuple[float, float]:
    """Inches ``(width, height)`` of :func:`plot_coverage_heatmap`."""
    panels = 2 if paper_panel else 1
    return 1.5 + panels * (0.4 + 1.45 * n_collectors) + 1.1, 1.3 + 0.85 * n_envs


def _lookup(table: Mapping[str, Mapping[str, float]], env: str, collector: str) -> float:
    """``table[env][collector]`` with env aliases and case-insensitive names; NaN if absent."""
    envs = {k.lower(): v for k, v in table.items()}
    by_collector = envs.get(env.lower()) or envs.get(_env_alias(env).lower()) or {}
    return float({k.lower(): v for k, v in by_collector.items()}.get(collector, math.nan))


def plot_coverage_heatmap(
    coverage_csv: str | os.PathLike[str],
    out_png: str | os.PathLike[str],
    *,
    paper: Mapping[str, Mapping[str, float]] | None = None,
    dpi: int = DPI,
) -> Path:
    """Table 1 as a heatmap: median coverage (%) per env and collector, with the paper's.

    The left panel is this reproduction (cells: ``median`` and ``(IQR q25-q75)`` over
    seeds, or each seed's value for up to :data:`FEW_SEEDS` seeds), columns DDPG, SAC,
    PPS (then any other collector); the right panel holds the paper's values for the
    same envs on the same 0-100 % color scale. Cells without data are gray.

    Args:
        coverage_csv: The runner's ``coverage.csv``.
        out_png: Output file (parent directories are created).
        paper: ``{env: {collector: coverage %}}`` for the right panel; ``None``: the
            paper's Table 1 (:data:`PAPER_COVERAGE`, with its IQRs); an empty mapping:
            no right panel.
        dpi: Resolution.

    Returns:
        The written path.

    Raises:
        FileNotFoundError: If ``coverage_csv`` does not exist.
        ValueError: If it lacks a column or has no rows.
    """
    from matplotlib import colormaps
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure

    rows = read_rows(coverage_csv, COVERAGE_COLUMNS)
    if not rows:
        raise ValueError(f"{coverage_csv}: no rows")
    values = _coverage_values(rows)
    stats = _coverage_stats(values)
    envs = _ordered_envs(rows)
    collectors = _ordered((str(r["collector"]).lower() for r in rows), COLLECTOR_ORDER)
    iqr = PAPER_COVERAGE_IQR if paper is None else None
    paper = PAPER_COVERAGE if paper is None else paper
    panels = 2 if paper else 1
    cmap = colormaps["viridis"].with_extremes(bad="0.85")
    norm = Normalize(0.0, 100.0)
    fig = Figure(
        figsize=coverage_figsize(len(envs), len(collectors), bool(paper)),
        dpi=dpi,
        layout="constrained",
    )
    axes = fig.subplots(1, panels, squeeze=False, sharey=True)[0]

    def text_color(value: float) -> str:
        r, g, b, _ = cmap(norm(value))
        return "white" if 0.299 * r + 0.587 * g + 0.114 * b < 0.5 else "black"

    ours = np.full((len(envs), len(collectors)), np.nan)
    counts = []
    for i, env in enumerate(envs):
        for j, c in enumerate(collectors):
            cell = stats.get(env, {}).get(c)
            if cell is not None:
                ours[i, j] = cell[0]
                counts.append(cell[3])
    image = None
    for p, ax in enumerate(axes):
        matrix = (
            ours if p == 0 else np.array([[_lookup(paper, e, c) for c in collectors] for e in envs])
        )
        image = ax.imshow(matrix, cmap=cmap, norm=norm, aspect="auto")
        for i, env in enumerate(envs):
            for j, c in enumerate(collectors):
                value = matrix[i, j]
                if math.isnan(value):
                    ax.text(j, i, "n/a", ha="center", va="center", color="0.3", fontsize=9)
                    continue
                if p == 0:
                    med, q25, q75, _ = stats[env][c]
                    label = (
                        few_seeds_label(values[env][c], sep="\n")
                        or f"{med:.1f}\n(IQR {q25:.1f}-{q75:.1f})"
                    )
                elif iqr is not None and not math.isnan(_lookup(iqr, env, c)):
                    label = f"{value:.1f}\n(IQR ±{_lookup(iqr, env, c):.1f})"
                else:
                    label = f"{value:.1f}"
                ax.text(j, i, label, ha="center", va="center", color=text_color(value), fontsize=9)
        ax.set_xticks(range(len(collectors)), [c.upper() for c in collectors])
        ax.set_yticks(range(len(envs)), envs)
        ax.tick_params(length=0)
    n_text = (
        (
            f"{min(counts)}"
            if counts and min(counts) == max(counts)
            else f"{min(counts)}-{max(counts)}"
        )
        if counts
        else "0"
    )
    axes[0].set_title(f"this reproduction (median of {n_text} seeds)", fontsize=10)
    if panels == 2:
        axes[1].set_title("paper, Table 1 (median of 10 runs)", fontsize=10)
    fig.colorbar(image, ax=list(axes), label="state-space coverage (%)", shrink=0.9)
    fig.suptitle("State-space coverage after the interaction budget")
    return _save(fig, out_png)


# ------------------------------------------------------------------------------ trees


def split_wrapped(path: ArrayLike, low: ArrayLike, high: ArrayLike) -> list[NDArray[np.float64]]:
    """Cut a path where it wraps around, so that it is not drawn across the plot.

    A wrapped coordinate (an angle in ``[-pi, pi]``, the double integrator's position)
    jumps from one bound to the other; a step that moves more than half the range
    ``high - low`` in any dimension is taken as such a jump and the path is cut there.

    Args:
        path: Shape ``(N, k)``: consecutive states (or a projection of them).
        low: Lower bounds, shape ``(k,)``.
        high: Upper bounds, shape ``(k,)``.

    Returns:
        The pieces, in order: one more than there are jumps (a piece may be a single
        point).
    """
    x = np.asarray(path, dtype=np.float64)
    half = 0.5 * (np.asarray(high, dtype=np.float64) - np.asarray(low, dtype=np.float64))
    if len(x) < 2:
        return [x]
    jumps = np.any(np.abs(np.diff(x, axis=0)) > half, axis=1)
    return np.split(x, np.flatnonzero(jumps) + 1)


def default_state_pairs(n_dims: int) -> list[tuple[int, int]]:
    """The 2-D projections drawn for a ``n_dims``-D state.

    2-D: ``(x0, x1)``. 4-D (angles then velocities, as the Acrobot's and the planar
    arm's ``(q1, q2, dq1, dq2)``): the configuration ``(q1, q2)``, the velocities
    ``(dq1, dq2)`` and each joint's phase portrait ``(q1, dq1)``, ``(q2, dq2)``.
    3-D: all three pairs. Otherwise consecutive pairs.
    """
    if n_dims < 2:
        raise ValueError(f"a tree plot needs a state of at least 2 dimensions, got {n_dims}")
    if n_dims == 2:
        return [(0, 1)]
    if n_dims == 3:
        return [(0, 1), (0, 2), (1, 2)]
    if n_dims == 4:
        return [(0, 1), (2, 3), (0, 2), (1, 3)]
    pairs = [(i, i + 1) for i in range(0, n_dims - 1, 2)]
    if n_dims % 2:
        pairs.append((n_dims - 2, n_dims - 1))
    return pairs


def subsample_indices(n: int, max_n: int) -> NDArray[np.int64]:
    """``max_n`` evenly spaced indices of ``range(n)`` (all of them if ``n <= max_n``).

    Deterministic; the first and the last index are always kept.
    """
    if max_n <= 0:
        raise ValueError(f"max_edges must be positive, got {max_n}")
    if n <= max_n:
        return np.arange(n, dtype=np.int64)
    return np.round(np.linspace(0, n - 1, max_n)).astype(np.int64)


def tree_figsize(n_panels: int) -> tuple[float, float]:
    """Inches ``(width, height)`` of :func:`plot_tree` for ``n_panels`` projections."""
    nrows, ncols = panel_grid(n_panels)
    return PANEL_SIZE[0] * ncols + 0.8, PANEL_SIZE[1] * nrows + 1.1


def _state_names(dataset: Any, env_id: str | None, n_dims: int) -> list[str]:
    if env_id in STATE_NAMES and len(STATE_NAMES[env_id]) == n_dims:
        return list(STATE_NAMES[env_id])
    try:
        env = dataset.recover_environment()
        names = getattr(env.unwrapped, "state_names", None)
        env.close()
    except Exception:  # no env to recover: generic names
        names = None
    if names is not None and len(names) == n_dims:
        return [str(n) for n in names]
    return [f"x{i}" for i in range(n_dims)]


def plot_tree(
    dataset_id: str,
    out_png: str | os.PathLike[str],
    *,
    max_edges: int = 20_000,
    dims: Sequence[tuple[int, int]] | None = None,
    dpi: int = DPI,
) -> Path:
    """Draw the PPS tree of a Minari dataset over the state space.

    Every episode is one tree extension: its states ``infos["state"]`` form the edge
    from its node's state to the new node's. Edges are thin lines colored by the order
    in which they were added, nodes (the episodes' last states) tiny dots, the root (the
    first episode's first state) a star. The axes span the dataset's
    ``state_space_low`` / ``state_space_high``; edges are cut where a wrapped
    coordinate jumps (:func:`split_wrapped`).

    Args:
        dataset_id: A local PPS Minari dataset.
        out_png: Output file (parent directories are created).
        max_edges: At most this many edges are drawn, evenly spaced in the order they
            were added (deterministic).
        dims: State-index pairs to draw, one panel each; default
            :func:`default_state_pairs`.
        dpi: Resolution.

    Returns:
        The written path.

    Raises:
        FileNotFoundError: If the dataset does not exist locally.
        ValueError: If it has no ``infos["state"]`` or no state-space bounds, or a
            pair in ``dims`` is out of range.
    """
    import minari
    from matplotlib import colormaps
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    dataset = minari.load_dataset(dataset_id)
    meta = dataset.storage.metadata
    if "state_space_low" not in meta or "state_space_high" not in meta:
        raise ValueError(f"{dataset_id}: no state_space_low/high in the metadata (not PPS?)")
    low = np.asarray(meta["state_space_low"], dtype=np.float64)
    high = np.asarray(meta["state_space_high"], dtype=np.float64)
    n_dims = len(low)
    pairs = [tuple(p) for p in (dims if dims is not None else default_state_pairs(n_dims))]
    for i, j in pairs:
        if not (0 <= i < n_dims and 0 <= j < n_dims) or i == j:
            raise ValueError(f"bad state pair ({i}, {j}) for a {n_dims}-D state")
    n_episodes = dataset.total_episodes
    indices = subsample_indices(n_episodes, max_edges)
    paths = []
    for episode in dataset.iterate_episodes(indices.tolist()):
        if "state" not in episode.infos:
            raise ValueError(f"{dataset_id}: episodes have no infos['state'] (not PPS?)")
        paths.append(np.asarray(episode.infos["state"], dtype=np.float64))
    first = next(iter(dataset.storage.get_episode_metadata([0])), {})
    root_label = "root" if int(first.get("parent_node", -1)) == 0 else "first state"
    root = paths[0][0]
    nodes = np.array([p[-1] for p in paths])
    env_id = dataset.spec.env_spec.id if dataset.spec.env_spec is not None else None
    names = _state_names(dataset, env_id, n_dims)

    nrows, ncols = panel_grid(len(pairs))
    fig = Figure(figsize=tree_figsize(len(pairs)), dpi=dpi, layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False)
    lines = None
    for k, (i, j) in enumerate(pairs):
        ax = axes[k // ncols][k % ncols]
        lo, hi = low[[i, j]], high[[i, j]]
        segments, order = [], []
        for e, p in enumerate(paths):
            for piece in split_wrapped(p[:, [i, j]], lo, hi):
                if len(piece) >= 2:
                    segments.append(piece)
                    order.append(indices[e])
        lines = LineCollection(
            segments,
            array=np.asarray(order, dtype=float),
            cmap="viridis",
            lw=0.5 if len(paths) <= 2000 else 0.3,
            alpha=0.7,
        )
        lines.set_clim(0, max(n_episodes - 1, 1))
        lines.set_rasterized(True)
        ax.add_collection(lines)
        ax.scatter(nodes[:, i], nodes[:, j], s=1.0, c="black", lw=0, alpha=0.6, rasterized=True)
        ax.scatter(
            [root[i]],
            [root[j]],
            s=110,
            marker="*",
            c="red",
            edgecolors="black",
            lw=0.6,
            zorder=5,
        )
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_xlabel(names[i])
        ax.set_ylabel(names[j])
    for k in range(len(pairs), nrows * ncols):
        axes[k // ncols][k % ncols].set_visible(False)
    if lines is not None:
        fig.colorbar(lines, ax=axes.ravel().tolist(), label="extension (order added)", shrink=0.8)
    handles = [
        Line2D([], [], color=colormaps["viridis"](0.6), lw=0.8, label="edge (one episode)"),
        Line2D([], [], color="black", marker=".", ms=3, ls="", label="node"),
        Line2D(
            [], [], color="red", mec="black", mew=0.6, marker="*", ms=10, ls="", label=root_label
        ),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncols=3, frameon=False)
    coverage = meta.get("coverage")
    title = f"PPS tree of {env_id or dataset_id}\n{dataset.total_steps:,} steps, "
    title += f"{n_episodes:,} extensions"
    if coverage is not None:
        title += f", coverage {float(coverage):.1f} %"
    if len(indices) < n_episodes:
        title += f" ({len(indices):,} edges drawn)"
    fig.suptitle(title, fontsize=11)
    return _save(fig, out_png)


def _file_name(env: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", env).strip("-") or "env"


def plot_trees(
    coverage_csv: str | os.PathLike[str],
    out_dir: str | os.PathLike[str],
    *,
    seed: int = 0,
    max_edges: int = 20_000,
    dpi: int = DPI,
) -> list[Path]:
    """:func:`plot_tree` of each env's PPS dataset of ``seed`` listed in ``coverage.csv``.

    Envs without a ``pps`` row of that seed, or whose dataset is not in the local
    Minari root, are skipped silently.

    Args:
        coverage_csv: The runner's ``coverage.csv`` (with ``dataset_id``).
        out_dir: Directory for ``pps_tree_<env>.png``.
        seed: Which seed's dataset to draw.
        max_edges: See :func:`plot_tree`.
        dpi: Resolution.

    Returns:
        The written paths, in env order.
    """
    from pps_explore.data import dataset_exists

    rows = read_rows(coverage_csv, (*COVERAGE_COLUMNS, "dataset_id"))
    written = []
    for env in _ordered_envs(rows):
        matches = [
            r
            for r in rows
            if r["env"] == env
            and str(r["collector"]).lower() == "pps"
            and str(r["seed"]).strip() == str(seed)
            and r["dataset_id"]
        ]
        if not matches:
            continue
        dataset_id = matches[-1]["dataset_id"]
        try:
            exists = dataset_exists(dataset_id)
        except ValueError:  # an id Minari cannot parse
            exists = False
        if not exists:
            continue
        out = Path(out_dir) / f"pps_tree_{_file_name(env)}.png"
        written.append(plot_tree(dataset_id, out, max_edges=max_edges, dpi=dpi))
    return written


# ------------------------------------------------------------------------------ output


def _save(fig: Any, out_png: str | os.PathLike[str]) -> Path:
    """Write ``fig`` as PNG atomically (temporary file, then rename)."""
    path = Path(out_png)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        fig.savefig(tmp, format="png")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def _parser() -> OneLineParser:
    parser = OneLineParser(
        prog=PROG,
        description="Figures of the paper reproduction from the runner's CSV files: learning "
        "curves (returns.csv), the coverage heatmap and the PPS trees (coverage.csv).",
    )
    parser.add_argument("--returns", type=Path, help="returns.csv (learning curves)")
    parser.add_argument("--coverage", type=Path, help="coverage.csv (heatmap and PPS trees)")
    parser.add_argument(
        "--out-dir",
        type=Path,
        default=Path("baselines/results/figures"),
        help="where the PNG files go (default: %(default)s)",
    )
    parser.add_argument(
        "--tree-seed", type=non_negative_int, default=0, help="seed of the PPS trees drawn"
    )
    parser.add_argument(
        "--max-edges", type=positive_int, default=20_000, help="edges drawn per tree at most"
    )
    parser.add_argument("--no-trees", action="store_true", help="skip the PPS tree figures")
    parser.add_argument("--dpi", type=positive_int, default=DPI)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m baselines.plots``: make every figure whose CSV is given."""
    args = _parser().parse_args(argv)
    if args.returns is None and args.coverage is None:
        fail(PROG, "nothing to plot: give --returns and/or --coverage")
    for path in (args.returns, args.coverage):
        if path is not None and not path.is_file():
            fail(PROG, f"no such file: {path}")
    written: list[Path] = []
    try:
        if args.returns is not None:
            written.append(
                plot_learning_curves(
                    args.returns, args.out_dir / "learning_curves.png", dpi=args.dpi
                )
            )
        if args.coverage is not None:
            written.append(
                plot_coverage_heatmap(
                    args.coverage, args.out_dir / "coverage_heatmap.png", dpi=args.dpi
                )
            )
            if not args.no_trees:
                written += plot_trees(
                    args.coverage,
                    args.out_dir,
                    seed=args.tree_seed,
                    max_edges=args.max_edges,
                    dpi=args.dpi,
                )
    except (ValueError, KeyError) as exc:
        fail(PROG, str(exc).strip("'\""), code=1)
    for path in written:
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
