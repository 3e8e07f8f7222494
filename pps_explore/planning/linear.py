"""Exact zero-order-hold discretisation of affine continuous-time dynamics.

The planner linearises an env around a point, ``d/dt δx = A δx + B δu + c``
(continuous time, deviation coordinates, ``c`` the drift at the linearisation
point), and steers with the discrete model of one control period ``dt`` with the
input held constant over the period.  The discrete model is exact for the affine
ODE: one matrix exponential of the augmented generator (Van Loan's trick), no
Euler shortcut.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm

__all__ = ["affine_discretize"]


def affine_discretize(
    A: ArrayLike, B: ArrayLike, c: ArrayLike, dt: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Discretise ``d/dt δx = A δx + B δu + c`` exactly under zero-order hold.

    With ``δu`` constant over ``[0, dt]``::

        δx_{k+1} = G δx_k + H δu_k + g,
        G = e^{A dt},  H = ∫_0^dt e^{A s} ds B,  g = ∫_0^dt e^{A s} ds c,

    all read off one exponential of the augmented generator
    ``[[A, B, c], [0, 0, 0], [0, 0, 0]] * dt`` of size ``n + m + 1``.

    Args:
        A: State Jacobian, shape ``(n, n)``, in 1/s.
        B: Input Jacobian, shape ``(n, m)``.
        c: Drift (the ODE's value at the linearisation point), shape ``(n,)``,
            in state units per second.
        dt: Control period in seconds (``> 0``).

    Returns:
        ``(G, H, g)`` with shapes ``(n, n)``, ``(n, m)``, ``(n,)``, float64.

    Raises:
        ValueError: If the shapes do not match, ``dt`` is not positive and
            finite, or an input is not finite.
    """
    a = np.asarray(A, dtype=np.float64)
    b = np.asarray(B, dtype=np.float64)
    cc = np.asarray(c, dtype=np.float64)
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise ValueError(f"A must be square (n, n), got shape {a.shape}")
    n = a.shape[0]
    if b.ndim == 1 and b.shape[0] == n:
        b = b[:, None]
    if b.ndim != 2 or b.shape[0] != n:
        raise ValueError(f"B must have shape ({n}, m), got shape {b.shape}")
    cc = cc.reshape(-1)
    if cc.shape != (n,):
        raise ValueError(f"c must have shape ({n},), got shape {cc.shape}")
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be positive and finite, got {dt}")
    if not (np.isfinite(a).all() and np.isfinite(b).all() and np.isfinite(cc).all()):
        raise ValueError("A, B and c must be finite")
    m = b.shape[1]
    gen = np.zeros((n + m + 1, n + m + 1))
    gen[:n, :n] = a
    gen[:n, n : n + m] = b
    gen[:n, n + m] = cc
    e = expm(gen * dt)
    return e[:n, :n].copy(), e[:n, n : n + m].copy(), e[:n, n + m].copy()
