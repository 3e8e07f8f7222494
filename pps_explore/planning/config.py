"""The planner's configuration: one frozen dataclass, serialised into every dataset."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from typing import Any

import numpy as np

from pps_explore.checks import check_seed, is_integer, is_real

SAMPLERS = ("uniform", "reward-adaptive")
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
            uniform over ``state_space``; ``"reward-adaptive"``: biased toward the
            best-rewarded states found so far, see
            :class:`~pps_explore.planning.samplers.RewardAdaptiveSampler`).
        sampler_bias: Probability in ``[0, 1]`` that a reward-adaptive target is drawn
            near an archived high-reward state rather than uniformly (``0.5``: half the
            targets stay uniform, which keeps the RRT's space-filling growth, half
            exploit what was found).
        sampler_noise: Standard deviation of a reward-adaptive target around its
            archived state, as a fraction of each state component's range (``0.05``:
            local, a few extensions' reach, but not a point mass on a node).
        sampler_archive: Number of best states the reward-adaptive sampler keeps
            (``256``: room for several high-reward regions, cheap to rank).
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
    sampler_bias: float = 0.5
    sampler_noise: float = 0.05
    sampler_archive: int = 256
    add_intermediate_nodes: bool = False
    qp_eps: float = 1e-6
    qp_max_iter: int = 100
    seed: int = 0

    def __post_init__(self) -> None:
        """Validate every field, with one-line messages that say what would be right.

        NumPy scalars (a sweep over ``np.arange`` or ``np.linspace``) and sequences or
        arrays for the diagonals are accepted and stored as plain ``int``, ``float``,
        ``bool`` and ``tuple`` of ``float``: they go into JSON (dataset metadata,
        checkpoints), and the config stays hashable.
        """
        if not is_integer(self.horizon):
            raise ValueError(f"horizon must be an integer, got {self.horizon!r}")
        if not 1 <= self.horizon <= 1000:
            raise ValueError(f"horizon must be in [1, 1000] steps, got {self.horizon}")
        self._store("horizon", int(self.horizon))
        if self.state_constraints not in ("hard", "soft"):
            raise ValueError(
                f"state_constraints must be 'hard' or 'soft', got {self.state_constraints!r}"
            )
        for name in ("q_terminal_factor", "aqr_r", "qp_eps", "slack_weight"):
            value = getattr(self, name)
            if not (is_real(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
            self._store(name, float(value))
        if self.aqr_t_max is not None:
            if not (is_real(self.aqr_t_max) and self.aqr_t_max > 0):
                raise ValueError(
                    f"aqr_t_max must be a finite number > 0 or None, got {self.aqr_t_max!r}"
                )
            self._store("aqr_t_max", float(self.aqr_t_max))
        for name in ("aqr_num_horizons", "qp_max_iter"):
            value = getattr(self, name)
            if not is_integer(value) or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
            self._store(name, int(value))
        for name in ("q_diag", "r_diag"):
            value = getattr(self, name)
            if value is None and name == "q_diag":
                continue
            self._store(name, _diagonal(name, value))
        if not all(v > 0 for v in self.r_diag):
            raise ValueError(
                f"r_diag must be > 0 (the QP needs R positive definite), got {self.r_diag}"
            )
        if self.sampler not in SAMPLERS:
            raise ValueError(f"unknown sampler {self.sampler!r}; known: {', '.join(SAMPLERS)}")
        bias = self.sampler_bias
        if not (is_real(bias) and 0 <= bias <= 1):
            raise ValueError(f"sampler_bias must be a probability in [0, 1], got {bias!r}")
        self._store("sampler_bias", float(bias))
        noise = self.sampler_noise
        if not (is_real(noise) and 0 < noise <= 1):
            raise ValueError(
                f"sampler_noise must be a fraction of the state range in (0, 1], got {noise!r}"
            )
        self._store("sampler_noise", float(noise))
        size = self.sampler_archive
        if not is_integer(size) or not 1 <= size <= 100_000:
            raise ValueError(
                f"sampler_archive must be an integer in [1, 100000] states, got {size!r}"
            )
        self._store("sampler_archive", int(size))
        if not isinstance(self.add_intermediate_nodes, bool | np.bool_):
            raise ValueError(
                f"add_intermediate_nodes must be True or False, got {self.add_intermediate_nodes!r}"
            )
        self._store("add_intermediate_nodes", bool(self.add_intermediate_nodes))
        # a NumPy seed is stored as an int: it goes to reset(seed=...) and into JSON
        self._store("seed", check_seed(self.seed))

    def _store(self, name: str, value: Any) -> None:
        """Set a field of this frozen instance to its validated, plain-Python value."""
        object.__setattr__(self, name, value)

    def replace(self, **changes: Any) -> PlannerConfig:
        """A copy with some fields changed (validated); unknown names raise ``TypeError``."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python dict (tuples as lists).

        With ``sampler="uniform"`` the ``sampler_*`` fields that keep their defaults are
        left out: they do not act on a uniform run, and so its JSON (dataset metadata,
        checkpoints) stays what it was before they existed. :meth:`from_dict` fills them
        in again.
        """
        data = {
            k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(self).items()
        }
        if self.sampler == "uniform":
            for f in dataclasses.fields(self):
                if f.name.startswith("sampler_") and data[f.name] == f.default:
                    del data[f.name]
        return data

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


def _diagonal(name: str, value: Any) -> tuple[float, ...]:
    """A weight diagonal (tuple, list or 1-D array of finite numbers >= 0) as floats."""
    try:
        flat = not isinstance(value, str | bytes) and np.ndim(value) == 1
    except ValueError:  # a ragged nesting
        flat = False
    entries = list(value) if flat else []
    if not entries or not all(is_real(v) and v >= 0 for v in entries):
        shown = f"an array of shape {value.shape}" if isinstance(value, np.ndarray) else repr(value)
        raise ValueError(f"{name} must be a non-empty tuple of finite numbers >= 0, got {shown}")
    return tuple(float(v) for v in entries)


# Tuned per paper env by the horizon sweep (baselines/results/horizon_sweep.md, 10^5 steps):
# coverage falls as the horizon grows (fewer, longer extensions), the cost per step
# falls with it. Keyed by Gymnasium id so that planning never imports a concrete env.
_DEFAULTS: dict[str, dict[str, Any]] = {
    "pps_explore/DoubleIntegrator-v0": {"horizon": 5},
    "pps_explore/PlanarArm-v0": {"horizon": 3},
    # hard velocity bounds make ~55 % of the Acrobot's first QPs infeasible (its
    # linearisation is unstable over h dt): soft bounds are 10x faster and cover more
    "pps_explore/Acrobot-cont-v0": {"horizon": 20, "state_constraints": "soft"},
    "pps_explore/MountainCar-cont-v0": {"horizon": 20},
    # Gymnasium MuJoCo envs through MujocoAdapter: horizons 5, 10, 20 x hard/soft at
    # 2*10^4 steps, seed 0 (baselines/results/horizon_sweep_mujoco.md): h = 5 covered
    # most on both (InvertedPendulum 29.3 % vs 26.2 / 22.3; Reacher 84.7 % vs 66.0 at h = 10)
    "InvertedPendulum-v5": {"horizon": 5},
    "Reacher-v5": {"horizon": 5},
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
