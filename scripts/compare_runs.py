"""Compare two runs of the same scenario and seed, channel by channel: are they the same numbers?

    python scripts/compare_runs.py BEFORE_DIR AFTER_DIR [--rtol 0]

Each DIR holds a run's run.mcap and summary.json (`uuvtransport run ... --out DIR`), e.g. one made by
a checkout before a change and one after it. Compares, bit for bit (or to --rtol relative):

- the MCAP's state, cables, control and formation channels, field by field and message by message
  (`io.log.read_run`), and the /tf frames and events (time, level, text);
- summary.json's figures, less the machine's (wall time, real-time factor) and the versions.

Prints one line per field that differs (its largest relative difference and where) and exits 1 if
any does, 0 if every one is the same. This is how "same seed, same results" is checked across a
refactor of the loop (docs/performance.md).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from uuvtransport.io.log import WALL_CLOCK_FIELDS, read_run

# RunRecord fields from the state, cables, control and formation channels, and /tf
CHANNEL_FIELDS = {
    "state": ("t", "hand", "body", "payload", "payload_velocity", "waypoint", "waypoint_velocity", "pitch",
              "heading", "roll", "swing_deg", "current"),
    "cables": ("tension", "length", "rest_length", "taut", "broken", "peak_tension"),
    "control": ("tau_bar", "tau_hand", "phi_hat", "w_hat_norm", "disturbance_estimate", "disturbance_true"),
    "formation": ("edges", "desired", "actual", "error", "scale"),
    "tf": ("body_quat", "payload_body", "payload_quat"),
    "obstacles": ("obstacle_center", "obstacle_velocity", "obstacle_size", "obstacle_exponents"),
}  # fmt: skip
SKIP_SUMMARY = (*WALL_CLOCK_FIELDS, "versions")


def _rel(a: np.ndarray, b: np.ndarray) -> tuple[float, int]:
    """The largest relative difference of a and b (same shape) and its flat index (NaN = NaN)."""
    a, b = np.asarray(a, dtype=float).ravel(), np.asarray(b, dtype=float).ravel()
    same = (a == b) | (np.isnan(a) & np.isnan(b))
    if same.all():
        return 0.0, -1
    scale = np.maximum(np.maximum(np.abs(a), np.abs(b)), 1e-300)
    r = np.where(same, 0.0, np.abs(a - b) / scale)
    r = np.where(np.isnan(r), np.inf, r)
    k = int(np.argmax(r))
    return float(r[k]), k


def compare_arrays(name: str, a: Any, b: Any, rtol: float, out: list[str]) -> None:
    if a is None or b is None:
        if (a is None) != (b is None):
            out.append(f"{name}: present in one run only")
        return
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape:
        out.append(f"{name}: shape {a.shape} against {b.shape}")
        return
    r, k = _rel(a, b)
    if r > rtol:
        idx = np.unravel_index(k, a.shape) if a.ndim else ()
        out.append(f"{name}: largest relative difference {r:.3g} at {tuple(int(i) for i in idx)}")


def _flat(d: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(d, dict):
        out: dict[str, Any] = {}
        for k, v in d.items():
            out.update(_flat(v, f"{prefix}.{k}" if prefix else str(k)))
        return out
    if isinstance(d, list):
        out = {f"{prefix}.len": len(d)}
        for i, v in enumerate(d):
            out.update(_flat(v, f"{prefix}[{i}]"))
        return out
    return {prefix: d}


def compare_summaries(a: dict[str, Any], b: dict[str, Any], rtol: float, out: list[str]) -> None:
    fa = _flat({k: v for k, v in a.items() if k not in SKIP_SUMMARY})
    fb = _flat({k: v for k, v in b.items() if k not in SKIP_SUMMARY})
    for k in sorted(set(fa) | set(fb)):
        x, y = fa.get(k, "<missing>"), fb.get(k, "<missing>")
        if isinstance(x, float) and isinstance(y, float) and not isinstance(x, bool):
            same = x == y or (math.isnan(x) and math.isnan(y))
            if not same and abs(x - y) > rtol * max(abs(x), abs(y)):
                out.append(f"summary {k}: {x!r} against {y!r}")
        elif x != y:
            out.append(f"summary {k}: {x!r} against {y!r}")


def compare_runs(before: Path, after: Path, rtol: float = 0.0) -> list[str]:
    """The differences between two run folders (empty: the same numbers)."""
    out: list[str] = []
    ra, rb = read_run(before / "run.mcap"), read_run(after / "run.mcap")
    for channel, fields in CHANNEL_FIELDS.items():
        for f in fields:
            compare_arrays(f"{channel}.{f}", getattr(ra, f), getattr(rb, f), rtol, out)
    if ra.obstacle_names != rb.obstacle_names:
        out.append("obstacles.names differ")
    if [(t, lv, m) for t, lv, m in ra.events if not m.startswith("run started")] != [
        (t, lv, m) for t, lv, m in rb.events if not m.startswith("run started")
    ]:
        out.append(f"events differ ({len(ra.events)} against {len(rb.events)})")
    sa = json.loads((before / "summary.json").read_text())
    sb = json.loads((after / "summary.json").read_text())
    compare_summaries(sa, sb, rtol, out)
    # the log's own copy of the summary (wall clock left out by the writer)
    compare_summaries(ra.summary, rb.summary, rtol, out)
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("before", type=Path)
    p.add_argument("after", type=Path)
    p.add_argument("--rtol", type=float, default=0.0, help="relative tolerance (default 0: bit for bit)")
    args = p.parse_args(argv)
    diffs = compare_runs(args.before, args.after, args.rtol)
    for line in diffs:
        print(line)
    what = "bit for bit" if args.rtol == 0 else f"to {args.rtol:g} relative"
    print(
        f"{args.before} and {args.after}: "
        + ("the same " + what if not diffs else f"{len(diffs)} differences")
    )
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
