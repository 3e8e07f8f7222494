"""The ``pps-explore`` command, run as a subprocess the way a user types it."""

import json
from pathlib import Path

import pytest

from tests.helpers import run_cli, run_python


def _run(args, root, cwd=None):
    """``pps-explore *args`` run in ``cwd`` (default: the Minari root)."""
    return run_cli(args, root, cwd=cwd or root)


def _datasets(root: Path) -> list[str]:
    return sorted(str(p.parent.relative_to(root)) for p in root.rglob("data") if p.is_dir())


def test_small_run_writes_a_dataset_and_summary(minari_root, tmp_path) -> None:
    out = _run(
        [
            "--env",
            "doubleintegrator",
            "--steps",
            "3e2",
            "--seed",
            "2",
            "--dataset-id",
            "cli/di/run-v0",
            "--no-progress",
        ],
        minari_root,
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr
    for word in (
        "cli/di/run-v0",
        "transitions   300",
        "episodes",
        "tree nodes",
        "QP failures",
        "coverage",
        "wall time",
        "minari.load_dataset('cli/di/run-v0')",
    ):
        assert word in out.stdout
    assert _datasets(minari_root) == ["cli/di/run-v0"]
    load = run_python(
        "import minari; d = minari.load_dataset('cli/di/run-v0'); "
        "print(d.total_steps, d.storage.metadata['seed'])",
        minari_root,
        cwd=tmp_path,
    )
    assert load.stdout.split() == ["300", "2"]

    again = _run(
        ["--env", "DoubleIntegrator", "--steps", "100", "--dataset-id", "cli/di/run-v0"],
        minari_root,
    )
    assert again.returncode == 2
    assert "already exists" in again.stderr and "--overwrite" in again.stderr
    assert len(again.stderr.strip().splitlines()) == 1 and "Traceback" not in again.stderr

    replaced = _run(
        [
            "--env",
            "pps_explore/DoubleIntegrator-v0",
            "--steps",
            "50",
            "--dataset-id",
            "cli/di/run-v0",
            "--overwrite",
            "--no-progress",
        ],
        minari_root,
    )
    assert replaced.returncode == 0, replaced.stderr
    assert "transitions   50" in replaced.stdout


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--env", "Acrobat", "--steps", "100"], "unknown env 'Acrobat'"),
        (["--env", "Pendulum-v1", "--steps", "100"], "linearizable-env contract"),
        (["--env", "Acrobot-v1", "--steps", "100"], "Discrete(3)"),
        (["--env", "MountainCarContinuous-v0", "--steps", "100"], "alias MountainCar-cont"),
        (["--env", "Acrobot-cont", "--steps", "abc"], "whole number"),
        (["--env", "Acrobot-cont", "--steps", "0"], "positive"),
        (["--env", "Acrobot-cont", "--steps", "-5"], "positive"),
        (["--env", "Acrobot-cont", "--steps", "2.5"], "whole number"),
        (["--env", "Acrobot-cont", "--steps", "1e12"], "limit"),
        (["--env", "Acrobot-cont", "--steps", "nan"], "positive"),
        (["--env", "Acrobot-cont", "--steps", "100", "--horizon", "0"], "horizon"),
        (["--env", "Acrobot-cont", "--steps", "100", "--horizon", "x"], "horizon"),
        (["--env", "Acrobot-cont", "--steps", "100", "--seed", "-1"], "seed"),
        (["--env", "Acrobot-cont", "--steps", "100", "--dataset-id", "no version"], "dataset id"),
        (["--env", "Acrobot-cont", "--steps", "100", "--dataset-id", "ns/run"], "e.g. ns/run-v0"),
        (["--env", "Acrobot-cont", "--steps", "100", "--dataset-id", "n/run-v0"], "2 characters"),
        (["--steps", "100"], "--env"),
    ],
)
def test_bad_input_is_one_line_and_writes_nothing(args, message, minari_root) -> None:
    out = _run(args, minari_root)
    assert out.returncode == 2
    assert message in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert "Traceback" not in out.stderr
    assert _datasets(minari_root) == []


