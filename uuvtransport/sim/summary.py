"""What a run leaves behind in memory: the typed `Summary` (summary.json) and the per-tick `Trace`."""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["STATUSES", "Summary", "Trace", "TraceBuffer", "SimResult", "strict_json"]

# The contract's six, plus "error" for an exception inside the loop (the log is still closed).
STATUSES = ("reached_goal", "timeout", "collision", "cable_broken", "diverged", "interrupted", "error")


@dataclass(frozen=True)
class Summary:
    """The figures of one run, as summary.json holds them (`to_dict`), in SI units.

    The field order is summary.json's key order. Times are simulated seconds; None where a figure
    does not exist for the run (e.g. no settling).
    """

    status: str
    reason: str
    scenario: str
    seed: int
    controller: str  # `controller.kind`, or the class name of a controller passed in
    sim_time_s: float
    wall_time_s: float
    steps: int
    realtime_factor: float | None
    settling_time_s: float | None
    max_abs_edge_error_after_settling_m: float | None
    rms_edge_error_m: float | None
    final_goal_distance_m: float
    min_obstacle_clearance_m: float | None
    collisions: int
    max_cable_tension_n: float
    slack_events: int
    max_payload_swing_deg: float
    control_effort: float
    cable_overloads: int
    cable_breaks: list[dict[str, Any]]
    settling_time_outside_reconfig_s: float | None
    max_abs_edge_error_outside_reconfig_m: float | None
    formation_time_s: float | None
    time_out_of_tolerance_s: float
    fraction_out_of_tolerance: float
    reconfiguration_time_s: float
    cables: list[dict[str, Any]]
    events: list[dict[str, Any]]
    # what the controller adds to or changes in the paper's law and gains (`schema.controller_additions`);
    # [] for `kind = "paper"`; last, with a default, so that summaries written before it still load
    controller_additions: list[str] = field(default_factory=list)
    # the versions the run used (`uuvtransport.versions`); with a default, so older summaries still load
    versions: dict[str, str] = field(default_factory=dict)
    # with sensing, links or thrusters on (`uuvtransport.sensing`): the navigation error, the packets and
    # the thrusters' energy (`Sensing.summary`); None, and no key in summary.json, when all are off, so
    # that every shipped run's summary.json is what it was
    sensing: dict[str, Any] | None = None

    def to_dict(self) -> dict[str, Any]:
        """The summary.json dict (key order as the fields; `sensing` only where it is on)."""
        return {
            f.name: getattr(self, f.name)
            for f in dataclasses.fields(self)
            if not (f.name == "sensing" and self.sensing is None)
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Summary:
        """From a summary.json dict; unknown keys are errors."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise KeyError(f"unknown summary keys: {sorted(unknown)}")
        return cls(**d)


def strict_json(x: Any) -> Any:
    """`x` with every non-finite float replaced by None, so that json.dumps writes strict JSON."""
    if isinstance(x, float | np.floating):
        v = float(x)
        return v if math.isfinite(v) else None
    if isinstance(x, dict):
        return {k: strict_json(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [strict_json(v) for v in x]
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def _dumps(d: dict[str, Any]) -> str:
    return json.dumps(strict_json(d), indent=2, allow_nan=False) + "\n"


@dataclass(frozen=True)
class Trace:
    """Per-tick histories of a run, one row per control tick (n rows), SI units.

    Attributes:
        t: (n,) tick times, s.
        edge_error: (n, m) |p_i - p_j| - d_ij per formation edge, m (edges as `edges`).
        edges: (m, 2) the edges' node pairs (0-based, payload node = 4).
        tension: (n, 4) cable tensions at the tick, N.
        peak_tension: (n, 4) largest tension over the physics steps that follow the tick, N
            (the last row is zero when the run ended before stepping).
        tau_bar: (n, 4, 3) the applied command per vehicle (surge N, pitch N·m, yaw N·m).
        payload_pos: (n, 3) payload node position, m.
        payload_vel: (n, 3) payload node velocity, m/s.
        waypoint: (n, 3) planned waypoint, m.
        scale: (n,) formation scale s.
    """

    t: np.ndarray
    edge_error: np.ndarray
    edges: np.ndarray
    tension: np.ndarray
    peak_tension: np.ndarray
    tau_bar: np.ndarray
    payload_pos: np.ndarray
    payload_vel: np.ndarray
    waypoint: np.ndarray
    scale: np.ndarray

    def __len__(self) -> int:
        return len(self.t)


class TraceBuffer:
    """Per-tick rows in arrays that double when full (memory grows with the run, never sized ahead).

    The loop writes a tick's raw values (`t`, `hand_pos`, ... as attributes, row `n`); the edge
    errors are derived once, in `freeze`.
    """

    _SHAPES: dict[str, tuple[int, ...]] = {
        "t": (),
        "hand_pos": (4, 3),
        "payload_pos": (3,),
        "payload_vel": (3,),
        "tension": (4,),
        "peak_tension": (4,),
        "tau_bar": (4, 3),
        "waypoint": (3,),
        "scale": (),
    }

    # the columns (rows 0..n-1 written), set in __init__ from _SHAPES
    t: np.ndarray
    hand_pos: np.ndarray
    payload_pos: np.ndarray
    payload_vel: np.ndarray
    tension: np.ndarray
    peak_tension: np.ndarray
    tau_bar: np.ndarray
    waypoint: np.ndarray
    scale: np.ndarray
    d: np.ndarray

    def __init__(self, edges: np.ndarray, capacity: int = 1024) -> None:
        self.edges = np.array(edges, dtype=np.int64)
        self._n = np.zeros(1, dtype=np.int64)  # rows written (an array: the compiled tick writes rows too)
        self.capacity = capacity
        self._shapes = {**self._SHAPES, "d": (len(self.edges),)}
        for k, s in self._shapes.items():
            setattr(self, k, np.zeros((capacity, *s)))

    @property
    def n(self) -> int:
        """Rows written."""
        return int(self._n[0])

    @n.setter
    def n(self, value: int) -> None:
        self._n[0] = value

    def arrays(self) -> Any:
        """The columns as `kernels.tick.TraceArrays` (the compiled tick's view; new after `grow`)."""
        from uuvtransport.kernels.tick import TraceArrays

        return TraceArrays(
            self._n, self.t, self.hand_pos, self.payload_pos, self.payload_vel, self.tension,
            self.peak_tension, self.tau_bar, self.waypoint, self.scale, self.d,
        )  # fmt: skip

    def grow(self) -> None:
        """Double the capacity, keeping the rows."""
        for k in self._shapes:
            a = getattr(self, k)
            b = np.zeros((2 * len(a), *a.shape[1:]))
            b[: len(a)] = a
            setattr(self, k, b)
        self.capacity *= 2

    def freeze(self) -> Trace:
        """The rows so far as a `Trace` (copies), with the edge errors |p_i - p_j| - d_ij."""
        n = self.n
        p = np.concatenate([self.hand_pos[:n], self.payload_pos[:n, None, :]], axis=1)  # (n, 5, 3)
        diff = p[:, self.edges[:, 0]] - p[:, self.edges[:, 1]]
        err = np.sqrt((diff * diff).sum(axis=2)) - self.d[:n]
        keep = ("t", "tension", "peak_tension", "tau_bar", "payload_pos", "payload_vel", "waypoint", "scale")
        return Trace(
            edges=self.edges.copy(), edge_error=err, **{k: getattr(self, k)[:n].copy() for k in keep}
        )


@dataclass(frozen=True)
class SimResult:
    """What `Simulation.result()` returns."""

    summary: Summary
    trace: Trace = field(repr=False)
