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

__all__ = ["affine_continuize", "affine_discretize"]


def _checked_model(
    a_in: ArrayLike, b_in: ArrayLike, c_in: ArrayLike, dt: float, names: str
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Float64 ``(n, n)``, ``(n, m)``, ``(n,)`` arrays of an affine model, or ``ValueError``.

    ``names`` are the three arrays' names in the messages (``"ABc"`` or ``"GHg"``).
    """
    a = np.asarray(a_in, dtype=np.float64)
    b = np.asarray(b_in, dtype=np.float64)
    c = np.asarray(c_in, dtype=np.float64).reshape(-1)
    na, nb, nc = names
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise ValueError(f"{na} must be square (n, n), got shape {a.shape}")
    n = a.shape[0]
    if b.ndim == 1 and b.shape[0] == n:
        b = b[:, None]
    if b.ndim != 2 or b.shape[0] != n:
        raise ValueError(f"{nb} must have shape ({n}, m), got shape {b.shape}")
    if c.shape != (n,):
        raise ValueError(f"{nc} must have shape ({n},), got shape {c.shape}")
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be positive and finite, got {dt}")
    if not (np.isfinite(a).all() and np.isfinite(b).all() and np.isfinite(c).all()):
        raise ValueError(f"{na}, {nb} and {nc} must be finite")
    return a, b, c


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
    a, b, cc = _checked_model(A, B, c, dt, "ABc")
    n = a.shape[0]
    m = b.shape[1]
    gen = np.zeros((n + m + 1, n + m + 1))
    gen[:n, :n] = a
    gen[:n, n : n + m] = b
    gen[:n, n + m] = cc
    e = expm(gen * dt)
    return e[:n, :n].copy(), e[:n, n : n + m].copy(), e[:n, n + m].copy()


def _log_near_identity(m: NDArray[np.float64]) -> NDArray[np.float64]:
    """Principal logarithm by inverse scaling and squaring, for small real matrices.

    Square roots (Denman-Beavers iteration, fine for defective matrices such as a pure
    integrator's step model) until ``‖M - I‖ <= 1/4``, then the Gregory series
    ``log(I + E) = 2 Σ Z^{2j+1} / (2j + 1)``, ``Z = E (2I + E)^{-1}``, to double
    precision. At the sizes here it is about 50x faster than ``scipy.linalg.logm``.
    The caller verifies the result by exponentiating it.
    """
    n = m.shape[0]
    eye = np.eye(n)
    x, k = m, 0
    while np.abs(x - eye).sum(axis=0).max() > 0.25:
        if k >= 40:
            raise np.linalg.LinAlgError("matrix square roots did not approach the identity")
        y, z = x, eye
        for _ in range(60):
            y_inv, z_inv = np.linalg.inv(y), np.linalg.inv(z)
            y, z = 0.5 * (y + z_inv), 0.5 * (z + y_inv)
            if np.abs(y @ y - x).max() <= 1e-14 * max(1.0, np.abs(x).max()):
                break
        x, k = y, k + 1
    e = x - eye
    zz = np.linalg.solve((2 * eye + e).T, e.T).T  # E (2I + E)^{-1}
    z2, term, total = zz @ zz, zz, zz.copy()
    for j in range(1, 30):
        term = term @ z2
        total += term / (2 * j + 1)
        if np.abs(term).max() < 1e-17:
            break
    return (2.0 ** (k + 1)) * total


def affine_continuize(
    G: ArrayLike, H: ArrayLike, g: ArrayLike, dt: float, *, max_imag: float = 1e-8
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], bool]:
    """The inverse of :func:`affine_discretize`: continuous-time ``(A, B, c)`` of a step model.

    The augmented one-step matrix ``M = [[G, H, g], [0, I, 0], [0, 0, 1]]`` is
    ``e^{Z dt}`` for the augmented generator ``Z = [[A, B, c], [0, 0, 0], [0, 0, 0]]``,
    so ``Z = log(M) / dt`` with the principal matrix logarithm, and
    ``affine_discretize(A, B, c, dt)`` gives back ``(G, H, g)`` (to round-off).  The
    planner's MPC then predicts with exactly the discrete model it was given, and the
    AQR metric gets the continuous-time model it needs.

    The principal logarithm is real only when ``G`` has no eigenvalue on the closed
    negative real axis; a sampled step model can have one (a clipped coordinate gives
    ``0``, a contact a negative one).  Then, or when the logarithm is inaccurate, the
    first-order generator ``(M - I) / dt`` is returned instead (the forward-difference
    model that still reproduces ``(G, H, g)`` to first order in ``dt``), and
    ``exact`` is ``False``.

    Args:
        G: One-step state Jacobian, shape ``(n, n)``.
        H: One-step input Jacobian, shape ``(n, m)``.
        g: One-step drift ``x_{k+1} - x_k`` at the linearisation point, shape ``(n,)``.
        dt: The step's duration in seconds (``> 0``).
        max_imag: Largest imaginary part (relative to the norm of the result) accepted
            from the logarithm.

    Returns:
        ``(A, B, c, exact)``: the continuous-time model and whether it is the exact
        inverse (``False``: the first-order fallback).

    Raises:
        ValueError: For shape mismatches, a non-positive ``dt`` or non-finite input.
    """
    from scipy.linalg import logm

    gm, hm, gv = _checked_model(G, H, g, dt, "GHg")
    n = gm.shape[0]
    m = hm.shape[1]
    big = np.eye(n + m + 1)
    big[:n, :n] = gm
    big[:n, n : n + m] = hm
    big[:n, n + m] = gv
    # log commutes with the similarity diag(I, s I): scaling the input and drift
    # columns by 1/s (and the result's by s) keeps the matrix near I, so the
    # logarithm needs fewer square roots
    s = max(1.0, float(np.abs(big[:n, n:]).sum(axis=0).max()) / 0.05)
    big[:n, n:] /= s
    exact = False
    eig = np.linalg.eigvals(gm)
    on_negative_axis = np.any(
        (np.abs(eig.imag) <= 1e-12 * max(1.0, np.abs(eig).max())) & (eig.real <= 0.0)
    )
    for method in () if on_negative_axis else (_log_near_identity, logm):
        try:
            with np.errstate(all="ignore"):
                log = method(big)
        except (ValueError, np.linalg.LinAlgError):
            continue
        if not np.isfinite(log).all():
            continue
        scale = max(1.0, float(np.abs(log).max()))
        if float(np.abs(np.imag(log)).max()) > max_imag * scale:
            continue
        z = np.real(log) / dt
        # accept only what discretises back to the given model
        back = expm(z * dt)
        if np.allclose(back, big, rtol=1e-7, atol=1e-9 * max(1.0, np.abs(big).max())):
            exact = True
            break
    if not exact:
        z = (big - np.eye(n + m + 1)) / dt
    z[:n, n:] *= s
    return z[:n, :n].copy(), z[:n, n : n + m].copy(), z[:n, n + m].copy(), exact
