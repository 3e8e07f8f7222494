"""The paper-grid runner (``baselines.reproduce``): smoke preset end to end, resume, CLI."""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import os
import re
import shutil
import signal
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

import gymnasium as gym
import minari
import pytest

from baselines import reproduce
from baselines.cell_progress import ProgressWriter, minutes_text
from baselines.collect import SB2_DDPG_KWARGS
from baselines.grid.cells import (
    Cell,
    collect_cells,
    collect_json_path,
    dataset_id,
    direct_curve_path,
    error_path,
    finished_cells,
    offline_cells,
    offline_curve_path,
    progress_path,
)
from baselines.grid.estimates import (
    cell_seconds,
    describe_progress,
    estimate,
    host_paced_seconds,
    machine_speed,
    measured_paces,
    recorded_host,
    recorded_wall_s,
    schedule_seconds,
)
from baselines.grid.executors import LocalExecutor
from baselines.grid.outputs import (
    COVERAGE_FIELDS,
    RETURNS_FIELDS,
    coverage_markdown,
    returns_markdown,
    write_outputs,
)
from baselines.grid.presets import ENVS, PRESETS, config_differences
from baselines.grid.stages import StageReport, offline_stage, run_cells, try_cell_lock
from baselines.grid.workers import _same_but_timing, init_worker, replaced_summary, run_cell
from baselines.plots import FEW_SEEDS, reward_threshold
from baselines.reproduce import main
from pps_explore.provenance import host_info, source_info
from tests.helpers import REPO, popen, run_module

SMOKE = PRESETS["smoke"]
OUTPUTS = ("coverage.csv", "coverage.md", "returns.csv", "returns.md")
COMMITTED_RECORDS = sorted((Path(reproduce.__file__).parent / "results").glob("*/preset.json"))
"""The ``preset.json`` of every committed results dir under ``baselines/results/``."""


def _run(out: Path, *extra: str, root: Path | None = None) -> subprocess.CompletedProcess:
    """The smoke preset into ``out``, datasets under ``root`` (default: the test's root)."""
    args = ["--preset", "smoke", "--out-dir", str(out), *extra]
    # The timeout guards against a hang; it is not a speed check. Idle, a smoke run takes
    # ~30 s; beside a two-worker grid the Ray one took over 240 s, and on 2026-12-16 over
    # 600 s: Ray starts its workers at nice 15, so a busy machine starves them.
    return run_module(
        "baselines.reproduce", args, root or os.environ["MINARI_DATASETS_PATH"], timeout=600
    )


def _rows(path: Path) -> tuple[list[dict[str, str]], list[str] | None]:
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        rows = list(reader)
    return rows, reader.fieldnames


def _n_points(steps: int, every: int) -> int:
    return len(range(every, steps, every)) + 2


def _check_outputs(out: Path) -> None:
    cov, fields = _rows(out / "coverage.csv")
    assert tuple(fields) == COVERAGE_FIELDS
    assert sorted(r["collector"] for r in cov) == ["ddpg", "pps", "sac"]
    for r in cov:
        assert r["env"] == "DoubleIntegrator" and r["seed"] == "0"
        assert int(r["steps"]) == SMOKE.collect_steps
        assert 0.0 < float(r["coverage"]) <= 100.0
        assert r["dataset_id"] == f"repro-smoke/doubleintegrator/{r['collector']}-s0-v0"

    rets, fields = _rows(out / "returns.csv")
    assert tuple(fields) == RETURNS_FIELDS
    direct = [r for r in rets if r["kind"] == "direct"]
    indirect = [r for r in rets if r["kind"] == "indirect"]
    n_direct = _n_points(SMOKE.collect_steps, SMOKE.eval_every)
    n_indirect = _n_points(SMOKE.offline_steps, SMOKE.eval_every)
    assert len(direct) == 2 * n_direct and len(indirect) == 3 * n_indirect
    assert {(r["method"], r["learner"], r["dataset_collector"]) for r in direct} == {
        ("DDPG", "sb3-ddpg", ""),
        ("SAC", "sb3-sac", ""),
    }
    assert {(r["method"], r["learner"], r["dataset_collector"]) for r in indirect} == {
        ("SAC(D_DDPG)", "d3rlpy-sac", "ddpg"),
        ("SAC(D_SAC)", "d3rlpy-sac", "sac"),
        ("PPS", "d3rlpy-sac", "pps"),
    }
    for r in rets:
        returns = json.loads(r["returns"])
        assert len(returns) == SMOKE.eval_episodes == 1
        assert float(r["mean_return"]) == pytest.approx(returns[0])

    md = (out / "coverage.md").read_text()
    assert "| Environment | DDPG | DDPG (paper) | SAC | SAC (paper) | PPS | PPS (paper) |" in md
    assert "| 1D Double Integrator |" in md and "93.7 (±1.0)" in md

    final = (out / "returns.md").read_text()
    assert "| env | DDPG | SAC | SAC(D_DDPG) | SAC(D_SAC) | PPS |" in final
    last = {}  # an independent computation of one cell: PPS, each seed's last step
    for r in rets:
        if r["method"] == "PPS":
            last[r["seed"]] = max(last.get(r["seed"], (-1, 0)), (int(r["step"]), r["mean_return"]))
    value = float(next(iter(last.values()))[1])
    assert f"| {value:.1f} (1 seed) |" in final  # one seed: no spread to show

    run = json.loads((out / "run.json").read_text())
    assert run["preset"]["name"] == "smoke"
    assert {"platform", "cpu_count", "cpu_model", "cpu_vector_flags", "piqp_build"} <= set(
        run["machine"]
    )
    assert set(run["stages"]) == {"collect", "offline"}
    assert run["source"] == source_info()  # the code that ran: its commit and changes
    assert run["started"] <= run["ended"]

    for collector in ("ddpg", "sac"):
        record = json.loads(
            (out / f"cells/collect/DoubleIntegrator/{collector}-s0.json").read_text()
        )
        assert (out / record["curve"]).is_file()
        assert record["steps"] == SMOKE.collect_steps and record["episodes"] >= 1


