"""The Γ = 1 surface of a superquadric obstacle (method.md eq. 12) as a mesh and as plotting grids.

Plain numpy (no numba: built once per obstacle, not per tick). The scene's collision meshes
(`model.scene`), the log's scene (`sim.recorder`), the plots, the replay and the planner's plotting
grids all draw this one surface. Each vertex lies on a ray from the centre at the distance where
Γ = 1, found by bisection on `_gamma`, the closed form of eq. 12 vectorised over the rays (the
per-point Γ of the hot path is `kernels.geometry.gamma`; `reference.geometry` is the oracle both are
held to).
"""

from __future__ import annotations

import numpy as np

__all__ = ["superquadric_grid", "superquadric_mesh"]


def _gamma(rel: np.ndarray, size: np.ndarray, expo: np.ndarray) -> np.ndarray:
    """Γ = |x/a|^(2α) + |y/b|^(2β) + |z/c|^(2γ) (eq. 12) at rel (..., 3) m -> (...,): > 1 outside,
    1 on the surface, < 1 inside (eq. 13). size (3,) semi-axes m, expo (3,) α, β, γ."""
    rel = np.asarray(rel, dtype=float)
    a, b, c = (float(v) for v in size)
    al, be, ga = (float(v) for v in expo)
    with np.errstate(divide="ignore", over="ignore"):
        return (
            np.abs(rel[..., 0] / a) ** (2 * al)
            + np.abs(rel[..., 1] / b) ** (2 * be)
            + np.abs(rel[..., 2] / c) ** (2 * ga)
        )


def _ray_radius(dirs: np.ndarray, size: np.ndarray, expo: np.ndarray) -> np.ndarray:
    """For unit directions dirs (n, 3): the distance r (n,) m with Γ(r · dir) = 1, by 60 bisections."""
    lo_r, hi_r = np.zeros(len(dirs)), np.full(len(dirs), 2.0 * max(size))
    for _ in range(60):
        mid = 0.5 * (lo_r + hi_r)
        inside = _gamma(dirs * mid[:, None], size, expo) < 1.0
        lo_r = np.where(inside, mid, lo_r)
        hi_r = np.where(inside, hi_r, mid)
    return 0.5 * (lo_r + hi_r)


def superquadric_grid(
    size: np.ndarray, exponents: np.ndarray, n_lat: int = 24, n_lon: int = 48
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The Γ = 1 surface centred at the origin as grids x, y, z (n_lat + 1, n_lon + 1) m, for
    plot_surface: latitude rows pole to pole, the first longitude repeated at the end to close it.
    Each point lies on a ray from the centre at the distance where Γ = 1 (as `superquadric_mesh`)."""
    lat = np.linspace(-np.pi / 2, np.pi / 2, n_lat + 1)
    lon = np.linspace(0, 2 * np.pi, n_lon + 1)
    la, lo = np.meshgrid(lat, lon, indexing="ij")
    dirs = np.stack([np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)], -1)
    dirs[0], dirs[-1] = (0.0, 0.0, -1.0), (0.0, 0.0, 1.0)
    pts = (
        dirs.reshape(-1, 3)
        * _ray_radius(dirs.reshape(-1, 3), np.asarray(size), np.asarray(exponents))[:, None]
    )
    x, y, z = pts.reshape(n_lat + 1, n_lon + 1, 3).transpose(2, 0, 1)
    return x, y, z


def superquadric_mesh(
    size: np.ndarray, exponents: np.ndarray, n_lat: int = 24, n_lon: int = 48
) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and faces of the surface Γ = 1 of eq. 12, centred at the origin.

    Each vertex lies on a ray from the centre at the distance where Γ = 1 (found by bisection), the
    same measure the planner uses for surface distance. MuJoCo collides with the mesh's convex hull,
    which is exact for the convex shapes (sphere, cylinder-like, box-like, and cone-like with γ ≥ 0.5)
    and conservative otherwise.

    Args:
        size: (3,) semi-axes a, b, c, m.
        exponents: (3,) α, β, γ.
        n_lat, n_lon: latitude bands and longitudes.

    Returns:
        verts (k, 3) in m and faces (f, 3) int.
    """
    size, exponents = np.asarray(size, dtype=float), np.asarray(exponents, dtype=float)
    lat = np.linspace(-np.pi / 2, np.pi / 2, n_lat + 1)[1:-1]
    lon = np.linspace(0, 2 * np.pi, n_lon, endpoint=False)
    la, lo = np.meshgrid(lat, lon, indexing="ij")
    dirs = np.stack([np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)], -1).reshape(-1, 3)
    dirs = np.vstack([dirs, [[0, 0, -1.0], [0, 0, 1.0]]])
    verts = dirs * _ray_radius(dirs, size, exponents)[:, None]
    faces = []
    for i in range(n_lat - 2):
        for j in range(n_lon):
            p0, p1 = i * n_lon + j, i * n_lon + (j + 1) % n_lon
            q0, q1 = p0 + n_lon, p1 + n_lon
            faces += [(p0, p1, q1), (p0, q1, q0)]
    south, north = len(dirs) - 2, len(dirs) - 1
    top = (n_lat - 2) * n_lon
    for j in range(n_lon):
        faces.append((south, (j + 1) % n_lon, j))
        faces.append((north, top + j, top + (j + 1) % n_lon))
    return verts, np.asarray(faces, dtype=int)
