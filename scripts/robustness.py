"""The robustness Monte Carlo (docs/robustness.md): where each controller kind stops holding the formation
and keeping the cables' tension within bounds as sensor noise, link latency and packet loss grow.

    python scripts/robustness.py --out runs/robustness [--workers 2] [--write-doc]

Three sweeps (`uuvtransport.sweep`: resumable, one Parquet table each under OUT/), each varying one
thing on `single_lift` (its first DURATION_S s, before the first obstacle), for every controller kind
of KINDS and SEEDS seeds:

- noise: `navigation.kind = "filter"` (each vehicle's INS filter on its IMU, heading, depth, DVL and
  USBL, their datasheet-typical defaults) with every device's noise × `sensors.noise_scale`;
- latency: the exact state, but each controller sees its neighbours and the payload over acoustic
  links (`comms`, 2 Hz, no loss) with `comms.latency_s` of delay;
- loss: the same links with LOSS_LATENCY_S of delay and `comms.loss` of the packets lost.

A run holds the formation when its RMS edge error over the whole run (summary.json's
`rms_edge_error_m`, the start from the random offsets included) is within FORMATION_RMS_BOUND_M, and
keeps tension within bounds when its largest cable tension (every physics step) is within
`cable.tension_threshold_n` (100 N: the scenario's "high" tension) and no cable broke. A level holds
for a kind when every seed's run does. With --write-doc the page and its figure are written from the
tables (docs/robustness.md, docs/figures/robustness.png).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq

from uuvtransport.config.schema import load_scenario
from uuvtransport.sweep import parse_sweep, run_sweep

ROOT = Path(__file__).resolve().parent.parent
KINDS = ("paper", "paper_tuned", "baseline")
SEEDS = (1, 2, 3, 4)
DURATION_S = 20.0
BASE = "single_lift"
FORMATION_RMS_BOUND_M = 0.25  # m: 2.5 × the formation's tolerance (formation.tolerance_m = 0.1 m)
LOSS_LATENCY_S = 0.25
LINKS = {"comms.enabled": True, "comms.rate_hz": 2.0, "comms.bitrate_bps": 9600.0}
# axis name -> (the scenario key it varies, its values, its unit, the overrides every run has)
AXES: dict[str, tuple[str, list[float], str, dict[str, Any]]] = {
    "noise": (
        "sensors.noise_scale",
        [0.25, 0.5, 1.0, 2.0, 4.0, 8.0],
        "× datasheet",
        {"navigation.kind": "filter"},
    ),
    "latency": ("comms.latency_s", [0.0, 0.25, 0.5, 1.0, 2.0, 4.0], "s", {**LINKS, "comms.loss": 0.0}),
    "loss": ("comms.loss", [0.0, 0.1, 0.2, 0.4, 0.6, 0.8], "", {**LINKS, "comms.latency_s": LOSS_LATENCY_S}),
}
COMMAND = "python scripts/robustness.py --out runs/robustness --workers 2 --write-doc"


def sweep_table(axis: str) -> dict[str, Any]:
    """The sweep of one axis (a sweep file's table, `uuvtransport.sweep.spec`)."""
    key, values, _, fixed = AXES[axis]
    return {
        "base": BASE,
        "description": f"robustness: {axis} ({key}) for {', '.join(KINDS)}",
        "overrides": {"duration_s": DURATION_S, **fixed},
        "grid": {"controller.kind": list(KINDS), key: list(values), "seed": list(SEEDS)},
    }


def reference_table() -> dict[str, Any]:
    """The same runs with sensing off (the exact state, every tick): what each kind does without noise,
    latency or loss, the start from the random offsets included."""
    return {
        "base": BASE,
        "description": f"robustness: the exact state for {', '.join(KINDS)}",
        "overrides": {"duration_s": DURATION_S},
        "grid": {"controller.kind": list(KINDS), "seed": list(SEEDS)},
    }


def run_all(out: Path, workers: int) -> dict[str, Path]:
    """Run (or resume) the sweeps (the reference, then the three axes); their results.parquet by name."""
    tables = {}
    for axis in ("ideal", *AXES):
        table = reference_table() if axis == "ideal" else sweep_table(axis)
        spec = parse_sweep(table, ROOT / "scripts" / f"robustness_{axis}.toml")
        t0 = time.perf_counter()
        res = run_sweep(spec, out / axis, workers=workers, progress=True, make_figure=False)
        print(f"{axis}: {res.ran} runs ({res.skipped} done before) in {time.perf_counter() - t0:.0f} s")
        tables[axis] = Path(res.parquet)
    return tables


def _or_inf(v: float | None) -> float:
    return math.inf if v is None else float(v)


def cells(table: Path, axis: str, threshold_n: float) -> list[dict[str, Any]]:
    """One row per (kind, level): the seeds' worst RMS edge error and peak tension, and whether it holds
    (axis "ideal": one row per kind, level 0)."""
    key, levels = AXES[axis][:2] if axis in AXES else ("", [0.0])
    rows = pq.read_table(table).to_pylist()
    out = []
    for kind in KINDS:
        for level in levels:
            runs = [
                r for r in rows if r["controller.kind"] == kind and (not key or math.isclose(r[key], level))
            ]
            rms = [_or_inf(r["rms_edge_error_m"]) for r in runs]
            peak = [_or_inf(r["max_cable_tension_n"]) for r in runs]
            broke = sum(int(r["n_cable_breaks"] or 0) for r in runs)
            bad = [r["status"] for r in runs if r["status"] not in ("timeout", "reached_goal")]
            nav = [json.loads(r["sensing"]) for r in runs if r.get("sensing")]
            nav_rms = [n["navigation"]["position_rms_m"] for n in nav if n["navigation"]["position_rms_m"]]
            formation = bool(runs) and max(rms) <= FORMATION_RMS_BOUND_M and not bad
            tension = bool(runs) and max(peak) <= threshold_n and broke == 0 and not bad
            out.append({
                "kind": kind, "level": level, "n": len(runs), "rms_max": max(rms),
                "rms_mean": float(np.mean(rms)),
                "peak_max": max(peak), "breaks": broke, "statuses": sorted(set(bad)), "formation": formation,
                "tension": tension, "nav_rms": float(np.mean(nav_rms)) if nav_rms else None,
            })  # fmt: skip
    return out


def first_failure(rows: list[dict[str, Any]], kind: str, what: str) -> float | None:
    """The smallest level at which `what` ("formation" or "tension") no longer holds for `kind`."""
    for r in rows:
        if r["kind"] == kind and not r[what]:
            return float(r["level"])
    return None


def _level(axis: str, v: float | None) -> str:
    if v is None:
        return f"holds to {AXES[axis][1][-1]:g}"
    unit = AXES[axis][2]
    return f"{v:g}" + (f" {unit}" if unit and unit != "× datasheet" else ("×" if unit else ""))


def figure(
    results: dict[str, list[dict[str, Any]]], ideal: list[dict[str, Any]], path: Path, threshold_n: float
) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from uuvtransport.viz.style import VEHICLE_HEX

    fig = Figure(figsize=(12, 6.5), layout="constrained")
    FigureCanvasAgg(fig)
    axs = fig.subplots(2, 3, sharex="col")
    colours = dict(zip(KINDS, VEHICLE_HEX, strict=False))
    for c, (axis, rows) in enumerate(results.items()):
        key, values, unit, _ = AXES[axis]
        for kind in KINDS:
            rs = [r for r in rows if r["kind"] == kind]
            x = [r["level"] for r in rs]
            axs[0, c].plot(x, [r["rms_max"] for r in rs], "o-", color=colours[kind], label=kind)
            axs[1, c].plot(x, [r["peak_max"] for r in rs], "o-", color=colours[kind], label=kind)
        for r in ideal:  # the exact state's figure, each kind's, as a dotted line in its colour
            axs[0, c].axhline(r["rms_max"], color=colours[r["kind"]], ls=":", lw=1)
            axs[1, c].axhline(r["peak_max"], color=colours[r["kind"]], ls=":", lw=1)
        axs[0, c].axhline(FORMATION_RMS_BOUND_M, color="0.3", ls="--", lw=1, label="bound")
        axs[1, c].axhline(threshold_n, color="0.3", ls="--", lw=1, label="bound")
        axs[0, c].set_yscale("log")
        axs[1, c].set_yscale("log")
        axs[0, c].set_title(f"{axis}: {key}")
        axs[1, c].set_xlabel(f"{key}" + (f" ({unit})" if unit else ""))
        for r in (0, 1):
            axs[r, c].grid(alpha=0.3, which="both")
    axs[0, 0].set_ylabel("RMS edge error, worst seed (m)")
    axs[1, 0].set_ylabel("largest cable tension, worst seed (N)")
    axs[0, 0].legend(fontsize=8)
    fig.suptitle(
        f"{BASE}, first {DURATION_S:g} s, {len(SEEDS)} seeds per point: formation and tension against "
        "noise, link latency and loss (dashed: the bounds; dotted: each kind on the exact state)",
        fontsize=10,
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


def page(
    results: dict[str, list[dict[str, Any]]],
    ideal: list[dict[str, Any]],
    versions: dict[str, str],
    threshold_n: float,
    n_runs: int,
    wall_s: float,
) -> str:
    lines = [
        "# Robustness: sensor noise, link latency and packet loss",
        "",
        f"Made by `{COMMAND}` (scripts/robustness.py; every number below is read from its sweeps' tables).",
        "",
        f"Each point is `{BASE}`'s first {DURATION_S:g} s (the lift's start, before the first obstacle) for "
        f"{len(SEEDS)} seeds ({', '.join(map(str, SEEDS))}), with one thing varied at a time:",
        "",
        '- **noise**: `navigation.kind = "filter"` (each vehicle\'s INS filter on its IMU, heading, depth, '
        "DVL and USBL at their datasheet-typical defaults, docs/model.md) with every device's noise, bias "
        "and bias walk × `sensors.noise_scale`; no links;",
        "- **latency**: the exact state, but each vehicle's controller sees its neighbours and the payload "
        "as last received over acoustic links (`comms`: 2 Hz from each sender, 9600 bit/s, no loss) "
        "`comms.latency_s` late;",
        f"- **loss**: the same links with {LOSS_LATENCY_S:g} s of latency and `comms.loss` of the packets "
        "lost.",
        "",
        f"A run *holds the formation* when its RMS edge error over the whole run (summary.json's "
        f"`rms_edge_error_m`, the start from the random offsets included) is at most "
        f"{FORMATION_RMS_BOUND_M:g} m (2.5 × `formation.tolerance_m`), and *keeps tension within bounds* "
        f"when its largest cable tension (every physics step) is at most {threshold_n:g} N "
        "(`cable.tension_threshold_n`) and no cable broke. A point holds for a kind when every seed's "
        f"run does. This is a small sweep, meant to run in minutes on 2 cores ({n_runs} runs; their own "
        f"wall times sum to {wall_s / 60:.1f} min): {len(SEEDS)} seeds and {DURATION_S:g} s say where the "
        "law breaks down, not its tails; the 100-seed Monte Carlo of the disturbances is "
        "[montecarlo.md](montecarlo.md).",
        "",
        "The noise axis scales the devices' noise, not the filter's initial errors "
        "(`navigation.initial_*_std`), which every noise point starts from. The baseline PD reads only "
        "its own state and the reference, so the links do not reach it: its latency and loss rows are "
        "its exact-state figures.",
        "",
        "## Where each kind stops holding",
        "",
        "The smallest level of each axis at which the formation (F) or the tension (T) no longer holds "
        '("holds to x": it held at every level up to x).',
        "",
        "| kind | exact state: RMS (m) / tension (N) | noise F | noise T | latency F | latency T | loss F | "
        "loss T |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for kind in KINDS:
        ref = next(r for r in ideal if r["kind"] == kind)
        mark = lambda ok: "" if ok else " (fails)"  # noqa: E731
        cellv = [
            f"{ref['rms_max']:.3f}{mark(ref['formation'])} / {ref['peak_max']:.1f}{mark(ref['tension'])}"
        ]
        for axis, rows in results.items():
            for what in ("formation", "tension"):
                cellv.append(_level(axis, first_failure(rows, kind, what)))
        lines.append(f"| `{kind}` | " + " | ".join(cellv) + " |")
    lines += ["", "![robustness](figures/robustness.png)", "", "## Every point", ""]
    for axis, rows in results.items():
        key, _, unit, _ = AXES[axis]
        lines += [
            f"### {axis} (`{key}`)",
            "",
            "| kind | " + key + (f" ({unit})" if unit else "") + " | RMS edge error, worst / mean (m) | "
            "largest tension, worst (N) | navigation RMS (m) | formation | tension |",
            "|---|---|---|---|---|---|---|",
        ]
        for r in rows:
            nav = "" if r["nav_rms"] is None else f"{r['nav_rms']:.3f}"
            status = f" ({', '.join(r['statuses'])})" if r["statuses"] else ""
            lines.append(
                f"| `{r['kind']}` | {r['level']:g} | {r['rms_max']:.3f} / {r['rms_mean']:.3f} | "
                f"{r['peak_max']:.1f} | {nav} | {'holds' if r['formation'] else 'no'}{status} | "
                f"{'holds' if r['tension'] else 'no'} |"
            )
        lines.append("")
    lines += [
        "## Versions",
        "",
        "The runs used these versions (as their summary.json records them; constraints.txt pins them):",
        "",
        ", ".join(f"{k} {v}" for k, v in sorted(versions.items())) + ".",
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="runs/robustness", help="the sweeps' folder (resumable)")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--write-doc", action="store_true", help="write docs/robustness.md and its figure")
    args = p.parse_args(argv)
    out = Path(args.out)
    threshold = float(load_scenario(BASE).cable.tension_threshold_n)
    tables = run_all(out, args.workers)
    ideal_table = tables.pop("ideal")
    ideal = cells(ideal_table, "ideal", threshold)
    results = {axis: cells(path, axis, threshold) for axis, path in tables.items()}
    every = [r for path in (*tables.values(), ideal_table) for r in pq.read_table(path).to_pylist()]
    n_runs, wall_s = len(every), float(sum(r["wall_s"] or 0.0 for r in every))
    first = pq.read_table(tables["noise"]).to_pylist()[0]
    versions = json.loads(first["versions"]) if first.get("versions") else {}
    for r in ideal:
        rms, peak = r["rms_max"], r["peak_max"]
        print(f"ideal    {r['kind']:12s} RMS edge error {rms:.3f} m, largest tension {peak:.1f} N")
    for axis, rows in results.items():
        for kind in KINDS:
            f_at = _level(axis, first_failure(rows, kind, "formation"))
            t_at = _level(axis, first_failure(rows, kind, "tension"))
            print(f"{axis:8s} {kind:12s} formation stops at {f_at}, tension at {t_at}")
    if args.write_doc:
        figure(results, ideal, ROOT / "docs" / "figures" / "robustness.png", threshold)
        text = page(results, ideal, versions, threshold, n_runs, wall_s)
        (ROOT / "docs" / "robustness.md").write_text(text)
        print("wrote docs/robustness.md, docs/figures/robustness.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
