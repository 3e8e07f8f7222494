"""The four paper environments and the linearizable-env protocol.

Importing this package registers the environments with Gymnasium under the
``pps_explore`` namespace (as Gymnasium's own packages do).
"""

from typing import TYPE_CHECKING, Any

from pps_explore.envs.protocol import (
    REQUIRED_MEMBERS,
    LinearizableEnv,
    missing_members,
    require_linearizable,
    state_difference,
)
from pps_explore.envs.registration import (
    ALIASES,
    PAPER_ENV_IDS,
    make_env,
    register_envs,
    resolve_env_id,
)

register_envs()

if TYPE_CHECKING:
    from pps_explore.envs.base import JaxODEEnv


def __getattr__(name: str) -> Any:
    """Import ``JaxODEEnv`` (and with it JAX) only when it is used."""
    if name == "JaxODEEnv":
        from pps_explore.envs.base import JaxODEEnv

        return JaxODEEnv
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "ALIASES",
    "PAPER_ENV_IDS",
    "REQUIRED_MEMBERS",
    "JaxODEEnv",
    "LinearizableEnv",
    "make_env",
    "missing_members",
    "register_envs",
    "require_linearizable",
    "resolve_env_id",
    "state_difference",
]
