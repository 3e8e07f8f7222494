"""The grid's envs, collectors, the paper's Table 1, and its presets (``--preset``)."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from baselines.atomic import read_json

__all__ = [
    "ALL_COLLECTORS",
    "COLLECTORS",
    "COLLECTOR_TITLES",
    "ENVS",
    "ENV_TITLES",
    "EPISODE_STEPS",
    "INDIRECT_METHODS",
    "NOT_CONFIG",
    "PAPER_TABLE1",
    "PPS_SAMPLERS",
    "PRESETS",
    "PROG",
    "Preset",
    "SB3_COLLECTORS",
    "TABLE_COLUMNS",
    "config_differences",
    "other_configuration",
]

PROG = "python -m baselines.reproduce"
"""The command the grid runs under: how its messages name themselves."""

ENVS = ("DoubleIntegrator", "PlanarArm", "Acrobot-cont", "MountainCar-cont")
"""The paper envs (aliases of :data:`pps_explore.ALIASES`), in the paper's order."""
ENV_TITLES = {
    "DoubleIntegrator": "1D Double Integrator",
    "PlanarArm": "2-Link Planar Arm",
    "Acrobot-cont": "Acrobot",
    "MountainCar-cont": "Mountain Car",
}
EPISODE_STEPS = {
    "DoubleIntegrator": 200,
    "PlanarArm": 200,
    "Acrobot-cont": 500,
    "MountainCar-cont": 999,
    "InvertedPendulum-v5": 1000,
    "Reacher-v5": 50,
}
"""``max_episode_steps`` of each env (an evaluation episode's length at most)."""
COLLECTORS = ("pps", "ddpg", "sac")
"""The paper's collectors: what the presets run."""
PPS_SAMPLERS = {"pps": "uniform", "pps-ra": "reward-adaptive"}
"""The PPS collectors and the target sampler of each (all else is ``default_config``)."""
SB3_COLLECTORS: dict[str, tuple[str, bool]] = {
    "ddpg": ("ddpg", False),
    "sac": ("sac", False),
    "ddpg-sb2": ("ddpg", True),
}
"""The SB3 collectors: ``(algorithm, with Stable Baselines v2's defaults)``. Those defaults
(``baselines.collect.SB2_DDPG_*``) are set over the preset's collector settings."""
ALL_COLLECTORS = (*COLLECTORS, "pps-ra", "ddpg-sb2")
"""What ``--collectors`` accepts: the paper's, ``pps-ra`` (the reward-adaptive sampler)
and ``ddpg-sb2`` (DDPG with Stable Baselines v2's defaults)."""
TABLE_COLUMNS = ("ddpg", "sac", "pps")
COLLECTOR_TITLES = {
    "ddpg": "DDPG",
    "sac": "SAC",
    "pps": "PPS",
    "pps-ra": "PPS-RA",
    "ddpg-sb2": "DDPG-SB2",
}
INDIRECT_METHODS = {
    "ddpg": "SAC(D_DDPG)",
    "sac": "SAC(D_SAC)",
    "pps": "PPS",
    "pps-ra": "PPS-RA",
    "ddpg-sb2": "SAC(D_DDPG-SB2)",
}
PAPER_TABLE1: dict[str, dict[str, tuple[float, float]]] = {
    "DoubleIntegrator": {"ddpg": (22.5, 2.4), "sac": (18.9, 4.8), "pps": (93.7, 1.0)},
    "PlanarArm": {"ddpg": (32.1, 3.0), "sac": (9.3, 2.0), "pps": (84.6, 0.5)},
    "Acrobot-cont": {"ddpg": (0.1, 0.5), "sac": (1.8, 3.4), "pps": (15.0, 0.3)},
    "MountainCar-cont": {"ddpg": (52.5, 8.9), "sac": (16.1, 3.9), "pps": (54.4, 1.5)},
}
"""The paper's Table 1: coverage (%) median and IQR over 10 seeds of 10^5 transitions."""


# --------------------------------------------------------------------------- presets


