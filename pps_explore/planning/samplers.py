"""Target samplers for the RRT: where the tree is asked to grow next."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from pps_explore.checks import is_integer, is_real

if TYPE_CHECKING:
    from pps_explore.planning.config import PlannerConfig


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


def _bounds(state_space: spaces.Box, what: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Finite ``(low, high)`` of ``state_space`` as float64 vectors.

    Raises:
        ValueError: If a bound is infinite.
    """
    low = np.asarray(state_space.low, dtype=np.float64).reshape(-1)
    high = np.asarray(state_space.high, dtype=np.float64).reshape(-1)
    if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
        raise ValueError(
            f"{what} sampling needs a bounded state_space; give the env finite "
            f"state bounds (got low={low}, high={high})"
        )
    return low, high


class RewardAdaptiveSampler:
    """Uniform sampling biased toward the best-rewarded states found so far.

    The paper's future work (its discussion proposes "changing the uniform sampling
    mechanism to a reward-adaptive procedure"). The sampler keeps an archive of the
    ``archive`` states with the highest rewards that :meth:`observe` was shown
    (``reward`` of the transition *into* the state; ties keep the state seen first).
    With probability ``bias`` a target is drawn near one of them:

    1. the candidates are the archived states whose reward is above the lowest reward
       seen so far (so, in a sparse-reward env, only the states that got the reward);
    2. one is picked with rank weights ``ln(m + 1) - ln(i + 1)`` for rank ``i = 0..m-1``
       (CMA-ES's recombination weights: the best is picked most often, no reward scale
       is assumed), states of equal reward sharing the mean weight of their ranks;
    3. Gaussian noise of standard deviation ``noise * (high - low)`` per component is
       added, and the result is clipped to the box (wrapped components, such as angles,
       are wrapped into it instead).

    Otherwise the target is uniform. While nothing informative was seen (no state yet,
    or every reward equal, e.g. a sparse-reward env before its first success), every
    target is uniform *and* drawn with exactly the random numbers
    :class:`UniformSampler` would draw, so the run is the uniform run bit for bit. All
    randomness comes from the generator passed to :meth:`sample`; the archive is in
    :meth:`state_dict`, so a resumed run continues exactly.

    Args:
        state_space: The bounded state box.
        bias: Probability in ``[0, 1]`` of a target near an archived state.
        noise: Standard deviation of the perturbation, as a fraction of the box width
            per component (``> 0``).
        archive: Number of best states kept (``>= 1``).
        wrapped: Per component, whether it wraps around (then noise wraps it into the
            box rather than clipping it); ``None``: none does.

    Raises:
        ValueError: If a bound is infinite or an argument is out of range.
    """

    def __init__(
        self,
        state_space: spaces.Box,
        bias: float = 0.5,
        noise: float = 0.05,
        archive: int = 256,
        wrapped: NDArray[np.bool_] | None = None,
    ) -> None:
        """Create it for a bounded ``state_space`` (see the class docstring)."""
        self.low, self.high = _bounds(state_space, "reward-adaptive")
        if not (is_real(bias) and 0.0 <= bias <= 1.0):
            raise ValueError(f"bias must be a probability in [0, 1], got {bias!r}")
        if not (is_real(noise) and noise > 0):
            raise ValueError(f"noise must be a finite fraction of the range > 0, got {noise!r}")
        if not is_integer(archive) or archive < 1:
            raise ValueError(f"archive must be an integer >= 1 states, got {archive!r}")
        n = self.low.shape[0]
        self.wrapped = (
            np.zeros(n, dtype=bool) if wrapped is None else np.asarray(wrapped, dtype=bool)
        )
        if self.wrapped.shape != (n,):
            raise ValueError(
                f"wrapped must have one flag per state component ({n}), got "
                f"shape {self.wrapped.shape}"
            )
        self.bias, self.noise, self.archive_size = float(bias), float(noise), int(archive)
        self.width = self.high - self.low
        self.states = np.empty((0, n))
        self.rewards = np.empty(0)
        self.reward_min = np.inf
        self._weights: NDArray[np.float64] = np.empty(0)

    @property
    def informative(self) -> bool:
        """Whether some archived state beat the lowest reward seen (else: uniform)."""
        return len(self._weights) > 0

    def sample(self, rng: np.random.Generator) -> NDArray[np.float64]:
        """A target near a good state with probability ``bias``, else uniform."""
        if not self.informative or rng.random() >= self.bias:
            return rng.uniform(self.low, self.high)
        i = rng.choice(len(self._weights), p=self._weights)
        x = self.states[i] + rng.normal(size=self.low.shape[0]) * (self.noise * self.width)
        target = np.clip(x, self.low, self.high)
        w = self.wrapped
        if w.any():
            target[w] = self.low[w] + np.mod(x[w] - self.low[w], self.width[w])
        return target

    def observe(self, states: NDArray[np.float64], rewards: NDArray[np.float64]) -> None:
        """Add ``states`` (``(L, n)``) with the rewards of reaching them (``(L,)``).

        Non-finite rows are ignored.

        Raises:
            ValueError: If the shapes do not match.
        """
        states = np.asarray(states, dtype=np.float64)
        rewards = np.asarray(rewards, dtype=np.float64).reshape(-1)
        n = self.low.shape[0]
        if states.ndim != 2 or states.shape != (len(rewards), n):
            raise ValueError(
                f"observe needs states of shape (L, {n}) and L rewards, got "
                f"{states.shape} and {rewards.shape}"
            )
        keep = np.isfinite(rewards) & np.all(np.isfinite(states), axis=1)
        if not keep.any():
            return
        states, rewards = states[keep], rewards[keep]
        self.reward_min = min(self.reward_min, float(rewards.min()))
        all_states = np.concatenate([self.states, states])
        all_rewards = np.concatenate([self.rewards, rewards])
        best = np.argsort(-all_rewards, kind="stable")[: self.archive_size]
        self.states, self.rewards = all_states[best], all_rewards[best]
        self._update_weights()

    def _update_weights(self) -> None:
        """Rank weights of the candidates (archived states above the lowest reward)."""
        rewards = self.rewards[self.rewards > self.reward_min]  # a prefix: sorted descending
        m = len(rewards)
        if m == 0:
            self._weights = np.empty(0)
            return
        w = np.log(m + 1.0) - np.log(np.arange(1, m + 1, dtype=np.float64))
        _, group = np.unique(rewards, return_inverse=True)
        w = (np.bincount(group, w) / np.bincount(group))[group]  # ties share their mean
        self._weights = w / w.sum()

    def state_dict(self) -> dict[str, Any]:
        """The archive and the lowest reward seen (JSON-serialisable, exact floats)."""
        return {
            "states": self.states.tolist(),
            "rewards": self.rewards.tolist(),
            "reward_min": None if not np.isfinite(self.reward_min) else self.reward_min,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`state_dict` returned.

        Raises:
            ValueError: If the archive does not fit this sampler's state dimension or size.
        """
        n = self.low.shape[0]
        states = np.asarray(state["states"], dtype=np.float64).reshape(-1, n)
        rewards = np.asarray(state["rewards"], dtype=np.float64).reshape(-1)
        if len(states) != len(rewards) or len(rewards) > self.archive_size:
            raise ValueError(
                f"sampler state holds {len(states)} states and {len(rewards)} rewards; "
                f"expected as many of each, at most archive={self.archive_size}"
            )
        self.states, self.rewards = states, rewards
        low = state["reward_min"]
        self.reward_min = np.inf if low is None else float(low)
        self._update_weights()


def make_sampler(
    config: PlannerConfig, state_space: spaces.Box, wrapped: NDArray[np.bool_] | None = None
) -> Sampler:
    """Create the sampler that :attr:`PlannerConfig.sampler` names.

    Args:
        config: The planner config (``sampler`` and the ``sampler_*`` fields).
        state_space: The bounded state box.
        wrapped: Per component, whether it wraps around (``None``: none does).

    Raises:
        ValueError: If the sampler is unknown or the box is unbounded.
    """
    if config.sampler == "uniform":
        return UniformSampler(state_space)
    if config.sampler == "reward-adaptive":
        return RewardAdaptiveSampler(
            state_space,
            bias=config.sampler_bias,
            noise=config.sampler_noise,
            archive=config.sampler_archive,
            wrapped=wrapped,
        )
    raise ValueError(f"unknown sampler {config.sampler!r}; known: uniform, reward-adaptive")
