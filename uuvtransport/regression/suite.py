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

Commands:

    python -m uuvtransport.regression.suite [--fast] [--json FILE] [--out DIR] [-j N] [CASE...]
    python -m uuvtransport.regression.suite --update-bounds [CASE...]   # re-measure, rewrite bounds
    python -m uuvtransport.regression.suite --soak [--soak-duration S]   # the hour-long soak run

Exit status 0 when every figure is within its bound, 1 otherwise, 2 for bad input. `--update-bounds`
is how the bounds are regenerated after a controller, gain or model change: it re-runs the cases
and rewrites each bounds file's measured figures and bounds, keeping the case's settings (`fast`,
`settle_s`) and its stated outcome (`[expect]`); a run whose outcome contradicts `[expect]` is
still reported as a failure (edit `[expect]` by hand if the new outcome is intended).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import datetime
import json
import math
import signal
import sys
import sysconfig
import tempfile
import time
import tomllib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from uuvtransport import signals
from uuvtransport.config.schema import Scenario, ScenarioError, load_scenario, parse_scenario
from uuvtransport.errors import OutputError, WriteFailed
from uuvtransport.io import safe
from uuvtransport.paths import resource_path

__all__ = [
    "MARGINS",
    "LOWER_MARGINS",
    "DEFAULT_SETTLE_S",
    "FAST_MAX_DURATION_S",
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
    "soak",
    "SoakResult",
    "main",
]

SUSTAIN_WINDOW_S = 1.0  # s: the sustained tension is the largest mean over this window
DEFAULT_SETTLE_S = 15.0  # s: after-settling figures start here unless the bounds file says otherwise
FAST_MAX_DURATION_S = 25.0  # s simulated: a new case this short is marked fast
_EPS = 1e-9

# metric -> (scale, absolute slack, unit): bound = measured × scale + slack
MARGINS: dict[str, tuple[float, float, str]] = {
    "peak_tension_n": (1.25, 5.0, "N"),
    "snatch_peak_n": (1.25, 5.0, "N"),
    "sustained_tension_after_settle_n": (1.03, 0.0, "N"),  # two-sided: see LOWER_MARGINS
    "slack_intervals": (1.5, 3.0, ""),  # a count that chatters as a cable snaps taut: wider
    "slack_time_s": (1.25, 0.5, "s"),
    "time_above_threshold_s": (1.25, 0.5, "s"),
    "max_edge_error_after_settle_m": (1.25, 0.02, "m"),
    "rms_edge_error_after_settle_m": (1.25, 0.01, "m"),
    "recovery_time_s": (1.25, 1.0, "s"),
    # cases with sensing on (summary.json's `sensing`): the navigation error against the truth
    "nav_position_rms_m": (1.25, 0.05, "m"),
    "nav_position_max_m": (1.25, 0.1, "m"),
    "nav_heading_rms_deg": (1.25, 0.2, "deg"),
    "thruster_energy_wh": (1.1, 0.1, "W·h"),  # two-sided: see LOWER_MARGINS
}
GOAL_PROGRESS_MARGIN = (0.2, 0.5)  # the final goal distance may grow by 20 % of the progress + 0.5 m
# metric -> scale: the figures held from below too, lower bound = measured × scale (a move either way
# is a change to review: the sustained tension within ±3 %, the peaks above 0.8 × measured)
LOWER_MARGINS: dict[str, float] = {
    "sustained_tension_after_settle_n": 0.97,
    "peak_tension_n": 0.8,
    "snatch_peak_n": 0.8,
    "thruster_energy_wh": 0.9,
}


# ------------------------------------------------------------------------------------------ cases


def cases_dir() -> Path:
    """The folder of the shipped regression cases (`scenarios/regression/`)."""
    return resource_path("scenarios", "regression")


def list_cases(directory: Path | None = None) -> list[str]:
    """The case names (scenario stems) in the folder, sorted."""
    d = directory or cases_dir()
    return sorted(p.name[: -len(".toml")] for p in d.glob("*.toml") if not p.name.endswith(".bounds.toml"))


