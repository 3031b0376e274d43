"""The paper's law, the tuned law, and whether the tuned law needs each of its additions: docs/tuning.md.

    python scripts/measure_paper_law.py [--jobs 2] [--out runs/paper_law] [--doc docs/tuning.md]

Runs the four paper scenarios, each with its own seed and with seeds 11-14, under each of the
configurations in `CONFIGS` (a controller kind plus dotted overrides), and reports per configuration
and scenario the spread over the five seeds of: the share of the time out of tolerance after forming
(outside planned reconfigurations), slack events, RMS edge error, the two settling times of
summary.json, the largest cable tension, the vehicles' largest roll rate after the first 20 s, and
how far ϕ̂ settles. The ϕ̂ measure is the one of the earlier note (docs/tuning.md,
results.md): the standard deviation of each ϕ̂ entry over consecutive 20 s windows; the median over
the windows after the first 40 s divided by the first window's (the learning transient), then the
median over the 48 entries (4 vehicles × 12). Small is settled; 1 is no calmer than the transient.
Writes --out/rows.json and --out/tuning.md and, with --doc FILE, replaces the block between
`<!-- paper-law:start -->` and `<!-- paper-law:end -->` in FILE.
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path
from typing import Any

import numpy as np
from doc_block import replace_block

from uuvtransport.sweep.engine import imap_unordered

SCENARIOS = ["single_lift", "double_lift", "dense_disturbance", "dynamic_obstacles"]
SEEDS: list[int | None] = [None, 11, 12, 13, 14]  # None: the scenario's own
CONFIGS: dict[str, dict[str, Any]] = {
    # the paper's law and gains, Λ = 10 I on its L-scaled ϕ, nothing added
    "paper": {"controller.kind": "paper"},
    # the shipped tuned law (CONTROLLER_KIND_DEFAULTS["paper_tuned"])
    "paper_tuned": {"controller.kind": "paper_tuned"},
    # the tuned law without one of its additions at a time
    "paper_tuned, no σ": {"controller.kind": "paper_tuned", "controller.adapt_leak": 0.0},
    "paper_tuned, no k_o": {"controller.kind": "paper_tuned", "controller.k_o": 0.0},
    "paper_tuned, no roll compensation": {
        "controller.kind": "paper_tuned",
        "controller.roll_compensation": 0.0,
    },
    # the tuned law with the paper's k_m (the gain the payload's swing moved most)
    "paper_tuned, k_m 0.5": {"controller.kind": "paper_tuned", "controller.k_m": 0.5},
    # the gains paper_tuned shipped with before the hull drag came from the geometry (issue 21)
    "former paper_tuned": {
        "controller.kind": "paper_tuned",
        "controller.k_a": 22.0,
        "controller.k_m": 0.5,
        "controller.k_o": 0.7,
        "controller.roll_compensation": 0.0,
    },
}


def phi_settling(t: np.ndarray, phi_hat: np.ndarray, width_s: float = 20.0, skip_s: float = 40.0) -> float:
    """Median over ϕ̂'s entries of (median 20 s-window std after skip_s) / (first window's std).

    Args:
        t: (T,) s; phi_hat: (T, k, 12).
    """
    x = phi_hat.reshape(phi_hat.shape[0], -1)
    starts = np.arange(t[0], t[-1] - width_s + 1e-9, width_s)
    std = np.array([x[(t >= a) & (t < a + width_s)].std(axis=0) for a in starts])  # (W, 48)
    late = starts >= t[0] + skip_s
    return float(np.median(np.median(std[late], axis=0) / np.maximum(std[0], 1e-12)))


def _one(job: tuple[str, str, int | None, str]) -> dict[str, Any]:
    name, config, seed, out = job
    from uuvtransport.config.schema import load_scenario
    from uuvtransport.io.log import read_run
    from uuvtransport.model.names import N_VEHICLES, vehicle_joint
    from uuvtransport.sim.loop import run

    sc = load_scenario(name, overrides=CONFIGS[config])
    tag = f"{name}__{re.sub(r'[^a-z0-9]+', '_', config)}__seed{seed}"
    roll = [0.0]
    dofs: list[int] = []

    def on_tick(t: float, model: Any, data: Any) -> None:
        # the vehicles' roll rate (body x, qvel's first angular dof of each free joint) after the first 20 s
        if not dofs:
            dofs.extend(int(model.joint(vehicle_joint(i)).dofadr[0]) + 3 for i in range(N_VEHICLES))
        if t >= 20.0:
            roll[0] = max(roll[0], float(np.abs(data.qvel[dofs]).max()))

    r = run(sc, Path(out) / tag, seed=seed, progress=False, on_tick=on_tick)
    s = dict(r.summary)
    rec = read_run(r.mcap_path)
    return {
        "scenario": name,
        "config": config,
        "seed": s["seed"],
        "status": s["status"],
        "fraction_out_of_tolerance": s["fraction_out_of_tolerance"],
        "slack_events": s["slack_events"],
        "rms_edge_error_m": s["rms_edge_error_m"],
        "settling_time_s": s["settling_time_s"],
        "settling_time_outside_reconfig_s": s["settling_time_outside_reconfig_s"],
        "min_obstacle_clearance_m": s["min_obstacle_clearance_m"],
        "max_cable_tension_n": s["max_cable_tension_n"],
        "max_roll_rate_rad_s": roll[0],
        "phi_settling": phi_settling(rec.t, rec.phi_hat),
    }


def _span(values: list[Any], fmt: str) -> str:
    """'lo-hi' of the values ('n/a' for None: never settled), formatted."""
    have = [v for v in values if v is not None]
    missing = len(values) - len(have)
    if not have:
        return "n/a"
    lo, hi = min(have), max(have)
    text = fmt.format(lo) if lo == hi else f"{fmt.format(lo)}-{fmt.format(hi)}"
    return text + (f" ({missing} n/a)" if missing else "")


def table_markdown(rows: list[dict[str, Any]]) -> str:
    head = (
        "| configuration | scenario | reached goal | out of tol. (%) | slack events | RMS e (m) | "
        "settling_time_s | settling_time_outside_reconfig_s | max tension (N) | max roll rate (rad/s) | "
        "ϕ̂ late/transient |"
    )
    lines = [head, "|" + "---|" * 11]
    for config in CONFIGS:
        for name in SCENARIOS:
            rs = [r for r in rows if r["config"] == config and r["scenario"] == name]
            if not rs:
                continue
            goal = sum(r["status"] == "reached_goal" for r in rs)
            lines.append(
                f"| {config} | {name} | {goal}/{len(rs)} | "
                f"{_span([100 * r['fraction_out_of_tolerance'] for r in rs], '{:.1f}')} | "
                f"{_span([r['slack_events'] for r in rs], '{}')} | "
                f"{_span([r['rms_edge_error_m'] for r in rs], '{:.3f}')} | "
                f"{_span([r['settling_time_s'] for r in rs], '{:.1f}')} | "
                f"{_span([r['settling_time_outside_reconfig_s'] for r in rs], '{:.1f}')} | "
                f"{_span([r['max_cable_tension_n'] for r in rs], '{:.0f}')} | "
                f"{_span([r['max_roll_rate_rad_s'] for r in rs], '{:.1f}')} | "
                f"{_span([r['phi_settling'] for r in rs], '{:.2f}')} |"
            )
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default="runs/paper_law")
    ap.add_argument("--doc", default=None, metavar="FILE", help="rewrite the paper-law block in FILE")
    ap.add_argument("--configs", nargs="*", default=list(CONFIGS), choices=list(CONFIGS))
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    jobs = [(n, c, sd, str(out)) for c in args.configs for n in SCENARIOS for sd in SEEDS]
    rows: list[dict[str, Any]] = [{}] * len(jobs)
    for i, row in imap_unordered(_one, jobs, workers=args.jobs):  # the project's one pool
        rows[i] = row
    (out / "rows.json").write_text(json.dumps(rows, indent=1, default=float) + "\n")
    md = table_markdown(rows)
    (out / "tuning.md").write_text(md + "\n")
    print(md)
    if args.doc:
        replace_block(Path(args.doc), "paper-law", md)


if __name__ == "__main__":
    main()
