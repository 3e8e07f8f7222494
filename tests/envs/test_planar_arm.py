"""PlanarArm-v0: the blocked-path local optimum, kinematics, physics and joint stops.

The checks use their own numpy kinematics and Lagrangian energy, not the module's
``mass_matrix``/``bias_torques``, so a wrong formula there cannot hide itself.
"""

from __future__ import annotations

from math import pi

import gymnasium as gym
import jax
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import pps_explore  # noqa: F401  (registers the envs)
from pps_explore._jax import x64
from pps_explore.envs import planar_arm as pa
from pps_explore.envs.integrators import rk4_step

ENV_ID = "pps_explore/PlanarArm-v0"
GOAL = np.array(pa.GOAL)
Q_LOW = np.array([pa.Q1_LIMITS[0], pa.Q2_LIMITS[0]])
Q_HIGH = np.array([pa.Q1_LIMITS[1], pa.Q2_LIMITS[1]])
CORNER = np.array([pa.Q1_LIMITS[1], pa.Q2_LIMITS[1]])  # both joints on their upper stops


# --- independent models ----------------------------------------------------------------


def fk(q: np.ndarray) -> np.ndarray:
    """End effector of two 1 m links, written out independently of the module."""
    q1, q12 = q[0], q[0] + q[1]
    return np.array([np.cos(q1) + np.cos(q12), np.sin(q1) + np.sin(q12)])


def distance(q: np.ndarray) -> float:
    return float(np.linalg.norm(fk(q) - GOAL))


