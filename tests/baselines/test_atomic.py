"""atomic_write_text: the old file or the whole new one, never a part or a leftover."""

import json
import os
from pathlib import Path

import pytest

from baselines import atomic
from baselines.atomic import atomic_write_json, atomic_write_text, read_json


def test_writes_replaces_and_leaves_no_temporary_file(tmp_path):
    path = tmp_path / "new" / "dir" / "cell.json"
    assert atomic_write_text(path, "first\n") == path
    atomic_write_text(path, "second\n")
    assert path.read_text() == "second\n"
    assert sorted(p.name for p in path.parent.iterdir()) == ["cell.json"]


def test_a_failed_rename_keeps_the_old_file_and_removes_the_temporary(tmp_path, monkeypatch):
    path = tmp_path / "cell.json"
    path.write_text("old\n")

    def fail(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(atomic.os, "replace", fail)
    with pytest.raises(OSError, match="No space left"):
        atomic_write_text(path, "new\n")
    assert path.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cell.json"]


@pytest.mark.parametrize("durable", [True, False])
def test_durable_writes_are_synced_before_the_rename(tmp_path, monkeypatch, durable):
    order = []
    real_fsync, real_replace = os.fsync, os.replace
    monkeypatch.setattr(atomic.os, "fsync", lambda fd: (order.append("fsync"), real_fsync(fd)))
    monkeypatch.setattr(
        atomic.os, "replace", lambda a, b: (order.append("replace"), real_replace(a, b))
    )
    atomic_write_text(tmp_path / "x.txt", "x", durable=durable)
    assert order == (["fsync", "replace"] if durable else ["replace"])


def test_json_is_written_sorted_and_indented_and_read_back(tmp_path):
    path = tmp_path / "cells" / "cell.json"
    assert atomic_write_json(path, {"seed": 3, "curve": Path("a/b.csv"), "env": "x"}) == path
    text = path.read_text()
    assert text == json.dumps({"curve": "a/b.csv", "env": "x", "seed": 3}, indent=2) + "\n"
    assert read_json(path) == {"curve": "a/b.csv", "env": "x", "seed": 3}


def test_read_json_is_none_for_a_missing_or_broken_file(tmp_path):
    assert read_json(tmp_path / "missing.json") is None
    broken = tmp_path / "broken.json"
    broken.write_text('{"seed": ')
    assert read_json(broken) is None
