"""The comparison tables of docs/results.md: every paper scenario under every controller, from real runs.

    python scripts/compare_controllers.py [--jobs 2] [--out runs/compare] [--doc docs/results.md]
    python scripts/compare_controllers.py --kinds paper paper_tuned --seeds 11 12 13 14 --out runs/seeds \
        --doc docs/results.md   # spread over seeds

Runs each of the four paper scenarios with `controller.kind` = paper, paper_tuned, baseline,
paper_tuned_no_nn and paper_tuned_no_adapt (each with its scenario's seed), writes every run's log
and summary under --out, the table as JSON (--out/results.json) and Markdown (--out/results.md), and,
with --doc FILE, replaces the block between `<!-- compare:start -->` and `<!-- compare:end -->` in
FILE (with --seeds, the `<!-- seeds:start -->` ... `<!-- seeds:end -->` block).
--readme is the old name of --doc.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from doc_block import replace_block

SCENARIOS = ["single_lift", "double_lift", "dense_disturbance", "dynamic_obstacles"]
KINDS = ["paper", "paper_tuned", "baseline", "paper_tuned_no_nn", "paper_tuned_no_adapt"]
COLUMNS = [
    ("status", "status", "{}"),
    ("formation_time_s", "formed (s)", "{:.1f}"),
    ("fraction_out_of_tolerance", "out of tol. after (%)", "{:.1%}"),
    ("settling_time_outside_reconfig_s", "settling (s)", "{:.1f}"),
    ("max_abs_edge_error_outside_reconfig_m", "max abs(e) after settling (m)", "{:.3f}"),
    ("rms_edge_error_m", "RMS e (m)", "{:.3f}"),
    ("min_obstacle_clearance_m", "min clearance (m)", "{:.2f}"),
    ("max_cable_tension_n", "max tension (N)", "{:.0f}"),
    ("max_roll_deg", "max roll after 20 s (deg)", "{:.0f}"),
    ("slack_events", "slack events", "{}"),
    ("time_to_goal_s", "time to goal (s)", "{:.0f}"),
    ("control_effort", "effort (s)", "{:.0f}"),
]


def _tag(name: str, kind: str, seed: int | None) -> str:
    return f"{name}__{kind}" + ("" if seed is None else f"__seed{seed}")


def _rows(jobs: list[tuple[str, str, int | None]], out: Path, workers: int) -> list[dict[str, Any]]:
    """Every (scenario, controller kind, seed) run on the sweep engine's pool; rows in the jobs' order."""
    from uuvtransport.config.schema import load_scenario
    from uuvtransport.sweep.engine import run_items

    items = []
    for name, kind, seed in jobs:
        ov: dict[str, Any] = {"controller.kind": kind} | ({} if seed is None else {"seed": seed})
        items.append((load_scenario(name, overrides=ov), _tag(name, kind, seed)))
    by_tag = {}
    for rec in run_items(items, out_root=out, workers=workers):
        if rec.error or rec.summary is None:
            raise SystemExit(f"{rec.tag}: the run failed: {rec.error}")
        by_tag[rec.tag] = rec.summary
    rows = []
    for name, kind, seed in jobs:
        tag = _tag(name, kind, seed)
        s = dict(by_tag[tag])
        s["time_to_goal_s"] = s["sim_time_s"] if s["status"] == "reached_goal" else None
        s["max_roll_deg"] = _max_roll_deg(out / tag / "run.mcap")
        rows.append(s)
    return rows


def _max_roll_deg(mcap: Path, after_s: float = 20.0) -> float | None:
    """The largest |roll| of any vehicle after `after_s`, deg, from the run's log (at the log rate)."""
    import numpy as np

    from uuvtransport.io.log import read_run

    rec = read_run(mcap)
    late = rec.t >= after_s
    return float(np.degrees(np.abs(rec.roll[late]).max())) if late.any() else None


def _cell(value: Any, fmt: str) -> str:
    return "n/a" if value is None else fmt.format(value).replace("%", " %")


def table_markdown(rows: list[dict[str, Any]]) -> str:
    head = "| scenario | controller | seed | " + " | ".join(c[1] for c in COLUMNS) + " |"
    sep = "|" + "---|" * (len(COLUMNS) + 3)
    lines = [head, sep]
    for r in rows:
        cells = [_cell(r.get(k), f) for k, _, f in COLUMNS]
        lines.append(f"| {r['scenario']} | {r['controller']} | {r['seed']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default="runs/compare")
    ap.add_argument(
        "--doc",
        "--readme",
        dest="doc",
        default=None,
        metavar="FILE",
        help="rewrite the marked table block in FILE (docs/results.md); --readme is the old name",
    )
    ap.add_argument("--scenarios", nargs="*", default=SCENARIOS)
    ap.add_argument("--kinds", nargs="*", default=KINDS)
    ap.add_argument("--seeds", nargs="*", type=int, default=None, help="default: each scenario's own seed")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    seeds: list[int | None] = list(args.seeds) if args.seeds else [None]
    jobs = [(n, k, sd) for n in args.scenarios for k in args.kinds for sd in seeds]
    rows = _rows(jobs, out, args.jobs)
    (out / "results.json").write_text(json.dumps(rows, indent=1, default=float) + "\n")
    md = table_markdown(rows)
    (out / "results.md").write_text(md + "\n")
    print(md)
    if args.doc:
        replace_block(Path(args.doc), "compare" if not args.seeds else "seeds", md)


if __name__ == "__main__":
    main()
