"""The World: the one object that owns a run's MuJoCo model and data and makes every write to them.

What a tick changes in MuJoCo, in one place (dm_control's `Physics` owns its writes the same way):

- thrust: `set_thrust` writes τ̄ (after the thrusters' gains) into `ctrl`;
- the staged physics step (`sim.physics.HydroStep`, with cables with mass `sim.cable_line.LineTerms`):
  `step` runs a control tick's physics steps, moving the obstacles that move (`mocap_pos`) first and
  keeping the largest cable tension of every step;
- faults and the water (`apply_schedule`, from `sim.faults.Schedule`): the current (`opt.wind`), the
  payload's weight (its buoyancy body's `gravcomp`), the random forces on the vehicles
  (`xfrc_applied`), the cables' rest lengths and breaks and the thrusters' gains;
- the cable law (`write_laws`, `actuator_biasprm`) for the rest lengths and breaks, where they changed.

Everything else reads the world through arrays: the compiled tick reads `mj` (views of MuJoCo's arrays)
and `state` (the world's own arrays), and hands observers the `Tick`, never MuJoCo's data.
"""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np
from numba import njit

from uuvtransport.config.schema import EventConfig, Scenario
from uuvtransport.control.interface import N_VEHICLES
from uuvtransport.kernels import bind
from uuvtransport.kernels.measure import MjArrays
from uuvtransport.kernels.tick import ReadoutIds, WorldArrays
from uuvtransport.model import names
from uuvtransport.model.scene import CHILD_MASS, GRAVITY, InitialState, Scene, build_scene, cable_laws
from uuvtransport.sim import cable_line, physics
from uuvtransport.sim.build import obstacle_field
from uuvtransport.sim.faults import Schedule
from uuvtransport.sim.measure import MotionPath, mj_arrays

__all__ = ["World", "FATAL_WARNINGS", "RUNAWAY_SPEED"]

RUNAWAY_SPEED = 50.0  # m/s; no body of this system moves near this unless the physics has blown up
# the warnings after which MuJoCo has reset the state (or it holds NaN): the run has diverged
FATAL_WARNINGS = (
    int(mujoco.mjtWarning.mjWARN_BADQACC),
    int(mujoco.mjtWarning.mjWARN_BADQPOS),
    int(mujoco.mjtWarning.mjWARN_BADQVEL),
    int(mujoco.mjtWarning.mjWARN_BADCTRL),
)


@njit(cache=True)
def _track_peak(peak: np.ndarray, sensordata: np.ndarray, sensors: np.ndarray) -> None:
    """peak (4,) ← numpy's maximum(peak, the cable sensors' readings): NaN wins."""
    for i in range(sensors.shape[0]):
        x = sensordata[sensors[i]]
        p = peak[i]
        if not math.isnan(p) and (math.isnan(x) or x > p):
            peak[i] = x


@njit(cache=True)
def _after_physics(qvel: np.ndarray, warnings: np.ndarray, fatal: np.ndarray) -> tuple[float, int]:
    """(max |qvel| with numpy's NaN rule, the count of the fatal warnings so far)."""
    vmax = abs(qvel[0]) if qvel.shape[0] else 0.0
    for j in range(1, qvel.shape[0]):
        x = abs(qvel[j])
        if not math.isnan(vmax) and (math.isnan(x) or x > vmax):
            vmax = x
    n = 0
    for j in range(fatal.shape[0]):
        n += warnings[fatal[j]]
    return vmax, n


