"""The paper's experiment grid behind ``python -m baselines.reproduce``, in parts.

- :mod:`baselines.grid.presets`: the envs, collectors, the paper's Table 1 and the
  presets (:class:`~baselines.grid.presets.Preset`).
- :mod:`baselines.grid.cells`: the cells of a preset and where each writes its files.
- :mod:`baselines.grid.estimates`: what the cells cost, at the measured rates scaled by
  this machine's speed; ``--describe``'s text.
- :mod:`baselines.grid.workers`: one cell in a worker process (collect, or train offline).
- :mod:`baselines.grid.executors`: local processes or Ray tasks that run the cells.
- :mod:`baselines.grid.stages`: the collect and offline stages: cell locks, longest
  first, progress lines, failures.
- :mod:`baselines.grid.outputs`: ``coverage``/``returns`` tables and the figures, from
  the cell files.

The command, its options and its documentation are :mod:`baselines.reproduce`.
"""
