"""``baselines.piqp_builds``: one exploration per PIQP build, each in its own process."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest

from baselines.piqp_builds import dataset_digest, loadable_builds, main, run_build
from pps_explore import PlannerExplorer
from pps_explore.planning.config import default_config
from pps_explore.provenance import piqp_build
from tests.helpers import run_module

ENV_ID = "pps_explore/DoubleIntegrator-v0"
STEPS = 300


def test_loadable_builds_follow_the_cpu_flags() -> None:
    assert loadable_builds(["avx", "avx2", "avx512f", "fma"]) == ["avx512", "avx2", "generic"]
    assert loadable_builds(["avx", "avx2", "fma", "sse4_2"]) == ["avx2", "generic"]
    assert loadable_builds(["sse4_2"]) == ["generic"]
    assert loadable_builds()[0] == piqp_build()  # the first is the one this CPU loads


class _Episodes:
    """Stands in for a Minari dataset: ``iterate_episodes`` over given arrays."""

    def __init__(self, *episodes: tuple[np.ndarray, np.ndarray]) -> None:
        self.episodes = [SimpleNamespace(observations=o, actions=a) for o, a in episodes]

    def iterate_episodes(self):
        return iter(self.episodes)


def test_the_digest_sees_every_observation_and_action() -> None:
    obs, act = np.zeros((3, 2)), np.zeros((2, 1))
    changed_obs, changed_act = obs.copy(), act.copy()
    changed_obs[2, 1], changed_act[1, 0] = 1e-12, 1e-12
    base = dataset_digest(_Episodes((obs, act), (obs, act)))
    assert base[0] == 2
    assert dataset_digest(_Episodes((obs, act), (obs, act))) == base
    assert dataset_digest(_Episodes((obs, act), (changed_obs, act)))[1] != base[1]
    assert dataset_digest(_Episodes((obs, act), (obs, changed_act)))[1] != base[1]
    assert dataset_digest(_Episodes((obs, act)))[1] != base[1]


def test_the_native_run_makes_the_dataset_this_process_makes() -> None:
    """The child's build, episodes and digest against a collection done here."""
    explorer = PlannerExplorer(gym.make(ENV_ID), default_config(ENV_ID, seed=3))
    episodes, digest = dataset_digest(explorer.collect(STEPS, dataset_id="here/check-v0"))
    native = run_build(piqp_build(), ENV_ID, STEPS, 3)
    suffix = "" if piqp_build() == "generic" else f"_{piqp_build()}"
    assert native.module == f"piqp.piqp_python{suffix}"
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
