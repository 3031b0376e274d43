"""The fleet's state as the sensing layer takes it in (`Truth`) and gives it out (`NavEstimate`), and the
controllers' `Measurement` made from either.

Plain arrays, SI units, world frame z up; n = 4 vehicles.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from uuvtransport.control.interface import Measurement
from uuvtransport.kernels import bind
from uuvtransport.kernels.measure import Kinematics, vehicle_kinematics

__all__ = ["Truth", "NavEstimate", "MeasurementMaker"]


@dataclass(frozen=True)
class Truth:
    """The true state of the fleet at one control tick: what the sensors sense (the sim loop reads it).

    Attributes:
        t: time, s.
        position: (n, 3) the vehicles' centres of mass, m.
        velocity: (n, 3) their velocities, m/s, world frame.
        rotation: (n, 3, 3) body-to-world rotations (body x forward, z up).
        angular_velocity: (n, 3) body-frame angular velocities, rad/s.
        payload_position: (3,) the payload node, m.
        payload_velocity: (3,) its velocity, m/s.
        tension: (n,) the cables' tensions at the tow points, N.
        rotation_path: (s + 1, n, 3, 3) the rotations at the physics steps of the tick that led here (the
            first is the last tick's, the last this one's), for the IMU's samples; None: from the ticks'.
        velocity_path: (s + 1, n, 3) the velocities there, m/s; None with rotation_path.
    """

    t: float
    position: np.ndarray
    velocity: np.ndarray
    rotation: np.ndarray
    angular_velocity: np.ndarray
    payload_position: np.ndarray
    payload_velocity: np.ndarray
    tension: np.ndarray
    rotation_path: np.ndarray | None = None
    velocity_path: np.ndarray | None = None


@dataclass(frozen=True)
class NavEstimate:
    """What the fleet's navigation says of the state at one control tick (a `Navigator`'s output).

    Attributes: as `Truth` (the vehicles' estimated centres of mass, velocities, rotations and body
    rates; the payload node's track), and
        tension: (n,) the load cells' last readings, N, or None without load cells.
        position_std: (n,) each vehicle's position std, m (√ of the mean of its covariance's
            position diagonal; 0 for the exact state).
        heading_std: (n,) each vehicle's heading std, rad.
        payload_std: the payload track's position std, m.
    """

    t: float
    position: np.ndarray
    velocity: np.ndarray
    rotation: np.ndarray
    angular_velocity: np.ndarray
    payload_position: np.ndarray
    payload_velocity: np.ndarray
    tension: np.ndarray | None
    position_std: np.ndarray
    heading_std: np.ndarray
    payload_std: float


class MeasurementMaker:
    """Builds the controllers' `Measurement` from a vehicle state (true or estimated), as the sim loop's
    `Measurer` does from MuJoCo's data: the same kernel (`kernels.measure.vehicle_kinematics`) on the
    same kind of arrays, so an exact state gives the loop's own measurement.

    Args:
        n: vehicles.
        hand_offset_m: L, the hand point's distance ahead of the centre of mass, m.
    """

    def __init__(self, n: int, hand_offset_m: float) -> None:
        self.n, self.L = n, float(hand_offset_m)
        self._xmat = np.zeros((n, 9))
        self._qvel = np.zeros(6 * n)
        self._bodies = np.arange(n, dtype=np.int64)
        self._dofs = np.arange(0, 6 * n, 6, dtype=np.int64)
        self._entry: Any = None

    def __call__(self, s: Truth | NavEstimate, tension: np.ndarray | None = None) -> Measurement:
        """The measurement of state s (hand points, θ, φ, η from its rotations and rates)."""
        n = self.n
        self._xmat[:] = s.rotation.reshape(n, 9)
        q = self._qvel.reshape(n, 6)
        q[:, :3] = s.velocity
        q[:, 3:] = s.angular_velocity
        out = Kinematics(np.empty((n, 3)), np.empty(n), np.empty(n), np.empty((n, 3)), np.empty(n))
        args = (self._xmat, self._qvel, self._bodies, self._dofs, self.L, out)
        if self._entry is None:
            self._entry = bind(vehicle_kinematics, *args)
        self._entry(*args)
        hand_vel, theta, phi, eta, roll = out
        return Measurement(
            t=float(s.t),
            hand_pos=s.position + self.L * s.rotation[:, :, 0],
            hand_vel=hand_vel,
            body_pos=np.array(s.position, dtype=float),
            theta=theta,
            phi=phi,
            eta=eta,
            payload_pos=np.array(s.payload_position, dtype=float),
            payload_vel=np.array(s.payload_velocity, dtype=float),
            roll=roll,
            cable_tension=None if tension is None else np.array(tension, dtype=float),
        )
