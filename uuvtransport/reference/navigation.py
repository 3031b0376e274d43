"""The navigation filter's equations, plainly in numpy: the oracle of `kernels.nav`.

The error-state Kalman filter of an inertial navigation system (Solà 2017, "Quaternion kinematics for
the error-state Kalman filter", §5-7; Farrell 2008, "Aided Navigation", ch. 11; Groves 2013,
"Principles of GNSS, Inertial, and Multisensor Integrated Navigation Systems", §14.1). Conventions:
world frame z up, gravity g = (0, 0, -9.81) m/s²; R body to world; the attitude error δθ in the body
frame, R_true = R·Exp(δθ); the error state δx = (δp, δv, δθ, δb_a, δb_g), true − estimate. Every
function takes a leading batch axis of n vehicles and returns new arrays.
"""

from __future__ import annotations

import numpy as np

__all__ = ["skew", "exp_so3", "log_so3", "ins_propagate", "ins_update", "GRAVITY"]

GRAVITY = np.array([0.0, 0.0, -9.81])
P_, V_, TH_, BA_, BG_ = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12), slice(12, 15)


def skew(w: np.ndarray) -> np.ndarray:
    """[w]× (..., 3, 3), such that [w]× x = w × x, for w (..., 3)."""
    out = np.zeros(w.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -w[..., 2], w[..., 1]
    out[..., 1, 0], out[..., 1, 2] = w[..., 2], -w[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -w[..., 1], w[..., 0]
    return out


def exp_so3(w: np.ndarray) -> np.ndarray:
    """Exp([w]×) = I + (sin θ/θ)[w]× + ((1 − cos θ)/θ²)[w]×², θ = |w| (Rodrigues), for w (..., 3) rad."""
    th = np.linalg.norm(w, axis=-1)
    safe = np.where(th < 1e-6, 1.0, th)
    a = np.where(th < 1e-6, 1.0 - th**2 / 6.0, np.sin(safe) / safe)
    b = np.where(th < 1e-6, 0.5 - th**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    k = skew(w)
    return np.eye(3) + a[..., None, None] * k + b[..., None, None] * (k @ k)


def log_so3(r: np.ndarray) -> np.ndarray:
    """w (..., 3) with Exp(w) = r: θ = acos((tr r − 1)/2), w = θ/(2 sin θ)·(r₃₂ − r₂₃, r₁₃ − r₃₁,
    r₂₁ − r₁₂)."""
    th = np.arccos(np.clip((np.trace(r, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0))
    v = np.stack([r[..., 2, 1] - r[..., 1, 2], r[..., 0, 2] - r[..., 2, 0], r[..., 1, 0] - r[..., 0, 1]], -1)
    safe = np.where(th < 1e-6, 1.0, th)
    return np.where(th < 1e-6, 0.5 + th**2 / 12.0, safe / (2.0 * np.sin(safe)))[..., None] * v


def ins_propagate(p, v, r, ba, bg, cov, u, h, q):  # noqa: ANN001, ANN201 - the kernel's arrays
    """One filter step of m IMU samples u (m, n, 6) (gyro rad/s, accelerometer m/s²) of h s each.

    Sample j turns the body by Exp((ω_j − b_g)·h) and accelerates it by R_j(f_j − b_a) + g, R_j its
    attitude at the sample's start (an IMU's Δθ, Δv over its interval): with D_j the turn from the step's
    start to sample j (D_0 = I), R_j = R₀D_j and, over the step,
        v' = v + h Σ_j (R₀D_j a_j + g),   p' = p + m h v + h² Σ_j (m − j − ½)(R₀D_j a_j + g),   R' = R₀D_m.
    The error's transition F sums the samples' (δv̇ = −R[a]×δθ − Rδb_a, δθ̇ = −[ω]×δθ − δb_g, using
    R_j[a]×D_jᵀ = R₀[D_j a]×); P' = F P Fᵀ + q.

    Returns: (p, v, r, cov) new.
    """
    m, n = u.shape[0], u.shape[1]
    w = u[:, :, :3] - bg
    a = u[:, :, 3:] - ba
    drs = exp_so3(w * h)
    D = np.empty((m + 1, n, 3, 3))
    D[0] = np.eye(3)
    for j in range(m):
        D[j + 1] = D[j] @ drs[j]
    Da = np.einsum("mnij,mnj->mni", D[:m], a)
    wts = (m - np.arange(m) - 0.5)[:, None, None]
    sa, swa = Da.sum(axis=0), (wts * Da).sum(axis=0)
    acc_sum = np.einsum("nij,nj->ni", r, sa) + m * GRAVITY
    acc_w = np.einsum("nij,nj->ni", r, swa) + (m * m / 2.0) * GRAVITY
    p2 = p + (m * h) * v + (h * h) * acc_w
    v2 = v + h * acc_sum
    r2 = r @ D[m]
    r2 = r2 @ (1.5 * np.eye(3) - 0.5 * (np.swapaxes(r2, -1, -2) @ r2))  # one polar step: orthonormal
    sD = D[:m].sum(axis=0)
    swD = (wts[..., None] * D[:m]).sum(axis=0)
    C = np.cumsum(D[1:], axis=0)  # D_1 + ... + D_(j+1)
    Cm = np.concatenate([np.zeros((1, n, 3, 3)), C[:-1]], axis=0)  # D_1 + ... + D_j
    Dm_t = np.swapaxes(D[m], -1, -2)
    F = np.broadcast_to(np.eye(15), (n, 15, 15)).copy()
    F[:, P_, V_] = np.eye(3) * (m * h)
    F[:, P_, TH_] = -(h * h) * (r @ skew(swa))
    F[:, P_, BA_] = -(h * h) * (r @ swD)
    F[:, V_, TH_] = -h * (r @ skew(sa))
    F[:, V_, BA_] = -h * (r @ sD)
    F[:, V_, BG_] = (h * h) * (r @ (skew(Da) @ Cm).sum(axis=0))
    F[:, TH_, TH_] = Dm_t
    F[:, TH_, BG_] = -h * (Dm_t @ C[-1])
    return p2, v2, r2, F @ cov @ np.swapaxes(F, -1, -2) + q


def ins_update(p, v, r, ba, bg, cov, kinds, z, valid, std):  # noqa: ANN001, ANN201 - the kernel's arrays
    """The Kalman update with K measurements of one step (kinds (K,): 0 DVL, 1 USBL, 2 depth, 3 heading).

    DVL: z = Rᵀv, H_v = Rᵀ, H_θ = [Rᵀv]×. USBL: z = p, H_p = I. Depth: z = p_z. Heading:
    z = φ = atan2(R₂₁, R₁₁), H_θ = dφ/dδθ (the first column of R moves by R e₂ δθ_z − R e₃ δθ_y), the
    innovation wrapped to [-π, π). Rows of samples a vehicle did not get are left out. K = P Hᵀ S⁻¹,
    S = H P Hᵀ + R; δx = K y injected into the nominal state (R ← R Exp(δθ)); Joseph form
    P = (I − KH) P (I − KH)ᵀ + K R Kᵀ, then the reset G = I − [½δθ]× on the attitude block (Solà eq. 287).

    Returns: (p, v, r, ba, bg, cov) new.
    """
    p, v, r, ba, bg, cov = (np.array(x, dtype=float) for x in (p, v, r, ba, bg, cov))
    for i in range(p.shape[0]):
        Hs, ys, vs = [], [], []
        for k, kind in enumerate(kinds):
            if not valid[k, i]:
                continue
            ri = r[i]
            s2 = std[k, i] ** 2
            if kind == 0:
                vb = ri.T @ v[i]
                H = np.zeros((3, 15))
                H[:, V_] = ri.T
                H[:, TH_] = skew(vb)
                Hs.append(H)
                ys.append(z[k, i] - vb)
                vs.append(np.full(3, s2))
            elif kind == 1:
                H = np.zeros((3, 15))
                H[:, P_] = np.eye(3)
                Hs.append(H)
                ys.append(z[k, i] - p[i])
                vs.append(np.full(3, s2))
            elif kind == 2:
                H = np.zeros((1, 15))
                H[0, 2] = 1.0
                Hs.append(H)
                ys.append(z[k, i, :1] - p[i, 2:3])
                vs.append(np.full(1, s2))
            else:
                c0, c1 = ri[0, 0], ri[1, 0]
                rho = max(c0 * c0 + c1 * c1, 1e-12)
                H = np.zeros((1, 15))
                H[0, 7] = -(c0 * ri[1, 2] - c1 * ri[0, 2]) / rho
                H[0, 8] = (c0 * ri[1, 1] - c1 * ri[0, 1]) / rho
                Hs.append(H)
                ys.append((z[k, i, :1] - np.arctan2(c1, c0) + np.pi) % (2 * np.pi) - np.pi)
                vs.append(np.full(1, s2))
        if not Hs:
            continue
        H, y, Rm = np.vstack(Hs), np.concatenate(ys), np.diag(np.concatenate(vs))
        P = cov[i]
        S = H @ P @ H.T + Rm
        K = P @ H.T @ np.linalg.inv(S)
        dx = K @ y
        IKH = np.eye(15) - K @ H
        P = IKH @ P @ IKH.T + K @ Rm @ K.T
        G = np.eye(15)
        G[TH_, TH_] -= skew(0.5 * dx[TH_])
        P = G @ P @ G.T
        cov[i] = 0.5 * (P + P.T)
        p[i] += dx[P_]
        v[i] += dx[V_]
        r[i] = r[i] @ exp_so3(dx[TH_])
        ba[i] += dx[BA_]
        bg[i] += dx[BG_]
    return p, v, r, ba, bg, cov
