"""Live metrics: running figures updated every control tick, and the summary at the end."""

from __future__ import annotations

import math
from typing import Any, Protocol

import mujoco
import numpy as np

from uuvtransport.analysis import formation_time, reconfiguring, recovery_times, settling, tension_metrics
from uuvtransport.config.schema import Scenario, controller_additions
from uuvtransport.control.interface import (
    N_VEHICLES,
    Command,
    Measurement,
    Reference,
)
from uuvtransport.kernels import Bound
from uuvtransport.kernels.metrics import (
    A_COLLISIONS,
    A_EFFORT,
    A_HAS_TAUT,
    A_IN_CONTACT,
    A_K,
    A_MAX_SWING,
    A_MAX_TENSION,
    A_MIN_CLEARANCE,
    A_N_PEAKS,
    A_OVERLOADS,
    A_SLACK_EVENTS,
    A_SQ_ERR_N,
    A_SQ_ERR_SUM,
    N_ACC,
    MetricsArrays,
    check_peaks,
    coarse_clearance,
    fold_tick,
)
from uuvtransport.model.scene import Scene
from uuvtransport.versions import versions


class EventSink(Protocol):
    """Where the running figures report what happened (the simulation's per-tick events, a log)."""

    def event(self, t: float, text: str, level: str = "info") -> None:
        """Something at time t, s: one line for a person; level "info", "warning" or "error"."""
        ...


SLACK_TENSION_N = 1e-6  # below this a cable carries no load: it is slack


class LiveMetrics:
    """Running figures for summary.json, updated every control tick from the tick's measurement.

    The kernels (`kernels.metrics.fold_tick`, `check_peaks`) update them in place through `arrays`; the
    scalars live in one vector (`acc`) and read as attributes.

    Args:
        tolerance: the formation's tolerance, m.
        limits: (3,) actuator limits (surge N, pitch N·m, yaw N·m).
        n_ticks: the run's ticks, for the first size of the per-tick history.
    """

    # the running scalars, read and written as attributes (properties over `acc`, set below)
    sq_err_sum: float
    sq_err_n: int
    max_tension: float
    slack_events: int
    min_clearance: float
    collisions: int
    max_swing: float
    effort: float
    in_contact: bool
    overloads: int
    k: int  # ticks recorded
    n_peaks: int

    # Per-tick history in arrays that double when full (an hour at 20 Hz is ~5 MB): appending to
    # lists grew memory by ~30 MB per simulated hour in the soak run, and sizing them for the whole
    # duration ahead made a long --duration fail before its first tick.
    def __init__(self, tolerance: float, limits: np.ndarray, n_ticks: int) -> None:
        self.tolerance = tolerance
        self.limits = np.ascontiguousarray(limits, dtype=float)
        self.n_ticks = n_ticks
        self.acc = np.zeros(N_ACC)
        self.acc[A_MIN_CLEARANCE] = math.inf
        n = max(1, min(self.n_ticks, 4096))
        self.times, self.max_err, self.scales = np.zeros(n), np.zeros(n), np.ones(n)
        self.peaks = np.zeros((n, N_VEHICLES))
        self.tauts = np.zeros((n, N_VEHICLES), dtype=bool)
        self._taut = np.zeros(N_VEHICLES, dtype=bool)
        self.taut_buf = np.zeros(N_VEHICLES, dtype=bool)  # the tick's taut flags, written by the kernel
        self.went_slack = np.zeros(N_VEHICLES, dtype=bool)
        self.taut_again = np.zeros(N_VEHICLES, dtype=bool)
        self.overloaded = np.zeros(N_VEHICLES, dtype=bool)
        self.breaks: list[dict[str, Any]] = []
        self.events: list[dict[str, Any]] = []
        self._arrays()

    def _arrays(self) -> None:
        self.arrays = MetricsArrays(
            self.acc, self.limits, self.times, self.max_err, self.scales, self.peaks, self.tauts, self._taut,
            self.taut_buf, self.went_slack, self.taut_again, self.overloaded,
        )  # fmt: skip

    def grow(self) -> None:
        """Double the per-tick arrays (their first rows kept)."""
        for name in ("times", "max_err", "scales", "peaks", "tauts"):
            a = getattr(self, name)
            b = (
                np.ones((2 * len(a), *a.shape[1:]), dtype=a.dtype)
                if name == "scales"
                else np.zeros((2 * len(a), *a.shape[1:]), dtype=a.dtype)
            )
            b[: len(a)] = a
            setattr(self, name, b)
        self._arrays()

    def room(self) -> None:
        """Make room for the next tick's row."""
        if self.k == len(self.times):
            self.grow()

    @property
    def taut(self) -> np.ndarray | None:
        """(4,) bool, the last tick's taut flags (None before the first tick)."""
        return self._taut if self.acc[A_HAS_TAUT] else None

    def record_peak(self, peak: np.ndarray) -> None:
        """The largest tension of each physics step of the tick just stepped (4,) N."""
        self.peaks[self.n_peaks] = peak
        self.acc[A_N_PEAKS] += 1.0


