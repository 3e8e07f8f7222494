"""The tables (coverage, returns) and figures, recomputed from the cell files of an out dir."""

from __future__ import annotations

import csv
import io
import json
import statistics
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from baselines.atomic import atomic_write_text, read_json
from baselines.cli_common import one_line
from baselines.grid.cells import finished_cells, offline_curve_path
from baselines.grid.presets import (
    ALL_COLLECTORS,
    COLLECTOR_TITLES,
    ENV_TITLES,
    ENVS,
    INDIRECT_METHODS,
    PAPER_TABLE1,
    PROG,
    SB3_COLLECTORS,
    TABLE_COLUMNS,
    Preset,
)
from baselines.improvement import holm_adjusted, probability_of_improvement, rank_sum_p_value
from baselines.plots import FEW_SEEDS, few_seeds_label, reward_threshold, row_return

__all__ = [
    "COVERAGE_FIELDS",
    "FINAL_METHODS",
    "RETURNS_FIELDS",
    "coverage_markdown",
    "draw_figures",
    "returns_markdown",
    "returns_rows",
    "write_outputs",
]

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


# --------------------------------------------------------------------------- outputs


def _env_order(env: str) -> tuple[int, str]:
    return (ENVS.index(env) if env in ENVS else len(ENVS), env)


def _collector_order(collector: str) -> tuple[int, str]:
    known = ALL_COLLECTORS
    return (known.index(collector) if collector in known else len(known), collector)


def _collect_records(out: Path) -> list[dict[str, Any]]:
    records = []
    for path in sorted((out / "cells" / "collect").glob("*/*.json")):
        data = read_json(path)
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


def _by_seed_lines(
    heading: str,
    text: str,
    titles: tuple[str, str],
    values: Mapping[tuple[str, str], Mapping[int, float | str]],
    envs: Sequence[str],
    names: Sequence[str],
    label: Callable[[str], str] = str,
) -> list[str]:
    """A ``## heading`` table of each (env, name)'s value at each seed run; ``-``: not run.

    Rows env by env in ``envs`` order, then ``names`` order; one column per seed that any
    row has. The values the summary table's medians are taken over, for a reader (and a
    page quoting them) to see every seed. A number is printed to one decimal, a string
    as it is.
    """
    seeds = sorted({s for by_seed in values.values() for s in by_seed})
    lines = [
        "",
        f"## {heading}",
        "",
        text,
        "",
        f"| {titles[0]} | {titles[1]} | " + " | ".join(str(s) for s in seeds) + " |",
        "|" + "---|" * (len(seeds) + 2),
    ]
    for env in envs:
        for name in names:
            by_seed = values.get((env, name))
            if not by_seed:
                continue
            cells = [_by_seed_cell(by_seed[s]) if s in by_seed else "-" for s in seeds]
            lines.append(
                f"| {ENV_TITLES.get(env, env)} | {label(name)} | " + " | ".join(cells) + " |"
            )
    return lines


def _by_seed_cell(value: float | str) -> str:
    return value if isinstance(value, str) else f"{value:.1f}"


def _past_threshold(
    curves: Mapping[tuple[str, str, int], Sequence[tuple[int, float]]],
) -> tuple[dict[tuple[str, str], dict[int, str]], dict[str, float]]:
    """Each curve's evaluations at or above its env's reward threshold, as table cells.

    A cell reads ``35/41 from 30,000``: 35 of the seed's 41 evaluations, the first at
    step 30,000 (``0/41``: none). Envs without a threshold are left out. Also returns the
    thresholds used, by env.
    """
    thresholds = {env: reward_threshold(env) for env in {env for env, _, _ in curves}}
    cells: dict[tuple[str, str], dict[int, str]] = {}
    for (env, method, seed), points in curves.items():
        threshold = thresholds[env]
        if threshold is None:
            continue
        past = [step for step, value in sorted(points) if value >= threshold]
        first = f" from {past[0]:,}" if past else ""
        cells.setdefault((env, method), {})[seed] = f"{len(past)}/{len(points)}{first}"
    return cells, {env: t for env, t in thresholds.items() if t is not None}


