"""Reproduce Fig. 8 of seed 000: repeated regulation at one representative target (200 mm, 60° roll).

    python experiments/fig8.py --out results/fig8            # 10 trials × 4 presets + 2 payloads
    python experiments/fig8.py --quick --out results/fig8_quick
    python experiments/fig8.py --algorithm paper --out results/fig8_paper   # Sec. IV as published

Writes trials.csv, curves.csv, fig8.json, fig8.md (our numbers beside the paper's) and fig8.png.
The machinery is qpsoft.experiments.fig8.
"""

import sys

from qpsoft.experiments.cli_args import run_command
from qpsoft.experiments.fig8 import COMMAND

if __name__ == "__main__":
    raise SystemExit(run_command(COMMAND, sys.argv[1:]))
