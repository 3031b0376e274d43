"""The sensing tables of docs/model.md: each sensor's measured statistics against its configuration, and
the navigation filter's consistency.

    python scripts/sensing_table.py            # the sensors' block (<!-- sensing-stats -->)
    python scripts/sensing_table.py --nees     # the filter's block (<!-- nees -->), ~5 s

Every figure is measured from the devices' raw samples at the shipped defaults (seeded): the white
noise std over 8000 samples, the dropout over 20 000 (each device at dropout 0.3 for the check), the
latency as the lag that best fits the output to a known 0.2 Hz sinusoid, the rate as samples counted
on the control clock over 100 s; the IMU's bias walk as the spread of 2000 biases after 300 s. The
filter's: 50 independent runs of the whole navigation along a straight line and along a rolling turn
(tests/test_navigation.py's trajectories), the average NEES over the runs every 0.5 s for 60 s against
the two-sided 95 % band of χ²(15·50)/50.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np

from uuvtransport.config.schema import Scenario, load_scenario
from uuvtransport.sensing.sensors import Clock, Depth, Dvl, Heading, Imu, LoadCell, Usbl

SC = Scenario()
DEVICES = {"heading": Heading, "depth": Depth, "dvl": Dvl, "usbl": Usbl, "load_cell": LoadCell}


def _sample(name: str, dev, t: float, s: np.ndarray, n: int):
    if name == "dvl":
        return dev(
            t, np.stack([s, np.zeros(n), np.zeros(n)], 1), np.full(n, SC.sensors.dvl.seafloor_z_m + 5.0)
        )
    if name == "usbl":
        ref = np.array(SC.sensors.usbl.reference_m)
        return dev(t, ref + np.stack([s, np.zeros(n), np.full(n, -30.0)], 1))
    return dev(t, s)


def _noise(name: str) -> tuple[float, float]:
    cfg = dataclasses.replace(getattr(SC.sensors, name), dropout=0.0)
    n = 800
    dev = DEVICES[name](cfg, n, np.random.default_rng(11))
    truth = 0.3
    v = np.concatenate([_sample(name, dev, 0.1 * k, np.full(n, truth), n).value[:, 0] for k in range(10)])
    if name == "usbl":
        v = v - SC.sensors.usbl.reference_m[0]
        r = 30.0
        want = math.sqrt(cfg.noise_floor_m**2 + (cfg.noise_fraction * r) ** 2)
    else:
        want = {
            "heading": math.radians(cfg.noise_std_deg) if name == "heading" else 0.0,
            "depth": getattr(cfg, "noise_std_m", 0.0),
            "dvl": getattr(cfg, "noise_std_m_s", 0.0),
            "load_cell": getattr(cfg, "noise_std_n", 0.0),
        }[name]
    return float((v - truth).std()), want


def _dropout(name: str, p: float = 0.3) -> float:
    cfg = dataclasses.replace(getattr(SC.sensors, name), dropout=p)
    n = 1000
    dev = DEVICES[name](cfg, n, np.random.default_rng(12))
    lost = sum(int((~_sample(name, dev, 0.1 * k, np.zeros(n), n).valid).sum()) for k in range(20))
    return lost / (20 * n)


def _lag(name: str) -> tuple[float, float]:
    cfg = dataclasses.replace(getattr(SC.sensors, name), dropout=0.0)
    if name == "usbl":
        cfg = dataclasses.replace(cfg, noise_floor_m=0.01, noise_fraction=0.0)
    dev = DEVICES[name](cfg, 1, np.random.default_rng(13))
    amp = 30.0 if name == "load_cell" else 0.5
    times = np.arange(0.0, 30.0, 0.02)
    arr, val = [], []
    for t in times:
        r = _sample(name, dev, t, np.array([amp * math.sin(2 * math.pi * 0.2 * t)]), 1)
        arr.append(r.arrival[0])
        val.append(r.value[0, 0] - (SC.sensors.usbl.reference_m[0] if name == "usbl" else 0.0))
    arr, val = np.array(arr), np.array(val)
    lags = np.arange(0.0, 2.0, 0.005)
    cost = [np.mean((val - amp * np.sin(2 * math.pi * 0.2 * (arr - lag))) ** 2) for lag in lags]
    want = cfg.latency_s + (2 * 30.0 / cfg.sound_speed_m_s if name == "usbl" else 0.0)
    return float(lags[int(np.argmin(cost))]), want


def _rate(name: str) -> float:
    c = Clock(getattr(SC.sensors, name).rate_hz, SC.sim.control_rate_hz)
    return sum(c.fires(s) for s in range(int(100 * SC.sim.control_rate_hz))) / 100.0


def table() -> str:
    """The sensors' block: measured against configured, per device."""
    rows = [
        "| device | noise std measured / configured | dropout at 0.3 "
        "| latency: measured lag / configured (s) | rate measured / configured (Hz) |",
        "|---|---|---|---|---|",
    ]
    units = {"heading": "rad", "depth": "m", "dvl": "m/s", "usbl": "m at 30 m", "load_cell": "N"}
    for name in DEVICES:
        got, want = _noise(name)
        lag, lwant = _lag(name)
        rate = _rate(name)
        rows.append(
            f"| {name} | {got:.4g} / {want:.4g} {units[name]} | {_dropout(name):.3f} "
            f"| {lag:.3f} / {lwant:.3f} | {rate:.3g} / {getattr(SC.sensors, name).rate_hz:g} |"
        )
    cfg = SC.sensors.imu
    imu = Imu(dataclasses.replace(cfg, gyro_bias_std=0.0, accel_bias_std=0.0, gyro_bias_walk=0.0,
                                  accel_bias_walk=0.0), 400, np.random.default_rng(14))  # fmt: skip
    w, f = np.zeros((400, 3)), np.tile([0.0, 0.0, 9.81], (400, 1))
    v = np.stack([imu(k / cfg.rate_hz, w, f).value for k in range(20)])
    g_want, a_want = (
        cfg.gyro_noise_density * math.sqrt(cfg.rate_hz),
        cfg.accel_noise_density * math.sqrt(cfg.rate_hz),
    )
    walk = Imu(
        dataclasses.replace(cfg, gyro_noise_density=0.0, accel_noise_density=0.0),
        2000,
        np.random.default_rng(15),
    )
    walk(0.0, np.zeros((2000, 3)), np.zeros((2000, 3)))
    b = walk(300.0, np.zeros((2000, 3)), np.zeros((2000, 3))).value
    gb = math.sqrt(cfg.gyro_bias_std**2 + 300 * cfg.gyro_bias_walk**2)
    ab = math.sqrt(cfg.accel_bias_std**2 + 300 * cfg.accel_bias_walk**2)
    rows.append(
        f"| imu gyro | {v[..., :3].std():.4g} / {g_want:.4g} rad/s | — | — "
        f"| {cfg.rate_hz:g} / {cfg.rate_hz:g} |"
    )
    rows.append(f"| imu accelerometer | {(v[..., 3:] - f).std():.4g} / {a_want:.4g} m/s² | — | — | — |")
    rows.append(
        f"| imu bias after 300 s (std) | gyro {b[:, :3].std():.3g} / {gb:.3g} rad/s, accelerometer "
        f"{b[:, 3:].std():.3g} / {ab:.3g} m/s² | — | — | — |"
    )
    return "\n".join(rows)


