"""AQR distance: tables vs. ODE integration, vectorised cost, nearest node, robustness."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pps_explore.planning import AQRMetric, aqr_cost_reference, aqr_features

DI_A = np.array([[0.0, 1.0], [0.0, 0.0]])
DI_B = np.array([[0.0], [1.0]])


def _stable_system(seed: int, n: int = 4, m: int = 2):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(n, n))
    a -= (np.linalg.eigvals(a).real.max() + 0.5) * np.eye(n)
    b = rng.normal(size=(n, m))
    c = rng.normal(size=n)
    q = rng.normal(size=(m, m))
    r = q @ q.T + m * np.eye(m)
    return a, b, c, r


SYSTEMS = {
    "double_integrator": (DI_A, DI_B, np.array([0.7, -0.2]), np.array([[0.5]])),
    "random_stable": _stable_system(7),
}


def _ode_tables(a, b, c, r, times):
    """Φ, γ and P on ``times`` by integrating their ODEs (independent of the metric)."""
    n = a.shape[0]
    w = b @ np.linalg.solve(r, b.T)

    def rhs(_t, y):
        phi = y[: n * n].reshape(n, n)
        gam = y[n * n : n * n + n]
        p = y[n * n + n :].reshape(n, n)
        return np.concatenate([(a @ phi).ravel(), a @ gam + c, (a @ p + p @ a.T + w).ravel()])

    y0 = np.concatenate([np.eye(n).ravel(), np.zeros(n), np.zeros(n * n)])
    sol = solve_ivp(rhs, (0.0, times[-1]), y0, t_eval=times, rtol=1e-12, atol=1e-14)
    assert sol.success
    y = sol.y.T
    return (
        y[:, : n * n].reshape(-1, n, n),
        y[:, n * n : n * n + n],
        y[:, n * n + n :].reshape(-1, n, n),
    )


@pytest.mark.parametrize("name", list(SYSTEMS))
def test_tables_and_costs_match_ode_integration(name: str) -> None:
    a, b, c, r = SYSTEMS[name]
    metric = AQRMetric.build(a, b, c, r, horizon_step=0.1, num_horizons=30)
    np.testing.assert_allclose(metric.horizons, 0.1 * np.arange(1, 31))
    phi, gam, gram = _ode_tables(a, b, c, r, metric.horizons)
    np.testing.assert_allclose(metric.phi, phi, rtol=1e-9, atol=1e-11)
    np.testing.assert_allclose(metric.gamma, gam, rtol=1e-9, atol=1e-11)
    np.testing.assert_allclose(metric.gramian, gram, rtol=1e-8, atol=1e-12)

    rng = np.random.default_rng(1)
    x_bar = rng.normal(size=(20, a.shape[0]))
    d = np.einsum("kij,nj->nki", phi, x_bar) + gam[None]  # (N, K, n)
    expected = metric.horizons + 0.5 * np.einsum(
        "nki,nki->nk", d, np.linalg.solve(gram[None], d[..., None])[..., 0]
    )
    np.testing.assert_allclose(metric.costs(x_bar), expected, rtol=1e-6)


@pytest.mark.parametrize("name", list(SYSTEMS))
def test_vectorised_cost_matches_reference(name: str) -> None:
    a, b, c, r = SYSTEMS[name]
    metric = AQRMetric.build(a, b, c, r, horizon_step=0.15, num_horizons=20)
    rng = np.random.default_rng(2)
    x_bar = rng.normal(size=(100, a.shape[0])) * 2.0
    ref = np.array([[aqr_cost_reference(a, b, c, r, x, t) for t in metric.horizons] for x in x_bar])
    np.testing.assert_allclose(metric.costs(x_bar), ref, rtol=1e-6)
    j_min, t_best = metric.cost(x_bar)
    np.testing.assert_allclose(j_min, ref.min(axis=1), rtol=1e-6)
    k_best = np.rint(t_best / 0.15).astype(int) - 1
    np.testing.assert_allclose(ref[np.arange(100), k_best], ref.min(axis=1), rtol=1e-6)


def test_double_integrator_closed_form() -> None:
    # P(T) = (1/r) [[T³/3, T²/2], [T²/2, T]]; P⁻¹ = (12 r / T⁴) [[T, -T²/2], [-T²/2, T³/3]].
    r, c = 0.5, np.array([0.7, -0.2])
    metric = AQRMetric.build(DI_A, DI_B, c, [[r]], horizon_step=0.25, num_horizons=12)
    x_bar = np.array([[0.3, -0.4], [-1.0, 0.5], [2.0, 0.0]])
    for k, t in enumerate(metric.horizons):
        p_inv = 12 * r / t**4 * np.array([[t, -(t**2) / 2], [-(t**2) / 2, t**3 / 3]])
        for i, (p, v) in enumerate(x_bar):
            d = np.array([p + v * t + c[0] * t + c[1] * t**2 / 2, v + c[1] * t])
            assert metric.costs(x_bar)[i, k] == pytest.approx(t + 0.5 * d @ p_inv @ d, rel=1e-7)


def _di_metric(target_velocity: float) -> AQRMetric:
    # Linearised at x_r = (p_r, v_r), u = 0: c = f(x_r, 0) = (v_r, 0).
    return AQRMetric.build(DI_A, DI_B, [target_velocity, 0.0], [[1.0]], 0.1, 50)


def test_nearest_obvious() -> None:
    metric = _di_metric(0.0)
    target = np.array([1.0, 0.0])
    nodes = np.array([[5.0, 2.0], [-3.0, 1.0], [1.0, 0.0], [1.5, -2.0]])
    index, j, t = metric.nearest(nodes - target)
    assert index == 2
    # x̄ = 0 and c = 0: d = 0, so J = T at the shortest horizon.
    assert j == pytest.approx(metric.horizons[0])
    assert t == pytest.approx(metric.horizons[0])


def test_nearest_differs_from_euclidean() -> None:
    # Target at p = 0 moving right at v = 1. Node 0 is 1 m behind it at the same speed:
    # it coasts onto the target in ~1 s.  Node 1 is 0.1 m past the target, moving away:
    # Euclidean-nearest, but it must turn around and come back.
    metric = _di_metric(1.0)
    target = np.array([0.0, 1.0])
    nodes = np.array([[-1.0, 1.0], [0.1, 1.0]])
    x_bar = nodes - target
    assert int(np.argmin(np.linalg.norm(x_bar, axis=1))) == 1
    index, j, t = metric.nearest(x_bar)
    assert index == 0
    assert j < 1.0 + 1e-9 and 0.7 <= t <= 1.0
    j_all, _ = metric.cost(x_bar)
    assert j_all[1] > 4.0  # turning around costs (min over T of T + 6 (0.1+T)²/T³ ≈ 5.1)


def test_nearest_mask_excludes_nodes() -> None:
    metric = _di_metric(0.0)
    target = np.array([1.0, 0.0])
    nodes = np.array([[5.0, 2.0], [0.9, 0.1], [1.0, 0.0], [1.5, -2.0]])
    x_bar = nodes - target
    assert metric.nearest(x_bar)[0] == 2
    mask = np.array([True, True, False, True])
    index, j, _ = metric.nearest(x_bar, mask)
    assert index == 1
    j_all, _ = metric.cost(x_bar)
    assert j == pytest.approx(j_all[1])
    assert metric.nearest(x_bar, np.array([True, False, False, False]))[0] == 0
    with pytest.raises(ValueError, match="eligible"):
        metric.nearest(x_bar, np.zeros(4, dtype=bool))
    with pytest.raises(ValueError, match="mask"):
        metric.nearest(x_bar, np.ones(3, dtype=bool))


def test_nearest_with_wrapped_angles() -> None:
    period = 2 * np.pi

    def fold(d: np.ndarray) -> np.ndarray:  # the envs' state_difference, angle = dim 0
        d = d.copy()
        d[..., 0] = np.mod(d[..., 0] + period / 2, period) - period / 2
        return d

    metric = _di_metric(0.0)
    target = np.array([np.pi - 0.1, 0.0])
    nodes = np.array([[-np.pi + 0.1, 0.0], [2.0, 0.0]])  # raw gaps 6.08 rad and 1.04 rad
    assert metric.nearest(fold(nodes - target))[0] == 0  # folded gap 0.2 rad
    assert metric.nearest(nodes - target)[0] == 1  # without folding the far side looks far


def test_nearest_large_tree_matches_cost_argmin() -> None:
    # More nodes than one block of `nearest` (the last block partial), with a mask: the
    # same answer as a full argmin, wherever the best node sits.
    a, b, c, r = _stable_system(3, n=4, m=1)
    metric = AQRMetric.build(a, b, c, r, 0.1, 20)
    rng = np.random.default_rng(4)
    num = 10_001
    x_bar = rng.normal(size=(num, 4)) * 3.0
    cheapest = int(np.argmin(metric.cost(x_bar)[0]))
    for best in (num - 1, 5_000, 0):
        x = x_bar.copy()
        x[[best, cheapest]] = x[[cheapest, best]]  # move the cheapest node to `best`
        j_all, t_all = metric.cost(x)
        assert int(np.argmin(j_all)) == best
        assert metric.nearest(x)[0] == best
        mask = rng.random(num) > 0.3
        mask[best] = False
        expected = int(np.argmin(np.where(mask, j_all, np.inf)))
        index, j, t = metric.nearest(x, mask)
        assert index == expected and j == pytest.approx(j_all[expected]) and t == t_all[expected]


def test_features_expand_the_quadratic_form() -> None:
    rng = np.random.default_rng(5)
    x = rng.normal(size=(7, 3))
    f = aqr_features(x)
    assert f.shape == (3 * 4 // 2 + 3 + 1, 7)
    iu, ju = np.triu_indices(3)
    np.testing.assert_allclose(f[:6], (x[:, iu] * x[:, ju]).T)
    np.testing.assert_allclose(f[6:9], x.T)
    np.testing.assert_allclose(f[9], 1.0)


def test_badly_scaled_mountain_car_is_finite() -> None:
    # Mountain Car: position ~1, velocity ~0.07, force gain 0.0015, dt = 1 s.
    p_r, v_r = -0.5, 0.03
    a = np.array([[0.0, 1.0], [0.0075 * np.sin(3 * p_r), 0.0]])
    b = np.array([[0.0], [0.0015]])
    c = np.array([v_r, -0.0025 * np.cos(3 * p_r)])
    metric = AQRMetric.build(a, b, c, [[1.0]], horizon_step=1.0, num_horizons=200)
    assert metric.horizons.shape == (200,)
    rng = np.random.default_rng(6)
    x_bar = rng.uniform([-1.8, -0.14], [1.8, 0.14], size=(500, 2))
    j = metric.costs(x_bar)
    assert np.isfinite(j).all() and (j > 0).all()
    ref = [aqr_cost_reference(a, b, c, [[1.0]], x_bar[0], t) for t in (1.0, 10.0, 100.0)]
    np.testing.assert_allclose(j[0, [0, 9, 99]], ref, rtol=1e-5)


def test_tiny_horizons_are_finite_and_accurate() -> None:
    metric = AQRMetric.build(DI_A, DI_B, [0.5, 0.0], [[1.0]], horizon_step=1e-3, num_horizons=5)
    x_bar = np.array([[1e-4, 0.0], [0.2, -0.1]])
    j = metric.costs(x_bar)
    assert np.isfinite(j).all()
    ref = [aqr_cost_reference(DI_A, DI_B, [0.5, 0.0], [[1.0]], x_bar[1], 1e-3)]
    np.testing.assert_allclose(j[1, 0], ref, rtol=1e-5)


def test_uncontrollable_direction_is_huge_but_finite() -> None:
    # Position not reachable at all (A = 0): deviations in it cost ~1/(rcond P_vv).
    metric = AQRMetric.build(np.zeros((2, 2)), DI_B, np.zeros(2), [[1.0]], 0.1, 5)
    j_min, _ = metric.cost(np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]))
    assert np.isfinite(j_min).all()
    assert j_min[0] > 1e8
    # Velocity is controllable: J = T + 1/(2T), smallest on the grid 0.1..0.5 at T = 0.5.
    assert j_min[1] == pytest.approx(0.5 + 1 / (2 * 0.5))
    assert j_min[2] == pytest.approx(0.1)


def test_unstable_system_drops_overflowing_horizons() -> None:
    a = np.array([[60.0, 1.0], [0.0, 55.0]])
    metric = AQRMetric.build(a, DI_B, [1.0, 1.0], [[1.0]], horizon_step=1.0, num_horizons=30)
    assert 0 < metric.horizons.shape[0] < 30
    assert np.isfinite(metric.weights).all()
    x_bar = np.random.default_rng(8).normal(size=(50, 2))
    j_min, t_best = metric.cost(x_bar)
    assert not np.isnan(j_min).any() and not np.isnan(t_best).any()
    index, j, t = metric.nearest(x_bar)
    assert 0 <= index < 50 and not np.isnan(j) and np.isfinite(t)


def test_build_validation() -> None:
    with pytest.raises(ValueError, match="positive definite"):
        AQRMetric.build(DI_A, DI_B, [0.0, 0.0], [[-1.0]], 0.1, 5)
    with pytest.raises(ValueError, match="horizon_step"):
        AQRMetric.build(DI_A, DI_B, [0.0, 0.0], [[1.0]], 0.0, 5)
    with pytest.raises(ValueError, match="num_horizons"):
        AQRMetric.build(DI_A, DI_B, [0.0, 0.0], [[1.0]], 0.1, 0)
    with pytest.raises(ValueError, match="Gramian"):
        AQRMetric.build(DI_A, np.zeros((2, 1)), [0.0, 0.0], [[1.0]], 0.1, 5)
    metric = AQRMetric.build(DI_A, DI_B, [0.0, 0.0], [[1.0]], 0.1, 5)
    with pytest.raises(ValueError, match="shape"):
        metric.nearest(np.zeros((0, 2)))
    assert not metric.weights.flags.writeable
