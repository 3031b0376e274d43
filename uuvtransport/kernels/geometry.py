"""Compiled (numba) superquadric geometry, the one production implementation: Γ (eq. 12), ∇Γ (eq. 20)
and the centre-ray surface distance, shared by the IFF flow (`flow.py`) and the free-width search
(`scale.py`).

The readable oracle is `uuvtransport.reference.geometry`; tests hold these to it. Powers are taken
as exp(w log max(|r|, tiny)) (no overflow or NaN for r = 0, IEEE semantics with `error_model="numpy"`),
so Γ of a far point may be inf, which every caller treats as "outside".
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["log_abs", "gamma", "gamma_grad", "ray_log_lambda", "field_gamma", "field_surface_distance"]


@njit(cache=True, error_model="numpy")
def log_abs(r: float, tiny: float) -> float:
    """log max(|r|, tiny): the exponent base of every |r_i|^(2e_i)."""
    return math.log(max(abs(r), tiny))


@njit(cache=True, error_model="numpy")
def gamma(
    x: float, y: float, z: float, c: np.ndarray, inv_size: np.ndarray, w: np.ndarray, tiny: float
) -> float:
    """Γ (eq. 12) at (x, y, z) m of the obstacle centred at c (3,) m with 1/size inv_size (3,) 1/m and
    w = 2e (3,): Σ_i |r_i|^(2e_i), r = (p - c) / size."""
    g = math.exp(w[0] * log_abs((x - c[0]) * inv_size[0], tiny))
    g += math.exp(w[1] * log_abs((y - c[1]) * inv_size[1], tiny))
    g += math.exp(w[2] * log_abs((z - c[2]) * inv_size[2], tiny))
    return g


@njit(cache=True, error_model="numpy")
def gamma_grad(
    p: np.ndarray,
    c: np.ndarray,
    inv_size: np.ndarray,
    w: np.ndarray,
    tiny: float,
    ar: np.ndarray,
    lar: np.ndarray,
    grad: np.ndarray,
) -> tuple[float, float, float]:
    """Γ (eq. 12) and ∇Γ (eq. 20) at p (3,) m of the obstacle centred at c (3,) m (inv_size, w as `gamma`).

    Writes |r_i| into ar (3,), log max(|r_i|, tiny) into lar (3,) and ∇Γ into grad (3,) 1/m:
    ∂Γ/∂x_i = 2e_i |r_i|^(2e_i - 1) sign(r_i) / size_i. Returns (Γ, Σ_i 2e_i |r_i|^(2e_i), |p - c|² m²):
    the second is u ∂Γ/∂u along the centre ray, which `ray_log_lambda` needs.
    """
    gam = 0.0
    s2 = 0.0
    relsq = 0.0
    for i in range(3):
        rel = p[i] - c[i]
        r = rel * inv_size[i]
        a = abs(r)
        ar[i] = a
        la = math.log(max(a, tiny))
        lar[i] = la
        b0 = math.exp((w[i] - 1.0) * la)  # |r_i|^(2e_i - 1)
        b1 = math.exp(w[i] * la)  # |r_i|^(2e_i)
        sg = 1.0 if r > 0.0 else (-1.0 if r < 0.0 else 0.0)
        grad[i] = w[i] * inv_size[i] * b0 * sg
        gam += b1
        s2 += w[i] * b1
        relsq += rel * rel
    return gam, s2, relsq


@njit(cache=True, error_model="numpy")
def ray_log_lambda(gam: float, s2: float, lar: np.ndarray, w: np.ndarray, iterations: int) -> float:
    """u = log λ* with Γ(c + λ* (p - c)) = 1, from `gamma_grad`'s Γ, Σ 2e_i |r_i|^(2e_i) and log|r_i|.

    Along the ray Γ(λ) = Σ λ^(2e_i) |r_i|^(2e_i); f(u) = log Γ(e^u) is convex and increasing in
    u = log λ, so Newton's method from u = 0 lands right of the root and then converges monotonically
    from the right, quadratically. The first step -log Γ · Γ / Σ 2e_i |r_i|^(2e_i) uses the terms at
    hand and is exact when all exponents are equal (λ* = Γ^(-1/2e)); each further step costs three
    exps. The hot path takes one more for unequal exponents: within 25 % of the surface λ* is then
    within ~2e-3 (tested), enough for eq. 22-23's exp(1 - 1/x); further out the error grows, where
    eq. 22-23 hardly depend on it.
    """
    u = -math.log(max(gam, 1e-300)) * gam / max(s2, 1e-300)
    for _ in range(iterations - 1):
        e0 = 0.0
        e1 = 0.0
        for i in range(3):
            ez = math.exp(min(w[i] * (u + lar[i]), 700.0))
            e0 += ez
            e1 += w[i] * ez
        u = u - math.log(e0) * e0 / e1
    return u


@njit(cache=True, error_model="numpy")
def field_gamma(
    points: np.ndarray, c: np.ndarray, inv_size: np.ndarray, w: np.ndarray, tiny: float
) -> np.ndarray:
    """Γ of every obstacle at every point: points (M, 3) m, centres c (K, 3) m, inv_size, w (K, 3)
    -> (M, K)."""
    out = np.empty((points.shape[0], c.shape[0]))
    for m in range(points.shape[0]):
        for k in range(c.shape[0]):
            out[m, k] = gamma(points[m, 0], points[m, 1], points[m, 2], c[k], inv_size[k], w[k], tiny)
    return out


@njit(cache=True, error_model="numpy")
def field_surface_distance(
    points: np.ndarray, c: np.ndarray, inv_size: np.ndarray, w: np.ndarray, tiny: float, iterations: int
) -> np.ndarray:
    """Signed centre-ray distance |p - c| (1 - λ*) from each point to each obstacle's Γ = 1 surface, m
    (negative inside; exact for spheres): points (M, 3), c (K, 3), inv_size, w (K, 3) -> (M, K);
    `iterations` Newton steps of `ray_log_lambda`."""
    out = np.empty((points.shape[0], c.shape[0]))
    ar, lar, grad = np.empty(3), np.empty(3), np.empty(3)
    for m in range(points.shape[0]):
        for k in range(c.shape[0]):
            gam, s2, relsq = gamma_grad(points[m], c[k], inv_size[k], w[k], tiny, ar, lar, grad)
            u = ray_log_lambda(gam, s2, lar, w[k], iterations)
            out[m, k] = math.sqrt(relsq) * (1.0 - math.exp(u))
    return out
