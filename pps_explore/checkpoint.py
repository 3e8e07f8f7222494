"""Checkpoints of an exploration run: stop it (SIGINT, SIGTERM) and resume it bit for bit.

A checkpoint is taken between two tree extensions and holds everything the rest of
the run depends on: the tree (node states, observations, parents, depths, terminal
flags), the planner's RNG state, its counters, the sampler's state, and every
extension so far (the transitions the dataset will hold). Resuming with the same
env, config and step count gives the dataset an uninterrupted run gives, array for
array (``tests/test_resume.py`` checks this across processes).

The file is one ``.npz`` archive (no pickle) with a JSON header, written atomically
(temporary file, ``fsync``, ``os.replace``): a checkpoint that exists is complete.
By default it lives in the Minari root, under ``.pps-checkpoints/``, named after
the dataset id (:func:`checkpoint_path`), and is removed once the dataset is written.
"""

from __future__ import annotations

import json
import os
import signal
import uuid
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pps_explore.interrupts import DeferredSignals
from pps_explore.planning.rrt import Extension

__all__ = [
    "CHECKPOINT_FORMAT",
    "Checkpoint",
    "DeferredSignals",
    "ExplorationInterrupted",
    "checkpoint_path",
    "load_checkpoint",
    "save_checkpoint",
]

CHECKPOINT_FORMAT = 1
"""Version of the file layout; a checkpoint of another version is refused."""

CHECKPOINT_DIR = ".pps-checkpoints"

_EXT_ARRAYS = ("observations", "states", "actions", "rewards")
_EXT_SCALARS = ("terminated", "truncated_by_env", "parent", "node", "aqr_cost", "aqr_horizon")


class ExplorationInterrupted(Exception):
    """A run stopped by SIGINT/SIGTERM after saving a checkpoint.

    Attributes:
        signal_number: The signal received (``signal.SIGINT`` or ``signal.SIGTERM``).
        steps_done: Transitions taken (and saved) so far.
        n_steps: Transitions the run was asked for.
        path: Where the checkpoint is.
    """

    def __init__(self, signal_number: int, steps_done: int, n_steps: int, path: Path) -> None:
        """Record what was saved where."""
        self.signal_number = signal_number
        self.steps_done = steps_done
        self.n_steps = n_steps
        self.path = path
        name = signal.Signals(signal_number).name
        super().__init__(
            f"{name} at {steps_done}/{n_steps} steps; checkpoint saved to {path}; "
            "rerun the same command with --resume (API: resume=True) to continue"
        )

    @property
    def exit_code(self) -> int:
        """The conventional shell status for the signal: 128 + its number."""
        return 128 + int(self.signal_number)


@dataclass(frozen=True)
class Checkpoint:
    """A loaded checkpoint.

    Attributes:
        header: ``env_id``, ``dataset_id``, ``config`` (JSON), ``n_steps``,
            ``steps_done``, ``wall_time``, ``pps_version``, ``format``.
        tree: The tree's node arrays (:meth:`Tree.to_arrays`).
        planner: The planner's JSON state (:meth:`AQRRRT.snapshot`).
        extensions: The extensions so far, in order.
    """

    header: Mapping[str, Any]
    tree: Mapping[str, NDArray[Any]]
    planner: Mapping[str, Any]
    extensions: Sequence[Extension]

    @property
    def steps_done(self) -> int:
        """Transitions saved."""
        return int(self.header["steps_done"])

    def check_matches(self, *, env_id: str, config_json: str, n_steps: int) -> None:
        """Refuse to resume a run that was made differently.

        Raises:
            ValueError: One line naming what differs and what it was.
        """
        if self.header["env_id"] != env_id:
            raise ValueError(
                f"the checkpoint is of env {self.header['env_id']!r}, not {env_id!r}; "
                "resume with the env it was made with"
            )
        saved, now = json.loads(self.header["config"]), json.loads(config_json)
        # compared as values, not text: 1 and 1.0 are one weight
        diff = sorted(k for k in set(saved) | set(now) if saved.get(k) != now.get(k))
        if diff:
            shown = ", ".join(f"{k}={saved.get(k)!r} (now {now.get(k)!r})" for k in diff)
            raise ValueError(
                f"the checkpoint was made with another planner config: {shown}; resume "
                "with the seed and options it was made with"
            )
        if n_steps < self.steps_done:
            raise ValueError(
                f"the checkpoint already holds {self.steps_done} steps, more than the "
                f"{n_steps} asked for; ask for at least {self.steps_done}"
            )


