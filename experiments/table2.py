"""Reproduce Table II of seed 000 (6-DoF pose regulation, four control configurations).

    python experiments/table2.py --targets 30 --out results/table2

A thin wrapper of ``qpsoft table2`` (same options); the machinery is qpsoft.experiments.table2.
"""

import sys

from qpsoft.cli import main

if __name__ == "__main__":
    raise SystemExit(main(["table2", *sys.argv[1:]]))
