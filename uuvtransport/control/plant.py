"""The paper's idealised plant: n nodes with the §1 vehicle dynamics, integrated in numpy (method.md §1)."""

from __future__ import annotations

import numpy as np

from uuvtransport.control.interface import Measurement, VehicleDesign, hand_point_frame

__all__ = ["IdealisedPlant"]


class IdealisedPlant:
    """n independent vehicles with the model of method.md §1 (eq. 1a, 1b, 3, 4); no cables, no water.

    State per node: mass-centre position p_c (m), pitch θ and heading φ (rad), and
    η = (v m/s, ω_θ rad/s, ω_φ rad/s). The equations are

        ṗ_c = v e1,  θ̇ = ω_θ,  φ̇ = ω_φ                     (eq. 1a)
        M̄ η̇ + D̄ η = τ̄ + τ̄_w                               (eq. 1b)

    with M̄ = diag(m, I1, I2) and D̄ from `design`. The hand point is p = p_c + L e1
    (eq. 3) with velocity ṗ = A η (eq. 4). `step` integrates one step by classical RK4
    with the inputs held constant over the step (zero-order hold).

    Args:
        design: the vehicles' parameters (all nodes share them), SI units.
        hand_pos: (n, 3) initial hand-point positions, m.
        theta: (n,) initial pitch, rad.
        phi: (n,) initial heading, rad.
        eta: (n, 3) initial η; zeros when omitted.
    """

    def __init__(
        self,
        design: VehicleDesign,
        hand_pos: np.ndarray,
        theta: np.ndarray,
        phi: np.ndarray,
        eta: np.ndarray | None = None,
    ) -> None:
        self.design = design
        self.L = float(design.hand_offset_m)
        self.m_bar = np.array([design.mass_kg, design.inertia_pitch_kgm2, design.inertia_yaw_kgm2])
        self.d_bar = np.asarray(design.damping, dtype=float)
        hand_pos = np.asarray(hand_pos, dtype=float)
        n = hand_pos.shape[0]
        theta = np.asarray(theta, dtype=float).reshape(n)
        phi = np.asarray(phi, dtype=float).reshape(n)
        e1, _, _ = hand_point_frame(theta, phi)
        x = np.zeros((n, 8))
        x[:, 0:3] = hand_pos - self.L * e1
        x[:, 3] = theta
        x[:, 4] = phi
        x[:, 5:8] = 0.0 if eta is None else np.asarray(eta, dtype=float)
        self.x = x
        self.t = 0.0

    @property
    def n(self) -> int:
        """Number of nodes."""
        return self.x.shape[0]

    def _f(self, x: np.ndarray, tau_total: np.ndarray) -> np.ndarray:
        """Time derivative of the (n, 8) state under the total input τ̄ + τ̄_w (n, 3)."""
        theta, phi, eta = x[:, 3], x[:, 4], x[:, 5:8]
        ct = np.cos(theta)
        xd = np.empty_like(x)
        xd[:, 0] = eta[:, 0] * ct * np.cos(phi)
        xd[:, 1] = eta[:, 0] * ct * np.sin(phi)
        xd[:, 2] = eta[:, 0] * np.sin(theta)
        xd[:, 3] = eta[:, 1]
        xd[:, 4] = eta[:, 2]
        xd[:, 5:8] = (tau_total - eta @ self.d_bar.T) / self.m_bar
        return xd

    def step(self, tau_bar: np.ndarray, dt: float, tau_bar_w: np.ndarray | None = None) -> None:
        """Advance by `dt` seconds with actuator input τ̄ (n, 3) and disturbance τ̄_w (n, 3), both held.

        Args:
            tau_bar: (n, 3) (surge N, pitch N·m, yaw N·m).
            dt: step, s.
            tau_bar_w: (n, 3) disturbance in the same units, or None for none.
        """
        u = np.asarray(tau_bar, dtype=float)
        if tau_bar_w is not None:
            u = u + tau_bar_w
        x = self.x
        k1 = self._f(x, u)
        k2 = self._f(x + 0.5 * dt * k1, u)
        k3 = self._f(x + 0.5 * dt * k2, u)
        k4 = self._f(x + dt * k3, u)
        self.x = x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        self.t += dt

    @property
    def body_pos(self) -> np.ndarray:
        """(n, 3) mass-centre positions p_c, m."""
        return self.x[:, 0:3].copy()

    @property
    def theta(self) -> np.ndarray:
        """(n,) pitch, rad."""
        return self.x[:, 3].copy()

    @property
    def phi(self) -> np.ndarray:
        """(n,) heading, rad."""
        return self.x[:, 4].copy()

    @property
    def eta(self) -> np.ndarray:
        """(n, 3) η = (v m/s, ω_θ rad/s, ω_φ rad/s)."""
        return self.x[:, 5:8].copy()

    @property
    def hand_pos(self) -> np.ndarray:
        """(n, 3) hand-point positions p = p_c + L e1 (eq. 3), m."""
        e1, _, _ = hand_point_frame(self.x[:, 3], self.x[:, 4])
        return self.x[:, 0:3] + self.L * e1

    @property
    def hand_vel(self) -> np.ndarray:
        """(n, 3) hand-point velocities ṗ = A η = v e1 + L ω_θ e2 + L cθ ω_φ e3 (eq. 4), m/s."""
        theta, eta = self.x[:, 3], self.x[:, 5:8]
        e1, e2, e3 = hand_point_frame(theta, self.x[:, 4])
        return (
            eta[:, 0:1] * e1 + self.L * eta[:, 1:2] * e2 + (self.L * np.cos(theta) * eta[:, 2])[:, None] * e3
        )

    def measurement(self) -> Measurement:
        """The `Measurement` for a five-node plant: nodes 0..3 are the vehicles, node 4 the payload node.

        Raises:
            ValueError: if the plant does not have exactly five nodes.
        """
        if self.n != 5:
            raise ValueError(f"measurement() needs 5 nodes (4 vehicles + payload), the plant has {self.n}")
        p, v = self.hand_pos, self.hand_vel
        return Measurement(
            t=self.t,
            hand_pos=p[:4],
            hand_vel=v[:4],
            body_pos=self.x[:4, 0:3].copy(),
            theta=self.x[:4, 3].copy(),
            phi=self.x[:4, 4].copy(),
            eta=self.x[:4, 5:8].copy(),
            payload_pos=p[4],
            payload_vel=v[4],
        )
