"""Off-screen MuJoCo rendering (EGL) of a run's log, or of a live run, to an H.264 MP4."""

from __future__ import annotations

import os

# MuJoCo picks its OpenGL backend from MUJOCO_GL when `mujoco` is first imported, so this must come
# before that import; `_gl_context_class` repairs the case where mujoco was imported earlier without it.
os.environ.setdefault("MUJOCO_GL", "egl")

import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections.abc import Sequence  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from uuvtransport.io import safe  # noqa: E402
from uuvtransport.io.log import RunRecord, read_run  # noqa: E402
from uuvtransport.model import names  # noqa: E402
from uuvtransport.model.scene import Scene  # noqa: E402
from uuvtransport.viz.camera import (  # noqa: E402
    FOLLOW_AZIMUTH_DEG,
    FOLLOW_ELEVATION_DEG,
    MIN_DISTANCE_M,
    SIDE_ELEVATION_DEG,
    SIDE_FILL,
    VIEWS,
    View,
    fit_distance,
    fit_overview,
    side_azimuth,
)
from uuvtransport.viz.overlay import Overlay, latest_event  # noqa: E402
from uuvtransport.viz.replay import record_scene  # noqa: E402
from uuvtransport.viz.style import GHOST_RGBA, PAYLOAD_RGBA, tension_colors, tension_scale  # noqa: E402

__all__ = [
    "EGL_PACKAGES",
    "LogFrames",
    "RenderError",
    "RenderStats",
    "VideoWriter",
    "make_renderer",
    "overview_points",
    "render",
]

EGL_PACKAGES = "apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1"
_tension_scale = tension_scale  # the name `tension_scale` is also VideoWriter's keyword argument
_SLACK_N = 1e-6  # below this a cable carries no load (the sim's SLACK_TENSION_N, sim/live.py)
_MAX_GEOM = 10000  # mujoco.Renderer's default scene size; the trail and path use a few hundred
_TRAIL_POINTS = 300  # the trail and the planned path are thinned to about this many points
_TRAIL_RGBA = PAYLOAD_RGBA / 255.0
_PLANNED_RGBA = np.array([0.55, 0.6, 1.0, 0.7])
_HALO_RGBA = np.array([1.0, 1.0, 0.6, 0.25])
_GHOST_RGBA = GHOST_RGBA / 255.0  # the estimated formation (sensing on), beside the true one
_OBSTACLE_ALPHA = 0.55  # the overview's obstacles, translucent so the formation shows through
MAX_PIXELS = 8192  # the largest width or height: 8192² RGB is 200 MB a frame (and past EGL's buffers)
INSET_FRACTION = 0.32  # the overview's side-view inset, as a fraction of the frame's width and height


class RenderError(RuntimeError):
    """Off-screen rendering is unavailable (no usable EGL) or the video cannot be written."""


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


def _gl_context_class() -> None:
    """Make sure `mujoco.Renderer` will create an EGL context when MUJOCO_GL asks for one.

    `mujoco.rendering.classic.gl_context` binds `GLContext` when mujoco is imported; if that
    happened before MUJOCO_GL was set (mujoco imported by another module first), it bound GLFW,
    which needs a display. The Renderer looks the class up on that module when it is created, so
    rebinding it to EGL's is enough.
    """
    if os.environ.get("MUJOCO_GL", "").lower() != "egl":
        return
    from mujoco.rendering.classic import gl_context

    if getattr(gl_context, "_MUJOCO_GL", "egl") == "egl":
        return
    try:
        from mujoco.egl import GLContext
    except (ImportError, OSError, RuntimeError, AttributeError) as exc:
        raise RenderError(f"EGL is unavailable ({exc}); install Mesa's EGL: {EGL_PACKAGES}") from None
    gl_context.GLContext = GLContext
    gl_context._MUJOCO_GL = "egl"


