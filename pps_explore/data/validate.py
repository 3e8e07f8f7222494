"""Check a Minari dataset made by pps-explore: structure, and every transition replayed.

Replaying a transition means ``set_state(infos["state"][t])`` then ``step(actions[t])``
on the dataset's own recovered env, reset once with the run's seed and seen through
:func:`~pps_explore.adapters.as_linearizable` (the env itself for the paper envs, the
adapter for MuJoCo envs); the result must give back ``observations[t + 1]``,
``rewards[t]``, ``terminations[t]`` and ``infos["state"][t + 1]``.

Bit for bit on the kind of machine that made the dataset; elsewhere the last bits of a
step may differ (JAX compiles the dynamics for the CPU it runs on), so a dataset made
on another CPU or numerical stack, or one that does not say where it was made, is
checked to within :data:`OTHER_MACHINE_TOLERANCE` unless told otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pps_explore.adapters import as_linearizable
from pps_explore.provenance import machine_differences

OTHER_MACHINE_TOLERANCE = 1e-9
"""Relative and absolute tolerance of a replay on another kind of machine.

One env step on another CPU differs from the stored one by about 1e-16 (last bits, not
compounded: every replayed step starts from the stored state); a wrong action, state
or env differs by many orders of magnitude more.
"""


@dataclass
class ValidationReport:
    """What :func:`validate_dataset` found.

    Attributes:
        episodes: Episodes checked.
        transitions: Transitions replayed.
        problems: One line per problem found (empty when the dataset is valid).
        tolerance: The tolerance the replay was checked to (0: bit for bit).
        largest_difference: The largest absolute difference between a replayed and a
            stored observation, state or reward.
        machine_differences: How the machine the dataset was made on differs from
            this one (:func:`~pps_explore.provenance.machine_differences`; ``None``:
            the dataset does not say).
    """

    episodes: int = 0
    transitions: int = 0
    problems: list[str] = field(default_factory=list)
    tolerance: float = 0.0
    largest_difference: float = 0.0
    machine_differences: list[str] | None = None

    @property
    def ok(self) -> bool:
        """Whether no problem was found."""
        return not self.problems


def validate_dataset(
    dataset: Any, *, tolerance: float | None = None, max_problems: int = 20
) -> ValidationReport:
    """Check the Minari structure and replay every stored transition.

    Args:
        dataset: A :class:`minari.MinariDataset` written by pps-explore (episodes
            with ``infos["state"]``).
        tolerance: Relative and absolute tolerance of the observations, states and
            rewards; ``0`` insists on bit-for-bit equality. ``None``: ``0`` where the
            dataset's ``metadata["machine"]`` is this kind of machine,
            :data:`OTHER_MACHINE_TOLERANCE` where it is another or not recorded.
        max_problems: Stop collecting after this many problems.

    Returns:
        The report.

    Raises:
        ValueError: A negative or non-finite ``tolerance``.
    """
    if tolerance is not None and not (np.isfinite(tolerance) and tolerance >= 0):
        raise ValueError(f"tolerance must be a finite number >= 0, got {tolerance!r}")
    metadata = dataset.storage.metadata or {}
    differences = machine_differences(metadata.get("machine"))
    if tolerance is None:
        tolerance = 0.0 if differences == [] else OTHER_MACHINE_TOLERANCE
    report = ValidationReport(tolerance=float(tolerance), machine_differences=differences)
    recovered = dataset.recover_environment()
    seed = metadata.get("seed")
    # the run's reset puts task parameters the state leaves out (Reacher's goal) in place
    recovered.reset(seed=None if seed is None else int(seed))
    env = as_linearizable(recovered)

    def problem(text: str) -> bool:
        report.problems.append(text)
        return len(report.problems) >= max_problems

    def mismatch(replayed: Any, stored: Any) -> str | None:
        """``None`` within the tolerance, else how the values differ (``"by 1e-06"``)."""
        a, b = np.asarray(replayed), np.asarray(stored)
        if a.shape != b.shape:
            return f"in shape, {a.shape} != stored {b.shape}"
        if np.array_equal(a, b):
            return None
        gap = float(np.abs(a.astype(float) - b.astype(float)).max())
        report.largest_difference = max(report.largest_difference, gap)
        if tolerance and np.allclose(a, b, rtol=tolerance, atol=tolerance):
            return None
        return f"by {gap:.3g}"

    steps = 0
    for ep in dataset.iterate_episodes():
        report.episodes += 1
        t_len = len(ep.actions)
        steps += t_len
        where = f"episode {ep.id}"
        infos = ep.infos or {}
        if "state" not in infos:
            if problem(f"{where}: no infos['state'], so it cannot be replayed"):
                break
            continue
        states = np.asarray(infos["state"])
        shapes_ok = (
            len(ep.observations) == t_len + 1
            and len(states) == t_len + 1
            and len(ep.rewards) == t_len
            and len(ep.terminations) == t_len
            and len(ep.truncations) == t_len
        )
        if not shapes_ok:
            if problem(f"{where}: arrays do not have T + 1 observations/states and T steps"):
                break
            continue
        flags = np.asarray(ep.terminations) | np.asarray(ep.truncations)
        if t_len and (flags[:-1].any() or not flags[-1]):
            if problem(f"{where}: termination/truncation flags are not set on the last step only"):
                break
        for t in range(t_len):
            env.set_state(states[t])
            obs, reward, terminated, _, _ = env.step(ep.actions[t])
            report.transitions += 1
            diffs = []
            if how := mismatch(obs, ep.observations[t + 1]):
                diffs.append(f"observation differs {how}")
            if how := mismatch(env.get_state(), states[t + 1]):
                diffs.append(f"state differs {how}")
            if mismatch(reward, ep.rewards[t]):
                diffs.append(f"reward {float(reward)!r} != stored {float(ep.rewards[t])!r}")
            if bool(terminated) != bool(ep.terminations[t]):
                diffs.append(f"terminated {bool(terminated)} != stored {bool(ep.terminations[t])}")
            if diffs and problem(f"{where} step {t}: " + "; ".join(diffs)):
                return report
    if steps != dataset.total_steps:
        problem(f"metadata says {dataset.total_steps} steps, the episodes hold {steps}")
    if report.episodes != dataset.total_episodes:
        problem(f"metadata says {dataset.total_episodes} episodes, found {report.episodes}")
    return report
