"""Throughput of the baselines next to the arithmetic limit of one update.

Env steps/s of the online collectors and updates/s of the offline learners, beside the
arithmetic limit of one update at the paper's network size.

Plain script (no pytest), one torch thread, on this machine:

- **collectors** (``baselines.collect.collect``, SB3 defaults: one gradient step per
  env step after ``learning_starts = 100``; SAC 256x256, DDPG 400x300): env steps/s of
  the whole call (training, recording, the dataset write, two one-episode evaluations);
- **offline learners** (``baselines.offline.make_learner``, 256x256 tanh, batch 256):
  updates/s of ``learner.update`` alone; ``d3rlpy-sac/buffer`` is ``d3rlpy-sac`` with
  the batches drawn by d3rlpy's own ``sample_transition_batch`` (the same batches as
  ``baselines.offline.TransitionTable``'s, at the cost of d3rlpy's Python loop);
- **arithmetic limit**: the FLOPs of one update counted layer by layer (forward
  ``2 * B * in * out`` per linear layer, backward twice the forward), divided by the
  single-thread float32 GEMM rate measured here with ``torch.mm`` at the same sizes.

Medians of ``--repeats`` runs, all in one process, on ``--env``::

    python -m baselines.bench_throughput --repeats 3 --out baselines/results/throughput.md

With ``--concurrency 1 2`` it measures instead what running cells side by side costs,
as ``baselines.reproduce --workers N`` runs them: the same work (``d3rlpy-sac`` updates
on a PPS dataset, the SAC collector's env steps) in 1 and in 2 processes at once, each
on one torch thread and started together, and the total rate beside one process's in
the same run::

    python -m baselines.bench_throughput --concurrency 1 2 --collector-steps 1000 \
        --repeats 3 --out baselines/results/throughput_concurrency.md
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import platform
import statistics
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from baselines.cli_common import OneLineParser, emit, positive_int
from baselines.env_vars import env_vars_set

BATCH = 256

PPS_STEPS = 20_000
"""Transitions of the PPS dataset (``bench/pps-v0``) the offline learners train on."""


def linear_flops(sizes: list[int]) -> int:
    """Forward FLOPs per sample of an MLP with these layer widths (in, hidden..., out)."""
    return sum(2 * a * b for a, b in zip(sizes[:-1], sizes[1:], strict=True))


def sac_update_flops(obs_dim: int, act_dim: int, hidden: list[int], batch: int = BATCH) -> int:
    """FLOPs of one SAC update (fixed entropy coefficient, two critics and their targets).

    Forward passes: actor on s' and on s (2 A); target critics on s' (2 C); critics on
    s (2 C) and on (s, pi(s)) (2 C). Backward (2x forward): the critic loss through the
    two critics (4 C); the actor loss through the two critics and the actor (4 C + 2 A).
    Total ``B * (4 A + 14 C)``. The actor's output layer has ``2 * act_dim`` units
    (mean and log-std).
    """
    actor = linear_flops([obs_dim, *hidden, 2 * act_dim])
    critic = linear_flops([obs_dim + act_dim, *hidden, 1])
    return batch * (4 * actor + 14 * critic)


def ddpg_update_flops(obs_dim: int, act_dim: int, hidden: list[int], batch: int = BATCH) -> int:
    """FLOPs of one DDPG update (one critic, target actor and critic).

    Forward: target actor and target critic on s' (A + C); critic on s (C); actor on s
    and critic on (s, mu(s)) (A + C). Backward: critic loss (2 C); actor loss through
    critic and actor (2 C + 2 A). Total ``B * (4 A + 7 C)``.
    """
    actor = linear_flops([obs_dim, *hidden, act_dim])
    critic = linear_flops([obs_dim + act_dim, *hidden, 1])
    return batch * (4 * actor + 7 * critic)


def gemm_gflops(n: int = 256, seconds: float = 1.0) -> float:
    """Single-thread float32 ``torch.mm`` rate for ``n x n`` by ``n x n`` (GFLOP/s)."""
    import torch

    a, b = torch.randn(n, n), torch.randn(n, n)
    for _ in range(20):
        torch.mm(a, b)
    count, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        for _ in range(50):
            torch.mm(a, b)
        count += 50
    return 2 * n**3 * count / (time.perf_counter() - start) / 1e9


def _minari_root(root: str | None) -> contextlib.AbstractContextManager[None]:
    """``MINARI_DATASETS_PATH`` set to ``root`` for the block (unchanged if ``None``)."""
    return env_vars_set({"MINARI_DATASETS_PATH": root})


def bench_collector(algo: str, env: str, steps: int, dataset_id: str | None = None) -> float:
    """Env steps/s of one :func:`baselines.collect.collect` call.

    Without ``dataset_id`` it writes ``bench/<algo>-v0`` to a temporary Minari root (and
    puts ``MINARI_DATASETS_PATH`` back as it was after); with one, to the current root,
    for side-by-side runs.
    """
    from baselines.collect import collect

    with tempfile.TemporaryDirectory() as tmp, _minari_root(tmp if dataset_id is None else None):
        start = time.perf_counter()
        collect(
            algo,
            env,
            steps,
            seed=0,
            dataset_id=dataset_id or f"bench/{algo}-v0",
            eval_every=steps,
            eval_episodes=1,
            curve_path=Path(tmp) / "curve.csv",
        )
        return steps / (time.perf_counter() - start)


def bench_learner(
    learner: str, dataset_id: str, updates: int, ready: Callable[[], Any] | None = None
) -> float:
    """Updates/s of ``learner.update`` (after 50 warm-up updates).

    ``ready``, if given, is called between the warm-up and the timing: the side-by-side
    runs (:func:`bench_concurrent`) wait there for each other.

    ``learner`` ``d3rlpy-sac/buffer`` is ``d3rlpy-sac`` drawing its batches with d3rlpy's
    own ``ReplayBuffer.sample_transition_batch`` instead of
    :class:`baselines.offline.TransitionTable` (the same batches; the cost of its loop).
    """
    import minari

    from baselines.offline import make_learner

    name, _, sampler = learner.partition("/")
    model = make_learner(name, minari.load_dataset(dataset_id), seed=0)
    if sampler == "buffer":
        model.sampler = model.buffer  # the d3rlpy ReplayBuffer itself
    model.update(50)
    if ready is not None:
        ready()
    start = time.perf_counter()
    model.update(updates)
    return updates / (time.perf_counter() - start)


CONCURRENT_TASKS = ("d3rlpy-sac", "sac")
"""What ``--concurrency`` runs side by side: an offline learner's updates (``learner.update``
after its setup) and the SAC collector's whole ``collect`` call."""


