"""The sim loop's per-tick figures and log frame as numba kernels: arrays in, floats and buffers out.

They know nothing of MuJoCo or MCAP (they take its data arrays as numpy arrays). The one implementation
of `sim.live.update_metrics`'s figures and the log frame's derived values (`sim.recorder`);
`reference.control.tick_figures`, `cable_figures` and `swing_deg` write them plainly, and tests hold
the two together.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

__all__ = [
    "FrameInput",
    "FrameBuffers",
    "tick_figures",
    "swing_deg",
    "sphere_gaps",
    "log_frame",
    "N_ACC",
    "MetricsArrays",
    "fold_tick",
    "check_peaks",
    "coarse_clearance",
]


class FrameInput(NamedTuple):
    """The tick's values a log frame derives from."""

    hand: np.ndarray  # (4, 3) hand points, m
    payload: np.ndarray  # (3,) payload node (node 4 of edges), m
    edges: np.ndarray  # (m, 2) int64
    tension: np.ndarray  # (4,) N
    tow: np.ndarray  # (4, 3) the cables' ends on the vehicles, m
    hook: np.ndarray  # (4, 3) and on the payload, m
    force: np.ndarray  # (4, 3) the random force on each vehicle, N
    broken: np.ndarray  # (4,) nonzero where broken
    slack_n: float  # taut threshold, N
    tension_scale: float  # the tension shown red, N


class FrameBuffers(NamedTuple):
    """What `log_frame` writes."""

    actual: np.ndarray  # (m,) edge lengths, m
    taut: np.ndarray  # (4,) bool
    dist_true: np.ndarray  # (4, 3) the cable's pull plus the random force, N
    rgba: np.ndarray  # (4, 4) the cables' colours


@njit(cache=True)
def _node_distance(hand: np.ndarray, payload: np.ndarray, i: int, j: int) -> float:
    """|p_i - p_j|, m, over the hand points (nodes 0..3) and the payload node (node 4)."""
    nv = hand.shape[0]
    s = 0.0
    for c in range(3):
        a = payload[c] if i == nv else hand[i, c]
        b = payload[c] if j == nv else hand[j, c]
        s += (a - b) * (a - b)
    return math.sqrt(s)


@njit(cache=True)
def tick_figures(
    hand: np.ndarray,
    payload: np.ndarray,
    edges: np.ndarray,
    d: np.ndarray,
    tension: np.ndarray,
    slack_n: float,
    tau_bar: np.ndarray,
    limits: np.ndarray,
    taut: np.ndarray,
) -> tuple[float, float, float, float, float]:
    """One tick's edge errors, tension, effort and swing.

    Args:
        hand: (4, 3) hand points, m; payload: (3,) payload node, m (node 4 of `edges`).
        edges: (m, 2) node pairs; d: (m,) desired lengths, m.
        tension: (4,) cable tensions, N; slack_n: the taut threshold, N.
        tau_bar: (4, 3) commands; limits: (3,) their limits (effort is Σ (τ̄/limit)²).
        taut: (4,) bool, written: tension > slack_n.

    Returns:
        (max |e_ij| m, Σ e_ij² m², max tension N, Σ (τ̄/limit)², payload swing from the vertical deg).
    """
    emax, sq = 0.0, 0.0
    for k in range(edges.shape[0]):
        e = _node_distance(hand, payload, edges[k, 0], edges[k, 1]) - d[k]
        emax = max(emax, abs(e))
        sq += e * e
    tmax = -math.inf
    for i in range(tension.shape[0]):
        tmax = max(tmax, tension[i])
        taut[i] = tension[i] > slack_n
    effort = 0.0
    for i in range(tau_bar.shape[0]):
        for c in range(3):
            u = tau_bar[i, c] / limits[c]
            effort += u * u
    return emax, sq, tmax, effort, swing_deg(hand, payload)


@njit(cache=True)
def swing_deg(hand: np.ndarray, payload: np.ndarray) -> float:
    """The angle between the vertical and the line from the hand points' centroid (k, 3) to the payload
    node (3,), deg (0 where they coincide)."""
    nv = hand.shape[0]
    h = np.zeros(3)
    for i in range(nv):
        for c in range(3):
            h[c] += hand[i, c]
    x = payload[0] - h[0] * (1.0 / nv)
    y = payload[1] - h[1] * (1.0 / nv)
    z = payload[2] - h[2] * (1.0 / nv)
    n = math.sqrt(x * x + y * y + z * z)
    return math.degrees(math.acos(min(1.0, max(-1.0, -z / n)))) if n > 1e-9 else 0.0


