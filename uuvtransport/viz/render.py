"""Off-screen MuJoCo rendering (EGL) of a run's log, or of a live run, to an H.264 MP4."""

from __future__ import annotations

import os

# MuJoCo picks its OpenGL backend from MUJOCO_GL when `mujoco` is first imported, so this must come
# before that import; `_gl_context_class` repairs the case where mujoco was imported earlier without it.
os.environ.setdefault("MUJOCO_GL", "egl")

import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from uuvtransport.io.log import RunRecord, read_run  # noqa: E402
from uuvtransport.model import names  # noqa: E402
from uuvtransport.model.scene import Scene  # noqa: E402
from uuvtransport.viz.replay import record_scene, tension_colors  # noqa: E402

__all__ = ["EGL_PACKAGES", "RenderError", "RenderStats", "VideoWriter", "make_renderer", "render"]

EGL_PACKAGES = "apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1"
_FOLLOW_AZIMUTH_DEG = -135.0  # looking along the +x+y diagonal the shipped scenarios travel
_FOLLOW_ELEVATION_DEG = -25.0
_MIN_DISTANCE_M = 3.0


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
    if width % 2 or height % 2 or width < 16 or height < 16:
        raise ValueError(f"expected an even width and height ≥ 16 (H.264 4:2:0), got {width}×{height}")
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
        out.parent.mkdir(parents=True, exist_ok=True)
        # same extension, so ffmpeg still picks the MP4 muxer; renamed on close so no half file is left
        self.tmp = out.with_name(f".{out.stem}.partial{out.suffix or '.mp4'}")
        self._gen = imageio_ffmpeg.write_frames(
            str(self.tmp),
            (width, height),
            fps=fps,
            codec="libx264",
            pix_fmt_out="yuv420p",
            quality=None,
            macro_block_size=1,
            ffmpeg_log_level="error",
            output_params=["-preset", "veryfast", "-crf", "23", "-movflags", "+faststart"],
        )
        self._gen.send(None)
        self.frames = 0

    def write(self, rgb: np.ndarray) -> None:
        self._gen.send(np.ascontiguousarray(rgb))
        self.frames += 1

    def close(self, keep: bool = True) -> None:
        try:
            self._gen.close()
        finally:
            if keep and self.frames:
                os.replace(self.tmp, self.out)
            else:
                self.tmp.unlink(missing_ok=True)


def _follow(cam: mujoco.MjvCamera, points: np.ndarray, distance: float) -> None:
    """Aim a free camera at the centroid of `points` (n, 3), m, from `distance` m."""
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = points.mean(axis=0)
    cam.distance = distance
    cam.azimuth = _FOLLOW_AZIMUTH_DEG
    cam.elevation = _FOLLOW_ELEVATION_DEG


def _fit_distance(model: mujoco.MjModel, radius: float) -> float:
    """Camera distance, m, at which a sphere of `radius` m (plus a hull length) fills ~85 % of the view."""
    half = math.radians(float(model.vis.global_.fovy)) / 2
    return max(_MIN_DISTANCE_M, (radius + 0.5) / math.tan(half) / 0.85)


def _camera(model: mujoco.MjModel, camera: str) -> int | None:
    """The named camera's id, or None for the follow camera."""
    if camera == "follow":
        return None
    cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    if cid < 0:
        known = [model.camera(i).name for i in range(model.ncam)]
        raise ValueError(f"unknown camera {camera!r}; expected 'follow' or one of {known}")
    return cid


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
        self.t_max = max(float(record.tension.max()), 1.0) if self.n_cab else 1.0

    def __call__(self, model: mujoco.MjModel, data: mujoco.MjData, tq: float) -> np.ndarray:
        """Pose everything at time tq, s, run `mj_forward`; returns the (5, 3) vehicle and payload centres."""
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
        if self.n_cab:
            # cables coloured as in the replay: tension ramp when taut, grey when slack, hidden broken
            n = min(i, self.n_cab - 1)
            rgba = tension_colors(r.tension[n], r.taut[n], r.broken[n], self.t_max) / 255.0
            rgba[r.broken[n], 3] = 0.0
            model.tendon_rgba[s.cables] = rgba
        mujoco.mj_forward(model, data)
        return np.vstack([body, pay[None]])


