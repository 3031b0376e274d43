"""Replay a run's log in Rerun: the 3-D scene and the time series on one simulation timeline."""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from uuvtransport.config.schema import Scenario
from uuvtransport.io import safe
from uuvtransport.io.log import RunRecord, read_run
from uuvtransport.io.scenario import read_scenario
from uuvtransport.model import names
from uuvtransport.model.scene import Scene, build_scene, superquadric_mesh
from uuvtransport.viz.style import GHOST_RGBA, PAYLOAD_RGBA, VEHICLE_RGBA, tension_colors, tension_scale

__all__ = ["TIMELINE", "replay", "record_scene", "site_world", "tension_colors"]

TIMELINE = "sim_time"  # seconds of simulated time (a duration timeline)
AXES = ("surge", "pitch", "yaw")  # τ̄ components, N, N·m, N·m
_UNITS = {"surge": "N", "pitch": "N·m", "yaw": "N·m"}
VEHICLE_COLORS = VEHICLE_RGBA
_PAYLOAD_COLOR = PAYLOAD_RGBA.tolist()


def record_scene(record: RunRecord, source: str | Path = "<log>") -> tuple[Scenario, Scene]:
    """Rebuild the scenario and its compiled scene from a log's `scenario` metadata record.

    Raises:
        ValueError: if the log holds no scenario record (it cannot be drawn with the real geometry).
    """
    sc = read_scenario(record, source, "; cannot rebuild the scene")
    return sc, build_scene(sc)


