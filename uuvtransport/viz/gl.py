"""Off-screen OpenGL for the viewers: a `mujoco.Renderer` on EGL, and the error when there is none.

MuJoCo picks its OpenGL backend from MUJOCO_GL when `mujoco` is first imported: the entry points set
it before that (`uuvtransport/__init__.py`, `uuvtransport.cli`, `uuvtransport.env`: "egl" unless
the user chose another), so nothing here reaches into MuJoCo's own modules.
"""

from __future__ import annotations

import os

import mujoco

__all__ = ["EGL_PACKAGES", "MAX_PIXELS", "RenderError", "make_renderer"]

EGL_PACKAGES = "apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1"
MAX_PIXELS = 8192  # the largest width or height: 8192² RGB is 200 MB a frame (and past EGL's buffers)


class RenderError(RuntimeError):
    """Off-screen rendering is unavailable (no usable EGL) or the video cannot be written."""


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
