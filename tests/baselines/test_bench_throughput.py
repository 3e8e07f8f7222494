"""baselines.bench_throughput: FLOP counts, the ``--concurrency`` table, a tiny whole run."""

from __future__ import annotations

import pytest

from baselines import bench_throughput
from baselines.bench_throughput import (
    bench_concurrent,
    concurrency_markdown,
    linear_flops,
    sac_update_flops,
)


def test_sac_update_flops_counts_every_linear_layer_by_hand():
    """B * (4 A + 14 C) with A, C each net's forward FLOPs per sample, counted here by hand."""
    actor = 2 * (3 * 256 + 256 * 256 + 256 * 2)  # obs 3 -> 256 -> 256 -> mean, log-std
    critic = 2 * (4 * 256 + 256 * 256 + 256 * 1)  # (obs, action) -> 256 -> 256 -> Q
    assert linear_flops([3, 256, 256, 2]) == actor
    assert sac_update_flops(3, 1, [256, 256], batch=256) == 256 * (4 * actor + 14 * critic)


def test_concurrency_table_sums_each_run_and_divides_by_the_one_process_median():
    rows = [
        ("d3rlpy-sac", "updates/s", 1, [[80.0], [90.0], [70.0]]),
        ("d3rlpy-sac", "updates/s", 2, [[40.0, 44.0], [41.0, 39.0], [50.0, 30.0]]),
        ("sac", "env steps/s", 2, [[60.0, 62.0]]),  # no one-process row: no ratio
    ]
    text = concurrency_markdown(rows, "# header", gflops=76.3)
    lines = text.splitlines()
    assert lines[0] == "# header"
    assert "**76.3 GFLOP/s**" in text
    assert "| d3rlpy-sac | updates/s | 1 | 80.0 | 80.0, 90.0, 70.0 | 80.0 | 1.00 |" in lines
    # per process: median of the six rates (40.5); totals 84, 80, 80; 80 / 80
    assert "| d3rlpy-sac | updates/s | 2 | 40.5 | 84.0, 80.0, 80.0 | 80.0 | 1.00 |" in lines
    assert "| sac | env steps/s | 2 | 61.0 | 122.0 | 122.0 | - |" in lines


def test_concurrency_flag_rejects_a_non_positive_count(capsys):
    with pytest.raises(SystemExit) as exc:
        bench_throughput.main(["--concurrency", "0"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--concurrency" in err


def test_bench_concurrent_times_each_spawned_process(tmp_path, monkeypatch):
    """Two real spawned processes train the real learner on a real (small) PPS dataset."""
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    from pps_explore import PlannerExplorer, make_env

    PlannerExplorer(make_env("DoubleIntegrator")).collect(400, "bench/pps-v0")
    rates = bench_concurrent("d3rlpy-sac", 2, 5, "DoubleIntegrator", str(tmp_path))
    assert len(rates) == 2
    assert all(0 < rate < 1e5 for rate in rates)


def test_main_measures_every_row_and_puts_the_minari_root_back(tmp_path, monkeypatch):
    """The whole benchmark, tiny, and every row of its table measured.

    Each collector writes to its own temporary root and puts the learners' root back, so
    the learners then find ``bench/pps-v0`` there.
    """
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "mine"))
    monkeypatch.setattr(bench_throughput, "PPS_STEPS", 400)
    out = tmp_path / "table.md"
    bench_throughput.main(
        ["--env", "DoubleIntegrator", "--collector-steps", "120", "--updates", "3"]
        + ["--repeats", "1", "--out", str(out)]
    )
    rows = [line for line in out.read_text().splitlines() if line.startswith("| ")][1:]
    assert [row.split(" | ")[1] for row in rows] == [
        "sac",
        "ddpg",
        "d3rlpy-sac",
        "d3rlpy-sac/buffer",
        "sb3-sac",
    ]
    for row in rows:
        assert float(row.split(" | ")[3]) > 0
    assert bench_throughput.os.environ["MINARI_DATASETS_PATH"] == str(tmp_path / "mine")
    assert not (tmp_path / "mine").exists()
