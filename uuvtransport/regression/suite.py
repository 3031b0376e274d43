"""The regression suite on cable-tension disturbance (issue 6): run the cases, compare with their bounds.

Each case is a scenario file in `scenarios/regression/` (`CASE.toml`) with its bounds beside it
(`CASE.bounds.toml`). A bound is a real run's measured figure plus a stated margin; the suite
fails when a change makes a figure worse than its bound. The figures:

- outcomes, compared exactly: `status` and the broken cables (`cable_breaks`, "cable:cause");
- from summary.json (tension read every physics step): `peak_tension_n` (all cables, the whole
  run, so the short spikes of snatch loads are in it), `snatch_peak_n` (the largest rise within
  0.5 s, any cable), `slack_intervals`,
  `slack_time_s` and `time_above_threshold_s` (summed over the cables), `final_goal_distance_m`,
  and `recovery_time_s` after each event (edge errors back under tolerance for 2 s);
- from the run's log (every control tick, the cases log at 20 Hz), counting only t ≥ `settle_s`
  (the initial settling from the random start is left out): `max_edge_error_after_settle_m`,
  `rms_edge_error_after_settle_m` and `sustained_tension_after_settle_n` (the largest 1 s mean
  tension of any cable: the sustained load, which a sampled snatch spike barely moves).
- with sensing on (summary.json's `sensing`): `nav_position_rms_m`, `nav_position_max_m` and
  `nav_heading_rms_deg` (the navigation filter's error against the truth, every control tick) and
  `thruster_energy_wh` (the fleet's, two-sided: within 0.9-1.1 × measured ∓ 0.1 W·h).

Margins (`MARGINS`): upper bounds are measured × 1.25 plus a small absolute slack; the goal
distance may grow by 20 % of the progress made plus 0.5 m; slack-interval counts by 50 % plus 3.
A recovery that was not reached when the bounds were made (`"none"`) is not required.
Two-sided figures (`LOWER_MARGINS`): where a move either way is a change to review, not only a
worsening, a figure also has a lower bound. The sustained tension is held within ±3 % (a cable
model, a tension readout or a load share that moves it by 5 % either way is reported), the peak
and snatch tensions above 0.8 × measured (a fall of more than a fifth is a change too).

The room's modules: `cases` (the folder and its bounds files), `figures` (a run's figures),
`bounds` (margins, bounds files, the comparison), this module (the runs and the table) and
`command` (`uuvtransport regression`). The soak run is `benchmarks/soak.py`.

Commands:

    uuvtransport regression [--fast] [--json FILE] [--out DIR] [-j N] [CASE...]
    uuvtransport regression --update-bounds [CASE...]   # re-measure, rewrite bounds
    python -m uuvtransport.regression.suite ...          # the same command

Exit status 0 when every figure is within its bound, 1 otherwise, 2 for bad input. `--update-bounds`
is how the bounds are regenerated after a controller, gain or model change: it re-runs the cases
and rewrites each bounds file's measured figures and bounds, keeping the case's settings (`fast`,
`settle_s`) and its stated outcome (`[expect]`); a run whose outcome contradicts `[expect]` is
still reported as a failure (edit `[expect]` by hand if the new outcome is intended).
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import json
import signal
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from uuvtransport import signals
from uuvtransport.config.schema import Scenario, ScenarioError
from uuvtransport.errors import OutputError, WriteFailed
from uuvtransport.io import safe

# the room's public names, importable from here as before the split (issue 24)
from uuvtransport.regression.bounds import (
    GOAL_PROGRESS_MARGIN,
    LOWER_MARGINS,
    MARGINS,
    Row,
    compare,
    make_bounds,
    write_bounds,
)
from uuvtransport.regression.cases import (
    DEFAULT_SETTLE_S,
    FAST_MAX_DURATION_S,
    bounds_path,
    case_settings,
    cases_dir,
    installed,
    is_fast,
    list_cases,
)
from uuvtransport.regression.command import DESCRIPTION, PROG, Parser, add_arguments
from uuvtransport.regression.figures import SUSTAIN_WINDOW_S, measure

__all__ = [
    "MARGINS",
    "LOWER_MARGINS",
    "GOAL_PROGRESS_MARGIN",
    "DEFAULT_SETTLE_S",
    "FAST_MAX_DURATION_S",
    "SUSTAIN_WINDOW_S",
    "Row",
    "CaseResult",
    "SuiteResult",
    "cases_dir",
    "list_cases",
    "measure",
    "make_bounds",
    "compare",
    "run_case",
    "run_suite",
    "format_table",
    "run",
    "main",
]


@dataclass
class CaseResult:
    """A case's rows, plus its run's summary and the bounds it was held to."""

    case: str
    fast: bool
    rows: list[Row]
    summary: dict[str, Any] = field(default_factory=dict)
    wall_s: float = 0.0

    @property
    def passed(self) -> bool:
        return all(r.passed for r in self.rows)

    @property
    def failures(self) -> list[Row]:
        return [r for r in self.rows if not r.passed]


@dataclass
class SuiteResult:
    """All cases' results."""

    cases: list[CaseResult]
    wall_s: float = 0.0

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.cases)

    @property
    def rows(self) -> list[Row]:
        return [r for c in self.cases for r in c.rows]

    def failed_cases(self) -> list[str]:
        return [c.case for c in self.cases if not c.passed]

    def as_dict(self) -> dict[str, Any]:
        return {
            "passed": self.passed,
            "wall_s": self.wall_s,
            "date": datetime.date.today().isoformat(),
            "cases": [
                {
                    "case": c.case,
                    "fast": c.fast,
                    "passed": c.passed,
                    "wall_s": c.wall_s,
                    "status": c.summary.get("status"),
                    "rows": [r.as_dict() for r in c.rows],
                }
                for c in self.cases
            ],
        }


