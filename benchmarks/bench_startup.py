"""Start-up and whole runs as a user meets them: whole processes, against bare-physics processes.

    python benchmarks/bench_startup.py [--repeat 5] [--duration 200]

Child processes, each timed by its CPU time (user + system, `getrusage`) and the wall clock, the best
of --repeat (rounds interleave the cases, so a neighbour's load hits each alike):

- `start-up`: `uuvtransport run single_lift --duration 0.05` (imports, numba's cache, the scene, one
  tick, the log written and closed): what a run costs besides its loop;
- `run`: `uuvtransport run single_lift --duration D` (D = --duration, 200 s);
- `bare mj_step`: a process that imports MuJoCo and the scene builder, builds the same scene and calls
  `mj_step` for D s with zero controls;
- `bare physics`: the same with the project's staged physics step (`sim.physics`: numba and its
  kernel loaded) instead of `mj_step`;

with the whole-process ratios (the issue's goal: `run` at ≥ 0.8 of `bare physics`). Then start-up by
phase, in one child that does what `uuvtransport run` does, step by step (the best of --repeat per
phase). Children run with OPENBLAS_NUM_THREADS=1 (as the command line sets it) and may write bytecode
(`PYTHONDONTWRITEBYTECODE` removed: a fresh install has its .pyc); one warm-up round first fills
numba's cache and the page cache.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

BARE = """
import os, sys
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import mujoco, numpy as np
from uuvtransport.config.schema import load_scenario
from uuvtransport.model.scene import build_scene
from uuvtransport.sim.build import initial_state
sc = load_scenario("single_lift")
scene = build_scene(sc, initial_state(sc, np.random.default_rng(sc.seed)))
m = scene.model
d = mujoco.MjData(m)
mujoco.mj_resetDataKeyframe(m, d, m.key("start").id)
n = round(float(sys.argv[2]) / m.opt.timestep)
if sys.argv[1] == "plain":
    mujoco.mj_step(m, d, nstep=n)
else:
    from uuvtransport.sim import physics
    step = physics.for_scene(scene, sc).stepper(m, d)
    for _ in range(n):
        step()
"""

PHASES = """
import os, sys, time
T = [("interpreter", time.perf_counter(), time.process_time())]
def mark(name):
    T.append((name, time.perf_counter(), time.process_time()))
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import numpy; mark("import numpy")
import mujoco; mark("import mujoco")
import numba; mark("import numba")
import uuvtransport.cli; mark("import uuvtransport.cli")
from uuvtransport.config.schema import load_scenario
sc = load_scenario("single_lift", overrides={"duration_s": 0.05}); mark("load the scenario")
from uuvtransport.kernels import warm_up
warm_up(); mark("kernels.warm_up (numba started)")
from uuvtransport.sim.observers import McapRecorder
from uuvtransport.sim.simulation import Simulation
mark("import the loop (log, observers)")
sim = Simulation(sc); mark("the parts (numba's target, planner)")
rec = McapRecorder(sys.argv[1], ""); sim.observers.append(rec)
from uuvtransport.sim import simulation as S
setup = getattr(S.Simulation, "_setup_tick", None)  # absent before issue 23: reset is one phase
def timed(self):
    mark("reset: start state, scene, world")
    setup(self)
    mark("reset: compiled tick bound")
if setup is not None:
    S.Simulation._setup_tick = timed
tick = sim.reset(); mark("first tick, log opened" if setup else "reset: scene, first tick, log opened")
while not tick.done:
    tick = sim.step()
mark("the ticks")
res = sim.result(); mark("closed: log and summary")
import json
print(json.dumps([(n, w, c) for n, w, c in T]))
"""


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["OPENBLAS_NUM_THREADS"] = "1"
    return env


def _time(cmd: list[str]) -> tuple[float, float]:
    """(CPU s, wall s) of a child process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=_env())
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), wall


def _phases(py: str, out: str) -> list[tuple[str, float, float]]:
    """(phase, wall s, CPU s) of one child doing what `uuvtransport run` does."""
    p = subprocess.run([py, "-c", PHASES, out], check=True, capture_output=True, text=True, env=_env())
    marks = json.loads(p.stdout.strip().splitlines()[-1])
    return [(n, w1 - w0, c1 - c0) for (_, w0, c0), (n, w1, c1) in zip(marks, marks[1:], strict=False)]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--duration", type=float, default=200.0)
    args = p.parse_args()
    py = sys.executable
    dur = f"{args.duration:g}"
    with tempfile.TemporaryDirectory() as out:
        run = [py, "-m", "uuvtransport.cli", "run", "single_lift", "--out", out]
        cases = {
            "interpreter": [py, "-c", "pass"],
            "start-up": [*run, "--duration", "0.05"],
            "run": [*run, "--duration", dur],
            "bare mj_step": [py, "-c", BARE, "plain", dur],
            "bare physics": [py, "-c", BARE, "staged", dur],
        }
        for c in cases.values():  # numba's cache filled, the files in the page cache
            _time(c)
        got: dict[str, list[tuple[float, float]]] = {k: [] for k in cases}
        phases: list[list[tuple[str, float, float]]] = []
        for _ in range(args.repeat):
            for k, c in cases.items():
                got[k].append(_time(c))
            phases.append(_phases(py, out))
    load = "load average {:.2f} {:.2f} {:.2f}".format(*os.getloadavg())
    print(f"whole processes, best of {args.repeat} (CPU = user + system); {os.cpu_count()} cores; {load}")
    best = {k: (min(c for c, _ in v), min(w for _, w in v)) for k, v in got.items()}
    for k, (c, w) in best.items():
        label = k if k not in ("run", "bare mj_step", "bare physics") else f"{k} {dur} s"
        print(f"  {label:22s} CPU {c:6.3f} s   wall {w:6.3f} s")
    for ref in ("bare physics", "bare mj_step"):
        rc, rw = best[ref]
        c, w = best["run"]
        print(f"  run / {ref:13s} throughput, whole processes: CPU {rc / c:.2f}   wall {rw / w:.2f}")
    print("start-up by phase (`uuvtransport run single_lift --duration 0.05`, best of each; ms):")
    names = [n for n, _, _ in phases[0]]
    tw = tc = 0.0
    for i, n in enumerate(names):
        w = min(ph[i][1] for ph in phases) * 1000
        c = min(ph[i][2] for ph in phases) * 1000
        tw, tc = tw + w, tc + c
        print(f"  {n:38s} wall {w:7.1f}   CPU {c:7.1f}")
    print(f"  {'sum (after the interpreter is up)':38s} wall {tw:7.1f}   CPU {tc:7.1f}")


if __name__ == "__main__":
    main()
