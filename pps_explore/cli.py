"""The ``pps-explore`` command: explore an env with AQR-RRT and write a Minari dataset.

``pps-explore --env Acrobot-cont --steps 1e5 [--seed S] [--dataset-id ID] [--horizon H]
[--sampler {uniform,reward-adaptive}] [--overwrite] [--resume] [--checkpoint-every SECONDS]``

SIGINT/SIGTERM save a checkpoint and exit (130/143); ``--resume`` continues it.
"""

from __future__ import annotations

import argparse
import errno
import math
import sys
import time
import warnings
from collections.abc import Callable
from typing import Any, NoReturn

MAX_STEPS = 10**9
"""Largest ``--steps`` accepted (a larger request is almost surely a typo)."""
SAMPLER_CHOICES = ("uniform", "reward-adaptive")
"""``--sampler`` values: :data:`pps_explore.planning.config.SAMPLERS` (a test keeps them
equal; importing it here would import the planner before the signal handlers are set)."""


class OneLineParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one line (no usage block)."""

    def error(self, message: str) -> NoReturn:
        """Print ``prog: error: message`` and exit with status 2."""
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def parse_count(text: str, what: str = "steps", examples: str = "1e5 or 100000") -> int:
    """Parse a count such as ``1e5``, ``100000`` or ``100_000``.

    Args:
        text: The command-line value.
        what: What is counted, for the error message (``""`` for nothing).
        examples: Values named in the error message (``""`` for none), e.g. not
            ``1e5`` for a number of workers.

    Raises:
        argparse.ArgumentTypeError: Unless the value is a whole number in ``[1, 10^9]``.
    """
    of = f" of {what}" if what else ""
    such_as = f" such as {examples}" if examples else ""
    try:
        value = float(text.replace("_", ""))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a whole number{of}{such_as}, got {text!r}"
        ) from None
    if not math.isfinite(value) or value != int(value) or value < 1:
        raise argparse.ArgumentTypeError(
            f"expected a positive whole number{of}{such_as}, got {text!r}"
        )
    if value > MAX_STEPS:
        raise argparse.ArgumentTypeError(
            f"{text}{' ' + what if what else ''} is more than the limit of 1e9"
        )
    return int(value)


def _positive_int(upper: int) -> Callable[[str], int]:
    """An ``argparse`` type for an integer in ``[1, upper]``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected an integer in [1, {upper}], got {text!r}"
            ) from None
        if not 1 <= value <= upper:
            raise argparse.ArgumentTypeError(f"expected an integer in [1, {upper}], got {value}")
        return value

    return parse