def checkpoint_path(dataset_id: str) -> Path:
    """Default checkpoint file of the run that writes ``dataset_id``.

    ``<Minari root>/.pps-checkpoints/<dataset id with / as __>.npz``; Minari ignores
    the directory (its name starts with a dot and holds no ``data/``).
    """
    from minari.storage.datasets_root_dir import get_dataset_path

    root = Path(get_dataset_path(""))
    return root / CHECKPOINT_DIR / (dataset_id.replace("/", "__") + ".npz")


def save_checkpoint(
    path: str | os.PathLike[str],
    *,
    header: Mapping[str, Any],
    tree: Mapping[str, NDArray[Any]],
    planner: Mapping[str, Any],
    extensions: Sequence[Extension],
) -> Path:
    """Write a checkpoint atomically and return its path.

    Args:
        path: Target file (``.npz``).
        header: See :class:`Checkpoint`; ``format`` is added.
        tree: Node arrays.
        planner: JSON-serialisable planner state.
        extensions: Every extension so far.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays: dict[str, NDArray[Any]] = {f"tree_{k}": np.asarray(v) for k, v in tree.items()}
    lengths = np.array([e.length for e in extensions], dtype=np.int64)
    arrays["ext_length"] = lengths
    if extensions:
        for name in _EXT_ARRAYS:
            arrays[f"ext_{name}"] = np.concatenate([getattr(e, name) for e in extensions])
        for name in _EXT_SCALARS:
            arrays[f"ext_{name}"] = np.array([getattr(e, name) for e in extensions])
        arrays["ext_target"] = np.stack([e.target for e in extensions])
        arrays["ext_status"] = np.array([e.status for e in extensions], dtype=np.str_)
    meta = {"format": CHECKPOINT_FORMAT, **dict(header), "planner": dict(planner)}
    arrays["meta"] = np.array(json.dumps(meta))
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}-{uuid.uuid4().hex}")
    try:
        with open(tmp, "wb") as f:
            np.savez(f, allow_pickle=False, **arrays)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def load_checkpoint(path: str | os.PathLike[str]) -> Checkpoint:
    """Read a checkpoint written by :func:`save_checkpoint`.

    Raises:
        FileNotFoundError: If there is none at ``path``.
        ValueError: If the file is not a checkpoint of this format.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no checkpoint at {path}")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
        meta = json.loads(str(arrays.pop("meta")))
    except (OSError, ValueError, KeyError) as exc:
        raise ValueError(f"{path} is not a readable pps-explore checkpoint ({exc})") from None
    if meta.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(
            f"{path} has checkpoint format {meta.get('format')!r}; this version reads "
            f"{CHECKPOINT_FORMAT}"
        )
    planner = meta.pop("planner")
    tree = {k[5:]: v for k, v in arrays.items() if k.startswith("tree_")}
    return Checkpoint(meta, tree, planner, _extensions(arrays))


def _extensions(arrays: Mapping[str, NDArray[Any]]) -> list[Extension]:
    lengths = arrays["ext_length"]
    if len(lengths) == 0:
        return []
    step_ends = np.cumsum(lengths)
    extensions = []
    for i, length in enumerate(lengths):
        end = int(step_ends[i])
        start = end - int(length)
        # observations/states hold L + 1 rows per extension: offset by the index
        fields: dict[str, Any] = {
            "observations": arrays["ext_observations"][start + i : end + i + 1],
            "states": arrays["ext_states"][start + i : end + i + 1],
            "actions": arrays["ext_actions"][start:end],
            "rewards": arrays["ext_rewards"][start:end],
            "target": arrays["ext_target"][i],
            "status": str(arrays["ext_status"][i]),
        }
        for name in ("terminated", "truncated_by_env"):
            fields[name] = bool(arrays[f"ext_{name}"][i])
        for name in ("parent", "node"):
            fields[name] = int(arrays[f"ext_{name}"][i])
        for name in ("aqr_cost", "aqr_horizon"):
            fields[name] = float(arrays[f"ext_{name}"][i])
        extensions.append(Extension(**fields))
    return extensions