def distance_gradient(q: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    """Central finite differences of the task-space distance in joint space."""
    return np.array(
        [(distance(q + eps * e) - distance(q - eps * e)) / (2 * eps) for e in np.eye(2)]
    )


def kinetic_energy(x: np.ndarray) -> float:
    """Two uniform 1 kg, 1 m rods: translational energy of the centres plus rotation."""
    q1, q2, w1, w2 = x
    w12 = w1 + w2
    v1 = 0.5 * w1 * np.array([-np.sin(q1), np.cos(q1)])
    v2 = w1 * np.array([-np.sin(q1), np.cos(q1)]) + 0.5 * w12 * np.array(
        [-np.sin(q1 + q2), np.cos(q1 + q2)]
    )
    moi = 1.0 / 12.0
    return 0.5 * (v1 @ v1 + v2 @ v2) + 0.5 * moi * (w1**2 + w12**2)


def lagrangian_mass_matrix(q: np.ndarray) -> np.ndarray:
    """``M(q)`` from the kinetic energy by polarisation (T is quadratic in qdot)."""

    def t(v: np.ndarray) -> float:
        return kinetic_energy(np.concatenate([q, v]))

    e = np.eye(2)
    m = np.empty((2, 2))
    for i in range(2):
        for j in range(2):
            m[i, j] = t(e[i] + e[j]) - t(e[i]) - t(e[j]) if i != j else 2 * t(e[i])
    return m


def rollout(env: gym.Env, controller) -> tuple[np.ndarray, float, np.ndarray]:
    """Run ``controller(obs) -> action`` for a full episode; return final state, return, path."""
    obs, _ = env.reset(seed=0)
    states, total = [obs], 0.0
    while True:
        action = np.clip(controller(obs), -1.0, 1.0).astype(np.float32)
        obs, reward, terminated, truncated, _ = env.step(action)
        states.append(obs)
        total += reward
        if terminated or truncated:
            return obs, total, np.array(states)


def greedy_controller(obs: np.ndarray) -> np.ndarray:
    """Descend the task-space distance: torque along -grad_q distance, with damping."""
    return -3.0 * distance_gradient(obs[:2]) - 1.0 * obs[2:]


def path_around_controller():
    """Joint-space PD clockwise through a waypoint, then to the goal's IK configuration."""
    waypoint = np.array([-0.5 * pi, -0.5 * pi])
    target = {"q": waypoint}

    def controller(obs: np.ndarray) -> np.ndarray:
        if np.linalg.norm(obs[:2] - waypoint) < 0.3:
            target["q"] = np.array(pa.GOAL_JOINTS)
        return 3.0 * (target["q"] - obs[:2]) - 1.0 * obs[2:]

    return controller


def inverse_kinematics(p: np.ndarray) -> list[np.ndarray]:
    """All joint configurations with q1 in [-2 pi, 2 pi] and q2 in [-pi, pi] that reach p."""
    c2 = (p @ p - 2.0) / 2.0
    solutions = []
    for q2 in (np.arccos(c2), -np.arccos(c2)):
        q1 = np.arctan2(p[1], p[0]) - np.arctan2(np.sin(q2), 1 + np.cos(q2))
        solutions += [np.array([q1 + k * 2 * pi, q2]) for k in (-1, 0, 1)]
    return solutions


def inside_limits(q: np.ndarray) -> bool:
    return bool(np.all(q >= Q_LOW) and np.all(q <= Q_HIGH))


@pytest.fixture(scope="module")
def env() -> gym.Env:
    return gym.make(ENV_ID)


# --- 1. the local optimum of greedy descent vs the path around ----------------------------


def test_greedy_descent_ends_on_the_stops_and_the_path_around_earns_far_more(env):
    greedy_final, greedy_return, _ = rollout(env, greedy_controller)
    # Pressed against the shoulder's upper stop (and the elbow's), at rest, far from the goal.
    assert greedy_final[0] == pytest.approx(pa.Q1_LIMITS[1], abs=1e-6)
    assert greedy_final[1] == pytest.approx(pa.Q2_LIMITS[1], abs=1e-6)
    assert np.abs(greedy_final[2:]).max() < 1e-6
    assert distance(greedy_final[:2]) > 1.5

    around_final, around_return, path = rollout(env, path_around_controller())
    assert distance(around_final[:2]) < 1e-2
    # The path around first moves the end effector away from the goal ...
    start_distance = distance(path[0, :2])
    assert max(distance(s[:2]) for s in path[1:20]) > start_distance
    # ... and still wins by far (measured: greedy ~9.7, path around ~159).
    assert greedy_return < 15.0
    assert around_return > 120.0
    # The registered threshold is the path around's return, rounded down: greedy is far below.
    assert around_return >= env.spec.reward_threshold == np.floor(around_return * 10) / 10
    assert greedy_return < env.spec.reward_threshold
    assert around_return > 1.5 * greedy_return
    assert env.spec.max_episode_steps == len(path) - 1 == 200


# --- 2. reachability and the kinematic local optimum -------------------------------------


def test_goal_is_reachable_only_the_long_way_round_and_greedy_optimum_is_not_goal():
    # The module's forward kinematics agrees with the independent one.
    rng = np.random.default_rng(0)
    for q in rng.uniform(-2 * pi, 2 * pi, size=(20, 2)):
        np.testing.assert_allclose(np.asarray(pa.end_effector(q)), fk(q), atol=1e-12)
    np.testing.assert_allclose(fk(np.array(pa.GOAL_JOINTS)), GOAL, atol=1e-12)

    # Exactly one IK solution lies within the limits: GOAL_JOINTS, clockwise of the start.
    feasible = [q for q in inverse_kinematics(GOAL) if inside_limits(q)]
    assert len(feasible) == 1
    np.testing.assert_allclose(feasible[0], pa.GOAL_JOINTS, atol=1e-9)
    assert feasible[0][0] < 0.0 < np.arctan2(GOAL[1], GOAL[0])  # goal is counter-clockwise

    # Projected gradient descent of the distance from the start (pure kinematics).
    q = np.zeros(2)
    for _ in range(2000):
        q = np.clip(q - 0.05 * distance_gradient(q), Q_LOW, Q_HIGH)
    np.testing.assert_allclose(q, CORNER, atol=1e-9)
    # A KKT point: the descent direction points out of the box at both active stops.
    assert np.all(-distance_gradient(CORNER) > 0.0)
    assert distance(CORNER) > 1.5
    assert distance(q) - distance(np.array(pa.GOAL_JOINTS)) > 1.5


# --- 3. rigid-body physics of the ODE ----------------------------------------------------


def _ode_mass_matrix(env: gym.Env, q: np.ndarray) -> np.ndarray:
    """``M(q)`` recovered from the ODE: at rest ``d qdot / d u = MAX_TORQUE M^-1``."""
    _, b, _ = env.unwrapped.linearize(np.concatenate([q, [0.0, 0.0]]), np.zeros(2))
    return pa.MAX_TORQUE * np.linalg.inv(b[2:])


def test_mass_matrix_is_symmetric_positive_definite_and_lagrangian(env):
    rng = np.random.default_rng(1)
    for q in rng.uniform(-pi, pi, size=(10, 2)):
        m = _ode_mass_matrix(env, q)
        np.testing.assert_allclose(m, m.T, atol=1e-12)
        assert np.linalg.eigvalsh(0.5 * (m + m.T)).min() > 0.0
        np.testing.assert_allclose(m, lagrangian_mass_matrix(q), atol=1e-12)


def _integrate(x0: np.ndarray, u: np.ndarray, dt: float, steps: int) -> np.ndarray:
    """Fine RK4 of the free ODE (no stops), returning the whole trajectory."""

    def body(x, _):
        x_next = rk4_step(pa.planar_arm_ode, x, u, dt)
        return x_next, x_next

    with x64():
        _, xs = jax.lax.scan(body, jax.numpy.asarray(x0), None, length=steps)
        return np.asarray(xs)


def test_ode_conserves_energy_and_momentum_and_does_the_work_of_the_torques():
    rng = np.random.default_rng(2)
    x0 = np.concatenate([rng.uniform(-pi, pi, 2), rng.uniform(-3.0, 3.0, 2)])
    # Zero torque: kinetic energy and the angular momentum about the base are conserved.
    xs = _integrate(x0, np.zeros(2), 1e-3, 3000)
    energies = np.array([kinetic_energy(x) for x in xs])
    assert np.abs(energies - kinetic_energy(x0)).max() < 1e-9 * kinetic_energy(x0)
    momenta = np.array([lagrangian_mass_matrix(x[:2])[0] @ x[2:] for x in xs])
    p0 = lagrangian_mass_matrix(x0[:2])[0] @ x0[2:]
    assert np.abs(momenta - p0).max() < 1e-9
    # Constant torque tau: T(t) - T(0) = tau . (q(t) - q(0)).
    u = np.array([0.3, -0.7])
    xs = _integrate(x0, u, 5e-4, 2000)
    work = xs[:, :2] @ (pa.MAX_TORQUE * u) - x0[:2] @ (pa.MAX_TORQUE * u)
    gain = np.array([kinetic_energy(x) for x in xs]) - kinetic_energy(x0)
    assert np.abs(gain - work).max() < 1e-8 * np.abs(work).max()


# --- 4. joint stops ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("joint", "side"), [(0, "high"), (0, "low"), (1, "high"), (1, "low")], ids=str
)
def test_joint_hits_its_stop_and_stops(env, joint, side):
    sign = 1.0 if side == "high" else -1.0
    limit = (Q_HIGH if side == "high" else Q_LOW)[joint]
    state = np.array([-0.5, -1.0, 0.0, 0.0])
    state[joint] = limit - sign * 0.01
    state[2 + joint] = sign * 2.0
    action = np.zeros(2, dtype=np.float32)
    action[joint] = sign
    env.reset(options={"state": state})
    for _ in range(3):
        obs, *_ = env.step(action)
        assert obs[joint] == limit
        assert obs[2 + joint] == 0.0
        assert env.unwrapped.state_space.contains(obs)


