"""The fleet's sensing for one run: the true state in, each vehicle's controller's `Measurement` out.

Plain numpy. `Sensing` is all the sim loop meets: per control tick it takes the `Truth` (read from the
physics), runs the navigation (`IdealNavigation`, or `FilterNavigation`: each vehicle's sensors and
INS filter, the payload's track), passes the vehicles' estimates over the acoustic links
(`comms.AcousticNetwork`), and gives back a `SensingTick`: the fleet's estimate (each node as its own
navigation knows it) and, with links, each vehicle's view (its own row fresh, the others as last
received). `command` runs one controller per vehicle on its own view and keeps each one's row; `thrust`
turns the command into what the thrusters give, physics step by physics step.

    sensing = make_sensing(scenario, seed, n_substeps)     # None when every part is off
    tick = sensing.reset(truth0)
    tick = sensing.observe(truth)                           # each control tick
    cmd = sensing.command(controllers, tick, reference, dt)
    tau = sensing.thrust(cmd.tau_bar, gain)                 # (substeps, 4, 3) or None

Which terms of the rigidity-graph law need a neighbour's state (method.md §3): every edge error
e_jk = |p_j − p_k| − d_jk and the fictitious velocity v_f = Rᵀ(RRᵀ)⁻¹(...) solved over the whole graph, so
each vehicle's own row of τ̄ depends on every node's position (its neighbours' and the payload's, as
last received) and, through ḋ and the z-terms, on their velocities; its own velocity error ṽ_i, the
adaptation of its ϕ̂_i and its NN use its own state only. Stale data enters as the positions the
vehicle believes, extrapolated over their age by the velocities the packets carried.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from uuvtransport.config.schema import Scenario, comms_airtime_s
from uuvtransport.control.interface import N_VEHICLES, Command, Controller, Measurement, Reference
from uuvtransport.sensing.comms import AcousticNetwork, LinkStats
from uuvtransport.sensing.navigation import (
    InsFilter,
    InsState,
    TrackFilter,
    capacity_for,
    ins_initial_covariance,
)
from uuvtransport.sensing.rotation import exp_so3, heading_pitch, log_so3
from uuvtransport.sensing.sensors import GRAVITY, Clock, Depth, Dvl, Heading, Imu, LoadCell, Reading, Usbl
from uuvtransport.sensing.state import MeasurementMaker, NavEstimate, Truth
from uuvtransport.sensing.thrusters import Thrusters

__all__ = [
    "Navigator",
    "IdealNavigation",
    "FilterNavigation",
    "SensingTick",
    "Sensing",
    "make_sensing",
    "merge_commands",
    "sensing_enabled",
    "NavErrors",
    "wrap_angle",
    "PACKET_FIELDS",
]

SEED_SALT = 0x5E25  # the sensing's random streams: SeedSequence([seed, SEED_SALT]), apart from the run's own
# a vehicle's packet: its row of the Measurement (hand_pos 3, hand_vel 3, body_pos 3, θ, φ, η 3, tension,
# roll)
PACKET_FIELDS = 16
_STATION = N_VEHICLES  # the surface station's sender index (it sends the payload's track)


@runtime_checkable
class Navigator(Protocol):
    """What the fleet's navigation knows of the state, tick by tick (one of `navigation.kind`)."""

    def reset(self, truth: Truth, rng: np.random.Generator) -> NavEstimate:
        """Start at the first tick's true state; `rng` seeds every draw (sensor noise, initial errors)."""
        ...

    def __call__(self, truth: Truth) -> NavEstimate:
        """The estimate at the next control tick, given that tick's true state."""
        ...


class IdealNavigation:
    """`navigation.kind = "ideal"`: the exact state (no load cells), for runs with links or thrusters only."""

    def reset(self, truth: Truth, rng: np.random.Generator) -> NavEstimate:  # noqa: ARG002 - nothing random
        return self(truth)

    def __call__(self, truth: Truth) -> NavEstimate:
        n = truth.position.shape[0]
        return NavEstimate(
            t=truth.t,
            position=np.array(truth.position, dtype=float),
            velocity=np.array(truth.velocity, dtype=float),
            rotation=np.array(truth.rotation, dtype=float),
            angular_velocity=np.array(truth.angular_velocity, dtype=float),
            payload_position=np.array(truth.payload_position, dtype=float),
            payload_velocity=np.array(truth.payload_velocity, dtype=float),
            tension=None,
            position_std=np.zeros(n),
            heading_std=np.zeros(n),
            payload_std=0.0,
        )