# ------------------------------------------------------------------------------------------- runs


def _measure_job(
    directory: str, case: str, out_dir: str, transform: Callable[[Scenario], Scenario] | None
) -> tuple[dict[str, Any], float]:
    """One case, run in a worker process (or in this one): (measured figures, wall time)."""
    sc, old = case_settings(Path(directory), case)
    if transform is not None:
        sc = transform(sc)
    settle = float((old or {}).get("settle_s", DEFAULT_SETTLE_S))
    t0 = time.perf_counter()
    try:
        m = measure(sc, settle, Path(out_dir) / case)
    except Exception as exc:  # noqa: BLE001 - a case that crashes is a failed case, not a crashed suite
        m = {"_error": f"{exc.__class__.__name__}: {exc}", "_summary": {}}
    return m, time.perf_counter() - t0


def _measure_item(
    args: tuple[str, str, str, Callable[[Scenario], Scenario] | None],
) -> tuple[dict[str, Any], float]:
    return _measure_job(*args)


def run_case(
    case: str,
    *,
    directory: Path | None = None,
    out_dir: str | Path | None = None,
    transform: Callable[[Scenario], Scenario] | None = None,
) -> CaseResult:
    """Run one case in this process and compare it with its bounds.

    Args:
        case: the case's name.
        directory: the cases' folder (default: the shipped one).
        out_dir: where its run goes (DIR/CASE/run.mcap); a temporary folder when None.
        transform: applied to the loaded scenario first (e.g. to weaken the controller in a test).
    """
    return run_suite(
        [case], out_dir=out_dir, directory=directory, transform=transform, jobs=1, quiet=True
    ).cases[0]