def _bounds_path(directory: Path, case: str) -> Path:
    return directory / f"{case}.bounds.toml"


def _load_bounds(directory: Path, case: str) -> dict[str, Any] | None:
    p = _bounds_path(directory, case)
    if not p.exists():
        return None
    try:
        return tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(p, "", f"expected valid TOML ({exc})") from None


# ---------------------------------------------------------------------------------------- measure


def measure(sc: Scenario, settle_s: float, out_dir: str | Path) -> dict[str, Any]:
    """Run a case and return its figures (see the module's docstring), JSON-able.

    Args:
        sc: the case's scenario.
        settle_s: the after-settling figures count from this time, s.
        out_dir: where the run's log and summary go.
    """
    from uuvtransport.sim.loop import run

    res = run(sc, out_dir, progress=False, command_line="uuvtransport.regression.suite")
    s = res.summary
    assert res.result is not None
    tr = res.result.trace
    # the figures are taken at the log rate (every log_every-th tick), as the bounds were measured
    t, error, tension = (a[:: sc.log_every] for a in (tr.t, tr.edge_error, tr.tension))
    after = t >= settle_s - _EPS
    err = np.abs(error[after]) if after.any() else np.zeros((0, error.shape[1]))
    cables = s["cables"]
    start = np.asarray(sc.planner.start_m, dtype=float)
    goal = np.asarray(sc.planner.goal_m, dtype=float)
    m: dict[str, Any] = {
        "status": s["status"],
        "cable_breaks": [f"{b['cable']}:{b['cause']}" for b in s["cable_breaks"]],
        "peak_tension_n": float(s["max_cable_tension_n"]),
        "snatch_peak_n": max((c["snatch_peak_n"] for c in cables), default=0.0),
        "sustained_tension_after_settle_n": _sustained(t[after], tension[after]),
        "slack_intervals": int(sum(c["slack_intervals"] for c in cables)),
        "slack_time_s": float(sum(c["slack_time_s"] for c in cables)),
        "time_above_threshold_s": float(sum(c["time_above_threshold_s"] for c in cables)),
        "max_edge_error_after_settle_m": float(err.max()) if err.size else 0.0,
        "rms_edge_error_after_settle_m": float(np.sqrt(np.mean(err**2))) if err.size else 0.0,
        "final_goal_distance_m": float(s["final_goal_distance_m"]),
        "start_goal_distance_m": float(np.linalg.norm(goal - start)),
    }
    for k, e in enumerate(s["events"]):
        m[f"recovery_time_s.{k + 1}_{e['type']}"] = e["recovery_time_s"]
    sens = s.get("sensing")
    if sens is not None:  # present only in runs with sensing on: their navigation and energy figures
        nav = sens["navigation"]
        if sc.navigation.kind == "filter":
            m["nav_position_rms_m"] = float(nav["position_rms_m"])
            m["nav_position_max_m"] = float(nav["position_max_m"])
            m["nav_heading_rms_deg"] = math.degrees(float(nav["heading_rms_rad"]))
        if sens["thruster_energy_total_wh"] is not None:
            m["thruster_energy_wh"] = float(sens["thruster_energy_total_wh"])
    m["_summary"] = s
    return m


def _sustained(t: np.ndarray, tension: np.ndarray, window_s: float = SUSTAIN_WINDOW_S) -> float:
    """The largest mean tension of any cable over `window_s`, N (a sampled snatch spike barely moves it)."""
    if len(t) < 2:
        return float(tension.max()) if tension.size else 0.0
    w = max(1, min(len(t), int(round(window_s / float(t[1] - t[0])))))
    c = np.cumsum(np.vstack([np.zeros((1, tension.shape[1])), tension]), axis=0)
    return float(((c[w:] - c[:-w]) / w).max())


