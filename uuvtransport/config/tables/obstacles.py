"""[[obstacles]]: superquadric obstacles and their motion; and their rules."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING

from uuvtransport.config.fields import (
    COORD_LIMIT_M,
    EXPONENT_MAX,
    EXPONENT_MIN,
    SIZE_MAX_M,
    SIZE_MIN_M,
    SPEED_LIMIT_M_S,
    ScenarioError,
    Vec3,
    _f,
)

if TYPE_CHECKING:
    from uuvtransport.config.tables.scenario import Scenario


_DEFAULT_EXPONENTS = {
    "sphere": (1.0, 1.0, 1.0),
    "cylinder": (1.0, 1.0, 4.0),
    "cone": (1.0, 1.0, 0.5),
    "box": (4.0, 4.0, 4.0),
}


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


def _checked_obstacles(file: str, sc: Scenario) -> tuple[ObstacleConfig, ...]:
    """[[obstacles]]: names, sizes, exponents for each shape, paths, rates; returns them resolved
    (exponents and the planner's defaults filled in, a path's start as the centre)."""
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
    return tuple(obstacles)
