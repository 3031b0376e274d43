"""Scenario files: TOML validated into frozen configuration objects; unknown keys are errors.

Every field carries its unit, default, range and meaning in its dataclass
metadata; `docs/scenario-reference.md` is generated from them
(`python -m uuvtransport.config.schema`), so the reference cannot drift from the
code (a test checks it).
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import os
import re
import stat
import tomllib
import types
import typing
import unicodedata
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomli_w

from uuvtransport.fleet import (
    DOUBLE_HOOK_HALF_SPACING_M,
    GRAVITY_M_S2,
    HULL_VOLUME_M3,
    N_VEHICLES,
    PAYLOAD_HOOK_HEIGHT_M,
    PAYLOAD_INERTIA_KGM2,
    PAYLOAD_MASS_KG,
    PAYLOAD_VOLUME_M3,
    VEHICLE_INERTIA_KGM2,
    VEHICLE_MASS_KG,
)

__all__ = [
    "ScenarioError",
    "SimConfig",
    "WaterConfig",
    "VehicleConfig",
    "PayloadConfig",
    "CableConfig",
    "FormationConfig",
    "PlannerConfig",
    "ControllerConfig",
    "CONTROLLER_KINDS",
    "CONTROLLER_KINDS_RENAMED",
    "CONTROLLER_KIND_DEFAULTS",
    "controller_additions",
    "DisturbanceConfig",
    "NavigationConfig",
    "SensorsConfig",
    "ImuConfig",
    "HeadingConfig",
    "DepthConfig",
    "DvlConfig",
    "UsblConfig",
    "LoadCellConfig",
    "CommsConfig",
    "ThrustersConfig",
    "ObstacleConfig",
    "EventConfig",
    "Scenario",
    "load_scenario",
    "parse_scenario",
    "apply_overrides",
    "override",
    "scenario_to_toml",
    "reference_markdown",
    "check_value",
    "trimmed_masses",
    "COORD_LIMIT_M",
    "SIZE_MIN_M",
    "SIZE_MAX_M",
    "EXPONENT_MIN",
    "EXPONENT_MAX",
    "SPEED_LIMIT_M_S",
    "MAX_OBSTACLES",
    "MAX_FILE_BYTES",
]

Vec3 = tuple[float, float, float]

# Limits on what a scenario may ask for; each was measured, `_LIMIT_DOCS` says how (and the reference
# page repeats it, "Limits").
COORD_LIMIT_M = 1e5  # |x|, |y|, |z| of every position, m
SIZE_MIN_M = 0.01  # smallest obstacle semi-axis, m
SIZE_MAX_M = 1e4  # largest obstacle semi-axis, m (a tenth of the coordinate range)
EXPONENT_MIN = 0.1  # smallest superquadric exponent
EXPONENT_MAX = 10.0  # largest superquadric exponent
SPEED_LIMIT_M_S = 10.0  # each component of obstacle velocities, currents and gusts, m/s
MAX_OBSTACLES = 1000
MAX_FILE_BYTES = 1 << 20  # a scenario file, bytes (the shipped ones are under 4 KiB)


class ScenarioError(ValueError):
    """Bad scenario input: names the file, the key and what was expected."""

    def __init__(self, file: str | Path, key: str, expected: str) -> None:
        self.file, self.key, self.expected = str(file), key, expected
        super().__init__(f"{file}: {key}: {expected}" if key else f"{file}: {expected}")


def _f(
    default: Any,
    unit: str,
    doc: str,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    choices: tuple[str, ...] | None = None,
) -> Any:
    """A documented field: unit, meaning, and the range the loader enforces."""
    meta = {"unit": unit, "doc": doc, "lo": lo, "hi": hi, "lo_open": lo_open, "choices": choices}
    if isinstance(default, list | dict):
        return field(default_factory=lambda: default, metadata=meta)
    return field(default=default, metadata=meta)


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


@dataclass(frozen=True)
class WaterConfig:
    """The medium."""

    density_kg_m3: float = _f(1000.0, "kg/m³", "Water density (MuJoCo option density).", lo=0.0, hi=2000.0)
    viscosity_pa_s: float = _f(0.0009, "Pa·s", "Dynamic viscosity (MuJoCo option viscosity).", lo=0.0, hi=1.0)
    current_m_s: Vec3 = _f(
        (0.0, 0.0, 0.0),
        "m/s",
        "Uniform current velocity (MuJoCo option wind).",
        lo=-SPEED_LIMIT_M_S,
        hi=SPEED_LIMIT_M_S,
    )
    added_mass: bool = _f(
        True,
        "",
        "Put the potential-flow added mass of each hull's ellipsoid (vehicles and payload) into MuJoCo's "
        "mass matrix every physics step: the −m_A·v̇ inertia that MuJoCo's ellipsoid fluid model leaves "
        "out (docs/model.md, 'Added mass'). On by default: without it every hull accelerates up to ~2× "
        "too fast; off only to compare with a run that lacks it (each step costs ~1.5 µs less).",
    )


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


@dataclass(frozen=True)
class CableConfig:
    """The four cables, in a rope maker's units: tension-only Kelvin–Voigt lines (docs/model.md, "Cables").

    Tension T = max(0, EA·ε + C·ε̇), ε = (ℓ − L)/L the strain of the line between tow point and hook.
    With `segments` = 0 a cable is a straight massless tendon; with segments = n ≥ 2 it is a lumped-mass
    line as MoorDyn models one: n elastic segments of this law between n + 1 point nodes carrying the
    cable's mass, buoyancy, Morison drag and added mass (docs/model.md, "Cables with mass"). The
    defaults are representative of a 4 mm braided polyamide (nylon) line; take your own from the
    rope's datasheet.
    """

    length_m: float = _f(2.5, "m", "Unstretched cable length from tow point to hook.", lo=0.1, hi=50.0)
    axial_stiffness_n: float = _f(
        2.5e4,
        "N",
        "Axial stiffness EA (Young's modulus × cross-section): tension per unit strain; "
        "the spring rate is EA / length_m.",
        lo=0.0,
        lo_open=True,
        hi=1e9,
    )
    axial_damping_ns: float = _f(
        150.0,
        "N·s",
        "Axial damping C: tension per unit strain rate (Kelvin–Voigt); the dashpot rate is C / length_m.",
        lo=0.0,
        hi=1e7,
    )
    diameter_m: float = _f(
        0.004,
        "m",
        "Cable diameter (buoyancy, drag and added mass of a cable with segments).",
        lo=0.0,
        lo_open=True,
        hi=0.2,
    )
    mass_per_m_kg: float = _f(
        0.011, "kg/m", "Mass per metre in air (a cable with segments).", lo=0.0, lo_open=True, hi=100.0
    )
    segments: int = _f(
        0,
        "",
        "0: a straight massless tendon; n ≥ 2: n elastic segments between n + 1 nodes with the cable's "
        "mass, buoyancy, Morison drag and added mass (the step's cost grows about as n³).",
        lo=0,
        hi=100,
    )
    breaking_strength_n: float = _f(
        2000.0, "N", "Tension above which a cable is overloaded.", lo=0.0, lo_open=True, hi=1e7
    )
    breaks_on_overload: bool = _f(True, "", "Whether an overloaded cable breaks (else it is only counted).")
    tension_threshold_n: float = _f(
        100.0, "N", "Tension counted as high in the metrics (time above threshold).", lo=0.0, hi=1e7
    )


@dataclass(frozen=True)
class FormationConfig:
    """The desired shape (method.md §2, §6)."""

    side_m: float = _f(2.0, "m", "Side of the vehicles' square (hand points).", lo=0.2, hi=50.0)
    scale_min: float = _f(
        0.5, "", "Smallest scale s of the square when passing narrow gaps.", lo=0.05, hi=1.0
    )
    scale_rate_max: float = _f(0.1, "1/s", "Largest |ṡ| of the scale.", lo=0.0, lo_open=True, hi=10.0)
    tolerance_m: float = _f(
        0.1, "m", "Edge-error tolerance for settling (|e_ij| below this).", lo=0.0, lo_open=True, hi=10.0
    )


@dataclass(frozen=True)
class PlannerConfig:
    """The IFF planner (method.md §5)."""

    start_m: Vec3 = _f((0.0, 0.0, 0.0), "m", "Payload node's start.", lo=-COORD_LIMIT_M, hi=COORD_LIMIT_M)
    goal_m: Vec3 = _f((50.0, 50.0, 30.0), "m", "Payload node's goal.", lo=-COORD_LIMIT_M, hi=COORD_LIMIT_M)
    speed_m_s: float = _f(0.45, "m/s", "C0: sink-flow speed.", lo=0.0, lo_open=True, hi=10.0)
    goal_tolerance_m: float = _f(
        1.0,
        "m",
        "The run reaches its goal when the payload node is this close.",
        lo=0.0,
        lo_open=True,
        hi=100.0,
    )
    margin_m: float = _f(
        0.5, "m", "Clearance added to the formation's radius when inflating obstacles.", lo=0.0, hi=50.0
    )
    rho0: float = _f(
        1.0, "", "Default ρ0 for obstacles that do not set their own.", lo=0.0, lo_open=True, hi=100.0
    )
    sigma0: float = _f(1.0, "", "Default σ0.", lo=0.0, lo_open=True, hi=100.0)
    reaction_lambda: float = _f(
        1.0, "", "Default λ (moving obstacles, eq. 26-27).", lo=0.0, lo_open=True, hi=100.0
    )
    lag_ref_m: float = _f(
        1.0,
        "m",
        "Waypoint waits for the payload: progress slows as the lag nears this.",
        lo=0.0,
        lo_open=True,
        hi=100.0,
    )


# The gains and additions each adaptive kind defaults to; a scenario's explicit key overrides its kind's.
# `paper` is the paper's law and Sec. 5 gains with nothing added (Λ = 10 I on its L-scaled ϕ, S = I);
# `paper_tuned` is the law retuned for the simulated vehicle, with the σ-modification on eq. 49, the
# orientation term on eq. 47 and roll compensation of τ̄ on the actuators (README, "Controller"), adapting
# ϕ in the paper's L-scaled coordinates (since the physics of issue 13); its gains were retuned when the
# hull drag came from the geometry (issue 21; docs/tuning.md, "The hull drag from the geometry").
# The ablations and the baseline (which reads none of these) take `paper_tuned`'s.
CONTROLLER_KIND_DEFAULTS: dict[str, dict[str, Any]] = {
    "paper": {
        "k_a": 5.0,
        "k_v": 1.0,
        "k_m": 0.5,
        "k_c": 1.0,
        "k_o": 0.0,
        "adapt_gain": 10.0,
        "adapt_coordinates": "paper",
        "adapt_leak": 0.0,
        "adapt_deadzone": 0.0,
        "nn_gain": 1.0,
        "roll_compensation": 0.0,
    },
    "paper_tuned": {
        "k_a": 50.0,
        "k_v": 2.0,
        "k_m": 0.18,
        "k_c": 0.3,
        "k_o": 0.4,
        "adapt_gain": 10.0,
        "adapt_coordinates": "paper",
        "adapt_leak": 0.3,
        "adapt_deadzone": 0.0,
        "nn_gain": 1.0,
        "roll_compensation": 1.0,
    },
}
for _kind in ("paper_tuned_no_nn", "paper_tuned_no_adapt", "baseline"):
    CONTROLLER_KIND_DEFAULTS[_kind] = CONTROLLER_KIND_DEFAULTS["paper_tuned"]
CONTROLLER_KINDS = ("paper", "paper_tuned", "baseline", "paper_tuned_no_nn", "paper_tuned_no_adapt")
# kinds that were renamed: a file naming one gets an error that names the new one
CONTROLLER_KINDS_RENAMED = {"paper_no_nn": "paper_tuned_no_nn", "paper_no_adapt": "paper_tuned_no_adapt"}


class _KindFloat(float):
    """A gain the controller table took from its kind's defaults (a plain float everywhere else).

    The mark lets `dataclasses.replace(c, kind=...)` give the new kind's defaults for the gains the
    scenario left out, while the gains it set (plain floats) stay.
    """

    __slots__ = ()


class _KindStr(str):
    """A choice taken from the kind's defaults (see `_KindFloat`)."""

    __slots__ = ()


