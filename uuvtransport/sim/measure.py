"""The controllers' `Measurement`, read from MuJoCo data by ids looked up by name (`kernels.measure`)."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from uuvtransport.control.interface import Measurement
from uuvtransport.kernels import bind
from uuvtransport.kernels.measure import MeasureBuffers, MeasureIds, MjArrays, measure_kernel
from uuvtransport.model.scene import Scene

__all__ = ["Measurer", "mj_arrays", "measure_ids", "measure_buffers"]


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
