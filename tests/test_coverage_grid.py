import csv

from baselines import coverage_grid


def test_grid_is_resumable(tmp_path, capsys) -> None:
    out = tmp_path / "grid.csv"
    args = [
        "--envs",
        "DoubleIntegrator",
        "--horizons",
        "3",
        "--seeds",
        "0",
        "1",
        "--steps",
        "150",
        "--out",
        str(out),
    ]
    coverage_grid.main(args)
    first = list(csv.DictReader(out.open()))
    assert [(r["env"], r["horizon"], r["seed"], r["steps"]) for r in first] == [
        ("DoubleIntegrator", "3", "0", "150"),
        ("DoubleIntegrator", "3", "1", "150"),
    ]
    assert all(0 < float(r["coverage"]) <= 100 for r in first)
    capsys.readouterr()
    coverage_grid.main(args + ["--seeds", "0", "1", "2"])  # only seed 2 is new
    assert capsys.readouterr().err.count("skip (done)") == 2
    rows = list(csv.DictReader(out.open()))
    assert rows[:2] == first and [r["seed"] for r in rows] == ["0", "1", "2"]
    coverage_grid.main(["--summary", str(out)])
    assert "| DoubleIntegrator | 3 | hard | 150 | 3 |" in capsys.readouterr().out
