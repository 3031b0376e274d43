"""The sim loop: per control tick, measure, plan, control, step MuJoCo, record.

Only this module and the scene builder touch MuJoCo. The planner, the
formation and the controllers receive and return plain arrays.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import signal
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from . import __version__, names
from ._measure_jit import vehicle_kinematics
from ._measure_jit import warm_up as _warm_measure
from ._metrics_jit import log_frame, sphere_gaps, tick_figures
from ._metrics_jit import warm_up as _warm_metrics
from .config import Scenario, scenario_to_toml
from .controllers import N_VEHICLES, BaselinePD, Command, Controller, Measurement, Reference, VehicleDesign
from .events import Schedule, describe
from .guidance import Guidance, formation_geometry
from .log import RunLog
from .metrics import formation_time, reconfiguring, recovery_times, settling, tension_metrics
from .scene import CHILD_MASS, GRAVITY, InitialState, Scene, build_scene, superquadric_mesh

__all__ = [
    "STATUSES",
    "RunResult",
    "Measurer",
    "vehicle_design",
    "make_controller",
    "initial_state",
    "run",
    "write_summary",
]

# The contract's six, plus "error" for an exception inside the loop (the log is still closed).
STATUSES = ("reached_goal", "timeout", "collision", "cable_broken", "diverged", "interrupted", "error")
SLACK_TENSION_N = 1e-6  # below this a cable carries no load: it is slack
_BROKEN_LENGTH = 1e6  # m; a tendon limit that is never reached
_RUNAWAY_SPEED = 50.0  # m/s; no body of this system moves near this unless the physics has blown up


class Interrupted(Exception):
    """Raised inside the loop by Ctrl-C or SIGTERM."""


@dataclass
class RunResult:
    """What `run` returns: the summary (as written to summary.json) and the output paths."""

    summary: dict[str, Any]
    mcap_path: Path | None
    summary_path: Path | None


def vehicle_design(sc: Scenario) -> VehicleDesign:
    """The controllers' design model from the scenario's [vehicle] table."""
    v = sc.vehicle
    d = v.design_damping
    return VehicleDesign(
        mass_kg=v.design_mass_kg,
        inertia_pitch_kgm2=v.design_inertia_pitch_kgm2,
        inertia_yaw_kgm2=v.design_inertia_yaw_kgm2,
        damping=((d[0], 0.0, 0.0), (0.0, d[1], 0.0), (0.0, 0.0, d[2])),
        hand_offset_m=v.hand_offset_m,
        max_surge_n=v.max_surge_n,
        max_pitch_nm=v.max_pitch_nm,
        max_yaw_nm=v.max_yaw_nm,
        max_pitch_rad=math.radians(v.max_pitch_deg),
    )


def make_controller(sc: Scenario) -> Controller:
    """The controller that `controller.kind` names."""
    design = vehicle_design(sc)
    kind = sc.controller.kind
    if kind == "baseline":
        return BaselinePD(design, kp=sc.controller.baseline_kp, kd=sc.controller.baseline_kd)
    from .adaptive_nn import AdaptiveNNController, PaperGains

    c = sc.controller
    # Λ = adapt_gain · I (eq. 49); S⁻¹ = nn_gain · I (eq. 50), so S = I / nn_gain
    gains = PaperGains(
        k_a=c.k_a, k_v=c.k_v, k_m=c.k_m, k_c=c.k_c, lam=c.adapt_gain, s=1.0 / c.nn_gain, k_o=c.k_o
    )
    return AdaptiveNNController(
        design,
        gains,
        use_nn=kind != "paper_no_nn",
        adapt=kind != "paper_no_adapt",
        phi_leak=c.adapt_leak,
        phi_deadzone_mps=c.adapt_deadzone,
    )


class Measurer:
    """Reads the plain-array `Measurement` from MuJoCo data, by the ids the scene looked up by name."""

    def __init__(self, scene: Scene, hand_offset_m: float) -> None:
        self.s = scene
        self.L = hand_offset_m
        self._vd = scene.vehicle_dof[:, None] + np.arange(6)
        self._node_vel = np.zeros(6)  # mj_objectVelocity's (angular, linear) at the payload node, world frame
        # the vehicles' kinematics by `_measure_jit` (the same numbers); False: the numpy expressions below
        self.compiled = True
        self._bodies = np.ascontiguousarray(scene.vehicle_bodies, dtype=np.int64)
        self._dofs = np.ascontiguousarray(scene.vehicle_dof, dtype=np.int64)
        _warm_measure()

    def __call__(self, data: mujoco.MjData) -> Measurement:
        s = self.s
        hand_vel, theta, phi, eta = self._kinematics(data)
        mujoco.mj_objectVelocity(s.model, data, mujoco.mjtObj.mjOBJ_SITE, s.node_site, self._node_vel, 0)
        return Measurement(
            t=float(data.time),
            hand_pos=data.site_xpos[s.hand_sites],
            hand_vel=hand_vel,
            body_pos=data.xpos[s.vehicle_bodies],
            theta=theta,
            phi=phi,
            eta=eta,
            payload_pos=data.site_xpos[s.node_site].copy(),
            payload_vel=self._node_vel[3:].copy(),
        )

    def _kinematics(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Hand velocities (k, 3) m/s, θ, φ (k,) rad and η (k, 3) of the vehicles."""
        if self.compiled:
            k = len(self._bodies)
            out = (np.empty((k, 3)), np.empty(k), np.empty(k), np.empty((k, 3)))
            vehicle_kinematics(data.xmat, data.qvel, self._bodies, self._dofs, self.L, *out)
            return out
        R = data.xmat[self.s.vehicle_bodies].reshape(-1, 3, 3)
        qv = data.qvel[self._vd]
        v = qv[:, :3]
        # e1 = R e_x, and with ω = R ω_b (a free joint's angular velocity is in the body frame),
        # ė1 = ω × e1 = R (ω_b × e_x) = ω_bz R e_y - ω_by R e_z: no cross product needed
        e1 = R[:, :, 0]
        de1 = R[:, :, 1] * qv[:, 5:6] - R[:, :, 2] * qv[:, 4:5]
        # the hand point is L ahead on the forward axis, so its velocity is v + L ė1 (eq. 3)
        hand_vel = v + self.L * de1
        ex, ey, ez = e1[:, 0], e1[:, 1], e1[:, 2]
        theta = np.arcsin(np.minimum(np.maximum(ez, -1.0), 1.0))
        phi = np.arctan2(ey, ex)
        c2 = np.maximum(ex * ex + ey * ey, 1e-18)  # cos²θ
        eta = np.empty((len(ex), 3))
        eta[:, 0] = (e1 * v).sum(axis=1)
        eta[:, 1] = de1[:, 2] / np.sqrt(c2)
        eta[:, 2] = (ex * de1[:, 1] - ey * de1[:, 0]) / c2
        return hand_vel, theta, phi, eta

    def roll(self, data: mujoco.MjData) -> np.ndarray:
        """(4,) roll angles, rad: rotation of the body's z axis about its forward axis."""
        xmat = data.xmat[self.s.vehicle_bodies].reshape(-1, 3, 3)
        return np.arctan2(xmat[:, 2, 1], xmat[:, 2, 2])


