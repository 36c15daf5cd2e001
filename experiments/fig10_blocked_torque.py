"""Reproduce Fig. 10 of seed 000: blocked-output roll torque with the end effector locked.

    python experiments/fig10_blocked_torque.py --out results/fig10      # (a) 4 postures, (b) 5 + 5 trials
    python experiments/fig10_blocked_torque.py --quick --out results/fig10_quick
    python experiments/fig10_blocked_torque.py --algorithm paper --out results/fig10_paper
    python experiments/fig10_blocked_torque.py --no-slip-release --out results/fig10_no_slip_release

Writes torque.csv, fig10.json, fig10.md (our numbers beside the paper's) and fig10.png.
The machinery is qpsoft.experiments.fig10_blocked_torque.
"""

import sys

from qpsoft.experiments.cli_args import run_command
from qpsoft.experiments.fig10_blocked_torque import COMMAND

if __name__ == "__main__":
    raise SystemExit(run_command(COMMAND, sys.argv[1:]))
