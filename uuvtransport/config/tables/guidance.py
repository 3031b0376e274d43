"""[formation] and [planner]: the shape, its scaling, and the IFF planner's parameters."""

from __future__ import annotations

from dataclasses import dataclass

from uuvtransport.config.fields import (
    COORD_LIMIT_M,
    Vec3,
    _f,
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
