"""Compiled (numba) kernel for the sim loop's measurement (`sim.Measurer`): plain arrays in and out.

It takes MuJoCo's data arrays as numpy arrays and knows nothing of MuJoCo itself; `sim.Measurer`
reads them by the ids the scene looked up by name. Tests hold it to the numpy expressions it replaces.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["vehicle_kinematics", "warm_up"]


@njit(cache=True)
def vehicle_kinematics(
    xmat: np.ndarray,
    qvel: np.ndarray,
    bodies: np.ndarray,
    dofs: np.ndarray,
    L: float,
    hand_vel: np.ndarray,
    theta: np.ndarray,
    phi: np.ndarray,
    eta: np.ndarray,
) -> None:
    """Each vehicle's hand velocity (k, 3) m/s, θ, φ (k,) rad and η = (surge m/s, θ̇, φ̇ rad/s) (k, 3).

    xmat: (nbody, 9) body orientations, row-major; qvel: (nv,); bodies, dofs: (k,) the vehicles' body
    ids and free-joint dof addresses (linear velocity in the world frame, angular in the body frame).
    e1 = R e_x, ė1 = ω_bz R e_y - ω_by R e_z, the hand point L ahead on e1 (eq. 3).
    """
    for i in range(bodies.shape[0]):
        b, a = bodies[i], dofs[i]
        wy, wz = qvel[a + 4], qvel[a + 5]
        ex, ey, ez = xmat[b, 0], xmat[b, 3], xmat[b, 6]
        dx = xmat[b, 1] * wz - xmat[b, 2] * wy
        dy = xmat[b, 4] * wz - xmat[b, 5] * wy
        dz = xmat[b, 7] * wz - xmat[b, 8] * wy
        vx, vy, vz = qvel[a], qvel[a + 1], qvel[a + 2]
        hand_vel[i, 0] = vx + L * dx
        hand_vel[i, 1] = vy + L * dy
        hand_vel[i, 2] = vz + L * dz
        theta[i] = math.asin(min(max(ez, -1.0), 1.0))
        phi[i] = math.atan2(ey, ex)
        c2 = max(ex * ex + ey * ey, 1e-18)
        eta[i, 0] = ex * vx + ey * vy + ez * vz
        eta[i, 1] = dz / math.sqrt(c2)
        eta[i, 2] = (ex * dy - ey * dx) / c2


_WARM = False


def warm_up() -> None:
    """Load (or compile, the first time) the kernel now, so that a run's first tick does not pay for it."""
    global _WARM
    if not _WARM:
        one = np.zeros(1, dtype=np.int64)
        out = (np.empty((1, 3)), np.empty(1), np.empty(1), np.empty((1, 3)))
        vehicle_kinematics(np.eye(3).reshape(1, 9), np.zeros(6), one, one, 0.5, *out)
        _WARM = True