def make_renderer(model: mujoco.MjModel, width: int, height: int) -> mujoco.Renderer:
    """A `mujoco.Renderer` of `width`×`height` pixels with shadows and reflections off (4× faster).

    Raises:
        RenderError: where no off-screen OpenGL context can be created (one line naming the fix).
    """
    if width % 2 or height % 2 or not (16 <= width <= MAX_PIXELS and 16 <= height <= MAX_PIXELS):
        raise ValueError(
            f"expected an even width and height ≥ 16 (H.264 4:2:0) and ≤ {MAX_PIXELS}, got {width}×{height}"
        )
    # the off-screen framebuffer must be at least the image size; MuJoCo's default is 640×480
    model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), width)
    model.vis.global_.offheight = max(int(model.vis.global_.offheight), height)
    _gl_context_class()
    try:
        renderer = mujoco.Renderer(model, height=height, width=width)
    except Exception as exc:  # noqa: BLE001 - EGL failures surface as many types; all mean "no GL"
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise RenderError(
            f"cannot create an off-screen OpenGL context (MUJOCO_GL={os.environ.get('MUJOCO_GL', '')}: "
            f"{msg}); install Mesa's EGL: {EGL_PACKAGES}"
        ) from None
    renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
    renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
    return renderer


class _Encoder:
    """H.264 MP4 through the ffmpeg that ships inside imageio-ffmpeg; written to a temporary, then renamed."""

    def __init__(self, out: Path, width: int, height: int, fps: float) -> None:
        import imageio_ffmpeg

        self.out = out
        # ffmpeg opens a path: it gets one in a new private folder beside OUT (io.safe), renamed out
        # over OUT when whole, so no half file is left and nothing is written through a planted link
        self._pending = safe.private_path(out)
        self.tmp = self._pending.path
        try:
            self._gen = imageio_ffmpeg.write_frames(
                str(self.tmp),
                (width, height),
                fps=fps,
                codec="libx264",
                pix_fmt_out="yuv420p",
                quality=None,
                macro_block_size=1,
                ffmpeg_log_level="error",
                # -f mp4: the muxer, whatever OUT's name ends in
                output_params=["-preset", "veryfast", "-crf", "23", "-movflags", "+faststart", "-f", "mp4"],
            )
            self._gen.send(None)
        except BaseException:
            self._pending.discard()
            raise
        self.frames = 0

    def write(self, rgb: np.ndarray) -> None:
        self._gen.send(np.ascontiguousarray(rgb))
        self.frames += 1

    def close(self, keep: bool = True) -> None:
        try:
            self._gen.close()
        except BaseException:
            self._pending.discard()
            raise
        if keep and self.frames:
            self._pending.commit()
        else:
            self._pending.discard()


def _model_tension_scale(model: mujoco.MjModel) -> float:
    """`style.tension_scale` from the compiled model alone: the payload's net weight, N, is the weight of
    its two bodies less what their gravity compensation (the buoyancy) carries."""
    g = float(np.linalg.norm(model.opt.gravity))
    ids = [model.body(names.PAYLOAD_BODY).id, model.body(names.PAYLOAD_BUOYANCY_BODY).id]
    net = g * float(sum(model.body_mass[b] * (1.0 - model.body_gravcomp[b]) for b in ids))
    return max(4.0 * abs(net) / names.N_VEHICLES, 1.0)


def _camera(model: mujoco.MjModel, camera: str) -> int | None:
    """None for the fitted views of `camera.VIEWS` (follow, overview, side), else a model camera's id."""
    if camera in VIEWS:
        return None
    cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    if cid < 0:
        known = [model.camera(i).name for i in range(model.ncam)]
        raise ValueError(
            f"unknown camera {camera!r}; expected one of {list(VIEWS)} or a model camera {known}"
        )
    return cid


def _follow_distance(model: mujoco.MjModel, radius: float) -> float:
    """Camera distance, m, at which a sphere of `radius` m (plus a hull length) fills ~85 % of the view."""
    half = math.radians(float(model.vis.global_.fovy)) / 2
    return max(MIN_DISTANCE_M, (radius + 0.5) / math.tan(half) / 0.85)


def _interp(t: np.ndarray, y: np.ndarray, tq: float) -> tuple[int, int, float]:
    """Indices i, j and weight w with y(tq) ≈ (1 - w) y[i] + w y[j] (held beyond the ends)."""
    j = int(np.searchsorted(t, tq, side="right"))
    if j <= 0:
        return 0, 0, 0.0
    if j >= len(t):
        return len(t) - 1, len(t) - 1, 0.0
    i = j - 1
    dt = t[j] - t[i]
    return i, j, float((tq - t[i]) / dt) if dt > 0 else 0.0


