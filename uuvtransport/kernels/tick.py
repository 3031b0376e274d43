"""The compiled control tick: measurement, guidance, control, the checks and the per-tick figures in one
numba call (`control_tick`), or, with a part given as a Python object, the calls around it
(`measure_tick`, `post_tick`); `sim.simulation.Simulation` makes them.

A tick's values go into one float64 row (`TickLayout`): the measurement, the reference, the command,
the tensions and the world's state that observers read (poses, cables, faults, current, obstacles).
Python copies the row once per tick into the `Tick` it hands out, whose fields are views of that copy
(made on first use). The kernels take MuJoCo's arrays as numpy arrays and know nothing of MuJoCo.

Each step is the kernel that the Python part itself calls (`measure.measure_kernel`,
`guide.guidance_tick`, `law.controller_tick`, `metrics.fold_tick` and `check_peaks`): one
implementation per equation, whichever path a run takes.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from numba import config, njit, types

from uuvtransport.kernels.exact import dist3
from uuvtransport.kernels.guide import GuideArrays, GuideBuffers, guidance_tick
from uuvtransport.kernels.law import ControlBuffers, LawArgs, controller_tick
from uuvtransport.kernels.measure import MeasureBuffers, MeasureIds, MjArrays, measure_kernel
from uuvtransport.kernels.metrics import A_N_PEAKS, MetricsArrays, check_peaks, fold_tick

__all__ = [
    "TickLayout",
    "TickViews",
    "WorldBuffers",
    "ReadoutIds",
    "WorldArrays",
    "TraceArrays",
    "PostArgs",
    "row_views",
    "readout",
    "measure_tick",
    "post_tick",
    "control_tick",
    "TickArgs",
    "run_tick",
    "F_NONFINITE",
    "F_OVERLOAD",
    "F_CABLES",
    "F_GOAL",
]

# what `post_tick` returns, or-ed
F_NONFINITE = 1  # the command is not finite (the run diverges; nothing else was done)
F_OVERLOAD = 2  # a cable passed its breaking strength (metrics.overloaded)
F_CABLES = 4  # a cable went slack or taut again (metrics.went_slack, taut_again)
F_GOAL = 8  # the payload node is within the goal's tolerance

# The row's fields in order, (name, shape); m edges, h hidden units, q = nq, k obstacles
_FIELDS: tuple[tuple[str, tuple[str | int, ...]], ...] = (
    ("t", (1,)),
    ("hand_pos", (4, 3)), ("hand_vel", (4, 3)), ("body_pos", (4, 3)), ("theta", (4,)), ("phi", (4,)),
    ("eta", (4, 3)), ("payload_pos", (3,)), ("payload_vel", (3,)),
    ("waypoint", (3,)), ("waypoint_vel", (3,)), ("d", ("m",)), ("d_dot", ("m",)), ("shape", (5, 3)),
    ("scale", (1,)), ("tethered", (4,)),
    ("tau_bar", (4, 3)), ("tau_hand", (4, 3)), ("phi_hat", (4, 12)), ("w_hat", (4, "h", 3)),
    ("w_hat_norm", (4,)), ("disturbance", (4, 3)), ("has", (3,)),
    ("tension", (4,)), ("peak_tension", (4,)), ("log_peak_tension", (4,)),
    ("pose_pos", (5, 3)), ("pose_quat", (5, 4)), ("roll", (4,)), ("cable_length", (4,)), ("tow", (4, 3)),
    ("hook", (4, 3)), ("rest_length", (4,)), ("broken", (4,)), ("thrust_gain", (4,)), ("force", (4, 3)),
    ("current", (3,)), ("qpos", ("q",)), ("obstacle_center", ("k", 3)), ("obstacle_velocity", ("k", 3)),
)  # fmt: skip


class TickLayout:
    """Where each of a tick's values lies in its row: `offsets` for the kernels (each field's start,
    then m, h, q, k), `view(row, name)` for Python.

    Args:
        n_edges: m, the reference's edges.
        n_hidden: h, the NN's hidden units (1 where the controller has none).
        nq: MuJoCo's nq.
        n_obstacles: k.
    """

    def __init__(self, n_edges: int, n_hidden: int, nq: int, n_obstacles: int) -> None:
        sizes = {"m": n_edges, "h": max(n_hidden, 1), "q": nq, "k": n_obstacles}
        self.shapes: dict[str, tuple[int, ...]] = {}
        self.starts: dict[str, int] = {}
        self._spans: dict[str, tuple[int, int, tuple[int, ...]]] = {}  # name -> (start, end, shape)
        at = 0
        for name, shape in _FIELDS:
            s = tuple(sizes[x] if isinstance(x, str) else x for x in shape)
            n = int(np.prod(s))
            self.shapes[name], self.starts[name] = s, at
            self._spans[name] = (at, at + n, s)
            at += n
        self.size = at
        self.offsets = np.array(
            [self.starts[n] for n, _ in _FIELDS] + [sizes["m"], sizes["h"], sizes["q"], sizes["k"]],
            dtype=np.int64,
        )

    def view(self, row: np.ndarray, name: str) -> np.ndarray:
        """The field `name` of `row` as an array of its shape (a view)."""
        a, b, s = self._spans[name]
        return row[a:b].reshape(s)


class WorldBuffers(NamedTuple):
    """The world's state at the tick, as observers read it (`sim.simulation.WorldState`)."""

    pose_pos: np.ndarray  # (5, 3) the vehicles' and the payload's body origins, m
    pose_quat: np.ndarray  # (5, 4) their orientations (w, x, y, z)
    roll: np.ndarray  # (4,) each vehicle's roll, rad
    cable_length: np.ndarray  # (4,) m
    tow: np.ndarray  # (4, 3) the cables' ends on the vehicles, m
    hook: np.ndarray  # (4, 3) and on the payload, m
    rest_length: np.ndarray  # (4,) m
    broken: np.ndarray  # (4,) 1.0 where broken
    thrust_gain: np.ndarray  # (4,) in [0, 1]
    force: np.ndarray  # (4, 3) the random disturbance force on each vehicle, N
    current: np.ndarray  # (3,) m/s
    qpos: np.ndarray  # (nq,) MuJoCo's generalised positions (for a renderer)
    obstacle_center: np.ndarray  # (k, 3) m
    obstacle_velocity: np.ndarray  # (k, 3) m/s


