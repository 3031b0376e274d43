"""Navigation filters: each vehicle's error-state Kalman filter (INS), and the payload's track.

Plain numpy, batched over n vehicles (or n independent runs, as the consistency test has it).

`InsFilter` is the error-state (indirect) Kalman filter of an inertial navigation system, as Solà
(2017, "Quaternion kinematics for the error-state Kalman filter", §5-7) and Farrell (2008, "Aided
Navigation", ch. 11) write it: the nominal state integrates the IMU's samples, the 15-state error
(δp, δv, δθ, δb_a, δb_g) carries the covariance; the DVL, depth, heading and USBL samples correct it.
A sample that arrives late (a USBL fix, seconds after it was taken) is applied at the step it was taken
on: the filter goes back to its state there and runs forward again through the IMU samples it kept
(`Rewinding`), so a delayed sample is used exactly as a timely one would have been.

`TrackFilter` is a constant-velocity Kalman filter of the payload node from its USBL fixes, on the
control ticks, with the same rewinding.

Conventions: world frame z up, gravity (0, 0, -9.81) m/s²; R (3, 3) body to world (body x forward,
z up); the attitude error δθ is in the body frame, R_true = R·Exp(δθ); errors are true − estimate.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from uuvtransport.config.schema import ImuConfig
from uuvtransport.kernels import nav
from uuvtransport.sensing.rotation import log_so3

__all__ = ["InsState", "Rewinding", "InsFilter", "TrackFilter", "ins_error", "ins_initial_covariance"]

N_ERR = 15
P_, V_, TH_, BA_, BG_ = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12), slice(12, 15)
_KINDS = {"dvl": nav.KIND_DVL, "usbl": nav.KIND_USBL, "depth": nav.KIND_DEPTH, "heading": nav.KIND_HEADING}


@dataclass
class InsState:
    """The nominal state and error covariance of n vehicles.

    Attributes:
        p: (n, 3) position, m, world frame. v: (n, 3) velocity, m/s, world frame.
        r: (n, 3, 3) body-to-world rotation. ba: (n, 3) accelerometer bias, m/s². bg: (n, 3) gyro bias, rad/s.
        cov: (n, 15, 15) covariance of (δp, δv, δθ, δb_a, δb_g).
    """

    p: np.ndarray
    v: np.ndarray
    r: np.ndarray
    ba: np.ndarray
    bg: np.ndarray
    cov: np.ndarray

    def copy(self) -> InsState:
        """A deep copy."""
        return InsState(
            self.p.copy(), self.v.copy(), self.r.copy(), self.ba.copy(), self.bg.copy(), self.cov.copy()
        )


class Rewinding:
    """Steps of a filter kept for the last `capacity` steps, so that a late sample is applied at its own step.

    A filter built on it defines `_propagate(state, u)` (one step with input u) and `_update(state, ms)`
    (the list of measurements taken at one step, applied together), each returning the new state.
    `advance(u)` steps on; `add(step, m)` files a measurement taken at `step`; `settle()` goes back to the
    earliest step with a new measurement and runs forward again from the state kept before it, applying
    every measurement filed at each step in the order filed. A measurement older than `capacity` steps is
    dropped (`dropped` counts them).
    """

    _propagate: Callable[[Any, Any], Any]
    _update: Callable[[Any, Any], Any]

    def _start(self, state: Any, capacity: int) -> None:
        self.capacity = int(capacity)
        self.k = 0
        self.state = state
        self._before: list[Any] = [None] * self.capacity
        self._inputs: list[Any] = [None] * self.capacity
        self._meas: list[list[Any]] = [[] for _ in range(self.capacity)]
        self._before[0] = state
        self._dirty: int | None = None
        self.dropped = 0

    def advance(self, u: Any) -> None:
        """One step on with input u (applied from the current step to the next)."""
        self.settle()
        h = self.capacity
        self._inputs[self.k % h] = u
        self.state = self._propagate(self.state, u)
        self.k += 1
        self._before[self.k % h] = self.state
        self._meas[self.k % h] = []

    def add(self, step: int, m: Any) -> bool:
        """File measurement m taken at `step` (≤ the current step); False if it is too old to use."""
        if step > self.k:
            raise ValueError(f"a measurement of step {step} is ahead of the filter (step {self.k})")
        if step <= self.k - self.capacity:
            self.dropped += 1
            return False
        self._meas[step % self.capacity].append(m)
        self._dirty = step if self._dirty is None else min(self._dirty, step)
        return True

    def settle(self) -> None:
        """Apply the measurements filed since the last settle (rewinding to the earliest one's step)."""
        j = self._dirty
        if j is None:
            return
        self._dirty = None
        h = self.capacity
        x = self._before[j % h]
        if self._meas[j % h]:
            x = self._update(x, self._meas[j % h])
        for s in range(j, self.k):
            x = self._propagate(x, self._inputs[s % h])
            self._before[(s + 1) % h] = x
            if self._meas[(s + 1) % h]:
                x = self._update(x, self._meas[(s + 1) % h])
        self.state = x


def ins_initial_covariance(
    n: int,
    pos_std: float,
    vel_std: float,
    att_std: float,
    heading_std: float,
    imu: ImuConfig,
    scale: float = 1.0,
) -> np.ndarray:
    """(n, 15, 15) diagonal P0: position, velocity (m, m/s per axis), roll/pitch and heading (rad), biases."""
    d = np.concatenate(
        [
            np.full(3, pos_std**2),
            np.full(3, vel_std**2),
            [att_std**2, att_std**2, heading_std**2],
            np.full(3, (scale * imu.accel_bias_std) ** 2),
            np.full(3, (scale * imu.gyro_bias_std) ** 2),
        ]
    )
    return np.broadcast_to(np.diag(d), (n, N_ERR, N_ERR)).copy()


def ins_error(
    est: InsState, p: np.ndarray, v: np.ndarray, r: np.ndarray, ba: np.ndarray, bg: np.ndarray
) -> np.ndarray:
    """(n, 15) error true − estimate of (p, v, attitude, b_a, b_g), the attitude as Log(R̂ᵀ R) (body frame)."""
    dth = log_so3(np.swapaxes(est.r, -1, -2) @ r)
    return np.concatenate([p - est.p, v - est.v, dth, ba - est.ba, bg - est.bg], axis=1)


class InsFilter(Rewinding):
    """The error-state Kalman filter of n vehicles' inertial navigation.

    A strapdown INS in the usual two rates (Farrell 2008, §11.1; Groves 2013, §14.1): the nominal state
    integrates every IMU sample, the error covariance (its transition summed over the samples) and the
    corrections run once per filter step of `per_step` samples (a control tick). Aiding samples are
    applied at the step they were taken on.

    Args:
        imu: the IMU's configuration (its noise densities and bias walks are the process noise).
        n: vehicles.
        per_step: IMU samples per filter step.
        capacity: filter steps kept for late samples (`capacity_for`).
        noise_scale: `sensors.noise_scale` (the filter knows the devices it runs on).

    Inputs (`advance(u)`): u (per_step, n, 6), the step's IMU samples (gyro rad/s, accelerometer m/s²).
    Measurements (`add(step, (kind, value, valid, std))`), each of n vehicles, `valid` (n,) masking:
        "dvl": (n, 3) body-frame velocity, m/s; "usbl": (n, 3) position, m; std (n,) or scalar per axis;
        "depth": (n, 1) height z, m; "heading": (n, 1) φ, rad.
    """

    def __init__(
        self, imu: ImuConfig, n: int, per_step: int, capacity: int, noise_scale: float = 1.0
    ) -> None:
        self.n = n
        self.h = 1.0 / imu.rate_hz
        self.per_step = per_step
        dt = self.dt = per_step * self.h
        s = noise_scale
        qa = (s * imu.accel_noise_density) ** 2
        qg = (s * imu.gyro_noise_density) ** 2
        qaw = (s * imu.accel_bias_walk) ** 2
        qgw = (s * imu.gyro_bias_walk) ** 2
        Q = np.zeros((N_ERR, N_ERR))
        e = np.eye(3)
        # white velocity and angle noise integrated over dt (and into position), the biases' walks
        Q[P_, P_] = e * qa * dt**3 / 3.0
        Q[P_, V_] = Q[V_, P_] = e * qa * dt**2 / 2.0
        Q[V_, V_] = e * qa * dt
        Q[TH_, TH_] = e * qg * dt
        Q[BA_, BA_] = e * qaw * dt
        Q[BG_, BG_] = e * qgw * dt
        self._q = Q
        self._capacity = capacity
        self._prop, self._upd = nav.ins_propagate, nav.ins_update

    def reset(self, state: InsState) -> None:
        """Start from `state` (copied) at step 0."""
        self._start(state.copy(), self._capacity)

    def _propagate(self, x: InsState, u: np.ndarray) -> InsState:
        """One filter step through the IMU samples u (m, n, 6), sample by sample (`kernels.nav.ins_propagate`;
        its equations: `reference.navigation.ins_propagate`)."""
        y = x.copy()
        self._prop(y.p, y.v, y.r, y.ba, y.bg, y.cov, np.ascontiguousarray(u, dtype=float), self.h, self._q)
        return y

    def _update(self, x: InsState, ms: list[tuple[str, np.ndarray, np.ndarray, Any]]) -> InsState:
        """The step's measurements together (`kernels.nav.ins_update`; `reference.navigation.ins_update`)."""
        n, k = self.n, len(ms)
        kinds = np.empty(k, dtype=np.int64)
        z = np.zeros((k, n, 3))
        valid = np.empty((k, n), dtype=np.bool_)
        std = np.empty((k, n))
        for j, (kind, value, ok, sd) in enumerate(ms):
            kinds[j] = _KINDS[kind]
            z[j, :, : value.shape[1]] = np.where(ok[:, None], value, 0.0)
            valid[j] = ok
            std[j] = sd
        y = x.copy()
        self._upd(y.p, y.v, y.r, y.ba, y.bg, y.cov, kinds, z, valid, std)
        return y

    def predict(self, u: np.ndarray, steps: int) -> InsState:
        """The state `steps` filter steps past the current one, holding the IMU samples u (m, n, 6)."""
        x = self.state
        for _ in range(steps):
            x = self._propagate(x, u)
        return x


@dataclass
class _Track:
    x: np.ndarray  # (6,) position m, velocity m/s
    cov: np.ndarray  # (6, 6)

    def copy(self) -> _Track:
        return _Track(self.x.copy(), self.cov.copy())


class TrackFilter(Rewinding):
    """A constant-velocity Kalman filter of one point (the payload node) from position fixes.

    White acceleration of std `accel_std` (m/s²) per axis (the discrete Wiener-process acceleration
    model: Bar-Shalom, Li & Kirubarajan 2001, §6.2.2) over steps of dt s. Measurements
    (`add(step, (z (3,), std))`): a position fix, m, of std per axis.
    """

    def __init__(self, dt: float, accel_std: float, capacity: int) -> None:
        self.dt = dt
        self._F = np.eye(6)
        self._F[:3, 3:] = np.eye(3) * dt
        q = accel_std**2
        self._Q = np.block(
            [
                [np.eye(3) * q * dt**3 / 3, np.eye(3) * q * dt**2 / 2],
                [np.eye(3) * q * dt**2 / 2, np.eye(3) * q * dt],
            ]
        )
        self._capacity = capacity

    def reset(self, position: np.ndarray, velocity: np.ndarray, pos_std: float, vel_std: float) -> None:
        cov = np.diag(np.concatenate([np.full(3, pos_std**2), np.full(3, vel_std**2)]))
        self._start(_Track(np.concatenate([position, velocity]).astype(float), cov), self._capacity)

    def _propagate(self, x: _Track, u: Any) -> _Track:  # noqa: ARG002 - no input
        F = self._F
        return _Track(F @ x.x, F @ x.cov @ F.T + self._Q)

    def _update(self, x: _Track, ms: list[tuple[np.ndarray, float]]) -> _Track:
        for z, std in ms:
            x = self._fix(x, z, std)
        return x

    @staticmethod
    def _fix(x: _Track, z: np.ndarray, std: float) -> _Track:
        P = x.cov
        S = P[:3, :3] + np.eye(3) * std**2
        K = np.linalg.solve(S, P[:3, :]).T  # (6, 3)
        xn = x.x + K @ (z - x.x[:3])
        IKH = np.eye(6)
        IKH[:, :3] -= K
        Pn = IKH @ P @ IKH.T + (std**2) * (K @ K.T)
        return _Track(xn, 0.5 * (Pn + Pn.T))

    @property
    def position(self) -> np.ndarray:
        return self.state.x[:3]

    @property
    def velocity(self) -> np.ndarray:
        return self.state.x[3:]


def capacity_for(latency_s: float, rate_hz: float, margin_s: float = 1.0) -> int:
    """Steps to keep for samples up to `latency_s` late on a clock of `rate_hz`."""
    return int(math.ceil((latency_s + margin_s) * rate_hz)) + 2
