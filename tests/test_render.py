"""Render: a run's log becomes an H.264 MP4 of the expected length with non-blank frames (EGL)."""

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


def _frames(path: Path) -> list[np.ndarray]:
    import imageio.v3 as iio

    return [np.asarray(f) for f in iio.imiter(str(path))]


@needs_egl
def test_render_writes_expected_frames_not_blank(mcap, tmp_path):
    from uuvtransport.io.log import read_run
    from uuvtransport.viz.render import render

    t = read_run(mcap).t
    fps = 10
    out = tmp_path / "video" / "run.mp4"
    stats = render(mcap, out, width=320, height=240, fps=fps, progress=False)
    expected = math.floor((t[-1] - t[0]) * fps + 1e-9) + 1
    assert stats.frames == expected and stats.path == out and out.exists()
    assert stats.fps > 0 and 0 < stats.render_seconds <= stats.seconds
    frames = _frames(out)
    assert len(frames) == expected
    assert frames[0].shape == (240, 320, 3)
    for f in (frames[0], frames[len(frames) // 2], frames[-1]):
        assert float(f.std()) > 3.0  # something is drawn, not a flat colour
    assert not list(out.parent.glob(".*partial*"))  # the temporary was renamed


@needs_egl
def test_overview_camera_and_unknown_camera(mcap, tmp_path):
    from uuvtransport.viz.render import render

    stats = render(mcap, tmp_path / "o.mp4", width=160, height=120, fps=2, camera="overview", progress=False)
    assert stats.frames == len(_frames(tmp_path / "o.mp4"))
    with pytest.raises(ValueError, match="unknown camera"):
        render(mcap, tmp_path / "x.mp4", camera="nope", progress=False)
    with pytest.raises(ValueError, match="even"):
        render(mcap, tmp_path / "x.mp4", width=321, progress=False)


@needs_egl
def test_video_writer_renders_a_live_run(tmp_path):
    from uuvtransport.config.schema import load_scenario
    from uuvtransport.model.scene import build_scene
    from uuvtransport.sim.loop import run
    from uuvtransport.viz.render import VideoWriter

    sc = load_scenario("single_lift")
    out = tmp_path / "live.mp4"
    with VideoWriter(build_scene(sc).model, out, 160, 120, fps=10) as video:
        run(sc, tmp_path / "run", duration=1.0, progress=False, on_tick=video.on_tick)
    # ticks end at t = 1.0 s: frames 0..10 are due (k / fps ≤ t)
    frames = _frames(out)
    assert len(frames) == video.frames == 11
    assert float(frames[-1].std()) > 3.0


def test_egl_missing_is_one_clear_line(monkeypatch):
    import mujoco

    from uuvtransport.viz import render as rmod

    def boom(*a, **k):
        raise RuntimeError("eglInitialize failed\nmore detail")

    monkeypatch.setattr(rmod, "_gl_context_class", lambda: None)
    monkeypatch.setattr(mujoco, "Renderer", boom)
    model = mujoco.MjModel.from_xml_string("<mujoco/>")
    with pytest.raises(rmod.RenderError) as err:
        rmod.make_renderer(model, 64, 64)
    msg = str(err.value)
    assert "\n" not in msg and "apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1" in msg
