"""Soak run: an hour of simulated time in open water with random disturbances, in one run.

    python benchmarks/soak.py [--soak-duration S] [--out DIR]

The same as `python -m uuvtransport.regression.suite --soak`: every 5 simulated minutes it records the
process's RSS and the wall time of the last chunk; it checks that RSS at the end is within 20 MB of
RSS after the first quarter, that the last quarter's wall time per simulated second is within
1.3 × the first quarter's, and that the log reads back (`read_run`) to its last tick. Prints a
table and the checks; exit status 0 when all pass. Run on demand (about a minute); the `slow` test
tests/test_soak.py runs it too.
"""

from __future__ import annotations

import sys

from uuvtransport.regression.suite import main

if __name__ == "__main__":
    sys.exit(main(["--soak", *sys.argv[1:]]))