def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors v (..., 3) by unit quaternions q (..., 4) (w, x, y, z); broadcasts."""
    w = q[..., :1]
    u = q[..., 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def site_world(scene: Scene, site: int, body_pos: np.ndarray, body_quat: np.ndarray) -> np.ndarray:
    """World position (..., 3), m, of a site fixed to a logged body, from the body's poses.

    Args:
        scene: the compiled scene (gives the site's offset in its body frame).
        site: site id; it must hang directly on the body whose poses are given.
        body_pos: (..., 3) body-frame origin, m (the CoM for these models). body_quat: (..., 4) w, x, y, z.
    """
    m = scene.model
    local = np.asarray(m.site_pos[site], dtype=float)
    return body_pos + _rotate(body_quat, np.broadcast_to(local, body_pos.shape))


def _hull_local(scene: Scene, geom: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Semi-axes (3,) m, offset (3,) m and orientation (4,) x, y, z, w of an ellipsoid geom in its body."""
    m = scene.model
    q = m.geom_quat[geom]
    return m.geom_size[geom].copy(), m.geom_pos[geom].copy(), np.array([q[1], q[2], q[3], q[0]])


def _vertex_normals(verts: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals (k, 3), pointing outwards from the centre (the mesh is star-shaped)."""
    fn = np.cross(verts[faces[:, 1]] - verts[faces[:, 0]], verts[faces[:, 2]] - verts[faces[:, 0]])
    n = np.zeros_like(verts)
    for c in range(3):
        np.add.at(n, faces[:, c], fn)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    if np.sum(n * verts) < 0:  # faces wound inwards: flip so the lighting is right
        n = -n
    return n


def _trail(points: np.ndarray) -> list[np.ndarray]:
    """For each tick i, the path points[0..i] thinned to ~2√T points, exact over the last stride.

    Logging the whole prefix every tick would be O(T²) data; a stride of √T keeps it O(T^1.5)
    while the trail still ends exactly at the current position.
    """
    n = len(points)
    k = max(1, int(np.sqrt(n)))
    out = []
    for i in range(n):
        head = points[0 : (i // k) * k : k]
        out.append(np.vstack([head, points[(i // k) * k : i + 1]]))
    return out


def _edge_name(i: int, j: int) -> str:
    lab = [str(n + 1) for n in range(names.N_VEHICLES)] + ["P"]
    return f"e_{lab[i]}{lab[j]}"


def _blueprint(record: RunRecord) -> Any:
    """The layout: the 3-D scene and the event log on the left, the time-series panels on the right."""
    return blueprint(
        phi_hat=record.phi_hat is not None,
        w_hat_norm=record.w_hat_norm is not None,
        disturbance=record.disturbance_estimate is not None or record.disturbance_true is not None,
    )


def blueprint(phi_hat: bool, w_hat_norm: bool, disturbance: bool) -> Any:
    """The layout, with the adaptation panels that a run has (ϕ̂, ‖Ŵ‖, disturbances)."""
    import rerun.blueprint as rrb

    def ts(origin: str, name: str) -> Any:
        return rrb.TimeSeriesView(origin=origin, name=name)

    plots: list[Any] = [
        ts("plots/edge_error", "edge errors e_ij (m)"),
        ts("plots/tension", "cable tension (N)"),
        rrb.Tabs(*[ts(f"plots/tau_bar/{a}", f"τ̄ {a} ({_UNITS[a]})") for a in AXES], name="control τ̄"),
    ]
    adaptive: list[Any] = []
    if phi_hat:
        adaptive.append(ts("plots/phi_hat", "ϕ̂ of UUV 1"))
    if w_hat_norm:
        adaptive.append(ts("plots/w_hat_norm", "‖Ŵ‖"))
    if disturbance:
        adaptive += [ts(f"plots/disturbance/{c}", f"disturbance {c} (N)") for c in "xyz"]
    payload = [ts("plots/payload", "payload swing (deg), formation scale")]
    plots.append(rrb.Tabs(*adaptive, *payload, name="adaptation / payload"))
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(origin="world", name="scene"),
                rrb.TextLogView(origin="events", name="events"),
                row_shares=[4, 1],
            ),
            rrb.Vertical(*plots),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline=TIMELINE),
        collapse_panels=True,
    )


def _series(
    rec: Any, path: str, t: np.ndarray, y: np.ndarray, label: str, color: Sequence[int] | None = None
) -> None:
    """One scalar series (T,) on the timeline, with its legend name and colour (static)."""
    import rerun as rr

    n = min(len(t), len(y))
    style: dict[str, Any] = {"names": label}
    if color is not None:
        style["colors"] = [list(color)]
    rec.log(path, rr.SeriesLines(**style), static=True)
    rec.send_columns(
        path, indexes=[rr.TimeColumn(TIMELINE, duration=t[:n])], columns=rr.Scalars.columns(scalars=y[:n])
    )


def _log_scene(rec: Any, record: RunRecord, sc: Scenario, scene: Scene) -> None:
    """The 3-D entities under world/: hulls with logged poses, cables, formation, paths, obstacles."""
    import rerun as rr

    t = record.t
    T = len(t)
    time = [rr.TimeColumn(TIMELINE, duration=t)]
    # the poses come from /tf: a log may hold fewer of them than state messages (a state-only log has
    # none); each pose-drawn entity gets the ticks that have one, so no column is sent short
    nt = min(T, len(record.body_quat), len(record.payload_quat))
    pose_time = [rr.TimeColumn(TIMELINE, duration=t[:nt])]
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)

    # vehicles: pose per tick on the parent, the real hull (from the compiled model) static on the child
    for i in range(names.N_VEHICLES):
        path = f"world/{names.vehicle_prefix(i).rstrip('/')}"
        q = record.body_quat[:nt, i]
        if nt:
            rec.send_columns(
                path,
                indexes=pose_time,
                columns=rr.Transform3D.columns(
                    translation=record.body[:nt, i], quaternion=q[:, [1, 2, 3, 0]]
                ),
            )
        size, pos, quat = _hull_local(scene, scene.collision_geoms[i])
        rec.log(
            f"{path}/hull",
            rr.Ellipsoids3D(
                half_sizes=[size],
                centers=[pos],
                quaternions=[quat],
                colors=[VEHICLE_COLORS[i]],
                fill_mode="solid",
                labels=[f"UUV {i + 1}"],
            ),
            static=True,
        )
    pq = record.payload_quat[:nt]
    if nt:
        rec.send_columns(
            "world/payload",
            indexes=pose_time,
            columns=rr.Transform3D.columns(
                translation=record.payload_body[:nt], quaternion=pq[:, [1, 2, 3, 0]]
            ),
        )
    size, pos, quat = _hull_local(scene, scene.collision_geoms[-1])
    rec.log(
        "world/payload/hull",
        rr.Ellipsoids3D(
            half_sizes=[size], centers=[pos], quaternions=[quat], colors=[_PAYLOAD_COLOR], fill_mode="solid"
        ),
        static=True,
    )

    # cables: tow point to hook, both from the logged body poses and the model's site offsets
    # (an offset is only valid in the frame of the body it hangs on, so check that it is the logged one)
    m = scene.model
    assert all(m.site_bodyid[s] == b for s, b in zip(scene.tow_sites, scene.vehicle_bodies, strict=True))
    assert all(m.site_bodyid[s] == scene.payload_body for s in scene.hook_sites)
    tow = np.stack(
        [
            site_world(scene, s, record.body[:nt, i], record.body_quat[:nt, i])
            for i, s in enumerate(scene.tow_sites)
        ],
        axis=1,
    )
    hook = np.stack(
        [site_world(scene, s, record.payload_body[:nt], record.payload_quat[:nt]) for s in scene.hook_sites],
        axis=1,
    )
    nc = min(nt, len(record.tension))
    if nc:
        strips = np.stack([tow[:nc], hook[:nc]], axis=2).reshape(nc * names.N_VEHICLES, 2, 3)
        colors = tension_colors(record.tension[:nc], record.taut[:nc], record.broken[:nc], tension_scale(sc))
        radii = np.where(record.taut[:nc] & ~record.broken[:nc], 0.025, 0.012).ravel()
        rec.send_columns(
            "world/cables",
            indexes=[rr.TimeColumn(TIMELINE, duration=t[:nc])],
            columns=rr.LineStrips3D.columns(
                strips=strips, colors=colors.reshape(-1, 4), radii=radii
            ).partition(np.full(nc, names.N_VEHICLES)),
        )

    # formation graph: nodes are the hand points and the payload node, edges from the log
    nf = min(T, len(record.error))
    m = len(record.edges)
    if nf and m:
        nodes = np.concatenate([record.hand[:nf], record.payload[:nf, None]], axis=1)
        seg = np.stack([nodes[:, record.edges[:, 0]], nodes[:, record.edges[:, 1]]], axis=2)
        ok = np.abs(record.error[:nf]) <= sc.formation.tolerance_m
        colors = np.where(ok[..., None], [[80, 200, 120, 200]], [[255, 160, 0, 230]]).astype(np.uint8)
        rec.send_columns(
            "world/formation",
            indexes=[rr.TimeColumn(TIMELINE, duration=t[:nf])],
            columns=rr.LineStrips3D.columns(
                strips=seg.reshape(nf * m, 2, 3), colors=colors.reshape(-1, 4), radii=np.full(nf * m, 0.01)
            ).partition(np.full(nf, m)),
        )

    # with sensing: the estimated formation (what the controllers believed) as a ghost beside the true one
    nav = record.sensing
    if nav is not None and len(nav.t) and m:
        tn = nav.t
        nodes = np.concatenate([nav.hand, nav.payload[:, None]], axis=1)
        seg = np.stack([nodes[:, record.edges[:, 0]], nodes[:, record.edges[:, 1]]], axis=2)
        n_t = len(tn)
        rec.send_columns(
            "world/formation_estimate",
            indexes=[rr.TimeColumn(TIMELINE, duration=tn)],
            columns=rr.LineStrips3D.columns(
                strips=seg.reshape(n_t * m, 2, 3), radii=np.full(n_t * m, 0.008)
            ).partition(np.full(n_t, m)),
        )
        rec.log("world/formation_estimate", rr.LineStrips3D.from_fields(colors=[GHOST_RGBA]), static=True)
        rec.send_columns(
            "world/formation_estimate/nodes",
            indexes=[rr.TimeColumn(TIMELINE, duration=tn)],
            columns=rr.Points3D.columns(
                positions=nodes.reshape(-1, 3), radii=np.full(n_t * 5, 0.06)
            ).partition(np.full(n_t, 5)),
        )
        rec.log("world/formation_estimate/nodes", rr.Points3D.from_fields(colors=[GHOST_RGBA]), static=True)

    # paths: the waypoint sequence the planner produced, the current waypoint, the payload's trail
    rec.log(
        "world/path/planned",
        rr.LineStrips3D([record.waypoint], colors=[[120, 120, 255, 160]], radii=0.03),
        static=True,
    )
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
    rec.send_columns(
        "world/path/waypoint",
        indexes=time,
        columns=rr.Points3D.columns(positions=record.waypoint, radii=np.full(T, 0.12)),
    )
    rec.log("world/path/waypoint", rr.Points3D.from_fields(colors=[[120, 120, 255, 255]]), static=True)
    trail = _trail(record.payload)
    rec.send_columns(
        "world/path/payload_trail",
        indexes=time,
        columns=rr.LineStrips3D.columns(strips=trail, radii=np.full(T, 0.03)),
    )
    rec.log("world/path/payload_trail", rr.LineStrips3D.from_fields(colors=[_PAYLOAD_COLOR]), static=True)

    # obstacles: the exact Γ = 1 surface, placed at the logged centre (every tick for moving ones)
    moving = {o.name: o.motion != "static" for o in sc.obstacles}
    for k, name in enumerate(record.obstacle_names):
        verts, faces = superquadric_mesh(record.obstacle_size[k], record.obstacle_exponents[k])
        path = f"world/obstacles/{name}"
        color = [140, 90, 155, 200] if moving.get(name, False) else [115, 128, 140, 200]
        rec.log(
            f"{path}/surface",
            rr.Mesh3D(
                vertex_positions=verts,
                triangle_indices=faces,
                vertex_normals=_vertex_normals(verts, faces),
                albedo_factor=color,
            ),
            static=True,
        )
        centers = record.obstacle_center[:, k]
        if moving.get(name, False) and len(centers):
            rec.send_columns(
                path,
                indexes=[rr.TimeColumn(TIMELINE, duration=t[: len(centers)])],
                columns=rr.Transform3D.columns(translation=centers),
            )
        elif len(centers):
            rec.log(path, rr.Transform3D(translation=centers[0]), static=True)


def _log_plots(rec: Any, record: RunRecord) -> None:
    """The time series under plots/ (one entity per line) and the events under events."""
    import rerun as rr

    t = record.t
    for j, (a, b) in enumerate(record.edges.tolist()):
        _series(rec, f"plots/edge_error/{_edge_name(a, b)}", t, record.error[:, j], _edge_name(a, b))
    for i in range(names.N_VEHICLES):
        col = VEHICLE_COLORS[i]
        if len(record.tension):
            # the peak over every physics step since the previous logged tick, where the log has it
            # (the snatch loads a sample at the log rate misses), else the sample
            y = record.tension if record.peak_tension is None else record.peak_tension
            _series(rec, f"plots/tension/cable_{i + 1}", t, y[:, i], f"cable {i + 1}", col)
        for c, a in enumerate(AXES):
            _series(rec, f"plots/tau_bar/{a}/uuv_{i + 1}", t, record.tau_bar[:, i, c], f"UUV {i + 1}", col)
        if record.w_hat_norm is not None:
            _series(rec, f"plots/w_hat_norm/uuv_{i + 1}", t, record.w_hat_norm[:, i], f"UUV {i + 1}", col)
        for c, ax in enumerate("xyz"):
            if record.disturbance_estimate is not None:
                y = record.disturbance_estimate[:, i, c]
                _series(rec, f"plots/disturbance/{ax}/uuv_{i + 1}/estimate", t, y, f"UUV {i + 1} est.", col)
            if record.disturbance_true is not None:
                y = record.disturbance_true[:, i, c]
                _series(rec, f"plots/disturbance/{ax}/uuv_{i + 1}/true", t, y, f"UUV {i + 1} true", col)
    if record.phi_hat is not None:
        for p in range(record.phi_hat.shape[2]):
            _series(rec, f"plots/phi_hat/phi_{p + 1}", t, record.phi_hat[:, 0, p], f"ϕ̂{p + 1}")
    nav = record.sensing
    if nav is not None and len(nav.t):
        for i in range(names.N_VEHICLES):
            col = VEHICLE_COLORS[i]
            y = nav.position_error[:, i]
            _series(rec, f"plots/navigation/position_error/uuv_{i + 1}", nav.t, y, f"UUV {i + 1}", col)
            y = np.degrees(np.abs(nav.heading_error[:, i]))
            _series(rec, f"plots/navigation/heading_error_deg/uuv_{i + 1}", nav.t, y, f"UUV {i + 1}", col)
        _series(rec, "plots/navigation/position_error/payload", nav.t, nav.payload_error, "payload track")
    if nav is not None and len(nav.link_t):
        for i in range(names.N_VEHICLES):
            others = [r for r in range(names.N_VEHICLES) if r != i]
            y = nav.link_age[:, others, i].mean(axis=1)
            _series(rec, f"plots/links/age/uuv_{i + 1}", nav.link_t, y, f"UUV {i + 1}", VEHICLE_COLORS[i])
    _series(rec, "plots/payload/swing_deg", t, record.swing_deg, "payload swing (deg)")
    if len(record.scale):
        _series(rec, "plots/payload/scale", t, record.scale, "formation scale s")

    level = {"info": "INFO", "warning": "WARN", "error": "ERROR"}
    for when, lev, msg in record.events:
        rec.set_time(TIMELINE, duration=when)
        rec.log("events", rr.TextLog(msg, level=level.get(lev, "INFO")))
    rec.reset_time()


def replay(mcap_path: str | Path, save: str | Path | None = None, spawn: bool = False) -> Path | None:
    """Turn a run's MCAP log into a Rerun recording on the `sim_time` timeline (seconds).

    The recording holds, under `world/`: the four hulls and the payload hull (ellipsoids of the compiled
    model's geom sizes) at their logged poses; the cables from tow point to hook coloured by tension
    (grey and thin when slack, red when broken); the formation graph (green within tolerance, orange
    outside); the planned waypoint path, the current waypoint and the payload's trail; the obstacles'
    Γ = 1 surfaces as meshes (moving ones follow their logged centres). Under `plots/`: edge errors
    e_ij (m), cable tensions (N), τ̄ per vehicle and axis, ϕ̂ of UUV 1 and ‖Ŵ‖ and the disturbance
    estimate and true value (N) where the log has them, payload swing (deg) and formation scale. The
    events are a text log under `events`. A blueprint lays out the views.

    Args:
        mcap_path: a run.mcap written by the sim loop.
        save: write the recording to this `.rrd` file (works headless).
        spawn: launch a Rerun viewer and stream the recording to it.

    Returns:
        The `.rrd` path if `save` was given, else None.

    The `.rrd` is written in a new private folder beside it and renamed when complete (`io.safe`), so a
    failed replay leaves no partial recording (and an older one at that path stays as it was), and
    nothing is written through a link planted at its name.

    Raises:
        ValueError: if neither `save` nor `spawn` is asked for, `spawn` is asked for where no viewer
            can open (no display), or the log is unreadable or lacks its scenario record.
    """
    if save is None and not spawn:
        raise ValueError("replay: nothing to do; give save=PATH.rrd and/or spawn=True")
    if spawn:
        why = _viewer_unavailable()
        if why:
            # the SDK would retry connecting to a viewer that cannot open for ~17 s, then fail
            raise ValueError(f"replay: no Rerun viewer can open here ({why}); use --save OUT.rrd instead")
    import rerun as rr

    record = read_run(mcap_path)
    sc, scene = record_scene(record, mcap_path)
    blueprint = _blueprint(record)
    # a fresh recording id per replay: two replays of one scenario and seed must not merge in a viewer
    rec = rr.RecordingStream("uuvtransport")
    out = Path(save) if save is not None else None
    # Rerun's file sink opens a path: it gets one in a new private folder (io.safe), renamed out whole
    pending = safe.private_path(out) if out is not None else None
    tmp = pending.path if pending is not None else None
    try:
        # sinks are set before anything is logged, so no data waits in a memory buffer
        if spawn:
            rr.spawn(connect=False, default_blueprint=blueprint, recording=rec)
            sinks: list[Any] = [rr.GrpcSink()]
            if tmp is not None:
                sinks.append(rr.FileSink(str(tmp)))
            rec.set_sinks(*sinks, default_blueprint=blueprint)
        else:
            rec.save(str(tmp), default_blueprint=blueprint)
        rec.set_log_time_enabled(False)  # one timeline, sim_time: wall-clock log time means nothing here
        rec.send_recording_name(f"{sc.name} ({Path(mcap_path).name})")
        _log_scene(rec, record, sc, scene)
        _log_plots(rec, record)
        rec.flush()
        rec.disconnect()  # closes the file sink: the recording is whole
        if pending is not None:
            pending.commit()
    finally:
        if pending is not None and not pending.done:  # failed part way: no partial recording
            rec.disconnect()
            pending.discard()
    return out


def _viewer_unavailable() -> str:
    """Why a Rerun viewer could not open a window here ("" if it could): on Linux, no display."""
    display = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    if sys.platform.startswith("linux") and not display:
        return "DISPLAY and WAYLAND_DISPLAY are unset"
    return ""