class FilterNavigation:
    """`navigation.kind = "filter"`: each vehicle's sensors and INS filter, and the payload's track.

    The IMU samples at its rate between the control ticks; its true signal over a tick is the tick's
    increments (the mean body rate Log(R₀ᵀR₁)/dt and the mean acceleration (v₁ − v₀)/dt, as an IMU's Δθ,
    Δv outputs carry them), so the samples integrate to the true motion. The aiding devices (heading,
    depth, DVL, USBL, load cells) sample on the control clock (at most at the control rate) from the
    tick's true state. Each sample reaches the filter when its latency has passed and is applied at the
    step it was taken on (`navigation.Rewinding`).

    Args:
        sc: the scenario ([navigation], [sensors.*], the control rate, the hand offset).
        n: vehicles.
    """

    def __init__(self, sc: Scenario, n: int = N_VEHICLES) -> None:
        self.sc = sc
        self.n = n
        cfg = sc.sensors
        self.dt = 1.0 / sc.sim.control_rate_hz
        self.per_step = round(cfg.imu.rate_hz / sc.sim.control_rate_hz)
        self.h = 1.0 / cfg.imu.rate_hz
        self.noise_scale = cfg.noise_scale
        latencies = [cfg.imu.latency_s, cfg.heading.latency_s, cfg.depth.latency_s, cfg.dvl.latency_s]
        usbl_range = 2.0 * 1000.0 / cfg.usbl.sound_speed_m_s  # fixes from up to 1 km away
        latencies.append(cfg.usbl.latency_s + usbl_range)
        self.capacity = capacity_for(max(latencies), sc.sim.control_rate_hz)
        self.imu_lag = math.ceil(cfg.imu.latency_s / self.dt - 1e-9)  # control ticks the IMU is behind

    def reset(self, truth: Truth, rng: np.random.Generator) -> NavEstimate:
        sc, n, cfg, s = self.sc, self.n, self.sc.sensors, self.noise_scale
        nav = sc.navigation
        streams = rng.spawn(8)  # one independent stream per device and one for the initial errors
        self.imu = Imu(cfg.imu, n, streams[0], s)
        self.aiding: list[tuple[str, object]] = []
        for name, dev in (
            ("heading", Heading(cfg.heading, n, streams[1], s) if cfg.heading.enabled else None),
            ("depth", Depth(cfg.depth, n, streams[2], s) if cfg.depth.enabled else None),
            ("dvl", Dvl(cfg.dvl, n, streams[3], s) if cfg.dvl.enabled else None),
            ("usbl", Usbl(cfg.usbl, n, streams[4], s) if cfg.usbl.enabled else None),
        ):
            if dev is not None:
                self.aiding.append((name, dev))
        self.clocks = {name: Clock(dev.rate_hz, 1.0 / self.dt) for name, dev in self.aiding}  # type: ignore[attr-defined]
        self.payload_usbl = Usbl(cfg.usbl, 1, streams[5], s) if cfg.usbl.enabled else None
        self.payload_clock = Clock(cfg.usbl.rate_hz, 1.0 / self.dt) if cfg.usbl.enabled else None
        self.load_cell = LoadCell(cfg.load_cell, n, streams[6], s) if cfg.load_cell.enabled else None
        self.load_clock = Clock(cfg.load_cell.rate_hz, 1.0 / self.dt) if cfg.load_cell.enabled else None
        init = streams[7]
        att, head = math.radians(nav.initial_attitude_std_deg), math.radians(nav.initial_heading_std_deg)
        P0 = ins_initial_covariance(
            n, nav.initial_position_std_m, nav.initial_velocity_std_m_s, att, head, cfg.imu, s
        )
        e = init.standard_normal((n, 9)) * np.sqrt(np.diagonal(P0[0])[:9])
        # the estimate is the truth less a draw of the initial error (errors are true − estimate); the biases
        # start estimated as 0, so their errors are the IMU's own initial biases, drawn with the same std
        state = InsState(
            p=truth.position - e[:, 0:3],
            v=truth.velocity - e[:, 3:6],
            r=truth.rotation @ exp_so3(-e[:, 6:9]),
            ba=np.zeros((n, 3)),
            bg=np.zeros((n, 3)),
            cov=P0,
        )
        self.filter = InsFilter(cfg.imu, n, self.per_step, self.capacity, s)
        self.filter.reset(state)
        self.track = TrackFilter(self.dt, nav.payload_accel_std_m_s2, self.capacity)
        pe = init.standard_normal(6) * np.repeat(
            [nav.initial_position_std_m, nav.initial_velocity_std_m_s], 3
        )
        self.track.reset(
            truth.payload_position - pe[:3],
            truth.payload_velocity - pe[3:],
            nav.initial_position_std_m,
            nav.initial_velocity_std_m_s,
        )
        self.k = 0
        self._prev = truth
        self._imu_queue: list[tuple[float, np.ndarray]] = []  # (arrival, (per_step, n, 6)) per tick
        self._last_imu = np.zeros((n, 6))
        self._last_imu[:, 3:] = np.einsum("nji,j->ni", truth.rotation, -GRAVITY)
        self._last_bundle = np.broadcast_to(self._last_imu, (self.per_step, n, 6)).copy()
        self._pending: list[tuple[float, int, tuple]] = []  # (arrival, step, measurement) for the filter
        self._pending_track: list[tuple[float, int, tuple]] = []
        self._pending_load: list[tuple[float, Reading]] = []
        self.tension = np.array(truth.tension, dtype=float) if self.load_cell is not None else None
        self.samples = {name: 0 for name, _ in self.aiding} | {"imu": 0}
        self.lost = {name: 0 for name, _ in self.aiding} | {"imu": 0}
        self._aid(truth)
        return self._estimate(truth.t)

    def __call__(self, truth: Truth) -> NavEstimate:
        self.k += 1
        self._imu(self._prev, truth)
        self._prev = truth
        t = truth.t
        f = self.filter
        while self._imu_queue and self._imu_queue[0][0] <= t + 1e-9:
            _, bundle = self._imu_queue.pop(0)
            self._last_bundle = bundle
            f.advance(bundle)
        self.track.advance(None)
        self._aid(truth)
        return self._estimate(t)

    # ------------------------------------------------------------------------------------------ samples

    def _imu(self, a: Truth, b: Truth) -> None:
        """The IMU's samples over the tick from a to b, each from its interval's increments: the mean body
        rate Log(R_jᵀR_j+1)/h and the specific force R_jᵀ((v_j+1 − v_j)/h − g), as an IMU's Δθ and Δv are.

        The interval ends come from b's physics-step paths (every q-th step for q physics steps per
        sample); without paths, from a constant body rate and acceleration between the ticks.
        """
        m, h, dt = self.per_step, self.h, self.dt
        if b.rotation_path is not None and b.velocity_path is not None:
            q = (b.rotation_path.shape[0] - 1) // m
            rots, vels = b.rotation_path[::q], b.velocity_path[::q]  # (m + 1, n, ...)
        else:
            w = log_so3(np.swapaxes(a.rotation, -1, -2) @ b.rotation) / dt
            steps = np.arange(m + 1) * h
            rots = a.rotation[None] @ exp_so3(w[None] * steps[:, None, None])
            vels = a.velocity[None] + ((b.velocity - a.velocity) / dt)[None] * steps[:, None, None]
        r0t = np.swapaxes(rots[:-1], -1, -2)
        w = log_so3(r0t @ rots[1:]) / h  # (m, n, 3)
        f = np.einsum("mnij,mnj->mni", r0t, (vels[1:] - vels[:-1]) / h - GRAVITY)
        values, valid = self.imu.batch(a.t + (np.arange(m) + 1) * h, w, f)  # an increment is whole at its end
        self.samples["imu"] += m * self.n
        if not valid.all():  # a lost sample: the filter holds the last one it got
            self.lost["imu"] += int((~valid).sum())
            for j in range(m):
                values[j] = np.where(valid[j][:, None], values[j], self._last_imu)
                self._last_imu = values[j]
        self._last_imu = values[-1]
        bundle = values
        arrival = b.t + self.imu.latency_s
        self._imu_queue.append((arrival, bundle))

    def _aid(self, truth: Truth) -> None:
        """The aiding devices' samples at this tick, and every sample that has arrived, to the filters."""
        k, t = self.k, truth.t
        rt = np.swapaxes(truth.rotation, -1, -2)
        for name, dev in self.aiding:
            if not self.clocks[name].fires(k):
                continue
            if name == "heading":
                r = dev(t, heading_pitch(truth.rotation)[0])  # type: ignore[operator]
                std = dev.noise_std  # type: ignore[attr-defined]
            elif name == "depth":
                r = dev(t, truth.position[:, 2])  # type: ignore[operator]
                std = dev.noise_std  # type: ignore[attr-defined]
            elif name == "dvl":
                r = dev(t, np.einsum("nij,nj->ni", rt, truth.velocity), truth.position[:, 2])  # type: ignore[operator]
                std = dev.noise_std  # type: ignore[attr-defined]
            else:  # usbl: the filter's std from its own estimate of the range
                r = dev(t, truth.position)  # type: ignore[operator]
                std = dev.noise_std(self.filter.state.p)  # type: ignore[attr-defined]
            self.samples[name] += self.n
            self.lost[name] += int((~r.valid).sum())
            if r.valid.any():
                self._pending.append((float(r.arrival.max()), k, (name, r.value, r.valid, std)))
        if self.payload_usbl is not None and self.payload_clock is not None and self.payload_clock.fires(k):
            r = self.payload_usbl(t, truth.payload_position[None])
            if r.valid[0]:
                std = float(self.payload_usbl.noise_std(self.track.position[None])[0])
                self._pending_track.append((float(r.arrival[0]), k, (r.value[0], std)))
        if self.load_cell is not None and self.load_clock is not None and self.load_clock.fires(k):
            self._pending_load.append((t + self.load_cell.latency_s, self.load_cell(t, truth.tension)))
        f = self.filter
        keep = []
        for item in self._pending:
            arrival, step, meas = item
            if arrival <= t + 1e-9 and step <= f.k:
                f.add(step, meas)
            else:
                keep.append(item)
        self._pending = keep
        f.settle()
        keep = []
        for item in self._pending_track:
            if item[0] <= t + 1e-9:
                self.track.add(item[1], item[2])
            else:
                keep.append(item)
        self._pending_track = keep
        self.track.settle()
        if self._pending_load:
            keep_load = []
            for arrival, r in self._pending_load:
                if arrival <= t + 1e-9:
                    self.tension = np.where(r.valid, r.value[:, 0], self.tension)  # type: ignore[arg-type]
                else:
                    keep_load.append((arrival, r))
            self._pending_load = keep_load

    def _estimate(self, t: float) -> NavEstimate:
        f = self.filter
        lag = self.k - f.k  # ticks the IMU is behind: predicted on with its last samples held
        x = f.state if lag <= 0 else f.predict(self._last_bundle, lag)
        omega = self._last_bundle[-1, :, :3] - x.bg
        cov = f.state.cov
        pos_std = np.sqrt(np.trace(cov[:, 0:3, 0:3], axis1=1, axis2=2) / 3.0)
        tr = self.track.state
        return NavEstimate(
            t=t,
            position=x.p,
            velocity=x.v,
            rotation=x.r,
            angular_velocity=omega,
            payload_position=tr.x[:3].copy(),
            payload_velocity=tr.x[3:].copy(),
            tension=None if self.tension is None else self.tension.copy(),
            position_std=pos_std,
            heading_std=np.sqrt(cov[:, 8, 8]),
            payload_std=float(math.sqrt(np.trace(tr.cov[:3, :3]) / 3.0)),
        )


