"""validate_dataset: bit for bit where a dataset was made, to a tolerance elsewhere.

The tolerance must never be so loose that a wrong transition passes.
"""

import json
import shutil

import h5py
import minari
import pytest

from pps_explore import PlannerExplorer, default_config, make_env
from pps_explore.data.validate import OTHER_MACHINE_TOLERANCE, validate_dataset
from pps_explore.provenance import machine_differences, machine_info

DATASET_ID = "val/di/x-v0"


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    root = tmp_path_factory.mktemp("made")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MINARI_DATASETS_PATH", str(root))
        PlannerExplorer(make_env("DoubleIntegrator"), default_config("DoubleIntegrator")).collect(
            300, DATASET_ID
        )
    return root


@pytest.fixture
def root(made, tmp_path, monkeypatch):
    """A copy of the dataset, free to tamper with."""
    copy = tmp_path / "root"
    shutil.copytree(made, copy)
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(copy))
    return copy


def _set_machine(root, machine) -> None:
    path = root / DATASET_ID / "data" / "metadata.json"
    meta = json.loads(path.read_text())
    if machine is None:
        del meta["machine"]
    else:
        meta["machine"] = machine
    path.write_text(json.dumps(meta))


def _nudge_observation(root, relative: float) -> None:
    with h5py.File(root / DATASET_ID / "data" / "main_data.hdf5", "a") as f:
        obs = f["episode_2/observations"]
        obs[3] = obs[3] * (1 + relative) + relative


def _validate(tolerance=None):
    return validate_dataset(minari.load_dataset(DATASET_ID), tolerance=tolerance)


def _another_cpu() -> dict:
    other = machine_info()
    other["cpu_model"] = "Intel(R) Xeon(R) Platinum 8480+"
    other["cpu_vector_flags"] = [*other.get("cpu_vector_flags", []), "avx512f"]
    return other


def test_made_here_replays_bit_for_bit(root):
    report = _validate()
    assert report.ok and report.tolerance == 0 and report.machine_differences == []
    _nudge_observation(root, 1e-13)  # a last-bits change is a difference here
    report = _validate()
    assert not report.ok and report.problems[0].startswith("episode 2 step 2: observation")


def test_another_machine_gets_the_tolerance_and_says_why(root):
    _set_machine(root, _another_cpu())
    _nudge_observation(root, 1e-13)  # what another CPU's last bits look like
    report = _validate()
    assert report.ok and report.tolerance == OTHER_MACHINE_TOLERANCE
    assert 0 < report.largest_difference < 1e-12
    assert [d.split()[0] for d in report.machine_differences] == ["cpu_model", "cpu_vector_flags"]
    assert not _validate(tolerance=0).ok  # --exact still insists


@pytest.mark.parametrize("machine", [None, "another"])
def test_the_tolerance_still_catches_a_wrong_transition(root, machine):
    _set_machine(root, None if machine is None else _another_cpu())
    _nudge_observation(root, 1e-6)
    report = _validate()
    assert report.tolerance == OTHER_MACHINE_TOLERANCE
    if machine is None:
        assert report.machine_differences is None
    else:
        assert report.machine_differences
    assert not report.ok and "episode 2 step 2: observation differs" in report.problems[0]


def test_unrecorded_machine_and_bad_tolerance(root):
    _set_machine(root, None)
    report = _validate()
    assert report.ok and report.machine_differences is None
    assert report.tolerance == OTHER_MACHINE_TOLERANCE
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="tolerance must be a finite number >= 0"):
            _validate(tolerance=bad)


def test_machine_differences_names_what_differs():
    here = machine_info()
    assert machine_differences(None) is None and machine_differences("old") is None
    assert machine_differences(here, here) == []
    other = json.loads(json.dumps(here))
    other["platform"] = "another kernel"  # does not change an env step
    build = "avx2" if here["piqp_build"] == "avx512" else "avx512"  # not this machine's
    other["piqp_build"] = build  # the planner's, not the replay's
    other["cpu_count"] = 96
    other["packages"]["mujoco"] = "not installed"  # took no part where it was missing
    assert machine_differences(other, here) == []
    other["packages"]["jax"] = "0.4.30"
    other["xla_flags"] = "--xla_cpu_max_isa=SSE4_2"
    assert machine_differences(other, here) == [
        f"xla_flags '--xla_cpu_max_isa=SSE4_2' (here {here['xla_flags']!r})",
        f"jax 0.4.30 (here {here['packages']['jax']})",
    ]
    other["packages"]["piqp"] = "0.5.0"  # exploring depends on PIQP and its build too
    assert machine_differences(other, here, planning=True) == [
        f"xla_flags '--xla_cpu_max_isa=SSE4_2' (here {here['xla_flags']!r})",
        f"piqp_build {build!r} (here {here['piqp_build']!r})",
        f"jax 0.4.30 (here {here['packages']['jax']})",
        f"piqp 0.5.0 (here {here['packages']['piqp']})",
    ]
