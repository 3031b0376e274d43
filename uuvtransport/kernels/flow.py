"""Compiled (numba) kernels for the planner's hot path: `planner.IFFPlanner._flow_xyz` (eq. 12-24, 26-27)
and the guarded waypoint step around it (eq. 25).

Plain numpy semantics, no MuJoCo: the same numbers as the vectorised `_flow_xyz` (which stays the
reference, tested to 1e-9), as one loop over the obstacles instead of ~60 numpy calls. IEEE
semantics as numpy's under `errstate(all="ignore")` (`error_model="numpy"`): overflow gives inf,
0/0 gives NaN, and the floors below catch them exactly where the numpy code's do.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["flow_kernel", "step_kernel", "warm_up"]

_TINY = 1e-300


@njit(cache=True, error_model="numpy")
def flow_kernel(
    p: np.ndarray,
    c: np.ndarray,
    v_k: np.ndarray,
    moving: bool,
    inv_size: np.ndarray,
    w: np.ndarray,
    eq: np.ndarray,
    inv_rs0_t: np.ndarray,
    neg_inv_lam: np.ndarray,
    goal: np.ndarray,
    floor: float,
    tiny: float,
    dg: float,
    u_sink: np.ndarray,
    ubar: np.ndarray,
    ds: np.ndarray,
    grad: np.ndarray,
    gnf: np.ndarray,
    ar: np.ndarray,
) -> None:
    """ū into ubar (3,) for the sink u_sink (3,) at p (3,), with K ≥ 1 obstacles centred at c (K, 3)
    (velocities v_k (K, 3) used when `moving`), and the step's per-obstacle terms into ds (K,),
    grad (K, 3), gnf (K,), ar (K, 3). Field arrays as `ObstacleField` holds them: inv_size, w = 2e (K, 3),
    eq (K,) equal exponents, inv_rs0_t (K, 2), neg_inv_lam (K,)."""
    K = c.shape[0]
    g1 = np.empty(K)
    nlg = np.empty(K)
    inv0 = np.empty(K)
    inv1 = np.empty(K)
    sc0 = np.empty(K)
    sc1 = np.empty(K)
    deg = np.zeros(K, dtype=np.bool_)
    fb = np.zeros((K, 3))
    lar = np.empty(3)
    b1 = np.empty(3)
    for k in range(K):
        gam = 0.0
        s2 = 0.0
        relsq = 0.0
        gradsq = 0.0
        tsq = 0.0
        for i in range(3):
            rel = p[i] - c[k, i]
            r = rel * inv_size[k, i]
            a = abs(r)
            ar[k, i] = a
            la = math.log(max(a, tiny))
            lar[i] = la
            b0 = math.exp((w[k, i] - 1.0) * la)  # |r_i|^(2e_i - 1)
            b1[i] = math.exp(w[k, i] * la)  # |r_i|^(2e_i)
            sg = 1.0 if r > 0.0 else (-1.0 if r < 0.0 else 0.0)
            gi = w[k, i] * inv_size[k, i] * b0 * sg  # ∇Γ (eq. 20)
            grad[k, i] = gi
            gam += b1[i]
            s2 += w[k, i] * b1[i]
            relsq += rel * rel
            gradsq += gi * gi
            if i < 2:
                tsq += gi * gi
        fl0 = max(gam, 1e-300)
        fl1 = max(s2, 1e-300)
        nl = -math.log(fl0)
        nlg[k] = nl
        # centre-ray distance: one Newton step from 0 (exact for equal exponents), one more otherwise
        uu = nl * gam / fl1
        if not eq[k]:
            e0 = 0.0
            e1 = 0.0
            for i in range(3):
                ez = math.exp(min(w[k, i] * (uu + lar[i]), 700.0))
                e0 += ez
                e1 += w[k, i] * ez
            uu = uu - math.log(e0) * e0 / e1
        d_s = math.sqrt(relsq) * (1.0 - math.exp(uu))
        ds[k] = d_s
        sqg = math.sqrt(gradsq)
        sqt = math.sqrt(tsq)
        gn = max(sqg, 1e-300)
        gnf[k] = gn
        sc0[k] = -1.0 / gn
        sc1[k] = 1.0 / max(sqt, 1e-300)
        if sqt / gn < 1e-9:
            # vertical normal: the horizontal direction from the centre towards the goal, orthogonal to n
            deg[k] = True
            fx, fy = goal[0] - c[k, 0], goal[1] - c[k, 1]
            if math.sqrt(fx * fx + fy * fy) < 1e-9:
                fx, fy = 1.0, 0.0
            nx, ny, nz = grad[k, 0] / gn, grad[k, 1] / gn, grad[k, 2] / gn
            dot = fx * nx + fy * ny
            fb[k, 0], fb[k, 1], fb[k, 2] = fx - dot * nx, fy - dot * ny, -dot * nz
            nf = math.sqrt(fb[k, 0] ** 2 + fb[k, 1] ** 2 + fb[k, 2] ** 2)
            sc1[k] = 1.0 / max(nf, 1e-300)
        # eq. 22-23 with the floor, guarded powers |Γ|^(-1/ρ), |Γ|^(-1/σ)
        x = math.exp(1.0 - 1.0 / max(dg * d_s, 1e-300))
        fac = max(x, floor)
        inv0[k] = math.exp(min(nl / fac * inv_rs0_t[k, 0], 0.0))
        inv1[k] = math.exp(min(nl / fac * inv_rs0_t[k, 1], 0.0))
        g1[k] = gam - 1.0
    # eq. 18 weights
    wt = np.empty(K)
    if K == 1:
        wt[0] = 1.0
    else:
        tot = 0.0
        for k in range(K):
            gk = max(g1[k], 1e-12)
            pr = 1.0
            for j in range(K):
                gj = max(g1[j], 1e-12)
                pr *= gj / (gj + gk)
            wt[k] = pr
            tot += pr
        for k in range(K):
            wt[k] /= tot
    ux, uy, uz = u_sink[0], u_sink[1], u_sink[2]
    ox = oy = oz = 0.0
    if moving:
        # eq. 27: the obstacles' velocity, felt more as Γ → 1
        for k in range(K):
            a = math.exp(max(g1[k], 0.0) * neg_inv_lam[k]) * wt[k]
            ox += a * v_k[k, 0]
            oy += a * v_k[k, 1]
            oz += a * v_k[k, 2]
        ux, uy, uz = ux - ox, uy - oy, uz - oz
    # eq. 19 on ur = u - v_obs summed with eq. 24's weights
    nx = ny = nz = tx = ty = 0.0
    ex = ey = ez = 0.0
    for k in range(K):
        bk = (grad[k, 0] * ux + grad[k, 1] * uy + grad[k, 2] * uz) * wt[k] / gnf[k]
        cn = inv0[k] * sc0[k] * bk
        ct = inv1[k] * sc1[k] * bk
        nx += cn * grad[k, 0]
        ny += cn * grad[k, 1]
        nz += cn * grad[k, 2]
        if deg[k]:
            ex += ct * fb[k, 0]
            ey += ct * fb[k, 1]
            ez += ct * fb[k, 2]
        else:
            tx += ct * grad[k, 0]
            ty += ct * grad[k, 1]
    ubar[0] = ux + nx + ty + ex
    ubar[1] = uy + ny - tx + ey
    ubar[2] = uz + nz + ez
    if moving:
        ubar[0] += ox
        ubar[1] += oy
        ubar[2] += oz


@njit(cache=True, error_model="numpy")
def step_kernel(
    p: np.ndarray,
    c: np.ndarray,
    v_k: np.ndarray,
    moving: bool,
    inv_size: np.ndarray,
    w: np.ndarray,
    eq: np.ndarray,
    inv_rs0_t: np.ndarray,
    neg_inv_lam: np.ndarray,
    goal: np.ndarray,
    floor: float,
    tiny: float,
    goal_tol: float,
    speed: float,
    arrival_radius: float,
    wf: float,
    shell: float,
    dt: float,
    thr: np.ndarray,
    min_size: np.ndarray,
    speed_bound: np.ndarray,
    p_next: np.ndarray,
) -> int:
    """One guarded waypoint step (eq. 25) as `planner.IFFPlanner.step` takes it with K ≥ 1 obstacles:
    the sink, `flow_kernel`, the wait factor wf, guard (1), landing on the goal and guard (2)'s test.

    Writes p_next (3,) and returns 0 (done), 1 (at the goal: stay) or 2 (p_next may end inside an
    obstacle: the caller projects it out). The same operations in the same order as the Python step.
    """
    K = c.shape[0]
    dx, dy, dz = p[0] - goal[0], p[1] - goal[1], p[2] - goal[2]
    dg = math.sqrt(dx * dx + dy * dy + dz * dz)
    if dg <= goal_tol:
        return 1
    u = np.zeros(3)
    if dg > 0.0:
        sp = speed
        if arrival_radius > 0.0:
            sp *= min(1.0, dg / arrival_radius)
        u[0], u[1], u[2] = -sp * dx / dg, -sp * dy / dg, -sp * dz / dg
    ubar = np.empty(3)
    ds, gnf = np.empty(K), np.empty(K)
    grad, ar = np.empty((K, 3)), np.empty((K, 3))
    flow_kernel(p, c, v_k, moving, inv_size, w, eq, inv_rs0_t, neg_inv_lam, goal, floor, tiny, dg, u,
                ubar, ds, grad, gnf, ar)  # fmt: skip
    vx, vy, vz = ubar[0] * wf, ubar[1] * wf, ubar[2] * wf
    # guard (1): inside the shell, the inward normal component (relative to the obstacle's own
    # velocity) scaled by ds / shell, so that it vanishes at the surface
    for k in range(K):
        if ds[k] < shell:
            gk = gnf[k]
            nx, ny, nz = grad[k, 0] / gk, grad[k, 1] / gk, grad[k, 2] / gk
            if moving:
                vn = nx * (vx - v_k[k, 0]) + ny * (vy - v_k[k, 1]) + nz * (vz - v_k[k, 2])
            else:
                vn = nx * vx + ny * vy + nz * vz
            if vn < 0.0:
                keep = max(0.0, ds[k]) / shell
                sk = (1.0 - keep) * vn
                vx, vy, vz = vx - sk * nx, vy - sk * ny, vz - sk * nz
    sp = math.sqrt(vx * vx + vy * vy + vz * vz) * dt
    if sp > dg and sp > 0.0:
        r = dg / sp
        vx, vy, vz = vx * r, vy * r, vz * r
        sp = dg
    p_next[0], p_next[1], p_next[2] = p[0] + vx * dt, p[1] + vy * dt, p[2] + vz * dt
    # guard (2)'s no-op test (see `IFFPlanner.step`)
    least = math.inf
    for k in range(K):
        a = max(ar[k, 0], ar[k, 1], ar[k, 2])
        least = min(least, (a - thr[k]) * min_size[k] - speed_bound[k] * dt)
    return 0 if least > sp + 1e-6 else 2


_WARM = False


def warm_up() -> None:
    """Load (or compile, the first time on a machine) the kernel now, on one dummy obstacle, so that a
    run's first control tick does not pay for it."""
    global _WARM
    if _WARM:
        return
    one = np.ones((1, 3))
    out = (np.empty(3), np.empty(1), np.empty((1, 3)), np.empty(1), np.empty((1, 3)))
    flow_kernel(
        np.full(3, 3.0),
        np.zeros((1, 3)),
        np.zeros((1, 3)),
        False,
        one,
        2.0 * one,
        np.ones(1, dtype=np.bool_),
        np.ones((1, 2)),
        -np.ones(1),
        np.full(3, 9.0),
        0.01,
        1e-150,
        10.0,
        -one[0],
        *out,
    )
    step_kernel(
        np.full(3, 3.0), np.zeros((1, 3)), np.zeros((1, 3)), False, one, 2.0 * one,
        np.ones(1, dtype=np.bool_), np.ones((1, 2)), -np.ones(1), np.full(3, 9.0), 0.01, 1e-150, 0.5, 0.5,
        1.0, 1.0, 0.05, 0.05,
        np.ones(1), np.ones(1), np.zeros(1), np.empty(3),
    )  # fmt: skip
    _WARM = True
