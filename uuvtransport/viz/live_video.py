"""The live video: a plain `Simulation` observer that renders the run to an MP4 as it goes
(`uuvtransport run --video`), posing its own data of the model from each Tick."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from uuvtransport.model import names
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
    OBSTACLE_ALPHA,
    SLACK_N,
    camera_id,
    color_cables,
    decorate,
    fade,
    follow_distance,
    inset_margin,
    inset_size,
    model_tension_scale,
    paste_inset,
)
from uuvtransport.viz.encoder import Encoder
from uuvtransport.viz.gl import make_renderer
from uuvtransport.viz.overlay import Overlay, latest_event
from uuvtransport.viz.style import tension_scale as _tension_scale  # `tension_scale` is a keyword below

__all__ = ["VideoWriter"]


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
        self._cam_id = camera_id(model, camera)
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
            tension_scale = _tension_scale(scenario) if scenario is not None else model_tension_scale(model)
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
        self._inset = inset_size(width, height) if inset and camera == "overview" else None
        reserved = self._inset[1] + 2 * inset_margin(height) if self._inset else 0
        self._overlay = (
            Overlay(width, height, self.tension_scale, title, top_reserved=reserved) if overlays else None
        )
        self._renderer = make_renderer(model, width, height)
        self._inset_renderer = make_renderer(model, *self._inset) if self._inset else None
        self._enc = Encoder(Path(out), width, height, self.fps)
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
            self._distance = max(self._distance, follow_distance(self.model, r))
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
        color_cables(self.model, self._cables, tension, tension > SLACK_N, broken, self.tension_scale)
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
            fade(rd.scene, self._obstacle_geoms, OBSTACLE_ALPHA)
        ghost = self._ghost
        decorate(rd.scene, view, trail, None, data.xpos[self._bodies] if overview else None, ghost)
        self._last_raw = rd.render()
        if self._inset is not None and self._inset_renderer is not None:
            side = self._side_view(data, self._inset[0] / self._inset[1], "inset")
            side.apply(self._cam)
            ird = self._inset_renderer
            ird.update_scene(data, camera=self._cam)
            decorate(ird.scene, side, trail, None, None, ghost)
            self._last_raw = paste_inset(self._last_raw, ird.render())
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
