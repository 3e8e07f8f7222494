"""The RRT tree: node states in growable arrays, so queries over all nodes are vectorised."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray


class Tree:
    """Nodes with the full env state, the observation, parent, depth and a terminal flag.

    Storage grows by doubling; the ``states`` / ``terminal`` views cover the nodes so far.
    """

    def __init__(self, state_dim: int, obs_dim: int, capacity: int = 1024) -> None:
        """Create an empty tree.

        Args:
            state_dim: Length of an env state.
            obs_dim: Length of a (flattened) observation.
            capacity: Initial number of node slots.
        """
        self._states = np.empty((capacity, state_dim), dtype=np.float64)
        self._obs = np.empty((capacity, obs_dim), dtype=np.float64)
        self._parent = np.empty(capacity, dtype=np.int64)
        self._depth = np.empty(capacity, dtype=np.int64)
        self._terminal = np.empty(capacity, dtype=bool)
        self._size = 0

    def __len__(self) -> int:
        """Number of nodes."""
        return self._size

    def add(self, state: ArrayLike, obs: ArrayLike, parent: int, terminal: bool) -> int:
        """Add a node and return its index (``parent = -1`` for the root)."""
        if self._size == self._states.shape[0]:
            self._grow()
        i = self._size
        self._states[i] = state
        self._obs[i] = np.asarray(obs, dtype=np.float64).reshape(-1)
        self._parent[i] = parent
        self._depth[i] = 0 if parent < 0 else self._depth[parent] + 1
        self._terminal[i] = terminal
        self._size += 1
        return i

    def to_arrays(self) -> dict[str, NDArray[Any]]:
        """Copies of the node arrays (for checkpoints); :meth:`from_arrays` inverts it."""
        return {
            "states": self.states.copy(),
            "observations": self.observations.copy(),
            "parent": self.parent.copy(),
            "depth": self.depth.copy(),
            "terminal": self.terminal.copy(),
        }

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, NDArray[Any]]) -> Tree:
        """Rebuild a tree from :meth:`to_arrays` output, node for node."""
        states = np.asarray(arrays["states"], dtype=np.float64)
        observations = np.asarray(arrays["observations"], dtype=np.float64)
        size = states.shape[0]
        tree = cls(states.shape[1], observations.shape[1], capacity=max(1024, 2 * size))
        tree._states[:size] = states
        tree._obs[:size] = observations
        tree._parent[:size] = arrays["parent"]
        tree._depth[:size] = arrays["depth"]
        tree._terminal[:size] = arrays["terminal"]
        tree._size = size
        return tree

    def _grow(self) -> None:
        for name in ("_states", "_obs", "_parent", "_depth", "_terminal"):
            old = getattr(self, name)
            new = np.empty((2 * old.shape[0], *old.shape[1:]), dtype=old.dtype)
            new[: old.shape[0]] = old
            setattr(self, name, new)

    @property
    def states(self) -> NDArray[np.float64]:
        """Node states, shape ``(N, state_dim)`` (a view; do not modify)."""
        return self._states[: self._size]

    @property
    def observations(self) -> NDArray[np.float64]:
        """Node observations, shape ``(N, obs_dim)``."""
        return self._obs[: self._size]

    @property
    def parent(self) -> NDArray[np.int64]:
        """Parent index per node (``-1`` for the root)."""
        return self._parent[: self._size]

    @property
    def depth(self) -> NDArray[np.int64]:
        """Extensions from the root per node."""
        return self._depth[: self._size]

    @property
    def terminal(self) -> NDArray[np.bool_]:
        """Whether the node's state ended an episode (terminal nodes are never extended)."""
        return self._terminal[: self._size]
