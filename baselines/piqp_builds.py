r"""Whether PIQP's build changes what the planner explores on this CPU.

PIQP ships three builds of its solver (AVX-512, AVX2 and a generic one) and
``import piqp`` loads the first the CPU supports. Their floating-point results can differ
in the last bits, and over a long exploration a tree can then grow another way
(docs/getting-started.md: the Acrobot's datasets depend on the CPU). This runs the same
exploration once per build this CPU can load, each in a fresh process where PIQP is made
to load that build (and the dataset goes to a scratch Minari root), and prints what each
made::

    .venv/bin/python -m baselines.piqp_builds --env Acrobot-cont --steps 2e4

One line per build: the module PIQP loaded, the episode count, the coverage and the
dataset's :func:`~pps_explore.data.dataset_digest`; then whether the builds made the same
dataset. Everything else (the CPU, JAX's compiled code, the packages) is the same in
every run, so a difference is the build's.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass

from baselines.cli_common import OneLineParser, fail, non_negative_int, parse_count
from pps_explore.envs import resolve_env_id
from pps_explore.provenance import cpu_info, piqp_module

__all__ = ["BUILDS", "BuildRun", "loadable_builds", "main", "run_build"]

PROG = "python -m baselines.piqp_builds"

BUILDS = ("avx512", "avx2", "generic")
"""PIQP's builds, in the order ``import piqp`` tries them."""

_NEEDS = {"avx512": "avx512f", "avx2": "avx2"}
"""The CPU flag each vector build needs (the generic one runs anywhere)."""

# Run in a fresh interpreter: PIQP picks its build once, at import, from the flags of
# ``piqp.instruction_set``; a stand-in module with the chosen flags comes first.
_CHILD = """
import json, sys, types
build, env_id, steps, seed = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
flags = types.ModuleType("piqp.instruction_set")
flags.avx512f = build == "avx512"
flags.avx2 = build in ("avx512", "avx2")
sys.modules["piqp.instruction_set"] = flags
import gymnasium as gym
import piqp
from pps_explore import PlannerExplorer, default_config
from pps_explore.data import dataset_digest
env = gym.make(env_id)
explorer = PlannerExplorer(env, default_config(env_id, seed=seed))
dataset = explorer.collect(steps, dataset_id="piqp-builds/check-v0")
env.close()
print(json.dumps({
    "module": piqp.__name__,
    "episodes": dataset.total_episodes,
    "coverage": explorer.last_coverage,
    "sha256": dataset_digest(dataset),
}))
"""


@dataclass(frozen=True)
class BuildRun:
    """What one exploration made with one PIQP build."""

    build: str
    """The build PIQP was made to load (one of :data:`BUILDS`)."""
    module: str
    """The module ``import piqp`` did load, e.g. ``piqp.piqp_python_avx2``."""
    episodes: int
    coverage: float
    """Percent of state-space bins reached."""
    sha256: str
    """The dataset's :func:`~pps_explore.data.dataset_digest`."""

    def line(self, native: str) -> str:
        """The build's line of the report (``native``: the build this CPU loads itself)."""
        mark = " (the build this CPU loads)" if self.build == native else ""
        return (
            f"{self.build:8s} {self.module}: {self.episodes:,} episodes, coverage "
            f"{self.coverage:.2f} %, sha256 {self.sha256[:16]}{mark}"
        )


def loadable_builds(flags: Sequence[str] | None = None) -> list[str]:
    """The builds a CPU with these vector flags can run (:func:`cpu_info`'s if ``None``)."""
    have = set(cpu_info().get("cpu_vector_flags", []) if flags is None else flags)
    return [b for b in BUILDS if b not in _NEEDS or _NEEDS[b] in have]


def run_build(build: str, env_id: str, steps: int, seed: int) -> BuildRun:
    """Explore ``steps`` transitions of ``env_id`` with PIQP's ``build``, in a new process.

    The dataset is written to a temporary Minari root, removed afterwards.

    Raises:
        RuntimeError: The process failed (its last line of stderr), or PIQP loaded
            another build than ``build``.
    """
    with tempfile.TemporaryDirectory(prefix="piqp-builds-") as root:
        env = {**os.environ, "MINARI_DATASETS_PATH": root}
        done = subprocess.run(
            [sys.executable, "-c", _CHILD, build, env_id, str(steps), str(seed)],
            capture_output=True,
            text=True,
            env=env,
            check=False,
        )
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["no output"])[-1]
        raise RuntimeError(f"the {build} run failed: {last}")
    result = json.loads(done.stdout.strip().splitlines()[-1])
    if result["module"] != piqp_module(build):
        raise RuntimeError(f"asked PIQP for its {build} build, it loaded {result['module']}")
    return BuildRun(build=build, **result)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the exploration with each loadable build and print the report."""
    parser = OneLineParser(prog=PROG, description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", default="Acrobot-cont", help="env alias or Gymnasium id")
    parser.add_argument(
        "--steps",
        type=parse_count,
        default=20_000,
        help="transitions per run (default 2e4)",
    )
    parser.add_argument(
        "--seed", type=non_negative_int, default=0, help="seed of each run (default 0)"
    )
    args = parser.parse_args(argv)
    try:
        env_id = resolve_env_id(args.env)
    except ValueError as exc:
        fail(PROG, str(exc))
    builds = loadable_builds()
    native = builds[0]
    print(
        f"{env_id}, {args.steps:,} steps, seed {args.seed}; builds this CPU can load: "
        f"{', '.join(builds)}"
    )
    runs = []
    for build in builds:
        try:
            runs.append(run_build(build, env_id, args.steps, args.seed))
        except RuntimeError as exc:
            fail(PROG, str(exc), code=1)
        print(runs[-1].line(native), flush=True)
    kinds = len({run.sha256 for run in runs})
    verdict = "the same dataset" if kinds == 1 else f"{kinds} different datasets"
    print(f"{len(runs)} builds: {verdict}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