REFERENCE = COLLECTOR_TITLES["pps"]
"""The method (and collector) the improvement tables compare every other one with: PPS."""


def _p_text(p_value: float) -> str:
    """A p-value to three decimals, or to two significant digits below 0.001 (never 0)."""
    return f"{p_value:.3f}" if p_value >= 0.001 else f"{p_value:.1e}"


def _improvement_lines(
    heading: str,
    titles: tuple[str, str],
    subject: str,
    values: Mapping[tuple[str, str], Mapping[int, float]],
    envs: Sequence[str],
    names: Sequence[str],
) -> list[str]:
    """A ``## heading`` table: PPS against each other name, env by env, over their seeds.

    A cell reads ``0.75 (p 0.026)``: :func:`probability_of_improvement` of PPS's values
    over the name's (each seed's ``subject``), and :func:`rank_sum_p_value`; ``-`` where
    either has no seed on that env. ``titles``: the first column's and the names' (env
    and method, or collector). No table (``[]``) where PPS has no value anywhere or
    nothing to be compared with. Where the table has more than one p-value, a second
    table gives each adjusted for all of them (:func:`holm_adjusted`).
    """
    others = [n for n in names if n != REFERENCE and any((e, n) in values for e in envs)]
    rows = [env for env in envs if values.get((env, REFERENCE))]
    if not others or not rows:
        return []
    lines = [
        "",
        f"## {heading}",
        "",
        f"`P`: the chance that a PPS seed drawn at random has a higher {subject} than a "
        f"seed of the column's {titles[1]} drawn at random, ties counting half (the "
        "Mann-Whitney U over every pair of seeds, rliable's probability of improvement); "
        "0.5 is no difference, 1 every pair won by PPS. `p`: the two-sided p-value of the "
        "rank-sum test of no difference, exact (every split of the pooled seeds, ties at "
        "mid-ranks; twice the smaller tail), not corrected for the table's many "
        "comparisons (the table after it is); with `n` and `m` seeds it cannot be below "
        "2/C(n+m, n), 0.1 at three seeds a side. `-`: a side not run.",
        "",
        f"| {titles[0]} | " + " | ".join(f"P(PPS > {n})" for n in others) + " |",
        "|" + "---|" * (len(others) + 1),
    ]
    p_values: dict[tuple[str, str], float] = {}
    for env in rows:
        ours = list(values[(env, REFERENCE)].values())
        cells = []
        for name in others:
            theirs = list(values.get((env, name), {}).values())
            if not theirs:
                cells.append("-")
                continue
            chance = probability_of_improvement(ours, theirs)
            p_values[(env, name)] = rank_sum_p_value(ours, theirs)
            cells.append(f"{chance:.2f} (p {_p_text(p_values[(env, name)])})")
        lines.append(f"| {ENV_TITLES.get(env, env)} | " + " | ".join(cells) + " |")
    if len(p_values) < 2:
        return lines
    adjusted = dict(zip(p_values, holm_adjusted(list(p_values.values())), strict=True))
    lines += [
        "",
        f"The table's {len(p_values)} p-values adjusted together (Holm's step-down: the "
        "chance that any of the differences whose adjusted `p` is below a level is chance "
        "is at most that level, however the tests depend on each other):",
        "",
        f"| {titles[0]} | " + " | ".join(f"Holm p, {n}" for n in others) + " |",
        "|" + "---|" * (len(others) + 1),
    ]
    for env in rows:
        cells = [_p_text(adjusted[(env, n)]) if (env, n) in adjusted else "-" for n in others]
        lines.append(f"| {ENV_TITLES.get(env, env)} | " + " | ".join(cells) + " |")
    return lines


