"""Target samplers for the RRT: where the tree is asked to grow next."""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray


@runtime_checkable
class Sampler(Protocol):
    """Chooses the next target state ``x_r``.

    A sampler may also learn from what the tree found (``observe``), which is how a
    reward-adaptive sampler plugs in.
    """

    def sample(self, rng: np.random.Generator) -> NDArray[np.float64]:
        """Return one target state."""
        ...

    def observe(self, states: NDArray[np.float64], rewards: NDArray[np.float64]) -> None:
        """See the states an extension reached and the rewards it got (may do nothing)."""
        ...

    def state_dict(self) -> dict[str, Any]:
        """What the sampler learned so far, JSON-serialisable (for checkpoints)."""
        ...

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`state_dict` returned."""
        ...


class UniformSampler:
    """Uniform over a bounded box, the paper's sampler."""

    def __init__(self, state_space: spaces.Box) -> None:
        """Create it for a bounded ``state_space``.

        Raises:
            ValueError: If a bound is infinite.
        """
        low = np.asarray(state_space.low, dtype=np.float64)
        high = np.asarray(state_space.high, dtype=np.float64)
        if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
            raise ValueError(
                "uniform sampling needs a bounded state_space; give the env finite "
                f"state bounds (got low={low}, high={high})"
            )
        self.low, self.high = low, high

    def sample(self, rng: np.random.Generator) -> NDArray[np.float64]:
        """Uniform in ``[low, high]``."""
        return rng.uniform(self.low, self.high)

    def observe(self, states: NDArray[np.float64], rewards: NDArray[np.float64]) -> None:
        """Uniform sampling ignores what was found."""

    def state_dict(self) -> dict[str, Any]:
        """Uniform sampling has no state."""
        return {}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Nothing to restore."""


def make_sampler(name: str, state_space: spaces.Box) -> Sampler:
    """Create the sampler named in :attr:`PlannerConfig.sampler`."""
    if name == "uniform":
        return UniformSampler(state_space)
    raise ValueError(f"unknown sampler {name!r}; known: uniform")
