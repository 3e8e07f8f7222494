"""What ``pps-explore`` does with bad input and with interrupts, as a user would see it.

Runs the command as a subprocess, the way a user types it, in a fresh temporary Minari
root, and writes a Markdown report:

1. every bad input tried: the exit status, the one line on stderr, and whether
   anything was left in the Minari root;
2. interrupt-and-resume trials: SIGINT or SIGTERM at a random step of a
   DoubleIntegrator run's exploration (read off its progress bar, so that the moment
   does not depend on how fast or busy the machine is), then the same command with
   ``--resume``; the resumed dataset's digest (SHA-256 over every array of every
   episode) is compared with an uninterrupted run's.

Usage::

    python -m baselines.reliability_report --trials 10 --out baselines/results/reliability.md
"""

from __future__ import annotations

import os
import platform
import random
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from baselines.cli_common import (
    OneLineParser,
    console_script,
    emit,
    non_negative_int,
    positive_int,
)

EXE = console_script()
RESUME_ENV, RESUME_STEPS = "DoubleIntegrator", 30_000
SMALL = ["--env", "DoubleIntegrator", "--steps", "200"]

# (what is wrong, arguments, preparation: None, "dataset", "checkpoint", "blocked-root")
BAD_INPUTS: list[tuple[str, list[str], str | None]] = [
    ("unknown env", ["--env", "Acrobat", "--steps", "100"], None),
    ("env without the contract", ["--env", "Pendulum-v1", "--steps", "100"], None),
    ("--env missing", ["--steps", "100"], None),
    ("steps not a number", ["--env", "Acrobot-cont", "--steps", "abc"], None),
    ("steps zero", ["--env", "Acrobot-cont", "--steps", "0"], None),
    ("steps negative", ["--env", "Acrobot-cont", "--steps", "-5"], None),
    ("steps fractional", ["--env", "Acrobot-cont", "--steps", "2.5"], None),
    ("steps absurd", ["--env", "Acrobot-cont", "--steps", "1e12"], None),
    ("steps NaN", ["--env", "Acrobot-cont", "--steps", "nan"], None),
    ("horizon zero", [*SMALL, "--horizon", "0"], None),
    ("horizon not a number", [*SMALL, "--horizon", "x"], None),
    ("seed negative", [*SMALL, "--seed", "-1"], None),
    ("dataset id malformed", [*SMALL, "--dataset-id", "no version"], None),
    ("dataset id without version", [*SMALL, "--dataset-id", "pps/di/run"], None),
    (
        "validate with a bad tolerance",
        ["validate", "pps/nothing/here-v0", "--tolerance", "-1"],
        None,
    ),
    ("checkpoint interval zero", [*SMALL, "--checkpoint-every", "0"], None),
    ("existing dataset id", SMALL, "dataset"),
    ("--resume without a checkpoint", [*SMALL, "--resume"], None),
    ("checkpoint left, --resume forgotten", SMALL, "checkpoint"),
    ("--resume with another seed", [*SMALL, "--seed", "7", "--resume"], "checkpoint"),
    (
        "--resume with fewer steps",
        ["--env", "DoubleIntegrator", "--steps", "5", "--resume"],
        "checkpoint",
    ),
    ("unusable dataset root", SMALL, "blocked-root"),
    (
        "disk too small (2 MB tmpfs root)",
        ["--env", "DoubleIntegrator", "--steps", "1e5"],
        "tiny-disk",
    ),
    ("validate a missing dataset", ["validate", "pps/nothing/here-v0"], None),
]


def _run(args: list[str], root: Path, **kwargs) -> subprocess.CompletedProcess:
    extra = [] if args and args[0] == "validate" else ["--no-progress"]
    return subprocess.run(
        [EXE, *args, *extra],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "MINARI_DATASETS_PATH": str(root)},
        **kwargs,
    )


