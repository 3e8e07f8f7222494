"""baselines.env_vars and the benchmark that sets its Minari root with it."""

from __future__ import annotations

import os

import pytest

from baselines.bench_storage import run_case
from baselines.env_vars import env_vars_set


def test_env_vars_are_set_in_the_block_and_put_back_after_an_exception(monkeypatch):
    monkeypatch.setenv("PPS_TEST_SET", "before")
    monkeypatch.delenv("PPS_TEST_UNSET", raising=False)
    monkeypatch.setenv("PPS_TEST_KEPT", "kept")
    with (
        pytest.raises(RuntimeError),
        env_vars_set({"PPS_TEST_SET": "inside", "PPS_TEST_UNSET": "new", "PPS_TEST_KEPT": None}),
    ):
        assert os.environ["PPS_TEST_SET"] == "inside"
        assert os.environ["PPS_TEST_UNSET"] == "new"
        assert os.environ["PPS_TEST_KEPT"] == "kept"  # None leaves it as it is
        raise RuntimeError("the block fails")
    assert os.environ["PPS_TEST_SET"] == "before"
    assert "PPS_TEST_UNSET" not in os.environ
    assert os.environ["PPS_TEST_KEPT"] == "kept"


@pytest.mark.parametrize("writer", ["pps-hdf5", "minari-hdf5"])
def test_storage_case_writes_a_readable_dataset_and_leaves_the_minari_root_as_it_was(
    writer, tmp_path, monkeypatch
):
    """Before, ``run_case`` left ``MINARI_DATASETS_PATH`` at its deleted temporary root."""
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "mine"))
    row = run_case(writer, 6, 4)
    assert os.environ["MINARI_DATASETS_PATH"] == str(tmp_path / "mine")
    assert not (tmp_path / "mine").exists()
    assert (row["writer"], row["episodes"], row["transitions"]) == (writer, 6, 24)
    # per episode: 4 float32 actions, 5 float64 4-D observations and states, 4 float64
    # rewards, 4 + 4 bool flags
    arrays_bytes = 6 * (4 * 4 + 2 * 5 * 4 * 8 + 4 * 8 + 4 + 4)
    assert row["arrays_mb"] == pytest.approx(arrays_bytes / 1e6)
    assert row["size_mb"] > row["arrays_mb"] > 0
