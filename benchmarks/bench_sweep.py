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
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from uuvtransport.sweep import parse_sweep, run_sweep
from uuvtransport.sweep.engine import warm

TIMING = ("wall_s", "wall_time_s", "realtime_factor")  # columns that depend on the machine, not the run


def _spec(n: int, duration: float):
    return parse_sweep(
        {
            "base": "single_lift",
            "overrides": {"duration_s": duration, "controller.kind": "paper"},
            "grid": {"seed": {"range": [1, n + 1]}},
        }
    )


CPU: dict[str, list[float]] = {}  # CPU seconds of each sweep (this process and its reaped children)


def _cpu() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def _sweep(spec, workers: int, ray: str | None = None, name: str = "") -> tuple[float, list[dict]]:
    with tempfile.TemporaryDirectory(prefix="bench_sweep_") as tmp:
        c0 = _cpu()
        t0 = time.perf_counter()
        res = run_sweep(spec, tmp, workers=workers, ray=ray, progress=False, make_figure=False)
        wall = time.perf_counter() - t0
        if name:
            CPU.setdefault(name, []).append(_cpu() - c0)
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
    ap.add_argument(
        "--repeat", type=int, default=3, help="rounds of serial, pool, Ray; the best of each kept"
    )
    ap.add_argument("--no-ray", action="store_true")
    args = ap.parse_args()
    spec = _spec(args.n, args.duration)
    print(
        f"{args.n} runs of single_lift, {args.duration:g} s simulated each; {os.cpu_count()} cores; {_load()}"
    )

    t0 = time.perf_counter()
    warm()
    warm_s = time.perf_counter() - t0
    print(f"warm-up in this process (numba's cache, a 0.1 s run): {warm_s:.2f} s")

    try:
        import ray
    except ImportError:
        ray = None
        print("ray: not installed (pip install 'uuvtransport[ray]'); the Ray figures are left out")
    use_ray = ray is not None and not args.no_ray

    # rounds of serial, pooled and Ray sweeps, each one's best kept: the neighbours' load comes and goes
    times: dict[str, list[float]] = {"serial": [], "pool": [], "ray": []}
    figures: dict[str, list[dict]] = {}
    for k in range(args.repeat):
        for name, workers, backend in (
            ("serial", 1, None),
            ("pool", args.workers, None),
            ("ray", args.workers, "local"),
        ):
            if name == "ray" and not use_ray:
                continue
            w, rows = _sweep(spec, workers, backend, name)
            times[name].append(w)
            figures[name] = [{c: v for c, v in r.items() if c not in TIMING} for r in rows]
            if name == "serial":
                runs = [r["wall_s"] for r in rows]
            if name == "pool":
                busy = sum(r["wall_s"] for r in rows) / (args.workers * w)  # the workers' share spent running
        print(
            f"round {k + 1}: "
            + ", ".join(f"{n} {t[-1]:.2f} s" for n, t in times.items() if t)
            + f"  [{_load()}]"
        )
    assert all(f == figures["serial"] for f in figures.values()), "the backends' figures differ"
    serial, pooled = min(times["serial"]), min(times["pool"])
    print(
        f"serial:    best {serial:6.2f} s  ({serial / args.n:.3f} s/run; "
        f"the median run {statistics.median(runs):.3f} s)"
    )
    print(
        f"{args.workers} workers: best {pooled:6.2f} s  speed-up {serial / pooled:.2f}x "
        f"(the workers' start-up included); {(serial + warm_s) / pooled:.2f}x against a cold serial sweep "
        f"(its warm-up counted, as `uuvtransport sweep --workers 1` pays it); workers busy {busy:.0%} "
        "of the last pool's wall time"
    )

    if "pool" in CPU:
        cs, cp = min(CPU["serial"]), min(CPU["pool"])
        print(
            f"CPU time (this process and its workers, best of each): serial {cs:.2f} s, "
            f"{args.workers} workers {cp:.2f} s ({100 * (cp / cs - 1):+.1f} %: the workers' own start-up; "
            "the serial sweep ran warmed)"
        )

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
    if not use_ray:
        return
    t0 = time.perf_counter()
    ray.init(num_cpus=args.workers, include_dashboard=False, log_to_driver=False, configure_logging=False)
    init = time.perf_counter() - t0
    ray.shutdown()
    best = min(times["ray"])
    print(
        f"ray ({args.workers} CPUs): best {best:6.2f} s  ({best / pooled - 1:+.0%} against the pool; "
        f"ray.init alone {init:.2f} s of it)"
    )


if __name__ == "__main__":
    main()
