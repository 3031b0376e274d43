"""Navigation sensors: each device's samples of the true state, with rate, noise, bias, latency and dropout.

Plain numpy. One class per device, each with the `Sensor` interface: its owner calls it at its sample
times (`Clock`) with the true quantity it measures, for n units at once (one per vehicle, or per
cable), and gets a `Reading`: the value, whether each unit's sample was lost, and when it arrives.
Every random draw comes from the generator the sensor was given, so the same seed gives the same
samples. Units are SI; angles are radians (the config gives degrees where a datasheet does).

    imu = Imu(sc.sensors.imu, n=4, rng=np.random.default_rng(1))
    r = imu(t, omega_body, specific_force_body)      # r.value (4, 6): gyro rad/s, accelerometer m/s²
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from uuvtransport.config.schema import (
    DepthConfig,
    DvlConfig,
    HeadingConfig,
    ImuConfig,
    LoadCellConfig,
    UsblConfig,
)

__all__ = [
    "Reading",
    "Sensor",
    "Clock",
    "NoiseModel",
    "Imu",
    "Heading",
    "Depth",
    "Dvl",
    "Usbl",
    "LoadCell",
    "wrap_angle",
    "GRAVITY",
]

GRAVITY = np.array([0.0, 0.0, -9.81])  # world frame, z up, m/s² (the scene's gravity, fleet.GRAVITY_M_S2)


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angles wrapped to [-π, π)."""
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class Reading:
    """One sample of one device on n units.

    Attributes:
        t: when the quantity was measured, s.
        arrival: (n,) when the sample reaches its user (t + the device's latency), s.
        value: (n, d) the reading, in the device's units (NaN where not valid).
        valid: (n,) False where the sample was lost (dropout, out of range).
    """

    t: float
    arrival: np.ndarray
    value: np.ndarray
    valid: np.ndarray


@runtime_checkable
class Sensor(Protocol):
    """One device on each of n units, sampled at its own rate.

    Attributes:
        name: the device ("imu", "dvl", ...).
        rate_hz: samples per second.
        latency_s: delay from a sample to its user, s (a USBL fix adds its travel time).
    """

    name: str
    rate_hz: float
    latency_s: float

    def reset(self, rng: np.random.Generator) -> None:
        """Start again: new initial biases drawn from `rng`, which every later draw also uses."""
        ...

    def __call__(self, t: float, *truth: np.ndarray) -> Reading:
        """The sample at time t (s, non-decreasing from call to call) of the true quantities."""
        ...


class Clock:
    """A device's sample steps on a base clock (the IMU's): sample k falls on step round(k·base/rate).

    A real vehicle stamps every device on one clock; so does the filter, which applies each sample at
    the base step it was taken on.
    """

    def __init__(self, rate_hz: float, base_hz: float) -> None:
        if rate_hz > base_hz * (1 + 1e-12):
            raise ValueError(f"a device at {rate_hz:g} Hz cannot be sampled on a {base_hz:g} Hz clock")
        self.ratio = base_hz / rate_hz
        self.k = 0
        self.next_step = 0

    def fires(self, step: int) -> bool:
        """Whether the device samples at base step `step` (called with every step, in order)."""
        if step < self.next_step:
            return False
        self.k += 1
        self.next_step = round(self.k * self.ratio)
        return True