def _scalar(index: int, kind: type) -> property:
    def get(self: LiveMetrics) -> Any:
        return kind(self.acc[index])

    def put(self: LiveMetrics, value: Any) -> None:
        self.acc[index] = value

    return property(get, put)


for _name, _index, _kind in (
    ("sq_err_sum", A_SQ_ERR_SUM, float), ("sq_err_n", A_SQ_ERR_N, int), ("max_tension", A_MAX_TENSION, float),
    ("slack_events", A_SLACK_EVENTS, int), ("min_clearance", A_MIN_CLEARANCE, float),
    ("collisions", A_COLLISIONS, int), ("max_swing", A_MAX_SWING, float), ("effort", A_EFFORT, float),
    ("in_contact", A_IN_CONTACT, bool), ("overloads", A_OVERLOADS, int), ("k", A_K, int),
    ("n_peaks", A_N_PEAKS, int),
):  # fmt: skip
    setattr(LiveMetrics, _name, _scalar(_index, _kind))


def clearance(model: mujoco.MjModel, data: mujoco.MjData, scene: Scene, below: float = math.inf) -> float:
    """Smallest distance from a vehicle or the payload to an obstacle, m (negative: penetration).

    Pairs whose bounding spheres are 2 m or more apart count by that gap (a lower bound of the
    true distance, and at least 2 m); closer pairs get MuJoCo's exact convex distance. Pairs whose
    gap is already at least `below` count by the gap too: they cannot bring the result under
    `below`, so min(below, result) is the same as with every pair refined (the run's running
    minimum passes itself). The coarse pass is `kernels.metrics.coarse_clearance`.
    """
    g, o = scene.collision_geoms, scene.obstacle_geoms
    buf = _CLEARANCE.get(id(scene))
    if buf is None or buf[0] is not scene:
        buf = (scene, np.ascontiguousarray(g, np.int64), np.ascontiguousarray(o, np.int64),
               np.empty((len(g), len(o))), np.empty((len(g), len(o)), dtype=np.bool_))  # fmt: skip
        _CLEARANCE.clear()
        _CLEARANCE[id(scene)] = buf
    _, g64, o64, coarse, near = buf
    best = float(_coarse(data.geom_xpos, g64, o64, model.geom_rbound, float(below), coarse, near))
    if near.any():
        fromto = np.zeros(6)
        for a, b in zip(*np.nonzero(near), strict=True):
            best = min(best, mujoco.mj_geomDistance(model, data, int(g[a]), int(o[b]), 2.0, fromto))
    return best


_CLEARANCE: dict[int, tuple[Any, ...]] = {}  # the scene's ids and buffers for `clearance`, by scene
_coarse = Bound(coarse_clearance)


def update_metrics(
    m: LiveMetrics,
    meas: Measurement,
    ref: Reference,
    cmd: Command,
    tension: np.ndarray,
    dt: float,
    log: EventSink | None,
) -> None:
    """Fold one control tick's figures (`kernels.metrics.fold_tick`) into the running ones, and log
    the cables that went slack or taut again."""
    m.room()
    f64 = np.float64
    changed = fold_tick(
        m.arrays, float(meas.t), np.ascontiguousarray(meas.hand_pos, f64),
        np.ascontiguousarray(meas.payload_pos, f64), np.ascontiguousarray(ref.edges, np.int64),
        np.ascontiguousarray(ref.d, f64), np.ascontiguousarray(tension, f64), SLACK_TENSION_N,
        np.ascontiguousarray(cmd.tau_bar, f64), float(dt), float(ref.scale),
    )  # fmt: skip
    if changed and log:
        slack_events(m, meas.t, tension, log)


def slack_events(m: LiveMetrics, t: float, tension: np.ndarray, log: EventSink) -> None:
    """The events of the cables `fold_tick` marked: gone slack, then taut again."""
    for i in np.nonzero(m.went_slack)[0]:
        log.event(t, f"cable_{i + 1} went slack", "warning")
    for i in np.nonzero(m.taut_again)[0]:
        log.event(t, f"cable_{i + 1} taut again (tension {tension[i]:.1f} N)")


def check_breaks(
    m: LiveMetrics, sc: Scenario, t: float, peak: np.ndarray, broken: np.ndarray, log: EventSink | None
) -> bool:
    """Tension peaks of the last tick: the maximum, overloads, breaks on overload
    (`kernels.metrics.check_peaks`); True if a cable broke."""
    c = sc.cable
    if not check_peaks(m.arrays, np.ascontiguousarray(peak, np.float64), broken, c.breaking_strength_n,
                       c.breaks_on_overload):  # fmt: skip
        return False
    return overload_events(m, sc, t, peak, log)