def _interrupted_checkpoint(root: Path) -> None:
    """Leave a checkpoint of a DoubleIntegrator run of 200 steps (SIGINT mid-run)."""
    code = (
        "import os, signal\n"
        "from pps_explore import PlannerExplorer, make_env\n"
        "from pps_explore.checkpoint import ExplorationInterrupted\n"
        "e = PlannerExplorer(make_env('DoubleIntegrator'))\n"
        "def p(ext):\n"
        "    if e.stats.transitions == 50: os.kill(os.getpid(), signal.SIGINT)\n"
        "try: e.collect(200, 'pps/doubleintegrator/aqr-rrt-v0', progress=p, resume=False,"
        " checkpoint_every=1e9)\n"
        "except ExplorationInterrupted: pass\n"
    )
    env = {**os.environ, "MINARI_DATASETS_PATH": str(root)}
    subprocess.run([sys.executable, "-c", code], check=True, env=env)


def _contents(root: Path) -> list[str]:
    if not root.is_dir():
        return []
    return sorted(str(p.relative_to(root)) for p in root.rglob("*") if p.is_file())


def bad_input_rows() -> list[dict]:
    """Run every bad input; one row each."""
    rows = []
    for what, args, prep in BAD_INPUTS:
        with tempfile.TemporaryDirectory() as tmp:
            root = Path(tmp) / "minari"
            root.mkdir()
            if prep == "dataset":
                _run(SMALL, root).check_returncode()
            elif prep == "checkpoint":
                _interrupted_checkpoint(root)
            elif prep == "blocked-root":
                blocker = Path(tmp) / "file"
                blocker.write_text("not a directory")
                root = blocker / "root"
            elif prep == "tiny-disk":
                mount = ["mount", "-t", "tmpfs", "-o", "size=2M", "tmpfs", str(root)]
                if subprocess.run(mount, capture_output=True).returncode != 0:
                    continue  # needs root; tests/test_disk_full.py covers it without
            before = _contents(root)
            try:
                out = _run(args, root, cwd=tmp)
            finally:
                if prep == "tiny-disk":
                    after = _contents(root)
                    subprocess.run(["umount", str(root)], check=False)
                    before, root = [], None
            if root is None:
                written = after != []
            else:
                written = _contents(root) != before
            lines = out.stderr.strip().splitlines()
            rows.append(
                {
                    "what": what,
                    "command": "pps-explore " + " ".join(args),
                    "exit": out.returncode,
                    "lines": len(lines),
                    "message": lines[-1] if lines else "",
                    "traceback": "Traceback" in out.stderr,
                    "written": written,
                }
            )
    return rows


