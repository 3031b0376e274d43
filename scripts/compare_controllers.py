"""The comparison tables of docs/results.md: every paper scenario under every controller, from real runs.

    python scripts/compare_controllers.py [--jobs 2] [--out runs/compare] [--doc docs/results.md]
    python scripts/compare_controllers.py --kinds paper paper_tuned --seeds 11 12 13 14 --out runs/seeds \
        --doc docs/results.md   # spread over seeds

Runs each of the four paper scenarios with `controller.kind` = paper, paper_tuned, baseline,
paper_tuned_no_nn and paper_tuned_no_adapt (each with its scenario's seed), writes every run's log
and summary under --out, the table as JSON (--out/table.json) and Markdown (--out/table.md), and,
with --doc FILE, replaces the block between `<!-- compare:start -->` and `<!-- compare:end -->` in
FILE (with --seeds, the `<!-- seeds:start -->` ... `<!-- seeds:end -->` block).
--readme is the old name of --doc.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import re
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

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
    ("slack_events", "slack events", "{}"),
    ("time_to_goal_s", "time to goal (s)", "{:.0f}"),
    ("control_effort", "effort (s)", "{:.0f}"),
]


def _one(job: tuple[str, str, str, int | None]) -> dict[str, Any]:
    name, kind, out, seed = job
    from uuvtransport.config.schema import load_scenario
    from uuvtransport.sim.loop import run

    sc = load_scenario(name)
    sc = dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, kind=kind))
    tag = f"{name}__{kind}" + ("" if seed is None else f"__seed{seed}")
    r = run(sc, Path(out) / tag, seed=seed, progress=False)
    s = dict(r.summary)
    s["time_to_goal_s"] = s["sim_time_s"] if s["status"] == "reached_goal" else None
    return s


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
    jobs = [(n, k, str(out), sd) for n in args.scenarios for k in args.kinds for sd in seeds]
    with ProcessPoolExecutor(args.jobs) as ex:
        rows = list(ex.map(_one, jobs))
    (out / "table.json").write_text(json.dumps(rows, indent=1, default=float) + "\n")
    md = table_markdown(rows)
    (out / "table.md").write_text(md + "\n")
    print(md)
    if args.doc:
        doc = Path(args.doc)
        text = doc.read_text()
        marker = "compare" if not args.seeds else "seeds"
        block = f"<!-- {marker}:start -->\n{md}\n<!-- {marker}:end -->"
        new, n = re.subn(rf"<!-- {marker}:start -->.*?<!-- {marker}:end -->", block, text, flags=re.S)
        if n != 1:
            raise SystemExit(f"{doc}: expected one <!-- {marker}:start --> ... <!-- {marker}:end --> block")
        doc.write_text(new)
        print(f"updated {doc}")


if __name__ == "__main__":
    main()
