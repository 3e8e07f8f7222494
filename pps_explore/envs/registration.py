"""Gymnasium registration of the paper environments and the short aliases the CLI accepts."""

from __future__ import annotations

from typing import Any

import gymnasium as gym

NAMESPACE = "pps_explore"

# alias -> (Gymnasium id, entry point, max_episode_steps, reward_threshold)
_ENVS: dict[str, tuple[str, str, int, float]] = {
    "DoubleIntegrator": (
        f"{NAMESPACE}/DoubleIntegrator-v0",
        "pps_explore.envs.double_integrator:DoubleIntegratorEnv",
        200,
        200.0,
    ),
    "PlanarArm": (
        f"{NAMESPACE}/PlanarArm-v0",
        "pps_explore.envs.planar_arm:PlanarArmEnv",
        200,
        159.0,
    ),
    "Acrobot-cont": (
        f"{NAMESPACE}/Acrobot-cont-v0",
        "pps_explore.envs.acrobot:AcrobotContinuousEnv",
        500,
        1.0,
    ),
    "MountainCar-cont": (
        f"{NAMESPACE}/MountainCar-cont-v0",
        "pps_explore.envs.mountain_car:MountainCarContinuousEnv",
        999,
        90.0,
    ),
}
"""The paper envs. Each ``reward_threshold`` (Gymnasium's ``EnvSpec.reward_threshold``, the
return at which a task counts as solved) is the return that only a policy past the env's
local optimum gets (docs/environments.md): on the double integrator more than the near
goal G1 can give in 200 steps (200), on the arm the return of the hand-made path round
the shoulder stop (159.04, rounded down), on the Acrobot the goal's reward (1), on the car
Gymnasium's own ``MountainCarContinuous-v0`` threshold (90: the goal's 100 less the action
cost)."""

ALIASES: dict[str, str] = {alias: spec[0] for alias, spec in _ENVS.items()}
"""Short name -> Gymnasium id, for the four paper environments."""

PAPER_ENV_IDS: tuple[str, ...] = tuple(ALIASES.values())

# Gymnasium's own ids of the envs two paper envs are made from -> the paper env's alias
_GYMNASIUM_COUNTERPARTS: dict[str, str] = {
    "Acrobot-v1": "Acrobot-cont",
    "MountainCar-v0": "MountainCar-cont",
    "MountainCarContinuous-v0": "MountainCar-cont",
}


def gymnasium_counterpart_hint(env_id: str | None) -> str:
    """``"; the paper's version of <id> is the alias <alias> ..."`` for such a Gymnasium id.

    Gymnasium's ``Acrobot-v1`` (discrete torques) and ``MountainCarContinuous-v0`` lack the
    linearizable-env contract; ``Acrobot-cont`` and ``MountainCar-cont`` are the same
    dynamics with it (docs/environments.md). ``MountainCar-v0``, the discrete car, points
    to ``MountainCar-cont`` too. Empty for every other id.

    Args:
        env_id: A Gymnasium id, or ``None``.

    Returns:
        The hint to append to an error message, or ``""``.
    """
    alias = _GYMNASIUM_COUNTERPARTS.get(env_id or "")
    if alias is None:
        return ""
    return f"; the paper's version of {env_id} is the alias {alias} (Gymnasium id {ALIASES[alias]})"


def register_envs() -> None:
    """Register the paper environments with Gymnasium (idempotent)."""
    for env_id, entry_point, max_steps, threshold in _ENVS.values():
        if env_id not in gym.registry:
            gym.register(
                id=env_id,
                entry_point=entry_point,
                max_episode_steps=max_steps,
                reward_threshold=threshold,
            )


def resolve_env_id(name: str) -> str:
    """Map an alias (case-insensitive) or a registered Gymnasium id to a Gymnasium id.

    Args:
        name: ``"Acrobot-cont"``, ``"pps_explore/Acrobot-cont-v0"``, ``"Pendulum-v1"``, ...

    Returns:
        The Gymnasium id.

    Raises:
        ValueError: If ``name`` is neither a known alias nor a registered id.
    """
    register_envs()
    by_lower = {alias.lower(): env_id for alias, env_id in ALIASES.items()}
    if name.lower() in by_lower:
        return by_lower[name.lower()]
    if name in gym.registry:
        return name
    raise ValueError(
        f"unknown env {name!r}: use one of the aliases {', '.join(ALIASES)} or a registered "
        "Gymnasium id such as pps_explore/Acrobot-cont-v0"
    )


def make_env(name: str, **kwargs: Any) -> gym.Env:
    """``gymnasium.make`` by alias or id (see :func:`resolve_env_id`)."""
    return gym.make(resolve_env_id(name), **kwargs)
