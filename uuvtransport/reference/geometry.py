"""Superquadric geometry (method.md eq. 12-13, 20) and the rigidity matrix (eq. 11), readable and
slow: the test oracle of `uuvtransport.kernels.geometry` and `guidance.formation` (the surface mesh
the scene, the plots and the replay draw is production's, `kernels.surface`).

Plain numpy, broadcast over leading axes; rel = p - c is the point relative to the obstacle's centre.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "rigidity_matrix",
    "gamma",
    "gradient",
    "ray_lambda",
    "surface_distance",
]


def gamma(rel: np.ndarray, size: np.ndarray, expo: np.ndarray) -> np.ndarray:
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


def gradient(rel: np.ndarray, size: np.ndarray, expo: np.ndarray) -> np.ndarray:
    """∇Γ = n_k (eq. 20) at rel (..., 3) m -> (..., 3) 1/m:
    ∂Γ/∂x_i = 2e_i |r_i|^(2e_i - 1) sign(r_i) / size_i (0 where r_i = 0)."""
    r = np.asarray(rel, dtype=float) / size
    e = np.asarray(expo, dtype=float)
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        g = 2.0 * e * np.abs(r) ** (2.0 * e - 1.0) * np.sign(r) / size
    return np.where(r == 0.0, 0.0, g)


def ray_lambda(rel: np.ndarray, size: np.ndarray, expo: np.ndarray) -> np.ndarray:
    """λ* > 0 with Γ(c + λ* rel) = 1, (...,): where the ray from the centre through p crosses the surface.

    Γ(c + λ rel) = Σ_i λ^(2e_i) |r_i|^(2e_i) grows strictly with λ: found by bisection on log λ in
    [-60, 60] (64 halvings: to 7e-18 in log λ, below double precision in λ).
    """
    rel = np.asarray(rel, dtype=float)
    lo = np.full(rel.shape[:-1], -60.0)
    hi = np.full(rel.shape[:-1], 60.0)
    for _ in range(64):
        mid = 0.5 * (lo + hi)
        inside = gamma(np.exp(mid)[..., None] * rel, size, expo) < 1.0
        lo = np.where(inside, mid, lo)
        hi = np.where(inside, hi, mid)
    return np.exp(0.5 * (lo + hi))


def surface_distance(rel: np.ndarray, size: np.ndarray, expo: np.ndarray) -> np.ndarray:
    """Signed distance along the ray from the centre to the Γ = 1 surface, |rel| (1 - λ*), m (...,).

    The planner's measure of d(p, obstacle surface) in eq. 22-23 (the paper leaves it open): exact for
    spheres (|rel| - R); for other shapes the distance to where the centre ray crosses the surface,
    zero on it, positive outside, negative inside, monotone along each ray.
    """
    rel = np.asarray(rel, dtype=float)
    return np.linalg.norm(rel, axis=-1) * (1.0 - ray_lambda(rel, size, expo))


def rigidity_matrix(p: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """R(p) of eq. 11: (m, 3n), row k = (i, j) holds (p_i - p_j)ᵀ at node i and -(p_i - p_j)ᵀ at node j."""
    n, m = p.shape[0], edges.shape[0]
    R = np.zeros((m, 3 * n))
    for k, (i, j) in enumerate(edges):
        R[k, 3 * i : 3 * i + 3] = p[i] - p[j]
        R[k, 3 * j : 3 * j + 3] = p[j] - p[i]
    return R