def test_smoke_end_to_end_resume_and_one_cell(tmp_path):
    out = tmp_path / "out"
    # --machine-speed 1: the estimate is the reference machine's, whatever this one's speed
    first = _run(out, "--workers", "2", "--machine-speed", "1")
    assert first.returncode == 0, first.stderr
    assert "collect: 0 of 3 cells already finished, skipped" in first.stdout
    assert (
        "collect: running 3 cells on 2 local processes, <1 min at the reference machine's "
        "measured rates\n" in first.stdout
    )
    started = [line for line in first.stdout.splitlines() if "] started " in line]
    assert len(started) == 6 and "[offline] started offline DoubleIntegrator/" in started[-1]
    _check_outputs(out)
    ran = json.loads((out / "run.json").read_text())["stages"]["collect"]["ran"]
    assert sorted(r["cell"] for r in ran) == [
        f"collect DoubleIntegrator/{c}-s0" for c in ("ddpg", "pps", "sac")
    ]
    for r in ran:  # each cell's own record's time, beside its estimate
        stage, name = r["cell"].split()
        record = json.loads((out / "cells" / stage / f"{name}.json").read_text())
        assert r["wall_s"] == record["wall_s"] and r["estimated_s"] > 0
    before = {name: (out / name).read_bytes() for name in OUTPUTS}
    cells = sorted((out / "cells").rglob("*.json")) + sorted((out / "curves").rglob("*.csv"))
    mtimes = {p: p.stat().st_mtime_ns for p in cells}

    again = _run(out, "--workers", "2", "--no-figures")
    assert again.returncode == 0, again.stderr
    assert "collect: 3 of 3 cells already finished, skipped" in again.stdout
    assert "offline: 3 of 3 cells already finished, skipped" in again.stdout
    assert "running" not in again.stdout
    assert {name: (out / name).read_bytes() for name in OUTPUTS} == before
    assert {p: p.stat().st_mtime_ns for p in cells} == mtimes
    run = json.loads((out / "run.json").read_text())  # the first run is kept in summary
    assert run["cells"] == {"done": 0, "skipped": 6, "failed": 0, "busy": 0}
    assert [r["cells"] for r in run["earlier_runs"]] == [
        {"done": 6, "skipped": 0, "failed": 0, "busy": 0}
    ]
    assert run["earlier_runs"][0]["workers"] == 2 and run["earlier_runs"][0]["wall_s"] > 0
    assert run["earlier_runs"][0]["speed"] == 1.0 and run["earlier_runs"][0]["speed_given"]
    assert run["earlier_runs"][0]["source"] == source_info()  # which code each run was
    host = host_info()  # and on what CPU
    assert {k: run["earlier_runs"][0][k] for k in host} == host
    assert run["machine"]["speed"] is None  # no cell ran: nothing was measured

    curve = out / "curves/DoubleIntegrator/sac-s0--d3rlpy-sac.csv"
    old_curve = curve.read_bytes()
    curve.unlink()
    third = _run(out, "--workers", "1", "--no-figures")
    assert third.returncode == 0, third.stderr
    assert "offline: 2 of 3 cells already finished, skipped" in third.stdout
    done = [line for line in third.stdout.splitlines() if " done in " in line]
    assert len(done) == 1 and "offline DoubleIntegrator/sac-s0--d3rlpy-sac" in done[0]
    measured = json.loads((out / "run.json").read_text())["machine"]
    assert 0.05 <= measured["speed"] <= 20 and not measured["speed_given"]
    wall, minutes, ratio = re.search(  # the cell's wall time beside its estimate
        r"done in ([0-9.]+) s \(estimated (<1 min|~\d+ min), measured/estimated ([0-9.]+)\)",
        done[0],
    ).groups()
    cell = Cell("offline", "DoubleIntegrator", "sac", 0, "d3rlpy-sac")
    estimate = cell_seconds(PRESETS["smoke"], cell, measured["speed"])
    assert minutes == minutes_text(estimate)
    assert float(ratio) == pytest.approx(float(wall) / estimate, abs=0.01)
    third_run = json.loads((out / "run.json").read_text())
    (ran,) = third_run["stages"]["offline"]["ran"]  # run.json keeps what the line printed
    assert ran["cell"] == cell.label and ran["estimated_s"] == pytest.approx(estimate)
    assert ran["wall_s"] == pytest.approx(float(wall), abs=0.05)
    assert [len(r["stages"]["collect"]["ran"]) for r in third_run["earlier_runs"]] == [3, 0]
    assert curve.read_bytes() == old_curve  # same seed, same curve
    assert {name: (out / name).read_bytes() for name in OUTPUTS} == before
    others = {p: m for p, m in mtimes.items() if p != curve}
    assert {p: p.stat().st_mtime_ns for p in others} == others

    # A fresh machine: the Minari root is empty. The offline cell re-collects its dataset
    # first, and gets the same dataset and the same curve (collection is deterministic).
    pps_curve = out / "curves/DoubleIntegrator/pps-s0--d3rlpy-sac.csv"
    old_pps = pps_curve.read_bytes()
    record = out / "cells/collect/DoubleIntegrator/pps-s0.json"
    first_record = json.loads(record.read_text())
    assert first_record["host"] == host_info()  # the kind of machine its wall_s is of
    side = json.loads(pps_curve.with_suffix(".json").read_text())
    assert side["host"] == host_info() and side["wall_time_s"] > 0
    # as if another kind of machine had made it: a re-collection here keeps its record
    record.write_text(json.dumps({**first_record, "host": {"cpu_model": "elsewhere"}}))
    old_record = record.read_bytes()
    pps_curve.unlink()
    fresh = tmp_path / "fresh-minari"
    fourth = _run(out, "--workers", "1", "--no-figures", "--stage", "offline", root=fresh)
    assert fourth.returncode == 0, fourth.stderr
    assert (
        "offline: 1 dataset is not in the local Minari root as its record describes it; "
        "re-running its collect cell first" in fourth.stdout
    )
    # its record is now another machine's: no estimate at this host's pace for it; the
    # offline cell gets one from the two offline cells the first run made here
    assert re.search(r"^re-collect: running 1 cell on 1 local process, [^;]*$", fourth.stdout, re.M)
    assert "[re-collect] started collect DoubleIntegrator/pps-s0 (<1 min)\n" in fourth.stdout
    assert re.search(
        r"^offline: running 1 cell on 1 local process, .*; .* at the pace of the 2 finished "
        "cells of its kind and env that ran on a machine like this one$",
        fourth.stdout,
        re.M,
    )
    assert re.search(
        r"^\[offline\] started offline DoubleIntegrator/pps-s0--d3rlpy-sac \([^;]+; [^;]+ at this "
        r"machine's pace\)$",
        fourth.stdout,
        re.M,
    )
    assert "[re-collect 1/1] collect DoubleIntegrator/pps-s0 done" in fourth.stdout
    fourth_run = json.loads((out / "run.json").read_text())
    assert len(fourth_run["earlier_runs"]) == 3
    recollect, offline = fourth_run["stages"]["offline"]["ran"]  # the re-collect ran too
    assert recollect["cell"] == "collect DoubleIntegrator/pps-s0"
    assert offline["cell"] == "offline DoubleIntegrator/pps-s0--d3rlpy-sac"
    assert recollect["wall_s"] > 0 and recollect["estimated_s"] > 0
    assert not any(line.startswith("collect:") for line in fourth.stdout.splitlines())
    assert "warning" not in fourth.stderr
    assert pps_curve.read_bytes() == old_pps
    assert record.read_bytes() == old_record  # the first collection's record, wall_s, host too
    assert (out / "returns.csv").read_bytes() == before["returns.csv"]

    # A record of another dataset (as one made on another kind of CPU can be): the
    # re-collection replaces it, keeps what it said in `replaced`, and the grid warns.
    made = json.loads(old_record)
    record.write_text(json.dumps({**made, "coverage": 99.5, "episodes": 1}))
    pps_curve.unlink()
    fifth = _run(
        out, "--workers", "1", "--no-figures", "--stage", "offline", root=tmp_path / "fresh-2"
    )
    assert fifth.returncode == 0, fifth.stderr
    assert (
        f"warning: collect DoubleIntegrator/pps-s0 gave coverage {made['coverage']} this time, "
        "99.5 before (made on another kind of CPU? docs/getting-started.md)"
    ) in fifth.stderr
    remade = json.loads(record.read_text())
    assert (remade["coverage"], remade["episodes"]) == (made["coverage"], made["episodes"])
    assert remade["host"] == host_info()
    assert remade["replaced"] == [
        {
            "steps": made["steps"],
            "episodes": 1,
            "coverage": 99.5,
            "tree_nodes": made["tree_nodes"],
            "dataset_sha256": made["dataset_sha256"],
            "wall_s": made["wall_s"],
            "host": {"cpu_model": "elsewhere"},
        }
    ]
    assert re.fullmatch("[0-9a-f]{64}", remade["dataset_sha256"])
    assert pps_curve.read_bytes() == old_pps

    # A DDPG or SAC run can give its record's coverage with another online curve (the
    # car's seed-2 DDPG on the eleventh machine): not the recorded run, so the
    # re-collection replaces the record too, and the grid warns. As if the recorded run
    # had evaluated otherwise:
    direct = out / "curves/DoubleIntegrator/sac-s0--direct.csv"
    true_direct = direct.read_bytes()
    rows = list(csv.reader(io.StringIO(true_direct.decode())))
    rows[1][1] = repr(float(rows[1][1]) + 1.0)
    with direct.open("w", newline="") as f:
        csv.writer(f, lineterminator="\n").writerows(rows)
    assert direct.read_bytes() != true_direct
    sac_record = out / "cells/collect/DoubleIntegrator/sac-s0.json"
    sac_made = json.loads(sac_record.read_text())
    curve.unlink()  # SAC's offline cell runs again, on a fresh root
    sixth = _run(
        out, "--workers", "1", "--no-figures", "--stage", "offline", root=tmp_path / "fresh-3"
    )
    assert sixth.returncode == 0, sixth.stderr
    assert (
        "warning: collect DoubleIntegrator/sac-s0 gave another online curve this time, at its "
        f"record's coverage {sac_made['coverage']} (made on another kind of CPU? "
        "docs/getting-started.md)"
    ) in sixth.stderr
    assert direct.read_bytes() == true_direct  # the curve this run made
    remade = json.loads(sac_record.read_text())
    assert remade["replaced"] == [replaced_summary(sac_made)]
    assert {k: remade[k] for k in ("coverage", "steps", "episodes")} == {
        k: sac_made[k] for k in ("coverage", "steps", "episodes")
    }
    assert "curve_changed" not in remade  # said by the run, not kept in the record
    assert curve.read_bytes() == old_curve
    # and the same run again, on another fresh root, keeps that record as it is, and the
    # curve's sidecar, which names the run that made it (its wall time, host, commit)
    kept, side = sac_record.read_bytes(), direct.with_suffix(".json")
    side_kept = side.read_bytes()
    curve.unlink()
    seventh = _run(
        out, "--workers", "1", "--no-figures", "--stage", "offline", root=tmp_path / "fresh-4"
    )
    assert seventh.returncode == 0, seventh.stderr
    assert "warning" not in seventh.stderr
    assert sac_record.read_bytes() == kept and direct.read_bytes() == true_direct
    assert side.read_bytes() == side_kept


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--preset", "nope"], "invalid choice: 'nope'"),
        (["--preset", "smoke", "--workers", "0"], "--workers"),
        (["--preset", "smoke", "--envs", "Pong"], "unknown env 'Pong'"),
        (["--preset", "smoke", "--seeds", "-1"], "--seeds"),
        (["--preset", "smoke", "--ray-address", "x:1"], "needs --executor ray"),
        (
            ["--preset", "smoke", "--machine-speed", "0"],
            "argument --machine-speed: expected a positive number, got '0' (see",
        ),
        (["--preset", "smoke", "--machine-speed", "nan"], "expected a positive number"),
        (
            ["--preset", "smoke", "--machine-speed", "fast"],
            "expected a positive number, got 'fast'",
        ),
        (["--preset", "smoke", "--progress-every", "-1"], "--progress-every: expected a finite"),
        (["--preset", "smoke", "--progress-every", "inf"], "number >= 0, got 'inf'"),
        (["--preset", "smoke", "--progress-every", "often"], "expected a number >= 0, got 'often'"),
        (
            ["--preset", "smoke", "--workers", "0"],
            "argument --workers: expected a positive whole number, got '0' (see",
        ),  # no "such as 1e5": that is a number of steps
        ([], "--preset"),
    ],
)
def test_bad_arguments_one_line_exit_2(argv, needle, capsys, tmp_path):
    with pytest.raises(SystemExit) as exc:
        main([*argv, "--out-dir", str(tmp_path / "out")])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and needle in err
    assert not (tmp_path / "out").exists()


def test_out_dir_of_another_configuration_is_refused(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "preset.json").write_text(json.dumps({**SMOKE.config(), "offline_steps": 1}))
    with pytest.raises(SystemExit) as exc:
        main(["--preset", "smoke", "--out-dir", str(out)])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "offline_steps" in err