class NoiseModel:
    """value = truth + bias + white noise for n units × d axes, the bias a random walk; samples lost at
    random.

    The bias starts at N(0, bias_std²) and walks by N(0, bias_walk²·Δt) between samples Δt apart, so its
    variance after a time T is bias_std² + bias_walk²·T (a Wiener process sampled exactly).

    Args:
        n: units; d: axes.
        noise_std: white noise std per axis (scalar or (d,)).
        bias_std: std of the initial bias per axis.
        bias_walk: bias random-walk density per axis, per √s.
        dropout: probability that a unit's sample is lost.
        rng: every draw's generator.
    """

    def __init__(
        self,
        n: int,
        d: int,
        noise_std: float | np.ndarray,
        bias_std: float | np.ndarray = 0.0,
        bias_walk: float | np.ndarray = 0.0,
        dropout: float = 0.0,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.n, self.d = n, d
        self.noise_std = np.broadcast_to(np.asarray(noise_std, dtype=float), (d,)).copy()
        self.bias_std = np.broadcast_to(np.asarray(bias_std, dtype=float), (d,)).copy()
        self.bias_walk = np.broadcast_to(np.asarray(bias_walk, dtype=float), (d,)).copy()
        self.dropout = float(dropout)
        self.reset(rng if rng is not None else np.random.default_rng(0))

    def reset(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self.bias = rng.standard_normal((self.n, self.d)) * self.bias_std
        self._t: float | None = None

    def __call__(
        self, t: float, truth: np.ndarray, noise_std: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """(value (n, d), valid (n,)) at time t for truth (n, d); `noise_std` (n, d) replaces the std."""
        rng = self.rng
        if self._t is not None and t > self._t and self.bias_walk.any():
            self.bias += rng.standard_normal((self.n, self.d)) * (self.bias_walk * math.sqrt(t - self._t))
        self._t = t
        std = self.noise_std if noise_std is None else noise_std
        value = truth + self.bias + rng.standard_normal((self.n, self.d)) * std
        valid = rng.random(self.n) >= self.dropout if self.dropout > 0.0 else np.ones(self.n, dtype=bool)
        return value, valid

    def batch(self, times: np.ndarray, truth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(values (m, n, d), valid (m, n)) at m increasing times (m,) for truth (m, n, d): m calls in one."""
        rng = self.rng
        m = len(times)
        if self.bias_walk.any():
            t_prev = times[0] if self._t is None else self._t
            dts = np.diff(np.concatenate([[t_prev], times]))
            steps = rng.standard_normal((m, self.n, self.d)) * (
                self.bias_walk * np.sqrt(np.maximum(dts, 0.0))[:, None, None]
            )
            bias = self.bias + np.cumsum(steps, axis=0)
            self.bias = bias[-1].copy()
        else:
            bias = self.bias[None]
        self._t = float(times[-1])
        value = truth + bias + rng.standard_normal((m, self.n, self.d)) * self.noise_std
        valid = (
            rng.random((m, self.n)) >= self.dropout
            if self.dropout > 0.0
            else np.ones((m, self.n), dtype=bool)
        )
        return value, valid


def _reading(t: float, latency: float | np.ndarray, value: np.ndarray, valid: np.ndarray) -> Reading:
    value = np.where(valid[:, None], value, np.nan)
    arrival = np.broadcast_to(t + np.asarray(latency, dtype=float), valid.shape).copy()
    return Reading(t=float(t), arrival=arrival, value=value, valid=valid)


class Imu:
    """Gyro and accelerometer at each vehicle's centre of mass, in its body frame.

    Call with ω (n, 3) rad/s, the body-frame angular velocity, and f (n, 3) m/s², the body-frame
    specific force Rᵀ(a − g) (an accelerometer at rest reads +9.81 m/s² up). Value (n, 6): the gyro's
    three axes, then the accelerometer's. White noise per sample: the noise density × √rate_hz.
    """

    name = "imu"

    def __init__(self, cfg: ImuConfig, n: int, rng: np.random.Generator, noise_scale: float = 1.0) -> None:
        self.cfg = cfg
        self.rate_hz = cfg.rate_hz
        self.latency_s = cfg.latency_s
        s = noise_scale
        root = math.sqrt(cfg.rate_hz)
        self.gyro_std = s * cfg.gyro_noise_density * root
        self.accel_std = s * cfg.accel_noise_density * root
        self.model = NoiseModel(
            n,
            6,
            noise_std=np.repeat([self.gyro_std, self.accel_std], 3),
            bias_std=s * np.repeat([cfg.gyro_bias_std, cfg.accel_bias_std], 3),
            bias_walk=s * np.repeat([cfg.gyro_bias_walk, cfg.accel_bias_walk], 3),
            dropout=cfg.dropout,
            rng=rng,
        )

    def reset(self, rng: np.random.Generator) -> None:
        self.model.reset(rng)

    @property
    def bias(self) -> np.ndarray:
        """(n, 6) the current true biases (gyro rad/s, accelerometer m/s²): for tests and the log."""
        return self.model.bias

    def __call__(self, t: float, omega: np.ndarray, specific_force: np.ndarray) -> Reading:
        value, valid = self.model(t, np.concatenate([omega, specific_force], axis=1))
        return _reading(t, self.latency_s, value, valid)

    def batch(
        self, times: np.ndarray, omega: np.ndarray, specific_force: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """m samples at once: (values (m, n, 6), valid (m, n)) at times (m,) for ω, f (m, n, 3) (a lost
        sample's value is left as drawn: the caller holds the last one); they arrive latency_s later."""
        return self.model.batch(
            np.asarray(times, dtype=float), np.concatenate([omega, specific_force], axis=2)
        )


class Heading:
    """Compass/AHRS heading φ (rad, from +x towards +y, wrapped to [-π, π)). Call with φ (n,)."""

    name = "heading"

    def __init__(
        self, cfg: HeadingConfig, n: int, rng: np.random.Generator, noise_scale: float = 1.0
    ) -> None:
        self.rate_hz, self.latency_s = cfg.rate_hz, cfg.latency_s
        s = noise_scale
        self.noise_std = s * math.radians(cfg.noise_std_deg)
        self.model = NoiseModel(
            n,
            1,
            self.noise_std,
            s * math.radians(cfg.bias_std_deg),
            s * math.radians(cfg.bias_walk_deg),
            cfg.dropout,
            rng,
        )

    def reset(self, rng: np.random.Generator) -> None:
        self.model.reset(rng)

    def __call__(self, t: float, heading: np.ndarray) -> Reading:
        value, valid = self.model(t, np.asarray(heading, dtype=float)[:, None])
        return _reading(t, self.latency_s, wrap_angle(value), valid)


class Depth:
    """Pressure depth sensor: the height z (m, world frame, up) of the centre of mass. Call with z (n,)."""

    name = "depth"

    def __init__(self, cfg: DepthConfig, n: int, rng: np.random.Generator, noise_scale: float = 1.0) -> None:
        self.rate_hz, self.latency_s = cfg.rate_hz, cfg.latency_s
        s = noise_scale
        self.noise_std = s * cfg.noise_std_m
        self.model = NoiseModel(
            n, 1, self.noise_std, s * cfg.bias_std_m, s * cfg.bias_walk_m, cfg.dropout, rng
        )

    def reset(self, rng: np.random.Generator) -> None:
        self.model.reset(rng)

    def __call__(self, t: float, z: np.ndarray) -> Reading:
        value, valid = self.model(t, np.asarray(z, dtype=float)[:, None])
        return _reading(t, self.latency_s, value, valid)


class Dvl:
    """Doppler velocity log: the body-frame velocity over the sea floor (m/s), in bottom lock only.

    Call with the body-frame velocity (n, 3) and the height z (n,) of the vehicle; the sample is valid
    where the altitude z − seafloor_z_m lies within [min_altitude_m, max_altitude_m] and the ping was
    not lost (dropout).
    """

    name = "dvl"

    def __init__(self, cfg: DvlConfig, n: int, rng: np.random.Generator, noise_scale: float = 1.0) -> None:
        self.cfg = cfg
        self.rate_hz, self.latency_s = cfg.rate_hz, cfg.latency_s
        self.noise_std = noise_scale * cfg.noise_std_m_s
        self.model = NoiseModel(n, 3, self.noise_std, dropout=cfg.dropout, rng=rng)

    def reset(self, rng: np.random.Generator) -> None:
        self.model.reset(rng)

    def in_range(self, z: np.ndarray) -> np.ndarray:
        """(n,) whether a vehicle at height z (m) has bottom lock."""
        alt = np.asarray(z, dtype=float) - self.cfg.seafloor_z_m
        return (alt >= self.cfg.min_altitude_m) & (alt <= self.cfg.max_altitude_m)

    def __call__(self, t: float, velocity_body: np.ndarray, z: np.ndarray) -> Reading:
        value, valid = self.model(t, np.asarray(velocity_body, dtype=float))
        return _reading(t, self.latency_s, value, valid & self.in_range(z))


class Usbl:
    """Acoustic position fixes (m, world frame) from a transceiver at `reference_m`.

    Call with the true positions (n, 3). Each axis's noise std is √(floor² + (fraction·r)²) at the slant
    range r; the fix arrives latency_s + 2r/sound speed after it was taken.
    """

    name = "usbl"

    def __init__(self, cfg: UsblConfig, n: int, rng: np.random.Generator, noise_scale: float = 1.0) -> None:
        self.cfg = cfg
        self.rate_hz, self.latency_s = cfg.rate_hz, cfg.latency_s
        self.scale = noise_scale
        self.reference = np.asarray(cfg.reference_m, dtype=float)
        self.model = NoiseModel(n, 3, 0.0, dropout=cfg.dropout, rng=rng)

    def reset(self, rng: np.random.Generator) -> None:
        self.model.reset(rng)

    def noise_std(self, position: np.ndarray) -> np.ndarray:
        """(n,) the per-axis noise std (m) of a fix at `position` (n, 3): √(floor² + (fraction·r)²)."""
        r = np.linalg.norm(np.asarray(position, dtype=float) - self.reference, axis=-1)
        return self.scale * np.sqrt(self.cfg.noise_floor_m**2 + (self.cfg.noise_fraction * r) ** 2)

    def delay(self, position: np.ndarray) -> np.ndarray:
        """(n,) s from a fix of `position` (n, 3) to its arrival: latency_s + 2r/sound speed."""
        r = np.linalg.norm(np.asarray(position, dtype=float) - self.reference, axis=-1)
        return self.cfg.latency_s + 2.0 * r / self.cfg.sound_speed_m_s

    def __call__(self, t: float, position: np.ndarray) -> Reading:
        position = np.asarray(position, dtype=float)
        std = np.repeat(self.noise_std(position)[:, None], 3, axis=1)
        value, valid = self.model(t, position, noise_std=std)
        return _reading(t, self.delay(position), value, valid)


class LoadCell:
    """A load cell on each cable at its vehicle's tow point: tension, N. Call with the tensions (n,)."""

    name = "load_cell"

    def __init__(
        self, cfg: LoadCellConfig, n: int, rng: np.random.Generator, noise_scale: float = 1.0
    ) -> None:
        self.rate_hz, self.latency_s = cfg.rate_hz, cfg.latency_s
        self.noise_std = noise_scale * cfg.noise_std_n
        self.model = NoiseModel(n, 1, self.noise_std, dropout=cfg.dropout, rng=rng)

    def reset(self, rng: np.random.Generator) -> None:
        self.model.reset(rng)

    def __call__(self, t: float, tension: np.ndarray) -> Reading:
        value, valid = self.model(t, np.asarray(tension, dtype=float)[:, None])
        return _reading(t, self.latency_s, value, valid)
