"""Compiled (numba) kernels for the hot path of `adaptive_nn.AdaptiveNNLaw.step`.

Plain numpy semantics, no MuJoCo: the same equations as `adaptive_nn` (eq. 46-50, method.md §1-§4),
written as loops over the few vehicles and edges so that one control tick costs a few microseconds
instead of the ~100 numpy calls of the vectorised code, each of which costs ~1 µs whatever its size.
`adaptive_nn` stays the reference: it runs whenever a kernel declines (a degenerate framework, a
disabled vehicle, nodes in another order) and tests hold the two to the same numbers (1e-9).

Kernels compile on first use and are cached on disk (numba's `cache=True`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["reference_velocity_kernel", "law_kernel", "tick_kernel", "warm_up"]


@njit(cache=True, fastmath=False)
def reference_velocity_kernel(
    p: np.ndarray,
    edges: np.ndarray,
    d: np.ndarray,
    d_dot: np.ndarray,
    waypoint: np.ndarray,
    waypoint_vel: np.ndarray,
    leader: int,
    k_v: float,
    k_m: float,
    shape: np.ndarray,
    k_o: float,
    rcond: float,
    v_f: np.ndarray,
    z: np.ndarray,
    R: np.ndarray,
    dist: np.ndarray,
) -> bool:
    """eq. 47-48 with the k_o term, as `adaptive_nn._reference_velocity`, into v_f (n, 3), z (m,), R (m, 3n)
    and dist (m,). Returns False (outputs undefined) when the Gram certificate of `_solve_gram` fails, so
    that the caller takes the numpy path, which decides degeneracy by the eigenvalues."""
    n = p.shape[0]
    m = edges.shape[0]
    R[:, :] = 0.0
    x = np.empty(m)
    for k in range(m):
        i, j = edges[k, 0], edges[k, 1]
        s2 = 0.0
        for c in range(3):
            dc = p[i, c] - p[j, c]
            R[k, 3 * i + c] = dc
            R[k, 3 * j + c] = -dc
            s2 += dc * dc
        z[k] = s2 - d[k] * d[k]
        dist[k] = math.sqrt(s2)
        x[k] = d[k] * d_dot[k] - k_v * z[k]
    # G = R Rᵀ, then G⁻¹ column by column from its Cholesky factor
    G = R @ R.T
    tr = 0.0
    for k in range(m):
        tr += G[k, k]
    Lc = np.zeros((m, m))
    for a in range(m):
        for b in range(a + 1):
            s = G[a, b]
            for c in range(b):
                s -= Lc[a, c] * Lc[b, c]
            if a == b:
                if not s > 0.0:
                    return False
                Lc[a, a] = math.sqrt(s)
            else:
                Lc[a, b] = s / Lc[b, b]
    Gi = np.empty((m, m))
    col = np.empty(m)
    for e in range(m):
        for a in range(m):  # forward: Lc y = unit e
            s = 1.0 if a == e else 0.0
            for c in range(a):
                s -= Lc[a, c] * col[c]
            col[a] = s / Lc[a, a]
        for a in range(m - 1, -1, -1):  # back: Lcᵀ g = y
            s = col[a]
            for c in range(a + 1, m):
                s -= Lc[c, a] * col[c]
            col[a] = s / Lc[a, a]
        for a in range(m):
            Gi[a, e] = col[a]
    bound = rcond * max(tr, 1e-300)
    fro = 0.0
    for a in range(m):
        for b in range(m):
            fro += Gi[a, b] * Gi[a, b]
    if not fro * (bound * bound) < 1.0:
        return False
    y = Gi @ x
    # R⁺x = Rᵀ y, plus v_d (eq. 48)
    for i in range(n):
        for c in range(3):
            v_f[i, c] = waypoint_vel[c] + k_m * (waypoint[c] - p[leader, c])
    for k in range(m):
        i, j = edges[k, 0], edges[k, 1]
        for c in range(3):
            v_f[i, c] += R[k, 3 * i + c] * y[k]
            v_f[j, c] += R[k, 3 * j + c] * y[k]
    if k_o > 0.0:
        _add_orientation(p, shape, leader, k_o, v_f)
    return True


@njit(cache=True)
def _add_orientation(p: np.ndarray, shape: np.ndarray, leader: int, k_o: float, v_f: np.ndarray) -> None:
    """v_f += `adaptive_nn.orientation_velocity`(p, k_o (p_leader + shape - p))."""
    n = p.shape[0]
    mean = np.zeros(3)
    for i in range(n):
        for c in range(3):
            mean[c] += p[i, c]
    mean /= n
    r = np.empty((n, 3))
    u = np.empty((n, 3))
    for i in range(n):
        for c in range(3):
            r[i, c] = p[i, c] - mean[c]
            u[i, c] = k_o * (p[leader, c] + shape[i, c] - p[i, c])
    a = r.T @ r
    mm = r.T @ u
    bx, by, bz = mm[1, 2] - mm[2, 1], mm[2, 0] - mm[0, 2], mm[0, 1] - mm[1, 0]
    tr = a[0, 0] + a[1, 1] + a[2, 2]
    i00, i11, i22, i01, i02, i12 = tr - a[0, 0], tr - a[1, 1], tr - a[2, 2], -a[0, 1], -a[0, 2], -a[1, 2]
    c00, c01, c02 = i11 * i22 - i12 * i12, i02 * i12 - i01 * i22, i01 * i12 - i02 * i11
    c11, c12, c22 = i00 * i22 - i02 * i02, i01 * i02 - i00 * i12, i00 * i11 - i01 * i01
    det = i00 * c00 + i01 * c01 + i02 * c02
    wx = (c00 * bx + c01 * by + c02 * bz) / det
    wy = (c01 * bx + c11 * by + c12 * bz) / det
    wz = (c02 * bx + c12 * by + c22 * bz) / det
    for i in range(n):
        v_f[i, 0] += wy * r[i, 2] - wz * r[i, 1]
        v_f[i, 1] += wz * r[i, 0] - wx * r[i, 2]
        v_f[i, 2] += wx * r[i, 1] - wy * r[i, 0]


@njit(cache=True)
def law_kernel(
    p: np.ndarray,
    v: np.ndarray,
    v_f: np.ndarray,
    v_f_dot: np.ndarray,
    z: np.ndarray,
    R: np.ndarray,
    theta: np.ndarray,
    phi: np.ndarray,
    eta: np.ndarray,
    leader: int,
    prm: np.ndarray,
    limits: np.ndarray,
    V: np.ndarray,
    phi_hat: np.ndarray,
    w_hat: np.ndarray,
    dt: float,
    tau_bar: np.ndarray,
    tau_hand: np.ndarray,
    tau_law: np.ndarray,
    disturbance: np.ndarray,
    saturated: np.ndarray,
) -> None:
    """eq. 5-9, 46, the pitch guard and limits, and eq. 49-50 for actuated nodes 0..k-1, as
    `AdaptiveNNLaw.step` computes them (all enabled). Updates phi_hat (k, 12) and w_hat (k, L, 3) in place.

    prm = (L, cos_floor, k_a, lam, phi_leak, phi_deadzone, k_c, s, pitch_guard, pitch_kp, pitch_kd,
    inv_lp, inv_lv, use_nn, adapt, freeze_when_saturated).
    """
    k = theta.shape[0]
    n_hidden = V.shape[2]
    Lh, cos_floor, k_a, lam, phi_leak, dz = prm[0], prm[1], prm[2], prm[3], prm[4], prm[5]
    k_c, s_metric, guard_at, kp, kd, inv_lp, inv_lv = (
        prm[6],
        prm[7],
        prm[8],
        prm[9],
        prm[10],
        prm[11],
        prm[12],
    )
    use_nn, adapt, freeze = prm[13] != 0.0, prm[14] != 0.0, prm[15] != 0.0
    # Rᵀz per node, eq. 46's distance term
    rz = z @ R
    F = np.empty((3, 3))
    J = np.empty((3, 3))
    Jd = np.empty((3, 3))
    Om = np.empty((3, 3))
    vt = np.empty(3)
    a = np.empty(3)
    b = np.empty(3)
    u = np.empty(3)
    h = np.empty(3)
    tau = np.empty(3)
    tb = np.empty(3)
    chi = np.empty(10)
    psi = np.empty(n_hidden)
    for i in range(k):
        ct, st = math.cos(theta[i]), math.sin(theta[i])
        cp, sp = math.cos(phi[i]), math.sin(phi[i])
        th_d, ph_d = eta[i, 1], eta[i, 2]
        F[0, 0], F[0, 1], F[0, 2] = ct * cp, ct * sp, st
        F[1, 0], F[1, 1], F[1, 2] = -st * cp, -st * sp, ct
        F[2, 0], F[2, 1], F[2, 2] = -sp, cp, 0.0
        if abs(ct) >= cos_floor:
            ilc = 1.0 / (Lh * ct)
            icd = st * th_d * ilc / ct
        else:
            ilc = 1.0 / (Lh * math.copysign(cos_floor, ct))
            icd = 0.0
        # J = S F, J̇ = (S Ω + Ṡ) F (see adaptive_nn._frames)
        for c in range(3):
            J[0, c] = F[0, c]
            J[1, c] = F[1, c] / Lh
            J[2, c] = F[2, c] * ilc
        Om[0, 0], Om[0, 1], Om[0, 2] = 0.0, th_d, ph_d * ct
        Om[1, 0], Om[1, 1], Om[1, 2] = -th_d / Lh, 0.0, -ph_d * st / Lh
        Om[2, 0], Om[2, 1], Om[2, 2] = -ph_d * ct * ilc, ph_d * st * ilc, icd
        for r_ in range(3):
            for c in range(3):
                Jd[r_, c] = Om[r_, 0] * F[0, c] + Om[r_, 1] * F[1, c] + Om[r_, 2] * F[2, c]
        for c in range(3):
            vt[c] = v[i, c] - v_f[i, c]
        # a = J μ̇ + J̇ μ, b = J ṗ, u = J ṽ (eq. 9, 49)
        for r_ in range(3):
            a[r_] = (
                J[r_, 0] * v_f_dot[i, 0]
                + J[r_, 1] * v_f_dot[i, 1]
                + J[r_, 2] * v_f_dot[i, 2]
                + (Jd[r_, 0] * v_f[i, 0] + Jd[r_, 1] * v_f[i, 1] + Jd[r_, 2] * v_f[i, 2])
            )
            b[r_] = J[r_, 0] * v[i, 0] + J[r_, 1] * v[i, 1] + J[r_, 2] * v[i, 2]
            u[r_] = J[r_, 0] * vt[0] + J[r_, 1] * vt[1] + J[r_, 2] * vt[2]
        # Y ϕ̂ = Jᵀ (a ⊙ ϕ̂_1:3 + D̂ b)
        for r_ in range(3):
            h[r_] = (
                phi_hat[i, 3 + 3 * r_] * b[0] + phi_hat[i, 4 + 3 * r_] * b[1] + phi_hat[i, 5 + 3 * r_] * b[2]
            ) + a[r_] * phi_hat[i, r_]
        # eq. 46: τ = Y ϕ̂ - k_a ṽ - Rᵀz - τ̂_w
        for c in range(3):
            tau[c] = (h[0] * J[0, c] + h[1] * J[1, c] + h[2] * J[2, c]) - k_a * vt[c] - rz[3 * i + c]
        if use_nn:
            chi[0] = 1.0
            for c in range(3):
                chi[1 + c] = (p[i, c] - p[leader, c]) * inv_lp
                chi[4 + c] = v[i, c] * inv_lv
                chi[7 + c] = vt[c] * inv_lv
            for l_ in range(n_hidden):
                x = 0.0
                for q in range(10):
                    x += chi[q] * V[i, q, l_]
                x = min(max(x, -50.0), 50.0)
                psi[l_] = 1.0 / (math.exp(-x) + 1.0)
            for c in range(3):
                w = 0.0
                for l_ in range(n_hidden):
                    w += psi[l_] * w_hat[i, l_, c]
                disturbance[i, c] = w
                tau[c] -= w
        else:
            for c in range(3):
                disturbance[i, c] = 0.0
        for c in range(3):
            tau_law[i, c] = tau[c]
        # τ̄ = Aᵀτ with the true cθ, the pitch guard, the limits
        for r_ in range(3):
            tb[r_] = F[r_, 0] * tau[0] + F[r_, 1] * tau[1] + F[r_, 2] * tau[2]
        tb[1] *= Lh
        tb[2] *= Lh * ct
        guard = abs(theta[i]) > guard_at
        if guard:
            restore = -kp * (theta[i] - math.copysign(guard_at, theta[i])) - kd * th_d
            tb[1] = min(tb[1], restore) if theta[i] > 0.0 else max(tb[1], restore)
        sat = guard
        for c in range(3):
            cl = min(max(tb[c], -limits[c]), limits[c])
            if cl != tb[c]:
                sat = True
            tau_bar[i, c] = cl
        saturated[i] = sat
        for c in range(3):
            tau_hand[i, c] = tau_bar[i, 0] * J[0, c] + tau_bar[i, 1] * J[1, c] + tau_bar[i, 2] * J[2, c]
        step = 0.0 if (freeze and sat) else dt
        if adapt:
            hold = dz > 0.0 and not (vt[0] * vt[0] + vt[1] * vt[1] + vt[2] * vt[2] > dz * dz)
            if not hold:
                for r_ in range(3):
                    pd = -lam * (u[r_] * a[r_])
                    if phi_leak != 0.0:
                        pd -= phi_leak * phi_hat[i, r_]
                    phi_hat[i, r_] += pd * step
                for r_ in range(3):
                    for c in range(3):
                        q = 3 + 3 * r_ + c
                        pd = -lam * (u[r_] * b[c])
                        if phi_leak != 0.0:
                            pd -= phi_leak * phi_hat[i, q]
                        phi_hat[i, q] += pd * step
        if use_nn:
            leak = k_c * math.sqrt(vt[0] * vt[0] + vt[1] * vt[1] + vt[2] * vt[2])
            for l_ in range(n_hidden):
                for c in range(3):
                    wd = psi[l_] * vt[c] - leak * w_hat[i, l_, c]
                    if s_metric != 1.0:
                        wd /= s_metric
                    w_hat[i, l_, c] += wd * step


@njit(cache=True)
def tick_kernel(
    p: np.ndarray,
    v: np.ndarray,
    edges: np.ndarray,
    d: np.ndarray,
    d_dot: np.ndarray,
    waypoint: np.ndarray,
    waypoint_vel: np.ndarray,
    leader: int,
    k_v: float,
    k_m: float,
    shape: np.ndarray,
    k_o: float,
    theta: np.ndarray,
    phi: np.ndarray,
    eta: np.ndarray,
    prm: np.ndarray,
    limits: np.ndarray,
    V: np.ndarray,
    phi_hat: np.ndarray,
    w_hat: np.ndarray,
    dt: float,
    vf_y: np.ndarray,
    vf_gain: float,
    vf_seed: bool,
    v_f: np.ndarray,
    z: np.ndarray,
    R: np.ndarray,
    dist: np.ndarray,
    v_f_dot: np.ndarray,
    tau_bar: np.ndarray,
    tau_hand: np.ndarray,
    tau_law: np.ndarray,
    disturbance: np.ndarray,
    saturated: np.ndarray,
) -> bool:
    """One whole tick: `reference_velocity_kernel`, the v̇_f filter, `law_kernel`. False (and nothing
    changed, the filter's state vf_y included) where the framework is near-degenerate.

    The filter is `adaptive_nn.DirtyDerivative.update` on v_f with state vf_y (n, 3), updated in place,
    and gain vf_gain = 1 - exp(-dt/T); vf_seed: its first sample (vf_y ← v_f, v̇_f = 0).
    """
    if not reference_velocity_kernel(
        p, edges, d, d_dot, waypoint, waypoint_vel, leader, k_v, k_m, shape, k_o, 1e-8, v_f, z, R, dist
    ):
        return False
    n = v_f.shape[0]
    if vf_seed:
        for i in range(n):
            for c in range(3):
                vf_y[i, c] = v_f[i, c]
                v_f_dot[i, c] = 0.0
    else:
        rate = vf_gain / dt
        for i in range(n):
            for c in range(3):
                delta = v_f[i, c] - vf_y[i, c]
                vf_y[i, c] = vf_y[i, c] + vf_gain * delta
                v_f_dot[i, c] = delta * rate
    law_kernel(
        p, v, v_f, v_f_dot, z, R, theta, phi, eta, leader, prm, limits, V, phi_hat, w_hat, dt, tau_bar,
        tau_hand, tau_law, disturbance, saturated,
    )  # fmt: skip
    return True


_WARM = False


def warm_up() -> None:
    """Load (or compile, the first time on a machine) `tick_kernel` now, on a small dummy framework, so
    that a run's first control tick does not pay for it (~0.3 s from the disk cache)."""
    global _WARM
    if _WARM:
        return
    p = np.array([[1.0, -1.0, 2.0], [1.0, 1.0, 2.0], [-1.0, 1.0, 2.0], [-1.0, -1.0, 2.0], [0.0, 0.0, 0.0]])
    edges = np.array([[0, 1], [1, 2], [2, 3], [3, 0], [0, 2], [0, 4], [1, 4], [2, 4], [3, 4]], dtype=np.int64)
    d = np.sqrt(((p[edges[:, 0]] - p[edges[:, 1]]) ** 2).sum(axis=1))
    m, n, k = edges.shape[0], p.shape[0], 4
    v_f, z, R, dist = np.empty((n, 3)), np.empty(m), np.empty((m, 3 * n)), np.empty(m)
    zero3 = np.zeros(3)
    prm = np.zeros(16)
    prm[0], prm[1], prm[7], prm[13], prm[14] = 0.5, 0.5, 1.0, 1.0, 1.0
    out = [np.empty((k, 3)) for _ in range(4)]
    # the law's only entry point: compiling it compiles the two kernels it calls
    tick_kernel(  # type: ignore[call-arg]  # numba's Dispatcher stub knows no signature
        p, np.zeros((n, 3)), edges, d, np.zeros(m), zero3, zero3, 4, 1.0, 0.5, p, 1.0, np.zeros(k),
        np.zeros(k), np.zeros((k, 3)), prm, np.ones(3), np.zeros((k, 10, 9)), np.zeros((k, 12)),
        np.zeros((k, 9, 3)), 0.05, np.zeros((n, 3)), 0.9, True, v_f, z, R, dist, np.empty((n, 3)),
        *out, np.empty(k, dtype=np.bool_),
    )  # fmt: skip
    _WARM = True
