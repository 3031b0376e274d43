"""Speed of the closed loop, with its log, against the bare physics of the same scene, and a tick broken down.

    python benchmarks/bench_loop.py [SCENARIO] [--duration S] [--repeat N] [--wall]

Times, by this process's CPU time (or the wall clock with --wall), the best of --repeat rounds:

- bare `mj_step`: MuJoCo's plain step of the scene (zero controls), which lacks what MJCF cannot
  express (the hulls' drag, fin lift and added mass);
- bare physics: the project's staged physics step alone (`sim.physics`, and `sim.cable_line` for
  cables with mass), zero controls;
- the loop: `uuvtransport.sim.loop.run` writing run.mcap, less a one-tick run (the scene build and
  the log's opening and closing), for the same simulated time;

and their ratios (the issue's goal: the loop at ≥ 0.9 of the bare physics). Then one instrumented run
broken down per tick: the world's physics steps, the compiled tick (measurement, guidance, control,
the checks and figures: one numba call), the log, other observers and the Python around them, and the
compiled tick's parts timed alone on the run's last state. Run on demand; never inside the test suite.
Bare stepping with zero controls is not the loop's own trajectory: its cost per step differs a little
(the vehicles sink, the cables go slack), so the ratio can pass 1.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from collections.abc import Callable

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as the command line runs

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from uuvtransport.config.schema import load_scenario, override  # noqa: E402
from uuvtransport.model.scene import build_scene  # noqa: E402
from uuvtransport.sim import cable_line, physics  # noqa: E402
from uuvtransport.sim.build import initial_state  # noqa: E402
from uuvtransport.sim.loop import run  # noqa: E402


def bare(sc, duration: float, clock: Callable[[], float], plain: bool = False) -> float:
    """Seconds to step the scene for `duration` with zero controls (plain: `mj_step`)."""
    scene = build_scene(sc, initial_state(sc, np.random.default_rng(sc.seed)))
    m = scene.model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("start").id)
    n = int(round(duration / (m.opt.timestep * sc.substeps)))
    k = sc.substeps
    if plain:
        t0 = clock()
        for _ in range(n):
            mujoco.mj_step(m, d, nstep=k)
        return clock() - t0
    hydro = physics.for_scene(scene, sc)
    line = cable_line.for_scene(scene, sc)
    step = hydro.stepper(m, d) if line is None else cable_line.stepper(m, d, [hydro, line])
    t0 = clock()
    for _ in range(n):
        for _ in range(k):
            step()
    return clock() - t0


def loop(sc, duration: float, clock: Callable[[], float]) -> tuple[float, dict]:
    """Seconds of `run` with the log for `duration`, less a one-tick run; and its summary."""
    with tempfile.TemporaryDirectory() as tmp:
        c0 = clock()
        run(sc, tmp, duration=1.0 / sc.sim.control_rate_hz, progress=False)
        c1 = clock()
        r = run(sc, tmp, duration=duration, progress=False)
        c2 = clock()
    return (c2 - c1) - (c1 - c0), r.summary


def breakdown(sc, duration: float) -> dict[str, float]:
    """µs per tick of an instrumented run with the log (CPU time)."""
    from uuvtransport.sim.observers import McapRecorder
    from uuvtransport.sim.simulation import Simulation

    clock = time.process_time_ns
    acc = {"physics": 0, "compiled tick": 0, "log": 0, "other observers": 0}
    sc = override(sc, {"duration_s": duration})
    sim = Simulation(sc, trace=True)
    with tempfile.TemporaryDirectory() as tmp:
        recorder = McapRecorder(tmp, "")
        sim.observers.append(recorder)
        tick = sim.reset()
        w = getattr(sim, "world", None)
        kernel = getattr(sim, "_kernel", None)
        if w is not None:
            world_step = w.step

            def step(t: float) -> tuple[float, int]:
                t0 = clock()
                r = world_step(t)
                acc["physics"] += clock() - t0
                return r

            w.step = step  # type: ignore[method-assign]
        else:  # the code before the World (issue 23): its physics step, timed substep by substep
            del acc["compiled tick"]
            sub = sim._step

            def substep() -> None:
                t0 = clock()
                sub()
                acc["physics"] += clock() - t0

            sim._step = substep

        def compiled(*a: object) -> int:
            t0 = clock()
            r = kernel(*a)  # type: ignore[misc]
            acc["compiled tick"] += clock() - t0
            return r

        if kernel is not None:
            sim._kernel = compiled

        class Timed:
            def __init__(self, ob: object, key: str) -> None:
                self.ob, self.key = ob, key

            def on_reset(self, s: object, t: object) -> None:
                pass

            def on_tick(self, s: object, t: object) -> None:
                t0 = clock()
                self.ob.on_tick(s, t)  # type: ignore[attr-defined]
                acc[self.key] += clock() - t0

            def on_close(self, s: object, r: object) -> None:
                t0 = clock()
                self.ob.on_close(s, r)  # type: ignore[attr-defined]
                acc[self.key] += clock() - t0

        sim.observers = [Timed(ob, "log" if ob is recorder else "other observers") for ob in sim.observers]
        n = 0
        c0 = clock()
        while not tick.done:
            tick = sim.step()
            n += 1
        total = clock() - c0
    out = {k: v / n / 1000 for k, v in acc.items()}
    rest = "Python around them" if w is not None else "Python: measure, guide, control, checks"
    out[rest] = (total - sum(acc.values())) / n / 1000
    out["total"] = total / n / 1000
    out.update(_parts(sim))
    return out


def _parts(sim) -> dict[str, float]:
    """The compiled tick's parts, each timed alone on the run's last state (µs, median of 2000)."""
    if not getattr(sim, "_compiled", False):  # a user's part, or the code before issue 23
        return {}
    from uuvtransport.kernels import bind
    from uuvtransport.kernels.guide import guidance_tick
    from uuvtransport.kernels.law import controller_tick
    from uuvtransport.kernels.tick import measure_tick

    w, v, row, off = sim.world, sim._views, sim._row, sim.layout.offsets
    m, r = v.meas, v.ref
    calls = {
        "  measurement": (measure_tick, (row, off, 1.0, w.mj, sim._mids, sim._L)),
        "  guidance": (guidance_tick, (sim.planner.arrays, sim.dt, m.payload_pos, r)),
        "  control": (
            controller_tick,
            (sim._law, m.hand_pos, m.hand_vel, m.theta, m.phi, m.eta, m.roll, m.payload_pos, m.payload_vel,
             r.waypoint, r.waypoint_vel, sim._edges, r.d, r.d_dot, r.shape, True, sim.dt, sim._vf_gain, False,
             v.cmd),
        ),
    }  # fmt: skip
    out = {}
    for name, (fn, args) in calls.items():
        e = bind(fn, *args)
        e(*args)
        ts = []
        for _ in range(2000):
            t0 = time.perf_counter_ns()
            e(*args)
            ts.append(time.perf_counter_ns() - t0)
        out[name] = float(np.median(ts)) / 1000
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default="single_lift")
    ap.add_argument("--duration", type=float, default=200.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--wall", action="store_true", help="time by the wall clock, not CPU time")
    args = ap.parse_args()
    sc = load_scenario(args.scenario)
    clock = time.perf_counter if args.wall else time.process_time
    run(sc, None, duration=1.0, progress=False)  # kernels loaded, files cached
    rounds: dict[str, list[float]] = {"bare mj_step": [], "bare physics": [], "loop": []}
    summary: dict = {}
    for _ in range(args.repeat):  # interleaved: a neighbour's load hits every case alike
        rounds["bare mj_step"].append(bare(sc, args.duration, clock, plain=True))
        rounds["bare physics"].append(bare(sc, args.duration, clock))
        t, summary = loop(sc, args.duration, clock)
        rounds["loop"].append(t)
    best = {k: min(v) for k, v in rounds.items()}
    steps = summary["steps"]
    sim_t = summary["sim_time_s"]
    bsteps = int(round(args.duration / sc.sim.timestep_s))
    print(
        f"scenario {sc.name}, controller {sc.controller.kind}, dt {sc.sim.timestep_s} s, "
        f"control {sc.sim.control_rate_hz} Hz, log {sc.sim.log_rate_hz} Hz, {sim_t:.1f} s simulated, "
        f"{'wall clock' if args.wall else 'CPU time'}, best of {args.repeat}; "
        "load average {:.2f} {:.2f} {:.2f}".format(*os.getloadavg())
    )
    rate = {
        "bare mj_step": bsteps / best["bare mj_step"],
        "bare physics": bsteps / best["bare physics"],
        "loop": steps / best["loop"],
    }
    for k, r in rate.items():
        print(f"  {k:13s}: {r:9.0f} steps/s  ({r * sc.sim.timestep_s:5.0f}x real time)   rounds "
              + " ".join(f"{x:.3f}" for x in rounds[k]) + " s")  # fmt: skip
    print(f"  loop / bare physics: {rate['loop'] / rate['bare physics']:.2f}")
    print(f"  loop / bare mj_step: {rate['loop'] / rate['bare mj_step']:.2f}")
    print(f"tick broken down ({sc.name}, {min(args.duration, 100.0):g} s, CPU µs per control tick):")
    for k, v in breakdown(sc, min(args.duration, 100.0)).items():
        print(f"  {k:40s} {v:8.1f}")


if __name__ == "__main__":
    main()
