"""Check a Minari dataset made by pps-explore: structure, and every transition replayed.

Replaying a transition means ``set_state(infos["state"][t])`` then ``step(actions[t])``
on the dataset's own recovered env, reset once with the run's seed and seen through
:func:`~pps_explore.adapters.as_linearizable` (the env itself for the paper envs, the
adapter for MuJoCo envs); the result must give back ``observations[t + 1]``,
``rewards[t]``, ``terminations[t]`` and ``infos["state"][t + 1]``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pps_explore.adapters import as_linearizable


@dataclass
class ValidationReport:
    """What :func:`validate_dataset` found.

    Attributes:
        episodes: Episodes checked.
        transitions: Transitions replayed.
        problems: One line per problem found (empty when the dataset is valid).
    """

    episodes: int = 0
    transitions: int = 0
    problems: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Whether no problem was found."""
        return not self.problems


def validate_dataset(dataset: Any, *, max_problems: int = 20) -> ValidationReport:
    """Check the Minari structure and replay every stored transition exactly.

    Args:
        dataset: A :class:`minari.MinariDataset` written by pps-explore (episodes
            with ``infos["state"]``).
        max_problems: Stop collecting after this many problems.

    Returns:
        The report.
    """
    report = ValidationReport()
    recovered = dataset.recover_environment()
    seed = (dataset.storage.metadata or {}).get("seed")
    # the run's reset puts task parameters the state leaves out (Reacher's goal) in place
    recovered.reset(seed=None if seed is None else int(seed))
    env = as_linearizable(recovered)

    def problem(text: str) -> bool:
        report.problems.append(text)
        return len(report.problems) >= max_problems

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
            if not np.array_equal(np.asarray(obs), ep.observations[t + 1]):
                gap = np.abs(np.asarray(obs, dtype=float) - ep.observations[t + 1]).max()
                diffs.append(f"observation differs by {gap:.3g}")
            if not np.array_equal(env.get_state(), states[t + 1]):
                diffs.append("state differs")
            if reward != ep.rewards[t]:
                diffs.append(f"reward {reward!r} != stored {ep.rewards[t]!r}")
            if bool(terminated) != bool(ep.terminations[t]):
                diffs.append(f"terminated {bool(terminated)} != stored {bool(ep.terminations[t])}")
            if diffs and problem(f"{where} step {t}: " + "; ".join(diffs)):
                return report
    if steps != dataset.total_steps:
        problem(f"metadata says {dataset.total_steps} steps, the episodes hold {steps}")
    if report.episodes != dataset.total_episodes:
        problem(f"metadata says {dataset.total_episodes} episodes, found {report.episodes}")
    return report
