"""Shrinking-horizon MPC steering on the double integrator, against independent solves."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize

from pps_explore.planning import MPCSettings, MPCSteer, affine_discretize

DT = 0.1
A = np.array([[0.0, 1.0], [0.0, 0.0]])
B = np.array([[0.0], [1.0]])
X_MIN, X_MAX = np.array([-10.0, -2.5]), np.array([10.0, 2.5])
Q, Q_L, R = np.array([1.0, 1.0]), np.array([1000.0, 1000.0]), np.array([0.1])
# The true plant: exact ZOH of d/dt (p, v) = (v, u), independent of any linearisation.
G_TRUE, H_TRUE, _ = affine_discretize(A, B, np.zeros(2), DT)


def _steer(horizon: int = 15, x_min=X_MIN, x_max=X_MAX, **kwargs) -> MPCSteer:
    return MPCSteer(horizon, Q, Q_L, R, x_min, x_max, [-1.0], [1.0], **kwargs)


def _set_target(steer: MPCSteer, target, x_lin=None, u_lin=0.0) -> None:
    """Model linearised at (x_lin, u_lin): c = f(x_lin, u_lin) = (v_lin, u_lin)."""
    x_lin = np.asarray(target if x_lin is None else x_lin, dtype=float)
    G, H, g = affine_discretize(A, B, [x_lin[1], u_lin], DT)
    steer.set_model(G, H, g, x_lin, [u_lin], target)


def _closed_loop(steer: MPCSteer, start, target, x_lin=None):
    x_lin = np.asarray(target if x_lin is None else x_lin, dtype=float)
    x = np.asarray(start, dtype=float)
    states, actions = [x], []
    for L in range(steer.horizon, 0, -1):
        a = steer.solve(L, x - x_lin)
        assert a is not None, steer.failures
        x = G_TRUE @ x + H_TRUE @ a
        states.append(x)
        actions.append(a)
    return np.array(states), np.array(actions)


def _reference_plan(start, target, L: int, x_min=X_MIN, x_max=X_MAX) -> np.ndarray:
    """The horizon-L QP solved by SLSQP, simulating the plant step by step."""
    target = np.asarray(target, dtype=float)

    def rollout(u):
        x, xs = np.asarray(start, dtype=float), []
        for a in u:
            x = G_TRUE @ x + H_TRUE[:, 0] * a
            xs.append(x)
        return np.array(xs)

    def cost(u):
        e = rollout(u) - target
        return (e[:-1] ** 2 @ Q).sum() + e[-1] ** 2 @ Q_L + R[0] * (u**2).sum()

    finite = np.isfinite(np.concatenate([x_min, x_max]))

    def margins(u):
        xs = rollout(u)
        return np.concatenate([xs - x_min, x_max - xs], axis=1)[:, finite].ravel()

    res = minimize(
        cost,
        np.zeros(L),
        method="SLSQP",
        bounds=[(-1.0, 1.0)] * L,
        constraints=[{"type": "ineq", "fun": margins}] if finite.any() else [],
        options={"ftol": 1e-14, "maxiter": 500},
    )
    assert res.success, res.message
    return res.x


def test_reaches_a_reachable_target() -> None:
    steer = _steer()
    target = np.array([0.5, 0.5])
    _set_target(steer, target)
    states, actions = _closed_loop(steer, [0.0, 0.0], target)
    np.testing.assert_allclose(states[-1], target, atol=0.01)
    assert np.all(np.abs(actions) <= 1.0)
    assert np.all((states >= X_MIN) & (states <= X_MAX))
    assert steer.failures == {}
    assert steer.last_status == "PIQP_SOLVED"


def test_constraints_hold_when_active() -> None:
    # Reaching (3.6, 2.5) from (0, 2) in 1.5 s needs full thrust up to the speed limit.
    steer = _steer()
    target = np.array([3.6, 2.5])
    _set_target(steer, target)
    states, actions = _closed_loop(steer, [0.0, 2.0], target)
    np.testing.assert_allclose(states[-1], target, atol=0.01)
    assert np.all(np.abs(actions) <= 1.0)
    assert np.isclose(np.abs(actions), 1.0).sum() >= 3  # action bound active
    assert states[:, 1].max() <= X_MAX[1] + 1e-6
    assert states[:, 1].max() >= X_MAX[1] - 1e-4  # velocity bound active


@pytest.mark.parametrize(
    ("start", "target"),
    [
        ([0.0, 2.0], [3.6, 2.5]),  # velocity and action bounds active
        ([1.0, -0.5], [-0.4, 0.3]),  # interior
    ],
)
def test_plan_matches_slsqp(start, target) -> None:
    steer = _steer()
    _set_target(steer, np.asarray(target))
    a0 = steer.solve(15, np.asarray(start) - target)
    assert a0 is not None
    ref = _reference_plan(start, target, 15)
    np.testing.assert_allclose(steer.last_actions[:, 0], ref, atol=2e-4)
    assert a0[0] == pytest.approx(ref[0], abs=2e-4)


def test_plan_with_other_linearisation_point_matches_slsqp() -> None:
    # Linearised away from the target with u_lin != 0, one-sided infinite bound on p.
    x_min, x_max = np.array([-np.inf, -2.5]), np.array([10.0, 2.5])
    steer = _steer(horizon=12, x_min=x_min, x_max=x_max)
    start, target, x_lin = np.array([0.2, 1.0]), np.array([1.5, 1.5]), np.array([1.0, 0.8])
    _set_target(steer, target, x_lin=x_lin, u_lin=0.3)
    assert steer.solve(12, start - x_lin) is not None
    ref = _reference_plan(start, target, 12, x_min, x_max)
    np.testing.assert_allclose(steer.last_actions[:, 0], ref, atol=2e-4)


def test_unconstrained_plan_matches_kkt_solve() -> None:
    inf = np.full(2, np.inf)
    steer = MPCSteer(8, Q, Q_L, R, -inf, inf, [-1e6], [1e6])  # no state rows at all
    start, target = np.array([0.3, -0.2]), np.array([-0.1, 0.4])
    _set_target(steer, target)
    assert steer.solve(8, start - target) is not None
    # Least squares on the stacked rollout, built with explicit loops.
    L = 8
    su, sx = np.zeros((2 * L, L)), np.zeros((2 * L, 2))
    for k in range(L):
        sx[2 * k : 2 * k + 2] = np.linalg.matrix_power(G_TRUE, k + 1)
        for j in range(k + 1):
            su[2 * k : 2 * k + 2, j] = np.linalg.matrix_power(G_TRUE, k - j) @ H_TRUE[:, 0]
    w = np.concatenate([np.tile(Q, L - 1), Q_L])
    e0 = sx @ start - np.tile(target, L)
    u = np.linalg.solve(su.T @ (w[:, None] * su) + R[0] * np.eye(L), -su.T @ (w * e0))
    np.testing.assert_allclose(steer.last_actions[:, 0], u, rtol=1e-6, atol=1e-7)


def test_infeasible_start_returns_none_and_is_counted() -> None:
    steer = _steer()
    target = np.array([0.5, 0.5])
    _set_target(steer, target)
    # v = 3 > 2.5: with |u| <= 1 the velocity cannot re-enter the box in one step.
    assert steer.solve(15, np.array([0.0, 3.0]) - target) is None
    assert sum(steer.failures.values()) == 1
    assert steer.last_status != "PIQP_SOLVED"
    # Position bound: at p = 9.9 moving at 2.5 m/s the car overshoots p = 10.
    assert steer.solve(15, np.array([9.9, 2.5]) - target) is None
    assert sum(steer.failures.values()) == 2
    # The same solver recovers for a feasible start.
    assert steer.solve(15, np.array([0.0, 0.0]) - target) is not None
    assert sum(steer.failures.values()) == 2
    assert steer.solve(15, np.array([np.nan, 0.0])) is None
    assert steer.failures["NON_FINITE_STATE"] == 1 and steer.last_status == "NON_FINITE_STATE"


@pytest.mark.parametrize("mode", ["hard", "soft"])
def test_solver_reuse_across_models_matches_fresh_solver(mode: str) -> None:
    # Models with different (G, H) -- as for a nonlinear env linearised at new targets --
    # so a solver still holding the previous model's Hessian / constraints would differ.
    reused = _steer(horizon=10, state_constraints=mode)
    rng = np.random.default_rng(0)
    for stiffness, gain in [(0.0, 1.0), (2.0, 0.6), (-1.5, 1.4), (0.0, 1.0)]:
        a = np.array([[0.0, 1.0], [-stiffness, -0.3]])
        target = rng.uniform([-2.0, -1.0], [2.0, 1.0])
        c = a @ target  # f(target, 0) for d/dt x = A x + B u
        G, H, g = affine_discretize(a, gain * B, c, DT)
        fresh = _steer(horizon=10, state_constraints=mode)
        for steer in (reused, fresh):
            steer.set_model(G, H, g, target, [0.0], target)
        for L in (10, 7, 3, 1, 10):
            dx = rng.uniform([-1.0, -0.5], [1.0, 0.5])
            a_reused, a_fresh = reused.solve(L, dx), fresh.solve(L, dx)
            assert a_reused is not None and a_fresh is not None
            np.testing.assert_allclose(reused.last_actions, fresh.last_actions, atol=1e-8)


def test_horizon_one_closed_form() -> None:
    steer = _steer()
    target = np.array([0.5, 0.5])
    _set_target(steer, target)
    x0 = np.array([0.45, 0.52])
    a = steer.solve(1, x0 - target)
    e = G_TRUE @ x0 - target
    h = H_TRUE[:, 0]
    expected = np.clip(-(h * Q_L) @ e / ((h * Q_L) @ h + R[0]), -1.0, 1.0)
    assert a[0] == pytest.approx(expected, abs=1e-6)


def test_settings_and_validation() -> None:
    settings = MPCSettings(horizon=5, q_diag=(1.0,), q_terminal_diag=(100.0,), r_diag=(0.1,))
    steer = MPCSteer.from_settings(settings, X_MIN, X_MAX, [-1.0], [1.0])
    assert (steer.horizon, steer.state_dim, steer.action_dim) == (5, 2, 1)
    with pytest.raises(RuntimeError, match="set_model"):
        steer.solve(5, np.zeros(2))
    _set_target(steer, np.zeros(2))
    with pytest.raises(ValueError, match="L must"):
        steer.solve(6, np.zeros(2))
    with pytest.raises(ValueError, match="L must"):
        steer.solve(0, np.zeros(2))
    with pytest.raises(ValueError, match="unknown PIQP setting"):
        _steer(solver_options={"no_such_option": 1})
    with pytest.raises(ValueError, match="positive definite"):
        MPCSteer(5, Q, Q_L, [0.0], X_MIN, X_MAX, [-1.0], [1.0])
    with pytest.raises(ValueError, match="bounds"):
        MPCSteer(5, Q, Q_L, R, X_MAX, X_MIN, [-1.0], [1.0])
    assert _steer(solver_options={"preconditioner_iter": 3}) is not None
    with pytest.raises(ValueError, match="state_constraints must be 'hard' or 'soft'"):
        _steer(state_constraints="Soft")
    with pytest.raises(ValueError, match="state_constraints must be 'hard' or 'soft'"):
        MPCSteer.from_settings(MPCSettings(state_constraints="none"), X_MIN, X_MAX, [-1], [1])
    with pytest.raises(ValueError, match="slack_weight must be"):
        _steer(state_constraints="soft", slack_weight=0.0)
    with pytest.raises(ValueError, match="slack_weight_quadratic must be"):
        _steer(state_constraints="soft", slack_weight_quadratic=-1.0)
    soft = MPCSteer.from_settings(
        MPCSettings(state_constraints="soft", slack_weight=5.0), X_MIN, X_MAX, [-1.0], [1.0]
    )
    assert soft.state_constraints == "soft" and soft.soft_violations == 0
    assert soft.last_slack == 0.0


# --- soft state constraints -----------------------------------------------------------


def _plan_states(start, actions) -> np.ndarray:
    """x_1..x_L of the true plant under a plan (the model is exact for the DI)."""
    x, xs = np.asarray(start, dtype=float), []
    for a in np.asarray(actions).reshape(-1):
        x = G_TRUE @ x + H_TRUE[:, 0] * a
        xs.append(x)
    return np.array(xs)


@pytest.mark.parametrize("x_min", [X_MIN, np.array([-np.inf, -2.5])])
def test_soft_equals_hard_when_feasible(x_min) -> None:
    # Random feasible problems, many with the speed limit active.  The weights of this
    # file are not normalised (Q = 1, Q_L = 1000 against 1/range² = 1/25 for v), so the
    # multipliers reach ~1e4 and rho must be larger than the default (see the test below).
    hard = _steer(x_min=x_min)
    soft = _steer(x_min=x_min, state_constraints="soft", slack_weight=1e6)
    rng = np.random.default_rng(0)
    active = 0
    for _ in range(60):
        sign = rng.choice([-1.0, 1.0])
        start = np.array([rng.uniform(-4, 4), sign * rng.uniform(0.0, 2.5)])
        target = np.array([start[0] + sign * rng.uniform(0.5, 5), sign * rng.uniform(2.0, 2.5)])
        L = int(rng.integers(1, 16))
        _set_target(hard, target)
        _set_target(soft, target)
        a_hard, a_soft = hard.solve(L, start - target), soft.solve(L, start - target)
        assert a_hard is not None and a_soft is not None
        np.testing.assert_allclose(a_soft, a_hard, atol=1e-5)
        np.testing.assert_allclose(soft.last_actions, hard.last_actions, atol=1e-5)
        assert soft.last_slack < 1e-7
        active += np.abs(_plan_states(start, hard.last_actions)[:, 1]).max() > 2.5 - 1e-5
    assert active >= 10  # the velocity constraint binds in a good share of the problems
    assert soft.soft_violations == 0 and soft.failures == {} and hard.failures == {}
    assert hard.last_slack == 0.0 and hard.soft_violations == 0


def test_soft_is_exact_above_the_multiplier_threshold() -> None:
    # Exact-penalty theory: with one slack per component, in units of its range r_d,
    # the soft QP reproduces the hard one iff rho > max_d r_d Σ_k λ_{k,d}.
    start, target = np.array([0.0, 2.0]), np.array([3.6, 2.5])  # speed limit active
    hard = _steer()
    _set_target(hard, target)
    assert hard.solve(15, start - target) is not None
    res = hard._solvers[14].result  # two-sided rows (p, v) per stage
    lam = (np.abs(res.z_l) + np.abs(res.z_u)).reshape(15, 2) * (X_MAX - X_MIN)
    threshold = lam.sum(axis=0).max()
    assert threshold > 1.0
    above = _steer(state_constraints="soft", slack_weight=3.0 * threshold)
    below = _steer(state_constraints="soft", slack_weight=0.5 * threshold)
    for steer in (above, below):
        _set_target(steer, target)
        assert steer.solve(15, start - target) is not None
    # (rho is only ~40 here, so PIQP's 1e-7 tolerances leave ~1e-5 in the flat part.)
    np.testing.assert_allclose(above.last_actions, hard.last_actions, atol=5e-5)
    assert above.last_slack < 1e-7 and above.soft_violations == 0
    # Below: a cheaper plan that overshoots the speed limit, by exactly r_v * slack.
    assert below.last_slack > 1e-4 and below.soft_violations == 1
    assert np.abs(below.last_actions - hard.last_actions).max() > 1e-2
    v_peak = _plan_states(start, below.last_actions)[:, 1].max()
    assert v_peak - X_MAX[1] == pytest.approx(5.0 * below.last_slack, rel=1e-4)


def test_soft_returns_least_violation_action_where_hard_is_infeasible() -> None:
    target = np.array([0.5, 0.5])
    hard, soft = _steer(), _steer(state_constraints="soft")
    for steer in (hard, soft):
        _set_target(steer, target)
    # v = 3 > 2.5: the first predicted state violates the speed limit whatever u is.
    start = np.array([0.0, 3.0])
    assert hard.solve(15, start - target) is None
    assert sum(hard.failures.values()) == 1
    a = soft.solve(15, start - target)
    assert a is not None and soft.last_status == "PIQP_SOLVED" and soft.failures == {}
    assert -1.0 <= a[0] <= 1.0
    assert a[0] == pytest.approx(-1.0, abs=1e-6)  # full braking
    # Least peak violation: v_1 = 3 - 0.1 = 2.9, 0.4 over, in units of the range 5.
    assert soft.last_slack == pytest.approx(0.4 / 5.0, abs=1e-6)
    assert soft.soft_violations == 1
    # Position: at p = 9.9 moving at 2.5 m/s the car overshoots p = 10 by 2.525 m at
    # best (full braking for 1.5 s), 2.525 / 20 in units of the position range.
    start = np.array([9.9, 2.5])
    assert hard.solve(15, start - target) is None
    a = soft.solve(15, start - target)
    assert a is not None and a[0] == pytest.approx(-1.0, abs=1e-6)
    assert soft.last_slack == pytest.approx(2.525 / 20.0, abs=1e-6)
    assert soft.soft_violations == 2
    # Closed loop from v = 3: brakes back into the box; the count only grows while
    # the predicted violation is positive.
    soft.soft_violations = 0
    x = np.array([0.0, 3.0])
    for L in range(15, 0, -1):
        a = soft.solve(L, x - target)
        assert a is not None
        x = G_TRUE @ x + H_TRUE @ a
    assert soft.soft_violations == 4  # from v = 3.0, 2.9, 2.8, 2.7 (v_1 > 2.5); then 0
    assert abs(x[1]) <= 2.5 and soft.last_slack < 1e-7
    # A feasible start right after: the slack is back at zero, hard agrees.
    for steer in (hard, soft):
        assert steer.solve(15, np.zeros(2) - target) is not None
    np.testing.assert_allclose(soft.last_actions, hard.last_actions, atol=1e-5)
    assert soft.last_slack < 1e-7


@pytest.mark.parametrize("mode", ["hard", "soft"])
def test_exploding_linear_model_rows_are_equilibrated(mode: str) -> None:
    """An unstable model over the horizon (coefficients ~1e34) gives O(1) constraint rows.

    PIQP treats bounds beyond 1e30 as infinite (it drops such rows), so rows whose
    coefficients explode are divided by their largest magnitude; rows below 1e6 are
    left exactly as they are.
    """
    a = np.array([[20.0, 1.0], [0.0, 20.0]])  # e^{20 * 4 s} ~ 5e34 over h = 20 steps
    b = np.array([[0.0], [1.0]])
    g, h, gv = affine_discretize(a, b, np.zeros(2), 0.2)
    steer = MPCSteer(
        20,
        np.eye(2),
        100 * np.eye(2),
        [0.1],
        [-10, -10],
        [10, 10],
        [-1.0],
        [1.0],
        state_constraints=mode,
    )
    steer.set_model(g, h, gv, np.zeros(2), np.zeros(1), np.zeros(2))
    rows = np.abs(np.c_[steer._g_all, steer._sx_b])
    assert np.abs(np.linalg.matrix_power(g, 20)).max() > 1e30  # the raw model does explode
    assert rows.max() <= 1e6 + 1e-9
    finite = np.isfinite(steer._lo)
    assert (
        np.abs(steer._lo[finite]).max() <= 1e6
        and np.abs(steer._hi[np.isfinite(steer._hi)]).max() <= 1e6
    )
    # the first step's rows are moderate and unscaled: x_1 = G x_0 + H a_0
    n_rows = steer._rows.shape[0]
    np.testing.assert_allclose(steer._sx_b[:n_rows], g[steer._rows])
    action = steer.solve(20, np.array([1e-3, -1e-3]))
    assert action is None or -1.0 <= action[0] <= 1.0
