"""The navigation filter's hot path (`sensing.navigation.InsFilter`) as numba kernels: plain arrays in, out.

`reference.navigation` writes the same equations plainly in numpy (the oracle the tests hold these to);
the docstrings there give the equations and their sources. Conventions: world frame z up, gravity
(0, 0, -9.81) m/s²; R body to world; the attitude error δθ in the body frame, R_true = R·Exp(δθ); the
error state (δp, δv, δθ, δb_a, δb_g), 15 entries.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["exp_so3", "log_so3", "ins_propagate", "ins_update", "KIND_DVL", "KIND_USBL", "KIND_DEPTH",
           "KIND_HEADING", "warm_up"]  # fmt: skip

G_Z = -9.81  # the scene's gravity along z, m/s² (fleet.GRAVITY_M_S2)
KIND_DVL, KIND_USBL, KIND_DEPTH, KIND_HEADING = 0, 1, 2, 3
ROWS = (3, 3, 1, 1)  # a measurement kind's rows


@njit(cache=True, inline="always")
def _exp(wx: float, wy: float, wz: float, out: np.ndarray) -> None:
    """out (3, 3) = Exp([w]×) (Rodrigues; the series below 1e-4 rad)."""
    th2 = wx * wx + wy * wy + wz * wz
    if th2 < 1e-8:
        a = 1.0 - th2 / 6.0
        b = 0.5 - th2 / 24.0
    else:
        th = math.sqrt(th2)
        a = math.sin(th) / th
        b = (1.0 - math.cos(th)) / th2
    out[0, 0] = 1.0 - b * (wy * wy + wz * wz)
    out[1, 1] = 1.0 - b * (wx * wx + wz * wz)
    out[2, 2] = 1.0 - b * (wx * wx + wy * wy)
    out[0, 1] = -a * wz + b * wx * wy
    out[1, 0] = a * wz + b * wx * wy
    out[0, 2] = a * wy + b * wx * wz
    out[2, 0] = -a * wy + b * wx * wz
    out[1, 2] = -a * wx + b * wy * wz
    out[2, 1] = a * wx + b * wy * wz


@njit(cache=True)
def exp_so3(w: np.ndarray, out: np.ndarray) -> None:
    """out (k, 3, 3) = Exp([w_i]×) for w (k, 3) rad."""
    for i in range(w.shape[0]):
        _exp(w[i, 0], w[i, 1], w[i, 2], out[i])


@njit(cache=True)
def log_so3(r: np.ndarray, out: np.ndarray) -> None:
    """out (k, 3) rad with Exp(out_i) = r_i, for rotations r (k, 3, 3) of angle below π."""
    for i in range(r.shape[0]):
        m = r[i]
        c = min(max((m[0, 0] + m[1, 1] + m[2, 2] - 1.0) / 2.0, -1.0), 1.0)
        th = math.acos(c)
        s = 0.5 + th * th / 12.0 if th < 1e-6 else th / (2.0 * math.sin(th))
        out[i, 0] = s * (m[2, 1] - m[1, 2])
        out[i, 1] = s * (m[0, 2] - m[2, 0])
        out[i, 2] = s * (m[1, 0] - m[0, 1])


@njit(cache=True, inline="always")
def _skew_into(x: float, y: float, z: float, out: np.ndarray) -> None:
    out[0, 0], out[0, 1], out[0, 2] = 0.0, -z, y
    out[1, 0], out[1, 1], out[1, 2] = z, 0.0, -x
    out[2, 0], out[2, 1], out[2, 2] = -y, x, 0.0


@njit(cache=True)
def ins_propagate(
    p: np.ndarray,
    v: np.ndarray,
    r: np.ndarray,
    ba: np.ndarray,
    bg: np.ndarray,
    cov: np.ndarray,
    u: np.ndarray,
    h: float,
    q: np.ndarray,
) -> None:
    """One filter step of n vehicles through m IMU samples, in place (`reference.navigation.ins_propagate`).

    p, v (n, 3) m, m/s; r (n, 3, 3); ba (n, 3) m/s²; bg (n, 3) rad/s; cov (n, 15, 15); u (m, n, 6) the
    samples (gyro rad/s, accelerometer m/s²) of h s each; q (15, 15) the step's process noise.
    """
    m, n = u.shape[0], u.shape[1]
    D = np.empty((3, 3))
    dr = np.empty((3, 3))
    tmp = np.empty((3, 3))
    sD = np.empty((3, 3))
    swD = np.empty((3, 3))
    C = np.empty((3, 3))
    fvbg = np.empty((3, 3))
    sk = np.empty((3, 3))
    F = np.empty((15, 15))
    FP = np.empty((15, 15))
    blk = np.empty((3, 3))
    for i in range(n):
        for a in range(3):
            for b in range(3):
                D[a, b] = 1.0 if a == b else 0.0
                sD[a, b] = 0.0
                swD[a, b] = 0.0
                C[a, b] = 0.0
                fvbg[a, b] = 0.0
        sa = np.zeros(3)
        swa = np.zeros(3)
        for j in range(m):
            wt = m - j - 0.5
            ax = u[j, i, 3] - ba[i, 0]
            ay = u[j, i, 4] - ba[i, 1]
            az = u[j, i, 5] - ba[i, 2]
            dax = D[0, 0] * ax + D[0, 1] * ay + D[0, 2] * az
            day = D[1, 0] * ax + D[1, 1] * ay + D[1, 2] * az
            daz = D[2, 0] * ax + D[2, 1] * ay + D[2, 2] * az
            sa[0] += dax
            sa[1] += day
            sa[2] += daz
            swa[0] += wt * dax
            swa[1] += wt * day
            swa[2] += wt * daz
            # F_v,bg accumulates [D_j a_j]× (D_1 + ... + D_j)
            _skew_into(dax, day, daz, sk)
            for a in range(3):
                for b in range(3):
                    fvbg[a, b] += sk[a, 0] * C[0, b] + sk[a, 1] * C[1, b] + sk[a, 2] * C[2, b]
                    sD[a, b] += D[a, b]
                    swD[a, b] += wt * D[a, b]
            _exp((u[j, i, 0] - bg[i, 0]) * h, (u[j, i, 1] - bg[i, 1]) * h, (u[j, i, 2] - bg[i, 2]) * h, dr)
            for a in range(3):
                for b in range(3):
                    tmp[a, b] = D[a, 0] * dr[0, b] + D[a, 1] * dr[1, b] + D[a, 2] * dr[2, b]
            for a in range(3):
                for b in range(3):
                    D[a, b] = tmp[a, b]
                    C[a, b] += tmp[a, b]
        r0 = r[i].copy()
        # nominal state
        for a in range(3):
            acc_sum = r0[a, 0] * sa[0] + r0[a, 1] * sa[1] + r0[a, 2] * sa[2]
            acc_w = r0[a, 0] * swa[0] + r0[a, 1] * swa[1] + r0[a, 2] * swa[2]
            if a == 2:
                acc_sum += m * G_Z
                acc_w += (m * m / 2.0) * G_Z
            p[i, a] += (m * h) * v[i, a] + (h * h) * acc_w
            v[i, a] += h * acc_sum
        for a in range(3):
            for b in range(3):
                tmp[a, b] = r0[a, 0] * D[0, b] + r0[a, 1] * D[1, b] + r0[a, 2] * D[2, b]
        # one step of the polar iteration R (3 − RᵀR)/2 keeps R orthonormal against rounding
        for a in range(3):
            for b in range(3):
                s = 0.0
                for c in range(3):
                    s += tmp[c, a] * tmp[c, b]
                blk[a, b] = (1.5 if a == b else 0.0) - 0.5 * s
        for a in range(3):
            for b in range(3):
                r[i, a, b] = tmp[a, 0] * blk[0, b] + tmp[a, 1] * blk[1, b] + tmp[a, 2] * blk[2, b]
        # the error's transition F
        for a in range(15):
            for b in range(15):
                F[a, b] = 1.0 if a == b else 0.0
        for a in range(3):
            F[a, 3 + a] = m * h
        _skew_into(swa[0], swa[1], swa[2], sk)
        for a in range(3):
            for b in range(3):
                F[a, 6 + b] = -(h * h) * (r0[a, 0] * sk[0, b] + r0[a, 1] * sk[1, b] + r0[a, 2] * sk[2, b])
                F[a, 9 + b] = -(h * h) * (r0[a, 0] * swD[0, b] + r0[a, 1] * swD[1, b] + r0[a, 2] * swD[2, b])
                F[3 + a, 9 + b] = -h * (r0[a, 0] * sD[0, b] + r0[a, 1] * sD[1, b] + r0[a, 2] * sD[2, b])
                F[3 + a, 12 + b] = (h * h) * (
                    r0[a, 0] * fvbg[0, b] + r0[a, 1] * fvbg[1, b] + r0[a, 2] * fvbg[2, b]
                )
                F[6 + a, 6 + b] = D[b, a]
                F[6 + a, 12 + b] = -h * (D[0, a] * C[0, b] + D[1, a] * C[1, b] + D[2, a] * C[2, b])
        _skew_into(sa[0], sa[1], sa[2], sk)
        for a in range(3):
            for b in range(3):
                F[3 + a, 6 + b] = -h * (r0[a, 0] * sk[0, b] + r0[a, 1] * sk[1, b] + r0[a, 2] * sk[2, b])
        P = cov[i]
        for a in range(15):
            for b in range(15):
                s = 0.0
                for c in range(15):
                    s += F[a, c] * P[c, b]
                FP[a, b] = s
        for a in range(15):
            for b in range(a, 15):
                s = q[a, b]
                for c in range(15):
                    s += FP[a, c] * F[b, c]
                P[a, b] = s
                P[b, a] = s


@njit(cache=True)
def ins_update(
    p: np.ndarray,
    v: np.ndarray,
    r: np.ndarray,
    ba: np.ndarray,
    bg: np.ndarray,
    cov: np.ndarray,
    kinds: np.ndarray,
    z: np.ndarray,
    valid: np.ndarray,
    std: np.ndarray,
) -> None:
    """The Kalman update of n vehicles with K measurements of one step, in place
    (`reference.navigation.ins_update`).

    kinds (K,) KIND_*; z (K, n, 3) the values (the first ROWS[kind] entries used); valid (K, n) bool;
    std (K, n) each measurement's noise std per row. A vehicle's rows of a sample it did not get are
    left out.
    """
    n = p.shape[0]
    K_ = kinds.shape[0]
    rows_max = 0
    for k in range(K_):
        rows_max += 3 if kinds[k] <= KIND_USBL else 1
    H = np.zeros((rows_max, 15))
    y = np.zeros(rows_max)
    var = np.zeros(rows_max)
    for i in range(n):
        ri = r[i]
        M = 0
        for k in range(K_):
            if not valid[k, i]:
                continue
            kind = kinds[k]
            s2 = std[k, i] * std[k, i]
            if kind == KIND_DVL:
                vb0 = ri[0, 0] * v[i, 0] + ri[1, 0] * v[i, 1] + ri[2, 0] * v[i, 2]
                vb1 = ri[0, 1] * v[i, 0] + ri[1, 1] * v[i, 1] + ri[2, 1] * v[i, 2]
                vb2 = ri[0, 2] * v[i, 0] + ri[1, 2] * v[i, 1] + ri[2, 2] * v[i, 2]
                vb = (vb0, vb1, vb2)
                for a in range(3):
                    for c in range(15):
                        H[M + a, c] = 0.0
                    for b in range(3):
                        H[M + a, 3 + b] = ri[b, a]  # Rᵀ
                    y[M + a] = z[k, i, a] - vb[a]
                    var[M + a] = s2
                # [Rᵀv]× on δθ
                H[M + 0, 7], H[M + 0, 8] = -vb2, vb1
                H[M + 1, 6], H[M + 1, 8] = vb2, -vb0
                H[M + 2, 6], H[M + 2, 7] = -vb1, vb0
                M += 3
            elif kind == KIND_USBL:
                for a in range(3):
                    for c in range(15):
                        H[M + a, c] = 0.0
                    H[M + a, a] = 1.0
                    y[M + a] = z[k, i, a] - p[i, a]
                    var[M + a] = s2
                M += 3
            elif kind == KIND_DEPTH:
                for c in range(15):
                    H[M, c] = 0.0
                H[M, 2] = 1.0
                y[M] = z[k, i, 0] - p[i, 2]
                var[M] = s2
                M += 1
            else:  # heading
                c0, c1 = ri[0, 0], ri[1, 0]
                rho = max(c0 * c0 + c1 * c1, 1e-12)
                for c in range(15):
                    H[M, c] = 0.0
                H[M, 7] = -(c0 * ri[1, 2] - c1 * ri[0, 2]) / rho
                H[M, 8] = (c0 * ri[1, 1] - c1 * ri[0, 1]) / rho
                d = z[k, i, 0] - math.atan2(c1, c0)
                y[M] = (d + math.pi) % (2.0 * math.pi) - math.pi
                var[M] = s2
                M += 1
        if M == 0:
            continue
        P = cov[i]
        Hm = H[:M]
        PHt = P @ Hm.T  # (15, M)
        S = Hm @ PHt
        for a in range(M):
            S[a, a] += var[a]
        Kt = np.linalg.solve(S, PHt.T)  # (M, 15): Kᵀ = S⁻¹ H P
        Kg = Kt.T.copy()
        dx = Kg @ y[:M]
        IKH = -(Kg @ Hm)
        for a in range(15):
            IKH[a, a] += 1.0
        KR = Kg.copy()
        for b in range(M):
            for a in range(15):
                KR[a, b] *= var[b]
        Pn = IKH @ P @ IKH.T + KR @ Kg.T
        # the reset of the attitude error after injection: G = I − [½δθ]× on its block
        G = np.eye(15)
        hx, hy, hz = 0.5 * dx[6], 0.5 * dx[7], 0.5 * dx[8]
        G[6, 7], G[6, 8] = hz, -hy
        G[7, 6], G[7, 8] = -hz, hx
        G[8, 6], G[8, 7] = hy, -hx
        Pn = G @ Pn @ G.T
        for a in range(15):
            for b in range(a, 15):
                s = 0.5 * (Pn[a, b] + Pn[b, a])
                P[a, b] = s
                P[b, a] = s
        for a in range(3):
            p[i, a] += dx[a]
            v[i, a] += dx[3 + a]
            ba[i, a] += dx[9 + a]
            bg[i, a] += dx[12 + a]
        e = np.empty((3, 3))
        _exp(dx[6], dx[7], dx[8], e)
        rn = ri @ e
        for a in range(3):
            for b in range(3):
                r[i, a, b] = rn[a, b]


def warm_up() -> None:
    """Compile (or load) the kernels on small inputs of the types the filter passes."""
    n, m = 1, 2
    eye = np.eye(3).reshape(1, 3, 3).copy()
    z3 = np.zeros((n, 3))
    exp_so3(np.zeros((1, 3)), np.empty((1, 3, 3)))
    log_so3(eye, np.empty((1, 3)))
    p15 = np.eye(15).reshape(1, 15, 15)
    ins_propagate(z3.copy(), z3.copy(), eye.copy(), z3.copy(), z3.copy(), p15.copy(),
                  np.zeros((m, n, 6)), 0.01, np.zeros((15, 15)))  # fmt: skip
    ins_update(z3.copy(), z3.copy(), eye.copy(), z3.copy(), z3.copy(), p15.copy(),
               np.zeros(1, dtype=np.int64), np.zeros((1, n, 3)), np.ones((1, n), dtype=np.bool_),
               np.ones((1, n)))  # fmt: skip
