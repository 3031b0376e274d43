"""The adaptive NN law's tick (method.md §2-§4, eq. 5-9, 46-50) as numba kernels: the one implementation.

Plain arrays in and out, no MuJoCo: loops over the few vehicles and edges, so that one control tick
costs a few microseconds (a vectorised numpy tick pays ~1 µs for each of its ~100 calls). The inputs
travel as four named groups (`LawGains`, `LawInput`, `LawMemory`, `LawBuffers`, typing.NamedTuple,
which numba takes as tuples): fields are read by name, so no two can be swapped by index.
`uuvtransport.reference.control` holds the same equations written plainly; tests hold these kernels
to it on random inputs, degenerate frameworks and disabled vehicles included.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from uuvtransport.kernels.blas import matmul, matmul_tn, matvec, vecmat

__all__ = [
    "LawGains",
    "LawInput",
    "LawMemory",
    "LawBuffers",
    "LawArgs",
    "ControlBuffers",
    "tick_kernel",
    "controller_tick",
    "reference_velocity_kernel",
]


class LawGains(NamedTuple):
    """The law's settings, fixed for a run (see `control.adaptive_nn.AdaptiveNNLaw` for each choice)."""

    L: float  # hand offset, m
    cos_floor: float  # floor on |cos θ| inside J
    k_a: float  # eq. 46, N·s/m
    k_v: float  # eq. 47, 1/s per m²
    k_m: float  # eq. 48, 1/s
    k_o: float  # orientation gain, 1/s (0: the paper's law)
    k_c: float  # eq. 50 leakage, s/m
    lam: np.ndarray  # (12,) Λ's diagonal on ϕ (eq. 49; `reference.control.phi_gain_diagonal`)
    s: float  # S = s·I (eq. 50)
    phi_leak: float  # σ-modification of eq. 49, 1/s
    phi_deadzone: float  # |ṽ_i| below which ϕ̂_i is held, m/s
    pitch_guard: float  # |θ| beyond which the pitch guard acts, rad
    pitch_kp: float  # the guard's restoring PD, N·m/rad
    pitch_kd: float  # N·m·s/rad
    inv_lp: float  # 1 / the NN's length scale, 1/m
    inv_lv: float  # 1 / the NN's speed scale, s/m
    rcond: float  # R Rᵀ is degenerate when λ_min ≤ rcond·λ_max
    use_nn: bool  # the NN term and eq. 50
    adapt: bool  # eq. 49
    freeze_when_saturated: bool  # no adaptation on a tick a vehicle's command was clipped or guarded
    roll_comp: float  # the share of the measured roll by which τ̄'s pitch and yaw torques are turned (0: none)
    limits: np.ndarray  # (3,) actuator limits (N, N·m, N·m)
    act: np.ndarray  # (k,) int64: the node of each actuated row
    leader: int  # the node e_v refers to (the payload)


class LawInput(NamedTuple):
    """One tick's inputs (n nodes, k actuated, m edges used)."""

    p: np.ndarray  # (n, 3) node positions (hand points, payload), m
    v: np.ndarray  # (n, 3) their velocities, m/s
    theta: np.ndarray  # (k,) pitch, rad
    phi: np.ndarray  # (k,) heading, rad
    eta: np.ndarray  # (k, 3) η = (surge m/s, θ̇, φ̇ rad/s)
    roll: np.ndarray  # (k,) roll about e1, rad (used when roll_comp ≠ 0)
    enabled: np.ndarray  # (k,) bool: a disabled vehicle gets τ̄ = 0 and does not adapt
    edges: np.ndarray  # (m, 2) int64 node pairs
    d: np.ndarray  # (m,) desired lengths, m
    d_dot: np.ndarray  # (m,) their rates, m/s
    waypoint: np.ndarray  # (3,) p_v, m
    waypoint_vel: np.ndarray  # (3,) v_v, m/s
    shape: np.ndarray  # (n, 3) desired positions relative to the leader, m; (0, 3): no orientation term
    dt: float  # tick length, s
    vf_gain: float  # the v̇_f filter's 1 - exp(-dt/T)
    vf_seed: bool  # the filter's first sample: vf_y ← v_f, v̇_f = 0


