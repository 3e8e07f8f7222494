"""Figures of the paper reproduction (``baselines.plots``): statistics, PNG files, CLI."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

from baselines.grid.outputs import COVERAGE_FIELDS, RETURNS_FIELDS
from baselines.plots import (
    coverage_figsize,
    few_seeds_label,
    learning_curves_figsize,
    legend_labels,
    main,
    plot_coverage_heatmap,
    plot_learning_curves,
    plot_tree,
    plot_trees,
    read_rows,
    split_wrapped,
    subsample_indices,
    summarise_coverage,
    summarise_curves,
    tree_figsize,
)
from tests.helpers import run_module

DPI = 40  # small images: fast to write and read back
ENVS = ("DoubleIntegrator", "Acrobot-cont")
DIRECT = ("DDPG", "SAC")
INDIRECT = ("SAC(D_DDPG)", "SAC(D_SAC)", "PPS")


def _write_csv(path: Path, fields: tuple[str, ...], rows: list[dict]) -> Path:
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)
    return path


def _steps(method: str, seed: int) -> list[int]:
    """Direct methods run to 1000 steps, indirect ones to 2000; seed 2 has its own grid."""
    end = 1000 if method in DIRECT else 2000
    every = 300 if seed == 2 else 500
    return sorted({*range(0, end + 1, every), end})


def _returns_rows() -> list[dict]:
    rng = np.random.default_rng(0)
    rows = []
    for env in ENVS:
        for method in DIRECT + INDIRECT:
            direct = method in DIRECT
            for seed in range(3):
                for step in _steps(method, seed):
                    returns = rng.normal(step / 100, 5, size=3)
                    rows.append(
                        {
                            "env": env,
                            "method": method,
                            "kind": "direct" if direct else "indirect",
                            "learner": "sb3-ddpg" if method == "DDPG" else "sb3-sac",
                            "dataset_collector": "" if direct else method[-5:-1].lower(),
                            "seed": seed,
                            "step": step,
                            "mean_return": repr(float(np.mean(returns))),
                            "returns": json.dumps(returns.tolist()),
                        }
                    )
    return rows


def _coverage_rows(dataset_ids: dict[str, str] | None = None) -> list[dict]:
    rng = np.random.default_rng(1)
    rows = []
    for env in ENVS:
        for collector in ("ddpg", "sac", "pps"):
            for seed in range(3):
                rows.append(
                    {
                        "env": env,
                        "collector": collector,
                        "seed": seed,
                        "steps": 300,
                        "coverage": repr(float(rng.uniform(0, 100))),
                        "episodes": 10,
                        "wall_s": 1.0,
                        "dataset_id": (dataset_ids or {}).get((env, collector, seed), ""),
                    }
                )
    return rows


@pytest.fixture
def returns_csv(tmp_path):
    return _write_csv(tmp_path / "returns.csv", RETURNS_FIELDS, _returns_rows())


@pytest.fixture
def coverage_csv(tmp_path):
    return _write_csv(tmp_path / "coverage.csv", COVERAGE_FIELDS, _coverage_rows())


def _check_png(path: Path, figsize: tuple[float, float], dpi: int = DPI) -> None:
    assert path.is_file() and path.stat().st_size > 0
    image = imread(path)
    height, width = image.shape[:2]
    assert abs(width - figsize[0] * dpi) <= 1 and abs(height - figsize[1] * dpi) <= 1
    assert image.std() > 0  # not a blank canvas


def test_summarise_curves_matches_numpy(returns_csv):
    rows = read_rows(returns_csv)
    for env in ENVS:
        curves = summarise_curves(rows, env=env)
        assert list(curves) == list(DIRECT + INDIRECT)  # the paper's order
        for method, (steps, med, q25, q75) in curves.items():
            table = {
                (int(r["seed"]), int(r["step"])): float(r["mean_return"])
                for r in rows
                if r["env"] == env and r["method"] == method
            }
            expected_steps = sorted({s for seed in range(3) for s in _steps(method, seed)})
            assert steps.tolist() == expected_steps
            for k, step in enumerate(expected_steps):
                at = np.array([table[(s, step)] for s in range(3) if (s, step) in table])
                assert med[k] == np.median(at)
                assert q25[k] == np.percentile(at, 25)
                assert q75[k] == np.percentile(at, 75)
            # a step only seed 2 has (300) uses that seed alone: the band collapses
            k300 = expected_steps.index(300)
            assert q25[k300] == med[k300] == q75[k300] == table[(2, 300)]


def test_summarise_curves_needs_one_env(returns_csv):
    with pytest.raises(ValueError, match="several envs"):
        summarise_curves(read_rows(returns_csv))


def test_summarise_curves_single_seed_and_duplicates():
    rows = [
        {"env": "E", "method": "PPS", "seed": 0, "step": 10, "mean_return": 1.0},
        {"env": "E", "method": "PPS", "seed": 0, "step": 10, "mean_return": 3.0},
        {"env": "E", "method": "PPS", "seed": 0, "step": 20, "mean_return": "nan"},
    ]
    steps, med, q25, q75 = summarise_curves(rows)["PPS"]
    assert steps.tolist() == [10] and med.tolist() == q25.tolist() == q75.tolist() == [2.0]


def test_summarise_coverage_matches_numpy(coverage_csv):
    rows = read_rows(coverage_csv)
    stats = summarise_coverage(rows)
    for env in ENVS:
        for collector in ("ddpg", "sac", "pps"):
            v = [
                float(r["coverage"]) for r in rows if (r["env"], r["collector"]) == (env, collector)
            ]
            assert stats[env][collector] == (
                np.median(v),
                np.percentile(v, 25),
                np.percentile(v, 75),
                3,
            )


def test_plot_learning_curves(returns_csv, tmp_path):
    out = plot_learning_curves(returns_csv, tmp_path / "a" / "curves.png", dpi=DPI)
    assert out == tmp_path / "a" / "curves.png"
    _check_png(out, learning_curves_figsize(2))


def test_plot_learning_curves_missing_methods_and_four_envs(tmp_path):
    rows = [r for r in _returns_rows() if r["method"] in ("PPS", "SAC") and r["seed"] == 0]
    rows += [{**r, "env": "PlanarArm"} for r in rows if r["env"] == "Acrobot-cont"]
    rows += [{**r, "env": "MountainCar-cont"} for r in rows if r["method"] == "PPS"]
    path = _write_csv(tmp_path / "r.csv", RETURNS_FIELDS, rows)
    _check_png(plot_learning_curves(path, tmp_path / "c.png", dpi=DPI, title="t"), (8.4, 7.4))


def test_learning_curves_draw_each_seed_of_a_two_seed_method(tmp_path, monkeypatch):
    """Two seeds: a line per seed and no band; three: the median line and the IQR band."""
    from matplotlib.axes import Axes

    nan = float("nan")  # DDPG's third seed has no returns: two seeds to draw
    curves = {
        "DDPG": [[0.0, 1.0], [10.0, 200.0], [nan, nan]],
        "PPS": [[0.0, 5.0], [1.0, 6.0], [2.0, 9.0]],
    }
    rows = [
        {"env": "DoubleIntegrator", "method": m, "kind": "direct" if m == "DDPG" else
         "indirect", "learner": "", "dataset_collector": "", "seed": seed, "step": step,
         "mean_return": value, "returns": ""}
        for m, by_seed in curves.items()
        for seed, values in enumerate(by_seed)
        for step, value in zip((0, 100), values, strict=True)
    ]  # fmt: skip
    lines, bands = [], []
    plot, fill = Axes.plot, Axes.fill_between

    def record_plot(self, x, y, *args, **kwargs):
        lines.append(list(y))
        return plot(self, x, y, *args, **kwargs)

    def record_fill(self, x, low, high, **kwargs):
        bands.append((list(low), list(high)))
        return fill(self, x, low, high, **kwargs)

    monkeypatch.setattr(Axes, "plot", record_plot)
    monkeypatch.setattr(Axes, "fill_between", record_fill)
    path = _write_csv(tmp_path / "r.csv", RETURNS_FIELDS, rows)
    plot_learning_curves(path, tmp_path / "c.png", dpi=DPI)
    assert lines == [[0.0, 1.0], [10.0, 200.0], [1.0, 6.0]]  # DDPG's two seeds, PPS's median
    assert bands == [([0.5, 5.5], [1.5, 7.5])]  # PPS only: np.percentile of three seeds


def test_learning_curves_mark_each_envs_reward_threshold(tmp_path, monkeypatch):
    """A horizontal line at the threshold the env registers; none for an env without one."""
    import gymnasium as gym
    from matplotlib.axes import Axes

    rows = [
        {"env": env, "method": "PPS", "kind": "indirect", "learner": "", "dataset_collector": "",
         "seed": 0, "step": step, "mean_return": 1.0, "returns": ""}
        for env in ("DoubleIntegrator", "Pendulum-v1")
        for step in (0, 100)
    ]  # fmt: skip
    drawn: list[float] = []
    axhline = Axes.axhline

    def record(self, y=0, *args, **kwargs):
        drawn.append(y)
        return axhline(self, y, *args, **kwargs)

    monkeypatch.setattr(Axes, "axhline", record)
    path = _write_csv(tmp_path / "r.csv", RETURNS_FIELDS, rows)
    plot_learning_curves(path, tmp_path / "c.png", dpi=DPI)
    assert drawn == [gym.spec("pps_explore/DoubleIntegrator-v0").reward_threshold] == [200.0]


def test_legend_labels_give_seed_counts_only_where_methods_differ():
    def rows(counts):  # {method: {env: n_seeds}}, two steps per seed
        return [
            {"env": env, "method": m, "seed": seed, "step": step, "mean_return": 1.0}
            for m, by_env in counts.items()
            for env, n in by_env.items()
            for seed in range(n)
            for step in (0, 100)
        ]

    same = rows({"DDPG": {"a": 3, "b": 3}, "PPS": {"a": 3, "b": 3}})
    assert legend_labels(same, ["DDPG", "PPS"]) == ["DDPG", "PPS (ours)"]
    mixed = rows({"DDPG": {"a": 1, "b": 1}, "PPS": {"a": 2, "b": 1}, "SAC": {"a": 2, "b": 2}})
    assert legend_labels(mixed, ["DDPG", "SAC", "PPS"]) == [
        "DDPG, 1 seed",
        "SAC, 2 seeds",
        "PPS (ours), 1-2 seeds",
    ]


def test_legend_labels_count_only_seeds_that_draw_a_curve():
    def row(method, seed, value):
        return {"env": "a", "method": method, "seed": seed, "step": 0, "mean_return": value}

    # PPS's third seed has only an empty and a NaN return: no curve, so no count
    rows = [row("DDPG", s, 1.0) for s in (0, 1)] + [row("PPS", s, 2.0) for s in (0, 1)]
    rows += [row("PPS", 2, ""), row("PPS", 2, "nan")]
    assert legend_labels(rows, ["DDPG", "PPS"]) == ["DDPG", "PPS (ours)"]
    rows.append(row("PPS", 3, "5.0"))
    assert legend_labels(rows, ["DDPG", "PPS"]) == ["DDPG, 2 seeds", "PPS (ours), 3 seeds"]


def test_plot_learning_curves_bad_input(tmp_path):
    with pytest.raises(FileNotFoundError):
        plot_learning_curves(tmp_path / "missing.csv", tmp_path / "x.png")
    bad = tmp_path / "bad.csv"
    bad.write_text("env,method\nA,PPS\n")
    with pytest.raises(ValueError, match="missing column"):
        plot_learning_curves(bad, tmp_path / "x.png")


def test_plot_coverage_heatmap(coverage_csv, tmp_path):
    out = plot_coverage_heatmap(coverage_csv, tmp_path / "cov.png", dpi=DPI)
    _check_png(out, coverage_figsize(2, 3, True))
    own = plot_coverage_heatmap(
        coverage_csv, tmp_path / "cov2.png", paper={"DoubleIntegrator": {"PPS": 90.0}}, dpi=DPI
    )
    _check_png(own, coverage_figsize(2, 3, True))
    alone = plot_coverage_heatmap(coverage_csv, tmp_path / "cov3.png", paper={}, dpi=DPI)
    _check_png(alone, coverage_figsize(2, 3, False))


def test_few_seeds_label():
    assert few_seeds_label([3.14159]) == "3.1 (1 seed)"
    assert few_seeds_label([5.0, 2.0], sep="\n") == "3.5\n(2 seeds: 2.0, 5.0)"
    assert few_seeds_label([1.0, 2.0, 3.0]) is None  # quartiles from here on


def test_coverage_heatmap_cells_show_seed_values_or_quartiles(tmp_path, monkeypatch):
    """Each cell's text: the one value, both values, or median and IQR of three or more."""
    from matplotlib.axes import Axes

    values = {"ddpg": [40.0], "sac": [10.0, 30.0], "pps": [50.0, 70.0, 60.0, 90.0]}
    rows = [
        {"env": "DoubleIntegrator", "collector": c, "seed": seed, "steps": 300,
         "coverage": repr(v), "episodes": 1, "wall_s": 1.0, "dataset_id": ""}
        for c, vs in values.items()
        for seed, v in enumerate(vs)
    ]  # fmt: skip
    texts: list[str] = []
    original = Axes.text

    def record(self, x, y, s, *args, **kwargs):
        texts.append(s)
        return original(self, x, y, s, *args, **kwargs)

    monkeypatch.setattr(Axes, "text", record)
    csv_path = _write_csv(tmp_path / "coverage.csv", COVERAGE_FIELDS, rows)
    plot_coverage_heatmap(csv_path, tmp_path / "cov.png", paper={}, dpi=DPI)
    q25, q75 = np.percentile(values["pps"], [25, 75])
    assert texts == [
        "40.0\n(1 seed)",
        "20.0\n(2 seeds: 10.0, 30.0)",
        f"65.0\n(IQR {q25:.1f}-{q75:.1f})",
    ]


