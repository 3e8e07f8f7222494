"""pps-explore: Planning for Policy Search exploration into Minari offline-RL datasets.

Importing the package registers the paper environments with Gymnasium (cheap); the
rest of the public API (and with it JAX, Minari and PIQP) is imported on first use,
so that ``pps-explore`` can install its signal handlers before the heavy imports.
"""

from __future__ import annotations

import importlib
from importlib.metadata import PackageNotFoundError, version
from typing import TYPE_CHECKING, Any

from pps_explore.envs import (
    ALIASES,
    PAPER_ENV_IDS,
    LinearizableEnv,
    make_env,
    require_linearizable,
    resolve_env_id,
)

if TYPE_CHECKING:
    from pps_explore.adapters import FiniteDifferenceAdapter, MujocoAdapter, as_linearizable
    from pps_explore.checkpoint import ExplorationInterrupted, checkpoint_path
    from pps_explore.data.converters import (
        to_d3rlpy_buffer,
        to_d4rl_dict,
        to_sb3_replay_buffer,
        to_torchrl_replay_buffer,
    )
    from pps_explore.data.writer import Episode, check_new_dataset_id, write_dataset
    from pps_explore.envs.base import JaxODEEnv
    from pps_explore.explorer import PlannerExplorer, default_dataset_id
    from pps_explore.metrics import coverage
    from pps_explore.planning.config import PlannerConfig, default_config
    from pps_explore.provenance import machine_info

try:
    __version__ = version("pps-explore")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0+unknown"

_LAZY = {
    "FiniteDifferenceAdapter": "pps_explore.adapters",
    "MujocoAdapter": "pps_explore.adapters",
    "as_linearizable": "pps_explore.adapters",
    "ExplorationInterrupted": "pps_explore.checkpoint",
    "checkpoint_path": "pps_explore.checkpoint",
    "to_d3rlpy_buffer": "pps_explore.data.converters",
    "to_d4rl_dict": "pps_explore.data.converters",
    "to_sb3_replay_buffer": "pps_explore.data.converters",
    "to_torchrl_replay_buffer": "pps_explore.data.converters",
    "Episode": "pps_explore.data.writer",
    "check_new_dataset_id": "pps_explore.data.writer",
    "write_dataset": "pps_explore.data.writer",
    "JaxODEEnv": "pps_explore.envs.base",
    "PlannerExplorer": "pps_explore.explorer",
    "default_dataset_id": "pps_explore.explorer",
    "coverage": "pps_explore.metrics",
    "PlannerConfig": "pps_explore.planning.config",
    "default_config": "pps_explore.planning.config",
    "machine_info": "pps_explore.provenance",
}


def __getattr__(name: str) -> Any:
    """Import a public name from its module on first use."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """The public API, for completion."""
    return sorted(set(globals()) | set(__all__))


__all__ = [
    "ALIASES",
    "Episode",
    "ExplorationInterrupted",
    "FiniteDifferenceAdapter",
    "PAPER_ENV_IDS",
    "JaxODEEnv",
    "LinearizableEnv",
    "MujocoAdapter",
    "PlannerConfig",
    "PlannerExplorer",
    "__version__",
    "as_linearizable",
    "check_new_dataset_id",
    "checkpoint_path",
    "coverage",
    "default_dataset_id",
    "default_config",
    "machine_info",
    "make_env",
    "require_linearizable",
    "resolve_env_id",
    "to_d3rlpy_buffer",
    "to_d4rl_dict",
    "to_sb3_replay_buffer",
    "to_torchrl_replay_buffer",
    "write_dataset",
]
