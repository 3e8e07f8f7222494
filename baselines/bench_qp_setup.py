"""A/B of the MPC's PIQP use: ``update`` in place (before) against a fresh ``setup`` (now).

Since pps-explore sets every QP up afresh (so that a resumed run equals an
uninterrupted one), this checks what that costs: the planner alone
(``PlannerExplorer.explore``) with the ``MPCSteer`` of an older revision, which
updated its solvers in place, against the current one, interleaved in one process.

    python -m baselines.bench_qp_setup --ref a45e25e --env Acrobot-cont --steps 20000 --repeats 4
"""

from __future__ import annotations

import importlib.util
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from baselines.cli_common import OneLineParser, fail, positive_int


def _old_steer(ref: str):
    """``MPCSteer`` of revision ``ref`` (read with ``git show``)."""
    root = Path(__file__).resolve().parent.parent
    out = subprocess.run(
        ["git", "show", f"{ref}:pps_explore/planning/steering.py"],
        capture_output=True,
        text=True,
        cwd=root,
    )
    if out.returncode != 0:
        fail("python -m baselines.bench_qp_setup", f"cannot read revision {ref!r}: {out.stderr}")
    path = Path(tempfile.mkdtemp()) / "steering_ref.py"
    path.write_text(out.stdout)
    spec = importlib.util.spec_from_file_location("steering_ref", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules["steering_ref"] = module
    spec.loader.exec_module(module)
    return module.MPCSteer


def main(argv: list[str] | None = None) -> None:
    """Run the A/B and print medians."""
    parser = OneLineParser(prog="python -m baselines.bench_qp_setup", description=__doc__)
    parser.add_argument("--ref", default="a45e25e", help="revision with the in-place update")
    parser.add_argument("--env", default="Acrobot-cont")
    parser.add_argument("--steps", type=positive_int, default=20_000)
    parser.add_argument("--repeats", type=positive_int, default=4)
    args = parser.parse_args(argv)

    import pps_explore.planning.rrt as rrt
    from pps_explore import PlannerExplorer, make_env
    from pps_explore.planning.steering import MPCSteer

    variants = {"update in place (ref)": _old_steer(args.ref), "fresh setup (now)": MPCSteer}
    times: dict[str, list[float]] = {name: [] for name in variants}
    for steer in variants.values():  # warm-up: JAX compilation, PIQP, caches
        rrt.MPCSteer = steer
        for _ext in PlannerExplorer(make_env(args.env)).explore(500):
            pass
    for _ in range(args.repeats):
        for name, steer in variants.items():
            rrt.MPCSteer = steer
            explorer = PlannerExplorer(make_env(args.env))
            start = time.perf_counter()
            for _ext in explorer.explore(args.steps):
                pass
            times[name].append(time.perf_counter() - start)
    rrt.MPCSteer = MPCSteer
    print(f"{args.env}, {args.steps} steps, {args.repeats} interleaved runs each")
    for name, runs in times.items():
        shown = ", ".join(f"{t:.2f}" for t in runs)
        print(f"  {name:22s} median {statistics.median(runs):.2f} s  ({shown})")


if __name__ == "__main__":
    main()
