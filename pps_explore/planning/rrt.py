"""AQR-RRT: the paper's ExtendTree loop (Algorithms 1-4) on a linearizable env.

Per extension: sample a target ``x_r``; linearise the env at ``(x_r, u_0)`` (``u_0``
the centre of the action box); build the AQR tables once and find the nearest
non-terminal node for all nodes in one matrix product; discretise ``(A, B, c)`` by
matrix exponential; put the env into the node's state and steer toward ``x_r`` with
the shrinking-horizon MPC, applying every action to the real env.  The extension
ends after ``h`` steps, at a failed QP (the state reached is kept), or at a
terminated step; its last state becomes a new node.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from pps_explore.envs.protocol import LinearizableEnv, state_difference
from pps_explore.planning.aqr import AQRMetric
from pps_explore.planning.config import PlannerConfig
from pps_explore.planning.linear import affine_discretize
from pps_explore.planning.samplers import Sampler, make_sampler
from pps_explore.planning.steering import MPCSteer
from pps_explore.planning.tree import Tree

# Why an extension ended.
HORIZON = "horizon"
TERMINATED = "terminated"
QP_FAILED = "qp_failed"
BUDGET = "budget"


@dataclass(frozen=True)
class Extension:
    """One Steer call: the transitions it took on the real env (one Minari episode).

    Attributes:
        observations: ``(L + 1, obs_dim)``, the node's observation first.
        states: ``(L + 1, state_dim)``, ``env.get_state()`` at each observation.
        actions: ``(L, action_dim)``, in the action space's dtype, as applied.
        rewards: ``(L,)``.
        terminated: Whether the last step terminated the episode.
        truncated_by_env: Whether the env itself reported truncation at the last step.
        parent: Index of the node extended from.
        node: Index of the node added for the last state.
        target: The sampled ``x_r``.
        aqr_cost: AQR distance from the parent to the target.
        aqr_horizon: The minimising ``T`` in seconds.
        status: Why it ended: ``"horizon"``, ``"terminated"``, ``"qp_failed"`` or
            ``"budget"`` (the requested number of steps was reached).
    """

    observations: NDArray[np.float64]
    states: NDArray[np.float64]
    actions: NDArray[Any]
    rewards: NDArray[np.float64]
    terminated: bool
    truncated_by_env: bool
    parent: int
    node: int
    target: NDArray[np.float64]
    aqr_cost: float
    aqr_horizon: float
    status: str

    @property
    def length(self) -> int:
        """Number of transitions ``L``."""
        return len(self.actions)


@dataclass
class PlannerStats:
    """Counters of a run.

    Attributes:
        extensions: Extensions that took at least one step (one episode each).
        transitions: Env steps stored.
        qp_failures: Extensions ended early by an infeasible or failed QP.
        empty_extensions: Targets whose first QP already failed (no step taken).
        nonfinite_dropped: Extensions or targets dropped because the env or
            ``linearize`` returned NaN/inf.
        terminated: Extensions that ended in a terminal state.
        qp_status: Unsuccessful QP solves by PIQP status.
        soft_violations: Steps whose (soft-constrained) plan had to violate the state
            box (``state_constraints="soft"`` only).
    """

    extensions: int = 0
    transitions: int = 0
    qp_failures: int = 0
    empty_extensions: int = 0
    nonfinite_dropped: int = 0
    terminated: int = 0
    qp_status: dict[str, int] = field(default_factory=dict)
    soft_violations: int = 0

    def to_dict(self) -> dict[str, Any]:
        """Plain dict for metadata and summaries."""
        return {
            "extensions": self.extensions,
            "transitions": self.transitions,
            "qp_failures": self.qp_failures,
            "empty_extensions": self.empty_extensions,
            "nonfinite_dropped": self.nonfinite_dropped,
            "terminated": self.terminated,
            "qp_status": dict(self.qp_status),
            "soft_violations": self.soft_violations,
        }


def wrapped_dims(env: LinearizableEnv) -> NDArray[np.bool_]:
    """Dimensions whose ``state_difference`` folds the full range to ~0 (wrapped ones)."""
    low = np.asarray(env.state_space.low, dtype=np.float64)
    high = np.asarray(env.state_space.high, dtype=np.float64)
    width = high - low
    folded = np.abs(state_difference(env, high, low))
    return np.isfinite(width) & (folded < 1e-9 * np.maximum(width, 1.0))


class AQRRRT:
    """The AQR-RRT planner over a linearizable env (see the module docstring)."""

    def __init__(
        self, env: LinearizableEnv, action_space: spaces.Box, config: PlannerConfig
    ) -> None:
        """Build the planner (PIQP solvers are set up here, once).

        Args:
            env: The unwrapped env that meets the contract.
            action_space: Its action space (bounds and dtype of the applied actions).
            config: The planner configuration.
        """
        self.env = env
        self._difference = getattr(env, "state_difference", None) or np.subtract
        self.config = config
        self.action_space = action_space
        low = np.asarray(env.state_space.low, dtype=np.float64)
        high = np.asarray(env.state_space.high, dtype=np.float64)
        self.n = low.shape[0]
        self.m = int(np.prod(action_space.shape))
        self.dt = float(env.dt)
        wrapped = wrapped_dims(env)
        width = high - low
        if config.q_diag is None:
            if not np.all(np.isfinite(width)):
                raise ValueError(
                    "normalised state weights need a bounded state_space; set q_diag explicitly"
                )
            q = 1.0 / width**2
        else:
            q = np.broadcast_to(np.asarray(config.q_diag, dtype=np.float64), (self.n,)).copy()
        self.u_lo = np.asarray(action_space.low, dtype=np.float64).reshape(self.m)
        self.u_hi = np.asarray(action_space.high, dtype=np.float64).reshape(self.m)
        self.u_lin = (self.u_lo + self.u_hi) / 2
        self.steer = MPCSteer(
            config.horizon,
            np.diag(q),
            np.diag(config.q_terminal_factor * q),
            np.diag(np.broadcast_to(np.asarray(config.r_diag, dtype=np.float64), (self.m,))),
            np.where(wrapped, -np.inf, low),
            np.where(wrapped, np.inf, high),
            self.u_lo,
            self.u_hi,
            eps_abs=config.qp_eps,
            eps_rel=config.qp_eps,
            max_iter=config.qp_max_iter,
            state_constraints=config.state_constraints,
            slack_weight=config.slack_weight,
        )
        self.aqr_r = config.aqr_r * np.eye(self.m)
        t_max = config.aqr_t_max if config.aqr_t_max is not None else 2 * config.horizon * self.dt
        self.aqr_step = t_max / config.aqr_num_horizons
        self.sampler: Sampler = make_sampler(config, env.state_space, wrapped)
        self.rng = np.random.default_rng(config.seed)
        self.stats = PlannerStats()
        self.tree: Tree | None = None

    def reset(self, observation: NDArray[Any]) -> None:
        """Start a tree whose root is the env's current state (call after ``env.reset``)."""
        obs = np.asarray(observation, dtype=np.float64).reshape(-1)
        self.tree = Tree(self.n, obs.shape[0])
        self.tree.add(self.env.get_state(), obs, parent=-1, terminal=False)
        self.stats = PlannerStats()

    def snapshot(self) -> tuple[dict[str, NDArray[Any]], dict[str, Any]]:
        """The planner's state between two extensions, for a checkpoint.

        Returns:
            ``(arrays, info)``: the tree's node arrays, and a JSON-serialisable dict
            with the RNG state, the counters and the sampler's state. With the same
            config, :meth:`restore` of these continues the run exactly as if it had
            never stopped (the PIQP solvers hold no state that changes the results).
        """
        if self.tree is None:
            raise RuntimeError("nothing to snapshot before reset()")
        info = {
            "rng": self.rng.bit_generator.state,
            "stats": self.stats.to_dict(),
            "steer_failures": dict(self.steer.failures),
            "steer_soft_violations": int(self.steer.soft_violations),
            "sampler": self.sampler.state_dict(),
        }
        return self.tree.to_arrays(), info

    def restore(self, arrays: Mapping[str, NDArray[Any]], info: Mapping[str, Any]) -> None:
        """Continue from a :meth:`snapshot` (taken with the same config)."""
        tree = Tree.from_arrays(arrays)
        if tree.states.shape[1] != self.n:
            raise ValueError(
                f"snapshot has {tree.states.shape[1]}-dimensional states, the env {self.n}"
            )
        self.tree = tree
        self.rng.bit_generator.state = info["rng"]
        self.stats = PlannerStats(**info["stats"])
        self.steer.failures = dict(info["steer_failures"])
        self.steer.soft_violations = int(info["steer_soft_violations"])
        self.sampler.load_state_dict(dict(info["sampler"]))

    def extend(self, max_steps: int | None = None) -> Extension | None:
        """Grow the tree toward one sampled target.

        Args:
            max_steps: Stop after this many steps at most (the run's remaining budget).

        Returns:
            The extension, or ``None`` if no step was stored (the first QP failed, or
            NaN/inf came from the env or ``linearize``).
        """
        tree = self.tree
        if tree is None:
            raise RuntimeError("call reset() before extend()")
        env, h = self.env, self.config.horizon
        steps = h if max_steps is None else min(h, max_steps)
        target = self.sampler.sample(self.rng)
        a_mat, b_mat, c_vec = env.linearize(target, self.u_lin)
        if not (
            np.all(np.isfinite(a_mat)) and np.all(np.isfinite(b_mat)) and np.all(np.isfinite(c_vec))
        ):
            self.stats.nonfinite_dropped += 1
            return None
        metric = AQRMetric.build(
            a_mat, b_mat, c_vec, self.aqr_r, self.aqr_step, self.config.aqr_num_horizons
        )
        x_bar = self._difference(tree.states, target)
        parent, cost, horizon = metric.nearest(x_bar, mask=~tree.terminal)
        g_mat, h_mat, g_vec = affine_discretize(a_mat, b_mat, c_vec, self.dt)
        self.steer.set_model(g_mat, h_mat, g_vec, target, self.u_lin, target)

        states = np.empty((steps + 1, self.n))
        observations = np.empty((steps + 1, tree.observations.shape[1]))
        actions = np.empty((steps, self.m), dtype=self.action_space.dtype)
        rewards = np.empty(steps)
        states[0] = tree.states[parent]
        observations[0] = tree.observations[parent]
        env.set_state(states[0])
        s = states[0]
        status, terminated, truncated, taken = HORIZON, False, False, 0
        diff = self._difference
        for k in range(steps):
            # a non-finite state makes solve() return None, which ends the extension
            a = self.steer.solve(h - k, diff(s, target))
            if a is None:
                status = QP_FAILED
                break
            actions[k] = a
            obs, reward, terminated, truncated, _ = env.step(
                actions[k].reshape(self.action_space.shape)
            )
            s = env.get_state()
            states[k + 1] = s
            observations[k + 1] = np.asarray(obs, dtype=np.float64).reshape(-1)
            rewards[k] = reward
            taken = k + 1
            if terminated or truncated:
                status = TERMINATED if terminated else status
                break
        else:
            if steps < h:
                status = BUDGET
        if not (
            np.isfinite(states[: taken + 1]).all()
            and np.isfinite(observations[: taken + 1]).all()
            and np.isfinite(rewards[:taken]).all()
        ):
            self.stats.nonfinite_dropped += 1
            return None
        self.stats.qp_status = dict(self.steer.failures)
        self.stats.soft_violations = self.steer.soft_violations
        if taken == 0:
            self.stats.empty_extensions += 1
            return None
        node = parent
        first_new = 1 if self.config.add_intermediate_nodes else taken
        for k in range(first_new, taken + 1):
            node = tree.add(
                states[k], observations[k], node, terminal=bool(terminated) and k == taken
            )
        self.stats.extensions += 1
        self.stats.transitions += taken
        self.stats.qp_failures += status == QP_FAILED
        self.stats.terminated += bool(terminated)
        self.sampler.observe(states[1 : taken + 1], rewards[:taken])
        return Extension(
            observations=observations[: taken + 1],
            states=states[: taken + 1],
            actions=actions[:taken],
            rewards=rewards[:taken],
            terminated=bool(terminated),
            truncated_by_env=bool(truncated),
            parent=int(parent),
            node=int(node),
            target=target,
            aqr_cost=float(cost),
            aqr_horizon=float(horizon),
            status=status,
        )
