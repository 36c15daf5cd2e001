"""Reproduce Table II of seed 000 (6-DoF pose regulation, four control configurations).

    python experiments/table2.py --targets 30 --out results/table2
    python experiments/table2.py --quick --out results/table2_quick
    python experiments/table2.py --algorithm paper --targets 30 --out results/table2_paper

The same command as ``qpsoft table2`` (same options); the machinery is qpsoft.experiments.table2.
"""

import sys

from qpsoft.experiments.cli_args import run_command
from qpsoft.experiments.table2 import COMMAND

if __name__ == "__main__":
    raise SystemExit(run_command(COMMAND, sys.argv[1:]))