def test_config_differences_are_empty_only_for_equal_configs():
    """A key only one side holds differs even when the other side's value is None."""
    config = {"offline_steps": 200, "collector_net": None}
    assert config_differences(dict(config), config) == []
    assert config_differences({"offline_steps": 200}, config) == ["collector_net"]
    old = {"offline_steps": 1, "collector_net": None, "extra": 0}
    assert config_differences(old, config) == ["extra", "offline_steps"]


def test_grid_axes_in_an_older_record_are_no_difference():
    """Records made before ``--collectors`` hold the collectors; they are an axis now."""
    config = SMOKE.config()
    assert "collectors" not in config
    old = {**config, "collectors": ["pps", "ddpg", "sac"], "seeds": [0], "envs": ["x"]}
    assert config_differences(old, config) == []
    assert config_differences({**old, "offline_steps": 1}, config) == ["offline_steps"]


@pytest.mark.parametrize("record", COMMITTED_RECORDS, ids=lambda p: p.parent.name)
def test_every_committed_results_dir_is_accepted_by_its_preset(record, tmp_path, capsys):
    """The commands on docs/reproduction.md rerun in the committed dirs (not refused).

    The quick preset's dir was refused (``collectors differ``) from the day the
    collectors became an axis, though the page said its command would skip every cell.
    """
    old = json.loads(record.read_text())
    preset = PRESETS[old["name"]]
    assert config_differences(old, preset.config()) == []
    out = tmp_path / record.parent.name
    out.mkdir()
    (out / "preset.json").write_text(record.read_text())
    reproduce._check_out_dir(out, preset)  # exits 2 on a refusal
    assert (out / "preset.json").read_text() == record.read_text()  # the record is kept


@pytest.mark.parametrize("record", COMMITTED_RECORDS, ids=lambda p: p.parent.name)
def test_committed_tables_are_what_the_runner_makes_of_their_cells(record, tmp_path):
    """Each committed dir's tables and CSVs are rebuilt, byte for byte, from its cell files.

    So no table was edited by hand or left behind by a cell that came later; the pages
    that quote these tables are checked against them (tests/test_docs.py).
    """
    committed = record.parent
    out = tmp_path / committed.name
    shutil.copytree(committed, out, ignore=shutil.ignore_patterns(*OUTPUTS, "*.png"))
    preset = PRESETS[json.loads(record.read_text())["name"]]
    paths = write_outputs(out, preset)
    differ = [
        path.name
        for path in paths.values()
        if path.read_bytes() != (committed / path.name).read_bytes()
    ]
    assert not differ, f"{committed}: {differ} differ from what its cells give"


def test_run_json_waits_for_the_invocation_that_holds_the_out_dir(tmp_path):
    """Two invocations into one out dir that end together both land in run.json."""
    first = {"started": "first", "cells": {"done": 1, "skipped": 0, "failed": 0}}
    second = {"started": "second", "cells": {"done": 2, "skipped": 0, "failed": 0}}

    def other_invocation() -> None:
        with reproduce._out_dir_lock(tmp_path):
            reproduce._record_run(tmp_path, second)

    with reproduce._out_dir_lock(tmp_path):
        reproduce._record_run(tmp_path, first)
        thread = threading.Thread(target=other_invocation)
        thread.start()
        thread.join(timeout=0.5)
        assert thread.is_alive()  # it waits for the lock ...
        assert json.loads((tmp_path / "run.json").read_text())["started"] == "first"
    thread.join(timeout=30)
    assert not thread.is_alive()
    run = json.loads((tmp_path / "run.json").read_text())  # ... and then reads ours
    assert run["started"] == "second"
    assert [r["started"] for r in run["earlier_runs"]] == ["first"]


@pytest.mark.parametrize(
    ("seconds", "workers", "wall"),
    [
        ([10.0], 2, 10.0),  # one cell: one worker idles
        ([5.0, 5.0, 5.0, 5.0], 2, 10.0),
        ([1.0, 4.0, 1.0, 1.0, 1.0], 2, 4.0),  # the long one first, the rest beside it
        ([3.0, 3.0, 2.0, 2.0, 2.0], 2, 7.0),  # longest first is not optimal (6): as run
        ([2.0, 3.0], 0, 5.0),  # no workers is one worker
        ([], 2, 0.0),
    ],
)
def test_schedule_seconds_is_longest_first_on_the_first_free_worker(seconds, workers, wall):
    assert schedule_seconds(seconds, workers) == wall


def test_describe_and_estimates(capsys):
    assert main(["--describe"]) == 0
    text = capsys.readouterr().out
    assert all(f"preset {name}:" in text for name in PRESETS)
    assert estimate(PRESETS["quick"]).worker_minutes < 200
    assert estimate(PRESETS["quick"]).wall_minutes(2) < 120
    paper = PRESETS["paper"]
    assert paper.seeds == tuple(range(10)) and paper.collect_steps == 100_000
    assert paper.offline_steps == 200_000 and paper.eval_every == 5_000
    assert paper.eval_episodes == 1 and paper.collector_net is None
    assert paper.offline_hidden == (256, 256) and paper.learners == ("d3rlpy-sac",)
    assert set(paper.envs) == set(ENVS)


def test_pps_estimates_match_the_committed_paper_pps_cells_per_env():
    """Each env's PPS collect estimate is within 25 % of its committed paper cells' median.

    The planner's rate differs fivefold between the envs (the arm's step is the costliest);
    one rate for all once put the arm's 10^5 transitions at a third of their recorded time.
    """
    paper, out = PRESETS["paper"], Path(reproduce.__file__).parent / "results" / "paper"
    for env in paper.envs:
        cells = [c for c in collect_cells(paper) if c.env == env and c.collector == "pps"]
        recorded = [recorded_wall_s(out, c) for c in cells]
        assert None not in recorded and len(recorded) == 10, env
        median = statistics.median(recorded)
        estimated = cell_seconds(paper, cells[0])
        assert 0.8 < estimated / median < 1.25, (env, estimated, median)


def test_estimates_divide_by_the_machine_speed(monkeypatch, capsys):
    """A machine at half the reference speed: every estimate twice as long, and said so."""
    paper = PRESETS["paper"]
    cell = offline_cells(paper)[0]
    assert cell_seconds(paper, cell, 0.5) == 2 * cell_seconds(paper, cell)
    slow, ref = estimate(paper, 0.5), estimate(paper)
    assert slow.worker_s == {k: 2 * v for k, v in ref.worker_s.items()}
    monkeypatch.setattr(reproduce, "machine_speed", lambda: 0.5)
    assert main(["--preset", "paper", "--describe", "--envs", "DoubleIntegrator"]) == 0
    text = capsys.readouterr().out
    one = estimate(dataclasses.replace(paper, envs=("DoubleIntegrator",)), 0.5)
    assert f"~{one.worker_minutes:,.0f} worker-minutes" in text
    assert "measured rates x0.50 (this machine's speed)" in text
    # Ray's cells run on the cluster: the driver's speed does not scale them
    argv = ["--preset", "paper", "--describe", "--envs", "DoubleIntegrator"]
    assert main([*argv, "--executor", "ray"]) == 0
    assert "x0.50" not in capsys.readouterr().out
    assert main(["--describe"]) == 0  # every preset
    assert capsys.readouterr().out.count("measured rates x0.50") == len(PRESETS)
    assert main(["--describe", "--executor", "ray"]) == 0
    assert "x0.50" not in capsys.readouterr().out


def test_machine_speed_argument_replaces_the_measurement(monkeypatch, capsys):
    """--machine-speed X: estimates divided by X, said so, and nothing measured."""

    def no_measuring() -> float:
        raise AssertionError("machine_speed() called although --machine-speed was given")

    monkeypatch.setattr(reproduce, "machine_speed", no_measuring)
    argv = ["--preset", "paper", "--describe", "--envs", "DoubleIntegrator"]
    one = estimate(dataclasses.replace(PRESETS["paper"], envs=("DoubleIntegrator",)), 4.0)
    for executor in ("local", "ray"):  # a cluster's known speed, too
        assert main([*argv, "--executor", executor, "--machine-speed", "4"]) == 0
        text = capsys.readouterr().out
        assert f"~{one.worker_minutes:,.0f} worker-minutes" in text
        assert text.count("measured rates x4.00 (--machine-speed)") == 2
        assert "this machine's speed" not in text
    assert main(["--describe", "--machine-speed", "1"]) == 0
    text = capsys.readouterr().out
    assert text.count("at the reference machine's measured rates\n") == len(PRESETS)
    assert "x1.00" not in text and "machine-speed" not in text


@pytest.mark.parametrize(("gflops", "speed"), [(79.4, 0.5), (158.8, 1.0), (1.0, 0.05), (1e5, 20.0)])
def test_machine_speed_is_the_one_thread_gemm_rate_over_the_reference(gflops, speed, monkeypatch):
    """The median of three runs on one thread, over 158.8 GFLOP/s, clipped to [0.05, 20]."""
    import torch

    from baselines import bench_throughput

    threads, seen = torch.get_num_threads(), []

    def fake_gemm(n=256, seconds=1.0):
        seen.append((torch.get_num_threads(), seconds))
        return [gflops, 0.0, 2 * gflops][len(seen) - 1]  # a slow and a fast outlier

    monkeypatch.setattr(bench_throughput, "gemm_gflops", fake_gemm)
    machine_speed.cache_clear()
    try:
        assert machine_speed() == pytest.approx(speed)
        assert machine_speed() == pytest.approx(speed)  # measured once
    finally:
        machine_speed.cache_clear()
    assert seen == [(1, 0.1)] * 3
    assert torch.get_num_threads() == threads


