"""Property-based tests (hypothesis): coverage, state_difference wrapping, the QP builder."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from pps_explore.envs.acrobot import AcrobotContinuousEnv
from pps_explore.envs.double_integrator import DoubleIntegratorEnv
from pps_explore.metrics import coverage, coverage_divisions
from pps_explore.planning import MPCSteer, affine_discretize

finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(1, 400),
    d=st.integers(1, 4),
    seed=st.integers(0, 2**31 - 1),
)
def test_coverage_bounds_and_permutation_invariance(n: int, d: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    low = rng.uniform(-5, 0, d)
    high = low + rng.uniform(0.1, 5, d)
    points = rng.uniform(low - 1, high + 1, (n, d))  # some outside the box
    value = coverage(points, low, high)
    div = coverage_divisions(n, d)
    n_bins = div**d
    # between one bin and every point in its own bin (or every bin), scaled
    assert 100 / n_bins * max(n_bins / n, 1) - 1e-9 <= value
    assert value <= 100 * min(n, n_bins) / n_bins * max(n_bins / n, 1) + 1e-9
    assert coverage(points[rng.permutation(n)], low, high) == value
    # points moved anywhere inside their own bins give the same coverage
    width = (high - low) / div
    idx = np.clip(np.floor((points - low) / width), 0, div - 1)
    jittered = low + (idx + rng.uniform(0.01, 0.99, points.shape)) * width
    assert coverage(jittered, low, high) == value


@settings(max_examples=200, deadline=None)
@given(a=arrays(np.float64, 4, elements=finite), b=arrays(np.float64, 4, elements=finite))
def test_acrobot_state_difference_is_a_folded_difference(a, b) -> None:
    env = AcrobotContinuousEnv()
    d = env.state_difference(a, b)
    raw = a - b
    # angles: in [-pi, pi] and equal to the raw difference up to whole turns
    assert np.all(np.abs(d[:2]) <= np.pi + 1e-9)
    turns = (raw[:2] - d[:2]) / (2 * np.pi)
    np.testing.assert_allclose(turns, np.round(turns), atol=1e-6)
    np.testing.assert_array_equal(d[2:], raw[2:])  # velocities are not wrapped
    # antisymmetric except exactly at the fold (+-pi)
    back = env.state_difference(b, a)
    interior = np.abs(np.abs(d[:2]) - np.pi) > 1e-9
    np.testing.assert_allclose(back[:2][interior], -d[:2][interior], atol=1e-9)


@settings(max_examples=200, deadline=None)
@given(p=st.floats(-10, 10), q=st.floats(-10, 10))
def test_double_integrator_position_difference_wraps_at_20(p, q) -> None:
    d = DoubleIntegratorEnv().state_difference([p, 0.0], [q, 0.0])[0]
    assert -10 - 1e-9 <= d < 10 + 1e-9
    assert abs(((p - q) - d) / 20 - round(((p - q) - d) / 20)) < 1e-9


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    horizon=st.integers(1, 12),
    mode=st.sampled_from(["hard", "soft"]),
)
def test_qp_plans_respect_the_constraints_on_feasible_problems(seed, horizon, mode) -> None:
    """Random double-integrator problems that are feasible by construction.

    A random admissible action sequence from a random in-box start gives a reachable
    target; the MPC's planned actions are within their bounds and its predicted states
    within the state box (hard) or within it to the reported slack (soft).
    """
    rng = np.random.default_rng(seed)
    dt = 0.1
    g, h, gv = affine_discretize(
        np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]), np.zeros(2), dt
    )
    x_min, x_max = np.array([-10.0, -2.5]), np.array([10.0, 2.5])
    start = rng.uniform([-5, -1.0], [5, 1.0])
    x = start.copy()
    for _ in range(horizon):  # a feasible trajectory: small random accelerations
        x = g @ x + h[:, 0] * rng.uniform(-0.3, 0.3)
    target = x
    steer = MPCSteer(
        horizon,
        np.diag(1 / (x_max - x_min) ** 2),
        np.diag(100 / (x_max - x_min) ** 2),
        np.diag([0.1]),
        x_min,
        x_max,
        [-1.0],
        [1.0],
        state_constraints=mode,
    )
    steer.set_model(g, h, gv, target, np.zeros(1), target)
    action = steer.solve(horizon, start - target)
    assert action is not None
    plan = steer.last_actions
    assert np.all(plan >= -1 - 1e-6) and np.all(plan <= 1 + 1e-6)
    xs, s = [], start.copy()
    for a in plan[:, 0]:
        s = g @ s + h[:, 0] * a
        xs.append(s)
    xs = np.array(xs)
    tol = 1e-5 + (steer.last_slack * (x_max - x_min) if mode == "soft" else 0.0)
    assert np.all(xs >= x_min - tol) and np.all(xs <= x_max + tol)
