"""SIGINT/SIGTERM as a flag polled at safe points (light: imports nothing heavy).

``pps-explore`` enters a :class:`DeferredSignals` block before its heavy imports, so
a signal at any moment after start-up ends the run cleanly; :meth:`PlannerExplorer.collect`
polls the same flag after every extension and saves a checkpoint.
"""

from __future__ import annotations

import os
import signal
import threading
from types import FrameType
from typing import Any


class DeferredSignals:
    """Turn SIGINT/SIGTERM into a flag checked between extensions.

    Inside the ``with`` block the first SIGINT or SIGTERM only sets
    :attr:`received`; the code polls it at a safe point (after a whole extension),
    saves a checkpoint and stops. A second signal of either kind stops at once:
    ``KeyboardInterrupt`` (or, with ``exit_on_second``, a one-line message and
    ``os._exit(128 + signal)``, which no library code can swallow); nothing is
    written then, as datasets are atomic. A block nested in another one shares the
    outer block's flag and handlers. Outside the main thread, or with
    ``enabled=False``, it does nothing (signal handlers can only be set there).
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)
    _active: DeferredSignals | None = None

    def __init__(self, enabled: bool = True, *, exit_on_second: str | None = None) -> None:
        """Create it; ``with`` installs the handlers (unless ``enabled`` is false).

        Args:
            enabled: Whether to install handlers at all.
            exit_on_second: If given, the program name for the one-line message of a
                hard exit on a second signal (for command-line programs).
        """
        self.enabled = enabled
        self.exit_on_second = exit_on_second
        self._received: int | None = None
        self._previous: dict[int, Any] = {}
        self._outer: DeferredSignals | None = None

    @property
    def received(self) -> int | None:
        """The first signal received in the block (``None`` if none)."""
        return self._outer.received if self._outer is not None else self._received

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        if self._received is None:
            self._received = signum
            return
        if self.exit_on_second is not None:
            os.write(
                2,
                f"{self.exit_on_second}: error: interrupted twice; stopped at once, "
                "nothing was written\n".encode(),
            )
            os._exit(128 + signum)
        self._restore()
        raise KeyboardInterrupt

    def _restore(self) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        self._previous = {}
        if DeferredSignals._active is self:
            DeferredSignals._active = None

    def __enter__(self) -> DeferredSignals:
        """Install the handlers (main thread only), or join an enclosing block."""
        if not self.enabled or threading.current_thread() is not threading.main_thread():
            return self
        if DeferredSignals._active is not None:
            self._outer = DeferredSignals._active
            return self
        for signum in self.SIGNALS:
            self._previous[signum] = signal.signal(signum, self._handle)
        DeferredSignals._active = self
        return self

    def __exit__(self, *exc: object) -> None:
        """Put the previous handlers back (if this block installed them)."""
        self._outer = None
        self._restore()