@njit(cache=True)
def sphere_gaps(xpos: np.ndarray, g: np.ndarray, o: np.ndarray, rbound: np.ndarray, gaps: np.ndarray) -> None:
    """gaps (G, O), m: the distance between the bounding spheres of geoms g (G,) and o (O,), centres
    xpos (ngeom, 3) m and radii rbound (ngeom,) m; negative where they overlap (`sim.clearance`)."""
    for a in range(g.shape[0]):
        i = g[a]
        for b in range(o.shape[0]):
            j = o[b]
            x, y, z = xpos[i, 0] - xpos[j, 0], xpos[i, 1] - xpos[j, 1], xpos[i, 2] - xpos[j, 2]
            gaps[a, b] = math.sqrt(x * x + y * y + z * z) - rbound[i] - rbound[j]


@njit(cache=True)
def log_frame(inp: FrameInput, out: FrameBuffers) -> float:
    """What a log tick derives from the tick's values (`sim.recorder`), into `out`; returns the payload's
    swing from the vertical, deg (`swing_deg`).

    actual: the edge lengths over the hand points and the payload node; taut: tension > slack_n;
    dist_true: the cable's pull along the cable plus the random force; rgba: the cables' colours (blue
    to red with tension / tension_scale, grey slack, faint red broken).
    """
    tension, tow, hook, rgba, taut = inp.tension, inp.tow, inp.hook, out.rgba, out.taut
    for k in range(inp.edges.shape[0]):
        out.actual[k] = _node_distance(inp.hand, inp.payload, inp.edges[k, 0], inp.edges[k, 1])
    for i in range(tension.shape[0]):
        taut[i] = tension[i] > inp.slack_n
        s = 0.0
        for c in range(3):
            u = hook[i, c] - tow[i, c]
            s += u * u
        n = max(math.sqrt(s), 1e-9)
        for c in range(3):
            out.dist_true[i, c] = tension[i] * ((hook[i, c] - tow[i, c]) / n) + inp.force[i, c]
        x = min(tension[i] / inp.tension_scale, 1.0)
        if inp.broken[i]:
            rgba[i, 0], rgba[i, 1], rgba[i, 2], rgba[i, 3] = 1.0, 0.0, 0.0, 0.3
        elif not taut[i]:
            rgba[i, 0], rgba[i, 1], rgba[i, 2], rgba[i, 3] = 0.6, 0.6, 0.6, 0.6
        else:
            rgba[i, 0], rgba[i, 1], rgba[i, 2], rgba[i, 3] = x, 0.2, 1.0 - x, 1.0
    return swing_deg(inp.hand, inp.payload)


# `sim.live.LiveMetrics`'s running scalars, one float64 vector (counts are exact integers in it)
(A_SQ_ERR_SUM, A_SQ_ERR_N, A_MAX_TENSION, A_SLACK_EVENTS, A_MIN_CLEARANCE, A_COLLISIONS, A_MAX_SWING,
 A_EFFORT, A_IN_CONTACT, A_OVERLOADS, A_K, A_N_PEAKS, A_HAS_TAUT) = range(13)  # fmt: skip
N_ACC = 13


class MetricsArrays(NamedTuple):
    """`sim.live.LiveMetrics` as the kernels see it (n rows of per-tick history, grown by the caller).

    Attributes:
        acc: (N_ACC,) the running scalars (A_* above).
        limits: (3,) actuator limits, for the effort.
        times, max_err, scales: (n,) per tick: s, the largest |edge error| m, the formation scale.
        peaks: (n, 4) the largest tension of each physics step after each tick, N.
        tauts: (n, 4) bool, taut flags per tick.
        taut: (4,) bool, the last tick's taut flags; taut_buf: (4,) this tick's (scratch).
        went_slack, taut_again: (4,) bool, written: the cables that changed this tick.
        overloaded: (4,) bool, written: the cables whose peak passed the breaking strength this tick.
    """

    acc: np.ndarray
    limits: np.ndarray
    times: np.ndarray
    max_err: np.ndarray
    scales: np.ndarray
    peaks: np.ndarray
    tauts: np.ndarray
    taut: np.ndarray
    taut_buf: np.ndarray
    went_slack: np.ndarray
    taut_again: np.ndarray
    overloaded: np.ndarray


