"""What a `Simulation` hands out each control tick: the `Tick`, with the world's state (`WorldState`).

A tick's values are one row of floats (`kernels.tick.TickLayout`), copied once per tick; the Tick's
measurement, reference, command, tensions and world state are views of that copy, made when first
read (a tick that no one reads costs the copy and nothing more). A Tick is a frozen dataclass like
any other: `dataclasses.replace`, `==` and `repr` read every field.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from uuvtransport.control.interface import ALL_VEHICLES, Command, Measurement, Reference
from uuvtransport.kernels.tick import TickLayout

if TYPE_CHECKING:
    from uuvtransport.sensing.pipeline import SensingTick

__all__ = ["LogEvent", "WorldState", "Tick", "RowSource", "w_hat_norm"]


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
class WorldState:
    """The world at one tick, as observers read it (the MCAP recorder, a video writer, a live view).

    Attributes:
        body_pos: (5, 3) the four vehicles' and the payload's body origins, m.
        body_quat: (5, 4) their orientations (w, x, y, z).
        roll: (4,) each vehicle's roll (its z axis about its forward axis), rad.
        cable_length: (4,) each cable's length (its hook segment's, for a cable with mass), m.
        tow, hook: (4, 3) each cable's ends on its vehicle and on the payload, m.
        rest_length: (4,) the cables' rest lengths, m (paid out or taken up by cable events).
        broken: (4,) bool, the cables that broke (by an event or on overload).
        thrust_gain: (4,) each vehicle's thruster gain, in [0, 1].
        force: (4, 3) the random disturbance force on each vehicle, N, world frame.
        current: (3,) the water's current, m/s.
        qpos: (nq,) MuJoCo's generalised positions (a renderer sets its own data from them).
        obstacle_center, obstacle_velocity: (k, 3) the obstacles' centres, m, and velocities, m/s.
    """

    body_pos: np.ndarray
    body_quat: np.ndarray
    roll: np.ndarray
    cable_length: np.ndarray
    tow: np.ndarray
    hook: np.ndarray
    rest_length: np.ndarray
    broken: np.ndarray
    thrust_gain: np.ndarray
    force: np.ndarray
    current: np.ndarray
    qpos: np.ndarray
    obstacle_center: np.ndarray
    obstacle_velocity: np.ndarray


def w_hat_norm(w_hat: np.ndarray) -> np.ndarray:
    """(k,) ‖Ŵ_i‖_F of the NN weights (k, L, 3), as `AdaptiveNNController` computes them."""
    return np.sqrt(np.einsum("kij,kij->k", w_hat, w_hat))


class RowSource:
    """A tick's row (a copy, never written again) and how to read it (`kernels.tick.TickLayout`).

    Args:
        row: the tick's row.
        layout: its layout.
        edges: (m, 2) the reference's edges.
    """

    __slots__ = ("row", "layout", "edges")

    def __init__(self, row: np.ndarray, layout: TickLayout, edges: np.ndarray) -> None:
        self.row, self.layout, self.edges = row, layout, edges

    def get(self, name: str) -> np.ndarray:
        return self.layout.view(self.row, name)

    def measurement(self) -> Measurement:
        g = self.get
        return Measurement(
            t=float(self.row[0]), hand_pos=g("hand_pos"), hand_vel=g("hand_vel"), body_pos=g("body_pos"),
            theta=g("theta"), phi=g("phi"), eta=g("eta"), payload_pos=g("payload_pos"),
            payload_vel=g("payload_vel"), roll=g("roll"),
        )  # fmt: skip

    def reference(self) -> Reference:
        g = self.get
        tethered = g("tethered")
        return Reference(
            waypoint=g("waypoint"), waypoint_vel=g("waypoint_vel"), edges=self.edges, d=g("d"),
            d_dot=g("d_dot"), shape=g("shape"), scale=float(g("scale")[0]),
            tethered=ALL_VEHICLES if tethered.all() else tethered > 0.5,
        )  # fmt: skip

    def command(self) -> Command:
        g = self.get
        has = g("has")
        return Command(
            tau_bar=g("tau_bar"),
            tau_hand=g("tau_hand"),
            phi_hat=g("phi_hat") if has[0] else None,
            w_hat_norm=(w_hat_norm(g("w_hat")) if has[1] == 1.0 else g("w_hat_norm")) if has[1] else None,
            disturbance_estimate=g("disturbance") if has[2] else None,
        )

    def world(self) -> WorldState:
        g = self.get
        return WorldState(
            body_pos=g("pose_pos"), body_quat=g("pose_quat"), roll=g("roll"), cable_length=g("cable_length"),
            tow=g("tow"), hook=g("hook"), rest_length=g("rest_length"), broken=g("broken") > 0.5,
            thrust_gain=g("thrust_gain"), force=g("force"), current=g("current"), qpos=g("qpos"),
            obstacle_center=g("obstacle_center"), obstacle_velocity=g("obstacle_velocity"),
        )  # fmt: skip


# the fields a Tick made from a row reads from it on first use, and how
_LAZY = {
    "measurement": RowSource.measurement,
    "reference": RowSource.reference,
    "command": RowSource.command,
    "world": RowSource.world,
    "tension": lambda s: s.get("tension"),
    "peak_tension": lambda s: s.get("peak_tension"),
    "log_peak_tension": lambda s: s.get("log_peak_tension"),
    "sensing": lambda s: None,  # the exact-state loop's ticks: no sensing
}


def _none() -> Any:
    return None


@dataclass(frozen=True)
class Tick:
    """The state of a simulation at one control tick, and what the parts made of it.

    Attributes:
        index: tick number (0 at reset).
        t: simulation time, s.
        measurement: what the controller was told (plain arrays, SI).
        reference: what the planner asked for.
        command: what the controller answered (`tau_bar` (4, 3) is applied over the next tick; with a
            degraded thruster, what it gives).
        tension: (4,) cable tensions at t, N.
        peak_tension: (4,) the largest tension over the physics steps that led to t, N.
        status: "running" until the run ends, then one of summary.STATUSES.
        reason: why it ended ("" while running).
        done: True once the run has ended; `step()` then raises.
        events: what happened at this tick (also written to the log's events by the recorder).
        log: True where the recorder writes the tick's state (the log rate).
        world: the world's state at t (`WorldState`): what the recorder, a video writer or a live view
            draw (None on a Tick made by hand).
        log_peak_tension: (4,) the largest tension over every physics step since the previous logged
            tick, this tick's included, N (the log's `peak_tension`; None on a Tick made by hand).
        sensing: with sensing, links or thrusters on (`uuvtransport.sensing`), what they made of the
            tick: the fleet's estimate (which the planner and the controllers got; `measurement` stays
            the truth, for observers), each vehicle's view with links; None when all are off.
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
    # default factories leave no class attribute, so a Tick made from a row finds them in __getattr__
    world: WorldState | None = field(default_factory=_none)
    log_peak_tension: np.ndarray | None = field(default_factory=_none)
    sensing: SensingTick | None = field(default_factory=_none)

    @classmethod
    def from_row(
        cls,
        source: RowSource,
        index: int,
        t: float,
        status: str,
        reason: str,
        done: bool,
        events: tuple[LogEvent, ...],
        log: bool,
        **given: Any,
    ) -> Tick:
        """A Tick whose other fields are read from `source` when first used (`given` ones are set)."""
        tick = object.__new__(cls)
        d = tick.__dict__
        d.update(index=index, t=t, status=status, reason=reason, done=done, events=events, log=log, **given)
        d["_source"] = source
        return tick

    def __getattr__(self, name: str) -> Any:
        # only reached for a field not yet read from the row (or a name that is no field)
        source = self.__dict__.get("_source")
        make = _LAZY.get(name)
        if source is None or make is None:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        value = make(source)
        object.__setattr__(self, name, value)
        return value
