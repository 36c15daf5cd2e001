"""Model validation of seed 001 (Sec. V-C.1, Table I): simplified and complete coupling-wrench
models against the measured wrench, RMS / mean / std per axis.

    python experiments/aerial_model_validation.py --out results/aerial_model_validation

A thin wrapper; the machinery is qpsoft.experiments.aerial.
"""

import sys

from qpsoft.experiments.aerial import main

if __name__ == "__main__":
    raise SystemExit(main("model_validation", sys.argv[1:]))