def initial_state(sc: Scenario, rng: np.random.Generator) -> InitialState:
    """The paper's start (Sec. 5): desired hand points plus U[-x, x]³, headings towards the goal plus noise.

    The payload node starts below the start point at the height where the most stretched cable is
    exactly taut, so that no cable starts beyond its length (which would fire a snatch load at t = 0).
    """
    geometry = formation_geometry(sc)
    shape = geometry.shape(1.0)
    start = np.asarray(sc.planner.start_m, dtype=float)
    goal = np.asarray(sc.planner.goal_m, dtype=float)
    off = sc.vehicle.initial_offset_m
    hand = start + shape[:N_VEHICLES] + rng.uniform(-off, off, size=(N_VEHICLES, 3))
    to_goal = math.atan2(goal[1] - start[1], goal[0] - start[0])
    spread = math.radians(sc.vehicle.random_heading_deg)
    heading = to_goal + rng.uniform(-spread, spread, size=N_VEHICLES)
    hooks = geometry.hooks()[geometry.hook_of_vehicle]  # (4, 3) relative to the node
    L = sc.cable.length_m
    z = -np.inf
    for i in range(N_VEHICLES):
        r2 = float(np.sum((hand[i, :2] - (start[:2] + hooks[i, :2])) ** 2))
        z = max(z, hand[i, 2] - math.sqrt(max(L**2 - r2, 0.0)) - hooks[i, 2])
    node = np.array([start[0], start[1], z])
    return InitialState(
        hand=hand, heading=heading, speed=np.full(N_VEHICLES, sc.vehicle.initial_speed_m_s), payload_node=node
    )