@njit(cache=True)
def fold_tick(
    m: MetricsArrays,
    t: float,
    hand: np.ndarray,
    payload: np.ndarray,
    edges: np.ndarray,
    d: np.ndarray,
    tension: np.ndarray,
    slack_n: float,
    tau_bar: np.ndarray,
    dt: float,
    scale: float,
) -> bool:
    """Fold one control tick's figures (`tick_figures`) into the running ones (`sim.live.update_metrics`):
    row A_K of the history, the sums and maxima, the slack events; marks the cables that went slack or
    taut again (True if any did). The caller has made room for the row."""
    acc = m.acc
    k = int(acc[A_K])
    taut = m.taut_buf
    emax, sq, tmax, effort, swing = tick_figures(
        hand, payload, edges, d, tension, slack_n, tau_bar, m.limits, taut
    )
    m.times[k] = t
    m.max_err[k] = emax
    acc[A_SQ_ERR_SUM] += sq
    acc[A_SQ_ERR_N] += d.shape[0]
    if tmax > acc[A_MAX_TENSION]:
        acc[A_MAX_TENSION] = tmax
    changed = False
    for i in range(taut.shape[0]):
        slack = acc[A_HAS_TAUT] != 0.0 and m.taut[i] and not taut[i]
        again = acc[A_HAS_TAUT] != 0.0 and not m.taut[i] and taut[i]
        m.went_slack[i] = slack
        m.taut_again[i] = again
        if slack:
            acc[A_SLACK_EVENTS] += 1.0
        changed = changed or slack or again
    for i in range(taut.shape[0]):
        m.taut[i] = taut[i]
        m.tauts[k, i] = taut[i]
    acc[A_HAS_TAUT] = 1.0
    m.scales[k] = scale
    acc[A_K] = k + 1
    if swing > acc[A_MAX_SWING]:
        acc[A_MAX_SWING] = swing
    acc[A_EFFORT] += effort * dt
    return changed


@njit(cache=True)
def check_peaks(
    m: MetricsArrays, peak: np.ndarray, broken: np.ndarray, strength: float, breaks: bool
) -> bool:
    """The tension peaks of the last tick (`sim.live.check_breaks`): the running maximum, and each intact
    cable whose peak passed `strength` N marked in m.overloaded (and broken, if `breaks`); True if any."""
    pmax = peak[0]
    for i in range(1, peak.shape[0]):  # numpy's max: NaN wins
        x = peak[i]
        if x > pmax or math.isnan(x):
            pmax = x if not math.isnan(pmax) else pmax
    acc = m.acc
    if pmax > acc[A_MAX_TENSION]:
        acc[A_MAX_TENSION] = pmax
    any_over = False
    for i in range(peak.shape[0]):
        over = (pmax > strength) and (peak[i] > strength) and not broken[i]
        m.overloaded[i] = over
        if over:
            acc[A_OVERLOADS] += 1.0
            any_over = True
            if breaks:
                broken[i] = True
    return any_over


@njit(cache=True)
def coarse_clearance(
    xpos: np.ndarray,
    g: np.ndarray,
    o: np.ndarray,
    rbound: np.ndarray,
    below: float,
    gaps: np.ndarray,
    near: np.ndarray,
) -> float:
    """The clearance's coarse pass (`sim.live.clearance`): the bounding-sphere gaps (`sphere_gaps`) into
    gaps (G, O), near (G, O) = gaps < min(2, below) (Python's min), and the smallest gap of the pairs
    not near (numpy's min: NaN wins; inf where every pair is near)."""
    sphere_gaps(xpos, g, o, rbound, gaps)
    thr = below if below < 2.0 else 2.0
    best = math.inf
    any_far = False
    for a in range(gaps.shape[0]):
        for b in range(gaps.shape[1]):
            x = gaps[a, b]
            is_near = x < thr
            near[a, b] = is_near
            if not is_near:
                if not any_far:
                    best, any_far = x, True
                elif not math.isnan(best) and (math.isnan(x) or x < best):
                    best = x
    return best
