"""The whole scenario: its tables, and the rules run on every scenario after the coercer (`_validate`)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from uuvtransport.config.fields import (
    _f,
)
from uuvtransport.config.tables.bodies import (
    PayloadConfig,
    VehicleConfig,
    _check_ballast,
    _check_body_overrides,
)
from uuvtransport.config.tables.cable import (
    CableConfig,
    _check_cable_length,
    _check_cable_segments,
    _check_cable_timestep,
)
from uuvtransport.config.tables.controller import ControllerConfig
from uuvtransport.config.tables.events import DisturbanceConfig, EventConfig, _check_events
from uuvtransport.config.tables.guidance import FormationConfig, PlannerConfig
from uuvtransport.config.tables.obstacles import ObstacleConfig, _checked_obstacles
from uuvtransport.config.tables.sensing import (
    CommsConfig,
    NavigationConfig,
    SensorsConfig,
    ThrustersConfig,
    _check_sensing,
)
from uuvtransport.config.tables.sim import SimConfig, _check_control_rate, _check_log_rate
from uuvtransport.config.tables.water import WaterConfig


@dataclass(frozen=True)
class Scenario:
    """A whole runnable case."""

    name: str = _f("", "", "Name (default: the file's stem).")
    description: str = _f("", "", "What the case shows.")
    seed: int = _f(
        0,
        "",
        "Seed of every random draw (initial offsets, headings, disturbances, NN weights).",
        lo=0,
        hi=2**32 - 1,
    )
    duration_s: float = _f(200.0, "s", "Longest simulated time.", lo=0.0, lo_open=True, hi=1e6)
    sim: SimConfig = field(default_factory=SimConfig)
    water: WaterConfig = field(default_factory=WaterConfig)
    vehicle: VehicleConfig = field(default_factory=VehicleConfig)
    payload: PayloadConfig = field(default_factory=PayloadConfig)
    cable: CableConfig = field(default_factory=CableConfig)
    formation: FormationConfig = field(default_factory=FormationConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    disturbance: DisturbanceConfig = field(default_factory=DisturbanceConfig)
    navigation: NavigationConfig = field(default_factory=NavigationConfig)
    sensors: SensorsConfig = field(default_factory=SensorsConfig)
    comms: CommsConfig = field(default_factory=CommsConfig)
    thrusters: ThrustersConfig = field(default_factory=ThrustersConfig)
    obstacles: tuple[ObstacleConfig, ...] = ()
    events: tuple[EventConfig, ...] = ()
    source: str = field(default="", compare=False, metadata={"internal": True})

    @property
    def substeps(self) -> int:
        """Physics steps per control tick."""
        return round(1.0 / (self.sim.timestep_s * self.sim.control_rate_hz))

    @property
    def log_every(self) -> int:
        """Control ticks per logged state."""
        return round(self.sim.control_rate_hz / self.sim.log_rate_hz)


def _validate(sc: Scenario, file: str) -> Scenario:
    """The rules that span several fields, each beside its table, in this order (a file with two
    errors is told the first): sim, bodies, cables, ballast, sensing, obstacles, events."""
    _check_control_rate(file, sc)
    _check_body_overrides(file, sc)
    _check_log_rate(file, sc)
    _check_cable_length(file, sc)
    _check_cable_timestep(file, sc)
    _check_cable_segments(file, sc)
    _check_ballast(file, sc)
    _check_sensing(file, sc)
    obstacles = _checked_obstacles(file, sc)
    _check_events(file, sc)
    return dataclasses.replace(sc, obstacles=obstacles)
