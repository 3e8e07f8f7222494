"""Micro-benchmark of the planner math: AQR nearest node, MPC set_model and solve.

Plain script (no pytest): prints microseconds per call on this machine for a 4-D
system (Acrobot, linearised at random targets), ``K = 20`` horizons, ``N = 10^3,
10^4, 10^5`` tree nodes, and MPC horizons ``h = 10, 20`` with hard and with soft
(exact-penalty) velocity constraints.

    python baselines/bench_planning_math.py [--blas-threads 1] [--seed 0]

Timings are the minimum over repeats (the median in brackets) of
``time.perf_counter`` loops; on a shared machine the minimum is the most
reproducible figure.  ``--blas-threads`` limits the BLAS thread pool with
threadpoolctl (small matrix products are fastest single-threaded; the run
reports the pool size either way).
"""

from __future__ import annotations

import argparse
import platform
import time
from collections.abc import Callable

import numpy as np

from pps_explore import make_env
from pps_explore.planning import AQRMetric, MPCSteer, affine_discretize

K_HORIZONS = 20
NODE_COUNTS = (1_000, 10_000, 100_000)
MPC_HORIZONS = (10, 20)


def _time(fn: Callable[[], object], number: int, repeat: int = 7) -> tuple[float, float]:
    """(min, median) microseconds per call of ``fn`` over ``repeat`` loops of ``number``."""
    fn()  # warm-up
    runs = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        runs.append((time.perf_counter() - t0) / number * 1e6)
    return min(runs), float(np.median(runs))


def _fmt(t: tuple[float, float]) -> str:
    return f"{t[0]:9.1f} us  [{t[1]:9.1f}]"