def _finish(out: Path, cell: Cell) -> None:
    """The files that make ``cell`` finished (:func:`is_finished`)."""
    paths = (
        [offline_curve_path(out, cell)]
        if cell.stage == "offline"
        else [collect_json_path(out, cell), direct_curve_path(out, cell)]
    )
    for path in paths:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text("{}")


def test_describe_progress_counts_finished_cells_and_missing_datasets(
    tmp_path, monkeypatch, capsys
):
    """Finished cells, the rest's cost, and the datasets the offline stage re-collects."""
    preset = dataclasses.replace(SMOKE, seeds=(0, 1), collectors=("pps", "sac"))
    out = tmp_path / "out"
    collect = collect_cells(preset)
    offline = offline_cells(preset)
    for cell in collect[:3]:  # pps-s0, pps-s1, sac-s0
        _finish(out, cell)
    _finish(out, offline[0])  # pps-s0
    (out / "preset.json").write_text(json.dumps(preset.config()))
    ready = {dataset_id(preset, "DoubleIntegrator", "pps", 1)}
    monkeypatch.setattr(
        "baselines.grid.workers.dataset_ready",
        lambda ds_id, steps, coverage=None, digest=None: ds_id in ready,
    )
    secs = {c: cell_seconds(preset, c) for c in collect + offline}

    def minutes(cells):
        return f"~{sum(secs[c] for c in cells) / 60:,.0f} worker-minutes"

    text = describe_progress(preset, out, "all", 2)
    # sac-s1 is collected by the collect stage; sac-s0 is finished but not in the root
    assert text.splitlines()[1:] == [
        f"  collect      3 of 4 cells finished, 1 to run ({minutes(collect[3:])})",
        "  re-collect   1 dataset not in the local Minari root as recorded, collected again first "
        f"({minutes(collect[2:3])})",
        f"  offline      1 of 4 cells finished, 3 to run ({minutes(offline[1:])})",
        f"  remaining    {minutes(collect[2:] + offline[1:])}, "
        + minutes_text(
            secs[collect[3]]
            + secs[collect[2]]
            + schedule_seconds([secs[c] for c in offline[1:]], 2)
        )
        + " with 2 workers, at the reference machine's measured rates",
    ]
    # the offline stage alone collects sac-s1 too
    text = describe_progress(preset, out, "offline", 2)
    assert "  re-collect   2 datasets not in the local Minari root as recorded," in text
    assert "collect      " not in text.replace("re-collect", "")
    # through the CLI, with the selection's axes; nothing is written
    before = sorted(p.relative_to(out) for p in out.rglob("*"))
    argv = ["--preset", "smoke", "--describe", "--out-dir", str(out), "--seeds", "0", "1"]
    argv += ["--collectors", "pps", "sac", "--workers", "2", "--stage", "collect"]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "preset smoke:" in printed and "collect_sb3          2 cells" in printed
    assert "  collect      3 of 4 cells finished, 1 to run" in printed
    assert sorted(p.relative_to(out) for p in out.rglob("*")) == before
    assert not (tmp_path / "new").exists()
    main(["--preset", "smoke", "--describe", "--out-dir", str(tmp_path / "new")])
    assert not (tmp_path / "new").exists()
    # another configuration's out dir
    (out / "preset.json").write_text(json.dumps({**preset.config(), "offline_steps": 1}))
    text = describe_progress(preset, out, "all", 2)
    assert "holds results of another configuration (offline_steps differ)" in text
    with pytest.raises(SystemExit) as info:  # describes, then says a run would be refused
        main(["--preset", "smoke", "--describe", "--out-dir", str(out)])
    assert info.value.code == 2
    printed = capsys.readouterr()
    assert "preset smoke:" in printed.out
    assert printed.err.strip().endswith(
        "holds results of another configuration (offline_steps differ); a run there would "
        "be refused: pass another --out-dir or delete it"
    )
    assert len(printed.err.strip().splitlines()) == 1


def _finish_in(out: Path, cell: Cell, wall_s: float | None, host: dict | None = None) -> None:
    """:func:`_finish` with a record giving ``wall_s`` and ``host`` as the worker writes them."""
    _finish(out, cell)
    if cell.stage == "offline":
        record, data = offline_curve_path(out, cell).with_suffix(".json"), {"learner": cell.learner}
        key = "wall_time_s"
    else:
        record, data, key = collect_json_path(out, cell), {"seed": cell.seed}, "wall_s"
    if wall_s is not None:
        data[key] = wall_s
    if host is not None:
        data["host"] = host
    record.write_text(json.dumps(data))


def test_describe_progress_at_the_pace_of_finished_cells(tmp_path, monkeypatch):
    """The last line scales each cell to run by the finished cells' measured/estimated."""
    preset = dataclasses.replace(  # paper-sized cells: minutes that rounding does not hide
        PRESETS["paper"], envs=("DoubleIntegrator",), seeds=(0, 1), collectors=("pps", "sac")
    )
    out = tmp_path / "out"
    (out / "preset.json").parent.mkdir(parents=True)
    (out / "preset.json").write_text(json.dumps(preset.config()))
    monkeypatch.setattr("baselines.grid.workers.dataset_ready", lambda *_: False)
    pps0, pps1, sac0, sac1 = (
        Cell("collect", "DoubleIntegrator", "pps", 0),
        Cell("collect", "DoubleIntegrator", "pps", 1),
        Cell("collect", "DoubleIntegrator", "sac", 0),
        Cell("collect", "DoubleIntegrator", "sac", 1),
    )
    arm = Cell("collect", "PlanarArm", "pps", 7)  # outside the selection: its pace counts
    arm_sac = Cell("collect", "PlanarArm", "sac", 7)
    off = offline_cells(preset)  # pps-s0, pps-s1, sac-s0, sac-s1
    ref = {c: cell_seconds(preset, c) for c in [pps0, pps1, sac0, sac1, arm, arm_sac, *off]}
    _finish_in(out, pps0, 3 * ref[pps0])
    _finish_in(out, pps1, 5 * ref[pps1])  # DI's PPS median: 4
    _finish_in(out, sac0, 2 * ref[sac0])
    _finish_in(out, arm, 10 * ref[arm])
    _finish_in(out, arm_sac, 6 * ref[arm_sac])
    _finish_in(out, off[0], 1.5 * ref[off[0]])
    _finish_in(out, off[1], None)  # finished, no time recorded: no pace
    assert finished_cells(out) == sorted(
        [pps0, pps1, sac0, arm, arm_sac, off[0], off[1]], key=lambda c: (c.stage, c.env, c.name)
    )
    assert recorded_wall_s(out, off[1]) is None
    assert recorded_wall_s(out, sac0) == pytest.approx(2 * ref[sac0])
    paces = measured_paces(preset, out)
    assert {k: sorted(v) for k, v in paces.items()} == {
        ("collect_pps", "DoubleIntegrator"): [pytest.approx(3.0), pytest.approx(5.0)],
        ("collect_pps", "PlanarArm"): [pytest.approx(10.0)],
        ("collect_sb3", "DoubleIntegrator"): [pytest.approx(2.0)],
        ("collect_sb3", "PlanarArm"): [pytest.approx(6.0)],
        ("offline", "DoubleIntegrator"): [pytest.approx(1.5)],
    }
    # to run: collect sac-s1 (x2); offline sac-s0, sac-s1 (x1.5), re-collecting sac-s0's
    # dataset first (x2: the root holds none, and the collect stage makes sac-s1's)
    stages = [[2 * ref[sac1]], [2 * ref[sac0]], [1.5 * ref[c] for c in off[2:]]]
    total = sum(map(sum, stages))
    wall = sum(schedule_seconds(seconds, 2) for seconds in stages)
    last = describe_progress(preset, out, "all", 2).splitlines()[-1]
    assert last == (
        f"  at the pace  ~{total / 60:,.0f} worker-minutes, {minutes_text(wall)} with 2 workers, "
        "at the pace of the 6 finished cells here, on whatever machines ran them (recorded "
        "time / reference estimate, median per env: collect_pps 4.00 to 10.00, collect_sb3 "
        "2.00 to 6.00, offline 1.50)"
    )
    # an env with no finished cell of the kind: the kind's median over all envs (2, 6: 4)
    acrobot = dataclasses.replace(preset, envs=("Acrobot-cont",), collectors=("sac",))
    todo = [Cell("collect", "Acrobot-cont", "sac", s) for s in (0, 1)]
    seconds = [4 * cell_seconds(acrobot, c) for c in todo]
    last = describe_progress(acrobot, out, "collect", 2).splitlines()[-1]
    assert last.startswith(
        f"  at the pace  ~{sum(seconds) / 60:,.0f} worker-minutes, "
        f"{minutes_text(max(seconds))} with 2 workers, "
    )
    # without an offline cell's time, the offline cells go at the rates of the line above
    _finish_in(out, off[0], None)
    last = describe_progress(preset, out, "offline", 2).splitlines()[-1]
    assert "at the pace of the 5 finished cells here" in last
    assert last.endswith(
        "collect_pps 4.00 to 10.00, collect_sb3 2.00 to 6.00); 2 cells with no finished cell of "
        "their kind at the rates above"
    )
    offline_s = 2 * ref[sac0] + 2 * ref[sac1] + ref[off[2]] + ref[off[3]]
    assert last.startswith(f"  at the pace  ~{offline_s / 60:,.0f} worker-minutes, ")
    # nothing timed: no such line
    for cell in (pps0, pps1, sac0, arm, arm_sac):
        _finish_in(out, cell, None)
    assert "at the pace" not in describe_progress(preset, out, "all", 2)


