r"""Whether this machine makes the datasets the committed collect records describe.

Collection is deterministic on one kind of CPU, but on another the Acrobot's PPS
datasets can come out otherwise (docs/getting-started.md). To find out what this machine
makes, run the collect cells into a scratch out dir and Minari root, then compare their
records with the committed ones::

    MINARI_DATASETS_PATH=/tmp/check_minari .venv/bin/python -m baselines.reproduce \
        --preset paper --stage collect --collectors pps --envs Acrobot-cont \
        --out-dir /tmp/check --workers 1 --no-figures
    .venv/bin/python -m baselines.compare_records /tmp/check

Each cell gets one line: ``as recorded`` (the same steps, episodes, coverage and tree
size, the same dataset digest where both records have one, and for a DDPG or SAC cell
the same online learning curve, line by line: a coverage can come out the same from
another run), ``as a replaced record`` (what an
earlier record of the cell said, which its ``replaced`` list keeps: the machine that
made that one made this dataset), ``differs``, or ``no committed record``. Each line
names the CPU the committed record says it ran on (``host``; records made before
2026-12-18 do not say), told against this one.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from baselines.atomic import read_json
from baselines.cli_common import OneLineParser, fail
from baselines.grid.workers import DIGEST_KEY, REPLACED_KEYS, TIMING_KEYS
from pps_explore.provenance import host_info

__all__ = ["OUTCOME_KEYS", "Comparison", "compare", "main"]

PROG = "python -m baselines.compare_records"

OUTCOME_KEYS = tuple(k for k in REPLACED_KEYS if k not in (*TIMING_KEYS, DIGEST_KEY))
"""What a collect record says of the dataset it made (not of how long it took, or where),
its digest aside: records made before 2026-12-25 have none, and two records' digests are
compared only where both have one."""

DEFAULT_COMMITTED = Path(__file__).resolve().parent / "results" / "paper"


@dataclass(frozen=True)
class Comparison:
    """One collect cell of a scratch out dir against its committed record."""

    cell: str
    """``<env>/<collector>-s<seed>``, the record's path under ``cells/collect/``."""
    verdict: str
    """``as recorded``, ``as a replaced record``, ``differs`` or ``no committed record``."""
    here: dict[str, Any]
    """The scratch record's :data:`OUTCOME_KEYS`."""
    recorded: dict[str, Any]
    """The committed record's :data:`OUTCOME_KEYS` (``{}`` where there is none)."""
    recorded_host: str
    """The CPU the committed record ran on, as its ``host`` says against this one (``a CPU
    not recorded`` where it has none; ``""`` where there is no committed record)."""
    curve: str = ""
    """What the online learning curves of a DDPG or SAC cell, the scratch run's and the
    committed one's, say: ``the same online curve``, ``its online curve otherwise from step
    N`` (the first evaluation that differs), or ``""`` where there are not two to compare."""
    digest: str = ""
    """``another dataset digest`` where both records have a
    :data:`~baselines.grid.workers.DIGEST_KEY` and the two differ, else ``""``."""

    def line(self) -> str:
        """The cell's line of the report."""
        text = f"{self.cell}: {self.verdict} ({_outcome(self.here)}"
        if self.curve:
            text += f", {self.curve}"
        if self.digest:
            text += f", {self.digest}"
        if self.verdict != "as recorded" and self.recorded:
            text += f"; the record: {_outcome(self.recorded)}"
        if self.recorded:
            text += f"; the record was made on {self.recorded_host}"
        return text + ")"


def _outcome(values: Mapping[str, Any]) -> str:
    parts = []
    if values.get("coverage") is not None:
        parts.append(f"coverage {values['coverage']:.2f} %")
    if values.get("episodes") is not None:
        parts.append(f"{values['episodes']:,} episodes")
    if values.get("tree_nodes") is not None:
        parts.append(f"{values['tree_nodes']:,} tree nodes")
    return ", ".join(parts) or "no outcome recorded"


def _host(record: Mapping[str, Any], here: Mapping[str, Any]) -> str:
    """The CPU a record names (its ``host``), told against this one (``here``)."""
    host = record.get("host")
    if not isinstance(host, Mapping):
        return "a CPU not recorded"
    if dict(host) == dict(here):  # the rule of --describe's `on this host` line
        return "this kind of CPU"
    theirs, ours = set(host.get("cpu_vector_flags") or []), set(here.get("cpu_vector_flags", []))
    text = f"another kind of CPU: {host.get('cpu_model') or 'unnamed'}"
    if host.get("cpu_model") != here.get("cpu_model"):
        text += f" (this one: {here.get('cpu_model') or 'unnamed'})"
    if theirs - ours:
        text += f", with {', '.join(sorted(theirs - ours))}, which this one lacks"
    if ours - theirs:
        text += f", without {', '.join(sorted(ours - theirs))}"
    return text


