"""pps-explore: Planning for Policy Search exploration into Minari offline-RL datasets."""

from importlib.metadata import PackageNotFoundError, version

from pps_explore.data.converters import to_d3rlpy_buffer, to_d4rl_dict
from pps_explore.data.writer import Episode, write_dataset
from pps_explore.envs import (
    ALIASES,
    PAPER_ENV_IDS,
    JaxODEEnv,
    LinearizableEnv,
    make_env,
    require_linearizable,
    resolve_env_id,
)
from pps_explore.explorer import PlannerExplorer, default_dataset_id
from pps_explore.metrics import coverage
from pps_explore.planning.config import PlannerConfig, default_config

try:
    __version__ = version("pps-explore")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0+unknown"

__all__ = [
    "ALIASES",
    "Episode",
    "PAPER_ENV_IDS",
    "JaxODEEnv",
    "LinearizableEnv",
    "PlannerConfig",
    "PlannerExplorer",
    "__version__",
    "coverage",
    "default_dataset_id",
    "default_config",
    "make_env",
    "require_linearizable",
    "resolve_env_id",
    "to_d3rlpy_buffer",
    "to_d4rl_dict",
    "write_dataset",
]
