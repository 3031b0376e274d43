"""The interfered fluid flow (IFF) path planner among static and moving superquadric obstacles (method.md §5).

Plain numpy: nothing here knows MuJoCo or MCAP.

The planner plans the payload node's waypoint p_v (the formation's reference
point). Obstacles are superquadrics (eq. 12); the sink flow towards the goal
(eq. 14) is modulated near each obstacle (eq. 18-24, moving obstacles eq.
26-27) and integrated in discrete steps (eq. 25).

Decisions this module makes (the paper leaves them open):

- Surface distance (used in eq. 22-23): the distance along the ray from the
  obstacle's centre through p to the Γ = 1 surface, signed (negative inside).
  Exact for spheres; for other shapes it is not the Euclidean distance but is
  zero exactly on the surface, positive outside and monotone along each ray.
- Inflation: each obstacle's sizes a, b, c grow by
  `formation_radius_m * min_scale + margin_m`. The radius is taken at the
  *smallest* scale s_min, not at s = 1: a passage that only the shrunk
  formation can pass must stay open to the planner; the formation scaler
  (formation.py) then shrinks the formation where the free width demands it.
  Inflating by the current s would make obstacle surfaces move as s changes
  and could swallow the waypoint when s grows.
- Step guard: the paper's flow is tangent at Γ = 1 in continuous time, but a
  discrete step can cut into an obstacle (and eq. 22-23 switch the modulation
  off in a thin layer next to the surface). `step` therefore (1) inside a
  guard shell of thickness `guard_shell_m` scales the flow's inward normal
  component (relative to the obstacle's velocity) by ds / shell, so it
  vanishes at the surface, and (2) as a last resort projects a point that
  still ends inside back out along the centre ray to just outside Γ = 1.
  If even that fails (overlapping obstacles), the waypoint does not move.
- Waiting law: progress is slowed by 1 / (1 + (lag / lag_ref)^2) where lag is
  |p_v - payload|, so the waypoint waits smoothly for a formation that falls
  behind; it stops (v_v = 0) within `goal_tolerance_m` of the goal.
- Reactivity floor and powers: eq. 22-23 send ρ, σ → 0 faster than log Γ → 0
  as the surface is approached, which would switch the modulation off in a
  layer ~0.1 / d(p, goal) m thick; ρ, σ are floored at `reactivity_floor` ×
  ρ0, σ0 so the flow is continuous and exactly tangent at Γ = 1. The powers
  |Γ|^(-1/ρ) are computed as exp(min(-log Γ / ρ, 0)): no overflow or NaN, and
  inside an obstacle they equal 1 (eq. 19 would reverse the normal there).
- Degenerate tangent: where ∇Γ is vertical, eq. 21 gives t = 0; the tangent
  is replaced by the horizontal direction from the obstacle's centre towards
  the goal, or +x if the goal lies on the obstacle's vertical axis.
  A goal exactly behind a symmetric obstacle needs no special case: the
  tangent term of eq. 19 (clockwise seen from above) breaks the symmetry.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Literal, Protocol

import numpy as np

from uuvtransport.kernels.flow import flow_kernel, step_kernel, warm_up

__all__ = [
    "PlanningError",
    "Static",
    "Linear",
    "Circular",
    "PiecewiseLinear",
    "Motion",
    "Obstacle",
    "ObstacleField",
    "PlannedPath",
    "Planner",
    "IFFPlanner",
    "wait_factor",
]

_TINY = 1e-150  # floor for |r| before log: keeps |r|^(2e-1) finite for 0 < e < 1/2
_FLIP_XY = np.array([1.0, -1.0])  # (n_y, n_x) -> (n_y, -n_x): eq. 21's tangent from the normal
_MINUS_PLUS = np.array([[-1.0], [1.0]])  # eq. 19's signs of the normal and the tangential term
_MINUS_PLUS_ROW = np.array([-1.0, 1.0])  # the same, along a last axis
_SUM_XYZ_XY = np.array([[1.0, 1.0], [1.0, 1.0], [1.0, 0.0]])  # (..., 3) @ it: the sums x+y+z and x+y
_ONES3 = np.ones(3)
# 0-d array constants for the hot path (a Python float argument costs a conversion per ufunc call)
_C_TINY, _C_1E_300, _C_1E_12, _C_1E_9 = np.array(_TINY), np.array(1e-300), np.array(1e-12), np.array(1e-9)
_C_ZERO, _C_ONE, _C_700 = np.array(0.0), np.array(1.0), np.array(700.0)


class PlanningError(ValueError):
    """The planner refuses: start or goal inside an obstacle, or invalid input."""


# ---------------------------------------------------------------------------
# Motions


@dataclass(frozen=True)
class Static:
    """An obstacle that does not move."""

    def position(self, center: np.ndarray, t: float) -> np.ndarray:
        """(3,) centre at time t, m; `center` is the centre at t = 0."""
        return np.asarray(center, dtype=float).copy()

    def velocity(self, center: np.ndarray, t: float) -> np.ndarray:
        """(3,) centre velocity, m/s."""
        return np.zeros(3)


@dataclass(frozen=True)
class Linear:
    """Constant velocity from the centre at t = 0.

    Attributes:
        velocity_m_s: (3,) m/s.
    """

    velocity_m_s: tuple[float, float, float]

    def position(self, center: np.ndarray, t: float) -> np.ndarray:
        """(3,) centre at time t, m."""
        return np.asarray(center, dtype=float) + np.asarray(self.velocity_m_s, dtype=float) * t

    def velocity(self, center: np.ndarray, t: float) -> np.ndarray:
        """(3,) centre velocity, m/s."""
        return np.asarray(self.velocity_m_s, dtype=float).copy()


@dataclass(frozen=True)
class Circular:
    """A horizontal circle about `orbit_center` (its z is ignored: the obstacle keeps its height).

    The radius and the phase at t = 0 follow from the obstacle's centre at t = 0.
    Paper 5.4: start (35, 36, 35), velocity (-0.5 sin 0.1t, 0.5 cos 0.1t, 0) is
    `Circular(orbit_center=(30, 36, 35), angular_rate_rad_s=0.1)` (radius 5 m).

    Attributes:
        orbit_center: (3,) m.
        angular_rate_rad_s: rad/s, positive counter-clockwise seen from above.
    """

    orbit_center: tuple[float, float, float]
    angular_rate_rad_s: float

    def _polar(self, center: np.ndarray) -> tuple[float, float]:
        d = np.asarray(center, dtype=float)[:2] - np.asarray(self.orbit_center, dtype=float)[:2]
        return float(np.hypot(d[0], d[1])), float(np.arctan2(d[1], d[0]))

    def position(self, center: np.ndarray, t: float) -> np.ndarray:
        """(3,) centre at time t, m."""
        r, ph = self._polar(center)
        a = ph + self.angular_rate_rad_s * t
        o = self.orbit_center
        return np.array([o[0] + r * math.cos(a), o[1] + r * math.sin(a), float(center[2])])

    def velocity(self, center: np.ndarray, t: float) -> np.ndarray:
        """(3,) centre velocity, m/s."""
        r, ph = self._polar(center)
        a = ph + self.angular_rate_rad_s * t
        w = self.angular_rate_rad_s
        return np.array([-r * w * math.sin(a), r * w * math.cos(a), 0.0])


@dataclass(frozen=True)
class PiecewiseLinear:
    """Straight segments through `points` at `times_s`; holds the first point before, the last after.

    The obstacle's `center` must equal this motion's position at t = 0.

    Attributes:
        times_s: (k,) strictly increasing, s.
        points: (k, 3) m.
    """

    times_s: tuple[float, ...]
    points: tuple[tuple[float, float, float], ...]

    def __post_init__(self) -> None:
        ts = np.asarray(self.times_s, dtype=float)
        pts = np.asarray(self.points, dtype=float)
        if ts.ndim != 1 or ts.size < 1 or pts.shape != (ts.size, 3):
            raise ValueError(
                f"PiecewiseLinear: times (k,) and points (k, 3) expected, got {ts.shape}, {pts.shape}"
            )
        if np.any(np.diff(ts) <= 0):
            raise ValueError("PiecewiseLinear: times_s must be strictly increasing")

    def position(self, center: np.ndarray, t: float) -> np.ndarray:
        """(3,) centre at time t, m (`center` unused: the points are absolute)."""
        ts = np.asarray(self.times_s, dtype=float)
        pts = np.asarray(self.points, dtype=float)
        return np.array([np.interp(t, ts, pts[:, i]) for i in range(3)])

    def velocity(self, center: np.ndarray, t: float) -> np.ndarray:
        """(3,) centre velocity, m/s (right-continuous; zero outside [t_0, t_k))."""
        ts = np.asarray(self.times_s, dtype=float)
        pts = np.asarray(self.points, dtype=float)
        if ts.size < 2 or t < ts[0] or t >= ts[-1]:
            return np.zeros(3)
        j = int(np.searchsorted(ts, t, side="right")) - 1
        return (pts[j + 1] - pts[j]) / (ts[j + 1] - ts[j])


Motion = Static | Linear | Circular | PiecewiseLinear


# ---------------------------------------------------------------------------
# Superquadric geometry, broadcast over leading axes


def _gamma_parts(rel: np.ndarray, size: np.ndarray, expo: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Γ (eq. 12) and the per-axis terms |r_i|^(2e_i), r = rel / size; shapes (...,) and (..., 3)."""
    ar = np.abs(rel / size)
    with np.errstate(divide="ignore", over="ignore"):
        terms = ar ** (2.0 * expo)
    return terms.sum(axis=-1), terms


