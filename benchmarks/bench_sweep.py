"""Speed of sweeps: serial against a local pool, the cost a run pays in a sweep, local pool against Ray.

    python benchmarks/bench_sweep.py [--n 32] [--duration 60] [--workers 2] [--no-ray]

Runs N seeds of single_lift (paper controller, `duration` s simulated each) as a sweep:

- serial (workers=1, in this process, kernels warmed first) against a pool of `workers` processes
  (their start-up and warm-up included): the speed-up;
- per-run overhead: a sweep of N short runs (2 s simulated) divided by N, against one
  `uuvtransport run` process of the same scenario (what a shell loop over runs would pay each time);
- the local pool against a local Ray cluster of `workers` CPUs (with and without `ray.init`).

The machine's load (`os.getloadavg`) is printed beside the figures: on a shared machine a speed-up
below the core count says as much about the neighbours as about the pool. Run on demand; never
inside the test suite.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from uuvtransport.sweep import parse_sweep, run_sweep
from uuvtransport.sweep.engine import warm


def _spec(n: int, duration: float):
    return parse_sweep(
        {
            "base": "single_lift",
            "overrides": {"duration_s": duration, "controller.kind": "paper"},
            "grid": {"seed": {"range": [1, n + 1]}},
        }
    )


def _sweep(spec, workers: int, ray: str | None = None) -> tuple[float, list[dict]]:
    with tempfile.TemporaryDirectory(prefix="bench_sweep_") as tmp:
        t0 = time.perf_counter()
        res = run_sweep(spec, tmp, workers=workers, ray=ray, progress=False, make_figure=False)
        wall = time.perf_counter() - t0
    bad = [r["status"] for r in res.rows if r["error"]]
    assert not bad, bad
    return wall, res.rows


def _load() -> str:
    return "load average {:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=32, help="runs per sweep (default 32)")
    ap.add_argument("--duration", type=float, default=60.0, help="simulated seconds per run (default 60)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--no-ray", action="store_true")
    args = ap.parse_args()
    spec = _spec(args.n, args.duration)
    print(
        f"{args.n} runs of single_lift, {args.duration:g} s simulated each; {os.cpu_count()} cores; {_load()}"
    )

    t0 = time.perf_counter()
    warm()
    print(f"warm-up in this process (import, numba cache, a 0.1 s run): {time.perf_counter() - t0:.2f} s")

    serial, rows = _sweep(spec, 1)
    runs = [r["wall_s"] for r in rows]
    print(
        f"serial:         {serial:7.2f} s  ({serial / args.n:.3f} s/run; "
        f"median run {statistics.median(runs):.3f} s)"
        f"  [{_load()}]"
    )
    pooled, prow = _sweep(spec, args.workers)
    print(
        f"{args.workers} workers:      {pooled:7.2f} s  speed-up {serial / pooled:.2f}x "
        f"(start-up and warm-up of the workers included)  [{_load()}]"
    )
    same = [
        {k: v for k, v in r.items() if k not in ("wall_s", "wall_time_s", "realtime_factor")} for r in rows
    ]
    same_p = [
        {k: v for k, v in r.items() if k not in ("wall_s", "wall_time_s", "realtime_factor")} for r in prow
    ]
    assert same == same_p, "the pool's figures differ from the serial ones"

    # the cost of a run beyond its own stepping: a sweep of short runs against separate processes
    short = _spec(args.n, 2.0)
    s_wall, s_rows = _sweep(short, 1)
    s_run = statistics.median(r["wall_s"] for r in s_rows)
    with tempfile.TemporaryDirectory(prefix="bench_sweep_run_") as tmp:
        cmd = [
            sys.executable,
            "-m",
            "uuvtransport.cli",
            "run",
            "single_lift",
            "--duration",
            "2",
            "--seed",
            "1",
        ]
        walls = []
        for k in range(3):
            t0 = time.perf_counter()
            subprocess.run([*cmd, "--out", str(Path(tmp) / str(k))], check=True, capture_output=True)
            walls.append(time.perf_counter() - t0)
    proc = statistics.median(walls)
    print(
        f"per run (2 s simulated): in a sweep {s_wall / args.n:.3f} s (the run itself {s_run:.3f} s, "
        f"overhead {s_wall / args.n - s_run:.3f} s); one `uuvtransport run` process {proc:.3f} s "
        f"(overhead {proc - s_run:.3f} s)  [{_load()}]"
    )

    if args.no_ray:
        return
    try:
        import ray
    except ImportError:
        print("ray: not installed (pip install 'uuvtransport[ray]')")
        return
    ray_wall, rrows = _sweep(spec, args.workers, ray="local")
    t0 = time.perf_counter()
    ray.init(num_cpus=args.workers, include_dashboard=False, log_to_driver=False, configure_logging=False)
    init = time.perf_counter() - t0
    try:
        ray_warm, _ = _sweep(spec, args.workers, ray="local")  # joins the cluster started above
    finally:
        ray.shutdown()
    same_r = [
        {k: v for k, v in r.items() if k not in ("wall_s", "wall_time_s", "realtime_factor")} for r in rrows
    ]
    assert same == same_r, "Ray's figures differ from the pool's"
    print(
        f"ray ({args.workers} CPUs):   {ray_wall:7.2f} s  ({ray_wall / pooled - 1:+.0%} against the pool; "
        f"ray.init {init:.2f} s; on a started cluster {ray_warm:.2f} s, {ray_warm / pooled - 1:+.0%})"
        f"  [{_load()}]"
    )


if __name__ == "__main__":
    main()