def test_describe_progress_on_this_host(tmp_path, monkeypatch):
    """One more line at the pace of the finished cells that ran on a machine like this one."""
    preset = dataclasses.replace(
        PRESETS["paper"], envs=("DoubleIntegrator",), seeds=(0, 1, 2), collectors=("pps", "sac")
    )
    out = tmp_path / "out"
    (out / "preset.json").parent.mkdir(parents=True)
    (out / "preset.json").write_text(json.dumps(preset.config()))
    monkeypatch.setattr("baselines.grid.workers.dataset_ready", lambda *_: False)
    here = {"cpu_model": "Here CPU", "cpu_vector_flags": ["avx2"], "cpu_count": 2}
    other = {**here, "cpu_vector_flags": ["avx2", "avx512f"]}  # another kind of machine
    pps0, pps1, pps2, sac0, sac1, sac2 = (
        Cell("collect", "DoubleIntegrator", c, s) for c in ("pps", "sac") for s in (0, 1, 2)
    )
    arm, arm_sac = Cell("collect", "PlanarArm", "pps", 7), Cell("collect", "PlanarArm", "sac", 7)
    off = offline_cells(preset)
    assert [(c.collector, c.seed) for c in off] == [
        ("pps", 0),
        ("pps", 1),
        ("pps", 2),
        ("sac", 0),
        ("sac", 1),
        ("sac", 2),
    ]
    ref = {c: cell_seconds(preset, c) for c in [pps0, pps1, pps2, sac0, sac1, sac2, *off]}
    ref[arm], ref[arm_sac] = cell_seconds(preset, arm), cell_seconds(preset, arm_sac)
    _finish_in(out, pps0, 3 * ref[pps0], here)
    _finish_in(out, pps1, 5 * ref[pps1], other)  # all machines' DI PPS median: 4
    _finish_in(out, sac0, 2 * ref[sac0], other)
    _finish_in(out, arm, 10 * ref[arm])  # a record from before cells named their host
    _finish_in(out, arm_sac, 6 * ref[arm_sac], here)
    _finish_in(out, off[0], 1.5 * ref[off[0]], other)
    _finish_in(out, off[1], 1.2 * ref[off[1]], here)  # all machines' DI offline median: 1.35
    assert recorded_host(out, pps0) == here and recorded_host(out, arm) is None
    own = measured_paces(preset, out, here)
    assert {k: sorted(v) for k, v in own.items()} == {
        ("collect_pps", "DoubleIntegrator"): [pytest.approx(3.0)],
        ("collect_sb3", "PlanarArm"): [pytest.approx(6.0)],
        ("offline", "DoubleIntegrator"): [pytest.approx(1.2)],
    }
    relative = sorted([3 / 4, 6 / 6, 1.2 / 1.35])[1]  # this host against all machines
    # to run: collect pps-s2 (here: x3), sac-s1, sac-s2 (none here: all machines' x2, times
    # `relative`); re-collect sac-s0 (the same); offline pps-s2, sac-s0..2 (here: x1.2)
    stages = [
        [3 * ref[pps2], relative * 2 * ref[sac1], relative * 2 * ref[sac2]],
        [relative * 2 * ref[sac0]],
        [1.2 * ref[c] for c in off[2:]],
    ]
    total = sum(map(sum, stages))
    wall = sum(schedule_seconds(seconds, 2) for seconds in stages)
    lines = describe_progress(preset, out, "all", 2, host=here).splitlines()
    assert lines[-2].startswith("  at the pace  ")
    assert lines[-1] == (
        f"  on this host ~{total / 60:,.0f} worker-minutes, {minutes_text(wall)} with 2 "
        "workers, at the pace of the 3 of them that ran on a machine like this one (Here CPU, "
        "2 CPUs; median per env: collect_pps 3.00, collect_sb3 6.00, offline 1.20); 3 cells of "
        f"a kind or env this host has not run at the pace above x{relative:.2f} (its cells' "
        "median against all cells')"
    )
    # the other machine ran a cell of every kind to run here: no cell borrows a pace
    lines = describe_progress(preset, out, "all", 2, host=other).splitlines()
    assert lines[-1].endswith(
        "(Here CPU, 2 CPUs; median per env: collect_pps 5.00, collect_sb3 2.00, offline 1.50)"
    )
    # no finished cell ran on this kind of machine, or none recorded where: no such line
    for host in ({**here, "cpu_count": 4}, None):
        text = describe_progress(preset, out, "all", 2, host=host or {"cpu_model": "elsewhere"})
        assert "at the pace" in text and "on this host" not in text

    # a run's stage line: each cell at this host's median of its kind and env, or nothing
    todo = [pps2, *off[2:3]]
    assert host_paced_seconds(preset, out, todo, here) == (
        [pytest.approx(3 * ref[pps2]), pytest.approx(1.2 * ref[off[2]])],
        2,
    )
    assert host_paced_seconds(preset, out, [pps2], other) == ([pytest.approx(5 * ref[pps2])], 1)
    # no SAC collect cell ran here; the arm's PPS one recorded no host
    assert host_paced_seconds(preset, out, [pps2, sac1, arm], here) == (
        [pytest.approx(3 * ref[pps2]), None, None],
        1,
    )


class _FakeExecutor:
    """Runs cells inline; ``bad`` cells raise."""

    description = "fake"
    workers = 2

    def __init__(self, bad):
        self.bad = bad
        self.order = []

    def submit(self, preset, cell, out):
        self.order.append(cell)
        return cell

    def wait(self, handles, timeout=None):
        cell = handles[0]
        if cell in self.bad:
            return [(cell, None, ValueError("boom\nsecond line"))]
        return [(cell, {"wall_s": 1.0}, None)]


def test_failing_cell_is_one_line_and_the_others_go_on(tmp_path, capsys):
    cells = [Cell("collect", "DoubleIntegrator", c, 0) for c in ("pps", "ddpg", "sac")]
    fake = _FakeExecutor(bad={cells[1]})
    report = StageReport()
    results = run_cells(cells, SMOKE, tmp_path, lambda: fake, report, "collect")
    assert set(results) == {cells[0], cells[2]}
    assert (report.done, report.failed) == (2, 1)
    assert report.failures == [
        {"cell": "collect DoubleIntegrator/ddpg-s0", "error": "ValueError: boom"}
    ]
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "collect DoubleIntegrator/ddpg-s0 failed: ValueError: boom" in err[0]
    assert fake.order[-1].collector == "pps"  # longest first: the SB3 cells go before PPS


class _SlowExecutor(_FakeExecutor):
    """A fake whose cells run until ``waits`` waits have timed out, reporting progress."""

    def __init__(self, out, waits):
        super().__init__(bad=set())
        self.out, self.waits, self.timeouts = out, waits, []

    def submit(self, preset, cell, out):
        assert not progress_path(out, cell).exists()  # no stale report shown
        writer = ProgressWriter(progress_path(out, cell))
        writer.start("collecting", 300, "env steps")
        writer.update(150, 2.5)
        return super().submit(preset, cell, out)

    def wait(self, handles, timeout=None):
        self.timeouts.append(timeout)
        if len(self.timeouts) <= self.waits:
            time.sleep(timeout)
            return []
        return super().wait(handles, timeout)


def test_running_cells_report_their_progress(tmp_path, capsys):
    cells = [Cell("collect", "DoubleIntegrator", c, 0) for c in ("ddpg", "sac")]
    stale = progress_path(tmp_path, cells[0])
    stale.parent.mkdir(parents=True)
    stale.write_text("{}")  # a killed run's: removed before the cell starts
    slow = _SlowExecutor(tmp_path, waits=2)
    report = StageReport()
    run_cells(cells, SMOKE, tmp_path, lambda: slow, report, "collect", progress_every=0.2)
    assert report.done == 2
    assert all(t is not None and 0 <= t <= 0.2 for t in slow.timeouts)
    lines = [ln for ln in capsys.readouterr().out.splitlines() if "150 of 300" in ln]
    assert len(lines) == 4  # two reports (one per timed-out wait) of two running cells
    assert lines[0] == (
        "[collect] collect DoubleIntegrator/ddpg-s0: collecting, 150 of 300 env steps (50 %) "
        "in <1 min, <1 min left at this pace; return 2.5 at step 150"
    )
    # without progress_every the executor is waited on without a timeout
    again = _SlowExecutor(tmp_path, waits=0)
    run_cells(cells, SMOKE, tmp_path, lambda: again, StageReport(), "collect")
    assert again.timeouts and set(again.timeouts) == {None}
    assert "150 of 300" not in capsys.readouterr().out


class _InterruptedExecutor(_SlowExecutor):
    """Ctrl-C while the cells run (their workers, terminated, remove no file)."""

    def wait(self, handles, timeout=None):
        raise KeyboardInterrupt


def test_interrupted_cells_leave_no_progress_file(tmp_path):
    cells = [Cell("collect", "DoubleIntegrator", c, 0) for c in ("ddpg", "sac")]
    fake = _InterruptedExecutor(tmp_path, waits=0)
    with pytest.raises(KeyboardInterrupt):
        run_cells(cells, SMOKE, tmp_path, lambda: fake, StageReport(), "collect")
    assert fake.order == cells  # both started, and so wrote their progress
    assert not list(tmp_path.glob(".progress/**/*.json"))


