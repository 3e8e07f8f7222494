"""A fingerprint of a dataset's contents, to tell two runs' datasets apart across processes."""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["dataset_digest"]

_ARRAYS = ("observations", "actions", "rewards", "terminations", "truncations")
"""The arrays of a Minari episode that every dataset has, in the order they are hashed."""


def _update(digest: Any, infos: Mapping[str, Any]) -> None:
    """Hash an episode's ``infos``, key by key in sorted order (nested dicts likewise)."""
    for key in sorted(infos):
        value = infos[key]
        if isinstance(value, Mapping):
            _update(digest, value)
        else:
            digest.update(np.ascontiguousarray(value).tobytes())


def dataset_digest(dataset: Any) -> str:
    """The SHA-256 (hex) of every array of every episode of a Minari dataset.

    Episode by episode: observations, actions, rewards, terminations, truncations, then
    the ``infos`` arrays by sorted key (a PPS dataset's ``infos["state"]``), each array's
    bytes in C order. Equal digests mean equal arrays; a dataset made again on the same
    kind of machine with the same seed has the same digest (docs/getting-started.md).

    Args:
        dataset: A ``minari.MinariDataset`` (or anything whose ``iterate_episodes()``
            yields episodes with those attributes).
    """
    digest = hashlib.sha256()
    for episode in dataset.iterate_episodes():
        for name in _ARRAYS:
            digest.update(np.ascontiguousarray(getattr(episode, name)).tobytes())
        _update(digest, episode.infos)
    return digest.hexdigest()
