"""SIGINT/SIGTERM save a checkpoint; ``--resume`` gives the uninterrupted run's dataset.

The reference is always an uninterrupted run with the same env, seed and step count;
"equal" means every array of every episode, the episode metadata (parent, node,
target, ...) and the dataset's coverage, tree size and planner counters.
"""

import json
import os
import random
import signal
import subprocess
import time

import gymnasium as gym
import minari
import numpy as np
import pytest

from pps_explore import PlannerExplorer, make_env
from pps_explore.checkpoint import (
    ExplorationInterrupted,
    checkpoint_path,
    load_checkpoint,
    save_checkpoint,
)
from pps_explore.data import dataset_exists
from tests.helpers import EXE, assert_same_dataset, interrupt_after, popen, run

ENVS = ["DoubleIntegrator", "PlanarArm", "Acrobot-cont", "MountainCar-cont"]


@pytest.mark.parametrize("env_name", ENVS)
def test_interrupt_and_resume_equals_uninterrupted(env_name: str) -> None:
    steps = 1500
    before = signal.getsignal(signal.SIGINT)  # SIG_IGN under `nohup ... &`, else Python's
    PlannerExplorer(make_env(env_name)).collect(steps, "ref/run-v0")
    ckpt = checkpoint_path("res/run-v0")
    # interrupted twice (SIGINT, then SIGTERM during the first resume), resumed twice
    for n_ext, signum in ((30, signal.SIGINT), (20, signal.SIGTERM)):
        with pytest.raises(ExplorationInterrupted) as info:
            PlannerExplorer(make_env(env_name)).collect(
                steps,
                "res/run-v0",
                checkpoint=ckpt,
                resume=ckpt.exists(),
                progress=interrupt_after(n_ext, signum),
            )
        assert info.value.signal_number == signum
        assert info.value.exit_code == 128 + signum
        assert 0 < info.value.steps_done < steps
        assert ckpt.exists() and not dataset_exists("res/run-v0")
    assert signal.getsignal(signal.SIGINT) is before  # handlers restored
    saved = load_checkpoint(ckpt)
    assert saved.steps_done == sum(e.length for e in saved.extensions)
    PlannerExplorer(make_env(env_name)).collect(steps, "res/run-v0", checkpoint=ckpt, resume=True)
    assert not ckpt.exists()  # removed once the dataset is written
    assert assert_same_dataset("ref/run-v0", "res/run-v0") > 0
    # resumed on the same kind of machine: one machine, nothing to say
    assert "explored_on_machines" not in minari.load_dataset("res/run-v0").storage.metadata


def test_signal_at_the_last_extension_resumes_to_the_write() -> None:
    explorer = PlannerExplorer(make_env("DoubleIntegrator"))

    def progress(ext) -> None:
        if explorer.stats.transitions == 50:
            os.kill(os.getpid(), signal.SIGINT)

    with pytest.raises(ExplorationInterrupted) as info:
        explorer.collect(50, "res/last-v0", checkpoint_every=1e9, progress=progress)
    assert info.value.steps_done == 50
    PlannerExplorer(make_env("DoubleIntegrator")).collect(50, "res/last-v0", resume=True)
    PlannerExplorer(make_env("DoubleIntegrator")).collect(50, "ref/last-v0")
    assert_same_dataset("ref/last-v0", "res/last-v0")