# ---------------------------------------------------------------------------------------------


@dataclass
class _Metrics:
    """Running figures for summary.json, updated every control tick from the tick's measurement."""

    tolerance: float
    limits: np.ndarray
    n_ticks: int
    sq_err_sum: float = 0.0
    sq_err_n: int = 0
    max_tension: float = 0.0
    slack_events: int = 0
    min_clearance: float = math.inf
    collisions: int = 0
    max_swing: float = 0.0
    effort: float = 0.0
    taut: np.ndarray | None = None
    in_contact: bool = False
    overloads: int = 0
    breaks: list[dict[str, Any]] = field(default_factory=list)
    # Per-tick history, preallocated once (an hour at 20 Hz is ~5 MB): appending to lists grew memory
    # by ~30 MB per simulated hour in the soak run.
    k: int = 0  # ticks recorded
    n_peaks: int = 0
    times: np.ndarray = field(init=False)
    max_err: np.ndarray = field(init=False)
    peaks: np.ndarray = field(init=False)  # (n, 4) the largest tension within each tick, N
    tauts: np.ndarray = field(init=False)
    scales: np.ndarray = field(init=False)

    nodes: np.ndarray = field(init=False)  # (5, 3) scratch: hand points and the payload node
    # the tick's figures by `_metrics_jit` (the same numbers); False: the numpy expressions of
    # `_update_metrics`, the reference
    compiled: bool = True
    _taut_buf: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.nodes = np.zeros((N_VEHICLES + 1, 3))
        self._taut_buf = np.zeros(N_VEHICLES, dtype=bool)
        if self.compiled:
            _warm_metrics()
        n = self.n_ticks
        self.times, self.max_err, self.scales = np.zeros(n), np.zeros(n), np.ones(n)
        self.peaks = np.zeros((n, N_VEHICLES))
        self.tauts = np.zeros((n, N_VEHICLES), dtype=bool)

    events: list[dict[str, Any]] = field(default_factory=list)


def _clearance(model: mujoco.MjModel, data: mujoco.MjData, scene: Scene, below: float = math.inf) -> float:
    """Smallest distance from a vehicle or the payload to an obstacle, m (negative: penetration).

    Pairs whose bounding spheres are 2 m or more apart count by that gap (a lower bound of the
    true distance, and at least 2 m); closer pairs get MuJoCo's exact convex distance. Pairs whose
    gap is already at least `below` count by the gap too: they cannot bring the result under
    `below`, so min(below, result) is the same as with every pair refined (the run's running
    minimum passes itself).
    """
    g, o = scene.collision_geoms, scene.obstacle_geoms
    coarse = np.empty((len(g), len(o)))
    sphere_gaps(data.geom_xpos, g, o, model.geom_rbound, coarse)
    near = coarse < min(2.0, below)
    best = float(coarse[~near].min()) if (~near).any() else math.inf
    fromto = np.zeros(6)
    for a, b in zip(*np.nonzero(near), strict=True):
        best = min(best, mujoco.mj_geomDistance(model, data, int(g[a]), int(o[b]), 2.0, fromto))
    return best


def _swing_deg(meas: Measurement) -> float:
    """Angle between the vertical and the line from the vehicles' centroid to the payload node, deg."""
    h = meas.hand_pos.sum(axis=0) * (1.0 / N_VEHICLES)
    x, y, z = (meas.payload_pos - h).tolist()
    n = math.sqrt(x * x + y * y + z * z)
    return math.degrees(math.acos(min(1.0, max(-1.0, -z / n)))) if n > 1e-9 else 0.0


def write_summary(path: Path, summary: dict[str, Any]) -> None:
    """Write summary.json atomically (a reader never sees half a file)."""
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(summary, indent=2, default=float) + "\n")
    os.replace(tmp, path)


