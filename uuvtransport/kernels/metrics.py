"""Compiled (numba) kernel for the sim loop's per-tick figures (`sim._update_metrics`): arrays in, floats out.

It knows nothing of MuJoCo or MCAP. `sim._update_metrics` keeps the numpy expressions it replaces as
the reference (`compiled=False`), and tests hold the two to the same numbers.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["tick_figures", "sphere_gaps", "log_frame", "warm_up"]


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
    nv = hand.shape[0]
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
    # the angle between the vertical and the line from the hand points' centroid to the node
    h = np.zeros(3)
    for i in range(nv):
        for c in range(3):
            h[c] += hand[i, c]
    x = payload[0] - h[0] * (1.0 / nv)
    y = payload[1] - h[1] * (1.0 / nv)
    z = payload[2] - h[2] * (1.0 / nv)
    n = math.sqrt(x * x + y * y + z * z)
    swing = math.degrees(math.acos(min(1.0, max(-1.0, -z / n)))) if n > 1e-9 else 0.0
    return emax, sq, tmax, effort, swing


@njit(cache=True)
def sphere_gaps(xpos: np.ndarray, g: np.ndarray, o: np.ndarray, rbound: np.ndarray, gaps: np.ndarray) -> None:
    """gaps (G, O), m: the distance between the bounding spheres of geoms g (G,) and o (O,), centres
    xpos (ngeom, 3) m and radii rbound (ngeom,) m; negative where they overlap (`sim._clearance`)."""
    for a in range(g.shape[0]):
        i = g[a]
        for b in range(o.shape[0]):
            j = o[b]
            x, y, z = xpos[i, 0] - xpos[j, 0], xpos[i, 1] - xpos[j, 1], xpos[i, 2] - xpos[j, 2]
            gaps[a, b] = math.sqrt(x * x + y * y + z * z) - rbound[i] - rbound[j]


@njit(cache=True)
def log_frame(
    xpos: np.ndarray,
    xquat: np.ndarray,
    xmat: np.ndarray,
    site_xpos: np.ndarray,
    ten_length: np.ndarray,
    tf_bodies: np.ndarray,
    vehicle_bodies: np.ndarray,
    tow_sites: np.ndarray,
    hook_sites: np.ndarray,
    cables: np.ndarray,
    hand: np.ndarray,
    payload: np.ndarray,
    edges: np.ndarray,
    tension: np.ndarray,
    force: np.ndarray,
    broken: np.ndarray,
    slack_n: float,
    tension_scale: float,
    pos: np.ndarray,
    quat: np.ndarray,
    roll: np.ndarray,
    actual: np.ndarray,
    length: np.ndarray,
    taut: np.ndarray,
    dist_true: np.ndarray,
    tow: np.ndarray,
    hook: np.ndarray,
    rgba: np.ndarray,
) -> None:
    """What a log tick derives from the MuJoCo arrays (`sim._Recorder.tick`), into the given buffers.

    pos, quat: rows 0..len(tf_bodies)-1 get the bodies' positions (m) and quaternions; roll (4,) rad;
    actual (m,) edge lengths over the hand points and the payload node (node 4), m; length (4,)
    cable lengths, m; taut (4,) tension > slack_n; dist_true (4, 3) the cable's pull along the cable
    plus force, N; tow, hook (4, 3) the cable ends, m; rgba (4, 4) the cables' colours (blue to red
    with tension / tension_scale, grey slack, faint red broken).
    """
    for r in range(tf_bodies.shape[0]):
        b = tf_bodies[r]
        for c in range(3):
            pos[r, c] = xpos[b, c]
        for c in range(4):
            quat[r, c] = xquat[b, c]
    for i in range(vehicle_bodies.shape[0]):
        b = vehicle_bodies[i]
        roll[i] = math.atan2(xmat[b, 7], xmat[b, 8])
    for k in range(edges.shape[0]):
        actual[k] = _node_distance(hand, payload, edges[k, 0], edges[k, 1])
    for i in range(tension.shape[0]):
        length[i] = ten_length[cables[i]]
        taut[i] = tension[i] > slack_n
        s = 0.0
        for c in range(3):
            tow[i, c] = site_xpos[tow_sites[i], c]
            hook[i, c] = site_xpos[hook_sites[i], c]
            u = hook[i, c] - tow[i, c]
            s += u * u
        n = max(math.sqrt(s), 1e-9)
        for c in range(3):
            dist_true[i, c] = tension[i] * ((hook[i, c] - tow[i, c]) / n) + force[i, c]
        x = min(tension[i] / tension_scale, 1.0)
        if broken[i]:
            rgba[i, 0], rgba[i, 1], rgba[i, 2], rgba[i, 3] = 1.0, 0.0, 0.0, 0.3
        elif not taut[i]:
            rgba[i, 0], rgba[i, 1], rgba[i, 2], rgba[i, 3] = 0.6, 0.6, 0.6, 0.6
        else:
            rgba[i, 0], rgba[i, 1], rgba[i, 2], rgba[i, 3] = x, 0.2, 1.0 - x, 1.0


_WARM = False


def warm_up() -> None:
    """Load (or compile, the first time) the kernel now, so that a run's first tick does not pay for it."""
    global _WARM
    if not _WARM:
        edges = np.array([[0, 1], [0, 4]], dtype=np.int64)
        tick_figures(
            np.zeros((4, 3)), np.ones(3), edges, np.ones(2), np.ones(4), 0.1, np.ones((4, 3)), np.ones(3),
            np.zeros(4, dtype=np.bool_),
        )  # fmt: skip
        one = np.zeros(1, dtype=np.int64)
        sphere_gaps(np.zeros((1, 3)), one, one, np.ones(1), np.empty((1, 1)))
        four = np.zeros(4, dtype=np.int64)
        m4 = np.zeros((4, 3))
        log_frame(
            np.zeros((1, 3)), np.zeros((1, 4)), np.zeros((1, 9)), np.zeros((1, 3)), np.ones(1), one, four,
            four, four, four, m4, np.ones(3), edges, np.ones(4), m4, np.zeros(4, dtype=np.bool_), 0.1, 5.0,
            np.empty((1, 3)), np.empty((1, 4)), np.empty(4), np.empty(2), np.empty(4),
            np.empty(4, dtype=np.bool_), np.empty((4, 3)), np.empty((4, 3)), np.empty((4, 3)),
            np.empty((4, 4)),
        )  # fmt: skip
        _WARM = True