def _nlerp(q0: np.ndarray, q1: np.ndarray, w: float) -> np.ndarray:
    """Normalised linear interpolation of quaternions (..., 4) on the short arc (close to slerp at 10 Hz)."""
    sign = np.where(np.sum(q0 * q1, axis=-1, keepdims=True) < 0, -1.0, 1.0)
    q = (1 - w) * q0 + w * sign * q1
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def _thin(points: np.ndarray, n_max: int = _TRAIL_POINTS) -> np.ndarray:
    """At most ~n_max points of a polyline (k, 3), evenly strided, the last point kept exactly."""
    k = len(points)
    if k <= n_max:
        return points
    stride = int(math.ceil(k / n_max))
    return np.vstack([points[:-1:stride], points[-1:]])


def _add_polyline(scn: mujoco.MjvScene, points: np.ndarray, width_px: float, rgba: np.ndarray) -> None:
    """Append a polyline (k, 3), m, as line segments `width_px` pixels wide to the scene (as many as fit).

    Lines, not capsules: a few hundred capsules cost ~10× the whole frame in Mesa's software
    renderer, and a line keeps its width in pixels at any camera distance.
    """
    mat = np.eye(3).ravel()
    zero = np.zeros(3)
    for a, b in zip(points[:-1], points[1:], strict=True):
        if scn.ngeom >= scn.maxgeom:
            return
        if float(np.sum((b - a) ** 2)) < 1e-12:
            continue
        g = scn.geoms[scn.ngeom]
        mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_LINE, zero, zero, mat, rgba.astype(np.float32))
        mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_LINE, width_px, a, b)
        g.category = mujoco.mjtCatBit.mjCAT_DECOR
        scn.ngeom += 1


def _fade(scn: mujoco.MjvScene, geoms: np.ndarray, alpha: float) -> None:
    """Make the scene's copies of these model geoms translucent (the model is left as it is).

    The overview fades the obstacles so that the formation and its trail behind one stay visible.
    """
    ids = set(np.asarray(geoms).tolist())
    for k in range(scn.ngeom):
        g = scn.geoms[k]
        if g.objtype == mujoco.mjtObj.mjOBJ_GEOM and g.objid in ids:
            g.rgba[3] = min(float(g.rgba[3]), alpha)


def _add_sphere(scn: mujoco.MjvScene, centre: np.ndarray, radius: float, rgba: np.ndarray) -> None:
    """Append a (translucent) sphere to the scene: the overview's marker around the formation."""
    if scn.ngeom >= scn.maxgeom:
        return
    g = scn.geoms[scn.ngeom]
    mujoco.mjv_initGeom(
        g,
        mujoco.mjtGeom.mjGEOM_SPHERE,
        np.full(3, radius),
        centre,
        np.eye(3).ravel(),
        rgba.astype(np.float32),
    )
    g.category = mujoco.mjtCatBit.mjCAT_DECOR
    scn.ngeom += 1


def _decorate(
    scn: mujoco.MjvScene,
    view: View | None,
    trail: np.ndarray,
    planned: np.ndarray | None,
    formation: np.ndarray | None,
    ghost: tuple[np.ndarray, np.ndarray] | None = None,
) -> None:
    """Draw the payload's trail (k, 3), m, and for the overview the planned path and a formation marker;
    with `ghost` ((5, 3) estimated hand points and payload node, m; (m, 2) edges), the formation the
    controllers believed, as thin cyan lines beside the true one.

    Lines are drawn a fixed number of pixels wide, so they read the same at any camera distance.
    """
    if ghost is not None:
        nodes, edges = ghost
        for i, j in edges.tolist():
            _add_polyline(scn, nodes[[i, j]], 2.0, _GHOST_RGBA)
    d = view.distance if view is not None else 10.0
    if planned is not None and len(planned) > 1:
        _add_polyline(scn, _thin(planned), 2.0, _PLANNED_RGBA)
    if len(trail) > 1:
        _add_polyline(scn, _thin(trail), 3.0, _TRAIL_RGBA)
    if formation is not None and view is not None:
        c = formation.mean(axis=0)
        r = float(np.max(np.linalg.norm(formation - c, axis=1)))
        _add_sphere(scn, c, max(1.3 * r, 0.02 * d), _HALO_RGBA)