class LawMemory(NamedTuple):
    """What the law carries from tick to tick, updated in place."""

    phi_hat: np.ndarray  # (k, 12) ϕ̂ (eq. 49)
    w_hat: np.ndarray  # (k, L, 3) Ŵ (eq. 50)
    V: np.ndarray  # (k, 10, L) the NN's fixed input weights
    vf_y: np.ndarray  # (n, 3) the v̇_f filter's state


class LawBuffers(NamedTuple):
    """One tick's outputs, written by `tick_kernel`."""

    v_f: np.ndarray  # (n, 3) eq. 47, m/s
    v_f_dot: np.ndarray  # (n, 3) filtered derivative, m/s²
    v_tilde: np.ndarray  # (n, 3) ṽ = v - v_f (eq. 39), m/s
    z: np.ndarray  # (m,) z_ij, m²
    edge_error: np.ndarray  # (m,) |p_i - p_j| - d_ij, m
    R: np.ndarray  # (m, 3n) rigidity matrix, m
    tau_bar: np.ndarray  # (k, 3) clipped actuator inputs
    tau_hand: np.ndarray  # (k, 3) the hand force τ̄ realises, N
    tau_law: np.ndarray  # (k, 3) unclipped τ of eq. 46, N
    disturbance: np.ndarray  # (k, 3) the NN's τ̂_w, N
    saturated: np.ndarray  # (k,) bool: clipped or pitch-guarded
    degenerate: np.ndarray  # (1,) bool: R Rᵀ was near singular


@njit(cache=True)
def _cholesky(G: np.ndarray, shift: float, Lc: np.ndarray) -> bool:
    """Lc Lcᵀ = G + shift·I (m, m); False if a pivot is not positive (G + shift·I not positive definite)."""
    m = G.shape[0]
    for a in range(m):
        for b in range(a + 1):
            s = G[a, b]
            if a == b:
                s += shift  # the diagonal is a sum of squares: + 0.0 leaves it exactly as it is
            for c in range(b):
                s -= Lc[a, c] * Lc[b, c]
            if a == b:
                if not s > 0.0:
                    return False
                Lc[a, a] = math.sqrt(s)
            else:
                Lc[a, b] = s / Lc[b, b]
    return True


@njit(cache=True)
def _cholesky_solve(Lc: np.ndarray, rhs: np.ndarray, out: np.ndarray) -> None:
    """out = (Lc Lcᵀ)⁻¹ rhs, by forward and back substitution."""
    m = Lc.shape[0]
    for a in range(m):
        s = rhs[a]
        for c in range(a):
            s -= Lc[a, c] * out[c]
        out[a] = s / Lc[a, a]
    for a in range(m - 1, -1, -1):
        s = out[a]
        for c in range(a + 1, m):
            s -= Lc[c, a] * out[c]
        out[a] = s / Lc[a, a]


@njit(cache=True)
def _eig_extremes(G: np.ndarray) -> tuple[float, float]:
    """(λ_min, λ_max) of the symmetric G (m, m) by cyclic Jacobi rotations (m ≤ a dozen here)."""
    m = G.shape[0]
    A = G.copy()
    for _ in range(60):
        off, diag = 0.0, 0.0
        for a in range(m):
            diag += A[a, a] * A[a, a]
            for b in range(a + 1, m):
                off += A[a, b] * A[a, b]
        if not off > 1e-32 * diag:
            break
        for a in range(m):
            for b in range(a + 1, m):
                if A[a, b] == 0.0:
                    continue
                th = (A[b, b] - A[a, a]) / (2.0 * A[a, b])
                t = (
                    0.5 / th
                    if abs(th) > 1e150
                    else math.copysign(1.0, th) / (abs(th) + math.sqrt(th * th + 1.0))
                )
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for r in range(m):  # A ← A J
                    x, y = A[r, a], A[r, b]
                    A[r, a], A[r, b] = c * x - s * y, s * x + c * y
                for r in range(m):  # A ← Jᵀ A
                    x, y = A[a, r], A[b, r]
                    A[a, r], A[b, r] = c * x - s * y, s * x + c * y
    lo, hi = A[0, 0], A[0, 0]
    for a in range(1, m):
        lo, hi = min(lo, A[a, a]), max(hi, A[a, a])
    return lo, hi


