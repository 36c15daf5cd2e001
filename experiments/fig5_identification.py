"""Fig. 5: identify the actuation Jacobian J_a on the simulated plant and write it to models/.

    python experiments/fig5_identification.py [--seed 0] [--out results/fig5] [--dry-run]
    python experiments/fig5_identification.py --quick --out results/fig5_quick

Writes fig5_identification.{png,csv,json,md} and rewrites models/hpn_actuation_jacobian.yaml
(unless --dry-run or --quick), which the controller's model reads.
The machinery is qpsoft.experiments.fig5_identification.
"""

import sys

from qpsoft.experiments.cli_args import run_command
from qpsoft.experiments.fig5_identification import COMMAND

if __name__ == "__main__":
    raise SystemExit(run_command(COMMAND, sys.argv[1:]))