def controller_additions(c: ControllerConfig) -> list[str]:
    """What a controller table adds to, or changes in, the paper's law and gains (eq. 46-50, Sec. 5).

    Empty for `kind = "paper"` with its defaults; ["baseline PD"] for the baseline. Each entry names the
    key and its value against the paper's (`"k_a 50 (paper 5)"`, `"sigma-modification adapt_leak 0.3"`).
    """
    if c.kind == "baseline":
        return ["baseline PD (not the paper's law)"]
    paper = CONTROLLER_KIND_DEFAULTS["paper"]
    out: list[str] = []
    if c.kind.endswith("_no_nn"):
        out.append("no NN term (eq. 50 off)")
    if c.kind.endswith("_no_adapt"):
        out.append("no adaptation (eq. 49 off)")
    for key in ("k_a", "k_v", "k_m", "k_c", "adapt_gain", "nn_gain"):
        if getattr(c, key) != paper[key]:
            out.append(f"{key} {getattr(c, key):g} (paper {paper[key]:g})")
    if c.adapt_coordinates != paper["adapt_coordinates"]:
        out.append(f"adapt_coordinates {c.adapt_coordinates} (paper: the L-scaled phi)")
    if c.adapt_leak > 0.0:
        out.append(f"sigma-modification adapt_leak {c.adapt_leak:g} on eq. 49")
    if c.k_o > 0.0:
        out.append(f"orientation term k_o {c.k_o:g} on eq. 47")
    if c.adapt_deadzone > 0.0:
        out.append(f"adaptation dead zone adapt_deadzone {c.adapt_deadzone:g}")
    if c.roll_compensation > 0.0:
        out.append(f"roll compensation roll_compensation {c.roll_compensation:g} on the actuators' axes")
    return out


def _by_kind(key: str) -> str:
    return ", ".join(f"{k}: {CONTROLLER_KIND_DEFAULTS[k][key]:g}" for k in ("paper", "paper_tuned"))


@dataclass(frozen=True)
class ControllerConfig:
    """Formation controller selection and gains (method.md §3, §4; paper Sec. 5).

    `kind = "paper"` is the paper's law with its Sec. 5 gains and nothing added; `paper_tuned` is the
    law retuned for the simulated vehicle, with a σ-modification on eq. 49, an orientation term on
    eq. 47 and roll compensation of τ̄ (README, "Controller"); `paper_tuned_no_nn` and
    `paper_tuned_no_adapt` are `paper_tuned` without eq. 50 or eq. 49. A gain left out takes its
    kind's default (each key's meaning gives paper's and paper_tuned's; the ablations and the
    baseline take paper_tuned's); a key the scenario gives overrides it, and
    `dataclasses.replace(c, kind=...)` gives the new kind's defaults for the keys the scenario left
    out. The safeguards (`freeze_when_saturated`, `pitch_guard`, `cos_floor`) are the same for every
    kind; the paper has no
    actuator limits, so it has none of them.
    """

    kind: str = _f(
        "baseline",
        "",
        "'paper' (the paper's law and gains), 'paper_tuned', 'baseline' (PD), 'paper_tuned_no_nn', "
        "'paper_tuned_no_adapt'. The old 'paper_no_nn' and 'paper_no_adapt' are errors naming these.",
        choices=CONTROLLER_KINDS,
    )
    k_a: float = _f(None, "N·s/m", f"k_a of eq. 46 ({_by_kind('k_a')}).", lo=0.0, hi=1e4)
    k_v: float = _f(None, "", f"k_v of eq. 47 ({_by_kind('k_v')}).", lo=0.0, hi=1e4)
    k_m: float = _f(None, "", f"k_m of eq. 48 ({_by_kind('k_m')}).", lo=0.0, hi=1e4)
    k_c: float = _f(
        None,
        "s/m",
        f"k_c of eq. 50 ({_by_kind('k_c')}); it caps the NN's steady output near ‖ψ‖²/k_c "
        "(README, Controller).",
        lo=0.0,
        hi=1e4,
    )
    k_o: float = _f(
        None,
        "1/s",
        f"Orientation keeping, a trivial-motion addition to eq. 47 ({_by_kind('k_o')}); README, Controller.",
        lo=0.0,
        hi=100.0,
    )
    adapt_gain: float = _f(
        None, "", f"Λ = this × I (eq. 49) in `adapt_coordinates` ({_by_kind('adapt_gain')}).", lo=0.0, hi=1e6
    )
    adapt_coordinates: str = _f(
        None,
        "",
        "The ϕ that Λ acts on: 'paper' (the paper's L-scaled ϕ = (m, I1/L², I2/L², D̄11, D̄12/L, ...), "
        "method.md §1) or 'unscaled' (ϕ in SI units: Λ 16× the paper's on six entries, 4× on four). "
        "paper: paper, paper_tuned: paper (unscaled until the added mass and physical cables).",
        choices=("paper", "unscaled"),
    )
    adapt_leak: float = _f(
        None, "1/s", f"σ-modification -σ ϕ̂ added to eq. 49 ({_by_kind('adapt_leak')}).", lo=0.0, hi=100.0
    )
    adapt_deadzone: float = _f(
        None,
        "m/s",
        "ϕ̂ is held (eq. 49 and its σ term off) while the vehicle's |ṽ| is below this "
        f"({_by_kind('adapt_deadzone')}).",
        lo=0.0,
        hi=10.0,
    )
    nn_gain: float = _f(
        None,
        "",
        f"S⁻¹ = this × I, the NN learning rate (eq. 50) ({_by_kind('nn_gain')}).",
        lo=0.0,
        lo_open=True,
        hi=1e6,
    )
    roll_compensation: float = _f(
        None,
        "",
        "The share of each vehicle's measured roll by which τ̄'s pitch and yaw torques are turned onto "
        "the body's actuators, an addition: the paper's model has no roll, and on a rolled hull the body's "
        "-y and z axes are not the model's pitch and yaw axes (method.md §3) "
        f"({_by_kind('roll_compensation')}).",
        lo=0.0,
        hi=1.0,
    )
    freeze_when_saturated: bool = _f(
        True, "", "Safeguard: a vehicle whose command was clipped or pitch-guarded does not adapt that tick."
    )
    pitch_guard: bool = _f(
        True,
        "",
        "Safeguard: past vehicle.max_pitch_deg the pitch torque pitches the vehicle back at least as "
        "hard as a restoring PD (method.md §3).",
    )
    cos_floor: float | None = _f(
        None,
        "",
        "Safeguard: floor on |cos θ| inside J (eq. 5); default cos(vehicle.max_pitch_deg).",
        lo=0.0,
        lo_open=True,
        hi=1.0,
    )
    baseline_kp: float = _f(8.0, "N/m", "Baseline PD proportional gain.", lo=0.0, hi=1e4)
    baseline_kd: float = _f(12.0, "N·s/m", "Baseline PD derivative gain.", lo=0.0, hi=1e4)

    def __post_init__(self) -> None:
        # a gain left out takes its kind's default (a kind not in the table fails in the loader's check)
        # (also one it took from another kind: `dataclasses.replace(c, kind=...)` passes those on)
        defaults = CONTROLLER_KIND_DEFAULTS.get(self.kind, CONTROLLER_KIND_DEFAULTS["paper_tuned"])
        for key, value in defaults.items():
            if getattr(self, key) is None or isinstance(getattr(self, key), _KindFloat | _KindStr):
                object.__setattr__(
                    self, key, _KindStr(value) if isinstance(value, str) else _KindFloat(value)
                )


