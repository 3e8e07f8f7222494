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
sums).  Each :meth:`MPCSteer.solve` sets up PIQP's dense solver for its ``L`` (one
per horizon length, with its settings, created in the constructor) with ``P_L``,
the constraint matrix and the bounds.  A full setup instead of PIQP's ``update``
keeps each result a function of the problem alone: ``update`` carries the solver's
history into the iterates (results 1e-15 apart from a fresh setup), which would
make a resumed run differ from an uninterrupted one.  At these sizes the setup
is a small part of the solve (``baselines/bench_explore.py`` times the whole run
with it).  Per step that is three small matrix-vector products and one PIQP
setup and solve, which dominates (about 9 interior-point iterations).

**Bounds.** State components whose lower and upper bounds are both infinite
(unbounded or wrapped coordinates -- pass ``±inf`` for wrapped angles, their box
is not a constraint) have their rows dropped; a one-sided infinite bound is passed
to PIQP as ``±inf``, which PIQP supports.  Action bounds are PIQP's variable box
bounds.

**Soft state constraints** (``state_constraints="soft"``).  With hard bounds the QP
is primal infeasible whenever the model cannot keep the predicted states in the box
(an unstable linearisation over the horizon, or a start already outside it), and
:meth:`MPCSteer.solve` returns ``None``.  The soft variant adds one slack
``s_d >= 0`` per bounded state component ``d``, shared by all stages, in units of
the component's range ``r_d = x_max_d - x_min_d`` (``1`` where one side is
infinite)::

    x_min_d - r_d s_d <= x_{k,d} <= x_max_d + r_d s_d     (k = 1..L)
    cost  + ρ Σ_d s_d + ½ ρ₂ Σ_d s_d²

The decision vector is ``(s, U)``.  Because the normalised state weights are
``Q = 1 / r²``, a violation of one range then costs ``ρ`` in the same units as a
stage deviation of one range, so one ``ρ`` (``slack_weight``, default ``1e4``) suits
every env.  It is an *exact* (L1 in ``s``, i.e. L∞-over-the-horizon in the
violation) penalty: if the hard QP is feasible and, for each bounded ``d``,
``ρ > r_d Σ_k (λ^l_{k,d} + λ^u_{k,d})`` (the hard QP's multipliers of that
component, summed over the stages), the soft QP has ``s = 0`` and the hard
solution; ``ρ₂`` (``slack_weight_quadratic``, default ``0``) does not change that
(its gradient vanishes at ``s = 0``) and only makes the infeasible case strictly
convex in ``s``.  Where the hard QP is infeasible, the soft one trades ``ρ`` times
the peak violation of each component (over the stages and both sides, in range
units) against the tracking cost; with ``ρ`` large against that cost this is the
plan of least peak violation.  A two-sided bound takes two rows per stage (the
slack enters the two sides with opposite signs), a one-sided bound one row; the
per-step path is unchanged (the slack parts of ``P``, ``G`` and ``c`` are
constant).  A slack per (stage, component) would be an L1-over-the-horizon
penalty with ``ρ > r_d max_k λ_{k,d}``, but it makes the QP ``L·n_b`` variables
larger and PIQP 2.5x (h = 10) to 4.5x (h = 20) slower on the Acrobot, for the
same first action in the cases tried.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import piqp
from numpy.typing import ArrayLike, NDArray

_ROW_SCALE_FROM = 1e6
"""Constraint rows whose largest coefficient or offset exceeds this are rescaled."""

