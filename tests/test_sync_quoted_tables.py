"""The table-sync tool rebuilds exactly what ``tests/test_docs.py`` checks."""

from __future__ import annotations

from tests.helpers import REPO
from tests.sync_quoted_tables import (
    _with_counts,
    _with_medians,
    _with_seeds,
    main,
    synced,
    table_spans,
)
from tests.test_docs import (
    QUOTED_COUNTS,
    QUOTED_MEDIANS,
    QUOTED_SEEDS,
    QUOTED_TABLES,
    count_texts,
    counts_pattern,
    median_texts,
    phrase_pattern,
    seed_list_text,
    seeds_pattern,
)

PAGE = REPO / "docs" / "reproduction.md"


def test_it_leaves_the_committed_pages_as_they_are() -> None:
    quoted = (*QUOTED_TABLES, *QUOTED_MEDIANS, *QUOTED_SEEDS, *QUOTED_COUNTS)
    for page in sorted({REPO / q.page for q in quoted}):
        assert synced(page) == page.read_text(encoding="utf-8"), page
    assert main(["--check"]) == 0


def test_it_rebuilds_a_stale_cell_and_a_wrong_bold() -> None:
    text = PAGE.read_text(encoding="utf-8")
    row = next(
        line
        for line in text.splitlines()
        if line.startswith("| 1D Double Integrator | ") and "**" in line
    )
    damaged = text.replace(row, row.replace("**", ""), 1)
    by_seed = next(
        line for line in text.splitlines() if line.startswith("| 1D Double Integrator | PPS | ")
    )
    cells = by_seed.split(" | ")
    cells[2] = "0.0"
    damaged = damaged.replace(by_seed, " | ".join(cells), 1)
    assert damaged != text
    assert synced(PAGE, damaged) == text


def test_table_spans_skip_code_fences_and_end_at_the_next_heading() -> None:
    lines = ["## A", "```", "| not a table |", "# not a heading", "```", "| t1 |", "|---|"]
    lines += ["", "### A.1", "| t2 |", "## B", "| t3 |"]
    assert table_spans(lines, "## A") == [(5, 7), (9, 10)]
    assert table_spans(lines, "### A.1") == [(9, 10)]
    assert table_spans(lines, "## C") == []


def test_it_adds_a_seed_column_the_committed_table_fills() -> None:
    text = PAGE.read_text(encoding="utf-8")
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("| env | method | 0 | 1 |"))
    end = next(i for i in range(start, len(lines)) if not lines[i].startswith("|"))
    shrunk = [line.rsplit(" | ", 1)[0] + " |" for line in lines[start:end]]
    shrunk[1] = "|" + "---|" * (lines[start].count("|") - 2)
    damaged = "\n".join([*lines[:start], *shrunk, *lines[end:]]) + "\n"
    assert damaged != text and damaged.splitlines()[start] != lines[start]
    assert synced(PAGE, damaged) == text


def test_it_writes_a_moved_median_into_its_phrase_and_keeps_the_line_breaks() -> None:
    text = PAGE.read_text(encoding="utf-8")
    quoted = next(q for q in QUOTED_MEDIANS if "DDPG's median" in q.template)
    found = phrase_pattern(quoted.template).search(text)
    assert found and list(found.groups()) == median_texts(quoted)
    stale = text[: found.start(1)] + "99.9" + text[found.end(1) : found.start(3)]
    stale += "0.7" + text[found.end(3) :]  # as the prose read before a grid run
    assert synced(PAGE, stale) == text
    wrapped = stale.replace(" against PPS's", "\nagainst PPS's", 1)  # a reflowed sentence
    assert synced(PAGE, wrapped) == text.replace(" against PPS's", "\nagainst PPS's", 1)


def test_a_median_phrase_is_rewritten_only_in_its_section_and_outside_code() -> None:
    """Where the test reads it: not in a code block, not under the next heading."""
    template = "medians {} and {} %"
    lines = ["## A", "```", "medians 1.0 and 2.0 %", "```", "text medians 3.0 and", "4.0 % end"]
    lines += ["## B", "medians 5.0 and 6.0 %"]
    text = "\n".join(lines) + "\n"
    want = text.replace("medians 3.0 and\n4.0 %", "medians 7.5 and\n-0.1 %")
    assert _with_medians(text, "## A", template, ["7.5", "-0.1"]) == want
    after = "\n".join(["## A", "no phrase here", *lines[6:]]) + "\n"
    assert _with_medians(after, "## A", template, ["7.5", "-0.1"]) == after
    fenced = "\n".join(["## A", *lines[1:4], *lines[6:]]) + "\n"
    assert _with_medians(fenced, "## A", template, ["7.5", "-0.1"]) == fenced
    two = "## A\nmedians 3.0 and 4.0 %, medians 8.0 and 9.0 %\n"  # the first only
    assert _with_medians(two, "## A", template, ["10.25", "1"]) == two.replace(
        "3.0 and 4.0", "10.25 and 1"
    )


def test_it_writes_the_seeds_that_have_run_into_their_phrase() -> None:
    text = PAGE.read_text(encoding="utf-8")
    quoted = QUOTED_SEEDS[0]
    found = seeds_pattern(quoted.template).search(text)
    want = [seed_list_text(s) for s in quoted.lists]
    assert found and [" ".join(g.split()) for g in found.groups()] == want
    stale = text[: found.start(2)] + "0-1 (0-2\non the car)" + text[found.end(2) :]
    assert synced(PAGE, stale) == text  # as a sentence read before a grid run, reflowed


def test_a_seed_list_over_a_line_break_is_written_on_its_first_line() -> None:
    template = "at seeds {}, and"
    text = "## A\nrun at seeds 0-1 (0-2\non the car), and more\n## B\nat seeds 5, and\n"
    want = "## A\nrun at seeds 0-3, and more\n## B\nat seeds 5, and\n"
    assert _with_seeds(text, "## A", template, ["0-3"]) == want
    fenced = "## A\nat seeds 1\n```\nx\n```\n2, and\n"  # across a code block: left alone
    assert _with_seeds(fenced, "## A", template, ["0-3"]) == fenced


def test_it_writes_the_seed_counts_into_their_phrase() -> None:
    text = PAGE.read_text(encoding="utf-8")
    quoted = next(q for q in QUOTED_COUNTS if "holds it at the end on" in q.template)
    found = counts_pattern(quoted.template).search(text)
    assert found and [" ".join(g.split()) for g in found.groups()] == count_texts(quoted)
    stale = text[: found.start(3)] + "two of\nfive" + text[found.end(3) :]  # before a run
    assert stale != text and synced(PAGE, stale) == text
    template = "holds it on {}; and"
    short = "## A\nit holds it on three of\nsix; and more\n## B\nholds it on one of two; and\n"
    want = "## A\nit holds it on all seven; and more\n## B\nholds it on one of two; and\n"
    assert _with_counts(short, "## A", template, ["all seven"]) == want
