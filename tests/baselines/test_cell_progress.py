"""The progress file a grid cell's worker writes and the line its driver prints."""

import json

import pytest

from baselines.cell_progress import (
    Progress,
    ProgressWriter,
    minutes_text,
    progress_line,
    read_progress,
)
from baselines.curves import CurvePoint


class _Clock:
    def __init__(self, t=1000.0):
        self.t = t

    def __call__(self):
        return self.t


def test_writer_phases_throttle_and_evaluations(tmp_path):
    path = tmp_path / "p" / "cell.json"
    clock = _Clock()
    writer = ProgressWriter(path, min_interval_s=5.0, clock=clock)
    writer.update(10)  # before a phase: nothing to say
    assert not path.exists()
    writer.start("collecting", 100, "env steps")
    assert read_progress(path) == Progress("collecting", "env steps", 0, 100, 1000.0, 1000.0)
    clock.t = 1002.0
    writer.update(5)  # within 5 s of the last write: kept for later
    assert read_progress(path).done == 0
    clock.t = 1006.0
    writer.update(8)
    assert (read_progress(path).done, read_progress(path).time) == (8, 1006.0)
    clock.t = 1007.0
    writer.point(CurvePoint(step=10, returns=(-3.0, -1.0)))  # an evaluation: written at once
    got = read_progress(path)
    assert (got.done, got.eval_step, got.eval_return) == (10, 10, -2.0)
    clock.t = 1100.0
    writer.start("training", 200, "updates")  # a new phase forgets the last one's eval
    got = read_progress(path)
    assert (got.phase, got.done, got.total, got.eval_return) == ("training", 0, 200, None)
    assert json.loads(path.read_text())["phase_started"] == 1100.0
    assert not list(path.parent.glob(".*tmp*"))  # written by rename
    writer.close()
    assert not path.exists()
    writer.close()  # twice is fine


def test_writer_without_a_path_or_a_writable_place_never_fails(tmp_path):
    quiet = ProgressWriter(None)
    quiet.start("collecting", 10, "env steps")
    quiet.point(CurvePoint(step=0, returns=(1.0,)))
    quiet.close()
    blocker = tmp_path / "file"
    blocker.write_text("")
    stuck = ProgressWriter(blocker / "cell.json")  # its parent is a file
    stuck.start("collecting", 10, "env steps")
    stuck.update(5, 1.0)
    stuck.close()
    assert read_progress(blocker / "cell.json") is None


@pytest.mark.parametrize("text", ["", "{", "[]", '{"phase": "x"}', '{"nonsense": 1}'])
def test_unreadable_progress_is_none(tmp_path, text):
    path = tmp_path / "cell.json"
    path.write_text(text)
    assert read_progress(path) is None
    assert read_progress(tmp_path / "missing.json") is None


def test_time_left_at_the_pace_so_far():
    # 25 of 100 steps in 100 s: 4 s a step, 300 s for the other 75
    p = Progress("training", "updates", 25, 100, phase_started=0.0, time=100.0)
    assert p.seconds_left(100.0) == pytest.approx(300.0)
    assert p.seconds_left(130.0) == pytest.approx(270.0)  # 30 s since that report
    assert p.seconds_left(1000.0) == 0.0  # overdue: not negative
    assert Progress("training", "updates", 0, 100, 0.0, 50.0).seconds_left(60.0) is None


def test_progress_line():
    p = Progress("collecting", "env steps", 35_000, 100_000, 0.0, 31 * 60.0, 35_000, -312.4321)
    assert progress_line("collect Acrobot-cont/ddpg-s2", p, 31 * 60.0, now=31 * 60.0) == (
        "collect Acrobot-cont/ddpg-s2: collecting, 35,000 of 100,000 env steps (35 %) in "
        "31 min, ~58 min left at this pace; return -312.4 at step 35,000"
    )
    start = Progress("re-collecting its dataset", "env steps", 0, 100_000, 0.0, 0.0)
    assert progress_line("offline X", start, 20.0, now=20.0) == (
        "offline X: re-collecting its dataset, 0 of 100,000 env steps (0 %) in <1 min"
    )
    assert progress_line("collect Y", None, 125.0) == (
        "collect Y: running for 2 min, no progress reported yet"
    )


@pytest.mark.parametrize(
    ("seconds", "approx", "text"),
    [(59, True, "<1 min"), (60, True, "~1 min"), (5399, False, "90 min"), (5400, True, "~1.5 h")],
)
def test_minutes_text(seconds, approx, text):
    assert minutes_text(seconds, approx) == text
