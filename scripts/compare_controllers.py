"""The README's comparison table: every paper scenario under every controller, from real runs.

    python scripts/compare_controllers.py [--jobs 2] [--out runs/compare] [--readme README.md]

Runs each of the four paper scenarios with `controller.kind` = paper, baseline, paper_no_nn and
paper_no_adapt (each with its scenario's seed), writes every run's log and summary under --out,
the table as JSON (--out/table.json) and Markdown (--out/table.md), and, with --readme, replaces
the block between `<!-- compare:start -->` and `<!-- compare:end -->` in that file.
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
KINDS = ["paper", "baseline", "paper_no_nn", "paper_no_adapt"]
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


def _one(job: tuple[str, str, str]) -> dict[str, Any]:
    name, kind, out = job
    from uuvtransport.config import load_scenario
    from uuvtransport.sim import run

    sc = load_scenario(name)
    sc = dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, kind=kind))
    r = run(sc, Path(out) / f"{name}__{kind}", progress=False)
    s = dict(r.summary)
    s["time_to_goal_s"] = s["sim_time_s"] if s["status"] == "reached_goal" else None
    return s


def _cell(value: Any, fmt: str) -> str:
    return "n/a" if value is None else fmt.format(value).replace("%", " %")


def table_markdown(rows: list[dict[str, Any]]) -> str:
    head = "| scenario | controller | " + " | ".join(c[1] for c in COLUMNS) + " |"
    sep = "|" + "---|" * (len(COLUMNS) + 2)
    lines = [head, sep]
    for r in rows:
        cells = [_cell(r.get(k), f) for k, _, f in COLUMNS]
        lines.append(f"| {r['scenario']} | {r['controller']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default="runs/compare")
    ap.add_argument("--readme", default=None)
    ap.add_argument("--scenarios", nargs="*", default=SCENARIOS)
    ap.add_argument("--kinds", nargs="*", default=KINDS)
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    jobs = [(n, k, str(out)) for n in args.scenarios for k in args.kinds]
    with ProcessPoolExecutor(args.jobs) as ex:
        rows = list(ex.map(_one, jobs))
    (out / "table.json").write_text(json.dumps(rows, indent=1, default=float) + "\n")
    md = table_markdown(rows)
    (out / "table.md").write_text(md + "\n")
    print(md)
    if args.readme:
        readme = Path(args.readme)
        text = readme.read_text()
        block = f"<!-- compare:start -->\n{md}\n<!-- compare:end -->"
        new, n = re.subn(r"<!-- compare:start -->.*?<!-- compare:end -->", block, text, flags=re.S)
        if n != 1:
            raise SystemExit(f"{readme}: expected one <!-- compare:start --> ... <!-- compare:end --> block")
        readme.write_text(new)
        print(f"updated {readme}")


if __name__ == "__main__":
    main()