class TickViews(NamedTuple):
    """A row's fields as arrays (`row_views`)."""

    t: np.ndarray
    meas: MeasureBuffers
    ref: GuideBuffers
    tethered: np.ndarray
    cmd: ControlBuffers
    tension: np.ndarray
    peak_tension: np.ndarray
    log_peak_tension: np.ndarray
    world: WorldBuffers


@njit(cache=True)
def row_views(row: np.ndarray, off: np.ndarray) -> TickViews:
    """The fields of a tick's row as views, in `_FIELDS`' order (`TickLayout.offsets`). The measurement's
    roll is the world's `roll` field: both are atan2(R₃₂, R₃₃) of the same state (`readout` writes it
    again after the command, the same value)."""
    m, h, q, k = off[40], off[41], off[42], off[43]
    t = row[off[0] : off[0] + 1]
    meas = MeasureBuffers(
        row[off[1] : off[1] + 12].reshape((4, 3)), row[off[2] : off[2] + 12].reshape((4, 3)),
        row[off[3] : off[3] + 12].reshape((4, 3)), row[off[4] : off[4] + 4], row[off[5] : off[5] + 4],
        row[off[6] : off[6] + 12].reshape((4, 3)), row[off[28] : off[28] + 4], row[off[7] : off[7] + 3],
        row[off[8] : off[8] + 3],
    )  # fmt: skip
    ref = GuideBuffers(
        row[off[9] : off[9] + 3], row[off[10] : off[10] + 3], row[off[11] : off[11] + m],
        row[off[12] : off[12] + m], row[off[13] : off[13] + 15].reshape((5, 3)), row[off[14] : off[14] + 1],
    )  # fmt: skip
    tethered = row[off[15] : off[15] + 4]
    cmd = ControlBuffers(
        row[off[16] : off[16] + 12].reshape((4, 3)), row[off[17] : off[17] + 12].reshape((4, 3)),
        row[off[18] : off[18] + 48].reshape((4, 12)), row[off[19] : off[19] + 12 * h].reshape((4, h, 3)),
        row[off[20] : off[20] + 4], row[off[21] : off[21] + 12].reshape((4, 3)), row[off[22] : off[22] + 3],
    )  # fmt: skip
    world = WorldBuffers(
        row[off[26] : off[26] + 15].reshape((5, 3)), row[off[27] : off[27] + 20].reshape((5, 4)),
        row[off[28] : off[28] + 4], row[off[29] : off[29] + 4], row[off[30] : off[30] + 12].reshape((4, 3)),
        row[off[31] : off[31] + 12].reshape((4, 3)), row[off[32] : off[32] + 4], row[off[33] : off[33] + 4],
        row[off[34] : off[34] + 4], row[off[35] : off[35] + 12].reshape((4, 3)), row[off[36] : off[36] + 3],
        row[off[37] : off[37] + q], row[off[38] : off[38] + 3 * k].reshape((k, 3)),
        row[off[39] : off[39] + 3 * k].reshape((k, 3)),
    )  # fmt: skip
    return TickViews(
        t, meas, ref, tethered, cmd, row[off[23] : off[23] + 4], row[off[24] : off[24] + 4],
        row[off[25] : off[25] + 4], world,
    )  # fmt: skip


