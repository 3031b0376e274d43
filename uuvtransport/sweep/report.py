"""A sweep's results as a Markdown table and a figure (DIR/summary.png), grouped by axis values.

    python -m uuvtransport.sweep.report DIR [--md] [--by KEY ...] [--expect STATUS ...] [--figure PNG]

Per group (default: every grid axis but `seed`, and `choice` axes): the runs, their statuses, the
success rate (status reached_goal), the recovery rate, and the distributions (median, 90th
percentile) of the formation time (first within tolerance), the settling time, the slowest
recovery after an event, the RMS edge error, the share of time out of tolerance and the peak cable
tension.

A run has *recovered* when its status is an expected one (`--expect`, default: reached_goal and
timeout, the endings that are not failures) and its formation came back: every event's
`recovery_time_s` is set (edge errors back within tolerance for 2 s), or, for a run without
events, it settled (`settling_time_s` is set).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from uuvtransport.io import safe

__all__ = ["DEFAULT_EXPECT", "group_keys", "recovered", "summarize", "markdown", "figure", "main"]

DEFAULT_EXPECT = ("reached_goal", "timeout")
_SKIP_AXES = ("seed", "sample")  # replicate axes: what a distribution is taken over
_MAX_CATEGORIES = 12


def _spec(out_dir: Path) -> dict[str, Any]:
    p = out_dir / "sweep.json"
    return json.loads(p.read_text()) if p.exists() else {}


def group_keys(spec: Mapping[str, Any]) -> list[str]:
    """The axes to group by: grid axes but the replicate ones (seed), and random choice axes."""
    grid = [k for k in spec.get("grid", {}) if k not in _SKIP_AXES]
    choice = list(spec.get("random", {}).get("choice", {}))
    return grid + [k for k in choice if k not in grid]


def recovered(row: Mapping[str, Any], expect: Sequence[str] = DEFAULT_EXPECT) -> bool:
    """Whether a run ended as expected with its formation back (see the module's docstring)."""
    if row.get("status") not in expect:
        return False
    if row.get("n_events"):
        return bool(row.get("events_recovered"))
    return row.get("settling_time_s") is not None


def _q(values: list[float], q: float) -> float | None:
    v = [x for x in values if x is not None and math.isfinite(x)]
    return float(np.percentile(v, q)) if v else None


def summarize(
    rows: Sequence[Mapping[str, Any]], by: Sequence[str], expect: Sequence[str] = DEFAULT_EXPECT
) -> list[dict[str, Any]]:
    """One dict of figures per group of rows (groups in order of first appearance)."""
    groups: dict[tuple[Any, ...], list[Mapping[str, Any]]] = {}
    for r in rows:
        groups.setdefault(tuple(json.dumps(r.get(k)) for k in by), []).append(r)
    out = []
    for key, rs in groups.items():

        def col(name: str, rs: list[Mapping[str, Any]] = rs) -> list[Any]:
            return [r.get(name) for r in rs]

        settle = col("settling_time_s")
        out.append(
            {
                **{k: json.loads(v) for k, v in zip(by, key, strict=True)},
                "runs": len(rs),
                "statuses": dict(Counter(r["status"] for r in rs).most_common()),
                "success_rate": sum(r["status"] == "reached_goal" for r in rs) / len(rs),
                "recovery_rate": sum(recovered(r, expect) for r in rs) / len(rs),
                "formation_median_s": _q(col("formation_time_s"), 50),
                "formation_p90_s": _q(col("formation_time_s"), 90),
                "settled": sum(s is not None for s in settle),
                "settling_median_s": _q(settle, 50),
                "settling_p90_s": _q(settle, 90),
                "recovery_median_s": _q(col("max_recovery_time_s"), 50),
                "recovery_p90_s": _q(col("max_recovery_time_s"), 90),
                "rms_edge_error_median_m": _q(col("rms_edge_error_m"), 50),
                "out_of_tolerance_median": _q(col("fraction_out_of_tolerance"), 50),
                "out_of_tolerance_p90": _q(col("fraction_out_of_tolerance"), 90),
                "peak_tension_median_n": _q(col("max_cable_tension_n"), 50),
                "peak_tension_p90_n": _q(col("max_cable_tension_n"), 90),
                "peak_tension_max_n": _q(col("max_cable_tension_n"), 100),
            }
        )
    return out


def _f(v: Any, fmt: str) -> str:
    return "n/a" if v is None else fmt.format(v)


def markdown(groups: Sequence[Mapping[str, Any]], by: Sequence[str]) -> str:
    """The groups as a Markdown table."""
    cols = [
        ("runs", "runs", "{}"),
        ("statuses", "statuses", None),
        ("success_rate", "reached goal", "{:.0%}"),
        ("recovery_rate", "recovered", "{:.0%}"),
        ("formation_median_s", "formed median (s)", "{:.1f}"),
        ("formation_p90_s", "formed p90 (s)", "{:.1f}"),
        ("settled", "settled", "{}"),
        ("settling_median_s", "settling median (s)", "{:.1f}"),
        ("settling_p90_s", "settling p90 (s)", "{:.1f}"),
        ("recovery_median_s", "slowest recovery median (s)", "{:.2f}"),
        ("recovery_p90_s", "slowest recovery p90 (s)", "{:.2f}"),
        ("rms_edge_error_median_m", "RMS e median (m)", "{:.3f}"),
        ("out_of_tolerance_median", "out of tol. median", "{:.1%}"),
        ("out_of_tolerance_p90", "out of tol. p90", "{:.1%}"),
        ("peak_tension_median_n", "peak tension median (N)", "{:.0f}"),
        ("peak_tension_p90_n", "peak tension p90 (N)", "{:.0f}"),
        ("peak_tension_max_n", "peak tension max (N)", "{:.0f}"),
    ]
    head = [*by, *(c[1] for c in cols)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for g in groups:
        cells = [str(g[k]) for k in by]
        for name, _, fmt in cols:
            v = g[name]
            cells.append(", ".join(f"{k} {n}" for k, n in v.items()) if fmt is None else _f(v, fmt))
        lines.append("| " + " | ".join(cells).replace("%", " %") + " |")
    return "\n".join(lines)


def _categories(rows: Sequence[Mapping[str, Any]], key: str) -> tuple[list[str], list[str]]:
    """Each row's label on the axis and the labels in order (numbers with many values are binned)."""
    vals: list[Any] = [r.get(key) for r in rows]
    distinct = {json.dumps(v) for v in vals}
    numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in vals)
    if len(distinct) <= _MAX_CATEGORIES or not numeric:

        def label(v: Any) -> str:
            return f"{v:.4g}" if isinstance(v, float) else json.dumps(v).strip('"')

        if numeric:
            order = [label(v) for v in sorted(set(vals))]
        else:
            order = list(dict.fromkeys(label(v) for v in vals))
        return [label(v) for v in vals], order
    edges = np.linspace(min(vals), max(vals), 9)
    idx = np.clip(np.searchsorted(edges, vals, side="right") - 1, 0, 7)
    names = [f"{edges[i]:.3g}–{edges[i + 1]:.3g}" for i in range(8)]
    return [names[i] for i in idx], names


def figure(
    rows: Sequence[Mapping[str, Any]],
    axes: Sequence[str],
    path: str | Path,
    expect: Sequence[str] = DEFAULT_EXPECT,
) -> Path:
    """DIR/summary.png: per axis (a row of panels), per value: the success rate (reached goal) and
    the recovery rate (`recovered`), and box plots of the settling time, the RMS edge error and the
    peak tension over the runs."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    axes = list(axes) or ["(all runs)"]
    metrics = [
        ("settling_time_s", "settling time (s)"),
        ("rms_edge_error_m", "RMS edge error (m)"),
        ("max_cable_tension_n", "peak tension (N)"),
    ]
    fig = Figure(figsize=(16, 3.2 * len(axes)))  # the Agg canvas, without pyplot's global state
    FigureCanvasAgg(fig)
    grid = fig.subplots(len(axes), 4, squeeze=False)
    for a, key in enumerate(axes):
        if key == "(all runs)":
            labels, order = ["all"] * len(rows), ["all"]
        else:
            labels, order = _categories(rows, key)
        ax = grid[a][0]
        rates, recov = [], []
        for c in order:
            sel = [r for r, lab in zip(rows, labels, strict=True) if lab == c]
            rates.append(sum(r["status"] == "reached_goal" for r in sel) / max(1, len(sel)))
            recov.append(sum(recovered(r, expect) for r in sel) / max(1, len(sel)))
        x = np.arange(len(order))
        ax.bar(x - 0.2, rates, width=0.4, color="tab:green", label="reached goal")
        ax.bar(x + 0.2, recov, width=0.4, color="tab:blue", label="recovered")
        ax.set_ylim(0, 1.05)
        ax.set_ylabel("fraction of runs")  # the panels' x axis is the sweep's axis, `key`
        ax.set_title("success and recovery rate")
        if a == 0:
            ax.legend(fontsize=7, loc="lower right")
        for m, (name, title) in enumerate(metrics, start=1):
            ax = grid[a][m]
            data = []
            for c in order:
                v = [r.get(name) for r, lab in zip(rows, labels, strict=True) if lab == c]
                data.append([x for x in v if x is not None and math.isfinite(x)])
            pos = [i for i, d in enumerate(data) if d]
            if pos:
                ax.boxplot([data[i] for i in pos], positions=pos, widths=0.6)
            ax.set_title(title)
        for ax in grid[a]:
            ax.set_xlabel(key)
            ax.set_xticks(range(len(order)))
            ax.set_xticklabels(order, rotation=30 if len(order) > 4 else 0, fontsize=8)
            ax.set_xlim(-0.6, len(order) - 0.4)
    fig.tight_layout()
    p = Path(path)
    with safe.atomic_file(p) as f:  # whole or not at all, never through a planted link
        fig.savefig(f, dpi=90, format=p.suffix.lstrip(".") or "png")
    return p


def figure_axes(spec: Mapping[str, Any], rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """The axes the figure shows: every axis but the replicate ones (seed, sample) unless alone."""
    keys = [k for k in spec.get("axis_keys", []) if k not in _SKIP_AXES]
    if not keys:
        keys = [k for k in spec.get("axis_keys", []) if k == "seed"][:1]
    return [k for k in keys if rows and k in rows[0]][:6]


def main(argv: list[str] | None = None) -> int:
    from uuvtransport.sweep.table import read_rows

    p = argparse.ArgumentParser(
        prog="python -m uuvtransport.sweep.report", description=__doc__.splitlines()[0]
    )
    p.add_argument("dir", help="the sweep's folder (with results.parquet)")
    p.add_argument("--md", action="store_true", help="print the Markdown table (the default)")
    p.add_argument("--json", action="store_true", help="print the groups as JSON instead")
    p.add_argument("--by", nargs="*", default=None, help="group by these columns (default: the grid axes)")
    p.add_argument("--expect", nargs="*", default=list(DEFAULT_EXPECT), help="statuses that are not failures")
    p.add_argument("--figure", default=None, help="also (re)draw the figure here")
    args = p.parse_args(argv)
    d = Path(args.dir)
    if not (d / "results.parquet").exists():
        print(f"uuvtransport: error: {d}: expected a sweep folder with results.parquet", file=sys.stderr)
        return 2
    rows = read_rows(d / "results.parquet")
    spec = _spec(d)
    by = group_keys(spec) if args.by is None else args.by
    groups = summarize(rows, by, args.expect)
    if args.json:
        print(json.dumps(groups, indent=1))
    else:
        print(markdown(groups, by))
    if args.figure:
        figure(rows, figure_axes(spec, rows), args.figure, args.expect)
    return 0


if __name__ == "__main__":
    sys.exit(main())
