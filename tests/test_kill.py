"""``kill -9`` at random moments of ``pps-explore`` leaves no dataset or a complete one."""

import signal
import subprocess
import time

import minari
import numpy as np
import pytest

from pps_explore.data import dataset_exists, validate_dataset
from pps_explore.data.writer import STAGING_PREFIX
from tests.helpers import EXE, popen

STEPS = 3000
DATASET_ID = "kill/di/run-v0"


def _start(root, dataset_id: str = DATASET_ID):
    return popen(
        [
            EXE,
            "--env",
            "DoubleIntegrator",
            "--steps",
            str(STEPS),
            "--dataset-id",
            dataset_id,
            "--overwrite",
            "--no-progress",
        ],
        root,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )


def _check_complete_or_absent(dataset_id: str = DATASET_ID) -> bool:
    if not dataset_exists(dataset_id):
        return False
    dataset = minari.load_dataset(dataset_id)
    assert dataset.total_steps == STEPS
    assert validate_dataset(dataset).ok
    return True


def _trials(root, n: int, seed: int) -> dict:
    start = time.perf_counter()
    assert _start(root).wait(timeout=300) == 0
    duration = time.perf_counter() - start
    rng = np.random.default_rng(seed)
    outcomes = {"absent": 0, "complete": 0, "overwrite_kept_or_replaced": 0}
    outcomes["staging_left_by_kill"] = 0  # killed while writing: swept by the next write
    for i in range(n):
        # even trials write a new id, odd ones overwrite the complete dataset of the base run
        dataset_id = f"kill/di/trial{i}-v0" if i % 2 == 0 else DATASET_ID
        proc = _start(root, dataset_id)
        # kill anywhere in the run, half of the trials in its last 30 % (the write)
        late = rng.random() < 0.5
        delay = rng.uniform(0.7, 1.05) * duration if late else rng.uniform(0.05, 1.0) * duration
        time.sleep(delay)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        outcomes["staging_left_by_kill"] += len(list(root.glob(f"{STAGING_PREFIX}*")))
        complete = _check_complete_or_absent(dataset_id)
        if dataset_id == DATASET_ID:
            assert complete  # the old dataset or the new one, never neither
            outcomes["overwrite_kept_or_replaced"] += 1
        else:
            outcomes["complete" if complete else "absent"] += 1
    # nothing blocks a rerun, and it sweeps the dead writers' staging directories
    assert _start(root).wait(timeout=300) == 0
    assert _check_complete_or_absent()
    assert list(root.glob(f"{STAGING_PREFIX}*")) == []
    return outcomes


def test_kill_9_leaves_no_dataset_or_a_complete_one(minari_root) -> None:
    outcomes = _trials(minari_root, 6, seed=0)
    assert outcomes["absent"] + outcomes["complete"] == 3
    assert outcomes["overwrite_kept_or_replaced"] == 3


@pytest.mark.expensive
def test_kill_9_many_trials(minari_root) -> None:
    outcomes = _trials(minari_root, 40, seed=1)
    assert outcomes["absent"] > 0 and outcomes["complete"] > 0, outcomes  # both sides hit
