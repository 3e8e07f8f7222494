"""Where the cells run: local worker processes, or Ray tasks on an existing cluster."""

from __future__ import annotations

import contextlib
import logging
import os
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from baselines.cli_common import one_line
from baselines.env_vars import env_vars_set
from baselines.grid.cells import Cell
from baselines.grid.presets import Preset
from baselines.grid.workers import THREAD_VARS, init_worker, ray_cell, run_cell

__all__ = ["LocalExecutor", "REPO_ROOT", "RayExecutor"]

REPO_ROOT = Path(__file__).resolve().parents[2]
"""The repository: on the Ray workers' ``PYTHONPATH``, so that they import ``baselines``."""


# --------------------------------------------------------------------------- executors


def _single_thread_env() -> contextlib.AbstractContextManager[None]:
    """Thread variables set to 1 while worker processes are spawned (they inherit them)."""
    return env_vars_set(dict.fromkeys(THREAD_VARS, "1"))


class LocalExecutor:
    """Cells in a spawn-context ``ProcessPoolExecutor``, each worker set up by ``init_worker``.

    A pool whose worker died (``BrokenProcessPool``) fails the cells it was running and
    is replaced for the rest.

    Args:
        workers: Worker processes.
    """

    description = "local processes"
    description_one = "local process"
    local = True  # its cells run on this machine (the stage line's own-host estimate)

    def __init__(self, workers: int, speed: float = 1.0, speed_given: bool = False) -> None:
        """Remember the size; the pool starts with the first cell.

        ``speed`` scales the estimates of the cells it runs
        (:func:`~baselines.grid.estimates.machine_speed`, or ``--machine-speed`` where
        ``speed_given``).
        """
        self.workers = workers
        self.speed = speed
        self.speed_given = speed_given
        self._pool: Any = None
        self._pool_of: dict[Any, Any] = {}

    def _ensure_pool(self) -> Any:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        if self._pool is None:
            with _single_thread_env():
                self._pool = ProcessPoolExecutor(
                    max_workers=self.workers,
                    mp_context=multiprocessing.get_context("spawn"),
                    initializer=init_worker,
                )
        return self._pool

    def submit(self, preset: Preset, cell: Cell, out: Path) -> Any:
        """Start ``cell``; returns its future."""
        with _single_thread_env():  # the pool spawns its processes on submit
            pool = self._ensure_pool()
            future = pool.submit(run_cell, preset, cell, str(out))
        self._pool_of[future] = pool
        return future

    def wait(
        self, handles: Sequence[Any], timeout: float | None = None
    ) -> list[tuple[Any, Any, BaseException | None]]:
        """Block until one or more cells finished: ``(handle, result, error)`` each.

        ``timeout``: return after this many seconds even if none finished (``[]``).
        """
        from concurrent.futures import FIRST_COMPLETED
        from concurrent.futures import wait as wait_futures
        from concurrent.futures.process import BrokenProcessPool

        done, _ = wait_futures(handles, timeout=timeout, return_when=FIRST_COMPLETED)
        finished = []
        for fut in done:
            pool = self._pool_of.pop(fut, None)
            exc = fut.exception()
            if isinstance(exc, BrokenProcessPool):
                if pool is not None and pool is self._pool:  # the next submit starts a new one
                    # its manager thread is ending (it failed the futures); joined, as in close
                    pool.shutdown(wait=True, cancel_futures=True)
                    self._pool = None
                exc = RuntimeError("a worker process died (killed or out of memory?)")
            finished.append((fut, None if exc else fut.result(), exc))
        return finished

    def close(self, cancel: bool = False) -> None:
        """Shut the pool down.

        ``cancel`` (an interrupt): drop the cells not started yet and terminate the
        workers of the running ones, which would otherwise go on without the driver and
        its cell locks, and race a rerun that runs the same cells.

        Either way the pool's manager thread is joined before this returns. One left
        running after ``shutdown(wait=False)`` can close its wake-up pipe while the
        interpreter's exit hook writes to it (CPython 3.11; later releases lock the pipe,
        python/cpython#125451), and the grid's last line became ``OSError: [Errno 9] Bad
        file descriptor`` instead of its interrupt message, now and then. With the workers
        gone the thread sees a broken pool and ends at once.
        """
        if self._pool is None:
            return
        if cancel:
            terminate = getattr(self._pool, "terminate_workers", None)  # Python >= 3.14
            if terminate is not None:
                terminate()
            else:
                processes = list((getattr(self._pool, "_processes", None) or {}).values())
                for process in processes:
                    process.terminate()
                for process in processes:
                    process.join(timeout=30)
                for process in processes:  # a worker that ignored SIGTERM
                    if process.is_alive():
                        process.kill()
                        process.join()
        self._pool.shutdown(wait=True, cancel_futures=cancel)
        self._pool = None


