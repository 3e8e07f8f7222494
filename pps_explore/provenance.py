"""Where a dataset was made, and by which code.

The Acrobot's PPS datasets depend on the kind of CPU that made them (JAX compiles the
dynamics for the CPU it runs on, PIQP loads its AVX2 or AVX-512 build; see
docs/getting-started.md), so every dataset records the machine next to its config:
``dataset.storage.metadata["machine"]``. The grid's ``run.json`` records the same.
Next to it, ``pps_source`` (:func:`source_info`) names the git commit of the code.
"""

from __future__ import annotations

import os
import platform
import subprocess
from collections.abc import Mapping
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

__all__ = [
    "NUMERICAL_PACKAGES",
    "PLANNING_FIELDS",
    "PLANNING_PACKAGES",
    "REPLAY_FIELDS",
    "REPLAY_PACKAGES",
    "SOURCE_PATHS",
    "cpu_info",
    "host_info",
    "machine_differences",
    "machine_info",
    "package_versions",
    "piqp_build",
    "piqp_module",
    "source_info",
]

#: The packages whose versions :func:`machine_info` records: those that compute what a
#: dataset holds (the planner's dynamics, QP, coverage, storage).
NUMERICAL_PACKAGES = ("jax", "jaxlib", "piqp", "numpy", "gymnasium", "minari", "mujoco")

#: What an env step's last bits depend on: the fields of :func:`machine_info` and the
#: packages that must agree for a replay to give back a dataset's transitions bit for
#: bit (``platform``, ``cpu_count`` and PIQP, which only the planner uses, need not).
REPLAY_FIELDS = ("machine", "cpu_model", "cpu_vector_flags", "xla_flags")
REPLAY_PACKAGES = ("jax", "jaxlib", "numpy", "gymnasium", "mujoco")

#: What exploring depends on besides: the planner's QP solver, PIQP, and its build.
PLANNING_FIELDS = (*REPLAY_FIELDS, "piqp_build")
PLANNING_PACKAGES = (*REPLAY_PACKAGES, "piqp")

#: The paths of a source checkout whose changes :func:`source_info` reports: the code
#: that makes datasets and results (``baselines/results/`` is what it makes, not code).
SOURCE_PATHS = ("pps_explore", "baselines", "pyproject.toml", "requirements")
_SOURCE_EXCLUDED = ":(exclude)baselines/results"

MISSING = "not installed"
"""What :func:`package_versions` (and :func:`piqp_build`) say of a missing package."""


def cpu_info(cpuinfo: str | os.PathLike[str] = "/proc/cpuinfo") -> dict[str, Any]:
    """The CPU's model name and vector instruction sets, from Linux's ``/proc/cpuinfo``.

    Args:
        cpuinfo: The file to read (a test passes its own).

    Returns:
        ``{"cpu_model": str, "cpu_vector_flags": [sorted avx*, fma, sse4* flags]}``,
        or ``{}`` where the file cannot be read (not Linux).
    """
    try:
        lines = Path(cpuinfo).read_text().splitlines()
    except OSError:
        return {}
    fields: dict[str, str] = {}
    for line in lines:
        key, _, value = line.partition(":")
        fields.setdefault(key.strip(), value.strip())
    flags = set(fields.get("flags", "").split())
    vector = sorted(f for f in flags if f.startswith(("avx", "sse4")) or f == "fma")
    return {"cpu_model": fields.get("model name", ""), "cpu_vector_flags": vector}


def piqp_build() -> str:
    """Which of PIQP's builds ``import piqp`` loads on this CPU.

    PIQP ships ``piqp_python_avx512``, ``piqp_python_avx2`` and a generic build and
    picks the first the CPU supports (``piqp/__init__.py``), by the same test as here.

    Returns:
        ``"avx512"``, ``"avx2"``, ``"generic"``, or ``"not installed"``.
    """
    try:
        from piqp import instruction_set
    except ImportError:
        return MISSING
    if instruction_set.avx512f:
        return "avx512"
    if instruction_set.avx2:
        return "avx2"
    return "generic"


def piqp_module(build: str) -> str:
    """The module that is PIQP's ``build`` (a :func:`piqp_build` name).

    For example ``piqp.piqp_python_avx2`` for ``"avx2"`` and ``piqp.piqp_python`` for
    ``"generic"``.
    """
    return "piqp.piqp_python" if build == "generic" else f"piqp.piqp_python_{build}"


def package_versions(packages: tuple[str, ...] = NUMERICAL_PACKAGES) -> dict[str, str]:
    """``{package: installed version}``, ``"not installed"`` for those missing."""
    found = {}
    for pkg in packages:
        try:
            found[pkg] = version(pkg)
        except PackageNotFoundError:
            found[pkg] = MISSING
    return found