class ReadoutIds(NamedTuple):
    """The ids the world's state is read by (int64)."""

    pose_bodies: np.ndarray  # (5,) the four vehicles, then the payload
    vehicle_bodies: np.ndarray  # (4,)
    tow_sites: np.ndarray  # (4,)
    hook_sites: np.ndarray  # (4,)
    cables: np.ndarray  # (4,) the cables' (hook segments') tendons
    cable_sensors: np.ndarray  # (4,) their tension sensors' addresses in sensordata


class WorldArrays(NamedTuple):
    """The world's own state (`sim.world.World`), read by the tick."""

    rest_length: np.ndarray  # (4,) m
    broken: np.ndarray  # (4,) bool
    thrust_gain: np.ndarray  # (4,)
    force: np.ndarray  # (4, 3) N
    current: np.ndarray  # (3,) m/s (MuJoCo's opt.wind)
    obstacle_center: np.ndarray  # (k, 3) m, at the tick
    obstacle_velocity: np.ndarray  # (k, 3) m/s
    peak: np.ndarray  # (4,) the largest tension over the physics steps that led to the tick, N
    log_peak: np.ndarray  # (4,) the largest since the last logged tick, N (the loop zeroes it there)


class TraceArrays(NamedTuple):
    """`sim.summary.TraceBuffer`'s columns (the caller makes room for row n[0])."""

    n: np.ndarray  # (1,) int64 rows written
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


class PostArgs(NamedTuple):
    """What `post_tick` needs besides the row: the metrics, the trace and the run's settings."""

    metrics: MetricsArrays
    trace: TraceArrays
    keep_trace: bool
    slack_n: float  # N: below it a cable is slack
    strength: float  # breaking strength, N
    breaks: bool  # a cable breaks on overload
    goal: np.ndarray  # (3,) m
    goal_tol: float  # m
    dt: float  # the control tick, s