@dataclass(frozen=True)
class DisturbanceConfig:
    """Random bounded disturbances on the vehicles (paper Sec. 5.3), seeded by the scenario's seed."""

    amplitude_n: float = _f(0.0, "N", "Bound of each force component (0 = off).", lo=0.0, hi=1000.0)
    period_s: float = _f(
        2.0, "s", "A new random value is drawn this often (held, smoothly blended).", lo=0.01, hi=1000.0
    )


# ------------------------------------------------------------------------------------------- sensing
# How the fleet senses, talks and acts (docs/model.md, "Sensing, links and thrusters"). Everything is off
# by default: `navigation.kind = "ideal"` hands the controllers the exact state, `comms.enabled` and
# `thrusters.enabled` are false, and a run is then the same, bit for bit, as one without these tables.
# The device defaults are datasheet-typical figures of the device class each table names.


@dataclass(frozen=True)
class NavigationConfig:
    """What the controllers are told of the fleet's state (docs/model.md, "Sensing, links and thrusters").

    `kind = "ideal"` (the default, the paper's assumption): the exact state from the physics every tick.
    `kind = "filter"`: each vehicle runs an error-state Kalman filter (15 states: position, velocity,
    attitude, accelerometer and gyro biases) on its IMU, aided by its DVL, depth sensor, heading sensor
    and USBL fixes ([sensors.*]); the payload node is tracked from its own USBL fixes by a
    constant-velocity Kalman filter. The controllers and the planner get the estimate; the truth goes
    to the observers (the log, the summary) only.
    """

    kind: str = _f(
        "ideal",
        "",
        "'ideal' (the exact state, every tick) or 'filter' (each vehicle's navigation filter on its "
        "sensors).",
        choices=("ideal", "filter"),
    )
    initial_position_std_m: float = _f(
        0.2,
        "m",
        "Std of each vehicle's (and the payload's) initial position error, per axis.",
        lo=0.0,
        hi=100.0,
    )
    initial_velocity_std_m_s: float = _f(
        0.02, "m/s", "Std of the initial velocity error, per axis.", lo=0.0, hi=10.0
    )
    initial_attitude_std_deg: float = _f(
        0.5, "deg", "Std of the initial roll and pitch errors.", lo=0.0, hi=30.0
    )
    initial_heading_std_deg: float = _f(2.0, "deg", "Std of the initial heading error.", lo=0.0, hi=180.0)
    payload_accel_std_m_s2: float = _f(
        0.05,
        "m/s²",
        "The payload tracker's model: white acceleration of this std per axis (its process noise).",
        lo=0.0,
        lo_open=True,
        hi=100.0,
    )


@dataclass(frozen=True)
class ImuConfig:
    """Each vehicle's IMU at its centre of mass: gyro and accelerometer, white noise plus a random-walk bias.

    Defaults: a MEMS IMU of the Xsens MTi-1 class (datasheet: gyro noise density 0.007 °/s/√Hz, bias
    instability 10 °/h; accelerometer noise density 120 µg/√Hz, bias instability 0.03 mg); the bias walks
    are those instabilities reached in 300 s (docs/model.md). The filter propagates at this rate.
    """

    rate_hz: float = _f(
        140.0,
        "Hz",
        "Sample rate; a whole multiple of sim.control_rate_hz that divides the physics rate 1/sim.timestep_s "
        "(each sample is its interval's increments, read at the physics steps).",
        lo=1.0,
        hi=10000.0,
    )
    gyro_noise_density: float = _f(
        1.22e-4,
        "rad/s/√Hz",
        "Gyro white noise (angle random walk); per-sample std × √rate_hz.",
        lo=0.0,
        hi=1.0,
    )
    gyro_bias_std: float = _f(4.85e-5, "rad/s", "Std of each gyro axis's bias at start.", lo=0.0, hi=1.0)
    gyro_bias_walk: float = _f(2.8e-6, "rad/s/√s", "Gyro bias random walk.", lo=0.0, hi=1.0)
    accel_noise_density: float = _f(
        1.18e-3, "m/s²/√Hz", "Accelerometer white noise (velocity random walk).", lo=0.0, hi=10.0
    )
    accel_bias_std: float = _f(
        2.94e-4, "m/s²", "Std of each accelerometer axis's bias at start.", lo=0.0, hi=10.0
    )
    accel_bias_walk: float = _f(1.7e-5, "m/s²/√s", "Accelerometer bias random walk.", lo=0.0, hi=10.0)
    latency_s: float = _f(0.0, "s", "Delay from a sample to the filter.", lo=0.0, hi=1.0)
    dropout: float = _f(
        0.0, "", "Probability that a sample is lost (the filter holds the last one).", lo=0.0, hi=0.5
    )


@dataclass(frozen=True)
class HeadingConfig:
    """Each vehicle's compass/AHRS heading φ (from +x towards +y).

    Defaults: a MEMS AHRS's magnetic heading (VectorNav VN-100 / Xsens MTi-3 class: 1-2° RMS).
    """

    enabled: bool = _f(True, "", "Whether the filter gets heading readings.")
    rate_hz: float = _f(10.0, "Hz", "Sample rate.", lo=0.01, hi=1000.0)
    noise_std_deg: float = _f(1.0, "deg", "White noise std.", lo=0.0, hi=90.0)
    bias_std_deg: float = _f(
        0.0, "deg", "Std of the bias at start (residual magnetic calibration).", lo=0.0, hi=90.0
    )
    bias_walk_deg: float = _f(0.0, "deg/√s", "Bias random walk.", lo=0.0, hi=10.0)
    latency_s: float = _f(0.01, "s", "Delay from a sample to the filter.", lo=0.0, hi=10.0)
    dropout: float = _f(0.0, "", "Probability that a sample is lost.", lo=0.0, hi=1.0)


@dataclass(frozen=True)
class DepthConfig:
    """Each vehicle's pressure depth sensor, reading its centre of mass's height z.

    Defaults: a 30-bar MEMS pressure sensor of the MS5837-30BA class (datasheet: 0.2 mbar, 2 mm of water,
    resolution); 1 cm of noise allows for the flow over the port.
    """

    enabled: bool = _f(True, "", "Whether the filter gets depth readings.")
    rate_hz: float = _f(10.0, "Hz", "Sample rate.", lo=0.01, hi=1000.0)
    noise_std_m: float = _f(0.01, "m", "White noise std.", lo=0.0, hi=100.0)
    bias_std_m: float = _f(
        0.0, "m", "Std of the bias at start (atmospheric pressure, density).", lo=0.0, hi=100.0
    )
    bias_walk_m: float = _f(0.0, "m/√s", "Bias random walk.", lo=0.0, hi=10.0)
    latency_s: float = _f(0.02, "s", "Delay from a sample to the filter.", lo=0.0, hi=10.0)
    dropout: float = _f(0.0, "", "Probability that a sample is lost.", lo=0.0, hi=1.0)


@dataclass(frozen=True)
class DvlConfig:
    """Each vehicle's Doppler velocity log: its body-frame velocity over the sea floor, while in bottom lock.

    Defaults: a 1 MHz four-beam DVL of the Water Linked A50 class (datasheet: 0.05-50 m altitude, 4-26 Hz
    ping rate, ±0.1 cm/s long-term accuracy); 1 cm/s single-ping noise per axis is an estimate.
    """

    enabled: bool = _f(True, "", "Whether the filter gets DVL readings.")
    rate_hz: float = _f(5.0, "Hz", "Ping rate.", lo=0.01, hi=1000.0)
    noise_std_m_s: float = _f(0.01, "m/s", "White noise std per body axis.", lo=0.0, hi=10.0)
    latency_s: float = _f(0.05, "s", "Delay from a ping to the filter.", lo=0.0, hi=10.0)
    dropout: float = _f(0.02, "", "Probability that a ping in range gives no velocity.", lo=0.0, hi=1.0)
    seafloor_z_m: float = _f(
        -40.0,
        "m",
        "Height of the (flat) sea floor; the altitude is z − this.",
        lo=-COORD_LIMIT_M,
        hi=COORD_LIMIT_M,
    )
    min_altitude_m: float = _f(0.05, "m", "Bottom lock below this altitude is lost.", lo=0.0, hi=1e4)
    max_altitude_m: float = _f(
        50.0, "m", "Bottom lock above this altitude is lost.", lo=0.0, lo_open=True, hi=1e4
    )


