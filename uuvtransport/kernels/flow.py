"""Compiled (numba) kernels of the IFF planner's hot path (method.md §5): the modulated flow ū
(eq. 14-24, moving obstacles eq. 26-27) and the guarded waypoint step around it (eq. 25).

The one production implementation of these equations; `guidance.iff.IFFPlanner` packs its obstacle
field and parameters into the tuples below once and calls these. The readable oracle is
`uuvtransport.reference.guidance`, and tests hold these kernels to it. Γ, ∇Γ and the centre-ray
distance come from `geometry`. IEEE semantics as numpy's under `errstate(all="ignore")`
(`error_model="numpy"`): overflow gives inf, 0/0 gives NaN, and the floors below catch them.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from uuvtransport.kernels.geometry import (
    field_gamma,
    field_surface_distance,
    gamma,
    gamma_grad,
    ray_log_lambda,
)

__all__ = [
    "ObstacleArrays",
    "PlannerParams",
    "FlowTerms",
    "flow_kernel",
    "step_kernel",
    "project_out_kernel",
    "wait_factor",
    "waypoint_step",
    "warm_up",
]


class ObstacleArrays(NamedTuple):
    """K obstacles' fixed data, as the kernels read it (`guidance.iff.ObstacleField.arrays` makes it).

    Attributes:
        inv_size: (K, 3) 1 / semi-axes, 1/m.
        w: (K, 3) 2e, twice the exponents of eq. 12.
        eq: (K,) bool, all three exponents equal (the centre-ray Newton step is then exact).
        inv_rs0: (K, 2) 1 / ρ0 and 1 / σ0 (eq. 22-23).
        neg_inv_lam: (K,) -1 / λ of eq. 27.
        thr: (K,) |r_i| beyond which Γ ≥ 1 + 1e-7 (guard 2's no-op test).
        min_size: (K,) the smallest semi-axis, m.
        speed_bound: (K,) a bound on each centre's speed, m/s (inf: unknown).
        moving: any obstacle moves (eq. 26-27 apply).
    """

    inv_size: np.ndarray
    w: np.ndarray
    eq: np.ndarray
    inv_rs0: np.ndarray
    neg_inv_lam: np.ndarray
    thr: np.ndarray
    min_size: np.ndarray
    speed_bound: np.ndarray
    moving: bool


class PlannerParams(NamedTuple):
    """The planner's settings (`guidance.iff.IFFPlanner` documents them).

    Attributes:
        goal: (3,) p_g, m.
        speed: C0 of eq. 14, m/s.
        arrival_radius: the sink slows linearly inside it, m (0: off).
        goal_tol: the waypoint stops this close to the goal, m.
        floor: ρ, σ ≥ floor · ρ0, σ0 (eq. 22-23).
        shell: the step guard's shell, m.
        tiny: floor of |r_i| before its log.
    """

    goal: np.ndarray
    speed: float
    arrival_radius: float
    goal_tol: float
    floor: float
    shell: float
    tiny: float


class FlowTerms(NamedTuple):
    """`flow_kernel`'s outputs, written in place (K obstacles).

    Attributes:
        ubar: (3,) the modulated flow ū, m/s.
        ds: (K,) centre-ray surface distances, m.
        grad: (K, 3) ∇Γ, 1/m.
        gnf: (K,) |∇Γ| floored at 1e-300, 1/m.
        ar: (K, 3) |r_i| = |p - c|_i / size_i.
    """

    ubar: np.ndarray
    ds: np.ndarray
    grad: np.ndarray
    gnf: np.ndarray
    ar: np.ndarray


def flow_terms(k: int) -> FlowTerms:
    """Empty `FlowTerms` for k obstacles."""
    return FlowTerms(np.empty(3), np.empty(k), np.empty((k, 3)), np.empty(k), np.empty((k, 3)))


@njit(cache=True, error_model="numpy")
def flow_kernel(
    p: np.ndarray,
    c: np.ndarray,
    v_k: np.ndarray,
    f: ObstacleArrays,
    pp: PlannerParams,
    dg: float,
    u_sink: np.ndarray,
    out: FlowTerms,
) -> None:
    """ū into out.ubar (3,) for the sink u_sink (3,) m/s at p (3,) m, dg = |p - p_g| m, with K obstacles
    centred at c (K, 3) m moving at v_k (K, 3) m/s (read when f.moving), and the step's per-obstacle
    terms into `out`.

    Eq. 19 with eq. 20-23 per obstacle, eq. 18 weights, eq. 24 sum, eq. 26-27 for moving obstacles.
    Decisions (guidance/iff.py's docstring): ρ, σ floored at pp.floor · ρ0, σ0; the powers
    |Γ|^(-1/ρ) as exp(min(-log Γ / ρ, 0)) (1 inside); a vertical ∇Γ (t = 0 in eq. 21) takes the
    horizontal direction from the centre towards the goal (+x on the axis), made orthogonal to n.
    eq. 21's tangent (∂Γ/∂y, -∂Γ/∂x, 0) is linear in ∇Γ, so Σ_k c_k t_k is summed as a rotation.
    """
    K = c.shape[0]
    ds, grad, gnf, ar, ubar = out.ds, out.grad, out.gnf, out.ar, out.ubar
    g1 = np.empty(K)
    nlg = np.empty(K)
    inv0 = np.empty(K)
    inv1 = np.empty(K)
    sc0 = np.empty(K)
    sc1 = np.empty(K)
    deg = np.zeros(K, dtype=np.bool_)
    fb = np.zeros((K, 3))
    lar = np.empty(3)
    goal = pp.goal
    for k in range(K):
        wk = f.w[k]
        gam, s2, relsq = gamma_grad(p, c[k], f.inv_size[k], wk, pp.tiny, ar[k], lar, grad[k])
        nl = -math.log(max(gam, 1e-300))
        nlg[k] = nl
        # centre-ray distance: one Newton step (exact for equal exponents), one more otherwise
        d_s = math.sqrt(relsq) * (1.0 - math.exp(ray_log_lambda(gam, s2, lar, wk, 1 if f.eq[k] else 2)))
        ds[k] = d_s
        gx, gy, gz = grad[k, 0], grad[k, 1], grad[k, 2]
        tsq = gx * gx + gy * gy
        sqg = math.sqrt(tsq + gz * gz)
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
            nx, ny, nz = gx / gn, gy / gn, gz / gn
            dot = fx * nx + fy * ny
            fb[k, 0], fb[k, 1], fb[k, 2] = fx - dot * nx, fy - dot * ny, -dot * nz
            nf = math.sqrt(fb[k, 0] ** 2 + fb[k, 1] ** 2 + fb[k, 2] ** 2)
            sc1[k] = 1.0 / max(nf, 1e-300)
        # eq. 22-23 with the floor, guarded powers |Γ|^(-1/ρ), |Γ|^(-1/σ)
        x = math.exp(1.0 - 1.0 / max(dg * d_s, 1e-300))
        fac = max(x, pp.floor)
        inv0[k] = math.exp(min(nl / fac * f.inv_rs0[k, 0], 0.0))
        inv1[k] = math.exp(min(nl / fac * f.inv_rs0[k, 1], 0.0))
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
    if f.moving:
        # eq. 27: the obstacles' velocity, felt more as Γ → 1
        for k in range(K):
            a = math.exp(max(g1[k], 0.0) * f.neg_inv_lam[k]) * wt[k]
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
    if f.moving:
        ubar[0] += ox
        ubar[1] += oy
        ubar[2] += oz


@njit(cache=True, error_model="numpy")
def step_kernel(
    p: np.ndarray,
    c: np.ndarray,
    v_k: np.ndarray,
    f: ObstacleArrays,
    pp: PlannerParams,
    wf: float,
    dt: float,
    p_next: np.ndarray,
) -> int:
    """One guarded waypoint step (eq. 25) from p (3,) m over dt s, obstacles at c, v_k (K, 3) as
    `flow_kernel`: the sink (eq. 14, slowed inside pp.arrival_radius), `flow_kernel`, the wait factor wf,
    guard (1), landing on the goal and guard (2)'s no-op test.

    Guard (1): inside the shell pp.shell, the flow's inward normal component (relative to the obstacle's
    own velocity) is scaled by ds / shell, so it vanishes at the surface. Guard (2) (`project_out_kernel`,
    run by the caller at t + dt) is skipped where it provably is a no-op: obstacle k's Γ = 1 surface
    lies within |x_i - c_i| < size_i, and Γ ≥ 1 + 1e-7 beyond f.thr in r units; if for every obstacle
    some axis clears thr · size_i by the step's length, how far the centre can move in dt and 1e-6 m,
    p_next is outside every obstacle at t + dt.

    Writes p_next (3,) and returns 0 (done), 1 (at the goal: stay) or 2 (p_next may end inside an
    obstacle: the caller projects it out).
    """
    K = c.shape[0]
    goal = pp.goal
    dx, dy, dz = p[0] - goal[0], p[1] - goal[1], p[2] - goal[2]
    dg = math.sqrt(dx * dx + dy * dy + dz * dz)
    if dg <= pp.goal_tol:
        return 1
    u = np.zeros(3)
    if dg > 0.0:
        sp = pp.speed
        if pp.arrival_radius > 0.0:
            sp *= min(1.0, dg / pp.arrival_radius)
        u[0], u[1], u[2] = -sp * dx / dg, -sp * dy / dg, -sp * dz / dg
    out = FlowTerms(np.empty(3), np.empty(K), np.empty((K, 3)), np.empty(K), np.empty((K, 3)))
    flow_kernel(p, c, v_k, f, pp, dg, u, out)
    ds, grad, gnf, ar = out.ds, out.grad, out.gnf, out.ar
    vx, vy, vz = out.ubar[0] * wf, out.ubar[1] * wf, out.ubar[2] * wf
    shell = pp.shell
    for k in range(K):
        if ds[k] < shell:
            gk = gnf[k]
            nx, ny, nz = grad[k, 0] / gk, grad[k, 1] / gk, grad[k, 2] / gk
            if f.moving:
                vn = nx * (vx - v_k[k, 0]) + ny * (vy - v_k[k, 1]) + nz * (vz - v_k[k, 2])
            else:
                vn = nx * vx + ny * vy + nz * vz
            if vn < 0.0:
                keep = max(0.0, ds[k]) / shell
                sk = (1.0 - keep) * vn
                vx, vy, vz = vx - sk * nx, vy - sk * ny, vz - sk * nz
    # do not step past the goal: land on it
    sp = math.sqrt(vx * vx + vy * vy + vz * vz) * dt
    if sp > dg and sp > 0.0:
        r = dg / sp
        vx, vy, vz = vx * r, vy * r, vz * r
        sp = dg
    p_next[0], p_next[1], p_next[2] = p[0] + vx * dt, p[1] + vy * dt, p[2] + vz * dt
    least = math.inf
    for k in range(K):
        a = max(ar[k, 0], ar[k, 1], ar[k, 2])
        least = min(least, (a - f.thr[k]) * f.min_size[k] - f.speed_bound[k] * dt)
    return 0 if least > sp + 1e-6 else 2


@njit(cache=True, error_model="numpy")
def project_out_kernel(
    p: np.ndarray, c: np.ndarray, f: ObstacleArrays, tiny: float, p_out: np.ndarray
) -> bool:
    """Guard (2): move p (3,) m out of any obstacle (centres c (K, 3) m) it lies in, along the centre ray
    to just outside Γ = 1 (λ* (1 + 1e-6), plus 1e-9 m), the deepest first, at most 4 times.

    Writes p_out (3,) and returns True, or False where it cannot (at a centre, or overlapping obstacles
    that push it back in).
    """
    K = c.shape[0]
    q = p.copy()
    ar, lar, grad = np.empty(3), np.empty(3), np.empty(3)
    for _ in range(4):
        best = -1
        least = math.inf
        for k in range(K):
            g = gamma(q[0], q[1], q[2], c[k], f.inv_size[k], f.w[k], tiny)
            if g < 1.0 + 1e-9 and g < least:
                best, least = k, g
        if best < 0:
            p_out[:] = q
            return True
        ck = c[best]
        gam, s2, relsq = gamma_grad(q, ck, f.inv_size[best], f.w[best], tiny, ar, lar, grad)
        nr = math.sqrt(relsq)
        if nr <= 0.0:
            return False
        lam = math.exp(ray_log_lambda(gam, s2, lar, f.w[best], 12))
        for i in range(3):
            rel = q[i] - ck[i]
            q[i] = ck[i] + rel * lam * (1.0 + 1e-6) + 1e-9 * rel / nr
    return False


@njit(cache=True)
def wait_factor(lag_m: float, lag_ref_m: float) -> float:
    """The waypoint's progress factor 1 / (1 + (lag / lag_ref)²), in (0, 1]; 1 if lag_ref is inf or ≤ 0
    (the waiting law, `guidance.iff.wait_factor`)."""
    if not math.isfinite(lag_ref_m) or lag_ref_m <= 0.0:
        return 1.0
    q = lag_m / lag_ref_m
    return 1.0 / (1.0 + q * q)


@njit(cache=True, error_model="numpy")
def waypoint_step(
    p: np.ndarray,
    c: np.ndarray,
    v_k: np.ndarray,
    c_next: np.ndarray,
    f: ObstacleArrays,
    pp: PlannerParams,
    wf: float,
    dt: float,
    p_next: np.ndarray,
    v: np.ndarray,
) -> None:
    """The guarded waypoint step (eq. 25) with both guards: `step_kernel` from p (3,) m over dt s with
    the obstacles at c (K, 3) m moving at v_k (K, 3) m/s, then guard (2) `project_out_kernel` with the
    obstacles at t + dt (c_next) where it may act. Writes p_next (3,) m and v (3,) m/s = the
    displacement / dt; at the goal, or where guard (2) cannot get out, the waypoint stays (v = 0)."""
    code = step_kernel(p, c, v_k, f, pp, wf, dt, p_next)
    if code == 2:
        pn = np.empty(3)
        if project_out_kernel(p_next, c_next, f, pp.tiny, pn):
            p_next[:] = pn
        else:
            code = 1
    if code == 1:
        for i in range(3):
            p_next[i] = p[i]
            v[i] = 0.0
        return
    for i in range(3):
        v[i] = (p_next[i] - p[i]) / dt


def _example() -> tuple[np.ndarray, np.ndarray, ObstacleArrays, PlannerParams]:
    """One obstacle at the origin, a waypoint at (3, 3, 3) and a goal at (9, 9, 9): to compile with."""
    one = np.ones((1, 3))
    f = ObstacleArrays(one, 2.0 * one, np.ones(1, dtype=np.bool_), np.ones((1, 2)), -np.ones(1), np.ones(1),
                       np.ones(1), np.zeros(1), False)  # fmt: skip
    pp = PlannerParams(np.full(3, 9.0), 0.5, 0.0, 0.05, 0.01, 0.05, 1e-150)
    return np.full(3, 3.0), np.zeros((1, 3)), f, pp


_WARM = False


def warm_up() -> None:
    """Load (or compile, the first time on a machine) this module's kernels now, and the planner's
    whole-field Γ and distance (`geometry.field_gamma`, `field_surface_distance`), so that a run's first
    control tick does not pay for them."""
    global _WARM
    if _WARM:
        return
    p, c, f, pp = _example()
    flow_kernel(p, c, c, f, pp, 10.0, -np.ones(3), flow_terms(1))
    step_kernel(p, c, c, f, pp, 1.0, 0.05, np.empty(3))
    project_out_kernel(p, c, f, 1e-150, np.empty(3))
    waypoint_step(p, c, c, c, f, pp, 1.0, 0.05, np.empty(3), np.empty(3))
    field_gamma(c, c, f.inv_size, f.w, 1e-150)
    field_surface_distance(c, c, f.inv_size, f.w, 1e-150, 12)
    _WARM = True
