"""The sim loop's measurement (`sim.measure.Measurer`) as a numba kernel: plain arrays in and out.

It takes MuJoCo's data arrays as numpy arrays and knows nothing of MuJoCo itself; `sim.Measurer` reads
them by the ids the scene looked up by name. `reference.control.vehicle_kinematics` writes the same
equations plainly; tests hold the two together.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

__all__ = [
    "Kinematics",
    "vehicle_kinematics",
    "MjArrays",
    "MeasureIds",
    "MeasureBuffers",
    "site_velocity",
    "measure_kernel",
]


class Kinematics(NamedTuple):
    """What `vehicle_kinematics` writes, for k vehicles."""

    hand_vel: np.ndarray  # (k, 3) hand-point velocity, m/s
    theta: np.ndarray  # (k,) pitch, rad
    phi: np.ndarray  # (k,) heading, rad
    eta: np.ndarray  # (k, 3) η = (surge m/s, θ̇ rad/s, φ̇ rad/s)
    roll: np.ndarray  # (k,) roll about e1, rad: the body y axis's angle from the horizontal e3 towards e2


@njit(cache=True)
def vehicle_kinematics(
    xmat: np.ndarray, qvel: np.ndarray, bodies: np.ndarray, dofs: np.ndarray, L: float, out: Kinematics
) -> None:
    """Each vehicle's hand velocity, θ, φ, η (method.md §1, eq. 1a, 3) and roll, into `out`.

    xmat: (nbody, 9) body orientations, row-major; qvel: (nv,); bodies, dofs: (k,) the vehicles' body
    ids and free-joint dof addresses (linear velocity in the world frame, angular in the body frame);
    L: hand offset, m. e1 = R e_x, and with ω = R ω_b, ė1 = ω × e1 = ω_bz R e_y - ω_by R e_z; the hand
    point is L ahead on e1, so its velocity is v + L ė1. The roll r is the angle about e1 from the
    roll-free frame's e3 (horizontal) to the body's y axis: (y_b·e3, y_b·e2) = (cos r, sin r), which is
    atan2(R₃₂, R₃₃) (the z-y-x Euler roll the log records).
    """
    hand_vel, theta, phi, eta, roll = out.hand_vel, out.theta, out.phi, out.eta, out.roll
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
        c2 = max(ex * ex + ey * ey, 1e-18)  # cos²θ
        eta[i, 0] = ex * vx + ey * vy + ez * vz
        eta[i, 1] = dz / math.sqrt(c2)  # d(sin θ)/dt = cθ θ̇
        eta[i, 2] = (ex * dy - ey * dx) / c2  # d(atan2(ey, ex))/dt
        roll[i] = math.atan2(xmat[b, 7], xmat[b, 8])


class MjArrays(NamedTuple):
    """The MuJoCo data arrays the compiled tick reads (views of `mujoco.MjData` fields of these names)."""

    xpos: np.ndarray  # (nbody, 3) m
    xquat: np.ndarray  # (nbody, 4)
    xmat: np.ndarray  # (nbody, 9) row-major
    site_xpos: np.ndarray  # (nsite, 3) m
    qpos: np.ndarray  # (nq,)
    qvel: np.ndarray  # (nv,)
    cvel: np.ndarray  # (nbody, 6) (angular, linear) about each tree's centre of mass
    subtree_com: np.ndarray  # (nbody, 3) m
    ten_length: np.ndarray  # (ntendon,) m
    sensordata: np.ndarray  # (nsensordata,)


class MeasureIds(NamedTuple):
    """The ids a measurement reads the world by (int64), looked up once by name (`model.scene.Scene`)."""

    vehicle_bodies: np.ndarray  # (k,)
    vehicle_dofs: np.ndarray  # (k,) free-joint dof addresses
    hand_sites: np.ndarray  # (k,)
    node_site: int  # the payload node
    node_body: int  # the body the node site is on
    node_root: int  # that body's tree root (mj_objectVelocity's reference point)


class MeasureBuffers(NamedTuple):
    """What `measure_kernel` writes: the fields of `control.interface.Measurement` but t."""

    hand_pos: np.ndarray  # (k, 3) m
    hand_vel: np.ndarray  # (k, 3) m/s
    body_pos: np.ndarray  # (k, 3) m
    theta: np.ndarray  # (k,) rad
    phi: np.ndarray  # (k,) rad
    eta: np.ndarray  # (k, 3)
    roll: np.ndarray  # (k,) rad
    payload_pos: np.ndarray  # (3,) m
    payload_vel: np.ndarray  # (3,) m/s


@njit(cache=True)
def site_velocity(mj: MjArrays, body: int, root: int, site: int, out: np.ndarray) -> None:
    """out (3,): the world-frame linear velocity of a site, m/s, as MuJoCo's
    mj_objectVelocity(mjOBJ_SITE, flg_local=0) computes it: the body's spatial velocity cvel, taken about
    its tree's centre of mass, moved to the site (v − (x_site − c_root) × ω), in MuJoCo's order of
    operations (tests hold the two equal bit for bit)."""
    w0, w1, w2 = mj.cvel[body, 0], mj.cvel[body, 1], mj.cvel[body, 2]
    d0 = mj.site_xpos[site, 0] - mj.subtree_com[root, 0]
    d1 = mj.site_xpos[site, 1] - mj.subtree_com[root, 1]
    d2 = mj.site_xpos[site, 2] - mj.subtree_com[root, 2]
    out[0] = mj.cvel[body, 3] - (d1 * w2 - d2 * w1)
    out[1] = mj.cvel[body, 4] - (d2 * w0 - d0 * w2)
    out[2] = mj.cvel[body, 5] - (d0 * w1 - d1 * w0)


@njit(cache=True)
def measure_kernel(mj: MjArrays, ids: MeasureIds, L: float, out: MeasureBuffers) -> None:
    """A control tick's measurement (`control.interface.Measurement` but t) from MuJoCo's arrays, into
    `out`: the hand points and vehicle origins, `vehicle_kinematics`, the payload node and its velocity
    (`site_velocity`). L: hand offset, m."""
    for i in range(ids.hand_sites.shape[0]):
        s, b = ids.hand_sites[i], ids.vehicle_bodies[i]
        for c in range(3):
            out.hand_pos[i, c] = mj.site_xpos[s, c]
            out.body_pos[i, c] = mj.xpos[b, c]
    vehicle_kinematics(
        mj.xmat, mj.qvel, ids.vehicle_bodies, ids.vehicle_dofs, L,
        Kinematics(out.hand_vel, out.theta, out.phi, out.eta, out.roll),
    )  # fmt: skip
    for c in range(3):
        out.payload_pos[c] = mj.site_xpos[ids.node_site, c]
    site_velocity(mj, ids.node_body, ids.node_root, ids.node_site, out.payload_vel)
