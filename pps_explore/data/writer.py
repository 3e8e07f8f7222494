"""Write Minari datasets fast and atomically.

Minari's own ``create_dataset_from_buffers`` writes about 800 episodes/s into HDF5
(it re-counts the file's groups for every episode) and its Arrow storage about 40
episodes/s, while a PPS run of 10^5 transitions has thousands of episodes (one per
tree extension).  This module writes the *same* on-disk layout as Minari's HDF5
storage (``data/metadata.json`` made by :meth:`minari.dataset.minari_storage.MinariStorage.new`,
and ``data/main_data.hdf5`` with one ``episode_{i}`` group per episode holding
``observations``, ``actions``, ``rewards``, ``terminations``, ``truncations`` and an
``infos`` group), directly with h5py, so the result is read by ``minari.load_dataset``
like any other dataset.  See ``docs/datasets.md`` for the measurements.

The dataset is built in a hidden staging directory in the same Minari root
(hidden directories are skipped by Minari's listing) and renamed into place only
when complete, so a dataset id never points at a half-written dataset.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import uuid
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import h5py
import numpy as np
from numpy.typing import NDArray

STAGING_PREFIX = ".pps-staging-"

EPISODE_OVERHEAD_BYTES = 3072
"""libhdf5's bytes per episode beyond its arrays (2.4 kB measured in
``baselines/results/storage.md``, rounded up), for free-space estimates."""


@dataclass(frozen=True)
class Episode:
    """One episode as Minari stores it: ``T`` transitions, ``T + 1`` observations.

    Attributes:
        observations: Shape ``(T + 1, *obs_shape)``.
        actions: Shape ``(T, *action_shape)``, in the env's action dtype.
        rewards: Shape ``(T,)``.
        terminations: Shape ``(T,)`` bool.
        truncations: Shape ``(T,)`` bool.
        infos: Arrays with ``T + 1`` rows each (e.g. ``{"state": ...}``).
        metadata: Scalars or small arrays stored as attributes of the episode group.
    """

    observations: NDArray[Any]
    actions: NDArray[Any]
    rewards: NDArray[np.float64]
    terminations: NDArray[np.bool_]
    truncations: NDArray[np.bool_]
    infos: Mapping[str, NDArray[Any]] = field(default_factory=dict)
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        """Check the shapes once, where the episode is made."""
        t = len(self.actions)
        if t == 0:
            raise ValueError("an episode needs at least one transition")
        for name in ("rewards", "terminations", "truncations"):
            if len(getattr(self, name)) != t:
                raise ValueError(
                    f"episode {name} has {len(getattr(self, name))} rows, expected {t}"
                )
        if len(self.observations) != t + 1:
            raise ValueError(f"episode has {len(self.observations)} observations, expected {t + 1}")
        for key, value in self.infos.items():
            if len(value) != t + 1:
                raise ValueError(f"episode infos[{key!r}] has {len(value)} rows, expected {t + 1}")

    @property
    def total_steps(self) -> int:
        """Number of transitions ``T``."""
        return len(self.actions)


def dataset_path(dataset_id: str) -> Path:
    """Directory of ``dataset_id`` in the Minari root (``MINARI_DATASETS_PATH``)."""
    from minari.storage.datasets_root_dir import get_dataset_path

    return Path(get_dataset_path(dataset_id))


def dataset_exists(dataset_id: str) -> bool:
    """Whether a dataset with this id exists locally."""
    return (dataset_path(dataset_id) / "data").exists()


def load_local_dataset(dataset_id: str) -> Any:
    """``minari.load_dataset(dataset_id)`` after :func:`validate_dataset_id`.

    An id without its ``-v<number>`` gets the id check's hint (a ``ValueError``), not
    Minari's "not found"; a well-formed id that is not there is Minari's
    ``FileNotFoundError``, which names the id and the root.
    """
    import minari

    validate_dataset_id(dataset_id)
    return minari.load_dataset(dataset_id)


def validate_dataset_id(dataset_id: str) -> None:
    """Raise ``ValueError`` with a one-line hint if Minari would reject the id.

    A missing or malformed ``-v<number>`` suffix gets a suggestion Minari accepts;
    anything but a ``str`` is a ``TypeError``.
    """
    from minari.dataset.minari_dataset import parse_dataset_id

    if not isinstance(dataset_id, str):
        raise TypeError(
            f"a dataset id is a str such as 'pps/acrobot-cont/aqr-rrt-v0', got {dataset_id!r}"
        )
    general = (
        f"invalid dataset id {dataset_id!r}: use (namespace/)name-v<version>, "
        "e.g. pps/acrobot-cont/aqr-rrt-v0"
    )
    head, _, name = dataset_id.rpartition("/")
    stem, dash_v, version = name.rpartition("-v")
    if not dash_v or not (version.isascii() and version.isdigit()):
        # checked first: Minari's own parser raises a bare TypeError for a missing version
        suggestion = (f"{head}/" if head else "") + (f"{stem}-v0" if dash_v else f"{name}-v0")
        try:
            parse_dataset_id(suggestion)
        except (ValueError, TypeError):
            raise ValueError(general) from None
        raise ValueError(
            f"invalid dataset id {dataset_id!r}: it needs a version suffix -v<number>, "
            f"e.g. {suggestion}"
        )
    try:
        parse_dataset_id(dataset_id)
    except (ValueError, TypeError):
        if head and len(head) < 2:  # Minari's namespace pattern needs two characters
            raise ValueError(
                f"invalid dataset id {dataset_id!r}: Minari needs a namespace of at least "
                "2 characters, e.g. pps/acrobot-cont/aqr-rrt-v0"
            ) from None
        raise ValueError(general) from None


def check_new_dataset_id(dataset_id: str, overwrite: bool = False) -> Path:
    """Validate ``dataset_id`` and refuse an existing one unless ``overwrite``.

    Args:
        dataset_id: Minari id.
        overwrite: Whether an existing dataset may be replaced.

    Returns:
        The dataset's directory.

    Raises:
        ValueError: For an id Minari would reject.
        TypeError: For an id that is not a ``str``.
        FileExistsError: If the dataset exists and ``overwrite`` is false.
    """
    validate_dataset_id(dataset_id)
    final = dataset_path(dataset_id)
    if dataset_exists(dataset_id) and not overwrite:
        raise FileExistsError(
            f"dataset {dataset_id!r} already exists at {final}; pass overwrite=True "
            "(CLI: --overwrite) or choose another id"
        )
    return final


def estimated_size(n_steps: int, n_episodes: int, bytes_per_step: int) -> int:
    """Bytes a dataset of ``n_steps`` transitions in ``n_episodes`` episodes takes on disk.

    Args:
        n_steps: Transitions.
        n_episodes: Episodes (each adds one observation row and HDF5 overhead).
        bytes_per_step: Bytes of one transition's arrays (observation, action,
            reward, flags, infos).
    """
    return (n_steps + n_episodes) * bytes_per_step + n_episodes * EPISODE_OVERHEAD_BYTES


def check_free_space(needed_bytes: int, root: Path | None = None) -> None:
    """Refuse to start a write that cannot fit (10 % margin).

    Raises:
        OSError: ``ENOSPC``, with a one-line message giving both sizes.
    """
    root = Path(root) if root is not None else dataset_path("")
    probe = root
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    free = shutil.disk_usage(probe).free
    if free < 1.1 * needed_bytes:
        raise OSError(
            errno.ENOSPC,
            f"not enough free space in {root}: the dataset needs about "
            f"{needed_bytes / 1e6:.1f} MB and {free / 1e6:.1f} MB are free; free some space "
            "or set MINARI_DATASETS_PATH to another disk",
        )


def _is_disk_full(exc: BaseException) -> bool:
    if isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG):
        return True
    text = str(exc)
    return "errno = 28" in text or "No space left" in text or "errno = 122" in text


def write_dataset(
    dataset_id: str,
    episodes: Iterable[Episode],
    *,
    env: gym.Env,
    algorithm_name: str,
    author: str,
    author_email: str,
    code_permalink: str,
    description: str,
    metadata: Mapping[str, Any] | None = None,
    overwrite: bool = False,
    expected_bytes: int | None = None,
) -> Any:
    """Write episodes as a Minari (HDF5) dataset, atomically, and return it loaded.

    Args:
        dataset_id: Minari id, e.g. ``"pps/acrobot-cont/aqr-rrt-v0"``.
        episodes: The episodes, in order.
        env: The env that produced them; its spec (for ``recover_environment``),
            observation and action spaces go into the metadata.
        algorithm_name: Minari's ``algorithm_name``.
        author: Minari's ``author``.
        author_email: Minari's ``author_email``.
        code_permalink: Minari's ``code_permalink``.
        description: Minari's ``description``.
        metadata: Further JSON-serialisable dataset metadata (config, seed, ...).
        overwrite: Replace an existing dataset with the same id.
        expected_bytes: Estimated size (:func:`estimated_size`); when given, a root
            with less free space is refused before anything is written.

    Returns:
        The written :class:`minari.MinariDataset`.

    Raises:
        FileExistsError: If the id exists and ``overwrite`` is false.
        OSError: ``ENOSPC`` if the disk is (or would be) full; nothing is left behind.
        ValueError: For an invalid id or an env without a spec.
    """
    import minari
    from minari.dataset.minari_dataset import parse_dataset_id
    from minari.dataset.minari_storage import MinariStorage
    from minari.namespace import create_namespace, list_local_namespaces

    final = check_new_dataset_id(dataset_id, overwrite)
    if env.spec is None:
        raise ValueError("write_dataset needs an env made by gymnasium.make (env.spec is None)")
    root = dataset_path("")
    remove_stale_staging(root)
    if expected_bytes is not None:
        check_free_space(expected_bytes, root)
    staging = root / f"{STAGING_PREFIX}{os.getpid()}-{uuid.uuid4().hex}"
    staging.mkdir(parents=True)
    try:
        storage = MinariStorage.new(
            staging / "data",
            observation_space=env.observation_space,
            action_space=env.action_space,
            env_spec=env.spec,
            data_format="hdf5",
        )
        total_steps, total_episodes = _write_episodes(staging / "data" / "main_data.hdf5", episodes)
        storage.update_metadata(
            {
                "dataset_id": dataset_id,
                "algorithm_name": algorithm_name,
                "author": {author},
                "author_email": {author_email},
                "code_permalink": code_permalink,
                "description": description,
                "minari_version": minari.__version__,
                "total_steps": total_steps,
                "total_episodes": total_episodes,
                **_json_ready(dict(metadata or {})),
            }
        )
        storage.update_metadata({"dataset_size": storage.get_size()})
        namespace = parse_dataset_id(dataset_id)[0]
        if namespace is not None and namespace not in list_local_namespaces():
            create_namespace(namespace)
        final.parent.mkdir(parents=True, exist_ok=True)
        if final.exists():  # overwrite: move the old one aside first, then swap
            trash = root / f"{STAGING_PREFIX}{os.getpid()}-old-{uuid.uuid4().hex}"
            os.rename(final, trash)
            os.rename(staging, final)
            shutil.rmtree(trash, ignore_errors=True)
        else:
            os.rename(staging, final)
    except BaseException as exc:
        shutil.rmtree(staging, ignore_errors=True)
        if _is_disk_full(exc):
            raise OSError(
                errno.ENOSPC,
                f"the disk of {root} filled up while the dataset was written; nothing was "
                "kept; free some space or set MINARI_DATASETS_PATH to another disk",
            ) from exc
        raise
    return minari.load_dataset(dataset_id)


class _LowLevelWriter:
    """Create datasets and attributes through h5py's low-level API.

    h5py's high-level ``create_dataset`` / ``attrs[...] =`` cost ~40-60 µs each in
    Python; a PPS episode needs seven datasets and eight attributes, so writing them
    through ``h5py.h5d`` / ``h5py.h5a`` with cached type and space objects is ~4x
    faster. The file is the same as with the high-level API.
    """

    def __init__(self) -> None:
        self._types: dict[np.dtype, Any] = {}
        self._spaces: dict[tuple[int, ...], Any] = {}

    def _type(self, dtype: np.dtype) -> Any:
        tid = self._types.get(dtype)
        if tid is None:
            tid = self._types[dtype] = h5py.h5t.py_create(dtype, logical=True)
        return tid

    def _space(self, shape: tuple[int, ...]) -> Any:
        sid = self._spaces.get(shape)
        if sid is None:
            sid = h5py.h5s.create(h5py.h5s.SCALAR) if shape == () else h5py.h5s.create_simple(shape)
            self._spaces[shape] = sid
        return sid

    def dataset(self, group: h5py.Group, name: str, data: NDArray[Any]) -> None:
        arr = np.ascontiguousarray(data)
        dset = h5py.h5d.create(
            group.id, name.encode(), self._type(arr.dtype), self._space(arr.shape)
        )
        dset.write(h5py.h5s.ALL, h5py.h5s.ALL, arr)

    def attribute(self, group: h5py.Group, name: str, value: Any) -> None:
        if isinstance(value, str):  # variable-length UTF-8, as h5py's high-level API writes
            group.attrs[name] = value
            return
        arr = np.array(value, order="C")  # (not ascontiguousarray: it makes scalars 1-D)
        attr = h5py.h5a.create(
            group.id, name.encode(), self._type(arr.dtype), self._space(arr.shape)
        )
        attr.write(arr)


def remove_stale_staging(root: Path) -> list[Path]:
    """Delete staging directories left by writers that died (e.g. ``kill -9``).

    A staging directory is named after the writing process's pid; it is stale when no
    process with that pid runs. Directories of live writers are left alone.

    Returns:
        The directories removed.
    """
    removed = []
    for path in Path(root).glob(f"{STAGING_PREFIX}*"):
        pid_text = path.name[len(STAGING_PREFIX) :].split("-", 1)[0]
        if not pid_text.isdigit() or not path.is_dir():
            continue
        try:
            os.kill(int(pid_text), 0)
        except ProcessLookupError:
            shutil.rmtree(path, ignore_errors=True)
            removed.append(path)
        except PermissionError:  # a live process of another user
            continue
    return removed


def _write_episodes(path: Path, episodes: Iterable[Episode]) -> tuple[int, int]:
    """Write Minari's HDF5 episode layout; returns ``(total_steps, total_episodes)``."""
    total_steps = 0
    count = 0
    low = _LowLevelWriter()
    # The file is built in memory (HDF5's core driver, no backing store) and written
    # out with plain Python I/O at the end: a full disk then is a clean ``OSError``
    # from ``write``, where libhdf5 writing to a full disk can crash h5py (segfault
    # while freeing its objects) instead of raising.
    with h5py.File(
        path.name,
        "w",
        driver="core",
        backing_store=False,
        track_order=True,
        libver="latest",
    ) as f:
        for i, ep in enumerate(episodes):
            group = f.create_group(f"episode_{i}")
            low.attribute(group, "id", np.int64(i))
            low.attribute(group, "total_steps", np.int64(ep.total_steps))
            for key, value in ep.metadata.items():
                low.attribute(group, key, value)
            low.dataset(group, "observations", ep.observations)
            low.dataset(group, "actions", ep.actions)
            low.dataset(group, "rewards", ep.rewards)
            low.dataset(group, "terminations", ep.terminations)
            low.dataset(group, "truncations", ep.truncations)
            infos = group.create_group("infos")
            for key, value in ep.infos.items():
                low.dataset(infos, key, value)
            total_steps += ep.total_steps
            count = i + 1
        f.flush()
        image = f.id.get_file_image()
    if count:
        with open(path, "wb") as out:
            out.write(image)
            out.flush()
            os.fsync(out.fileno())
    if count == 0:
        raise ValueError("no episodes to write")
    return total_steps, count


def _json_ready(value: Any) -> Any:
    """Make NumPy scalars/arrays and tuples JSON-serialisable (sets are left for Minari)."""
    if isinstance(value, dict):
        return {str(k): _json_ready(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_ready(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    json.dumps(value)  # raises TypeError early, naming the offending type
    return value