def _concurrent_worker(
    task: str, work: int, env: str, root: str, barrier: Any, results: Any
) -> None:
    """One process of :func:`bench_concurrent`: set up, wait for the others, time ``work``."""
    import torch

    torch.set_num_threads(1)
    os.environ["MINARI_DATASETS_PATH"] = root
    if task == "sac":
        barrier.wait()
        results.put(bench_collector(task, env, work, dataset_id=f"bench/sac-{os.getpid()}-v0"))
        return
    results.put(bench_learner(task, "bench/pps-v0", work, ready=barrier.wait))


def bench_concurrent(task: str, jobs: int, work: int, env: str, root: str) -> list[float]:
    """The rates of ``jobs`` processes doing ``task``'s ``work`` at once (one each).

    The processes are spawned, as the grid's local workers are, and start timing together
    after their setup (a barrier). ``root``: the Minari root holding ``bench/pps-v0``
    (the offline learner's data) and taking the collectors' datasets.
    """
    ctx = mp.get_context("spawn")
    barrier, results = ctx.Barrier(jobs), ctx.Queue()
    procs = [
        ctx.Process(target=_concurrent_worker, args=(task, work, env, root, barrier, results))
        for _ in range(jobs)
    ]
    for proc in procs:
        proc.start()
    try:
        rates = [results.get(timeout=3600) for _ in procs]
    finally:
        for proc in procs:
            proc.join(timeout=60)
            if proc.is_alive():
                proc.terminate()
    if any(proc.exitcode != 0 for proc in procs):
        raise RuntimeError(f"a {task} benchmark process failed")
    return rates


