"""The paper's controller closing the loop in MuJoCo: formation, then the paper's claims (slow)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from uuvtransport.config.schema import load_scenario
from uuvtransport.io.log import read_run
from uuvtransport.sim.loop import run

PAPER = ["single_lift", "double_lift", "dense_disturbance", "dynamic_obstacles"]


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    """name -> that scenario's full run (summary and log), run once for all the claims tests below."""
    cache: dict[str, object] = {}

    def get(name: str):
        if name not in cache:
            cache[name] = run(load_scenario(name), tmp_path_factory.mktemp(name), progress=False)
        return cache[name]

    return get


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
def test_errors_stay_within_tolerance_after_forming(name, paper_run):
    """The paper's "converge ... and stay" as a share: every |e_ij| < 0.1 m 97 % of the time after it."""
    s = paper_run(name).summary
    assert s["formation_time_s"] < 5.0
    assert s["fraction_out_of_tolerance"] < 0.03


@pytest.mark.slow
@pytest.mark.parametrize("name", PAPER)
def test_errors_settle_within_5_s_and_stay(name, paper_run):
    """The paper's claim taken literally: after 5 s no |e_ij| reaches 0.1 m (outside reconfigurations)."""
    s = paper_run(name).summary
    assert s["settling_time_outside_reconfig_s"] is not None
    assert s["settling_time_outside_reconfig_s"] <= 5.0


def _window_std(t: np.ndarray, x: np.ndarray, width_s: float) -> np.ndarray:
    """(W, k) standard deviation of x (T, k) over consecutive windows of width_s seconds."""
    edges = np.arange(t[0], t[-1] - width_s + 1e-9, width_s)
    return np.array([x[(t >= a) & (t < a + width_s)].std(axis=0) for a in edges])


@pytest.mark.slow
@pytest.mark.parametrize("name", PAPER)
def test_paper_claims_hold_in_physics(name, paper_run):
    """method.md §7's claims, measured from the simulator's own log (README: Results)."""
    sc = load_scenario(name)
    r = paper_run(name)
    s = r.summary
    assert s["status"] == "reached_goal", s["reason"]
    assert s["final_goal_distance_m"] <= 1.0
    assert s["formation_time_s"] < 5.0  # the paper: about 4 s
    assert s["rms_edge_error_m"] < 0.08
    assert s["collisions"] == 0 and s["min_obstacle_clearance_m"] > 0.0
    assert s["max_cable_tension_n"] < sc.cable.breaking_strength_n and not s["cable_breaks"]
    rec = read_run(r.mcap_path)
    # inputs large at first, then small (Figs. 9, 11, 13, 15): as fractions of their limits; they settle
    # to the steady towing effort (the payload's drag), not to zero as on the paper's idealised plant
    lim = np.array([sc.vehicle.max_surge_n, sc.vehicle.max_pitch_nm, sc.vehicle.max_yaw_nm])
    u = np.abs(rec.tau_bar) / lim
    late = rec.t > rec.t[-1] / 2
    assert u[rec.t < 5].max() > 2.0 * np.median(u[late], axis=(0, 1)).max()
    # ϕ̂ and Ŵ stay bounded: no drift over the path
    for x in (np.abs(rec.phi_hat).max(axis=(1, 2)), rec.w_hat_norm.max(axis=1)):
        half = len(x) // 2
        assert x[half:].max() <= 1.5 * x[:half].max()
        assert np.isfinite(x).all()
    # Ŵ settles (Figs. 9-15): over 20 s windows its spread after the first 40 s is a small part of the
    # learning transient's (measured 3.5-15x smaller). ϕ̂ is not asserted to settle: with the
    # σ-modification it keeps following the path's turns and climbs (README, Results).
    spread = _window_std(rec.t, rec.w_hat_norm, 20.0)
    assert np.median(spread[2:], axis=0).max() < 0.35 * spread[0].min()
    if name == "dense_disturbance":
        assert rec.scale.min() < 0.8 and rec.scale[-1] == pytest.approx(1.0)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["single_lift", "double_lift"])
