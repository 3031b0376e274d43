"""Camera framing for the renderer: free-camera views fitted to what must be seen, and pinhole projection.

Nothing here needs an OpenGL context: a view is MuJoCo's free camera (look-at point, distance,
azimuth, elevation), and `project` maps world points to pixels through the camera that
`mujoco.mjv_updateScene` computed, so a test can check framing without rendering.

Views (see `render.render`):
    follow: aimed at the formation's centroid from behind-above; its distance fitted to the
        formation's largest extent over the run.
    overview: fixed for the whole run, fitted to the payload's path, the planned (waypoint) path,
        the vehicles' paths and the obstacles (every logged position of moving ones).
    side: the formation alone, seen level from the side of its overall direction of travel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

__all__ = ["VIEWS", "View", "basis", "fit_distance", "fit_overview", "side_azimuth", "project"]

VIEWS = ("follow", "overview", "side")
FOLLOW_AZIMUTH_DEG = -135.0  # looking along the +x+y diagonal the shipped scenarios travel
FOLLOW_ELEVATION_DEG = -25.0
OVERVIEW_ELEVATION_DEG = -40.0
SIDE_ELEVATION_DEG = -8.0
MIN_DISTANCE_M = 3.0
# fraction of the half-frame the fitted points may fill (the rest is margin and room for overlays)
OVERVIEW_FILL = 0.82
SIDE_FILL = 0.75


@dataclass(frozen=True)
class View:
    """A free camera: look-at point (3,) m, distance m, azimuth and elevation deg (MuJoCo's convention)."""

    lookat: np.ndarray
    distance: float
    azimuth: float
    elevation: float

    def apply(self, cam: mujoco.MjvCamera) -> None:
        """Set `cam` to this view (as a free camera)."""
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = self.lookat
        cam.distance = self.distance
        cam.azimuth = self.azimuth
        cam.elevation = self.elevation


def basis(azimuth: float, elevation: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(forward, right, up) unit vectors of a free camera at azimuth/elevation, deg (MuJoCo's formula)."""
    a, e = math.radians(azimuth), math.radians(elevation)
    fwd = np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])
    right = np.array([math.sin(a), -math.cos(a), 0.0])
    up = np.cross(right, fwd)
    return fwd, right, up


def fit_distance(
    points: np.ndarray,
    lookat: np.ndarray,
    azimuth: float,
    elevation: float,
    fovy_deg: float,
    aspect: float,
    fill: float = 0.85,
) -> float:
    """The smallest distance, m, at which every point (n, 3) projects within `fill` of the half-frame.

    Pinhole model: a point at offset r from the look-at has camera coordinates (r·right, r·up) and
    depth distance + r·forward; it is inside when |x| ≤ fill·tan(fovx/2)·depth and likewise for y,
    which bounds the distance from below, point by point.

    Args:
        points: (n, 3) world points, m. lookat: (3,) m. azimuth, elevation: deg.
        fovy_deg: vertical field of view, deg. aspect: width / height.
    """
    fwd, right, up = basis(azimuth, elevation)
    r = np.asarray(points, float).reshape(-1, 3) - lookat
    ty = math.tan(math.radians(fovy_deg) / 2) * fill
    tx = ty * aspect
    z = r @ fwd
    need = np.maximum(np.abs(r @ right) / tx, np.abs(r @ up) / ty) - z
    return max(MIN_DISTANCE_M, float(need.max()) if len(need) else MIN_DISTANCE_M)


def fit_overview(points: np.ndarray, fovy_deg: float, aspect: float) -> View:
    """A fixed view that frames every point (n, 3), m: the azimuth (15° steps) that needs the least distance.

    The look-at is the centre of the points' bounding box; the elevation looks down at
    OVERVIEW_ELEVATION_DEG so that paths in the horizontal plane open up.
    """
    pts = np.asarray(points, float).reshape(-1, 3)
    centre = (pts.min(axis=0) + pts.max(axis=0)) / 2
    best: View | None = None
    for az in np.arange(-180.0, 180.0, 15.0):
        d = fit_distance(pts, centre, float(az), OVERVIEW_ELEVATION_DEG, fovy_deg, aspect, OVERVIEW_FILL)
        if best is None or d < best.distance - 1e-9:
            best = View(centre, d, float(az), OVERVIEW_ELEVATION_DEG)
    assert best is not None
    # centre the points' image: shift the look-at by the midpoint of their projected extents (in the
    # camera's plane at the look-at), then refit the distance; perspective makes it converge in a few
    fwd, right, up = basis(best.azimuth, best.elevation)
    for _ in range(3):
        r = pts - best.lookat
        depth = best.distance + r @ fwd
        x, y = (r @ right) / depth, (r @ up) / depth
        shift = best.distance * ((x.max() + x.min()) / 2 * right + (y.max() + y.min()) / 2 * up)
        c = best.lookat + shift
        d = fit_distance(pts, c, best.azimuth, best.elevation, fovy_deg, aspect, OVERVIEW_FILL)
        if d > best.distance + 1e-9:
            break
        best = View(c, d, best.azimuth, best.elevation)
    return best


def side_azimuth(direction: np.ndarray) -> float:
    """Azimuth, deg, of a camera looking at right angles to a horizontal travel `direction` (3,)."""
    dx, dy = float(direction[0]), float(direction[1])
    if math.hypot(dx, dy) < 1e-6:
        return 90.0
    # forward = travel direction turned by +90°: the formation moves left to right in the image
    return math.degrees(math.atan2(dy, dx)) + 90.0


def project(
    scn: mujoco.MjvScene, points: np.ndarray, width: int, height: int
) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates (n, 2) (column, row from the top-left) and depths (n,) m of world points (n, 3).

    Uses the OpenGL camera of a scene that `mujoco.mjv_updateScene` (or `Renderer.update_scene`)
    filled: the two eyes' cameras averaged, the frustum widened to the image's aspect ratio as
    MuJoCo's renderer does. A point is in the image when 0 ≤ column < width, 0 ≤ row < height and
    its depth is positive.
    """
    cam = mujoco.mjv_averageCamera(scn.camera[0], scn.camera[1])
    pos, fwd, up = np.array(cam.pos), np.array(cam.forward), np.array(cam.up)
    right = np.cross(fwd, up)
    r = np.asarray(points, float).reshape(-1, 3) - pos
    z = r @ fwd
    zs = np.where(np.abs(z) > 1e-12, z, 1e-12)
    x = (r @ right) * cam.frustum_near / zs
    y = (r @ up) * cam.frustum_near / zs
    top, bottom = cam.frustum_top, cam.frustum_bottom
    half = 0.5 * (top - bottom) * width / height
    col = (x - (cam.frustum_center - half)) / (2 * half) * width
    row = (top - y) / (top - bottom) * height
    return np.stack([col, row], axis=1), z