def render(
    mcap_path: str | Path,
    out_mp4: str | Path,
    width: int = 640,
    height: int = 480,
    fps: float = 30,
    camera: str = "follow",
    progress: bool = True,
) -> RenderStats:
    """Render a run's log off-screen with MuJoCo (EGL) to an H.264 MP4; never re-runs physics.

    The scene is rebuilt from the log's scenario; each frame poses the five free bodies from the
    logged poses (interpolated to the frame time: positions linearly, quaternions by nlerp), moves
    moving obstacles to their logged centres and calls `mj_forward`. Cables are coloured by tension.

    Args:
        mcap_path: a run.mcap written by the sim loop.
        out_mp4: the video to write (parent folders are created; replaced atomically).
        width, height: image size, pixels (even numbers).
        fps: output frame rate, frames per simulated second (the video plays in real time).
        camera: "follow" (a free camera aimed at the formation's centroid, its distance fitted to the
            largest extent of the formation over the run) or the name of a model camera ("overview").
        progress: show a tqdm progress bar on stderr.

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
    record = read_run(mcap_path)
    sc, scene = record_scene(record, mcap_path)
    model = scene.model
    cam_id = _camera(model, camera)
    data = mujoco.MjData(model)
    t0, t1 = float(record.t[0]), float(record.t[-1])
    n_frames = int(math.floor((t1 - t0) * fps + 1e-9)) + 1
    pts = np.concatenate([record.body, record.payload_body[:, None]], axis=1)
    radius = float(np.max(np.linalg.norm(pts - pts.mean(axis=1, keepdims=True), axis=-1)))
    distance = _fit_distance(model, radius)
    pose = _Poser(record, sc, scene)
    cam = mujoco.MjvCamera()
    renderer = make_renderer(model, width, height)
    enc = _Encoder(Path(out_mp4), width, height, fps)
    render_s = 0.0
    ok = False
    try:
        for f in tqdm(range(n_frames), unit="frame", disable=not progress, file=sys.stderr, leave=False):
            centres = pose(model, data, t0 + f / fps)
            if cam_id is None:
                _follow(cam, centres, distance)
                renderer.update_scene(data, camera=cam)
            else:
                renderer.update_scene(data, camera=cam_id)
            r0 = time.perf_counter()
            rgb = renderer.render()
            render_s += time.perf_counter() - r0
            enc.write(rgb)
        ok = True
    finally:
        renderer.close()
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

    Frames come from the `MjData` the loop steps, so nothing is re-simulated. Use it as the run's
    `on_tick` callback, which writes every frame that falls due by the tick's time (repeating the
    last image when the control rate is below `fps`, so the video plays in real time):

        with VideoWriter(scene.model, out / "run.mp4", 640, 480, fps=30) as video:
            run(sc, out, on_tick=video.on_tick)

    or call `add_frame(data)` yourself to write exactly one frame of the current state.

    Args:
        model: the compiled scene being simulated.
        out: the MP4 to write (replaced atomically on close).
        width, height: image size, pixels (even numbers).
        fps: frames per simulated second.
        camera: "follow" (aimed at the formation's centroid; its distance only ever grows, so the
            view does not breathe) or a model camera's name.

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
    ) -> None:
        if not fps > 0:
            raise ValueError(f"expected fps > 0, got {fps}")
        self.model = model
        self.fps = float(fps)
        self._cam_id = _camera(model, camera)
        self._cam = mujoco.MjvCamera()
        self._bodies = np.array(
            [model.body(names.vehicle_body(i)).id for i in range(names.N_VEHICLES)]
            + [model.body(names.PAYLOAD_BODY).id]
        )
        self._radius = 0.0
        self._renderer = make_renderer(model, width, height)
        self._enc = _Encoder(Path(out), width, height, self.fps)
        self._last: np.ndarray | None = None
        self._closed = False

    @property
    def frames(self) -> int:
        """Frames written so far."""
        return self._enc.frames

    def add_frame(self, data: mujoco.MjData) -> None:
        """Render the current state of `data` (kinematics computed, e.g. after mj_step) as one frame."""
        if self._cam_id is None:
            pts = data.xpos[self._bodies]
            r = float(np.max(np.linalg.norm(pts - pts.mean(axis=0), axis=1)))
            self._radius = max(self._radius, r)
            _follow(self._cam, pts, _fit_distance(self.model, self._radius))
            self._renderer.update_scene(data, camera=self._cam)
        else:
            self._renderer.update_scene(data, camera=self._cam_id)
        self._last = self._renderer.render()
        self._enc.write(self._last)

    def on_tick(self, t: float, model: mujoco.MjModel, data: mujoco.MjData) -> None:  # noqa: ARG002
        """`run(..., on_tick=...)` hook: write the frames due by time t, s (frame k is due at k / fps)."""
        due = int(math.floor(t * self.fps + 1e-9)) + 1
        if self._enc.frames >= due:
            return
        self.add_frame(data)
        while self._enc.frames < due and self._last is not None:
            self._enc.write(self._last)

    def close(self) -> None:
        """Finish the MP4 (idempotent)."""
        if self._closed:
            return
        self._closed = True
        try:
            self._renderer.close()
        finally:
            self._enc.close()

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
