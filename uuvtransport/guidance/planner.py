"""Guidance: the IFF planner and the formation scaler together, per control tick, from its parts.

Plain numpy: each tick's `Reference` (waypoint, desired edges, shape, scale) is made here for the
controller, from `GuidanceParts` (the formation's geometry, the obstacles, the planner's and the
scaler's parameters). The scenario's tables become these parts in one place, `sim/build.py`
(`guidance_parts`, `make_planner`, `plan_offline`); this room never reads a scenario.

The formation's size, for the planner: obstacles are inflated by the formation's radius at the
smallest scale plus `planner.margin_m` (planner.py explains why s_min). The radius is the hand
points' horizontal radius about the payload node: the hulls trail their hand points along the
direction of travel, so across it the formation is as wide as its hand points, and the margin
covers the hulls' own radius (0.08 m). The scaler (formation.py) uses the same radius, so a gap
the planner keeps open is one the shrunk formation fits through.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from uuvtransport.control.interface import Reference
from uuvtransport.fleet import HULL_RADIUS_M
from uuvtransport.guidance.formation import EDGES, FormationGeometry, FormationScaler
from uuvtransport.guidance.iff import IFFPlanner, Obstacle, ObstacleField, PiecewiseLinear, PlannedPath
from uuvtransport.kernels import Bound
from uuvtransport.kernels.guide import GuideArrays, GuideBuffers, guidance_tick

_WIDTH_PERIOD_S = 0.25  # s, how often the scaler re-measures the free width ahead

__all__ = ["GuidanceParts", "reach_down", "Guidance", "plan_offline"]


def reach_down(o: Obstacle, depth_m: float) -> Obstacle:
    """The obstacle stretched downwards by depth_m: its bottom lowered, its top kept.

    The planner and the scaler plan for the payload node, while the vehicles fly up to `depth_m`
    above it; an obstacle the node would pass under at less than that height would meet the
    vehicles. Stretching each obstacle down (centre lowered by depth/2, c grown by depth/2) keeps
    the node that much further below, and lets the scaler's rays at the node's height see it.
    """
    if depth_m <= 0:
        return o
    shift = np.array([0.0, 0.0, -0.5 * depth_m])
    motion = o.motion
    if isinstance(motion, PiecewiseLinear):
        motion = PiecewiseLinear(motion.times_s, tuple(tuple(np.asarray(p) + shift) for p in motion.points))
    a, b, c = o.size
    return Obstacle(
        name=o.name,
        center=tuple(np.asarray(o.center) + shift),
        size=(a, b, c + 0.5 * depth_m),
        exponents=o.exponents,
        rho0=o.rho0,
        sigma0=o.sigma0,
        lam=o.lam,
        motion=motion,
    )


@dataclass(frozen=True)
class GuidanceParts:
    """What guidance is made of (`sim.build.guidance_parts` makes it from a scenario).

    Attributes:
        geometry: the desired framework (formation.FormationGeometry).
        obstacles: the real (not inflated) obstacles, with their motion.
        start_m, goal_m: (3,) the payload node's start and goal, m.
        speed_m_s: the planner's cruise speed C0, m/s.
        goal_tolerance_m: within this of the goal the path has arrived, m.
        margin_m: the planner's and the scaler's clearance beyond the formation's radius, m.
        lag_ref_m: the waypoint waits for a payload lagging this far, m.
        scale_min: the smallest formation scale.
        scale_rate_max: the scale's largest rate, 1/s.
        control_rate_hz: the control ticks per second.
    """

    geometry: FormationGeometry
    obstacles: tuple[Obstacle, ...]
    start_m: tuple[float, float, float]
    goal_m: tuple[float, float, float]
    speed_m_s: float
    goal_tolerance_m: float
    margin_m: float
    lag_ref_m: float
    scale_min: float
    scale_rate_max: float
    control_rate_hz: float


class Guidance:
    """Per tick: the waypoint from the IFF planner and the desired shape from the scaler.

    The waypoint is integrated online (eq. 25) with the obstacles where they are at t, and
    waits for the payload (planner.lag_ref_m). The scale follows the free width ahead
    (formation.FormationScaler).

    Args:
        parts: the geometry, obstacles and parameters (`GuidanceParts`).

    Raises:
        planner.PlanningError: the start or the goal lies inside an (inflated) obstacle.
    """

    def __init__(self, parts: GuidanceParts) -> None:
        p = parts
        self.geometry = p.geometry
        obstacles = tuple(p.obstacles)
        # the vehicles ride above the node: at most the square's height at the smallest scale, plus a hull
        depth = self.geometry.height(p.scale_min) + HULL_RADIUS_M
        planning = tuple(reach_down(o, depth) for o in obstacles)
        self.planner = IFFPlanner(
            goal=np.asarray(p.goal_m, dtype=float),
            obstacles=planning,
            speed_m_s=p.speed_m_s,
            goal_tolerance_m=min(0.05, p.goal_tolerance_m),
            formation_radius_m=self.geometry.horizontal_radius(1.0),  # see the module docstring
            min_scale=p.scale_min,
            margin_m=p.margin_m,
            lag_ref_m=p.lag_ref_m,
        )
        self.planner.check_start(np.asarray(p.start_m, dtype=float), 0.0)
        self.scaler = FormationScaler(
            self.geometry,
            planning,
            margin_m=p.margin_m,
            s_min=p.scale_min,
            max_rate_per_s=p.scale_rate_max,
        )
        self.edges = EDGES.copy()
        self.obstacles = obstacles
        self._field = ObstacleField(obstacles)  # the real (not inflated) obstacles, for their states
        pf, sf = self.planner.field, self.scaler.field
        self._moving = pf.any_moving or sf.any_moving
        c0, s0 = pf.centers(0.0), sf.centers(0.0)
        # the kernel's view (kernels.guide): the waypoint's state, the planner's and the scaler's
        self.arrays = GuideArrays(
            waypoint=np.asarray(p.start_m, dtype=float).copy(),
            velocity=np.zeros(3),
            counter=np.zeros(1, dtype=np.int64),
            width_every=max(1, round(_WIDTH_PERIOD_S * p.control_rate_hz)),
            lag_ref=float(self.planner.lag_ref_m),
            field=pf.arrays,
            params=self.planner._params,
            centers=c0,
            velocities=pf.velocities(0.0) if pf.any_moving else c0.copy(),
            centers_next=c0.copy(),
            scaler_state=self.scaler.state_vector,
            scaler=self.scaler.consts,
            search=self.scaler._search,
            scaler_centers=s0,
            framework=self.scaler.buffers,
        )
        self.buffers = GuideBuffers(np.empty(3), np.empty(3), np.empty(9), np.empty(9), np.empty((5, 3)),
                                    np.empty(1))  # fmt: skip
        self._kernel = Bound(guidance_tick)  # bound at the first call (the compiled tick runs it itself)

    @property
    def p(self) -> np.ndarray:
        """(3,) the waypoint for the next tick, m (a copy)."""
        return self.arrays.waypoint.copy()

    @property
    def v(self) -> np.ndarray:
        """(3,) the waypoint's velocity over the last tick, m/s (a copy)."""
        return self.arrays.velocity.copy()

    def prepare(self, t: float, dt: float) -> None:
        """Put the moving obstacles where they are at t (and t + dt) into the kernel's arrays (nothing
        to do where every obstacle is static)."""
        if not self._moving:
            return
        a, pf, sf = self.arrays, self.planner.field, self.scaler.field
        if pf.any_moving:
            a.centers[:] = pf.centers(t)
            a.velocities[:] = pf.velocities(t)
            a.centers_next[:] = pf.centers(t + dt)
        if sf.any_moving:
            a.scaler_centers[:] = sf.centers(t)

    def __call__(self, t: float, dt: float, payload: np.ndarray) -> Reference:
        """The reference at time t; advances the waypoint to t + dt (`kernels.guide.guidance_tick`).

        Args:
            t: time, s.
            dt: control tick, s.
            payload: (3,) measured payload node, m (the waypoint waits for it).
        """
        self.prepare(t, dt)
        b = self.buffers
        self._kernel(self.arrays, float(dt), np.ascontiguousarray(payload, dtype=float), b)
        return Reference(
            waypoint=b.waypoint.copy(),
            waypoint_vel=b.waypoint_vel.copy(),
            edges=self.edges,
            d=b.d.copy(),
            d_dot=b.d_dot.copy(),
            shape=b.shape.copy(),
            scale=float(b.scale[0]),
        )

    def obstacle_centers(self, t: float) -> np.ndarray:
        """(k, 3) centres of the obstacles at time t, m."""
        if not self.obstacles:
            return np.zeros((0, 3))
        return self._field.centers(t)

    def obstacle_state(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(k, 3) centres, m, and velocities, m/s, of the obstacles at time t."""
        if not self.obstacles:
            return np.zeros((0, 3)), np.zeros((0, 3))
        return self.obstacle_centers(t), self._field.velocities(t)


def plan_offline(
    parts: GuidanceParts, max_time_s: float, dt: float | None = None
) -> tuple[PlannedPath, np.ndarray, np.ndarray]:
    """The whole planned path, as the run's guidance would make it for a formation that keeps up.

    Steps the same `Guidance` the loop uses, with the payload on its waypoint (no lag), at the
    control tick (`sim.build.plan_offline` does it for a scenario).

    Args:
        parts: the guidance's parts.
        max_time_s: give up after this long, s.
        dt: step, s (default: the control tick).

    Returns:
        The path (status "reached_goal" or "timeout"), the scale per point (k,) and the desired
        shape per point (k, 5, 3), m relative to the payload node.
    """
    g = Guidance(parts)
    dt = dt if dt is not None else 1.0 / parts.control_rate_hz
    n = int(math.ceil(max_time_s / dt))
    times, pts, vels, scales, shapes = [], [], [], [], []
    goal = np.asarray(parts.goal_m, dtype=float)
    status: Literal["reached_goal", "refused", "timeout"] = "timeout"
    reason = f"the goal was not reached within {n * dt:g} s"
    for k in range(n + 1):
        t = k * dt
        ref = g(t, dt, g.p)
        times.append(t)
        pts.append(ref.waypoint)
        vels.append(ref.waypoint_vel)
        scales.append(ref.scale)
        shapes.append(ref.shape)
        if float(np.linalg.norm(ref.waypoint - goal)) <= parts.goal_tolerance_m:
            status, reason = (
                "reached_goal",
                f"within {parts.goal_tolerance_m} m of the goal at t = {t:.1f} s",
            )
            break
    path = PlannedPath(np.array(times), np.array(pts), np.array(vels), status, reason)
    return path, np.array(scales), np.array(shapes)
