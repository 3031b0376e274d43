"""Soak run: an hour of simulated time in open water with random disturbances, in one run.

    python benchmarks/soak.py [--soak-duration S] [--out DIR]

Every 5 simulated minutes it records the process's RSS and the wall time of the last chunk; it
checks that RSS at the end is within 20 MB of RSS after the first quarter, that the last quarter's
wall time per simulated second is within 1.3 × the first quarter's, and that the log reads back
(`read_run`) to its last tick. Prints a table and the checks; exit status 0 when all pass, 2 for a
bad duration. Run on demand (about a minute); the `slow` test tests/test_soak.py runs it too. (It
was `uuvtransport regression --soak` until issue 24: a benchmark of the loop, not a regression case.)
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uuvtransport.config.schema import Scenario, parse_scenario


@dataclass
class SoakResult:
    """The soak run's checkpoints and checks.

    Attributes:
        chunks: per checkpoint: sim_t_s, wall_s (since the start), chunk_wall_s, s_per_sim_s
            (wall time per simulated second in the chunk), rss_mb.
        checks: name -> (passed, words).
        log_ticks: state messages read back from the log.
        summary: the run's summary.
    """

    chunks: list[dict[str, float]]
    checks: dict[str, tuple[bool, str]]
    log_ticks: int
    summary: dict[str, Any]

    @property
    def passed(self) -> bool:
        return all(ok for ok, _ in self.checks.values())


def _rss_mb() -> float:
    """This process's resident set size now, MB (from /proc; the peak from getrusage elsewhere)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def soak_scenario(duration_s: float = 3600.0) -> Scenario:
    """The soak's scenario: one hook, no obstacles, the paper's controller, random 1 N disturbances."""
    return parse_scenario(
        {
            "name": "soak",
            "description": "Soak: an hour in open water with random bounded disturbances.",
            "seed": 5,
            "duration_s": duration_s,
            "payload": {"variant": "single"},
            "controller": {"kind": "paper_tuned"},
            "disturbance": {"amplitude_n": 1.0, "period_s": 2.0},
            # far enough that the payload (0.45 m/s) never gets there
            "planner": {"goal_m": [0.7 * 0.45 * duration_s + 100.0, 0.7 * 0.45 * duration_s + 100.0, 0.0]},
        },
        "<soak>",
    )


