"""one_line: an exception as the one line the commands print; console_script: which CLI."""

import sys
from pathlib import Path

import pytest

from baselines.cli_common import console_script, one_line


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


def test_console_script_is_the_one_beside_this_interpreter():
    script = Path(console_script())
    assert script.parent == Path(sys.executable).parent
    assert script.name == "pps-explore"


def test_console_script_falls_back_to_the_bare_name_when_none_is_installed():
    assert console_script("no-such-script-xyz") == "no-such-script-xyz"
