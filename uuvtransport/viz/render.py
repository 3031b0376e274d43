"""Off-screen MuJoCo rendering (EGL) of a run's log, or of a live run, to an H.264 MP4.

Split by job (issue 24): `viz.gl` (the off-screen context), `viz.encoder` (the MP4), `viz.decor`
(scene decoration), `viz.logvideo` (`LogFrames`, `render`: a log to video) and `viz.live_video`
(`VideoWriter`: the live run's observer). This module keeps the old names for one release.
"""

from uuvtransport.viz.gl import EGL_PACKAGES, MAX_PIXELS, RenderError, make_renderer
from uuvtransport.viz.live_video import VideoWriter
from uuvtransport.viz.logvideo import LogFrames, RenderStats, overview_points, render

__all__ = [
    "EGL_PACKAGES",
    "LogFrames",
    "MAX_PIXELS",
    "RenderError",
    "RenderStats",
    "VideoWriter",
    "make_renderer",
    "overview_points",
    "render",
]