@njit(cache=True)
def _solve_gram(G: np.ndarray, x: np.ndarray, rcond: float, y: np.ndarray) -> bool:
    """y = (R Rᵀ)⁻¹ x for the Gram matrix G (m, m), m ≥ 1; returns whether G is degenerate
    (λ_min ≤ rcond·λ_max), where it solves with G + rcond·max(λ_max, 1)·I instead (damped least squares).

    A cheap certificate first: G is positive semi-definite, so λ_max ≤ tr G and λ_min ≥ 1/|G⁻¹|_F, and
    1/|G⁻¹|_F > rcond·tr G proves "not degenerate". Only where it fails (near degenerate, a failed
    Cholesky factorisation, non-finite entries) are the extreme eigenvalues computed.
    """
    m = G.shape[0]
    tr = 0.0
    for k in range(m):
        tr += G[k, k]
    if not math.isfinite(tr):  # a diverged state: let the loop's divergence check see NaNs
        y[:] = np.nan
        return True
    Lc = np.zeros((m, m))
    if _cholesky(G, 0.0, Lc):
        # G⁻¹ column by column from its Cholesky factor, for the certificate and the solve
        Gi = np.empty((m, m))
        col = np.empty(m)
        unit = np.zeros(m)
        for e in range(m):
            unit[e] = 1.0
            _cholesky_solve(Lc, unit, col)
            unit[e] = 0.0
            for a in range(m):
                Gi[a, e] = col[a]
        bound = rcond * max(tr, 1e-300)
        fro = 0.0
        for a in range(m):
            for b in range(m):
                fro += Gi[a, b] * Gi[a, b]
        if fro * (bound * bound) < 1.0:  # NaN and inf fail
            matvec(Gi, x, y)
            return False
    lo, hi = _eig_extremes(G)
    degenerate = lo <= rcond * max(hi, 1e-300)
    shift = rcond * max(hi, 1.0) if degenerate else 0.0
    if not _cholesky(G, shift, Lc):  # rounding on the threshold: damp it after all
        degenerate = True
        _cholesky(G, rcond * max(hi, 1.0), Lc)
    _cholesky_solve(Lc, x, y)
    return degenerate


@njit(cache=True)
def reference_velocity_kernel(g: LawGains, inp: LawInput, out: LawBuffers) -> None:
    """eq. 47-48 with the orientation term: out.v_f (n, 3), z, edge_error (m,), R (m, 3n), degenerate."""
    p, edges, d = inp.p, inp.edges, inp.d
    n = p.shape[0]
    m = edges.shape[0]
    R, z, v_f = out.R, out.z, out.v_f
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
        out.edge_error[k] = math.sqrt(s2) - d[k]
        x[k] = d[k] * inp.d_dot[k] - g.k_v * z[k]
    y = np.zeros(m)
    if m > 0:
        G = np.empty((m, m))
        matmul(R, R.T, G)
        out.degenerate[0] = _solve_gram(G, x, g.rcond, y)
    else:
        out.degenerate[0] = False
    # R⁺x = Rᵀ y, plus v_d (eq. 48)
    for i in range(n):
        for c in range(3):
            v_f[i, c] = inp.waypoint_vel[c] + g.k_m * (inp.waypoint[c] - p[g.leader, c])
    for k in range(m):
        i, j = edges[k, 0], edges[k, 1]
        for c in range(3):
            v_f[i, c] += R[k, 3 * i + c] * y[k]
            v_f[j, c] += R[k, 3 * j + c] * y[k]
    if g.k_o > 0.0 and inp.shape.shape[0] == n:
        _add_orientation(p, inp.shape, g.leader, g.k_o, v_f)