def test_split_wrapped_cuts_at_the_wrap():
    low, high = (-math.pi, -10.0), (math.pi, 10.0)
    smooth = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [3.0, 3.0]])
    assert len(split_wrapped(smooth, low, high)) == 1
    crossing = np.array([[2.8, 0.0], [3.1, 1.0], [-3.1, 2.0], [-2.8, 3.0], [-2.5, 4.0]])
    pieces = split_wrapped(crossing, low, high)
    assert len(pieces) == 2
    np.testing.assert_array_equal(np.concatenate(pieces), crossing)
    assert [len(p) for p in pieces] == [2, 3]
    back = np.concatenate([crossing, [[2.9, 5.0]]])  # and back across
    assert len(split_wrapped(back, low, high)) == 3


def test_subsample_indices_deterministic():
    assert subsample_indices(5, 10).tolist() == [0, 1, 2, 3, 4]
    idx = subsample_indices(1000, 7)
    assert len(np.unique(idx)) == 7 and idx[0] == 0 and idx[-1] == 999
    assert idx.tolist() == subsample_indices(1000, 7).tolist()


@pytest.fixture(scope="module")
def tree_datasets(tmp_path_factory):
    """Two small PPS datasets (4-D Acrobot, 2-D double integrator) in a module-wide root."""
    from pps_explore import PlannerExplorer, make_env

    root = tmp_path_factory.mktemp("tree-minari")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MINARI_DATASETS_PATH", str(root))
        PlannerExplorer(make_env("Acrobot-cont")).collect(300, "plot/acrobot-v0")
        PlannerExplorer(make_env("DoubleIntegrator")).collect(300, "plot/di-v0")
    return root