@njit(cache=True)
def readout(mj: MjArrays, ids: ReadoutIds, w: WorldArrays, out: WorldBuffers) -> None:
    """The world's state into `out`: poses, each vehicle's roll (its z axis about its forward axis),
    the cables' lengths and ends, the faults, the current, qpos and the obstacles."""
    for r in range(ids.pose_bodies.shape[0]):
        b = ids.pose_bodies[r]
        for c in range(3):
            out.pose_pos[r, c] = mj.xpos[b, c]
        for c in range(4):
            out.pose_quat[r, c] = mj.xquat[b, c]
    for i in range(ids.vehicle_bodies.shape[0]):
        b = ids.vehicle_bodies[i]
        out.roll[i] = math.atan2(mj.xmat[b, 7], mj.xmat[b, 8])
    for i in range(ids.cables.shape[0]):
        out.cable_length[i] = mj.ten_length[ids.cables[i]]
        for c in range(3):
            out.tow[i, c] = mj.site_xpos[ids.tow_sites[i], c]
            out.hook[i, c] = mj.site_xpos[ids.hook_sites[i], c]
            out.force[i, c] = w.force[i, c]
        out.rest_length[i] = w.rest_length[i]
        out.broken[i] = 1.0 if w.broken[i] else 0.0
        out.thrust_gain[i] = w.thrust_gain[i]
    for c in range(3):
        out.current[c] = w.current[c]
    for j in range(mj.qpos.shape[0]):
        out.qpos[j] = mj.qpos[j]
    for j in range(w.obstacle_center.shape[0]):
        for c in range(3):
            out.obstacle_center[j, c] = w.obstacle_center[j, c]
            out.obstacle_velocity[j, c] = w.obstacle_velocity[j, c]


@njit(cache=True)
def _np_maximum(a: float, b: float) -> float:
    """numpy's maximum of two floats: NaN if either is."""
    if math.isnan(a):
        return a
    if math.isnan(b):
        return b
    return b if b > a else a


@njit(cache=True)
def measure_tick(
    row: np.ndarray, off: np.ndarray, t: float, mj: MjArrays, mids: MeasureIds, L: float
) -> None:
    """The tick's time and measurement into its row (`measure.measure_kernel`)."""
    v = row_views(row, off)
    v.t[0] = t
    measure_kernel(mj, mids, L, v.meas)


@njit(cache=True)
def post_tick(
    row: np.ndarray,
    off: np.ndarray,
    k: int,
    edges: np.ndarray,
    d: np.ndarray,
    mj: MjArrays,
    ids: ReadoutIds,
    w: WorldArrays,
    pa: PostArgs,
) -> int:
    """What follows the command in a tick (`sim.simulation.Simulation`'s order): the peak of the steps
    that led to tick k recorded (k > 0), the thrusters' gains applied to τ̄, the tensions read, the
    command's finiteness (F_NONFINITE: nothing further is done), the tension peaks' overloads (k > 0),
    the per-tick figures, the trace, the world's state and the largest tension since the last log,
    the goal. Returns the F_* flags; edges (m, 2), d (m,): the reference's."""
    v = row_views(row, off)
    m, tr = pa.metrics, pa.trace
    n = tr.n[0]
    if k > 0:
        m.peaks[int(m.acc[A_N_PEAKS])] = w.peak
        m.acc[A_N_PEAKS] += 1.0
        if pa.keep_trace and n > 0:
            tr.peak_tension[n - 1] = w.peak
    tau = v.cmd.tau_bar
    finite = True
    for i in range(tau.shape[0]):
        for c in range(3):
            tau[i, c] = tau[i, c] * w.thrust_gain[i]
            finite = finite and math.isfinite(tau[i, c])
    for i in range(ids.cable_sensors.shape[0]):
        v.tension[i] = mj.sensordata[ids.cable_sensors[i]]
        v.peak_tension[i] = w.peak[i] if k > 0 else 0.0
    if not finite:
        return F_NONFINITE
    flags = 0
    if k > 0 and check_peaks(m, w.peak, w.broken, pa.strength, pa.breaks):
        flags |= F_OVERLOAD
    meas = v.meas
    t = v.t[0]
    if fold_tick(m, t, meas.hand_pos, meas.payload_pos, edges, d, v.tension, pa.slack_n, tau, pa.dt,
                 v.ref.scale[0]):  # fmt: skip
        flags |= F_CABLES
    if pa.keep_trace:
        tr.t[n] = t
        tr.hand_pos[n] = meas.hand_pos
        tr.payload_pos[n] = meas.payload_pos
        tr.payload_vel[n] = meas.payload_vel
        tr.d[n] = d
        tr.tension[n] = v.tension
        tr.tau_bar[n] = tau
        tr.waypoint[n] = v.ref.waypoint
        tr.scale[n] = v.ref.scale[0]
        tr.n[0] = n + 1
    readout(mj, ids, w, v.world)
    for i in range(w.log_peak.shape[0]):
        w.log_peak[i] = _np_maximum(_np_maximum(w.log_peak[i], v.peak_tension[i]), v.tension[i])
        v.log_peak_tension[i] = w.log_peak[i]
    if dist3(meas.payload_pos, pa.goal) <= pa.goal_tol:
        flags |= F_GOAL
    return flags


