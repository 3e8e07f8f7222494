"""Affine quadratic regulator (AQR) distance and nearest node (Glassman & Tedrake, 2010).

For a target ``x_r`` with the affine linearisation ``d/dt x̄ = A x̄ + B u + c`` at
``x_r`` (``x̄ = x - x_r``, ``c = f(x_r, u_r)``), the AQR distance from ``x̄0`` is
the optimal cost of reaching ``x̄(T) = 0`` with input weight ``R``, minimised over
the arrival time ``T``::

    J*(x̄0, T) = T + ½ dᵀ P(T)⁻¹ d,          d = Φ(T) x̄0 + γ(T),
    Φ(T) = e^{AT},  γ(T) = ∫_0^T e^{A(T-τ)} c dτ,
    P(T) = ∫_0^T e^{Aτ} B R⁻¹ Bᵀ e^{Aᵀτ} dτ      (Ṗ = AP + PAᵀ + BR⁻¹Bᵀ, P(0) = 0).

``d`` is where the free (uncontrolled) motion ends, ``P`` the weighted
controllability Gramian.  On a uniform grid ``T_k = k ΔT`` the tables follow from
one Van Loan exponential over ``ΔT`` and the exact recursions::

    Φ(T+Δ) = Φ(Δ) Φ(T),  γ(T+Δ) = Φ(Δ) γ(T) + γ(Δ),  P(T+Δ) = Φ(Δ) P(T) Φ(Δ)ᵀ + P(Δ).

For a fixed ``T``, ``J*`` is a quadratic form in ``x̄0``::

    J*(x̄0, T) = T + ½ x̄0ᵀ M_T x̄0 + q_Tᵀ x̄0 + r_T,
    M_T = Φᵀ S Φ,  q_T = Φᵀ S γ,  r_T = ½ γᵀ S γ,  S = P(T)⁻¹,

i.e. linear in the features ``[x̄_i x̄_j (i ≤ j), x̄, 1]``.  So the costs of all ``N``
tree nodes at all ``K`` horizons are one matrix product ``F(x̄) @ W`` with ``W``
built once per target (computed as ``Wᵀ @ Fᵀ`` on feature-major, contiguous rows,
in cache-sized blocks of nodes).

**Regularisation.** ``P(T)`` is singular as ``T → 0``, nearly singular for weakly
controllable systems, and badly scaled when state components have very different
units (Mountain Car: position ~1, velocity ~0.07).  ``P⁻¹`` is therefore computed
on the Jacobi-scaled Gramian ``P̃ = D⁻¹ P D⁻¹`` (``D = diag(P)^½``, which removes
the unit scaling exactly; ``P̃`` has unit diagonal) by a symmetric
eigendecomposition whose eigenvalues are floored at ``rcond · λ_max(P̃)``:
``S = D⁻¹ V diag(1 / max(λ, rcond λ_max)) Vᵀ D⁻¹``.  This is the exact inverse when
``cond(P̃) < 1 / rcond`` and finite always.  A component whose ``P_ii`` is below
``rcond · max_j P_jj`` (a (nearly) uncontrollable direction) is scaled by
``max_j P_jj`` instead, so that there the floor acts like ``P + rcond · max_j P_jj · I``.
Deviations in (nearly) uncontrollable directions therefore get a very large but
finite cost instead of ``inf``/``NaN``.  (A plain Tikhonov term ``P̃ + rcond · I`` is
~25 µs per target cheaper but biases every cost by ``~rcond · cond(P̃)``, 1e-6
relative at small ``T``.)  A horizon whose tables are not finite (e.g. ``e^{AT}``
overflowing for an unstable ``A``) is dropped from the grid.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm

__all__ = ["AQRMetric", "aqr_cost_reference", "aqr_features"]

#: Nodes per block in :meth:`AQRMetric.nearest` (features + costs ≈ 1 MB for n = 4, K = 20).
_CHUNK = 4096


def _as_system(
    A: ArrayLike, B: ArrayLike, c: ArrayLike, R: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Validate and convert ``(A, B, c, R)``; return ``(A, B, c, B R⁻¹ Bᵀ)``."""
    a = np.asarray(A, dtype=np.float64)
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise ValueError(f"A must be square (n, n), got shape {a.shape}")
    n = a.shape[0]
    b = np.asarray(B, dtype=np.float64)
    if b.ndim == 1 and b.shape[0] == n:
        b = b[:, None]
    if b.ndim != 2 or b.shape[0] != n:
        raise ValueError(f"B must have shape ({n}, m), got shape {b.shape}")
    m = b.shape[1]
    cc = np.asarray(c, dtype=np.float64).reshape(-1)
    if cc.shape != (n,):
        raise ValueError(f"c must have shape ({n},), got shape {cc.shape}")
    r = np.atleast_2d(np.asarray(R, dtype=np.float64))
    if r.shape != (m, m):
        raise ValueError(f"R must have shape ({m}, {m}), got shape {r.shape}")
    for name, arr in (("A", a), ("B", b), ("c", cc), ("R", r)):
        if not np.isfinite(arr).all():
            raise ValueError(f"{name} must be finite")
    try:
        chol = np.linalg.cholesky(0.5 * (r + r.T))
    except np.linalg.LinAlgError as err:
        raise ValueError("R must be symmetric positive definite") from err
    # B R⁻¹ Bᵀ = (L⁻¹ Bᵀ)ᵀ (L⁻¹ Bᵀ) with R = L Lᵀ.
    lb = b.T / chol[0, 0] if m == 1 else np.linalg.solve(chol, b.T)
    return a, b, cc, lb.T @ lb


