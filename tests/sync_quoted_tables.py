"""Copy the committed results tables into the pages that quote them.

``tests/test_docs.py`` checks that every table listed in its ``QUOTED_TABLES`` equals,
cell for cell, the committed ``baselines/results/<dir>/coverage.md`` or ``returns.md``
it quotes, and that a table's bold cells are each row's best medians, and that each
phrase of ``QUOTED_MEDIANS`` gives the medians it names (or their gaps, one seed's
final return or count past the threshold, or PPS's probability of improvement and its
p), each of ``QUOTED_SEEDS`` the seeds that have run (or how many), and each of
``QUOTED_COUNTS`` how many seeds are past a threshold (a return or a coverage). After a
grid run changes those files, this rewrites the quoted tables and those phrases'
numbers, seed lists and counts from them so that nobody copies them by hand::

    .venv/bin/python -m tests.sync_quoted_tables          # rewrite the pages
    .venv/bin/python -m tests.sync_quoted_tables --check  # exit 1 if one is stale

A page keeps its own header row (its column titles, renamed ones included) and its
choice of columns, but for a "By seed" table a seed's column that the committed table
fills is added; its rows become the committed table's rows, in their order. A page
table that bolds anything gets each row's best median bolded again (the rule that
``bold_errors`` checks); one that bolds nothing stays plain. The rest of the prose
around the tables (the other counts and seed lists, what a number means) is left to the
person who runs it.
"""

from __future__ import annotations

import argparse
import bisect
import re
import sys
from pathlib import Path

from tests.helpers import REPO
from tests.test_docs import (
    _NUMBER_TEXT,
    QUOTED_COUNTS,
    QUOTED_MEDIANS,
    QUOTED_SEEDS,
    QUOTED_TABLES,
    Quoted,
    _has_values,
    _key_columns,
    best_medians,
    bolds,
    count_texts,
    counts_pattern,
    markdown_tables,
    median_texts,
    phrase_pattern,
    results_tables,
    section,
    seed_list_text,
    seeds_pattern,
)

_NUMBER = re.compile(rf"^({_NUMBER_TEXT})")


def table_spans(lines: list[str], heading: str) -> list[tuple[int, int]]:
    """``(start, end)`` line indices of each table in the section ``heading`` opens.

    The section is the one ``tests.test_docs.section_lines`` reads (code fences left out).
    """
    spans: list[tuple[int, int]] = []
    for number, line in section(lines, heading):
        if not line.startswith("|"):
            continue
        if spans and spans[-1][1] == number - 1:
            spans[-1] = (spans[-1][0], number)
        else:
            spans.append((number - 1, number))
    return spans


def _bold_best(header: list[str], row: list[str]) -> list[str]:
    """``row`` with the leading number of each of its best medians in bold."""
    bold = best_medians(header, row)
    return [_NUMBER.sub(r"**\1**", c, count=1) if i in bold else c for i, c in enumerate(row)]


def rendered(quoted: Quoted, page_table: list[list[str]], page_header_line: str) -> list[str]:
    """The lines of the page's table rebuilt from the committed one it quotes."""
    committed = results_tables(quoted.results, quoted.table)[1][quoted.source_index]
    renames = dict(quoted.renames)
    titles = [renames.get(t, t) for t in page_table[0]]
    n_key = _key_columns(committed[0])
    columns = list(range(n_key)) + [committed[0].index(t) for t in titles[n_key:]]
    header = page_table[0]
    if n_key == 2:  # a by-seed table: add the seeds that have run since
        added = [
            j
            for j, t in enumerate(committed[0])
            if j >= n_key and j not in columns and _has_values(committed, j)
        ]
        if added:
            columns = sorted([*columns, *added])
            header = header[:n_key] + [committed[0][j] for j in columns[n_key:]]
            page_header_line = "| " + " | ".join(header) + " |"
    bold = bolds(page_table)
    out = [page_header_line, "|" + "---|" * len(columns)]
    for row in committed[1:]:
        cells = [row[i] for i in columns]
        if bold:
            cells = _bold_best(header, cells)
        out.append("| " + " | ".join(cells) + " |")
    return out


