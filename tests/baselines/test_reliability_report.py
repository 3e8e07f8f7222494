"""The reliability report reads the step count off the CLI's real progress bar."""

from __future__ import annotations

import io

import pytest
from tqdm import tqdm

from baselines.reliability_report import bar_count


@pytest.mark.parametrize("steps", [0, 7, 812, 999, 1_000, 14_995, 29_999, 30_000])
def test_bar_count_reads_what_tqdm_writes(steps: int) -> None:
    """Made as ``pps-explore`` makes its bar (unit_scale, a desc with digits, a postfix)."""
    out = io.StringIO()
    bar = tqdm(
        total=30_000,
        unit="step",
        unit_scale=True,
        file=out,
        desc="pps_explore/DoubleIntegrator-v0",
        mininterval=0,
    )
    bar.update(steps)
    bar.set_postfix(nodes=1234, refresh=True)
    bar.close()
    count = bar_count(out.getvalue().encode())
    assert count is not None
    # tqdm shows three significant digits from 1,000 on (14,995 as 15.0k)
    assert abs(count - steps) <= (50 if steps >= 1_000 else 0)


def test_no_bar_no_count() -> None:
    assert bar_count(b"pps-explore: error: interrupted before exploring") is None