def _step_tables(
    a: NDArray[np.float64], w: NDArray[np.float64], c: NDArray[np.float64], dt: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """``Φ(Δ), γ(Δ), P(Δ)`` for one step ``Δ = dt`` from one Van Loan exponential.

    ``exp([[A, W, c], [0, -Aᵀ, 0], [0, 0, 0]] δ) = [[Φ, F12, γ], [0, Φ⁻ᵀ, 0], [0, 0, 1]]``
    with ``P(δ) = F12 Φᵀ``.  The ``-Aᵀ`` block grows like ``e^{‖A‖δ}`` for strongly
    stable ``A``, so the exponential is taken over ``δ = dt / 2^s`` with
    ``‖A‖ δ ≤ 1`` and the tables are doubled ``s`` times by the exact recursions.
    """
    n = a.shape[0]
    norm = float(np.abs(a).sum(axis=1).max()) * dt
    s = int(np.ceil(np.log2(norm))) if norm > 1.0 else 0
    gen = np.zeros((2 * n + 1, 2 * n + 1))
    gen[:n, :n] = a
    gen[:n, n : 2 * n] = w
    gen[:n, 2 * n] = c
    gen[n : 2 * n, n : 2 * n] = -a.T
    e = expm(gen * (dt / 2.0**s))
    phi = e[:n, :n]
    p = e[:n, n : 2 * n] @ phi.T
    gam = e[:n, 2 * n]
    for _ in range(s):
        p = phi @ p @ phi.T + p
        gam = phi @ gam + gam
        phi = phi @ phi
    return phi, gam, 0.5 * (p + p.T)


@functools.cache
def _triu(n: int) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.float64]]:
    """``np.triu_indices(n)`` and the feature weights (½ on the diagonal, 1 above)."""
    iu, ju = np.triu_indices(n)
    scale = np.where(iu == ju, 0.5, 1.0)
    for arr in (iu, ju, scale):
        arr.setflags(write=False)
    return iu, ju, scale


@functools.cache
def _quad_slices(n: int) -> tuple[tuple[int, int], ...]:
    """Column ranges of the quadratic features ``x̄_i x̄_j, j ≥ i`` for each row ``i``."""
    out, off = [], 0
    for i in range(n):
        out.append((off, off + n - i))
        off += n - i
    return tuple(out)


