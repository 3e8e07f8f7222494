"""``baselines.compare_records``: a scratch collect run against the committed records."""

from __future__ import annotations

import json
from pathlib import Path

from baselines.compare_records import OUTCOME_KEYS, compare, main
from pps_explore.provenance import host_info
from tests.helpers import run_module

MADE = {"steps": 100, "episodes": 7, "coverage": 12.5, "tree_nodes": 8}


def _record(out: Path, name: str, env: str = "Acrobot-cont", **fields: object) -> None:
    path = out / "cells" / "collect" / env / f"{name}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    collector = name.split("-")[0]
    path.write_text(json.dumps({"collector": collector, "wall_s": 1.0, **fields}))


def test_each_verdict_and_the_cpu_of_the_record(tmp_path: Path) -> None:
    scratch, committed = tmp_path / "scratch", tmp_path / "committed"
    for name in ("pps-s0", "pps-s1", "pps-s2", "pps-s3"):
        _record(scratch, name, **MADE, host=host_info())
    this = host_info()
    other = {**this, "cpu_vector_flags": [*this.get("cpu_vector_flags", []), "avx_made_up"]}
    _record(committed, "pps-s0", **MADE, wall_s=99.0)  # another time, no host: the same
    _record(
        committed,
        "pps-s1",
        **{**MADE, "coverage": 11.0},
        host=other,
        replaced=[{**MADE, "wall_s": 3.0}],
    )
    _record(committed, "pps-s2", **{**MADE, "episodes": 6}, host=this)
    found = {c.cell: c for c in compare(scratch, committed)}
    assert [found[f"Acrobot-cont/pps-s{s}"].verdict for s in range(4)] == [
        "as recorded",
        "as a replaced record",
        "differs",
        "no committed record",
    ]
    assert found["Acrobot-cont/pps-s0"].line() == (
        "Acrobot-cont/pps-s0: as recorded (coverage 12.50 %, 7 episodes, 8 tree nodes; "
        "the record was made on a CPU not recorded)"
    )
    replaced = found["Acrobot-cont/pps-s1"].line()
    assert "; the record: coverage 11.00 %, 7 episodes" in replaced
    assert replaced.endswith(
        "another kind of CPU: " + f"{this.get('cpu_model') or 'unnamed'}"
        ", with avx_made_up, which this one lacks)"
    )
    assert found["Acrobot-cont/pps-s2"].line().endswith("made on this kind of CPU)")
    assert found["Acrobot-cont/pps-s2"].recorded == {**MADE, "episodes": 6}
    assert set(OUTCOME_KEYS) == set(MADE)  # wall time and host are not what a cell made


