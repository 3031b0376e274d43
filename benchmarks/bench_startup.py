"""Start-up as a user meets it: the CPU time of whole processes (robust to a busy machine).

    python benchmarks/bench_startup.py [--repeat 5]

Measures, as the CPU seconds (user + system) of child processes, the best of --repeat:
- `import`: `python -c "import uuvtransport.cli, uuvtransport.sim.loop"`;
- `start-up`: `uuvtransport run single_lift --duration 0.05` (imports, kernels from numba's cache,
  scene build, one tick, writing the log): everything a run costs before and after its loop;
- `run 200 s`: the same for 200 s of single_lift;
- `bare 200 s`: a process that imports mujoco, builds the same scene and calls mj_step for 200 s.
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile

BARE = (
    "import mujoco, numpy as np\n"
    "from uuvtransport.config.schema import load_scenario\n"
    "from uuvtransport.model.scene import build_scene\n"
    "from uuvtransport.sim.build import initial_state\n"
    "sc = load_scenario('single_lift')\n"
    "m = build_scene(sc, initial_state(sc, np.random.default_rng(sc.seed))).model\n"
    "d = mujoco.MjData(m); mujoco.mj_resetDataKeyframe(m, d, m.key('start').id)\n"
    "mujoco.mj_step(m, d, nstep=round(200 / sc.sim.timestep_s))\n"
)


def _cpu(cmd: list[str]) -> float:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=5)
    args = p.parse_args()
    py = sys.executable
    with tempfile.TemporaryDirectory() as out:
        run = [py, "-m", "uuvtransport.cli", "run", "single_lift", "--out", out]
        cases = {
            "import": [py, "-c", "import uuvtransport.cli, uuvtransport.sim.loop"],
            "start-up": [*run, "--duration", "0.05"],
            "run 200 s": [*run, "--duration", "200"],
            "bare 200 s": [py, "-c", BARE],
        }
        _cpu(cases["start-up"])  # numba's cache filled, files in the page cache
        best = {k: min(_cpu(c) for _ in range(args.repeat)) for k, c in cases.items()}
    for k, v in best.items():
        print(f"{k:<11} {v:6.3f} s CPU")
    print(f"run/bare throughput, whole processes: {best['bare 200 s'] / best['run 200 s']:.2f}")


if __name__ == "__main__":
    main()
