"""[vehicle] and [payload]: the bodies, their design model and limits, their trim; and their rules."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from uuvtransport.config.fields import (
    ScenarioError,
    Vec3,
    _f,
)
from uuvtransport.fleet import (
    GRAVITY_M_S2,
    HULL_VOLUME_M3,
    PAYLOAD_MASS_KG,
    PAYLOAD_VOLUME_M3,
    VEHICLE_MASS_KG,
)

if TYPE_CHECKING:
    from uuvtransport.config.tables.scenario import Scenario


@dataclass(frozen=True)
class VehicleConfig:
    """The four UUVs (models/uuv.xml) and the controller's design model of them (method.md §1)."""

    net_buoyancy_n: float = _f(
        5.0,
        "N",
        "Upward force beyond each vehicle's weight; 4 × this should carry payload.net_weight_n.",
        lo=-50.0,
        hi=50.0,
    )
    hand_offset_m: float = _f(0.5, "m", "L: hand point distance ahead of the mass centre.", lo=0.05, hi=2.0)
    max_surge_n: float = _f(
        40.0, "N", "Surge force limit (actuator ctrlrange).", lo=0.0, lo_open=True, hi=1000.0
    )
    max_pitch_nm: float = _f(
        15.0,
        "N·m",
        "Pitch torque limit (it must beat the cables' pull at the bow: 0.5 m × tension).",
        lo=0.0,
        lo_open=True,
        hi=500.0,
    )
    max_yaw_nm: float = _f(10.0, "N·m", "Yaw torque limit.", lo=0.0, lo_open=True, hi=500.0)
    max_pitch_deg: float = _f(
        60.0, "deg", "Pitch the controllers keep away from (J singular at 90°).", lo=5.0, hi=85.0
    )
    design_mass_kg: float = _f(10.0, "kg", "Design model m (paper Sec. 5).", lo=0.0, lo_open=True, hi=1e4)
    design_inertia_pitch_kgm2: float = _f(0.8, "kg·m²", "Design model I1.", lo=0.0, lo_open=True, hi=1e4)
    design_inertia_yaw_kgm2: float = _f(0.03, "kg·m²", "Design model I2.", lo=0.0, lo_open=True, hi=1e4)
    design_damping: Vec3 = _f((0.5, 0.05, 0.8), "N·s/m, N·m·s/rad", "Design model diag(D̄).", lo=0.0, hi=1e4)
    initial_offset_m: float = _f(
        0.5, "m", "Initial hand points: desired plus U[-x, x]³ (paper Sec. 5).", lo=0.0, hi=5.0
    )
    initial_speed_m_s: float = _f(0.0, "m/s", "Initial surge speed of each vehicle.", lo=-5.0, hi=5.0)
    random_heading_deg: float = _f(
        30.0, "deg", "Initial headings: towards the goal plus U[-x, x] (paper: random).", lo=0.0, hi=180.0
    )
    added_mass: tuple[float, ...] = _f(
        (),
        "kg, kg·m²",
        "With water.added_mass: each vehicle's body-frame added mass [x, y, z, roll, pitch, yaw]; "
        "empty: from the hull ellipsoid (Lamb §373).",
        lo=0.0,
        hi=1e4,
    )
    quadratic_drag: tuple[float, ...] = _f(
        (),
        "kg/m, kg·m²",
        "Each vehicle's body-frame quadratic drag magnitudes [X_u|u|, Y_v|v|, Z_w|w|, K_p|p|, M_q|q|, "
        "N_r|r|] (the force is −D∘|ν|∘ν, ν relative to the water); empty: from the hull's geometry "
        "(Hoerner's streamlined-body formula axially, strip theory across; docs/model.md, 'Hydrodynamics').",
        lo=0.0,
        hi=1e5,
    )
    crossflow_drag_coefficient: float = _f(
        1.2,
        "",
        "C_dc of the hull's sections in crossflow, for the strip-theory sway, heave, pitch and yaw drag "
        "(Hoerner: 1.1-1.2 for a circular cylinder below the drag crisis).",
        lo=0.0,
        hi=3.0,
    )
    appendage_drag_fraction: float = _f(
        0.2,
        "",
        "The fins', bow boom's and thruster's axial drag as a fraction of the bare hull's (an estimate "
        "from their wetted and frontal areas: docs/model.md, 'Hydrodynamics').",
        lo=0.0,
        hi=5.0,
    )
    drag_reference_speed_m_s: float = _f(
        1.0,
        "m/s",
        "Speed at which the hull's skin friction is taken (ITTC-1957 line at Re = U·l/ν).",
        lo=0.01,
        hi=20.0,
    )

    @property
    def limits(self) -> tuple[float, float, float]:
        """The actuator limits τ̄_max: (surge N, pitch N·m, yaw N·m), the one place they are put together."""
        return (self.max_surge_n, self.max_pitch_nm, self.max_yaw_nm)


