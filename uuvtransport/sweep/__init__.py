"""Sweeps: Monte Carlo and parameter grids of runs on a local process pool or Ray, results in Parquet.

    uuvtransport sweep SWEEP.toml --out DIR [--workers N] [--ray [ADDRESS]] [--mcap]
    python -m uuvtransport.sweep.report DIR --md

    from uuvtransport.sweep import run_sweep
    res = run_sweep("sweeps/montecarlo_combined_single.toml", "runs/mc", workers=2)

The sweep file's form: `uuvtransport.sweep.spec`; the table's columns: `uuvtransport.sweep.table`;
the backends (and `run_items`, the one pool that the regression suite and the comparison script
use too): `uuvtransport.sweep.engine`.
"""

from uuvtransport.sweep.engine import RunRecord, imap_unordered, run_items
from uuvtransport.sweep.runner import SweepResult, run_sweep
from uuvtransport.sweep.spec import RunSpec, SweepSpec, load_sweep, parse_sweep

__all__ = [
    "RunRecord",
    "RunSpec",
    "SweepResult",
    "SweepSpec",
    "imap_unordered",
    "load_sweep",
    "parse_sweep",
    "run_items",
    "run_sweep",
]