@pytest.fixture
def tree_root(tree_datasets, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tree_datasets))
    return tree_datasets


def test_plot_tree_4d_and_2d(tree_root, tmp_path):
    acro = plot_tree("plot/acrobot-v0", tmp_path / "t" / "acro.png", dpi=DPI)
    _check_png(acro, tree_figsize(4))
    di = plot_tree("plot/di-v0", tmp_path / "di.png", dpi=DPI)
    _check_png(di, tree_figsize(1))
    few = plot_tree("plot/di-v0", tmp_path / "few.png", max_edges=5, dims=[(1, 0)], dpi=DPI)
    _check_png(few, tree_figsize(1))
    with pytest.raises(ValueError, match="bad state pair"):
        plot_tree("plot/di-v0", tmp_path / "bad.png", dims=[(0, 2)])
    with pytest.raises(FileNotFoundError):
        plot_tree("plot/none-v0", tmp_path / "none.png")


def test_plot_trees_skips_missing_datasets(tree_root, tmp_path):
    ids = {
        ("Acrobot-cont", "pps", 0): "plot/acrobot-v0",
        ("DoubleIntegrator", "pps", 0): "plot/missing-v0",
        ("DoubleIntegrator", "pps", 1): "plot/di-v0",
    }
    path = _write_csv(tmp_path / "coverage.csv", COVERAGE_FIELDS, _coverage_rows(ids))
    written = plot_trees(path, tmp_path / "trees", dpi=DPI)
    assert written == [tmp_path / "trees" / "pps_tree_Acrobot-cont.png"]
    _check_png(written[0], tree_figsize(4))
    assert plot_trees(path, tmp_path / "trees1", seed=1, dpi=DPI) == [
        tmp_path / "trees1" / "pps_tree_DoubleIntegrator.png"
    ]
    assert plot_trees(path, tmp_path / "trees2", seed=2) == []


def test_cli(returns_csv, coverage_csv, tmp_path, capsys):
    out = tmp_path / "figs"
    argv = ["--returns", str(returns_csv), "--coverage", str(coverage_csv), "--out-dir", str(out)]
    assert main([*argv, "--dpi", str(DPI)]) == 0
    printed = capsys.readouterr().out.split()
    assert printed == [str(out / "learning_curves.png"), str(out / "coverage_heatmap.png")]
    with pytest.raises(SystemExit) as exc:
        main(["--returns", str(tmp_path / "nope.csv")])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no such file" in err
    with pytest.raises(SystemExit):
        main([])
    assert "nothing to plot" in capsys.readouterr().err


def test_cli_module_entry_point(tmp_path):
    proc = run_module("baselines.plots", ["--coverage", str(tmp_path / "no.csv")], tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        f"python -m baselines.plots: error: no such file: {tmp_path / 'no.csv'}"
    ]