def run_suite(
    names: Sequence[str] | None = None,
    fast_only: bool = False,
    update_bounds: bool = False,
    out_dir: str | Path | None = None,
    json_path: str | Path | None = None,
    *,
    directory: Path | None = None,
    jobs: int = 2,
    transform: Callable[[Scenario], Scenario] | None = None,
    quiet: bool = True,
) -> SuiteResult:
    """Run the regression cases and compare each figure with its bound.

    Args:
        names: cases to run (default: all in the folder).
        fast_only: only the cases marked `fast` in their bounds files.
        update_bounds: re-measure and rewrite each case's bounds file (then compare with the new bounds).
        out_dir: keep each case's run in DIR/CASE/ (default: a temporary folder, removed).
        json_path: also write the results there as JSON.
        directory: the cases' folder (default: the shipped `scenarios/regression/`).
        jobs: worker processes (1 runs in this process); the figures do not depend on it.
        transform: applied to each loaded scenario (must be picklable when jobs > 1).
        quiet: do not print a line per finished case.

    Raises:
        ScenarioError: for an unknown case or an invalid case or bounds file.
    """
    d = Path(directory) if directory is not None else cases_dir()
    known = list_cases(d)
    selected = list(names) if names else known
    for n in selected:
        if n not in known:
            raise ScenarioError(d / f"{n}.toml", "", f"no such regression case (known: {', '.join(known)})")
    settings = {n: case_settings(d, n) for n in selected}
    if fast_only:
        selected = [n for n in selected if is_fast(settings[n][0], settings[n][1])]
    t0 = time.perf_counter()
    tmp = tempfile.TemporaryDirectory(prefix="uuvtransport-regression-") if out_dir is None else None
    out = Path(tmp.name if tmp is not None else out_dir)  # type: ignore[arg-type]
    # the one signal policy: a stop ends the runs in flight (their logs close whole), runs no more
    # cases, and raises `signals.Interrupted`; no bounds file and no results file is written then
    with contextlib.ExitStack() as stack:
        stack.enter_context(signals.deferred())
        if tmp is not None:
            stack.callback(tmp.cleanup)
        else:
            # DIR and DIR/CASE must be real folders (io.safe): checked before any case runs
            with safe.OutFolder(out, what="the regression runs") as folder:
                for n in selected:
                    folder.sub(n).close()
        done: dict[str, tuple[dict[str, Any], float]] = {}
        if jobs <= 1 or len(selected) <= 1:
            for n in selected:
                if signals.received() is not None:
                    break
                done[n] = _measure_job(str(d), n, str(out), transform)
                if not quiet:
                    print(f"  {n}: {done[n][1]:.1f} s", file=sys.stderr)
        else:
            from uuvtransport.sweep.engine import imap_unordered  # the one pool (warmed workers)

            args = [(str(d), n, str(out), transform) for n in selected]
            for i, r in imap_unordered(_measure_item, args, workers=jobs):
                if signals.received() is not None:
                    continue  # a run a stop signal ended: not a case result
                done[selected[i]] = r
                if not quiet:
                    print(f"  {selected[i]}: {r[1]:.1f} s", file=sys.stderr)
        got = signals.received()
        if got is not None:
            raise signals.Interrupted(got)
    results = []
    for n in selected:  # in the requested order, whatever order the workers finished in
        sc, old = settings[n]
        m, wall = done[n]
        if transform is not None:
            sc = transform(sc)
        if "_error" in m:
            rows = [Row(n, "run", m["_error"], "completes", False, "the run raised")]
            results.append(CaseResult(n, is_fast(sc, old), rows, {}, wall))
            continue
        if update_bounds:
            new = make_bounds(n, sc, m, old)
            write_bounds(bounds_path(d, n), n, new)
            if not quiet:
                print(f"  {n}: rewrote {bounds_path(d, n)}", file=sys.stderr)
            old = new
        if old is None:
            rows = [Row(n, "bounds", "missing", str(bounds_path(d, n)), False, "run --update-bounds")]
        else:
            rows = compare(n, m, old)
        results.append(CaseResult(n, is_fast(sc, old), rows, m["_summary"], wall))
    suite = SuiteResult(results, time.perf_counter() - t0)
    if json_path is not None:
        safe.write_text(json_path, json.dumps(suite.as_dict(), indent=2, default=float) + "\n")
    return suite


