"""The IFF planner's equations (method.md §5, eq. 14-27) and the formation scaler's free width (§6),
readable and slow: the test oracle of `uuvtransport.kernels.flow` and `kernels.scale`.

One point p (3,) m at a time, obstacles as arrays: centres c (K, 3) m, semi-axes size (K, 3) m,
exponents expo (K, 3), reactivities rho0, sigma0 (K,), reaction lengths lam (K,), velocities v (K, 3)
m/s. The decisions the paper leaves open are those of `guidance.iff` (its docstring says why): the
surface distance along the centre ray, ρ and σ floored at `floor` · ρ0, σ0, the powers |Γ|^(-1/ρ)
capped at 1 inside, and the fallback tangent where ∇Γ is vertical.
"""

from __future__ import annotations

import math

import numpy as np

from uuvtransport.reference import geometry

__all__ = [
    "sink",
    "normal_tangent",
    "reactivities",
    "modulation_matrices",
    "weights",
    "obstacle_velocity",
    "modulated_flow",
    "free_half_width",
]


def sink(p: np.ndarray, goal: np.ndarray, speed: float, arrival_radius: float = 0.0) -> np.ndarray:
    """u(p) = -C0 (p - p_g) / |p - p_g| (eq. 14), (3,) m/s; C0 falls linearly to 0 inside arrival_radius
    m (0: the paper's constant speed); zero at the goal."""
    d = np.asarray(p, dtype=float) - goal
    n = float(np.linalg.norm(d))
    if n == 0.0:
        return np.zeros(3)
    c0 = speed * min(1.0, n / arrival_radius) if arrival_radius > 0.0 else speed
    return -c0 * d / n


