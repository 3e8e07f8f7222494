"""The ``pps-explore`` command: explore an env with AQR-RRT and write a Minari dataset.

``pps-explore --env Acrobot-cont --steps 1e5 [--seed S] [--dataset-id ID] [--horizon H]
[--overwrite]``
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import warnings
from typing import NoReturn

MAX_STEPS = 10**9
"""Largest ``--steps`` accepted (a larger request is almost surely a typo)."""


class _Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one line (no usage block)."""

    def error(self, message: str) -> NoReturn:
        """Print ``prog: error: message`` and exit with status 2."""
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def parse_count(text: str) -> int:
    """Parse a step count such as ``1e5``, ``100000`` or ``100_000``.

    Raises:
        argparse.ArgumentTypeError: Unless the value is a whole number in ``[1, 10^9]``.
    """
    try:
        value = float(text.replace("_", ""))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a whole number of steps such as 1e5 or 100000, got {text!r}"
        ) from None
    if not math.isfinite(value) or value != int(value) or value < 1:
        raise argparse.ArgumentTypeError(
            f"expected a positive whole number of steps such as 1e5, got {text!r}"
        )
    if value > MAX_STEPS:
        raise argparse.ArgumentTypeError(f"{text} steps is more than the limit of 1e9")
    return int(value)


def _positive_int(name: str, upper: int):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be an integer, got {text!r}") from None
        if not 1 <= value <= upper:
            raise argparse.ArgumentTypeError(f"{name} must be in [1, {upper}], got {value}")
        return value

    return parse


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"seed must be an integer >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"seed must be an integer >= 0, got {value}")
    return value


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``pps-explore``."""
    parser = _Parser(
        prog="pps-explore",
        description="Explore a Gymnasium env with the AQR-RRT planner (Planning for Policy "
        "Search) and write every transition into a Minari dataset.",
    )
    parser.add_argument(
        "--env",
        required=True,
        help="alias (DoubleIntegrator, PlanarArm, Acrobot-cont, MountainCar-cont) or a "
        "registered Gymnasium id whose env meets the linearizable-env contract",
    )
    parser.add_argument("--steps", required=True, type=parse_count, help="transitions, e.g. 1e5")
    parser.add_argument("--seed", type=_seed, default=0, help="seed of the run (default 0)")
    parser.add_argument(
        "--dataset-id", help="Minari dataset id (default pps/<env>/aqr-rrt-v0)", default=None
    )
    parser.add_argument(
        "--horizon",
        type=_positive_int("horizon", 1000),
        default=None,
        help="MPC steps per tree extension (default: tuned per env)",
    )
    parser.add_argument(
        "--overwrite", action="store_true", help="replace an existing dataset with the same id"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def _fail(message: str, code: int = 2) -> NoReturn:
    print(f"pps-explore: error: {message}", file=sys.stderr)
    raise SystemExit(code)


def validate_main(argv: list[str]) -> None:
    """``pps-explore validate DATASET_ID``: replay every stored transition and check it."""
    parser = _Parser(
        prog="pps-explore validate",
        description="Recover a dataset's env, replay every stored transition "
        "(set_state + step) and check (reward, next observation, terminated) and the "
        "Minari structure. Exits 1 and lists what differs if anything does.",
    )
    parser.add_argument("dataset_id", help="Minari dataset id, e.g. pps/acrobot-cont/aqr-rrt-v0")
    args = parser.parse_args(argv)

    import minari

    from pps_explore.data.validate import validate_dataset
    from pps_explore.data.writer import dataset_exists

    try:
        if not dataset_exists(args.dataset_id):
            _fail(
                f"dataset {args.dataset_id!r} not found in the Minari root "
                "(MINARI_DATASETS_PATH); list them with: minari list local"
            )
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            report = validate_dataset(minari.load_dataset(args.dataset_id))
    except (OSError, ValueError, TypeError) as exc:
        _fail(f"cannot validate {args.dataset_id!r}: {str(exc).splitlines()[0]}")
    if report.ok:
        print(
            f"ok: {args.dataset_id}: {report.transitions} transitions in {report.episodes} "
            "episodes replay exactly"
        )
        return
    for line in report.problems:
        print(f"{args.dataset_id}: {line}", file=sys.stderr)
    raise SystemExit(1)


def main(argv: list[str] | None = None) -> None:
    """Run the command (``pps-explore validate ...`` dispatches to :func:`validate_main`)."""
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "validate":
        validate_main(argv[1:])
        return
    args = build_parser().parse_args(argv)
    started = time.perf_counter()

    import gymnasium as gym
    from tqdm import tqdm

    from pps_explore.data.writer import check_new_dataset_id, dataset_path
    from pps_explore.envs.registration import resolve_env_id
    from pps_explore.explorer import PlannerExplorer, default_dataset_id
    from pps_explore.planning.config import default_config

    try:
        env_id = resolve_env_id(args.env)
        dataset_id = args.dataset_id or default_dataset_id(env_id)
        check_new_dataset_id(dataset_id, args.overwrite)
        overrides = {"seed": args.seed}
        if args.horizon is not None:
            overrides["horizon"] = args.horizon
        config = default_config(env_id, **overrides)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            env = gym.make(env_id)
        explorer = PlannerExplorer(env, config)
    except FileExistsError as exc:
        _fail(str(exc))
    except OSError as exc:  # e.g. a Minari root that cannot be created or written
        _fail(
            f"cannot use the Minari dataset root ({exc.strerror or exc}: {exc.filename}); "
            "set MINARI_DATASETS_PATH to a writable directory"
        )
    except (ValueError, TypeError, gym.error.Error) as exc:
        _fail(str(exc).splitlines()[0] if str(exc) else type(exc).__name__)

    bar = tqdm(
        total=args.steps,
        unit="step",
        unit_scale=True,
        disable=args.no_progress,
        dynamic_ncols=True,
        desc=env_id,
    )

    def progress(ext) -> None:
        bar.update(ext.length)
        bar.set_postfix(nodes=explorer.tree_size, refresh=False)

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # Minari's reminders about optional metadata
            dataset = explorer.collect(
                args.steps, dataset_id, overwrite=args.overwrite, progress=progress
            )
    except KeyboardInterrupt:
        bar.close()
        _fail("interrupted; no dataset was written", 130)
    except (OSError, ValueError, RuntimeError) as exc:
        bar.close()
        _fail(f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}", 1)
    bar.close()
    elapsed = time.perf_counter() - started
    stats = explorer.stats
    path = dataset_path(dataset_id)
    lines = [
        f"dataset       {dataset_id}",
        f"path          {path}",
        f"transitions   {dataset.total_steps}",
        f"episodes      {dataset.total_episodes} (one per tree extension)",
        f"tree nodes    {explorer.tree_size}",
        f"QP failures   {stats.qp_failures} extensions ended early, {stats.empty_extensions} "
        "targets without a feasible first step",
        f"coverage      {explorer.last_coverage:.1f} % of state-space bins",
        f"wall time     {elapsed:.1f} s (planning and env steps {explorer.wall_time:.1f} s)",
        'load it with  python -c "import minari; '
        f"ds = minari.load_dataset('{dataset_id}'); print(ds)\"",
    ]
    print("\n".join(lines))


if __name__ == "__main__":
    main()
