"""JAX helpers: float64 computation without touching the process-wide JAX config.

The planner needs exact states, so every JAX computation of the package runs in
double precision.  Instead of flipping ``jax_enable_x64`` globally at import time
(which would change the behaviour of unrelated JAX code in the user's process),
each call is wrapped in JAX's scoped ``enable_x64`` context, which costs about a
microsecond per call.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from typing import Any

import jax

try:  # JAX >= 0.6 exposes the scoped switch at top level.
    _enable_x64 = jax.enable_x64  # type: ignore[attr-defined]
except AttributeError:  # pragma: no cover - older JAX
    from jax.experimental import enable_x64 as _enable_x64


@contextlib.contextmanager
def x64() -> Iterator[None]:
    """Run the enclosed JAX code in float64."""
    with _enable_x64(True):
        yield


def jit_x64(fun: Callable[..., Any]) -> Callable[..., Any]:
    """``jax.jit`` ``fun`` and call it in float64 mode.

    Args:
        fun: A pure JAX function.

    Returns:
        A callable with the signature of ``fun`` that traces, compiles and runs
        ``fun`` in double precision.
    """
    jitted = jax.jit(fun)

    def call(*args: Any) -> Any:
        with _enable_x64(True):
            return jitted(*args)

    call.__wrapped__ = fun  # type: ignore[attr-defined]
    call.__doc__ = fun.__doc__
    return call