def concurrency_markdown(
    rows: list[tuple[str, str, int, list[list[float]]]], header: str, gflops: float
) -> str:
    """The ``--concurrency`` table: per-process and total rates, and total / one process.

    ``rows``: (task, unit, jobs, one list of per-process rates per repeat). The ratio is
    the median total over the median rate of the task's one-process row of the same run.
    """
    alone = {
        task: statistics.median(r for runs in repeats for r in runs)
        for task, _, jobs, repeats in rows
        if jobs == 1
    }
    lines = [
        header,
        "",
        f"Single-thread float32 GEMM at 256x256x256 (`torch.mm`): **{gflops:.1f} GFLOP/s**.",
        "",
        "| what | unit | processes | per process (median) | totals of the runs | "
        "total (median) | total / one process |",
        "|---|---|---|---|---|---|---|",
    ]
    for task, unit, jobs, repeats in rows:
        per = statistics.median(r for runs in repeats for r in runs)
        totals = [sum(runs) for runs in repeats]
        total = statistics.median(totals)
        ratio = f"{total / alone[task]:.2f}" if task in alone else "-"
        lines.append(
            f"| {task} | {unit} | {jobs} | {per:.1f} | {', '.join(f'{t:.1f}' for t in totals)} "
            f"| {total:.1f} | {ratio} |"
        )
    lines += [
        "",
        "Each process runs on one torch thread, as a grid worker does, and all start timing "
        "together. A total / one process near the number of processes means side-by-side "
        "cells cost no extra wall time each; near 1, they share one core's worth of work "
        "and `--workers 2` only halves each cell's speed.",
    ]
    return "\n".join(lines) + "\n"


@contextlib.contextmanager
def _bench_setup(env_id: str) -> Iterator[tuple[Any, float, str]]:
    """What both benchmarks start from: one torch thread, then ``(env, gflops, root)``.

    ``gflops`` is the median of three :func:`gemm_gflops`; ``root`` a temporary Minari
    root (``MINARI_DATASETS_PATH``, put back on exit) holding ``bench/pps-v0``,
    :data:`PPS_STEPS` PPS transitions of ``env_id``, for the offline learners to train on;
    it is removed on exit.
    """
    import torch

    torch.set_num_threads(1)
    from pps_explore import PlannerExplorer, make_env

    env = make_env(env_id)
    gflops = statistics.median(gemm_gflops() for _ in range(3))
    with tempfile.TemporaryDirectory() as tmp, _minari_root(tmp):
        PlannerExplorer(env).collect(PPS_STEPS, "bench/pps-v0")
        yield env, gflops, tmp


def _run_text() -> str:
    """The date, CPU, CPU count and torch version a benchmark's header names."""
    import torch

    return (
        f"{time.strftime('%Y-%m-%d')}; {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} CPUs, torch {torch.__version__}"
    )


def _main_concurrency(args: Any) -> None:
    rows: list[tuple[str, str, int, list[list[float]]]] = []
    with _bench_setup(args.env) as (_, gflops, tmp):
        for task in CONCURRENT_TASKS:
            unit, work = (
                ("env steps/s", args.collector_steps)
                if task == "sac"
                else ("updates/s", args.updates)
            )
            for jobs in args.concurrency:
                repeats = [
                    bench_concurrent(task, jobs, work, args.env, tmp) for _ in range(args.repeats)
                ]
                rows.append((task, unit, jobs, repeats))
    header = "\n".join(
        [
            f"# Side-by-side cells ({args.env})",
            "",
            f"`python -m baselines.bench_throughput --env {args.env} --concurrency "
            f"{' '.join(map(str, args.concurrency))} --collector-steps {args.collector_steps} "
            f"--updates {args.updates} --repeats {args.repeats}` ({_run_text()}). "
            f"Medians of {args.repeats} runs per row.",
        ]
    )
    emit(concurrency_markdown(rows, header, gflops), args.out)


