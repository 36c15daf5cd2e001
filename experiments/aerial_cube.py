"""Cube trajectory of seed 001 (Sec. V-B.2, Fig. 6-7): 0.1 m edges at 1 s and 0.5 s per edge, fixed vs
active arm, norm RMSE beside the paper's.

    python experiments/aerial_cube.py --out results/aerial_cube

A thin wrapper; the machinery is qpsoft.experiments.aerial.
"""

import sys

from qpsoft.experiments.aerial import main

if __name__ == "__main__":
    raise SystemExit(main("cube", sys.argv[1:]))
