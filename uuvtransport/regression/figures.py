"""A regression case's figures from its run (the suite's module docstring lists them)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from uuvtransport.config.schema import Scenario
from uuvtransport.regression.cases import EPS

__all__ = ["SUSTAIN_WINDOW_S", "measure", "sustained"]

SUSTAIN_WINDOW_S = 1.0  # s: the sustained tension is the largest mean over this window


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
    after = t >= settle_s - EPS
    err = np.abs(error[after]) if after.any() else np.zeros((0, error.shape[1]))
    cables = s["cables"]
    start = np.asarray(sc.planner.start_m, dtype=float)
    goal = np.asarray(sc.planner.goal_m, dtype=float)
    m: dict[str, Any] = {
        "status": s["status"],
        "cable_breaks": [f"{b['cable']}:{b['cause']}" for b in s["cable_breaks"]],
        "peak_tension_n": float(s["max_cable_tension_n"]),
        "snatch_peak_n": max((c["snatch_peak_n"] for c in cables), default=0.0),
        "sustained_tension_after_settle_n": sustained(t[after], tension[after]),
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


def sustained(t: np.ndarray, tension: np.ndarray, window_s: float = SUSTAIN_WINDOW_S) -> float:
    """The largest mean tension of any cable over `window_s`, N (a sampled snatch spike barely moves it)."""
    if len(t) < 2:
        return float(tension.max()) if tension.size else 0.0
    w = max(1, min(len(t), int(round(window_s / float(t[1] - t[0])))))
    c = np.cumsum(np.vstack([np.zeros((1, tension.shape[1])), tension]), axis=0)
    return float(((c[w:] - c[:-w]) / w).max())