def nees_table() -> str:
    """The filter's block: consistency on a straight run and a rolling turn."""
    from scipy.stats import chi2

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
    import test_navigation as tn

    from uuvtransport.sensing.navigation import ins_error
    from uuvtransport.sensing.pipeline import FilterNavigation

    sc = load_scenario("single_lift", {"navigation.kind": "filter"})
    m = 50
    lo, hi = chi2.ppf([0.025, 0.975], 15 * m) / m
    rows = [
        f"| run | checks inside the 95 % band [{lo:.2f}, {hi:.2f}] | mean NEES (15 expected) "
        "| position error at 60 s (RMS, m) | heading error at 60 s (RMS, deg) |",
        "|---|---|---|---|---|",
    ]
    for label, path in (
        ("straight, 0.5 m/s", tn._straight),
        ("turn, 0.05 rad/s, rolling ±0.2 rad at 0.5 Hz", tn._turning),
    ):
        nav = FilterNavigation(sc, n=m)
        an: list[float] = []
        for k, truth in enumerate(tn._truths(path, 0.05, sc.substeps, 1200, m)):
            if k == 0:
                nav.reset(truth, np.random.default_rng(7))
            else:
                nav(truth)
            if k % 10 == 0:
                f = nav.filter
                b = nav.imu.bias
                e = ins_error(f.state, truth.position, truth.velocity, truth.rotation, b[:, 3:], b[:, :3])
                an.append(float(np.einsum("ni,nij,nj->n", e, np.linalg.inv(f.state.cov), e).mean()))
        a = np.array(an)
        pos = math.sqrt(float((e[:, :3] ** 2).sum(axis=1).mean()))
        head = math.degrees(math.sqrt(float((e[:, 8] ** 2).mean())))
        rows.append(
            f"| {label} | {np.mean((a >= lo) & (a <= hi)):.0%} | {a.mean():.2f} | {pos:.3f} | {head:.3f} |"
        )
    return "\n".join(rows)


if __name__ == "__main__":
    print(nees_table() if "--nees" in sys.argv else table())