@dataclass(frozen=True)
class UsblConfig:
    """Acoustic position fixes of each vehicle and of the payload, from a USBL transceiver at the surface.

    The fix's noise grows with the slant range r: std √(floor² + (fraction·r)²) per axis; it reaches the
    vehicle latency_s + 2r/sound speed after it was taken (the reply's travel, the processing and the
    telemetry back). Defaults: a compact USBL of the Water Linked Underwater GPS / Blueprint SeaTrac class
    (about 1 % of slant range; high-end systems quote 0.1 %), one fix a second.
    """

    enabled: bool = _f(True, "", "Whether the filters get USBL fixes.")
    rate_hz: float = _f(1.0, "Hz", "Fix rate (each vehicle and the payload).", lo=0.001, hi=100.0)
    noise_floor_m: float = _f(0.3, "m", "Noise std at zero range, per axis.", lo=0.0, hi=1000.0)
    noise_fraction: float = _f(0.01, "", "Noise std per metre of slant range, per axis.", lo=0.0, hi=1.0)
    latency_s: float = _f(
        1.0, "s", "Processing and telemetry delay, added to the travel time.", lo=0.0, hi=60.0
    )
    dropout: float = _f(0.1, "", "Probability that a fix is lost.", lo=0.0, hi=1.0)
    reference_m: Vec3 = _f(
        (25.0, 25.0, 60.0),
        "m",
        "The transceiver's position (a ship at the surface).",
        lo=-COORD_LIMIT_M,
        hi=COORD_LIMIT_M,
    )
    sound_speed_m_s: float = _f(1500.0, "m/s", "Speed of sound.", lo=1000.0, hi=2000.0)


@dataclass(frozen=True)
class LoadCellConfig:
    """A load cell at each vehicle's tow point, reading its cable's tension (reported in the Measurement).

    Defaults: a submersible 2 kN S-beam load cell (±0.03 % of full scale: 0.6 N).
    """

    enabled: bool = _f(True, "", "Whether the controllers get load-cell readings.")
    rate_hz: float = _f(20.0, "Hz", "Sample rate.", lo=0.01, hi=1000.0)
    noise_std_n: float = _f(0.6, "N", "White noise std.", lo=0.0, hi=1e4)
    latency_s: float = _f(0.0, "s", "Delay from a sample to the controller.", lo=0.0, hi=10.0)
    dropout: float = _f(0.0, "", "Probability that a sample is lost.", lo=0.0, hi=1.0)


@dataclass(frozen=True)
class SensorsConfig:
    """The devices each vehicle carries (used with `navigation.kind = "filter"`), one table per device."""

    noise_scale: float = _f(
        1.0,
        "",
        "Multiplies every device's noise std, bias std and bias walk (for robustness sweeps).",
        lo=0.0,
        hi=1000.0,
    )
    imu: ImuConfig = field(default_factory=ImuConfig)
    heading: HeadingConfig = field(default_factory=HeadingConfig)
    depth: DepthConfig = field(default_factory=DepthConfig)
    dvl: DvlConfig = field(default_factory=DvlConfig)
    usbl: UsblConfig = field(default_factory=UsblConfig)
    load_cell: LoadCellConfig = field(default_factory=LoadCellConfig)


@dataclass(frozen=True)
class CommsConfig:
    """Acoustic links between the vehicles (docs/model.md, "Sensing, links and thrusters").

    With `enabled`, each vehicle broadcasts its estimated state, and the surface station the payload's,
    in its own TDMA slot, `rate_hz` times a second; each packet reaches each other vehicle (or is lost,
    independently per receiver) latency_s + 8·packet_bytes/bitrate_bps + distance/sound speed after it
    was sent. A vehicle's controller sees its neighbours and the payload as last received, with their
    age (extrapolated over it by their velocities with `extrapolate`). Defaults: a low-rate acoustic
    modem (a few hundred bit/s to ~1 kbit/s, robust FSK/PSK: WHOI Micro-Modem, EvoLogics S2C classes)
    with 1 s of processing delay and 10 % packet loss.
    """

    enabled: bool = _f(False, "", "Whether the controllers see their neighbours through the links.")
    rate_hz: float = _f(0.5, "Hz", "Packets per second from each sender.", lo=0.001, hi=100.0)
    latency_s: float = _f(1.0, "s", "Processing and queueing delay of a packet.", lo=0.0, hi=60.0)
    loss: float = _f(0.1, "", "Probability that a packet is lost on its way to one receiver.", lo=0.0, hi=1.0)
    packet_bytes: int = _f(32, "B", "Packet size (state, stamp, header, checksum).", lo=1, hi=100000)
    bitrate_bps: float = _f(1000.0, "bit/s", "The modem's bit rate.", lo=1.0, hi=1e7)
    sound_speed_m_s: float = _f(1500.0, "m/s", "Speed of sound.", lo=1000.0, hi=2000.0)
    extrapolate: bool = _f(True, "", "Extrapolate a received state over its age by its velocities.")


@dataclass(frozen=True)
class ThrustersConfig:
    """Each vehicle's four stern thrusters (docs/model.md, "Sensing, links and thrusters").

    Four thrusters along the body's x axis at the stern, at ±arm_m across (port, starboard) and up and
    down (top, bottom): the sum of their thrusts is the surge force, the difference of the top and bottom
    ones the pitch torque, of the port and starboard ones the yaw torque; τ̄ is allocated to them by the
    minimum-norm pseudo-inverse. Each turns at a normalised speed n in [-1, 1] with thrust
    T = T_max·n|n| (T_max forward or reverse); n follows its command (0 inside the ESC's dead band) as a
    first-order lag, rate-limited. Electrical power max_power_w·|n|³. Defaults: Blue Robotics T200 at 16 V
    (datasheet: 5.25 kgf forward, 4.1 kgf reverse, ~390 W full throttle; Basic ESC dead band ±25 µs of
    ±400 µs); the time constant and the rate limit are estimates for a small brushless thruster.
    """

    enabled: bool = _f(
        False, "", "Whether τ̄ goes through the thrusters (else it acts at once, as commanded)."
    )
    time_constant_s: float = _f(
        0.1, "s", "First-order time constant of the rotor speed.", lo=0.0, lo_open=True, hi=10.0
    )
    max_thrust_forward_n: float = _f(51.5, "N", "Thrust at full forward speed.", lo=0.0, lo_open=True, hi=1e5)
    max_thrust_reverse_n: float = _f(40.2, "N", "Thrust at full reverse speed.", lo=0.0, lo_open=True, hi=1e5)
    deadband: float = _f(
        0.0625, "", "Speed commands below this fraction of full speed give 0.", lo=0.0, hi=0.5
    )
    max_rate_per_s: float = _f(
        8.0, "1/s", "Largest |dn/dt| (full reversal, -1 to 1, in 2/this s).", lo=0.0, lo_open=True, hi=1e4
    )
    max_power_w: float = _f(390.0, "W", "Electrical power at full speed.", lo=0.0, hi=1e6)
    arm_m: float = _f(
        0.2, "m", "Distance of each thruster from the hull's axis.", lo=0.0, lo_open=True, hi=10.0
    )


@dataclass(frozen=True)
class ObstacleConfig:
    """One obstacle (method.md §5, eq. 12-13): Γ(p) = |Δx/a|^2α + |Δy/b|^2β + |Δz/c|^2γ."""

    name: str = _f("", "", "Unique name (required).")
    shape: str = _f(
        "sphere",
        "",
        "'sphere', 'cylinder', 'cone', 'box' (default exponents) or 'custom'.",
        choices=("sphere", "cylinder", "cone", "box", "custom"),
    )
    center_m: Vec3 = _f(
        (0.0, 0.0, 0.0),
        "m",
        "Centre at t = 0 (for motion 'path', taken from the path).",
        lo=-COORD_LIMIT_M,
        hi=COORD_LIMIT_M,
    )
    size_m: Vec3 = _f((1.0, 1.0, 1.0), "m", "Semi-axes a, b, c.", lo=SIZE_MIN_M, hi=SIZE_MAX_M)
    exponents: Vec3 | None = _f(
        None,
        "",
        "α, β, γ; default by shape: sphere 1,1,1; cylinder 1,1,4; cone 1,1,0.5; box 4,4,4.",
        lo=EXPONENT_MIN,
        hi=EXPONENT_MAX,
    )
    rho0: float | None = _f(None, "", "ρ0 (default: planner.rho0).", lo=0.0, lo_open=True, hi=100.0)
    sigma0: float | None = _f(None, "", "σ0 (default: planner.sigma0).", lo=0.0, lo_open=True, hi=100.0)
    reaction_lambda: float | None = _f(
        None, "", "λ (default: planner.reaction_lambda).", lo=0.0, lo_open=True, hi=100.0
    )
    motion: str = _f(
        "static",
        "",
        "'static', 'linear', 'circular' or 'path'.",
        choices=("static", "linear", "circular", "path"),
    )
    velocity_m_s: Vec3 = _f(
        (0.0, 0.0, 0.0),
        "m/s",
        "Velocity for motion = 'linear'.",
        lo=-SPEED_LIMIT_M_S,
        hi=SPEED_LIMIT_M_S,
    )
    orbit_center_m: Vec3 = _f(
        (0.0, 0.0, 0.0),
        "m",
        "Orbit centre for motion = 'circular' (horizontal circle).",
        lo=-COORD_LIMIT_M,
        hi=COORD_LIMIT_M,
    )
    angular_rate_rad_s: float = _f(0.0, "rad/s", "Orbit rate for motion = 'circular'.", lo=-10.0, hi=10.0)
    path_times_s: tuple[float, ...] = _f((), "s", "Increasing times for motion = 'path'.", lo=-1e7, hi=1e7)
    path_points_m: tuple[Vec3, ...] = _f(
        (), "m", "Positions at path_times_s (held after the last).", lo=-COORD_LIMIT_M, hi=COORD_LIMIT_M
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


_DEFAULT_EXPONENTS = {
    "sphere": (1.0, 1.0, 1.0),
    "cylinder": (1.0, 1.0, 4.0),
    "cone": (1.0, 1.0, 0.5),
    "box": (4.0, 4.0, 4.0),
}


def _short(value: Any, limit: int = 40) -> str:
    """repr(value) cut to about `limit` characters: a huge bad value must not flood the error line."""
    try:
        r = repr(value)
    except (RecursionError, ValueError):  # a deeply nested array, an integer of > 4300 digits
        return f"a {type(value).__name__}"
    return r if len(r) <= limit else f"{r[: limit - 3]}... ({len(r)} characters)"


def _bad_char(text: str) -> str | None:
    """The first control character (Unicode Cc: newline, tab, NUL, ...) or lone surrogate in text."""
    for ch in text:
        if unicodedata.category(ch) in ("Cc", "Cs"):
            return ch
    return None


def _typename(tp: Any) -> str:
    if tp is float:
        return "a number"
    if tp is int:
        return "an integer"
    if tp is str:
        return "a string"
    if tp is bool:
        return "true or false"
    if tp == Vec3:
        return "an array of 3 numbers"
    return str(tp)


def _plain(value: Any) -> Any:
    """numpy scalars and arrays as the Python values they hold (np.int64(3) -> 3, an array -> a list),
    so that the API takes them wherever it takes Python's (numpy itself is not imported here)."""
    if type(value).__module__ == "numpy" and hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value] if any(type(v).__module__ == "numpy" for v in value) else value
    return value


