"""One control tick of the shipped guidance (`guidance.planner.Guidance`) as a numba kernel: the IFF
planner's guarded waypoint step (method.md §5, `flow.waypoint_step`) and the formation scaler
(method.md §6, `scale.scaler_update`), with the waypoint's waiting law.

The one implementation: `Guidance.__call__` calls it, and so does the compiled tick (`kernels.tick`).
Plain arrays in and out, no MuJoCo; the obstacles' centres and velocities at the tick come in as arrays
(the Python side fills them where obstacles move).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from uuvtransport.kernels.exact import dist3
from uuvtransport.kernels.flow import ObstacleArrays, PlannerParams, wait_factor, waypoint_step
from uuvtransport.kernels.scale import S_S, ScaleBuffers, ScalerConsts, WidthSearch, scaler_update

__all__ = ["GuideArrays", "GuideBuffers", "guidance_tick"]


class GuideArrays(NamedTuple):
    """A `Guidance`'s state, settings and obstacles at the tick (K planner, J scaler obstacles).

    Attributes:
        waypoint: (3,) p_v, m, and velocity: (3,) v_v, m/s: the waypoint after the last tick.
        counter: (1,) int64, ticks so far (the free width is re-measured every `width_every`).
        width_every: ticks between two measurements of the free width ahead.
        lag_ref: the waiting law's lag at half speed, m.
        field, params: the planner's (inflated) obstacles and settings (`flow`).
        centers, velocities, centers_next: (K, 3) their centres at t, m, velocities at t, m/s, and
            centres at t + dt, m.
        scaler_state, scaler: the formation scaler's state (`scale.SCALER_STATE`) and settings.
        search: its free-width search data; scaler_centers: (J, 3) its obstacles' centres at t, m.
        framework: the desired framework at the current scale (`scale.ScaleBuffers`).
    """

    waypoint: np.ndarray
    velocity: np.ndarray
    counter: np.ndarray
    width_every: int
    lag_ref: float
    field: ObstacleArrays
    params: PlannerParams
    centers: np.ndarray
    velocities: np.ndarray
    centers_next: np.ndarray
    scaler_state: np.ndarray
    scaler: ScalerConsts
    search: WidthSearch
    scaler_centers: np.ndarray
    framework: ScaleBuffers


class GuideBuffers(NamedTuple):
    """What `guidance_tick` writes: the fields of `control.interface.Reference` it makes."""

    waypoint: np.ndarray  # (3,) p_v at t, m
    waypoint_vel: np.ndarray  # (3,) v_v, m/s
    d: np.ndarray  # (9,) desired edge lengths, m
    d_dot: np.ndarray  # (9,) their rates, m/s
    shape: np.ndarray  # (5, 3) desired nodes relative to the payload node, m
    scale: np.ndarray  # (1,) the formation's scale


@njit(cache=True, error_model="numpy")
def guidance_tick(g: GuideArrays, dt: float, payload: np.ndarray, out: GuideBuffers) -> None:
    """The reference at t (out) and the waypoint advanced to t + dt, given the measured payload node
    (3,) m: lag = |p_v − payload| (CPython's math.dist), the guarded step slowed by the waiting law, then
    the scaler on (p_v, v_v) over dt (re-measuring the free width every `width_every` ticks)."""
    p_now = out.waypoint
    for i in range(3):
        p_now[i] = g.waypoint[i]
    lag = dist3(p_now, payload)
    waypoint_step(p_now, g.centers, g.velocities, g.centers_next, g.field, g.params,
                  wait_factor(lag, g.lag_ref), dt, g.waypoint, g.velocity)  # fmt: skip
    k = g.counter[0]
    scaler_update(g.scaler_state, g.scaler, g.search, g.scaler_centers, p_now, g.velocity, dt,
                  k % g.width_every == 0, g.framework)  # fmt: skip
    g.counter[0] = k + 1
    fw = g.framework
    for i in range(3):
        out.waypoint_vel[i] = g.velocity[i]
    for j in range(fw.d.shape[0]):
        out.d[j] = fw.d[j]
        out.d_dot[j] = fw.d_dot[j]
    for i in range(fw.shape.shape[0]):
        for c in range(3):
            out.shape[i, c] = fw.shape[i, c]
    out.scale[0] = g.scaler_state[S_S]
