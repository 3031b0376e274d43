"""[water]: density, viscosity, current, added mass on or off."""

from __future__ import annotations

from dataclasses import dataclass

from uuvtransport.config.fields import (
    SPEED_LIMIT_M_S,
    Vec3,
    _f,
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
