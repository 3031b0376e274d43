"""Scene decoration shared by the log video and the live video: cameras and their distances, the
payload's trail, the planned path, the formation's marker, cables coloured by tension, faded
obstacles, the overview's inset; and the interpolation of logged poses."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from uuvtransport.model import names
from uuvtransport.viz.camera import MIN_DISTANCE_M, VIEWS, View
from uuvtransport.viz.style import GHOST_RGBA, PAYLOAD_RGBA, tension_colors

SLACK_N = 1e-6  # below this a cable carries no load (the sim's SLACK_TENSION_N, sim/live.py)
MAX_GEOM = 10000  # mujoco.Renderer's default scene size; the trail and path use a few hundred
TRAIL_POINTS = 300  # the trail and the planned path are thinned to about this many points
TRAIL_RGBA = PAYLOAD_RGBA / 255.0
PLANNED_RGBA = np.array([0.55, 0.6, 1.0, 0.7])
HALO_RGBA = np.array([1.0, 1.0, 0.6, 0.25])
GHOST_RGBA_F = GHOST_RGBA / 255.0  # the estimated formation (sensing on), beside the true one
OBSTACLE_ALPHA = 0.55  # the overview's obstacles, translucent so the formation shows through
INSET_FRACTION = 0.32  # the overview's side-view inset, as a fraction of the frame's width and height


def model_tension_scale(model: mujoco.MjModel) -> float:
    """`style.tension_scale` from the compiled model alone: the payload's net weight, N, is the weight of
    its two bodies less what their gravity compensation (the buoyancy) carries."""
    g = float(np.linalg.norm(model.opt.gravity))
    ids = [model.body(names.PAYLOAD_BODY).id, model.body(names.PAYLOAD_BUOYANCY_BODY).id]
    net = g * float(sum(model.body_mass[b] * (1.0 - model.body_gravcomp[b]) for b in ids))
    return max(4.0 * abs(net) / names.N_VEHICLES, 1.0)


def camera_id(model: mujoco.MjModel, camera: str) -> int | None:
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


def follow_distance(model: mujoco.MjModel, radius: float) -> float:
    """Camera distance, m, at which a sphere of `radius` m (plus a hull length) fills ~85 % of the view."""
    half = math.radians(float(model.vis.global_.fovy)) / 2
    return max(MIN_DISTANCE_M, (radius + 0.5) / math.tan(half) / 0.85)


def interp(t: np.ndarray, y: np.ndarray, tq: float) -> tuple[int, int, float]:
    """Indices i, j and weight w with y(tq) ≈ (1 - w) y[i] + w y[j] (held beyond the ends)."""
    j = int(np.searchsorted(t, tq, side="right"))
    if j <= 0:
        return 0, 0, 0.0
    if j >= len(t):
        return len(t) - 1, len(t) - 1, 0.0
    i = j - 1
    dt = t[j] - t[i]
    return i, j, float((tq - t[i]) / dt) if dt > 0 else 0.0


def nlerp(q0: np.ndarray, q1: np.ndarray, w: float) -> np.ndarray:
    """Normalised linear interpolation of quaternions (..., 4) on the short arc (close to slerp at 10 Hz)."""
    sign = np.where(np.sum(q0 * q1, axis=-1, keepdims=True) < 0, -1.0, 1.0)
    q = (1 - w) * q0 + w * sign * q1
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def thin(points: np.ndarray, n_max: int = TRAIL_POINTS) -> np.ndarray:
    """At most ~n_max points of a polyline (k, 3), evenly strided, the last point kept exactly."""
    k = len(points)
    if k <= n_max:
        return points
    stride = int(math.ceil(k / n_max))
    return np.vstack([points[:-1:stride], points[-1:]])


def add_polyline(scn: mujoco.MjvScene, points: np.ndarray, width_px: float, rgba: np.ndarray) -> None:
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


def fade(scn: mujoco.MjvScene, geoms: np.ndarray, alpha: float) -> None:
    """Make the scene's copies of these model geoms translucent (the model is left as it is).

    The overview fades the obstacles so that the formation and its trail behind one stay visible.
    """
    ids = set(np.asarray(geoms).tolist())
    for k in range(scn.ngeom):
        g = scn.geoms[k]
        if g.objtype == mujoco.mjtObj.mjOBJ_GEOM and g.objid in ids:
            g.rgba[3] = min(float(g.rgba[3]), alpha)


def add_sphere(scn: mujoco.MjvScene, centre: np.ndarray, radius: float, rgba: np.ndarray) -> None:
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


def decorate(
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
            add_polyline(scn, nodes[[i, j]], 2.0, GHOST_RGBA_F)
    d = view.distance if view is not None else 10.0
    if planned is not None and len(planned) > 1:
        add_polyline(scn, thin(planned), 2.0, PLANNED_RGBA)
    if len(trail) > 1:
        add_polyline(scn, thin(trail), 3.0, TRAIL_RGBA)
    if formation is not None and view is not None:
        c = formation.mean(axis=0)
        r = float(np.max(np.linalg.norm(formation - c, axis=1)))
        add_sphere(scn, c, max(1.3 * r, 0.02 * d), HALO_RGBA)


def color_cables(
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


def inset_size(width: int, height: int) -> tuple[int, int]:
    """(width, height) of the overview's inset, pixels: about a third of the frame, even."""
    return max(16, 2 * round(width * INSET_FRACTION / 2)), max(16, 2 * round(height * INSET_FRACTION / 2))


def inset_margin(height: int) -> int:
    return max(4, round(height / 60))


def paste_inset(rgb: np.ndarray, inset: np.ndarray) -> np.ndarray:
    """`rgb` with `inset` in its top-right corner, framed by a light 1-pixel border."""
    out = np.array(rgb, copy=True)
    h, w = inset.shape[:2]
    m = inset_margin(rgb.shape[0])
    x0, y0 = rgb.shape[1] - w - m, m
    out[y0 - 1 : y0 + h + 1, x0 - 1 : x0 + w + 1] = 220
    out[y0 : y0 + h, x0 : x0 + w] = inset
    return out