def _digest(root: Path, dataset_id: str) -> str:
    code = (
        "import minari\n"
        "from pps_explore.data import dataset_digest\n"
        f"print(dataset_digest(minari.load_dataset({dataset_id!r})))\n"
    )
    env = {**os.environ, "MINARI_DATASETS_PATH": str(root)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    out.check_returncode()
    return out.stdout.strip()


# tqdm's count with unit_scale, e.g. "12.3k/30.0k" (the desc holds no digit before "/")
_BAR_COUNT = re.compile(rb"(\d+(?:\.\d+)?)([kM]?)/\d")
_SCALE = {b"": 1, b"k": 1_000, b"M": 1_000_000}


def bar_count(text: bytes) -> int | None:
    """The step count of the last progress-bar update in ``text`` (None: no bar yet)."""
    found = _BAR_COUNT.findall(text)
    if not found:
        return None
    number, scale = found[-1]
    return round(float(number) * _SCALE[scale])


def _signal_at_step(
    proc: subprocess.Popen, target: int, signum: int, timeout: float = 300
) -> tuple[float, bytes]:
    """Signal ``proc`` once its progress bar shows ``target`` steps or more.

    A run that ends first is not signalled (its exit status 0 says so).

    Returns:
        ``(seconds from the start to the signal or the end, all of its stderr)``.
    """
    start = time.perf_counter()
    fd = proc.stderr.fileno()
    seen = b""
    while time.perf_counter() - start < timeout:
        chunk = os.read(fd, 65536)
        if not chunk:  # the run ended before the bar reached the target
            return time.perf_counter() - start, seen
        seen += chunk
        shown = bar_count(seen[-256:])
        if shown is not None and shown >= target:
            break
    proc.send_signal(signum)
    return time.perf_counter() - start, seen + proc.stderr.read()


def resume_rows(trials: int, seed: int) -> tuple[str, list[dict]]:
    """Interrupt ``trials`` runs at random steps and resume each; one row per trial."""
    rng = random.Random(seed)
    args = ["--env", RESUME_ENV, "--steps", str(RESUME_STEPS)]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        _run([*args, "--dataset-id", "rel/ref-v0"], root).check_returncode()
        reference = _digest(root, "rel/ref-v0")
        for i in range(trials):
            signum = rng.choice([signal.SIGINT, signal.SIGTERM])
            target = rng.randint(RESUME_STEPS // 50, RESUME_STEPS * 19 // 20)
            dataset_id = f"rel/res{i}-v0"
            proc = subprocess.Popen(  # with its progress bar, on stderr
                [EXE, *args, "--dataset-id", dataset_id],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
                env={**os.environ, "MINARI_DATASETS_PATH": str(root)},
            )
            delay, raw = _signal_at_step(proc, target, signum)
            proc.wait(timeout=300)
            err = raw.decode(errors="replace").strip()
            line = err.splitlines()[-1] if err else ""  # splitlines also splits at \r
            row = {
                "trial": i,
                "signal": signal.Signals(signum).name,
                "target": target,
                "delay_s": delay,
                "exit": proc.returncode,
                "saved_at": "",
                "outcome": "",
            }
            if proc.returncode == 0:
                row["outcome"] = "finished before the signal"
            elif "checkpoint saved" in line:
                row["saved_at"] = line.split(" at ", 1)[1].split(" steps", 1)[0]
                resumed = _run([*args, "--dataset-id", dataset_id, "--resume"], root)
                same = resumed.returncode == 0 and _digest(root, dataset_id) == reference
                row["outcome"] = "resumed, equal" if same else f"resumed, DIFFERENT ({line})"
            else:
                row["outcome"] = f"no checkpoint: {line}"
            rows.append(row)
    return reference, rows


def render(bad: list[dict], reference: str, resumes: list[dict], seconds: float) -> str:
    """The Markdown report."""
    out = [
        "# Reliability: bad input and interrupt/resume",
        "",
        "Made by `python -m baselines.reliability_report` "
        f"({time.strftime('%Y-%m-%d')}, {platform.machine()}, {os.cpu_count()} CPUs, "
        f"{seconds:.0f} s). Each command ran as a subprocess in a fresh Minari root.",
        "",
        "## Bad input",
        "",
        "| what is wrong | command | exit | stderr lines | the line | traceback | written |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in bad:
        out.append(
            f"| {r['what']} | `{r['command']}` | {r['exit']} | {r['lines']} | "
            f"{r['message'].replace('|', '/')} | {'yes' if r['traceback'] else 'no'} | "
            f"{'yes' if r['written'] else 'nothing'} |"
        )
    equal = sum(r["outcome"] == "resumed, equal" for r in resumes)
    saved = sum(bool(r["saved_at"]) for r in resumes)
    out += [
        "",
        "## Interrupt and resume",
        "",
        f"`pps-explore --env {RESUME_ENV} --steps {RESUME_STEPS}` got SIGINT or SIGTERM "
        "once its progress bar showed a random step of the exploration (drawn from 2 to 95 "
        "% of it), then the same command with `--resume` ran to the end. The resumed "
        f"dataset's SHA-256 over all arrays is compared with an uninterrupted run's "
        f"(`{reference[:16]}...`). {saved} of {len(resumes)} runs saved a checkpoint; "
        f"{equal} of {saved} resumed to an equal dataset.",
        "",
        "| trial | signal | at step | after (s) | exit | checkpoint at (steps) | outcome |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in resumes:
        out.append(
            f"| {r['trial']} | {r['signal']} | {r['target']} | {r['delay_s']:.1f} | "
            f"{r['exit']} | {r['saved_at']} | {r['outcome']} |"
        )
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> None:
    """Run the report."""
    parser = OneLineParser(prog="python -m baselines.reliability_report", description=__doc__)
    parser.add_argument("--trials", type=positive_int, default=10, help="resume trials")
    parser.add_argument(
        "--seed",
        type=non_negative_int,
        default=0,
        help="seed of the signals and the steps they land at",
    )
    parser.add_argument("--out", type=Path, default=None, help="Markdown file (default: print)")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    bad = bad_input_rows()
    reference, resumes = resume_rows(args.trials, args.seed)
    text = render(bad, reference, resumes, time.perf_counter() - start)
    emit(text, args.out)


if __name__ == "__main__":
    main()
