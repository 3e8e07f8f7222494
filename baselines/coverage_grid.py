"""PPS coverage over a grid of (env, horizon, seed): the horizon sweep and Table 1's PPS column.

Each cell explores ``--steps`` transitions with :class:`pps_explore.PlannerExplorer`
(no dataset is written: coverage is computed from the reached states exactly as
``collect`` does) and appends one CSV row. The grid is resumable: a cell whose key
is already in the CSV is skipped, so a rerun only computes what is missing.

Usage::

    python baselines/coverage_grid.py --envs DoubleIntegrator Acrobot-cont \
        --horizons 5 10 20 --seeds 0 1 2 --steps 1e5 --out baselines/results/coverage_pps.csv
    python baselines/coverage_grid.py --summary baselines/results/coverage_pps.csv
"""

from __future__ import annotations

import argparse
import csv
import os
import statistics
import sys
import time
import warnings
from pathlib import Path

FIELDS = [
    "env",
    "horizon",
    "state_constraints",
    "seed",
    "steps",
    "coverage",
    "wall_s",
    "extensions",
    "nodes",
    "qp_failures",
    "empty_extensions",
    "terminated",
]
PAPER_PPS = {
    "DoubleIntegrator": 93.7,
    "PlanarArm": 84.6,
    "Acrobot-cont": 15.0,
    "MountainCar-cont": 54.4,
}


def _key(row: dict) -> tuple:
    return (
        row["env"],
        int(row["horizon"]),
        row["state_constraints"],
        int(row["seed"]),
        int(row["steps"]),
    )


def run_cell(env_name: str, horizon: int, constraints: str | None, seed: int, steps: int) -> dict:
    """Explore one cell and return its CSV row."""
    import gymnasium as gym
    import numpy as np

    from pps_explore import PlannerExplorer, coverage, default_config, resolve_env_id

    env_id = resolve_env_id(env_name)
    overrides = {"horizon": horizon, "seed": seed}
    if constraints is not None:
        overrides["state_constraints"] = constraints
    config = default_config(env_id, **overrides)
    env = gym.make(env_id)
    explorer = PlannerExplorer(env, config)
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        reached = np.concatenate([e.states[1:] for e in explorer.explore(steps)])
    wall = time.perf_counter() - start
    space = explorer.base.state_space
    stats = explorer.stats
    return {
        "env": env_name,
        "horizon": horizon,
        "state_constraints": getattr(config, "state_constraints", "hard"),
        "seed": seed,
        "steps": steps,
        "coverage": f"{coverage(reached, space.low, space.high):.3f}",
        "wall_s": f"{wall:.2f}",
        "extensions": stats.extensions,
        "nodes": explorer.tree_size,
        "qp_failures": stats.qp_failures,
        "empty_extensions": stats.empty_extensions,
        "terminated": stats.terminated,
    }


def _read(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with path.open() as f:
        return list(csv.DictReader(f))


def summary(path: Path) -> str:
    """Markdown: median (IQR) coverage and wall time per (env, horizon, constraints, steps)."""
    groups: dict[tuple, list[dict]] = {}
    for row in _read(path):
        k = (row["env"], int(row["horizon"]), row["state_constraints"], int(row["steps"]))
        groups.setdefault(k, []).append(row)
    lines = [
        "| env | horizon | state constraints | steps | seeds | coverage median (%) | IQR | "
        "paper PPS (%) | wall median (s) | empty targets (median) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for (env, h, sc, steps), rows in sorted(groups.items()):
        cov = sorted(float(r["coverage"]) for r in rows)
        q = statistics.quantiles(cov, n=4) if len(cov) >= 2 else [cov[0], cov[0], cov[0]]
        wall = statistics.median(float(r["wall_s"]) for r in rows)
        empty = statistics.median(int(r["empty_extensions"]) for r in rows)
        lines.append(
            f"| {env} | {h} | {sc} | {steps:,} | {len(rows)} | {statistics.median(cov):.1f} | "
            f"{q[2] - q[0]:.1f} | {PAPER_PPS.get(env, '-')} | {wall:.1f} | {empty:.0f} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    """Run the grid (or print the summary)."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--envs", nargs="+", default=list(PAPER_PPS))
    p.add_argument(
        "--horizons",
        nargs="+",
        type=int,
        default=None,
        help="MPC horizons to try (default: the env's tuned default)",
    )
    p.add_argument(
        "--constraints",
        nargs="+",
        default=[None],
        help="state_constraints values to try (default: the env's default)",
    )
    p.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    p.add_argument("--steps", type=lambda s: int(float(s)), default=100_000)
    p.add_argument("--out", type=Path, default=Path("baselines/results/coverage_pps.csv"))
    p.add_argument("--summary", type=Path, default=None, help="print the summary of a CSV")
    args = p.parse_args(argv)
    if args.summary is not None:
        print(summary(args.summary))
        return
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    done = {_key(r) for r in _read(args.out)}
    new_file = not args.out.exists()
    with args.out.open("a", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=FIELDS)
        if new_file:
            writer.writeheader()
        for env in args.envs:
            from pps_explore import default_config, resolve_env_id

            horizons = args.horizons or [default_config(resolve_env_id(env)).horizon]
            for h in horizons:
                for sc in args.constraints:
                    for seed in args.seeds:
                        resolved = sc or getattr(
                            default_config(resolve_env_id(env)), "state_constraints", "hard"
                        )
                        key = (env, h, resolved, seed, args.steps)
                        if key in done:
                            print(f"skip (done): {key}", file=sys.stderr)
                            continue
                        row = run_cell(env, h, sc, seed, args.steps)
                        writer.writerow(row)
                        f.flush()
                        print(row, file=sys.stderr, flush=True)


if __name__ == "__main__":
    main()