def run(
    sc: Scenario,
    out_dir: str | Path | None = "runs/latest",
    *,
    seed: int | None = None,
    duration: float | None = None,
    progress: bool = True,
    command_line: str = "",
    controller: Controller | None = None,
    on_tick: Callable[[float, mujoco.MjModel, mujoco.MjData], None] | None = None,
    video: str | Path | None = None,
) -> RunResult:
    """Run a scenario headless.

    Each control tick: measure the state at t, log it (at the log rate) with the reference and
    command computed from it, apply the command and step the physics `sc.substeps` times.

    Args:
        sc: the validated scenario.
        out_dir: where run.mcap and summary.json go (created); None writes nothing.
        seed: overrides the scenario's seed.
        duration: overrides the scenario's duration, s.
        progress: show a progress bar on stderr (only on a terminal).
        command_line: recorded in the `run` metadata.
        controller: overrides the one `controller.kind` names.
        on_tick: called after every control tick with (t, model, data); for tests and tools.
        video: also render an MP4 there as the run goes (off-screen, EGL; see render.VideoWriter).

    Returns:
        The summary and the paths written.
    """
    seed = sc.seed if seed is None else int(seed)
    duration = sc.duration_s if duration is None else float(duration)
    rng = np.random.default_rng(seed)
    init = initial_state(sc, rng)
    scene = build_scene(sc, init)
    model = scene.model
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("start").id)
    mujoco.mj_forward(model, data)

    ctrl = controller if controller is not None else make_controller(sc)
    ctrl.reset(seed)
    guidance = Guidance(sc)
    meas_of = Measurer(scene, sc.vehicle.hand_offset_m)
    dt_ctrl = sc.sim.timestep_s * sc.substeps
    n_ticks = int(math.ceil(duration / dt_ctrl - 1e-9))
    goal = np.asarray(sc.planner.goal_m, dtype=float)
    goal_xyz = goal.tolist()
    limits = np.array([sc.vehicle.max_surge_n, sc.vehicle.max_pitch_nm, sc.vehicle.max_yaw_nm])
    metrics = _Metrics(tolerance=sc.formation.tolerance_m, limits=limits, n_ticks=n_ticks)
    act = scene.actuators.ravel()
    moving = scene.obstacle_mocap >= 0
    any_moving = bool(moving.any())
    has_obstacles = bool(sc.obstacles)
    rest_length = np.full(N_VEHICLES, sc.cable.length_m)
    broken = np.zeros(N_VEHICLES, dtype=bool)
    any_broken = False  # broken.any(), kept up to date where broken changes
    schedule = Schedule(sc, seed)
    gain = np.ones(N_VEHICLES)
    degraded = False  # some thruster gives less than commanded
    force = np.zeros((N_VEHICLES, 3))
    payload_buoy = model.body(names.PAYLOAD_BUOYANCY_BODY).id
    base_gravcomp = float(model.body_gravcomp[payload_buoy])
    sens = scene.cable_sensors
    # the cable sensors are contiguous, so a basic slice is a view that tracks every physics step
    sens_view = data.sensordata[sens[0] : sens[-1] + 1] if np.all(np.diff(sens) == 1) else None
    peak = np.zeros(N_VEHICLES)
    badqacc = int(mujoco.mjtWarning.mjWARN_BADQACC)
    status, reason = "timeout", f"the payload did not reach the goal within {duration:g} s"

    out = Path(out_dir) if out_dir is not None else None
    log: RunLog | None = None
    recorder: _Recorder | None = None
    mcap_tmp = None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        mcap_tmp = out / ".run.mcap.partial"
        run_meta = {
            "package_version": __version__,
            "mujoco_version": mujoco.__version__,
            "seed": seed,
            "timestep_s": sc.sim.timestep_s,
            "control_rate_hz": sc.sim.control_rate_hz,
            "log_rate_hz": sc.sim.log_rate_hz,
            "command_line": command_line,
            "scenario": sc.name,
            "scenario_file": sc.source,
            "controller": sc.controller.kind if controller is None else type(ctrl).__name__,
            "duration_s": duration,
        }
        log = RunLog(mcap_tmp, run_meta, scenario_to_toml(sc), _Recorder.frames(sc))
        recorder = _Recorder(log, sc, scene, meas_of)
        recorder.setup(0.0, guidance.obstacle_state(0.0)[0])
        log.event(0.0, f"run started: scenario {sc.name}, seed {seed}, controller {run_meta['controller']}")

    bar = None
    if progress and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=round(duration), unit="sim s", desc=sc.name, leave=False)
    ticks_per_s = max(1, round(1 / dt_ctrl))

    # A signal only raises a flag, which the loop reads between ticks: raised from the handler, the
    # exception could land inside a log write and leave a torn message in the MCAP file.
    stop: list[str] = []

    def on_signal(signum: int, frame: Any) -> None:  # noqa: ARG001
        stop.append(signal.Signals(signum).name)

    writer = None
    if video is not None:
        from .render import VideoWriter  # lazily: plain runs need no GL

        writer = VideoWriter(model, video)
        writer.on_tick(0.0, model, data)
    main = _main_thread()
    old_term = signal.signal(signal.SIGTERM, on_signal) if main else None
    old_int = signal.signal(signal.SIGINT, on_signal) if main else None
    wall0 = time.perf_counter()
    try:
        for tick in range(n_ticks):
            if stop:
                raise Interrupted(stop[0])
            meas = meas_of(data)
            t = meas.t
            ref = guidance(t, dt_ctrl, meas.payload_pos)
            if any_broken:
                ref = dataclasses.replace(ref, tethered=~broken)
            cmd = ctrl(meas, ref, dt_ctrl)
            if schedule.active:
                st = schedule.at(t)
                for e in schedule.fired(t):
                    metrics.events.append({"type": e.type, "time_s": t, "vehicle": e.vehicle or None})
                    if log:
                        log.event(t, describe(e), "warning")
                    if e.type == "cable_break" and not broken[e.vehicle - 1]:
                        metrics.breaks.append({"cable": e.vehicle, "time_s": t, "cause": "event"})
                model.opt.wind[:] = st.current
                broken |= st.broken
                any_broken = bool(broken.any())
                rest_length[:] = st.rest_length
                gain = st.thruster_gain
                degraded = bool((gain != 1.0).any())
                force = st.force
                model.body_gravcomp[payload_buoy] = base_gravcomp - st.weight_delta_n / (CHILD_MASS * GRAVITY)
                data.xfrc_applied[scene.vehicle_bodies, :3] = force
            if any_broken or schedule.active:
                # a broken cable is a tendon that can never go taut again
                model.tendon_range[scene.cables, 1] = np.where(broken, _BROKEN_LENGTH, rest_length)
            if degraded:
                # a degraded or failed thruster: what is logged and applied is what it gives
                cmd = dataclasses.replace(cmd, tau_bar=cmd.tau_bar * gain[:, None])
            tension = data.sensordata[sens].copy()
            if tick:
                if _check_breaks(metrics, sc, t, peak, broken, log):
                    any_broken = True
            _update_metrics(metrics, meas, ref, cmd, tension, dt_ctrl, log)
            if has_obstacles:
                _update_contacts(metrics, model, data, scene, log, check_clearance=tick % sc.log_every == 0)
                if metrics.collisions:
                    status, reason = "collision", f"contact with an obstacle at t = {t:.2f} s"
                    break
            if recorder is not None and tick % sc.log_every == 0:
                centers, vels = guidance.obstacle_state(t) if has_obstacles else (None, None)
                recorder.tick(t, data, meas, ref, cmd, tension, rest_length, broken, force, centers, vels)
            if math.dist(meas.payload_pos.tolist(), goal_xyz) <= sc.planner.goal_tolerance_m:
                status, reason = "reached_goal", f"payload within {sc.planner.goal_tolerance_m} m of the goal"
                break

            data.ctrl[act] = cmd.tau_bar.ravel()
            if any_moving:
                centers = guidance.obstacle_centers(t + dt_ctrl)
                data.mocap_pos[scene.obstacle_mocap[moving]] = centers[moving]
            warn0 = data.warning[badqacc].number
            if sens_view is not None:
                # step by step so that tension peaks (snatch loads) between control ticks are seen
                peak[:] = 0.0
                for _ in range(sc.substeps):
                    mujoco.mj_step(model, data)
                    np.maximum(peak, sens_view, out=peak)
            else:
                mujoco.mj_step(model, data, nstep=sc.substeps)
                peak[:] = data.sensordata[sens]
            metrics.peaks[metrics.n_peaks] = peak
            metrics.n_peaks += 1
            # A bad acceleration makes MuJoCo reset the state silently; NaN or runaway speeds mean the same.
            vmax = float(np.abs(data.qvel).max())
            if data.warning[badqacc].number > warn0 or not math.isfinite(vmax) or vmax > _RUNAWAY_SPEED:
                status = "diverged"
                reason = (
                    f"numerical divergence in the tick from t = {t:.3f} s (max |qvel| {vmax:.3g} m/s, "
                    f"{data.warning[badqacc].number - warn0} bad-acceleration warnings)"
                )
                break
            if on_tick is not None:
                on_tick(float(data.time), model, data)
            if writer is not None:
                writer.on_tick(float(data.time), model, data)
            if bar is not None and (tick + 1) % ticks_per_s == 0:
                bar.update(1)
        if status == "timeout" and broken.any():
            status, reason = (
                "cable_broken",
                f"cables {[int(i) + 1 for i in np.nonzero(broken)[0]]} broke; {reason}",
            )
    except (KeyboardInterrupt, Interrupted) as exc:
        status = "interrupted"
        reason = f"{'SIGINT' if isinstance(exc, KeyboardInterrupt) else exc} at t = {data.time:.3f} s"
    except Exception as exc:
        status = "error"
        reason = f"{exc.__class__.__name__}: {exc} at t = {data.time:.3f} s"
        raise
    finally:
        if old_term is not None:
            signal.signal(signal.SIGTERM, old_term)
        if old_int is not None:
            signal.signal(signal.SIGINT, old_int)
        if bar is not None:
            bar.close()
        wall = time.perf_counter() - wall0
        if writer is not None:
            writer.close()
        summary = _summary(metrics, sc, data, status, reason, wall, seed, goal, scene)
        mcap_path = summary_path = None
        if out is not None and log is not None and mcap_tmp is not None:
            level = "info" if status in ("reached_goal", "timeout") else "error"
            log.event(float(data.time), f"run ended: {status} ({reason})", level)
            log.close(summary)
            mcap_path = out / "run.mcap"
            os.replace(mcap_tmp, mcap_path)
            summary_path = out / "summary.json"
            write_summary(summary_path, summary)
    return RunResult(summary=summary, mcap_path=mcap_path, summary_path=summary_path)