def test_cli_second_signal_exits_at_once(minari_root) -> None:
    proc = popen(
        [EXE, "--env", "DoubleIntegrator", "--steps", "1e6", "--no-progress"],
        minari_root,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(4)
    proc.send_signal(signal.SIGTERM)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode in (128 + signal.SIGINT, 128 + signal.SIGTERM)  # the second's
    assert err.strip().splitlines() == [
        "pps-explore: error: interrupted twice; stopped at once, nothing was written"
    ]
    assert not dataset_exists("pps/doubleintegrator/aqr-rrt-v0")


def test_second_signal_aborts_at_once_and_writes_nothing() -> None:
    calls = [0]
    before = signal.getsignal(signal.SIGINT)

    def progress(ext) -> None:
        calls[0] += 1
        if calls[0] == 3:
            os.kill(os.getpid(), signal.SIGINT)
            os.kill(os.getpid(), signal.SIGINT)

    with pytest.raises(KeyboardInterrupt):
        PlannerExplorer(make_env("DoubleIntegrator")).collect(
            500, "res/abort-v0", checkpoint=checkpoint_path("res/abort-v0"), progress=progress
        )
    assert not dataset_exists("res/abort-v0")
    assert signal.getsignal(signal.SIGINT) is before


def test_resume_refuses_other_config_env_and_fewer_steps() -> None:
    ckpt = checkpoint_path("res/cfg-v0")
    with pytest.raises(ExplorationInterrupted):
        PlannerExplorer(make_env("DoubleIntegrator")).collect(
            500, "res/cfg-v0", checkpoint=ckpt, progress=interrupt_after(20, signal.SIGINT)
        )
    from pps_explore import default_config

    other_seed = default_config("pps_explore/DoubleIntegrator-v0", seed=3)
    with pytest.raises(ValueError, match=r"seed=0 \(now 3\)"):
        PlannerExplorer(make_env("DoubleIntegrator"), other_seed).collect(
            500, "res/cfg-v0", resume=True
        )
    with pytest.raises(ValueError, match="of env 'pps_explore/DoubleIntegrator-v0'"):
        PlannerExplorer(make_env("MountainCar-cont")).collect(
            500, "res/cfg-v0", checkpoint=ckpt, resume=True
        )
    with pytest.raises(ValueError, match="ask for at least 100"):
        PlannerExplorer(make_env("DoubleIntegrator")).collect(50, "res/cfg-v0", resume=True)
    assert ckpt.exists()  # a refused resume leaves the checkpoint alone


def test_checkpoint_round_trip_and_bad_files(tmp_path) -> None:
    explorer = PlannerExplorer(make_env("Acrobot-cont"))
    exts = list(explorer.explore(300))
    arrays, info = explorer.planner.snapshot()
    path = save_checkpoint(
        tmp_path / "c.npz",
        header={"env_id": "x", "steps_done": 300},
        tree=arrays,
        planner=info,
        extensions=exts,
    )
    loaded = load_checkpoint(path)
    assert loaded.header["steps_done"] == 300 and len(loaded.extensions) == len(exts)
    for a, b in zip(exts, loaded.extensions, strict=True):
        assert a.status == b.status and a.parent == b.parent and a.node == b.node
        for name in ("observations", "states", "actions", "rewards", "target"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
        assert a.actions.dtype == b.actions.dtype
    for name, value in arrays.items():
        np.testing.assert_array_equal(loaded.tree[name], value)
    assert not list(tmp_path.glob(".c.npz.tmp-*"))
    (tmp_path / "bad.npz").write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="not a readable pps-explore checkpoint"):
        load_checkpoint(tmp_path / "bad.npz")
    with pytest.raises(FileNotFoundError):
        load_checkpoint(tmp_path / "missing.npz")


def test_checkpoint_config_compared_as_values(tmp_path) -> None:
    """A checkpoint whose config says ``"aqr_r": 1`` resumes a run that says ``1.0``.

    Before configs stored their numbers as floats, ``PlannerConfig(aqr_r=1)`` wrote 1;
    the same run's config now writes 1.0, the same weight.
    """
    from pps_explore import PlannerConfig

    explorer = PlannerExplorer(make_env("DoubleIntegrator"))
    exts = list(explorer.explore(20))
    arrays, info = explorer.planner.snapshot()
    now = PlannerConfig(aqr_r=1)
    saved = {**now.to_dict(), "aqr_r": 1}
    header = {"env_id": "x", "steps_done": 20, "config": json.dumps(saved, sort_keys=True)}
    path = save_checkpoint(
        tmp_path / "c.npz", header=header, tree=arrays, planner=info, extensions=exts
    )
    loaded = load_checkpoint(path)
    assert loaded.header["config"] != now.to_json()  # the texts differ: 1 and 1.0
    loaded.check_matches(env_id="x", config_json=now.to_json(), n_steps=20)
    with pytest.raises(ValueError, match=r"aqr_r=1 \(now 2.0\)"):
        loaded.check_matches(env_id="x", config_json=PlannerConfig(aqr_r=2).to_json(), n_steps=20)


# -- the CLI, as a user runs it ------------------------------------------------------


def _cli(root, *args, **kwargs):
    return run([EXE, *args, "--no-progress"], root, **kwargs)


def _interrupt_cli(
    root, args, signum, delay: float, *, after_checkpoint: str | None = None
) -> subprocess.CompletedProcess:
    """Run the CLI and signal it ``delay`` s after the start.

    With ``after_checkpoint`` (a dataset id), the delay counts from the run's first
    periodic checkpoint instead, so the signal lands while exploring however slowly the
    machine starts the CLI.
    """
    proc = popen(
        [EXE, *args, "--no-progress"],
        root,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    if after_checkpoint is not None:
        ckpt = checkpoint_path(after_checkpoint)
        deadline = time.monotonic() + 120
        while not ckpt.exists() and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
    time.sleep(delay)
    proc.send_signal(signum)
    out, err = proc.communicate(timeout=120)
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def _cli_resume_trial(
    root, signum: int, delay: float, steps: int = 30_000, *, while_exploring: bool = False
) -> str:
    args = ["--env", "DoubleIntegrator", "--steps", str(steps), "--dataset-id", "cli/res-v0"]
    if while_exploring:  # a periodic checkpoint tells when exploring is under way
        done = _interrupt_cli(
            root, [*args, "--checkpoint-every", "0.2"], signum, delay, after_checkpoint="cli/res-v0"
        )
    else:
        done = _interrupt_cli(root, args, signum, delay)
    ckpt = checkpoint_path("cli/res-v0")
    if done.returncode == 0:  # finished before the signal: nothing to resume
        return "finished"
    err = done.stderr.strip().splitlines()
    if not ckpt.exists():  # signalled before exploring began: nothing to resume
        assert not dataset_exists("cli/res-v0")
        if done.returncode == -signum:  # in the interpreter's first ~0.2 s
            return "before-start"
        assert done.returncode == 128 + signum, done.stderr
        assert err == ["pps-explore: error: interrupted before exploring; nothing was written"]
        return "before-start"
    assert done.returncode == 128 + signum, done.stderr
    assert len(err) == 1 and "checkpoint saved to" in err[0] and "--resume" in err[0], err
    again = _cli(root, *args)  # forgetting --resume is refused, the checkpoint kept
    assert again.returncode == 2 and "pass --resume" in again.stderr and ckpt.exists()
    resumed = _cli(root, *args, "--resume")
    assert resumed.returncode == 0, resumed.stderr
    assert not ckpt.exists()
    assert_same_dataset("cli/ref-v0", "cli/res-v0")
    _remove("cli/res-v0")
    return "resumed"


def _remove(dataset_id: str) -> None:
    import shutil

    from pps_explore.data.writer import dataset_path

    shutil.rmtree(dataset_path(dataset_id))


@pytest.fixture(scope="module")
def _reference_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("reference")
    out = _cli(root, "--env", "DoubleIntegrator", "--steps", "30000", "--dataset-id", "cli/ref-v0")
    assert out.returncode == 0, out.stderr
    return root


@pytest.fixture
def cli_reference(minari_root, _reference_root):
    """The uninterrupted CLI run (made once per module), copied into this test's root."""
    import shutil

    shutil.copytree(_reference_root / "cli", minari_root / "cli")
    return minari_root


@pytest.mark.parametrize(
    "signum", [signal.SIGINT, pytest.param(signal.SIGTERM, marks=pytest.mark.expensive)]
)
def test_cli_interrupt_then_resume_equals_uninterrupted(cli_reference, signum) -> None:
    assert _cli_resume_trial(cli_reference, signum, delay=0.5, while_exploring=True) == "resumed"


@pytest.mark.expensive
def test_cli_interrupt_resume_many_trials(cli_reference) -> None:
    """20 signals at random moments; prints the tally."""
    rng = random.Random(0)
    tally: dict[str, int] = {}
    for _ in range(20):
        signum = rng.choice([signal.SIGINT, signal.SIGTERM])
        outcome = _cli_resume_trial(cli_reference, signum, delay=rng.uniform(0.5, 9.0))
        tally[outcome] = tally.get(outcome, 0) + 1
    print("resume trials:", tally)
    assert tally.get("resumed", 0) >= 10


def test_cli_periodic_checkpoint_survives_kill_9(cli_reference) -> None:
    args = ["--env", "DoubleIntegrator", "--steps", "30000", "--dataset-id", "cli/res-v0"]
    proc = popen(
        [EXE, *args, "--no-progress", "--checkpoint-every", "0.5"],
        cli_reference,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    ckpt = checkpoint_path("cli/res-v0")
    deadline = time.monotonic() + 60
    while not ckpt.exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    time.sleep(0.7)
    proc.kill()
    proc.wait()
    assert ckpt.exists() and not dataset_exists("cli/res-v0")
    assert load_checkpoint(ckpt).steps_done < 30000
    resumed = _cli(cli_reference, *args, "--resume")
    assert resumed.returncode == 0, resumed.stderr
    assert_same_dataset("cli/ref-v0", "cli/res-v0")


def test_cli_resume_bad_inputs(minari_root) -> None:
    base = ["--env", "DoubleIntegrator", "--steps", "500", "--dataset-id", "cli/bad-v0"]
    cases = {
        "no checkpoint": (base + ["--resume"], "no checkpoint at"),
        "bad interval": (
            base + ["--checkpoint-every", "0"],
            "argument --checkpoint-every: expected a positive number, got '0' (see",
        ),
    }
    for name, (args, message) in cases.items():
        out = _cli(minari_root, *args)
        assert out.returncode == 2, name
        lines = out.stderr.strip().splitlines()
        assert len(lines) == 1 and message in lines[0], (name, lines)
        assert "Traceback" not in out.stderr
    ckpt = checkpoint_path("cli/bad-v0")
    with pytest.raises(ExplorationInterrupted):
        PlannerExplorer(gym.make("pps_explore/DoubleIntegrator-v0")).collect(
            500, "cli/bad-v0", checkpoint=ckpt, progress=interrupt_after(5, signal.SIGINT)
        )
    for args, message in (
        (base[:-2] + ["--dataset-id", "cli/bad-v0", "--seed", "4", "--resume"], "seed=0 (now 4)"),
        (
            [
                "--env",
                "DoubleIntegrator",
                "--steps",
                "10",
                "--dataset-id",
                "cli/bad-v0",
                "--resume",
            ],
            "ask for at least",
        ),
    ):
        out = _cli(minari_root, *args)
        lines = out.stderr.strip().splitlines()
        assert out.returncode == 2 and len(lines) == 1 and message in lines[0], lines
    out = _cli(minari_root, *base, "--overwrite")  # starts afresh, the checkpoint goes
    assert out.returncode == 0, out.stderr
    assert not ckpt.exists()


def test_a_run_resumed_on_another_kind_of_machine_says_so(minari_root) -> None:
    from pps_explore.provenance import machine_info

    ckpt = checkpoint_path("cli/moved-v0")
    with pytest.raises(ExplorationInterrupted):
        PlannerExplorer(gym.make("pps_explore/DoubleIntegrator-v0")).collect(
            500, "cli/moved-v0", checkpoint=ckpt, progress=interrupt_after(5, signal.SIGINT)
        )
    saved = load_checkpoint(ckpt)
    assert saved.header["machines"] == [json.loads(json.dumps(machine_info()))]
    build = "avx2" if machine_info()["piqp_build"] == "avx512" else "avx512"  # not this one's
    other = {**machine_info(), "cpu_model": "Another CPU", "piqp_build": build}
    save_checkpoint(  # as if the first part had run on another kind of machine
        ckpt,
        header={**saved.header, "machines": [other]},
        tree=saved.tree,
        planner=saved.planner,
        extensions=saved.extensions,
    )
    base = ["--env", "DoubleIntegrator", "--steps", "500", "--dataset-id", "cli/moved-v0"]
    out = _cli(minari_root, *base, "--resume")
    assert out.returncode == 0, out.stderr
    warning = out.stderr.strip().splitlines()
    assert len(warning) == 1 and warning[0].startswith(
        "pps-explore: warning: the checkpoint was made on another kind of machine (cpu_model "
        "'Another CPU' (here "
    )
    assert f"piqp_build {build!r} (here {machine_info()['piqp_build']!r})" in warning[0]
    meta = minari.load_dataset("cli/moved-v0").storage.metadata
    assert [m["cpu_model"] for m in meta["explored_on_machines"]] == [
        "Another CPU",
        machine_info()["cpu_model"],
    ]
    assert meta["machine"] == machine_info()
