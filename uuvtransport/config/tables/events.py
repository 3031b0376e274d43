"""[disturbance] and [[events]]: random disturbances and timed events; and their rules."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from uuvtransport.config.fields import (
    SPEED_LIMIT_M_S,
    ScenarioError,
    Vec3,
    _f,
)

if TYPE_CHECKING:
    from uuvtransport.config.tables.scenario import Scenario


@dataclass(frozen=True)
class DisturbanceConfig:
    """Random bounded disturbances on the vehicles (paper Sec. 5.3), seeded by the scenario's seed."""

    amplitude_n: float = _f(0.0, "N", "Bound of each force component (0 = off).", lo=0.0, hi=1000.0)
    period_s: float = _f(
        2.0, "s", "A new random value is drawn this often (held, smoothly blended).", lo=0.01, hi=1000.0
    )


@dataclass(frozen=True)
class EventConfig:
    """A timed event (fault or change), logged on /uuvtransport/events when it fires.

    Types and the fields each uses:
    `payload_mass_step` (value: net weight change, N, + heavier); `current_change` (vector: new
    current, m/s; ramp_s); `current_gust` (vector: velocity added to the current, m/s; ramp_s up and
    down; duration_s held); `cable_length_change` (vehicle; value: length change, m, + pays out;
    ramp_s); `cable_snatch` (vehicle; value: paid-out length, m; ramp_s to pay out and again to take
    up; duration_s held slack); `cable_break` (vehicle); `thruster_gain` (vehicle; value: gain on
    its τ̄ in [0, 1], 0 = failed).
    """

    type: str = _f(
        "",
        "",
        "Event type (required).",
        choices=(
            "payload_mass_step",
            "current_change",
            "current_gust",
            "cable_length_change",
            "cable_snatch",
            "cable_break",
            "thruster_gain",
        ),
    )
    time_s: float = _f(0.0, "s", "When it fires.", lo=0.0, hi=1e7)
    vehicle: int = _f(0, "", "Vehicle or cable number, 1-4 (cable and thruster events).", lo=0, hi=4)
    value: float = _f(
        0.0, "N | m | gain", "Weight change (N), cable length change (m) or thruster gain.", lo=-1e4, hi=1e4
    )
    vector: Vec3 = _f(
        (0.0, 0.0, 0.0),
        "m/s",
        "Current (current_change) or gust velocity (current_gust).",
        lo=-SPEED_LIMIT_M_S,
        hi=SPEED_LIMIT_M_S,
    )
    ramp_s: float = _f(
        0.0, "s", "Ramp time of a current change, gust, or cable length change.", lo=0.0, hi=1e5
    )
    duration_s: float = _f(0.0, "s", "How long a gust or a snatch's slack is held.", lo=0.0, hi=1e6)


def _check_events(file: str, sc: Scenario) -> None:
    """[[events]]: in time order within the run, each with its type's numbers."""
    last = -1.0
    for i, e in enumerate(sc.events):
        key = f"events[{i}]"
        if not e.type:
            raise ScenarioError(file, f"{key}.type", "expected an event type")
        if e.time_s < last:
            raise ScenarioError(
                file, f"{key}.time_s", f"expected events in time order, got {e.time_s} after {last}"
            )
        if e.time_s > sc.duration_s:
            raise ScenarioError(
                file, f"{key}.time_s", f"expected a time within the run ({sc.duration_s} s), got {e.time_s}"
            )
        last = e.time_s
        if e.type in ("cable_length_change", "cable_snatch", "cable_break", "thruster_gain") and not (
            1 <= e.vehicle <= 4
        ):
            raise ScenarioError(
                file, f"{key}.vehicle", f"expected a cable/vehicle number 1-4, got {e.vehicle}"
            )
        if e.type == "thruster_gain" and not 0 <= e.value <= 1:
            raise ScenarioError(file, f"{key}.value", f"expected a thruster gain in [0, 1], got {e.value}")
        if e.type == "cable_snatch":
            if not 0 < e.value < sc.cable.length_m:
                raise ScenarioError(
                    file,
                    f"{key}.value",
                    f"expected a paid-out length in (0, {sc.cable.length_m}) m, got {e.value}",
                )
            if e.ramp_s <= 0:
                raise ScenarioError(file, f"{key}.ramp_s", "expected a ramp time > 0 (the pay-out rate)")
        if e.type == "cable_length_change" and sc.cable.length_m + e.value < 0.1:
            raise ScenarioError(
                file,
                f"{key}.value",
                f"expected a change leaving at least 0.1 m of cable, got {e.value} on {sc.cable.length_m} m",
            )
        if e.type == "payload_mass_step" and e.value == 0:
            raise ScenarioError(file, f"{key}.value", "expected a nonzero weight change, N")