def positive_float(text: str) -> float:
    """An ``argparse`` type for a finite number > 0.

    Its errors do not name the option: ``argparse`` puts ``argument --x:`` before them.
    """
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def non_negative_float(text: str) -> float:
    """A finite number >= 0: a period where 0 means never, a tolerance (``argparse`` type)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text!r}") from None
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"expected a finite number >= 0, got {text!r}")
    return value


def non_negative_int(text: str) -> int:
    """An integer >= 0, e.g. a seed (``argparse`` type)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {value}")
    return value


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``pps-explore``."""
    from pps_explore import __version__

    parser = OneLineParser(
        prog="pps-explore",
        description="Explore a Gymnasium env with the AQR-RRT planner (Planning for Policy "
        "Search) and write every transition into a Minari dataset.",
        epilog="To check a dataset: pps-explore validate DATASET_ID replays every stored "
        "transition on the real env (see pps-explore validate --help).",
    )
    parser.add_argument("--version", action="version", version=f"pps-explore {__version__}")
    parser.add_argument(
        "--env",
        required=True,
        help="alias (DoubleIntegrator, PlanarArm, Acrobot-cont, MountainCar-cont) or a "
        "registered Gymnasium id whose env meets the linearizable-env contract or has an "
        "adapter (MuJoCo: InvertedPendulum-v5, Reacher-v5)",
    )
    parser.add_argument("--steps", required=True, type=parse_count, help="transitions, e.g. 1e5")
    parser.add_argument(
        "--seed", type=non_negative_int, default=0, help="seed of the run (default 0)"
    )
    parser.add_argument(
        "--dataset-id", help="Minari dataset id (default pps/<env>/aqr-rrt-v0)", default=None
    )
    parser.add_argument(
        "--horizon",
        type=_positive_int(1000),
        default=None,
        help="MPC steps per tree extension (default: tuned per env)",
    )
    parser.add_argument(
        "--sampler",
        choices=SAMPLER_CHOICES,
        default=None,
        help="target sampler: uniform (the paper's, default) or reward-adaptive (half the "
        "targets near the best-rewarded states found so far)",
    )
    parser.add_argument(
        "--overwrite", action="store_true", help="replace an existing dataset with the same id"
    )
    parser.add_argument(
        "--resume",
        action="store_true",
        help="continue the interrupted run of this dataset from its checkpoint (same env, "
        "seed and options; the result equals an uninterrupted run)",
    )
    parser.add_argument(
        "--checkpoint-every",
        type=positive_float,
        default=None,
        metavar="SECONDS",
        help="also save the checkpoint every SECONDS of exploration (SIGINT/SIGTERM always "
        "save one)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def _fail(message: str, code: int = 2) -> NoReturn:
    print(f"pps-explore: error: {message}", file=sys.stderr)
    raise SystemExit(code)


def validate_main(argv: list[str]) -> None:
    """``pps-explore validate DATASET_ID``: replay every stored transition and check it."""
    parser = OneLineParser(
        prog="pps-explore validate",
        description="Recover a dataset's env, replay every stored transition "
        "(set_state + step) and check (reward, next observation, terminated) and the "
        "Minari structure. Exits 1 and lists what differs if anything does.",
    )
    parser.add_argument("dataset_id", help="Minari dataset id, e.g. pps/acrobot-cont/aqr-rrt-v0")
    exactness = parser.add_mutually_exclusive_group()
    exactness.add_argument(
        "--tolerance",
        type=non_negative_float,
        default=None,
        help="relative and absolute tolerance of observations, states and rewards "
        "(default: bit for bit where the dataset says it was made on this kind of machine, "
        "1e-9 where it was made on another or does not say)",
    )
    exactness.add_argument(
        "--exact",
        action="store_const",
        const=0.0,
        dest="tolerance",
        help="insist on bit-for-bit equality (--tolerance 0)",
    )
    args = parser.parse_args(argv)

    import minari

    from pps_explore.data.validate import validate_dataset
    from pps_explore.data.writer import dataset_exists, validate_dataset_id

    try:
        validate_dataset_id(args.dataset_id)
    except ValueError as exc:
        _fail(str(exc))
    try:
        if not dataset_exists(args.dataset_id):
            _fail(
                f"dataset {args.dataset_id!r} not found in the Minari root "
                "(MINARI_DATASETS_PATH); list them with: minari list local"
            )
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            report = validate_dataset(
                minari.load_dataset(args.dataset_id), tolerance=args.tolerance
            )
    except (OSError, ValueError, TypeError) as exc:
        _fail(f"cannot validate {args.dataset_id!r}: {str(exc).splitlines()[0]}")
    how = _replay_how(report, chosen=args.tolerance is not None)
    if report.ok:
        print(
            f"ok: {args.dataset_id}: {report.transitions} transitions in {report.episodes} "
            f"episodes replay {how}"
        )
        return
    for line in report.problems:
        print(f"{args.dataset_id}: {line}", file=sys.stderr)
    print(f"{args.dataset_id}: checked to replay {how}", file=sys.stderr)
    raise SystemExit(1)


def _replay_how(report: Any, *, chosen: bool) -> str:
    """How the replay was compared, and why, for ``validate``'s last line."""
    if report.tolerance == 0:
        how = "exactly"
    elif report.largest_difference == 0:
        how = f"to within {report.tolerance:g} (in fact bit for bit)"
    else:
        how = f"to within {report.tolerance:g} (largest difference {report.largest_difference:.2g})"
    if report.machine_differences is None:
        where = "the dataset does not record the machine it was made on"
    elif report.machine_differences:
        where = "it was made on another kind of machine: " + ", ".join(report.machine_differences)
    else:
        return how
    if chosen:
        return f"{how}; {where}"
    return f"{how}, not bit for bit: {where} (--exact to insist)"


def main(argv: list[str] | None = None) -> None:
    """Run the command (``pps-explore validate ...`` dispatches to :func:`validate_main`)."""
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "validate":
        validate_main(argv[1:])
        return
    args = build_parser().parse_args(argv)
    # From here on SIGINT/SIGTERM only set a flag, polled at safe points: before
    # exploring (nothing written yet) and after every extension (checkpoint saved).
    # A second signal stops at once.
    from pps_explore.interrupts import DeferredSignals

    with DeferredSignals(exit_on_second="pps-explore") as signals:
        _explore(args, time.perf_counter(), signals)