def _number(value: Any, file: str, key: str, integer: bool = False) -> float | int:
    value = _plain(value)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ScenarioError(
            file, key, f"expected {'an integer' if integer else 'a number'}, got {_short(value)}"
        )
    if integer and not isinstance(value, int):
        raise ScenarioError(file, key, f"expected an integer, got {_short(value)}")
    if isinstance(value, int) and abs(value) > 2**63:  # no field takes more; float() would overflow
        raise ScenarioError(file, key, f"expected a number of at most 19 digits, got {_short(value)}")
    if not math.isfinite(value):
        raise ScenarioError(file, key, f"expected a finite number, got {_short(value)}")
    return int(value) if integer else float(value)


def _convert(tp: Any, value: Any, file: str, key: str) -> Any:
    value = _plain(value)
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        return _convert(args[0], value, file, key)
    if tp is float:
        return _number(value, file, key)
    if tp is int:
        return _number(value, file, key, integer=True)
    if tp is str:
        if not isinstance(value, str):
            raise ScenarioError(file, key, f"expected a string, got {_short(value)}")
        bad = _bad_char(value)
        if bad is not None:
            # a newline in a name makes the run's own log unreadable; a NUL ends a MuJoCo name early
            raise ScenarioError(
                file,
                key,
                f"expected a string without control characters, got {ascii(bad)} in {_short(value)}",
            )
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ScenarioError(file, key, f"expected true or false, got {_short(value)}")
        return value
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, list | tuple):
            raise ScenarioError(file, key, f"expected an array, got {_short(value)}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], v, file, f"{key}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise ScenarioError(file, key, f"expected an array of {len(args)} numbers, got {_short(value)}")
        return tuple(
            _convert(a, v, file, f"{key}[{i}]") for i, (a, v) in enumerate(zip(args, value, strict=True))
        )
    if dataclasses.is_dataclass(tp):
        return _build(tp, value, file, key)
    raise TypeError(f"unsupported field type {tp!r}")  # a programming error, not bad input


def _check_range(f: dataclasses.Field, value: Any, file: str, key: str) -> None:
    m = f.metadata
    if m.get("choices") and value in CONTROLLER_KINDS_RENAMED and f.name == "kind":
        raise ScenarioError(
            file,
            key,
            f"{value!r} was renamed {CONTROLLER_KINDS_RENAMED[value]!r} (the tuned law without one part)",
        )
    if m.get("choices") and value not in m["choices"]:
        raise ScenarioError(file, key, f"expected one of {', '.join(m['choices'])}; got {_short(value)}")
    if isinstance(value, tuple):  # a vector or a list of them: the range holds for every component
        for i, v in enumerate(value):
            _check_range(f, v, file, f"{key}[{i}]")
        return
    if isinstance(value, int | float) and not isinstance(value, bool):
        lo, hi = m.get("lo"), m.get("hi")
        if lo is not None and (value <= lo if m.get("lo_open") else value < lo):
            raise ScenarioError(
                file, key, f"expected a value {'>' if m.get('lo_open') else '≥'} {lo}, got {_short(value)}"
            )
        if hi is not None and value > hi:
            raise ScenarioError(file, key, f"expected a value ≤ {hi}, got {_short(value)}")


# keys that once existed: a file naming one gets what replaced it
REMOVED_KEYS = {
    "sim.cable_timeconst_s": (
        "no longer a key: the cables' stiffness is physical (a solver time constant set it before); "
        "give cable.axial_stiffness_n (EA, N) and cable.axial_damping_ns (C, N·s)"
    ),
}


def _build(cls: type, table: Any, file: str, prefix: str) -> Any:
    if not isinstance(table, dict):
        raise ScenarioError(file, prefix, f"expected a table, got {_short(table)}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if not f.metadata.get("internal")}
    kwargs: dict[str, Any] = {}
    for k, v in table.items():
        key = f"{prefix}.{k}" if prefix else k
        if k not in fields:
            if key in REMOVED_KEYS:
                raise ScenarioError(file, key, REMOVED_KEYS[key])
            shown = key if len(key) <= 60 and _bad_char(key) is None else _short(key, 60)
            raise ScenarioError(file, shown, f"unknown key (expected one of: {', '.join(fields)})")
        f = fields[k]
        tp = hints[k]
        if typing.get_origin(tp) is tuple and dataclasses.is_dataclass(typing.get_args(tp)[0]):
            item = typing.get_args(tp)[0]
            if not isinstance(v, list):
                raise ScenarioError(file, key, f"expected an array of tables ([[{k}]]), got {_short(v)}")
            if k == "obstacles" and len(v) > MAX_OBSTACLES:
                raise ScenarioError(
                    file, key, f"expected at most {MAX_OBSTACLES} obstacles (MuJoCo's memory), got {len(v)}"
                )
            kwargs[k] = tuple(_build(item, t, file, f"{key}[{i}]") for i, t in enumerate(v))
            continue
        val = _convert(tp, v, file, key)
        _check_range(f, val, file, key)
        kwargs[k] = val
    return cls(**kwargs)


CABLE_OMEGA_DT_MAX = 1.0  # ω·dt of the cables' fastest axial mode: snatch peaks within ~5 % (docs/model.md)


def cable_axial_omega(sc: Scenario) -> float:
    """The cables' fastest axial mode, rad/s (an upper estimate).

    ω² = (EA/L_min)·(1/m_v + N/m_p), L_min the shortest length the scenario's cable events leave and
    m_v, m_p the effective masses a cable meets at the tow point and at the hook: a pull across the
    vehicle's boom (lever r = hand_offset_m) also turns the hull, 1/m_v = 1/m + r²/I_pitch (~1.2 kg
    for the shipped vehicle), and likewise at the payload's hook. Rigid-body values: added mass only
    slows the mode.
    """
    taken_up = sum(min(0.0, e.value) for e in sc.events if e.type == "cable_length_change")
    shortest = sc.cable.length_m + taken_up
    k = sc.cable.axial_stiffness_n / max(shortest, 0.1)
    r = sc.vehicle.hand_offset_m
    inv_v = 1.0 / VEHICLE_MASS_KG + r * r / min(VEHICLE_INERTIA_KGM2[1:])
    inv_p = 1.0 / PAYLOAD_MASS_KG + PAYLOAD_HOOK_HEIGHT_M**2 / min(PAYLOAD_INERTIA_KGM2[:2])
    return math.sqrt(k * (inv_v + N_VEHICLES * inv_p))


CABLE_DAMPING_TIME_MAX_S = 0.1  # C/EA: the clamped dashpot pulls a slack cable C/EA·ℓ̇ early (docs/model.md)


def _check_cable_timestep(file: str, sc: Scenario) -> None:
    """The explicit part of the cable law (its stiffness) must resolve the cables' axial mode."""
    tau = sc.cable.axial_damping_ns / sc.cable.axial_stiffness_n
    if tau > CABLE_DAMPING_TIME_MAX_S:
        raise ScenarioError(
            file,
            "cable.axial_damping_ns",
            f"expected at most {CABLE_DAMPING_TIME_MAX_S:g} s × axial_stiffness_n "
            f"({CABLE_DAMPING_TIME_MAX_S * sc.cable.axial_stiffness_n:g} N·s): a dashpot that slow pulls "
            f"a slack cable C/EA·ℓ̇ before it is taut, got {sc.cable.axial_damping_ns:g} N·s",
        )
    omega = cable_axial_omega(sc)
    dt = sc.sim.timestep_s
    if omega * dt > CABLE_OMEGA_DT_MAX:
        raise ScenarioError(
            file,
            "sim.timestep_s",
            f"expected at most {CABLE_OMEGA_DT_MAX / omega:.3g} s for cables with "
            f"axial_stiffness_n = {sc.cable.axial_stiffness_n:g} N on {sc.cable.length_m:g} m "
            f"(axial mode {omega:.0f} rad/s, ω·dt ≤ {CABLE_OMEGA_DT_MAX}), got {dt:g} s",
        )


LINE_OMEGA_DT_MAX = 1.0  # ω·dt of a cable with mass's fundamental modes (docs/model.md, "Cables with mass")
LINE_NODE_MASS_MIN_KG = 1e-9  # a cable node's mass: MuJoCo refuses a moving body below mjMINVAL (1e-15 kg)
LINE_ADDED_MASS_COEF = 1.0  # C_an of sim/cable_line.MORISON: the line's transverse inertia in water
# h·(h·EA/ℓ + C/ℓ) over a node's mass μℓ: the implicit step's axial stiffness (sim/cable_line) against the
# inertia it acts on. Measured on single_lift: the shipped line runs with 25 segments (2.1e4) at the
# shipped step and diverges with 30 (3.1e4); 40 segments spike at half the step (2.0e4) and run at a
# quarter (8.1e3): 1.7e4 takes 22 segments of the shipped line at the shipped step
LINE_STIFFNESS_RATIO_MAX = 1.7e4


def cable_line_modes(sc: Scenario) -> tuple[float, float, float]:
    """(ω_axial, ζ_axial, ω_transverse), rad/s and 1, of a cable with mass's fundamental modes.

    Axial: the line alone between fixed ends, ω = (π/L)·√(EA/μ), damping ratio ζ = (C/EA)·ω/2 (its
    Kelvin–Voigt damping; ζ ≥ 1: overdamped, the implicit step relaxes it as it should whatever the
    step). Transverse: a taut string at the cable's tension_threshold_n (the tension the scenario counts
    as high), ω = (π/L)·√(T/μ_n), μ_n = μ + C_an·ρ·π d²/4 with the water moving with it.
    """
    cab = sc.cable
    rho = sc.water.density_kg_m3
    w_ax = math.pi / cab.length_m * math.sqrt(cab.axial_stiffness_n / cab.mass_per_m_kg)
    zeta = cab.axial_damping_ns / cab.axial_stiffness_n * w_ax / 2.0
    mu_n = cab.mass_per_m_kg + LINE_ADDED_MASS_COEF * rho * math.pi * cab.diameter_m**2 / 4.0
    w_tr = math.pi / cab.length_m * math.sqrt(max(cab.tension_threshold_n, 0.0) / mu_n)
    return w_ax, zeta, w_tr


def _check_cable_segments(file: str, sc: Scenario) -> None:
    """A cable with segments (docs/model.md, "Cables with mass"): n lumped segments between n + 1 nodes,
    so n ≥ 2, each segment longer than the line is thick, each node heavier than MuJoCo's floor, a
    timestep at which the implicit step holds (LINE_STIFFNESS_RATIO_MAX), and one that resolves the
    line's own fundamental modes (`cable_line_modes`): the transverse one, and the axial one unless it
    is overdamped."""
    n, cab = sc.cable.segments, sc.cable
    if n == 0:
        return
    if n == 1:
        raise ScenarioError(file, "cable.segments", "expected 0 (a massless tendon) or at least 2, got 1")
    if cab.diameter_m >= cab.length_m / n:
        raise ScenarioError(
            file,
            "cable.segments",
            f"expected segments longer than the cable's diameter ({cab.diameter_m:g} m): at most "
            f"{int(cab.length_m / cab.diameter_m) - 1} segments on {cab.length_m:g} m, got {n}",
        )
    if cab.mass_per_m_kg * cab.length_m / (2 * n) < LINE_NODE_MASS_MIN_KG:
        raise ScenarioError(
            file,
            "cable.mass_per_m_kg",
            f"expected at least {2 * n * LINE_NODE_MASS_MIN_KG / cab.length_m:.3g} kg/m for {n} segments on "
            f"{cab.length_m:g} m (an end node of {LINE_NODE_MASS_MIN_KG:g} kg), got {cab.mass_per_m_kg:g}",
        )
    w_ax, zeta, w_tr = cable_line_modes(sc)
    dt = sc.sim.timestep_s
    ell = cab.length_m / n
    ratio = dt * (dt * cab.axial_stiffness_n + cab.axial_damping_ns) / (cab.mass_per_m_kg * ell * ell)
    if ratio > LINE_STIFFNESS_RATIO_MAX:
        # the step, and the segment count, at which the ratio is LINE_STIFFNESS_RATIO_MAX
        a, b = cab.axial_stiffness_n, cab.axial_damping_ns
        c = LINE_STIFFNESS_RATIO_MAX * cab.mass_per_m_kg * ell * ell
        h_max = (-b + math.sqrt(b * b + 4.0 * a * c)) / (2.0 * a)
        n_max = int(n * math.sqrt(LINE_STIFFNESS_RATIO_MAX / ratio))  # the ratio grows as n²
        raise ScenarioError(
            file,
            "sim.timestep_s",
            f"expected at most {h_max:.3g} s for {n} segments of {ell:.3g} m of this cable (or at most "
            f"{n_max} segments at {dt:g} s): its segments' axial stiffness and damping, taken implicitly, "
            f"would be {ratio:.3g} times a node's mass, more than {LINE_STIFFNESS_RATIO_MAX:g}, got {dt:g} s",
        )
    if zeta < 1.0 and w_ax * dt > LINE_OMEGA_DT_MAX:
        raise ScenarioError(
            file,
            "sim.timestep_s",
            f"expected at most {LINE_OMEGA_DT_MAX / w_ax:.3g} s for a cable with mass whose own axial mode "
            f"({w_ax:.0f} rad/s) is underdamped (ζ = {zeta:.2g}; or axial_damping_ns of at least "
            f"{2.0 * cab.axial_stiffness_n / w_ax:.3g} N·s), got {dt:g} s",
        )
    if w_tr * dt > LINE_OMEGA_DT_MAX:
        raise ScenarioError(
            file,
            "sim.timestep_s",
            f"expected at most {LINE_OMEGA_DT_MAX / w_tr:.3g} s for a cable with mass whose transverse mode "
            f"at tension_threshold_n = {cab.tension_threshold_n:g} N is {w_tr:.0f} rad/s, got {dt:g} s",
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


COMMS_SENDERS = N_VEHICLES + 1  # the vehicles and the surface station (the payload's track) share the channel


def comms_airtime_s(c: CommsConfig) -> float:
    """Seconds one packet occupies the acoustic channel: 8·packet_bytes / bitrate_bps."""
    return 8.0 * c.packet_bytes / c.bitrate_bps


def _check_sensing(file: str, sc: Scenario) -> None:
    """The filter steps on the IMU's clock, the control ticks on it too; the TDMA slots must fit a frame."""
    imu = sc.sensors.imu
    if sc.navigation.kind == "filter":
        ratio = imu.rate_hz / sc.sim.control_rate_hz
        per = 1.0 / (sc.sim.timestep_s * imu.rate_hz)
        if (
            abs(ratio - round(ratio)) > 1e-9
            or round(ratio) < 1
            or abs(per - round(per)) > 1e-9
            or round(per) < 1
        ):
            raise ScenarioError(
                file,
                "sensors.imu.rate_hz",
                f"expected a whole multiple of sim.control_rate_hz ({sc.sim.control_rate_hz:g} Hz) that "
                f"divides the physics rate ({1.0 / sc.sim.timestep_s:g} Hz): the IMU samples the physics "
                f"steps and the navigation filter steps on the control ticks, got {imu.rate_hz:g} Hz",
            )
        for name in ("heading", "depth", "dvl", "usbl", "load_cell"):
            dev = getattr(sc.sensors, name)
            if dev.enabled and dev.rate_hz > sc.sim.control_rate_hz * (1 + 1e-12):
                raise ScenarioError(
                    file,
                    f"sensors.{name}.rate_hz",
                    f"expected at most sim.control_rate_hz ({sc.sim.control_rate_hz:g} Hz): the aiding "
                    f"devices sample on the control clock, got {dev.rate_hz:g} Hz",
                )
    dvl = sc.sensors.dvl
    if dvl.min_altitude_m >= dvl.max_altitude_m:
        raise ScenarioError(
            file,
            "sensors.dvl.min_altitude_m",
            f"expected less than max_altitude_m ({dvl.max_altitude_m:g} m), got {dvl.min_altitude_m:g} m",
        )
    c = sc.comms
    if c.enabled:
        load = COMMS_SENDERS * c.rate_hz * comms_airtime_s(c)
        if load > 1.0:
            raise ScenarioError(
                file,
                "comms.rate_hz",
                f"expected at most {1.0 / (COMMS_SENDERS * comms_airtime_s(c)):.3g} Hz: {COMMS_SENDERS} "
                f"senders of {c.packet_bytes} B packets at {c.bitrate_bps:g} bit/s "
                f"({comms_airtime_s(c):.3g} s each) must fit in one TDMA frame, got {c.rate_hz:g} Hz",
            )


def _validate(sc: Scenario, file: str) -> Scenario:
    """Checks that span several fields."""
    steps = 1.0 / (sc.sim.timestep_s * sc.sim.control_rate_hz)
    if abs(steps - round(steps)) > 1e-9 or round(steps) < 1:
        raise ScenarioError(
            file,
            "sim.control_rate_hz",
            f"expected a rate whose period is a whole number of timesteps "
            f"({sc.sim.timestep_s} s), got {sc.sim.control_rate_hz} Hz ({steps:.4g} steps)",
        )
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
    ratio = sc.sim.control_rate_hz / sc.sim.log_rate_hz
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise ScenarioError(
            file,
            "sim.log_rate_hz",
            f"expected a rate dividing control_rate_hz "
            f"({sc.sim.control_rate_hz} Hz), got {sc.sim.log_rate_hz} Hz",
        )
    half = sc.formation.side_m * 2**-0.5
    hook = DOUBLE_HOOK_HALF_SPACING_M if sc.payload.variant == "double" else 0.0
    if sc.cable.length_m <= half + hook + 0.05:
        raise ScenarioError(
            file,
            "cable.length_m",
            f"expected a cable longer than the distance from a vehicle to "
            f"its hook in plan view ({half + hook:.3f} m), got {sc.cable.length_m}",
        )
    _check_cable_timestep(file, sc)
    _check_cable_segments(file, sc)
    _check_ballast(file, sc)
    _check_sensing(file, sc)
    names: set[str] = set()
    obstacles = []
    for i, o in enumerate(sc.obstacles):
        key = f"obstacles[{i}]"
        if not o.name:
            raise ScenarioError(file, f"{key}.name", "expected a non-empty name")
        if o.name in names:
            raise ScenarioError(file, f"{key}.name", f"expected a unique name, got a second {o.name!r}")
        names.add(o.name)
        if any(s <= 0 for s in o.size_m):
            raise ScenarioError(file, f"{key}.size_m", f"expected three sizes > 0, got {list(o.size_m)}")
        exps = o.exponents
        if exps is None:
            if o.shape == "custom":
                raise ScenarioError(file, f"{key}.exponents", "expected exponents for shape 'custom'")
            exps = _DEFAULT_EXPONENTS[o.shape]
        if any(e <= 0 for e in exps):
            raise ScenarioError(file, f"{key}.exponents", f"expected three exponents > 0, got {list(exps)}")
        a, b, _ = o.size_m
        al, be, ga = exps
        rules = {
            "sphere": (al == be == ga == 1 and a == b == o.size_m[2], "α=β=γ=1 and a=b=c"),
            "cylinder": (al == be == 1 and ga > 1 and a == b, "α=β=1, γ>1 and a=b"),
            "cone": (al == be == 1 and 0 < ga < 1 and a == b, "α=β=1, 0<γ<1 and a=b"),
            "box": (al > 1 and be > 1 and ga > 1, "α, β, γ > 1"),
            "custom": (True, ""),
        }
        ok, rule = rules[o.shape]
        if not ok:
            raise ScenarioError(
                file,
                key,
                f"expected a {o.shape} to have {rule} (eq. 13), got size "
                f"{list(o.size_m)} and exponents {list(exps)}",
            )
        if o.motion == "path":
            t, pts = o.path_times_s, o.path_points_m
            if len(t) < 2 or len(t) != len(pts):
                raise ScenarioError(
                    file,
                    f"{key}.path_points_m",
                    "expected at least two points, one per "
                    f"path_times_s entry; got {len(pts)} points and {len(t)} times",
                )
            if any(t1 <= t0 for t0, t1 in zip(t, t[1:], strict=False)):
                raise ScenarioError(file, f"{key}.path_times_s", f"expected increasing times, got {list(t)}")
            # the path, not center_m, says where the obstacle is at t = 0 (held before the first time)
            o = dataclasses.replace(o, center_m=_path_at(t, pts, 0.0))
        if o.motion == "circular" and o.angular_rate_rad_s == 0:
            raise ScenarioError(
                file, f"{key}.angular_rate_rad_s", "expected a nonzero rate for motion 'circular'"
            )
        obstacles.append(
            dataclasses.replace(
                o,
                exponents=(float(exps[0]), float(exps[1]), float(exps[2])),
                rho0=o.rho0 if o.rho0 is not None else sc.planner.rho0,
                sigma0=o.sigma0 if o.sigma0 is not None else sc.planner.sigma0,
                reaction_lambda=o.reaction_lambda
                if o.reaction_lambda is not None
                else sc.planner.reaction_lambda,
            )
        )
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
    return dataclasses.replace(sc, obstacles=tuple(obstacles))


def _path_at(times: tuple[float, ...], points: tuple[Vec3, ...], t: float) -> Vec3:
    """Linear interpolation along a path, held at its ends."""
    if t <= times[0]:
        return points[0]
    for (t0, p0), (t1, p1) in zip(
        zip(times, points, strict=True), zip(times[1:], points[1:], strict=True), strict=False
    ):
        if t <= t1:
            w = (t - t0) / (t1 - t0)
            return (p0[0] + w * (p1[0] - p0[0]), p0[1] + w * (p1[1] - p0[1]), p0[2] + w * (p1[2] - p0[2]))
    return points[-1]


def parse_scenario(data: dict[str, Any], file: str | Path = "<scenario>") -> Scenario:
    """Validate a parsed TOML table into a `Scenario`.

    Raises:
        ScenarioError: naming the file, the key and what was expected.
    """
    try:
        sc = _build(Scenario, data, str(file), "")
    except RecursionError:  # a table nested thousands deep, handed over already parsed
        raise ScenarioError(file, "", "expected a scenario table, got one nested too deeply") from None
    if not sc.name:
        sc = dataclasses.replace(sc, name=Path(str(file)).stem)
    return dataclasses.replace(_validate(sc, str(file)), source=str(file))


def load_scenario(path: str | Path, overrides: Mapping[str, Any] | None = None) -> Scenario:
    """Read and validate a scenario file (a path, or a shipped scenario's name such as 'single_lift').

    The file must be a regular file of at most `MAX_FILE_BYTES` (a device such as /dev/zero or a
    FIFO would be read until memory runs out, or block).

    Args:
        path: a file path or a shipped scenario's name.
        overrides: dotted keys and their values, applied to the file's tables before validation
            and validated exactly like the file (`{"controller.k_a": 14.0, "duration_s": 60.0,
            "obstacles[0].center_m": [1, 2, 3]}`).

    Raises:
        ScenarioError: for a missing or unreadable file, bad TOML, or any invalid field or override.
        TypeError: `overrides` is not a mapping (dict, or any `collections.abc.Mapping`).
    """
    from uuvtransport.paths import scenario_path

    if overrides is not None:
        _check_overrides(overrides)  # before the file is read: a list of pairs is not a mapping
    try:
        p = scenario_path(path)
        st = os.stat(p)  # stat, not open: opening a FIFO would block
    except FileNotFoundError:
        from uuvtransport.paths import shipped_scenarios

        shipped = ", ".join(shipped_scenarios())
        raise ScenarioError(
            path, "", f"no such scenario file (expected a path or a shipped scenario: {shipped})"
        ) from None
    except (OSError, ValueError) as exc:  # ValueError: a NUL in the path
        why = exc.__class__.__name__
        raise ScenarioError(_short(str(path), 80), "", f"cannot read the file ({why})") from None
    if not stat.S_ISREG(st.st_mode):
        raise ScenarioError(p, "", "expected a regular file (not a folder, device or pipe)")
    if st.st_size > MAX_FILE_BYTES:
        raise ScenarioError(p, "", f"expected a file of at most {MAX_FILE_BYTES} bytes, got {st.st_size}")
    try:
        with open(p, "rb") as f:
            raw = f.read(MAX_FILE_BYTES + 1)  # bounded even if the file grows after the stat
        if len(raw) > MAX_FILE_BYTES:
            raise ScenarioError(p, "", f"expected a file of at most {MAX_FILE_BYTES} bytes")
        text = raw.decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(
            path, "", f"cannot read the file as UTF-8 text ({exc.__class__.__name__})"
        ) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        dup = _duplicate_key(text, str(exc))
        if dup is not None:
            raise ScenarioError(p, dup, "expected each key once, got it a second time") from None
        raise ScenarioError(p, "", f"expected valid TOML ({exc})") from None
    except RecursionError:
        raise ScenarioError(p, "", "expected TOML nested at most a few hundred levels deep") from None
    except ValueError as exc:  # tomllib passes int()'s own: an integer of more than 4300 digits
        raise ScenarioError(p, "", f"expected valid TOML ({_short(str(exc), 80)})") from None
    if overrides:
        apply_overrides(data, overrides, p)
    return parse_scenario(data, p)


def _duplicate_key(text: str, message: str) -> str | None:
    """The dotted key that tomllib refused as given twice ("Cannot overwrite a value", "Cannot
    declare ... twice"), found in the text; None for any other TOML error."""
    if "Cannot overwrite" not in message and "Cannot declare" not in message:
        return None
    seen: set[str] = set()
    table = ""
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()  # a '#' inside a quoted key or string is rare; tolerated
        if not line:
            continue
        if line.startswith("[["):
            table = line.strip("[] ")
            seen = {k for k in seen if not k.startswith(table + ".")}  # a new element of the array
            continue
        if line.startswith("["):
            table = line.strip("[] ")
            if table in seen:
                return table
            seen.add(table)
            continue
        if "=" in line:
            k = ".".join(part.strip().strip("\"'") for part in line.split("=", 1)[0].split("."))
            full = f"{table}.{k}" if table else k
            if full in seen:
                return full if len(full) <= 60 and _bad_char(full) is None else _short(full, 60)
            seen.add(full)
    return None


def check_value(cls: type, name: str, value: Any, source: str, key: str = "") -> Any:
    """`value` for field `name` of the dataclass `cls`, converted and checked against the field's
    type and documented range as a scenario file's value would be (for command-line overrides).

    Args:
        source: what to name as the file in the error (e.g. "--duration").
        key: the key to name (default: none, the source says it).

    Raises:
        ScenarioError: for a wrong type or a value out of range.
    """
    f = {g.name: g for g in dataclasses.fields(cls)}[name]
    val = _convert(typing.get_type_hints(cls)[name], value, source, key)
    _check_range(f, val, source, key)
    return val


_INDEXED = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)\[(\d+)\]$")


def _check_overrides(overrides: Any) -> None:
    if not isinstance(overrides, Mapping):
        raise TypeError(
            "overrides: expected a mapping of dotted keys to values, such as {'controller.k_a': 14.0}; "
            f"got {type(overrides).__name__}"
        )


def apply_overrides(
    data: dict[str, Any], overrides: Mapping[str, Any], file: str | Path = "<overrides>"
) -> None:
    """Set dotted keys (`"controller.k_a"`, `"obstacles[1].size_m"`) in a scenario's raw tables, in place.

    Only the path is checked here (an intermediate that is not a table, an index out of range);
    the values are validated with the whole scenario by `parse_scenario`.

    Raises:
        ScenarioError: naming the key.
        TypeError: `overrides` is not a mapping.
    """
    _check_overrides(overrides)
    for key, value in overrides.items():
        value = _plain(value)
        parts = str(key).split(".")
        if not key or any(not part for part in parts):
            raise ScenarioError(file, str(key), "expected a dotted key such as 'controller.k_a'")
        node: Any = data
        for i, part in enumerate(parts):
            last = i == len(parts) - 1
            m = _INDEXED.match(part)
            name, index = (m.group(1), int(m.group(2))) if m else (part, None)
            if not isinstance(node, dict):
                raise ScenarioError(file, key, f"'{'.'.join(parts[:i])}' is not a table")
            if index is None:
                if last:
                    node[name] = list(value) if isinstance(value, tuple) else value
                else:
                    node = node.setdefault(name, {})
                continue
            items = node.get(name)
            if not isinstance(items, list) or not 0 <= index < len(items):
                n = len(items) if isinstance(items, list) else 0
                raise ScenarioError(file, key, f"an index below {n} (the file has {n} [[{name}]] entries)")
            if last:
                items[index] = value
            else:
                node = items[index]


def override(sc: Scenario, overrides: Mapping[str, Any]) -> Scenario:
    """The scenario with dotted overrides applied, validated like a file (unlike `dataclasses.replace`).

    Raises:
        ScenarioError: naming the key.
    """
    data = tomllib.loads(scenario_to_toml(sc))
    apply_overrides(data, overrides, sc.source or sc.name)
    out = parse_scenario(data, sc.source or sc.name)
    return dataclasses.replace(out, name=sc.name, source=sc.source)


def _shown(v: Any) -> str:
    """A default as the reference page shows it, in TOML's inline syntax (on one line, unlike
    tomli-w's arrays): the page is Markdown, not a TOML file."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, tuple | list):
        return "[" + ", ".join(_shown(x) for x in v) + "]"
    return repr(v)


def _toml_table(obj: Any) -> dict[str, Any]:
    """A config dataclass's fields as a TOML table, unset (None) ones left out, nested tables (a
    dataclass field, e.g. [sensors.imu]) as sub-tables."""
    out: dict[str, Any] = {}
    for g in dataclasses.fields(obj):
        x = getattr(obj, g.name)
        if x is not None:
            out[g.name] = _toml_table(x) if dataclasses.is_dataclass(x) else x
    return out


def scenario_to_toml(sc: Scenario) -> str:
    """The resolved scenario (defaults filled in) as TOML, which `parse_scenario` reads back equal.

    Written by tomli-w: top-level keys, then a table per section, then the [[obstacles]] and
    [[events]] arrays.
    """
    top: dict[str, Any] = {}
    tables: dict[str, Any] = {}
    arrays: dict[str, Any] = {}
    for f in dataclasses.fields(sc):
        if f.metadata.get("internal"):
            continue
        v = getattr(sc, f.name)
        if dataclasses.is_dataclass(v):
            tables[f.name] = _toml_table(v)
        elif isinstance(v, tuple) and f.name in ("obstacles", "events"):
            if v:
                arrays[f.name] = [_toml_table(item) for item in v]
        else:
            top[f.name] = v
    return tomli_w.dumps({**top, **tables, **arrays})


_LIMIT_DOCS = {
    "COORD_LIMIT_M": "float64 resolves 1.5e-11 m at 1e5 m; MuJoCo resets a simulation whose positions "
    "pass mjMAXVAL = 1e10 m (a start near 1e10 m reset at t = 0); float32 meshes and renderers resolve "
    "8 mm at 1e5 m, a tenth of a hull's radius.",
    "SIZE_MIN_M": "MuJoCo refuses the mesh of a 1e-6 m box (mesh volume too small); 1e-5 m compiles.",
    "EXPONENT_MIN": "MuJoCo cannot hull the mesh at 0.01 (surface area too small) or 1e-6 (coplanar "
    "vertices); 0.05 compiles.",
    "EXPONENT_MAX": "Γ's powers overflow float64 (every command NaN) above 20.7 for the farthest point "
    "from the smallest obstacle the other limits allow (Δ/a ≈ 4e7); at 10, Γ < 1e152.",
    "SPEED_LIMIT_M_S": "Over the longest run (1e6 s) a linear obstacle travels at most 1e7 m, where Γ at "
    "exponent 10 stays finite.",
    "MAX_OBSTACLES": "With 1961-1970 obstacles MuJoCo's first step fails (mj_stackAlloc: out of memory "
    "in mj_broadphase, ~2 bytes per geom pair); 1000 leaves a factor ~4.",
}


def _doc_tail(name: str) -> str:
    """The measurement behind the limit `name`, for the reference page."""
    return f" {_LIMIT_DOCS[name]}"


def reference_markdown() -> str:
    """The scenario reference page (docs/scenario-reference.md), generated from the dataclasses."""
    lines = [
        "# Scenario file reference",
        "",
        "Generated by `python -m uuvtransport.config.schema > docs/scenario-reference.md`;",
        "do not edit by hand.",
        "Scenario files are TOML. Units are SI. Unknown keys are errors; so are wrong types, NaN or",
        "infinite numbers and values out of range. `uuvtransport check FILE` validates a file",
        "and runs the same pre-flight as `run` (scene build, start and goal outside every obstacle).",
        "",
        "## Limits",
        "",
        "Strings (names, descriptions) may not hold control characters (newline, tab, NUL: Unicode",
        "category Cc). A scenario file is a regular file of at most "
        f"{MAX_FILE_BYTES} bytes. The ranges below were measured:",
        "",
        "- positions (start, goal, obstacle and orbit centres, path points): "
        f"|x|, |y|, |z| ≤ {COORD_LIMIT_M:g} m." + _doc_tail("COORD_LIMIT_M"),
        f"- obstacle semi-axes: {SIZE_MIN_M:g} m to {SIZE_MAX_M:g} m." + _doc_tail("SIZE_MIN_M"),
        f"- superquadric exponents: {EXPONENT_MIN:g} to {EXPONENT_MAX:g}."
        + _doc_tail("EXPONENT_MIN")
        + _doc_tail("EXPONENT_MAX"),
        f"- obstacle velocities, currents, gusts: each component ≤ {SPEED_LIMIT_M_S:g} m/s."
        + _doc_tail("SPEED_LIMIT_M_S"),
        f"- at most {MAX_OBSTACLES} obstacles." + _doc_tail("MAX_OBSTACLES"),
        "",
    ]

    def table(cls: type, title: str) -> None:
        lines.extend(
            [
                f"## {title}",
                "",
                inspect.cleandoc(cls.__doc__ or ""),
                "",
                "| key | default | unit | range | meaning |",
                "|---|---|---|---|---|",
            ]
        )
        for f in dataclasses.fields(cls):
            if f.metadata.get("internal") or "unit" not in f.metadata:
                continue
            m = f.metadata
            default = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore[misc]
            rng = ""
            if m.get("choices"):
                rng = " | ".join(m["choices"])
            elif m.get("lo") is not None or m.get("hi") is not None:
                lo = "" if m.get("lo") is None else f"{'>' if m.get('lo_open') else '≥'} {m['lo']}"
                hi = "" if m.get("hi") is None else f"≤ {m['hi']}"
                rng = ", ".join(x for x in (lo, hi) if x)
                scalar = cls is ControllerConfig  # its None defaults are scalars (by kind, or cos_floor)
                if isinstance(default, tuple) or (default is None and not scalar):  # a vector
                    rng = f"each {rng}"
            # a bare | in a cell (choices, |ṡ|, "N | m") would split it
            unit, rng, doc = (str(x).replace("|", "\\|") for x in (m["unit"], rng, m["doc"]))
            shown = f"`{_shown(default)}`" if default is not None else "`(see meaning)`"
            if cls is ControllerConfig and f.name in CONTROLLER_KIND_DEFAULTS["paper"]:
                shown = "by kind"
            lines.append(f"| `{f.name}` | {shown} | {unit} | {rng} | {doc} |")
        lines.append("")

    table(Scenario, "Top level")
    for f in dataclasses.fields(Scenario):
        if f.name in ("obstacles", "events") or f.metadata.get("internal") or "unit" in f.metadata:
            continue
        cls = typing.get_type_hints(Scenario)[f.name]
        table(cls, f"[{f.name}]")
        for g in dataclasses.fields(cls):  # its nested tables ([sensors.imu], ...)
            sub = typing.get_type_hints(cls)[g.name]
            if isinstance(sub, type) and dataclasses.is_dataclass(sub):
                table(sub, f"[{f.name}.{g.name}]")
    table(ObstacleConfig, "[[obstacles]] (one table per obstacle)")
    table(EventConfig, "[[events]] (one table per event, in time order)")
    return "\n".join(lines)


if __name__ == "__main__":
    print(reference_markdown())