def test_phi_hat_settles_where_the_operating_point_holds(name, tmp_path):
    """ϕ̂ settles (Figs. 9-15) once what it has to explain stops changing: a straight tow at the planned speed.

    On the paths with obstacles ϕ̂ keeps moving: the steady ṽ that eq. 46's k_a ṽ turns into the towing force
    changes with every turn, climb and speed change, and eq. 49 (with its σ term) follows it (README,
    Results). Here the obstacles are removed, so heading, climb and speed hold after the first seconds.
    Over 20 s windows after 40 s, the windows' mean ϕ̂ still converges (the lightly loaded rear vehicle
    slowest, time constant ~50 s); the last two windows differ by under 2 % of the largest |ϕ̂| (measured
    0.6 % and 0.8 %) and by far less than the learning transient of the first 20 s.
    """
    sc = dataclasses.replace(load_scenario(name), obstacles=())
    r = run(sc, tmp_path, duration=160.0, progress=False)
    rec = read_run(r.mcap_path)
    t, ph = rec.t, rec.phi_hat
    starts = np.arange(40.0, 160.0, 20.0)
    means = np.array([ph[(t >= a) & (t < a + 20.0)].mean(axis=0) for a in starts])
    steps = np.abs(np.diff(means, axis=0)).max(axis=(1, 2))  # largest change of any entry, window to window
    assert steps[-1] < 0.02 * np.abs(ph).max()
    assert steps[-1] < 0.5 * steps[0]  # converging, not wandering
    first = ph[t < 20.0]
    assert steps[-1] < 0.05 * (first.max(axis=0) - first.min(axis=0)).max()
    # Ŵ too
    w = np.array([rec.w_hat_norm[(t >= a) & (t < a + 20.0)].mean(axis=0) for a in starts])
    assert np.abs(w[-1] - w[-2]).max() < 0.05 * rec.w_hat_norm.max()


def test_dynamic_obstacles_movers_cross_the_path_and_change_it(tmp_path):
    """The two movers matter (scenarios/dynamic_obstacles.toml): each comes within a metre of where the
    formation's payload is, at that time, on the run planned without them; with them the planned path
    moves by metres (measured 4.4 m for the straight one's crossing, 10.6 m after the circling one's:
    the detour takes the path round the other side of the last obstacles), and nothing touches."""
    from uuvtransport.sim.build import obstacle_field

    sc = load_scenario("dynamic_obstacles")
    movers = [i for i, o in enumerate(sc.obstacles) if o.motion != "static"]
    assert len(movers) == 2
    # the paper's straight mover's velocity, signs as printed
    assert sc.obstacles[movers[0]].velocity_m_s == (0.1, 0.2, 0.2)
    alone = dataclasses.replace(sc, obstacles=tuple(o for o in sc.obstacles if o.motion == "static"))
    without = read_run(run(alone, tmp_path / "without", progress=False).mcap_path)
    field = obstacle_field(sc)
    centres = np.array([field.centers(t)[movers] for t in without.t])  # (T, 2, 3)
    gap = np.linalg.norm(centres - without.payload[:, None, :], axis=2).min(axis=0)
    assert (gap < 1.0).all(), gap
    r = run(sc, tmp_path / "with", progress=False)
    s = r.summary
    assert s["status"] == "reached_goal" and s["collisions"] == 0, s["reason"]
    assert s["min_obstacle_clearance_m"] > 0.5
    with_ = read_run(r.mcap_path)
    # how far the planned path (the waypoint's) moved: each point's distance to the other path
    d = np.sqrt(((with_.waypoint[:, None, :] - without.waypoint[None, :, :]) ** 2).sum(axis=2)).min(axis=1)
    first = (with_.t > 30.0) & (with_.t < 110.0)  # around the straight mover's crossing at 60 s
    assert d[first].max() > 2.0 and d.max() > 5.0, (d[first].max(), d.max())