def main(argv: list[str] | None = None) -> None:
    """Run the benchmark and print (or write) the Markdown table."""
    parser = OneLineParser(prog="python -m baselines.bench_throughput", description=__doc__)
    parser.add_argument("--env", default="DoubleIntegrator")
    parser.add_argument("--collector-steps", type=positive_int, default=2000)
    parser.add_argument("--updates", type=positive_int, default=1000)
    parser.add_argument("--repeats", type=positive_int, default=3)
    parser.add_argument(
        "--concurrency",
        type=positive_int,
        nargs="+",
        default=None,
        metavar="N",
        help="measure N processes side by side instead (e.g. 1 2)",
    )
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    if args.concurrency is not None:
        _main_concurrency(args)
        return

    rows = []
    with _bench_setup(args.env) as (env, gflops, _):
        obs_dim = int(env.observation_space.shape[0])
        act_dim = int(env.action_space.shape[0])
        limits = {
            "sac": sac_update_flops(obs_dim, act_dim, [256, 256]),
            "ddpg": ddpg_update_flops(obs_dim, act_dim, [400, 300]),
            "d3rlpy-sac": sac_update_flops(obs_dim, act_dim, [256, 256]),
            "d3rlpy-sac/buffer": sac_update_flops(obs_dim, act_dim, [256, 256]),
            "sb3-sac": sac_update_flops(obs_dim, act_dim, [256, 256]),
        }
        for algo in ("sac", "ddpg"):
            runs = [
                bench_collector(algo, args.env, args.collector_steps) for _ in range(args.repeats)
            ]
            rows.append(("collector", algo, "env steps/s", runs))
        for learner in ("d3rlpy-sac", "d3rlpy-sac/buffer", "sb3-sac"):
            runs = [
                bench_learner(learner, "bench/pps-v0", args.updates) for _ in range(args.repeats)
            ]
            rows.append(("offline learner", learner, "updates/s", runs))

    lines = [
        f"# Baselines throughput ({args.env})",
        "",
        f"`python -m baselines.bench_throughput --env {args.env} --collector-steps "
        f"{args.collector_steps} --updates {args.updates} --repeats {args.repeats}` "
        f"({_run_text()}, 1 torch thread). Median of {args.repeats} runs; the runs are listed.",
        "",
        f"Single-thread float32 GEMM at 256x256x256 (`torch.mm`): **{gflops:.1f} GFLOP/s**.",
        "",
        "| what | name | unit | median | runs | FLOPs per update | limit (updates/s) | "
        "median / limit |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for kind, name, unit, runs in rows:
        flops = limits[name]
        limit = gflops * 1e9 / flops
        med = statistics.median(runs)
        lines.append(
            f"| {kind} | {name} | {unit} | {med:.1f} | {', '.join(f'{r:.1f}' for r in runs)} | "
            f"{flops / 1e6:.0f} M | {limit:.0f} | {med / limit:.0%} |"
        )
    lines += [
        "",
        "The collectors take one gradient step per env step (SB3's `train_freq=1`, "
        "`gradient_steps=1`) after 100 random steps, so their env steps/s are bounded by "
        "the same update limit; the difference is the env step, the policy's forward "
        "pass for one observation, SB3's Python around each step, recording, the "
        "dataset write and two one-episode evaluations. The limit counts only the "
        "linear layers' multiply-adds at GEMM speed: optimizer steps, activations, "
        "batch sampling and framework overhead come on top, and at batch 256 the "
        "matrices are small enough that per-call overhead matters. `d3rlpy-sac/buffer` "
        "draws the same batches as `d3rlpy-sac` with d3rlpy's own "
        "`ReplayBuffer.sample_transition_batch` (a Python loop over the batch's "
        "transitions) instead of `baselines.offline.TransitionTable`.",
    ]
    text = "\n".join(lines) + "\n"
    emit(text, args.out)


if __name__ == "__main__":
    main()