def coverage_markdown(records: Sequence[Mapping[str, Any]], preset: Preset) -> str:
    """Table 1 of the paper from the collect records, with the paper's numbers beside.

    Then a "By seed" table of every record's coverage (:func:`_by_seed_lines`), and
    PPS's probability of covering more than each other collector, with its exact rank test
    (:func:`_improvement_lines`).
    """
    by_seed: dict[tuple[str, str], dict[int, float]] = {}
    steps: set[int] = set()
    for r in records:
        if r.get("coverage") is not None:
            per_seed = by_seed.setdefault((r["env"], r["collector"]), {})
            per_seed[int(r["seed"])] = float(r["coverage"])
            steps.add(int(r["steps"]))
    by_cell = {key: list(values.values()) for key, values in by_seed.items()}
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
    order = [*TABLE_COLUMNS, *extra, *others]  # the collectors, in the tables' order
    lines += _by_seed_lines(
        "By seed",
        "Each dataset's coverage (%), by seed; `-`: not run.",
        ("Environment", "collector"),
        by_seed,
        envs,
        order,
        lambda c: COLLECTOR_TITLES.get(c, c),
    )
    titled = {(env, COLLECTOR_TITLES.get(c, c)): v for (env, c), v in by_seed.items()}
    lines += _improvement_lines(
        "PPS against each collector",
        ("Environment", "collector"),
        "coverage",
        titled,
        envs,
        [COLLECTOR_TITLES.get(c, c) for c in order],
    )
    return "\n".join(lines) + "\n"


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
    offline = [
        (c.env, c.collector, c.seed, c.learner, offline_curve_path(out, c))
        for c in finished_cells(out)
        if c.stage == "offline"
    ]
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

    Then a "By seed" table of each seed's final return (:func:`_by_seed_lines`), and one
    of how many of each seed's evaluations reached its env's reward threshold
    (:func:`reward_threshold`), from which step on: the success counts the final return
    alone does not show (a seed that held the goal for 30 evaluations and lost it at the
    end). Envs without a threshold have no row there. Last, PPS against each other
    method by the final return: the probability of improvement and its exact rank test
    (:func:`_improvement_lines`), which say how far a handful of seeds lets the medians
    be told apart.

    Few seeds (:func:`baselines.plots.few_seeds_label`) show their values instead of quartiles.

    "Final" is each seed's last evaluation: after the online budget for the direct
    methods, after the last offline update for the indirect ones. Rows whose
    ``mean_return`` is empty or NaN are ignored, as the learning-curve figure ignores
    them (:func:`baselines.plots.row_return`): a seed's final return is its last one.
    """
    curves: dict[tuple[str, str, int], list[tuple[int, float]]] = {}
    for row in rows:
        value = row_return(row)
        if value is not None:
            key = (row["env"], row["method"], int(row["seed"]))
            curves.setdefault(key, []).append((int(row["step"]), value))
    last: dict[tuple[str, str], dict[int, tuple[int, float]]] = {}
    for (env, method, seed), points in curves.items():  # the last row of the latest step
        last.setdefault((env, method), {})[seed] = max(reversed(points), key=lambda p: p[0])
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
    finals = {key: {s: v for s, (_, v) in seeds.items()} for key, seeds in last.items()}
    lines += _by_seed_lines(
        "By seed",
        "Each seed's last evaluation return; `-`: not run.",
        ("env", "method"),
        finals,
        envs,
        methods,
    )
    past, thresholds = _past_threshold(curves)
    if past:
        named = ", ".join(
            f"{ENV_TITLES.get(env, env)} {thresholds[env]:g}" for env in envs if env in thresholds
        )
        lines += _by_seed_lines(
            "Past the reward threshold, by seed",
            "How many of each seed's evaluations returned at least the env's reward "
            f"threshold (Gymnasium's `reward_threshold`: {named}), out of how many, and "
            "the step of the first (online steps for the direct methods, offline updates "
            "for the indirect ones); `-`: not run.",
            ("env", "method"),
            past,
            [env for env in envs if env in thresholds],
            methods,
        )
    lines += _improvement_lines(
        "PPS against each method", ("env", "method"), "final return", finals, envs, methods
    )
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
        print(f"{PROG}: warning: no figures: {one_line(exc)}", file=sys.stderr)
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
            print(f"{PROG}: warning: {name} not drawn: {one_line(exc)}", file=sys.stderr)
