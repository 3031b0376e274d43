"""The controllers' `Measurement`, read from MuJoCo data by ids looked up by name."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from uuvtransport.control.interface import (
    Measurement,
)
from uuvtransport.kernels import bind
from uuvtransport.kernels.measure import Kinematics, vehicle_kinematics
from uuvtransport.model.scene import Scene
from uuvtransport.sensing.state import Truth


class Measurer:
    """Reads the plain-array `Measurement` from MuJoCo data, by the ids the scene looked up by name."""

    def __init__(self, scene: Scene, hand_offset_m: float) -> None:
        self.s = scene
        self.L = hand_offset_m
        self._node_vel = np.zeros(6)  # mj_objectVelocity's (angular, linear) at the payload node, world frame
        self._bodies = np.ascontiguousarray(scene.vehicle_bodies, dtype=np.int64)
        self._dofs = np.ascontiguousarray(scene.vehicle_dof, dtype=np.int64)
        self._entry: Any = None
        self._rot_path: np.ndarray | None = None  # `start_path`: the motion at a tick's physics steps
        self._vel_path: np.ndarray | None = None
        self._recorded = False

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

    def start_path(self, substeps: int) -> None:
        """Keep the vehicles' rotations and velocities at each of a tick's `substeps` physics steps (for
        the IMU: `record` after each step, `truth` hands them over)."""
        k = len(self._bodies)
        self._rot_path = np.zeros((substeps + 1, k, 3, 3))
        self._vel_path = np.zeros((substeps + 1, k, 3))
        self._lin = (self._dofs[:, None] + np.arange(3)[None, :]).ravel()

    def record(self, data: mujoco.MjData, j: int) -> None:
        """After physics step j (0-based) of the tick: the vehicles' rotations and velocities."""
        assert self._rot_path is not None and self._vel_path is not None
        self._rot_path[j + 1] = data.xmat[self._bodies].reshape(-1, 3, 3)
        self._vel_path[j + 1] = data.qvel[self._lin].reshape(-1, 3)
        self._recorded = True

    def truth(self, data: mujoco.MjData, meas: Measurement, tension: np.ndarray) -> Truth:
        """The sensing's true state (`sensing.state.Truth`), beside this tick's measurement `meas`.

        Positions and rotations of the vehicles' bodies (their origins are their centres of mass), their
        free joints' velocities (linear in the world frame, angular in the body frame), the payload node
        as `meas` has it, the cables' tensions (4,) N.
        """
        b = self._bodies
        qvel = data.qvel.reshape(-1)
        lin = np.stack([qvel[self._dofs + i] for i in range(3)], axis=1)
        ang = np.stack([qvel[self._dofs + 3 + i] for i in range(3)], axis=1)
        rot = data.xmat[b].reshape(-1, 3, 3).copy()
        rp = vp = None
        if self._rot_path is not None and self._vel_path is not None:
            if self._recorded:  # the tick's path: its first point the last tick's, its last this one's
                rp, vp = self._rot_path.copy(), self._vel_path.copy()
            self._rot_path[0], self._vel_path[0] = rot, lin
            self._recorded = False
        return Truth(
            t=meas.t,
            position=data.xpos[b].copy(),
            velocity=lin,
            rotation=rot,
            angular_velocity=ang,
            payload_position=meas.payload_pos,
            payload_velocity=meas.payload_vel,
            tension=np.array(tension, dtype=float),
            rotation_path=rp,
            velocity_path=vp,
        )

    def _kinematics(self, data: mujoco.MjData) -> Kinematics:
        """Hand velocities (k, 3) m/s, θ, φ (k,) rad and η (k, 3) of the vehicles (`vehicle_kinematics`)."""
        k = len(self._bodies)
        out = Kinematics(np.empty((k, 3)), np.empty(k), np.empty(k), np.empty((k, 3)))
        args = (data.xmat, data.qvel, self._bodies, self._dofs, self.L, out)
        if self._entry is None:  # bound once to these argument types: no per-call typing
            self._entry = bind(vehicle_kinematics, *args)
        self._entry(*args)
        return out