def normal_tangent(
    p: np.ndarray, c: np.ndarray, size: np.ndarray, expo: np.ndarray, goal: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals n̂_k = ∇Γ_k / |∇Γ_k| (eq. 20) and unit tangents t̂_k (eq. 21), each (K, 3).

    t_k = (∂Γ/∂y, -∂Γ/∂x, 0); where that vanishes (∇Γ vertical) t_k is the horizontal direction from
    the centre towards the goal (+x if the goal lies on the vertical axis), made orthogonal to n̂_k.
    """
    n = np.array([geometry.gradient(p - c[k], size[k], expo[k]) for k in range(len(c))]).reshape(-1, 3)
    n_hat = n / np.maximum(np.linalg.norm(n, axis=1), 1e-300)[:, None]
    t = np.stack([n[:, 1], -n[:, 0], np.zeros(len(n))], axis=1)
    t_hat = np.empty_like(t)
    for k in range(len(n)):
        if np.linalg.norm(t[k]) < 1e-9 * np.linalg.norm(n[k]):
            fb = np.array([goal[0] - c[k, 0], goal[1] - c[k, 1], 0.0])
            if np.linalg.norm(fb) < 1e-9:
                fb = np.array([1.0, 0.0, 0.0])
            t[k] = fb - (fb @ n_hat[k]) * n_hat[k]
        t_hat[k] = t[k] / max(float(np.linalg.norm(t[k])), 1e-300)
    return n_hat, t_hat


def reactivities(
    p: np.ndarray,
    c: np.ndarray,
    size: np.ndarray,
    expo: np.ndarray,
    rho0: np.ndarray,
    sigma0: np.ndarray,
    goal: np.ndarray,
    floor: float = 1e-2,
) -> tuple[np.ndarray, np.ndarray]:
    """ρ_k, σ_k (eq. 22-23), each (K,): ρ0 · exp(1 - 1 / (d(p, p_g) · d(p, surface k))), the distance
    along the centre ray, floored at floor · ρ0 (and the same for σ)."""
    dg = float(np.linalg.norm(np.asarray(p) - goal))
    ds = np.array([float(geometry.surface_distance(p - c[k], size[k], expo[k])) for k in range(len(c))])
    x = dg * ds
    with np.errstate(divide="ignore"):
        fac = np.where(x > 0.0, np.exp(1.0 - 1.0 / np.where(x > 0.0, x, 1.0)), 0.0)
    fac = np.maximum(fac, floor)
    return rho0 * fac, sigma0 * fac


def _power(gam: np.ndarray, r: np.ndarray) -> np.ndarray:
    """|Γ|^(-1/r), capped at 1 (inside an obstacle, where eq. 19 would reverse the normal)."""
    with np.errstate(divide="ignore", over="ignore"):
        return np.minimum(np.abs(gam) ** (-1.0 / r), 1.0)


def modulation_matrices(
    p: np.ndarray,
    c: np.ndarray,
    size: np.ndarray,
    expo: np.ndarray,
    rho0: np.ndarray,
    sigma0: np.ndarray,
    goal: np.ndarray,
    floor: float = 1e-2,
) -> np.ndarray:
    """H_k = I - n̂ n̂ᵀ |Γ_k|^(-1/ρ_k) + t̂ n̂ᵀ |Γ_k|^(-1/σ_k) (eq. 19 with unit n̂, t̂), (K, 3, 3)."""
    gam = np.array([float(geometry.gamma(p - c[k], size[k], expo[k])) for k in range(len(c))])
    n, t = normal_tangent(p, c, size, expo, goal)
    rho, sigma = reactivities(p, c, size, expo, rho0, sigma0, goal, floor)
    a, b = _power(gam, rho), _power(gam, sigma)
    return np.array(
        [np.eye(3) - a[k] * np.outer(n[k], n[k]) + b[k] * np.outer(t[k], n[k]) for k in range(len(c))]
    ).reshape(-1, 3, 3)


def weights(p: np.ndarray, c: np.ndarray, size: np.ndarray, expo: np.ndarray) -> np.ndarray:
    """ω_k (eq. 18), (K,): 1 for one obstacle, else Π_{i≠k} (Γ_i - 1) / ((Γ_i - 1) + (Γ_k - 1))
    normalised to sum 1, with Γ - 1 floored at 1e-12 (touching obstacles give no 0/0)."""
    gm1 = np.array([float(geometry.gamma(p - c[k], size[k], expo[k])) - 1.0 for k in range(len(c))])
    gm1 = np.maximum(gm1, 1e-12)
    if len(c) == 1:
        return np.ones(1)
    w = np.array(
        [np.prod([gm1[i] / (gm1[i] + gm1[k]) for i in range(len(c)) if i != k]) for k in range(len(c))]
    )
    return w / w.sum()


def obstacle_velocity(
    p: np.ndarray, c: np.ndarray, size: np.ndarray, expo: np.ndarray, lam: np.ndarray, v: np.ndarray
) -> np.ndarray:
    """v_obs = Σ_k ω_k exp(-(Γ_k - 1) / λ_k) v_k (eq. 27), (3,) m/s; Γ_k - 1 floored at 0."""
    gam = np.array([float(geometry.gamma(p - c[k], size[k], expo[k])) for k in range(len(c))])
    w = weights(p, c, size, expo)
    return (w * np.exp(-np.maximum(gam - 1.0, 0.0) / lam)) @ v


def modulated_flow(
    p: np.ndarray,
    c: np.ndarray,
    size: np.ndarray,
    expo: np.ndarray,
    rho0: np.ndarray,
    sigma0: np.ndarray,
    lam: np.ndarray,
    v: np.ndarray,
    goal: np.ndarray,
    speed: float,
    arrival_radius: float = 0.0,
    floor: float = 1e-2,
) -> np.ndarray:
    """ū = H̄ (u - v_obs) + v_obs with H̄ = Σ_k ω_k H_k (eq. 24, 26), (3,) m/s; u = the sink (eq. 14)."""
    p = np.asarray(p, dtype=float)
    u = sink(p, goal, speed, arrival_radius)
    if not len(c):
        return u
    h_bar = np.einsum(
        "k,kij->ij",
        weights(p, c, size, expo),
        modulation_matrices(p, c, size, expo, rho0, sigma0, goal, floor),
    )
    v_obs = obstacle_velocity(p, c, size, expo, lam, v)
    return h_bar @ (u - v_obs) + v_obs


def free_half_width(
    points: np.ndarray,
    ell: np.ndarray,
    dirs: np.ndarray,
    ray_t: np.ndarray,
    cap: float,
    c: np.ndarray,
    size: np.ndarray,
    expo: np.ndarray,
) -> float:
    """The formation scaler's free width (guidance.formation.FormationScaler), m (inf: no obstacle).

    From each lookahead point points[l] (signed distance ell[l] m along the heading), each ray
    points[l] + t · dirs[d] is sampled at t = ray_t (M,) m; its free distance is the last clear sample
    before the first one inside an obstacle (Γ ≤ 1), 0 if the first is blocked, `cap` if none is. A
    point inside an obstacle is not on the path: ahead of the waypoint (ell > 0) the lookahead stops
    there, behind it only that point drops out. The result is the smallest free distance over the
    points and rays (inf without obstacles or clear points; the kernel also answers inf where no
    obstacle comes within reach, where this gives `cap`).
    """
    if not len(c):
        return math.inf

    def blocked(q: np.ndarray) -> bool:
        return any(float(geometry.gamma(q - c[k], size[k], expo[k])) <= 1.0 for k in range(len(c)))

    best = math.inf
    for q, el in zip(points, ell, strict=True):
        if blocked(q):
            if el > 0.0:
                break
            continue
        for d in dirs:
            free = cap
            for m, t in enumerate(ray_t):
                if blocked(q + t * d):
                    free = ray_t[m - 1] if m else 0.0
                    break
            best = min(best, free)
    return best