def test_grid_prints_progress_lines_and_leaves_no_progress_files(tmp_path):
    out = tmp_path / "out"
    argv = ["--collectors", "ddpg", "--stage", "collect", "--no-figures"]
    result = _run(out, *argv, "--progress-every", "0.001")  # every 60 ms
    assert result.returncode == 0, result.stderr
    lines = [ln for ln in result.stdout.splitlines() if ln.startswith("[collect] collect ")]
    label = "collect DoubleIntegrator/ddpg-s0"
    assert all(ln.startswith(f"[collect] {label}: ") for ln in lines)
    progress = [ln for ln in lines if "; return " in ln]
    assert progress, result.stdout
    assert re.fullmatch(
        rf"\[collect\] {label}: collecting, \d+ of 300 env steps \(\d+ %\) in <1 min"
        r"(, <1 min left at this pace)?; return -?\d[\d.e+-]* at step (0|100|200|300)",
        progress[0],
    ), progress[0]
    assert not list(out.glob(".progress/**/*.json"))
    quiet = _run(out, *argv, "--seeds", "1", "--progress-every", "0")
    assert quiet.returncode == 0, quiet.stderr
    assert not [ln for ln in quiet.stdout.splitlines() if "env steps" in ln]


def test_cell_another_invocation_holds_is_not_run(tmp_path, capsys):
    """A locked cell is left to its holder; a cell finished meanwhile is skipped."""
    cells = [Cell("collect", "DoubleIntegrator", c, 0) for c in ("pps", "ddpg", "sac")]
    held, holder = try_cell_lock(tmp_path, cells[1])  # "another invocation"
    assert held is not None and holder == ""
    fake, report = _FakeExecutor(bad=set()), StageReport()
    results = run_cells(cells, SMOKE, tmp_path, lambda: fake, report, "collect")
    assert set(results) == {cells[0], cells[2]} and cells[1] not in fake.order
    assert report.busy == [cells[1].label] and (report.done, report.failed) == (2, 0)
    assert f"{cells[1].label} is running in another invocation (pid {os.getpid()} on " in (
        capsys.readouterr().out
    )
    held.close()  # it ended: the cell is free, and the others were released
    for cell in cells:
        lock, _ = try_cell_lock(tmp_path, cell)
        assert lock is not None
        lock.close()
    fake, report = _FakeExecutor(bad=set()), StageReport()
    run_cells(cells, SMOKE, tmp_path, lambda: fake, report, "collect", lambda c: c == cells[0])
    assert fake.order == cells[1:] and (report.done, report.skipped) == (2, 1)
    assert f"{cells[0].label} was finished by another invocation meanwhile" in (
        capsys.readouterr().out
    )


def test_offline_cell_on_a_dataset_another_invocation_collects_is_not_run(tmp_path, monkeypatch):
    """Its dataset's re-collect is held elsewhere: the cell waits for a rerun, not fails."""
    pps = Cell("collect", "DoubleIntegrator", "pps", 0)
    monkeypatch.setattr(
        "baselines.grid.stages.missing_datasets",
        lambda preset, cells, out=None: [c.collect_cell() for c in cells],
    )
    held, _ = try_cell_lock(tmp_path, pps)
    fake = _FakeExecutor(bad=set())
    try:
        report = offline_stage(SMOKE, tmp_path, lambda: fake, set())
    finally:
        held.close()
    offline_pps = next(c for c in offline_cells(SMOKE) if c.collector == "pps")
    assert sorted(report.busy) == sorted([pps.label, offline_pps.label])
    assert offline_pps not in fake.order and (report.failed, report.recollected) == (0, 2)
    assert sorted(c.collector for c in fake.order if c.stage == "offline") == ["ddpg", "sac"]
    # the same when this invocation's own collect stage found the collect cell held
    fake = _FakeExecutor(bad=set())
    report = offline_stage(SMOKE, tmp_path, lambda: fake, set(), {pps.label})
    assert report.busy == [offline_pps.label] and pps not in fake.order