@dataclass(frozen=True)
class PayloadConfig:
    """The towed payload (models/payload_*.xml)."""

    variant: str = _f(
        "single",
        "",
        "Lifting points: 'single' (one hook) or 'double' (two hooks).",
        choices=("single", "double"),
    )
    net_weight_n: float = _f(
        20.0, "N", "Weight minus buoyancy (positive: sinks); shared by the cables.", lo=-500.0, hi=500.0
    )
    added_mass: tuple[float, ...] = _f(
        (),
        "kg, kg·m²",
        "With water.added_mass: the payload's body-frame added mass [x, y, z, roll, pitch, yaw]; "
        "empty: from the hull ellipsoid (Lamb §373).",
        lo=0.0,
        hi=1e4,
    )
    quadratic_drag: tuple[float, ...] = _f(
        (),
        "kg/m, kg·m²",
        "The payload's body-frame quadratic drag magnitudes [X_u|u|, Y_v|v|, Z_w|w|, K_p|p|, M_q|q|, "
        "N_r|r|]; empty: from its ellipsoid (measured drag of ellipsoids by fineness, a strip estimate "
        "in rotation; docs/model.md, 'Hydrodynamics').",
        lo=0.0,
        hi=1e5,
    )
    start: str = _f(
        "equilibrium",
        "",
        "How a run starts: 'equilibrium', the payload hanging at rest at its solved static equilibrium "
        "on four taut cables, each carrying a quarter of its net weight, the vehicles' depths solved to "
        "match (no start-up snatch); 'one_taut', the former start: the payload below the start point "
        "with the most stretched cable just taut, so the vehicles' buoyancy snatches the others taut "
        "in the first seconds.",
        choices=("equilibrium", "one_taut"),
    )


def _check_body_overrides(file: str, sc: Scenario) -> None:
    """[vehicle], [payload]: an added-mass or drag override has 0 or 6 terms."""
    for key, override in (
        ("vehicle.added_mass", sc.vehicle.added_mass),
        ("payload.added_mass", sc.payload.added_mass),
        ("vehicle.quadratic_drag", sc.vehicle.quadratic_drag),
        ("payload.quadratic_drag", sc.payload.quadratic_drag),
    ):
        if len(override) not in (0, 6):
            raise ScenarioError(
                file,
                key,
                f"expected an empty array or 6 numbers [x, y, z, roll, pitch, yaw], got {len(override)}",
            )


BALLAST_MIN_FRACTION = 0.5  # a body's trimmed mass may not fall below this share of its dry mass


def trimmed_masses(sc: Scenario) -> tuple[float, float]:
    """(vehicle, payload) masses in kg once ballasted so that each displaces exactly its buoyancy:
    ρV − B/g for a vehicle of net buoyancy B, ρV + W/g for a payload of net weight W (docs/model.md,
    "Buoyancy"); V is the volume of the ellipsoid that carries the body's drag and added mass."""
    rho = sc.water.density_kg_m3
    return (
        rho * HULL_VOLUME_M3 - sc.vehicle.net_buoyancy_n / GRAVITY_M_S2,
        rho * PAYLOAD_VOLUME_M3 + sc.payload.net_weight_n / GRAVITY_M_S2,
    )


def _check_ballast(file: str, sc: Scenario) -> None:
    """A body's buoyancy is ρgV of its shape; its net buoyancy is set by ballast, which can take away
    at most half of its dry structure's mass (past that the shape would have to grow)."""
    m_v, m_p = trimmed_masses(sc)
    rho = sc.water.density_kg_m3
    for key, mass, dry, sign, value in (
        ("vehicle.net_buoyancy_n", m_v, VEHICLE_MASS_KG, 1.0, sc.vehicle.net_buoyancy_n),
        ("payload.net_weight_n", m_p, PAYLOAD_MASS_KG, -1.0, sc.payload.net_weight_n),
    ):
        if mass < BALLAST_MIN_FRACTION * dry:
            limit = sign * (mass - BALLAST_MIN_FRACTION * dry) * GRAVITY_M_S2 + value
            word = "at most" if sign > 0 else "at least"
            raise ScenarioError(
                file,
                key,
                f"expected {word} {limit:.4g} N in water of {rho:g} kg/m³: the body's shape displaces "
                f"{(mass + sign * value / GRAVITY_M_S2) * GRAVITY_M_S2:.4g} N and its ballast may take away "
                f"at most half of its {dry:g} kg dry mass, got {value:g} N",
            )
