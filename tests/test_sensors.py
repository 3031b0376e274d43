"""Each navigation sensor's statistics against its configuration (issue 25, "Evidence: each sensor").

For every device: its white noise std within 10 % over thousands of samples, its rate (the clock's sample
count over a long span), its latency as the measured lag of its output behind a known signal, its
dropout rate, and (IMU) its bias random walk's variance growth. Why the checks are independent: the
true signals are closed forms (constants, a sinusoid), every statistic is computed here with numpy from
the raw samples, and each is compared with the figure the configuration states (a std, a rate, a
latency, a probability, σ_w²·T), not with anything the sensor computed.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from uuvtransport.config.schema import Scenario, ScenarioError, load_scenario
from uuvtransport.sensing.sensors import Clock, Depth, Dvl, Heading, Imu, LoadCell, NoiseModel, Usbl

SC = Scenario()
N = 400  # units sampled at once (independent noise each)


def _rng(k: int) -> np.random.Generator:
    return np.random.default_rng(1000 + k)


def _within(measured: float, expected: float, rel: float = 0.10) -> bool:
    return abs(measured - expected) <= rel * expected


def test_imu_noise_std_is_the_density_times_the_root_of_the_rate():
    cfg = dataclasses.replace(SC.sensors.imu, gyro_bias_std=0.0, accel_bias_std=0.0, gyro_bias_walk=0.0,
                              accel_bias_walk=0.0)  # fmt: skip
    imu = Imu(cfg, N, _rng(1))
    w, f = np.full((N, 3), 0.1), np.tile([0.0, 0.0, 9.81], (N, 1))
    v = np.stack([imu(k / cfg.rate_hz, w, f).value for k in range(20)])  # 8000 samples per axis
    gyro, acc = (v[..., :3] - 0.1).std(), (v[..., 3:] - f).std()
    assert _within(gyro, cfg.gyro_noise_density * math.sqrt(cfg.rate_hz)), gyro
    assert _within(acc, cfg.accel_noise_density * math.sqrt(cfg.rate_hz)), acc


def test_imu_bias_walks_as_a_wiener_process():
    """Var(bias(T)) = bias_std² + σ_w²·T for a random walk of density σ_w started at N(0, bias_std²)."""
    cfg = dataclasses.replace(SC.sensors.imu, gyro_noise_density=0.0, accel_noise_density=0.0)
    n, T = 2000, 300.0
    imu = Imu(cfg, n, _rng(2))
    w, f = np.zeros((n, 3)), np.zeros((n, 3))
    v0 = imu(0.0, w, f).value
    for t in np.linspace(1.0, T, 30):
        v = imu(float(t), w, f).value
    assert _within(v0[:, :3].std(), cfg.gyro_bias_std)
    assert _within(v[:, :3].std(), math.sqrt(cfg.gyro_bias_std**2 + cfg.gyro_bias_walk**2 * T))
    assert _within(v[:, 3:].std(), math.sqrt(cfg.accel_bias_std**2 + cfg.accel_bias_walk**2 * T))
    # the batch of a tick's samples walks the same way
    imu2 = Imu(cfg, n, _rng(3))
    vb, _ = imu2.batch(np.linspace(0.0, T, 31), np.zeros((31, n, 3)), np.zeros((31, n, 3)))
    assert _within(vb[-1, :, :3].std(), math.sqrt(cfg.gyro_bias_std**2 + cfg.gyro_bias_walk**2 * T))
    assert _within(vb[-1, :, :3].std() ** 2 - vb[0, :, :3].std() ** 2, cfg.gyro_bias_walk**2 * T, rel=0.15)


@pytest.mark.parametrize(
    ("make", "std", "truth"),
    [
        (
            lambda cfg, n, rng: Heading(cfg.heading, n, rng),
            math.radians(SC.sensors.heading.noise_std_deg),
            0.3,
        ),
        (lambda cfg, n, rng: Depth(cfg.depth, n, rng), SC.sensors.depth.noise_std_m, -12.0),
        (lambda cfg, n, rng: LoadCell(cfg.load_cell, n, rng), SC.sensors.load_cell.noise_std_n, 5.0),
    ],
    ids=["heading", "depth", "load_cell"],
)
def test_scalar_sensor_noise_std(make, std, truth):
    dev = make(SC.sensors, N, _rng(4))
    v = np.concatenate([dev(k * 0.1, np.full(N, truth)).value[:, 0] for k in range(10)])
    assert _within(float((v - truth).std()), std)
    assert abs(float((v - truth).mean())) < 4 * std / math.sqrt(v.size)  # no bias by default


def test_dvl_noise_std_and_bottom_lock():
    cfg = SC.sensors.dvl
    dvl = Dvl(dataclasses.replace(cfg, dropout=0.0), N, _rng(5))
    vb = np.tile([0.4, -0.1, 0.05], (N, 1))
    z = np.full(N, cfg.seafloor_z_m + 10.0)  # 10 m altitude: in lock
    v = np.stack([dvl(k * 0.2, vb, z).value for k in range(10)])
    assert _within(float((v - vb).std()), cfg.noise_std_m_s)
    # bottom lock: the altitude z − seafloor_z_m within [min_altitude_m, max_altitude_m]
    alts = np.array(
        [0.01, cfg.min_altitude_m + 0.01, 1.0, cfg.max_altitude_m - 0.1, cfg.max_altitude_m + 0.5, -3.0]
    )
    dvl6 = Dvl(dataclasses.replace(cfg, dropout=0.0), 6, _rng(6))
    r = dvl6(0.0, np.zeros((6, 3)), cfg.seafloor_z_m + alts)
    assert r.valid.tolist() == [False, True, True, True, False, False]
    assert np.isnan(r.value[~r.valid]).all()


def test_usbl_noise_grows_with_slant_range_and_so_does_its_delay():
    cfg = dataclasses.replace(SC.sensors.usbl, dropout=0.0)
    ref = np.array(cfg.reference_m)
    for r_m in (5.0, 80.0):
        usbl = Usbl(cfg, N, _rng(7))
        pos = np.tile(ref + np.array([0.0, 0.0, -r_m]), (N, 1))
        rd = [usbl(k * 1.0, pos) for k in range(10)]
        v = np.stack([x.value for x in rd])
        expected = math.sqrt(cfg.noise_floor_m**2 + (cfg.noise_fraction * r_m) ** 2)
        assert _within(float((v - pos).std()), expected)
        assert np.allclose(rd[3].arrival - rd[3].t, cfg.latency_s + 2 * r_m / cfg.sound_speed_m_s)


@pytest.mark.parametrize("name", ["heading", "depth", "dvl", "usbl", "load_cell"])
def test_dropout_rate(name):
    """Lost samples: binomial, within 4σ of the configured probability over 20 000 draws."""
    p = 0.3
    cfg = dataclasses.replace(getattr(SC.sensors, name), dropout=p)
    n = 1000
    dev = {"heading": Heading, "depth": Depth, "dvl": Dvl, "usbl": Usbl, "load_cell": LoadCell}[name](
        cfg, n, _rng(8)
    )
    lost = 0
    for k in range(20):
        if name == "dvl":
            r = dev(k * 0.2, np.zeros((n, 3)), np.full(n, SC.sensors.dvl.seafloor_z_m + 5.0))
        elif name == "usbl":
            r = dev(k * 1.0, np.zeros((n, 3)))
        else:
            r = dev(k * 0.1, np.zeros(n))
        lost += int((~r.valid).sum())
    total = 20 * n
    assert abs(lost / total - p) < 4 * math.sqrt(p * (1 - p) / total)


def test_imu_dropout_rate_in_batches():
    p, n, m = 0.2, 500, 7
    imu = Imu(dataclasses.replace(SC.sensors.imu, dropout=p), n, _rng(9))
    _, valid = imu.batch(np.arange(1, m + 1) / 140.0, np.zeros((m, n, 3)), np.zeros((m, n, 3)))
    lost = float((~valid).mean())
    assert abs(lost - p) < 4 * math.sqrt(p * (1 - p) / valid.size)


@pytest.mark.parametrize(
    ("rate", "base"), [(5.0, 20.0), (1.0, 20.0), (3.0, 20.0), (20.0, 20.0), (140.0, 140.0)]
)
def test_clock_rate(rate, base):
    """Samples fall on the base clock at `rate` on average: round(k·base/rate) for the k-th."""
    c = Clock(rate, base)
    T = 100.0
    steps = [s for s in range(int(T * base)) if c.fires(s)]
    assert abs(len(steps) - rate * T) <= 1
    assert abs(np.mean(np.diff(steps)) / base - 1.0 / rate) < 1e-3 / rate
    with pytest.raises(ValueError, match="cannot be sampled"):
        Clock(2 * base, base)


@pytest.mark.parametrize(
    ("name", "latency"), [("heading", 0.3), ("depth", 0.15), ("dvl", 0.5), ("load_cell", 0.25), ("usbl", 1.2)]
)
def test_latency_is_the_measured_lag_of_the_output(name, latency):
    """The output, placed at its arrival times, lags a known sinusoid by the configured latency: the lag
    that best fits the delivered values to the true signal is found by a search over a grid."""
    cfg = dataclasses.replace(getattr(SC.sensors, name), latency_s=latency, dropout=0.0)
    if name == "usbl":
        cfg = dataclasses.replace(cfg, noise_floor_m=0.01, noise_fraction=0.0)
    dev = {"heading": Heading, "depth": Depth, "dvl": Dvl, "usbl": Usbl, "load_cell": LoadCell}[name](
        cfg, 1, _rng(10)
    )
    rate, f0 = 50.0, 0.2  # samples every 20 ms of a 0.2 Hz signal
    times = np.arange(0.0, 30.0, 1.0 / rate)

    amp = 30.0 if name == "load_cell" else 0.5  # well above each device's noise

    def signal(t):
        return amp * np.sin(2 * math.pi * f0 * t)

    arrivals, values = [], []
    ref = np.array(SC.sensors.usbl.reference_m)
    for t in times:
        s = float(signal(t))
        if name == "dvl":
            r = dev(t, np.array([[s, 0.0, 0.0]]), np.array([SC.sensors.dvl.seafloor_z_m + 5.0]))
        elif name == "usbl":
            r = dev(t, (ref + np.array([s, 0.0, -30.0]))[None])
        else:
            r = dev(t, np.array([s]))
        arrivals.append(r.arrival[0])
        values.append(r.value[0, 0] - (ref[0] if name == "usbl" else 0.0))
    arrivals, values = np.array(arrivals), np.array(values)
    lags = np.arange(0.0, 2.0, 0.005)
    cost = [np.mean((values - signal(arrivals - lag)) ** 2) for lag in lags]
    measured = lags[int(np.argmin(cost))]
    expected = latency + (2 * 30.0 / SC.sensors.usbl.sound_speed_m_s if name == "usbl" else 0.0)
    assert abs(measured - expected) <= 0.0051, (measured, expected)


def test_the_same_seed_gives_the_same_samples():
    a = NoiseModel(4, 3, 0.1, 0.2, 0.01, 0.1, np.random.default_rng(5))
    b = NoiseModel(4, 3, 0.1, 0.2, 0.01, 0.1, np.random.default_rng(5))
    for t in (0.0, 0.5, 1.0):
        va, ka = a(t, np.zeros((4, 3)))
        vb, kb = b(t, np.zeros((4, 3)))
        assert np.array_equal(va, vb) and np.array_equal(ka, kb)


def test_aiding_devices_faster_than_the_control_clock_are_refused(tmp_path):
    with pytest.raises(ScenarioError, match="sensors.dvl.rate_hz"):
        load_scenario("single_lift", {"navigation.kind": "filter", "sensors.dvl.rate_hz": 25.0})
    with pytest.raises(ScenarioError, match="sensors.imu.rate_hz"):
        load_scenario("single_lift", {"navigation.kind": "filter", "sensors.imu.rate_hz": 100.0})
    with pytest.raises(ScenarioError, match="sensors.dvl.min_altitude_m"):
        load_scenario("single_lift", {"sensors.dvl.min_altitude_m": 60.0})
