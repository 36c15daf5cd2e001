"""The three roll-critical tasks of seed 000, Fig. 11, in simulation: door handle, lightbulb, pouring.

    python experiments/fig11_tasks.py --out results/fig11_tasks
    python experiments/fig11_tasks.py --quick --out results/fig11_tasks_quick
    python experiments/fig11_tasks.py --algorithm paper --out results/fig11_tasks_paper

Writes traces.csv, tasks.json, tasks.md (measured beside what the paper shows) and fig11_tasks.png.
The machinery is qpsoft.experiments.fig11_tasks.
"""

import sys

from qpsoft.experiments.cli_args import run_command
from qpsoft.experiments.fig11_tasks import COMMAND

if __name__ == "__main__":
    raise SystemExit(run_command(COMMAND, sys.argv[1:]))
