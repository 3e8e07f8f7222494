"""Torch's intra-op thread count, set for a block of code and put back after it."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["torch_on_threads"]


@contextmanager
def torch_on_threads(n: int | None) -> Iterator[None]:
    """Run the block with torch on ``n`` threads (``None``: as it is), then restore the count.

    The learners and the speed probe run on one thread, as the grid's workers do; a caller
    in the same process (a test, a notebook, the driver) gets its own setting back after
    the block, whether it ends normally or by an exception.
    """
    if n is None:
        yield
        return
    import torch

    old = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(old)
