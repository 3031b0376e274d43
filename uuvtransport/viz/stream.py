"""`run --rerun`: a run streamed to a running Rerun viewer as it goes (a `Simulation` observer).

The entities and the layout are those of `uuvtransport replay` (viz/replay.py), on the same
`sim_time` timeline, at the log rate: the hulls at their poses, the cables coloured by tension, the
formation graph, the waypoint; the edge errors, tensions, τ̄ (and ϕ̂, ‖Ŵ‖, the disturbances where
the controller has them) as time series; the events as a text log.

A viewer that is not there never costs the run: `RerunStream.connect` checks that something
listens at the address first and raises `StreamUnavailable` (one line) if not.
"""

from __future__ import annotations

import socket
from typing import Any
from urllib.parse import urlsplit

import numpy as np

from uuvtransport.guidance.formation import EDGES
from uuvtransport.model import names
from uuvtransport.model.scene import superquadric_mesh
from uuvtransport.viz.replay import (
    _PAYLOAD_COLOR,
    AXES,
    TIMELINE,
    VEHICLE_COLORS,
    _edge_name,
    _hull_local,
    _vertex_normals,
    blueprint,
)
from uuvtransport.viz.style import tension_colors, tension_scale

__all__ = ["RerunStream", "StreamUnavailable", "DEFAULT_URL", "viewer_url"]

DEFAULT_URL = "rerun+http://127.0.0.1:9876/relay"  # where a Rerun viewer listens by default
_LEVEL = {"info": "INFO", "warning": "WARN", "error": "ERROR"}


class StreamUnavailable(RuntimeError):
    """No Rerun viewer listens at the address."""


def viewer_url(value: str | None) -> str:
    """A viewer's gRPC URL from `--rerun [URL | [HOST:]PORT]` (None or "": the default viewer)."""
    if not value:
        return DEFAULT_URL
    if "://" in value:
        return value
    host, sep, port = value.rpartition(":")
    host = (host if sep else "127.0.0.1") or "127.0.0.1"
    return f"rerun+http://{host}:{port}/relay"


def _listening(url: str, timeout: float = 1.0) -> str:
    """'' if a TCP connection to the URL's host and port opens, else why not."""
    u = urlsplit(url.replace("rerun+", "", 1))
    try:
        port = u.port or 9876
    except ValueError:
        return f"{url}: not a viewer address"
    try:
        with socket.create_connection((u.hostname or "127.0.0.1", port), timeout=timeout):
            return ""
    except OSError as exc:
        return f"no Rerun viewer at {url} ({exc.strerror or exc.__class__.__name__})"