def overload_events(m: LiveMetrics, sc: Scenario, t: float, peak: np.ndarray, log: EventSink | None) -> bool:
    """The breaks and events of the cables `check_peaks` marked overloaded; True if a cable broke."""
    snapped = False
    for i in np.nonzero(m.overloaded)[0]:
        msg = f"cable_{i + 1} overloaded: {peak[i]:.0f} N > {sc.cable.breaking_strength_n:g} N"
        if sc.cable.breaks_on_overload:
            snapped = True
            m.breaks.append(
                {"cable": int(i + 1), "time_s": t, "cause": "overload", "tension_n": float(peak[i])}
            )
            msg += ", broken"
        if log:
            log.event(t, msg, "error")
    return snapped


def update_contacts(
    m: LiveMetrics,
    model: mujoco.MjModel,
    data: mujoco.MjData,
    scene: Scene,
    log: EventSink | None,
    check_clearance: bool,
) -> None:
    contact = False
    if data.ncon:
        g1, g2 = data.contact.geom1[: data.ncon], data.contact.geom2[: data.ncon]
        contact = bool((np.isin(g1, scene.obstacle_geoms) | np.isin(g2, scene.obstacle_geoms)).any())
    if contact and not m.in_contact:
        m.collisions += 1
        m.min_clearance = min(m.min_clearance, 0.0)
        if log:
            log.event(float(data.time), "contact with an obstacle", "error")
    m.in_contact = contact
    if check_clearance:
        m.min_clearance = min(m.min_clearance, clearance(model, data, scene, below=m.min_clearance))


def summary_dict(
    m: LiveMetrics,
    sc: Scenario,
    data: mujoco.MjData,
    status: str,
    reason: str,
    wall: float,
    seed: int,
    goal: np.ndarray,
    scene: Scene,
) -> dict[str, Any]:
    times = m.times[: m.k]
    errs = m.max_err[: m.k]
    settle, err_after = settling(times, errs, m.tolerance) if times.size else (None, None)
    node = data.site_xpos[scene.node_site]
    clearance = m.min_clearance if math.isfinite(m.min_clearance) else None
    n = min(m.n_peaks, m.k)  # the last tick may end before its physics step
    reconfig = reconfiguring(times, m.scales[: m.k]) if times.size else np.zeros(0, bool)
    settle_rc, err_rc = settling(times, errs, m.tolerance, exclude=reconfig) if times.size else (None, None)
    cables = (
        tension_metrics(times[:n], m.peaks[:n], m.tauts[:n], sc.cable.tension_threshold_n) if n > 1 else []
    )
    first_ok, out_time, out_frac = (
        formation_time(times, errs, m.tolerance, exclude=reconfig) if times.size else (None, 0.0, 0.0)
    )
    recov = recovery_times(times, errs, m.tolerance, [e["time_s"] for e in m.events]) if times.size else []
    events = [{**e, "recovery_time_s": r} for e, r in zip(m.events, recov, strict=True)]
    return {
        "status": status,
        "reason": reason,
        "scenario": sc.name,
        "seed": seed,
        "controller": sc.controller.kind,
        "sim_time_s": float(data.time),
        "wall_time_s": wall,
        "steps": int(round(data.time / sc.sim.timestep_s)),
        "realtime_factor": float(data.time) / wall if wall > 0 else None,
        "settling_time_s": settle,
        "max_abs_edge_error_after_settling_m": err_after,
        "rms_edge_error_m": math.sqrt(m.sq_err_sum / m.sq_err_n) if m.sq_err_n else None,
        "final_goal_distance_m": float(np.linalg.norm(node - goal)),
        "min_obstacle_clearance_m": clearance,
        "collisions": m.collisions,
        "max_cable_tension_n": m.max_tension,
        "slack_events": m.slack_events,
        "max_payload_swing_deg": m.max_swing,
        "control_effort": m.effort,
        "cable_overloads": m.overloads,
        "cable_breaks": m.breaks,
        "settling_time_outside_reconfig_s": settle_rc,
        "max_abs_edge_error_outside_reconfig_m": err_rc,
        "formation_time_s": first_ok,
        "time_out_of_tolerance_s": out_time,
        "fraction_out_of_tolerance": out_frac,
        "reconfiguration_time_s": float(reconfig.sum() * (times[1] - times[0])) if times.size > 1 else 0.0,
        "cables": cables,
        "events": events,
        "controller_additions": controller_additions(sc.controller),
        "versions": dict(versions()),
    }
