"""The controllers' `Measurement`, read from MuJoCo data by ids looked up by name (`kernels.measure`)."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from uuvtransport.control.interface import Measurement
from uuvtransport.kernels import bind
from uuvtransport.kernels.measure import MeasureBuffers, MeasureIds, MjArrays, measure_kernel
from uuvtransport.model.scene import Scene
from uuvtransport.sensing.state import Truth

__all__ = ["Measurer", "MotionPath", "mj_arrays", "measure_ids", "measure_buffers"]


def mj_arrays(data: mujoco.MjData) -> MjArrays:
    """Views of the MuJoCo data arrays the compiled tick reads (they follow every step of `data`)."""
    return MjArrays(
        data.xpos, data.xquat, data.xmat, data.site_xpos, data.qpos, data.qvel, data.cvel, data.subtree_com,
        data.ten_length, data.sensordata,
    )  # fmt: skip


def measure_ids(scene: Scene) -> MeasureIds:
    """The ids `kernels.measure.measure_kernel` reads a scene's world by."""
    m = scene.model
    node_body = int(m.site_bodyid[scene.node_site])
    i64 = np.int64
    return MeasureIds(
        vehicle_bodies=np.ascontiguousarray(scene.vehicle_bodies, dtype=i64),
        vehicle_dofs=np.ascontiguousarray(scene.vehicle_dof, dtype=i64),
        hand_sites=np.ascontiguousarray(scene.hand_sites, dtype=i64),
        node_site=int(scene.node_site),
        node_body=node_body,
        node_root=int(m.body_rootid[node_body]),
    )


def measure_buffers(k: int = 4) -> MeasureBuffers:
    """Fresh buffers for the measurement of k vehicles."""
    return MeasureBuffers(
        np.empty((k, 3)), np.empty((k, 3)), np.empty((k, 3)), np.empty(k), np.empty(k), np.empty((k, 3)),
        np.empty(k), np.empty(3), np.empty(3),
    )  # fmt: skip


class Measurer:
    """Reads the plain-array `Measurement` from MuJoCo data, by the ids the scene looked up by name.

    Each call returns new arrays (a controller may keep them).
    """

    def __init__(self, scene: Scene, hand_offset_m: float) -> None:
        self.s = scene
        self.L = float(hand_offset_m)
        self.ids = measure_ids(scene)
        self._data: Any = None
        self._mj: MjArrays | None = None
        self._entry: Any = None

    def __call__(self, data: mujoco.MjData) -> Measurement:
        if data is not self._data:
            self._data, self._mj = data, mj_arrays(data)
        out = measure_buffers(len(self.ids.vehicle_bodies))
        if self._entry is None:  # bound once to these argument types: no per-call typing
            self._entry = bind(measure_kernel, self._mj, self.ids, self.L, out)
        self._entry(self._mj, self.ids, self.L, out)
        return Measurement(
            t=float(data.time),
            hand_pos=out.hand_pos,
            hand_vel=out.hand_vel,
            body_pos=out.body_pos,
            theta=out.theta,
            phi=out.phi,
            eta=out.eta,
            payload_pos=out.payload_pos,
            payload_vel=out.payload_vel,
            roll=out.roll,
        )


class MotionPath:
    """The vehicles' rotations and velocities at each physics step of a control tick, for the IMU's
    samples (the World fills it after each step, `Measurer.truth` hands it over).

    Args:
        scene: the compiled scene.
        substeps: physics steps per control tick.

    Attributes:
        rot: (substeps + 1, k, 3, 3) body-to-world rotations; row 0 the last tick's, row j + 1 after step j.
        vel: (substeps + 1, k, 3) linear velocities, m/s, world frame.
    """

    def __init__(self, scene: Scene, substeps: int) -> None:
        self.bodies = np.ascontiguousarray(scene.vehicle_bodies, dtype=np.int64)
        dofs = np.ascontiguousarray(scene.vehicle_dof, dtype=np.int64)
        k = len(self.bodies)
        self.lin = (dofs[:, None] + np.arange(3)[None, :]).ravel()
        self.rot = np.zeros((substeps + 1, k, 3, 3))
        self.vel = np.zeros((substeps + 1, k, 3))
        self.recorded = False

    def record(self, data: mujoco.MjData, j: int) -> None:
        """After physics step j (0-based) of the tick: the vehicles' rotations and velocities."""
        self.rot[j + 1] = data.xmat[self.bodies].reshape(-1, 3, 3)
        self.vel[j + 1] = data.qvel[self.lin].reshape(-1, 3)
        self.recorded = True


def truth(
    data: mujoco.MjData, meas: Measurement, tension: np.ndarray, ids: MeasureIds, path: MotionPath | None
) -> Truth:
    """The sensing's true state (`sensing.state.Truth`), beside this tick's true measurement `meas`.

    Positions and rotations of the vehicles' bodies (their origins are their centres of mass), their
    free joints' velocities (linear in the world frame, angular in the body frame), the payload node as
    `meas` has it, the cables' tensions (4,) N; with `path`, the tick's motion step by step (its first
    point the last tick's, its last this one's), and `path` restarted at this tick.
    """
    b, dofs = ids.vehicle_bodies, ids.vehicle_dofs
    qvel = data.qvel.reshape(-1)
    lin = np.stack([qvel[dofs + i] for i in range(3)], axis=1)
    ang = np.stack([qvel[dofs + 3 + i] for i in range(3)], axis=1)
    rot = data.xmat[b].reshape(-1, 3, 3).copy()
    rp = vp = None
    if path is not None:
        if path.recorded:
            rp, vp = path.rot.copy(), path.vel.copy()
        path.rot[0], path.vel[0] = rot, lin
        path.recorded = False
    return Truth(
        t=meas.t,
        position=data.xpos[b].copy(),
        velocity=lin,
        rotation=rot,
        angular_velocity=ang,
        payload_position=np.array(meas.payload_pos, dtype=float),
        payload_velocity=np.array(meas.payload_vel, dtype=float),
        tension=np.array(tension, dtype=float),
        rotation_path=rp,
        velocity_path=vp,
    )
