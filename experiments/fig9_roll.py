"""Reproduce Fig. 9 of seed 000: a time-indexed 180° tool roll with the other five DoFs regulated.

    python experiments/fig9_roll.py --out results/fig9
    python experiments/fig9_roll.py --quick --out results/fig9_quick
    python experiments/fig9_roll.py --algorithm paper --out results/fig9_paper

Writes trace.csv, fig9.json, fig9.md (our numbers beside the paper's) and fig9.png.
The machinery is qpsoft.experiments.fig9_roll.
"""

import sys

from qpsoft.experiments.cli_args import run_command
from qpsoft.experiments.fig9_roll import COMMAND

if __name__ == "__main__":
    raise SystemExit(run_command(COMMAND, sys.argv[1:]))