def machine_info() -> dict[str, Any]:
    """The machine a dataset is made on, JSON-ready.

    Returns:
        ``platform``, ``machine``, ``python``, the CPU fields of :func:`host_info`
        (``cpu_model`` and ``cpu_vector_flags``, absent off Linux, and ``cpu_count``),
        ``piqp_build`` (:func:`piqp_build`), ``xla_flags`` (the ``XLA_FLAGS`` environment variable,
        which can change JAX's code; ``""`` when unset) and ``packages``
        (:func:`package_versions`).
    """
    return {
        "platform": platform.platform(),
        "machine": platform.machine(),
        "python": platform.python_version(),
        **host_info(),
        "piqp_build": piqp_build(),
        "xla_flags": os.environ.get("XLA_FLAGS", ""),
        "packages": package_versions(),
    }


def host_info() -> dict[str, Any]:
    """The kind of machine a run's wall time was measured on, JSON-ready.

    A run's time depends on the CPU, not on the package versions that :func:`machine_info`
    also records; the paper grid's cell records carry this, so that the cells of one kind
    of machine can be told apart from those of another (``--describe``'s pace lines).

    Returns:
        ``cpu_model`` and ``cpu_vector_flags`` (:func:`cpu_info`; absent off Linux) and
        ``cpu_count``.
    """
    return {**cpu_info(), "cpu_count": os.cpu_count()}


def machine_differences(
    recorded: Mapping[str, Any] | None,
    current: Mapping[str, Any] | None = None,
    *,
    planning: bool = False,
) -> list[str] | None:
    """How the machine a dataset (or checkpoint) was made on differs from this one.

    Args:
        recorded: The dataset's ``metadata["machine"]`` or a checkpoint's (``None``
            for those made before pps-explore recorded it).
        current: The machine to compare with; this one (:func:`machine_info`) if
            ``None``.
        planning: Compare what exploring depends on (:data:`PLANNING_FIELDS`,
            :data:`PLANNING_PACKAGES`) rather than what replaying a step does
            (:data:`REPLAY_FIELDS`, :data:`REPLAY_PACKAGES`).

    Returns:
        ``None`` when there is no record; otherwise one short line per field and
        package that differs, a package not installed on one side excepted (``[]``:
        the same kind of machine, where a replay, or a resumed exploration, is bit
        for bit what it would have been there).
    """
    if not isinstance(recorded, Mapping):
        return None
    here = machine_info() if current is None else current
    fields, packages = (
        (PLANNING_FIELDS, PLANNING_PACKAGES) if planning else (REPLAY_FIELDS, REPLAY_PACKAGES)
    )
    found = []
    for key in fields:
        theirs, ours = recorded.get(key), here.get(key)
        if theirs != ours:
            found.append(f"{key} {_show(theirs)} (here {_show(ours)})")
    their_pkgs = recorded.get("packages") or {}
    our_pkgs = here.get("packages") or {}
    for pkg in packages:
        theirs, ours = their_pkgs.get(pkg, MISSING), our_pkgs.get(pkg, MISSING)
        # a package missing on one side took no part there (MuJoCo for a paper env)
        if MISSING not in (theirs, ours) and theirs != ours:
            found.append(f"{pkg} {theirs} (here {ours})")
    return found


def _show(value: Any) -> str:
    if isinstance(value, list):
        return " ".join(map(str, value)) or "none"
    return repr(value)


def _git(root: Path, *args: str) -> str | None:
    """``git -C root args`` 's stdout, ``None`` where git is missing or fails."""
    try:
        done = subprocess.run(
            ["git", "-C", str(root), *args], capture_output=True, text=True, timeout=30
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout if done.returncode == 0 else None


def source_info(root: str | os.PathLike[str] | None = None) -> dict[str, Any]:
    """The source checkout the running code comes from: its git commit and changes.

    ``pps_version`` alone does not say which code made a dataset or a curve while the
    package is developed (it stays ``0.1.0.dev0`` across commits); this does, for a
    source checkout (an editable install, or a git worktree the code runs from).

    Args:
        root: The checkout; default the directory above the imported ``pps_explore``
            package (which is where its code was read from).

    Returns:
        ``{"commit": sha, "modified": [paths]}``: the checked-out commit and the paths
        under :data:`SOURCE_PATHS` that differ from it (``git status --porcelain``:
        changed, staged, deleted or new, ``baselines/results/`` left out; ``[]`` when
        the code is the commit's). ``{"commit": None, "modified": None}`` when the
        package is not in a git checkout of its own (installed from a wheel: then
        ``pps_version`` identifies it) or git is not installed.
    """
    top = Path(root) if root is not None else Path(__file__).resolve().parent.parent
    unknown: dict[str, Any] = {"commit": None, "modified": None}
    toplevel = _git(top, "rev-parse", "--show-toplevel")
    if toplevel is None or Path(toplevel.strip()).resolve() != top.resolve():
        return unknown  # not a checkout, or the package sits inside another repository
    commit = _git(top, "rev-parse", "HEAD")
    status = _git(
        top,
        "status",
        "--porcelain",
        "--untracked-files=all",
        "--",
        *SOURCE_PATHS,
        _SOURCE_EXCLUDED,
    )
    if commit is None or status is None:
        return unknown
    modified = sorted({line[3:].split(" -> ")[-1] for line in status.splitlines() if line})
    return {"commit": commit.strip(), "modified": modified}
