"""Guidance: the IFF planner and the formation scaler together, per control tick, from a scenario.

Plain numpy: this is where the scenario's tables become the planner's obstacles and the
formation's geometry, and where each tick's `Reference` (waypoint, desired edges, shape, scale)
is made for the controller.

The formation's size, for the planner: obstacles are inflated by the formation's radius at the
smallest scale plus `planner.margin_m` (planner.py explains why s_min). The radius is the hand
points' horizontal radius about the payload node: the hulls trail their hand points along the
direction of travel, so across it the formation is as wide as its hand points, and the margin
covers the hulls' own radius (0.08 m). The scaler (formation.py) uses the same radius, so a gap
the planner keeps open is one the shrunk formation fits through.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from uuvtransport.config.schema import ObstacleConfig, Scenario
from uuvtransport.control.interface import Reference
from uuvtransport.fleet import DOUBLE_HOOK_HALF_SPACING_M, HULL_RADIUS_M
from uuvtransport.guidance.formation import EDGES, FormationGeometry, FormationScaler
from uuvtransport.guidance.iff import (
    Circular,
    IFFPlanner,
    Linear,
    Obstacle,
    ObstacleField,
    PiecewiseLinear,
    PlannedPath,
    Static,
)
from uuvtransport.kernels import Bound
from uuvtransport.kernels.guide import GuideArrays, GuideBuffers, guidance_tick

_WIDTH_PERIOD_S = 0.25  # s, how often the scaler re-measures the free width ahead

__all__ = [
    "planner_obstacle",
    "reach_down",
    "formation_geometry",
    "formation_radius",
    "Guidance",
    "plan_offline",
]


def planner_obstacle(o: ObstacleConfig) -> Obstacle:
    """The planner's obstacle for a scenario's [[obstacles]] entry."""
    if o.motion == "linear":
        motion: Static | Linear | Circular | PiecewiseLinear = Linear(o.velocity_m_s)
    elif o.motion == "circular":
        motion = Circular(o.orbit_center_m, o.angular_rate_rad_s)
    elif o.motion == "path":
        motion = PiecewiseLinear(o.path_times_s, o.path_points_m)
    else:
        motion = Static()
    assert o.exponents is not None and o.rho0 is not None and o.sigma0 is not None  # filled by config
    assert o.reaction_lambda is not None
    return Obstacle(
        name=o.name,
        center=o.center_m,
        size=o.size_m,
        exponents=o.exponents,
        rho0=o.rho0,
        sigma0=o.sigma0,
        lam=o.reaction_lambda,
        motion=motion,
    )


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


def formation_geometry(sc: Scenario) -> FormationGeometry:
    """The desired framework from the scenario's formation, cable and payload tables."""
    h = DOUBLE_HOOK_HALF_SPACING_M if sc.payload.variant == "double" else 0.0
    return FormationGeometry(
        side_m=sc.formation.side_m,
        cable_length_m=sc.cable.length_m,
        variant="double" if sc.payload.variant == "double" else "single",  # the config allows only these
        hook_half_spacing_m=h,
        min_scale=min(sc.formation.scale_min, 1.0),
    )


def formation_radius(sc: Scenario, geometry: FormationGeometry | None = None) -> float:
    """Horizontal radius of the formation about the payload node at scale 1, m (see module docstring)."""
    g = geometry or formation_geometry(sc)
    return g.horizontal_radius(1.0)


class Guidance:
    """Per tick: the waypoint from the IFF planner and the desired shape from the scaler.

    The waypoint is integrated online (eq. 25) with the obstacles where they are at t, and
    waits for the payload (planner.lag_ref_m). The scale follows the free width ahead
    (formation.FormationScaler).

    Args:
        sc: the scenario.

    Raises:
        planner.PlanningError: the start or the goal lies inside an (inflated) obstacle.
    """

    def __init__(self, sc: Scenario) -> None:
        self.geometry = formation_geometry(sc)
        obstacles = tuple(planner_obstacle(o) for o in sc.obstacles)
        # the vehicles ride above the node: at most the square's height at the smallest scale, plus a hull
        depth = self.geometry.height(sc.formation.scale_min) + HULL_RADIUS_M
        planning = tuple(reach_down(o, depth) for o in obstacles)
        p = sc.planner
        self.planner = IFFPlanner(
            goal=np.asarray(p.goal_m, dtype=float),
            obstacles=planning,
            speed_m_s=p.speed_m_s,
            goal_tolerance_m=min(0.05, p.goal_tolerance_m),
            formation_radius_m=formation_radius(sc, self.geometry),
            min_scale=sc.formation.scale_min,
            margin_m=p.margin_m,
            lag_ref_m=p.lag_ref_m,
        )
        self.planner.check_start(np.asarray(p.start_m, dtype=float), 0.0)
        self.scaler = FormationScaler(
            self.geometry,
            planning,
            margin_m=p.margin_m,
            s_min=sc.formation.scale_min,
            max_rate_per_s=sc.formation.scale_rate_max,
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
            width_every=max(1, round(_WIDTH_PERIOD_S * sc.sim.control_rate_hz)),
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
    sc: Scenario, dt: float | None = None, max_time_s: float | None = None
) -> tuple[PlannedPath, np.ndarray, np.ndarray]:
    """The whole planned path, as the run's guidance would make it for a formation that keeps up.

    Steps the same `Guidance` the loop uses, with the payload on its waypoint (no lag), at the
    scenario's control tick.

    Args:
        sc: the scenario.
        dt: step, s (default: the control tick).
        max_time_s: give up after this long (default: the scenario's duration).

    Returns:
        The path (status "reached_goal" or "timeout"), the scale per point (k,) and the desired
        shape per point (k, 5, 3), m relative to the payload node.
    """
    g = Guidance(sc)
    dt = dt if dt is not None else 1.0 / sc.sim.control_rate_hz
    n = int(math.ceil((max_time_s if max_time_s is not None else sc.duration_s) / dt))
    times, pts, vels, scales, shapes = [], [], [], [], []
    goal = np.asarray(sc.planner.goal_m, dtype=float)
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
        if float(np.linalg.norm(ref.waypoint - goal)) <= sc.planner.goal_tolerance_m:
            status, reason = (
                "reached_goal",
                f"within {sc.planner.goal_tolerance_m} m of the goal at t = {t:.1f} s",
            )
            break
    path = PlannedPath(np.array(times), np.array(pts), np.array(vels), status, reason)
    return path, np.array(scales), np.array(shapes)