def soak(
    duration_s: float = 3600.0,
    chunk_s: float = 300.0,
    out_dir: str | Path | None = None,
    rss_drift_mb: float = 20.0,
    step_growth: float = 1.3,
) -> SoakResult:
    """Run the soak scenario once for `duration_s`, checking memory and step time every `chunk_s`.

    Checks: RSS at the end ≤ RSS at the end of the first quarter + `rss_drift_mb`; wall time per
    simulated second of the last quarter's fastest chunk ≤ `step_growth` × the first quarter's; the log
    reads back (`read_run`) with every tick up to the end.
    """
    from uuvtransport.io.log import read_run
    from uuvtransport.sim.loop import run

    sc = soak_scenario(duration_s)
    chunks: list[dict[str, float]] = []
    w0 = time.perf_counter()
    state = {"next": chunk_s, "last_wall": w0, "last_t": 0.0}
    # MuJoCo's clock adds the timestep up, so after an hour of 1/140 s steps it sits ~1e-7 s off the
    # round number: a checkpoint is due within half a control tick of it
    due = 0.5 / sc.sim.control_rate_hz

    def on_tick(t: float, model: Any, data: Any) -> None:  # noqa: ARG001
        if t + due >= state["next"]:
            now = time.perf_counter()
            chunks.append(
                {
                    "sim_t_s": round(t, 6),
                    "wall_s": now - w0,
                    "chunk_wall_s": now - state["last_wall"],
                    "s_per_sim_s": (now - state["last_wall"]) / (t - state["last_t"]),
                    "rss_mb": _rss_mb(),
                }
            )
            state["next"] += chunk_s
            state["last_wall"], state["last_t"] = now, t

    tmp = tempfile.TemporaryDirectory(prefix="uuvtransport-soak-") if out_dir is None else None
    out = Path(tmp.name if tmp is not None else out_dir)  # type: ignore[arg-type]
    try:
        res = run(
            sc,
            out,
            progress=False,
            on_tick=on_tick,
            command_line="benchmarks/soak.py",
            trace=False,  # an hour of per-tick rows is expected memory, not a leak: the soak looks for leaks
        )
        t_read = time.perf_counter()
        rec = read_run(out / "run.mcap")
        read_s = time.perf_counter() - t_read
    finally:
        if tmp is not None:
            tmp.cleanup()
    n = len(chunks)
    q = max(1, n // 4)
    first = chunks[:q]
    checks: dict[str, tuple[bool, str]] = {}
    if n >= 2:
        rss_a, rss_b = first[-1]["rss_mb"], chunks[-1]["rss_mb"]
        checks["memory"] = (
            rss_b <= rss_a + rss_drift_mb,
            f"RSS {rss_a:.1f} MB after the first quarter, {rss_b:.1f} MB at the end "
            f"(drift {rss_b - rss_a:+.1f} MB, allowed {rss_drift_mb:g})",
        )
        checks["step_time"] = step_time_check(chunks, step_growth)
    else:
        checks["chunks"] = (False, f"only {n} checkpoints; need a duration of at least 2 chunks")
    dt_log = 1.0 / sc.sim.log_rate_hz
    expected = int(math.ceil(duration_s / (sc.sim.timestep_s * sc.substeps) - 1e-9)) // sc.log_every
    checks["log"] = (
        abs(len(rec.t) - expected) <= 1 and float(rec.t[-1]) >= duration_s - 2 * dt_log,
        f"{len(rec.t)} state messages read back in {read_s:.1f} s, up to t = {float(rec.t[-1]):.1f} s",
    )
    checks["status"] = (res.summary["status"] == "timeout", f"status {res.summary['status']}")
    return SoakResult(chunks, checks, len(rec.t), res.summary)


def step_time_check(chunks: list[dict[str, float]], step_growth: float = 1.3) -> tuple[bool, str]:
    """The soak's step-time check on its checkpoints (`sim_t_s`, `chunk_wall_s` each, s): the last
    quarter's fastest chunk, in wall time per simulated second, within `step_growth` × the first's."""
    q = max(1, len(chunks) // 4)
    ra = _per_sim_s(chunks[:q], chunks)
    rb = _per_sim_s(chunks[-q:], chunks)
    return (
        rb <= step_growth * ra,
        f"{ra * 1e3:.2f} ms wall per simulated s in the first quarter's fastest chunk, "
        f"{rb * 1e3:.2f} in the last's (× {rb / ra:.3f}, allowed × {step_growth:g})",
    )


def _per_sim_s(sel: list[dict[str, float]], all_chunks: list[dict[str, float]]) -> float:
    """Wall time per simulated second of the fastest of some chunks.

    The fastest, not the mean: a growth in step time (a leak, a list that grows) slows every later
    chunk, while a hiccup of the machine (another process, a disk flush) slows only some; with chunks
    of ~2.5 s, a hiccup of a few seconds would move a quarter's mean past the allowed growth.
    """
    starts = {id(c): (all_chunks[i - 1]["sim_t_s"] if i else 0.0) for i, c in enumerate(all_chunks)}
    return min(c["chunk_wall_s"] / (c["sim_t_s"] - starts[id(c)]) for c in sel)


def format_soak(r: SoakResult) -> str:
    """The soak's checkpoints and checks as text."""
    lines = ["sim t (s)  wall (s)  chunk wall (s)  ms wall / sim s  RSS (MB)"]
    for c in r.chunks:
        lines.append(
            f"{c['sim_t_s']:9.0f}  {c['wall_s']:8.1f}  {c['chunk_wall_s']:14.2f}  "
            f"{c['s_per_sim_s'] * 1e3:15.2f}  {c['rss_mb']:8.1f}"
        )
    for name, (ok, words) in r.checks.items():
        lines.append(f"{'pass' if ok else 'FAIL'}  {name}: {words}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="benchmarks/soak.py", description="The soak run: an hour simulated.")
    p.add_argument("--soak-duration", type=float, default=3600.0, metavar="S", help="soak length, s")
    p.add_argument("--out", default=None, metavar="DIR", help="keep the run in DIR")
    args = p.parse_args(argv)
    if not (args.soak_duration > 0 and math.isfinite(args.soak_duration)):
        print(f"soak: error: --soak-duration: expected a positive duration, got {args.soak_duration}",
              file=sys.stderr)  # fmt: skip
        return 2
    r = soak(args.soak_duration, out_dir=args.out)
    print(format_soak(r))
    return 0 if r.passed else 1


if __name__ == "__main__":
    sys.exit(main())