@njit(cache=True)
def control_tick(
    row: np.ndarray,
    off: np.ndarray,
    k: int,
    t: float,
    mj: MjArrays,
    mids: MeasureIds,
    L: float,
    guide: GuideArrays,
    edges: np.ndarray,
    law: LawArgs,
    shape_on: bool,
    vf_gain: float,
    ids: ReadoutIds,
    w: WorldArrays,
    pa: PostArgs,
) -> int:
    """A whole control tick of the shipped parts into the row: `measure_tick`, the guidance
    (`guide.guidance_tick`), the adaptive law (`law.controller_tick`; its v̇_f filter seeded at k = 0),
    then `post_tick`. shape_on: the orientation term (every cable intact at the tick's start). Returns
    `post_tick`'s flags."""
    measure_tick(row, off, t, mj, mids, L)
    v = row_views(row, off)
    meas, ref = v.meas, v.ref
    guidance_tick(guide, pa.dt, meas.payload_pos, ref)
    controller_tick(
        law, meas.hand_pos, meas.hand_vel, meas.theta, meas.phi, meas.eta, meas.roll, meas.payload_pos,
        meas.payload_vel,
        ref.waypoint, ref.waypoint_vel, edges, ref.d, ref.d_dot, ref.shape, shape_on, pa.dt, vf_gain, k == 0,
        v.cmd,
    )  # fmt: skip
    return post_tick(row, off, k, edges, ref.d, mj, ids, w, pa)


# -- one object for a run's arguments: numba unboxes it in one go ---------------------------------------
#
# Calling a compiled function costs ~50 ns per array it is given (numba unboxes each into its native
# form, every call): control_tick's hundred-odd arrays cost ~5 µs a tick. A StructRef holds them all
# and is unboxed as one pointer (~0.2 µs); `TickArgs` is made once per run (again where the metrics'
# or the trace's arrays grow) and `run_tick` unpacks it inside compiled code.

_TICK_ARGS = ("row", "off", "mj", "mids", "L", "guide", "edges", "law", "vf_gain", "ids", "w", "pa")

if config.DISABLE_JIT:  # type: ignore[attr-defined]  # plain Python: a named tuple does
    from collections import namedtuple

    TickArgs = namedtuple("TickArgs", _TICK_ARGS)  # type: ignore[misc]
else:
    from numba.experimental import structref

    @structref.register
    class _TickArgsType(types.StructRef):
        def preprocess_fields(self, fields):  # type: ignore[no-untyped-def]
            return tuple((name, types.unliteral(typ)) for name, typ in fields)

    class TickArgs(structref.StructRefProxy):  # type: ignore[no-redef]
        """A run's arguments to `run_tick` (fields: `_TICK_ARGS`, as `control_tick` takes them)."""

        def __new__(cls, *args: object) -> TickArgs:
            # made by a cached compiled constructor: the proxy's own is compiled anew in every process
            return _new_tick_args(*args)  # type: ignore[no-any-return]

    structref.define_proxy(TickArgs, _TickArgsType, list(_TICK_ARGS))

    @njit(cache=True)
    def _new_tick_args(row, off, mj, mids, L, guide, edges, law, vf_gain, ids, w, pa):  # type: ignore[no-untyped-def]
        return TickArgs(row, off, mj, mids, L, guide, edges, law, vf_gain, ids, w, pa)


@njit(cache=True)
def run_tick(ta: Any, k: int, t: float, shape_on: bool) -> int:
    """`control_tick` with a run's arguments from `ta` (`TickArgs`)."""
    return control_tick(
        ta.row, ta.off, k, t, ta.mj, ta.mids, ta.L, ta.guide, ta.edges, ta.law, shape_on, ta.vf_gain, ta.ids,
        ta.w, ta.pa,
    )  # fmt: skip
