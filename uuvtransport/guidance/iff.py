"""The interfered fluid flow (IFF) path planner among static and moving superquadric obstacles (method.md §5).

Plain numpy and the numba kernels: nothing here knows MuJoCo or MCAP. The flow and the guarded
step run as `kernels.flow` (the one production implementation; Γ, ∇Γ and the centre-ray distance
from `kernels.geometry`); `reference.guidance` and `reference.geometry` state the same equations
readably, and the tests hold the kernels to them.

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

from uuvtransport.errors import PlanningError
from uuvtransport.kernels import Bound
from uuvtransport.kernels import geometry as _geometry
from uuvtransport.kernels.flow import (
    ObstacleArrays,
    PlannerParams,
    flow_kernel,
    flow_terms,
    waypoint_step,
)
from uuvtransport.kernels.flow import wait_factor as _wait_factor
from uuvtransport.kernels.surface import superquadric_grid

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
    "WaypointStepper",
    "Planner",
    "IFFPlanner",
    "wait_factor",
]

_TINY = 1e-150  # floor for |r| before log: keeps |r|^(2e-1) finite for 0 < e < 1/2
_RAY_ITERATIONS = 12  # Newton steps of the centre-ray distance outside the hot path (converged)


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

    def _kernel_view(self, p: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """p as (k, 3) points and this obstacle as the kernels take a field of one: centre (1, 3) m,
        1/size (1, 3) 1/m, w = 2e (1, 3)."""
        pts = np.ascontiguousarray(np.atleast_2d(np.asarray(p, dtype=float)))
        inv = 1.0 / np.asarray(self.size, dtype=float)[None]
        w = 2.0 * np.asarray(self.exponents, dtype=float)[None]
        return pts, np.ascontiguousarray(self.position(t)[None]), inv, w

    def gamma(self, p: np.ndarray, t: float = 0.0) -> np.ndarray:
        """Γ (eq. 12) at p, (k, 3) or (3,) m -> (k,) or (): > 1 outside, 1 on the surface, < 1 inside
        (`kernels.geometry.field_gamma`, the planner's own; `reference.geometry.gamma` is its oracle)."""
        pts, c, inv, w = self._kernel_view(p, t)
        g = _geometry.field_gamma(pts, c, inv, w, _TINY)[:, 0]
        return g if np.ndim(p) == 2 else g[0]

    def gradient(self, p: np.ndarray, t: float = 0.0) -> np.ndarray:
        """∇Γ = n_k (eq. 20) at p, (k, 3) or (3,) m -> same shape, 1/m (`kernels.geometry.gamma_grad`;
        `reference.geometry.gradient` is its oracle)."""
        pts, c, inv, w = self._kernel_view(p, t)
        out = np.empty_like(pts)
        ar, lar = np.empty(3), np.empty(3)
        for m in range(len(pts)):
            _geometry.gamma_grad(pts[m], c[0], inv[0], w[0], _TINY, ar, lar, out[m])
        return out if np.ndim(p) == 2 else out[0]

    def surface_distance(self, p: np.ndarray, t: float = 0.0) -> np.ndarray:
        """Signed distance from p to the Γ = 1 surface along the ray from the centre, m.

        Exact for spheres (|p - c| - R); for other shapes the distance to where
        the centre ray crosses the surface (≥ the Euclidean distance outside a
        convex obstacle). Negative inside. p: (k, 3) or (3,) -> (k,) or ()
        (`kernels.geometry.field_surface_distance`; `reference.geometry.surface_distance` is its oracle).
        """
        pts, c, inv, w = self._kernel_view(p, t)
        d = _geometry.field_surface_distance(pts, c, inv, w, _TINY, _RAY_ITERATIONS)[:, 0]
        return d if np.ndim(p) == 2 else d[0]

    def inflated(self, margin_m: float) -> Obstacle:
        """A copy with each semi-axis grown by `margin_m` (m); the name is kept."""
        a, b, c = (float(s) + float(margin_m) for s in self.size)
        return replace(self, size=(a, b, c))

    def surface_mesh(self, t: float = 0.0, n: int = 24) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Points of the Γ = 1 surface at time t for plotting: grids x, y, z (n, 2n) m
        (`kernels.surface.superquadric_grid`, the scene's mesh vertices)."""
        x, y, z = superquadric_grid(np.asarray(self.size), np.asarray(self.exponents), n - 1, 2 * n - 1)
        cx, cy, cz = self.position(t)
        return x + cx, y + cy, z + cz


class ObstacleField:
    """Obstacles stacked into arrays (`arrays`: the kernels' view), their centres and velocities in time.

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
        # A bound on each centre's speed, m/s (guard (2)'s no-op test; inf for a motion it does not know).
        speed = np.zeros(k)
        for i, o in enumerate(self.obstacles):
            m = o.motion
            if isinstance(m, Linear):
                self._lin_v[i] = m.velocity_m_s
                speed[i] = float(np.linalg.norm(self._lin_v[i]))
            elif isinstance(m, Circular):
                r, ph = m._polar(np.asarray(o.center, dtype=float))
                ox, oy = float(m.orbit_center[0]), float(m.orbit_center[1])
                self._circ.append((i, ox, oy, r, ph, float(m.angular_rate_rad_s)))
                speed[i] = abs(r * float(m.angular_rate_rad_s))
            elif not isinstance(m, Static):
                self._other.append(i)
                speed[i] = math.inf
                if isinstance(m, PiecewiseLinear):
                    ts, pts = np.asarray(m.times_s, dtype=float), np.asarray(m.points, dtype=float)
                    speed[i] = 0.0
                    if ts.size > 1:
                        speed[i] = float((np.linalg.norm(np.diff(pts, axis=0), axis=1) / np.diff(ts)).max())
        self.any_moving = bool(np.any(self._lin_v != 0.0) or self._circ or self._other)
        self._has_lin = bool(np.any(self._lin_v != 0.0))
        w = 2.0 * self.expo
        # The kernels' view. Guard (2)'s no-op test: Γ ≥ 1 + 1e-7 wherever some |r_i| ≥ thr (as
        # |r_i|^(2e_i) ≥ thr^(min 2e) = 1 + 1e-7), the smallest semi-axis and the speed bound.
        self.arrays = ObstacleArrays(
            inv_size=1.0 / self.size if k else self.size.copy(),
            w=w,
            eq=np.all(self.expo == self.expo[:, :1], axis=1) if k else np.zeros(0, bool),
            inv_rs0=(1.0 / np.stack([self.rho0, self.sigma0])).T.copy(),
            neg_inv_lam=-1.0 / self.lam,
            thr=(1.0 + 1e-7) ** (1.0 / w.min(axis=1)) if k else np.zeros(0),
            min_size=self.size.min(axis=1) if k else np.zeros(0),
            speed_bound=speed,
            moving=self.any_moving,
        )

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

    def gamma(self, points: np.ndarray, t: float) -> np.ndarray:
        """Γ (eq. 12) of every obstacle at every point: points (M, 3) m -> (M, K)."""
        pts = np.ascontiguousarray(points, dtype=float).reshape(-1, 3)
        return _geometry.field_gamma(pts, self.centers(t), self.arrays.inv_size, self.arrays.w, _TINY)

    def surface_distance(self, points: np.ndarray, t: float) -> np.ndarray:
        """Signed centre-ray surface distance, points (M, 3) m -> (M, K) m."""
        pts = np.ascontiguousarray(points, dtype=float).reshape(-1, 3)
        a = self.arrays
        return _geometry.field_surface_distance(pts, self.centers(t), a.inv_size, a.w, _TINY, _RAY_ITERATIONS)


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


class WaypointStepper(Protocol):
    """A waypoint planner stepped once per control tick (`IFFPlanner`); the tick-level planner that
    makes a `Reference` is `control.interface.Planner`."""

    def step(self, p_v: np.ndarray, t: float, dt: float, lag_m: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Advance waypoint p_v (3,) m from time t by dt s; return (p_v next (3,) m, v_v (3,) m/s)."""
        ...


# the stepper's name until issue 24 (`control.interface.Planner` is the tick-level protocol): one release
Planner = WaypointStepper


def sink(p: np.ndarray, goal: np.ndarray, speed: float, arrival_radius: float = 0.0) -> np.ndarray:
    """u(p) = -C0 (p - p_g) / |p - p_g| (eq. 14), (3,) m/s; C0 falls linearly to 0 inside arrival_radius
    m (0: the paper's constant speed); zero at the goal (`reference.guidance.sink` is its oracle)."""
    d = np.asarray(p, dtype=float) - goal
    n = float(np.linalg.norm(d))
    if n == 0.0:
        return np.zeros(3)
    c0 = speed * min(1.0, n / arrival_radius) if arrival_radius > 0.0 else speed
    return -c0 * d / n


def wait_factor(lag_m: float, lag_ref_m: float) -> float:
    """The waypoint's progress factor 1 / (1 + (lag / lag_ref)^2), in (0, 1]; 1 if lag_ref is inf or ≤ 0
    (`kernels.flow.wait_factor`)."""
    return float(_wait_factor(float(lag_m), float(lag_ref_m)))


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
            vanish next to a surface (the module docstring).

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
        self.inflation_m = float(formation_radius_m * min_scale + margin_m)
        self.raw_obstacles: tuple[Obstacle, ...] = tuple(obstacles)
        self.obstacles: tuple[Obstacle, ...] = tuple(o.inflated(self.inflation_m) for o in obstacles)
        self.field = ObstacleField(self.obstacles)
        self.guard_shell_m = (
            float(guard_shell_m) if guard_shell_m is not None else max(0.05, 2.0 * self.speed * 0.05)
        )
        self._params = PlannerParams(
            goal=self.goal,
            speed=self.speed,
            arrival_radius=self.arrival_radius_m,
            goal_tol=self.goal_tolerance_m,
            floor=self.reactivity_floor,
            shell=self.guard_shell_m,
            tiny=_TINY,
        )
        # The kernels' entry points, bound to their argument types at their first call (no per-call
        # typing; nothing loaded where the compiled tick steps the waypoint instead)
        self._waypoint_step = Bound(waypoint_step)
        self._wait = Bound(_wait_factor)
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

    def sink(self, p: np.ndarray) -> np.ndarray:
        """Initial flow u(p) = -C0 (p - p_g) / |p - p_g| (eq. 14), (3,) m/s; zero at the goal."""
        return sink(np.asarray(p, dtype=float), self.goal, self.speed, self.arrival_radius_m)

    def flow(self, p: np.ndarray, t: float = 0.0) -> np.ndarray:
        """The modulated flow ū at p (3,) m, time t s (eq. 24; eq. 26-27 with moving obstacles), (3,) m/s
        (`kernels.flow.flow_kernel`)."""
        p = np.ascontiguousarray(p, dtype=float)
        f = self.field
        out = flow_terms(len(f))
        c = f.centers(t)
        flow_kernel(p, c, f.velocities(t), f.arrays, self._params, float(np.linalg.norm(p - self.goal)),
                    self.sink(p), out)  # fmt: skip
        return out.ubar

    # -- the guarded step ---------------------------------------------------

    def step(self, p_v: np.ndarray, t: float, dt: float, lag_m: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """One guarded waypoint step (eq. 25): p_v(t + dt) = p_v(t) + w(lag) ū dt
        (`kernels.flow.step_kernel`, then guard (2) `project_out_kernel` where needed).

        Args:
            p_v: (3,) waypoint at time t, m.
            t: time, s (the obstacles' positions and velocities are taken at t).
            dt: step, s.
            lag_m: |p_v - payload|, m: the waypoint slows by `wait_factor(lag, lag_ref)`.

        Returns:
            (p_v at t + dt (3,) m, v_v (3,) m/s = the displacement / dt; zero at the goal).
        """
        p = np.ascontiguousarray(p_v, dtype=float)
        f = self.field
        c = f.centers(t)
        v_k = f.velocities(t) if f.any_moving else c
        c_next = f.centers(t + dt) if f.any_moving else c  # a static field's centres at t + dt are c's
        p_next, v = np.empty(3), np.empty(3)
        wf = self._wait(float(lag_m), self.lag_ref_m)
        self._waypoint_step(p, c, v_k, c_next, f.arrays, self._params, wf, float(dt), p_next, v)
        return p_next, v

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
