"""Speed of the closed loop with logging against bare mj_step on the same scene.

    python benchmarks/bench_loop.py [SCENARIO] [--duration S] [--controller KIND] [--repeat N]

Prints steps per second of bare `mj_step` (stepping the scene's exported physics with zero
controls, `nstep` = the loop's substeps, so the comparison isolates what the loop adds) and of
`uuvtransport.sim.loop.run` writing run.mcap, for the same simulated time, and the ratio.
Run on demand; never inside the test suite.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time

import mujoco
import numpy as np

from uuvtransport.config.schema import load_scenario
from uuvtransport.model.scene import build_scene
from uuvtransport.sim.build import initial_state
from uuvtransport.sim.loop import run


def bare(sc, duration: float) -> float:
    scene = build_scene(sc, initial_state(sc, np.random.default_rng(sc.seed)))
    m = scene.model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("start").id)
    n = int(round(duration / (m.opt.timestep * sc.substeps)))
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(m, d, nstep=sc.substeps)
    return time.perf_counter() - t0


def loop(sc, duration: float) -> tuple[float, dict]:
    with tempfile.TemporaryDirectory() as tmp:
        r = run(sc, tmp, duration=duration, progress=False)
    return r.summary["wall_time_s"], r.summary


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("scenario", nargs="?", default="single_lift")
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--controller", default=None)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    sc = load_scenario(args.scenario)
    if args.controller:
        sc = dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, kind=args.controller))
    # the loop must not stop early at the goal or a collision for a fair comparison
    b = min(bare(sc, args.duration) for _ in range(args.repeat))
    results = [loop(sc, args.duration) for _ in range(args.repeat)]
    w, summary = min(results, key=lambda x: x[0])
    steps = summary["steps"]
    sim_t = summary["sim_time_s"]
    bsteps = int(round(args.duration / sc.sim.timestep_s))
    print(
        f"scenario {sc.name}, controller {sc.controller.kind}, dt {sc.sim.timestep_s} s, "
        f"control {sc.sim.control_rate_hz} Hz, log {sc.sim.log_rate_hz} Hz, {sim_t:.1f} s simulated"
    )
    print(f"bare mj_step : {bsteps / b:10.0f} steps/s  ({args.duration / b:6.0f}x real time)")
    print(
        f"run loop     : {steps / w:10.0f} steps/s  ({sim_t / w:6.0f}x real time), status {summary['status']}"
    )
    ratio = (steps / w) / (bsteps / b)
    print(f"loop/bare speed ratio: {ratio:.2f}  (overhead {100 * (1 / ratio - 1):.0f} %)")


if __name__ == "__main__":
    main()
