"""EE chirp of seed 001 (Sec. V-C.2, Fig. 9): 0.5 -> 2 Hz, 0.1 m along x then z; base acceleration
without and with coupling compensation (filtered measurements, planned accelerations).

    python experiments/aerial_chirp.py --out results/aerial_chirp

A thin wrapper; the machinery is qpsoft.experiments.aerial.
"""

import sys

from qpsoft.experiments.aerial import main

if __name__ == "__main__":
    raise SystemExit(main("chirp", sys.argv[1:]))
