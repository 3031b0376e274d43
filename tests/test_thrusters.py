"""The thrusters against closed forms (issue 25: a first-order motor, the thrust curve, dead band, rate and
saturation limits, allocation, energy).

Why the checks are independent: the rotor speed's step response is compared with n(t) = n_c(1 − e^(−t/τ)),
the first-order lag's solution, and the thrust with T_fwd·n(t)²; the rate limit with a straight ramp;
the allocation with τ̄ = B·T recomputed here from the thrusters' geometry (moments r × F); the energy
with P_max·n³·t at a held speed.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from uuvtransport.config.schema import ThrustersConfig
from uuvtransport.sensing.thrusters import Thrusters, allocation_matrix

H = 1.0 / 140.0
CFG = ThrustersConfig(enabled=True)


def test_rotor_speed_step_response_is_first_order():
    cfg = dataclasses.replace(CFG, max_rate_per_s=1e4)  # no rate limit
    thr = Thrusters(cfg, 1, H)
    tau = np.array([[20.0, 0.0, 0.0]])  # 5 N on each thruster
    n_c = math.sqrt(5.0 / cfg.max_thrust_forward_n)
    out = thr.step(tau, 140)
    t = np.arange(1, 141) * H
    n = n_c * (1.0 - np.exp(-t / cfg.time_constant_s))
    assert np.allclose(out[:, 0, 0], 4 * cfg.max_thrust_forward_n * n**2, rtol=1e-9)
    assert abs(out[-1, 0, 0] - 20.0) < 5e-3  # 10 time constants: there (20·(1 − e⁻¹⁰)²)


def test_rate_limit_ramps_the_speed():
    cfg = dataclasses.replace(CFG, max_rate_per_s=0.5, time_constant_s=0.01)
    thr = Thrusters(cfg, 1, H)
    thr.step(np.array([[4 * cfg.max_thrust_forward_n, 0.0, 0.0]]), 70)  # full forward asked, 0.5 s
    assert np.allclose(thr.speed, 0.5 * 70 * H, rtol=1e-9)


def test_thrust_curve_is_asymmetric_and_saturates():
    thr = Thrusters(CFG, 1, H)
    s = np.array([1.0, -1.0, 0.5, -0.5])
    assert np.allclose(thr.thrust(s), [51.5, -40.2, 51.5 / 4, -40.2 / 4])
    # a command beyond the thrusters: each clipped at its full thrust
    assert np.allclose(thr.allocate(np.array([[1000.0, 0.0, 0.0]])), 51.5)
    assert np.allclose(thr.allocate(np.array([[-1000.0, 0.0, 0.0]])), -40.2)


def test_dead_band():
    thr = Thrusters(CFG, 1, H)
    small = 4 * CFG.max_thrust_forward_n * (0.9 * CFG.deadband) ** 2  # below the dead band's speed
    assert (thr.speed_command(thr.allocate(np.array([[small, 0.0, 0.0]]))) == 0.0).all()
    out = thr.step(np.array([[small, 0.0, 0.0]]), 50)
    assert (out == 0.0).all()


def test_allocation_realises_tau_bar_from_the_thrusters_geometry():
    a = 0.2
    # thrusters along +x at the stern (x = -0.4 m), at ±a across: port, starboard, top, bottom
    pos = np.array([[-0.4, a, 0.0], [-0.4, -a, 0.0], [-0.4, 0.0, a], [-0.4, 0.0, -a]])
    moments = np.cross(pos, np.array([1.0, 0.0, 0.0]))  # r × F per unit thrust
    # surge = ΣT; pitch (nose up, a torque about -y) = -M_y; yaw = M_z
    B = np.vstack([np.ones(4), -moments[:, 1], moments[:, 2]])
    assert np.allclose(B, allocation_matrix(a))
    thr = Thrusters(dataclasses.replace(CFG, arm_m=a), 2, H)
    tau = np.array([[12.0, 3.0, -2.0], [-5.0, -4.0, 1.5]])
    out = thr.step(tau, 300)
    assert np.allclose(out[-1], tau, atol=1e-6)


def test_energy_is_power_times_time_at_a_held_speed():
    thr = Thrusters(CFG, 1, H)
    thr.speed[:] = 0.5
    tau = thr.thrust(np.full((1, 4), 0.5)) @ thr.B.T  # the thrust of speed 0.5: held
    thr.step(tau, 1400)
    assert np.allclose(thr.speed, 0.5)
    assert math.isclose(thr.energy_wh[0], 4 * CFG.max_power_w * 0.125 * 10.0 / 3600.0, rel_tol=1e-9)


def test_a_fault_gain_scales_what_the_thrusters_give():
    thr = Thrusters(CFG, 2, H)
    out = thr.step(np.array([[10.0, 1.0, 1.0], [10.0, 1.0, 1.0]]), 10, gain=np.array([1.0, 0.5]))
    assert np.allclose(out[:, 1], 0.5 * out[:, 0])
