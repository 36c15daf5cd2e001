"""Cube trajectory of seed 001 (Sec. V-B.2, Fig. 6-7): 0.1 m edges at 1 s and 0.5 s per edge, fixed vs
active arm, norm RMSE beside the paper's.

    python experiments/aerial_cube.py --out results/aerial_cube
    python experiments/aerial_cube.py --quick --out results/aerial_cube_quick

A thin wrapper; the machinery is qpsoft.experiments.aerial_cube.
"""

import sys

from qpsoft.experiments.aerial_cube import COMMAND
from qpsoft.experiments.cli_args import run_command

if __name__ == "__main__":
    raise SystemExit(run_command(COMMAND, sys.argv[1:]))