class RerunStream:
    """Streams each logged tick to a Rerun recording (a viewer, or any sink the recording has).

    Use `RerunStream.connect(url)` for a viewer; `RerunStream(recording)` streams into a recording
    set up by the caller (a file sink in the tests).
    """

    def __init__(self, recording: Any) -> None:
        self.rec = recording
        self.error: str | None = None

    @classmethod
    def connect(cls, url: str = DEFAULT_URL) -> RerunStream:
        """Stream to the viewer at `url` (its gRPC address).

        Raises:
            StreamUnavailable: nothing listens there.
        """
        why = _listening(url)
        if why:
            raise StreamUnavailable(why)
        import rerun as rr

        rec = rr.RecordingStream("uuvtransport")
        rec.connect_grpc(url)
        self = cls(rec)
        return self

    # ------------------------------------------------------------------------------ observer

    def on_reset(self, sim: Any, tick: Any) -> None:
        try:
            self._setup(sim, tick)
            self.on_tick(sim, tick)
        except Exception as exc:  # noqa: BLE001 - a viewer that goes away never costs the run
            self._fail(exc)

    def on_tick(self, sim: Any, tick: Any) -> None:
        if self.rec is None:
            return
        try:
            for e in tick.events:
                self._event(e.t, e.text, e.level)
            if tick.log or tick.done:
                self._tick(sim, tick)
        except Exception as exc:  # noqa: BLE001
            self._fail(exc)

    def on_close(self, sim: Any, result: Any) -> None:
        if self.rec is None:
            return
        try:
            s = result.summary
            self._event(float(s.sim_time_s), f"run ended: {s.status} ({s.reason})", "info")
            self.rec.flush()
            self.rec.disconnect()
        except Exception as exc:  # noqa: BLE001
            self._fail(exc)
        self.rec = None

    def _fail(self, exc: BaseException) -> None:
        self.error = f"Rerun stream stopped ({' '.join(str(exc).split())[:200] or exc.__class__.__name__})"
        self.rec = None

    # ------------------------------------------------------------------------------- logging

    def _setup(self, sim: Any, tick: Any) -> None:
        import rerun as rr

        from uuvtransport.model.scene import build_scene

        # the hulls' shapes from a scene of the scenario (the run's own model and data are not read)
        rec, sc = self.rec, sim.scenario
        scene = build_scene(sc)
        self._scale = tension_scale(sc)
        self._moving = [o.motion != "static" for o in sc.obstacles]
        cmd = tick.command
        rec.send_blueprint(
            blueprint(
                phi_hat=cmd.phi_hat is not None,
                w_hat_norm=cmd.w_hat_norm is not None,
                disturbance=cmd.disturbance_estimate is not None,
            )
        )
        rec.set_log_time_enabled(False)  # one timeline, sim_time
        rec.send_recording_name(f"{sc.name} (live, seed {sim.seed})")
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        for i in range(names.N_VEHICLES + 1):
            size, pos, quat = _hull_local(scene, scene.collision_geoms[i])
            path = self._body_path(i)
            color = VEHICLE_COLORS[i] if i < names.N_VEHICLES else _PAYLOAD_COLOR
            label = [f"UUV {i + 1}"] if i < names.N_VEHICLES else None
            rec.log(
                f"{path}/hull",
                rr.Ellipsoids3D(
                    half_sizes=[size], centers=[pos], quaternions=[quat], colors=[color],
                    fill_mode="solid", labels=label,
                ),
                static=True,
            )  # fmt: skip
        rec.log(
            "world/path/endpoints",
            rr.Points3D(
                [sc.planner.start_m, sc.planner.goal_m],
                colors=[[0, 180, 0, 255], [200, 0, 200, 255]],
                radii=0.3,
                labels=["start", "goal"],
            ),
            static=True,
        )
        centers = tick.world.obstacle_center
        for k, o in enumerate(sc.obstacles):
            verts, faces = superquadric_mesh(np.asarray(o.size_m, float), np.asarray(o.exponents, float))
            color = [140, 90, 155, 200] if self._moving[k] else [115, 128, 140, 200]
            path = f"world/obstacles/{o.name}"
            rec.log(
                f"{path}/surface",
                rr.Mesh3D(
                    vertex_positions=verts, triangle_indices=faces,
                    vertex_normals=_vertex_normals(verts, faces), albedo_factor=color,
                ),
                static=True,
            )  # fmt: skip
            rec.log(path, rr.Transform3D(translation=centers[k]), static=not self._moving[k])
        for a, b in EDGES.tolist():
            rec.log(
                f"plots/edge_error/{_edge_name(a, b)}", rr.SeriesLines(names=_edge_name(a, b)), static=True
            )
        for i in range(names.N_VEHICLES):
            col = [list(VEHICLE_COLORS[i])]
            rec.log(
                f"plots/tension/cable_{i + 1}",
                rr.SeriesLines(names=f"cable {i + 1}", colors=col),
                static=True,
            )
            for a in AXES:
                rec.log(
                    f"plots/tau_bar/{a}/uuv_{i + 1}",
                    rr.SeriesLines(names=f"UUV {i + 1}", colors=col),
                    static=True,
                )

    @staticmethod
    def _body_path(i: int) -> str:
        return f"world/{names.vehicle_prefix(i).rstrip('/')}" if i < names.N_VEHICLES else "world/payload"

    def _event(self, t: float, text: str, level: str) -> None:
        import rerun as rr

        self.rec.set_time(TIMELINE, duration=t)
        self.rec.log("events", rr.TextLog(text, level=_LEVEL.get(level, "INFO")))

    def _tick(self, sim: Any, tick: Any) -> None:
        import rerun as rr

        rec, w = self.rec, tick.world
        rec.set_time(TIMELINE, duration=tick.t)
        for i in range(names.N_VEHICLES + 1):
            q = w.body_quat[i]
            rec.log(
                self._body_path(i),
                rr.Transform3D(
                    translation=w.body_pos[i], quaternion=rr.Quaternion(xyzw=[q[1], q[2], q[3], q[0]])
                ),
            )
        tow, hook, broken = w.tow, w.hook, w.broken
        taut = tick.tension > 1e-6
        colors = tension_colors(tick.tension[None], taut[None], broken[None], self._scale)[0]
        rec.log(
            "world/cables",
            rr.LineStrips3D(
                np.stack([tow, hook], axis=1), colors=colors,
                radii=np.where(taut & ~broken, 0.025, 0.012),
            ),
        )  # fmt: skip
        m, ref = tick.measurement, tick.reference
        nodes = np.vstack([m.hand_pos, m.payload_pos])
        err = np.linalg.norm(nodes[ref.edges[:, 0]] - nodes[ref.edges[:, 1]], axis=1) - ref.d
        ok = np.abs(err) <= sim.scenario.formation.tolerance_m
        rec.log(
            "world/formation",
            rr.LineStrips3D(
                np.stack([nodes[ref.edges[:, 0]], nodes[ref.edges[:, 1]]], axis=1),
                colors=np.where(ok[:, None], [[80, 200, 120, 200]], [[255, 160, 0, 230]]).astype(np.uint8),
                radii=0.01,
            ),
        )
        rec.log("world/path/waypoint", rr.Points3D([ref.waypoint], radii=0.12, colors=[[120, 120, 255, 255]]))
        if any(self._moving):
            centers = w.obstacle_center
            for k, moving in enumerate(self._moving):
                if moving:
                    path = f"world/obstacles/{sim.scenario.obstacles[k].name}"
                    rec.log(path, rr.Transform3D(translation=centers[k]))
        for (a, b), e in zip(ref.edges.tolist(), err.tolist(), strict=True):
            rec.log(f"plots/edge_error/{_edge_name(a, b)}", rr.Scalars(e))
        cmd = tick.command
        for i in range(names.N_VEHICLES):
            # the peak over the tick's physics steps (the snatch loads a sample misses), as replay shows
            peak = max(float(tick.peak_tension[i]), float(tick.tension[i]))
            rec.log(f"plots/tension/cable_{i + 1}", rr.Scalars(peak))
            for c, a in enumerate(AXES):
                rec.log(f"plots/tau_bar/{a}/uuv_{i + 1}", rr.Scalars(float(cmd.tau_bar[i, c])))
            if cmd.w_hat_norm is not None:
                rec.log(f"plots/w_hat_norm/uuv_{i + 1}", rr.Scalars(float(cmd.w_hat_norm[i])))
            if cmd.disturbance_estimate is not None:
                for c, ax in enumerate("xyz"):
                    v = float(cmd.disturbance_estimate[i, c])
                    rec.log(f"plots/disturbance/{ax}/uuv_{i + 1}/estimate", rr.Scalars(v))
        if cmd.phi_hat is not None:
            for p, v in enumerate(cmd.phi_hat[0].tolist()):
                rec.log(f"plots/phi_hat/phi_{p + 1}", rr.Scalars(v))
        rec.log("plots/payload/scale", rr.Scalars(float(ref.scale)))