def _bound_of(metric: str, measured: float | None, start_goal: float) -> tuple[float | None, str]:
    """(bound, margin in words) for a measured figure."""
    if metric == "final_goal_distance_m":
        a, b = GOAL_PROGRESS_MARGIN
        assert measured is not None
        progress = max(0.0, start_goal - measured)
        return math.ceil(
            (measured + a * progress + b) * 1e4
        ) / 1e4, f"measured + {a:g} × progress ({progress:.2f} m) + {b:g} m"
    base = metric.split(".")[0]
    scale, slack, unit = MARGINS[base]
    words = f"measured × {scale:g} + {slack:g}{(' ' + unit) if unit else ''}"
    if measured is None:
        return None, "not recovered when the bounds were made: not required"
    bound = measured * scale + slack
    if base == "slack_intervals":
        return int(math.floor(bound)), words + ", rounded down"
    return math.ceil(bound * 1e4) / 1e4, words


def make_bounds(
    case: str, sc: Scenario, measured: dict[str, Any], old: dict[str, Any] | None
) -> dict[str, Any]:
    """The bounds file's content for a case from its measured figures (keeping old settings and outcomes)."""
    import mujoco

    from uuvtransport import __version__

    old = old or {}
    expect = dict(old.get("expect", {}))
    expect.setdefault("status", measured["status"])
    expect.setdefault("cable_breaks", measured["cable_breaks"])
    metrics: dict[str, dict[str, Any]] = {}
    for k, v in measured.items():
        if k in ("status", "cable_breaks", "start_goal_distance_m") or k.startswith("_"):
            continue
        bound, words = _bound_of(k, v, measured["start_goal_distance_m"])
        metrics[k] = {
            "measured": "none" if v is None else _round(v),
            "margin": words,
            "bound": "none" if bound is None else bound,
        }
        if k in LOWER_MARGINS and v is not None:
            metrics[k]["lower_margin"] = f"measured × {LOWER_MARGINS[k]:g}"
            metrics[k]["lower"] = math.floor(float(v) * LOWER_MARGINS[k] * 1e4) / 1e4
    return {
        "case": case,
        "fast": bool(old.get("fast", sc.duration_s <= FAST_MAX_DURATION_S + _EPS)),
        "settle_s": float(old.get("settle_s", DEFAULT_SETTLE_S)),
        "generated": datetime.date.today().isoformat(),
        "generated_by": "python -m uuvtransport.regression.suite --update-bounds",
        "package_version": __version__,
        "mujoco_version": mujoco.__version__,
        "seed": sc.seed,
        "duration_s": sc.duration_s,
        "controller": sc.controller.kind,
        "expect": expect,
        "metrics": metrics,
    }


def _round(v: Any) -> Any:
    return round(float(v), 6) if isinstance(v, float) else v


# ---------------------------------------------------------------------------------------- compare


@dataclass
class Row:
    """One compared figure."""

    case: str
    metric: str
    measured: Any
    bound: Any
    passed: bool
    margin: str = ""
    lower: Any = None  # the lower bound of a two-sided figure (`LOWER_MARGINS`), else None

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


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


def compare(case: str, measured: dict[str, Any], bounds: dict[str, Any]) -> list[Row]:
    """Measured figures against a bounds file's content: one row per figure (and per missing one)."""
    rows = []
    expect = bounds.get("expect", {})
    for k in ("status", "cable_breaks"):
        if k in expect:
            rows.append(Row(case, k, measured[k], expect[k], measured[k] == expect[k], "exact"))
    metrics = bounds.get("metrics", {})
    for k, v in measured.items():
        if k in ("status", "cable_breaks", "start_goal_distance_m") or k.startswith("_"):
            continue
        b = metrics.get(k)
        if b is None:
            rows.append(Row(case, k, v, "missing", False, "no bound: run --update-bounds"))
            continue
        bound, lower = b.get("bound"), b.get("lower")
        if bound == "none":
            ok = True  # not required (it was not reached when the bounds were made)
        elif v is None:
            ok = False  # it was reached then and is not now
        else:
            ok = float(v) <= float(bound) + _EPS and (lower is None or float(v) >= float(lower) - _EPS)
        margin = b.get("margin", "") + (f"; from below {b['lower_margin']}" if "lower_margin" in b else "")
        rows.append(Row(case, k, v, bound, ok, margin, lower))
    for k in metrics:
        if k not in measured:
            rows.append(
                Row(case, k, "missing", metrics[k].get("bound"), False, "bound for a figure not measured")
            )
    return rows