def _outcomes(record: Mapping[str, Any]) -> dict[str, Any]:
    return {k: record[k] for k in OUTCOME_KEYS if k in record}


def _same_dataset(ours: Mapping[str, Any], theirs: Mapping[str, Any]) -> bool:
    """Whether two records' outcomes agree, and their digests where both have one."""
    a, b = ours.get(DIGEST_KEY), theirs.get(DIGEST_KEY)
    return _outcomes(ours) == _outcomes(theirs) and (a is None or b is None or a == b)


def _record(path: Path) -> dict[str, Any]:
    """The collect record in ``path``; ValueError naming the file if it is not one."""
    record = read_json(path)
    if not isinstance(record, dict):
        raise ValueError(
            f"{path} is not a collect record (a JSON object); "
            "rerun its cell or restore the file from git"
        )
    return record


_SAME_CURVE = "the same online curve"
""":attr:`Comparison.curve` where the two online curves are the same, line by line."""


def _curve_rows(out: Path, record: Mapping[str, Any]) -> list[str] | None:
    """The lines of the online curve a collect record names, or None if it has none."""
    name = record.get("curve")
    if not isinstance(name, str) or not name:
        return None  # a PPS cell: no online learning
    path = out / name
    return path.read_text().splitlines() if path.is_file() else None


def _curves(
    scratch: Path, ours: Mapping[str, Any], committed: Path, theirs: Mapping[str, Any]
) -> str:
    """:attr:`Comparison.curve` of a scratch record and a committed one, in their out dirs."""
    mine, recorded = _curve_rows(scratch, ours), _curve_rows(committed, theirs)
    if mine is None or recorded is None:
        return ""
    if mine == recorded:
        return _SAME_CURVE
    for row, (a, b) in enumerate(zip(mine, recorded, strict=False)):
        if a != b:
            where = f"step {a.split(',', 1)[0]}" if row else "its header"
            return f"its online curve otherwise from {where}"
    n = len(mine) - 1  # one is the other cut short
    counts = f"{n} evaluation{'' if n == 1 else 's'} against the record's {len(recorded) - 1}"
    return f"its online curve otherwise: {counts}"


def compare(scratch: Path, committed: Path = DEFAULT_COMMITTED) -> list[Comparison]:
    """Each collect record under ``scratch/cells/collect`` against ``committed``'s.

    Args:
        scratch: The out dir a ``baselines.reproduce --stage collect`` run wrote.
        committed: The out dir of the committed results (the paper preset's).

    Returns:
        One :class:`Comparison` per scratch record, sorted by cell.

    Raises:
        ValueError: ``scratch`` holds no collect record, or a record is not JSON.
    """
    paths = sorted((scratch / "cells" / "collect").glob("*/*.json"))
    if not paths:
        raise ValueError(
            f"{scratch} holds no collect records (cells/collect/<env>/<cell>.json); "
            "give the --out-dir of a `baselines.reproduce --stage collect` run"
        )
    this = host_info()
    found = []
    for path in paths:
        cell = f"{path.parent.name}/{path.stem}"
        made = _record(path)
        here = _outcomes(made)
        other = committed / "cells" / "collect" / path.parent.name / path.name
        if not other.is_file():
            found.append(Comparison(cell, "no committed record", here, {}, ""))
            continue
        record, curve, digest = _record(other), "", ""
        if _same_dataset(made, record):
            curve = _curves(scratch, made, committed, record)
            verdict = "as recorded" if curve in ("", _SAME_CURVE) else "differs"
        elif any(_same_dataset(made, r) for r in record.get("replaced", [])):
            verdict = "as a replaced record"  # the committed curve is not that record's
        else:
            verdict = "differs"
            if here == _outcomes(record):  # so their digests differ
                digest = "another dataset digest"
        found.append(
            Comparison(cell, verdict, here, _outcomes(record), _host(record, this), curve, digest)
        )
    return found


def main(argv: Sequence[str] | None = None) -> int:
    """Print a line per cell and a summary; exit status 0 (2 on bad input)."""
    parser = OneLineParser(prog=PROG, description=__doc__.split("\n\n")[0])
    parser.add_argument("scratch", type=Path, help="the out dir of the collect run to check")
    parser.add_argument(
        "--committed",
        type=Path,
        default=DEFAULT_COMMITTED,
        help="the out dir of the records to compare with (default: the paper preset's)",
    )
    args = parser.parse_args(argv)
    try:
        found = compare(args.scratch, args.committed)
    except ValueError as exc:
        fail(PROG, str(exc))
    for comparison in found:
        print(comparison.line())
    counts = Counter(c.verdict for c in found)
    print(f"{len(found)} cells: " + ", ".join(f"{n} {v}" for v, n in counts.items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
