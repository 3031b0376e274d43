"""The steppable simulation: per control tick, measure, plan, control, step MuJoCo.

`Simulation` owns the world (the compiled scene, MuJoCo's data, the fault schedule, the obstacles'
motion) and is handed the parts that decide (a controller, a planner) and the observers that watch
(the MCAP recorder, a video writer, a progress bar, a user's own). Only this module and the scene
builder step MuJoCo; the parts see plain arrays.

    sim = Simulation(load_scenario("single_lift"))
    tick = sim.reset(seed=1)
    while not tick.done:
        tick = sim.step()
    res = sim.result()          # .summary (typed), .trace (per-tick arrays)
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import mujoco
import numpy as np

from uuvtransport import signals
from uuvtransport.config.schema import Scenario, check_value
from uuvtransport.control.interface import N_VEHICLES, Command, Controller, Measurement, Reference
from uuvtransport.guidance.formation import EDGES
from uuvtransport.kernels import warm_up
from uuvtransport.model import names
from uuvtransport.model.scene import CHILD_MASS, GRAVITY, Scene, build_scene, cable_laws
from uuvtransport.sensing.pipeline import Sensing, SensingTick, make_sensing
from uuvtransport.sim import cable_line, physics
from uuvtransport.sim.build import initial_state, make_controller, make_planner, obstacle_field
from uuvtransport.sim.faults import Schedule, describe
from uuvtransport.sim.live import (
    SLACK_TENSION_N,
    LiveMetrics,
    check_breaks,
    summary_dict,
    update_contacts,
    update_metrics,
)
from uuvtransport.sim.measure import Measurer
from uuvtransport.sim.summary import SimResult, Summary, TraceBuffer

if TYPE_CHECKING:
    from uuvtransport.guidance.iff import ObstacleField

__all__ = [
    "Simulation",
    "Tick",
    "LogEvent",
    "Observer",
    "Planner",
    "RUNNING",
    "SLACK_TENSION_N",
    "check_tau_bar",
]

RUNNING = "running"
_RUNAWAY_SPEED = 50.0  # m/s; no body of this system moves near this unless the physics has blown up


@dataclass(frozen=True)
class LogEvent:
    """Something that happened at one instant: a fault, a cable going slack, a contact.

    Attributes:
        t: simulation time, s.
        text: one line for a person.
        level: "info", "warning" or "error".
    """

    t: float
    text: str
    level: str = "info"


@dataclass(frozen=True)
class Tick:
    """The state of a simulation at one control tick, and what the parts made of it.

    Attributes:
        index: tick number (0 at reset).
        t: simulation time, s.
        measurement: what the controller was told (plain arrays, SI).
        reference: what the planner asked for.
        command: what the controller answered (`tau_bar` (4, 3) is applied over the next tick).
        tension: (4,) cable tensions at t, N.
        peak_tension: (4,) the largest tension over the physics steps that led to t, N.
        status: "running" until the run ends, then one of summary.STATUSES.
        reason: why it ended ("" while running).
        done: True once the run has ended; `step()` then raises.
        events: what happened at this tick (also written to the log's events by the recorder).
        log: True where the recorder writes the tick's state (the log rate).
        sensing: with sensing, links or thrusters on (`uuvtransport.sensing`), what they made of the
            tick: the fleet's estimate (which the planner and controllers got; `measurement` stays the
            truth), each vehicle's view with links; None when all are off.
    """

    index: int
    t: float
    measurement: Measurement
    reference: Reference
    command: Command
    tension: np.ndarray
    peak_tension: np.ndarray
    status: str
    reason: str
    done: bool
    events: tuple[LogEvent, ...] = ()
    log: bool = False
    sensing: SensingTick | None = None


@runtime_checkable
class Observer(Protocol):
    """Watches a simulation; never changes it. Every method is optional to implement meaningfully."""

    def on_reset(self, sim: Simulation, tick: Tick) -> None:
        """After `reset`: the first tick (t = 0)."""

    def on_tick(self, sim: Simulation, tick: Tick) -> None:
        """After each `step`: the new tick (also the final one, with `done`)."""

    def on_close(self, sim: Simulation, result: SimResult) -> None:
        """Once, when the run has ended (whatever ended it)."""


@runtime_checkable
class Planner(Protocol):
    """Makes each tick's `Reference` (waypoint and desired formation) from the measured payload.

    `uuvtransport.guidance.planner.Guidance` (IFF + formation scaler) is the default.
    """

    def __call__(self, t: float, dt: float, payload: np.ndarray) -> Reference:
        """The reference at time t (s) over a tick dt (s), given the payload node (3,) m."""
        ...


def _first_nonfinite(meas: Measurement, ref: Reference, cmd: Command) -> str:
    """The name of the first non-finite quantity of a tick ("" when its command is finite).

    The fast test sums the command, which every state and reference quantity flows into through the
    controller (NaN and ±inf survive a sum); a state that goes non-finite with a finite command is
    caught after the physics step (its velocities). Every array is scanned by name only when the
    test fails.
    """
    if math.isfinite(float(cmd.tau_bar.sum())):
        return ""
    groups = (
        ("state", (("hand_pos", meas.hand_pos), ("hand_vel", meas.hand_vel), ("eta", meas.eta),
                   ("payload_pos", meas.payload_pos), ("payload_vel", meas.payload_vel))),
        ("reference", (("waypoint", ref.waypoint), ("waypoint_vel", ref.waypoint_vel), ("d", ref.d),
                       ("d_dot", ref.d_dot), ("shape", ref.shape))),
        ("command", (("tau_bar", cmd.tau_bar),)),
    )  # fmt: skip
    for group, arrays in groups:
        for name, a in arrays:
            if not np.isfinite(a).all():
                return f"{group} ({name})"
    return "value overflow"


TAU_BAR_SHAPE = (N_VEHICLES, 3)  # surge N, pitch N·m, yaw N·m per vehicle


def check_tau_bar(tau_bar: Any) -> np.ndarray:
    """τ̄ as a (4, 3) float array, exactly as given: never reshaped, never cast from complex.

    Returns a new array (the caller's is not kept). Non-finite entries are kept: `Simulation.step`
    ends the run on them.

    Raises:
        ValueError: not an array of real numbers (complex, strings, objects, ragged lists), or a shape
            other than (4, 3) (a (3, 4), (12,) or (4, 3, 1) array would put one vehicle's command on
            another's axes).
    """
    try:
        a = np.array(tau_bar)
    except (TypeError, ValueError) as exc:  # a ragged list
        raise ValueError(
            f"tau_bar: expected an array of shape {TAU_BAR_SHAPE} of real numbers ({exc})"
        ) from None
    if a.dtype == np.bool_ or not (np.issubdtype(a.dtype, np.integer) or np.issubdtype(a.dtype, np.floating)):
        raise ValueError(
            f"tau_bar: expected real numbers of shape {TAU_BAR_SHAPE} (surge N, pitch N·m, yaw N·m per "
            f"vehicle), got dtype {a.dtype}"
        )
    if a.shape != TAU_BAR_SHAPE:
        raise ValueError(
            f"tau_bar: expected shape {TAU_BAR_SHAPE} (surge N, pitch N·m, yaw N·m per vehicle), "
            f"got shape {a.shape}"
        )
    return a.astype(np.float64)


class _WarningRouter:
    """MuJoCo's warnings go to the stepping simulation's events, not to MUJOCO_LOG.TXT in the cwd."""

    def __init__(self) -> None:
        self.sink: _Events | None = None
        self.installed = False

    def install(self) -> None:
        if not self.installed:
            mujoco.set_mju_user_warning(self)
            self.installed = True

    def __call__(self, text: str) -> None:
        if self.sink is not None:
            self.sink.event(-1.0, f"MuJoCo warning: {text.strip()}", "warning")
        else:
            print(f"MuJoCo warning: {text.strip()}", file=sys.stderr)


_WARNINGS = _WarningRouter()


class _Events:
    """The per-tick event sink the metrics write into (`.event(t, text, level)`, as the log has)."""

    def __init__(self) -> None:
        self.items: list[LogEvent] = []

    def event(self, t: float, text: str, level: str = "info") -> None:
        self.items.append(LogEvent(float(t), text, level))

    def take(self, t: float | None = None) -> tuple[LogEvent, ...]:
        """The events so far (those without a time, such as MuJoCo's warnings, get `t`)."""
        if not self.items:
            return ()
        out = tuple(e if e.t >= 0 or t is None else dataclasses.replace(e, t=t) for e in self.items)
        self.items.clear()
        return out


class Simulation:
    """A scenario's world, stepped one control tick at a time.

    Args:
        scenario: the validated scenario (`load_scenario`).
        controller: decides τ̄ each tick (`control.interface.Controller`); None: the one that
            `controller.kind` names.
        planner: makes each tick's `Reference` (`Planner`); None: IFF guidance from the scenario.
            A planner passed in is reset by `reset` if it has a `reset()` method.
        observers: see every tick (`Observer`): the MCAP recorder, a video writer, a progress bar.
        trace: keep the per-tick `Trace` (~0.4 kB a tick: 30 MB for an hour at 20 Hz); False for
            long runs that need only the summary and the log (the trace is then empty).

    Raises:
        uuvtransport.guidance.iff.PlanningError: the start or goal lies inside an obstacle.
    """

    def __init__(
        self,
        scenario: Scenario,
        *,
        controller: Controller | None = None,
        planner: Planner | None = None,
        observers: Sequence[Observer] = (),
        trace: bool = True,
    ) -> None:
        self.scenario = sc = scenario
        self.keep_trace = trace
        warm_up()  # every kernel loaded before the first tick (a run's wall time excludes compiling)
        self.controller: Controller = controller if controller is not None else make_controller(sc)
        self.controller_name = sc.controller.kind if controller is None else type(controller).__name__
        self._own_controller = controller is None
        self._own_planner = planner is None
        self.planner: Planner = planner if planner is not None else make_planner(sc)
        self.observers: list[Observer] = list(observers)
        self.dt = sc.sim.timestep_s * sc.substeps
        self.n_ticks = int(math.ceil(sc.duration_s / self.dt - 1e-9))
        self.obstacles: ObstacleField = obstacle_field(sc)
        self._has_obstacles = bool(sc.obstacles)
        self.scene: Scene | None = None
        self.model: mujoco.MjModel | None = None
        self.data: mujoco.MjData | None = None
        self.seed = sc.seed
        self._stop: list[str] = []
        self._tick: Tick | None = None
        self._result: SimResult | None = None

    # ---------------------------------------------------------------------------------- reset

    def reset(self, seed: int | None = None) -> Tick:
        """Build the world at t = 0 from the seed (default: the scenario's) and return the first tick.

        The same seed gives the same run: initial offsets and headings, disturbances, NN weights.

        Raises:
            ScenarioError: a seed that the scenario file's `seed` would not take (checked first).
        """
        sc = self.scenario
        # the scenario file's rule for a seed (an integer in range; numpy integers too, never a float)
        new_seed = sc.seed if seed is None else check_value(Scenario, "seed", seed, "seed")
        if self._tick is not None and not self._tick.done:
            self.stop("reset before the end")  # the run under way closes first (its log stays whole)
        self.seed = new_seed
        rng = np.random.default_rng(self.seed)
        self.initial = init = initial_state(sc, rng)
        self.scene = scene = build_scene(sc, init)
        self.model = model = scene.model
        self.data = data = mujoco.MjData(model)
        _WARNINGS.install()
        mujoco.mj_resetDataKeyframe(model, data, model.key("start").id)
        mujoco.mj_forward(model, data)
        if self._tick is not None and self._own_planner:
            self.planner = make_planner(sc)  # a fresh waypoint and scale for the new run
        elif self._tick is not None and hasattr(self.planner, "reset"):
            self.planner.reset()
        self.controller.reset(self.seed)
        self.measure = Measurer(scene, sc.vehicle.hand_offset_m)
        # sensing, links and thrusters (uuvtransport.sensing): None when all are off, the exact-state loop
        self.sensing: Sensing | None = make_sensing(sc, sc.substeps)
        self._paths = self.sensing is not None and self.sensing.wants_paths
        if self.sensing is not None:  # with links, one controller per vehicle, each on its own view
            own = (lambda: make_controller(sc)) if self._own_controller else None
            self._controllers = self.sensing.controllers(self.controller, self.seed, make=own)
            if self._paths:
                self.measure.start_path(sc.substeps)
        self._limits = limits = np.array(
            [sc.vehicle.max_surge_n, sc.vehicle.max_pitch_nm, sc.vehicle.max_yaw_nm]
        )
        self.metrics = LiveMetrics(tolerance=sc.formation.tolerance_m, limits=limits, n_ticks=self.n_ticks)
        self._events = _Events()
        self._act = scene.actuators.ravel()
        self._moving = scene.obstacle_mocap >= 0
        self._any_moving = bool(self._moving.any())
        self.rest_length = np.full(N_VEHICLES, sc.cable.length_m)
        self.broken = np.zeros(N_VEHICLES, dtype=bool)
        self._any_broken = False  # broken.any(), kept up to date where broken changes
        self.schedule = Schedule(sc, self.seed)
        self._gain = np.ones(N_VEHICLES)
        self._degraded = False  # some thruster gives less than commanded
        self.force = np.zeros((N_VEHICLES, 3))
        self._payload_buoy = model.body(names.PAYLOAD_BUOYANCY_BODY).id
        self._base_gravcomp = float(model.body_gravcomp[self._payload_buoy])
        sens = scene.cable_sensors
        if not np.all(np.diff(sens) == 1):
            raise ValueError("the scene's cable sensors must be contiguous")  # build_spec adds them in a row
        # a basic slice: a view that tracks every physics step
        self._sens_view = data.sensordata[sens[0] : sens[-1] + 1]
        self._peak = np.zeros(N_VEHICLES)
        # the hulls' quadratic drag and (water.added_mass) the -m_A·v̇ inertia in the mass matrix, stage
        # by stage (sim/physics.py)
        self._hydro = physics.for_scene(scene, sc)
        self._step = self._hydro.stepper(model, data)
        # cables with mass: their drag, added mass and implicit stiffness in the same staged step
        line = cable_line.for_scene(scene, sc)
        if line is not None:
            self._step = cable_line.stepper(model, data, [self._hydro, line])
        # the warnings after which MuJoCo has reset the state (or it holds NaN): the run has diverged
        self._fatal_warnings = tuple(
            int(w) for w in (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQPOS,
                             mujoco.mjtWarning.mjWARN_BADQVEL, mujoco.mjtWarning.mjWARN_BADCTRL)
        )  # fmt: skip
        self._warn_n = data.warning.number
        self._fatal_seen = int(self._warn_n[list(self._fatal_warnings)].sum())
        self._goal = np.asarray(sc.planner.goal_m, dtype=float)
        self._goal_xyz = self._goal.tolist()
        self._trace = TraceBuffer(EDGES)
        self._k = 0
        self._stop.clear()
        self._result = None
        self._wall = 0.0
        t0 = time.perf_counter()
        self._tick = self._observe(0)
        for ob in self.observers:
            ob.on_reset(self, self._tick)
        self._wall += time.perf_counter() - t0
        return self._tick

    def obstacle_state(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(k, 3) centres, m, and velocities, m/s, of the obstacles at time t."""
        if not self._has_obstacles:
            return np.zeros((0, 3)), np.zeros((0, 3))
        return self.obstacles.centers(t), self.obstacles.velocities(t)

    # ----------------------------------------------------------------------------------- step

    def step(self, tau_bar: Any = None) -> Tick:
        """Apply the last tick's command over one control tick (`substeps` physics steps); the new tick.

        Args:
            tau_bar: (4, 3) apply this instead of the controller's command (surge N, pitch N·m,
                yaw N·m per vehicle; clipped to the actuator limits, and degraded by any thruster
                fault as a command would be). For agents that act through `uuvtransport.env`.
                Exactly that shape and a real dtype (see `check_tau_bar`); a non-finite entry
                (NaN, ±inf) ends the run as `diverged`, naming it, before any physics.

        Raises:
            RuntimeError: before `reset`, or once the run is done.
            ValueError: `tau_bar` of another shape or not real numbers; the simulation is untouched
                and steps on.
        """
        tick = self._tick
        if tick is None:
            raise RuntimeError("call reset() before step()")
        if tick.done:
            raise RuntimeError(f"the run has ended ({tick.status}); call reset() to start another")
        u = None if tau_bar is None else check_tau_bar(tau_bar)  # before anything changes
        assert self.data is not None
        data = self.data
        t0 = time.perf_counter()
        _WARNINGS.sink = self._events
        try:
            if self._stop:
                new = self._end(tick, "interrupted", f"{self._stop[0]} at t = {data.time:.3f} s")
            elif u is not None and not np.isfinite(u).all():
                # the README's promise: a non-finite command ends the run (never clipped to full thrust)
                i, j = (int(x) for x in np.argwhere(~np.isfinite(u))[0])
                why = f"non-finite command (tau_bar[{i}, {j}] = {u[i, j]}) at t = {tick.t:.3f} s"
                self._events.event(tick.t, why, "error")
                new = self._end(tick, "diverged", why)
            else:
                new = self._advance_and_observe(tick, u)
            self._tick = new
            for ob in self.observers:
                ob.on_tick(self, new)
        except KeyboardInterrupt:
            # Ctrl-C without a handler (or raised by an observer): the run ends, its log stays whole
            new = self._tick = self._end(
                self._tick or tick, "interrupted", f"SIGINT at t = {data.time:.3f} s"
            )
        except BaseException as exc:
            self._wall += time.perf_counter() - t0
            self._tick = self._end(
                self._tick or tick, "error", f"{exc.__class__.__name__}: {exc} at t = {data.time:.3f} s"
            )
            self._close()
            raise
        finally:
            _WARNINGS.sink = None
        self._wall += time.perf_counter() - t0  # the tick's whole cost, observers included
        if new.done:
            self._close()
        return new

    def _advance_and_observe(self, tick: Tick, tau_bar: np.ndarray | None = None) -> Tick:
        sc, model, data = self.scenario, self.model, self.data
        assert model is not None and data is not None and self.scene is not None
        if tau_bar is None:
            data.ctrl[self._act] = tick.command.tau_bar.ravel()
        else:
            u = np.clip(tau_bar, -self._limits, self._limits)
            data.ctrl[self._act] = (u * self._gain[:, None]).ravel()
        # with thrusters, the τ̄ they give at each physics step (None: the command acts as given)
        given = None if self.sensing is None else self.sensing.thrust(data.ctrl[self._act].reshape(-1, 3))
        if self._any_moving:
            centers = self.obstacles.centers(tick.t + self.dt)
            data.mocap_pos[self.scene.obstacle_mocap[self._moving]] = centers[self._moving]
        # step by step so that tension peaks (snatch loads) between control ticks are seen
        peak, tension = self._peak, self._sens_view
        peak[:] = 0.0
        step = self._step
        if self.sensing is None:
            for _ in range(sc.substeps):
                step()
                np.maximum(peak, tension, out=peak)
        else:  # thrusters: what they give, step by step; the IMU: the vehicles' motion at each step
            ctrl, act, record = data.ctrl, self._act, self.measure.record if self._paths else None
            for j in range(sc.substeps):
                if given is not None:
                    ctrl[act] = given[j].ravel()
                step()
                np.maximum(peak, tension, out=peak)
                if record is not None:
                    record(data, j)
        m = self.metrics
        m.peaks[m.n_peaks] = peak
        m.n_peaks += 1
        if self.keep_trace:
            self._trace.peak_tension[self._trace.n - 1] = peak
        # A bad acceleration, position, velocity or control makes MuJoCo reset the state silently;
        # NaN or runaway speeds mean the same.
        vmax = float(np.abs(data.qvel).max())
        w, (i0, i1, i2, i3) = self._warn_n, self._fatal_warnings  # a view of MuJoCo's warning counters
        fatal = int(w[i0]) + int(w[i1]) + int(w[i2]) + int(w[i3])
        nwarn, self._fatal_seen = fatal - self._fatal_seen, fatal
        if nwarn or not math.isfinite(vmax) or vmax > _RUNAWAY_SPEED:
            return self._end(
                tick,
                "diverged",
                f"numerical divergence in the tick from t = {tick.t:.3f} s (max |qvel| {vmax:.3g} m/s, "
                f"{nwarn} MuJoCo warnings that reset the state)",
            )
        self._k += 1
        if self._k >= self.n_ticks:
            status, reason = "timeout", f"the payload did not reach the goal within {sc.duration_s:g} s"
            if self.broken.any():
                status, reason = (
                    "cable_broken",
                    f"cables {[int(i) + 1 for i in np.nonzero(self.broken)[0]]} broke; {reason}",
                )
            return self._end(tick, status, reason)
        return self._observe(self._k)

    def _end(self, last: Tick, status: str, reason: str) -> Tick:
        """The final tick: the state where the run stopped, with the last reference and command."""
        assert self.data is not None
        meas = self.measure(self.data)
        return dataclasses.replace(
            last,
            index=self._k,
            t=float(self.data.time),
            measurement=meas,
            status=status,
            reason=reason,
            done=True,
            events=self._events.take(float(self.data.time)),
            log=False,
            tension=self._sens_view.copy(),
            peak_tension=self._peak.copy(),
        )

    def _observe(self, k: int) -> Tick:
        """Tick k's measurement, reference, command and bookkeeping (before its physics steps)."""
        sc, model, data, m = self.scenario, self.model, self.data, self.metrics
        assert model is not None and data is not None and self.scene is not None
        scene, broken = self.scene, self.broken
        meas = self.measure(data)
        t = meas.t
        sens = None
        if self.sensing is not None:  # the planner and the controllers get the estimate, not the truth
            truth = self.measure.truth(data, meas, self._sens_view)
            sens = self.sensing.reset(truth, self.seed) if k == 0 else self.sensing.observe(truth)
        ref = self.planner(t, self.dt, meas.payload_pos if sens is None else sens.estimate.payload_pos)
        if self._any_broken:
            ref = dataclasses.replace(ref, tethered=~broken)
        if sens is None:
            cmd = self.controller(meas, ref, self.dt)
        else:
            assert self.sensing is not None
            cmd = self.sensing.command(self._controllers, sens, ref, self.dt)
        ev = self._events
        if self.schedule.active:
            st = self.schedule.at(t)
            for e in self.schedule.fired(t):
                m.events.append({"type": e.type, "time_s": t, "vehicle": e.vehicle or None})
                ev.event(t, describe(e), "warning")
                if e.type == "cable_break" and not broken[e.vehicle - 1]:
                    m.breaks.append({"cable": e.vehicle, "time_s": t, "cause": "event"})
            model.opt.wind[:] = st.current
            broken |= st.broken
            self._any_broken = bool(broken.any())
            self.rest_length[:] = st.rest_length
            self._gain = st.thruster_gain
            self._degraded = bool((self._gain != 1.0).any())
            self.force = st.force
            model.body_gravcomp[self._payload_buoy] = self._base_gravcomp - st.weight_delta_n / (
                CHILD_MASS * GRAVITY
            )
            data.xfrc_applied[scene.vehicle_bodies, :3] = self.force
        if self._any_broken or self.schedule.active:
            # paid out or taken up: the law's rest length (and with it EA/L, C/L); a broken cable: no law
            laws = cable_laws(sc.cable, self.rest_length, broken)
            model.actuator_biasprm[scene.cable_segments, : laws.shape[-1]] = laws
        if self._degraded:
            # a degraded or failed thruster: what is logged and applied is what it gives
            cmd = dataclasses.replace(cmd, tau_bar=cmd.tau_bar * self._gain[:, None])
        tension = self._sens_view.copy()
        bad = _first_nonfinite(meas if sens is None else sens.estimate, ref, cmd)
        if bad:
            ev.event(t, f"non-finite {bad} at t = {t:.3f} s", "error")
            return Tick(
                index=k, t=t, measurement=meas, reference=ref, command=cmd, tension=tension,
                peak_tension=self._peak.copy(), status="diverged",
                reason=f"non-finite {bad} at t = {t:.3f} s", done=True, events=ev.take(t), log=False,
                sensing=sens,
            )  # fmt: skip
        if k and check_breaks(m, sc, t, self._peak, broken, ev):
            self._any_broken = True
        update_metrics(m, meas, ref, cmd, tension, self.dt, ev)
        if self.keep_trace:
            self._record_trace(meas, ref, cmd, tension)
        status, reason = RUNNING, ""
        log = k % sc.log_every == 0
        if self._has_obstacles:
            update_contacts(m, model, data, scene, ev, check_clearance=log)
            if m.collisions:
                status, reason, log = "collision", f"contact with an obstacle at t = {t:.2f} s", False
        if (
            status == RUNNING
            and math.dist(meas.payload_pos.tolist(), self._goal_xyz) <= sc.planner.goal_tolerance_m
        ):
            status, reason = "reached_goal", f"payload within {sc.planner.goal_tolerance_m} m of the goal"
        return Tick(
            index=k,
            t=t,
            measurement=meas,
            reference=ref,
            command=cmd,
            tension=tension,
            peak_tension=self._peak.copy() if k else np.zeros(N_VEHICLES),
            status=status,
            reason=reason,
            done=status != RUNNING,
            events=ev.take(t),
            log=log,
            sensing=sens,
        )

    def _record_trace(self, meas: Measurement, ref: Reference, cmd: Command, tension: np.ndarray) -> None:
        tr = self._trace
        i = tr.n
        if i == tr.capacity:
            tr.grow()
        tr.n = i + 1
        tr.t[i] = meas.t
        tr.hand_pos[i] = meas.hand_pos
        tr.payload_pos[i] = meas.payload_pos
        tr.payload_vel[i] = meas.payload_vel
        tr.d[i] = ref.d
        tr.tension[i] = tension
        tr.tau_bar[i] = cmd.tau_bar
        tr.waypoint[i] = ref.waypoint
        tr.scale[i] = ref.scale

    # ------------------------------------------------------------------------------------ run

    def request_stop(self, reason: str) -> None:
        """End the run at the next tick as `interrupted` (safe from a signal handler: it only sets a flag)."""
        self._stop.append(reason)

    @property
    def stopped_by(self) -> str | None:
        """The first stop request's reason (a signal's name such as "SIGTERM"), or None."""
        return self._stop[0] if self._stop else None

    def run(self, seed: int | None = None, *, handle_signals: bool = True) -> SimResult:
        """Reset (if not yet reset) and step to the end; the result.

        Args:
            seed: the run's seed, if this call resets (default: the scenario's).
            handle_signals: on the main thread, SIGINT, SIGTERM and SIGHUP end the run between ticks
                as `interrupted` (the observers still close: the log stays readable), also one that
                comes while it resets.
        """
        with contextlib.ExitStack() as stack:
            handling = handle_signals and threading.current_thread() is threading.main_thread()
            if handling:
                # the one signal policy (uuvtransport.signals): a signal only raises a flag, which
                # `step` reads between ticks: raised from the handler, an exception could land inside
                # a log write (or the recorder's start in `reset`) and leave a torn or orphaned file
                stack.enter_context(signals.deferred(self._on_signal))
                # past a file size limit a write fails (and the run closes) instead of killing the process
                old = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
                stack.callback(signal.signal, signal.SIGXFSZ, old)
            if self._tick is None or self._tick.done or seed is not None:
                self.reset(seed)
                got = signals.received()
                if handling and got is not None and not self._stop:  # came during reset (which clears)
                    self._on_signal(got)
            tick = self._tick
            assert tick is not None
            while not tick.done:
                tick = self.step()
        return self.result()

    def _on_signal(self, signum: int) -> None:
        self.request_stop(signals.signal_name(signum))

    def stop(self, reason: str = "stopped by the caller") -> SimResult:
        """End a running simulation now as `interrupted`; the result (observers close)."""
        tick = self._tick
        if tick is None:
            raise RuntimeError("call reset() first")
        if not tick.done:
            assert self.data is not None
            self._tick = self._end(tick, "interrupted", f"{reason} at t = {self.data.time:.3f} s")
            for ob in self.observers:
                ob.on_tick(self, self._tick)
            self._close()
        return self.result()

    def result(self) -> SimResult:
        """The summary and trace so far (final once `done`)."""
        if self._result is not None:
            return self._result
        return self._make_result()

    def _make_result(self) -> SimResult:
        tick = self._tick
        if tick is None:
            raise RuntimeError("call reset() first")
        assert self.data is not None and self.scene is not None
        status = tick.status if tick.done else RUNNING
        d = summary_dict(
            self.metrics,
            self.scenario,
            self.data,
            status,
            tick.reason,
            self._wall,
            self.seed,
            self._goal,
            self.scene,
        )
        d["controller"] = self.controller_name
        if self.controller_name != self.scenario.controller.kind:
            d["controller_additions"] = []  # a controller passed in: the scenario's kind did not run
        return SimResult(summary=Summary.from_dict(d), trace=self._trace.freeze())

    def _close(self) -> None:
        if self._result is not None:
            return
        self._result = self._make_result()
        errors: list[BaseException] = []
        for ob in self.observers:
            try:
                ob.on_close(self, self._result)
            except Exception as exc:  # every observer closes, whichever fails
                errors.append(exc)
        if errors:
            raise errors[0]

    @property
    def tick(self) -> Tick | None:
        """The current tick (None before `reset`)."""
        return self._tick

    @property
    def done(self) -> bool:
        return self._tick is not None and self._tick.done


ObserverFactory = Callable[[Simulation], Observer]
