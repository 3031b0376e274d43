"""The MCAP recorder: the contract's topics at each log tick, from the tick's measurement and reference."""

from __future__ import annotations

import mujoco
import numpy as np

from uuvtransport.config.schema import Scenario
from uuvtransport.control.interface import (
    N_VEHICLES,
    Command,
    Measurement,
    Reference,
)
from uuvtransport.io.log import RunLog
from uuvtransport.kernels.metrics import FrameArrays, FrameBuffers, FrameIds, FrameInput, log_frame
from uuvtransport.model.scene import Scene, superquadric_mesh
from uuvtransport.sim.live import SLACK_TENSION_N
from uuvtransport.sim.measure import Measurer


class Recorder:
    """Writes the contract's topics at each log tick, from the tick's measurement and reference.

    Holds what does not change during a run (ids, names, sizes), so a log tick only formats
    and writes.
    """

    def __init__(self, log: RunLog, sc: Scenario, scene: Scene, meas_of: Measurer) -> None:
        self.log, self.scene, self.meas_of = log, scene, meas_of
        self.tf_bodies = np.concatenate([scene.vehicle_bodies, [scene.payload_body]])
        self.names = [o.name for o in sc.obstacles]
        self.size = np.array([o.size_m for o in sc.obstacles], dtype=float).reshape(-1, 3)
        self.exponents = np.array([o.exponents for o in sc.obstacles], dtype=float).reshape(-1, 3)
        self.moving = scene.obstacle_mocap >= 0
        # cables coloured blue (no load) to red (four times their share of the payload's weight)
        self.tension_scale = max(4.0 * abs(sc.payload.net_weight_n) / N_VEHICLES, 1.0)
        # /tf rows: the five bodies, the waypoint, the moving obstacles (filled in place each log tick)
        n_frames = len(self.tf_bodies) + 1 + int(self.moving.sum())
        self._pos = np.zeros((n_frames, 3))
        self._quat = np.tile([1.0, 0.0, 0.0, 0.0], (n_frames, 1))
        self._rgba = np.ones((N_VEHICLES, 4))
        self._rgba[:, 1] = 0.2
        i64 = np.int64
        self._ids = FrameIds(
            tf_bodies=np.ascontiguousarray(self.tf_bodies, dtype=i64),
            vehicle_bodies=np.ascontiguousarray(scene.vehicle_bodies, dtype=i64),
            tow_sites=np.ascontiguousarray(scene.tow_sites, dtype=i64),
            hook_sites=np.ascontiguousarray(scene.hook_sites, dtype=i64),
            cables=np.ascontiguousarray(scene.cables, dtype=i64),
        )

    @staticmethod
    def frames(sc: Scenario) -> list[str]:
        """/tf child frames: the vehicles, the payload, the waypoint, then each moving obstacle."""
        return (
            [f"uuv_{i + 1}" for i in range(N_VEHICLES)]
            + ["payload", "waypoint"]
            + [f"obstacle/{o.name}" for o in sc.obstacles if o.motion != "static"]
        )

    def setup(self, t: float, centers: np.ndarray) -> None:
        """The scene's shapes for Foxglove (foxglove.SceneUpdate), once."""
        m = self.scene.model
        hull = 2 * m.geom_size[self.scene.collision_geoms]
        ellipsoids = [
            (f"uuv_{i + 1}", f"uuv_{i + 1}", hull[i], (0.95, 0.75, 0.1, 1.0)) for i in range(N_VEHICLES)
        ]
        ellipsoids.append(("payload", "payload", hull[N_VEHICLES], (0.85, 0.25, 0.2, 1.0)))
        meshes = []
        for k, name in enumerate(self.names):
            verts, faces = superquadric_mesh(self.size[k], self.exponents[k], n_lat=12, n_lon=24)
            if self.moving[k]:
                meshes.append(
                    (
                        f"obstacle/{name}",
                        f"obstacle/{name}",
                        np.zeros(3),
                        verts,
                        faces,
                        (0.55, 0.35, 0.6, 0.8),
                    )
                )
            else:
                meshes.append(("world", f"obstacle/{name}", centers[k], verts, faces, (0.45, 0.5, 0.55, 0.8)))
        self.log.scene_setup(t, ellipsoids=ellipsoids, meshes=meshes)

    def tick(
        self,
        t: float,
        data: mujoco.MjData,
        meas: Measurement,
        ref: Reference,
        cmd: Command,
        tension: np.ndarray,
        rest_length: np.ndarray,
        broken: np.ndarray,
        force: np.ndarray,
        centers: np.ndarray | None,
        vels: np.ndarray | None,
        peak_tension: np.ndarray | None = None,
    ) -> None:
        log, scene = self.log, self.scene
        nb = len(self.tf_bodies)
        pos, quat = self._pos, self._quat
        out = FrameBuffers(
            pos=pos,
            quat=quat,
            roll=np.empty(N_VEHICLES),
            actual=np.empty(len(ref.d)),
            length=np.empty(N_VEHICLES),
            taut=np.empty(N_VEHICLES, dtype=bool),
            dist_true=np.empty((N_VEHICLES, 3)),
            tow=np.empty((N_VEHICLES, 3)),
            hook=np.empty((N_VEHICLES, 3)),
            rgba=self._rgba,
        )
        swing = log_frame(
            FrameArrays(data.xpos, data.xquat, data.xmat, data.site_xpos, data.ten_length),
            self._ids,
            FrameInput(
                hand=meas.hand_pos,
                payload=meas.payload_pos,
                edges=np.ascontiguousarray(ref.edges, dtype=np.int64),
                tension=tension,
                force=force,
                broken=broken,
                slack_n=SLACK_TENSION_N,
                tension_scale=self.tension_scale,
            ),
            out,
        )
        roll, actual, length, taut, dist_true, tow, hook, rgba = out[2:]
        pos[nb] = ref.waypoint
        if centers is not None and nb + 1 < len(pos):
            pos[nb + 1 :] = centers[self.moving]
        log.tf(t, pos, quat)
        log.state(
            t,
            hand=meas.hand_pos,
            body=meas.body_pos,
            payload=meas.payload_pos,
            payload_velocity=meas.payload_vel,
            waypoint=ref.waypoint,
            waypoint_velocity=ref.waypoint_vel,
            hand_velocity=meas.hand_vel,
            pitch=meas.theta,
            heading=meas.phi,
            roll=roll,
            payload_swing_deg=swing,
            current=np.asarray(scene.model.opt.wind),
        )
        log.formation(t, edges=ref.edges, desired=ref.d, actual=actual, scale=ref.scale)
        log.cables(
            t,
            tension=tension,
            length=length,
            taut=taut,
            broken=broken,
            rest_length=rest_length,
            peak_tension=peak_tension,
        )
        log.control(
            t,
            tau_bar=cmd.tau_bar,
            tau_hand=cmd.tau_hand,
            phi_hat=cmd.phi_hat,
            w_hat_norm=cmd.w_hat_norm,
            disturbance_estimate=cmd.disturbance_estimate,
            disturbance_true=dist_true,
        )
        if self.names and centers is not None and vels is not None:
            log.obstacles(
                t, names=self.names, center=centers, size=self.size, exponents=self.exponents, velocity=vels
            )
        log.scene_cables(t, tow=tow, hook=hook, rgba=rgba)
