"""EE chirp of seed 001 (Sec. V-C.2, Fig. 9): 0.5 -> 2 Hz, 0.1 m along x then z; base acceleration
without and with coupling compensation (filtered measurements, planned accelerations).

    python experiments/aerial_chirp.py --out results/aerial_chirp
    python experiments/aerial_chirp.py --quick --out results/aerial_chirp_quick

A thin wrapper; the machinery is qpsoft.experiments.aerial_chirp.
"""

import sys

from qpsoft.experiments.aerial_chirp import COMMAND
from qpsoft.experiments.cli_args import run_command

if __name__ == "__main__":
    raise SystemExit(run_command(COMMAND, sys.argv[1:]))
