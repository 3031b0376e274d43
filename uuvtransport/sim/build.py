"""Turn a Scenario into the parts of a simulation: controller, planner, obstacles' motion, start state.

The one place where the scenario's tables become the parts `Simulation` is given or builds: the
controllers' design model and gains, the guidance's geometry, obstacles and parameters
(`guidance_parts`; guidance/ itself never reads a scenario), the start state and its statics.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from uuvtransport.config.schema import (
    CONTROLLER_KINDS,
    CONTROLLER_KINDS_RENAMED,
    ObstacleConfig,
    Scenario,
    trimmed_masses,
)
from uuvtransport.control.interface import (
    N_VEHICLES,
    BaselinePD,
    Controller,
    VehicleDesign,
)
from uuvtransport.fleet import (
    DOUBLE_HOOK_HALF_SPACING_M,
    GRAVITY_M_S2,
    PAYLOAD_BUOYANCY_HEIGHT_M,
    PAYLOAD_HOOK_HEIGHT_M,
    PAYLOAD_VOLUME_M3,
)
from uuvtransport.guidance import planner as _guidance
from uuvtransport.guidance.formation import FormationGeometry
from uuvtransport.guidance.iff import (
    Circular,
    Linear,
    Obstacle,
    ObstacleField,
    PiecewiseLinear,
    PlannedPath,
    Static,
)
from uuvtransport.guidance.planner import Guidance, GuidanceParts
from uuvtransport.model.scene import CHILD_MASS, InitialState
from uuvtransport.sim.statics import Hanging, solve_hanging

__all__ = [
    "vehicle_design",
    "actuator_limits",
    "make_controller",
    "planner_obstacle",
    "formation_geometry",
    "formation_radius",
    "guidance_parts",
    "make_planner",
    "plan_offline",
    "obstacle_field",
    "initial_state",
    "hanging_problem",
]


def vehicle_design(sc: Scenario) -> VehicleDesign:
    """The controllers' design model from the scenario's [vehicle] table."""
    v = sc.vehicle
    d = v.design_damping
    return VehicleDesign(
        mass_kg=v.design_mass_kg,
        inertia_pitch_kgm2=v.design_inertia_pitch_kgm2,
        inertia_yaw_kgm2=v.design_inertia_yaw_kgm2,
        damping=((d[0], 0.0, 0.0), (0.0, d[1], 0.0), (0.0, 0.0, d[2])),
        hand_offset_m=v.hand_offset_m,
        max_surge_n=v.max_surge_n,
        max_pitch_nm=v.max_pitch_nm,
        max_yaw_nm=v.max_yaw_nm,
        max_pitch_rad=math.radians(v.max_pitch_deg),
    )


def actuator_limits(sc: Scenario) -> np.ndarray:
    """(3,) the actuator limits τ̄_max (surge N, pitch N·m, yaw N·m) as an array (`VehicleConfig.limits`)."""
    return np.array(sc.vehicle.limits)


def make_controller(sc: Scenario) -> Controller:
    """The controller that `controller.kind` names."""
    design = vehicle_design(sc)
    kind = sc.controller.kind
    if kind not in CONTROLLER_KINDS:  # a config built past the loader (dataclasses.replace)
        new = CONTROLLER_KINDS_RENAMED.get(kind)
        raise ValueError(
            f"controller kind {kind!r} "
            + (f"was renamed {new!r}" if new else f"is not one of {CONTROLLER_KINDS}")
        )
    if kind == "baseline":
        return BaselinePD(design, kp=sc.controller.baseline_kp, kd=sc.controller.baseline_kd)
    from uuvtransport.control.adaptive_nn import AdaptiveNNController, PaperGains

    c = sc.controller
    # Λ = adapt_gain · I on the ϕ of adapt_coordinates (eq. 49); S⁻¹ = nn_gain · I (eq. 50): S = I / nn_gain
    gains = PaperGains(
        k_a=c.k_a,
        k_v=c.k_v,
        k_m=c.k_m,
        k_c=c.k_c,
        lam=c.adapt_gain,
        s=1.0 / c.nn_gain,
        k_o=c.k_o,
        coordinates=c.adapt_coordinates,
    )
    return AdaptiveNNController(
        design,
        gains,
        use_nn=kind != "paper_tuned_no_nn",
        adapt=kind != "paper_tuned_no_adapt",
        phi_leak=c.adapt_leak,
        phi_deadzone_mps=c.adapt_deadzone,
        freeze_when_saturated=c.freeze_when_saturated,
        roll_compensation=c.roll_compensation,
        # no guard: |θ| never exceeds an infinite threshold
        pitch_margin_rad=0.0 if c.pitch_guard else -math.inf,
        cos_floor=c.cos_floor,
    )


def initial_state(sc: Scenario, rng: np.random.Generator) -> InitialState:
    """The paper's start (Sec. 5): desired hand points plus U[-x, x]³, headings towards the goal plus noise.

    `payload.start = "equilibrium"` (the default): the payload hangs at rest at its solved static
    equilibrium on four taut cables (`sim.statics`), each carrying a quarter of its net weight; the
    vehicles keep their random horizontal offsets and headings, and their depths are solved (their mean
    is the random start's). A payload lighter than water has no such equilibrium and starts as
    "one_taut": the payload node below the start point at the height where the most stretched cable is
    exactly taut, so that no cable starts beyond its length (the others slack).
    """
    geometry = formation_geometry(sc)
    shape = geometry.shape(1.0)
    start = np.asarray(sc.planner.start_m, dtype=float)
    goal = np.asarray(sc.planner.goal_m, dtype=float)
    off = sc.vehicle.initial_offset_m
    hand = start + shape[:N_VEHICLES] + rng.uniform(-off, off, size=(N_VEHICLES, 3))
    to_goal = math.atan2(goal[1] - start[1], goal[0] - start[0])
    spread = math.radians(sc.vehicle.random_heading_deg)
    heading = to_goal + rng.uniform(-spread, spread, size=N_VEHICLES)
    hooks = geometry.hooks()[geometry.hook_of_vehicle]  # (4, 3) relative to the node
    L = sc.cable.length_m
    z = -np.inf
    for i in range(N_VEHICLES):
        r2 = float(np.sum((hand[i, :2] - (start[:2] + hooks[i, :2])) ** 2))
        z = max(z, hand[i, 2] - math.sqrt(max(L**2 - r2, 0.0)) - hooks[i, 2])
    node = np.array([start[0], start[1], z])
    speed = np.full(N_VEHICLES, sc.vehicle.initial_speed_m_s)
    if sc.payload.start == "equilibrium" and sc.payload.net_weight_n > 0.0:
        sol = solve_hanging(hanging_problem(sc, hand))
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, sol.quat)
        node = sol.position + rot.reshape(3, 3) @ np.array([0.0, 0.0, PAYLOAD_HOOK_HEIGHT_M])
        return InitialState(
            hand=sol.tow, heading=heading, speed=speed, payload_node=node, payload_quat=sol.quat
        )
    return InitialState(hand=hand, heading=heading, speed=speed, payload_node=node)


def hanging_problem(sc: Scenario, tow: np.ndarray) -> Hanging:
    """The statics of the payload hanging from tow points at `tow` (4, 3) m (their horizontal positions
    and mean height), with the scenario's trim and cables and the model files' hooks (fleet)."""
    geometry = formation_geometry(sc)
    hooks = geometry.hooks()[geometry.hook_of_vehicle] + np.array([0.0, 0.0, PAYLOAD_HOOK_HEIGHT_M])
    _, m_payload = trimmed_masses(sc)
    return Hanging(
        tow_xy=np.asarray(tow, dtype=float)[:, :2],
        tow_z_mean=float(np.mean(np.asarray(tow)[:, 2])),
        hooks=hooks,
        cob=np.array([0.0, 0.0, PAYLOAD_BUOYANCY_HEIGHT_M]),
        weight_n=m_payload * GRAVITY_M_S2,
        buoyancy_n=sc.water.density_kg_m3 * PAYLOAD_VOLUME_M3 * GRAVITY_M_S2,
        cob_weight_n=CHILD_MASS * GRAVITY_M_S2,
        length_m=sc.cable.length_m,
        axial_stiffness_n=sc.cable.axial_stiffness_n,
    )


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
    """Horizontal radius of the formation about the payload node at scale 1, m (guidance/planner.py)."""
    g = geometry or formation_geometry(sc)
    return g.horizontal_radius(1.0)


def guidance_parts(sc: Scenario) -> GuidanceParts:
    """The guidance's parts from the scenario's formation, cable, payload, planner and obstacle tables."""
    p = sc.planner
    return GuidanceParts(
        geometry=formation_geometry(sc),
        obstacles=tuple(planner_obstacle(o) for o in sc.obstacles),
        start_m=p.start_m,
        goal_m=p.goal_m,
        speed_m_s=p.speed_m_s,
        goal_tolerance_m=p.goal_tolerance_m,
        margin_m=p.margin_m,
        lag_ref_m=p.lag_ref_m,
        scale_min=sc.formation.scale_min,
        scale_rate_max=sc.formation.scale_rate_max,
        control_rate_hz=sc.sim.control_rate_hz,
    )


def make_planner(sc: Scenario) -> Guidance:
    """The default planner: IFF guidance and the formation scaler from the scenario.

    Raises:
        PlanningError: the start or the goal lies inside an (inflated) obstacle.
    """
    return Guidance(guidance_parts(sc))


def plan_offline(
    sc: Scenario, dt: float | None = None, max_time_s: float | None = None
) -> tuple[PlannedPath, np.ndarray, np.ndarray]:
    """The scenario's whole planned path (`guidance.planner.plan_offline`): the path, the scale per
    point (k,) and the desired shape per point (k, 5, 3); `max_time_s` default: the duration."""
    limit = max_time_s if max_time_s is not None else sc.duration_s
    return _guidance.plan_offline(guidance_parts(sc), limit, dt)


def obstacle_field(sc: Scenario) -> ObstacleField:
    """The real (not inflated) obstacles and their motion: where the world puts them at any time."""
    return ObstacleField(tuple(planner_obstacle(o) for o in sc.obstacles))