def synced(page: Path, text: str | None = None) -> str:
    """The text of ``page`` (or ``text``, given as its text) with its quoted tables rebuilt."""
    if text is None:
        text = page.read_text(encoding="utf-8")
    lines = text.splitlines()
    for quoted in QUOTED_TABLES:
        if REPO / quoted.page != page:
            continue
        start, end = table_spans(lines, quoted.heading)[quoted.index]
        table = markdown_tables(lines[start:end])[0]
        lines[start:end] = rendered(quoted, table, lines[start])
    text = "\n".join(lines) + "\n"
    for medians in QUOTED_MEDIANS:
        if REPO / medians.page == page:
            text = _with_medians(text, medians.heading, medians.template, median_texts(medians))
    for seeds in QUOTED_SEEDS:
        if REPO / seeds.page == page:
            lists = [seed_list_text(wanted) for wanted in seeds.lists]
            text = _with_seeds(text, seeds.heading, seeds.template, lists)
    for counts in QUOTED_COUNTS:
        if REPO / counts.page == page:
            text = _with_counts(text, counts.heading, counts.template, count_texts(counts))
    return text


def _with_medians(text: str, heading: str, template: str, numbers: list[str]) -> str:
    """``text`` with the first ``template`` phrase under ``heading`` giving ``numbers``.

    The phrase is looked for where ``tests/test_docs.py`` looks for it: in the section the
    heading opens, code fences left out (:func:`tests.test_docs.section`), so a phrase
    after the section, or in a code block, is never the one rewritten. Unchanged if the
    heading or the phrase is missing (``tests/test_docs.py`` says so).
    """
    return _with_groups(text, heading, phrase_pattern(template), numbers)


def _with_seeds(text: str, heading: str, template: str, lists: list[str]) -> str:
    """``text`` with the first ``template`` phrase under ``heading`` giving ``lists``.

    As :func:`_with_medians`, for the seed lists of a ``QUOTED_SEEDS`` phrase; a list
    that ran over a line break is written on the first of its lines.
    """
    return _with_groups(text, heading, seeds_pattern(template), lists)


def _with_counts(text: str, heading: str, template: str, counts: list[str]) -> str:
    """``text`` with the first ``template`` phrase under ``heading`` giving ``counts``.

    As :func:`_with_seeds`, for the seed counts of a ``QUOTED_COUNTS`` phrase.
    """
    return _with_groups(text, heading, counts_pattern(template), counts)


def _with_groups(text: str, heading: str, pattern: re.Pattern[str], values: list[str]) -> str:
    """``text`` with the groups of ``pattern``'s first match under ``heading`` replaced."""
    lines = text.splitlines()
    numbered = section(lines, heading)
    starts, at = [], 0
    for _, line in numbered:
        starts.append(at)
        at += len(line) + 1
    found = pattern.search("\n".join(line for _, line in numbered))
    if found is None:
        return text
    for group in range(len(values), 0, -1):  # from the end, so the spans before hold
        begin, end = found.span(group)
        first, last = (bisect.bisect_right(starts, pos) - 1 for pos in (begin, end))
        if numbered[last][0] - numbered[first][0] != last - first:  # across a code block
            return text
        index = numbered[first][0] - 1
        head = lines[index][: begin - starts[first]]
        tail = lines[numbered[last][0] - 1][end - starts[last] :]
        lines[index : numbered[last][0]] = [head + values[group - 1] + tail]
    return "\n".join(lines) + ("\n" if text.endswith("\n") else "")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tests.sync_quoted_tables")
    parser.add_argument("--check", action="store_true", help="change nothing; exit 1 if stale")
    args = parser.parse_args(argv)
    stale = []
    quoted = (*QUOTED_TABLES, *QUOTED_MEDIANS, *QUOTED_SEEDS, *QUOTED_COUNTS)
    for page in sorted({REPO / q.page for q in quoted}):
        text = synced(page)
        if text != page.read_text(encoding="utf-8"):
            stale.append(page.relative_to(REPO).as_posix())
            if not args.check:
                page.write_text(text, encoding="utf-8")
    verb = "stale" if args.check else "rewritten"
    current = "all quoted tables, medians, seed lists and counts are current"
    print(f"{verb}: {', '.join(stale)}" if stale else current)
    return 1 if stale and args.check else 0


if __name__ == "__main__":
    sys.exit(main())