def main() -> None:
    """Run the benchmark and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--blas-threads", type=int, default=None)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    limiter = None
    try:
        from threadpoolctl import threadpool_info, threadpool_limits

        if args.blas_threads is not None:
            limiter = threadpool_limits(limits=args.blas_threads, user_api="blas")
        blas = ", ".join(f"{i['internal_api']}:{i['num_threads']}" for i in threadpool_info() if i)
    except ImportError:  # pragma: no cover - threadpoolctl is optional
        blas = "unknown (threadpoolctl not installed)"

    rng = np.random.default_rng(args.seed)
    env = make_env("Acrobot-cont").unwrapped
    low, high = env.state_space.low, env.state_space.high
    dt = env.dt
    n = low.shape[0]
    print(f"pps-explore planning micro-benchmark  ({platform.processor() or platform.machine()})")
    print(f"system: Acrobot (n={n}, m=1), dt={dt}; BLAS threads: {blas}")
    print("numbers: min over repeats [median], microseconds per call\n")

    # --- per target -----------------------------------------------------------------
    targets = rng.uniform(low, high, size=(64, n)) * np.array([1.0, 1.0, 0.3, 0.3])
    lins = [env.linearize(x, np.zeros(1)) for x in targets]
    it = iter(range(10**9))

    def linearize() -> object:
        return env.linearize(targets[next(it) % 64], np.zeros(1))

    print("per target")
    print(f"  env.linearize (jitted JAX)            {_fmt(_time(linearize, 200))}")
    a, b, c = lins[0]
    t_disc = _time(lambda: affine_discretize(a, b, c, dt), 500)
    print(f"  affine_discretize                     {_fmt(t_disc)}")
    r = np.eye(1)
    print(
        f"  AQRMetric.build (K={K_HORIZONS})               "
        f"{_fmt(_time(lambda: AQRMetric.build(a, b, c, r, dt, K_HORIZONS), 300))}"
    )

    # --- nearest ----------------------------------------------------------------------
    metric = AQRMetric.build(a, b, c, r, dt, K_HORIZONS)
    print(f"\nnearest node (n={n}, K={metric.horizons.shape[0]})")
    for num in NODE_COUNTS:
        nodes = rng.uniform(low, high, size=(num, n))
        x_bar = env.state_difference(nodes, targets[0])
        mask = rng.random(num) > 0.05
        number = max(3, 200_000 // num)
        t_fold = _time(lambda nodes=nodes: env.state_difference(nodes, targets[0]), number)
        t_near = _time(lambda x_bar=x_bar: metric.nearest(x_bar), number)
        t_mask = _time(lambda x_bar=x_bar, mask=mask: metric.nearest(x_bar, mask), number)
        print(
            f"  N={num:>7,}  nearest {_fmt(t_near)}  with mask {_fmt(t_mask)}"
            f"  ({t_near[0] / num * 1e3:5.1f} ns/node; state_difference {t_fold[0]:8.1f} us)"
        )

    # --- MPC --------------------------------------------------------------------------
    x_min, x_max = low.copy(), high.copy()
    x_min[:2], x_max[:2] = -np.inf, np.inf  # wrapped angles: no box constraint
    models = [affine_discretize(*lin, dt) for lin in lins]
    q = 1.0 / (high - low) ** 2  # the planner's normalised weights (q_terminal_factor 100)
    print(
        "\nMPC steering (Q=1/range², Q_L=100 Q, R=0.1; velocity bounds hard, or soft with"
        " slack_weight 1e4)"
    )

    def stats(us: list[float]) -> str:
        a = np.array(us) * 1e6
        return f"mean {a.mean():6.1f} us  median {np.median(a):6.1f} us  over {a.size:4d} steps"

    for h in MPC_HORIZONS:
        steers = {
            mode: MPCSteer(
                h, q, 100 * q, [0.1], x_min, x_max, [-1.0], [1.0], state_constraints=mode
            )
            for mode in ("hard", "soft")
        }
        t_set = {}
        for mode, steer in steers.items():
            j = iter(range(10**9))

            def set_model(steer: MPCSteer = steer, j=j) -> None:
                k = next(j) % 64
                g_mat, h_mat, g_vec = models[k]
                steer.set_model(g_mat, h_mat, g_vec, targets[k], np.zeros(1), targets[k])

            t_set[mode] = _time(set_model, 200)
        # 320 shrinking-horizon loops from nodes near the targets, stepping the linear
        # model with the soft action; the hard QP is solved at the same states until its
        # first failure (where the planner's loop stops).  Where hard solves, the soft
        # action equals it (exact penalty), so the states are those of hard's own loop.
        hard, soft = steers["hard"], steers["soft"]
        t_hard_ok: list[float] = []
        t_hard_bad: list[float] = []
        t_soft_same: list[float] = []
        t_soft_rest: list[float] = []
        diffs: list[float] = []
        for _ in range(5):
            for k in range(64):
                g_mat, h_mat, g_vec = models[k]
                for steer in (hard, soft):
                    steer.set_model(g_mat, h_mat, g_vec, targets[k], np.zeros(1), targets[k])
                dx = rng.normal(size=n) * np.array([0.1, 0.1, 0.3, 0.3])
                hard_alive = True
                for L in range(h, 0, -1):
                    if hard_alive:
                        t0 = time.perf_counter()
                        a_hard = hard.solve(L, dx)
                        t1 = time.perf_counter()
                        hard_alive = a_hard is not None
                        (t_hard_ok if hard_alive else t_hard_bad).append(t1 - t0)
                    t0 = time.perf_counter()
                    act = soft.solve(L, dx)
                    t1 = time.perf_counter()
                    assert act is not None, soft.failures
                    if hard_alive:
                        t_soft_same.append(t1 - t0)
                        diffs.append(float(np.abs(act - a_hard).max()))
                    else:
                        t_soft_rest.append(t1 - t0)
                    dx = g_mat @ dx + h_mat @ act + g_vec
        print(f"  h={h:2d}  set_model hard {_fmt(t_set['hard'])}  soft {_fmt(t_set['soft'])}")
        print(f"        hard solve (solved)   {stats(t_hard_ok)}")
        if t_hard_bad:
            print(
                f"        hard solve (failed)   {stats(t_hard_bad)}; "
                f"{len(t_hard_bad)}/320 loops stopped early, {dict(hard.failures)}"
            )
        print(
            f"        soft, the same QPs    {stats(t_soft_same)}; "
            f"|a_soft - a_hard| max {max(diffs):.1e}, > 1e-4 in {np.sum(np.array(diffs) > 1e-4)}"
        )
        if t_soft_rest:
            print(
                f"        soft, hard infeasible {stats(t_soft_rest)}; {soft.soft_violations} "
                f"solves with slack > {soft.slack_tol:g}, failures {dict(soft.failures)}"
            )
    if limiter is not None:
        limiter.restore_original_limits()


if __name__ == "__main__":
    main()
