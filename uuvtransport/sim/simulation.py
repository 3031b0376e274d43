"""The steppable simulation: per control tick, measure, plan, control, step the world.

`Simulation` is handed the parts that decide (a controller, a planner) and the observers that watch
(the MCAP recorder, a video writer, a progress bar, a user's own), and builds the world at each reset
(`sim.world.World`: the one owner of MuJoCo's model and data and of every write to them). A tick reads
as plan -> control -> world.step -> metrics, in the order of dm_control's `Environment.step`:

    measure, plan, control          the compiled tick (`kernels.tick.control_tick`: one numba call)
                                    for the shipped parts; a part given as a Python object is called
                                    between the measurement and the checks (`measure_tick`, `post_tick`)
    faults at t                     world.apply_schedule, world.write_laws
    checks and figures              in the same call: gains, finiteness, overloads, the per-tick
                                    figures, the trace, the world's state for observers, the goal
    events, contacts, the ending    Python, only where something happened
    observers                       see the `Tick` (and the scenario): never MuJoCo's data
    world.step                      the command into ctrl, the tick's physics steps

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
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import mujoco
import numpy as np

from uuvtransport import signals
from uuvtransport.config.schema import Scenario, check_value
from uuvtransport.control.interface import (  # Planner: the one protocol, beside Reference
    N_VEHICLES,
    Command,
    Controller,
    Measurement,
    Planner,
    Reference,
)
from uuvtransport.guidance.formation import EDGES
from uuvtransport.kernels import Bound, bind, warm_up
from uuvtransport.kernels.tick import (
    F_CABLES,
    F_GOAL,
    F_NONFINITE,
    F_OVERLOAD,
    PostArgs,
    TickArgs,
    TickLayout,
    measure_tick,
    post_tick,
    readout,
    row_views,
    run_tick,
)
from uuvtransport.model.scene import Scene
from uuvtransport.sensing.pipeline import Sensing, make_sensing
from uuvtransport.sim.build import actuator_limits, initial_state, make_controller, make_planner
from uuvtransport.sim.faults import describe
from uuvtransport.sim.live import (
    SLACK_TENSION_N,
    LiveMetrics,
    clearance,
    overload_events,
    slack_events,
    summary_dict,
)
from uuvtransport.sim.measure import Measurer, MotionPath, measure_ids, truth
from uuvtransport.sim.summary import SimResult, Summary, TraceBuffer
from uuvtransport.sim.tick import LogEvent, RowSource, Tick, WorldState
from uuvtransport.sim.world import RUNAWAY_SPEED, World

if TYPE_CHECKING:
    from uuvtransport.guidance.iff import ObstacleField

__all__ = [
    "Simulation",
    "Tick",
    "LogEvent",
    "WorldState",
    "Observer",
    "Planner",
    "RUNNING",
    "SLACK_TENSION_N",
    "check_tau_bar",
]

RUNNING = "running"


@runtime_checkable
class Observer(Protocol):
    """Watches a simulation; never changes it. Every method is optional to implement meaningfully."""

    def on_reset(self, sim: Simulation, tick: Tick) -> None:
        """After `reset`: the first tick (t = 0)."""

    def on_tick(self, sim: Simulation, tick: Tick) -> None:
        """After each `step`: the new tick (also the final one, with `done`)."""

    def on_close(self, sim: Simulation, result: SimResult) -> None:
        """Once, when the run has ended (whatever ended it)."""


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


def _compiled_planner(planner: Any) -> bool:
    """Whether the planner is the shipped guidance, unmodified: the compiled tick runs it."""
    from uuvtransport.guidance.planner import Guidance

    return isinstance(planner, Guidance) and type(planner).__call__ is Guidance.__call__


def _compiled_controller(controller: Any) -> bool:
    """Whether the controller is the shipped adaptive law, unmodified: the compiled tick runs it."""
    from uuvtransport.control.adaptive_nn import AdaptiveNNController

    return (
        isinstance(controller, AdaptiveNNController)
        and type(controller).__call__ is AdaptiveNNController.__call__
        and type(controller).compiled is AdaptiveNNController.compiled
    )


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

    The shipped guidance and adaptive law run inside the compiled tick (one numba call per tick); any
    other controller or planner, a user's Python object, is called in the tick as it is, with the same
    results for the same numbers (tests/test_tick.py runs the shipped parts both ways).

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
        self.world: World | None = None
        self.seed = sc.seed
        self._stop: list[str] = []
        self._tick: Tick | None = None
        self._result: SimResult | None = None

    # ----------------------------------------------------------------------- the world's faces

    @property
    def scene(self) -> Scene | None:
        """The compiled scene of the current run (None before `reset`)."""
        return self.world.scene if self.world is not None else None

    @property
    def model(self) -> mujoco.MjModel | None:
        """MuJoCo's model of the current run, to read (the World writes it)."""
        return self.world.model if self.world is not None else None

    @property
    def data(self) -> mujoco.MjData | None:
        """MuJoCo's data of the current run, to read (the World writes it; observers read the Tick)."""
        return self.world.data if self.world is not None else None

    @property
    def broken(self) -> np.ndarray:
        """(4,) bool, the cables broken so far (a copy)."""
        assert self.world is not None, "call reset() first"
        return self.world.broken.copy()

    @property
    def rest_length(self) -> np.ndarray:
        """(4,) the cables' rest lengths now, m (a copy)."""
        assert self.world is not None, "call reset() first"
        return self.world.rest_length.copy()

    @property
    def force(self) -> np.ndarray:
        """(4, 3) the random disturbance forces now, N (a copy)."""
        assert self.world is not None, "call reset() first"
        return self.world.force.copy()

    @property
    def obstacles(self) -> ObstacleField:
        """The real obstacles and their motion."""
        assert self.world is not None, "call reset() first"
        return self.world.obstacles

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
        self.world = w = World(sc, init, self.seed)
        _WARNINGS.install()
        if self._tick is not None and self._own_planner:
            self.planner = make_planner(sc)  # a fresh waypoint and scale for the new run
        elif self._tick is not None and hasattr(self.planner, "reset"):
            self.planner.reset()
        self.controller.reset(self.seed)
        scene = w.scene
        self.measure = Measurer(scene, sc.vehicle.hand_offset_m)
        # sensing, links and thrusters (uuvtransport.sensing): None when all are off (the exact-state loop)
        self.sensing: Sensing | None = make_sensing(sc, sc.substeps)
        self._path: MotionPath | None = None
        if self.sensing is not None:  # with links, one controller per vehicle, each on its own view
            own = (lambda: make_controller(sc)) if self._own_controller else None
            self._controllers = self.sensing.controllers(self.controller, self.seed, make=own)
            if self.sensing.wants_paths:
                self._path = MotionPath(scene, sc.substeps)
        self._limits = limits = actuator_limits(sc)
        self.metrics = LiveMetrics(tolerance=sc.formation.tolerance_m, limits=limits, n_ticks=self.n_ticks)
        self._events = _Events()
        self._any_broken = False  # world.broken.any(), kept up to date where broken changes
        self._schedule_active = w.schedule.active
        self._goal = np.asarray(sc.planner.goal_m, dtype=float)
        self._trace = TraceBuffer(EDGES)
        self._k = 0
        self._stop.clear()
        self._result = None
        self._wall = 0.0
        self._setup_tick()
        t0 = time.perf_counter()
        self._tick = self._observe(0)
        for ob in self.observers:
            ob.on_reset(self, self._tick)
        self._wall += time.perf_counter() - t0
        return self._tick

    def _setup_tick(self) -> None:
        """The tick's row, its views and the compiled calls' arguments, bound to their types once."""
        sc, w = self.scenario, self.world
        assert w is not None
        ctrl, planner = self.controller, self.planner
        self.__dict__.pop("_args", None)  # a former run's, packed anew below
        # with sensing the parts run as Python objects on the estimate (`_observe_parts`)
        self._compiled = self.sensing is None and _compiled_planner(planner) and _compiled_controller(ctrl)
        hidden = ctrl.law.nn_hidden if self._compiled else 1  # type: ignore[attr-defined]
        self._edges = np.ascontiguousarray(planner.edges if self._compiled else EDGES, dtype=np.int64)  # type: ignore[attr-defined]
        self.layout = lay = TickLayout(len(self._edges), hidden, w.model.nq, len(sc.obstacles))
        self._row = row = np.zeros(lay.size)
        self._views = row_views(row, lay.offsets)
        lay.view(row, "tethered")[:] = 1.0
        self._mids = measure_ids(w.scene)
        self._L = float(sc.vehicle.hand_offset_m)
        self._log_every = sc.log_every
        self._post_args()
        k0 = np.int64(0)
        self._post = Bound(post_tick)  # the Python path's calls, bound at their first call
        self._measure = Bound(measure_tick)
        self._offsets = lay.offsets
        self._has_obstacles = w.has_obstacles
        self._moving = w.any_moving or w._obstacles_change or bool(getattr(planner, "_moving", False))
        if self._compiled:
            self._guide = planner.arrays  # type: ignore[attr-defined]
            self._law, self._vf_gain = ctrl.compiled(self._edges, self.dt)  # type: ignore[attr-defined]
            self._pack_args()
            self._kernel = bind(run_tick, self._args, k0, 0.0, True)

    def _post_args(self) -> None:
        """`post_tick`'s run settings with the metrics' and the trace's arrays (new after they grow)."""
        sc, m, tr = self.scenario, self.metrics, self._trace
        self._pa = PostArgs(
            m.arrays, tr.arrays(), bool(self.keep_trace), SLACK_TENSION_N,
            float(sc.cable.breaking_strength_n), bool(sc.cable.breaks_on_overload), self._goal,
            float(sc.planner.goal_tolerance_m), float(self.dt),
        )  # fmt: skip
        # ticks until a history is full (the metrics' and, if kept, the trace's)
        self._room = min(len(m.times) - m.k, (tr.capacity - tr.n) if self.keep_trace else 1 << 62)
        if getattr(self, "_compiled", False) and hasattr(self, "_args"):
            self._pack_args()

    def _pack_args(self) -> None:
        """The compiled tick's arguments in one object (`kernels.tick.TickArgs`)."""
        w = self.world
        assert w is not None
        self._args = TickArgs(  # type: ignore[call-arg]
            self._row, self._offsets, w.mj, self._mids, self._L, self._guide, self._edges, self._law,
            self._vf_gain, w.ids, w.state, self._pa,
        )  # fmt: skip

    def _make_room(self) -> None:
        m, tr = self.metrics, self._trace
        if m.k == len(m.times):
            m.grow()
        if self.keep_trace and tr.n == tr.capacity:
            tr.grow()
        self._post_args()

    def obstacle_state(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(k, 3) centres, m, and velocities, m/s, of the obstacles at time t."""
        assert self.world is not None, "call reset() first"
        if not self.world.has_obstacles:
            return np.zeros((0, 3)), np.zeros((0, 3))
        return self.world.obstacles.centers(t), self.world.obstacles.velocities(t)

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
        assert self.world is not None
        w = self.world
        t0 = time.perf_counter()
        _WARNINGS.sink = self._events
        try:
            if self._stop:
                new = self._end(tick, "interrupted", f"{self._stop[0]} at t = {w.time:.3f} s")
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
            new = self._tick = self._end(self._tick or tick, "interrupted", f"SIGINT at t = {w.time:.3f} s")
        except BaseException as exc:
            self._wall += time.perf_counter() - t0
            self._tick = self._end(
                self._tick or tick, "error", f"{exc.__class__.__name__}: {exc} at t = {w.time:.3f} s"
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
        w = self.world
        assert w is not None
        if tau_bar is None:
            w.set_thrust(self._views.cmd.tau_bar)  # the tick's command (its row), as the Tick holds it
        else:
            u = np.clip(tau_bar, -self._limits, self._limits)
            w.set_thrust(u * w.thrust_gain[:, None])
        if self.sensing is None:
            vmax, nwarn = w.step(tick.t + self.dt)
        else:  # thrusters: what they give, step by step; the IMU: the vehicles' motion at each step
            vmax, nwarn = w.step(tick.t + self.dt, self.sensing.thrust(w.thrust()), self._path)
        # A bad acceleration, position, velocity or control makes MuJoCo reset the state silently;
        # NaN or runaway speeds mean the same.
        if nwarn or not math.isfinite(vmax) or vmax > RUNAWAY_SPEED:
            self._record_peak()
            return self._end(
                tick,
                "diverged",
                f"numerical divergence in the tick from t = {tick.t:.3f} s (max |qvel| {vmax:.3g} m/s, "
                f"{nwarn} MuJoCo warnings that reset the state)",
            )
        self._k += 1
        if self._k >= self.n_ticks:
            self._record_peak()
            status, reason = (
                "timeout",
                f"the payload did not reach the goal within {self.scenario.duration_s:g} s",
            )
            if w.broken.any():
                status, reason = (
                    "cable_broken",
                    f"cables {[int(i) + 1 for i in np.nonzero(w.broken)[0]]} broke; {reason}",
                )
            return self._end(tick, status, reason)
        return self._observe(self._k)

    def _record_peak(self) -> None:
        """The last tick's physics peak into the metrics and the trace (a tick that follows does it in
        `post_tick`; this is for a run that ends after the physics)."""
        assert self.world is not None
        peak = self.world.peak
        self.metrics.record_peak(peak)
        if self.keep_trace and self._trace.n:
            self._trace.peak_tension[self._trace.n - 1] = peak

    def _end(self, last: Tick, status: str, reason: str) -> Tick:
        """The final tick: the state where the run stopped, with the last reference and command."""
        w = self.world
        assert w is not None
        t = w.time
        row = self._row.copy()
        v = row_views(row, self.layout.offsets)
        readout(w.mj, w.ids, w.state, v.world)
        tension = w.data.sensordata[w.ids.cable_sensors].copy()
        peak = w.peak.copy()
        log_peak = np.maximum(np.maximum(w.log_peak, peak), tension)
        return dataclasses.replace(
            last,
            index=self._k,
            t=t,
            measurement=self.measure(w.data),
            status=status,
            reason=reason,
            done=True,
            events=self._events.take(t),
            log=False,
            tension=tension,
            peak_tension=peak,
            world=RowSource(row, self.layout, self._edges).world(),
            log_peak_tension=log_peak,
        )

    def _observe(self, k: int) -> Tick:
        """Tick k: faults at t, then measurement, reference, command and the checks (before its
        physics steps)."""
        w = self.world
        assert w is not None
        t = float(w.data.time)
        ev = self._events
        if self._room <= 0:
            self._make_room()
        if self._compiled:
            shape_on = not self._any_broken  # orientation keeping needs every cable, at the tick's start
            if self._any_broken:
                self._views.tethered[:] = ~w.broken
            if self._schedule_active or self._any_broken:
                self._faults(t)
            if self._moving:
                w.track_obstacles(t)
                self.planner.prepare(t, self.dt)  # type: ignore[attr-defined]
            flags = self._kernel(self._args, k, t, shape_on)
            given: dict[str, Any] = {}
        else:
            flags, given = self._observe_parts(k, t)
        self._room -= 1
        if flags & F_NONFINITE:
            return self._diverged(k, t, given)
        m = self.metrics
        if flags & F_OVERLOAD:
            peak = w.peak
            if overload_events(m, self.scenario, t, peak, ev):
                self._any_broken = True
        if flags & F_CABLES:
            slack_events(m, t, self._views.tension, ev)
        status, reason = RUNNING, ""
        log = k % self._log_every == 0
        if self._has_obstacles:
            self._contacts(t, log)
            if m.collisions:
                status, reason, log = "collision", f"contact with an obstacle at t = {t:.2f} s", False
        if status == RUNNING and flags & F_GOAL:
            tol = self.scenario.planner.goal_tolerance_m
            status, reason = "reached_goal", f"payload within {tol} m of the goal"
        tick = Tick.from_row(
            RowSource(self._row.copy(), self.layout, self._edges), k, t, status, reason, status != RUNNING,
            ev.take(t), log, **given,
        )  # fmt: skip
        if log:
            w.log_peak[:] = 0.0  # the log has this tick's peaks; the next logged tick's start here
        return tick

    def _faults(self, t: float) -> None:
        """The schedule's events and state at t into the world, and the cable law where it changed."""
        w = self.world
        assert w is not None
        if self._schedule_active:
            m, ev = self.metrics, self._events
            for e in w.schedule.fired(t):
                m.events.append({"type": e.type, "time_s": t, "vehicle": e.vehicle or None})
                ev.event(t, describe(e), "warning")
                if e.type == "cable_break" and not w.broken[e.vehicle - 1]:
                    m.breaks.append({"cable": e.vehicle, "time_s": t, "cause": "event"})
            w.apply_schedule(t)
            self._any_broken = bool(w.broken.any())
        if self._any_broken or self._schedule_active:
            w.write_laws()

    def _observe_parts(self, k: int, t: float) -> tuple[int, dict[str, Any]]:
        """Tick k with a part given as a Python object: the measurement (compiled), the planner and the
        controller as they are, the faults at t, then `post_tick`. Returns its flags and the Tick's
        measurement, reference and command objects."""
        w = self.world
        assert w is not None
        lay, row = self.layout, self._row
        self._measure(row, lay.offsets, t, w.mj, self._mids, self._L)
        src = RowSource(row.copy(), lay, self._edges)  # a copy: the parts may keep what they are given
        meas = src.measurement()
        sens = self.sensing
        if sens is None:
            ref = self.planner(t, self.dt, meas.payload_pos)
            if self._any_broken:
                ref = dataclasses.replace(ref, tethered=~w.broken)
            cmd = self.controller(meas, ref, self.dt)
        else:  # the planner and the controllers get the estimate; the tick's measurement stays the truth
            true = truth(w.data, meas, w.data.sensordata[w.ids.cable_sensors], self._mids, self._path)
            st = sens.reset(true, self.seed) if k == 0 else sens.observe(true)
            ref = self.planner(t, self.dt, st.estimate.payload_pos)
            if self._any_broken:
                ref = dataclasses.replace(ref, tethered=~w.broken)
            cmd = sens.command(self._controllers, st, ref, self.dt)
        self._faults(t)
        w.track_obstacles(t)
        v = self._views
        r = v.ref
        r.waypoint[:] = ref.waypoint
        r.waypoint_vel[:] = ref.waypoint_vel
        r.shape[:] = ref.shape
        r.scale[0] = ref.scale
        v.tethered[:] = ref.tethered
        c = v.cmd
        c.tau_bar[:] = cmd.tau_bar
        c.tau_hand[:] = cmd.tau_hand
        c.has[:] = 0.0
        if cmd.phi_hat is not None:
            c.phi_hat[:] = cmd.phi_hat
            c.has[0] = 1.0
        if cmd.w_hat_norm is not None:
            c.w_hat_norm[:] = cmd.w_hat_norm
            c.has[1] = 2.0
        if cmd.disturbance_estimate is not None:
            c.disturbance[:] = cmd.disturbance_estimate
            c.has[2] = 1.0
        degraded = bool((w.thrust_gain != 1.0).any())
        if degraded:
            # a degraded or failed thruster: what is logged and applied is what it gives
            cmd = dataclasses.replace(cmd, tau_bar=cmd.tau_bar * w.thrust_gain[:, None])
        given: dict[str, Any] = {"measurement": meas, "reference": ref, "command": cmd}
        if sens is not None:
            given["sensing"] = st
        if _first_nonfinite(meas if sens is None else st.estimate, ref, cmd):
            if k:
                self._record_peak()  # the physics that led here (post_tick does it on every other tick)
            return F_NONFINITE, given
        d = np.ascontiguousarray(ref.d, dtype=np.float64)
        edges = np.ascontiguousarray(ref.edges, dtype=np.int64)
        flags = self._post(row, lay.offsets, k, edges, d, w.mj, w.ids, w.state, self._pa)
        if len(d) == len(v.ref.d):
            v.ref.d[:] = d
            v.ref.d_dot[:] = ref.d_dot
        return flags, given

    def _diverged(self, k: int, t: float, given: dict[str, Any]) -> Tick:
        """The tick at which a non-finite value appeared: the run ends as `diverged`, naming it."""
        w = self.world
        assert w is not None
        row = self._row.copy()
        readout(w.mj, w.ids, w.state, row_views(row, self.layout.offsets).world)
        src = RowSource(row, self.layout, self._edges)
        meas = given.get("measurement") or src.measurement()
        ref = given.get("reference") or src.reference()
        cmd = given.get("command") or src.command()
        st = given.get("sensing")
        bad = _first_nonfinite(meas if st is None else st.estimate, ref, cmd) or "value overflow"
        why = f"non-finite {bad} at t = {t:.3f} s"
        self._events.event(t, why, "error")
        tension = w.data.sensordata[w.ids.cable_sensors].copy()
        return Tick(
            index=k, t=t, measurement=meas, reference=ref, command=cmd, tension=tension,
            peak_tension=w.peak.copy(), status="diverged", reason=why, done=True,
            events=self._events.take(t), log=False, world=src.world(),
            log_peak_tension=np.maximum(np.maximum(w.log_peak, w.peak), tension), sensing=st,
        )  # fmt: skip

    def _contacts(self, t: float, check_clearance: bool) -> None:
        """Contacts with an obstacle (a collision once each starts), and at log ticks the clearance."""
        w, m = self.world, self.metrics
        assert w is not None
        contact = w.contacts_with_obstacles()
        if contact and not m.in_contact:
            m.collisions += 1
            m.min_clearance = min(m.min_clearance, 0.0)
            self._events.event(t, "contact with an obstacle", "error")
        m.in_contact = contact
        if check_clearance:
            m.min_clearance = min(m.min_clearance, clearance(w.model, w.data, w.scene, below=m.min_clearance))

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
            assert self.world is not None
            self._tick = self._end(tick, "interrupted", f"{reason} at t = {self.world.time:.3f} s")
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
        if self.sensing is not None:
            d["sensing"] = self.sensing.summary()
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
