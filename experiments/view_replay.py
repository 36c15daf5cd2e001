"""3D replay of one trial of a result folder in the browser (System S Table II or System A cube).

    python experiments/table2.py --targets 1 --regulation-s 5 --return-s 0 --presets full --out results/t2
    python experiments/view_replay.py results/t2 --target 0 --preset full --html results/viewer/trial.html
    python experiments/aerial_cube.py --quick --out results/cube
    python experiments/view_replay.py results/cube --arm position --html results/viewer/cube.html

The same command as ``qpsoft view`` (same options); the machinery is qpsoft.viz.
"""

import sys

from qpsoft.experiments.cli_args import ArgumentParser, report_errors
from qpsoft.viz.cli import COMMAND

if __name__ == "__main__":
    parser = ArgumentParser(prog=COMMAND.name, description=COMMAND.help)
    COMMAND.add_arguments(parser)
    args = parser.parse_args(sys.argv[1:])
    raise SystemExit(report_errors(COMMAND.name, lambda: COMMAND.run(args)))