def _gradient(rel: np.ndarray, size: np.ndarray, expo: np.ndarray) -> np.ndarray:
    """∇Γ (eq. 20), (..., 3): ∂Γ/∂x_i = 2 e_i |r_i|^(2e_i - 1) sign(r_i) / size_i."""
    r = rel / size
    ar = np.maximum(np.abs(r), _TINY)
    with np.errstate(over="ignore"):
        g = 2.0 * expo * ar ** (2.0 * expo - 1.0) * np.sign(r) / size
    return g


def _ray_log_lambda(lar: np.ndarray, w: np.ndarray, lg: np.ndarray, iterations: int = 4) -> np.ndarray:
    """log λ* with Γ(c + λ* rel) = 1, from lar = log|r_i| (..., 3), w = 2e (..., 3), lg = log Γ (...,).

    Along the ray c + λ rel, Γ(λ) = Σ λ^(2e_i) |r_i|^(2e_i); f(u) = log Γ(e^u) is
    convex and increasing in u = log λ. One Newton step from u = 0 lands to the
    right of the root (convexity), and Newton's method then converges
    monotonically from the right, quadratically near the root; it is exact in one
    step when all exponents are equal (e.g. a sphere).
    """
    w = np.broadcast_to(w, lar.shape)
    u = np.zeros(lg.shape)
    for _ in range(iterations):
        z = w * (u[..., None] + lar)
        zm = z.max(axis=-1, keepdims=True)
        ez = np.exp(z - zm)
        s = ez.sum(axis=-1)
        f = np.log(s) + zm[..., 0]
        fp = (ez * w).sum(axis=-1) / s
        u = u - f / fp
    return u


