#!/usr/bin/env python3
"""Trajectory evaluation of vins: ATE (SE(3), Sim(3), position+yaw) and RPE against ground truth.

Usage: vins_evaluate.py --gt <file|folder> --est <file> [--out <dir>] [--align se3|sim3|posyaw|all]
                        [--rpe-deltas 1,5,10] [--max-diff 0.01] [--time-unit auto|s|ns] [--no-plots]

Run it with the project's venv (build/venv/bin/python, which holds evo). See vins_eval/ for the
implementation and vins_eval/report.py for the keys of report.json.
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from vins_eval.cli import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
