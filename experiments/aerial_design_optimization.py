"""Delta design optimization of seed 001 (Sec. IV-B.1): the shortest links whose workspace holds a
0.2 m cube, by an evolutionary optimizer (differential evolution).

    python experiments/aerial_design_optimization.py --out results/aerial_design_optimization

A thin wrapper; the machinery is qpsoft.experiments.aerial.
"""

import sys

from qpsoft.experiments.aerial import main

if __name__ == "__main__":
    raise SystemExit(main("design_optimization", sys.argv[1:]))
