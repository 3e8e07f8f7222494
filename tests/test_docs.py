"""The documentation runs as written, names only what exists, and links resolve.

- Every fenced ``python`` block of README.md, docs/*.md and datasets/*.md is
  executed, one pytest case per block (id ``file:line``, the line of the opening
  fence). The blocks of one page run in order in one fresh interpreter (later blocks
  use the names of earlier ones, as for a reader who pastes them into one session),
  with an empty working directory and its own empty Minari root
  (``MINARI_DATASETS_PATH``). Tracebacks point at the Markdown file and line. Pages
  run ``WORKERS`` at a time, each with one OpenMP/BLAS thread.
- A block directly preceded by the line ``<!-- docs-test: skip -->`` (or
  ``<!-- docs-test: skip: why -->``) is not run. Keep that for blocks that need hours
  or a GPU, and say why next to it.
- A page that loads a paper-env dataset it does not make
  (``minari.load_dataset("pps/acrobot-cont/aqr-rrt-v0")`` after "run ``make run``")
  gets a small one (``PREBUILT_STEPS`` transitions, the default recipe otherwise),
  made once per session and copied into the page's Minari root.
- Paper-scale step counts in ``.collect(N)`` / ``.explore(N)`` (``N > MAX_STEPS``) run
  with ``SHRUNK_STEPS`` transitions, so that the whole test stays well under two
  minutes. The code path and the API are the ones the page shows; the dataset cards in
  datasets/ record the paper-scale runs.
- Every ``pps-explore`` command in a bash block or an inline code span uses only flags
  that ``pps-explore --help`` (``pps-explore validate --help``) lists, and so does
  every inline ``--flag`` span in a paragraph about ``pps-explore`` alone. Commands with a
  small ``--steps`` (at most ``MAX_STEPS``) are run, in order, in the page's own Minari
  root, and so is ``pps-explore validate ID`` of a dataset they made.
- Relative links, and their ``#anchors``, point at files and headings that exist.
- docs/api.md equals what ``python -m tests.gen_api`` generates now.
- Every results table a page quotes (:data:`QUOTED_TABLES`) equals, cell for cell, the
  committed ``baselines/results/<dir>/coverage.md`` or ``returns.md`` it comes from
  (bold aside), and where a table bolds, the bold cells of a row are its best medians;
  a "By seed" table leaves out no seed that has run.
"""

from __future__ import annotations

import csv
import json
import os
import re
import shlex
import shutil
import statistics
import subprocess
import sys
import textwrap
from collections.abc import Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from decimal import Decimal
from functools import cache
from pathlib import Path

import gymnasium
import pytest

import pps_explore  # noqa: F401  (registers the paper envs)
from tests import gen_api
from tests.helpers import EXE, REPO, subprocess_env

BIN = Path(sys.executable).parent

GENERATED = {"docs/api.md"}
"""Pages generated from the code: checked against the generator, not executed."""

SKIP_MARK = re.compile(r"^<!--\s*docs-test:\s*skip\b.*-->\s*$")
MAX_STEPS = 5_000
"""Largest step count a docs example or command runs with as written."""
SHRUNK_STEPS = 2_000
"""Step count that replaces a larger one in ``.collect(N)`` / ``.explore(N)``."""
PREBUILT_STEPS = 2_000
"""Transitions of a dataset made for a page that loads it without making it."""
FILE_TIMEOUT_S = 240
WORKERS = 2
"""Pages run at the same time (each in its own interpreter)."""


def doc_files() -> list[Path]:
    """README.md, docs/*.md and datasets/*.md, in a fixed order."""
    files = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
    return files + sorted((REPO / "datasets").glob("*.md"))


def rel(path: Path) -> str:
    return path.relative_to(REPO).as_posix()


@dataclass(frozen=True)
class Block:
    """One fenced code block."""

    file: str
    line: int
    """1-based line of the opening fence."""
    lang: str
    code: str
    skip: bool

    @property
    def label(self) -> str:
        return f"{self.file}:{self.line}"


_FENCE = re.compile(r"^(?P<indent>\s*)(?P<fence>`{3,}|~{3,})(?P<lang>[\w+-]*)\s*$")


def parse_blocks(path: Path, name: str | None = None) -> list[Block]:
    """The fenced code blocks of a Markdown file (indented ones, in lists, included).

    Args:
        path: The Markdown file.
        name: The file's name in the block labels (default: its path in the repository).
    """
    name = rel(path) if name is None else name
    lines = path.read_text(encoding="utf-8").splitlines()
    blocks: list[Block] = []
    i = 0
    while i < len(lines):
        match = _FENCE.match(lines[i])
        if not match:
            i += 1
            continue
        fence, indent = match["fence"], len(match["indent"])
        start, body = i, []
        i += 1
        while i < len(lines):
            close = _FENCE.match(lines[i])
            if close and close["fence"][0] == fence[0] and len(close["fence"]) >= len(fence):
                if not close["lang"]:
                    break
            body.append(lines[i][indent:] if lines[i][:indent].strip() == "" else lines[i])
            i += 1
        skip = start > 0 and bool(SKIP_MARK.match(lines[start - 1].strip()))
        blocks.append(Block(name, start + 1, match["lang"].lower(), "\n".join(body) + "\n", skip))
        i += 1
    return blocks


def written_pages() -> list[Path]:
    """The pages written by hand: ``doc_files()`` less the ``GENERATED`` ones."""
    return [path for path in doc_files() if rel(path) not in GENERATED]


def prose_lines(path: Path) -> Iterator[tuple[int, str | None]]:
    """A page's lines outside code fences, numbered from 1; ``(n, None)`` at each fence."""
    return _prose(path.read_text(encoding="utf-8").splitlines())


def _prose(lines: list[str]) -> Iterator[tuple[int, str | None]]:
    """:func:`prose_lines` of a page given as its lines."""
    in_fence = False
    for number, line in enumerate(lines, start=1):
        if _FENCE.match(line):
            in_fence = not in_fence
            yield number, None
        elif not in_fence:
            yield number, line


def python_blocks() -> list[Block]:
    return [b for path in written_pages() for b in parse_blocks(path) if b.lang in ("python", "py")]


# --------------------------------------------------------------------- python blocks

_BIG_COUNT = re.compile(r"(\.(?:collect|explore)\(\s*)(\d[\d_]*)")


def shrink(code: str) -> str:
    """Replace step counts above ``MAX_STEPS`` in ``.collect(N)`` / ``.explore(N)``."""

    def repl(match: re.Match[str]) -> str:
        count = int(match[2].replace("_", ""))
        return match[1] + (str(SHRUNK_STEPS) if count > MAX_STEPS else match[2])

    return _BIG_COUNT.sub(repl, code)


_LOADED = re.compile(r"""load_dataset\(\s*["']([^"']+)["']""")
_MADE = re.compile(r"""dataset_id\s*=\s*["']([^"']+)["']""")


def datasets_needed(blocks: list[Block]) -> list[str]:
    """Dataset ids the blocks load before (or without) making them."""
    made: set[str] = set()
    needed: list[str] = []
    for block in blocks:
        for line in block.code.splitlines():
            for dataset_id in _LOADED.findall(line):
                if dataset_id not in made and dataset_id not in needed:
                    needed.append(dataset_id)
            made.update(_MADE.findall(line))
    return needed


_DRIVER = textwrap.dedent(
    """
    import json, sys, time, traceback

    blocks = json.load(open(sys.argv[1], encoding="utf-8"))
    status = open(sys.argv[2], "a", encoding="utf-8")
    namespace = {"__name__": "__main__"}
    for block in blocks:
        start = time.perf_counter()
        try:
            source = "\\n" * block["line"] + block["code"]
            exec(compile(source, block["path"], "exec"), namespace)
        except BaseException:
            error = traceback.format_exc()
            status.write(json.dumps({"label": block["label"], "ok": False, "error": error}))
            status.write("\\n")
            status.flush()
            sys.exit(1)
        seconds = time.perf_counter() - start
        status.write(json.dumps({"label": block["label"], "ok": True, "seconds": seconds}))
        status.write("\\n")
        status.flush()
    """
)

_PREBUILD = textwrap.dedent(
    """
    import sys, warnings
    import gymnasium as gym
    from pps_explore import PAPER_ENV_IDS, PlannerExplorer, default_dataset_id

    warnings.simplefilter("ignore")
    # the cards' recipes: the paper envs and the MuJoCo envs of datasets/
    env_ids = [*PAPER_ENV_IDS, "InvertedPendulum-v5", "Reacher-v5"]
    by_id = {default_dataset_id(env_id): env_id for env_id in env_ids}
    steps = int(sys.argv[1])
    for dataset_id in sys.argv[2:]:
        if dataset_id not in by_id:
            sys.exit(f"no recipe for {dataset_id!r}: the docs test can make only {sorted(by_id)}")
        PlannerExplorer(gym.make(by_id[dataset_id])).collect(steps, dataset_id=dataset_id)
    """
)