@dataclass(frozen=True)
class SensingTick:
    """What the sensing made of one control tick.

    Attributes:
        estimate: the fleet's estimate as a `Measurement`: each vehicle as its own navigation knows it,
            the payload as the surface station tracks it (the planner's input; the log's estimate).
        nav: the navigation's output (with its stds).
        views: each vehicle's controller's `Measurement` (its own row fresh, the others as last
            received, with `age`), or None without acoustic links (then every controller saw `estimate`).
        age: (4, 5) s, how old each vehicle's news of each node is (0 without links).
    """

    estimate: Measurement
    nav: NavEstimate
    views: tuple[Measurement, ...] | None
    age: np.ndarray


def merge_commands(cmds: Sequence[Command]) -> Command:
    """One command of the fleet from one per vehicle: vehicle i's rows from cmds[i]."""

    def rows(name: str) -> np.ndarray | None:
        first = getattr(cmds[0], name)
        if first is None:
            return None
        out = np.empty((len(cmds),) + first.shape[1:])
        for i, c in enumerate(cmds):
            got = getattr(c, name)
            if got is None:
                return None
            out[i] = got[i]
        return out

    tau_bar, tau_hand = rows("tau_bar"), rows("tau_hand")
    assert tau_bar is not None and tau_hand is not None
    return Command(
        tau_bar=tau_bar,
        tau_hand=tau_hand,
        phi_hat=rows("phi_hat"),
        w_hat_norm=rows("w_hat_norm"),
        disturbance_estimate=rows("disturbance_estimate"),
    )


