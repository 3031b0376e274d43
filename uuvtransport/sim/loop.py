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
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from uuvtransport import __version__
from uuvtransport.config.schema import Scenario, scenario_to_toml
from uuvtransport.control.interface import (
    N_VEHICLES,
    Controller,
)
from uuvtransport.guidance.planner import Guidance
from uuvtransport.io.log import RunLog
from uuvtransport.kernels import warm_up
from uuvtransport.model import names
from uuvtransport.model.scene import CHILD_MASS, GRAVITY, build_scene
from uuvtransport.sim.build import initial_state, make_controller
from uuvtransport.sim.faults import Schedule, describe
from uuvtransport.sim.live import (
    _check_breaks,
    _Metrics,
    _summary,
    _update_contacts,
    _update_metrics,
)
from uuvtransport.sim.measure import Measurer
from uuvtransport.sim.recorder import Recorder

__all__ = [
    "STATUSES",
    "RunResult",
    "run",
    "write_summary",
]

# The contract's six, plus "error" for an exception inside the loop (the log is still closed).
STATUSES = ("reached_goal", "timeout", "collision", "cable_broken", "diverged", "interrupted", "error")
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
    warm_up()  # every kernel loaded before the first tick (a run's wall time excludes compiling)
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
    recorder: Recorder | None = None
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
        log = RunLog(mcap_tmp, run_meta, scenario_to_toml(sc), Recorder.frames(sc))
        recorder = Recorder(log, sc, scene, meas_of)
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
        from uuvtransport.viz.render import VideoWriter  # lazily: plain runs need no GL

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
