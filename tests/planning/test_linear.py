"""Exact zero-order-hold discretisation of affine dynamics."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pps_explore.planning import affine_discretize


def _random_system(seed: int, n: int, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.normal(size=(n, n)), rng.normal(size=(n, m)), rng.normal(size=n)


@pytest.mark.parametrize(("n", "m", "dt"), [(4, 1, 0.2), (4, 2, 0.35), (2, 1, 1.0)])
def test_matches_ode_integration_with_constant_input(n: int, m: int, dt: float) -> None:
    a, b, c = _random_system(n + 10 * m, n, m)
    G, H, g = affine_discretize(a, b, c, dt)
    rng = np.random.default_rng(0)
    for _ in range(3):
        x0, u = rng.normal(size=n), rng.normal(size=m)
        sol = solve_ivp(lambda _t, x, u=u: a @ x + b @ u + c, (0.0, dt), x0, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(G @ x0 + H @ u + g, sol.y[:, -1], rtol=1e-9, atol=1e-10)


def test_double_integrator_analytic() -> None:
    dt, c = 0.1, np.array([0.7, -0.3])
    G, H, g = affine_discretize([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], c, dt)
    np.testing.assert_allclose(G, [[1.0, dt], [0.0, 1.0]], atol=1e-15)
    np.testing.assert_allclose(H, [[dt**2 / 2], [dt]], atol=1e-15)
    np.testing.assert_allclose(g, [c[0] * dt + c[1] * dt**2 / 2, c[1] * dt], atol=1e-15)


def test_not_an_euler_step() -> None:
    # For a stiff-ish A, Euler (I + A dt) is far off; the exact G is e^{A dt}.
    a = np.array([[-3.0, 2.0], [-2.0, -3.0]])
    G, _, g = affine_discretize(a, np.zeros((2, 1)), np.zeros(2), 0.5)
    assert np.abs(G - (np.eye(2) + 0.5 * a)).max() > 0.1
    np.testing.assert_allclose(g, 0.0, atol=1e-15)


def test_shapes_and_validation() -> None:
    G, H, g = affine_discretize(np.zeros((3, 3)), np.ones(3), np.zeros(3), 0.1)
    assert G.shape == (3, 3) and H.shape == (3, 1) and g.shape == (3,)
    assert G.dtype == H.dtype == g.dtype == np.float64
    with pytest.raises(ValueError, match="dt"):
        affine_discretize(np.zeros((2, 2)), np.ones((2, 1)), np.zeros(2), 0.0)
    with pytest.raises(ValueError, match="B"):
        affine_discretize(np.zeros((2, 2)), np.ones((3, 1)), np.zeros(2), 0.1)
    with pytest.raises(ValueError, match="finite"):
        affine_discretize(np.full((2, 2), np.nan), np.ones((2, 1)), np.zeros(2), 0.1)


@pytest.mark.parametrize(("n", "m", "dt"), [(4, 1, 0.05), (4, 2, 0.02), (2, 1, 0.2)])
def test_continuize_inverts_discretize(n: int, m: int, dt: float) -> None:
    from pps_explore.planning import affine_continuize

    a, b, c = _random_system(7 * n + m, n, m)
    G, H, g = affine_discretize(a, b, c, dt)
    a2, b2, c2, exact = affine_continuize(G, H, g, dt)
    assert exact
    np.testing.assert_allclose(a2, a, rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(b2, b, rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(c2, c, rtol=1e-8, atol=1e-8)


def test_continuize_of_a_sampled_step_predicts_it_exactly() -> None:
    # a step model that is no ZOH of anything simple: the round trip must still hold
    from pps_explore.planning import affine_continuize

    rng = np.random.default_rng(3)
    G = np.eye(3) + 0.05 * rng.normal(size=(3, 3))
    H, g = 0.05 * rng.normal(size=(3, 2)), 0.01 * rng.normal(size=3)
    a, b, c, exact = affine_continuize(G, H, g, 0.04)
    assert exact
    G2, H2, g2 = affine_discretize(a, b, c, 0.04)
    np.testing.assert_allclose(G2, G, atol=1e-12)
    np.testing.assert_allclose(H2, H, atol=1e-12)
    np.testing.assert_allclose(g2, g, atol=1e-12)


def test_continuize_falls_back_to_first_order_without_a_real_log() -> None:
    # a clipped coordinate makes G singular: no real logarithm exists
    from pps_explore.planning import affine_continuize

    G = np.array([[0.0, 0.0], [0.1, 1.0]])
    H, g = np.array([[0.0], [0.2]]), np.array([0.0, 0.3])
    a, b, c, exact = affine_continuize(G, H, g, 0.1)
    assert not exact
    np.testing.assert_allclose(a, (G - np.eye(2)) / 0.1)
    np.testing.assert_allclose(b, H / 0.1)
    np.testing.assert_allclose(c, g / 0.1)


def test_continuize_rejects_bad_shapes() -> None:
    from pps_explore.planning import affine_continuize

    with pytest.raises(ValueError, match="H must have shape"):
        affine_continuize(np.eye(2), np.ones((3, 1)), np.zeros(2), 0.1)
    with pytest.raises(ValueError, match="dt must be positive"):
        affine_continuize(np.eye(2), np.ones((2, 1)), np.zeros(2), 0.0)


@pytest.mark.parametrize("seed", range(4))
def test_fast_log_equals_scipy_logm(seed: int) -> None:
    # the planner's own matrix logarithm against SciPy's (an independent algorithm)
    from scipy.linalg import logm

    from pps_explore.planning.linear import _log_near_identity

    rng = np.random.default_rng(seed)
    n = 3 + seed
    m = np.eye(n) + rng.normal(size=(n, n)) * (0.05 + 0.3 * seed)
    np.testing.assert_allclose(_log_near_identity(m), np.real(logm(m)), atol=1e-10)


def test_fast_log_of_a_defective_matrix() -> None:
    # a pure integrator's step model is a Jordan block: no eigenvector basis
    from pps_explore.planning.linear import _log_near_identity

    jordan = np.array([[1.0, 0.3, 0.0], [0.0, 1.0, 0.3], [0.0, 0.0, 1.0]])
    nilpotent = jordan - np.eye(3)
    want = nilpotent - nilpotent @ nilpotent / 2  # log(I + N) for N^3 = 0
    np.testing.assert_allclose(_log_near_identity(jordan), want, atol=1e-13)
