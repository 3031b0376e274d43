"""Speed of the IFF planner's step, the formation scaler's tick and a whole planned path."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

# Run from a checkout without installing: put the repository root on the path.
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from uuvtransport.guidance.formation import FormationGeometry, FormationScaler  # noqa: E402
from uuvtransport.guidance.iff import Circular, IFFPlanner, Linear, Obstacle  # noqa: E402


def dense_field(seed: int = 3) -> list[Obstacle]:
    """12 obstacles (4 shapes, 2 moving) scattered about the line (0,0,0) -> (50,50,30)."""
    rng = np.random.default_rng(seed)
    shapes = [(1.0, 1.0, 1.0), (1.0, 1.0, 2.0), (1.0, 1.0, 0.75), (2.0, 2.0, 2.0)]
    obs = []
    for i in range(10):
        f = (i + 1) / 11.0
        c = np.array([50.0, 50.0, 30.0]) * f + rng.uniform(-4, 4, 3)
        obs.append(Obstacle(f"o{i}", tuple(c), tuple(rng.uniform(1.5, 3.0, 3)), shapes[i % 4]))
    obs.append(Obstacle("linear", (30.0, 5.0, 3.0), (2.0, 2.0, 2.0), motion=Linear((0.0, 0.6, 0.5))))
    obs.append(
        Obstacle("circling", (35.0, 36.0, 35.0), (2.0, 2.0, 2.0), motion=Circular((30.0, 36.0, 35.0), 0.1))
    )
    return obs


def per_call_us(fn, n: int) -> float:
    fn()
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n * 1e6


def main() -> None:
    obs = dense_field()
    geo = FormationGeometry(side_m=2.0, cable_length_m=2.5, variant="double", hook_half_spacing_m=0.5)
    planner = IFFPlanner(
        (50.0, 50.0, 30.0), obs, formation_radius_m=geo.horizontal_radius(1.0), min_scale=0.5, margin_m=0.3
    )
    path = planner.plan((0.0, 0.0, 0.0), dt=0.04)
    print(f"dense field: {len(obs)} obstacles; planned path {path.status}, {len(path.times)} steps")
    pts = path.points[:: max(1, len(path.points) // 200)]
    i = [0]

    def one_step() -> None:
        k = i[0] % len(pts)
        i[0] += 1
        planner.step(pts[k], 0.04 * k, 0.04, lag_m=0.2)

    us_step = per_call_us(one_step, 3000)
    scaler = FormationScaler(geo, obs, margin_m=0.3, s_min=0.5)
    j = [0]

    def one_tick() -> None:
        k = j[0] % len(pts)
        j[0] += 1
        scaler.update(
            pts[k],
            path.velocities[min(k * (len(path.points) // len(pts)), len(path.points) - 1)],
            0.04 * k,
            0.04,
        )

    us_tick = per_call_us(one_tick, 3000)
    print(f"planner.step, {len(obs)} obstacles: {us_step:8.1f} us")
    print(f"scaler.update, {len(obs)} obstacles: {us_tick:8.1f} us")
    print(f"step + scaler tick: {us_step + us_tick:8.1f} us  (budget at 25 Hz, 100x real time: 400 us)")

    paper = [
        Obstacle("sphere", (10.0, 10.0, 6.0), (4.0, 4.0, 4.0)),
        Obstacle("cylinder", (20.0, 20.0, 12.0), (3.0, 3.0, 6.0), (1.0, 1.0, 2.0)),
        Obstacle("cone", (30.0, 30.0, 18.0), (4.0, 4.0, 5.0), (1.0, 1.0, 0.75)),
        Obstacle("box", (40.0, 40.0, 24.0), (3.0, 3.0, 3.0), (2.0, 2.0, 2.0)),
    ]
    pp = IFFPlanner((50.0, 50.0, 30.0), paper)
    pp.plan((0.0, 0.0, 0.0))
    t0 = time.perf_counter()
    n = 5
    for _ in range(n):
        res = pp.plan((0.0, 0.0, 0.0), dt=0.05)
    ms = (time.perf_counter() - t0) / n * 1e3
    print(
        f"plan (0,0,0)->(50,50,30), 4 obstacles, dt 0.05 s: {ms:.1f} ms, {len(res.times)} steps, {res.status}"
    )


if __name__ == "__main__":
    main()
