"""Adapters that give an env the linearizable-env contract it lacks.

- :class:`MujocoAdapter`: Gymnasium's MuJoCo envs (state ``(qpos, qvel)``,
  linearisation by :func:`mujoco.mjd_transitionFD`).
- :class:`FiniteDifferenceAdapter`: any env with an exact ``get_state``/``set_state``
  (linearisation by finite differences of its own step).

:func:`as_linearizable` picks one; :class:`~pps_explore.PlannerExplorer` and
``pps-explore`` call it, so ``pps-explore --env InvertedPendulum-v5`` needs no code.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from pps_explore.adapters.base import AdapterStats, DiscreteTimeAdapter
from pps_explore.adapters.finite_difference import FiniteDifferenceAdapter
from pps_explore.adapters.mujoco import (
    KNOWN_STATE_SPECS,
    MujocoAdapter,
    MujocoStateSpec,
    is_mujoco_env,
)
from pps_explore.envs.protocol import LinearizableEnv, missing_members, require_linearizable


def find_linearizable(env: gym.Env | Any) -> Any | None:
    """The outermost layer of ``env``'s wrapper chain that meets the contract, or ``None``."""
    layer = env
    while True:
        if not missing_members(layer):
            return layer
        if not isinstance(layer, gym.Wrapper):
            break
        layer = layer.env
    return None


def as_linearizable(env: gym.Env | Any) -> LinearizableEnv:
    """``env`` under the linearizable-env contract, with an adapter when it needs one.

    In order: the env itself (or a wrapper of it) when it meets the contract; a
    :class:`MujocoAdapter` for a Gymnasium MuJoCo env; a :class:`FiniteDifferenceAdapter`
    for an env with ``get_state``/``set_state``, ``state_space`` and ``dt``.

    Args:
        env: A Gymnasium env, wrapped or not.

    Returns:
        The object the planner steps.

    Raises:
        TypeError: If no adapter applies; the message says what is missing and which
            adapter could supply it.
    """
    found = find_linearizable(env)
    if found is not None:
        return found
    base = getattr(env, "unwrapped", env)
    if is_mujoco_env(base):
        return MujocoAdapter(env)  # type: ignore[return-value]
    if all(callable(getattr(base, n, None)) for n in ("get_state", "set_state")):
        if getattr(base, "state_space", None) is not None and getattr(base, "dt", None):
            return FiniteDifferenceAdapter(env)  # type: ignore[return-value]
        raise TypeError(
            f"{type(base).__name__} has get_state/set_state but no state_space or dt: wrap it "
            "as FiniteDifferenceAdapter(env, state_space=Box(low, high), dt=seconds)"
        )
    return require_linearizable(env)  # raises the contract's TypeError


__all__ = [
    "KNOWN_STATE_SPECS",
    "AdapterStats",
    "DiscreteTimeAdapter",
    "FiniteDifferenceAdapter",
    "MujocoAdapter",
    "MujocoStateSpec",
    "as_linearizable",
    "find_linearizable",
    "is_mujoco_env",
]
