"""Sensitivity sweeps of the Table II protocol over plant and controller parameters.

    python experiments/sweep.py --study progress_mismatch --targets 5 --regulation-s 10 --return-s 0 --workers 2 --out results/sweep-progress_mismatch
    python experiments/sweep.py --study unmodelled_twist --targets 5 --regulation-s 15 --return-s 0 --workers 2 --out results/sweep-unmodelled_twist
    python experiments/sweep.py --study unmodelled_twist --design lhs --samples 16 --scheduler tcp://host:8786
    python experiments/sweep.py --quick --out results/sweep_quick

The same command as ``qpsoft sweep`` (same options); the machinery is qpsoft.experiments.sweep.
"""

import sys

from qpsoft.experiments.cli_args import run_command
from qpsoft.experiments.sweep import COMMAND

if __name__ == "__main__":
    raise SystemExit(run_command(COMMAND, sys.argv[1:]))