def _color_cables(
    model: mujoco.MjModel,
    cables: np.ndarray,
    tension: np.ndarray,
    taut: np.ndarray,
    broken: np.ndarray,
    scale: float,
) -> None:
    """Colour the cable tendons by tension with `style.tension_colors`; broken ones are hidden."""
    rgba = tension_colors(tension, taut, broken, scale) / 255.0
    rgba[np.asarray(broken, bool), 3] = 0.0
    model.tendon_rgba[cables] = rgba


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
        i, j, w = _interp(r.t, r.body, tq)
        body = (1 - w) * r.body[i] + w * r.body[j]
        quat = _nlerp(r.body_quat[i], r.body_quat[j], w)
        for v in range(names.N_VEHICLES):
            a = s.vehicle_qpos[v]
            data.qpos[a : a + 3] = body[v]
            data.qpos[a + 3 : a + 7] = quat[v]
        a = s.payload_qpos
        pay = (1 - w) * r.payload_body[i] + w * r.payload_body[j]
        data.qpos[a : a + 3] = pay
        data.qpos[a + 3 : a + 7] = _nlerp(r.payload_quat[i], r.payload_quat[j], w)
        for k, mid in self.movers:
            if len(r.obstacle_center):
                c = r.obstacle_center
                ii, jj = min(i, len(c) - 1), min(j, len(c) - 1)
                data.mocap_pos[mid] = (1 - w) * c[ii, k] + w * c[jj, k]
        near = j if w >= 0.5 else i
        if self.n_cab:
            n = min(near, self.n_cab - 1)
            _color_cables(model, s.cables, r.tension[n], r.taut[n], r.broken[n], self.scale)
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
            self.distance = _follow_distance(model, radius)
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


def _inset_size(width: int, height: int) -> tuple[int, int]:
    """(width, height) of the overview's inset, pixels: about a third of the frame, even."""
    return max(16, 2 * round(width * INSET_FRACTION / 2)), max(16, 2 * round(height * INSET_FRACTION / 2))


def _inset_margin(height: int) -> int:
    return max(4, round(height / 60))


def _paste_inset(rgb: np.ndarray, inset: np.ndarray) -> np.ndarray:
    """`rgb` with `inset` in its top-right corner, framed by a light 1-pixel border."""
    out = np.array(rgb, copy=True)
    h, w = inset.shape[:2]
    m = _inset_margin(rgb.shape[0])
    x0, y0 = rgb.shape[1] - w - m, m
    out[y0 - 1 : y0 + h + 1, x0 - 1 : x0 + w + 1] = 220
    out[y0 : y0 + h, x0 : x0 + w] = inset
    return out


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
        self.sc, self.scene = record_scene(self.record, mcap_path)
        self.model = self.scene.model
        self.width, self.height = width, height
        self.cam_id = _camera(self.model, camera)
        self.data = mujoco.MjData(self.model)
        self.pose = _Poser(self.record, self.sc, self.scene)
        self.views = _LogViews(self.model, self.record, self.sc, camera, width / height)
        self.cam = mujoco.MjvCamera()
        self.opt = mujoco.MjvOption()
        # the overview shows the whole path, so the formation is small in it: a side view inset shows it
        self.inset = _inset_size(width, height) if inset and camera == "overview" else None
        self._inset_views = (
            _LogViews(self.model, self.record, self.sc, "side", self.inset[0] / self.inset[1])
            if self.inset
            else None
        )
        reserved = self.inset[1] + 2 * _inset_margin(height) if self.inset else 0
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
            _fade(scn, self.scene.obstacle_geoms, _OBSTACLE_ALPHA)
        ghost = None
        nav = r.sensing
        if nav is not None and len(nav.t) and len(r.edges):
            g = int(np.clip(np.searchsorted(nav.t, r.t[min(near, len(r.t) - 1)] - 1e-9), 0, len(nav.t) - 1))
            ghost = (np.vstack([nav.hand[g], nav.payload[g][None]]), r.edges)
        _decorate(scn, view, trail, r.waypoint if overview else None, centres if overview else None, ghost)
        return centres, near

    def view_scene(self, tq: float) -> mujoco.MjvScene:
        """The abstract scene (geoms and camera) of the frame at time tq, s; needs no GL context."""
        if self._scn is None:
            self._scn = mujoco.MjvScene(self.model, maxgeom=_MAX_GEOM)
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
                rgb = _paste_inset(rgb, self._inset_renderer.render())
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
    enc = _Encoder(Path(out_mp4), width, height, fps)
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