def _env(root: Path) -> dict[str, str]:
    env = subprocess_env(root, PYTHONUNBUFFERED="1")
    # One thread per interpreter for torch (OpenMP) and BLAS: pages run side by side,
    # and oversubscribed OpenMP threads make torch's small updates many times slower.
    env.update(OMP_NUM_THREADS="1", MKL_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    env["PATH"] = f"{BIN}{os.pathsep}{env.get('PATH', '')}"
    env.pop("PYTHONPATH", None)
    return env


def prebuild(dataset_ids: list[str], root: Path) -> None:
    """Make small versions of the datasets a page loads but does not make, in ``root``."""
    if not dataset_ids:
        return
    out = subprocess.run(
        [sys.executable, "-c", _PREBUILD, str(PREBUILT_STEPS), *dataset_ids],
        capture_output=True,
        text=True,
        cwd=root,
        env=_env(root),
        timeout=FILE_TIMEOUT_S,
    )
    if out.returncode != 0:
        raise RuntimeError(f"making {dataset_ids} failed:\n{out.stderr[-4000:]}")


def copy_datasets(dataset_ids: list[str], source: Path, target: Path) -> None:
    """Copy datasets (and their namespace metadata) from one Minari root to another."""
    for dataset_id in dataset_ids:
        shutil.copytree(source / dataset_id, target / dataset_id)
        for parent in Path(dataset_id).parents:
            meta = source / parent / "namespace_metadata.json"
            if parent != Path(".") and meta.exists() and not (target / parent / meta.name).exists():
                shutil.copy2(meta, target / parent / meta.name)


def run_page(blocks: list[Block], work: Path, datasets: Path | None) -> dict[str, dict]:
    """Run one page's python blocks in one fresh interpreter; the result of each block.

    Args:
        blocks: The page's blocks to run, in order.
        work: An empty directory for the page (its Minari root, cwd and status file).
        datasets: Minari root holding the prebuilt datasets the page loads, if any.

    Returns:
        By block label: ``{"ok": True, "seconds": s}``, ``{"ok": False, "error": text}``
        or ``{"ok": None, "after": label}`` for a block not reached.
    """
    root, cwd = work / "minari", work / "cwd"
    root.mkdir()
    cwd.mkdir()
    if datasets is not None:
        copy_datasets(datasets_needed(blocks), datasets, root)
    payload = [
        {"label": b.label, "path": str(REPO / b.file), "line": b.line, "code": shrink(b.code)}
        for b in blocks
    ]
    (work / "blocks.json").write_text(json.dumps(payload), encoding="utf-8")
    status = work / "status.jsonl"
    try:
        out = subprocess.run(
            [sys.executable, "-c", _DRIVER, str(work / "blocks.json"), str(status)],
            capture_output=True,
            text=True,
            cwd=cwd,
            env=_env(root),
            timeout=FILE_TIMEOUT_S,
        )
        tail = (out.stdout + out.stderr)[-4000:]
    except subprocess.TimeoutExpired as exc:
        tail = f"timed out after {FILE_TIMEOUT_S} s\n{exc.stderr or ''}"[-4000:]
    results: dict[str, dict] = {}
    lines = status.read_text(encoding="utf-8").splitlines() if status.exists() else []
    for line in lines:
        record = json.loads(line)
        results[record["label"]] = record
    reason = None  # the block whose failure stopped the page
    for block in blocks:
        if block.label in results:
            if not results[block.label]["ok"]:
                reason = block.label
        elif reason is not None:
            results[block.label] = {"ok": None, "after": reason}
        else:  # the interpreter died (or timed out) inside this block
            results[block.label] = {"ok": False, "error": f"the process died:\n{tail}"}
            reason = block.label
    return results


@pytest.fixture(scope="session")
def page_results(request, tmp_path_factory) -> Iterator[dict[str, Future[dict[str, dict]]]]:
    """Start the selected pages, ``WORKERS`` at a time; a future of results per page.

    The small datasets that pages load without making them are built first (one
    interpreter for all), while the pages that need none already run.
    """
    selected = {
        item.callspec.params["block"].file
        for item in request.session.items
        if getattr(item, "originalname", None) == "test_python_block_runs"
        and not item.callspec.params["block"].skip
    }
    pages = {
        file: [b for b in python_blocks() if b.file == file and not b.skip]
        for file in sorted(selected)
    }
    needed = sorted({d for blocks in pages.values() for d in datasets_needed(blocks)})
    datasets = tmp_path_factory.mktemp("docs-prebuilt")
    pool = ThreadPoolExecutor(max_workers=WORKERS)
    built = pool.submit(prebuild, needed, datasets)  # first: it never waits on a page

    def job(file: str) -> dict[str, dict]:
        blocks = pages[file]
        source = None
        if datasets_needed(blocks):
            built.result()
            source = datasets
        return run_page(blocks, tmp_path_factory.mktemp("docs-page"), source)

    order = sorted(pages, key=lambda f: bool(datasets_needed(pages[f])))
    futures = {file: pool.submit(job, file) for file in order}
    yield futures
    pool.shutdown(wait=True, cancel_futures=True)


@pytest.mark.parametrize("block", python_blocks(), ids=lambda b: b.label)
def test_python_block_runs(block: Block, page_results) -> None:
    if block.skip:
        pytest.skip("marked <!-- docs-test: skip -->")
    result = page_results[block.file].result()[block.label]
    if result["ok"] is None:
        pytest.skip(f"not reached: {result['after']} failed first")
    assert result["ok"], f"{block.label} failed:\n{result['error']}"


# ----------------------------------------------------------------- the parser itself


def test_block_parser_finds_fences_markers_and_lines(tmp_path) -> None:
    page = tmp_path / "page.md"
    page.write_text(
        "# t\n\n```python\nx = 1\n```\n\n<!-- docs-test: skip: needs a GPU -->\n"
        "```python\nraise SystemExit(1)\n```\n\n- item\n\n  ```bash\n  echo hi\n  ```\n",
        encoding="utf-8",
    )
    blocks = parse_blocks(page, name="page.md")
    assert [(b.label, b.lang, b.code, b.skip) for b in blocks] == [
        ("page.md:3", "python", "x = 1\n", False),
        ("page.md:8", "python", "raise SystemExit(1)\n", True),
        ("page.md:14", "bash", "echo hi\n", False),
    ]
    assert shrink("e.collect(100_000, dataset_id='x')") == "e.collect(2000, dataset_id='x')"
    assert shrink("e.collect(3_000)") == "e.collect(3_000)"
    assert datasets_needed(
        [Block("p", 1, "python", "minari.load_dataset('a')\nc(1, dataset_id='b')\n", False)]
        + [Block("p", 5, "python", "minari.load_dataset('b')\n", False)]
    ) == ["a"]


# ---------------------------------------------------------------- pps-explore flags


@cache
def cli_flags(subcommand: str = "") -> frozenset[str]:
    """The ``--flags`` that ``pps-explore [subcommand] --help`` lists."""
    args = [EXE, *([subcommand] if subcommand else []), "--help"]
    out = subprocess.run(args, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    return frozenset(re.findall(r"(?<![\w-])--[a-z][a-z0-9-]*", out.stdout))


_COMMAND = re.compile(r"(?:^|[\s`(=])(?:\S*/)?pps-explore\s+(?P<args>[^`#|;&\n]*)")
_INLINE = re.compile(r"`([^`\n]+)`")
_FLAG = re.compile(r"(?<![\w-])--[a-z][a-z0-9-]*")


@dataclass(frozen=True)
class Command:
    file: str
    line: int
    args: tuple[str, ...]

    @property
    def subcommand(self) -> str:
        return "validate" if self.args[:1] == ("validate",) else ""


def pps_commands() -> list[Command]:
    """``pps-explore ...`` command lines in bash blocks and inline code spans."""
    commands: list[Command] = []
    for path in written_pages():
        for block in parse_blocks(path):
            if block.lang not in ("bash", "sh", "shell", "console", ""):
                continue
            for offset, line in enumerate(block.code.splitlines(), start=1):
                for match in _COMMAND.finditer(line):
                    args = tuple(shlex.split(match["args"], comments=True))
                    commands.append(Command(block.file, block.line + offset, args))
        for number, line in prose_lines(path):
            for span in _INLINE.findall(line or ""):
                for match in _COMMAND.finditer(" " + span):
                    args = tuple(shlex.split(match["args"], comments=True))
                    commands.append(Command(rel(path), number, args))
    return commands


def inline_flags() -> list[tuple[str, int, str]]:
    """Inline ``--flag`` spans in paragraphs that speak of ``pps-explore`` only.

    A paragraph (lines between blank lines, outside code fences) counts when it
    names ``pps-explore`` and no other command (``python -m``, ``baselines``,
    ``pytest``), so its flags are ``pps-explore``'s.
    """
    found: list[tuple[str, int, str]] = []
    for path in written_pages():
        paragraph: list[tuple[int, str]] = []
        for number, line in [*prose_lines(path), (0, "")]:  # a last blank ends the page
            if line is None:  # a code fence ends a paragraph
                paragraph = []
                continue
            if line.strip():
                paragraph.append((number, line))
                continue
            text = " ".join(t for _, t in paragraph)
            if "pps-explore" in text and not re.search(r"python -m|baselines|pytest", text):
                for n, t in paragraph:
                    for span in _INLINE.findall(t):
                        if span.startswith("--"):
                            found.append((rel(path), n, span.split()[0]))
            paragraph = []
    return found


def test_docs_name_only_existing_pps_explore_flags() -> None:
    commands = pps_commands()
    assert len(commands) >= 5, "the command finder found (almost) no pps-explore commands"
    stale = []
    for command in commands:
        known = cli_flags(command.subcommand) | {"--help"}
        for token in command.args:
            flag = token.split("=", 1)[0]
            if _FLAG.fullmatch(flag) and flag not in known:
                stale.append(f"{command.file}:{command.line}: pps-explore {flag}")
    for file, line, flag in inline_flags():
        if flag not in cli_flags() | cli_flags("validate"):
            stale.append(f"{file}:{line}: `{flag}` (in a paragraph about pps-explore)")
    assert not stale, "flags that `pps-explore --help` does not list:\n" + "\n".join(stale)


def _small(command: Command) -> bool:
    args = list(command.args)
    if "--steps" not in args or command.subcommand:
        return False
    value = args[args.index("--steps") + 1]
    try:
        return float(value.replace("_", "")) <= MAX_STEPS
    except ValueError:
        return False


def _small_command_pages() -> list[str]:
    return sorted({c.file for c in pps_commands() if _small(c)})


@pytest.mark.parametrize("file", _small_command_pages())
def test_small_pps_explore_commands_run(file: str, tmp_path) -> None:
    root = tmp_path / "minari"
    root.mkdir()
    made: set[str] = set()
    for command in (c for c in pps_commands() if c.file == file):
        args = list(command.args)
        if command.subcommand == "validate":
            if args[1] not in made:
                continue
        elif not _small(command):
            continue
        out = subprocess.run(
            [EXE, *args],
            capture_output=True,
            text=True,
            cwd=tmp_path,
            env=_env(root),
            timeout=FILE_TIMEOUT_S,
        )
        where = f"{command.file}:{command.line}: pps-explore {' '.join(args)}"
        assert out.returncode == 0, f"{where} failed:\n{out.stderr[-3000:]}"
        match = re.search(r"^dataset\s+(\S+)$", out.stdout, re.MULTILINE)
        if match:
            made.add(match[1])


# ------------------------------------------------------------------------ links

_LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")


def headings_slugs(path: Path) -> set[str]:
    """GitHub's anchors of a Markdown file's headings (``-1``, ``-2`` for repeats)."""
    slugs: set[str] = set()
    for _, line in prose_lines(path):
        match = re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line or "")
        if match:
            base = gen_api.slug(match[1])
            slug, n = base, 0
            while slug in slugs:
                n += 1
                slug = f"{base}-{n}"
            slugs.add(slug)
    return slugs


def test_relative_links_and_anchors_resolve() -> None:
    broken = []
    for path in doc_files():
        for number, line in prose_lines(path):
            for target in _LINK.findall(re.sub(r"`[^`]*`", "", line or "")):
                if re.match(r"^[a-z]+:", target):
                    continue  # http(s), mailto: not checked here
                file, _, anchor = target.partition("#")
                dest = (path.parent / file).resolve() if file else path
                where = f"{rel(path)}:{number}: {target}"
                if not dest.exists():
                    broken.append(f"{where} (no such file)")
                elif anchor and dest.suffix == ".md" and anchor not in headings_slugs(dest):
                    broken.append(f"{where} (no such heading)")
    assert not broken, "broken links:\n" + "\n".join(broken)


# ------------------------------------------------------------ quoted results tables


@dataclass(frozen=True)
class Quoted:
    """A results table a page copies: ``results/<results>/<table>`` under ``heading``.

    ``index``: which table of the section (0 the first); ``renames``: the page's column
    titles that differ from the table's (``{page title: table title}``); ``source_index``:
    which table of the results file (0 the summary, 1 its "By seed" table, 2 the by-seed
    counts of evaluations past the reward threshold of a ``returns.md``, then the table of
    PPS against each other method: 3 in a ``returns.md``, 2 in a ``coverage.md``). The
    page may leave columns out, never rows.
    """

    page: str
    heading: str
    index: int
    results: str
    table: str
    renames: tuple[tuple[str, str], ...] = ()
    source_index: int = 0


_Q2 = "### Q2: SAC on the"
"""The heading of docs/reproduction.md's Q2 section (of the paper preset)."""

QUOTED_TABLES = (
    Quoted("docs/reproduction.md", "### Q1: coverage", 0, "quick", "coverage.md"),
    Quoted("docs/reproduction.md", "### Q2: returns", 0, "quick", "returns.md"),
    Quoted("docs/reproduction.md", "## Paper preset", 0, "paper", "coverage.md"),
    Quoted("docs/reproduction.md", "## Paper preset", 1, "paper", "coverage.md", source_index=1),
    Quoted("docs/reproduction.md", _Q2, 0, "paper", "returns.md"),
    Quoted("docs/reproduction.md", _Q2, 1, "paper", "returns.md", source_index=1),
    Quoted("docs/reproduction.md", _Q2, 2, "paper", "returns.md", source_index=2),
    Quoted("docs/reproduction.md", "## Paper preset", 2, "paper", "coverage.md", source_index=2),
    Quoted("docs/reproduction.md", _Q2, 3, "paper", "returns.md", source_index=3),
    Quoted("docs/environments.md", "### MuJoCo results", 0, "mujoco", "coverage.md"),
    Quoted(
        "docs/environments.md",
        "### MuJoCo results",
        1,
        "mujoco",
        "returns.md",
        (("SAC (online)", "SAC"), ("SAC(D_PPS)", "PPS")),
    ),
    Quoted(
        "docs/planner.md",
        "### Measured against uniform sampling",
        0,
        "sampler",
        "coverage.md",
        (("PPS (uniform)", "PPS"), ("PPS-RA (reward-adaptive)", "PPS-RA")),
    ),
    Quoted(
        "docs/planner.md",
        "### Measured against uniform sampling",
        1,
        "sampler",
        "returns.md",
        (("PPS (uniform)", "PPS"), ("PPS-RA (reward-adaptive)", "PPS-RA")),
    ),
)


_NUMBER_TEXT = r"-?\d+(?:\.\d+)?"
"""A number as the results tables print it (a sign, digits, maybe a decimal part)."""

_PROSE_NUMBER = rf"-?\d{{1,3}}(?:,\d{{3}})+|{_NUMBER_TEXT}(?:e-\d+)?"
"""A number as prose writes it: a step count with thousands commas (``30,000``) too, and a
small p-value as the tables print it (``8.7e-05``)."""

_PAST_CELL = re.compile(r"(?P<count>\d+)/\d+(?: from (?P<first>[\d,]+))?")
"""A cell of the past-threshold table: ``35/41 from 30,000``, or ``0/41``."""


@dataclass(frozen=True)
class QuotedMedians:
    """Numbers a page's prose copies from a committed results table: one phrase of it.

    ``template`` is the phrase with ``{}`` for each number; each ``{}`` is, in order, the
    number one entry of ``cells`` names in ``results/<results>/<table>``: for a
    ``(row, column)`` pair, the median (the leading number) of that cell of the summary
    table; for a :class:`Gap`, the difference of two such medians; for a :class:`Final`,
    one seed's value in the "By seed" table; for a :class:`Extreme`, the lowest or highest
    of a row's values there; for a :class:`Past`, one seed's count (or first step) in the
    table of evaluations past the reward threshold; for an :class:`Improvement` or a
    :class:`Holm`, a cell of the improvement table or of the adjusted table after it. The
    phrase must appear in the section under ``heading``, line breaks and spaces in it
    counting as any whitespace, so that
    a grid run that moves a number fails until the prose says the new one (which
    ``python -m tests.sync_quoted_tables`` writes in).
    """

    page: str
    heading: str
    template: str
    results: str
    table: str
    cells: tuple[tuple[str, str] | QuotedCell, ...]


@dataclass(frozen=True)
class Gap:
    """How far one summary median is above another: ``high``'s minus ``low``'s.

    Each is a ``(row, column)`` cell; the difference is printed to the tables' precision
    (computed in decimal, so ``307.8 - 304.6`` is ``3.2``), negative if ``high`` is the
    lower one: a sentence that says "3.2 above" then shows a minus sign until reworded.
    """

    high: tuple[str, str]
    low: tuple[str, str]


@dataclass(frozen=True)
class Final:
    """One seed's value in the "By seed" table: row ``(env, method)``, column ``seed``."""

    env: str
    method: str
    seed: int


@dataclass(frozen=True)
class Extreme:
    """The lowest (or, with ``highest``, the highest) seed's value in a "By seed" row.

    Over the seeds that have run (``-`` cells left out): ``298.7`` of PPS's ``298.7 to
    310.5`` on the double integrator.
    """

    env: str
    method: str
    highest: bool = False


@dataclass(frozen=True)
class Past:
    """One seed's count in ``returns.md``'s "Past the reward threshold" table.

    How many of its evaluations reached its env's threshold (``35`` of ``35/41 from
    30,000``), or with ``first`` the step of the first of them (``30,000``).
    """

    env: str
    method: str
    seed: int
    first: bool = False


@dataclass(frozen=True)
class Improvement:
    """PPS against one method on one env, in a results file's improvement table.

    The last table of a ``coverage.md`` or ``returns.md`` ("PPS against each ..."):
    ``P(PPS > method)`` (``0.75`` of ``0.75 (p 0.029)``), or with ``p`` the p-value of
    its rank test (``0.029``).
    """

    env: str
    method: str
    p: bool = False


@dataclass(frozen=True)
class Holm:
    """PPS against one method on one env: its ``p`` adjusted with the table's others.

    The table after a results file's improvement table (Holm's step-down over all its
    p-values, ``baselines.improvement.holm_adjusted``): ``0.103`` of PPS against online
    SAC on the double integrator, whose own ``p`` is 0.015.
    """

    env: str
    method: str


QuotedCell = Gap | Final | Extreme | Past | Improvement | Holm
"""What a ``{}`` of a :class:`QuotedMedians` names, but for a summary table's ``(row,
column)``."""

_IMPROVEMENT_CELL = re.compile(r"(?P<chance>\d\.\d\d) \(p (?P<p>[^)]+)\)")
"""A cell of an improvement table: ``0.75 (p 0.029)``."""

_DI, _ARM, _ACRO, _CAR = "1D Double Integrator", "2-Link Planar Arm", "Acrobot", "Mountain Car"


def _q2_returns(template: str, cells: tuple[tuple[str, str] | QuotedCell, ...]) -> QuotedMedians:
    """A phrase of docs/reproduction.md's Q2 section quoting the paper preset's returns.md."""
    return QuotedMedians("docs/reproduction.md", _Q2, template, "paper", "returns.md", cells)


def _pair(env: str, method: str) -> tuple[Improvement, Improvement]:
    """PPS against ``method`` on ``env``: the probability of improvement and its p."""
    return Improvement(env, method), Improvement(env, method, p=True)


QUOTED_MEDIANS = (
    _q2_returns(
        "online DDPG and SAC(D_DDPG) on the double integrator (p {} and {}) and on the arm ({}"
        " and {}) and over every method on the car ({}, {}, {} and {}); its lead over online"
        " SAC on the double integrator ({}) and its lag behind online SAC on the arm ({}) do"
        " not.",
        (
            Holm(_DI, "DDPG"),
            Holm(_DI, "SAC(D_DDPG)"),
            Holm(_ARM, "DDPG"),
            Holm(_ARM, "SAC(D_DDPG)"),
            Holm(_CAR, "DDPG"),
            Holm(_CAR, "SAC"),
            Holm(_CAR, "SAC(D_DDPG)"),
            Holm(_CAR, "SAC(D_SAC)"),
            Holm(_DI, "SAC"),
            Holm(_ARM, "SAC"),
        ),
    ),
    QuotedMedians(
        "docs/reproduction.md",
        "## Paper preset",
        "`coverage.md`, p is {} against the Acrobot's DDPG and {} against the",
        "paper",
        "coverage.md",
        (Holm(_ACRO, "DDPG"), Holm(_ACRO, "SAC")),
    ),
    QuotedMedians(
        "docs/planner.md",
        "### Measured against uniform sampling",
        "three envs (P {} on the double integrator, p {}, the least",
        "sampler",
        "coverage.md",
        _pair(_DI, "PPS-RA"),
    ),
    QuotedMedians(
        "docs/planner.md",
        "### Measured against uniform sampling",
        "by the final return P is {} (p {}) on the double integrator and {} (p {}) on the arm",
        "sampler",
        "returns.md",
        (*_pair(_DI, "PPS-RA"), *_pair(_ARM, "PPS-RA")),
    ),
    QuotedMedians(
        "docs/environments.md",
        "### MuJoCo results",
        "every PPS dataset more than every SAC one (P {}, p {} on InvertedPendulum",
        "mujoco",
        "coverage.md",
        _pair("InvertedPendulum-v5", "SAC"),
    ),
    QuotedMedians(
        "docs/reproduction.md",
        "## Where it stands",
        "a PPS dataset covers more than a DDPG one with probability {} (p {},",
        "paper",
        "coverage.md",
        _pair(_ACRO, "DDPG"),
    ),
    QuotedMedians(
        "docs/reproduction.md",
        "## Paper preset",
        "Against the Acrobot's DDPG, P(PPS > DDPG) is {} (p {})",
        "paper",
        "coverage.md",
        _pair(_ACRO, "DDPG"),
    ),
    _q2_returns(
        "of online SAC (P {}, p {}, nor is this one; p was 0.073 at six PPS seeds), whose seeds"
        " end at the near goal on five"
        " of ten and at {} to {} on the other five (PPS's ten at {} to {}), but against"
        " SAC(D_SAC) (P {}, p {}) these seeds show",
        (
            *_pair(_DI, "SAC"),
            Final(_DI, "SAC", 7),
            Final(_DI, "SAC", 1),
            Extreme(_DI, "PPS"),
            Extreme(_DI, "PPS", highest=True),
            *_pair(_DI, "SAC(D_SAC)"),
        ),
    ),
    _q2_returns(
        "On the arm it is ahead of online DDPG (P {}, p {}) and SAC(D_DDPG) (P {}, p {}) and"
        " behind online SAC (P {}, p {}) and SAC(D_SAC) (P {}, p {})",
        (
            *_pair(_ARM, "DDPG"),
            *_pair(_ARM, "SAC(D_DDPG)"),
            *_pair(_ARM, "SAC"),
            *_pair(_ARM, "SAC(D_SAC)"),
        ),
    ),
    _q2_returns(
        "ends above every seed of every other method (P {}, {}, {} and {})",
        tuple(Improvement(_CAR, m) for m in ("DDPG", "SAC", "SAC(D_DDPG)", "SAC(D_SAC)")),
    ),
    _q2_returns(
        "ends above every DDPG seed (P {}) and every SAC(D_DDPG) seed but seed 9, whose {} only"
        " PPS's seeds 0, 7 and 8 top (P {}, p {}, not corrected for the table's sixteen"
        " comparisons)",
        (Improvement(_DI, "DDPG"), Final(_DI, "SAC(D_DDPG)", 9), *_pair(_DI, "SAC(D_DDPG)")),
    ),
    _q2_returns(
        "Planar arm: behind online SAC (P(PPS > SAC) {} over every pair of seeds, p {})",
        _pair(_ARM, "SAC"),
    ),
    _q2_returns(
        "it is ahead of online SAC (P {}) and level with online DDPG (P {}) and SAC(D_DDPG) (P {})",
        (Improvement(_ACRO, "SAC"), Improvement(_ACRO, "DDPG"), Improvement(_ACRO, "SAC(D_DDPG)")),
    ),
    _q2_returns(
        "On the Acrobot it is ahead of online SAC (P {}, p {}), which reaches the goal on one "
        "seed of ten (seed 9), and SAC(D_SAC) (P {}, p {}), which does on one seed of ten"
        " (seed 9), and level with online DDPG (P {}, p {}) and SAC(D_DDPG) (P {}, p {})",
        (
            *_pair(_ACRO, "SAC"),
            *_pair(_ACRO, "SAC(D_SAC)"),
            *_pair(_ACRO, "DDPG"),
            *_pair(_ACRO, "SAC(D_DDPG)"),
        ),
    ),
    QuotedMedians(
        "docs/reproduction.md",
        "## Where it stands",
        "seed (medians {}, {} and {} % against",
        "paper",
        "coverage.md",
        ((_DI, "PPS"), (_ARM, "PPS"), (_CAR, "PPS")),
    ),
    QuotedMedians(
        "docs/reproduction.md",
        "## Where it stands",
        "our DDPG's median is {} % against PPS's {} (SAC {})",
        "paper",
        "coverage.md",
        ((_ACRO, "DDPG"), (_ACRO, "PPS"), (_ACRO, "SAC")),
    ),
    QuotedMedians(
        "docs/reproduction.md",
        "## Where it stands",
        "reaches the goal (final {}; every other method {})",
        "paper",
        "returns.md",
        ((_CAR, "PPS"), (_CAR, "DDPG")),
    ),
    QuotedMedians(
        "docs/reproduction.md",
        "## Where it stands",
        "past the near goal on every seed (median {}, the row's best)",
        "paper",
        "returns.md",
        ((_DI, "PPS"),),
    ),
    QuotedMedians(
        "docs/reproduction.md",
        "## Where it stands",
        "(median {}, {} below PPS's)",
        "paper",
        "returns.md",
        ((_DI, "SAC(D_SAC)"), Gap((_DI, "PPS"), (_DI, "SAC(D_SAC)"))),
    ),
    QuotedMedians(
        "docs/reproduction.md",
        "## Where it stands",
        "online SAC's seed 4 stops at {}, below every PPS seed",
        "paper",
        "returns.md",
        (Final(_ARM, "SAC", 4),),
    ),
    QuotedMedians(
        "docs/reproduction.md",
        "## Where it stands",
        "by the median ({} against {} and {}, the row's two best)",
        "paper",
        "returns.md",
        ((_ARM, "PPS"), (_ARM, "SAC"), (_ARM, "SAC(D_SAC)")),
    ),
    QuotedMedians(
        "docs/reproduction.md",
        "## Paper preset",
        "the Acrobot and the car (medians {}, {} and {} % against {} ±",
        "paper",
        "coverage.md",
        ((_ARM, "SAC"), (_ACRO, "SAC"), (_CAR, "SAC"), (_ARM, "SAC (paper)")),
    ),
    QuotedMedians(
        "docs/reproduction.md",
        "## Paper preset",
        "and below it on the double integrator ({} against {} ±",
        "paper",
        "coverage.md",
        ((_DI, "SAC"), (_DI, "SAC (paper)")),
    ),
    QuotedMedians(
        "docs/reproduction.md",
        "## Paper preset",
        "the double integrator (a median of {} against {};",
        "paper",
        "coverage.md",
        ((_DI, "DDPG"), (_DI, "DDPG (paper)")),
    ),
    QuotedMedians(
        "docs/reproduction.md",
        "## Paper preset",
        "the arm ({} against {}; no seed above",
        "paper",
        "coverage.md",
        ((_ARM, "DDPG"), (_ARM, "DDPG (paper)")),
    ),
    QuotedMedians(
        "docs/reproduction.md",
        "## Paper preset",
        "and the car ({} against {}), and above it on the Acrobot ({} against {};",
        "paper",
        "coverage.md",
        ((_CAR, "DDPG"), (_CAR, "DDPG (paper)"), (_ACRO, "DDPG"), (_ACRO, "DDPG (paper)")),
    ),
    QuotedMedians(
        "docs/reproduction.md",
        "## Paper preset",
        "against PPS's median {} %",
        "paper",
        "coverage.md",
        ((_ACRO, "PPS"),),
    ),
    _q2_returns(
        "So SAC(D_SAC), at {} by the median",
        ((_DI, "SAC(D_SAC)"),),
    ),
    _q2_returns(
        "behind it on the arm (by the median, {} against {};",
        ((_ARM, "PPS"), (_ARM, "SAC(D_SAC)")),
    ),
    _q2_returns(
        "on the arm online SAC and SAC on SAC's data have the two best medians ({} and {};",
        ((_ARM, "SAC"), (_ARM, "SAC(D_SAC)")),
    ),
    _q2_returns(
        "It ends at {}, {}, {}, {}, {}, {}, {}, {}, {} and {}. The paper saw the same dip",
        tuple(Final(_DI, "PPS", seed) for seed in range(10)),
    ),
    _q2_returns(
        "at {}, level with SAC on the PPS data; SAC trained on the seed-1 DDPG dataset, the"
        " saturated one, never gets above 22 and ends at {}.",
        (Final(_DI, "SAC(D_SAC)", 1), Final(_DI, "SAC(D_DDPG)", 1)),
    ),
    _q2_returns(
        "ends at {}, SAC(D_SAC) between 154 and 172 from 5,000 updates on and ends at {};",
        (Final(_DI, "SAC(D_DDPG)", 3), Final(_DI, "SAC(D_SAC)", 3)),
    ),
    _q2_returns(
        "on (37 of 41) and ends at {}, above every PPS seed but seeds 0, 7, 8 and 9; SAC on the"
        " saturated DDPG dataset (32 rewards above 1) never gets above 35 and ends at {}.",
        (Final(_DI, "SAC(D_SAC)", 4), Final(_DI, "SAC(D_DDPG)", 4)),
    ),
    _q2_returns(
        "25,000 updates on and ends at {}; SAC(D_SAC) is above 200",
        (Final(_DI, "SAC(D_DDPG)", 8),),
    ),
    _q2_returns(
        "115,000, and ends at {}, above every PPS seed but seeds 0, 7 and 8.",
        (Final(_DI, "SAC(D_SAC)", 8),),
    ),
    _q2_returns(
        "(34 of 41; 141.6 at 30,000, 17.2 and 0.5 to 1.2 before) and ends at {}, the one"
        " SAC(D_DDPG) seed on the double integrator past the near goal, and SAC(D_SAC) is above"
        " 200 from 20,000 updates on (37 of 41) and ends at {} too. So SAC(D_SAC), at {} by"
        " the median of its ten seeds, is {} below PPS's ten, the double integrator's best"
        " median",
        (
            Final(_DI, "SAC(D_DDPG)", 9),
            Final(_DI, "SAC(D_SAC)", 9),
            (_DI, "SAC(D_SAC)"),
            Gap((_DI, "PPS"), (_DI, "SAC(D_SAC)")),
        ),
    ),
    _q2_returns(
        "At seed 6, where both online runs stayed at the near goal ({} and {}) and neither"
        " dataset holds a reward above 1, both stay there too: SAC(D_DDPG) reaches it at 35,000"
        " updates and is between 164 and 174 from there on, ending at {}, SAC(D_SAC) between"
        " 155 and 174 from 15,000 updates on, ending at {}; neither gets above 200.",
        (
            Final(_DI, "DDPG", 6),
            Final(_DI, "SAC", 6),
            Final(_DI, "SAC(D_DDPG)", 6),
            Final(_DI, "SAC(D_SAC)", 6),
        ),
    ),
    _q2_returns(
        "(in 32 of 41 on each) and ends at {} and {}, above every online SAC seed but seed 7's {}",
        (Final(_ARM, "SAC(D_SAC)", 1), Final(_ARM, "SAC(D_SAC)", 2), Final(_ARM, "SAC", 7)),
    ),
    _q2_returns(
        "on the double integrator at seeds 1, 8 and 9 ({} against {}, {} against {}, {} against"
        " {}; SAC(D_SAC)'s seed 4, at {}, is within",
        (
            Final(_DI, "PPS", 1),
            Final(_DI, "SAC(D_SAC)", 1),
            Final(_DI, "PPS", 8),
            Final(_DI, "SAC(D_SAC)", 8),
            Final(_DI, "PPS", 9),
            Final(_DI, "SAC(D_SAC)", 9),
            Final(_DI, "SAC(D_SAC)", 4),
        ),
    ),
    _q2_returns(
        "ahead of it at seeds 0, 2, 3, 5, 6 and 7 ({} against {}, {} against {}, {} against {},"
        " {} against {}, {} against {}, {} against {}), and {} above it by the median",
        (
            Final(_DI, "PPS", 0),
            Final(_DI, "SAC(D_SAC)", 0),
            Final(_DI, "PPS", 2),
            Final(_DI, "SAC(D_SAC)", 2),
            Final(_DI, "PPS", 3),
            Final(_DI, "SAC(D_SAC)", 3),
            Final(_DI, "PPS", 5),
            Final(_DI, "SAC(D_SAC)", 5),
            Final(_DI, "PPS", 6),
            Final(_DI, "SAC(D_SAC)", 6),
            Final(_DI, "PPS", 7),
            Final(_DI, "SAC(D_SAC)", 7),
            Gap((_DI, "PPS"), (_DI, "SAC(D_SAC)")),
        ),
    ),
    _q2_returns(
        "below 50 from 15,000 on) and ends at {}, and SAC(D_SAC) stays at the near goal to 60,000"
        " updates, is above 200 from 65,000 on (28 of 41, in a row) and ends at {}, below every"
        " PPS seed",
        (Final(_DI, "SAC(D_DDPG)", 7), Final(_DI, "SAC(D_SAC)", 7)),
    ),
    _q2_returns(
        "80,000; final {}, {}, {}, {}, {}, {}, {}, {}, {} and {})",
        tuple(Final(_CAR, "PPS", seed) for seed in range(10)),
    ),
    _q2_returns(
        "on the PPS data ends at {}, {}, {}, {}, {}, {}, {}, {}, {} and {} (seeds 0-9), online SAC"
        " at {},"
        " {}, {},"
        " {}, {}, {}, {}, {}, {} and {} (seeds 0-9), SAC(D_SAC) at {}, {}, {}, {}, {}, {}, {}, {},"
        " {} and {} (seeds 0-9), SAC(D_DDPG) at seed 7, the one DDPG dataset there that reaches"
        " the goal, at {}.",
        (
            *(Final(_ARM, "PPS", seed) for seed in range(10)),
            *(Final(_ARM, "SAC", seed) for seed in range(10)),
            *(Final(_ARM, "SAC(D_SAC)", seed) for seed in range(10)),
            Final(_ARM, "SAC(D_DDPG)", 7),
        ),
    ),
    _q2_returns(
        "never near 159.0, and ends at {}, above its online run's {}; SAC(D_SAC) is above"
        " 159.0 in every evaluation from {} updates on ({} of 41, in a row), peaks at 173.5"
        " and ends at {}, below its online run's {} and above every PPS seed",
        (
            Final(_ARM, "SAC(D_DDPG)", 6),
            Final(_ARM, "DDPG", 6),
            Past(_ARM, "SAC(D_SAC)", 6, first=True),
            Past(_ARM, "SAC(D_SAC)", 6),
            Final(_ARM, "SAC(D_SAC)", 6),
            Final(_ARM, "SAC", 6),
        ),
    ),
    _q2_returns(
        "stays there: above 200 in {}, {}, {}, {}, {}, {}, {}, {}, {} and {} of its 41"
        " evaluations, from {}, {}, {}, {}, {}, {}, {}, {}, {} and {} updates on.",
        (
            *(Past(_DI, "PPS", seed) for seed in range(10)),
            *(Past(_DI, "PPS", seed, first=True) for seed in range(10)),
        ),
    ),
    _q2_returns(
        "the far goal, gets above 200 from {} updates on (in {} of 41 evaluations)",
        (Past(_DI, "SAC(D_SAC)", 1, first=True), Past(_DI, "SAC(D_SAC)", 1)),
    ),
    _q2_returns(
        "is above 200 in every evaluation from {} updates on ({} of 41)",
        (Past(_DI, "SAC(D_SAC)", 4, first=True), Past(_DI, "SAC(D_SAC)", 4)),
    ),
    _q2_returns(
        "SAC(D_SAC) is above 200 from {} updates on but for 199.3 at 30,000 ({} of 41)",
        (Past(_DI, "SAC(D_SAC)", 8, first=True), Past(_DI, "SAC(D_SAC)", 8)),
    ),
    _q2_returns(
        "159.0 from {} updates on at seeds 1 and 2 (in {} of 41 on each)",
        (Past(_ARM, "SAC(D_SAC)", 1, first=True), Past(_ARM, "SAC(D_SAC)", 1)),
    ),
    _q2_returns(
        "first at {}, {}, {}, {}, {}, {}, {} and {} updates (in {}, {}, {}, {}, {}, {}, {} and {}"
        " of 41 evaluations;",
        (
            *(Past(_ARM, "PPS", seed, first=True) for seed in (0, 1, 3, 5, 6, 7, 8, 9)),
            *(Past(_ARM, "PPS", seed) for seed in (0, 1, 3, 5, 6, 7, 8, 9)),
        ),
    ),
    _q2_returns(
        "Online SAC does on seeds 0-3 and 5-9, from {}, {}, {}, {}, {}, {}, {}, {} and {} steps"
        " (in {}, {}, {}, {}, {}, {}, {}, {} and {} of 21 evaluations;",
        (
            *(Past(_ARM, "SAC", seed, first=True) for seed in (0, 1, 2, 3, 5, 6, 7, 8, 9)),
            *(Past(_ARM, "SAC", seed) for seed in (0, 1, 2, 3, 5, 6, 7, 8, 9)),
        ),
    ),
    _q2_returns(
        "first above 159.0 at {} steps (in {} of 21,",
        (Past(_ARM, "DDPG", 7, first=True), Past(_ARM, "DDPG", 7)),
    ),
    _q2_returns(
        "On seed 0, SAC reaches the goal in {} of its 41 evaluations: first at {} updates,",
        (Past(_ACRO, "PPS", 0), Past(_ACRO, "PPS", 0, first=True)),
    ),
    _q2_returns(
        "it reaches the goal in {} of 41, first at {} updates;",
        (Past(_ACRO, "PPS", 1), Past(_ACRO, "PPS", 1, first=True)),
    ),
    _q2_returns(
        "it reaches it from {} updates on, in {} of 41, and holds it over the last 26",
        (Past(_ACRO, "PPS", 3, first=True), Past(_ACRO, "PPS", 3)),
    ),
    _q2_returns(
        "On seed 4 it reaches it from {} updates on and holds it in every evaluation from there"
        " to the end ({} of 41, in a row). On seed 5 it reaches it from {} to 65,000 updates"
        " ({} of 41, in a row)",
        (
            Past(_ACRO, "PPS", 4, first=True),
            Past(_ACRO, "PPS", 4),
            Past(_ACRO, "PPS", 5, first=True),
            Past(_ACRO, "PPS", 5),
        ),
    ),
    _q2_returns(
        "On seed 6 it reaches it from {} updates on, in {} of 41:",
        (Past(_ACRO, "PPS", 6, first=True), Past(_ACRO, "PPS", 6)),
    ),
    _q2_returns(
        "On seed 7 it reaches it at {} updates, the earliest of any PPS seed,",
        (Past(_ACRO, "PPS", 7, first=True),),
    ),
    _q2_returns(
        "so it ends at 1 ({} of 41).",
        (Past(_ACRO, "PPS", 7),),
    ),
    _q2_returns(
        "Online DDPG reaches the goal from {} and {} steps on (seeds 0 and 1; in {} and {} of 21"
        " evaluations) and from {} steps at seed 3 (in {} of 21,",
        (
            Past(_ACRO, "DDPG", 0, first=True),
            Past(_ACRO, "DDPG", 1, first=True),
            Past(_ACRO, "DDPG", 0),
            Past(_ACRO, "DDPG", 1),
            Past(_ACRO, "DDPG", 3, first=True),
            Past(_ACRO, "DDPG", 3),
        ),
    ),
    _q2_returns(
        "and from {} steps at seed 6 (in {} of 21;",
        (Past(_ACRO, "DDPG", 6, first=True), Past(_ACRO, "DDPG", 6)),
    ),
    _q2_returns(
        "though by the median it is the row's best, {} above SAC on SAC's data, the next",
        (Gap((_DI, "PPS"), (_DI, "SAC(D_SAC)")),),
    ),
    QuotedMedians(
        "docs/reproduction.md",
        "### Why our DDPG",
        "(Table 1's medians, over every seed run: {} against {} % and {} against {} %)",
        "paper",
        "coverage.md",
        ((_CAR, "PPS"), (_CAR, "DDPG"), (_ARM, "PPS"), (_ARM, "DDPG")),
    ),
    QuotedMedians(
        "docs/reproduction.md",
        "### Why our DDPG",
        "the arm ({} vs 17.4 %) and the car ({} vs 47.5 %), but less of the Acrobot ({} vs",
        "paper",
        "coverage.md",
        ((_ARM, "PPS"), (_CAR, "PPS"), (_ACRO, "PPS")),
    ),
)


def table_titled(tables: list[list[list[str]]], header: str) -> list[list[str]] | None:
    """The first of ``tables`` whose second column's title starts with ``header``."""
    return next((t for t in tables if len(t[0]) > 1 and t[0][1].startswith(header)), None)


def by_seed(table: list[list[str]]) -> dict[tuple[str, ...], dict[str, str]]:
    """A by-seed table's rows, keyed by their (env, method) cells, as {column title: cell}."""
    return {tuple(row[:2]): dict(zip(table[0], row, strict=True)) for row in table[1:]}


def table_cells(table: list[list[str]]) -> dict[tuple[str, str], str]:
    """Each cell of ``table`` past its first column, by (that row's first cell, its title)."""
    return {
        (row[0], title): cell
        for row in table[1:]
        for title, cell in zip(table[0][1:], row[1:], strict=True)
    }


def results_tables(results: str, table: str) -> tuple[Path, list[list[list[str]]]]:
    """The committed ``baselines/results/<results>/<table>`` and its Markdown tables."""
    source = REPO / "baselines" / "results" / results / table
    return source, markdown_tables(source.read_text(encoding="utf-8").splitlines())


def median_texts(quoted: QuotedMedians) -> list[str]:
    """The numbers ``quoted`` names, as its committed table prints them."""
    source, tables = results_tables(quoted.results, quoted.table)
    rows = {row[0]: dict(zip(tables[0][0], row, strict=True)) for row in tables[0][1:]}
    seeds = by_seed(tables[1])
    past_tables = markdown_tables(section_lines(source, "## Past the reward threshold"))
    past = by_seed(past_tables[0]) if past_tables else {}  # returns.md only

    def by_env(header: str) -> dict[str, dict[str, str]]:
        """The first table whose second column's title starts with ``header``, by env."""
        table = table_titled(tables, header)
        return {row[0]: dict(zip(table[0], row, strict=True)) for row in table[1:]} if table else {}

    improvement = by_env("P(PPS > ")  # the improvement table: PPS against each other method
    holm = by_env("Holm p, ")  # after it: the same p-values, adjusted together

    def median(row: str, column: str) -> str:
        m = re.match(_NUMBER_TEXT, rows[row][column].replace("**", ""))
        assert m, f"{rel(source)}: {row} / {column} holds no number"
        return m.group(0)

    texts = []
    for cell in quoted.cells:
        if isinstance(cell, Gap):
            high, low = median(*cell.high), median(*cell.low)
            places = max(len(t.partition(".")[2]) for t in (high, low))
            texts.append(f"{Decimal(high) - Decimal(low):.{places}f}")
        elif isinstance(cell, Final):
            value = seeds[(cell.env, cell.method)][str(cell.seed)]
            assert re.fullmatch(_NUMBER_TEXT, value), (
                f"{rel(source)}: {cell.env} / {cell.method} has no seed {cell.seed}"
            )
            texts.append(value)
        elif isinstance(cell, Extreme):
            row = seeds[(cell.env, cell.method)]
            values = [v for k, v in row.items() if k.isdigit() and re.fullmatch(_NUMBER_TEXT, v)]
            assert values, f"{rel(source)}: {cell.env} / {cell.method} has no seed's value"
            texts.append((max if cell.highest else min)(values, key=Decimal))
        elif isinstance(cell, Past):
            assert past, f"{rel(source)} has no 'Past the reward threshold' table"
            m = _PAST_CELL.fullmatch(past[(cell.env, cell.method)][str(cell.seed)])
            assert m and (m["first"] or not cell.first), (
                f"{rel(source)}: {cell.env} / {cell.method} seed {cell.seed}: no {cell}"
            )
            texts.append(m["first"] if cell.first else m["count"])
        elif isinstance(cell, Improvement):
            found = improvement.get(cell.env, {}).get(f"P(PPS > {cell.method})", "")
            m = _IMPROVEMENT_CELL.fullmatch(found)
            assert m, f"{rel(source)}: no PPS against {cell.method} on {cell.env}"
            texts.append(m["p"] if cell.p else m["chance"])
        elif isinstance(cell, Holm):
            found = holm.get(cell.env, {}).get(f"Holm p, {cell.method}", "")
            assert re.fullmatch(rf"{_NUMBER_TEXT}(?:e-\d+)?", found), (
                f"{rel(source)}: no adjusted p of PPS against {cell.method} on {cell.env}"
            )
            texts.append(found)
        else:
            texts.append(median(*cell))
    return texts


def phrase_pattern(template: str, group: str = _PROSE_NUMBER) -> re.Pattern[str]:
    """``template`` as a pattern: any whitespace for its spaces, a group per ``{}``.

    Each group matches ``group``: by default any number (:data:`_PROSE_NUMBER`).
    """
    words = [re.escape(part) for part in template.split("{}")]
    body = words[0] + "".join(f"({group}){w}" for w in words[1:])
    return re.compile(re.sub(r"(\\ )+", r"\\s+", body))


def _id(quoted: QuotedMedians | QuotedSeeds | QuotedCounts) -> str:
    """A quoted phrase's test id: its page and the words before its first ``{}``."""
    return f"{quoted.page}:{quoted.template.split('{}')[0].strip()}"


@pytest.mark.parametrize("quoted", QUOTED_MEDIANS, ids=_id)
def test_prose_quotes_the_committed_medians(quoted: QuotedMedians) -> None:
    """A median a sentence copies is the one its results table now holds."""
    text = "\n".join(section_lines(REPO / quoted.page, quoted.heading))
    found = phrase_pattern(quoted.template).search(text)
    assert found, f"{quoted.page}: no {quoted.template!r} under {quoted.heading!r}"
    want = median_texts(quoted)
    assert list(found.groups()) == want, (
        f"{quoted.page}: {quoted.template!r} quotes {list(found.groups())}, "
        f"results/{quoted.results}/{quoted.table} has {want} "
        "(python -m tests.sync_quoted_tables writes them in)"
    )


def test_phrase_pattern_spans_line_breaks_and_captures_each_number() -> None:
    text = "medians 94.3, 77.8\nand -0.0 % here"
    assert phrase_pattern("medians {}, {} and {} %").search(text).groups() == (
        "94.3",
        "77.8",
        "-0.0",
    )
    assert not phrase_pattern("medians {}, {} and {} %").search("medians 94.3, x and 1 %")
    assert not phrase_pattern("medians {} and {} %").search(text)


def test_gap_final_and_past_agree_with_the_committed_curves() -> None:
    """A :class:`Gap`, a :class:`Final` and a :class:`Past` give what ``returns.csv`` says."""
    with (REPO / "baselines" / "results" / "paper" / "returns.csv").open() as f:
        rows = [r for r in csv.DictReader(f) if r["env"] == "DoubleIntegrator"]
    finals: dict[str, dict[int, float]] = {}
    for r in sorted(rows, key=lambda r: int(r["step"])):  # the last evaluation wins
        finals.setdefault(r["method"], {})[int(r["seed"])] = float(r["mean_return"])
    quoted = QuotedMedians(
        "",
        "",
        "",
        "paper",
        "returns.md",
        (Gap((_DI, "SAC(D_SAC)"), (_DI, "PPS")), Final(_DI, "PPS", 2)),
    )
    gap, final = median_texts(quoted)
    median = {m: statistics.median(by_seed.values()) for m, by_seed in finals.items()}
    assert float(gap) == pytest.approx(median["SAC(D_SAC)"] - median["PPS"], abs=0.1)
    assert re.fullmatch(r"-?\d+\.\d", gap), gap  # the tables' one decimal, no float noise
    assert float(final) == pytest.approx(finals["PPS"][2], abs=0.05)
    flipped = QuotedMedians(
        "", "", "", "paper", "returns.md", (Gap((_DI, "PPS"), (_DI, "SAC(D_SAC)")),)
    )
    assert median_texts(flipped) == [gap[1:] if gap.startswith("-") else f"-{gap}"]
    threshold = gymnasium.spec("pps_explore/DoubleIntegrator-v0").reward_threshold
    curve = sorted(
        (int(r["step"]), float(r["mean_return"]))
        for r in rows
        if r["method"] == "SAC" and r["seed"] == "1"
    )
    past = [step for step, value in curve if value >= threshold]
    counted = QuotedMedians(
        "", "", "", "paper", "returns.md", (Past(_DI, "SAC", 1), Past(_DI, "SAC", 1, first=True))
    )
    assert median_texts(counted) == [str(len(past)), f"{past[0]:,}"]


def holm_table(source: Path, tables: list[list[list[str]]]) -> dict[tuple[str, str], float]:
    """The adjusted p-values of a results file's Holm table, by (env, method).

    ``source`` and ``tables`` as :func:`results_tables` gives them.
    """
    holm = table_titled(tables, "Holm p, ")
    assert holm, f"{rel(source)} has no Holm table"
    return {
        (env, title.removeprefix("Holm p, ")): float(cell)
        for (env, title), cell in table_cells(holm).items()
    }


_Q2_HOLM_BELOW = frozenset(
    {(_DI, "DDPG"), (_DI, "SAC(D_DDPG)"), (_ARM, "DDPG"), (_ARM, "SAC(D_DDPG)")}
    | {(_CAR, method) for method in ("DDPG", "SAC", "SAC(D_DDPG)", "SAC(D_SAC)")}
)
"""The comparisons that docs/reproduction.md's Holm paragraph of Q2 says stay below 0.05."""


def test_holm_paragraphs_say_which_comparisons_stay_below_005() -> None:
    """The words around the quoted adjusted p-values (see ``QUOTED_MEDIANS``) hold.

    The Q2 paragraph says which of the sixteen comparisons stay below 0.05 after Holm's
    adjustment, that they are PPS's leads, and gives the car's as a range from the
    DDPG column to the SAC(D_SAC) one; the Q1 sentence says every adjusted p but the
    Acrobot's against DDPG is the one it quotes for the Acrobot's SAC.
    """
    source, tables = results_tables("paper", "returns.md")
    returns = holm_table(source, tables)
    assert len(returns) == 16, "the Q2 paragraph says the table has sixteen comparisons"
    below = {key for key, p in returns.items() if p < 0.05}
    assert below == _Q2_HOLM_BELOW, (
        f"returns.md's adjusted p is below 0.05 for {sorted(below)}, the Q2 paragraph of "
        f"docs/reproduction.md names {sorted(_Q2_HOLM_BELOW)}: update it and _Q2_HOLM_BELOW"
    )
    improvement = table_titled(tables, "P(PPS > ")
    assert improvement, f"{rel(source)} has no improvement table"
    chances = {
        (env, title.removeprefix("P(PPS > ").removesuffix(")")): float(m["chance"])
        for (env, title), cell in table_cells(improvement).items()
        if (m := _IMPROVEMENT_CELL.fullmatch(cell))
    }
    assert all(chances[key] > 0.5 for key in below), "the paragraph calls each of them a lead"
    assert chances[(_DI, "SAC")] > 0.5 > chances[(_ARM, "SAC")], (
        "a lead on the DI, a lag on the arm"
    )
    car = [p for (env, _), p in returns.items() if env == _CAR]
    assert (returns[(_CAR, "DDPG")], returns[(_CAR, "SAC(D_SAC)")]) == (min(car), max(car))
    coverage = holm_table(*results_tables("paper", "coverage.md"))
    others = {p for key, p in coverage.items() if key != (_ACRO, "DDPG")}
    assert others == {coverage[(_ACRO, "SAC")]}, "coverage.md's adjusted p-values differ"


def test_noise_table_baseline_column_is_table_1s_seed_0() -> None:
    """The DDPG noise table's first column gives each env's seed-0 DDPG coverage of Table 1.

    A cell may add in parentheses what an earlier collection of that seed gave on another
    machine (``9.1 (14.9)``); the number before it is the committed one.
    """
    page = REPO / "docs" / "reproduction.md"
    tables = markdown_tables(section_lines(page, "### Why our DDPG"))
    noise = table_titled(tables, "SB3 defaults")
    assert noise, f"{rel(page)}: no noise table under '### Why our DDPG'"
    _, coverage = results_tables("paper", "coverage.md")
    seeds = by_seed(coverage[1])
    for row in noise[1:]:
        m = re.fullmatch(rf"({_NUMBER_TEXT})(?: \({_NUMBER_TEXT}\))?", row[1])
        assert m, f"{rel(page)}: noise table, {row[0]}: {row[1]!r} is no coverage"
        committed = seeds[(row[0], "DDPG")]["0"]
        assert m[1] == committed, (
            f"{rel(page)}: the noise table's {row[0]} baseline is {m[1]}, Table 1's seed-0 DDPG"
            f" coverage {committed}"
        )


@dataclass(frozen=True)
class SeedList:
    """One seed list a sentence gives: the seeds (by env) that the methods have run, or not.

    ``methods`` are rows of the by-seed table of ``results/<results>/<table>``; a seed
    counts as run on an env where each of them has a value there (not ``-``). With
    ``missing`` the list is of the seeds not run yet, out of the seed columns of the
    preset's ``coverage.md`` by-seed table (all of the preset's seeds). With ``counted``
    the sentence gives how many seeds each env has, not which: ``three to eight seeds``
    (the fewest and the most over the envs), ``nine seeds`` where all envs have as many.
    """

    results: str
    table: str
    methods: tuple[str, ...]
    missing: bool = False
    counted: bool = False


@dataclass(frozen=True)
class QuotedSeeds:
    """Seed lists a page's prose gives for what the grid has run: one phrase of it.

    ``template`` has a ``{}`` per entry of ``lists``, each filled with
    :func:`seed_list_text` of that list (``seed 9 (8-9 on the arm)``, ``seeds 0-5 (0-3 on
    the arm)``), and must appear in the section under ``heading`` (spaces and line breaks
    counting as any whitespace), so that a grid run that adds a seed fails until the
    prose says so (``python -m tests.sync_quoted_tables`` writes it in).
    """

    page: str
    heading: str
    template: str
    lists: tuple[SeedList, ...]


ENV_PROSE = {
    _DI: "the double integrator",
    _ARM: "the arm",
    _ACRO: "the Acrobot",
    _CAR: "the car",
}
"""How prose names each env row of the results tables."""

QUOTED_SEEDS = (
    QuotedSeeds(
        "docs/reproduction.md",
        "## Where it stands",
        "has run SAC on them at {}, online DDPG and SAC at {}, and SAC on",
        (
            SeedList("paper", "returns.md", ("PPS",)),
            SeedList("paper", "returns.md", ("DDPG", "SAC")),
        ),
    ),
    QuotedSeeds(
        "docs/reproduction.md",
        "## Where it stands",
        "and SAC on the DDPG and SAC data at {}; the tables and the commands",
        (SeedList("paper", "returns.md", ("SAC(D_DDPG)", "SAC(D_SAC)"), counted=True),),
    ),
    QuotedSeeds(
        "docs/reproduction.md",
        "## Where it stands",
        "**Not run yet:** SAC on the DDPG and SAC data at {}; that is",
        (SeedList("paper", "returns.md", ("SAC(D_DDPG)", "SAC(D_SAC)"), missing=True),),
    ),
    QuotedSeeds(
        "docs/reproduction.md",
        _Q2,
        "The direct methods, at {}, are evaluated after their",
        (SeedList("paper", "returns.md", ("DDPG", "SAC")),),
    ),
    QuotedSeeds(
        "docs/reproduction.md",
        _Q2,
        "on the PPS dataset, after 2*10^5 updates, at {}. SAC on the DDPG",
        (SeedList("paper", "returns.md", ("PPS",)),),
    ),
    QuotedSeeds(
        "docs/reproduction.md",
        _Q2,
        "(SAC(D_DDPG), SAC(D_SAC)) has run at {}.",
        (SeedList("paper", "returns.md", ("SAC(D_DDPG)", "SAC(D_SAC)")),),
    ),
    QuotedSeeds(
        "docs/reproduction.md",
        _Q2,
        "**The indirect baselines, at {}, are as good as their data",
        (SeedList("paper", "returns.md", ("SAC(D_DDPG)", "SAC(D_SAC)")),),
    ),
)


def seed_ranges(seeds: list[int]) -> str:
    """``[0, 1, 2, 5, 7, 8]`` as ``0-2, 5 and 7-8``; ``none`` for no seed."""
    runs: list[list[int]] = []
    for seed in sorted(seeds):
        if runs and seed == runs[-1][-1] + 1:
            runs[-1].append(seed)
        else:
            runs.append([seed])
    parts = [f"{r[0]}-{r[-1]}" if len(r) > 1 else str(r[0]) for r in runs]
    return _and(parts) or "none"


def _and(parts: list[str]) -> str:
    return ", ".join(parts[:-1]) + " and " + parts[-1] if len(parts) > 1 else "".join(parts)


def seeds_text(by_env: dict[str, list[int]]) -> str:
    """The seeds of each env as prose: the most envs' list, then the others in brackets.

    ``{DI: [0, 1], ARM: [0, 1], ACRO: [0, 1, 2]}`` gives ``0-1 (0-2 on the Acrobot)``.
    Envs (in the table's row order) that share a list are named together; the list most
    envs share (the first such, at a tie) is the one said first. When an env has no
    seeds, only the envs with seeds are said, each list with its envs: ``9 on the
    Acrobot``, not ``none (9 on the Acrobot)``, and ``6-9 on the double integrator and
    the car``, not ``6-9 (none on the arm and the Acrobot)``.
    """
    groups: dict[str, list[str]] = {}
    for env, seeds in by_env.items():
        groups.setdefault(seed_ranges(seeds), []).append(ENV_PROSE.get(env, env))

    def on_envs(text: str) -> str:
        return f"{text} on {_and(groups[text])}"

    if "none" in groups and len(groups) > 1:
        return "; ".join(on_envs(text) for text in groups if text != "none")
    main = max(groups, key=lambda text: len(groups[text]))
    others = [on_envs(text) for text in groups if text != main]
    return main + (f" ({'; '.join(others)})" if others else "")


def with_seed_noun(text: str) -> str:
    """:func:`seeds_text` with its first list named, ``seed`` for one seed, else ``seeds``.

    ``9 (8-9 on the arm)`` gives ``seed 9 (8-9 on the arm)``, ``0-5 (0-3 on the arm)``
    gives ``seeds 0-5 (0-3 on the arm)``, ``9 on the car`` gives ``seed 9 on the car``;
    ``none`` stays as it is.
    """
    first = text.split(" (", 1)[0].split(" on ", 1)[0]
    if first == "none":
        return text
    return f"{'seed' if first.isdigit() else 'seeds'} {text}"


def seed_list_text(wanted: SeedList) -> str:
    """:func:`seeds_text` of what ``wanted`` names, with its noun (:func:`with_seed_noun`).

    The seeds come from ``wanted``'s committed by-seed table.
    """
    source, tables = results_tables(wanted.results, wanted.table)
    table = tables[1]
    every = [int(t) for t in results_tables(wanted.results, "coverage.md")[1][1][0][2:]]
    seeds = [int(t) for t in table[0][2:]]
    ran: dict[str, dict[str, set[int]]] = {}
    for row in table[1:]:
        done = {s for s, cell in zip(seeds, row[2:], strict=True) if cell != "-"}
        ran.setdefault(row[0], {})[row[1]] = done
    by_env = {}
    for env, methods in ran.items():
        sets = [methods.get(m, set()) for m in wanted.methods]
        assert all(s == sets[0] for s in sets), (
            f"{rel(source)}: {env} has other seeds for each of {wanted.methods}; "
            "a sentence cannot give one list for them"
        )
        by_env[env] = sorted(set(every) - sets[0]) if wanted.missing else sorted(sets[0])
    if wanted.counted:
        return seeds_count_text([len(seeds) for seeds in by_env.values()])
    return with_seed_noun(seeds_text(by_env))


def seeds_count_text(counts: list[int]) -> str:
    """How many seeds the envs have, in words: ``three to eight seeds``, ``one seed``.

    Two counts next to each other read ``eight or nine seeds``.
    """
    low, high = min(counts), max(counts)
    assert 0 <= low and high < len(COUNT_WORDS), counts
    if low == high:
        return "no seed" if low == 0 else f"{COUNT_WORDS[low]} seed{'' if low == 1 else 's'}"
    if low and high == low + 1:
        return f"{COUNT_WORDS[low]} or {COUNT_WORDS[high]} seeds"
    return f"{'zero' if low == 0 else COUNT_WORDS[low]} to {COUNT_WORDS[high]} seeds"


def seeds_pattern(template: str) -> re.Pattern[str]:
    """:func:`phrase_pattern` with a group per ``{}`` that takes the least text it can."""
    return phrase_pattern(template, r"[\s\S]+?")


def _phrase_groups(page: str, heading: str, pattern: re.Pattern[str], what: str) -> list[str]:
    """The groups of ``pattern``'s first match under ``heading``, each as one line of words.

    ``what`` names the phrase in the failure message when there is no match.
    """
    text = "\n".join(section_lines(REPO / page, heading))
    found = pattern.search(text)
    assert found, f"{page}: no {what!r} under {heading!r}"
    return [" ".join(g.split()) for g in found.groups()]


@pytest.mark.parametrize("quoted", QUOTED_SEEDS, ids=_id)
def test_prose_gives_the_seeds_that_have_run(quoted: QuotedSeeds) -> None:
    """A seed list a sentence gives is what the committed by-seed tables hold.

    A sentence that lists only seeds not run yet goes once every seed has run: where
    all its lists are ``none``, the page must not hold it.
    """
    pattern = seeds_pattern(quoted.template)
    want = [seed_list_text(s) for s in quoted.lists]
    if all(s.missing for s in quoted.lists) and set(want) == {"none"}:
        text = "\n".join(section_lines(REPO / quoted.page, quoted.heading))
        found = pattern.search(text)
        assert found is None, (
            f"{quoted.page}: {quoted.template!r} lists seeds "
            f"{[' '.join(g.split()) for g in found.groups()]} as not run yet; the results "
            "tables hold every seed"
        )
        return
    got = _phrase_groups(quoted.page, quoted.heading, pattern, quoted.template)
    assert got == want, (
        f"{quoted.page}: {quoted.template!r} gives {got}, the results tables {want} "
        "(python -m tests.sync_quoted_tables writes them in)"
    )


def test_seeds_count_text_gives_the_fewest_and_the_most_seeds_in_words() -> None:
    assert seeds_count_text([3, 8, 5, 4]) == "three to eight seeds"
    assert seeds_count_text([9, 9]) == "nine seeds" and seeds_count_text([1]) == "one seed"
    assert seeds_count_text([0, 2]) == "zero to two seeds" and seeds_count_text([0]) == "no seed"
    assert seeds_count_text([8, 9, 8]) == "eight or nine seeds"


def test_seeds_text_says_the_common_list_first_and_the_others_by_env() -> None:
    assert seed_ranges([0, 1, 2, 5, 7, 8]) == "0-2, 5 and 7-8" and seed_ranges([]) == "none"
    assert seed_ranges([3]) == "3" and seed_ranges([4, 3]) == "3-4"
    four = {_DI: [0, 1], _ARM: [0, 1], _ACRO: [0, 1, 2], _CAR: [0, 1, 2]}
    assert seeds_text(four) == "0-1 (0-2 on the Acrobot and the car)"  # a tie: the first
    assert seeds_text({**four, _ARM: [0, 1, 2]}) == "0-2 (0-1 on the double integrator)"
    assert seeds_text({_DI: [1], _ARM: [], _ACRO: [1], _CAR: [5, 6]}) == (
        "1 on the double integrator and the Acrobot; 5-6 on the car"
    )
    assert seeds_text({_DI: [6, 7, 8, 9], _ARM: [], _ACRO: [], _CAR: [6, 7, 8, 9]}) == (
        "6-9 on the double integrator and the car"
    )
    assert seeds_text(dict.fromkeys(four, [0, 1, 2])) == "0-2"
    assert seeds_text({_DI: [], _ARM: [], _ACRO: [9], _CAR: []}) == "9 on the Acrobot"
    assert seeds_text({_DI: [], _ARM: [8, 9], _ACRO: [9], _CAR: []}) == (
        "8-9 on the arm; 9 on the Acrobot"
    )
    assert seeds_text(dict.fromkeys(four, [])) == "none"
    assert with_seed_noun("9 on the Acrobot") == "seed 9 on the Acrobot"
    assert with_seed_noun("8-9 on the arm; 9 on the Acrobot") == (
        "seeds 8-9 on the arm; 9 on the Acrobot"
    )
    assert with_seed_noun("9 (8-9 on the arm)") == "seed 9 (8-9 on the arm)"
    assert with_seed_noun("0-5 (3 on the arm)") == "seeds 0-5 (3 on the arm)"
    assert with_seed_noun("1 and 4") == "seeds 1 and 4" and with_seed_noun("none") == "none"
    assert seeds_pattern("at seeds {}, and").search("at seeds 0-3 (0-5\non X), and").groups() == (
        "0-3 (0-5\non X)",
    )


COUNT_WORDS = (
    *("none", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten"),
)
"""How prose writes a count of seeds, from zero up (the presets run at most ten seeds)."""

_DI_FAR_GOAL, _ACRO_GOAL = 200.0, 0.5
"""Final returns above these end past the double integrator's near goal (only the far one
gives more than 200 in an episode, docs/environments.md) and at the Acrobot's goal."""


@dataclass(frozen=True)
class SeedCount:
    """The seeds of one method on one env whose value is above ``above``.

    ``env`` and ``method`` name a row of the by-seed table of a preset's ``table``: its
    ``returns.md`` (each seed's last evaluation return) or its ``coverage.md`` (each
    dataset's coverage). ``above`` is a number, or another method of the same table,
    whose highest seed is then the threshold ("DDPG covers more than every PPS seed on
    four of nine"). The count is out of the seeds the row has a value for (not ``-``).
    """

    env: str
    method: str
    above: float | str
    table: str = "returns.md"


@dataclass(frozen=True)
class QuotedCounts:
    """Seed counts a page's prose gives for the runs past a threshold: one phrase of it.

    ``template`` has a ``{}`` per entry of ``counts``, each filled with :func:`count_text`
    of that count in the by-seed table of ``results/<results>/`` it names (``three of
    four``, ``all six``, ``none of four``), and must appear in the section under ``heading``
    (spaces and line breaks counting as any whitespace), so that a grid run that adds a
    seed, or moves one past the threshold, fails until the prose says so (``python -m
    tests.sync_quoted_tables`` writes it in).
    """

    page: str
    heading: str
    template: str
    results: str
    counts: tuple[SeedCount, ...]


_ACRO_DDPG_ABOVE_PPS = SeedCount(_ACRO, "DDPG", "PPS", "coverage.md")
"""The Acrobot's DDPG datasets that cover more than every PPS dataset."""

QUOTED_COUNTS = (
    QuotedCounts(
        "docs/reproduction.md",
        "## Where it stands",
        "online DDPG does on {} (at seed 9 it gets past it and falls back), online SAC on {}"
        " (at seed 7 only in its last evaluation), SAC on SAC's data on {} (median",
        "paper",
        (
            SeedCount(_DI, "DDPG", _DI_FAR_GOAL),
            SeedCount(_DI, "SAC", _DI_FAR_GOAL),
            SeedCount(_DI, "SAC(D_SAC)", _DI_FAR_GOAL),
        ),
    ),
    QuotedCounts(
        "docs/reproduction.md",
        "## Where it stands",
        "and SAC on DDPG's on {}. On",
        "paper",
        (SeedCount(_DI, "SAC(D_DDPG)", _DI_FAR_GOAL),),
    ),
    QuotedCounts(
        "docs/reproduction.md",
        "## Where it stands",
        "holds it at the end on {}; online DDPG holds it on {}, SAC on DDPG's data on {}",
        "paper",
        (
            SeedCount(_ACRO, "PPS", _ACRO_GOAL),
            SeedCount(_ACRO, "DDPG", _ACRO_GOAL),
            SeedCount(_ACRO, "SAC(D_DDPG)", _ACRO_GOAL),
        ),
    ),
    QuotedCounts(
        "docs/reproduction.md",
        _Q2,
        "PPS gets past it on {} seeds, online SAC on {}, online DDPG on {}.**",
        "paper",
        (
            SeedCount(_DI, "PPS", _DI_FAR_GOAL),
            SeedCount(_DI, "SAC", _DI_FAR_GOAL),
            SeedCount(_DI, "DDPG", _DI_FAR_GOAL),
        ),
    ),
    QuotedCounts(
        "docs/reproduction.md",
        _Q2,
        "**Acrobot: PPS reaches the goal on every seed, and holds it on {}.**",
        "paper",
        (SeedCount(_ACRO, "PPS", _ACRO_GOAL),),
    ),
    QuotedCounts(
        "docs/reproduction.md",
        _Q2,
        "DDPG holds the goal at the end on {} (PPS on {})",
        "paper",
        (SeedCount(_ACRO, "DDPG", _ACRO_GOAL), SeedCount(_ACRO, "PPS", _ACRO_GOAL)),
    ),
    QuotedCounts(
        "docs/reproduction.md",
        _Q2,
        "(PPS ends at the goal on {}, SAC(D_DDPG) on {})",
        "paper",
        (SeedCount(_ACRO, "PPS", _ACRO_GOAL), SeedCount(_ACRO, "SAC(D_DDPG)", _ACRO_GOAL)),
    ),
    QuotedCounts(
        "docs/reproduction.md",
        _Q2,
        "online DDPG holds the goal on {},",
        "paper",
        (SeedCount(_ACRO, "DDPG", _ACRO_GOAL),),
    ),
    QuotedCounts(
        "docs/reproduction.md",
        _Q2,
        "where SAC on PPS data holds it on {} (and",
        "paper",
        (SeedCount(_ACRO, "PPS", _ACRO_GOAL),),
    ),
    QuotedCounts(
        "docs/reproduction.md",
        "## Where it stands",
        "on the Acrobot DDPG covers more on {} seeds.**",
        "paper",
        (_ACRO_DDPG_ABOVE_PPS,),
    ),
    QuotedCounts(
        "docs/reproduction.md",
        "## Where it stands",
        "DDPG covers more than every PPS seed on {} (",
        "paper",
        (_ACRO_DDPG_ABOVE_PPS,),
    ),
    QuotedCounts(
        "docs/reproduction.md",
        "## Paper preset",
        "against 0.1; above every PPS seed on {}, at",
        "paper",
        (_ACRO_DDPG_ABOVE_PPS,),
    ),
    QuotedCounts(
        "docs/reproduction.md",
        "## Paper preset",
        "On the Acrobot, DDPG covers more on {} seeds (",
        "paper",
        (_ACRO_DDPG_ABOVE_PPS,),
    ),
    QuotedCounts(
        "docs/reproduction.md",
        "## Paper preset",
        "So PPS holds the Acrobot's goal at the end on {} seeds, and its median",
        "paper",
        (SeedCount(_ACRO, "PPS", _ACRO_GOAL),),
    ),
)


def count_text(count: int, total: int) -> str:
    """``(3, 4)`` as ``three of four``; ``all six`` for every one of six, ``none of four``."""
    assert 0 <= count <= total < len(COUNT_WORDS), (count, total)
    if count == total:
        return f"all {COUNT_WORDS[total]}"
    return f"{COUNT_WORDS[count]} of {COUNT_WORDS[total]}"


def seed_count(results: str, wanted: SeedCount) -> tuple[int, int]:
    """How many of ``wanted``'s seeds are above its threshold, and how many have run."""
    source, tables = results_tables(results, wanted.table)
    table = tables[1]

    def values(method: str) -> list[float]:
        row = next((r for r in table[1:] if r[:2] == [wanted.env, method]), None)
        assert row, f"{rel(source)}: no by-seed row {wanted.env} / {method}"
        return [float(cell) for cell in row[2:] if cell != "-"]

    above = wanted.above
    threshold = max(values(above)) if isinstance(above, str) else above
    mine = values(wanted.method)
    return sum(value > threshold for value in mine), len(mine)


def count_texts(quoted: QuotedCounts) -> list[str]:
    """The counts ``quoted`` names, as prose (:func:`count_text`)."""
    return [count_text(*seed_count(quoted.results, wanted)) for wanted in quoted.counts]


def counts_pattern(template: str) -> re.Pattern[str]:
    """:func:`phrase_pattern` with a group per ``{}`` that matches a :func:`count_text`."""
    return phrase_pattern(template, r"(?:all|\w+\s+of)\s+\w+")


@pytest.mark.parametrize("quoted", QUOTED_COUNTS, ids=_id)
def test_prose_counts_the_seeds_past_each_threshold(quoted: QuotedCounts) -> None:
    """A count of seeds a sentence gives is what the committed by-seed tables hold."""
    pattern = counts_pattern(quoted.template)
    got = _phrase_groups(quoted.page, quoted.heading, pattern, quoted.template)
    want = count_texts(quoted)
    assert got == want, (
        f"{quoted.page}: {quoted.template!r} counts {got}, "
        f"results/{quoted.results}/{'+'.join(sorted({c.table for c in quoted.counts}))} {want} "
        "(python -m tests.sync_quoted_tables writes them in)"
    )


def test_count_text_and_seed_count_read_as_the_prose_does() -> None:
    assert count_text(3, 4) == "three of four" and count_text(0, 4) == "none of four"
    assert count_text(6, 6) == "all six" and count_text(1, 9) == "one of nine"
    assert counts_pattern("on {} (median").search("on three\nof four (median").groups() == (
        "three\nof four",
    )
    with (REPO / "baselines" / "results" / "paper" / "coverage.csv").open() as f:
        rows = [r for r in csv.DictReader(f) if r["env"] == "Acrobot-cont"]
    cover = {
        c: [float(r["coverage"]) for r in rows if r["collector"] == c] for c in ("ddpg", "pps")
    }
    above = sum(value > max(cover["pps"]) for value in cover["ddpg"])  # from the raw records
    assert seed_count("paper", _ACRO_DDPG_ABOVE_PPS) == (above, len(cover["ddpg"]))
    assert seed_count("paper", SeedCount(_ACRO, "PPS", "PPS", "coverage.md"))[0] == 0


DESCRIBE_LINES = ("remaining", "at the pace", "on this host")
"""The lines of ``--describe``'s progress block whose hours the summary quotes, in order."""

_DESCRIBE_HOURS = re.compile(r"^\s*(?P<line>[a-z ]+?)\s+~[\d,]+ worker-minutes, ~(?P<h>[\d.]+) h ")


def describe_hours(path: Path) -> list[str]:
    """The hours of :data:`DESCRIBE_LINES` in the ``--describe`` block of ``path``."""
    block = describe_block(path)
    hours = {}
    for line in block.code.splitlines():
        m = _DESCRIBE_HOURS.match(line)
        if m:
            hours[m["line"]] = m["h"]
    assert set(DESCRIBE_LINES) <= set(hours), f"{block.label}: lines {sorted(hours)}"
    return [hours[name] for name in DESCRIBE_LINES]


def describe_block(path: Path) -> Block:
    """The one ``--describe`` progress block of ``path``: the ``text`` fence of its output."""
    blocks = [
        b for b in parse_blocks(path) if b.lang == "text" and b.code.startswith("progress in ")
    ]
    assert len(blocks) == 1, f"{rel(path)}: {len(blocks)} --describe progress blocks, not 1"
    return blocks[0]


def test_baselines_page_quotes_the_speed_of_the_committed_describe_output() -> None:
    """docs/baselines.md's example of the speed factor is the one reproduction.md shows."""
    block = describe_block(REPO / "docs" / "reproduction.md")
    shown = re.search(r"measured rates x([\d.]+) \(this machine's speed\)", block.code)
    assert shown, f"{block.label}: no speed factor"
    template = (
        "(`at the reference machine's measured rates x{} (this machine's speed)` in "
        "docs/reproduction.md's `--describe` output)"
    )
    found = phrase_pattern(template).search((REPO / "docs" / "baselines.md").read_text())
    assert found, f"docs/baselines.md: no {template!r}"
    assert found.group(1) == shown.group(1), (
        f"docs/baselines.md quotes x{found.group(1)}, {block.label} shows x{shown.group(1)}"
    )


_PROGRESS_LINE = re.compile(
    r"^\s*(?P<stage>collect|offline)\s+(?P<done>\d+) of (?P<cells>\d+) cells finished, "
    r"(?P<left>\d+) to run",
    re.M,
)
"""A ``--describe`` block's ``collect`` or ``offline`` line: cells finished, of, to run."""


def describe_progress(block: Block) -> dict[str, tuple[int, int, int]]:
    """Each stage's (finished, cells, to run) as a ``--describe`` block's progress lines give."""
    return {
        m["stage"]: (int(m["done"]), int(m["cells"]), int(m["left"]))
        for m in _PROGRESS_LINE.finditer(block.code)
    }


def describe_left(path: Path) -> int:
    """How many cells the ``--describe`` block of ``path`` says are left to run."""
    block = describe_block(path)
    progress = describe_progress(block)
    assert len(progress) == 2, (
        f"{block.label}: {len(progress)} collect/offline progress lines, not 2"
    )
    return sum(left for _, _, left in progress.values())


_NOT_RUN_YET = "**Not run yet:**"
"""How the summary's bullet on the cells left to run begins."""


def assert_summary_has_no_not_run_yet_bullet(why: str) -> None:
    """docs/reproduction.md's summary has no :data:`_NOT_RUN_YET` bullet (``why``: none is left)."""
    summary = "\n".join(section_lines(REPO / "docs" / "reproduction.md", "## Where it stands"))
    assert _NOT_RUN_YET not in summary, f"the summary has a 'Not run yet' bullet; {why}"


def test_summary_quotes_the_hours_of_the_committed_describe_output() -> None:
    """What the summary says is left costs what the ``--describe`` block below says.

    Once the block says no cell is left, the summary has no "Not run yet" bullet.
    """
    if describe_left(REPO / "docs" / "reproduction.md") == 0:
        assert_summary_has_no_not_run_yet_bullet("the --describe block has no cell left")
        return
    template = (
        "(`--describe` below: about {} hours with 2 workers on this machine at its measured "
        "speed, about {} at the pace the finished cells kept, about {} at this machine's "
        "own pace)"
    )
    got = _phrase_groups(
        "docs/reproduction.md", "## Where it stands", phrase_pattern(template), template
    )
    want = describe_hours(REPO / "docs" / "reproduction.md")
    assert got == want, f"the summary quotes {got} hours, the --describe block {want}"


def test_summary_counts_the_indirect_cells_not_run_yet() -> None:
    """The "Not run yet" line counts the SAC(D_DDPG) and SAC(D_SAC) cells ``returns.md`` lacks.

    Where it lacks none, the summary has no such bullet.
    """
    _, tables = results_tables("paper", "returns.md")
    indirect = ("SAC(D_DDPG)", "SAC(D_SAC)")
    cells = [cell for row in tables[1][1:] if row[1] in indirect for cell in row[2:]]
    if "-" not in cells:
        assert_summary_has_no_not_run_yet_bullet("returns.md holds every indirect cell")
        return
    template = "that is {} of its {} cells"
    got = _phrase_groups(
        "docs/reproduction.md", "## Where it stands", phrase_pattern(template), template
    )
    want = [str(cells.count("-")), str(len(cells))]
    assert got == want, f"the summary counts {got} cells, returns.md lacks {want}"


def test_describe_block_counts_the_cells_the_committed_results_hold() -> None:
    """The ``--describe`` block's finished counts are those of ``baselines/results/paper``.

    Its ``re-collect`` line and its hours depend on the machine and its Minari root, but
    how many cells have finished is in the committed results; a grid run that adds some
    fails this until the block is run again.
    """
    from baselines.grid.cells import collect_cells, is_finished, offline_cells
    from baselines.grid.estimates import measured_paces
    from baselines.grid.presets import PRESETS

    block = describe_block(REPO / "docs" / "reproduction.md")
    progress = describe_progress(block)
    preset, out = PRESETS["paper"], REPO / "baselines" / "results" / "paper"
    for stage, cells in (("collect", collect_cells(preset)), ("offline", offline_cells(preset))):
        done = sum(is_finished(out, cell) for cell in cells)
        shown = progress.get(stage)
        assert shown, f"{block.label}: no {stage!r} line"
        assert shown == (done, len(cells), len(cells) - done), (
            f"{block.label} shows {stage} {shown[0]} of {shown[1]} cells finished, {shown[2]} to "
            f"run; the committed results hold {done} of {len(cells)} (rerun --describe after "
            "the grid run)"
        )
    timed = sum(map(len, measured_paces(preset, out).values()))  # what that line counts
    paced = re.search(r"at the pace of the (\d+) finished cells here", block.code)
    assert paced and int(paced.group(1)) == timed, (
        f"{block.label}: the 'at the pace' line names {paced and paced.group(1)} finished "
        f"cells, the committed results hold {timed} with a recorded time"
    )


_COLLECT_BULLET = re.compile(
    rf"^- \*\*DDPG and SAC, seed (?P<seed>\d+) on (?P<env>{'|'.join(ENV_PROSE.values())})\b"
    r"(?P<text>.*?)(?=^- \*\*|^#|\Z)",
    re.M | re.S,
)
"""A run bullet of ``reproduction.md`` for one env's DDPG and SAC collect cells of a seed."""


def test_collect_bullets_say_whether_their_offline_cells_ran() -> None:
    """A bullet on one seed's DDPG and SAC collections tells the truth about their offline cells.

    Where the committed results hold both offline cells, the bullet gives the command that
    ran them (``--stage offline`` or ``all``) and does not say they have not run; where
    they hold neither, it says nothing ran them and gives no ``--stage offline`` command
    (an ``all`` one may be there, for a run stopped before its offline stage). Three
    bullets said "have not run" for sessions after their cells had.
    """
    from baselines.grid.cells import Cell, is_finished
    from baselines.grid.presets import ENV_TITLES, PRESETS

    env_of_prose = {ENV_PROSE[title]: env for env, title in ENV_TITLES.items()}
    preset, out = PRESETS["paper"], REPO / "baselines" / "results" / "paper"
    page = (REPO / "docs" / "reproduction.md").read_text()
    bullets = list(_COLLECT_BULLET.finditer(page))
    assert len(bullets) >= 30, f"found {len(bullets)} collect bullets; has their title changed?"
    for bullet in bullets:
        seed, env = int(bullet["seed"]), env_of_prose[bullet["env"]]
        text, title = " ".join(bullet["text"].split()), f"seed {seed} on {bullet['env']}"
        finished = [
            is_finished(out, Cell("offline", env, collector, seed, learner))
            for collector in ("ddpg", "sac")
            for learner in preset.learners
        ]
        command = re.search(
            rf"--stage (?:offline|all) --collectors ddpg sac --seeds {seed} --envs "
            rf"(?:\S+ )*{re.escape(env)}(?: |`|$)",
            text,
        )
        if all(finished):
            assert "offline cells have not run" not in text, f"{title}: its offline cells ran"
            assert command, f"{title}: no command for the offline cells that ran"
        else:
            assert not any(finished), f"{title}: one of its two offline cells ran"
            stopped = command and "--stage all" in command[0]  # a run stopped before them
            assert (not command or stopped) and "offline cells ran" not in text, (
                f"{title}: its offline cells have not run"
            )


_OWN_PACE = re.compile(
    r"^\s*on this host .*? at the pace of the (?P<cells>\d+) of them that ran on a machine like "
    r"this one [^\n]*?(?:; (?P<borrowed>\d+) cells? of a kind or env this host has not run at "
    r"the pace above x(?P<relative>[\d.]+) |$)",
    re.M,
)
"""The ``on this host`` line of a ``--describe`` block: its cells, and those it scales."""

_OWN_PACE_PROSE = (
    ("cells", "The `on this host` line rests on the {} cells whose records name"),
    ("relative", "By the median they ran at {} of the pace of all the cells of their kind"),
    ("relative", "(the line's `x{}`)"),
    ("borrowed", "the line scales the {} cells of kinds and envs this machine has not run"),
)
"""What the paragraph under the ``--describe`` block repeats of its ``on this host`` line."""


def test_describe_paragraph_repeats_the_blocks_own_host_counts() -> None:
    """The paragraph that explains the ``on this host`` line quotes that line's numbers.

    How many cells ran on a machine like the one the block was run on, the factor it scales
    the others by, and how many it scales: a rerun of ``--describe`` on another machine
    changes all three, and the paragraph has to say so too.
    """
    page = REPO / "docs" / "reproduction.md"
    block = describe_block(page)
    line = _OWN_PACE.search(block.code)
    lines = page.read_text().splitlines()
    closing = block.line + len(block.code.splitlines())  # 0-based index of the closing fence
    after = "\n".join(lines[closing + 1 :]).split("\n#", 1)[0]  # up to the next heading
    if line is None:
        assert "on this host` line rests on" not in after, (
            f"{block.label} has no 'on this host' line, but the paragraph after it explains one"
        )
        return
    for key, template in _OWN_PACE_PROSE:
        want = line[key]
        found = phrase_pattern(template).search(after)
        if want is None:
            assert found is None, f"{block.label} scales no cells, the paragraph says {template!r}"
            continue
        assert found, f"docs/reproduction.md: no {template!r} after {block.label}"
        assert found.group(1) == want, (
            f"the paragraph after {block.label} says {found.group(0)!r}; the block has {want}"
        )


_ROW_KEY = {"env", "environment"}
"""Titles of the first column: the row's env, the key rows are matched by."""
_SUB_KEY = {"collector", "method"}
"""Title of a second key column (the "By seed" tables have a row per env and method)."""


def _key_columns(header: list[str]) -> int:
    """How many leading columns name a row: the env, and a collector or method if given."""
    return 2 if len(header) > 1 and header[1].lower() in _SUB_KEY else 1


def markdown_tables(lines: list[str]) -> list[list[list[str]]]:
    """The tables of ``lines``: each a list of rows of stripped cells, rule rows dropped."""
    tables: list[list[list[str]]] = []
    current: list[list[str]] = []
    for line in [*lines, ""]:
        if line.startswith("|"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if not all(re.fullmatch(r":?-+:?", c) for c in cells):
                current.append(cells)
        elif current:
            tables.append(current)
            current = []
    return tables


def section_lines(path: Path, heading: str) -> list[str]:
    """The lines of the section under the first heading that starts with ``heading``.

    The section ends at the next heading of its level or above; ``[]`` if there is none.
    Code fences are left out (:func:`prose_lines`), so a ``# comment`` in one is no heading.
    """
    return [line for _, line in section(path.read_text(encoding="utf-8").splitlines(), heading)]


def section(lines: list[str], heading: str) -> list[tuple[int, str]]:
    """:func:`section_lines` of a page given as its lines, each with its line number.

    A fence line is ``""`` (it ends a table); the lines inside fences are left out.
    """
    level = len(heading) - len(heading.lstrip("#"))
    numbered = [(n, line or "") for n, line in _prose(lines)]
    for i, (_, line) in enumerate(numbered):
        if line.startswith(heading):
            for j in range(i + 1, len(numbered)):
                m = re.match(r"^(#+) ", numbered[j][1])
                if m and len(m.group(1)) <= level:
                    return numbered[i + 1 : j]
            return numbered[i + 1 :]
    return []


def _has_values(table: list[list[str]], column: int) -> bool:
    """Whether a column of ``table`` (header row first) holds anything but ``-``."""
    return any(row[column] != "-" for row in table[1:])


def _leading_number(cell: str) -> float | None:
    m = re.match(rf"^\**({_NUMBER_TEXT})", cell)
    return float(m.group(1)) if m else None


def bolds(table: list[list[str]]) -> bool:
    """Whether a table (header row first) bolds any cell past its first column."""
    return any("**" in c for row in table[1:] for c in row[1:])


def _our_columns(header: list[str]) -> list[int]:
    """This reproduction's median columns: not the row's name, the paper's, or ``seeds``."""
    return [i for i, t in enumerate(header) if i and "(paper)" not in t and t != "seeds"]


def best_medians(header: list[str], row: list[str]) -> set[int]:
    """Indices of the cells of ``row`` that hold its best median (:func:`_our_columns`)."""
    values = {i: _leading_number(row[i]) for i in _our_columns(header)}
    best = max((v for v in values.values() if v is not None), default=None)
    return {i for i, v in values.items() if v is not None and v == best}


def bold_errors(table: list[list[str]]) -> list[str]:
    """Rows whose bold cells are not their best medians (``[]`` if nothing is bold).

    The best medians are :func:`best_medians`; only this reproduction's columns count.
    """
    if not bolds(table):
        return []
    errors = []
    for row in table[1:]:
        bold = {i for i in _our_columns(table[0]) if row[i].startswith("**")}
        want = best_medians(table[0], row)
        if bold != want:
            names = table[0]
            errors.append(
                f"{row[0]}: bold {[names[i] for i in sorted(bold)]}, "
                f"best {[names[i] for i in sorted(want)]}"
            )
    return errors


@pytest.mark.parametrize(
    "quoted", QUOTED_TABLES, ids=lambda q: f"{q.page}:{q.results}/{q.table}:{q.index}"
)
def test_quoted_results_tables_equal_the_committed_ones(quoted: Quoted) -> None:
    """A number copied onto a page by hand is the number the results table holds."""
    tables = markdown_tables(section_lines(REPO / quoted.page, quoted.heading))
    assert len(tables) > quoted.index, (
        f"{quoted.page}: no table {quoted.index} under {quoted.heading!r}"
    )
    page = tables[quoted.index]
    source, results = results_tables(quoted.results, quoted.table)
    assert len(results) > quoted.source_index, f"{rel(source)}: no table {quoted.source_index}"
    committed = results[quoted.source_index]
    assert page[0][0].lower() in _ROW_KEY and committed[0][0].lower() in _ROW_KEY
    n_key = _key_columns(committed[0])
    assert _key_columns(page[0]) == n_key, f"{quoted.page}: key columns differ from {rel(source)}"
    renames = dict(quoted.renames)
    titles = [renames.get(t, t) for t in page[0]]
    missing = [t for t in titles[n_key:] if t not in committed[0]]
    assert not missing, f"{quoted.page}: columns {missing} are not in {rel(source)}"
    if n_key == 2:  # a by-seed table: a seed that ran is on the page
        left_out = [
            t for j, t in enumerate(committed[0]) if t not in titles and _has_values(committed, j)
        ]
        assert not left_out, f"{quoted.page}: leaves out the seeds {left_out} of {rel(source)}"
    rows = {
        " / ".join(row[:n_key]): dict(zip(committed[0], row, strict=True)) for row in committed[1:]
    }
    keys = [" / ".join(r[:n_key]) for r in page[1:]]
    assert keys == list(rows), f"{quoted.page}: rows differ from {rel(source)}"
    differ = [
        f"{key} / {title}: page {cell!r}, {quoted.table} {rows[key][title]!r}"
        for key, row in zip(keys, page[1:], strict=True)
        for title, cell in zip(titles[n_key:], row[n_key:], strict=True)
        if cell.replace("**", "") != rows[key][title]
    ]
    assert not differ, f"{quoted.page} quotes {rel(source)} wrongly:\n" + "\n".join(differ)
    errors = bold_errors(page)
    assert not errors, f"{quoted.page}: bold is not the row's best:\n" + "\n".join(errors)


VERBATIM_TABLES = (("docs/planner.md", "## Coverage at 10^5 transitions", "coverage_pps.md"),)
"""Tables a page copies whole, cell for cell: (page, heading, ``baselines/results/`` file).

Their rows are keyed by more than the env (the arm has a row per horizon), so
:data:`QUOTED_TABLES`' env-keyed comparison does not fit them.
"""


@pytest.mark.parametrize("page, heading, table", VERBATIM_TABLES)
def test_verbatim_tables_equal_the_committed_ones(page: str, heading: str, table: str) -> None:
    """A results table copied whole onto a page is the committed one, row for row."""
    tables = markdown_tables(section_lines(REPO / page, heading))
    assert tables, f"{page}: no table under {heading!r}"
    source = REPO / "baselines" / "results" / table
    committed = markdown_tables(source.read_text(encoding="utf-8").splitlines())[0]
    assert tables[0] == committed, (
        f"{page} under {heading!r} differs from {rel(source)} "
        "(copy it from `python baselines/coverage_grid.py --summary` of its CSV)"
    )


def test_section_lines_end_at_a_heading_not_at_a_comment_in_code(tmp_path) -> None:
    page = tmp_path / "page.md"
    page.write_text("## A\n```bash\n# a comment\n```\n| env |\n### A.1\n| x |\n## B\n| y |\n")
    assert markdown_tables(section_lines(page, "## A")) == [[["env"]], [["x"]]]
    assert markdown_tables(section_lines(page, "### A.1")) == [[["x"]]]
    assert section_lines(page, "## C") == []


def test_markdown_tables_and_bold_check_catch_what_they_should() -> None:
    lines = [
        "text",
        "| env | A | A (paper) | B |",
        "|---|---|---|---|",
        "| x | **2.0** (1) | 9.0 | 1.5 |",
    ]
    lines += ["", "| env | A |", "|---|---|", "| y | 3 |"]
    first, second = markdown_tables(lines)
    assert first == [["env", "A", "A (paper)", "B"], ["x", "**2.0** (1)", "9.0", "1.5"]]
    assert second == [["env", "A"], ["y", "3"]]
    assert bold_errors(first) == []  # the paper's 9.0 is not ours
    wrong = [first[0], ["x", "**2.0** (1)", "9.0", "2.5"]]
    assert bold_errors(wrong) == ["x: bold ['A'], best ['B']"]
    tie = [first[0], ["x", "**-0.0**", "9.0", "-0.0"]]
    assert bold_errors(tie) == ["x: bold ['A'], best ['A', 'B']"]


# ------------------------------------------------------------------------ api page


def test_api_md_is_current() -> None:
    current = (REPO / "docs" / "api.md").read_text(encoding="utf-8")
    assert current == gen_api.render(), (
        "docs/api.md differs from the code's public API and docstrings; regenerate it "
        f"from the repository root with:  {gen_api.REGENERATE}"
    )
