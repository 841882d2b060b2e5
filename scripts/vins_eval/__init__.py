"""Trajectory evaluation for vins: readers, association, ATE/RPE, report, plots.

Modules:
  readers   -- trajectory files (VINS csv, EuRoC ASL csv, TUM, an ASL folder) -> Trajectory
  quat      -- w-first quaternions to and from SciPy's Rotation (without SciPy 1.14's scalar_first)
  evaluate  -- association, SE(3)/Sim(3)/position+yaw alignment, ATE and RPE (evo based)
  report    -- the stdout table and report.json
  plots     -- trajectory_top.png and ate_over_time.png (matplotlib, imported lazily)
  cli       -- the `vins_evaluate.py` command line

Only `readers` is free of third-party imports beyond numpy; evo is imported by `evaluate`,
matplotlib only by `plots`, so `--help` and the readers stay fast.
"""


class EvalError(Exception):
    """A user-facing problem; the command prints ``str(err)`` on one line and exits non-zero.

    The message starts with the file it concerns (when there is one).
    """
