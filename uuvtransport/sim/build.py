"""Turn a Scenario into the parts of a simulation: controller, planner, obstacles' motion, start state.

The one place where the scenario's tables become the parts `Simulation` is given or builds.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from uuvtransport.config.schema import CONTROLLER_KINDS, CONTROLLER_KINDS_RENAMED, Scenario, trimmed_masses
from uuvtransport.control.interface import (
    N_VEHICLES,
    BaselinePD,
    Controller,
    VehicleDesign,
)
from uuvtransport.fleet import (
    GRAVITY_M_S2,
    PAYLOAD_BUOYANCY_HEIGHT_M,
    PAYLOAD_HOOK_HEIGHT_M,
    PAYLOAD_VOLUME_M3,
)
from uuvtransport.guidance.iff import ObstacleField
from uuvtransport.guidance.planner import Guidance, formation_geometry, planner_obstacle
from uuvtransport.model.scene import CHILD_MASS, InitialState
from uuvtransport.sim.statics import Hanging, solve_hanging

__all__ = [
    "vehicle_design",
    "make_controller",
    "make_planner",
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


def make_planner(sc: Scenario) -> Guidance:
    """The default planner: IFF guidance and the formation scaler from the scenario.

    Raises:
        PlanningError: the start or the goal lies inside an (inflated) obstacle.
    """
    return Guidance(sc)


def obstacle_field(sc: Scenario) -> ObstacleField:
    """The real (not inflated) obstacles and their motion: where the world puts them at any time."""
    return ObstacleField(tuple(planner_obstacle(o) for o in sc.obstacles))