__all__ = ["STATE_CONSTRAINTS", "MPCSettings", "MPCSteer"]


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
        state_constraints: ``"hard"`` or ``"soft"`` (see :class:`MPCSteer`).
        slack_weight: ``ρ``, linear weight of the soft-constraint slacks.
        slack_weight_quadratic: ``ρ₂``, quadratic weight of the slacks.
    """

    horizon: int = 10
    q_diag: tuple[float, ...] = (1.0,)
    q_terminal_diag: tuple[float, ...] = (1000.0,)
    r_diag: tuple[float, ...] = (0.1,)
    eps_abs: float = 1e-7
    eps_rel: float = 1e-7
    max_iter: int = 100
    state_constraints: str = "hard"
    slack_weight: float = 1e4
    slack_weight_quadratic: float = 0.0


STATE_CONSTRAINTS = ("hard", "soft")
"""Values of ``state_constraints`` that :class:`MPCSteer` accepts."""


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
        state_constraints: ``"hard"`` or ``"soft"``.
        last_slack: Largest slack of the latest successful solve, in units of the
            range of its component (``0.0`` with hard constraints or before any).
        soft_violations: Count of successful solves whose largest slack exceeded
            :attr:`slack_tol` (always ``0`` with hard constraints).
        slack_tol: Threshold of :attr:`soft_violations` (range units; ``1e-6``, may
            be set per instance).
    """

    slack_tol: float = 1e-6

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
        state_constraints: str = "hard",
        slack_weight: float = 1e4,
        slack_weight_quadratic: float = 0.0,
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
            state_constraints: ``"hard"``: the state box is a constraint and a
                problem that cannot meet it fails (``solve`` returns ``None``);
                ``"soft"``: exact-penalty slacks (module docstring), so an
                infeasible box yields the least-violation plan.
            slack_weight: ``ρ > 0``, cost per unit of slack (one range of the
                component, in the units of the cost with normalised ``Q``); must
                exceed the constraint multipliers for exactness.  Soft only.
            slack_weight_quadratic: ``ρ₂ >= 0``, quadratic slack weight
                ``½ ρ₂ s²``; keeps exactness.  Soft only.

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
        lag = np.arange(h)[:, None] - np.arange(h)[None, :]
        self._lag_index = np.where(lag >= 0, lag + 1, 0)  # into [0, G^0 H, G^1 H, ...]
        self._prefix = np.tri(h, h, -1)  # prefix[L-1, k] = 1 for stages k < L-1
        for name, val in (("eps_abs", eps_abs), ("eps_rel", eps_rel)):
            if not (np.isfinite(val) and val > 0):
                raise ValueError(f"{name} must be positive, got {val}")
        if int(max_iter) != max_iter or max_iter < 1:
            raise ValueError(f"max_iter must be a positive integer, got {max_iter}")
        if state_constraints not in STATE_CONSTRAINTS:
            raise ValueError(
                f"state_constraints must be 'hard' or 'soft', got {state_constraints!r}"
            )
        if not (math.isfinite(slack_weight) and slack_weight > 0):
            raise ValueError(f"slack_weight must be a finite number > 0, got {slack_weight}")
        if not (math.isfinite(slack_weight_quadratic) and slack_weight_quadratic >= 0):
            raise ValueError(
                f"slack_weight_quadratic must be a finite number >= 0, got {slack_weight_quadratic}"
            )
        self.state_constraints = state_constraints
        self._setup_rows(float(slack_weight), float(slack_weight_quadratic))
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
        self._has_model = False
        self.failures: dict[str, int] = {}
        self.last_status: str | None = None
        self.last_actions: NDArray[np.float64] | None = None
        self.last_slack = 0.0
        self.soft_violations = 0

    def _setup_rows(self, rho: float, rho2: float) -> None:
        """The constant parts of the constraint rows, variable bounds and buffers.

        Decision vector ``(s, U)`` with ``ns`` slacks first (``ns = 0`` for hard
        constraints), so that the horizon-``L`` data are leading blocks.  Per stage
        the rows are, hard: the bounded components (two-sided rows); soft: the
        components with a finite upper bound, then those with a finite lower bound
        (one-sided rows, slack column ``-r_d`` resp. ``+r_d``).
        """
        h, m = self.horizon, self.action_dim
        lo, hi, b = self._x_min, self._x_max, self._bounded
        if self.state_constraints == "soft" and b.size:
            upper, lower = np.flatnonzero(np.isfinite(hi)), np.flatnonzero(np.isfinite(lo))
            rows = np.concatenate([upper, lower])
            width = hi[b] - lo[b]
            scale = np.where(np.isfinite(width) & (width > 0), width, 1.0)
            slot = np.searchsorted(b, rows)  # slack of each row's component
            block = np.zeros((rows.size, b.size))
            block[np.arange(rows.size), slot] = np.where(
                np.arange(rows.size) < upper.size, -scale[slot], scale[slot]
            )
            row_lo = np.concatenate([np.full(upper.size, -np.inf), lo[lower]])
            row_hi = np.concatenate([hi[upper], np.full(lower.size, np.inf)])
            ns = b.size
        else:
            rows, row_lo, row_hi, ns = b, lo[b], hi[b], 0
            block = np.zeros((b.size, 0))
        self._rows = rows
        self._ns = ns
        self._row_lo_tiled = np.tile(row_lo, h)
        self._row_hi_tiled = np.tile(row_hi, h)
        nv = ns + h * m
        self._x_l = np.concatenate([np.zeros(ns), np.tile(self._u_min, h)])
        self._x_u = np.concatenate([np.full(ns, np.inf), np.tile(self._u_max, h)])
        # Buffers, slack parts constant: the Hessians, the constraint matrix, c.
        self._hess = np.zeros((h, nv, nv))
        self._hess[:, np.arange(ns), np.arange(ns)] = rho2
        self._g_all = np.zeros((h * rows.size, nv))
        self._slack_block = np.tile(block, (h, 1))
        self._g_all[:, :ns] = self._slack_block
        self._c_buf = np.empty(nv)
        self._c_buf[:ns] = rho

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
            state_constraints=settings.state_constraints,
            slack_weight=settings.slack_weight,
            slack_weight_quadratic=settings.slack_weight_quadratic,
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
        ns = self._ns
        # 2 (SuᵀQ̄Su + R̄), exactly symmetric, after the (constant) slack block.
        np.add(hess, hess.transpose(0, 2, 1), out=self._hess[:, ns:, ns:])
        self._kx = 2.0 * allq[:, :, lm_all : lm_all + n]  # (h, hm, n): c = kx δx0 + kc
        self._kc = 2.0 * allq[:, :, lm_all + n]  # (h, hm)

        rows = self._rows
        nr = rows.shape[0]
        if nr:
            gu = su[:, rows, :].reshape(h * nr, lm_all)
            sxb = sx[:, rows, :].reshape(h * nr, n)
            offset = (xl[rows] + w[:, rows]).reshape(h * nr)
            # Row equilibration. A linear model that is unstable over the horizon makes
            # coefficients and bounds reach 1e30, which PIQP reads as infinite (it
            # then drops the row and prints a warning). Dividing each row by its
            # largest magnitude leaves the feasible set unchanged. Only rows beyond
            # 1e6 are scaled, so well-posed problems (and their multipliers) are
            # exactly those of the unscaled QP.
            big = np.maximum(np.abs(gu).max(axis=1), np.abs(sxb).max(axis=1))
            big = np.maximum(big, np.abs(offset))
            scale = np.where(big > _ROW_SCALE_FROM, 1.0 / big, 1.0)
            self._g_all[:, ns:] = gu * scale[:, None]
            self._g_all[:, :ns] = self._slack_block * scale[:, None]
            self._sx_b = sxb * scale[:, None]
            self._lo = (self._row_lo_tiled - offset) * scale
            self._hi = (self._row_hi_tiled - offset) * scale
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
        m, ns = self.action_dim, self._ns
        nv = ns + L * m  # (s, a_0, ..., a_{L-1})
        solver = self._solvers[i]
        c = self._c_buf[:nv]  # c[:ns] = ρ, constant
        np.matmul(self._kx[i, : nv - ns], x0, out=c[ns:])
        c[ns:] += self._kc[i, : nv - ns]
        nr = L * self._rows.shape[0]
        h_l = h_u = None
        if nr:
            t = self._sx_b[:nr] @ x0
            h_l, h_u = self._lo[:nr] - t, self._hi[:nr] - t
        # A full setup on every solve, never ``update``: PIQP's update carries bits of
        # the solver's history into the result (1e-15 apart from a fresh setup, which
        # grows along an extension), so with it a resumed run could not equal an
        # uninterrupted one. The setup costs no measurable time at these sizes.
        hess = np.asfortranarray(self._hess[i, :nv, :nv])
        gmat = np.asfortranarray(self._g_all[:nr, :nv]) if nr else None
        solver.setup(hess, c, None, None, gmat, h_l, h_u, self._x_l[:nv], self._x_u[:nv])
        status = solver.solve()
        if status != piqp.PIQP_SOLVED:
            name = status.name
            self.last_status = name
            self.failures[name] = self.failures.get(name, 0) + 1
            return None
        self.last_status = "PIQP_SOLVED"
        x = np.array(solver.result.x)
        if ns:
            self.last_slack = slack = max(float(x[:ns].max()), 0.0)
            self.soft_violations += slack > self.slack_tol
        self.last_actions = x[ns:].reshape(L, m)
        return np.minimum(np.maximum(x[ns : ns + m], self._u_min), self._u_max)
