"""Atomic text files: a reader sees the old file or the whole new one, never a part.

The grid's cell records, curves, sidecars and tables, and the workers' progress files,
are written this way (temporary file beside the target, then ``os.replace``), so an
interrupted or killed writer leaves no half-written file. A cell counts as finished
when its record exists, so records are also ``fsync``-ed before the rename: a lost
machine must not leave a record that exists but is empty.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

__all__ = ["atomic_write_json", "atomic_write_text", "read_json"]


def atomic_write_text(path: str | os.PathLike[str], text: str, *, durable: bool = True) -> Path:
    """Write ``text`` to ``path`` atomically, creating its directory.

    Args:
        path: The file.
        text: Its whole new content.
        durable: ``fsync`` the data before the rename (progress files, rewritten every
            few seconds and worthless after a crash, pass ``False``).

    Returns:
        ``path``.

    Raises:
        OSError: The directory or file cannot be written; the temporary file is gone
            and ``path`` is as it was.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "w") as f:
            f.write(text)
            if durable:
                f.flush()
                os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def atomic_write_json(path: str | os.PathLike[str], data: Mapping[str, Any]) -> Path:
    """Write ``data`` as indented JSON with sorted keys, atomically and durably.

    Values JSON cannot hold (paths, say) are written as their ``str``.

    Returns:
        ``path``.
    """
    text = json.dumps(dict(data), indent=2, sort_keys=True, default=str) + "\n"
    return atomic_write_text(path, text)


def read_json(path: str | os.PathLike[str]) -> Any:
    """The JSON in ``path``, or ``None`` where it is missing or not JSON."""
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None
