"""Model validation of seed 001 (Sec. V-C.1, Table I): simplified and complete coupling-wrench
models against the measured wrench, RMS / mean / std per axis.

    python experiments/aerial_model_validation.py --out results/aerial_model_validation
    python experiments/aerial_model_validation.py --quick --out results/aerial_model_validation_quick

A thin wrapper; the machinery is qpsoft.experiments.aerial_model_validation.
"""

import sys

from qpsoft.experiments.aerial_model_validation import COMMAND
from qpsoft.experiments.cli_args import run_command

if __name__ == "__main__":
    raise SystemExit(run_command(COMMAND, sys.argv[1:]))
