"""Timed events and random disturbances: the schedule (plain numpy) and its effect in physics."""

from __future__ import annotations

import numpy as np
import pytest

from uuvtransport.config.schema import parse_scenario
from uuvtransport.io.log import read_run
from uuvtransport.sim.faults import Schedule
from uuvtransport.sim.loop import run


def _sc(events, **extra):
    return parse_scenario({"duration_s": 60.0, "events": events, **extra}, "events.toml")


def test_current_change_and_gust_ramp_smoothly_and_return():
    sc = _sc(
        [
            {"type": "current_change", "time_s": 10.0, "vector": [0.2, 0.0, 0.0], "ramp_s": 4.0},
            {
                "type": "current_gust",
                "time_s": 20.0,
                "vector": [0.0, 0.3, 0.0],
                "ramp_s": 2.0,
                "duration_s": 5.0,
            },
        ]
    )
    s = Schedule(sc, 0)
    assert np.allclose(s.at(9.9).current, 0.0)
    assert s.at(12.0).current[0] == pytest.approx(0.1)  # half way through a cosine ramp
    assert np.allclose(s.at(15.0).current, [0.2, 0, 0])
    assert np.allclose(s.at(24.0).current, [0.2, 0.3, 0])  # gust at full strength
    assert np.allclose(s.at(30.0).current, [0.2, 0, 0])  # and gone again
    ts = np.arange(0, 40, 0.05)
    cur = np.array([s.at(t).current for t in ts])
    assert np.abs(np.diff(cur, axis=0)).max() < 0.015  # no jumps: at most the gust's cosine slope


def test_snatch_pays_out_at_its_rate_holds_and_takes_up():
    sc = _sc(
        [
            {
                "type": "cable_snatch",
                "time_s": 5.0,
                "vehicle": 2,
                "value": 0.4,
                "ramp_s": 0.8,
                "duration_s": 3.0,
            }
        ]
    )
    s = Schedule(sc, 0)
    L = sc.cable.length_m
    assert s.at(5.4).rest_length[1] == pytest.approx(L + 0.2)  # 0.5 m/s
    assert s.at(7.0).rest_length[1] == pytest.approx(L + 0.4)
    assert s.at(10.0).rest_length[1] == pytest.approx(L)
    assert np.allclose(s.at(7.0).rest_length[[0, 2, 3]], L)


def test_random_disturbance_is_bounded_smooth_and_seeded():
    sc = parse_scenario({"duration_s": 100.0, "disturbance": {"amplitude_n": 2.0, "period_s": 1.5}}, "d.toml")
    a, b, c = Schedule(sc, 7), Schedule(sc, 7), Schedule(sc, 8)
    ts = np.arange(0, 100, 0.05)
    fa = np.array([a.force(t) for t in ts])
    assert np.abs(fa).max() <= 2.0 and np.abs(fa).max() > 1.5
    assert np.abs(np.diff(fa, axis=0)).max() < 2.0 * np.pi / 2 / 1.5 * 0.05 * 2 + 1e-9
    assert np.array_equal(fa, np.array([b.force(t) for t in ts]))
    assert not np.array_equal(fa, np.array([c.force(t) for t in ts]))


def test_events_fire_once_in_order():
    sc = _sc(
        [
            {"type": "thruster_gain", "time_s": 1.0, "vehicle": 1, "value": 0.5},
            {"type": "cable_break", "time_s": 1.0, "vehicle": 3},
            {"type": "payload_mass_step", "time_s": 2.0, "value": 5.0},
        ]
    )
    s = Schedule(sc, 0)
    assert s.fired(0.5) == []
    assert [e.type for e in s.fired(1.0)] == ["thruster_gain", "cable_break"]
    assert [e.type for e in s.fired(3.0)] == ["payload_mass_step"]
    assert s.fired(10.0) == []


@pytest.fixture(scope="module")
def event_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("ev")
    sc = parse_scenario(
        {
            "duration_s": 24.0,
            "controller": {"kind": "baseline"},
            "events": [
                {
                    "type": "cable_snatch",
                    "time_s": 6.0,
                    "vehicle": 1,
                    "value": 0.5,
                    "ramp_s": 0.5,
                    "duration_s": 2.0,
                },
                {"type": "payload_mass_step", "time_s": 12.0, "value": 8.0},
                {"type": "cable_break", "time_s": 18.0, "vehicle": 2},
                {"type": "thruster_gain", "time_s": 20.0, "vehicle": 4, "value": 0.0},
            ],
        },
        "ev.toml",
    )
    return sc, run(sc, out, progress=False), read_run(out / "run.mcap")


def test_snatch_load_peaks_above_the_steady_tension(event_run):
    sc, r, rec = event_run
    steady = rec.tension[(rec.t > 4) & (rec.t < 6)].max()
    assert r.summary["max_cable_tension_n"] > 3 * steady
    assert r.summary["slack_events"] >= 1
    slack = ~rec.taut[(rec.t > 6.5) & (rec.t < 8.0), 0]
    assert slack.any()  # cable 1 hung slack while paid out


def test_heavier_payload_loads_the_cables_more(event_run):
    _, _, rec = event_run
    before = rec.disturbance_true[(rec.t > 9) & (rec.t < 12), :, 2].sum(axis=1).mean()
    after = rec.disturbance_true[(rec.t > 15) & (rec.t < 18), :, 2].sum(axis=1).mean()
    # the cables pull the vehicles down by the payload's net weight (20 N, then 28 N), give or take swing
    assert before == pytest.approx(-20.0, abs=3.0)
    assert after == pytest.approx(-28.0, abs=3.0)


def test_broken_cable_carries_nothing_and_the_run_reports_it(event_run):
    _, r, rec = event_run
    late = rec.t > 18.2
    assert (rec.tension[late, 1] == 0).all() and rec.broken[late, 1].all()
    assert not rec.broken[rec.t < 17.9].any()
    assert r.summary["status"] == "cable_broken"
    assert r.summary["cable_breaks"] == [{"cable": 2, "time_s": pytest.approx(18.0), "cause": "event"}]
    messages = [m for _, _, m in rec.events]
    assert any("cable_break" in m for m in messages) and any("thruster_gain" in m for m in messages)


def test_failed_thruster_gives_no_thrust(event_run):
    _, _, rec = event_run
    after = rec.t > 20.01
    assert (rec.tau_bar[after, 3] == 0).all()  # the log holds the applied input, after the fault's gain
    assert np.abs(rec.tau_bar[after, :3]).max() > 0


def test_overloaded_cable_breaks_when_configured(tmp_path):
    sc = parse_scenario(
        {
            "duration_s": 10.0,
            "controller": {"kind": "baseline"},
            "cable": {"breaking_strength_n": 40.0},
            "events": [
                {
                    "type": "cable_snatch",
                    "time_s": 3.0,
                    "vehicle": 1,
                    "value": 0.8,
                    "ramp_s": 0.4,
                    "duration_s": 1.0,
                }
            ],
        },
        "ov.toml",
    )
    r = run(sc, None, progress=False)
    assert r.summary["cable_overloads"] >= 1
    assert r.summary["cable_breaks"][0]["cause"] == "overload"
    assert r.summary["cable_breaks"][0]["tension_n"] > 40.0
