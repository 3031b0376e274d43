"""What a run with sensing leaves behind (issue 25, item 6): the log's truth and estimate side by side, the
messages as received with their age, summary.json's `sensing` figures; and a run with sensing off keeps
the contract's channels and summary keys alone.

Why the checks are independent: the log is read back with `read_run` (the standard protobuf decoder),
and each figure is recomputed from a different source than the one that wrote it: the navigation error
from the estimate's channel against the truth's own channel (`/uuvtransport/state`, written by the
compiled tick's row, not by the sensing), the summary's RMS and max from the logged per-tick errors
(the summary accumulates them in `sensing.pipeline.NavErrors` from the physics' `Truth`), the ages
against the links' configured minimum delay (latency + airtime, `config.schema.comms_airtime_s`), and the
channel list of an off run with the `mcap` package's own reader.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from uuvtransport.config.schema import comms_airtime_s, load_scenario
from uuvtransport.io.log import SENSING_TOPICS, TOPICS, read_run
from uuvtransport.sim.loop import run
from uuvtransport.sim.summary import Summary

ON = {
    "duration_s": 3.0,
    "seed": 5,
    "sim.log_rate_hz": 20.0,  # every control tick: the log's errors are every error the summary counts
    "navigation.kind": "filter",
    "sensors.dvl.seafloor_z_m": -15.0,
    "sensors.load_cell.enabled": True,
    "comms.enabled": True,
    "comms.rate_hz": 2.0,
    "comms.bitrate_bps": 9600.0,
    "comms.latency_s": 0.3,
    "thrusters.enabled": True,
}


@pytest.fixture(scope="module")
def sensed(tmp_path_factory):
    out = tmp_path_factory.mktemp("sensed")
    sc = load_scenario("single_lift", overrides=ON)
    run(sc, out, progress=False)
    return sc, read_run(out / "run.mcap"), json.loads((out / "summary.json").read_text()), out / "run.mcap"


def _wrap(a):
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


def test_the_log_carries_truth_and_estimate_side_by_side(sensed):
    _, rec, _, _ = sensed
    nav = rec.sensing
    assert nav is not None and len(nav.t) == len(rec.t) > 50
    np.testing.assert_array_equal(nav.t, rec.t)  # the same log ticks
    # the logged error is the estimate's channel against the truth's channel
    np.testing.assert_allclose(nav.position_error, np.linalg.norm(nav.body - rec.body, axis=2), atol=1e-12)
    np.testing.assert_allclose(nav.heading_error, _wrap(nav.heading - rec.heading), atol=1e-12)
    np.testing.assert_allclose(
        nav.payload_error, np.linalg.norm(nav.payload - rec.payload, axis=1), atol=1e-12
    )
    # an estimate, not the truth: errors of the order of the filter's own std, never zero
    assert 0.0 < np.median(nav.position_error) < 5 * np.median(nav.position_std) + 0.1
    assert nav.cable_tension is not None and nav.thrust is not None and nav.energy_wh is not None
    assert np.all(np.diff(nav.energy_wh, axis=0) >= 0)  # energy only adds up


def test_the_log_carries_the_news_as_received_with_its_age(sensed):
    sc, rec, _, _ = sensed
    nav = rec.sensing
    assert nav is not None and len(nav.link_t) == len(rec.t)
    own = np.arange(4)
    # a vehicle knows itself now: age 0 and its own estimate
    assert np.all(nav.link_age[:, own, own] == 0.0)
    np.testing.assert_array_equal(nav.link_hand[:, own, own], nav.hand)
    # no packet arrives sooner than the latency plus its airtime (the start's news is as old as the run)
    floor = sc.comms.latency_s + comms_airtime_s(sc.comms)
    late = nav.link_t >= floor
    others = ~np.eye(4, 5, dtype=bool)
    ages = nav.link_age[late][:, others]
    assert ages.size and np.all(ages >= floor - 1e-9)
    assert np.all(np.diff(nav.lost) >= 0) and np.all(np.diff(nav.delivered) >= 0) and nav.delivered[-1] > 0


def test_summary_reports_navigation_error_packets_and_energy(sensed):
    sc, rec, summary, _ = sensed
    s = summary["sensing"]
    nav = rec.sensing
    assert s["navigation_kind"] == "filter"
    n = s["navigation"]
    # every control tick is logged: the summary's RMS and max are the logged errors'
    assert n["position_rms_m"] == pytest.approx(math.sqrt(np.mean(nav.position_error**2)), rel=1e-9)
    assert n["position_max_m"] == pytest.approx(nav.position_error.max(), rel=1e-12)
    assert n["heading_rms_rad"] == pytest.approx(math.sqrt(np.mean(nav.heading_error**2)), rel=1e-9)
    assert n["heading_max_rad"] == pytest.approx(np.abs(nav.heading_error).max(), rel=1e-12)
    assert n["payload_position_max_m"] == pytest.approx(nav.payload_error.max(), rel=1e-12)
    assert s["links"]["lost"] == nav.lost[-1] and s["links"]["delivered"] == nav.delivered[-1]
    # the thrusters run one tick past the last logged one: at most 16 thrusters at full power over it
    e_log, e_sum = nav.energy_wh[-1], np.array(s["thruster_energy_wh"])
    dt = 1.0 / sc.sim.control_rate_hz
    assert np.all(e_sum >= e_log) and np.all(
        e_sum - e_log <= 4 * sc.thrusters.max_power_w * dt / 3600 + 1e-12
    )
    assert s["thruster_energy_total_wh"] == pytest.approx(e_sum.sum())
    assert Summary.from_dict(summary).sensing == s  # summary.json loads back


def test_plot_draws_estimate_against_truth_navigation_error_and_link_age(sensed, tmp_path):
    from uuvtransport.viz.plot import SENSING_FIGURES, make_figure, plot

    _, rec, _, path = sensed
    paths = plot(path, tmp_path, verbose=False, only=list(SENSING_FIGURES))
    assert [p.stem for p in paths] == list(SENSING_FIGURES)
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in paths)
    # the error panel's lines are the logged errors (vehicle 1 first)
    fig = make_figure(rec, "navigation_error")
    np.testing.assert_array_equal(fig.axes[0].get_lines()[0].get_ydata(), rec.sensing.position_error[:, 0])


def test_a_run_with_sensing_off_has_the_contracts_channels_and_keys_alone(tmp_path):
    from mcap.reader import make_reader

    run(load_scenario("single_lift", overrides={"duration_s": 0.5}), tmp_path, progress=False)
    with open(tmp_path / "run.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    topics = {c.topic for c in summary.channels.values()}
    assert topics == set(TOPICS) and not topics & set(SENSING_TOPICS)
    schemas = {s.name for s in summary.schemas.values()}
    assert not any(name.endswith(("Navigation", "Links")) for name in schemas)
    d = json.loads((tmp_path / "summary.json").read_text())
    assert "sensing" not in d
    assert list(d) == [f for f in Summary.__dataclass_fields__ if f != "sensing"]
    assert read_run(tmp_path / "run.mcap").sensing is None


def test_realistic_single_lift_turns_everything_on_and_runs_headless(tmp_path, cli, monkeypatch):
    """The shipped scenario: every part on, a sea floor the DVL keeps bottom lock over along the whole
    planned climb (the payload's path from start to goal, the vehicles up to a cable length above it),
    the USBL's ship above every vehicle; `uuvtransport run` runs it with no display."""
    sc = load_scenario("realistic_single_lift")
    assert sc.navigation.kind == "filter" and sc.comms.enabled and sc.thrusters.enabled
    assert sc.sensors.load_cell.enabled and sc.sensors.dvl.enabled and sc.sensors.usbl.enabled
    z_low = min(sc.planner.start_m[2], sc.planner.goal_m[2])
    z_high = max(sc.planner.start_m[2], sc.planner.goal_m[2]) + sc.cable.length_m
    dvl = sc.sensors.dvl
    assert dvl.min_altitude_m < z_low - dvl.seafloor_z_m and z_high - dvl.seafloor_z_m < dvl.max_altitude_m
    assert sc.sensors.usbl.reference_m[2] > z_high
    monkeypatch.delenv("DISPLAY", raising=False)
    r = cli("run", "realistic_single_lift", "--duration", "1", "--out", "o", cwd=tmp_path)
    assert r.code == 0, r.err
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["sensing"]["navigation_kind"] == "filter" and s["sensing"]["links"]["sent"] > 0


def test_a_users_python_controller_gets_the_estimate_not_the_truth():
    """A controller passed in is called with the fleet's estimate (the filter's), never MuJoCo's state:
    each Measurement it saw is the Tick's `sensing.estimate`, and differs from the Tick's truth."""
    from uuvtransport.control.interface import BaselinePD
    from uuvtransport.sim.build import vehicle_design
    from uuvtransport.sim.simulation import Simulation

    sc = load_scenario("single_lift", overrides={"duration_s": 1.0, "navigation.kind": "filter"})
    seen = []

    class Mine:
        law = BaselinePD(vehicle_design(sc))

        def reset(self, seed):
            seen.clear()

        def __call__(self, meas, ref, dt):
            seen.append(meas)
            return self.law(meas, ref, dt)

    sim = Simulation(sc, controller=Mine())
    ticks = [sim.reset()]
    while not ticks[-1].done:
        ticks.append(sim.step())
    assert len(seen) == len(ticks) - 1  # every tick but the final one asked it
    for meas, tick in zip(seen, ticks, strict=False):
        np.testing.assert_array_equal(meas.body_pos, tick.sensing.estimate.body_pos)
        np.testing.assert_array_equal(meas.phi, tick.sensing.estimate.phi)
        assert np.linalg.norm(meas.body_pos - tick.measurement.body_pos, axis=1).min() > 1e-6


class _Capture:
    """A stand-in for a Rerun recording: the entity paths and what was sent to each."""

    def __init__(self):
        self.sent: dict[str, list] = {}

    def send_columns(self, path, indexes, columns):
        self.sent.setdefault(path, []).append(columns)

    def log(self, path, *args, **kw):
        self.sent.setdefault(path, []).append(args)


def test_replay_and_video_draw_the_estimated_formation_as_a_ghost(sensed, tmp_path):
    """Rerun gets `world/formation_estimate` (one strip per edge per logged tick, from the estimate's
    channel) and the video's scene gains one line per edge in the ghost's colour; a log with sensing off
    gets neither."""
    from uuvtransport.viz.decor import GHOST_RGBA_F as _GHOST_RGBA
    from uuvtransport.viz.render import LogFrames
    from uuvtransport.viz.replay import _log_scene, record_scene

    _, rec, _, path = sensed
    off = tmp_path / "off"
    run(load_scenario("single_lift", overrides={"duration_s": 1.0}), off, progress=False)
    for log, ghost in ((path, True), (off / "run.mcap", False)):
        record = read_run(log)
        sc, scene = record_scene(record, log)
        cap = _Capture()
        _log_scene(cap, record, sc, scene)
        assert ("world/formation_estimate" in cap.sent) is ghost
        frames = LogFrames(log, width=64, height=48, overlays=False, inset=False)
        scn = frames.view_scene(float(record.t[len(record.t) // 2]))
        rgba = np.array([scn.geoms[i].rgba for i in range(scn.ngeom)])
        n_ghost = int(np.all(np.isclose(rgba, _GHOST_RGBA.astype(np.float32)), axis=1).sum())
        assert n_ghost == (len(record.edges) if ghost else 0)
