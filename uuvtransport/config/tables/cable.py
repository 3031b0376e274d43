"""[cable]: the cables (tendons or lines with mass); and their rules against the geometry and the timestep."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from uuvtransport.config.fields import (
    ScenarioError,
    _f,
)
from uuvtransport.fleet import (
    DOUBLE_HOOK_HALF_SPACING_M,
    N_VEHICLES,
    PAYLOAD_HOOK_HEIGHT_M,
    PAYLOAD_INERTIA_KGM2,
    PAYLOAD_MASS_KG,
    VEHICLE_INERTIA_KGM2,
    VEHICLE_MASS_KG,
)

if TYPE_CHECKING:
    from uuvtransport.config.tables.scenario import Scenario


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


def _check_cable_length(file: str, sc: Scenario) -> None:
    """[cable]: longer than a vehicle's distance to its hook in plan view."""
    half = sc.formation.side_m * 2**-0.5
    hook = DOUBLE_HOOK_HALF_SPACING_M if sc.payload.variant == "double" else 0.0
    if sc.cable.length_m <= half + hook + 0.05:
        raise ScenarioError(
            file,
            "cable.length_m",
            f"expected a cable longer than the distance from a vehicle to "
            f"its hook in plan view ({half + hook:.3f} m), got {sc.cable.length_m}",
        )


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