@njit(cache=True)
def _add_orientation(p: np.ndarray, shape: np.ndarray, leader: int, k_o: float, v_f: np.ndarray) -> None:
    """v_f += ω × r_i, the rigid rotation about the centroid that best fits k_o (p_leader + shape - p)
    (`reference.control.orientation_velocity`), by the adjugate of the unit-mass inertia tensor."""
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
    a = np.empty((3, 3))
    mm = np.empty((3, 3))
    matmul_tn(r, r, a)
    matmul_tn(r, u, mm)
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
def _law_kernel(g: LawGains, inp: LawInput, mem: LawMemory, out: LawBuffers) -> None:
    """eq. 5-9, 46, the pitch guard and limits, and eq. 49-50 for the actuated rows, given out.v_f,
    v_f_dot, z and R. Updates mem.phi_hat (k, 12) and mem.w_hat (k, L, 3) in place."""
    p, v, theta, eta = inp.p, inp.v, inp.theta, inp.eta
    v_f, v_f_dot = out.v_f, out.v_f_dot
    phi_hat, w_hat, V = mem.phi_hat, mem.w_hat, mem.V
    tau_bar, saturated, disturbance = out.tau_bar, out.saturated, out.disturbance
    limits, leader, act = g.limits, g.leader, g.act
    Lh, cos_floor, k_a, lam, phi_leak, dz = g.L, g.cos_floor, g.k_a, g.lam, g.phi_leak, g.phi_deadzone
    k_c, s_metric, guard_at, kp, kd, inv_lp, inv_lv = (
        g.k_c, g.s, g.pitch_guard, g.pitch_kp, g.pitch_kd, g.inv_lp, g.inv_lv,
    )  # fmt: skip
    use_nn, adapt, freeze, dt = g.use_nn, g.adapt, g.freeze_when_saturated, inp.dt
    k = theta.shape[0]
    n_hidden = V.shape[2]
    # Rᵀz per node, eq. 46's distance term
    rz = np.empty(out.R.shape[1])
    vecmat(out.z, out.R, rz)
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
        nd = act[i]
        ct, st = math.cos(theta[i]), math.sin(theta[i])
        cp, sp = math.cos(inp.phi[i]), math.sin(inp.phi[i])
        th_d, ph_d = eta[i, 1], eta[i, 2]
        # the frame F = [e1ᵀ; e2ᵀ; e3ᵀ] (method.md §1)
        F[0, 0], F[0, 1], F[0, 2] = ct * cp, ct * sp, st
        F[1, 0], F[1, 1], F[1, 2] = -st * cp, -st * sp, ct
        F[2, 0], F[2, 1], F[2, 2] = -sp, cp, 0.0
        if abs(ct) >= cos_floor:
            ilc = 1.0 / (Lh * ct)
            icd = st * th_d * ilc / ct
        else:
            ilc = 1.0 / (Lh * math.copysign(cos_floor, ct))
            icd = 0.0
        # J = S F (eq. 5, 6, with the floor on |cθ|), J̇ = (S Ω + Ṡ) F with Ḟ = Ω F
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
            vt[c] = v[nd, c] - v_f[nd, c]
        # a = J μ̇ + J̇ μ, b = J ṗ (eq. 9 at μ = v_f), u = J ṽ (eq. 49)
        for r_ in range(3):
            a[r_] = (
                J[r_, 0] * v_f_dot[nd, 0]
                + J[r_, 1] * v_f_dot[nd, 1]
                + J[r_, 2] * v_f_dot[nd, 2]
                + (Jd[r_, 0] * v_f[nd, 0] + Jd[r_, 1] * v_f[nd, 1] + Jd[r_, 2] * v_f[nd, 2])
            )
            b[r_] = J[r_, 0] * v[nd, 0] + J[r_, 1] * v[nd, 1] + J[r_, 2] * v[nd, 2]
            u[r_] = J[r_, 0] * vt[0] + J[r_, 1] * vt[1] + J[r_, 2] * vt[2]
        # Y ϕ̂ = Jᵀ (a ⊙ ϕ̂_1:3 + D̂ b), D̂ = ϕ̂_4:12 as 3 × 3
        for r_ in range(3):
            h[r_] = (
                phi_hat[i, 3 + 3 * r_] * b[0] + phi_hat[i, 4 + 3 * r_] * b[1] + phi_hat[i, 5 + 3 * r_] * b[2]
            ) + a[r_] * phi_hat[i, r_]
        # eq. 46: τ = Y ϕ̂ - k_a ṽ - Rᵀz - τ̂_w
        for c in range(3):
            tau[c] = (h[0] * J[0, c] + h[1] * J[1, c] + h[2] * J[2, c]) - k_a * vt[c] - rz[3 * nd + c]
        if use_nn:
            # method.md §4: χ = (1, (p_i - p_leader)/ℓ_p, ṗ_i/ℓ_v, ṽ_i/ℓ_v), τ̂_w = Ŵᵀ ψ(Vᵀχ)
            chi[0] = 1.0
            for c in range(3):
                chi[1 + c] = (p[nd, c] - p[leader, c]) * inv_lp
                chi[4 + c] = v[nd, c] * inv_lv
                chi[7 + c] = vt[c] * inv_lv
            for l_ in range(n_hidden):
                x = 0.0
                for q in range(10):
                    x += chi[q] * V[i, q, l_]
                x = min(max(x, -50.0), 50.0)  # the sigmoid is flat there; exp must not overflow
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
            out.tau_law[i, c] = tau[c]
        # τ̄ = Aᵀτ with the true cθ (after eq. 8), the pitch guard, the limits
        for r_ in range(3):
            tb[r_] = F[r_, 0] * tau[0] + F[r_, 1] * tau[1] + F[r_, 2] * tau[2]
        tb[1] *= Lh
        tb[2] *= Lh * ct
        guard = abs(theta[i]) > guard_at
        if guard:
            restore = -kp * (theta[i] - math.copysign(guard_at, theta[i])) - kd * th_d
            tb[1] = min(tb[1], restore) if theta[i] > 0.0 else max(tb[1], restore)
        # roll compensation: the model's pitch torque acts about -e3 and its yaw torque about e2; the
        # actuators act about the body's -y and z axes, turned by the roll r about e1 (method.md §3)
        rc, rs = 1.0, 0.0
        if g.roll_comp != 0.0:
            r = g.roll_comp * inp.roll[i]
            rc, rs = math.cos(r), math.sin(r)
            tp, ty = tb[1], tb[2]
            tb[1] = rc * tp - rs * ty
            tb[2] = rs * tp + rc * ty
        sat = guard
        on = inp.enabled[i]
        for c in range(3):
            cl = min(max(tb[c], -limits[c]), limits[c])
            if cl != tb[c]:
                sat = True
            tau_bar[i, c] = cl if on else 0.0
        saturated[i] = sat
        # the hand force the clipped τ̄ realises: τ = Jᵀτ̄ (eq. 8), with τ̄ turned back to the model's axes
        m1 = rc * tau_bar[i, 1] + rs * tau_bar[i, 2]
        m2 = rc * tau_bar[i, 2] - rs * tau_bar[i, 1]
        for c in range(3):
            out.tau_hand[i, c] = tau_bar[i, 0] * J[0, c] + m1 * J[1, c] + m2 * J[2, c]
        # eq. 49-50, explicit Euler; frozen where saturated or disabled
        step = 0.0 if ((freeze and sat) or not on) else dt
        if adapt:
            hold = dz > 0.0 and not (vt[0] * vt[0] + vt[1] * vt[1] + vt[2] * vt[2] > dz * dz)
            if not hold:
                # ϕ̂̇ = -Λ Yᵀṽ (Λ diagonal) with ṽᵀY = (u ⊙ a, u ⊗ b), minus the σ term
                for r_ in range(3):
                    pd = -lam[r_] * (u[r_] * a[r_])
                    if phi_leak != 0.0:
                        pd -= phi_leak * phi_hat[i, r_]
                    phi_hat[i, r_] += pd * step
                for r_ in range(3):
                    for c in range(3):
                        q = 3 + 3 * r_ + c
                        pd = -lam[q] * (u[r_] * b[c])
                        if phi_leak != 0.0:
                            pd -= phi_leak * phi_hat[i, q]
                        phi_hat[i, q] += pd * step
        if use_nn:
            # Ŵ̇ = S⁻¹ (ψ ṽᵀ - k_c |ṽ| Ŵ)
            leak = k_c * math.sqrt(vt[0] * vt[0] + vt[1] * vt[1] + vt[2] * vt[2])
            for l_ in range(n_hidden):
                for c in range(3):
                    wd = psi[l_] * vt[c] - leak * w_hat[i, l_, c]
                    if s_metric != 1.0:
                        wd /= s_metric
                    w_hat[i, l_, c] += wd * step