# ------------------------------------------------------------------------------------------ table


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, list):
        return "[" + ", ".join(map(str, v)) + "]"
    return str(v)


def format_table(suite: SuiteResult) -> str:
    """The results as a plain-text table: case, metric, measured, bound, pass/fail."""
    head = ("case", "metric", "measured", "bound", "result")
    body = []
    for c in suite.cases:
        for r in c.rows:
            rel = "=" if r.metric in ("status", "cable_breaks") else "≤"
            bound = r.bound if r.bound == "none" else f"{rel} {_fmt(r.bound)}"
            if r.lower is not None and r.bound != "none":
                bound = f"{_fmt(r.lower)} … {_fmt(r.bound)}"
            body.append((c.case, r.metric, _fmt(r.measured), bound, "pass" if r.passed else "FAIL"))
    widths = [max(len(x[i]) for x in [head, *body]) for i in range(len(head))]
    line = "  ".join("-" * w for w in widths)
    out = ["  ".join(h.ljust(w) for h, w in zip(head, widths, strict=True)), line]
    out += ["  ".join(x.ljust(w) for x, w in zip(row, widths, strict=True)) for row in body]
    n_fail = sum(not r.passed for r in suite.rows)
    out += [
        line,
        f"{len(suite.cases)} cases, {len(suite.rows)} figures: "
        + ("all within bounds" if suite.passed else f"{n_fail} FAILED in {', '.join(suite.failed_cases())}")
        + f" ({suite.wall_s:.1f} s)",
    ]
    return "\n".join(out)


# -------------------------------------------------------------------------------------------- command


def run(args: argparse.Namespace) -> int:
    """Run the parsed command: the cases, the table on stdout, the results file; the exit status."""
    from uuvtransport.config.outputs import check_out_dir, check_out_file

    try:
        if args.json is not None:
            check_out_file(args.json, "--json")
        if args.out is not None:
            check_out_dir(args.out, "--out")
        if args.jobs < 1:
            raise ScenarioError("--jobs", "", f"expected at least 1 worker, got {args.jobs}")
        if args.update_bounds and installed(cases_dir()):
            raise ScenarioError(
                cases_dir(),
                "",
                "--update-bounds rewrites the shipped bounds files, and these are in an installed "
                "package; expected a source checkout (run it from the repository)",
            )
        suite = run_suite(
            args.cases or None,
            fast_only=args.fast,
            update_bounds=args.update_bounds,
            out_dir=args.out,
            json_path=args.json,
            jobs=args.jobs,
            quiet=False,
        )
    except ScenarioError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    except OutputError as exc:
        # a folder that cannot be used is bad input (2); a write that failed midway is not (1)
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 1 if isinstance(exc, WriteFailed) else 2
    except KeyboardInterrupt as exc:
        print(f"{PROG}: interrupted", file=sys.stderr)
        if isinstance(exc, signals.Interrupted):
            return exc.exit_status
        got = signals.received()
        return signals.exit_status(got if got is not None else signal.SIGINT)
    print(format_table(suite))
    if args.json:
        print(f"wrote {args.json}")
    return 0 if suite.passed else 1


def main(argv: list[str] | None = None, *, _exiting: bool = False) -> int:
    """The command on its own, on `argv` (default sys.argv[1:]); returns the exit status.

    It holds the one signal policy (`uuvtransport.signals`): SIGINT, SIGTERM or SIGHUP stops it
    with 130, 143 or 129, the runs in flight closed whole, no results or bounds file written.
    """
    with signals.policy(keep_ignoring=_exiting):
        p = Parser(prog=PROG, description=DESCRIPTION)
        add_arguments(p)
        try:
            args = p.parse_args(argv)
        except SystemExit as exc:  # --help, or a bad argument (already reported in one line)
            return int(exc.code or 0)
        return run(args)


if __name__ == "__main__":
    sys.exit(main(_exiting=True))