def test_the_command_prints_a_line_per_cell_and_counts(tmp_path: Path, capsys) -> None:
    scratch, committed = tmp_path / "scratch", tmp_path / "committed"
    _record(scratch, "pps-s0", **MADE)
    _record(scratch, "pps-s1", **MADE)
    _record(committed, "pps-s0", **MADE)
    assert main([str(scratch), "--committed", str(committed)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[-1] == "2 cells: 1 as recorded, 1 no committed record"
    assert (
        lines[1]
        == "Acrobot-cont/pps-s1: no committed record (coverage 12.50 %, 7 episodes, 8 tree nodes)"
    )


def test_an_out_dir_without_collect_records_is_one_line_and_status_2(tmp_path: Path) -> None:
    done = run_module("baselines.compare_records", [str(tmp_path)], tmp_path / "minari")
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.strip().splitlines() == [
        f"python -m baselines.compare_records: error: {tmp_path} holds no collect records "
        "(cells/collect/<env>/<cell>.json); give the --out-dir of a "
        "`baselines.reproduce --stage collect` run"
    ]


def test_a_record_that_is_not_json_is_named_in_one_line_and_status_2(tmp_path: Path) -> None:
    scratch, committed = tmp_path / "scratch", tmp_path / "committed"
    _record(scratch, "pps-s0", **MADE)
    broken = committed / "cells" / "collect" / "Acrobot-cont" / "pps-s0.json"
    broken.parent.mkdir(parents=True)
    broken.write_text('{"steps": 100, "episo')  # cut off mid-write
    args = [str(scratch), "--committed", str(committed)]
    done = run_module("baselines.compare_records", args, tmp_path / "minari")
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.strip().splitlines() == [
        f"python -m baselines.compare_records: error: {broken} is not a collect record "
        "(a JSON object); rerun its cell or restore the file from git"
    ]


def test_two_collections_on_this_machine_are_as_recorded(tmp_path: Path) -> None:
    """The real thing: the smoke preset's collect cell twice, in two Minari roots."""
    outs = []
    for name in ("first", "second"):
        out = tmp_path / name
        done = run_module(
            "baselines.reproduce",
            [
                "--preset",
                "smoke",
                "--stage",
                "collect",
                "--collectors",
                "pps",
                "--out-dir",
                str(out),
                "--workers",
                "1",
                "--no-figures",
            ],
            tmp_path / f"minari-{name}",
            timeout=600,
        )
        assert done.returncode == 0, done.stderr
        outs.append(out)
    found = compare(outs[1], outs[0])
    assert [c.verdict for c in found] == ["as recorded"] * len(found) and found
    assert all(c.line().endswith("the record was made on this kind of CPU)") for c in found)
    assert all(c.here["steps"] > 0 and c.here["coverage"] > 0 for c in found)


def _sb3_record(out: Path, name: str, curve: str, **fields: object) -> None:
    """A DDPG or SAC collect record and the online curve it names, as the grid writes them."""
    rel = f"curves/MountainCar-cont/{name}--direct.csv"
    (out / rel).parent.mkdir(parents=True, exist_ok=True)
    (out / rel).write_text(curve)
    _record(out, name, "MountainCar-cont", curve=rel, **fields)


def test_a_run_with_the_recorded_coverage_but_another_online_curve_differs(
    tmp_path: Path,
) -> None:
    """The car's seed-2 DDPG run came out at its record's coverage from another run.

    Its car never left the valley floor, so the same cells were visited; the online
    evaluations differed from the first one on. The coverage alone cannot tell.
    """
    scratch, committed = tmp_path / "scratch", tmp_path / "committed"
    made = {"steps": 100, "episodes": 2, "coverage": 2.08}
    head = "step,mean_return\n0,-0.2336755401749126\n"
    _sb3_record(committed, "ddpg-s2", head + "5000,-3.87e-06\n", **made)
    _sb3_record(scratch, "ddpg-s2", head + "5000,-0.00026\n", **made)
    _sb3_record(committed, "sac-s2", head + "5000,-0.1\n", **made)
    _sb3_record(scratch, "sac-s2", head + "5000,-0.1\n", **made)
    _sb3_record(committed, "sac-s3", head + "5000,-0.1\n", **made)
    _sb3_record(scratch, "sac-s3", head, **made)  # cut short
    found = {c.cell: c for c in compare(scratch, committed)}
    ddpg, sac = found["MountainCar-cont/ddpg-s2"], found["MountainCar-cont/sac-s2"]
    assert ddpg.verdict == "differs" and ddpg.curve == "its online curve otherwise from step 5000"
    assert ddpg.line() == (
        "MountainCar-cont/ddpg-s2: differs (coverage 2.08 %, 2 episodes, its online curve "
        "otherwise from step 5000; the record: coverage 2.08 %, 2 episodes; the record was "
        "made on a CPU not recorded)"
    )
    assert sac.verdict == "as recorded" and sac.curve == "the same online curve"
    assert found["MountainCar-cont/sac-s3"].curve == (
        "its online curve otherwise: 1 evaluation against the record's 2"
    )
    assert found["MountainCar-cont/sac-s3"].verdict == "differs"


def test_digests_are_compared_where_both_records_have_one(tmp_path: Path) -> None:
    """Two datasets of the same size, episodes and coverage can still be two datasets.

    Records made since 2026-12-25 carry their dataset's digest; one made before has none,
    and is compared by its outcomes alone.
    """
    scratch, committed = tmp_path / "scratch", tmp_path / "committed"
    for seed in range(4):
        _record(scratch, f"pps-s{seed}", **MADE, dataset_sha256="ab" * 32)
    _record(committed, "pps-s0", **MADE, dataset_sha256="ab" * 32)
    _record(committed, "pps-s1", **MADE, dataset_sha256="cd" * 32)
    _record(committed, "pps-s2", **MADE)  # made before digests were recorded
    _record(
        committed,
        "pps-s3",
        **{**MADE, "coverage": 11.0},
        replaced=[{**MADE, "dataset_sha256": "cd" * 32}],  # not this dataset either
    )
    found = {c.cell: c for c in compare(scratch, committed)}
    verdicts = [found[f"Acrobot-cont/pps-s{s}"].verdict for s in range(4)]
    assert verdicts == ["as recorded", "differs", "as recorded", "differs"]
    assert found["Acrobot-cont/pps-s1"].line() == (
        "Acrobot-cont/pps-s1: differs (coverage 12.50 %, 7 episodes, 8 tree nodes, another "
        "dataset digest; the record: coverage 12.50 %, 7 episodes, 8 tree nodes; the record "
        "was made on a CPU not recorded)"
    )
    assert found["Acrobot-cont/pps-s3"].digest == ""  # its coverage differs already
