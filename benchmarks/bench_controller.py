"""µs per `AdaptiveNNController` call, 4 vehicles, 9 edges: python3 benchmarks/bench_controller.py."""

from __future__ import annotations

import time

import numpy as np

from uuvtransport.control.adaptive_nn import AdaptiveNNController
from uuvtransport.control.interface import Measurement, Reference, VehicleDesign
from uuvtransport.control.plant import IdealisedPlant

__all__ = ["main"]

SHAPE = np.array([[1.0, 1.0, 2.0], [-1.0, 1.0, 2.0], [-1.0, -1.0, 2.0], [1.0, -1.0, 2.0], [0.0, 0.0, 0.0]])
EDGES = np.array([[0, 1], [1, 2], [2, 3], [3, 0], [0, 2], [0, 4], [1, 4], [2, 4], [3, 4]])


def _inputs(n_states: int, seed: int) -> tuple[list[Measurement], Reference]:
    """A few plausible measurements (from the idealised plant) and the paper's square reference."""
    rng = np.random.default_rng(seed)
    d = np.linalg.norm(SHAPE[EDGES[:, 0]] - SHAPE[EDGES[:, 1]], axis=1)
    ref = Reference(
        waypoint=np.array([0.1, 0.1, 0.05]),
        waypoint_vel=np.array([0.29, 0.29, 0.17]),
        edges=EDGES,
        d=d,
        d_dot=np.zeros(9),
        shape=SHAPE - SHAPE[4],
    )
    meas = []
    for _ in range(n_states):
        plant = IdealisedPlant(
            VehicleDesign(),
            SHAPE + rng.uniform(-0.5, 0.5, (5, 3)),
            rng.uniform(-0.5, 0.5, 5),
            rng.uniform(-np.pi, np.pi, 5),
            rng.normal(0.0, 0.3, (5, 3)),
        )
        meas.append(plant.measurement())
    return meas, ref


def main(n_calls: int = 20000) -> float:
    """Time `n_calls` controller calls; print and return the median µs per call over 5 repeats."""
    meas, ref = _inputs(16, seed=0)
    for use_nn in (True, False):
        ctrl = AdaptiveNNController(use_nn=use_nn)
        ctrl.reset(0)
        for m in meas:  # warm-up
            ctrl(m, ref, 1e-3)
        runs = []
        for _ in range(5):
            t0 = time.perf_counter()
            for i in range(n_calls):
                ctrl(meas[i % len(meas)], ref, 1e-3)
            runs.append((time.perf_counter() - t0) / n_calls * 1e6)
        us = float(np.median(runs))
        print(
            f"AdaptiveNNController(use_nn={use_nn}): {us:.1f} µs per call "
            f"(median of 5 x {n_calls} calls; best {min(runs):.1f} µs)"
        )
    return us


if __name__ == "__main__":
    main()
