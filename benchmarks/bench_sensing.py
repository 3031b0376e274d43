"""The loop's cost per control tick with the sensing off and with each of its parts on.

    python benchmarks/bench_sensing.py [SCENARIO] [--duration S] [--repeat N]

Times `Simulation.run` (no log, no trace) by this process's CPU time, less a one-tick run's (the scene
build), for: everything off (the exact-state loop), `navigation.kind = "filter"` (sensors and INS
filters), `comms.enabled` (acoustic links, one controller per vehicle), `thrusters.enabled`, and all
three. Prints µs per control tick (the best of N) and each against the off case. Run on demand; never
inside the test suite.
"""

from __future__ import annotations

import argparse
import time

from uuvtransport.config.schema import load_scenario
from uuvtransport.sim.simulation import Simulation

CASES = {
    "off": {},
    "filter": {"navigation.kind": "filter"},
    "comms": {"comms.enabled": True},
    "thrusters": {"thrusters.enabled": True},
    "all": {"navigation.kind": "filter", "comms.enabled": True, "thrusters.enabled": True},
}


def per_tick_us(scenario: str, overrides: dict, duration: float) -> float:
    """CPU µs per control tick of a `duration` s run (less a one-tick run's: building the scene)."""
    sc = load_scenario(scenario, {**overrides, "duration_s": duration})
    one = load_scenario(scenario, {**overrides, "duration_s": 1.0 / sc.sim.control_rate_hz})
    # untimed first: loading the kernels this case binds (once per process) is not a tick's cost, and
    # would otherwise be subtracted from the timed run with the one-tick run's
    Simulation(one, trace=False).run()
    c0 = time.process_time()
    Simulation(one, trace=False).run()
    c1 = time.process_time()
    res = Simulation(sc, trace=False).run()
    c2 = time.process_time()
    ticks = res.summary.steps / sc.substeps
    return ((c2 - c1) - (c1 - c0)) / ticks * 1e6


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("scenario", nargs="?", default="single_lift")
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    Simulation(load_scenario(args.scenario, {"duration_s": 0.1, **CASES["all"]})).run()  # kernels loaded
    base = None
    print(f"{args.scenario}, {args.duration:g} s, CPU time per control tick (best of {args.repeat})")
    for name, ov in CASES.items():
        us = min(per_tick_us(args.scenario, ov, args.duration) for _ in range(args.repeat))
        base = us if base is None else base
        print(f"  {name:10s} {us:8.0f} µs   ×{us / base:.2f}")


if __name__ == "__main__":
    main()