@njit(cache=True)
def tick_kernel(g: LawGains, inp: LawInput, mem: LawMemory, out: LawBuffers) -> None:
    """One whole tick: `reference_velocity_kernel`, ṽ, the v̇_f filter, `_law_kernel`.

    The filter is the washout of `reference.control.DirtyDerivative` on v_f, state mem.vf_y (n, 3)
    updated in place: y ← y + α (v_f - y), v̇_f = (v_f - y_prev) α/dt with α = inp.vf_gain; on
    inp.vf_seed, y ← v_f and v̇_f = 0.
    """
    reference_velocity_kernel(g, inp, out)
    v_f, vf_y, v_f_dot = out.v_f, mem.vf_y, out.v_f_dot
    n = v_f.shape[0]
    for i in range(n):
        for c in range(3):
            out.v_tilde[i, c] = inp.v[i, c] - v_f[i, c]
    if inp.vf_seed:
        for i in range(n):
            for c in range(3):
                vf_y[i, c] = v_f[i, c]
                v_f_dot[i, c] = 0.0
    else:
        alpha = inp.vf_gain
        rate = alpha / inp.dt
        for i in range(n):
            for c in range(3):
                delta = v_f[i, c] - vf_y[i, c]
                vf_y[i, c] = vf_y[i, c] + alpha * delta
                v_f_dot[i, c] = delta * rate
    _law_kernel(g, inp, mem, out)


