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

from uuvtransport.kernels.exact import dot3, pow_rt
from uuvtransport.kernels.geometry import gamma

__all__ = [
    "WidthSearch",
    "free_width_kernel",
    "ScalerConsts",
    "ScaleBuffers",
    "SCALER_STATE",
    "clip",
    "framework_at",
    "free_half_width",
    "scaler_update",
    "scale_state",
    "warm_up",
]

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


# The scaler's running state (`guidance.formation.FormationScaler`), one float64 vector
S_S, S_SDOT, S_HEAD, S_W, S_TARGET, S_MEASURED, S_GEO_S = 0, 1, 2, 5, 6, 7, 8
SCALER_STATE = 9


class ScalerConsts(NamedTuple):
    """The formation scaler's settings and the formation's geometry (`guidance.formation`).

    Attributes:
        margin, s_min, max_rate, max_accel, gain, r1, t_shrink: the scaler's (FormationScaler's docs).
        look_i: (L,) 0, 1, ..., L − 1 as floats, the lookahead's sample indices.
        xy_lines, xy_dirs: (2, 3), (4, 3) the rays for vertical travel.
        has_obstacles: False: the free width is infinite (nothing is searched).
        side: the square's side at scale 1, m; length_sq: the cable length squared (as Python's `L**2`),
            m²; hook: the hook half spacing h, m; sqrt2: √2.
        exponent: (1,) [2.0], read at run time for C's pow (`exact.pow_rt`: Python's `x ** 2`).
        corners: (4, 2) the unit square's corners (±1, ±1).
    """

    margin: float
    s_min: float
    max_rate: float
    max_accel: float
    gain: float
    r1: float
    t_shrink: float
    look_i: np.ndarray
    xy_lines: np.ndarray
    xy_dirs: np.ndarray
    has_obstacles: bool
    side: float
    length_sq: float
    hook: float
    sqrt2: float
    exponent: np.ndarray
    corners: np.ndarray


class ScaleBuffers(NamedTuple):
    """The desired framework at the current scale: what `scaler_update` writes (and its cache)."""

    d: np.ndarray  # (9,) edge lengths, m
    d_dot: np.ndarray  # (9,) their rates, m/s
    shape: np.ndarray  # (5, 3) nodes relative to the payload node, m
    geo_d: np.ndarray  # (9,) lengths at state[S_GEO_S] (the cache)
    geo_dd: np.ndarray  # (9,) ∂d/∂s there
    geo_shape: np.ndarray  # (5, 3) the shape there


@njit(cache=True)
def _pymin(a: float, b: float) -> float:
    """Python's min(a, b): the first unless the second is smaller (so min(nan, x) is nan)."""
    return b if b < a else a


@njit(cache=True)
def _pymax(a: float, b: float) -> float:
    """Python's max(a, b)."""
    return b if b > a else a


@njit(cache=True)
def clip(x: float, lo: float, hi: float) -> float:
    """`guidance.formation._clip`: min(max(x, lo), hi) with Python's min and max; NaN stays NaN."""
    return _pymin(_pymax(x, lo), hi) if x == x else x


@njit(cache=True)
def framework_at(cs: ScalerConsts, s: float, d: np.ndarray, dd: np.ndarray, shape: np.ndarray) -> None:
    """`FormationGeometry.lengths(s)`, `dlengths_ds(s)` and `shape(s)` into d, dd (9,) and shape (5, 3),
    in the Python methods' order of operations (the squares as C's pow, as Python's `**`)."""
    a = 0.5 * s * cs.side
    h = cs.hook
    dvp = math.sqrt(cs.length_sq + 2.0 * a * h - h * h)
    sd = s * cs.side
    for k in range(4):
        d[k] = sd
    d[4] = sd * cs.sqrt2
    for k in range(5, 9):
        d[k] = dvp
    dvp_ds = h * cs.side / (2.0 * d[5])
    sd = cs.side
    for k in range(4):
        dd[k] = sd
    dd[4] = sd * cs.sqrt2
    for k in range(5, 9):
        dd[k] = dvp_ds
    two = cs.exponent[0]
    height = math.sqrt(cs.length_sq - pow_rt(a - h, two) - pow_rt(a, two))
    for i in range(5):
        for c in range(3):
            shape[i, c] = 0.0
    for i in range(4):
        shape[i, 0] = a * cs.corners[i, 0]
        shape[i, 1] = a * cs.corners[i, 1]
        shape[i, 2] = height