class World:
    """A scenario's MuJoCo world for one run, from its start state.

    Args:
        sc: the scenario.
        initial: the start (`sim.build.initial_state`).
        seed: the run's seed (the random disturbances).

    Attributes:
        scene, model, data: the compiled scene and MuJoCo's state (read them; write through the World).
        rest_length: (4,) the cables' rest lengths, m. broken: (4,) bool. thrust_gain: (4,) in [0, 1].
        force: (4, 3) the random force on each vehicle, N. peak: (4,) the largest cable tension over the
        physics steps of the last `step`, N.
        schedule: the faults and disturbances (`sim.faults.Schedule`).
    """

    def __init__(self, sc: Scenario, initial: InitialState, seed: int) -> None:
        self.scenario = sc
        self.scene: Scene = build_scene(sc, initial)
        self.model = model = self.scene.model
        self.data = data = mujoco.MjData(model)
        mujoco.mj_resetDataKeyframe(model, data, model.key("start").id)
        mujoco.mj_forward(model, data)
        scene = self.scene
        self.substeps = sc.substeps
        self.act = np.ascontiguousarray(scene.actuators.ravel())
        self.mj: MjArrays = mj_arrays(data)
        self.ids = ReadoutIds(
            pose_bodies=np.ascontiguousarray(
                [*scene.vehicle_bodies.tolist(), int(scene.payload_body)], np.int64
            ),
            vehicle_bodies=np.ascontiguousarray(scene.vehicle_bodies, np.int64),
            tow_sites=np.ascontiguousarray(scene.tow_sites, np.int64),
            hook_sites=np.ascontiguousarray(scene.hook_sites, np.int64),
            cables=np.ascontiguousarray(scene.cables, np.int64),
            cable_sensors=np.ascontiguousarray(scene.cable_sensors, np.int64),
        )
        # the world's own state
        self.rest_length = np.full(N_VEHICLES, sc.cable.length_m)
        self.broken = np.zeros(N_VEHICLES, dtype=bool)
        self.thrust_gain = np.ones(N_VEHICLES)
        self.force = np.zeros((N_VEHICLES, 3))
        self.peak = np.zeros(N_VEHICLES)
        self.schedule = Schedule(sc, seed)
        self._payload_buoy = model.body(names.PAYLOAD_BUOYANCY_BODY).id
        self._base_gravcomp = float(model.body_gravcomp[self._payload_buoy])
        self._laws_for: tuple[bytes, bytes] | None = None  # the rest lengths and breaks the law holds
        # the obstacles' motion (the real obstacles): mocap bodies follow it, observers read it
        self.obstacles = obstacle_field(sc)
        self._moving = scene.obstacle_mocap >= 0
        self._mocap = scene.obstacle_mocap[self._moving]
        self.any_moving = bool(self._moving.any())
        self.has_obstacles = bool(sc.obstacles)
        k = len(sc.obstacles)
        self.obstacle_center = self.obstacles.centers(0.0) if k else np.zeros((0, 3))
        self.obstacle_velocity = self.obstacles.velocities(0.0) if k else np.zeros((0, 3))
        self._obstacles_change = k > 0 and self.obstacles.any_moving
        self.log_peak = np.zeros(N_VEHICLES)
        self.state = WorldArrays(
            self.rest_length, self.broken, self.thrust_gain, self.force, model.opt.wind, self.obstacle_center,
            self.obstacle_velocity, self.peak, self.log_peak,
        )  # fmt: skip
        # the hulls' quadratic drag and (water.added_mass) the -m_A·v̇ inertia in the mass matrix, stage
        # by stage (sim/physics.py); cables with mass: their drag, added mass and implicit stiffness too
        self.hydro = physics.for_scene(scene, sc)
        self._physics_step = self.hydro.stepper(model, data)
        line = cable_line.for_scene(scene, sc)
        if line is not None:
            self._physics_step = cable_line.stepper(model, data, [self.hydro, line])
        self.warnings = data.warning.number  # a view of MuJoCo's warning counters
        self._fatal = np.array(FATAL_WARNINGS, dtype=np.int64)
        self._sensors = self.ids.cable_sensors
        self._track = bind(_track_peak, self.peak, data.sensordata, self._sensors)
        self._after = bind(_after_physics, data.qvel, self.warnings, self._fatal)
        self.fatal_seen = self._after(data.qvel, self.warnings, self._fatal)[1]

    # ------------------------------------------------------------------------------- writes

    def thrust(self) -> np.ndarray:
        """(4, 3) the actuator inputs `set_thrust` wrote last (a copy)."""
        return self.data.ctrl[self.act].reshape(-1, 3).copy()

    def set_thrust(self, tau_bar: np.ndarray) -> None:
        """The vehicles' actuator inputs (4, 3) (surge N, pitch N·m, yaw N·m) for the next physics."""
        self.data.ctrl[self.act] = tau_bar.ravel()

    def apply_schedule(self, t: float) -> list[EventConfig]:
        """The faults and disturbances at time t, s, into the world; the events that fired since the
        last call (each once, in order)."""
        sched, model = self.schedule, self.model
        st = sched.at(t)
        fired = sched.fired(t)
        model.opt.wind[:] = st.current
        self.broken |= st.broken
        self.rest_length[:] = st.rest_length
        self.thrust_gain[:] = st.thruster_gain
        self.force[:] = st.force
        model.body_gravcomp[self._payload_buoy] = self._base_gravcomp - st.weight_delta_n / (
            CHILD_MASS * GRAVITY
        )
        self.data.xfrc_applied[self.scene.vehicle_bodies, :3] = self.force
        return fired

    def write_laws(self) -> None:
        """The cable law for the current rest lengths and breaks (paid out or taken up: EA/L and C/L; a
        broken cable: none), written only where they changed since the last write."""
        key = (self.rest_length.tobytes(), self.broken.tobytes())
        if key == self._laws_for:
            return
        self._laws_for = key
        sc, scene = self.scenario, self.scene
        laws = cable_laws(sc.cable, self.rest_length, self.broken)
        self.model.actuator_biasprm[scene.cable_segments, : laws.shape[-1]] = laws

    def place_obstacles(self, t: float) -> None:
        """The moving obstacles' mocap bodies where they are at time t, s."""
        if self.any_moving:
            centers = self.obstacles.centers(t)
            self.data.mocap_pos[self._mocap] = centers[self._moving]

    def track_obstacles(self, t: float) -> None:
        """The obstacles' centres and velocities at time t, s, into `state` (for observers)."""
        if self._obstacles_change:
            self.obstacle_center[:] = self.obstacles.centers(t)
            self.obstacle_velocity[:] = self.obstacles.velocities(t)

    def step(
        self, t_next: float, given: np.ndarray | None = None, path: MotionPath | None = None
    ) -> tuple[float, int]:
        """One control tick's physics: the moving obstacles to where they are at t_next, then `substeps`
        staged steps, each step's cable tensions into `peak` (the snatch loads between control ticks).

        With sensing (`uuvtransport.sensing`): `given` (substeps, 4, 3), the τ̄ the thrusters give at each
        physics step, written into `ctrl` before it (None: `ctrl` as `set_thrust` left it); `path`, the
        vehicles' motion recorded after each step for the IMU (`sim.measure.MotionPath`).

        Returns:
            (max |qvel|, m/s or rad/s; the MuJoCo warnings since the last step after which MuJoCo reset
            the state): NaN, a runaway speed or any such warning mean the run has diverged.
        """
        self.place_obstacles(t_next)
        peak, step, track = self.peak, self._physics_step, self._track
        sens, sensors = self.data.sensordata, self._sensors
        peak[:] = 0.0
        if given is None and path is None:
            for _ in range(self.substeps):
                step()
                track(peak, sens, sensors)
        else:
            ctrl, act, data = self.data.ctrl, self.act, self.data
            for j in range(self.substeps):
                if given is not None:
                    ctrl[act] = given[j].ravel()
                step()
                track(peak, sens, sensors)
                if path is not None:
                    path.record(data, j)
        vmax, fatal = self._after(self.data.qvel, self.warnings, self._fatal)
        nwarn, self.fatal_seen = fatal - self.fatal_seen, fatal
        return vmax, nwarn

    # ------------------------------------------------------------------------------- reads

    @property
    def time(self) -> float:
        """The simulation time, s."""
        return float(self.data.time)

    def contacts_with_obstacles(self) -> bool:
        """Whether any contact touches an obstacle now."""
        d = self.data
        if not d.ncon:
            return False
        g1, g2 = d.contact.geom1[: d.ncon], d.contact.geom2[: d.ncon]
        obs = self.scene.obstacle_geoms
        return bool((np.isin(g1, obs) | np.isin(g2, obs)).any())

    def describe(self) -> dict[str, Any]:
        """A few facts for a person (what moves, how many steps a tick)."""
        return {"substeps": self.substeps, "moving_obstacles": int(self._moving.sum())}
