"""Disturbance rejection of seed 001 (Sec. V-B.1, Fig. 4-5): pitching arc to 45 deg, fixed EE point,
10 N push on the base along x of F_W; fixed vs active arm.

    python experiments/aerial_disturbance.py --out results/aerial_disturbance
    python experiments/aerial_disturbance.py --quick --out results/aerial_disturbance_quick

A thin wrapper; the machinery is qpsoft.experiments.aerial_disturbance.
"""

import sys

from qpsoft.experiments.aerial_disturbance import COMMAND
from qpsoft.experiments.cli_args import run_command

if __name__ == "__main__":
    raise SystemExit(run_command(COMMAND, sys.argv[1:]))