def _main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def _update_metrics(
    m: _Metrics,
    meas: Measurement,
    ref: Reference,
    cmd: Command,
    tension: np.ndarray,
    dt: float,
    log: RunLog | None,
) -> None:
    t = meas.t
    if m.compiled:
        taut = m._taut_buf
        emax, sq, tmax, effort, swing = tick_figures(
            meas.hand_pos, meas.payload_pos, ref.edges, ref.d, tension, SLACK_TENSION_N, cmd.tau_bar,
            m.limits, taut,
        )  # fmt: skip
        nerr = len(ref.d)
    else:
        p = m.nodes
        p[:N_VEHICLES] = meas.hand_pos
        p[N_VEHICLES] = meas.payload_pos
        diff = p[ref.edges[:, 0]] - p[ref.edges[:, 1]]
        err = np.sqrt((diff * diff).sum(axis=1)) - ref.d
        emax = float(max(err.max(), -err.min()))
        sq, nerr = float(err @ err), err.size
        tmax = float(tension.max())
        taut = tension > SLACK_TENSION_N
        u = cmd.tau_bar / m.limits
        effort = float((u * u).sum())
        swing = _swing_deg(meas)
    k = m.k
    m.times[k] = t
    m.max_err[k] = emax
    m.sq_err_sum += sq
    m.sq_err_n += nerr
    if tmax > m.max_tension:
        m.max_tension = tmax
    if m.taut is not None and (taut != m.taut).any():
        for i in np.nonzero(m.taut & ~taut)[0]:
            m.slack_events += 1
            if log:
                log.event(t, f"cable_{i + 1} went slack", "warning")
        for i in np.nonzero(~m.taut & taut)[0]:
            if log:
                log.event(t, f"cable_{i + 1} taut again (tension {tension[i]:.1f} N)")
    if m.taut is None:
        m.taut = taut.copy()
    else:
        m.taut[:] = taut
    m.tauts[k] = taut
    m.scales[k] = ref.scale
    m.k = k + 1
    if swing > m.max_swing:
        m.max_swing = swing
    m.effort += effort * dt


