"""The controllers' `Measurement`, read from MuJoCo data by ids looked up by name."""

from __future__ import annotations

import mujoco
import numpy as np

from uuvtransport.control.interface import (
    Measurement,
)
from uuvtransport.kernels.measure import vehicle_kinematics
from uuvtransport.kernels.measure import warm_up as _warm_measure
from uuvtransport.model.scene import Scene


class Measurer:
    """Reads the plain-array `Measurement` from MuJoCo data, by the ids the scene looked up by name."""

    def __init__(self, scene: Scene, hand_offset_m: float) -> None:
        self.s = scene
        self.L = hand_offset_m
        self._vd = scene.vehicle_dof[:, None] + np.arange(6)
        self._node_vel = np.zeros(6)  # mj_objectVelocity's (angular, linear) at the payload node, world frame
        # the vehicles' kinematics by `_measure_jit` (the same numbers); False: the numpy expressions below
        self.compiled = True
        self._bodies = np.ascontiguousarray(scene.vehicle_bodies, dtype=np.int64)
        self._dofs = np.ascontiguousarray(scene.vehicle_dof, dtype=np.int64)
        _warm_measure()

    def __call__(self, data: mujoco.MjData) -> Measurement:
        s = self.s
        hand_vel, theta, phi, eta = self._kinematics(data)
        mujoco.mj_objectVelocity(s.model, data, mujoco.mjtObj.mjOBJ_SITE, s.node_site, self._node_vel, 0)
        return Measurement(
            t=float(data.time),
            hand_pos=data.site_xpos[s.hand_sites],
            hand_vel=hand_vel,
            body_pos=data.xpos[s.vehicle_bodies],
            theta=theta,
            phi=phi,
            eta=eta,
            payload_pos=data.site_xpos[s.node_site].copy(),
            payload_vel=self._node_vel[3:].copy(),
        )

    def _kinematics(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Hand velocities (k, 3) m/s, θ, φ (k,) rad and η (k, 3) of the vehicles."""
        if self.compiled:
            k = len(self._bodies)
            out = (np.empty((k, 3)), np.empty(k), np.empty(k), np.empty((k, 3)))
            vehicle_kinematics(data.xmat, data.qvel, self._bodies, self._dofs, self.L, *out)
            return out
        R = data.xmat[self.s.vehicle_bodies].reshape(-1, 3, 3)
        qv = data.qvel[self._vd]
        v = qv[:, :3]
        # e1 = R e_x, and with ω = R ω_b (a free joint's angular velocity is in the body frame),
        # ė1 = ω × e1 = R (ω_b × e_x) = ω_bz R e_y - ω_by R e_z: no cross product needed
        e1 = R[:, :, 0]
        de1 = R[:, :, 1] * qv[:, 5:6] - R[:, :, 2] * qv[:, 4:5]
        # the hand point is L ahead on the forward axis, so its velocity is v + L ė1 (eq. 3)
        hand_vel = v + self.L * de1
        ex, ey, ez = e1[:, 0], e1[:, 1], e1[:, 2]
        theta = np.arcsin(np.minimum(np.maximum(ez, -1.0), 1.0))
        phi = np.arctan2(ey, ex)
        c2 = np.maximum(ex * ex + ey * ey, 1e-18)  # cos²θ
        eta = np.empty((len(ex), 3))
        eta[:, 0] = (e1 * v).sum(axis=1)
        eta[:, 1] = de1[:, 2] / np.sqrt(c2)
        eta[:, 2] = (ex * de1[:, 1] - ey * de1[:, 0]) / c2
        return hand_vel, theta, phi, eta

    def roll(self, data: mujoco.MjData) -> np.ndarray:
        """(4,) roll angles, rad: rotation of the body's z axis about its forward axis."""
        xmat = data.xmat[self.s.vehicle_bodies].reshape(-1, 3, 3)
        return np.arctan2(xmat[:, 2, 1], xmat[:, 2, 2])
