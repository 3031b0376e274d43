"""[sim]: the timestep, the control and log rates, the duration's stepping; and their rules."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from uuvtransport.config.fields import (
    ScenarioError,
    _f,
)

if TYPE_CHECKING:
    from uuvtransport.config.tables.scenario import Scenario


@dataclass(frozen=True)
class SimConfig:
    """Time stepping and logging."""

    timestep_s: float = _f(
        1.0 / 140.0,
        "s",
        "Physics timestep (integrator implicitfast); the default 1/140 s is 7 steps per 20 Hz control tick.",
        lo=1e-4,
        hi=0.02,
    )
    control_rate_hz: float = _f(
        20.0,
        "Hz",
        "Control rate; 1 / (timestep_s × control_rate_hz) must be whole (substeps).",
        lo=1.0,
        hi=1000.0,
    )
    log_rate_hz: float = _f(
        5.0,
        "Hz",
        "Rate of the MCAP state topics (10 Hz costs ~25 % of the loop); must divide the control rate.",
        lo=0.1,
        hi=1000.0,
    )


def _check_control_rate(file: str, sc: Scenario) -> None:
    """[sim]: the control period is a whole number of timesteps."""
    steps = 1.0 / (sc.sim.timestep_s * sc.sim.control_rate_hz)
    if abs(steps - round(steps)) > 1e-9 or round(steps) < 1:
        raise ScenarioError(
            file,
            "sim.control_rate_hz",
            f"expected a rate whose period is a whole number of timesteps "
            f"({sc.sim.timestep_s} s), got {sc.sim.control_rate_hz} Hz ({steps:.4g} steps)",
        )


def _check_log_rate(file: str, sc: Scenario) -> None:
    """[sim]: the log rate divides the control rate."""
    ratio = sc.sim.control_rate_hz / sc.sim.log_rate_hz
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise ScenarioError(
            file,
            "sim.log_rate_hz",
            f"expected a rate dividing control_rate_hz "
            f"({sc.sim.control_rate_hz} Hz), got {sc.sim.log_rate_hz} Hz",
        )
