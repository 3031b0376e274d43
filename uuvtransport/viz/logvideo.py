"""The log video: a run's log drawn off-screen (EGL) at any time (`LogFrames`) and to an MP4 (`render`).

No physics is re-run: the scene is rebuilt from the log's scenario (`io.scenario.read_scenario`),
each frame poses the free bodies and moving obstacles from the logged poses and calls `mj_forward`.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from uuvtransport.io.log import RunRecord, read_run
from uuvtransport.io.scenario import read_scenario
from uuvtransport.model import names
from uuvtransport.model.scene import Scene, build_scene
from uuvtransport.viz.camera import (
    FOLLOW_AZIMUTH_DEG,
    FOLLOW_ELEVATION_DEG,
    SIDE_ELEVATION_DEG,
    SIDE_FILL,
    View,
    fit_distance,
    fit_overview,
    side_azimuth,
)
from uuvtransport.viz.decor import (
    MAX_GEOM,
    OBSTACLE_ALPHA,
    camera_id,
    color_cables,
    decorate,
    fade,
    follow_distance,
    inset_margin,
    inset_size,
    interp,
    nlerp,
    paste_inset,
)
from uuvtransport.viz.encoder import Encoder
from uuvtransport.viz.gl import make_renderer
from uuvtransport.viz.overlay import Overlay, latest_event
from uuvtransport.viz.style import tension_scale

__all__ = ["LogFrames", "RenderStats", "overview_points", "render"]


@dataclass(frozen=True)
class RenderStats:
    """What a render did.

    Attributes:
        path: the MP4 written.
        frames: frames encoded.
        seconds: wall time of the whole pipeline, s.
        fps: frames per wall-clock second achieved by the whole pipeline.
        render_seconds: wall time inside `mujoco.Renderer.render` alone, s.
        video_seconds: length of the video, s (frames / output fps).
    """

    path: Path
    frames: int
    seconds: float
    fps: float
    render_seconds: float
    video_seconds: float


class _Poser:
    """Sets the model's state from a log at any time: free-joint qpos and moving obstacles' mocap."""

    def __init__(self, record: RunRecord, sc: Any, scene: Scene) -> None:
        self.r = record
        self.s = scene
        index = {o.name: k for k, o in enumerate(sc.obstacles)}
        # logged obstacles matched to the scene's mocap bodies by name (the log's order is its own)
        self.movers = [
            (k, int(scene.obstacle_mocap[index[n]]))
            for k, n in enumerate(record.obstacle_names)
            if n in index and scene.obstacle_mocap[index[n]] >= 0
        ]
        self.n_cab = len(record.tension)
        self.scale = tension_scale(sc)

    def __call__(self, model: mujoco.MjModel, data: mujoco.MjData, tq: float) -> tuple[np.ndarray, int]:
        """Pose everything at time tq, s, run `mj_forward`.

        Returns:
            (the (5, 3) vehicle and payload centres, m; the index of the logged tick nearest tq).
        """
        r, s = self.r, self.s
        i, j, w = interp(r.t, r.body, tq)
        body = (1 - w) * r.body[i] + w * r.body[j]
        quat = nlerp(r.body_quat[i], r.body_quat[j], w)
        for v in range(names.N_VEHICLES):
            a = s.vehicle_qpos[v]
            data.qpos[a : a + 3] = body[v]
            data.qpos[a + 3 : a + 7] = quat[v]
        a = s.payload_qpos
        pay = (1 - w) * r.payload_body[i] + w * r.payload_body[j]
        data.qpos[a : a + 3] = pay
        data.qpos[a + 3 : a + 7] = nlerp(r.payload_quat[i], r.payload_quat[j], w)
        for k, mid in self.movers:
            if len(r.obstacle_center):
                c = r.obstacle_center
                ii, jj = min(i, len(c) - 1), min(j, len(c) - 1)
                data.mocap_pos[mid] = (1 - w) * c[ii, k] + w * c[jj, k]
        near = j if w >= 0.5 else i
        if self.n_cab:
            n = min(near, self.n_cab - 1)
            color_cables(model, s.cables, r.tension[n], r.taut[n], r.broken[n], self.scale)
        mujoco.mj_forward(model, data)
        return np.vstack([body, pay[None]]), near


def _travel(record: RunRecord, sc: Any) -> np.ndarray:
    """The overall direction of travel (3,): the payload's displacement, else start to goal."""
    d = record.payload[-1] - record.payload[0]
    if float(np.hypot(d[0], d[1])) < 1.0:
        d = np.asarray(sc.planner.goal_m, float) - np.asarray(sc.planner.start_m, float)
    return d


