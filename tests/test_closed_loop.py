"""The paper's controller closing the loop in MuJoCo: formation, then the paper's claims (slow)."""

from __future__ import annotations

import numpy as np
import pytest

from uuvtransport.config import load_scenario
from uuvtransport.log import read_run
from uuvtransport.sim import run

PAPER = ["single_lift", "double_lift", "dense_disturbance", "dynamic_obstacles"]


def test_short_run_reaches_formation(tmp_path):
    sc = load_scenario("single_lift")
    r = run(sc, tmp_path, duration=15.0, progress=False)
    s = r.summary
    assert s["formation_time_s"] is not None and s["formation_time_s"] < 5.0
    rec = read_run(r.mcap_path)
    late = rec.t > 8.0
    assert np.abs(rec.error[late]).max() < 0.15
    assert np.sqrt((rec.error[late] ** 2).mean()) < 0.06
    assert s["collisions"] == 0 and s["max_cable_tension_n"] < sc.cable.breaking_strength_n
    # the vehicle-payload edges are the cables: taut, they hold their length to the millimetre
    taut = rec.taut[late].all(axis=1)
    assert np.abs(rec.error[late][taut][:, 5:]).max() < 0.01


@pytest.mark.slow
@pytest.mark.parametrize("name", PAPER)
def test_paper_claims_hold_in_physics(name, tmp_path):
    """method.md §7's claims, measured from the simulator's own log (README: Results)."""
    sc = load_scenario(name)
    r = run(sc, tmp_path, progress=False)
    s = r.summary
    assert s["status"] == "reached_goal", s["reason"]
    assert s["final_goal_distance_m"] <= 1.0
    assert s["formation_time_s"] < 5.0  # the paper: about 4 s
    assert s["fraction_out_of_tolerance"] < 0.10  # outside planned reconfigurations
    assert s["rms_edge_error_m"] < 0.08
    assert s["collisions"] == 0 and s["min_obstacle_clearance_m"] > 0.0
    assert s["max_cable_tension_n"] < sc.cable.breaking_strength_n and not s["cable_breaks"]
    rec = read_run(r.mcap_path)
    # inputs large at first, then small (Figs. 9, 11, 13, 15)
    u = np.abs(rec.tau_bar[:, :, 0]).mean(axis=1)
    assert u[rec.t < 5].max() > 2.0 * np.median(u[rec.t > rec.t[-1] / 2])
    # ϕ̂ and Ŵ settle: they move much less in the last fifth than in the first
    for x in (rec.phi_hat, rec.w_hat_norm):
        dx = np.abs(np.diff(x, axis=0)).reshape(len(rec.t) - 1, -1).sum(axis=1)
        n = len(dx) // 5
        assert dx[-n:].sum() < 0.5 * dx[:n].sum()
    if name == "dense_disturbance":
        assert rec.scale.min() < 0.8 and rec.scale[-1] == pytest.approx(1.0)
