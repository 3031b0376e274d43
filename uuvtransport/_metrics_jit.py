"""Compiled (numba) kernel for the sim loop's per-tick figures (`sim._update_metrics`): arrays in, floats out.

It knows nothing of MuJoCo or MCAP. `sim._update_metrics` keeps the numpy expressions it replaces as
the reference (`compiled=False`), and tests hold the two to the same numbers.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["tick_figures", "sphere_gaps", "warm_up"]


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
        i, j = edges[k, 0], edges[k, 1]
        s = 0.0
        for c in range(3):
            a = payload[c] if i == nv else hand[i, c]
            b = payload[c] if j == nv else hand[j, c]
            s += (a - b) * (a - b)
        e = math.sqrt(s) - d[k]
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
        _WARM = True
