"""Compiled (numba) kernel of the formation scaler's free width ahead (`guidance.formation.FormationScaler`,
method.md §6): the one production implementation; the readable oracle is
`uuvtransport.reference.guidance.free_half_width`, and tests hold the two to the same widths.

Plain arrays in, one float out, no MuJoCo: loops that stop at each ray's first blocked sample, with
Γ (eq. 12-13) from `geometry`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from uuvtransport.kernels.geometry import gamma

__all__ = ["WidthSearch", "free_width_kernel", "warm_up"]

_TINY = 1e-300  # floor of |r_i| before its log


class WidthSearch(NamedTuple):
    """The scaler's fixed search data for K obstacles and M samples per ray.

    Attributes:
        reach: (K,) each obstacle's bounding radius |(a, b, c)| plus the width cap, m.
        box: (K, 3) half-sizes with a rounding margin, m (Γ > 1 outside this box).
        ray_t: (M,) sample distances along a ray, m.
        free_of: (M + 1,) the free distance for each index of the first blocked sample (M: none, the cap), m.
        inv_size: (K, 3) 1 / semi-axes, 1/m.
        w: (K, 3) 2e, twice the exponents of eq. 12.
    """

    reach: np.ndarray
    box: np.ndarray
    ray_t: np.ndarray
    free_of: np.ndarray
    inv_size: np.ndarray
    w: np.ndarray


@njit(cache=True, error_model="numpy")
def free_width_kernel(
    q: np.ndarray, ell: np.ndarray, c: np.ndarray, lines: np.ndarray, dirs: np.ndarray, ws: WidthSearch
) -> float:
    """The smallest free lateral distance over the lookahead points, m (inf: no obstacle in reach).

    Args:
        q: (L, 3) lookahead points, m, at signed distances ell (L,) m along the heading.
        c: (K, 3) obstacle centres, m.
        lines: (P, 3) horizontal lines the rays run along; dirs: (D, 3) the rays' directions.
        ws: the fixed search data.

    Only obstacles whose bounding sphere comes within ray reach of the lookahead segment, and whose
    box can meet a point's horizontal ray segments (separating axes), are evaluated. A point inside an
    obstacle is not on the path: ahead of the waypoint the lookahead stops there.
    """
    reach, box, ray_t, free_of, inv_size, w = ws.reach, ws.box, ws.ray_t, ws.free_of, ws.inv_size, ws.w
    n_l, n_k, n_d, n_m = q.shape[0], c.shape[0], dirs.shape[0], ray_t.shape[0]
    # obstacles whose bounding sphere comes within ray reach of the lookahead segment
    seg = q[n_l - 1] - q[0]
    ss = seg[0] * seg[0] + seg[1] * seg[1] + seg[2] * seg[2]
    cand = np.empty(n_k, dtype=np.int64)
    n_c = 0
    for k in range(n_k):
        tau = 0.0
        if ss > 0:
            tau = (
                (c[k, 0] - q[0, 0]) * seg[0] + (c[k, 1] - q[0, 1]) * seg[1] + (c[k, 2] - q[0, 2]) * seg[2]
            ) / ss
            tau = min(max(tau, 0.0), 1.0)
        e0 = c[k, 0] - (q[0, 0] + tau * seg[0])
        e1 = c[k, 1] - (q[0, 1] + tau * seg[1])
        e2 = c[k, 2] - (q[0, 2] + tau * seg[2])
        if math.sqrt(e0 * e0 + e1 * e1 + e2 * e2) <= reach[k]:
            cand[n_c] = k
            n_c += 1
    if n_c == 0:
        return math.inf
    rt_last = ray_t[n_m - 1]
    axes = np.empty((4, 2))
    first = np.empty(n_d, dtype=np.int64)
    best = math.inf
    for li in range(n_l):
        qx, qy, qz = q[li, 0], q[li, 1], q[li, 2]
        hit = False
        first[:] = n_m
        for ci in range(n_c):
            k = cand[ci]
            dx, dy = qx - c[k, 0], qy - c[k, 1]
            if not abs(qz - c[k, 2]) <= box[k, 2]:
                continue
            # can the box meet the horizontal segment q_l + σ·line, |σ| ≤ ray_t[-1]? (separating axes)
            meets = False
            for p in range(lines.shape[0]):
                ux, uy = lines[p, 0], lines[p, 1]
                axes[0, 0], axes[0, 1] = -uy, ux
                axes[1, 0], axes[1, 1] = ux, uy
                axes[2, 0], axes[2, 1] = 1.0, 0.0
                axes[3, 0], axes[3, 1] = 0.0, 1.0
                ok = True
                for a in range(4):
                    a0, a1 = axes[a, 0], axes[a, 1]
                    r = abs(a0) * box[k, 0] + abs(a1) * box[k, 1] + rt_last * abs(a0 * ux + a1 * uy)
                    if not abs(dx * a0 + dy * a1) <= r:
                        ok = False
                        break
                if ok:
                    meets = True
                    break
            if not meets:
                continue
            if not hit and gamma(qx, qy, qz, c[k], inv_size[k], w[k], _TINY) <= 1.0:
                hit = True
            for d in range(n_d):
                for m in range(first[d]):  # only a sample before the first blocked one so far can matter
                    t = ray_t[m]
                    x, y, z = qx + dirs[d, 0] * t, qy + dirs[d, 1] * t, qz + dirs[d, 2] * t
                    if gamma(x, y, z, c[k], inv_size[k], w[k], _TINY) <= 1.0:
                        first[d] = m
                        break
        # points inside an obstacle are not on the path: ahead of the waypoint stop at the first one
        if hit:
            if ell[li] > 0.0:
                break
            continue
        wd = math.inf
        for d in range(n_d):
            wd = min(wd, free_of[first[d]])
        if wd < best:
            best = wd
    return best


_WARM = False


def warm_up() -> None:
    """Load (or compile, the first time) this module's kernel now, so that a run's first tick does not pay."""
    global _WARM
    if not _WARM:
        one = np.ones((1, 3))
        q = np.zeros((2, 3))
        q[1, 0] = 1.0
        dirs = np.array([[0.0, 1.0, 0.0], [0.0, -1.0, 0.0]])
        ws = WidthSearch(
            np.full(1, 5.0), one, np.array([0.1, 0.2]), np.array([0.0, 0.1, 0.2]), one, 2.0 * one
        )
        free_width_kernel(q, np.array([-1.0, 1.0]), one, dirs[:1], dirs, ws)
        _WARM = True
