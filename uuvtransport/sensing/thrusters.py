"""Thrusters with dynamics: allocation of τ̄ to four stern thrusters, their speed lag, and what they give.

Plain numpy, batched over n vehicles. Each vehicle carries four thrusters along its body x axis at the
stern, at ±arm across: port (+y), starboard (−y), top (+z), bottom (−z). A thrust T along +x at
(x, y, z) gives the moment r × F = (0, z·T, −y·T); with pitch positive nose up (a torque about −y,
models/uuv.xml) the thrusts T (port, starboard, top, bottom) give

    surge = T_p + T_s + T_t + T_b,   pitch = arm·(T_b − T_t),   yaw = arm·(T_s − T_p),

τ̄ = B·T with B (3, 4); the allocation is B's pseudo-inverse T = B⁺τ̄ (the least total squared thrust),
each thrust then within its limits. A thruster turns at a normalised speed n in [-1, 1] (1 = full
forward) and gives T = T_fwd·n² for n ≥ 0, −T_rev·n² for n < 0: the quadratic propeller law T ∝ n|n|
of a fixed-pitch propeller in bollard pull (Fossen 2011, "Handbook of Marine Craft Hydrodynamics and
Motion Control", §6.7), asymmetric as a ducted thruster's is. Its speed follows the command as a
first-order lag of time constant τ, rate-limited to |ṅ| ≤ rate; a command inside the ESC's dead band
is 0. Electrical power P = P_max·|n|³ (a propeller's power ∝ n³), energy its integral.

    thr = Thrusters(sc.thrusters, n=4, h=sc.sim.timestep_s)
    tau = thr.step(tau_bar, substeps=7)      # (7, 4, 3): what the thrusters give at each physics step
    thr.energy_wh                            # (4,) W·h so far
"""

from __future__ import annotations

import math

import numpy as np

from uuvtransport.config.schema import ThrustersConfig

__all__ = ["Thrusters", "allocation_matrix", "N_THRUSTERS"]

N_THRUSTERS = 4  # port, starboard, top, bottom


def allocation_matrix(arm_m: float) -> np.ndarray:
    """B (3, 4): τ̄ = (surge N, pitch N·m, yaw N·m) = B·T, T the thrusts (port, starboard, top, bottom), N."""
    a = float(arm_m)
    return np.array([[1.0, 1.0, 1.0, 1.0], [0.0, 0.0, -a, a], [-a, a, 0.0, 0.0]])


class Thrusters:
    """Each of n vehicles' four stern thrusters, stepped at the physics step.

    Args:
        cfg: the [thrusters] table.
        n: vehicles.
        h: the physics step, s (the speed lag is integrated exactly over it).

    Attributes:
        speed: (n, 4) the thrusters' normalised speeds n.
        energy_j: (n,) electrical energy used so far, J (`energy_wh` in W·h).
    """

    def __init__(self, cfg: ThrustersConfig, n: int, h: float) -> None:
        self.cfg = cfg
        self.n = n
        self.h = h
        self.B = allocation_matrix(cfg.arm_m)
        self.B_pinv = np.linalg.pinv(self.B)
        self.t_fwd, self.t_rev = cfg.max_thrust_forward_n, cfg.max_thrust_reverse_n
        self._decay = 1.0 - math.exp(-h / cfg.time_constant_s)  # exact first-order step over h
        self._dn_max = cfg.max_rate_per_s * h
        self.reset()

    def reset(self) -> None:
        self.speed = np.zeros((self.n, N_THRUSTERS))
        self.energy_j = np.zeros(self.n)

    @property
    def energy_wh(self) -> np.ndarray:
        """(n,) electrical energy used so far, W·h."""
        return self.energy_j / 3600.0

    def allocate(self, tau_bar: np.ndarray) -> np.ndarray:
        """(n, 4) thrusts, N, for τ̄ (n, 3): the pseudo-inverse's, each clipped to [-T_rev, T_fwd]."""
        thrust = np.asarray(tau_bar, dtype=float) @ self.B_pinv.T
        return np.clip(thrust, -self.t_rev, self.t_fwd)

    def speed_command(self, thrust: np.ndarray) -> np.ndarray:
        """(n, 4) speeds for thrusts (n, 4) N by the inverse thrust law, 0 inside the dead band."""
        t = np.asarray(thrust, dtype=float)
        n_cmd = np.where(
            t >= 0.0, np.sqrt(np.maximum(t, 0.0) / self.t_fwd), -np.sqrt(np.maximum(-t, 0.0) / self.t_rev)
        )
        return np.where(np.abs(n_cmd) < self.cfg.deadband, 0.0, n_cmd)

    def thrust(self, speed: np.ndarray) -> np.ndarray:
        """(…, 4) thrusts, N, at normalised speeds: T_fwd·n² forward, −T_rev·n² reverse."""
        return np.where(speed >= 0.0, self.t_fwd, self.t_rev) * speed * np.abs(speed)

    def step(self, tau_bar: np.ndarray, substeps: int, gain: np.ndarray | None = None) -> np.ndarray:
        """Hold the command τ̄ (n, 3) for `substeps` physics steps; (substeps, n, 3) the τ̄ the thrusters give.

        Args:
            tau_bar: (n, 3) commanded (surge N, pitch N·m, yaw N·m).
            substeps: physics steps of h s.
            gain: (n,) a fault's factor on what each vehicle's thrusters give (1 = healthy), or None.

        The speed moves by (n_cmd − n)(1 − e^(−h/τ)) each step (the first-order lag's exact step for a
        held command), at most rate·h.
        """
        n_cmd = self.speed_command(self.allocate(tau_bar))
        s = self.speed
        gap = n_cmd - s
        if np.abs(gap).max(initial=0.0) * self._decay <= self._dn_max:
            # the lag's steps shrink from the first: the rate limit never binds, the closed form holds
            k = np.arange(1, substeps + 1)[:, None, None]
            speeds = n_cmd - gap * (1.0 - self._decay) ** k  # (substeps, n, 4)
        else:
            speeds = np.empty((substeps,) + s.shape)
            for j in range(substeps):
                s = s + np.clip((n_cmd - s) * self._decay, -self._dn_max, self._dn_max)
                speeds[j] = s
        out = self.thrust(speeds) @ self.B.T
        self.energy_j += self.cfg.max_power_w * self.h * (np.abs(speeds) ** 3).sum(axis=(0, 2))
        self.speed = speeds[-1].copy()
        if gain is not None:
            out *= np.asarray(gain, dtype=float)[None, :, None]
        return out