def _ray_surface(
    rel: np.ndarray, size: np.ndarray, expo: np.ndarray, iterations: int = 8
) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance along the ray from the centre to Γ = 1, and Γ; shapes (...,).

    Distance = |rel| (1 - λ*) with Γ(c + λ* rel) = 1 (see `_ray_log_lambda`):
    exact for spheres (|rel| - R); negative inside.
    """
    lar = np.log(np.maximum(np.abs(rel / size), _TINY))
    gam, _ = _gamma_parts(rel, size, expo)
    lg = np.log(np.maximum(gam, 1e-300))
    u = _ray_log_lambda(lar, 2.0 * np.asarray(expo, dtype=float), lg, iterations)
    dist = np.linalg.norm(rel, axis=-1) * (1.0 - np.exp(u))
    return dist, gam


# ---------------------------------------------------------------------------
# Obstacles


def _vec3(x: object, what: str) -> tuple[float, float, float]:
    a = np.asarray(x, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{what}: a finite 3-vector expected, got {x!r}")
    return (float(a[0]), float(a[1]), float(a[2]))


@dataclass(frozen=True)
class Obstacle:
    """A superquadric obstacle Γ(p) = |x/a|^(2α) + |y/b|^(2β) + |z/c|^(2γ) about its centre (eq. 12, 13).

    Attributes:
        name: a label used in messages.
        center: (3,) centre at t = 0, m.
        size: (3,) semi-axes a, b, c > 0, m.
        exponents: (3,) α, β, γ > 0 (sphere 1,1,1; cylinder γ > 1; cone-like 0 < γ < 1; box-like all > 1).
        rho0: ρ_k0 of eq. 22 (normal reactivity).
        sigma0: σ_k0 of eq. 23 (tangential reactivity).
        lam: λ_k of eq. 27, dimensionless (larger reacts to the obstacle's motion earlier).
        motion: how the centre moves.
    """

    name: str
    center: tuple[float, float, float]
    size: tuple[float, float, float]
    exponents: tuple[float, float, float] = (1.0, 1.0, 1.0)
    rho0: float = 1.0
    sigma0: float = 1.0
    lam: float = 1.0
    motion: Motion = field(default_factory=Static)

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _vec3(self.center, f"obstacle {self.name!r} center"))
        object.__setattr__(self, "size", _vec3(self.size, f"obstacle {self.name!r} size"))
        object.__setattr__(self, "exponents", _vec3(self.exponents, f"obstacle {self.name!r} exponents"))
        if min(self.size) <= 0 or min(self.exponents) <= 0:
            raise ValueError(f"obstacle {self.name!r}: sizes and exponents must be > 0")
        if self.rho0 <= 0 or self.sigma0 <= 0 or self.lam <= 0:
            raise ValueError(f"obstacle {self.name!r}: rho0, sigma0 and lam must be > 0")
        if isinstance(self.motion, PiecewiseLinear):
            p0 = self.motion.position(np.asarray(self.center), 0.0)
            if np.linalg.norm(p0 - np.asarray(self.center)) > 1e-9:
                raise ValueError(f"obstacle {self.name!r}: center must equal the piecewise motion at t = 0")

    @property
    def is_static(self) -> bool:
        """True for a `Static` motion."""
        return isinstance(self.motion, Static)

    def position(self, t: float) -> np.ndarray:
        """(3,) centre at time t, m."""
        return self.motion.position(np.asarray(self.center, dtype=float), t)

    def velocity(self, t: float) -> np.ndarray:
        """(3,) centre velocity at time t, m/s."""
        return self.motion.velocity(np.asarray(self.center, dtype=float), t)

    def _rel(self, p: np.ndarray, t: float) -> np.ndarray:
        return np.asarray(p, dtype=float) - self.position(t)

    def gamma(self, p: np.ndarray, t: float = 0.0) -> np.ndarray:
        """Γ (eq. 12) at p, (k, 3) or (3,) m -> (k,) or (): > 1 outside, 1 on the surface, < 1 inside."""
        g, _ = _gamma_parts(self._rel(p, t), np.asarray(self.size), np.asarray(self.exponents))
        return g

    def gradient(self, p: np.ndarray, t: float = 0.0) -> np.ndarray:
        """∇Γ = n_k (eq. 20) at p, (k, 3) or (3,) m -> same shape, 1/m."""
        return _gradient(self._rel(p, t), np.asarray(self.size), np.asarray(self.exponents))

    def surface_distance(self, p: np.ndarray, t: float = 0.0) -> np.ndarray:
        """Signed distance from p to the Γ = 1 surface along the ray from the centre, m.

        Exact for spheres (|p - c| - R); for other shapes the distance to where
        the centre ray crosses the surface (≥ the Euclidean distance outside a
        convex obstacle). Negative inside. p: (k, 3) or (3,) -> (k,) or ().
        """
        d, _ = _ray_surface(self._rel(p, t), np.asarray(self.size), np.asarray(self.exponents))
        return d

    def inflated(self, margin_m: float) -> Obstacle:
        """A copy with each semi-axis grown by `margin_m` (m); the name is kept."""
        a, b, c = (float(s) + float(margin_m) for s in self.size)
        return replace(self, size=(a, b, c))

    def surface_mesh(self, t: float = 0.0, n: int = 24) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Points of the Γ = 1 surface for plotting, each (n, 2n) m (parametric superquadric)."""
        eta = np.linspace(-np.pi / 2, np.pi / 2, n)[:, None]
        om = np.linspace(-np.pi, np.pi, 2 * n)[None, :]
        al, be, ga = self.exponents
        a, b, c = self.size

        def spow(v: np.ndarray, e: float) -> np.ndarray:
            return np.sign(v) * np.abs(v) ** e

        # x = a·(cos η)^(1/α)(cos ω)^(1/α) etc. (signed powers): Γ = cos²η cos²ω + cos²η sin²ω + sin²η = 1.
        ce, se, cw, sw = np.cos(eta), np.sin(eta), np.cos(om), np.sin(om)
        x = a * spow(ce, 1.0 / al) * spow(cw, 1.0 / al)
        y = b * spow(ce, 1.0 / be) * spow(sw, 1.0 / be)
        z = c * np.broadcast_to(spow(se, 1.0 / ga), x.shape)
        cx, cy, cz = self.position(t)
        return x + cx, y + cy, z + cz


def _ray_lambda(rel: np.ndarray, size: np.ndarray, expo: np.ndarray) -> np.ndarray:
    """λ* with Γ(c + λ* rel) = 1, (...,)."""
    d, _ = _ray_surface(rel, size, expo, iterations=12)
    nr = np.linalg.norm(rel, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(nr > 0, 1.0 - d / np.where(nr > 0, nr, 1.0), 0.0)


class ObstacleField:
    """Obstacles stacked into arrays, so that Γ, ∇Γ and distances are evaluated for all at once.

    Args:
        obstacles: the obstacles (already inflated if wanted).
    """

    def __init__(self, obstacles: list[Obstacle] | tuple[Obstacle, ...]) -> None:
        self.obstacles: tuple[Obstacle, ...] = tuple(obstacles)
        k = len(self.obstacles)
        self.names = [o.name for o in self.obstacles]
        self.size = np.array([o.size for o in self.obstacles], dtype=float).reshape(k, 3)
        self.expo = np.array([o.exponents for o in self.obstacles], dtype=float).reshape(k, 3)
        self.rho0 = np.array([o.rho0 for o in self.obstacles], dtype=float)
        self.sigma0 = np.array([o.sigma0 for o in self.obstacles], dtype=float)
        self.lam = np.array([o.lam for o in self.obstacles], dtype=float)
        self._c0 = np.array([o.center for o in self.obstacles], dtype=float).reshape(k, 3)
        self._lin_v = np.zeros((k, 3))
        # Circular motions as (index, orbit x, orbit y, radius, phase at t = 0, rate): the radius and phase
        # are computed once, exactly as `Circular._polar` does, so the centres are the same numbers.
        self._circ: list[tuple[int, float, float, float, float, float]] = []
        self._other: list[int] = []
        for i, o in enumerate(self.obstacles):
            m = o.motion
            if isinstance(m, Linear):
                self._lin_v[i] = m.velocity_m_s
            elif isinstance(m, Circular):
                r, ph = m._polar(np.asarray(o.center, dtype=float))
                ox, oy = float(m.orbit_center[0]), float(m.orbit_center[1])
                self._circ.append((i, ox, oy, r, ph, float(m.angular_rate_rad_s)))
            elif not isinstance(m, Static):
                self._other.append(i)
        self.any_moving = bool(np.any(self._lin_v != 0.0) or self._circ or self._other)
        # Precomputed for the hot path (IFFPlanner._terms).
        self._w = 2.0 * self.expo
        self._inv_size = 1.0 / self.size if k else self.size
        self._w_over_size = self._w * self._inv_size
        self._wm1 = self._w - 1.0
        # (2, K, 3): one exp gives both |r_i|^(2e_i - 1) (∇Γ's terms) and |r_i|^(2e_i) (Γ's).
        self._w_pair = np.stack([self._wm1, self._w])
        # (2, K): ρ0 and σ0 stacked, so both powers of eq. 19 come from one exp.
        self._rs0 = np.stack([self.rho0, self.sigma0])
        self._eq = np.all(self.expo == self.expo[:, :1], axis=1) if k else np.zeros(0, bool)
        self._neq = np.flatnonzero(~self._eq)
        self._w_neq = self._w[self._neq]
        self._w0 = self._w[:, 0].copy()
        self._has_lin = bool(np.any(self._lin_v != 0.0))
        self._inv_rs0_t = (1.0 / self._rs0).T.copy()  # (K, 2): 1 / ρ0, 1 / σ0
        self._all_neq = bool(k) and self._neq.size == k
        self._neg_inv_lam = -1.0 / self.lam  # (K,): eq. 27's -1 / λ
        # For `IFFPlanner.step`'s test whether a step can end inside an obstacle (see there): Γ ≥ 1 + 1e-7
        # wherever some |r_i| ≥ _thr (as |r_i|^(2e_i) ≥ _thr^(min 2e) = 1 + 1e-7), the smallest semi-axis,
        # and a bound on each centre's speed (inf for a motion it does not know).
        self._thr = (1.0 + 1e-7) ** (1.0 / self._w.min(axis=1)) if k else np.zeros(0)
        self._min_size = self.size.min(axis=1) if k else np.zeros(0)
        speed = np.zeros(k)
        for i, o in enumerate(self.obstacles):
            m = o.motion
            if isinstance(m, Linear):
                speed[i] = float(np.linalg.norm(self._lin_v[i]))
            elif isinstance(m, Circular):
                r, _ = m._polar(np.asarray(o.center, dtype=float))
                speed[i] = abs(r * float(m.angular_rate_rad_s))
            elif isinstance(m, PiecewiseLinear):
                ts, pts = np.asarray(m.times_s, dtype=float), np.asarray(m.points, dtype=float)
                if ts.size > 1:
                    speed[i] = float((np.linalg.norm(np.diff(pts, axis=0), axis=1) / np.diff(ts)).max())
            elif not isinstance(m, Static):
                speed[i] = math.inf
        self._speed_bound = speed

    def _at(
        self, p: np.ndarray, c: np.ndarray, gt: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """`evaluate`'s work at p (3,) for centres c (K, 3): rel (K, 3), Γ (K,), log Γ (floored, (K,)),
        ∇Γ (K, 3) and the centre-ray distance (K,). ∇Γ is written into `gt` (K, 3) when given.

        No errstate of its own: the callers hold one (entering it costs as much as several ufuncs).
        """
        k = c.shape[0]
        rel = p - c
        r = rel * self._inv_size
        lar = np.log(np.maximum(np.abs(r), _TINY))
        # One exp and one row sum serve several quantities (the hot path: each numpy call costs ~1 µs
        # at this size whatever it does): buf = |r_i|^(2e_i - 1), |r_i|^(2e_i), 2e_i |r_i|^(2e_i), rel_i².
        buf = np.empty((4, k, 3))
        np.exp(self._w_pair * lar, out=buf[:2])
        np.multiply(self._w, buf[1], out=buf[2])
        np.multiply(rel, rel, out=buf[3])
        s = buf[1:].sum(axis=2)  # (3, K): Γ, Σ 2e_i |r_i|^(2e_i), |rel|²
        gam = s[0]
        grad = np.multiply(self._w_over_size * buf[0], np.sign(r), out=gt)
        lg = np.log(np.maximum(gam, 1e-300))
        # Centre-ray distance (see _ray_log_lambda): the first Newton step from u = 0 uses the terms
        # already at hand and is exact for equal exponents (λ* = Γ^(-1/2e)); one more step for the
        # others leaves |Γ(ray point) - 1| at ~1e-3 (the hot path only feeds it to eq. 22-23, whose
        # exp(1 - 1/x) does not need more).
        u = -lg * gam / np.maximum(s[1], 1e-300)
        j = self._neq
        if j.size:
            wj, uj = self._w_neq, u[j]
            z = wj * (uj[:, None] + lar[j])
            np.minimum(z, 700.0, out=z)
            ez = np.exp(z)
            sm = ez.sum(axis=1)
            u[j] = uj - np.log(sm) * sm / (wj * ez).sum(axis=1)
        ds = np.sqrt(s[2]) * (1.0 - np.exp(u))
        return rel, gam, lg, grad, ds

    def evaluate(
        self, p: np.ndarray, t: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """At one point p (3,) m and time t s, for every obstacle: centres (K, 3), rel = p - c (K, 3),
        Γ (K,) (eq. 12), ∇Γ (K, 3) (eq. 20) and the centre-ray surface distance (K,) m."""
        c = self.centers(t)
        with np.errstate(all="ignore"):
            rel, gam, _, grad, ds = self._at(np.asarray(p, dtype=float), c)
        return c, rel, gam, grad, ds

    def __len__(self) -> int:
        return len(self.obstacles)

    def centers(self, t: float) -> np.ndarray:
        """(K, 3) centres at time t, m (static and linear vectorised; circular from cached polar
        coordinates, as `Circular.position`; others looped)."""
        c = self._c0 + self._lin_v * t if self._has_lin else self._c0.copy()
        for i, ox, oy, r, ph, w in self._circ:
            a = ph + w * t
            c[i, 0] = ox + r * math.cos(a)
            c[i, 1] = oy + r * math.sin(a)
        for i in self._other:
            c[i] = self.obstacles[i].position(t)
        return c

    def velocities(self, t: float) -> np.ndarray:
        """(K, 3) centre velocities at time t, m/s."""
        v = self._lin_v.copy()
        for i, _, _, r, ph, w in self._circ:
            a = ph + w * t
            v[i, 0] = -r * w * math.sin(a)
            v[i, 1] = r * w * math.cos(a)
        for i in self._other:
            v[i] = self.obstacles[i].velocity(t)
        return v

    def gamma(self, points: np.ndarray, t: float, idx: np.ndarray | None = None) -> np.ndarray:
        """Γ of every obstacle (or those in `idx`) at every point: points (M, 3) m -> (M, K or len(idx))."""
        c = self.centers(t)
        inv, w = self._inv_size, self._w
        if idx is not None:
            c, inv, w = c[idx], inv[idx], w[idx]
        r = (np.asarray(points, dtype=float)[:, None, :] - c[None]) * inv[None]
        with np.errstate(divide="ignore", over="ignore"):
            e = np.exp(w[None] * np.log(np.maximum(np.abs(r), _TINY)))
        return e[..., 0] + e[..., 1] + e[..., 2]

    def surface_distance(self, points: np.ndarray, t: float) -> np.ndarray:
        """Signed centre-ray surface distance, points (M, 3) m -> (M, K) m."""
        rel = np.asarray(points, dtype=float)[:, None, :] - self.centers(t)[None]
        d, _ = _ray_surface(rel, self.size, self.expo)
        return d


# ---------------------------------------------------------------------------
# The planner


@dataclass(frozen=True)
class PlannedPath:
    """A whole planned path.

    Attributes:
        times: (k,) s.
        points: (k, 3) waypoints p_v, m.
        velocities: (k, 3) waypoint velocities v_v, m/s (the last is zero when the goal was reached).
        status: "reached_goal", "refused" or "timeout".
        reason: a sentence saying why the path ended.
    """

    times: np.ndarray
    points: np.ndarray
    velocities: np.ndarray
    status: Literal["reached_goal", "refused", "timeout"]
    reason: str


class Planner(Protocol):
    """A waypoint planner stepped once per control tick."""

    def step(self, p_v: np.ndarray, t: float, dt: float, lag_m: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Advance waypoint p_v (3,) m from time t by dt s; return (p_v next (3,) m, v_v (3,) m/s)."""
        ...


def wait_factor(lag_m: float, lag_ref_m: float) -> float:
    """The waypoint's progress factor 1 / (1 + (lag / lag_ref)^2), in (0, 1]; 1 if lag_ref is inf or ≤ 0."""
    if not math.isfinite(lag_ref_m) or lag_ref_m <= 0.0:
        return 1.0
    q = float(lag_m) / lag_ref_m
    return 1.0 / (1.0 + q * q)


def _fallback_tangent(goal: np.ndarray, c: np.ndarray, grad: np.ndarray, gnf: np.ndarray) -> np.ndarray:
    """Tangents where eq. 21 gives t = 0 (∇Γ vertical): the horizontal direction from each centre
    c (k, 3) towards the goal (+x if the goal is on the axis), made orthogonal to n = grad / gnf."""
    fb = goal[None, :] - c
    fb[:, 2] = 0.0
    fb[np.linalg.norm(fb, axis=1) < 1e-9] = (1.0, 0.0, 0.0)
    nd = grad / gnf[:, None]
    return fb - (fb * nd).sum(axis=1)[:, None] * nd


class IFFPlanner:
    """Interfered fluid flow planner (Algorithm 1, eq. 14-27) with a guarded discrete step.

    Args:
        goal: (3,) goal p_g, m.
        obstacles: the real obstacles (not inflated).
        speed_m_s: C0 of eq. 14, m/s.
        goal_tolerance_m: the waypoint stops within this distance of the goal, m.
        formation_radius_m: the formation's horizontal radius about the payload node at scale 1, m.
        min_scale: s_min of the formation scaling; obstacles are inflated by radius · s_min.
        margin_m: extra clearance added to every semi-axis, m.
        lag_ref_m: lag at which the waypoint's progress is halved (waiting law), m; inf disables.
        guard_shell_m: thickness of the step guard's shell, m; None = 2 · C0 · 0.05 s, at least 0.05 m.
        arrival_radius_m: within this distance of the goal the sink speed falls linearly to zero
            (0 = the paper's constant-speed sink), m.
        reactivity_floor: ρ and σ of eq. 22-23 are kept ≥ this × ρ0 (σ0), so the modulation does not
            vanish next to a surface (see `_terms`).

    Raises:
        PlanningError: the goal lies inside an (inflated) obstacle at t = 0.
    """

    def __init__(
        self,
        goal: np.ndarray,
        obstacles: list[Obstacle] | tuple[Obstacle, ...] = (),
        speed_m_s: float = 1.0,
        goal_tolerance_m: float = 0.05,
        formation_radius_m: float = 0.0,
        min_scale: float = 1.0,
        margin_m: float = 0.0,
        lag_ref_m: float = 1.0,
        guard_shell_m: float | None = None,
        arrival_radius_m: float = 0.0,
        reactivity_floor: float = 1e-2,
    ) -> None:
        self.goal = np.asarray(_vec3(goal, "goal"), dtype=float)
        if speed_m_s <= 0 or goal_tolerance_m <= 0:
            raise ValueError("speed_m_s and goal_tolerance_m must be > 0")
        if not 0.0 < min_scale <= 1.0 or formation_radius_m < 0 or margin_m < 0:
            raise ValueError("need 0 < min_scale <= 1, formation_radius_m >= 0, margin_m >= 0")
        self.speed = float(speed_m_s)
        self.goal_tolerance_m = float(goal_tolerance_m)
        self.lag_ref_m = float(lag_ref_m)
        self.arrival_radius_m = float(arrival_radius_m)
        if not 0.0 < reactivity_floor <= 1.0:
            raise ValueError("reactivity_floor must lie in (0, 1]")
        self.reactivity_floor = float(reactivity_floor)
        self._c_floor = np.array(self.reactivity_floor)
        self.inflation_m = float(formation_radius_m * min_scale + margin_m)
        self.raw_obstacles: tuple[Obstacle, ...] = tuple(obstacles)
        self.obstacles: tuple[Obstacle, ...] = tuple(o.inflated(self.inflation_m) for o in obstacles)
        self.field = ObstacleField(self.obstacles)
        self.guard_shell_m = (
            float(guard_shell_m) if guard_shell_m is not None else max(0.05, 2.0 * self.speed * 0.05)
        )
        # `_flow_xyz` and `step` through the compiled kernels (`_flow_jit`, the same numbers); False: the
        # numpy code, the reference
        self.compiled = True
        if len(self.field):
            warm_up()
        self.check_goal(0.0)

    # -- refusals ---------------------------------------------------------

    def _inside(self, p: np.ndarray, t: float) -> list[int]:
        if not len(self.field):
            return []
        g = self.field.gamma(np.asarray(p, dtype=float)[None], t)[0]
        return [int(i) for i in np.flatnonzero(g <= 1.0)]

    def check_goal(self, t: float = 0.0) -> None:
        """Raise PlanningError if the goal lies inside an inflated obstacle at time t (s)."""
        bad = self._inside(self.goal, t)
        if bad:
            names = ", ".join(repr(self.obstacles[i].name) for i in bad)
            raise PlanningError(
                f"goal {self.goal.tolist()} lies inside obstacle {names} "
                f"(inflated by {self.inflation_m:.3g} m) at t = {t:g} s"
            )

    def check_start(self, p: np.ndarray, t: float = 0.0) -> None:
        """Raise PlanningError if p (3,) m lies inside an inflated obstacle at time t (s)."""
        bad = self._inside(p, t)
        if bad:
            names = ", ".join(repr(self.obstacles[i].name) for i in bad)
            raise PlanningError(
                f"start {np.asarray(p).tolist()} lies inside obstacle {names} "
                f"(inflated by {self.inflation_m:.3g} m) at t = {t:g} s"
            )

    # -- the flow ---------------------------------------------------------
    #
    # The hot path (`step`, once per control tick): K is ~12, so every numpy call costs about the same
    # whatever its size. The centres are computed once per evaluation and handed down, |p - p_g| once
    # per step, and one errstate is held around the whole evaluation (entering one costs as much as
    # several ufuncs); `_terms_at` and `_flow_at` hold none of their own.

    def _terms(self, p: np.ndarray, t: float) -> dict[str, np.ndarray]:
        """Per-obstacle quantities at p (3,), time t: everything eq. 18-27 need, (K,) or (K, 3)."""
        dp = p - self.goal
        with np.errstate(all="ignore"):
            q = self._terms_at(p, self.field.centers(t), math.sqrt(float(dp @ dp)))
        gt, sc = q["gt"], q["sc"]
        q["n_hat"] = gt[0] / q["gnf"][:, None]
        q["t_hat"] = gt[1] * sc[1][:, None]
        return q

    def _terms_at(self, p: np.ndarray, c: np.ndarray, dg: float) -> dict[str, np.ndarray]:
        """`_terms` for centres c (K, 3) and dg = |p - p_g|, less n̂ and t̂; the caller holds an errstate.

        n̂ and t̂ are left unnormalised (the hot path needs them only summed): gt[0] = ∇Γ and
        gt[1] = eq. 21's tangent (∂Γ/∂y, -∂Γ/∂x, 0) (or the fallback below), with
        n̂ = gt[0] / gnf and t̂ = gt[1] · sc[1]; sc[0] = -1 / gnf carries eq. 19's minus sign.
        """
        f = self.field
        k = len(f)
        gt = np.empty((2, k, 3))
        rel, gam, lg, grad, ds = f._at(p, c, gt[0])
        # eq. 21: t = (∂Γ/∂y, -∂Γ/∂x, 0), taken from ∇Γ (only its direction enters eq. 19).
        tan = gt[1]
        np.multiply(grad[:, 1::-1], _FLIP_XY, out=tan[:, :2])
        tan[:, 2] = 0.0
        sq = grad * grad
        nn = np.empty((2, k))
        np.add(sq[:, 0], sq[:, 1], out=nn[1])
        np.add(nn[1], sq[:, 2], out=nn[0])
        np.sqrt(nn, out=nn)  # |∇Γ|, |t|
        sc = np.empty((2, k))
        gnf = np.maximum(nn[0], 1e-300, out=sc[0])
        tn = nn[1] / gnf  # |t| of the unit normal's tangent
        degenerate = tn < 1e-9
        np.multiply(gnf, np.maximum(tn, 1e-300), out=sc[1])
        if np.count_nonzero(degenerate):
            # Vertical normal: t = 0. Use the horizontal direction from the centre towards the goal
            # (or +x if the goal is on the axis), made orthogonal to n: deterministic.
            fb = _fallback_tangent(self.goal, c[degenerate], grad[degenerate], gnf[degenerate])
            tan[degenerate] = fb
            sc[1][degenerate] = np.maximum(np.linalg.norm(fb, axis=1), 1e-300)
        gnf = gnf.copy()
        np.divide(_MINUS_PLUS, sc, out=sc)  # -1 / |∇Γ|, 1 / |t|
        # eq. 22-23: ρ, σ shrink as d(p, goal)·d(p, surface) falls below 1 m²; inside or at the goal → 0.
        x = dg * ds
        # Guarded |Γ|^(-1/ρ) = exp(-log Γ / ρ): the exponent is capped at 0 (exp(-inf) = 0 is fine),
        # so it neither overflows nor gives a NaN; outside (Γ > 1) it lies in [0, 1]. Inside, eq. 19
        # would reverse the normal component (and turn an outward flow inward); the cap makes it 1
        # there, the value on the surface, so the flow is continuous across Γ = 1.
        # x <= 0 (inside, at the goal) -> 0.
        # Floor: eq. 22 sends ρ → 0 faster than log Γ → 0 as the surface is approached, which would
        # switch the modulation off in a layer ~0.1 / d(p, goal) m thick next to the surface; with
        # ρ ≥ floor · ρ0 the flow stays continuous and exactly tangent at Γ = 1.
        fac = np.maximum(np.exp(1.0 - 1.0 / np.maximum(x, 1e-300)), self.reactivity_floor)
        rs = f._rs0 * fac  # (2, K): ρ, σ
        inv = np.exp(np.minimum(-lg / rs, 0.0))  # (2, K): |Γ|^(-1/ρ), |Γ|^(-1/σ)
        # eq. 18 weights, with Γ - 1 floored so that touching obstacles do not give 0/0.
        g1 = gam - 1.0
        gm1 = np.maximum(g1, 1e-12)
        if k == 1:
            w = np.ones(1)
        else:
            m = gm1[:, None] / (gm1[:, None] + gm1)  # m[i, k] = (Γ_i-1)/((Γ_i-1)+(Γ_k-1))
            m.flat[:: k + 1] = 1.0  # the diagonal
            w = m.prod(axis=0)
            w = w / w.sum()
        return {
            "c": c, "gamma": gam, "ds": ds, "gt": gt, "gnf": gnf, "sc": sc,
            "inv_p": inv[0], "inv_q": inv[1], "w": w, "rho": rs[0], "sigma": rs[1], "dg": np.array(dg),
            "inv": inv, "g1": g1,
        }  # fmt: skip

    def sink(self, p: np.ndarray) -> np.ndarray:
        """Initial flow u(p) = -C0 (p - p_g) / |p - p_g| (eq. 14), (3,) m/s; zero at the goal."""
        d = np.asarray(p, dtype=float) - self.goal
        return self._sink_at(d, float(np.linalg.norm(d)))

    def _sink_at(self, d: np.ndarray, n: float) -> np.ndarray:
        """`sink` for d = p - p_g (3,) and n = |d|."""
        if n <= 0.0:
            return np.zeros(3)
        speed = self.speed
        if self.arrival_radius_m > 0.0:
            speed *= min(1.0, n / self.arrival_radius_m)
        return -speed * d / n

    def _flow_from(self, p: np.ndarray, t: float) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        d = p - self.goal
        with np.errstate(all="ignore"):
            return self._flow_at(p, t, d, math.sqrt(float(d @ d)))

    def _flow_at(
        self, p: np.ndarray, t: float, d: np.ndarray, dg: float
    ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """ū at p (3,), time t, with d = p - p_g and dg = |d|, and what `step` needs; the caller holds an
        errstate.

        The returned dict holds "ds" (centre-ray distances, (K,)), "grad" (∇Γ, (K, 3)), "gnf" (|∇Γ|
        floored, (K,)), "ar" (|r_i| = |p - c|_i / size_i, (K, 3)) and "v_k" (the centre velocities (K, 3),
        only with moving obstacles); it is empty without obstacles.
        """
        ux, uy, uz = self._sink_xyz(d, dg)
        f = self.field
        k = len(f)
        if not k:
            return np.array([ux, uy, uz]), {}
        ubar, q = self._flow_xyz(p, t, dg, ux, uy, uz)
        return np.array(ubar), q

    def _sink_xyz(self, d: np.ndarray, n: float) -> tuple[float, float, float]:
        """`_sink_at` as three Python floats."""
        if n <= 0.0:
            return 0.0, 0.0, 0.0
        speed = self.speed
        if self.arrival_radius_m > 0.0:
            speed *= min(1.0, n / self.arrival_radius_m)
        dx, dy, dz = d.tolist()
        return -speed * dx / n, -speed * dy / n, -speed * dz / n

    def _flow_xyz(
        self, p: np.ndarray, t: float, dg: float, ux: float, uy: float, uz: float
    ) -> tuple[tuple[float, float, float], dict[str, np.ndarray]]:
        """ū (three floats) at p (3,), time t, for the sink u = (ux, uy, uz) and dg = |p - p_g|, with at
        least one obstacle; the caller holds an errstate.

        The same numbers as `_terms_at` and eq. 19, 24, 26-27 (up to rounding), fused for the hot path:
        every numpy call costs ~0.3-1 µs at K ~ 12 whatever its size, so quantities share buffers, one
        exp and one matrix product for all the row sums, and the constants are 0-d arrays (a Python
        float argument costs a conversion per call). In particular eq. 21's tangent
        t = (∂Γ/∂y, -∂Γ/∂x, 0) is linear in ∇Γ, so Σ_k c_k t_k is the same rotation of Σ_k c_k ∇Γ_k: no
        tangent array is built (the degenerate fallback of `_terms_at` is added separately).
        """
        f = self.field
        k = len(f)
        c = f.centers(t)
        if self.compiled:
            return self._flow_compiled(p, t, c, dg, ux, uy, uz)
        rel = p - c
        r = rel * f._inv_size
        ar = np.abs(r)
        lar = np.log(np.maximum(ar, _C_TINY))
        # buf = |r_i|^(2e_i - 1), |r_i|^(2e_i), 2e_i |r_i|^(2e_i), rel_i², (∂Γ/∂x_i)², ∇Γ (eq. 20)
        buf = np.empty((6, k, 3))
        e01 = buf[:2]
        np.multiply(f._w_pair, lar, out=e01)
        np.exp(e01, out=e01)
        grad = buf[5]
        np.multiply(f._w_over_size, buf[0], out=grad)
        np.multiply(grad, np.sign(r), out=grad)
        np.multiply(f._w, buf[1], out=buf[2])
        np.multiply(rel, rel, out=buf[3])
        np.multiply(grad, grad, out=buf[4])
        # Row sums over the axes, and over x, y only: [..., 0] = Γ, Σ 2e_i |r_i|^(2e_i), |rel|², |∇Γ|²;
        # [3, :, 1] = |t|² (eq. 21's tangent).
        sums = buf[1:5] @ _SUM_XYZ_XY  # (4, K, 2)
        gam = sums[0, :, 0]
        fl = np.maximum(sums[:2, :, 0], _C_1E_300)  # Γ, Σ 2e_i |r_i|^(2e_i), floored
        nlg = np.log(fl[0])
        np.negative(nlg, out=nlg)  # -log Γ (Γ floored)
        # Centre-ray distance, as `ObstacleField._at`: one Newton step from u = 0 (exact for equal
        # exponents), then one more for the others. It is taken for all obstacles (one call each instead
        # of gathering the few) and kept only for those with unequal exponents.
        u = nlg * gam / fl[1]
        if f._neq.size:
            z = f._w * (u[:, None] + lar)
            np.minimum(z, _C_700, out=z)
            ez = np.empty((2, k, 3))
            np.exp(z, out=ez[0])
            np.multiply(f._w, ez[0], out=ez[1])
            sm = ez @ _ONES3  # (2, K): Σ e^z, Σ 2e_i e^z
            un = u - np.log(sm[0]) * sm[0] / sm[1]
            u = un if f._all_neq else np.where(f._eq, u, un)
        sq = np.sqrt(sums[2:])  # [0, :, 0] = |rel|; [1] = |∇Γ|, |t| (K, 2)
        ds = sq[0, :, 0] * (_C_ONE - np.exp(u))
        nnf = np.maximum(sq[1], _C_1E_300)
        gnf = nnf[:, 0]
        tn = sq[1, :, 1] / gnf  # |t| of the unit normal's tangent
        degenerate = tn < _C_1E_9
        deg = np.count_nonzero(degenerate)
        sc = np.divide(_MINUS_PLUS_ROW, nnf)  # (K, 2): -1 / |∇Γ|, 1 / |t| (eq. 19's sign, n̂ and t̂)
        if deg:
            # Vertical normal: as `_terms_at`, the horizontal direction from the centre towards the goal
            # (or +x), made orthogonal to n.
            fb = _fallback_tangent(self.goal, c[degenerate], grad[degenerate], gnf[degenerate])
            sc[degenerate, 1] = 1.0 / np.maximum(np.linalg.norm(fb, axis=1), 1e-300)
        # eq. 22-23 with the floor, and the guarded powers |Γ|^(-1/ρ), |Γ|^(-1/σ): see `_terms_at`.
        x = np.maximum(dg * ds, _C_1E_300)
        np.reciprocal(x, out=x)
        np.subtract(_C_ONE, x, out=x)
        np.exp(x, out=x)
        fac = np.maximum(x, self._c_floor, out=x)
        inv = np.divide(nlg, fac)[:, None] * f._inv_rs0_t  # (K, 2)
        np.minimum(inv, _C_ZERO, out=inv)
        np.exp(inv, out=inv)
        # eq. 18 weights, Γ - 1 floored. The diagonal of m is left at (Γ_k-1)/(2(Γ_k-1)) = 1/2 exactly
        # (not 1): every product gains the same factor 1/2, which the normalisation removes.
        g1 = gam - _C_ONE
        if k == 1:
            w = np.ones(1)
        else:
            gm1 = np.maximum(g1, _C_1E_12)
            gc = gm1[:, None]
            w = (gc / (gc + gm1)).prod(axis=0)
            w /= w.sum()
        q = {"ds": ds, "grad": grad, "gnf": gnf, "ar": ar}
        if f.any_moving:
            # eq. 27: the obstacles' velocity, felt more as Γ → 1 (λ sets how early).
            v_k = f.velocities(t)
            a = np.maximum(g1, _C_ZERO)
            a *= f._neg_inv_lam
            np.exp(a, out=a)
            a *= w
            ox, oy, oz = (a @ v_k).tolist()
            q["v_k"] = v_k
            ux, uy, uz = ux - ox, uy - oy, uz - oz
        # eq. 19 applied to ur = u - v_obs, summed with eq. 24's weights:
        # H̄ ur = ur + Σ_k ω_k (-|Γ_k|^(-1/ρ_k) n̂_k + |Γ_k|^(-1/σ_k) t̂_k)(n̂_k · ur).
        inv *= sc
        b = grad @ np.array([ux, uy, uz])
        b *= w
        b /= gnf
        inv *= b[:, None]  # (K, 2) coefficients of ∇Γ_k and of t_k
        if deg:
            (nx, ny, nz), (tx, ty, _) = self._with_fallback(inv, grad, degenerate, fb)
        else:
            (nx, ny, nz), (tx, ty, _) = (inv.T @ grad).tolist()
        ubar = (ux + nx + ty, uy + ny - tx, uz + nz)
        if f.any_moving:
            ubar = (ubar[0] + ox, ubar[1] + oy, ubar[2] + oz)  # eq. 26
        return ubar, q

    def _flow_compiled(
        self, p: np.ndarray, t: float, c: np.ndarray, dg: float, ux: float, uy: float, uz: float
    ) -> tuple[tuple[float, float, float], dict[str, np.ndarray]]:
        """`_flow_xyz` by `_flow_jit.flow_kernel`, with the obstacles' centres c (K, 3) at t."""
        f = self.field
        k = c.shape[0]
        v_k = f.velocities(t) if f.any_moving else c
        ubar = np.empty(3)
        ds, gnf = np.empty(k), np.empty(k)
        grad, ar = np.empty((k, 3)), np.empty((k, 3))
        flow_kernel(
            np.ascontiguousarray(p, dtype=float),
            np.ascontiguousarray(c, dtype=float),
            np.ascontiguousarray(v_k, dtype=float),
            f.any_moving,
            f._inv_size,
            f._w,
            f._eq,
            f._inv_rs0_t,
            f._neg_inv_lam,
            self.goal,
            self.reactivity_floor,
            _TINY,
            dg,
            np.array([ux, uy, uz]),
            ubar,
            ds,
            grad,
            gnf,
            ar,
        )
        q = {"ds": ds, "grad": grad, "gnf": gnf, "ar": ar}
        if f.any_moving:
            q["v_k"] = v_k
        bx, by, bz = ubar.tolist()
        return (bx, by, bz), q

    @staticmethod
    def _with_fallback(
        cf: np.ndarray, grad: np.ndarray, degenerate: np.ndarray, fb: np.ndarray
    ) -> list[list[float]]:
        """`cf.T @ grad` (2, 3) for cf (K, 2), the degenerate obstacles' tangents fb put in pre-rotated."""
        extra = cf[degenerate, 1] @ fb  # Σ c_k t_k for the fallback tangents
        cf[degenerate, 1] = 0.0
        (nx, ny, nz), (tx, ty, tz) = (cf.T @ grad).tolist()
        ex, ey, ez = extra.tolist()
        # the caller adds (ty, -tx, 0): fold the fallback's (ex, ey, ez) into that rotation and nz
        return [[nx, ny, nz + ez], [tx - ey, ty + ex, tz]]

    def flow(self, p: np.ndarray, t: float = 0.0) -> np.ndarray:
        """The modulated flow ū at p (3,) m, time t s (eq. 24; eq. 26-27 with moving obstacles), (3,) m/s."""
        return self._flow_from(np.asarray(p, dtype=float), t)[0]

    def modulation_matrix(self, p: np.ndarray, t: float = 0.0) -> np.ndarray:
        """H̄ = Σ ω_k H_k (eq. 19, 24) at p (3,) m, time t s, (3, 3)."""
        p = np.asarray(p, dtype=float)
        if not len(self.field):
            return np.eye(3)
        q = self._terms(p, t)
        n, th, w = q["n_hat"], q["t_hat"], q["w"]
        hk = (
            np.eye(3)[None]
            - np.einsum("ki,kj->kij", n, n) * q["inv_p"][:, None, None]
            + np.einsum("ki,kj->kij", th, n) * q["inv_q"][:, None, None]
        )
        return np.einsum("k,kij->ij", w, hk)

    def weights(self, p: np.ndarray, t: float = 0.0) -> np.ndarray:
        """The normalised weights ω_k (eq. 18) at p (3,) m, (K,)."""
        if not len(self.field):
            return np.zeros(0)
        return self._terms(np.asarray(p, dtype=float), t)["w"]

    # -- the guarded step ---------------------------------------------------

    def _project_out(self, p: np.ndarray, t: float) -> np.ndarray | None:
        """Move p (3,) out of any obstacle it is inside at time t along the centre ray; None if it cannot.

        The caller holds an errstate (Γ of a far point may overflow to inf, which is harmless here).
        """
        f = self.field
        for _ in range(4):
            c = f.centers(t)
            rel = p - c
            gam = (np.abs(rel / f.size) ** f._w).sum(axis=1)  # Γ (eq. 12), as `_gamma_parts`
            inside = gam < 1.0 + 1e-9
            if not np.count_nonzero(inside):
                return p
            inside = np.flatnonzero(inside)
            k = int(inside[np.argmin(gam[inside])])
            if np.linalg.norm(rel[k]) <= 0.0:
                return None
            lam = float(_ray_lambda(rel[k], f.size[k], f.expo[k]))
            p = c[k] + rel[k] * lam * (1.0 + 1e-6) + 1e-9 * rel[k] / np.linalg.norm(rel[k])
        return None

    def step(self, p_v: np.ndarray, t: float, dt: float, lag_m: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """One guarded waypoint step (eq. 25): p_v(t + dt) = p_v(t) + w(lag) ū dt.

        Args:
            p_v: (3,) waypoint at time t, m.
            t: time, s (the obstacles' positions and velocities are taken at t).
            dt: step, s.
            lag_m: |p_v - payload|, m: the waypoint slows by `wait_factor(lag, lag_ref)`.

        Returns:
            (p_v at t + dt (3,) m, v_v (3,) m/s = the displacement / dt; zero at the goal).
        """
        p = np.asarray(p_v, dtype=float)
        if self.compiled and len(self.field):
            return self._step_compiled(p, t, dt, lag_m)
        d = p - self.goal
        dx, dy, dz = d.tolist()
        dg = math.sqrt(dx * dx + dy * dy + dz * dz)  # |p - p_g|, used throughout the step
        if dg <= self.goal_tolerance_m:
            return p.copy(), np.zeros(3)
        ux, uy, uz = self._sink_xyz(d, dg)
        f = self.field
        if not len(f):
            q: dict[str, np.ndarray] = {}
            ubar = (ux, uy, uz)
        else:
            with np.errstate(all="ignore"):
                ubar, q = self._flow_xyz(p, t, dg, ux, uy, uz)
        wf = wait_factor(lag_m, self.lag_ref_m)
        # The 3-vector arithmetic below is done on Python floats: cheaper than numpy calls at this size.
        vx, vy, vz = ubar[0] * wf, ubar[1] * wf, ubar[2] * wf
        if q:
            # Guard (1): inside the shell, scale the inward normal component (relative to each
            # obstacle's own velocity) by ds / shell, so it vanishes at the surface.
            ds = q["ds"]
            near = ds < self.guard_shell_m
            if np.count_nonzero(near):
                vk = q.get("v_k")
                grad, gnf = q["grad"], q["gnf"]
                for k in np.flatnonzero(near).tolist():
                    gk = float(gnf[k])
                    gx, gy, gz = grad[k].tolist()
                    nx, ny, nz = gx / gk, gy / gk, gz / gk  # n̂_k
                    if vk is not None:
                        ox, oy, oz = vk[k].tolist()
                        vn = nx * (vx - ox) + ny * (vy - oy) + nz * (vz - oz)
                    else:
                        vn = nx * vx + ny * vy + nz * vz
                    if vn < 0.0:
                        keep = max(0.0, float(ds[k])) / self.guard_shell_m
                        s = (1.0 - keep) * vn
                        vx, vy, vz = vx - s * nx, vy - s * ny, vz - s * nz
        # Do not step past the goal: land on it.
        sp = math.sqrt(vx * vx + vy * vy + vz * vz) * dt
        if sp > dg and sp > 0.0:
            r = dg / sp
            vx, vy, vz = vx * r, vy * r, vz * r
            sp = dg
        px, py, pz = p.tolist()
        p_next = np.array([px + vx * dt, py + vy * dt, pz + vz * dt])
        if q:
            # Guard (2): a step that still ends inside is projected back out along the centre ray.
            # Skipped where it provably is a no-op: obstacle k's Γ = 1 surface lies within the box
            # |x_i - c_i| < size_i, and outside the box by _thr in r units Γ ≥ 1 + 1e-7. If for every
            # obstacle some axis has |x_i - c_i| ≥ _thr · size_i plus the step's length plus how far
            # the centre can move in dt (plus 1e-6 m for rounding), p_next is outside every obstacle
            # at t + dt and `_project_out` would return it unchanged.
            slack = (q["ar"].max(axis=1) - f._thr) * f._min_size - f._speed_bound * dt
            if not float(slack.min()) > sp + 1e-6:
                with np.errstate(all="ignore"):
                    pn = self._project_out(p_next, t + dt)
                if pn is None:
                    return p.copy(), np.zeros(3)
                p_next = pn
        return p_next, (p_next - p) / dt

    def _step_compiled(
        self, p: np.ndarray, t: float, dt: float, lag_m: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """`step` through `_flow_jit.step_kernel` (the same operations), with at least one obstacle."""
        f = self.field
        c = f.centers(t)
        v_k = f.velocities(t) if f.any_moving else c
        p_next = np.empty(3)
        code = step_kernel(
            np.ascontiguousarray(p),
            np.ascontiguousarray(c, dtype=float),
            np.ascontiguousarray(v_k, dtype=float),
            f.any_moving,
            f._inv_size,
            f._w,
            f._eq,
            f._inv_rs0_t,
            f._neg_inv_lam,
            self.goal,
            self.reactivity_floor,
            _TINY,
            self.goal_tolerance_m,
            self.speed,
            self.arrival_radius_m,
            wait_factor(lag_m, self.lag_ref_m),
            self.guard_shell_m,
            dt,
            f._thr,
            f._min_size,
            f._speed_bound,
            p_next,
        )
        if code == 1:
            return p.copy(), np.zeros(3)
        if code == 2:
            with np.errstate(all="ignore"):
                pn = self._project_out(p_next, t + dt)
            if pn is None:
                return p.copy(), np.zeros(3)
            p_next = pn
        return p_next, (p_next - p) / dt

    # -- whole paths --------------------------------------------------------

    def plan(
        self,
        start: np.ndarray,
        t0: float = 0.0,
        dt: float = 0.05,
        max_time_s: float | None = None,
        stall_window_s: float = 20.0,
        raise_on_refusal: bool = False,
    ) -> PlannedPath:
        """Integrate eq. 25 from `start` (3,) m at time t0 s with step dt s, obstacles moving in time.

        A path ends "reached_goal" within the tolerance, "refused" when the start
        or goal is inside an obstacle or the waypoint stalls (moves less than
        0.05 · C0 · window over `stall_window_s`), "timeout" after `max_time_s`
        (default 3 |start - goal| / C0 + 60 s).

        Raises:
            PlanningError: on refusal, if `raise_on_refusal`.
        """
        p = np.asarray(_vec3(start, "start"), dtype=float)
        if max_time_s is None:
            max_time_s = 3.0 * float(np.linalg.norm(p - self.goal)) / self.speed + 60.0
        try:
            self.check_goal(t0)
            self.check_start(p, t0)
        except PlanningError as e:
            if raise_on_refusal:
                raise
            return PlannedPath(np.array([t0]), p[None].copy(), np.zeros((1, 3)), "refused", str(e))
        n_max = int(math.ceil(max_time_s / dt))
        times = [t0]
        pts = [p.copy()]
        vels: list[np.ndarray] = []
        win = max(1, int(round(stall_window_s / dt)))
        status: Literal["reached_goal", "refused", "timeout"] = "timeout"
        reason = f"the goal was not reached within {max_time_s:g} s"
        t = t0
        for i in range(n_max):
            if float(np.linalg.norm(p - self.goal)) <= self.goal_tolerance_m:
                status, reason = (
                    "reached_goal",
                    f"within {self.goal_tolerance_m:g} m of the goal at t = {t:g} s",
                )
                break
            p, v = self.step(p, t, dt)
            t = t0 + (i + 1) * dt
            vels.append(v)
            pts.append(p)
            times.append(t)
            if (
                len(pts) > win
                and float(np.linalg.norm(pts[-1] - pts[-1 - win])) < 0.05 * self.speed * stall_window_s
            ):
                near = self._nearest(p, t)
                status, reason = "refused", f"the waypoint stalled at {np.round(p, 3).tolist()}{near}"
                break
        else:
            if float(np.linalg.norm(p - self.goal)) <= self.goal_tolerance_m:
                status, reason = (
                    "reached_goal",
                    f"within {self.goal_tolerance_m:g} m of the goal at t = {t:g} s",
                )
        vels.append(np.zeros(3) if status == "reached_goal" else (vels[-1] if vels else np.zeros(3)))
        return PlannedPath(np.array(times), np.array(pts), np.array(vels), status, reason)

    def _nearest(self, p: np.ndarray, t: float) -> str:
        if not len(self.field):
            return ""
        d = self.field.surface_distance(p[None], t)[0]
        k = int(np.argmin(d))
        return f" next to obstacle {self.obstacles[k].name!r} (a local minimum of the flow)"
