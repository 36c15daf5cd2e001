"""The fuzz suite of ``tests/test_fuzz.py`` with a large budget.

Runs the same checks over the same public entry points with ``--examples`` hypothesis examples per
check (the test suite's smoke run takes 25) and prints the counts: inputs tried, typed errors,
flagged safe results, accepted safe results, failures (must be 0) and the known failures of the
xfail checks (entry points whose hardening belongs to another area).

Usage::

    python benchmarks/fuzz_budget.py --examples 2000
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--examples", type=int, default=2000, help="hypothesis examples per check (default 2000)")
    args = p.parse_args(argv)
    if args.examples < 1:
        p.error(f"--examples must be at least 1, got {args.examples}")
    env = {**os.environ, "QPSOFT_FUZZ_EXAMPLES": str(args.examples)}
    cmd = [sys.executable, "-m", "pytest", str(ROOT / "tests" / "test_fuzz.py"), "-q", "-s", "-p", "no:cacheprovider"]
    run = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    lines = run.stdout.splitlines()
    counts = [line for line in lines if line.startswith("fuzz counts:")]
    outcome = [line for line in lines if " passed" in line or " failed" in line]
    print(outcome[-1].strip("= ") if outcome else run.stderr.strip())
    print(f"{args.examples} examples per check; " + (counts[-1] if counts else "no counts printed"))
    return run.returncode


if __name__ == "__main__":
    raise SystemExit(main())
