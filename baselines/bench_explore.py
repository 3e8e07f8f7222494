"""Speed of the main job: ``pps-explore --env Acrobot-cont --steps 1e5``, end to end.

Runs the command as a user types it (a subprocess, timed from outside, dataset
written) ``--repeats`` times and reports the median, beside the raw throughput of
``env.step()`` (``gymnasium.make``, random actions) and of the planner alone
(``PlannerExplorer.explore``, no dataset) measured in the same run. With ``--scaling``
it also times ``explore`` at 10^4, 10^5 and 10^6 steps to show how the cost grows
(nearest-node search is over all nodes, so it is the one super-linear part).

Usage: ``python baselines/bench_explore.py [--env Acrobot-cont] [--repeats 3] [--scaling]
[--out baselines/results/explore_speed.md]``
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import statistics
import subprocess
import tempfile
import time
import warnings
from pathlib import Path

from baselines.cli_common import console_script


def raw_env_steps_per_s(env_name: str, steps: int = 20_000) -> float:
    """Random-action ``env.step`` throughput through ``gymnasium.make`` (wrappers included)."""
    import gymnasium as gym
    import numpy as np

    from pps_explore import resolve_env_id

    env = gym.make(resolve_env_id(env_name))
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, (steps, *env.action_space.shape))
    actions = actions.astype(np.float32)
    env.step(actions[0])  # compile outside the timed loop
    start = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def explore_seconds(env_name: str, steps: int, seed: int = 0) -> tuple[float, int]:
    """Wall time of ``PlannerExplorer.explore`` alone, and the tree size."""
    import gymnasium as gym

    from pps_explore import PlannerExplorer, default_config, resolve_env_id

    env_id = resolve_env_id(env_name)
    explorer = PlannerExplorer(gym.make(env_id), default_config(env_id, seed=seed))
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for _ in explorer.explore(steps):
            pass
    return time.perf_counter() - start, explorer.tree_size


def cli_seconds(env_name: str, steps: str, seed: int) -> float:
    """Wall time of the CLI in a subprocess, dataset written into a fresh Minari root."""
    root = tempfile.mkdtemp(prefix="pps-speed-")
    exe = console_script()
    start = time.perf_counter()
    subprocess.run(
        [exe, "--env", env_name, "--steps", steps, "--seed", str(seed), "--no-progress"],
        check=True,
        capture_output=True,
        env={**os.environ, "MINARI_DATASETS_PATH": root},
    )
    elapsed = time.perf_counter() - start
    shutil.rmtree(root)
    return elapsed


def main() -> None:
    """Run the benchmark and write the Markdown report."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env", default="Acrobot-cont")
    p.add_argument("--steps", default="1e5")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--scaling", action="store_true")
    p.add_argument("--out", type=Path, default=Path("baselines/results/explore_speed.md"))
    args = p.parse_args()
    n = int(float(args.steps))
    raw = raw_env_steps_per_s(args.env)
    cli = [cli_seconds(args.env, args.steps, seed) for seed in range(args.repeats)]
    planner = [explore_seconds(args.env, n, seed)[0] for seed in range(args.repeats)]
    lines = [
        f"# Speed of `pps-explore --env {args.env} --steps {args.steps}`",
        "",
        f"`python baselines/bench_explore.py --env {args.env} --steps {args.steps} "
        f"--repeats {args.repeats}{' --scaling' if args.scaling else ''}` on "
        f"{platform.node()} ({os.cpu_count()} cores, {platform.processor() or platform.machine()}),"
        f" {time.strftime('%Y-%m-%d %H:%M')}.",
        "",
        "| measurement | runs (s) | median |",
        "|---|---|---|",
        f"| CLI end to end, dataset written (seeds 0..{args.repeats - 1}) | "
        f"{', '.join(f'{x:.1f}' for x in cli)} | **{statistics.median(cli):.1f} s** |",
        f"| planner only (`explore`, no dataset) | {', '.join(f'{x:.1f}' for x in planner)} | "
        f"{statistics.median(planner):.1f} s |",
        f"| raw `env.step()` through `gymnasium.make`, random actions | - | {raw:,.0f} steps/s "
        f"({n / raw:.1f} s for {n} steps) |",
        "",
        f"Planner throughput: {n / statistics.median(planner):,.0f} transitions/s, i.e. "
        f"{raw / (n / statistics.median(planner)):.1f} times slower than raw stepping "
        "(each step also solves one QP; each extension linearises, builds the AQR tables "
        "and searches all nodes).",
    ]
    if args.scaling:
        lines += ["", "| steps | explore (s) | tree nodes | µs per step |", "|---|---|---|---|"]
        for steps in (10_000, 100_000, 1_000_000):
            secs, nodes = explore_seconds(args.env, steps)
            lines.append(f"| {steps:,} | {secs:.1f} | {nodes:,} | {secs / steps * 1e6:.0f} |")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
