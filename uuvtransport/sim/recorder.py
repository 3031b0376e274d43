"""The MCAP recorder's frames: the contract's per-tick topics at each log tick, from the `Tick` alone.

A log tick's values come from the tick's row (`sim.tick.RowSource`): `fill_frame`, one numba call,
copies them into the log's frame (`io.log.FrameLayout`) and derives what the topics show (edge lengths
and errors, taut flags, the true disturbance, the cables' colours, the payload's swing:
`kernels.metrics.log_frame`); `io.log.RunLog.write_frame` writes the frame's messages in one call. A
Tick made by hand (no row) is laid out the same way from its fields, in Python.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from uuvtransport.config.schema import Scenario
from uuvtransport.control.interface import N_VEHICLES
from uuvtransport.fleet import HULL_HALF_LENGTH_M, HULL_RADIUS_M, PAYLOAD_SEMI_AXES_M
from uuvtransport.io.log import FrameLayout, RunLog
from uuvtransport.kernels import bind
from uuvtransport.kernels.metrics import FrameBuffers, FrameInput, log_frame
from uuvtransport.kernels.tick import TickLayout, row_views
from uuvtransport.model.scene import superquadric_mesh
from uuvtransport.sim.live import SLACK_TENSION_N
from uuvtransport.sim.tick import RowSource, Tick, w_hat_norm

__all__ = ["Recorder", "fill_frame"]


@njit(cache=True)
def _view(vals: np.ndarray, voff: np.ndarray, i: int, n: int) -> np.ndarray:
    return vals[voff[i] : voff[i] + n]


@njit(cache=True)
def fill_frame(
    row: np.ndarray,
    off: np.ndarray,
    vals: np.ndarray,
    voff: np.ndarray,
    edges: np.ndarray,
    moving: np.ndarray,
    size: np.ndarray,
    exponents: np.ndarray,
    wn: np.ndarray,
    slack_n: float,
    tension_scale: float,
    scratch: FrameBuffers,
) -> None:
    """A log tick's frame (`io.log.FrameLayout`'s fields, in its order) from the tick's row.

    edges: (m, 2) the reference's; moving: (j,) int64, the obstacles on /tf; size, exponents: (k, 3)
    the obstacles'; wn: (4,) the command's ‖Ŵ_i‖ (`sim.tick.w_hat_norm`, numpy's einsum, in Python).
    """
    v = row_views(row, off)
    meas, ref, cmd, w = v.meas, v.ref, v.cmd, v.world
    n, m, k = meas.hand_pos.shape[0], edges.shape[0], w.obstacle_center.shape[0]
    swing = log_frame(
        FrameInput(
            meas.hand_pos, meas.payload_pos, edges, v.tension, w.tow, w.hook, w.force, w.broken, slack_n,
            tension_scale,
        ),
        scratch,
    )  # fmt: skip
    nb = w.pose_pos.shape[0]
    f = nb + 1 + moving.shape[0]
    _view(vals, voff, 0, 1)[0] = v.t[0]
    pos = _view(vals, voff, 1, 3 * f).reshape((f, 3))
    quat = _view(vals, voff, 2, 4 * f).reshape((f, 4))
    pos[:nb] = w.pose_pos
    quat[:nb] = w.pose_quat
    pos[nb] = ref.waypoint
    for r in range(nb + 1, f):
        pos[r] = w.obstacle_center[moving[r - nb - 1]]
    for r in range(nb, f):
        quat[r, 0], quat[r, 1], quat[r, 2], quat[r, 3] = 1.0, 0.0, 0.0, 0.0
    _view(vals, voff, 3, 3 * n)[:] = meas.hand_pos.ravel()
    _view(vals, voff, 4, 3 * n)[:] = meas.body_pos.ravel()
    _view(vals, voff, 5, 3)[:] = meas.payload_pos
    _view(vals, voff, 6, 3)[:] = meas.payload_vel
    _view(vals, voff, 7, 3)[:] = ref.waypoint
    _view(vals, voff, 8, 3)[:] = ref.waypoint_vel
    _view(vals, voff, 9, 3 * n)[:] = meas.hand_vel.ravel()
    _view(vals, voff, 10, n)[:] = meas.theta
    _view(vals, voff, 11, n)[:] = meas.phi
    _view(vals, voff, 12, n)[:] = w.roll
    _view(vals, voff, 13, 1)[0] = swing
    _view(vals, voff, 14, 3)[:] = w.current
    _view(vals, voff, 15, m)[:] = ref.d
    actual = _view(vals, voff, 16, m)
    actual[:] = scratch.actual
    err = _view(vals, voff, 17, m)
    for j in range(m):
        err[j] = scratch.actual[j] - ref.d[j]
    _view(vals, voff, 18, 1)[0] = ref.scale[0]
    _view(vals, voff, 19, n)[:] = v.tension
    _view(vals, voff, 20, n)[:] = w.cable_length
    taut = _view(vals, voff, 21, n)
    for i in range(n):
        taut[i] = 1.0 if scratch.taut[i] else 0.0
    _view(vals, voff, 22, n)[:] = w.broken
    _view(vals, voff, 23, n)[:] = w.rest_length
    _view(vals, voff, 24, n)[:] = v.log_peak_tension
    _view(vals, voff, 25, 3 * n)[:] = cmd.tau_bar.ravel()
    _view(vals, voff, 26, 3 * n)[:] = cmd.tau_hand.ravel()
    _view(vals, voff, 27, 12 * n)[:] = cmd.phi_hat.ravel()
    _view(vals, voff, 28, n)[:] = wn
    _view(vals, voff, 29, 3 * n)[:] = cmd.disturbance.ravel()
    _view(vals, voff, 30, 3 * n)[:] = scratch.dist_true.ravel()
    _view(vals, voff, 31, 3 * k)[:] = w.obstacle_center.ravel()
    _view(vals, voff, 32, 3 * k)[:] = size.ravel()
    _view(vals, voff, 33, 3 * k)[:] = exponents.ravel()
    _view(vals, voff, 34, 3 * k)[:] = w.obstacle_velocity.ravel()
    pts = _view(vals, voff, 35, 6 * n).reshape((2 * n, 3))
    cols = _view(vals, voff, 36, 8 * n).reshape((2 * n, 4))
    for i in range(n):
        pts[2 * i] = w.tow[i]
        pts[2 * i + 1] = w.hook[i]
        cols[2 * i] = scratch.rgba[i]
        cols[2 * i + 1] = scratch.rgba[i]


class Recorder:
    """Writes the contract's per-tick topics at each log tick, from the Tick and the scenario.

    Holds what does not change during a run (the obstacles' shapes, the frame's layout), so a log tick
    is one compiled call to lay out its values and one to write them.
    """

    def __init__(self, log: RunLog, sc: Scenario, tick: Tick) -> None:
        self.log, self.scenario = log, sc
        self.names = [o.name for o in sc.obstacles]
        self.size = np.array([o.size_m for o in sc.obstacles], dtype=float).reshape(-1, 3)
        self.exponents = np.array([o.exponents for o in sc.obstacles], dtype=float).reshape(-1, 3)
        self.moving = np.array(
            [j for j, o in enumerate(sc.obstacles) if o.motion != "static"], dtype=np.int64
        )
        # cables coloured blue (no load) to red (four times their share of the payload's weight)
        self.tension_scale = max(4.0 * abs(sc.payload.net_weight_n) / N_VEHICLES, 1.0)
        self.edges = np.ascontiguousarray(tick.reference.edges, dtype=np.int64)
        m = len(self.edges)
        self._scratch = FrameBuffers(np.empty(m), np.empty(N_VEHICLES, dtype=bool), np.empty((N_VEHICLES, 3)),
                                     np.empty((N_VEHICLES, 4)))  # fmt: skip
        self._fill: Any = None  # fill_frame bound to its argument types at the first log tick
        self._has: tuple[bool, bool, bool] | None = None
        self._lay: FrameLayout | None = None
        self._vals = np.zeros(0)

    @staticmethod
    def frames(sc: Scenario) -> list[str]:
        """/tf child frames: the vehicles, the payload, the waypoint, then each moving obstacle."""
        return (
            [f"uuv_{i + 1}" for i in range(N_VEHICLES)]
            + ["payload", "waypoint"]
            + [f"obstacle/{o.name}" for o in sc.obstacles if o.motion != "static"]
        )

    def setup(self, t: float, centers: np.ndarray) -> None:
        """The scene's shapes for Foxglove (foxglove.SceneUpdate), once: the hulls' ellipsoids (the model
        files' sizes, `fleet`) and the obstacles' surfaces, the static ones at `centers` (k, 3) m."""
        hull = 2 * np.array([HULL_HALF_LENGTH_M, HULL_RADIUS_M, HULL_RADIUS_M])
        ellipsoids = [
            (f"uuv_{i + 1}", f"uuv_{i + 1}", hull, (0.95, 0.75, 0.1, 1.0)) for i in range(N_VEHICLES)
        ]
        ellipsoids.append(("payload", "payload", 2 * np.array(PAYLOAD_SEMI_AXES_M), (0.85, 0.25, 0.2, 1.0)))
        meshes = []
        moving = set(self.moving.tolist())
        for k, name in enumerate(self.names):
            verts, faces = superquadric_mesh(self.size[k], self.exponents[k], n_lat=12, n_lon=24)
            if k in moving:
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

    def _layout(self, has: tuple[bool, bool, bool]) -> FrameLayout:
        """The frame's layout for a command with these optional fields (the log's programs switched to
        it when it changes)."""
        if has != self._has or self._lay is None:
            self._lay = self.log.frame_layout(len(self.edges), self.edges, self.names, has)
            self._has = has
            if len(self._vals) != self._lay.size:
                self._vals = np.zeros(self._lay.size)
        return self._lay

    def tick(self, tick: Tick) -> None:
        """The log tick's messages (the tick's state, formation, cables, control, obstacles, /tf and
        cables drawn)."""
        src: RowSource | None = tick.__dict__.get("_source")  # the tick's row (`Tick.from_row`), as it is
        if src is None or src.edges.shape != self.edges.shape:
            src = _source_of(tick, self.edges)
        row, lay_t = src.row, src.layout
        has_row = lay_t.view(row, "has")
        has = (bool(has_row[0]), bool(has_row[1]), bool(has_row[2]))
        lay = self._layout(has) if has != self._has else self._lay
        assert lay is not None
        if has_row[1] == 1.0:
            wn = w_hat_norm(lay_t.view(row, "w_hat"))
        else:
            wn = np.ascontiguousarray(lay_t.view(row, "w_hat_norm"))
        args = (
            row, lay_t.offsets, self._vals, lay.offsets, self.edges, self.moving, self.size, self.exponents,
            wn, SLACK_TENSION_N, self.tension_scale, self._scratch,
        )  # fmt: skip
        if self._fill is None:
            self._fill = bind(fill_frame, *args)
        self._fill(*args)
        self.log.write_frame(tick.t, self._vals)


def _source_of(tick: Tick, edges: np.ndarray) -> RowSource:
    """A row for a Tick made by hand (or whose reference has other edges), from its fields."""
    w = tick.world
    if w is None:
        raise ValueError("a Tick without a world state cannot be logged (make Ticks with Simulation)")
    m = len(edges)
    hidden = 1
    lay = TickLayout(m, hidden, len(w.qpos), len(w.obstacle_center))
    row = np.zeros(lay.size)
    g = lambda name: lay.view(row, name)  # noqa: E731
    meas, ref, cmd = tick.measurement, tick.reference, tick.command
    g("t")[0] = tick.t
    fields = {
        "hand_pos": meas.hand_pos, "hand_vel": meas.hand_vel, "body_pos": meas.body_pos, "theta": meas.theta,
        "phi": meas.phi, "eta": meas.eta, "payload_pos": meas.payload_pos, "payload_vel": meas.payload_vel,
        "waypoint": ref.waypoint, "waypoint_vel": ref.waypoint_vel, "d": ref.d, "d_dot": ref.d_dot,
        "shape": ref.shape, "tau_bar": cmd.tau_bar, "tau_hand": cmd.tau_hand, "tension": tick.tension,
        "peak_tension": tick.peak_tension, "pose_pos": w.body_pos, "pose_quat": w.body_quat, "roll": w.roll,
        "cable_length": w.cable_length, "tow": w.tow, "hook": w.hook, "rest_length": w.rest_length,
        "broken": w.broken, "thrust_gain": w.thrust_gain, "force": w.force, "current": w.current,
        "qpos": w.qpos, "obstacle_center": w.obstacle_center, "obstacle_velocity": w.obstacle_velocity,
    }  # fmt: skip
    for name, val in fields.items():
        g(name)[:] = val
    g("scale")[0] = ref.scale
    g("log_peak_tension")[:] = (
        tick.log_peak_tension
        if tick.log_peak_tension is not None
        else np.maximum(tick.peak_tension, tick.tension)
    )
    has = g("has")
    if cmd.phi_hat is not None:
        g("phi_hat")[:] = cmd.phi_hat
        has[0] = 1.0
    if cmd.w_hat_norm is not None:
        g("w_hat_norm")[:] = cmd.w_hat_norm
        has[1] = 2.0
    if cmd.disturbance_estimate is not None:
        g("disturbance")[:] = cmd.disturbance_estimate
        has[2] = 1.0
    return RowSource(row, lay, edges)