@dataclass(frozen=True)
class Preset:
    """One configuration of the grid.

    Attributes:
        name: ``smoke``, ``quick`` or ``paper`` (also the dataset namespace
            ``repro-<name>`` and the default out dir).
        summary: One line for ``--help``.
        envs: Env aliases.
        seeds: Seeds; each seeds the collector and the offline learner of its cells.
        collect_steps: Transitions collected per (env, collector, seed).
        offline_steps: Offline learning steps per dataset.
        eval_every: Steps between evaluations, for direct and offline curves.
        eval_episodes: Episodes per evaluation.
        collectors: Collectors (``pps``, ``ddpg``, ``sac``).
        learners: Offline learners (:data:`baselines.offline.LEARNERS`).
        offline_hidden: Hidden layers of the offline actor and critics.
        offline_batch_size: Offline batch size.
        collector_net: SB3 ``net_arch`` of the online collectors; ``None`` keeps SB3's
            defaults.
        collector_kwargs: Further SB3 constructor arguments, as ``(name, value)`` pairs.
    """

    name: str
    summary: str
    envs: tuple[str, ...]
    seeds: tuple[int, ...]
    collect_steps: int
    offline_steps: int
    eval_every: int
    eval_episodes: int = 1
    collectors: tuple[str, ...] = COLLECTORS
    learners: tuple[str, ...] = ("d3rlpy-sac",)
    offline_hidden: tuple[int, ...] = (256, 256)
    offline_batch_size: int = 256
    collector_net: tuple[int, ...] | None = None
    collector_kwargs: tuple[tuple[str, Any], ...] = ()

    def config(self) -> dict[str, Any]:
        """What the results depend on besides the grid's axes (envs, seeds, collectors)."""
        data = dataclasses.asdict(self)
        for key in NOT_CONFIG:
            data.pop(key)
        return json.loads(json.dumps(data))

    def policy_kwargs(self) -> dict[str, Any] | None:
        """SB3 ``policy_kwargs`` of the online collectors."""
        return None if self.collector_net is None else {"net_arch": list(self.collector_net)}

    def algo_kwargs(self) -> dict[str, Any]:
        """SB3 constructor arguments of the online collectors."""
        return dict(self.collector_kwargs)


NOT_CONFIG = ("summary", "envs", "seeds", "collectors")
"""Preset fields outside :meth:`Preset.config`: the grid's axes (an invocation selects
among them) and the description. ``preset.json`` files written before ``--collectors``
selected among the collectors also hold ``collectors``; that is not a difference
(:func:`config_differences`)."""


PRESETS: dict[str, Preset] = {
    "smoke": Preset(
        name="smoke",
        summary="minutes: DoubleIntegrator, 1 seed, 300 steps, 200 updates, tiny networks",
        envs=("DoubleIntegrator",),
        seeds=(0,),
        collect_steps=300,
        offline_steps=200,
        eval_every=100,
        offline_hidden=(16, 16),
        offline_batch_size=32,
        collector_net=(16, 16),
        collector_kwargs=(("batch_size", 32), ("learning_starts", 50)),
    ),
    "quick": Preset(
        name="quick",
        summary="<2 h with 2 workers: 4 envs, 3 seeds, 1e4 steps, 5e3 offline updates",
        envs=ENVS,
        seeds=(0, 1, 2),
        collect_steps=10_000,
        offline_steps=5_000,
        eval_every=1_000,
    ),
    "mujoco": Preset(
        name="mujoco",
        summary="beyond the paper: InvertedPendulum-v5 and Reacher-v5 (MuJoCo adapter), "
        "PPS vs SB3 SAC, 3 seeds, 1e4 steps, 5e3 offline updates, 5 eval episodes",
        envs=("InvertedPendulum-v5", "Reacher-v5"),
        seeds=(0, 1, 2),
        collect_steps=10_000,
        offline_steps=5_000,
        eval_every=1_000,
        eval_episodes=5,
        collectors=("pps", "sac"),
    ),
    "paper": Preset(
        name="paper",
        summary="the paper: 4 envs, 10 seeds, 1e5 steps, 2e5 offline updates, eval every 5e3",
        envs=ENVS,
        seeds=tuple(range(10)),
        collect_steps=100_000,
        offline_steps=200_000,
        eval_every=5_000,
    ),
}


def config_differences(old: Mapping[str, Any], config: Mapping[str, Any]) -> list[str]:
    """The keys in which a recorded ``preset.json`` and a preset's ``config()`` differ.

    A key that only one of them holds differs, even if the other's value is ``None``, so
    the list is empty exactly when the two are equal, but for the grid's axes
    (:data:`NOT_CONFIG`), which older records hold and which are not configuration.
    """
    absent = object()
    keys = (set(old) | set(config)) - set(NOT_CONFIG)
    return sorted(k for k in keys if old.get(k, absent) != config.get(k, absent))


def other_configuration(out: Path, preset: Preset) -> list[str]:
    """The config keys in which ``out``'s recorded preset differs from ``preset``'s.

    ``[]`` where ``out`` records none or it cannot be read (the command refuses that one).
    """
    old = read_json(out / "preset.json")
    return [] if old is None else config_differences(old, preset.config())
