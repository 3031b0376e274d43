"""Scheduled disturbances and faults: what the water, cables and thrusters are doing at time t.

Plain numpy: this module computes the schedule from the scenario's `[[events]]` and
`[disturbance]` tables; the sim loop applies it to MuJoCo (current -> `opt.wind`, cable rest
lengths -> tendon ranges, payload weight -> gravcomp, thruster gains -> `ctrl`, random forces ->
`xfrc_applied`) and logs each event on `/uuvtransport/events` when it fires.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uuvtransport.config.schema import EventConfig, Scenario
from uuvtransport.fleet import N_VEHICLES

__all__ = ["Schedule", "ScheduleState", "describe"]

_EPS = 1e-9  # s; event times are met despite the float drift of summed timesteps


@dataclass(frozen=True)
class ScheduleState:
    """The scheduled values at one instant.

    Attributes:
        current: (3,) water current, m/s.
        rest_length: (4,) cable lengths, m (paid out or taken up by cable events).
        weight_delta_n: payload net weight change from its design value, N (+ heavier).
        thruster_gain: (4,) gain on each vehicle's τ̄, in [0, 1].
        force: (4, 3) random bounded disturbance force on each vehicle's centre of mass, N, world frame.
        broken: (4,) cables broken by a `cable_break` event at or before this instant.
    """

    current: np.ndarray
    rest_length: np.ndarray
    weight_delta_n: float
    thruster_gain: np.ndarray
    force: np.ndarray
    broken: np.ndarray


def _ramp(t: float, t0: float, ramp: float) -> float:
    """0 before t0, 1 after t0 + ramp, smooth (cosine) in between; a step when ramp is 0."""
    if t < t0:
        return 0.0
    if ramp <= 0 or t >= t0 + ramp:
        return 1.0
    return 0.5 - 0.5 * math.cos(math.pi * (t - t0) / ramp)


class Schedule:
    """The scenario's events and random disturbances as functions of time.

    Random disturbances (paper Sec. 5.3): per vehicle and axis, values drawn from
    U[-A, A] every `period_s` and joined by cosine interpolation, so the force is smooth and
    never exceeds A = `disturbance.amplitude_n`. They come from their own generator seeded by
    the run's seed, so the same seed gives the same disturbances.

    Args:
        sc: the scenario.
        seed: the run's seed.
    """

    def __init__(self, sc: Scenario, seed: int) -> None:
        self.events: tuple[EventConfig, ...] = sc.events
        self.base_current = np.asarray(sc.water.current_m_s, dtype=float)
        self.base_length = float(sc.cable.length_m)
        self.amplitude = float(sc.disturbance.amplitude_n)
        self.period = float(sc.disturbance.period_s)
        n_knots = int(math.ceil(sc.duration_s / self.period)) + 2
        rng = np.random.default_rng([seed, 0x5EED])
        self._knots = (
            rng.uniform(-1.0, 1.0, size=(n_knots, N_VEHICLES, 3)) * self.amplitude
            if self.amplitude > 0
            else np.zeros((n_knots, N_VEHICLES, 3))
        )
        self._fired = 0

    def at(self, t: float) -> ScheduleState:
        """The schedule's state at time t, s."""
        current = self.base_current.copy()
        rest = np.full(N_VEHICLES, self.base_length)
        weight = 0.0
        gain = np.ones(N_VEHICLES)
        broken = np.zeros(N_VEHICLES, dtype=bool)
        for e in self.events:
            if e.time_s > t + _EPS:
                break
            i = e.vehicle - 1
            if e.type == "current_change":
                current += _ramp(t, e.time_s, e.ramp_s) * (np.asarray(e.vector) - current)
            elif e.type == "current_gust":
                up = _ramp(t, e.time_s, e.ramp_s)
                down = _ramp(t, e.time_s + e.ramp_s + e.duration_s, e.ramp_s)
                current += (up - down) * np.asarray(e.vector)
            elif e.type == "cable_length_change":
                rest[i] += _ramp(t, e.time_s, e.ramp_s) * e.value
            elif e.type == "cable_snatch":
                out = _linear(t, e.time_s, e.ramp_s)
                back = _linear(t, e.time_s + e.ramp_s + e.duration_s, e.ramp_s)
                rest[i] += (out - back) * e.value
            elif e.type == "payload_mass_step":
                weight += e.value
            elif e.type == "thruster_gain":
                gain[i] = e.value
            elif e.type == "cable_break":
                broken[i] = True
        return ScheduleState(
            current=current,
            rest_length=rest,
            weight_delta_n=weight,
            thruster_gain=gain,
            force=self.force(t),
            broken=broken,
        )

    def force(self, t: float) -> np.ndarray:
        """(4, 3) random bounded disturbance forces at time t, N."""
        if self.amplitude <= 0:
            return np.zeros((N_VEHICLES, 3))
        k = min(int(t // self.period), len(self._knots) - 2)
        s = (t - k * self.period) / self.period
        w = 0.5 - 0.5 * math.cos(math.pi * min(max(s, 0.0), 1.0))
        return (1 - w) * self._knots[k] + w * self._knots[k + 1]

    def fired(self, t: float) -> list[EventConfig]:
        """Events whose time has come since the last call (each returned once, in order)."""
        out = []
        while self._fired < len(self.events) and self.events[self._fired].time_s <= t + _EPS:
            out.append(self.events[self._fired])
            self._fired += 1
        return out

    @property
    def active(self) -> bool:
        """Whether anything here varies in time (else the loop can skip it)."""
        return bool(self.events) or self.amplitude > 0


def _linear(t: float, t0: float, ramp: float) -> float:
    """0 before t0, rising at a constant rate to 1 at t0 + ramp: a winch paying out at a fixed speed."""
    if t < t0:
        return 0.0
    return 1.0 if ramp <= 0 else min(1.0, (t - t0) / ramp)


def describe(e: EventConfig) -> str:
    """One line for the events topic."""
    who = f" on cable/vehicle {e.vehicle}" if e.vehicle else ""
    rate = e.value / e.ramp_s if e.ramp_s > 0 else float("inf")
    detail = {
        "payload_mass_step": lambda: f"payload net weight {e.value:+g} N",
        "current_change": lambda: f"current to {list(e.vector)} m/s over {e.ramp_s:g} s",
        "current_gust": lambda: f"gust {list(e.vector)} m/s, ramp {e.ramp_s:g} s, held {e.duration_s:g} s",
        "cable_length_change": lambda: f"cable length {e.value:+g} m over {e.ramp_s:g} s",
        "cable_snatch": lambda: (
            f"cable paid out {e.value:g} m at {rate:g} m/s, held {e.duration_s:g} s, then taken up"
        ),
        "cable_break": lambda: "cable breaks",
        "thruster_gain": lambda: f"thruster gain {e.value:g}" + (" (failed)" if e.value == 0 else ""),
    }[e.type]()
    return f"event {e.type}{who}: {detail}"