def test_version_and_help_name_the_package_and_validate(minari_root) -> None:
    from importlib.metadata import version

    out = _run(["--version"], minari_root)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == f"pps-explore {version('pps-explore')}"
    helped = _run(["--help"], minari_root)
    assert helped.returncode == 0
    assert "pps-explore validate DATASET_ID" in " ".join(helped.stdout.split())
    assert _datasets(minari_root) == []


def test_unusable_dataset_root_is_one_line(tmp_path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    out = _run(["--env", "DoubleIntegrator", "--steps", "100"], blocker / "root", cwd=tmp_path)
    assert out.returncode == 2
    assert "MINARI_DATASETS_PATH" in out.stderr and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


@pytest.mark.expensive
def test_main_job_at_full_scale(minari_root) -> None:
    """The README's main command, 10^5 transitions (about 30 s; `pytest -m expensive`)."""
    out = _run(["--env", "Acrobot-cont", "--steps", "1e5", "--no-progress"], minari_root)
    assert out.returncode == 0, out.stderr
    assert "transitions   100000" in out.stdout
    import minari

    dataset = minari.load_dataset("pps/acrobot-cont/aqr-rrt-v0")
    assert dataset.total_steps == 100_000
    assert dataset.storage.metadata["coverage"] > 10.0  # 11.9 % median of 3 seeds, see docs


def test_validate_accepts_a_dataset_and_names_what_differs(minari_root) -> None:
    import h5py

    made = _run(
        [
            "--env",
            "MountainCar-cont",
            "--steps",
            "400",
            "--dataset-id",
            "val/mc/x-v0",
            "--no-progress",
        ],
        minari_root,
    )
    assert made.returncode == 0, made.stderr
    ok = _run(["validate", "val/mc/x-v0"], minari_root)
    assert ok.returncode == 0, ok.stderr
    assert "400 transitions" in ok.stdout and "replay exactly" in ok.stdout
    assert ok.stdout.count("\n") == 1  # made here: nothing to explain

    meta_path = minari_root / "val/mc/x-v0/data/metadata.json"
    made_here = meta_path.read_text()
    meta = json.loads(made_here)
    meta["machine"]["cpu_model"] = "Another CPU"  # as if made on another kind of machine
    meta_path.write_text(json.dumps(meta))
    elsewhere = _run(["validate", "val/mc/x-v0"], minari_root)
    assert elsewhere.returncode == 0, elsewhere.stderr
    assert "replay to within 1e-09 (in fact bit for bit), not bit for bit: it was made on " in (
        elsewhere.stdout
    )
    assert "cpu_model 'Another CPU' (here " in elsewhere.stdout
    exact = _run(["validate", "val/mc/x-v0", "--exact"], minari_root)
    assert exact.returncode == 0 and "replay exactly; it was made on another" in exact.stdout
    for bad in (["--tolerance", "-1"], ["--tolerance", "x"], ["--exact", "--tolerance", "0"]):
        wrong = _run(["validate", "val/mc/x-v0", *bad], minari_root)
        assert wrong.returncode == 2 and len(wrong.stderr.strip().splitlines()) == 1, bad
    meta_path.write_text(made_here)

    path = minari_root / "val/mc/x-v0/data/main_data.hdf5"
    with h5py.File(path, "a") as f:
        f["episode_3/actions"][2] = -f["episode_3/actions"][2] + 0.5  # a tampered action
        f["episode_5/rewards"][0] = 7.0  # a tampered reward
    bad = _run(["validate", "val/mc/x-v0"], minari_root)
    assert bad.returncode == 1
    assert "episode 3 step 2: observation differs" in bad.stderr
    assert "episode 5 step 0:" in bad.stderr and "reward" in bad.stderr
    assert bad.stderr.splitlines()[-1] == "val/mc/x-v0: checked to replay exactly"
    assert "Traceback" not in bad.stderr

    missing = _run(["validate", "val/mc/nothing-v0"], minari_root)
    assert missing.returncode == 2 and "not found" in missing.stderr
    assert len(missing.stderr.strip().splitlines()) == 1
    versionless = _run(["validate", "val/mc/x"], minari_root)  # the id the writers would hint
    assert versionless.returncode == 2 and "e.g. val/mc/x-v0" in versionless.stderr
    assert len(versionless.stderr.strip().splitlines()) == 1
