"""The legacy ``gym`` package, imported once with its stderr notice dropped.

d3rlpy 2.8 depends on ``gym`` 0.26, so it is installed beside Gymnasium, and both d3rlpy
and Stable-Baselines3 (``common.vec_env.patch_gym``) ``import gym`` when it is there.
``gym`` 0.26.2 then prints a four-line "Gym has been unmaintained" notice on stderr (from
``gym_notices``). Nothing in ``baselines`` uses ``gym``: every env is Gymnasium. The
entry points import it through :func:`import_quietly` first, so their stderr holds only
their own messages.
"""

from __future__ import annotations

import contextlib
import io
import sys

__all__ = ["import_quietly"]


def import_quietly() -> None:
    """Import ``gym``, where installed, with anything it prints on stderr dropped.

    A no-op once ``gym`` is imported (the notice is printed at first import only) and
    where it is not installed.
    """
    if "gym" in sys.modules:
        return
    with contextlib.redirect_stderr(io.StringIO()), contextlib.suppress(ImportError):
        import gym  # noqa: F401
