"""Gymnasium's MuJoCo envs under the linearizable-env contract.

State: ``(qpos, qvel)`` of the model (or the coordinates of it the actuators move, for
envs whose reset draws a task parameter into the model, such as Reacher's goal).
``set_state`` is Gymnasium's own ``MujocoEnv.set_state`` (``mj_forward`` included).
Linearisation: :func:`mujoco.mjd_transitionFD` (MuJoCo's finite-differenced transition
Jacobians, centred) for each of the ``frame_skip`` physics steps of one env step,
chained, then turned into continuous time.

**Why the step is a function of the state.** MuJoCo's constraint solver starts from
``qacc_warmstart``, the previous step's solution, which ``set_state`` does not reset, so
a step taken right after ``set_state`` could differ in the last bits from the same step
taken in the middle of a trajectory.  The adapter zeroes the warm start before every
step (the solver converges to the same tolerance from either start) and stores angles
of unbounded hinges folded into ``[-π, π)``, writing the folded value back into the
simulator after the step.  Replaying a stored transition with the adapter
(``set_state``, ``step``) is then bit-exact, which ``pps-explore validate`` checks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import ArrayLike, NDArray

from pps_explore.adapters.base import DiscreteTimeAdapter


@dataclass(frozen=True)
class MujocoStateSpec:
    """The planner's state of one MuJoCo env.

    Attributes:
        low: Lower bounds of the planner's state coordinates.
        high: Upper bounds.
        indices: Which entries of ``(qpos, qvel)`` the state is (``None``: all).
        wrap_periods: Periods of angle-like coordinates, ``None`` for the others.
        why: One line on where the bounds come from (shown in the docs).
    """

    low: tuple[float, ...]
    high: tuple[float, ...]
    indices: tuple[int, ...] | None = None
    wrap_periods: tuple[float | None, ...] | None = None
    why: str = ""


TWO_PI = 2 * math.pi

KNOWN_STATE_SPECS: dict[str, MujocoStateSpec] = {
    "InvertedPendulumEnv": MujocoStateSpec(
        low=(-1.0, -0.2, -3.0, -10.0),
        high=(1.0, 0.2, 3.0, 10.0),
        why="cart position: the slider's range; pole angle: the episode ends beyond 0.2 rad; "
        "velocities: a margin over what random and bang-bang actions reach (2.9 m/s, 6.5 rad/s)",
    ),
    "ReacherEnv": MujocoStateSpec(
        low=(-math.pi, -3.0, -20.0, -20.0),
        high=(math.pi, 3.0, 20.0, 20.0),
        indices=(0, 1, 4, 5),
        wrap_periods=(TWO_PI, None, None, None),
        why="the arm's two joints and their velocities (the goal's slide joints are a task "
        "parameter that reset draws and no actuator moves); shoulder angle wrapped, elbow: "
        "its joint range; velocities: about the 90th percentile of random actions' speeds",
    ),
}
"""State bounds of the Gymnasium MuJoCo envs that work without arguments, by class name."""


class MujocoAdapter(DiscreteTimeAdapter):
    """Give a Gymnasium MuJoCo env (``MujocoEnv``) the linearizable-env contract.

    See the module docstring for the state, the linearisation and the exact replay.

    Args:
        env: A Gymnasium MuJoCo env, e.g. ``gymnasium.make("InvertedPendulum-v5")``.
        state_spec: The planner's state; default from :data:`KNOWN_STATE_SPECS`.
        eps: Perturbation of :func:`mujoco.mjd_transitionFD`.

    Raises:
        TypeError: If the env is not a MuJoCo env, has free or ball joints
            (``nq != nv``) or actuator activations, or has no known state bounds and
            none were given.
    """

    def __init__(
        self, env: gym.Env, *, state_spec: MujocoStateSpec | None = None, eps: float = 1e-6
    ) -> None:
        """Wrap ``env`` (see the class docstring)."""
        base = env.unwrapped
        if not is_mujoco_env(base):
            raise TypeError(f"MujocoAdapter needs a Gymnasium MujocoEnv, got {type(base).__name__}")
        model = base.model
        name = type(base).__name__
        if model.nq != model.nv or model.na != 0:
            raise TypeError(
                f"MujocoAdapter supports hinge and slide joints without actuator activations "
                f"(nq == nv, na == 0); {name} has nq={model.nq}, nv={model.nv}, na={model.na}"
            )
        if state_spec is None:
            state_spec = KNOWN_STATE_SPECS.get(name)
        if state_spec is None:
            raise TypeError(
                f"no state bounds known for {name}: pass MujocoAdapter(env, state_spec="
                "MujocoStateSpec(low=..., high=...)) with bounds for (qpos, qvel) "
                f"({model.nq} + {model.nv} coordinates)"
            )
        full = model.nq + model.nv
        indices = np.arange(full) if state_spec.indices is None else np.asarray(state_spec.indices)
        if indices.ndim != 1 or indices.size == 0 or indices.min() < 0 or indices.max() >= full:
            raise ValueError(f"state_spec.indices must index (qpos, qvel) of length {full}")
        if len(state_spec.low) != indices.size or len(state_spec.high) != indices.size:
            raise ValueError(
                f"state_spec.low/high need {indices.size} entries (one per state coordinate)"
            )
        space = gym.spaces.Box(
            np.asarray(state_spec.low, dtype=np.float64),
            np.asarray(state_spec.high, dtype=np.float64),
            dtype=np.float64,
        )
        super().__init__(env, space, float(base.dt), state_spec.wrap_periods)
        self.state_spec = state_spec
        self.eps = float(eps)
        self._idx = indices
        self._nq = model.nq
        self._wrap = np.array([p is not None for p in self.wrap_periods])
        self._full_fold = [(int(indices[j]), p) for j, p in self._fold]

    # --- state ---------------------------------------------------------------------

    def _full(self) -> NDArray[np.float64]:
        data = self.env.data
        return np.concatenate([data.qpos, data.qvel]).astype(np.float64)

    def _canonical(self, state: NDArray[np.float64]) -> NDArray[np.float64]:
        if self._wrap.any():
            for j, p in self._fold:
                if not -p / 2 <= state[j] < p / 2:
                    state[j] = (state[j] + p / 2) % p - p / 2
        return state

    def get_state(self) -> NDArray[np.float64]:
        """The planner's state: the chosen entries of ``(qpos, qvel)``, angles folded."""
        return self._canonical(self._full()[self._idx])

    def set_state(self, state: ArrayLike) -> None:
        """Write ``state`` into ``(qpos, qvel)`` (other entries kept) and ``mj_forward``."""
        full = self._full()
        full[self._idx] = np.asarray(state, dtype=np.float64).reshape(-1)
        self._set_full(full)

    def step(self, action: ArrayLike) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """``MujocoEnv.step`` from a zero warm start; folded angles written back."""
        self.env.data.qacc_warmstart[:] = 0.0
        out = self.env.step(action)
        if self._wrap.any():
            raw = self._full()[self._idx]
            folded = self._canonical(raw.copy())
            if not np.array_equal(raw, folded):
                self.set_state(folded)
        return out

    # --- linearisation -------------------------------------------------------------

    def step_jacobians(
        self, state: NDArray[np.float64], action: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """One env step's Jacobians: ``mjd_transitionFD`` per physics step, or centred FD.

        ``mjd_transitionFD`` does not support the RK4 integrator (MuJoCo raises), which
        InvertedPendulum and Reacher use; for those the same centred differences are
        taken here, of the whole env step (``frame_skip`` calls of ``mj_step``).
        """
        import mujoco

        model = self.env.model
        if model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4:
            g_full, h_full = self._centred_differences(state, action)
        else:
            g_full, h_full = self._transition_fd(state, action)
        x_next = self._physics_step(state, action)
        idx = self._idx
        return g_full[np.ix_(idx, idx)], h_full[idx], x_next

    def _transition_fd(
        self, state: NDArray[np.float64], action: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``mjd_transitionFD`` of each physics step, chained over ``frame_skip``."""
        import mujoco

        env = self.env
        model, data = env.model, env.data
        nv, nu = model.nv, model.nu
        self.set_state(state)
        data.ctrl[:] = action
        a_step = np.zeros((2 * nv, 2 * nv))
        b_step = np.zeros((2 * nv, nu))
        g_full = np.eye(2 * nv)
        h_full = np.zeros((2 * nv, nu))
        for _ in range(env.frame_skip):
            mujoco.mjd_transitionFD(model, data, self.eps, True, a_step, b_step, None, None)
            h_full = a_step @ h_full + b_step
            g_full = a_step @ g_full
            mujoco.mj_step(model, data)
        return g_full, h_full

    def _set_full(self, full: NDArray[np.float64]) -> None:
        self.env.data.qacc_warmstart[:] = 0.0
        self.env.set_state(full[: self._nq], full[self._nq :])

    def _physics_full(self, full: NDArray[np.float64], action: NDArray[np.float64]) -> Any:
        """All of ``(qpos, qvel)`` after one env step's physics (``frame_skip`` ``mj_step``)."""
        import mujoco

        env = self.env
        self._set_full(full)
        env.data.ctrl[:] = action
        mujoco.mj_step(env.model, env.data, nstep=env.frame_skip)
        return self._full()

    def _physics_step(self, state: NDArray[np.float64], action: NDArray[np.float64]) -> Any:
        """The planner's state after one env step's physics."""
        full = self._full()
        full[self._idx] = state
        return self._canonical(self._physics_full(full, action)[self._idx])

    def _difference_full(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> Any:
        """``a - b`` over all of ``(qpos, qvel)``, wrapped coordinates folded."""
        d = a - b
        for j, p in self._full_fold:
            d[j] = (d[j] + p / 2) % p - p / 2
        return d

    def _centred_differences(
        self, state: NDArray[np.float64], action: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Centred differences of the env step over all of ``(qpos, qvel)`` and ``ctrl``.

        As ``mjd_transitionFD`` does: perturbation ``eps`` in every coordinate,
        one-sided at a control limit (MuJoCo clamps ``ctrl`` into its range).
        """
        model = self.env.model
        full0 = self._full()
        full0[self._idx] = state
        n, nu = full0.shape[0], model.nu
        f, diff, eps = self._physics_full, self._difference_full, self.eps
        g_full = np.empty((n, n))
        for i in range(n):
            e = np.zeros(n)
            e[i] = eps
            g_full[:, i] = diff(f(full0 + e, action), f(full0 - e, action)) / (2 * eps)
        h_full = np.empty((n, nu))
        x0 = f(full0, action)
        limited = model.actuator_ctrllimited.astype(bool)
        lo, hi = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
        for j in range(nu):
            e = np.zeros(nu)
            e[j] = eps
            can_up = not limited[j] or action[j] + eps <= hi[j]
            can_down = not limited[j] or action[j] - eps >= lo[j]
            if can_up and can_down:
                plus, minus, span = f(full0, action + e), f(full0, action - e), 2 * eps
            elif can_up:
                plus, minus, span = f(full0, action + e), x0, eps
            else:
                plus, minus, span = x0, f(full0, action - e), eps
            h_full[:, j] = diff(plus, minus) / span
        return g_full, h_full

    def __repr__(self) -> str:
        """``MujocoAdapter(<env class>)``."""
        return f"MujocoAdapter({type(self.env).__name__})"


def is_mujoco_env(env: Any) -> bool:
    """Whether ``env`` (unwrapped) is a Gymnasium MuJoCo env, without importing MuJoCo."""
    model = getattr(env, "model", None)
    return (
        model is not None
        and type(model).__module__.startswith("mujoco")
        and hasattr(env, "data")
        and hasattr(env, "frame_skip")
        and callable(getattr(env, "set_state", None))
    )