def sensing_enabled(sc: Scenario) -> bool:
    """Whether any part of the sensing is on (else the run is the exact-state loop, bit for bit)."""
    return sc.navigation.kind != "ideal" or sc.comms.enabled or sc.thrusters.enabled


class Sensing:
    """The fleet's navigation, links and thrusters for one run (see the module's docstring).

    Args:
        sc: the scenario.
        substeps: physics steps per control tick.
        n: vehicles.
    """

    def __init__(self, sc: Scenario, substeps: int, n: int = N_VEHICLES) -> None:
        self.sc, self.n, self.substeps = sc, n, substeps
        self.dt = 1.0 / sc.sim.control_rate_hz
        self.navigator: Navigator = (
            FilterNavigation(sc, n) if sc.navigation.kind == "filter" else IdealNavigation()
        )
        self.maker = MeasurementMaker(n, sc.vehicle.hand_offset_m)
        self.L = sc.vehicle.hand_offset_m
        c = sc.comms
        self.links: AcousticNetwork | None = None
        if c.enabled:
            self.links = AcousticNetwork(
                n + 1,
                n,
                c.rate_hz,
                c.latency_s,
                c.loss,
                comms_airtime_s(c),
                np.random.default_rng(0),
                c.sound_speed_m_s,
            )
        self.thrusters = Thrusters(sc.thrusters, n, sc.sim.timestep_s) if sc.thrusters.enabled else None
        self.applied: np.ndarray | None = None  # (n, 3) mean τ̄ the thrusters gave over the last tick
        self.errors = NavErrors(n)

    # --------------------------------------------------------------------------------------- per tick

    def reset(self, truth: Truth, seed: int) -> SensingTick:
        """Start the run at its first tick; `seed` (the run's) seeds every draw of the sensing."""
        nav_seq, link_seq = np.random.SeedSequence([int(seed), SEED_SALT]).spawn(2)
        nav = self.navigator.reset(truth, np.random.default_rng(nav_seq))
        est = self.maker(nav, nav.tension)
        if self.links is not None:
            self.links.reset(truth.t, self._packets(est), np.random.default_rng(link_seq))
        if self.thrusters is not None:
            self.thrusters.reset()
            self.applied = np.zeros((self.n, 3))
        self.errors = NavErrors(self.n)
        self.errors.add(truth, est)
        return self._tick(est, nav)

    def observe(self, truth: Truth) -> SensingTick:
        """The estimate and each controller's view at this tick, from its true state."""
        nav = self.navigator(truth)
        est = self.maker(nav, nav.tension)
        self.errors.add(truth, est)
        if self.links is not None:
            pos = np.vstack([est.hand_pos, est.payload_pos[None]])
            self.links.step(truth.t, self._packets(est), pos)
        return self._tick(est, nav)

    def command(
        self, controllers: Sequence[Controller], tick: SensingTick, ref: Reference, dt: float
    ) -> Command:
        """Each vehicle's controller on its own view, each one's row kept (one controller without links)."""
        if tick.views is None:
            return controllers[0](tick.estimate, ref, dt)
        return merge_commands([c(v, ref, dt) for c, v in zip(controllers, tick.views, strict=True)])

    def thrust(self, tau_bar: np.ndarray, gain: np.ndarray | None = None) -> np.ndarray | None:
        """(substeps, n, 3) the τ̄ the thrusters give at each physics step of the tick for the command, or
        None without thrusters (then the command acts as given)."""
        if self.thrusters is None:
            return None
        out = self.thrusters.step(tau_bar, self.substeps, gain)
        self.applied = out.mean(axis=0)
        return out

    def controllers(self, first: Controller, seed: int, make: object = None) -> list[Controller]:
        """The fleet's controllers: `first`, and with links one more per other vehicle (a fresh one from
        `make()` where given, else a deep copy of `first`), each reset with `seed`."""
        if self.links is None:
            return [first]
        out = [first]
        for _ in range(self.n - 1):
            c = make() if callable(make) else copy.deepcopy(first)  # type: ignore[operator]
            c.reset(seed)
            out.append(c)
        return out

    @property
    def wants_paths(self) -> bool:
        """Whether `observe` wants the vehicles' motion at each physics step (`Truth.rotation_path`)."""
        return isinstance(self.navigator, FilterNavigation)

    # ------------------------------------------------------------------------------------------ outputs

    @property
    def link_stats(self) -> LinkStats | None:
        return None if self.links is None else self.links.stats

    @property
    def energy_wh(self) -> np.ndarray | None:
        return None if self.thrusters is None else self.thrusters.energy_wh

    def summary(self) -> dict[str, object]:
        """summary.json's `sensing` figures (a key present only in runs with sensing on):

        navigation: the estimate's error against the truth over every control tick and vehicle (the
        vehicles' centres of mass, m, and headings, rad: RMS and max), and the payload track's position
        error, m (RMS and max); links: packets sent, delivered and lost (packet-receiver pairs), or None
        without links; thruster_energy_wh: (4,) each vehicle's thrusters' electrical energy, W·h, and
        its total, or None without thrusters.
        """
        e, stats, energy = self.errors, self.link_stats, self.energy_wh
        return {
            "navigation_kind": self.sc.navigation.kind,
            "navigation": e.figures(),
            "links": None
            if stats is None
            else {"sent": int(stats.sent), "delivered": int(stats.delivered), "lost": int(stats.lost)},
            "thruster_energy_wh": None if energy is None else [float(x) for x in energy],
            "thruster_energy_total_wh": None if energy is None else float(energy.sum()),
        }

    # --------------------------------------------------------------------------------------- internals

    def _packets(self, est: Measurement) -> np.ndarray:
        """(n + 1, PACKET_FIELDS): each vehicle's row of the estimate, then the station's payload track."""
        n = self.n
        out = np.zeros((n + 1, PACKET_FIELDS))
        out[:n, 0:3] = est.hand_pos
        out[:n, 3:6] = est.hand_vel
        out[:n, 6:9] = est.body_pos
        out[:n, 9] = est.theta
        out[:n, 10] = est.phi
        out[:n, 11:14] = est.eta
        if est.cable_tension is not None:
            out[:n, 14] = est.cable_tension
        if est.roll is not None:
            out[:n, 15] = est.roll
        out[n, 0:3] = est.payload_pos
        out[n, 3:6] = est.payload_vel
        return out

    def _tick(self, est: Measurement, nav: NavEstimate) -> SensingTick:
        if self.links is None:
            return SensingTick(est, nav, None, np.zeros((self.n, self.n + 1)))
        age = self.links.age(est.t)
        return SensingTick(est, nav, self._views(est, age), age)

    def _views(self, est: Measurement, age: np.ndarray) -> tuple[Measurement, ...]:
        """Each vehicle's measurement: its own row from `est`, the others' as last received (extrapolated
        over their age by the velocities they carried, with `comms.extrapolate`)."""
        assert self.links is not None
        n = self.n
        k = self.links.known.copy()  # (receivers, senders, PACKET_FIELDS)
        if self.sc.comms.extrapolate:
            a = age[:, :, None]
            k[:, :n, 0:3] += k[:, :n, 3:6] * a[:, :n]  # hand points on by their velocities
            k[:, :n, 9:11] += k[:, :n, 12:14] * a[:, :n]  # θ, φ on by θ̇, φ̇
            k[:, n, 0:3] += k[:, n, 3:6] * a[:, n]
        own = np.arange(n)
        k[own, own] = self._packets(est)[:n]  # its own row: fresh
        theta, phi = k[:, :n, 9], k[:, :n, 10]
        ct = np.cos(theta)
        e1 = np.stack([ct * np.cos(phi), ct * np.sin(phi), np.sin(theta)], axis=-1)
        body = k[:, :n, 0:3] - self.L * e1
        body[own, own] = est.body_pos
        tension = est.cable_tension is not None
        return tuple(
            Measurement(
                t=est.t,
                hand_pos=k[i, :n, 0:3],
                hand_vel=k[i, :n, 3:6],
                body_pos=body[i],
                theta=k[i, :n, 9],
                phi=k[i, :n, 10],
                eta=k[i, :n, 11:14],
                payload_pos=k[i, n, 0:3],
                payload_vel=k[i, n, 3:6],
                roll=k[i, :n, 15],
                cable_tension=k[i, :n, 14] if tension else None,
                age=age[i],
            )
            for i in range(n)
        )


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angles, rad, wrapped into [-π, π)."""
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi


class NavErrors:
    """The navigation's error against the truth, accumulated tick by tick (the summary's figures).

    Position: |estimated − true centre of mass| per vehicle, m; heading: |wrapped φ̂ − φ| per vehicle,
    rad; payload: |estimated − true node| m. RMS over every tick and vehicle, and the largest.
    """

    def __init__(self, n: int) -> None:
        self.n = n
        self.count = 0
        self.sq = np.zeros(3)  # Σ error² of position, heading, payload
        self.max = np.zeros(3)

    def add(self, truth: Truth, est: Measurement) -> np.ndarray:
        """Add one tick; returns its (n,) position errors, m, and (n,) heading errors, rad, stacked (2, n)."""
        pos = np.sqrt(((est.body_pos - truth.position) ** 2).sum(axis=1))
        heading_true = np.arctan2(truth.rotation[:, 1, 0], truth.rotation[:, 0, 0])
        head = np.abs(wrap_angle(est.phi - heading_true))
        pay = float(np.sqrt(((est.payload_pos - truth.payload_position) ** 2).sum()))
        self.count += 1
        self.sq += ((pos**2).mean(), (head**2).mean(), pay**2)
        self.max = np.maximum(self.max, (pos.max(), head.max(), pay))
        return np.stack([pos, head])

    def figures(self) -> dict[str, float | None]:
        rms = np.sqrt(self.sq / self.count) if self.count else np.full(3, np.nan)
        names = ("position", "heading", "payload_position")
        units = ("m", "rad", "m")
        out: dict[str, float | None] = {}
        for i, (name, u) in enumerate(zip(names, units, strict=True)):
            out[f"{name}_rms_{u}"] = float(rms[i]) if self.count else None
            out[f"{name}_max_{u}"] = float(self.max[i]) if self.count else None
        return out


def make_sensing(sc: Scenario, substeps: int) -> Sensing | None:
    """The run's sensing, or None when every part is off (`sensing_enabled`)."""
    return Sensing(sc, substeps) if sensing_enabled(sc) else None
