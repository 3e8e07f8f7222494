"""Shrinking-horizon linear MPC steering with PIQP (the paper's Algorithm "Steer").

Per extension the planner fixes one discrete affine model in deviation
coordinates around a linearisation point ``(x_lin, u_lin)`` (usually the target
with ``u = 0``)::

    δx_{k+1} = G δx_k + H (a_k - u_lin) + g,        δx = x - x_lin,

and steers from the nearest node towards the target ``x_r`` by solving, at step
``i`` with the remaining horizon ``L = h - i``, the condensed QP in the ``L``
absolute actions ``U = (a_0, ..., a_{L-1})``::

    min  Σ_{k=1}^{L-1} (x_k - x_r)ᵀ Q (x_k - x_r) + (x_L - x_r)ᵀ Q_L (x_L - x_r)
         + Σ_{k=0}^{L-1} a_kᵀ R a_k
    s.t. x_min <= x_k <= x_max   (k = 1..L, bounded state components only)
         a_min <= a_k <= a_max   (variable bounds)

and applying ``a_0``.  With the stacked prediction ``δX = Sx δx0 + Su U + w`` the
QP is ``min ½ Uᵀ P U + cᵀ U`` with ``P`` fixed per (model, L) and ``c``, the
constraint bounds linear in ``δx0``.

**Where the time goes.** :meth:`MPCSteer.set_model` builds, once per extension and
with a handful of vectorised numpy operations, the prediction matrices for the full
horizon ``h`` and from them the Hessian ``P_L`` and the linear-cost maps of *every*
``L`` (the horizon-``L`` matrices are leading blocks; the stage sums are prefix
sums).  The first :meth:`MPCSteer.solve` with a given ``L`` after a model change
loads ``P_L`` and the constraint matrix into PIQP's dense solver for ``L`` (one per
horizon length, created in the constructor, set up on first use and then updated
in place); otherwise only ``c`` and the constraint bounds are updated.  Per step
that is three small matrix-vector products and one PIQP solve, which dominates
(about 9 interior-point iterations).

**Bounds.** State components whose lower and upper bounds are both infinite
(unbounded or wrapped coordinates -- pass ``±inf`` for wrapped angles, their box
is not a constraint) have their rows dropped; a one-sided infinite bound is passed
to PIQP as ``±inf``, which PIQP supports.  Action bounds are PIQP's variable box
bounds.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import piqp
from numpy.typing import ArrayLike, NDArray

__all__ = ["MPCSettings", "MPCSteer"]


@dataclass(frozen=True)
class MPCSettings:
    """Settings of the MPC steering (JSON-serialisable: plain numbers and tuples).

    Attributes:
        horizon: ``h``, the number of steps of one extension.
        q_diag: Diagonal of the stage state weight ``Q`` (one entry per state
            component, or one entry used for all).
        q_terminal_diag: Diagonal of the terminal weight ``Q_L`` (``≫ Q``).
        r_diag: Diagonal of the action weight ``R`` (one entry per action
            component, or one entry used for all).
        eps_abs: PIQP absolute tolerance.
        eps_rel: PIQP relative tolerance.
        max_iter: PIQP iteration limit.
    """

    horizon: int = 10
    q_diag: tuple[float, ...] = (1.0,)
    q_terminal_diag: tuple[float, ...] = (1000.0,)
    r_diag: tuple[float, ...] = (0.1,)
    eps_abs: float = 1e-7
    eps_rel: float = 1e-7
    max_iter: int = 100


def _weight(value: ArrayLike, dim: int, name: str) -> NDArray[np.float64]:
    """A symmetric PSD weight from a matrix, a diagonal or a scalar."""
    w = np.asarray(value, dtype=np.float64)
    if w.ndim == 0 or (w.ndim == 1 and w.shape[0] == 1):
        w = np.full(dim, float(w.reshape(-1)[0]))
    if w.ndim == 1:
        w = np.diag(w)
    if w.shape != (dim, dim):
        raise ValueError(f"{name} must be ({dim}, {dim}), a diagonal or a scalar; got {w.shape}")
    if not np.isfinite(w).all():
        raise ValueError(f"{name} must be finite")
    w = 0.5 * (w + w.T)
    if np.linalg.eigvalsh(w).min() < -1e-12 * max(1.0, float(np.abs(w).max())):
        raise ValueError(f"{name} must be positive semidefinite")
    return w


def _sqrt_psd(w: NDArray[np.float64]) -> NDArray[np.float64]:
    """A square root ``S`` with ``Sᵀ S = w`` for a symmetric PSD ``w``."""
    lam, vec = np.linalg.eigh(w)
    return (vec * np.sqrt(np.maximum(lam, 0.0))) @ vec.T


def _bounds(
    low: ArrayLike, high: ArrayLike, dim: int, name: str
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    lo = np.asarray(low, dtype=np.float64).reshape(-1)
    hi = np.asarray(high, dtype=np.float64).reshape(-1)
    if lo.shape == (1,) and dim > 1:
        lo = np.full(dim, lo[0])
    if hi.shape == (1,) and dim > 1:
        hi = np.full(dim, hi[0])
    if lo.shape != (dim,) or hi.shape != (dim,):
        raise ValueError(f"{name} bounds must have shape ({dim},), got {lo.shape}, {hi.shape}")
    if np.isnan(lo).any() or np.isnan(hi).any() or (lo > hi).any():
        raise ValueError(f"{name} bounds must satisfy low <= high without NaN")
    return lo, hi


def _powers(g: NDArray[np.float64], h: int) -> NDArray[np.float64]:
    """``G^0, ..., G^h``, shape ``(h + 1, n, n)``, by block doubling (log2 h products)."""
    n = g.shape[0]
    out = np.empty((h + 1, n, n))
    out[0] = np.eye(n)
    out[1] = g
    have = 1  # out[0..have] are known
    while have < h:
        j = min(have, h - have)
        np.matmul(out[have], out[1 : j + 1], out=out[have + 1 : have + j + 1])
        have += j
    return out


class MPCSteer:
    """Shrinking-horizon linear MPC: one PIQP dense solver per horizon length.

    Typical use, per extension::

        G, H, g = affine_discretize(*env.linearize(x_r, u_r), env.dt)
        steer.set_model(G, H, g, x_lin=x_r, u_lin=u_r, x_target=x_r)
        for L in range(h, 0, -1):
            a = steer.solve(L, env.state_difference(s, x_r))
            if a is None:
                break  # infeasible / failed: keep the state reached
            s = <step the env with a>

    Attributes:
        horizon: ``h``.
        state_dim: ``n``.
        action_dim: ``m``.
        failures: Count of unsuccessful solves by PIQP status name (e.g.
            ``"PIQP_PRIMAL_INFEASIBLE"``).
        last_status: Name of the status of the latest solve (``None`` before any).
        last_actions: The latest solution ``(a_0, ..., a_{L-1})``, shape ``(L, m)``,
            not clipped (``None`` before a successful solve).
    """

    def __init__(
        self,
        horizon: int,
        Q: ArrayLike,
        Q_terminal: ArrayLike,
        R: ArrayLike,
        x_min: ArrayLike,
        x_max: ArrayLike,
        u_min: ArrayLike,
        u_max: ArrayLike,
        *,
        eps_abs: float = 1e-7,
        eps_rel: float = 1e-7,
        max_iter: int = 100,
        solver_options: Mapping[str, bool | int | float] | None = None,
    ) -> None:
        """Create the solvers.

        Args:
            horizon: ``h >= 1``, the longest horizon (steps).
            Q: Stage state weight, ``(n, n)`` PSD, or its diagonal ``(n,)``.
            Q_terminal: Terminal state weight ``Q_L``, same forms as ``Q``.
            R: Action weight, ``(m, m)`` positive definite, or its diagonal ``(m,)``
                (a scalar is accepted for both).
            x_min: Lower state bounds, shape ``(n,)``; ``-inf`` = unbounded.
            x_max: Upper state bounds, shape ``(n,)``; ``+inf`` = unbounded.  Pass
                ``±inf`` for wrapped coordinates.
            u_min: Lower action bounds, shape ``(m,)``.
            u_max: Upper action bounds, shape ``(m,)``.
            eps_abs: PIQP absolute tolerance.
            eps_rel: PIQP relative tolerance.
            max_iter: PIQP iteration limit.
            solver_options: Further ``piqp.Settings`` attributes to set, by name
                (e.g. ``{"preconditioner_iter": 3}``); an unknown name raises.

        Raises:
            ValueError: On inconsistent shapes, invalid values or an unknown
                solver option.
        """
        if int(horizon) != horizon or horizon < 1:
            raise ValueError(f"horizon must be a positive integer, got {horizon}")
        x_lo = np.asarray(x_min, dtype=np.float64).reshape(-1)
        n = x_lo.shape[0]
        m = np.asarray(u_min, dtype=np.float64).reshape(-1).shape[0]
        self.horizon = int(horizon)
        self.state_dim = n
        self.action_dim = m
        self._q = _weight(Q, n, "Q")
        self._q_terminal = _weight(Q_terminal, n, "Q_terminal")
        r = _weight(R, m, "R")
        if np.linalg.eigvalsh(r).min() <= 0.0:
            raise ValueError("R must be positive definite")
        self._r = r
        self._q_half = _sqrt_psd(self._q)
        self._qt_half = _sqrt_psd(self._q_terminal)
        self._x_min, self._x_max = _bounds(x_min, x_max, n, "state")
        self._u_min, self._u_max = _bounds(u_min, u_max, m, "action")
        self._bounded = np.flatnonzero(np.isfinite(self._x_min) | np.isfinite(self._x_max))
        h = self.horizon
        self._r_bar = np.kron(np.eye(h), r)  # (hm, hm); leading blocks for each L
        self._x_l = np.tile(self._u_min, h)
        self._x_u = np.tile(self._u_max, h)
        self._x_min_tiled = np.tile(self._x_min[self._bounded], h)
        self._x_max_tiled = np.tile(self._x_max[self._bounded], h)
        lag = np.arange(h)[:, None] - np.arange(h)[None, :]
        self._lag_index = np.where(lag >= 0, lag + 1, 0)  # into [0, G^0 H, G^1 H, ...]
        self._prefix = np.tri(h, h, -1)  # prefix[L-1, k] = 1 for stages k < L-1
        for name, val in (("eps_abs", eps_abs), ("eps_rel", eps_rel)):
            if not (np.isfinite(val) and val > 0):
                raise ValueError(f"{name} must be positive, got {val}")
        if int(max_iter) != max_iter or max_iter < 1:
            raise ValueError(f"max_iter must be a positive integer, got {max_iter}")
        options: dict[str, bool | int | float] = {
            "eps_abs": float(eps_abs),
            "eps_rel": float(eps_rel),
            "max_iter": int(max_iter),
            "verbose": False,
            "compute_timings": False,
        }
        for key, value in (solver_options or {}).items():
            if key.startswith("_") or not hasattr(piqp.DenseSolver().settings, key):
                raise ValueError(f"unknown PIQP setting {key!r}")
            options[key] = value
        self._solvers: list[piqp.DenseSolver] = []
        for _ in range(h):
            solver = piqp.DenseSolver()
            settings = solver.settings
            for key, value in options.items():
                setattr(settings, key, value)
            self._solvers.append(solver)
        self._is_setup = [False] * h
        # Per L: the model version its solver holds.
        self._solver_version = [-1] * h
        self._version = 0
        self._has_model = False
        self.failures: dict[str, int] = {}
        self.last_status: str | None = None
        self.last_actions: NDArray[np.float64] | None = None

    @classmethod
    def from_settings(
        cls,
        settings: MPCSettings,
        x_min: ArrayLike,
        x_max: ArrayLike,
        u_min: ArrayLike,
        u_max: ArrayLike,
    ) -> MPCSteer:
        """Create from an :class:`MPCSettings` and the bounds (see :meth:`__init__`)."""
        return cls(
            settings.horizon,
            np.asarray(settings.q_diag, dtype=np.float64),
            np.asarray(settings.q_terminal_diag, dtype=np.float64),
            np.asarray(settings.r_diag, dtype=np.float64),
            x_min,
            x_max,
            u_min,
            u_max,
            eps_abs=settings.eps_abs,
            eps_rel=settings.eps_rel,
            max_iter=settings.max_iter,
        )

    def set_model(
        self,
        G: ArrayLike,
        H: ArrayLike,
        g: ArrayLike,
        x_lin: ArrayLike,
        u_lin: ArrayLike,
        x_target: ArrayLike,
    ) -> None:
        """Fix the discrete affine model and the target for the next solves.

        Args:
            G: ``(n, n)``, from :func:`~pps_explore.planning.linear.affine_discretize`.
            H: ``(n, m)``.
            g: ``(n,)``, the one-step drift at ``(x_lin, u_lin)``.
            x_lin: Linearisation state (absolute), shape ``(n,)``.
            u_lin: Linearisation action (absolute), shape ``(m,)``.
            x_target: Target state ``x_r`` (absolute), shape ``(n,)``, in the same
                chart as ``x_lin`` (``x_lin - x_target`` is taken without folding;
                usually ``x_target = x_lin``).

        Raises:
            ValueError: On wrong shapes or non-finite values.
        """
        n, m, h = self.state_dim, self.action_dim, self.horizon
        gm = np.asarray(G, dtype=np.float64)
        hm = np.asarray(H, dtype=np.float64).reshape(n, m)
        gv = np.asarray(g, dtype=np.float64).reshape(n)
        xl = np.asarray(x_lin, dtype=np.float64).reshape(n)
        ul = np.asarray(u_lin, dtype=np.float64).reshape(m)
        xr = np.asarray(x_target, dtype=np.float64).reshape(n)
        if gm.shape != (n, n):
            raise ValueError(f"G must have shape ({n}, {n}), got {gm.shape}")
        if not np.isfinite(gm.sum() + hm.sum() + gv.sum() + xl.sum() + ul.sum() + xr.sum()):
            raise ValueError("G, H, g, x_lin, u_lin and x_target must be finite")

        gpow = _powers(gm, h)  # (h + 1, n, n): G^0..G^h
        g_eff = gv - hm @ ul  # drift with absolute actions as the variables
        gh = np.empty((h + 1, n, m))
        gh[0] = 0.0
        np.matmul(gpow[:h], hm, out=gh[1:])  # gh[1 + j] = G^j H
        # Su block (k, j) = G^{k-j} H for j <= k, else 0 (row k predicts x_{k+1}).
        su = gh[self._lag_index].transpose(0, 2, 1, 3).reshape(h, n, h * m)  # stage-major
        sx = gpow[1:]  # (h, n, n)
        w = np.cumsum(gpow[:h] @ g_eff, axis=0)  # (h, n): free response to the drift
        f0 = w + (xl - xr)  # x_k - x_r = Su_k U + Sx_k δx0 + f0_k

        # Cost = Σ_k |Q½ (Su_k U + Sx_k δx0 + f0_k)|² (Q_L at k = L) + Σ aᵀRa.  With
        # Z_k = [Su_k | Sx_k | f0_k], the stage products Z_kᵀ Q Z_k for all k in one
        # batched product; stage k < L enters horizon L, so a prefix sum over the
        # stages (one GEMM with a triangular 0/1 matrix) gives every L at once.
        lm_all = h * m
        z = np.concatenate([su, sx, f0[:, :, None]], axis=2)  # (h, n, hm + n + 1)
        zq, zt = self._q_half @ z, self._qt_half @ z
        yq = zq[:, :, :lm_all].transpose(0, 2, 1) @ zq  # (h, hm, hm + n + 1)
        yt = zt[:, :, :lm_all].transpose(0, 2, 1) @ zt
        allq = (self._prefix @ yq.reshape(h, -1) + yt.reshape(h, -1)).reshape(yq.shape)
        hess = allq[:, :, :lm_all] + self._r_bar
        self._hess = hess + hess.transpose(0, 2, 1)  # 2 (SuᵀQ̄Su + R̄), exactly symmetric
        self._kx = 2.0 * allq[:, :, lm_all : lm_all + n]  # (h, hm, n): c = kx δx0 + kc
        self._kc = 2.0 * allq[:, :, lm_all + n]  # (h, hm)

        b = self._bounded
        nb = b.shape[0]
        if nb:
            self._su_b = su[:, b, :].reshape(h * nb, lm_all)
            self._sx_b = sx[:, b, :].reshape(h * nb, n)
            offset = (xl[b] + w[:, b]).reshape(h * nb)
            self._lo = self._x_min_tiled - offset
            self._hi = self._x_max_tiled - offset
        self._version += 1
        self._has_model = True

    def solve(self, L: int, dx0: ArrayLike) -> NDArray[np.float64] | None:
        """Solve the horizon-``L`` QP from ``dx0`` and return the first action.

        Args:
            L: Remaining horizon, ``1 <= L <= horizon``.
            dx0: Current state minus ``x_lin``, shape ``(n,)``, folded for wrapped
                coordinates by the caller (``state_difference``).

        Returns:
            ``a_0`` (absolute action, clipped into the action bounds), shape
            ``(m,)``; ``None`` if PIQP did not report ``PIQP_SOLVED`` (the status
            name is counted in :attr:`failures`) or ``dx0`` is not finite (counted
            as ``"NON_FINITE_STATE"``).

        Raises:
            RuntimeError: If :meth:`set_model` was not called.
            ValueError: If ``L`` is out of range.
        """
        if not 1 <= L <= self.horizon:
            raise ValueError(f"L must lie in [1, {self.horizon}], got {L}")
        if not self._has_model:
            raise RuntimeError("call set_model() before solve()")
        x0 = np.asarray(dx0, dtype=np.float64)
        if not math.isfinite(x0.sum()):  # PIQP would only burn max_iter iterations
            self.last_status = "NON_FINITE_STATE"
            self.failures["NON_FINITE_STATE"] = self.failures.get("NON_FINITE_STATE", 0) + 1
            return None
        i = L - 1
        lm = L * self.action_dim
        solver = self._solvers[i]
        c = self._kx[i, :lm] @ x0 + self._kc[i, :lm]
        nb = self._bounded.shape[0]
        h_l = h_u = None
        if nb:
            t = self._sx_b[: L * nb] @ x0
            h_l, h_u = self._lo[: L * nb] - t, self._hi[: L * nb] - t
        if self._solver_version[i] == self._version:
            solver.update(c=c, h_l=h_l, h_u=h_u)
        else:  # first solve of this L for the current model: load P and G as well
            hess = np.asfortranarray(self._hess[i, :lm, :lm])
            gmat = np.asfortranarray(self._su_b[: L * nb, :lm]) if nb else None
            if self._is_setup[i]:
                solver.update(P=hess, c=c, G=gmat, h_l=h_l, h_u=h_u)
            else:
                x_l, x_u = self._x_l[:lm], self._x_u[:lm]
                solver.setup(hess, c, None, None, gmat, h_l, h_u, x_l, x_u)
                self._is_setup[i] = True
            self._solver_version[i] = self._version
        status = solver.solve()
        if status != piqp.PIQP_SOLVED:
            name = status.name
            self.last_status = name
            self.failures[name] = self.failures.get(name, 0) + 1
            return None
        self.last_status = "PIQP_SOLVED"
        x = np.array(solver.result.x)
        self.last_actions = x.reshape(L, self.action_dim)
        return np.minimum(np.maximum(x[: self.action_dim], self._u_min), self._u_max)