class VideoWriter:
    """Renders a live simulation to MP4 as it runs (for `uuvtransport run --video`).

    A plain observer of a `Simulation`: it reads each `Tick` (its world state: MuJoCo's generalised
    positions, the obstacles, the tensions and breaks) and poses its own `MjData` of `model` from it,
    so nothing is re-simulated and the simulation's data is never touched; the scene is drawn by the
    same code as `render` (cables coloured by tension, the payload's trail, the overlays). Each tick
    writes every frame that falls due by its time (repeating the last image when the control rate is
    below `fps`, so the video plays in real time):

        video = VideoWriter(build_scene(sc).model, out / "run.mp4", 640, 480, fps=30, scenario=sc)
        run(sc, out, observers=[video])         # closed with the run's status

    `on_tick(t, model, data)` still takes the older `run(on_tick=...)` hook's arguments (the state of
    `data`), and `add_frame(data)` writes exactly one frame of a state you hold.

    Args:
        model: the compiled scene being simulated.
        out: the MP4 to write (replaced atomically on close).
        width, height: image size, pixels (even numbers).
        fps: frames per simulated second.
        camera: "follow" (aimed at the formation's centroid; its distance only ever grows, so the
            view does not breathe), "overview" (fitted to the start, goal and obstacles when
            `scenario` is given, and to everything the formation has passed; refitted only when
            something would leave the frame), "side", or a model camera's name.
        scenario: the Scenario being run, optional: gives the tension scale (`style.tension_scale`),
            the title, the side view's direction (start to goal) and the overview's extent.
        tension_scale: the top of the tension ramp, N (default: `style.tension_scale(scenario)`, or the
            same figure from the model's payload mass and buoyancy).
        events: (time s, level, message) known in advance, optional; `add_event` adds one as it happens.
        overlays: draw the time, colour bar, latest event and (at close) the status.
        inset: with the overview camera, a side view of the formation in the top-right corner.

    Raises:
        RenderError: where EGL is unavailable.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        out: str | Path,
        width: int = 640,
        height: int = 480,
        fps: float = 30,
        camera: str = "follow",
        *,
        scenario: Any = None,
        tension_scale: float | None = None,
        events: Sequence[tuple[float, str, str]] = (),
        overlays: bool = True,
        inset: bool = True,
    ) -> None:
        if not fps > 0:
            raise ValueError(f"expected fps > 0, got {fps}")
        self.model = model
        self.fps = float(fps)
        self.camera = camera
        self._cam_id = _camera(model, camera)
        self._cam = mujoco.MjvCamera()
        self._bodies = np.array(
            [model.body(names.vehicle_body(i)).id for i in range(names.N_VEHICLES)]
            + [model.body(names.PAYLOAD_BODY).id]
        )
        self._hands = np.array(
            [model.site(names.vehicle_site(i, "hand")).id for i in range(names.N_VEHICLES)]
        )
        self._node = model.site(names.PAYLOAD_NODE_SITE).id
        self._ghost: tuple[np.ndarray, np.ndarray] | None = None  # with sensing: the estimated formation
        self._cables = np.array([model.tendon(names.cable_tendon(i)).id for i in range(names.N_VEHICLES)])
        # the obstacles: geoms of bodies hung on the world without joints (static or mocap); the
        # vehicles and the payload are free bodies, their buoyancy bodies hang on them
        fixed = [
            b for b in range(1, model.nbody) if model.body_parentid[b] == 0 and model.body_jntnum[b] == 0
        ]
        self._obstacle_geoms = np.array([g for g in range(model.ngeom) if model.geom_bodyid[g] in fixed], int)
        self._sensors = np.array(
            [model.sensor(names.cable_sensor(i)).adr[0] for i in range(names.N_VEHICLES)]
        )
        if tension_scale is None:
            tension_scale = _tension_scale(scenario) if scenario is not None else _model_tension_scale(model)
        self.tension_scale = float(tension_scale)
        self.events: list[tuple[float, str, str]] = sorted(events, key=lambda e: e[0])
        self._fovy = float(model.vis.global_.fovy)
        self._aspect = width / height
        self._distance = 0.0
        self._trail: list[np.ndarray] = []
        self._fixed: list[np.ndarray] = []  # what the overview must frame besides the trail
        self._side_az = 90.0
        self._view: View | None = None
        if scenario is not None:
            start = np.asarray(scenario.planner.start_m, float)
            goal = np.asarray(scenario.planner.goal_m, float)
            self._side_az = side_azimuth(goal - start)
            self._fixed = [start, goal]
            for o in scenario.obstacles:
                c, s = np.asarray(o.center_m, float), np.asarray(o.size_m, float)
                self._fixed += [c - s, c + s]
        title = scenario.name if scenario is not None else ""
        self._side_distance: dict[str, float] = {}
        # the overview's side-view inset, as in `render` (the formation is small in the overview)
        self._inset = _inset_size(width, height) if inset and camera == "overview" else None
        reserved = self._inset[1] + 2 * _inset_margin(height) if self._inset else 0
        self._overlay = (
            Overlay(width, height, self.tension_scale, title, top_reserved=reserved) if overlays else None
        )
        self._renderer = make_renderer(model, width, height)
        self._inset_renderer = make_renderer(model, *self._inset) if self._inset else None
        self._enc = _Encoder(Path(out), width, height, self.fps)
        self._last: np.ndarray | None = None
        self._last_raw: np.ndarray | None = None
        self._t = 0.0
        self._closed = False
        self._scenario = scenario
        self._own: mujoco.MjData | None = None  # the data the observer poses from each Tick
        self._mocap: list[tuple[int, int]] = []  # (obstacle index, mocap id) of the moving obstacles

    @property
    def frames(self) -> int:
        """Frames written so far."""
        return self._enc.frames

    def add_event(self, t: float, message: str, level: str = "info") -> None:
        """Show an event's text from time t, s (for `overlay.EVENT_SHOW_S`)."""
        self.events.append((float(t), level, message))

    def _side_view(self, data: mujoco.MjData, aspect: float, which: str) -> View:
        """The side view of the formation; its distance only ever grows (kept per `which` view)."""
        pts = np.vstack([data.xpos[self._bodies], data.site_xpos[self._hands]])
        centre = data.xpos[self._bodies].mean(axis=0)
        d = fit_distance(pts, centre, self._side_az, SIDE_ELEVATION_DEG, self._fovy, aspect, SIDE_FILL)
        self._side_distance[which] = max(self._side_distance.get(which, 0.0), d)
        return View(centre, self._side_distance[which], self._side_az, SIDE_ELEVATION_DEG)

    def _view_for(self, data: mujoco.MjData) -> View | None:
        pts = np.vstack([data.xpos[self._bodies], data.site_xpos[self._hands]])
        centre = data.xpos[self._bodies].mean(axis=0)
        if self.camera == "follow":
            r = float(np.max(np.linalg.norm(data.xpos[self._bodies] - centre, axis=1)))
            self._distance = max(self._distance, _follow_distance(self.model, r))
            return View(centre, self._distance, FOLLOW_AZIMUTH_DEG, FOLLOW_ELEVATION_DEG)
        if self.camera == "side":
            return self._side_view(data, self._aspect, "main")
        if self.camera == "overview":
            v = self._view
            if v is not None:
                # refit only when something would leave the frame (not every frame: no breathing)
                need = fit_distance(pts, v.lookat, v.azimuth, v.elevation, self._fovy, self._aspect, 0.95)
                if need <= v.distance:
                    return v
            everything = np.vstack([*self._fixed, *self._trail[:: max(1, len(self._trail) // 200)], *pts])
            self._view = fit_overview(everything, self._fovy, self._aspect)
            return self._view
        return None

    def add_frame(
        self, data: mujoco.MjData, tension: np.ndarray | None = None, broken: np.ndarray | None = None
    ) -> None:
        """Render the current state of `data` (kinematics computed, e.g. after mj_step) as one frame.

        Args:
            data: the simulation's state.
            tension: (4,) cable tensions, N; default: read from the cable sensors of `data`.
            broken: (4,) bool, cables that broke (hidden); default: none.
        """
        tension = data.sensordata[self._sensors] if tension is None else np.asarray(tension, float)
        broken = np.zeros(len(self._cables), bool) if broken is None else np.asarray(broken, bool)
        _color_cables(self.model, self._cables, tension, tension > _SLACK_N, broken, self.tension_scale)
        node = data.site_xpos[self._node].copy()
        if not self._trail or float(np.sum((node - self._trail[-1]) ** 2)) > 1e-4:
            self._trail.append(node)
        view = self._view_for(data)
        rd = self._renderer
        if view is not None:
            view.apply(self._cam)
            rd.update_scene(data, camera=self._cam)
        else:
            rd.update_scene(data, camera=self._cam_id)
        overview = self.camera == "overview"
        trail = np.vstack([*self._trail, node])
        if overview:
            _fade(rd.scene, self._obstacle_geoms, _OBSTACLE_ALPHA)
        ghost = self._ghost
        _decorate(rd.scene, view, trail, None, data.xpos[self._bodies] if overview else None, ghost)
        self._last_raw = rd.render()
        if self._inset is not None and self._inset_renderer is not None:
            side = self._side_view(data, self._inset[0] / self._inset[1], "inset")
            side.apply(self._cam)
            ird = self._inset_renderer
            ird.update_scene(data, camera=self._cam)
            _decorate(ird.scene, side, trail, None, None, ghost)
            self._last_raw = _paste_inset(self._last_raw, ird.render())
        self._t = float(data.time)
        self._last = self._compose(self._last_raw, self._t)
        self._enc.write(self._last)

    def _compose(self, rgb: np.ndarray, t: float, status: str | None = None) -> np.ndarray:
        if self._overlay is None:
            return rgb
        return self._overlay.apply(rgb, t, latest_event(self.events, t), status)

    # ----------------------------------------------------------------------------- observer

    def _posed(self, tick: Any) -> mujoco.MjData:
        """This writer's own data, posed as the tick's world (positions, moving obstacles)."""
        d = self._own
        if d is None:
            d = self._own = mujoco.MjData(self.model)
            for j, o in enumerate(self._scenario.obstacles if self._scenario is not None else ()):
                mid = int(self.model.body(names.obstacle_body(o.name)).mocapid[0])
                if mid >= 0:
                    self._mocap.append((j, mid))
        w = tick.world
        d.qpos[:] = w.qpos
        for j, mid in self._mocap:
            d.mocap_pos[mid] = w.obstacle_center[j]
        d.time = tick.t
        mujoco.mj_fwdPosition(self.model, d)  # the kinematics, the tendons' paths and the cameras
        return d

    def on_reset(self, sim: Any, tick: Any) -> None:
        """Observer: the first tick's frame."""
        self._observe(tick)

    def on_close(self, sim: Any, result: Any) -> None:
        """Observer: the run's end, its status held on the last frame."""
        self.close(status=result.summary.status)

    def _observe(self, tick: Any) -> None:
        if tick.status == "diverged" or tick.world is None:
            return
        for e in tick.events:  # shown on the video for a few seconds
            self.add_event(e.t, e.text, e.level)
        st = getattr(tick, "sensing", None)
        if st is not None:  # the estimated formation beside the true one
            est = st.estimate
            self._ghost = (np.vstack([est.hand_pos, est.payload_pos[None]]), np.asarray(tick.reference.edges))
        self.write_due(tick.t, self._posed(tick), tick.tension, tick.world.broken)

    def on_tick(
        self,
        sim_or_t: Any,
        tick_or_model: Any = None,
        data: mujoco.MjData | None = None,
        tension: np.ndarray | None = None,
        broken: np.ndarray | None = None,
    ) -> None:
        """Observer: the frames due by the tick's time (from `on_tick(sim, tick)`). Called as the older
        `run(..., on_tick=...)` hook, `on_tick(t, model, data)`, it draws the state of `data` instead."""
        if isinstance(sim_or_t, int | float):
            assert data is not None
            self.write_due(float(sim_or_t), data, tension, broken)
        else:
            self._observe(tick_or_model)

    def write_due(
        self,
        t: float,
        data: mujoco.MjData,
        tension: np.ndarray | None = None,
        broken: np.ndarray | None = None,
    ) -> None:
        """Write the frames due by time t, s (frame k is due at k / fps), of the state of `data`.

        `tension` (4,) N and `broken` (4,) bool are optional: by default the tension is read from the
        cable sensors in `data` and no cable is broken.
        """
        due = int(math.floor(t * self.fps + 1e-9)) + 1
        if self._enc.frames >= due:
            return
        self.add_frame(data, tension, broken)
        while self._enc.frames < due and self._last is not None:
            self._enc.write(self._last)

    def close(self, status: str | None = None, hold_s: float = 1.0) -> None:
        """Finish the MP4 (idempotent); with a `status` (the run's outcome), first hold the last frame
        for `hold_s` with the status drawn on it."""
        if self._closed:
            return
        self._closed = True
        try:
            if status and self._last_raw is not None and self._overlay is not None:
                held = self._compose(self._last_raw, self._t, status)
                for _ in range(int(round(hold_s * self.fps))):
                    self._enc.write(held)
            self._renderer.close()
            if self._inset_renderer is not None:
                self._inset_renderer.close()
        finally:
            self._enc.close()

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