def _check_breaks(
    m: _Metrics, sc: Scenario, t: float, peak: np.ndarray, broken: np.ndarray, log: RunLog | None
) -> bool:
    """Tension peaks of the last tick: the maximum, overloads, breaks on overload; True if a cable broke."""
    pmax = float(peak.max())
    if pmax > m.max_tension:
        m.max_tension = pmax
    if not pmax > sc.cable.breaking_strength_n:
        return False
    snapped = False
    over = (peak > sc.cable.breaking_strength_n) & ~broken
    for i in np.nonzero(over)[0]:
        m.overloads += 1
        msg = f"cable_{i + 1} overloaded: {peak[i]:.0f} N > {sc.cable.breaking_strength_n:g} N"
        if sc.cable.breaks_on_overload:
            broken[i] = True
            snapped = True
            m.breaks.append(
                {"cable": int(i + 1), "time_s": t, "cause": "overload", "tension_n": float(peak[i])}
            )
            msg += ", broken"
        if log:
            log.event(t, msg, "error")
    return snapped


def _update_contacts(
    m: _Metrics,
    model: mujoco.MjModel,
    data: mujoco.MjData,
    scene: Scene,
    log: RunLog | None,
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
        m.min_clearance = min(m.min_clearance, _clearance(model, data, scene, below=m.min_clearance))


class _Recorder:
    """Writes the contract's topics at each log tick, from the tick's measurement and reference.

    Holds what does not change during a run (ids, names, sizes), so a log tick only formats
    and writes.
    """

    def __init__(self, log: RunLog, sc: Scenario, scene: Scene, meas_of: Measurer) -> None:
        self.log, self.scene, self.meas_of = log, scene, meas_of
        self.tf_bodies = np.concatenate([scene.vehicle_bodies, [scene.payload_body]])
        self.names = [o.name for o in sc.obstacles]
        self.size = np.array([o.size_m for o in sc.obstacles], dtype=float).reshape(-1, 3)
        self.exponents = np.array([o.exponents for o in sc.obstacles], dtype=float).reshape(-1, 3)
        self.moving = scene.obstacle_mocap >= 0
        # cables coloured blue (no load) to red (four times their share of the payload's weight)
        self.tension_scale = max(4.0 * abs(sc.payload.net_weight_n) / N_VEHICLES, 1.0)
        # /tf rows: the five bodies, the waypoint, the moving obstacles (filled in place each log tick)
        n_frames = len(self.tf_bodies) + 1 + int(self.moving.sum())
        self._pos = np.zeros((n_frames, 3))
        self._quat = np.tile([1.0, 0.0, 0.0, 0.0], (n_frames, 1))
        self._rgba = np.ones((N_VEHICLES, 4))
        self._rgba[:, 1] = 0.2
        # what a log tick derives from MuJoCo's arrays, by `_metrics_jit.log_frame` (the same numbers);
        # False: the numpy expressions of `tick`, the reference
        self.compiled = True

    @staticmethod
    def frames(sc: Scenario) -> list[str]:
        """/tf child frames: the vehicles, the payload, the waypoint, then each moving obstacle."""
        return (
            [f"uuv_{i + 1}" for i in range(N_VEHICLES)]
            + ["payload", "waypoint"]
            + [f"obstacle/{o.name}" for o in sc.obstacles if o.motion != "static"]
        )

    def setup(self, t: float, centers: np.ndarray) -> None:
        """The scene's shapes for Foxglove (foxglove.SceneUpdate), once."""
        m = self.scene.model
        hull = 2 * m.geom_size[self.scene.collision_geoms]
        ellipsoids = [
            (f"uuv_{i + 1}", f"uuv_{i + 1}", hull[i], (0.95, 0.75, 0.1, 1.0)) for i in range(N_VEHICLES)
        ]
        ellipsoids.append(("payload", "payload", hull[N_VEHICLES], (0.85, 0.25, 0.2, 1.0)))
        meshes = []
        for k, name in enumerate(self.names):
            verts, faces = superquadric_mesh(self.size[k], self.exponents[k], n_lat=12, n_lon=24)
            if self.moving[k]:
                meshes.append(
                    (
                        f"obstacle/{name}",
                        f"obstacle/{name}",
                        np.zeros(3),
                        verts,
                        faces,
                        (0.55, 0.35, 0.6, 0.8),
                    )
                )
            else:
                meshes.append(("world", f"obstacle/{name}", centers[k], verts, faces, (0.45, 0.5, 0.55, 0.8)))
        self.log.scene_setup(t, ellipsoids=ellipsoids, meshes=meshes)

    def tick(
        self,
        t: float,
        data: mujoco.MjData,
        meas: Measurement,
        ref: Reference,
        cmd: Command,
        tension: np.ndarray,
        rest_length: np.ndarray,
        broken: np.ndarray,
        force: np.ndarray,
        centers: np.ndarray | None,
        vels: np.ndarray | None,
    ) -> None:
        log, scene = self.log, self.scene
        nb = len(self.tf_bodies)
        pos, quat = self._pos, self._quat
        if self.compiled:
            roll, actual, length = np.empty(N_VEHICLES), np.empty(len(ref.d)), np.empty(N_VEHICLES)
            taut = np.empty(N_VEHICLES, dtype=bool)
            dist_true, tow, hook = (
                np.empty((N_VEHICLES, 3)),
                np.empty((N_VEHICLES, 3)),
                np.empty((N_VEHICLES, 3)),
            )
            rgba = self._rgba
            log_frame(
                data.xpos, data.xquat, data.xmat, data.site_xpos, data.ten_length, self.tf_bodies,
                scene.vehicle_bodies, scene.tow_sites, scene.hook_sites, scene.cables, meas.hand_pos,
                meas.payload_pos, ref.edges, tension, force, broken, SLACK_TENSION_N, self.tension_scale,
                pos, quat, roll, actual, length, taut, dist_true, tow, hook, rgba,
            )  # fmt: skip
        else:
            pos[:nb] = data.xpos[self.tf_bodies]
            quat[:nb] = data.xquat[self.tf_bodies]
            roll = self.meas_of.roll(data)
            p = np.vstack([meas.hand_pos, meas.payload_pos[None]])
            diff = p[ref.edges[:, 0]] - p[ref.edges[:, 1]]
            actual = np.sqrt((diff * diff).sum(axis=1))
            length = data.ten_length[scene.cables]
            taut = tension > SLACK_TENSION_N
            # The true disturbance on each vehicle: its cable's pull (tension along the cable, towards
            # the hook) plus the random force; the controller's design model knows neither.
            tow = data.site_xpos[scene.tow_sites]
            hook = data.site_xpos[scene.hook_sites]
            u = hook - tow
            u /= np.maximum(np.sqrt((u * u).sum(axis=1)), 1e-9)[:, None]
            dist_true = tension[:, None] * u + force
            x = np.minimum(tension / self.tension_scale, 1.0)
            rgba = self._rgba
            rgba[:, 0], rgba[:, 1], rgba[:, 2], rgba[:, 3] = x, 0.2, 1.0 - x, 1.0
            rgba[~taut] = (0.6, 0.6, 0.6, 0.6)
            rgba[broken] = (1.0, 0.0, 0.0, 0.3)
        pos[nb] = ref.waypoint
        if centers is not None and nb + 1 < len(pos):
            pos[nb + 1 :] = centers[self.moving]
        log.tf(t, pos, quat)
        log.state(
            t,
            hand=meas.hand_pos,
            body=meas.body_pos,
            payload=meas.payload_pos,
            payload_velocity=meas.payload_vel,
            waypoint=ref.waypoint,
            waypoint_velocity=ref.waypoint_vel,
            hand_velocity=meas.hand_vel,
            pitch=meas.theta,
            heading=meas.phi,
            roll=roll,
            payload_swing_deg=_swing_deg(meas),
            current=np.asarray(scene.model.opt.wind),
        )
        log.formation(t, edges=ref.edges, desired=ref.d, actual=actual, scale=ref.scale)
        log.cables(t, tension=tension, length=length, taut=taut, broken=broken, rest_length=rest_length)
        log.control(
            t,
            tau_bar=cmd.tau_bar,
            tau_hand=cmd.tau_hand,
            phi_hat=cmd.phi_hat,
            w_hat_norm=cmd.w_hat_norm,
            disturbance_estimate=cmd.disturbance_estimate,
            disturbance_true=dist_true,
        )
        if self.names and centers is not None and vels is not None:
            log.obstacles(
                t, names=self.names, center=centers, size=self.size, exponents=self.exponents, velocity=vels
            )
        log.scene_cables(t, tow=tow, hook=hook, rgba=rgba)


def _summary(
    m: _Metrics,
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
    }
