"""The controller interface, the measurement and reference it reads, and the baseline PD law.

Plain numpy: nothing here knows MuJoCo or MCAP. The sim loop fills a
`Measurement` from the physics and a `Reference` from the planner and
formation, calls the controller once per control tick and applies the
returned `Command.tau_bar` through the vehicles' actuators.

Conventions (method.md §1): world frame z up; per vehicle the pitch
(elevation) angle θ is positive nose up, the heading φ is measured from +x
towards +y; the forward axis is e1 = (cθ cφ, cθ sφ, sθ). Node indices are
0..3 for the vehicles' hand points and 4 for the payload node.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from uuvtransport.fleet import N_VEHICLES, PAYLOAD_NODE

__all__ = [
    "N_VEHICLES",
    "ALL_VEHICLES",
    "PAYLOAD_NODE",
    "VehicleDesign",
    "Measurement",
    "Reference",
    "Planner",
    "Command",
    "Controller",
    "hand_point_frame",
    "tau_bar_from_hand_force",
    "BaselinePD",
]


# The default of Reference.active and .tethered: shared (a tick's Reference allocates nothing for
# them, and a controller can tell it by identity) and read-only, so no one can change every
# Reference's default by writing into it.
ALL_VEHICLES = np.ones(N_VEHICLES, dtype=bool)
ALL_VEHICLES.flags.writeable = False


@dataclass(frozen=True)
class VehicleDesign:
    """The controller's design model of one vehicle (method.md §1, paper Sec. 5).

    Attributes:
        mass_kg: m, kg.
        inertia_pitch_kgm2: I1, kg·m².
        inertia_yaw_kgm2: I2, kg·m².
        damping: D̄, (3, 3), in (N·s/m, N·m·s/rad) per row of η = (v, ω_θ, ω_φ).
        hand_offset_m: L, the hand point's distance ahead of the mass centre, m.
        max_surge_n: surge force limit, N (|τ̄_1| ≤ this).
        max_pitch_nm: pitch torque limit, N·m.
        max_yaw_nm: yaw torque limit, N·m.
        max_pitch_rad: the |θ| the controller must keep away from (J is singular at 90°).
    """

    mass_kg: float = 10.0
    inertia_pitch_kgm2: float = 0.8
    inertia_yaw_kgm2: float = 0.03
    damping: tuple[tuple[float, float, float], ...] = (
        (0.5, 0.0, 0.0),
        (0.0, 0.05, 0.0),
        (0.0, 0.0, 0.8),
    )
    hand_offset_m: float = 0.5
    max_surge_n: float = 40.0
    max_pitch_nm: float = 15.0
    max_yaw_nm: float = 10.0
    max_pitch_rad: float = float(np.deg2rad(60.0))

    @property
    def limits(self) -> np.ndarray:
        """(3,) actuator limits (N, N·m, N·m)."""
        return np.array([self.max_surge_n, self.max_pitch_nm, self.max_yaw_nm])


@dataclass(frozen=True)
class Measurement:
    """What the controller is told of the world at one control tick.

    Attributes:
        t: simulation time, s.
        hand_pos: (4, 3) hand-point positions H, m, world frame.
        hand_vel: (4, 3) hand-point velocities, m/s.
        body_pos: (4, 3) vehicles' mass-centre positions, m.
        theta: (4,) pitch (elevation) angles θ, rad, positive nose up.
        phi: (4,) heading angles φ, rad.
        eta: (4, 3) η = (surge speed m/s, θ̇ rad/s, φ̇ rad/s).
        payload_pos: (3,) payload node position, m (the lifting point, or the
            midpoint of the two lifting points).
        payload_vel: (3,) payload node velocity, m/s.
        roll: (4,) roll about e1, rad: the angle from the roll-free frame's e3 to the body's y
            axis (method.md §1); None where a plant has no roll (the paper's model).
        cable_tension: (4,) the cables' load-cell readings, N, or None where the rig has none (the
            default: the exact state and no load cells, `navigation.kind = "ideal"`).
        age: (5,) how old what this measurement says of each node is, s (0: as of t), or None where
            every node is as of t. With acoustic links (`comms.enabled`) a vehicle's own row is fresh
            and its neighbours' and the payload's rows are as last received, extrapolated over their age.

    With `navigation.kind = "filter"` every quantity is an estimate (docs/model.md, "Sensing, links and
    thrusters"); the truth goes to the observers only (`Tick.measurement`).
    """

    t: float
    hand_pos: np.ndarray
    hand_vel: np.ndarray
    body_pos: np.ndarray
    theta: np.ndarray
    phi: np.ndarray
    eta: np.ndarray
    payload_pos: np.ndarray
    payload_vel: np.ndarray
    roll: np.ndarray | None = None
    cable_tension: np.ndarray | None = None
    age: np.ndarray | None = None


@dataclass(frozen=True)
class Reference:
    """What the planner and formation ask for at one control tick.

    Attributes:
        waypoint: (3,) planned waypoint p_v for the payload node, m.
        waypoint_vel: (3,) its velocity v_v, m/s.
        edges: (m, 2) int node pairs (i, j), 0-based, payload = 4.
        d: (m,) desired edge lengths d_ij, m.
        d_dot: (m,) their rates ḋ_ij, m/s.
        shape: (5, 3) desired node positions relative to the payload node, m
            (p*_i - p*_5, already scaled), consistent with `d`.
        active: (4,) bool, vehicles still in the formation (a vehicle whose
            cable broke may be dropped).
        scale: the formation's scale s (method.md §6), 1 at the nominal shape.
        tethered: (4,) bool, whose cable is still intact (the rig's break signal:
            a load cell or break wire, not a slack reading).
    """

    waypoint: np.ndarray
    waypoint_vel: np.ndarray
    edges: np.ndarray
    d: np.ndarray
    d_dot: np.ndarray
    shape: np.ndarray
    active: np.ndarray = field(default_factory=lambda: ALL_VEHICLES)
    scale: float = 1.0
    tethered: np.ndarray = field(default_factory=lambda: ALL_VEHICLES)


@dataclass(frozen=True)
class Command:
    """What the controller returns.

    Attributes:
        tau_bar: (4, 3) actuator inputs τ̄ = (surge N, pitch N·m, yaw N·m),
            already within the design limits.
        tau_hand: (4, 3) hand-point force τ, N, that τ̄ realises (τ̄ = Aᵀτ).
        phi_hat: (4, 12) adapted parameters ϕ̂, or None for laws without them.
        w_hat_norm: (4,) Frobenius norms of the NN weights Ŵ, or None.
        disturbance_estimate: (4, 3) the NN's disturbance estimate τ̂_w at the
            hand point, N, or None.
    """

    tau_bar: np.ndarray
    tau_hand: np.ndarray
    phi_hat: np.ndarray | None = None
    w_hat_norm: np.ndarray | None = None
    disturbance_estimate: np.ndarray | None = None


@runtime_checkable
class Planner(Protocol):
    """Makes each tick's `Reference` (waypoint and desired formation) from the measured payload.

    `Simulation(planner=...)` takes one; `uuvtransport.guidance.planner.Guidance` (IFF + formation
    scaler, `sim.build.make_planner`) is the default.
    """

    def __call__(self, t: float, dt: float, payload: np.ndarray) -> Reference:
        """The reference at time t (s) over a tick dt (s), given the payload node (3,) m."""
        ...


@runtime_checkable
class Controller(Protocol):
    """One formation controller: measurement and reference in, actuator inputs out."""

    def reset(self, seed: int) -> None:
        """Reset internal state (adaptive parameters, filters); `seed` fixes any randomness."""
        ...

    def __call__(self, meas: Measurement, ref: Reference, dt: float) -> Command:
        """Compute the command for one control tick of length `dt` seconds."""
        ...


def hand_point_frame(theta: np.ndarray, phi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The orthonormal frame (e1, e2, e3) of method.md §1 for each vehicle.

    Args:
        theta: (k,) pitch angles, rad.
        phi: (k,) heading angles, rad.

    Returns:
        e1, e2, e3: each (k, 3).
    """
    ct, st, cp, sp = np.cos(theta), np.sin(theta), np.cos(phi), np.sin(phi)
    e1 = np.stack([ct * cp, ct * sp, st], axis=-1)
    e2 = np.stack([-st * cp, -st * sp, ct], axis=-1)
    e3 = np.stack([-sp, cp, np.zeros_like(phi)], axis=-1)
    return e1, e2, e3


def tau_bar_from_hand_force(
    tau: np.ndarray, theta: np.ndarray, phi: np.ndarray, hand_offset_m: float
) -> np.ndarray:
    """τ̄ = Aᵀτ = (e1·τ, L e2·τ, L cθ e3·τ) (method.md §1, after eq. 8).

    Args:
        tau: (k, 3) hand-point forces, N.
        theta, phi: (k,) pitch and heading, rad.
        hand_offset_m: L, m.

    Returns:
        (k, 3) actuator inputs (surge N, pitch N·m, yaw N·m).
    """
    e1, e2, e3 = hand_point_frame(theta, phi)
    L = hand_offset_m
    return np.stack(
        [
            np.einsum("ij,ij->i", e1, tau),
            L * np.einsum("ij,ij->i", e2, tau),
            L * np.cos(theta) * np.einsum("ij,ij->i", e3, tau),
        ],
        axis=-1,
    )


class BaselinePD:
    """A PD law on the hand points towards their formation slots.

    Each vehicle's slot is the waypoint plus its desired offset from the
    payload node (`Reference.shape`); the hand-point force is
    τ = k_p (slot - p) + k_d (v_v - ṗ), mapped to the actuators by τ̄ = Aᵀτ
    and clipped to the design limits. It ignores the payload's actual
    position, the cables and the rigidity graph: it is the honest yardstick
    the paper's controller is compared with.

    Args:
        design: the vehicle design (limits and L).
        kp: proportional gain, N/m.
        kd: derivative gain, N·s/m.
    """

    def __init__(self, design: VehicleDesign, kp: float = 8.0, kd: float = 12.0) -> None:
        self.design = design
        self.kp = float(kp)
        self.kd = float(kd)
        self._limits = design.limits

    def reset(self, seed: int) -> None:  # noqa: ARG002 - stateless law
        return None

    def __call__(self, meas: Measurement, ref: Reference, dt: float) -> Command:  # noqa: ARG002
        slots = ref.waypoint + ref.shape[:N_VEHICLES]
        tau = self.kp * (slots - meas.hand_pos) + self.kd * (ref.waypoint_vel - meas.hand_vel)
        theta = np.clip(meas.theta, -self.design.max_pitch_rad, self.design.max_pitch_rad)
        tau_bar = tau_bar_from_hand_force(tau, theta, meas.phi, self.design.hand_offset_m)
        tau_bar = np.clip(tau_bar, -self._limits, self._limits)
        tau_bar[~ref.active] = 0.0
        return Command(tau_bar=tau_bar, tau_hand=tau)