# ------------------------------------------------------------------------------------------- runs


def _case_settings(directory: Path, case: str) -> tuple[Scenario, dict[str, Any] | None]:
    sc = load_scenario(directory / f"{case}.toml")
    return sc, _load_bounds(directory, case)


def _measure_job(
    directory: str, case: str, out_dir: str, transform: Callable[[Scenario], Scenario] | None
) -> tuple[dict[str, Any], float]:
    """One case, run in a worker process (or in this one): (measured figures, wall time)."""
    sc, old = _case_settings(Path(directory), case)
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
    settings = {n: _case_settings(d, n) for n in selected}
    if fast_only:
        selected = [n for n in selected if _is_fast(settings[n][0], settings[n][1])]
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
            results.append(CaseResult(n, _is_fast(sc, old), rows, {}, wall))
            continue
        if update_bounds:
            new = make_bounds(n, sc, m, old)
            _write_bounds(_bounds_path(d, n), d, n, new)
            if not quiet:
                print(f"  {n}: rewrote {_bounds_path(d, n)}", file=sys.stderr)
            old = new
        if old is None:
            rows = [Row(n, "bounds", "missing", str(_bounds_path(d, n)), False, "run --update-bounds")]
        else:
            rows = compare(n, m, old)
        results.append(CaseResult(n, _is_fast(sc, old), rows, m["_summary"], wall))
    suite = SuiteResult(results, time.perf_counter() - t0)
    if json_path is not None:
        safe.write_text(json_path, json.dumps(suite.as_dict(), indent=2, default=float) + "\n")
    return suite


def _installed(directory: Path) -> bool:
    """Whether the folder lies in an installed package (site-packages), not a source checkout."""
    d = directory.resolve()
    roots = {Path(sysconfig.get_paths()[k]).resolve() for k in ("purelib", "platlib")}
    return any(r == d or r in d.parents for r in roots) or any(
        part in ("site-packages", "dist-packages") for part in d.parts
    )


def _is_fast(sc: Scenario, bounds: dict[str, Any] | None) -> bool:
    if bounds is not None and "fast" in bounds:
        return bool(bounds["fast"])
    return sc.duration_s <= FAST_MAX_DURATION_S + _EPS


# ----------------------------------------------------------------------------------- bounds files


def _toml(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)  # a JSON string is a TOML basic string
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"cannot store {v} in a bounds file")
        return repr(v)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    raise TypeError(f"unsupported value {v!r}")


def _write_bounds(path: Path, directory: Path, case: str, b: dict[str, Any]) -> None:
    lines = [
        f"# Bounds for the regression case {case} ({case}.toml beside this file), made from a real run:",
        "# each figure's `measured` is that run's value and `bound` = measured plus the stated `margin`.",
        "# Regenerate after a controller, gain or model change (keeps fast, settle_s and [expect]):",
        f"#   python -m uuvtransport.regression.suite --update-bounds {case}",
        "# fast: whether the default test suite runs it; settle_s: after-settling figures count from here.",
        "# [expect]: the stated outcome, compared exactly; edit by hand if a new outcome is intended.",
    ]
    for k, v in b.items():
        if not isinstance(v, dict):
            lines.append(f"{k} = {_toml(v)}")
    lines += ["", "[expect]"] + [f"{k} = {_toml(v)}" for k, v in b["expect"].items()]
    for name, t in b["metrics"].items():
        key = json.dumps(name) if "." in name else name
        lines += ["", f"[metrics.{key}]"] + [f"{k} = {_toml(v)}" for k, v in t.items()]
    text = "\n".join(lines) + "\n"
    assert tomllib.loads(text) == b, "bounds file round trip"
    safe.write_text(path, text)  # whole or not at all, never through a link planted at its name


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


