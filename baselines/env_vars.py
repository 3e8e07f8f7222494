"""Environment variables set for a block of code and put back after it."""

from __future__ import annotations

import os
from collections.abc import Iterator, Mapping
from contextlib import contextmanager

__all__ = ["env_vars_set"]


@contextmanager
def env_vars_set(values: Mapping[str, str | None]) -> Iterator[None]:
    """Run the block with ``os.environ`` updated by ``values``, then restore each variable.

    A value of ``None`` leaves that variable as it is. On exit, normal or by an
    exception, a variable that was unset is removed again and one that was set gets its
    old value back. The grid sets its thread variables this way while it spawns worker
    processes (they inherit them), the benchmarks their temporary Minari root.
    """
    changed = {name: value for name, value in values.items() if value is not None}
    old = {name: os.environ.get(name) for name in changed}
    os.environ.update(changed)
    try:
        yield
    finally:
        for name, value in old.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value