class LawArgs(NamedTuple):
    """A law's settings, memory and scratch for `controller_tick` (`control.adaptive_nn.AdaptiveNNController.
    compiled`): n = 5 nodes (four hand points, then the payload node), k = 4 actuated."""

    gains: LawGains
    memory: LawMemory
    buffers: LawBuffers
    p: np.ndarray  # (n, 3) scratch: node positions
    v: np.ndarray  # (n, 3) scratch: node velocities
    enabled: np.ndarray  # (k,) bool, all True: the shipped guidance keeps every vehicle in the formation
    no_shape: np.ndarray  # (0, 3): the orientation term off


class ControlBuffers(NamedTuple):
    """What a controller's tick writes: the fields of `control.interface.Command` (k vehicles, L hidden)."""

    tau_bar: np.ndarray  # (k, 3) surge N, pitch N·m, yaw N·m
    tau_hand: np.ndarray  # (k, 3) N
    phi_hat: np.ndarray  # (k, 12) ϕ̂ after the tick
    w_hat: np.ndarray  # (k, L, 3) Ŵ after the tick (its norms: `Command.w_hat_norm`)
    w_hat_norm: np.ndarray  # (k,) ‖Ŵ_i‖_F where a controller gives them directly
    disturbance: np.ndarray  # (k, 3) τ̂_w, N
    has: np.ndarray  # (3,) 1.0 where the command has ϕ̂, Ŵ (as w_hat, 2.0: as w_hat_norm), τ̂_w


@njit(cache=True)
def controller_tick(
    la: LawArgs,
    hand_pos: np.ndarray,
    hand_vel: np.ndarray,
    theta: np.ndarray,
    phi: np.ndarray,
    eta: np.ndarray,
    roll: np.ndarray,
    payload_pos: np.ndarray,
    payload_vel: np.ndarray,
    waypoint: np.ndarray,
    waypoint_vel: np.ndarray,
    edges: np.ndarray,
    d: np.ndarray,
    d_dot: np.ndarray,
    shape: np.ndarray,
    shape_on: bool,
    dt: float,
    vf_gain: float,
    vf_seed: bool,
    out: ControlBuffers,
) -> None:
    """`AdaptiveNNController.__call__` for the shipped guidance (every vehicle enabled, the edge set
    fixed): the nodes from the measurement (hand points, then the payload node), `tick_kernel`, and the
    command into `out`. shape_on: orientation keeping (all cables intact); vf_seed: the v̇_f filter's
    first sample (the first tick), else its gain vf_gain = 1 − exp(−dt/T)."""
    p, v = la.p, la.v
    k = hand_pos.shape[0]
    for i in range(k):
        for c in range(3):
            p[i, c] = hand_pos[i, c]
            v[i, c] = hand_vel[i, c]
    for c in range(3):
        p[k, c] = payload_pos[c]
        v[k, c] = payload_vel[c]
    inp = LawInput(
        p, v, theta, phi, eta, roll, la.enabled, edges, d, d_dot, waypoint, waypoint_vel,
        shape if shape_on else la.no_shape, dt, vf_gain, vf_seed,
    )  # fmt: skip
    tick_kernel(la.gains, inp, la.memory, la.buffers)
    b, mem = la.buffers, la.memory
    for i in range(k):
        for c in range(3):
            out.tau_bar[i, c] = b.tau_bar[i, c]
            out.tau_hand[i, c] = b.tau_hand[i, c]
            out.disturbance[i, c] = b.disturbance[i, c]
        for j in range(mem.phi_hat.shape[1]):
            out.phi_hat[i, j] = mem.phi_hat[i, j]
        for j in range(mem.w_hat.shape[1]):
            for c in range(3):
                out.w_hat[i, j, c] = mem.w_hat[i, j, c]
    out.has[0] = 1.0
    out.has[1] = 1.0
    out.has[2] = 1.0