def _make_env(env_id: str) -> Any:
    """``gymnasium.make(env_id)``; a missing simulator becomes a one-line install hint."""
    import gymnasium as gym

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return gym.make(env_id)
    except (ImportError, gym.error.DependencyNotInstalled) as exc:
        entry = str(gym.spec(env_id).entry_point)
        hint = (
            "pip install 'pps-explore[mujoco]'"
            if "mujoco" in entry
            else f"install what {entry.split(':')[0]} imports"
        )
        missing = getattr(exc, "name", None) or str(exc).splitlines()[0]
        raise ValueError(
            f"env {env_id} needs a package that is not installed ({missing}): {hint}"
        ) from None


def _warn_if_resumed_elsewhere(machines: list[dict[str, Any]]) -> None:
    """One line on stderr when no part of the run so far ran on this kind of machine."""
    from pps_explore.provenance import machine_differences, machine_info

    here = machine_info()
    found = [machine_differences(m, here, planning=True) for m in machines]
    if found and all(found):
        print(
            "pps-explore: warning: the checkpoint was made on another kind of machine ("
            + ", ".join(found[-1])
            + "); the dataset will not be bit for bit an uninterrupted run's on either, "
            "and records both (explored_on_machines)",
            file=sys.stderr,
        )


def _explore(args: argparse.Namespace, started: float, signals: Any) -> None:
    """The command after its arguments were parsed."""
    import gymnasium as gym
    from tqdm import tqdm

    from pps_explore.checkpoint import ExplorationInterrupted, checkpoint_path, load_checkpoint
    from pps_explore.data.writer import check_free_space, check_new_dataset_id, dataset_path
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
        if args.sampler is not None:
            overrides["sampler"] = args.sampler
        config = default_config(env_id, **overrides)
        env = _make_env(env_id)
        explorer = PlannerExplorer(env, config)
        checkpoint = checkpoint_path(dataset_id)
        if args.resume:
            saved = load_checkpoint(checkpoint)
            saved.check_matches(env_id=env_id, config_json=config.to_json(), n_steps=args.steps)
            _warn_if_resumed_elsewhere(saved.header.get("machines", []))
        elif checkpoint.exists() and not args.overwrite:
            raise FileExistsError(
                f"an interrupted run of {dataset_id!r} left a checkpoint at {checkpoint}: "
                "pass --resume to continue it, or --overwrite to start afresh"
            )
        check_free_space(explorer.estimated_dataset_bytes(args.steps))
    except FileNotFoundError as exc:
        _fail(f"{exc}; run without --resume to start a new run")
    except FileExistsError as exc:
        _fail(str(exc))
    except OSError as exc:  # e.g. a Minari root that cannot be created or written
        if exc.errno == errno.ENOSPC:
            _fail(exc.strerror)
        _fail(
            f"cannot use the Minari dataset root ({exc.strerror or exc}: {exc.filename}); "
            "set MINARI_DATASETS_PATH to a writable directory"
        )
    except (ValueError, TypeError, gym.error.Error) as exc:
        _fail(str(exc).splitlines()[0] if str(exc) else type(exc).__name__)

    if signals.received is not None:
        _fail("interrupted before exploring; nothing was written", 128 + signals.received)
    bar = tqdm(
        total=args.steps,
        initial=saved.steps_done if args.resume else 0,
        unit="step",
        unit_scale=True,
        disable=args.no_progress,
        dynamic_ncols=True,
        desc=env_id,
    )

    def progress(ext) -> None:
        bar.update(explorer.stats.transitions - bar.n)
        bar.set_postfix(nodes=explorer.tree_size, refresh=False)

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # Minari's reminders about optional metadata
            dataset = explorer.collect(
                args.steps,
                dataset_id,
                overwrite=args.overwrite,
                progress=progress,
                checkpoint=checkpoint,
                resume=args.resume,
                checkpoint_every=args.checkpoint_every,
            )
    except ExplorationInterrupted as exc:
        bar.close()
        _fail(f"interrupted: {exc}", exc.exit_code)
    except KeyboardInterrupt:
        bar.close()
        _fail("interrupted; no dataset was written", 130)
    except OSError as exc:
        bar.close()
        if exc.errno == errno.ENOSPC:
            _fail(exc.strerror, 1)
        _fail(f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}", 1)
    except (ValueError, RuntimeError) as exc:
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
        f"wall time     {elapsed:.1f} s (planning and env steps {explorer.wall_time:.1f} s"
        + (f", resumed at {saved.steps_done} steps)" if args.resume else ")"),
        'load it with  python -c "import minari; '
        f"ds = minari.load_dataset('{dataset_id}'); print(ds)\"",
    ]
    print("\n".join(lines))


if __name__ == "__main__":
    main()
