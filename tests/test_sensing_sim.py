"""Sensing in the loop (issue 25): off by default and then the exact-state loop; on, the controllers get the
estimate and the observers the truth; seeded; each vehicle's controller on its own view with links.

Why the checks are independent: "off" is checked against a run of the same scenario with every new
table written out at its defaults (a default turned on would change that run) and by the loop building
no sensing at all; "on" against the truth MuJoCo holds (the estimate must differ from it, yet stay
within a few of its own standard deviations), and the per-vehicle views against the links' own ages.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from uuvtransport.config.schema import load_scenario
from uuvtransport.control.interface import BaselinePD, Command
from uuvtransport.io.log import WALL_CLOCK_FIELDS
from uuvtransport.sim.build import vehicle_design
from uuvtransport.sim.simulation import Simulation

SHORT = {"duration_s": 3.0}


def _run(sc, **kw):
    sim = Simulation(sc, **kw)
    ticks = [sim.reset()]
    while not ticks[-1].done:
        ticks.append(sim.step())
    return sim, ticks


def _digest(sim) -> dict:
    res = sim.result()
    d = {k: v for k, v in res.summary.to_dict().items() if k not in WALL_CLOCK_FIELDS}
    tr = res.trace
    arrays = {f.name: np.asarray(getattr(tr, f.name)) for f in dataclasses.fields(tr)}
    return {"summary": d, "trace": arrays}


def test_defaults_are_off_and_the_loop_is_the_exact_state_one(tmp_path):
    sc = load_scenario("single_lift", SHORT)
    assert sc.navigation.kind == "ideal" and not sc.comms.enabled and not sc.thrusters.enabled
    sim, ticks = _run(sc)
    assert sim.sensing is None and all(t.sensing is None for t in ticks)
    m = ticks[1].measurement
    assert m.cable_tension is None and m.age is None
    # every new table written out at its defaults: the same run, bit for bit
    text = Path(sc.source).read_text() + (
        '\n[navigation]\nkind = "ideal"\n[sensors]\nnoise_scale = 1.0\n[sensors.imu]\nrate_hz = 140.0\n'
        "[comms]\nenabled = false\nlatency_s = 1.0\n[thrusters]\nenabled = false\ntime_constant_s = 0.1\n"
    )
    f = tmp_path / "explicit.toml"
    f.write_text(text)
    sim2, _ = _run(load_scenario(f, SHORT))
    a, b = _digest(sim), _digest(sim2)
    for k, v in a["trace"].items():
        assert np.array_equal(v, b["trace"][k]), k
    assert a["summary"] == b["summary"]


def _on(**extra):
    return load_scenario("single_lift", {**SHORT, "navigation.kind": "filter", "comms.enabled": True,
                                         "thrusters.enabled": True, **extra})  # fmt: skip


def test_sensing_runs_are_seeded():
    a, ta = _run(_on())
    b, tb = _run(_on())
    c, tc = _run(_on(), trace=True)
    da, db = _digest(a), _digest(b)
    for k, v in da["trace"].items():
        assert np.array_equal(v, db["trace"][k]), k
    est = [t.sensing.estimate.hand_pos for t in ta[1:-1]]
    assert all(np.array_equal(x, t.sensing.estimate.hand_pos) for x, t in zip(est, tb[1:-1], strict=True))
    other = Simulation(_on())
    other.reset(seed=2)
    for _ in range(10):
        t2 = other.step()
    assert not np.array_equal(t2.sensing.estimate.hand_pos, ta[10].sensing.estimate.hand_pos)


def test_the_controllers_get_the_estimate_and_the_observers_the_truth():
    sim, ticks = _run(load_scenario("single_lift", {**SHORT, "navigation.kind": "filter"}))
    errs, stds = [], []
    for t in ticks[1:-1]:
        est, truth = t.sensing.estimate, t.measurement
        errs.append(np.linalg.norm(est.body_pos - truth.body_pos, axis=1))
        stds.append(t.sensing.nav.position_std)
        assert est.cable_tension is not None and est.cable_tension.shape == (4,)
    errs, stds = np.array(errs), np.array(stds)
    assert (errs > 1e-4).all()  # an estimate, not the truth
    # |δp| of a 3-D Gaussian error of per-axis std σ has mean σ·√(8/π)·... ≈ 1.6σ: within 3σ on average
    assert (errs.mean(axis=0) < 3.0 * stds.mean(axis=0)).all(), (errs.mean(axis=0), stds.mean(axis=0))


class _Recorder:
    """A user's controller: the baseline PD, keeping every measurement it is given."""

    def __init__(self, design):
        self.law = BaselinePD(design)
        self.seen: list = []

    def reset(self, seed: int) -> None:
        self.seen = []

    def __call__(self, meas, ref, dt) -> Command:
        self.seen.append(meas)
        return self.law(meas, ref, dt)


def test_with_links_each_vehicle_controller_sees_its_own_view():
    sc = load_scenario("single_lift", {**SHORT, "comms.enabled": True, "comms.latency_s": 0.4})
    ctl = _Recorder(vehicle_design(sc))
    sim, ticks = _run(sc, controller=ctl)
    copies = sim._controllers
    assert len(copies) == 4 and copies[0] is ctl and all(c is not ctl for c in copies[1:])
    t = ticks[-2]
    for i, c in enumerate(copies):
        view = c.seen[-1]
        assert view.age is not None and view.age[i] == 0.0
        others = np.delete(view.age, i)
        assert (others >= 0.4 + 0.256 - 1e-9).all()  # no news fresher than the links' delay
        assert np.array_equal(view.age, t.sensing.age[i])
        assert np.array_equal(view.hand_pos[i], t.sensing.estimate.hand_pos[i])  # its own row: fresh
    # the fleet's command takes vehicle i's row from vehicle i's controller
    assert np.allclose(
        t.command.tau_bar[2], copies[2].law(copies[2].seen[-1], t.reference, sim.dt).tau_bar[2]
    )


def test_thrusters_lag_the_command_and_step_with_tau_bar_still_works():
    sc = load_scenario("single_lift", {**SHORT, "thrusters.enabled": True})
    sim = Simulation(sc)
    sim.reset()
    u = np.zeros((4, 3))
    u[:, 0] = 20.0
    sim.step(tau_bar=u)
    given = sim.sensing.thrusters
    n_c = math.sqrt(5.0 / sc.thrusters.max_thrust_forward_n)
    t = sc.substeps * sc.sim.timestep_s
    expected = (
        4 * sc.thrusters.max_thrust_forward_n * (n_c * (1 - math.exp(-t / sc.thrusters.time_constant_s))) ** 2
    )
    assert np.allclose(given.thrust(given.speed) @ given.B.T, [expected, 0, 0], atol=1e-9)
    assert np.allclose(sim.data.ctrl[sim.world.act].reshape(4, 3)[:, 0], expected)
    assert (given.energy_wh > 0).all()
    with pytest.raises(ValueError, match="shape"):
        sim.step(tau_bar=np.zeros((3, 4)))