# ------------------------------------------------------------------------------------------- soak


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
            command_line="uuvtransport.regression.suite --soak",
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


# -------------------------------------------------------------------------------------------- cli


def main(argv: list[str] | None = None, *, _exiting: bool = False) -> int:
    """The regression command line: `[--fast] [--update-bounds] [--json FILE] [--out DIR] [CASE...]`.

    It holds the one signal policy (`uuvtransport.signals`): SIGINT, SIGTERM or SIGHUP stops it
    with 130, 143 or 129, the runs in flight closed whole, no results or bounds file written.
    """
    with signals.policy(keep_ignoring=_exiting):
        return _main(argv)


def _main(argv: list[str] | None) -> int:
    p = argparse.ArgumentParser(
        prog="uuvtransport regression",
        description="Run the cable-tension regression cases and compare each figure with its bound.",
    )
    p.add_argument("cases", nargs="*", metavar="CASE", help="cases to run (default: all)")
    p.add_argument("--fast", action="store_true", help="only the cases marked fast")
    p.add_argument("--update-bounds", action="store_true", help="re-measure and rewrite the bounds files")
    p.add_argument(
        "--json",
        default="runs/regression/results.json",
        metavar="FILE",
        help="write the results there (default runs/regression/results.json)",
    )
    p.add_argument("--out", default=None, metavar="DIR", help="keep each case's run in DIR/CASE/")
    p.add_argument("-j", "--jobs", type=int, default=2, help="worker processes (default 2)")
    p.add_argument("--soak", action="store_true", help="run the soak (an hour simulated) instead")
    p.add_argument("--soak-duration", type=float, default=3600.0, metavar="S", help="soak length, s")

    def error(message: str) -> NoReturn:
        print(f"uuvtransport regression: error: {message}", file=sys.stderr)
        raise SystemExit(2)

    p.error = error  # type: ignore[method-assign]  # one line, exit 2, like the main command line
    try:
        args = p.parse_args(argv)
    except SystemExit as exc:  # --help, or a bad argument (already reported in one line)
        return int(exc.code or 0)
    try:
        from uuvtransport.config.outputs import check_out_dir, check_out_file

        if args.json is not None:
            check_out_file(args.json, "--json")
        if args.out is not None:
            check_out_dir(args.out, "--out")
        if args.jobs < 1:
            raise ScenarioError("--jobs", "", f"expected at least 1 worker, got {args.jobs}")
        if args.update_bounds and _installed(cases_dir()):
            raise ScenarioError(
                cases_dir(),
                "",
                "--update-bounds rewrites the shipped bounds files, and these are in an installed "
                "package; expected a source checkout (run it from the repository)",
            )
        if args.soak:
            if not (args.soak_duration > 0 and math.isfinite(args.soak_duration)):
                raise ScenarioError(
                    "--soak-duration", "", f"expected a positive duration, got {args.soak_duration}"
                )
            r = soak(args.soak_duration, out_dir=args.out)
            print(format_soak(r))
            return 0 if r.passed else 1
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
        print(f"uuvtransport regression: error: {exc}", file=sys.stderr)
        return 2
    except OutputError as exc:
        # a folder that cannot be used is bad input (2); a write that failed midway is not (1)
        print(f"uuvtransport regression: error: {exc}", file=sys.stderr)
        return 1 if isinstance(exc, WriteFailed) else 2
    except KeyboardInterrupt as exc:
        print("uuvtransport regression: interrupted", file=sys.stderr)
        if isinstance(exc, signals.Interrupted):
            return exc.exit_status
        got = signals.received()
        return signals.exit_status(got if got is not None else signal.SIGINT)
    print(format_table(suite))
    if args.json:
        print(f"wrote {args.json}")
    return 0 if suite.passed else 1


if __name__ == "__main__":
    sys.exit(main(_exiting=True))