def _probe(address: str | None) -> None:
    """Fail fast for a ``HOST:PORT`` that nothing listens on (``ray.init`` retries for minutes).

    Raises:
        RuntimeError: If a TCP connection to the address fails within 5 s.
    """
    import socket

    match = re.fullmatch(r"\[?([^\]/]+?)\]?:(\d+)", address or "")
    if match is None:  # "auto", "ray://...", a bare host: left to Ray
        return
    try:
        socket.create_connection((match[1], int(match[2])), timeout=5).close()
    except OSError as exc:
        raise RuntimeError(
            f"cannot connect to Ray at {address}: {exc.strerror or exc} "
            "(is the cluster running? `ray status` shows its address)"
        ) from None


class RayExecutor:
    """Cells as Ray tasks (one CPU each) on an existing cluster.

    Args:
        address: ``ray.init(address=...)``: ``auto``, ``HOST:PORT`` or ``ray://...``.
        workers: Cells in flight at once; ``None``: the cluster's CPUs.

    Raises:
        RuntimeError: If Ray is not installed or the cluster cannot be reached.
    """

    description = "Ray tasks"
    description_one = "Ray task"
    local = False  # a cluster's nodes need not be machines like this one

    def __init__(
        self, address: str | None, workers: int | None, speed: float | None = None
    ) -> None:
        """Connect to the cluster.

        ``speed``: the cluster machines' speed from ``--machine-speed``; ``None`` (the
        driver cannot measure them) keeps the reference machine's rates.
        """
        self.speed = speed
        self.speed_given = speed is not None
        try:
            import ray
        except ImportError:
            raise RuntimeError(
                "the ray executor needs Ray: pip install -e '.[ray]' (or pip install ray)"
            ) from None
        self.ray = ray
        env_vars = dict.fromkeys(THREAD_VARS, "1")
        env_vars["PYTHONPATH"] = os.pathsep.join(
            p for p in (str(REPO_ROOT), os.environ.get("PYTHONPATH", "")) if p
        )
        minari_root = os.environ.get("MINARI_DATASETS_PATH")
        if minari_root:
            env_vars["MINARI_DATASETS_PATH"] = str(Path(minari_root).resolve())
        _probe(address)
        try:
            ray.init(
                address=address or "auto",
                runtime_env={"env_vars": env_vars},
                log_to_driver=False,  # workers' output stays in Ray's logs; errors come back
                logging_level=logging.WARNING,
            )
        except Exception as exc:
            raise RuntimeError(
                f"cannot connect to Ray at {address or 'auto'}: {one_line(exc)}"
            ) from None
        cpus = int(ray.cluster_resources().get("CPU", 1))
        self.workers = workers or max(1, cpus)
        self._task = ray.remote(num_cpus=1, max_retries=1)(ray_cell)
        self._running: set[Any] = set()

    def submit(self, preset: Preset, cell: Cell, out: Path) -> Any:
        """Start ``cell``; returns its object ref."""
        ref = self._task.remote(preset, cell, str(out))
        self._running.add(ref)
        return ref

    def wait(
        self, handles: Sequence[Any], timeout: float | None = None
    ) -> list[tuple[Any, Any, BaseException | None]]:
        """Block until one cell finished: ``[(handle, result, error)]``.

        ``timeout``: return after this many seconds even if none finished (``[]``).
        """
        done, _ = self.ray.wait(list(handles), num_returns=1, timeout=timeout)
        finished = []
        for ref in done:
            self._running.discard(ref)
            try:
                finished.append((ref, self.ray.get(ref), None))
            except Exception as exc:
                finished.append((ref, None, exc))
        return finished

    def close(self, cancel: bool = False) -> None:
        """Disconnect (the cluster keeps running); ``cancel``: cancel the running cells."""
        if cancel:
            for ref in self._running:
                with contextlib.suppress(Exception):
                    self.ray.cancel(ref)
        self.ray.shutdown()
