"""The planner's configuration: one frozen dataclass, serialised into every dataset."""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from typing import Any

SAMPLERS = ("uniform",)
"""Target samplers :class:`PlannerConfig` accepts."""


@dataclass(frozen=True)
class PlannerConfig:
    """Everything that determines an AQR-RRT run (with the env and the seed).

    Weights are diagonals. A ``None`` state weight means "normalised": ``1 / range²``
    per state component, with ``range`` the width of ``state_space`` (so that every
    component counts alike whatever its unit).

    Attributes:
        horizon: ``h``, MPC steps per tree extension (one Minari episode).
        q_diag: Stage state weight ``Q`` of the MPC (``None``: normalised).
        q_terminal_factor: ``Q_L = q_terminal_factor * Q`` (``≫ 1``).
        r_diag: Action weight ``R`` of the MPC, one entry per action component (or one
            for all); actions are in the env's own units.
        aqr_r: Input weight of the AQR metric (scalar times identity).
        aqr_num_horizons: Number ``K`` of horizons in the AQR grid ``T_k = k T_max / K``.
        aqr_t_max: ``T_max`` in seconds (``None``: ``2 * horizon * dt``).
        state_constraints: ``"hard"`` (the paper's: an infeasible QP ends the extension)
            or ``"soft"`` (exact-penalty slacks: the same plan whenever the hard QP is
            feasible, the least-violation plan otherwise, so the extension goes on).
        slack_weight: ``ρ``, cost per unit of soft-constraint violation (in units of
            the state range; only with ``"soft"``).
        sampler: Target sampler, one of :data:`SAMPLERS` (``"uniform"``: the paper's,
            uniform over ``state_space``).
        add_intermediate_nodes: Add every state of an extension to the tree, not only
            the last one (off in the paper).
        qp_eps: PIQP absolute and relative tolerance.
        qp_max_iter: PIQP iteration limit.
        seed: Seeds the env reset and the sampler.
    """

    horizon: int = 10
    q_diag: tuple[float, ...] | None = None
    q_terminal_factor: float = 100.0
    r_diag: tuple[float, ...] = (0.1,)
    aqr_r: float = 1.0
    aqr_num_horizons: int = 20
    aqr_t_max: float | None = None
    state_constraints: str = "hard"
    slack_weight: float = 1e4
    sampler: str = "uniform"
    add_intermediate_nodes: bool = False
    qp_eps: float = 1e-6
    qp_max_iter: int = 100
    seed: int = 0

    def __post_init__(self) -> None:
        """Validate every field, with one-line messages that say what would be right."""
        if not isinstance(self.horizon, int) or isinstance(self.horizon, bool):
            raise ValueError(f"horizon must be an integer, got {self.horizon!r}")
        if not 1 <= self.horizon <= 1000:
            raise ValueError(f"horizon must be in [1, 1000] steps, got {self.horizon}")
        if self.state_constraints not in ("hard", "soft"):
            raise ValueError(
                f"state_constraints must be 'hard' or 'soft', got {self.state_constraints!r}"
            )
        for name in ("q_terminal_factor", "aqr_r", "qp_eps", "slack_weight"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        if self.aqr_t_max is not None and not (
            math.isfinite(self.aqr_t_max) and self.aqr_t_max > 0
        ):
            raise ValueError(f"aqr_t_max must be a finite number > 0 or None, got {self.aqr_t_max}")
        for name in ("aqr_num_horizons", "qp_max_iter"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        for name in ("q_diag", "r_diag"):
            value = getattr(self, name)
            if value is None and name == "q_diag":
                continue
            if not value or not all(math.isfinite(v) and v >= 0 for v in value):
                raise ValueError(f"{name} must be a non-empty tuple of finite numbers >= 0")
        if not all(v > 0 for v in self.r_diag):
            raise ValueError(
                f"r_diag must be > 0 (the QP needs R positive definite), got {self.r_diag}"
            )
        if self.sampler not in SAMPLERS:
            raise ValueError(f"unknown sampler {self.sampler!r}; known: {', '.join(SAMPLERS)}")
        if not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {self.seed!r}")

    def replace(self, **changes: Any) -> PlannerConfig:
        """A copy with some fields changed (validated); unknown names raise ``TypeError``."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python dict (tuples as lists)."""
        return {
            k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(self).items()
        }

    def to_json(self) -> str:
        """JSON text, as stored in the dataset metadata."""
        return json.dumps(self.to_dict(), sort_keys=True)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PlannerConfig:
        """Inverse of :meth:`to_dict`; unknown keys raise ``TypeError``."""
        fields = {f.name for f in dataclasses.fields(cls)}
        unknown = set(data) - fields
        if unknown:
            raise TypeError(f"unknown PlannerConfig fields: {', '.join(sorted(unknown))}")
        kwargs = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
        return cls(**kwargs)

    @classmethod
    def from_json(cls, text: str) -> PlannerConfig:
        """Inverse of :meth:`to_json`."""
        return cls.from_dict(json.loads(text))


# Tuned per paper env by the horizon sweep (baselines/results/horizon_sweep.md, 10^5 steps):
# coverage falls as the horizon grows (fewer, longer extensions), the cost per step
# falls with it. Keyed by Gymnasium id so that planning never imports a concrete env.
_DEFAULTS: dict[str, dict[str, Any]] = {
    "pps_explore/DoubleIntegrator-v0": {"horizon": 5},
    "pps_explore/PlanarArm-v0": {"horizon": 3},
    # hard velocity bounds make ~60 % of the Acrobot's first QPs infeasible (its
    # linearisation is unstable over h dt): soft bounds are 10x faster and cover more
    "pps_explore/Acrobot-cont-v0": {"horizon": 20, "state_constraints": "soft"},
    "pps_explore/MountainCar-cont-v0": {"horizon": 20},
}


def default_config(env_id: str | None = None, **overrides: Any) -> PlannerConfig:
    """The tuned defaults for a Gymnasium id (generic defaults for other envs).

    Args:
        env_id: Gymnasium id, e.g. ``"pps_explore/Acrobot-cont-v0"``.
        **overrides: Fields to change.

    Returns:
        The config.
    """
    base = dict(_DEFAULTS.get(env_id or "", {}))
    base.update(overrides)
    return PlannerConfig(**base)
