"""``baselines.piqp_builds``: one exploration per PIQP build, each in its own process."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import pytest

from baselines.piqp_builds import loadable_builds, main, run_build
from pps_explore import PlannerExplorer, default_config
from pps_explore.data import dataset_digest
from pps_explore.provenance import piqp_build, piqp_module
from tests.helpers import run_module

ENV_ID = "pps_explore/DoubleIntegrator-v0"
STEPS = 300


def test_loadable_builds_follow_the_cpu_flags() -> None:
    assert loadable_builds(["avx", "avx2", "avx512f", "fma"]) == ["avx512", "avx2", "generic"]
    assert loadable_builds(["avx", "avx2", "fma", "sse4_2"]) == ["avx2", "generic"]
    assert loadable_builds(["sse4_2"]) == ["generic"]
    assert loadable_builds()[0] == piqp_build()  # the first is the one this CPU loads


def test_the_native_run_makes_the_dataset_this_process_makes() -> None:
    """The child's build, episodes and digest against a collection done here."""
    env = gym.make(ENV_ID)
    try:
        explorer = PlannerExplorer(env, default_config(ENV_ID, seed=3))
        dataset = explorer.collect(STEPS, dataset_id="here/check-v0")
    finally:
        env.close()
    episodes, digest = dataset.total_episodes, dataset_digest(dataset)
    native = run_build(piqp_build(), ENV_ID, STEPS, 3)
    assert native.module == piqp_module(piqp_build())
    assert (native.episodes, native.sha256) == (episodes, digest)
    assert native.coverage == pytest.approx(explorer.last_coverage)


def test_the_generic_build_is_loaded_when_asked_for() -> None:
    run = run_build("generic", ENV_ID, STEPS, 3)
    assert run.module == "piqp.piqp_python"
    assert run.episodes > 0 and len(run.sha256) == 64


def test_the_cli_reports_each_build_and_a_verdict(tmp_path: Path) -> None:
    done = run_module(
        "baselines.piqp_builds", ["--env", "DoubleIntegrator", "--steps", str(STEPS)], tmp_path
    )
    assert done.returncode == 0, done.stderr
    lines = done.stdout.strip().splitlines()
    builds = loadable_builds()
    assert lines[0].startswith(f"{ENV_ID}, {STEPS} steps, seed 0")
    assert [line.split()[0] for line in lines[1:-1]] == builds
    assert "(the build this CPU loads)" in lines[1]
    assert lines[-1].startswith(f"{len(builds)} builds: ")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--env", "Nope"], "unknown env 'Nope'"),
        (["--steps", "0"], "argument --steps"),
    ],
)
def test_bad_arguments_are_one_line(argv: list[str], message: str, capsys) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err
