"""one_line: an exception as the one line the commands print."""

import pytest

from baselines.cli_common import one_line


class _TaskError(Exception):
    """Like Ray's RayTaskError: its own text is a traceback; ``cause`` is the task's error."""

    def __init__(self, cause: BaseException) -> None:
        super().__init__("ray::run_cell() (pid=12, ip=10.0.0.1)\nTraceback ...")
        self.cause = cause


@pytest.mark.parametrize(
    ("exc", "line"),
    [
        (ValueError("bad seed\nmore detail"), "ValueError: bad seed"),
        (RuntimeError("  padded  "), "RuntimeError: padded"),
        (KeyError(), "KeyError"),
        (_TaskError(OSError("disk full")), "OSError: disk full"),
    ],
)
def test_one_line_is_the_type_and_the_first_line_of_the_message(exc, line):
    assert one_line(exc) == line