def aqr_features(x_bar: ArrayLike, ones: NDArray[np.float64] | float = 1.0) -> NDArray[np.float64]:
    """Feature matrix ``[x̄_i x̄_j (i ≤ j, row-major upper triangle); x̄; 1]``, feature-major.

    The layout is ``(features, N)`` (the transpose of the per-node rows) so that
    every feature is one contiguous row: building it and the product
    ``weightsᵀ @ F`` are then streaming operations.

    Args:
        x_bar: Deviations from the target, shape ``(N, n)`` (already folded for
            wrapped coordinates).
        ones: Value(s) of the last ("1") feature, a scalar or shape ``(N,)``.
            :meth:`AQRMetric.nearest` puts ``inf`` there to exclude nodes.

    Returns:
        The features, shape ``(n(n+1)/2 + n + 1, N)``.

    Raises:
        ValueError: If ``x_bar`` is not two-dimensional.
    """
    x = np.asarray(x_bar, dtype=np.float64)
    if x.ndim != 2:
        raise ValueError(f"x_bar must have shape (N, n), got shape {x.shape}")
    num, n = x.shape
    f = np.empty((n * (n + 1) // 2 + n + 1, num))
    _fill_features(np.ascontiguousarray(x.T), ones, f)
    return f


def _fill_features(
    xt: NDArray[np.float64], ones: NDArray[np.float64] | float, out: NDArray[np.float64]
) -> None:
    """Write the features of ``xt`` (n, N) into ``out`` (n(n+1)/2 + n + 1, N)."""
    n = xt.shape[0]
    nq = n * (n + 1) // 2
    for i, (lo, hi) in enumerate(_quad_slices(n)):
        np.multiply(xt[i], xt[i:], out=out[lo:hi])
    out[nq : nq + n] = xt
    out[nq + n] = ones


def _gramian_inverse_factor(
    p: NDArray[np.float64], rcond: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Factor the regularised inverses of PSD Gramians ``p`` (K, n, n) (see module doc).

    Returns:
        ``(V, lam)`` with ``P⁻¹ ≈ V diag(1 / lam) Vᵀ``, shapes ``(K, n, n)`` and
        ``(K, n)``, ``lam > 0``.
    """
    diag = np.diagonal(p, axis1=1, axis2=2)
    pmax = diag.max(axis=1, keepdims=True)
    # Directions with P_ii < rcond·max P_jj are (nearly) uncontrollable: scale them by
    # max P_jj, so that there the eigenvalue floor acts like P + rcond·max(P_jj)·I.
    dinv = 1.0 / np.sqrt(np.where(diag < rcond * pmax, pmax, diag))  # (K, n)
    lam, vec = np.linalg.eigh(p * dinv[:, :, None] * dinv[:, None, :])  # lower triangle
    lam = np.maximum(lam, rcond * lam[:, -1:])  # λ_max(P̃) ∈ [1, n]
    return dinv[:, :, None] * vec, lam


@dataclass(frozen=True, eq=False)
class AQRMetric:
    """AQR distance to one target on a grid of horizons, for many nodes at once.

    Build it with :meth:`build` once per target; then :meth:`costs`, :meth:`cost`
    and :meth:`nearest` evaluate all nodes with one matrix product.

    Attributes:
        horizons: The horizons kept (finite tables), shape ``(K,)``, seconds,
            increasing.  Horizons whose tables were not finite are dropped.
        weights: ``W``, shape ``(n(n+1)/2 + n + 1, K)``; ``J = (Wᵀ @ aqr_features(x̄))ᵀ``.
        phi: ``Φ(T_k) = e^{A T_k}``, shape ``(K, n, n)``.
        gamma: ``γ(T_k)``, the free response to the drift ``c`` from ``x̄ = 0``,
            shape ``(K, n)``.
        gramian: ``P(T_k)``, the weighted controllability Gramian, shape ``(K, n, n)``.
        rcond: The relative regularisation used for ``P⁻¹``.
    """

    horizons: NDArray[np.float64]
    weights: NDArray[np.float64]
    phi: NDArray[np.float64]
    gamma: NDArray[np.float64]
    gramian: NDArray[np.float64]
    rcond: float
    _weights_t: NDArray[np.float64] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        """Cache ``Wᵀ`` (contiguous) for the product ``Wᵀ @ F``."""
        wt = np.ascontiguousarray(self.weights.T)
        wt.setflags(write=False)
        object.__setattr__(self, "_weights_t", wt)

    @property
    def state_dim(self) -> int:
        """The state dimension ``n``."""
        return int(self.phi.shape[1])

    @classmethod
    def build(
        cls,
        A: ArrayLike,
        B: ArrayLike,
        c: ArrayLike,
        R: ArrayLike,
        horizon_step: float,
        num_horizons: int,
        *,
        rcond: float = 1e-10,
    ) -> AQRMetric:
        """Build the tables for the horizons ``T_k = k · horizon_step``, ``k = 1..K``.

        Args:
            A: State Jacobian at the target, shape ``(n, n)``, 1/s.
            B: Input Jacobian at the target, shape ``(n, m)``.
            c: Drift at the target, ``f(x_r, u_r)``, shape ``(n,)``.
            R: Input weight, shape ``(m, m)``, symmetric positive definite (a
                scalar is accepted for ``m = 1``).
            horizon_step: ``ΔT`` in seconds (``> 0``).
            num_horizons: ``K ≥ 1``.
            rcond: Relative eigenvalue floor of the Jacobi-scaled Gramian (see the
                module docstring), in ``(0, 1)``.

        Returns:
            The metric.

        Raises:
            ValueError: On bad shapes / values, or if no horizon has finite
                tables (e.g. ``B = 0``).
        """
        a, _, cc, w = _as_system(A, B, c, R)
        if not (np.isfinite(horizon_step) and horizon_step > 0):
            raise ValueError(f"horizon_step must be positive and finite, got {horizon_step}")
        if int(num_horizons) != num_horizons or num_horizons < 1:
            raise ValueError(f"num_horizons must be a positive integer, got {num_horizons}")
        if not 0.0 < rcond < 1.0:
            raise ValueError(f"rcond must lie in (0, 1), got {rcond}")
        n = a.shape[0]
        num = int(num_horizons)
        dt = float(horizon_step)

        # Φ and γ together as the affine maps [[Φ, γ], [0, 1]] (composition = recursion).
        aff = np.zeros((num, n + 1, n + 1))
        aff[:, n, n] = 1.0
        gram = np.empty((num, n, n))
        # Overflow (unstable A, long T) is expected here; such horizons are dropped below.
        with np.errstate(over="ignore", invalid="ignore"):
            phi_d, gam_d, p_d = _step_tables(a, w, cc, dt)
            aff[0, :n, :n], aff[0, :n, n], gram[0] = phi_d, gam_d, p_d
            # Block doubling of the exact recursion: with the tables for T_1..T_m known,
            # T_{m+j} = T_m + T_j gives Φ_{m+j} = Φ_m Φ_j, γ_{m+j} = Φ_m γ_j + γ_m and
            # P_{m+j} = Φ_m P_j Φ_mᵀ + P_m for all j at once (log2 K batched steps).
            have = 1
            while have < num:
                j = min(have, num - have)
                am, pm = aff[have - 1], aff[have - 1, :n, :n]
                np.matmul(am, aff[:j], out=aff[have : have + j])
                gram[have : have + j] = (pm @ gram[:j]) @ pm.T + gram[have - 1]
                have += j
            phi, gam = aff[:, :n, :n], aff[:, :n, n]

            # Finite tables (a NaN/inf anywhere makes the sum non-finite) and P ≠ 0.
            total = phi.sum(axis=(1, 2)) + gam.sum(axis=1) + gram.sum(axis=(1, 2))
            ok = np.isfinite(total) & (np.diagonal(gram, axis1=1, axis2=2).max(axis=1) > 0.0)
            horizons = dt * np.arange(1, num + 1, dtype=np.float64)
            if not ok.any():
                raise ValueError(
                    "no horizon has a finite, nonzero controllability Gramian "
                    "(is B zero, or does e^{AT} overflow already at T = horizon_step?)"
                )
            phi, gam, gram, horizons = phi[ok], gam[ok], gram[ok], horizons[ok]

            # S = V Λ⁻¹ Vᵀ, so with U = Φᵀ V Λ^-½ and y = Λ^-½ Vᵀ γ:
            # M_T = U Uᵀ, q_T = U y, r_T = ½ |y|² -- PSD by construction (J >= T).
            vec, lam = _gramian_inverse_factor(gram, rcond)
            root = 1.0 / np.sqrt(lam)[:, None, :]
            u = (np.swapaxes(phi, 1, 2) @ vec) * root  # (K, n, n)
            y = (gam[:, None, :] @ vec)[:, 0, :] * root[:, 0, :]  # (K, n)
            quad = u @ np.swapaxes(u, 1, 2)
            lin = (u @ y[:, :, None])[:, :, 0]
            const = horizons + 0.5 * (y * y).sum(axis=1)

            iu, ju, scale = _triu(n)
            weights = np.concatenate([(quad[:, iu, ju] * scale).T, lin.T, const[None, :]], axis=0)
            keep = np.isfinite(weights).all(axis=0)
        if not keep.any():
            raise ValueError("the AQR cost is not finite at any horizon")
        weights = np.ascontiguousarray(weights[:, keep])
        arrays = [weights, horizons[keep], phi[keep], gam[keep], gram[keep]]
        for arr in arrays:
            arr.setflags(write=False)
        return cls(
            horizons=arrays[1],
            weights=arrays[0],
            phi=arrays[2],
            gamma=arrays[3],
            gramian=arrays[4],
            rcond=float(rcond),
        )

    def costs(self, x_bar: ArrayLike) -> NDArray[np.float64]:
        """AQR costs of all nodes at all horizons.

        Args:
            x_bar: Node states minus the target, shape ``(N, n)``, folded for
                wrapped coordinates by the caller (``state_difference``).

        Returns:
            ``J*(x̄_i, T_k)``, shape ``(N, K)``.  Finite for finite input of sane
            magnitude; entries that overflow come out as ``inf`` or ``NaN``.
        """
        with np.errstate(invalid="ignore", over="ignore"):
            return aqr_features(x_bar).T @ self.weights

    def cost(self, x_bar: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """AQR distance of each node, minimised over the horizon grid.

        Args:
            x_bar: Node states minus the target, shape ``(N, n)`` (folded).

        Returns:
            ``(J_min, T_best)``, both shape ``(N,)``: the distance and the
            minimising horizon in seconds.  Non-finite costs (overflow only) are
            treated as ``inf``; a node with no finite cost gets ``J = inf`` and
            ``T = horizons[-1]``.
        """
        with np.errstate(invalid="ignore", over="ignore"):
            j = aqr_features(x_bar).T @ self.weights  # (N, K), rows contiguous
        k = np.argmin(j, axis=1)
        jmin = np.take_along_axis(j, k[:, None], axis=1)[:, 0]
        if not np.isfinite(jmin).all():
            j[np.isnan(j)] = np.inf
            k = np.argmin(j, axis=1)
            jmin = np.take_along_axis(j, k[:, None], axis=1)[:, 0]
            k = np.where(np.isfinite(jmin), k, j.shape[1] - 1)
        return jmin, self.horizons[k]

    def nearest(self, x_bar: ArrayLike, mask: ArrayLike | None = None) -> tuple[int, float, float]:
        """The node with the smallest AQR distance.

        Args:
            x_bar: Node states minus the target, shape ``(N, n)`` (folded).
            mask: Optional boolean eligibility, shape ``(N,)``; ``True`` = may be
                chosen (e.g. ``False`` for terminal nodes).

        Returns:
            ``(index, J, T)``: the node's row in ``x_bar``, its distance and the
            minimising horizon in seconds.  If every eligible cost overflowed, the
            first eligible node with ``J = inf`` and ``T = horizons[-1]``.

        Raises:
            ValueError: If ``x_bar`` is empty, the mask has the wrong shape, or no
                node is eligible.
        """
        x = np.asarray(x_bar, dtype=np.float64)
        if x.ndim != 2 or x.shape[0] == 0 or x.shape[1] != self.state_dim:
            raise ValueError(
                f"nearest() needs x_bar of shape (N >= 1, {self.state_dim}), got {x.shape}"
            )
        num = x.shape[0]
        eligible = None
        ones: NDArray[np.float64] | float = 1.0
        if mask is not None:
            eligible = np.asarray(mask, dtype=bool)
            if eligible.shape != (num,):
                raise ValueError(f"mask must have shape ({num},), got {eligible.shape}")
            if not eligible.any():
                raise ValueError("no node is eligible (mask is all False)")
            # The constant feature's weight T + r_T is > 0, so an inf there makes the
            # node's cost +inf at every horizon: no separate masking pass over J.
            ones = np.where(eligible, 1.0, np.inf)
        # Nodes are processed in chunks that keep the feature and cost blocks in cache
        # (and reuse two small buffers) -- a loop over blocks of nodes, not over nodes.
        xt = np.ascontiguousarray(x.T)
        width = min(num, _CHUNK)
        wt = self._weights_t
        fbuf = np.empty((wt.shape[1], width))
        jbuf = np.empty((wt.shape[0], width))
        best, best_i, best_k = np.inf, -1, -1
        with np.errstate(invalid="ignore", over="ignore"):
            for start in range(0, num, width):
                stop = min(num, start + width)
                w = stop - start
                f = fbuf if w == width else fbuf[:, :w]
                j = jbuf if w == width else jbuf[:, :w]
                _fill_features(xt[:, start:stop], ones if mask is None else ones[start:stop], f)
                np.matmul(wt, f, out=j)
                flat = int(np.argmin(j))
                k, i = divmod(flat, w)
                value = float(j[k, i])
                if value != value:  # NaN (overflow): take the slow path below
                    best_i = -1
                    break
                if value < best:
                    best, best_i, best_k = value, start + i, k
        if best_i < 0 or (eligible is not None and not eligible[best_i]):
            return self._nearest_slow(x, eligible)
        return best_i, best, float(self.horizons[best_k])

    def _nearest_slow(
        self, x: NDArray[np.float64], eligible: NDArray[np.bool_] | None
    ) -> tuple[int, float, float]:
        """:meth:`nearest` when costs overflowed: NaN -> inf, explicit masking."""
        jmin, t_best = self.cost(x)
        if eligible is not None:
            jmin = np.where(eligible, jmin, np.inf)
        i = int(np.argmin(jmin))
        if not np.isfinite(jmin[i]):
            first = 0 if eligible is None else int(np.argmax(eligible))
            return first, float("inf"), float(self.horizons[-1])
        return i, float(jmin[i]), float(t_best[i])


def aqr_cost_reference(
    A: ArrayLike, B: ArrayLike, c: ArrayLike, R: ArrayLike, x_bar: ArrayLike, T: float
) -> float:
    """``J*(x̄0, T)`` for one deviation and one horizon, computed directly (for tests).

    Uses ``Φ = expm(A T)``, ``γ`` from the exponential of ``[[A, c], [0, 0]] T``,
    ``P(T)`` from the classic Van Loan block ``[[-A, BR⁻¹Bᵀ], [0, Aᵀ]] T`` and an
    unregularised linear solve; independent of :class:`AQRMetric`'s recursion,
    feature expansion and regularisation.

    Args:
        A: Shape ``(n, n)``.
        B: Shape ``(n, m)``.
        c: Shape ``(n,)``.
        R: Shape ``(m, m)``.
        x_bar: ``x0 - x_r`` (folded), shape ``(n,)``.
        T: Horizon in seconds (``> 0``).

    Returns:
        ``T + ½ dᵀ P(T)⁻¹ d``.
    """
    a, _, cc, w = _as_system(A, B, c, R)
    n = a.shape[0]
    x = np.asarray(x_bar, dtype=np.float64).reshape(n)
    phi = expm(a * T)
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n] = a
    aug[:n, n] = cc
    gam = expm(aug * T)[:n, n]
    vl = np.zeros((2 * n, 2 * n))
    vl[:n, :n] = -a
    vl[:n, n:] = w
    vl[n:, n:] = a.T
    ev = expm(vl * T)
    p = ev[n:, n:].T @ ev[:n, n:]
    d = phi @ x + gam
    return float(T + 0.5 * d @ np.linalg.solve(p, d))
