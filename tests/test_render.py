"""Render: a run's log becomes an H.264 MP4 that shows the bodies, keeps the formation in frame, and
carries overlays (EGL); the live video writer draws the same scene."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

DURATION_S = 4.0
_PROBE = """
import os
os.environ.setdefault("MUJOCO_GL", "egl")
import mujoco
m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size="0.1"/></worldbody></mujoco>')
r = mujoco.Renderer(m, 32, 32)
r.render()
r.close()
"""


def _egl_problem() -> str | None:
    """None if an off-screen MuJoCo renderer can be created here, else why not (in a subprocess: a
    failing GL driver can abort the process)."""
    try:
        res = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, timeout=120)
    except subprocess.TimeoutExpired:
        return "creating an EGL context timed out"
    if res.returncode != 0:
        last = (res.stderr.strip().splitlines() or [f"exit status {res.returncode}"])[-1]
        return f"EGL unavailable ({last}); apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1"
    return None


_WHY = _egl_problem()
needs_egl = pytest.mark.skipif(_WHY is not None, reason=_WHY or "")


@pytest.fixture(scope="module")
def mcap(tmp_path_factory) -> Path:
    from uuvtransport.config.schema import load_scenario
    from uuvtransport.sim.loop import run

    out = tmp_path_factory.mktemp("render_run")
    run(load_scenario("single_lift"), out, duration=DURATION_S, progress=False)
    return out / "run.mcap"


@pytest.fixture(scope="module")
def full_mcap(tmp_path_factory) -> Path:
    """The whole shipped single_lift run (~220 s simulated, a few seconds of wall time)."""
    from uuvtransport.config.schema import load_scenario
    from uuvtransport.sim.loop import run

    out = tmp_path_factory.mktemp("render_full")
    run(load_scenario("single_lift"), out, progress=False)
    return out / "run.mcap"


def _frames(path: Path) -> list[np.ndarray]:
    import imageio.v3 as iio

    return [np.asarray(f) for f in iio.imiter(str(path))]


def _formation_points(record, k: int) -> np.ndarray:
    """(5, 3) m: the payload node and the four hand points at logged tick k."""
    return np.vstack([record.payload[k], record.hand[k]])


@pytest.mark.parametrize("camera", ["overview", "side"])
def test_formation_stays_in_frame_for_the_whole_run(full_mcap, camera):
    # projection through the camera mjv_updateScene computes: no GL needed
    from uuvtransport.viz.camera import project
    from uuvtransport.viz.render import LogFrames

    w, h = 640, 360
    lf = LogFrames(full_mcap, w, h, camera, overlays=False)
    r = lf.record
    assert r.t[-1] > 150.0  # the run is long enough for the old fixed camera to lose the formation
    spans = []
    for k in range(0, len(r.t), 10):  # every second
        px, depth = project(lf.view_scene(float(r.t[k])), _formation_points(r, k), w, h)
        assert (depth > 0).all(), (camera, r.t[k])
        inside = (px[:, 0] >= 0) & (px[:, 0] < w) & (px[:, 1] >= 0) & (px[:, 1] < h)
        assert inside.all(), (camera, float(r.t[k]), px)
        spans.append(float(np.ptp(px, axis=0).max()))
    if camera == "side":
        # the side view is of the formation alone: it spans a good part of the frame, always
        assert min(spans) > 0.15 * w
    else:
        # the overview also frames the whole path and the obstacles
        for p in (r.payload[0], r.payload[-1], *r.obstacle_center[0]):
            px, _ = project(lf.view_scene(float(r.t[-1])), p[None], w, h)
            assert 0 <= px[0, 0] < w and 0 <= px[0, 1] < h
        # and draws them translucent, so that the formation shows through one in front of it
        import mujoco

        scn = lf.view_scene(float(r.t[-1]))
        obstacles = set(lf.scene.obstacle_geoms.tolist())
        faded = [
            float(scn.geoms[k].rgba[3])
            for k in range(scn.ngeom)
            if scn.geoms[k].objtype == mujoco.mjtObj.mjOBJ_GEOM and scn.geoms[k].objid in obstacles
        ]
        assert len(faded) == len(obstacles) and max(faded) < 0.6


def _body_geoms(lf) -> np.ndarray:
    m, s = lf.model, lf.scene
    bodies = {*s.vehicle_bodies.tolist(), s.payload_body}
    return np.array([g for g in range(m.ngeom) if int(m.geom_bodyid[g]) in bodies])


@needs_egl
@pytest.mark.parametrize("camera", ["follow", "overview", "side"])
def test_frame_shows_the_bodies_where_they_project(mcap, camera):
    from uuvtransport.viz.camera import project
    from uuvtransport.viz.render import LogFrames

    w, h = 640, 360
    lf = LogFrames(mcap, w, h, camera, overlays=False)
    try:
        tq = 2.0
        shown = lf.frame(tq).astype(int)
        hidden = lf.frame(tq, hidden=_body_geoms(lf)).astype(int)
        k = int(np.searchsorted(lf.record.t, tq))
        px, _ = project(lf.view_scene(tq), np.vstack([lf.record.body[k], lf.record.payload_body[k]]), w, h)
    finally:
        lf.close()
    diff = np.abs(shown - hidden).sum(axis=2) > 30
    # the hulls are drawn (the overview sees the whole path, so there they are small)
    assert diff.sum() > (10 if camera == "overview" else 200), (camera, diff.sum())
    # and drawn where the camera puts them: each body's centre has changed pixels within a few pixels
    for c, r in np.round(px).astype(int):
        assert diff[max(r - 4, 0) : r + 5, max(c - 4, 0) : c + 5].any(), (camera, c, r)


@needs_egl
def test_overlays_show_time_colour_bar_and_status(mcap):
    from uuvtransport.viz.render import LogFrames

    w, h = 320, 240
    on = LogFrames(mcap, w, h, "overview", overlays=True)
    off = LogFrames(mcap, w, h, "overview", overlays=False)
    try:
        a, b = on.frame(0.5).astype(int), on.frame(3.5).astype(int)
        a0, b0 = off.frame(0.5).astype(int), off.frame(3.5).astype(int)
        end, end_status = on.frame(on.t1).astype(int), on.frame(on.t1, status=True).astype(int)
        bar_x, bar_y = on.overlay.bar_xy
    finally:
        on.close()
        off.close()
    clock = (slice(0, 24), slice(0, 90))  # the time text, top-left
    assert np.array_equal(a0[clock], b0[clock])  # the fixed overview's background there does not change
    assert np.abs(a[clock] - b[clock]).sum() > 500  # the clock does
    assert np.abs(a[clock] - a0[clock]).sum() > 500
    bar = a[bar_y : bar_y + on.overlay.bar.height, bar_x : bar_x + on.overlay.bar.width]
    assert np.abs(bar - a0[bar_y : bar_y + bar.shape[0], bar_x : bar_x + bar.shape[1]]).sum() > 5000
    # the bar runs red (top) to blue (bottom) in its ramp column
    col = bar[:, 4]
    assert col[: len(col) // 3, 0].max() > 180 and col[-len(col) // 4 :, 2].max() > 150
    assert np.abs(end_status - end).sum() > 1000  # the status banner


def test_latest_event_is_shown_for_a_few_seconds():
    from uuvtransport.viz.overlay import EVENT_SHOW_S, latest_event

    ev = [(1.0, "info", "a"), (2.0, "warning", "b")]
    assert latest_event(ev, 0.5) is None
    assert latest_event(ev, 1.5) == ev[0]
    assert latest_event(ev, 2.0) == ev[1]
    assert latest_event(ev, 2.0 + EVENT_SHOW_S + 0.1) is None
    # a scenario event stays on screen over the routine lines that follow it
    ev = [
        (1.0, "warning", "event cable_break on cable/vehicle 2: cable breaks"),
        (1.1, "warning", "cable_2 went slack"),
    ]
    assert latest_event(ev, 1.5) == ev[0]
    assert latest_event(ev, 1.0 + EVENT_SHOW_S + 0.05) == ev[1]


@needs_egl
def test_render_writes_expected_frames(mcap, tmp_path):
    from uuvtransport.io.log import read_run
    from uuvtransport.viz.render import render

    t = read_run(mcap).t
    fps = 10
    out = tmp_path / "video" / "run.mp4"
    stats = render(mcap, out, width=320, height=240, fps=fps, progress=False, hold_s=0.5)
    # every frame of the run, then half a second of the last frame with the status banner
    expected = math.floor((t[-1] - t[0]) * fps + 1e-9) + 1 + 5
    assert stats.frames == expected and stats.path == out and out.exists()
    assert stats.fps > 0 and 0 < stats.render_seconds <= stats.seconds
    frames = _frames(out)
    assert len(frames) == expected
    assert frames[0].shape == (240, 320, 3)
    held = [f.astype(int) for f in frames[-6:]]  # the last frame of the run, then the held ones
    assert np.abs(held[-1] - held[-2]).mean() < 1.0  # the same image (up to H.264)
    assert np.abs(held[-1] - held[0])[-70:].mean() > 2.0  # plus the status banner, at the bottom
    assert not list(out.parent.glob(".*partial*"))  # the temporary was renamed


@needs_egl
def test_side_camera_and_unknown_camera(mcap, tmp_path):
    from uuvtransport.viz.render import render

    stats = render(mcap, tmp_path / "o.mp4", width=160, height=120, fps=2, camera="side", progress=False)
    assert stats.frames == len(_frames(tmp_path / "o.mp4"))
    with pytest.raises(ValueError, match="unknown camera"):
        render(mcap, tmp_path / "x.mp4", camera="nope", progress=False)
    with pytest.raises(ValueError, match="even"):
        render(mcap, tmp_path / "x.mp4", width=321, progress=False)


@needs_egl
def test_video_writer_renders_a_live_run_like_render(tmp_path):
    from uuvtransport.config.schema import load_scenario
    from uuvtransport.model import names
    from uuvtransport.model.scene import build_scene
    from uuvtransport.sim.loop import run
    from uuvtransport.viz.render import VideoWriter
    from uuvtransport.viz.style import tension_colors, tension_scale

    sc = load_scenario("single_lift")
    model = build_scene(sc).model
    out = tmp_path / "live.mp4"
    seen: list[np.ndarray] = []
    cables = [model.tendon(names.cable_tendon(i)).id for i in range(names.N_VEHICLES)]
    sensors = [model.sensor(names.cable_sensor(i)).adr[0] for i in range(names.N_VEHICLES)]

    with VideoWriter(model, out, 160, 120, fps=10, scenario=sc) as video:

        def tick(t, m, d):
            video.on_tick(t, m, d)
            # the writer colours the model it draws (here its own copy; in `run --video`, the sim's)
            seen.append((video.model.tendon_rgba[cables].copy(), d.sensordata[sensors].copy()))

        run(sc, tmp_path / "run", duration=1.0, progress=False, on_tick=tick)
        video.close(status="timeout: test", hold_s=0.5)
    # ticks end at t = 1.0 s: frames 0..10 are due (k / fps ≤ t), then 0.5 s of the status
    frames = _frames(out)
    assert len(frames) == video.frames == 11 + 5
    # the cables are coloured by tension with the one ramp (not MuJoCo's black), at the last frame drawn
    rgba, tension = seen[-1]
    want = tension_colors(tension, tension > 1e-6, np.zeros(4, bool), tension_scale(sc)) / 255.0
    np.testing.assert_allclose(rgba, want, atol=1e-6)
    assert video.tension_scale == tension_scale(sc)


def test_egl_missing_is_one_clear_line(monkeypatch):
    import mujoco

    from uuvtransport.viz import gl as rmod

    def boom(*a, **k):
        raise RuntimeError("eglInitialize failed\nmore detail")

    monkeypatch.setattr(mujoco, "Renderer", boom)
    model = mujoco.MjModel.from_xml_string("<mujoco/>")
    with pytest.raises(rmod.RenderError) as err:
        rmod.make_renderer(model, 64, 64)
    msg = str(err.value)
    assert "\n" not in msg and "apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1" in msg


@needs_egl
def test_video_writer_without_a_scenario_uses_the_same_tension_scale(tmp_path):
    from uuvtransport.config.schema import load_scenario
    from uuvtransport.model.scene import build_scene
    from uuvtransport.viz.render import VideoWriter
    from uuvtransport.viz.style import tension_scale

    sc = load_scenario("single_lift")
    with VideoWriter(build_scene(sc).model, tmp_path / "x.mp4", 64, 48) as video:
        assert video.tension_scale == pytest.approx(tension_scale(sc), rel=1e-9)
    assert not (tmp_path / "x.mp4").exists()  # no frame, no file


@needs_egl
def test_overview_inset_shows_the_formation_close_up(mcap):
    from uuvtransport.viz.render import LogFrames

    w, h = 640, 360
    with_inset = LogFrames(mcap, w, h, "overview", overlays=False)
    without = LogFrames(mcap, w, h, "overview", overlays=False, inset=False)
    try:
        a, b = with_inset.frame(2.0).astype(int), without.frame(2.0).astype(int)
        hidden = with_inset.frame(2.0, hidden=_body_geoms(with_inset)).astype(int)
        iw, ih = with_inset.inset
    finally:
        with_inset.close()
        without.close()
    changed = np.abs(a - b).sum(axis=2) > 0
    rows, cols = np.nonzero(changed)
    # the inset is a box in the top-right corner, a third of the frame; nothing else changes
    assert rows.max() < ih + 20 and cols.min() > w - iw - 20 and changed.sum() > 0.9 * iw * ih
    # and in it the bodies are large: many more pixels than in the overview itself
    box = (slice(0, ih + 20), slice(w - iw - 20, w))
    bodies = np.abs(a - hidden).sum(axis=2) > 30
    inside = int(bodies[box].sum())
    assert inside > 200 and inside > 5 * (int(bodies.sum()) - inside)
