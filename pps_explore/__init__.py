"""pps-explore: Planning for Policy Search exploration into Minari offline-RL datasets."""

from importlib.metadata import PackageNotFoundError, version

from pps_explore.envs import (
    ALIASES,
    PAPER_ENV_IDS,
    JaxODEEnv,
    LinearizableEnv,
    make_env,
    require_linearizable,
    resolve_env_id,
)

try:
    __version__ = version("pps-explore")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0+unknown"

__all__ = [
    "ALIASES",
    "PAPER_ENV_IDS",
    "JaxODEEnv",
    "LinearizableEnv",
    "__version__",
    "make_env",
    "require_linearizable",
    "resolve_env_id",
]
