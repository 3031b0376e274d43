"""A seed sweep in a few lines: the same scenario over several seeds, figures from each run's summary.

    python examples/seed_sweep.py [--scenario single_lift] [--seeds 1 2 3] [--duration 60]

Each run is a `Simulation` in this process (no files written); the spread across seeds is what a
single run cannot show.
"""

from __future__ import annotations

import argparse
import statistics

from uuvtransport import Simulation, load_scenario


def main(argv: list[str] | None = None) -> list[dict]:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="single_lift")
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    p.add_argument("--duration", type=float, default=60.0, help="simulated seconds per run")
    args = p.parse_args(argv)
    sc = load_scenario(args.scenario, overrides={"duration_s": args.duration})
    rows = []
    for seed in args.seeds:
        s = Simulation(sc).run(seed=seed).summary
        rows.append(s.to_dict())
        print(
            f"seed {seed:>4}: {s.status:<12} RMS e {s.rms_edge_error_m:.3f} m  "
            f"max tension {s.max_cable_tension_n:6.1f} N  settling {s.settling_time_s} s"
        )
    rms = [r["rms_edge_error_m"] for r in rows]
    print(
        f"RMS edge error over {len(rows)} seeds: "
        f"median {statistics.median(rms):.3f} m, worst {max(rms):.3f} m"
    )
    return rows


if __name__ == "__main__":
    main()
