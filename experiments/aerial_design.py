"""Delta design optimization of seed 001 (Sec. IV-B.1): the shortest links whose workspace holds a
0.2 m cube, by an evolutionary optimizer (differential evolution).

    python experiments/aerial_design.py --out results/aerial_design
    python experiments/aerial_design.py --quick --out results/aerial_design_quick

A thin wrapper; the machinery is qpsoft.experiments.aerial_design.
"""

import sys

from qpsoft.experiments.aerial_design import COMMAND
from qpsoft.experiments.cli_args import run_command

if __name__ == "__main__":
    raise SystemExit(run_command(COMMAND, sys.argv[1:]))