def overview_points(record: RunRecord) -> np.ndarray:
    """(n, 3) m: what the overview frames.

    The payload, waypoint and vehicle paths, and the obstacles' bounding boxes at their logged
    centres (every 50th of a moving one's).
    """
    parts = [record.payload, record.waypoint, record.body.reshape(-1, 3), record.hand.reshape(-1, 3)]
    if len(record.obstacle_center):
        stride = max(1, len(record.obstacle_center) // 50)
        c = record.obstacle_center[::stride]  # (T', k, 3)
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
        corners = c[:, :, None, :] + signs[None, None] * record.obstacle_size[None, :, None, :]
        parts.append(corners.reshape(-1, 3))
    return np.vstack(parts)


class _LogViews:
    """The fitted view for each frame time of a log (None for a model camera)."""

    def __init__(self, model: mujoco.MjModel, record: RunRecord, sc: Any, camera: str, aspect: float) -> None:
        self.camera = camera
        fovy = float(model.vis.global_.fovy)
        pts = np.concatenate([record.body, record.payload_body[:, None], record.hand], axis=1)  # (T, 9, 3)
        cen = pts[:, :5].mean(axis=1)
        self.overview: View | None = None
        if camera == "follow":
            radius = float(np.max(np.linalg.norm(pts[:, :5] - cen[:, None], axis=-1)))
            self.distance = follow_distance(model, radius)
            self.azimuth, self.elevation = FOLLOW_AZIMUTH_DEG, FOLLOW_ELEVATION_DEG
        elif camera == "side":
            self.azimuth, self.elevation = side_azimuth(_travel(record, sc)), SIDE_ELEVATION_DEG
            # one distance for the whole run (the view does not breathe): the largest any tick needs
            stride = max(1, len(pts) // 400)
            self.distance = max(
                fit_distance(p, c, self.azimuth, self.elevation, fovy, aspect, SIDE_FILL)
                for p, c in zip(pts[::stride], cen[::stride], strict=True)
            )
        elif camera == "overview":
            self.overview = fit_overview(overview_points(record), fovy, aspect)

    def at(self, centres: np.ndarray) -> View | None:
        """The view for a frame whose (5, 3) body centres are given."""
        if self.camera == "overview":
            return self.overview
        if self.camera in ("follow", "side"):
            return View(centres.mean(axis=0), self.distance, self.azimuth, self.elevation)
        return None


def _status_text(summary: dict[str, Any]) -> str | None:
    if not summary.get("status"):
        return None
    reason = summary.get("reason") or ""
    return f"{summary['status']}" + (f": {reason}" if reason else "")


class LogFrames:
    """Draws a run's log at any simulated time, as the renderer does: for stills and tests.

    Args:
        mcap_path: a run.mcap. width, height: pixels (even). camera: a view of `camera.VIEWS` or a
            model camera's name. overlays: draw the time, colour bar, event and status.
        inset: with the overview camera, a side view of the formation in the top-right corner
            (`INSET_FRACTION` of the frame), as the formation is small in a view of the whole path.

    Use `frame(t)` for the (height, width, 3) uint8 image at time t, s; `view_scene(t)` for the
    `MjvScene` the frame is drawn from (its camera gives the projection; no rendering needed);
    `close()` frees the GL context.
    """

    def __init__(
        self,
        mcap_path: str | Path,
        width: int = 640,
        height: int = 480,
        camera: str = "follow",
        overlays: bool = True,
        inset: bool = True,
    ) -> None:
        self.record = read_run(mcap_path)
        self.sc = read_scenario(self.record, mcap_path, "; cannot rebuild the scene")
        self.scene = build_scene(self.sc)
        self.model = self.scene.model
        self.width, self.height = width, height
        self.cam_id = camera_id(self.model, camera)
        self.data = mujoco.MjData(self.model)
        self.pose = _Poser(self.record, self.sc, self.scene)
        self.views = _LogViews(self.model, self.record, self.sc, camera, width / height)
        self.cam = mujoco.MjvCamera()
        self.opt = mujoco.MjvOption()
        # the overview shows the whole path, so the formation is small in it: a side view inset shows it
        self.inset = inset_size(width, height) if inset and camera == "overview" else None
        self._inset_views = (
            _LogViews(self.model, self.record, self.sc, "side", self.inset[0] / self.inset[1])
            if self.inset
            else None
        )
        reserved = self.inset[1] + 2 * inset_margin(height) if self.inset else 0
        self.overlay = (
            Overlay(width, height, tension_scale(self.sc), self.sc.name, top_reserved=reserved)
            if overlays
            else None
        )
        self.status = _status_text(self.record.summary)
        self._renderer: mujoco.Renderer | None = None
        self._inset_renderer: mujoco.Renderer | None = None
        self._scn: mujoco.MjvScene | None = None
        self.view: View | None = None

    @property
    def t0(self) -> float:
        return float(self.record.t[0])

    @property
    def t1(self) -> float:
        return float(self.record.t[-1])

    def _fill(
        self, scn: mujoco.MjvScene, tq: float, views: _LogViews | None = None
    ) -> tuple[np.ndarray, int]:
        """Pose the model at tq, s, and fill `scn` for `views` (default: the main camera's)."""
        views = views or self.views
        centres, near = self.pose(self.model, self.data, tq)
        view = views.at(centres)
        if views is self.views:
            self.view = view
        if view is not None:
            view.apply(self.cam)
        else:
            self.cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
            self.cam.fixedcamid = self.cam_id
        mujoco.mjv_updateScene(
            self.model, self.data, self.opt, None, self.cam, mujoco.mjtCatBit.mjCAT_ALL, scn
        )
        r = self.record
        trail = np.vstack([r.payload[: near + 1], r.payload[near : near + 1]])
        overview = views.camera == "overview"
        if overview:
            fade(scn, self.scene.obstacle_geoms, OBSTACLE_ALPHA)
        ghost = None
        nav = r.sensing
        if nav is not None and len(nav.t) and len(r.edges):
            g = int(np.clip(np.searchsorted(nav.t, r.t[min(near, len(r.t) - 1)] - 1e-9), 0, len(nav.t) - 1))
            ghost = (np.vstack([nav.hand[g], nav.payload[g][None]]), r.edges)
        decorate(scn, view, trail, r.waypoint if overview else None, centres if overview else None, ghost)
        return centres, near

    def view_scene(self, tq: float) -> mujoco.MjvScene:
        """The abstract scene (geoms and camera) of the frame at time tq, s; needs no GL context."""
        if self._scn is None:
            self._scn = mujoco.MjvScene(self.model, maxgeom=MAX_GEOM)
        self._fill(self._scn, tq)
        return self._scn

    def frame(self, tq: float, status: bool = False, hidden: np.ndarray | None = None) -> np.ndarray:
        """The (height, width, 3) uint8 image at time tq, s.

        Args:
            status: draw the run's status banner (the renderer does on its final frames).
            hidden: geom ids not to draw (tests hide the bodies to check they are drawn), or None.
        """
        if self._renderer is None:
            self._renderer = make_renderer(self.model, self.width, self.height)
        rd = self._renderer
        alpha = None
        if hidden is not None:
            alpha = self.model.geom_rgba[hidden, 3].copy()
            self.model.geom_rgba[hidden, 3] = 0.0
        try:
            self._fill(rd.scene, tq)
            rgb = rd.render()
            if self.inset is not None and self._inset_views is not None:
                if self._inset_renderer is None:
                    self._inset_renderer = make_renderer(self.model, *self.inset)
                self._fill(self._inset_renderer.scene, tq, self._inset_views)
                rgb = paste_inset(rgb, self._inset_renderer.render())
        finally:
            if alpha is not None:
                self.model.geom_rgba[hidden, 3] = alpha
        if self.overlay is None:
            return rgb
        ev = latest_event(self.record.events, tq)
        return self.overlay.apply(rgb, tq, ev, self.status if status else None)

    def close(self) -> None:
        """Free the GL contexts (idempotent)."""
        for rd in (self._renderer, self._inset_renderer):
            if rd is not None:
                rd.close()
        self._renderer = self._inset_renderer = None


def render(
    mcap_path: str | Path,
    out_mp4: str | Path,
    width: int = 640,
    height: int = 480,
    fps: float = 30,
    camera: str = "follow",
    progress: bool = True,
    overlays: bool = True,
    hold_s: float = 1.0,
    inset: bool = True,
) -> RenderStats:
    """Render a run's log off-screen with MuJoCo (EGL) to an H.264 MP4; never re-runs physics.

    The scene is rebuilt from the log's scenario; each frame poses the five free bodies from the
    logged poses (interpolated to the frame time: positions linearly, quaternions by nlerp), moves
    moving obstacles to their logged centres and calls `mj_forward`. Cables are coloured by tension
    (`style.tension_colors`, 0 N to `style.tension_scale`); the payload's trail is drawn behind it.

    Args:
        mcap_path: a run.mcap written by the sim loop.
        out_mp4: the video to write (parent folders are created; replaced atomically). A stop
            signal (SIGINT, SIGTERM, SIGHUP) keeps the frames written so far as the video, then
            raises.
        width, height: image size, pixels (even numbers).
        fps: output frame rate, frames per simulated second (the video plays in real time).
        camera: "follow" (aimed at the formation's centroid, its distance fitted to the formation's
            largest extent over the run), "overview" (fixed, fitted to the whole path, the planned
            path and the obstacles; the trail, the planned path and a marker around the formation
            are drawn, and with `inset` a side view of the formation in the top-right corner),
            "side" (the formation alone, level, from the side of its travel) or the name of a
            camera in the model.
        progress: show a tqdm progress bar on stderr.
        overlays: draw the simulated time, the tension colour bar, the latest event (for
            `overlay.EVENT_SHOW_S`) and, on `hold_s` of extra final frames, the run's status.
        hold_s: seconds of the last frame repeated with the status banner at the end (0: none).
        inset: with the overview camera, a side view of the formation in the top-right corner.

    Returns:
        Frames written, wall time and the fps achieved (pipeline and renderer alone).

    Raises:
        RenderError: where EGL is unavailable (names the packages to install).
        ValueError: for an unreadable log, an unknown camera, or a bad size or fps.
    """
    if not fps > 0:
        raise ValueError(f"expected fps > 0, got {fps}")
    from tqdm import tqdm

    wall0 = time.perf_counter()
    lf = LogFrames(mcap_path, width, height, camera, overlays, inset)
    t0, t1 = lf.t0, lf.t1
    n_frames = int(math.floor((t1 - t0) * fps + 1e-9)) + 1
    n_hold = int(round(hold_s * fps)) if overlays and lf.status else 0
    enc = Encoder(Path(out_mp4), width, height, fps)
    render_s = 0.0
    ok = False
    try:
        rgb = None
        for f in tqdm(range(n_frames), unit="frame", disable=not progress, file=sys.stderr, leave=False):
            r0 = time.perf_counter()
            rgb = lf.frame(t0 + f / fps)
            render_s += time.perf_counter() - r0
            enc.write(rgb)
        if n_hold:
            last = lf.frame(t1, status=True)
            for _ in range(n_hold):
                enc.write(last)
        ok = True
    except KeyboardInterrupt:
        # a stop signal (uuvtransport.signals): what is done is kept, the video up to the last frame
        ok = True
        raise
    finally:
        lf.close()
        enc.close(keep=ok)
    seconds = time.perf_counter() - wall0
    return RenderStats(
        path=Path(out_mp4),
        frames=enc.frames,
        seconds=seconds,
        fps=enc.frames / seconds if seconds > 0 else float("inf"),
        render_seconds=render_s,
        video_seconds=enc.frames / fps,
    )
