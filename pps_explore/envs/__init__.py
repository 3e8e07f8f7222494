"""The four paper environments and the linearizable-env protocol.

Importing this package registers the environments with Gymnasium under the
``pps_explore`` namespace (as Gymnasium's own packages do).
"""

from pps_explore.envs.base import JaxODEEnv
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