def test_pressing_into_a_stop_moves_only_the_free_joint_as_one_rigid_link(env):
    # Elbow pressed into its upper stop, both torques full: the stop takes the elbow
    # torque, and the arm turns counter-clockwise as one link of inertia M11(0.1).
    env.reset(options={"state": np.array([0.0, pa.Q2_LIMITS[1], 0.0, 0.0])})
    obs, *_ = env.step(np.ones(2, dtype=np.float32))
    accel = pa.MAX_TORQUE / lagrangian_mass_matrix(CORNER)[0, 0]
    dt = env.unwrapped.dt
    np.testing.assert_allclose(obs, [0.5 * accel * dt**2, pa.Q2_LIMITS[1], accel * dt, 0.0])


def test_impacts_never_add_kinetic_energy(env):
    # A state where just zeroing the stopped joint's velocity would add energy
    # (0.66 J -> 1.5 J): the elbow swings against the shoulder hitting its stop.
    states = [np.array([pa.Q1_LIMITS[1] - 1e-3, -0.5, 0.5, -3.0])]
    rng = np.random.default_rng(3)
    for _ in range(50):
        q = rng.uniform(Q_LOW, Q_HIGH)
        joint = rng.integers(2)
        q[joint] = rng.choice([Q_LOW[joint], Q_HIGH[joint]])
        states.append(np.concatenate([q, rng.uniform(-1.5, 1.5, 2)]))
    for state in states:
        env.reset(options={"state": state})
        obs, *_ = env.step(np.zeros(2, dtype=np.float32))
        assert kinetic_energy(obs) <= kinetic_energy(state) + 1e-6
        assert env.unwrapped.state_space.contains(obs)


def test_away_from_the_stops_one_step_is_one_rk4_step_of_the_ode(env):
    # The planner linearises ``ode``; inside the limits ``transition`` must be exactly it.
    x = np.array([-1.0, -1.2, 0.4, -0.3])
    u = np.array([0.25, -0.5])
    with x64():
        expected = np.asarray(rk4_step(pa.planar_arm_ode, jax.numpy.asarray(x), u, 0.05))
    env.reset(options={"state": x})
    obs, reward, terminated, truncated, _ = env.step(u.astype(np.float32))
    np.testing.assert_allclose(obs, expected, rtol=1e-12, atol=1e-14)
    assert reward == pytest.approx(1.0 - np.tanh(distance(expected[:2])), abs=1e-12)
    assert not terminated and not truncated


def test_env_checker_and_spaces():
    env = gym.make(ENV_ID)
    check_env(env.unwrapped)
    unwrapped = env.unwrapped
    assert unwrapped.action_space.shape == (2,)
    np.testing.assert_array_equal(unwrapped.state_space.low, [-pi, -0.85 * pi, -pi, -2 * pi])
    np.testing.assert_array_equal(unwrapped.state_space.high, [0.5 * pi, 0.1, pi, 2 * pi])
    obs, _ = env.reset()
    np.testing.assert_array_equal(obs, np.zeros(4))