def _state_and_parent(pid: int | str) -> tuple[str, int] | None:
    """A process's state letter and parent pid from ``/proc``; ``None`` where it is gone."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return fields[0], int(fields[1])


def _alive(pid: int) -> bool:
    stat = _state_and_parent(pid)
    return stat is not None and stat[0] != "Z"


def _pool_workers(pid: int) -> list[int]:
    """The live process-pool workers (``spawn_main``) whose parent is ``pid``."""
    workers = []
    for entry in Path("/proc").iterdir():
        stat = _state_and_parent(entry.name) if entry.name.isdigit() else None
        if stat is None or stat[0] == "Z" or stat[1] != pid:
            continue
        try:
            cmdline = (entry / "cmdline").read_bytes()
        except OSError:
            continue
        if b"spawn_main" in cmdline:
            workers.append(int(entry.name))
    return workers


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc (Linux)")
def test_sigterm_stops_the_grid_and_its_running_cells(tmp_path):
    """`kill PID` stops a grid as Ctrl-C does, and takes the running cells' workers along.

    A grid started with `nohup ... &` ignores SIGINT, and a worker left running would
    finish its cell without the driver's lock on it.
    """
    out = tmp_path / "out"
    argv = ["--preset", "smoke", "--out-dir", str(out), "--collectors", "ddpg", "sac"]
    proc = popen(
        [sys.executable, "-m", "baselines.reproduce", *argv, "--workers", "2", "--no-figures"],
        os.environ["MINARI_DATASETS_PATH"],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 300
        workers: list[int] = []
        while len(workers) < 2 and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.2)
            workers = _pool_workers(proc.pid)
        assert len(workers) == 2, "the grid's two workers did not start"
        proc.send_signal(signal.SIGTERM)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 128 + signal.SIGTERM, stderr
    assert stderr.strip().splitlines()[-1] == (
        "python -m baselines.reproduce: error: interrupted; finished cells are kept and a "
        "rerun resumes"
    )
    assert not [pid for pid in workers if _alive(pid)]  # terminated before the driver exited
    assert "started collect DoubleIntegrator/" in stdout
    time.sleep(5)  # a worker left running would end its smoke cell in seconds
    assert not list((out / "cells").rglob("*.json"))


def _manager_threads() -> list[threading.Thread]:
    """The live ``ProcessPoolExecutor`` manager threads of this process."""
    return [t for t in threading.enumerate() if type(t).__name__ == "_ExecutorManagerThread"]


def test_local_executor_replaces_a_dead_worker_and_closes_with_nothing_left_running():
    """A dead worker fails its cell; an interrupted pool leaves nothing running.

    The cell of a worker that dies fails in one line and the next cells get a new pool;
    ``close(cancel=True)`` (an interrupt) returns with every cell settled, its workers
    gone and the pool's manager thread joined.

    A manager thread left running (``shutdown(wait=False)``) raced the interpreter's exit
    hook on CPython 3.11: an interrupted grid's last line was sometimes ``OSError: [Errno
    9] Bad file descriptor`` instead of its one-line message. The race itself is too
    narrow to provoke here; a broken pool's thread, which the replacement used to leave
    running, is the check that fails without the join.
    """
    before = _manager_threads()
    executor = LocalExecutor(2)
    pool = executor._ensure_pool()
    died = pool.submit(os._exit, 1)  # a worker killed (out of memory) while on its cell
    executor._pool_of[died] = pool
    [(handle, result, error)] = executor.wait([died], timeout=120)
    assert handle is died and result is None
    assert str(error) == "a worker process died (killed or out of memory?)"
    assert executor._pool is None and _manager_threads() == before  # joined, not left
    assert executor._ensure_pool().submit(os.getpid).result(timeout=120) != os.getpid()

    pool = executor._ensure_pool()
    running = [pool.submit(time.sleep, 600) for _ in range(3)]  # two workers, one queued
    workers = list(pool._processes.values())
    assert len(workers) == 2
    t0 = time.monotonic()
    executor.close(cancel=True)
    assert time.monotonic() - t0 < 60  # terminated, not waited for
    assert all(f.done() for f in running)
    assert not any(w.is_alive() for w in workers)
    assert executor._pool is None and _manager_threads() == before


# ray.init starts its processes with subprocess (fork, then exec at once in the child),
# and JAX, imported by pps_explore, warns at every fork; exec leaves no JAX thread to
# deadlock, so the warning says nothing about this test.
@pytest.mark.filterwarnings(r"ignore:os\.fork\(\) was called:RuntimeWarning")
def test_ray_executor(tmp_path, monkeypatch):
    # Keep the local Ray instance on the loopback address (read when ray is imported).
    monkeypatch.setenv("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
    ray = pytest.importorskip("ray")
    from ray._private import ray_constants

    if getattr(ray_constants, "ENABLE_RAY_CLUSTER", False):
        pytest.skip("ray was imported before it could be kept on the loopback address")
    ctx = ray.init(num_cpus=2, include_dashboard=False, logging_level="WARNING")
    try:
        address = ctx.address_info["gcs_address"]
        assert address.startswith("127.0.0.1:")
        out = tmp_path / "out"
        result = _run(out, "--executor", "ray", "--ray-address", address, "--no-figures")
        assert result.returncode == 0, result.stderr
        assert "running 3 cells on 2 Ray tasks" in result.stdout
        _check_outputs(out)
    finally:
        ray.shutdown()


def _semaphores_of_a_disabled_bar(init: bool) -> list[str]:
    """In a spawned process: the resources a disabled tqdm bar registers for clean-up."""
    import multiprocessing.resource_tracker as tracker

    seen: list[str] = []
    tracker.register = lambda name, rtype: seen.append(rtype)
    if init:
        init_worker()
    from tqdm import tqdm

    tqdm(total=1, disable=True).close()
    return seen


@pytest.mark.parametrize("init", [False, True])
def test_workers_bars_make_no_semaphore_an_interrupt_would_leak(init):
    """A worker's bars make no semaphore for an interrupt to leak.

    The offline learners' disabled bar made tqdm's multiprocessing lock in a worker; an
    interrupt terminates the worker, and the resource tracker then printed a warning
    about the leaked semaphore after the driver's one-line message.
    """
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        seen = pool.submit(_semaphores_of_a_disabled_bar, init).result(timeout=120)
    assert seen == ([] if init else ["semaphore"])  # the default would leak; ours does not


def test_a_record_that_matches_but_for_timing_and_history_is_kept():
    made = {"coverage": 10.5, "episodes": 7, "wall_s": 3.0, "host": {"cpu_model": "a"}}
    earlier = {**made, "replaced": [{"coverage": 11.0, "episodes": 8}]}
    assert _same_but_timing(earlier, {**made, "wall_s": 4.0, "host": {"cpu_model": "b"}})
    assert not _same_but_timing(earlier, {**made, "coverage": 10.6})
    assert not _same_but_timing(None, made)
    assert replaced_summary({**earlier, "curve": None, "env": "x"}) == made
    # a new record names its dataset's digest; one made before digests has none and is
    # kept (its dataset's digest was never taken), one with another digest is not
    digest = {"dataset_sha256": "ab" * 32}
    assert _same_but_timing(earlier, {**made, **digest})
    assert _same_but_timing({**earlier, **digest}, {**made, **digest})
    assert not _same_but_timing({**earlier, "dataset_sha256": "cd" * 32}, {**made, **digest})
    assert replaced_summary({**made, **digest}) == {**made, **digest}


def test_run_cell_leaves_its_traceback(tmp_path):
    cell = Cell("collect", "DoubleIntegrator", "bogus", 0)
    with pytest.raises(ValueError, match="unknown collector 'bogus'"):
        run_cell(SMOKE, cell, str(tmp_path))
    text = error_path(tmp_path, cell).read_text()
    assert "Traceback" in text and "unknown collector" in text
    assert not collect_json_path(tmp_path, cell).exists()


def test_ray_executor_without_a_cluster_is_one_line(tmp_path):
    # A subprocess: importing ray here would fix its address choice before test_ray_executor.
    result = _run(tmp_path / "out", "--executor", "ray", "--ray-address", "127.0.0.1:1")
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Ray" in lines[0]  # "cannot connect to Ray" or "needs Ray"


def test_collectors_axis_runs_only_those_cells(tmp_path):
    out = tmp_path / "out"
    result = _run(out, "--collectors", "pps", "--stage", "collect", "--no-figures")
    assert result.returncode == 0, result.stderr
    # one cell runs on one process, however many workers the machine's CPU count gives
    assert re.search(r"^collect: running 1 cell on 1 local process, ", result.stdout, re.M)
    rows, _ = _rows(out / "coverage.csv")
    assert [r["collector"] for r in rows] == ["pps"]
    assert not list(out.glob("curves/*/*.csv"))
    md = (out / "coverage.md").read_text()
    assert "| 1D Double Integrator | - |" in md  # DDPG column empty, PPS filled


def test_reward_adaptive_pps_collector(tmp_path):
    out = tmp_path / "out"
    result = _run(out, "--collectors", "pps", "pps-ra", "--workers", "2")
    assert result.returncode == 0, result.stderr
    assert "warning" not in result.stderr  # the figures handle the extra collector
    assert (out / "learning_curves.png").is_file() and (out / "coverage_heatmap.png").is_file()
    rows, _ = _rows(out / "coverage.csv")
    assert [r["collector"] for r in rows] == ["pps", "pps-ra"]
    assert rows[1]["dataset_id"] == "repro-smoke/doubleintegrator/pps-ra-s0-v0"
    assert rows[0]["coverage"] != rows[1]["coverage"]
    config = json.loads(minari.load_dataset(rows[1]["dataset_id"]).storage.metadata["pps_config"])
    assert config["sampler"] == "reward-adaptive"
    md = (out / "coverage.md").read_text()
    assert "| PPS | PPS (paper) | PPS-RA | seeds |" in md and "Other collectors" not in md
    rets, _ = _rows(out / "returns.csv")
    assert {(r["method"], r["dataset_collector"]) for r in rets} == {
        ("PPS", "pps"),
        ("PPS-RA", "pps-ra"),
    }
    assert "| env | PPS | PPS-RA |" in (out / "returns.md").read_text()


def test_coverage_table_cells_median_iqr_and_one_seed():
    """Table 1 cells against numpy's percentiles; a one-seed cell shows no IQR of 0.

    Its "By seed" table gives every record's coverage in its seed's column.
    """
    import numpy as np

    pps = [94.0, 94.6, 93.1, 95.2, 94.3]
    records = [
        {"env": "DoubleIntegrator", "collector": "pps", "seed": s, "coverage": v, "steps": 100_000}
        for s, v in enumerate(pps)
    ] + [
        {
            "env": "DoubleIntegrator",
            "collector": "sac",
            "seed": 7,
            "coverage": 21.04,
            "steps": 100_000,
        }
    ]
    md = coverage_markdown(records, PRESETS["paper"])
    q25, q50, q75 = np.percentile(pps, [25, 50, 75])
    rows = [line for line in md.splitlines() if line.startswith("| 1D Double Integrator")]
    cells = [c.strip() for c in rows[0].strip("|").split("|")]
    assert cells[1] == "-"  # DDPG: no record
    assert cells[3] == "21.0 (1 seed)"
    assert cells[5] == f"{q50:.1f} ({q75 - q25:.1f})"
    assert cells[-1] == "1/5"
    by_seed = md[md.index("## By seed") : md.index("## PPS against")].splitlines()
    assert "| Environment | collector | 0 | 1 | 2 | 3 | 4 | 7 |" in by_seed
    assert rows[1:3] == [  # the table's collector order: SAC before PPS
        "| 1D Double Integrator | SAC | - | - | - | - | - | 21.0 |",
        "| 1D Double Integrator | PPS | 94.0 | 94.6 | 93.1 | 95.2 | 94.3 | - |",
    ]
    # PPS's five seeds all above SAC's one: P 1, p = 2/C(6, 1) (the rank test's floor)
    assert rows[3:] == ["| 1D Double Integrator | 1.00 (p 0.333) |"]


def test_improvement_tables_compare_pps_with_each_other_method_over_pairs_of_seeds():
    """The last table of ``returns.md`` and ``coverage.md``: PPS against each other one.

    Its cells against pairs counted by hand and against scipy's exact Mann-Whitney test;
    ``-`` where the other has no seed on the env, no row where PPS has none.
    """
    import numpy as np
    from scipy import stats

    finals = {
        ("DoubleIntegrator", "PPS"): [3.0, 4.0, 5.0, 7.0],
        ("DoubleIntegrator", "DDPG"): [1.0, 2.0, 6.0],
        ("DoubleIntegrator", "SAC(D_SAC)"): [0.5, 2.5],
        ("PlanarArm", "PPS"): [9.0],
        ("Acrobot-cont", "DDPG"): [1.0, 0.0],  # no PPS: no row
    }
    rows = [
        {"env": env, "method": method, "seed": seed, "step": step, "mean_return": r}
        for (env, method), values in finals.items()
        for seed, value in enumerate(values)
        for step, r in ((0, -1.0), (200_000, value))
    ]
    md = returns_markdown(rows, PRESETS["paper"])
    table = md.split("## PPS against each method", 1)[1]
    lines = [line for line in table.splitlines() if line.startswith("| ")]
    p_ddpg = stats.mannwhitneyu([3.0, 4.0, 5.0, 7.0], [1.0, 2.0, 6.0], method="exact").pvalue
    assert f"{p_ddpg:.3f}" == "0.400"
    assert lines == [
        "| env | P(PPS > DDPG) | P(PPS > SAC(D_SAC)) |",
        "| 1D Double Integrator | 0.75 (p 0.400) | 1.00 (p 0.133) |",  # 9 of 12; 2/C(6, 2)
        "| 2-Link Planar Arm | - | - |",
        # Holm over the two: 2 x 0.133 = 0.267, then max(0.267, 1 x 0.400)
        "| env | Holm p, DDPG | Holm p, SAC(D_SAC) |",
        "| 1D Double Integrator | 0.400 | 0.267 |",
        "| 2-Link Planar Arm | - | - |",
    ]
    assert "The table's 2 p-values adjusted together (Holm's step-down" in table
    records = [
        {"env": "Acrobot-cont", "collector": c, "seed": s, "coverage": v, "steps": 100_000}
        for c, values in {"pps": [12.0, 12.0, 11.0], "ddpg": [12.0, 2.0, 16.5, 0.1]}.items()
        for s, v in enumerate(values)
    ]
    cov = coverage_markdown(records, PRESETS["paper"]).split("## PPS against each collector")[1]
    lines = [line for line in cov.splitlines() if line.startswith("| ")]
    # each 12 ties 12, beats 2 and 0.1, loses to 16.5 (2.5); 11 beats 2 and 0.1: 7 of 12
    p_tied = stats.permutation_test(  # ties: the exact test enumerates the splits
        ([12.0, 12.0, 11.0], [12.0, 2.0, 16.5, 0.1]),
        lambda x, y, axis: stats.mannwhitneyu(x, y, axis=axis).statistic,
        permutation_type="independent",
        n_resamples=np.inf,
    ).pvalue
    assert f"{p_tied:.3f}" == "0.914"
    assert lines == ["| Environment | P(PPS > DDPG) |", "| Acrobot | 0.58 (p 0.914) |"]
    assert "Holm" not in cov  # one p-value: nothing to adjust it for
    assert "PPS against" not in returns_markdown(
        [r for r in rows if r["method"] != "PPS"], PRESETS["paper"]
    )


@pytest.mark.parametrize(
    ("values", "cell"),
    [
        ([310.52], "310.5 (1 seed)"),
        ([310.5, 174.0], "242.2 (2 seeds: 174.0, 310.5)"),
        ([3.0, 1.0, 2.0], "2.0 (1.5 to 2.5)"),  # numpy: 1.5, 2.0, 2.5
        ([4.0, 1.0, 2.0, 3.0], "2.5 (1.8 to 3.2)"),  # numpy: 1.75, 2.5, 3.25
    ],
)
def test_returns_table_lists_few_seeds_and_gives_quartiles_of_more(values, cell):
    """Two seeds are listed, not given quartiles that would read as a spread; more are not."""
    import numpy as np

    rows = [
        {"env": "DoubleIntegrator", "method": "PPS", "seed": seed, "step": step, "mean_return": r}
        for seed, value in enumerate(values)
        for step, r in ((0, -1.0), (200_000, value))
    ]
    md = returns_markdown(rows, PRESETS["paper"])
    row = next(line for line in md.splitlines() if line.startswith("| 1D Double Integrator"))
    assert row == f"| 1D Double Integrator | {cell} |"
    if len(values) > FEW_SEEDS:  # the quartiles against numpy's
        q25, q50, q75 = np.percentile(values, [25, 50, 75])
        assert cell == f"{q50:.1f} ({q25:.1f} to {q75:.1f})"


def test_returns_table_ignores_rows_without_a_return():
    """Empty or NaN returns are skipped, as the figure skips them; a seed of none is not."""
    rows = [
        {"env": "DoubleIntegrator", "method": "PPS", "seed": seed, "step": step, "mean_return": r}
        for seed, step, r in [
            (0, 0, "-1.0"),
            (0, 5_000, "310.5"),
            (0, 10_000, "nan"),  # the last evaluation of seed 0 has no return
            (1, 0, "174.0"),
            (1, 10_000, ""),
            (2, 10_000, "nan"),  # seed 2 has no return at all
        ]
    ]
    md = returns_markdown(rows, PRESETS["paper"])
    rows = [line for line in md.splitlines() if line.startswith("| 1D Double Integrator")]
    assert rows[0] == "| 1D Double Integrator | 242.2 (2 seeds: 174.0, 310.5) |"
    assert "| env | method | 0 | 1 |" in md  # by seed: seed 2, of no return, has no column
    assert rows[1:] == [
        "| 1D Double Integrator | PPS | 310.5 | 174.0 |",
        "| 1D Double Integrator | PPS | 1/2 from 5,000 | 0/1 |",  # past 200: NaN not counted
    ]


def test_returns_table_counts_the_evaluations_past_each_envs_reward_threshold():
    """The third table: evaluations at or above Gymnasium's ``reward_threshold``, the first."""
    curve = {0: [(0, 1.0), (5_000, 250.0), (10_000, 150.0), (15_000, 200.0)], 1: [(0, 2.0)]}
    rows = [
        {"env": env, "method": "PPS", "seed": seed, "step": step, "mean_return": value}
        for env in ("DoubleIntegrator", "Pendulum-v1")  # Pendulum registers no threshold
        for seed, points in curve.items()
        for step, value in points
    ]
    md = returns_markdown(rows, PRESETS["paper"])
    past = md.split("## Past the reward threshold, by seed", 1)[1]
    assert gym.spec("pps_explore/DoubleIntegrator-v0").reward_threshold == 200.0
    assert gym.spec("Pendulum-v1").reward_threshold is None
    assert "1D Double Integrator 200)" in past  # the threshold is named
    table = [line for line in past.splitlines() if line.startswith("| ")]
    assert table[1:] == ["| 1D Double Integrator | PPS | 2/4 from 5,000 | 0/1 |"]
    assert (
        reward_threshold("InvertedPendulum-v5") == gym.spec("InvertedPendulum-v5").reward_threshold
    )
    assert reward_threshold("NoSuchEnv-v0") is None
    only_pendulum = [r for r in rows if r["env"] == "Pendulum-v1"]
    assert "Past the reward threshold" not in returns_markdown(only_pendulum, PRESETS["paper"])