@njit(cache=True, error_model="numpy")
def free_half_width(
    state: np.ndarray, cs: ScalerConsts, ws: WidthSearch, c: np.ndarray, p_v: np.ndarray, v_v: np.ndarray
) -> float:
    """`FormationScaler.free_half_width`: the smallest lateral free distance ahead of waypoint p_v (3,) m
    moving at v_v (3,) m/s, m (inf: no obstacle), obstacles at c (K, 3) m; updates the heading kept in
    state (the last direction of travel faster than 1e-6 m/s)."""
    if not cs.has_obstacles:
        return math.inf
    sp = math.sqrt(dot3(v_v, v_v))
    hd = state[S_HEAD : S_HEAD + 3]
    if sp > 1e-6:
        for i in range(3):
            hd[i] = v_v[i] / sp
    lat = np.empty(3)
    lat[0], lat[1], lat[2] = -hd[1], hd[0], 0.0
    ln = math.sqrt(dot3(lat, lat))
    if ln > 1e-3:
        lines = np.empty((1, 3))
        dirs = np.empty((2, 3))
        for i in range(3):
            lines[0, i] = lat[i] / ln
            dirs[0, i] = lines[0, i]
            dirs[1, i] = -lines[0, i]
    else:
        lines, dirs = cs.xy_lines, cs.xy_dirs
    r1 = cs.r1
    ahead = sp * cs.t_shrink + r1
    n_l = cs.look_i.shape[0]
    ell = np.empty(n_l)
    if n_l > 1:
        step = (ahead - -r1) / (n_l - 1)
        for i in range(n_l):
            ell[i] = cs.look_i[i] * step + -r1
        ell[n_l - 1] = ahead
    else:
        for i in range(n_l):
            ell[i] = -r1
    q = np.empty((n_l, 3))
    for i in range(n_l):
        for k in range(3):
            q[i, k] = p_v[k] + ell[i] * hd[k]
    return free_width_kernel(q, ell, c, lines, dirs, ws)


@njit(cache=True, error_model="numpy")
def scaler_update(
    state: np.ndarray,
    cs: ScalerConsts,
    ws: WidthSearch,
    c: np.ndarray,
    p_v: np.ndarray,
    v_v: np.ndarray,
    dt: float,
    measure: bool,
    out: ScaleBuffers,
) -> None:
    """`FormationScaler.update`: the target from the free width ahead (re-measured when `measure`, or
    never yet), the rate- and acceleration-limited filter on s over dt s, and the framework at the new s
    (out.d, d_dot, shape; cached while s is unchanged). state: SCALER_STATE floats (S_* above)."""
    if measure or state[S_MEASURED] == 0.0:
        state[S_MEASURED] = 1.0
        w = free_half_width(state, cs, ws, c, p_v, v_v)
        state[S_W] = w
        state[S_TARGET] = 1.0 if not math.isfinite(w) else clip((w - cs.margin) / cs.r1, cs.s_min, 1.0)
    target = state[S_TARGET]
    s, s_dot = state[S_S], state[S_SDOT]
    sd_des = clip(cs.gain * (target - s), -cs.max_rate, cs.max_rate)
    sd = s_dot + clip(sd_des - s_dot, -cs.max_accel * dt, cs.max_accel * dt)
    s_new = clip(s + sd * dt, cs.s_min, 1.0)
    state[S_SDOT] = (s_new - s) / dt if dt > 0 else 0.0
    state[S_S] = s_new
    scale_state(state, cs, out)


@njit(cache=True)
def scale_state(state: np.ndarray, cs: ScalerConsts, out: ScaleBuffers) -> None:
    """`FormationScaler.state`: out.d, d_dot = (∂d/∂s)·ṡ and shape at the current s (the framework is
    recomputed only when s has changed since the last call)."""
    s = state[S_S]
    if s != state[S_GEO_S]:
        framework_at(cs, s, out.geo_d, out.geo_dd, out.geo_shape)
        state[S_GEO_S] = s
    s_dot = state[S_SDOT]
    for k in range(out.d.shape[0]):
        out.d[k] = out.geo_d[k]
        out.d_dot[k] = out.geo_dd[k] * s_dot
    for i in range(out.shape.shape[0]):
        for c in range(3):
            out.shape[i, c] = out.geo_shape[i, c]