def test_ddpg_sb2_collector_runs_ddpg_with_stable_baselines_v2_defaults(tmp_path):
    out = tmp_path / "out"
    result = _run(out, "--collectors", "ddpg-sb2", "--workers", "1")
    assert result.returncode == 0, result.stderr
    assert "warning" not in result.stderr
    rows, _ = _rows(out / "coverage.csv")
    assert [r["collector"] for r in rows] == ["ddpg-sb2"]
    meta = minari.load_dataset(rows[0]["dataset_id"]).storage.metadata
    assert meta["algorithm"] == "ddpg"
    hp = meta["hyperparameters"]
    assert hp["action_noise"] is None and hp["net_arch"] == [64, 64]
    assert hp["train_freq"] == [100, "step"] and hp["gradient_steps"] == 50
    for name in ("batch_size", "tau", "buffer_size", "learning_starts", "learning_rate"):
        assert hp[name] == SB2_DDPG_KWARGS[name], name
    rets, _ = _rows(out / "returns.csv")
    assert {(r["method"], r["kind"]) for r in rets} == {
        ("DDPG-SB2", "direct"),
        ("SAC(D_DDPG-SB2)", "indirect"),
    }
    assert "| env | DDPG-SB2 | SAC(D_DDPG-SB2) |" in (out / "returns.md").read_text()
    assert "| DDPG-SB2 | seeds |" in (out / "coverage.md").read_text()


def test_a_dataset_of_another_coverage_than_its_record_counts_as_missing(tmp_path):
    """Right size, other coverage: not the dataset the record describes, so re-collect it.

    A machine whose arithmetic differs in the last digits can make an SB3 dataset of the
    same size whose coverage is not the record's (docs/reproduction.md, the arm's seed 0);
    an offline cell must not train on it under that record.
    """
    from baselines.grid.cells import dataset_id
    from baselines.grid.workers import dataset_ready, missing_datasets, recorded_coverage
    from tests.helpers import write_pendulum_dataset

    offline = Cell("offline", "DoubleIntegrator", "ddpg", 0, "d3rlpy-sac")
    collect = offline.collect_cell()
    ds_id = dataset_id(SMOKE, collect.env, collect.collector, collect.seed)
    n = SMOKE.collect_steps  # the readiness check reads the size and the metadata only
    write_pendulum_dataset(ds_id, [n], [], seed=0, metadata={"coverage": 10.95})
    record = collect_json_path(tmp_path, collect)
    record.parent.mkdir(parents=True)

    assert recorded_coverage(tmp_path, collect) is None  # no record: taken by its size
    assert dataset_ready(ds_id, n) and not missing_datasets(SMOKE, [offline], tmp_path)
    record.write_text(json.dumps({"coverage": 10.95}))
    assert recorded_coverage(tmp_path, collect) == 10.95
    assert not missing_datasets(SMOKE, [offline], tmp_path)
    record.write_text(json.dumps({"coverage": 10.62}))
    assert not dataset_ready(ds_id, n, 10.62)
    assert missing_datasets(SMOKE, [offline], tmp_path) == [collect]
    assert not missing_datasets(SMOKE, [offline])  # without an out dir, by size alone
    assert not dataset_ready(ds_id, n + 1)  # another size


def test_a_dataset_of_another_digest_than_its_record_counts_as_missing(tmp_path):
    """Size and coverage as recorded, but another dataset: re-collect it.

    The car's seed-2 DDPG came out on the eleventh machine at its record's coverage to
    the last digit from another run (docs/reproduction.md); a record's digest tells.
    """
    import minari

    from baselines.grid.cells import dataset_id
    from baselines.grid.workers import (
        DIGEST_KEY,
        dataset_ready,
        missing_datasets,
        recorded_digest,
    )
    from pps_explore.data import dataset_digest
    from tests.helpers import write_pendulum_dataset

    offline = Cell("offline", "DoubleIntegrator", "sac", 0, "d3rlpy-sac")
    collect = offline.collect_cell()
    ds_id = dataset_id(SMOKE, collect.env, collect.collector, collect.seed)
    n = SMOKE.collect_steps
    write_pendulum_dataset(ds_id, [n], [], seed=0, metadata={"coverage": 10.95})
    digest = dataset_digest(minari.load_dataset(ds_id))
    record = collect_json_path(tmp_path, collect)
    record.parent.mkdir(parents=True)
    record.write_text(json.dumps({"coverage": 10.95, DIGEST_KEY: digest}))

    assert recorded_digest(tmp_path, collect) == digest
    assert dataset_ready(ds_id, n, 10.95, digest)
    assert not missing_datasets(SMOKE, [offline], tmp_path)
    minari.delete_dataset(ds_id)
    write_pendulum_dataset(ds_id, [n], [], seed=1, metadata={"coverage": 10.95})  # another run
    assert dataset_ready(ds_id, n, 10.95)  # size and coverage cannot tell
    assert not dataset_ready(ds_id, n, 10.95, digest)
    assert missing_datasets(SMOKE, [offline], tmp_path) == [collect]
    record.write_text(json.dumps({"coverage": 10.95}))  # a record made before digests
    assert recorded_digest(tmp_path, collect) is None
    assert not missing_datasets(SMOKE, [offline], tmp_path)
