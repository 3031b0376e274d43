"""The paper's rigidity-graph adaptive backstepping law with an NN disturbance estimator (method.md §1-§4)."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from uuvtransport.control.interface import (
    ALL_VEHICLES,
    N_VEHICLES,
    PAYLOAD_NODE,
    Command,
    Measurement,
    Reference,
    VehicleDesign,
)
from uuvtransport.kernels.law import tick_kernel, warm_up

__all__ = [
    "PaperGains",
    "design_phi",
    "hand_matrix",
    "hand_jacobians",
    "hand_dynamics",
    "regressor",
    "solve_pseudo_inverse",
    "reference_velocity",
    "orientation_velocity",
    "DirtyDerivative",
    "lyapunov",
    "LawOutput",
    "AdaptiveNNLaw",
    "AdaptiveNNController",
]


# Index tables for `_frames`: base = (cθ, sθ, cφ, sφ, θ̇, φ̇, 1/(L c̃θ), icd, 1, 0), indices 0..9.
# Every entry of F, S and SΩ + Ṡ is ± (a 1/L factor) × a product of three of these, so all 27 are made by
# one gather and two products. Entries 0-8: F row-major, rows e1, e2, e3 = (cθcφ, cθsφ, sθ),
# (-sθcφ, -sθsφ, cθ), (-sφ, cφ, 0). Entries 9-17: S = diag(1, 1/L, 1/(L c̃θ)) row-major (zeros off the
# diagonal). Entries 18-26: SΩ + Ṡ row-major, [0, θ̇, φ̇cθ], [-θ̇/L, 0, -φ̇sθ/L],
# [-φ̇cθ/(L c̃θ), φ̇sθ/(L c̃θ), icd]. (The signs and 1/L factors are in `_coefficients`.)
_FRAME_IDX = np.array(
    [
        [0, 0, 1, 1, 1, 0, 3, 2, 9] + [8, 9, 9, 9, 8, 9, 9, 9, 6] + [9, 4, 5, 4, 9, 5, 5, 5, 7],
        [2, 3, 8, 2, 3, 8, 8, 8, 9] + [8, 8, 8, 8, 8, 8, 8, 8, 8] + [9, 8, 0, 8, 9, 1, 0, 1, 8],
        [8, 8, 8, 8, 8, 8, 8, 8, 8] + [8, 8, 8, 8, 8, 8, 8, 8, 8] + [9, 8, 8, 8, 9, 8, 6, 6, 8],
    ]
)


@functools.lru_cache(maxsize=8)
def _coefficients(L: float) -> np.ndarray:
    """(27,) signs and 1/L factors of F, S and SΩ + Ṡ for `_frames` (cached: L is fixed per design)."""
    il = 1.0 / L
    c = np.array(
        [1.0, 1.0, 1.0, -1.0, -1.0, 1.0, -1.0, 1.0, 0.0]
        + [1.0, 0.0, 0.0, 0.0, il, 0.0, 0.0, 0.0, 1.0]
        + [0.0, 1.0, 1.0, -il, 0.0, -il, -1.0, 1.0, 1.0]
    )
    c.flags.writeable = False
    return c


@dataclass(frozen=True)
class PaperGains:
    """The gains of Theorem 1 (eq. 46-50), defaults from the paper's Sec. 5.

    Attributes:
        k_a: velocity-error gain k_a, N·s/m (eq. 46).
        k_v: distance-error gain k_v, 1/s per m² of z (eq. 47).
        k_m: waypoint gain k_m, 1/s (eq. 48).
        k_c: NN weight leakage k_c, s/m (eq. 50).
        lam: Λ = lam·I, the parameter adaptation gain (eq. 49).
        s: S = s·I, the NN weight metric (eq. 50).
        phi_hat0: initial value of every entry of ϕ̂.
        w_hat0: initial value of every entry of Ŵ.
        k_o: orientation gain, 1/s: a trivial-motion addition to eq. 47, 0 in the paper (reference_velocity).
    """

    k_a: float = 5.0
    k_v: float = 1.0
    k_m: float = 0.5
    k_c: float = 1.0
    lam: float = 10.0
    s: float = 1.0
    phi_hat0: float = 0.0
    w_hat0: float = 0.0
    k_o: float = 0.0


def design_phi(design: VehicleDesign) -> np.ndarray:
    """The true parameter vector ϕ of eq. 9 for a design, in method.md §1's order.

    Returns:
        (12,) (m, I1, I2, D̄11, D̄12, D̄13, D̄21, D̄22, D̄23, D̄31, D̄32, D̄33), SI units.
    """
    d = np.asarray(design.damping, dtype=float).reshape(9)
    return np.concatenate([[design.mass_kg, design.inertia_pitch_kgm2, design.inertia_yaw_kgm2], d])


def hand_matrix(theta: np.ndarray, phi: np.ndarray, L: float) -> np.ndarray:
    """A = [e1 | L e2 | L cθ e3] of eq. 4, with ṗ = A η.

    Args:
        theta, phi: (k,) pitch and heading, rad.
        L: hand offset, m.

    Returns:
        (k, 3, 3) A; its columns are e1, L e2, L cθ e3.
    """
    ct, st, cp, sp = np.cos(theta), np.sin(theta), np.cos(phi), np.sin(phi)
    A = np.zeros((theta.shape[0], 3, 3))
    A[:, 0, 0], A[:, 1, 0], A[:, 2, 0] = ct * cp, ct * sp, st
    A[:, 0, 1], A[:, 1, 1], A[:, 2, 1] = -L * st * cp, -L * st * sp, L * ct
    A[:, 0, 2], A[:, 1, 2] = -L * ct * sp, L * ct * cp
    return A


def hand_jacobians(
    theta: np.ndarray,
    phi: np.ndarray,
    theta_dot: np.ndarray,
    phi_dot: np.ndarray,
    L: float,
    cos_floor: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """J = A⁻¹ (eq. 5, 6) and its analytic time derivative J̇, with a floor on |cos θ|.

    J's rows are e1ᵀ, e2ᵀ/L and e3ᵀ/(L c̃θ), where c̃θ = sign(cθ)·max(|cθ|, cos_floor).
    The floor keeps J finite as θ → ±90° (where the true J is singular): inside
    |cθ| ≥ cos_floor J is exact; beyond it the third row is held at its value on the
    floor's boundary, so the law under-models the yaw-channel inertia and damping of
    a steeply pitched vehicle instead of dividing by ~0. On the floored side
    d(1/c̃θ)/dt = 0, and J̇ is the derivative of the floored J.

    J̇ uses ė1 = θ̇ e2 + φ̇ cθ e3, ė2 = -θ̇ e1 - φ̇ sθ e3, ė3 = -φ̇ (cφ, sφ, 0) and
    d(1/cθ)/dt = sθ θ̇ / cθ².

    Args:
        theta, phi: (k,) pitch and heading, rad.
        theta_dot, phi_dot: (k,) their rates, rad/s.
        L: hand offset, m.
        cos_floor: the floor on |cos θ| (0 disables it).

    Returns:
        J, J̇: each (k, 3, 3), rows as above (1/m and 1/(m·s) in the angular rows).
    """
    _, JJ, _ = _frames(theta, phi, theta_dot, phi_dot, L, cos_floor)
    return JJ[:, 0:3], JJ[:, 3:6]


def _frames(
    theta: np.ndarray,
    phi: np.ndarray,
    theta_dot: np.ndarray,
    phi_dot: np.ndarray,
    L: float,
    cos_floor: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The frame F = [e1ᵀ; e2ᵀ; e3ᵀ] (k, 3, 3), [J; J̇] (k, 6, 3) and cos θ (k,), with few numpy calls.

    J = S F with S = diag(1, 1/L, 1/(L c̃θ)); the frame rotates as Ḟ = Ω F with the
    skew Ω = [[0, θ̇, φ̇ cθ], [-θ̇, 0, -φ̇ sθ], [-φ̇ cθ, φ̇ sθ, 0]] (from ė1, ė2, ė3 above),
    so J̇ = (S Ω + Ṡ) F with Ṡ = diag(0, 0, d(1/c̃θ)/dt / L), and [J; J̇] = [S; SΩ + Ṡ] F is one product
    (S's zeros add exactly, so J is the same numbers as S's diagonal times F's rows).
    """
    # Every entry of F, S and SΩ + Ṡ is ± a product of a few of the per-vehicle scalars in `base`, so all
    # three are built by one gather and two products instead of ~20 separate array expressions (the hot
    # path: at k = 4 each numpy call costs ~1 µs whatever its size).
    k = theta.shape[0]
    base = np.empty((k, 10))
    ang = base[:, 0:4:2]  # columns cθ, cφ, then sθ, sφ
    ang[:, 0], ang[:, 1] = theta, phi
    np.sin(ang, out=base[:, 1:4:2])
    np.cos(ang, out=ang)
    ct, st = base[:, 0], base[:, 1]
    base[:, 4], base[:, 5] = theta_dot, phi_dot
    base[:, 8:10] = _ONE_ZERO
    ok = np.abs(ct) >= cos_floor
    # d(1/c̃θ)/dt / L = sθ θ̇ / (L cθ²), zero where the floor holds c̃θ constant
    if np.count_nonzero(ok) == k:  # no floor active (the usual case): two np.where saved
        np.divide(1.0, L * ct, out=base[:, 6])
        np.divide(st * theta_dot * base[:, 6], ct, out=base[:, 7])
    else:
        c = np.where(ok, ct, np.copysign(cos_floor, ct))
        np.divide(1.0, L * c, out=base[:, 6])
        base[:, 7] = np.where(ok, st * theta_dot * base[:, 6] / c, 0.0)
    g = base[:, _FRAME_IDX]  # (k, 3, 27)
    e = _coefficients(float(L)) * g[:, 0] * g[:, 1] * g[:, 2]  # (k, 27)
    F = e[:, 0:9].reshape(k, 3, 3)
    JJ = e[:, 9:27].reshape(k, 6, 3) @ F
    return F, JJ, ct.copy()


_ONE_ZERO = np.array([1.0, 0.0])
_ONE_ZERO.flags.writeable = False


def hand_dynamics(
    theta: np.ndarray, phi: np.ndarray, eta: np.ndarray, design: VehicleDesign, cos_floor: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The hand-point Euler-Lagrange matrices M = JᵀM̄J, C = JᵀM̄J̇, D = JᵀD̄J (eq. 7, 8).

    Args:
        theta, phi: (k,) pitch and heading, rad.
        eta: (k, 3) η = (v, θ̇, φ̇); θ̇ and φ̇ enter J̇.
        design: M̄ = diag(m, I1, I2) and D̄ from it.
        cos_floor: floor on |cos θ| inside J (see `hand_jacobians`).

    Returns:
        M (kg), C (kg/s), D (kg/s): each (k, 3, 3).
    """
    J, Jd = hand_jacobians(theta, phi, eta[:, 1], eta[:, 2], design.hand_offset_m, cos_floor)
    m_bar = np.array([design.mass_kg, design.inertia_pitch_kgm2, design.inertia_yaw_kgm2])
    d_bar = np.asarray(design.damping, dtype=float)
    Jt = J.transpose(0, 2, 1)
    M = Jt @ (m_bar[None, :, None] * J)
    C = Jt @ (m_bar[None, :, None] * Jd)
    D = Jt @ (d_bar[None] @ J)
    return M, C, D


def regressor(
    J: np.ndarray, Jd: np.ndarray, p_dot: np.ndarray, mu: np.ndarray, mu_dot: np.ndarray
) -> np.ndarray:
    """The regressor Y(p, ṗ, μ, μ̇) of eq. 9 with Y ϕ = M μ̇ + C μ + D ṗ (method.md §1).

    With a = J μ̇ + J̇ μ, b = J ṗ and j_k the k-th row of J:
    Y = [a1 j1, a2 j2, a3 j3, b1 j1, b2 j1, b3 j1, b1 j2, ..., b3 j3].

    Args:
        J, Jd: (k, 3, 3) from `hand_jacobians`.
        p_dot: (k, 3) hand-point velocity, m/s.
        mu: (k, 3) μ, m/s.
        mu_dot: (k, 3) μ̇, m/s².

    Returns:
        (k, 3, 12) Y.
    """
    a = (J @ mu_dot[:, :, None] + Jd @ mu[:, :, None])[:, :, 0]
    b = (J @ p_dot[:, :, None])[:, :, 0]
    Jt = J.transpose(0, 2, 1)  # Jt[k, r, c] = (j_c)_r
    k = J.shape[0]
    Y = np.empty((k, 3, 12))
    Y[:, :, 0:3] = Jt * a[:, None, :]
    Y[:, :, 3:12] = (Jt[:, :, :, None] * b[:, None, None, :]).reshape(k, 3, 9)
    return Y


def solve_pseudo_inverse(R: np.ndarray, x: np.ndarray, rcond: float = 1e-8) -> tuple[np.ndarray, bool]:
    """R⁺ x = Rᵀ (R Rᵀ)⁻¹ x by a linear solve (eq. 47), guarded against a degenerate framework.

    R Rᵀ loses rank when the framework degenerates (e.g. all nodes coplanar or
    collinear, or coincident nodes). It is flagged degenerate when its smallest
    eigenvalue is below `rcond` times its largest; then a Tikhonov term
    rcond·λ_max·I is added before the solve (damped least squares), which bounds
    |R⁺x| by |x| / (2 sqrt(rcond λ_max)) instead of letting it blow up, at the
    price of not meeting R v = x exactly along the lost directions.

    Args:
        R: (m, 3n) rigidity matrix, m.
        x: (m,) right-hand side, m²/s.
        rcond: relative eigenvalue threshold.

    Returns:
        (3n,) R⁺x (m/s), and whether R Rᵀ was degenerate.
    """
    G = R @ R.T
    if G.shape[0] == 0:
        return np.zeros(R.shape[1]), False
    y, degenerate = _solve_gram(G, x, rcond)
    return R.T @ y, degenerate


def _solve_gram(G: np.ndarray, x: np.ndarray, rcond: float) -> tuple[np.ndarray, bool]:
    """(R Rᵀ)⁻¹ x for the Gram matrix G = R Rᵀ (m, m), m ≥ 1, flagged and damped as `solve_pseudo_inverse`.

    A cheap certificate first (eigvalsh costs as much as the rest of the solve): G is positive
    semi-definite, so λ_max ≤ tr G and λ_min ≥ 1 / |G⁻¹|_F; 1 / |G⁻¹|_F > rcond · tr G therefore proves
    λ_min > rcond · λ_max, i.e. "not degenerate", the decision the eigenvalues would give. Only when the
    certificate fails (near degenerate, or G singular) are the eigenvalues computed and the decision taken
    exactly as before.
    """
    try:
        Gi = np.linalg.inv(G)
    except np.linalg.LinAlgError:
        Gi = None
    if Gi is not None:
        gi = Gi.reshape(-1)
        bound = rcond * max(float(G.trace()), 1e-300)
        if float(gi @ gi) * (bound * bound) < 1.0:  # |G⁻¹|_F < 1 / (rcond tr G); NaN and inf fail
            return Gi @ x, False
    lam = np.linalg.eigvalsh(G)
    degenerate = bool(lam[0] <= rcond * max(lam[-1], 1e-300))
    if degenerate:
        G = G + (rcond * max(lam[-1], 1.0)) * np.eye(G.shape[0])
    return np.linalg.solve(G, x), degenerate


def reference_velocity(
    p: np.ndarray,
    edges: np.ndarray,
    d: np.ndarray,
    d_dot: np.ndarray,
    waypoint: np.ndarray,
    waypoint_vel: np.ndarray,
    leader: int,
    k_v: float,
    k_m: float,
    shape: np.ndarray | None = None,
    k_o: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]:
    """The fictitious hand velocity v_f of eq. 47-48 for all nodes.

    z_ij = |p_i - p_j|² - d_ij², dv_ij = d_ij ḋ_ij,
    v_d = 1_n ⊗ (v_v + k_m (p_v - p_leader))            (eq. 48)
    v_f = R⁺(p) (-k_v z + dv) + v_d                      (eq. 47)

    Orientation (an addition, k_o = 0 gives the paper's law): distances fix the formation's
    shape but not its orientation, and a rotation of the whole framework is a trivial motion
    that eq. 47-48 never corrects (R maps it to zero). In the idealised plant nothing excites
    it; with cables and drag the framework tilts back while towing (the payload trails), the
    rear vehicle's cable turns nearly vertical and takes most of the load, and that vehicle must
    pitch to its guard to lift it. With k_o > 0 every node also gets the rigid rotation
    (`orientation_velocity`) that best fits k_o (p_leader + p*_i - p_i), the offsets of the
    nodes from their desired places relative to the measured leader. Being a trivial motion of
    the current framework it turns the framework back towards level without fighting the
    distance term (a plain k_o-weighted offset did: it left standing edge errors while the
    payload swung) and without moving it, so translation stays with e_v.

    Args:
        p: (n, 3) node positions, m.
        edges: (m, 2) int node pairs.
        d, d_dot: (m,) desired lengths (m) and rates (m/s).
        waypoint, waypoint_vel: (3,) p_v (m) and v_v (m/s).
        leader: index of the leader (payload) node.
        k_v, k_m: gains.

    Returns:
        v_f (n, 3) m/s, z (m,) m², R (m, 3n) m, the edge lengths |p_i - p_j| (m,) m, and whether
        R Rᵀ was degenerate.
    """
    return _reference_velocity(
        p,
        edges,
        d,
        d_dot,
        waypoint,
        waypoint_vel,
        leader,
        k_v,
        k_m,
        shape,
        k_o,
        _edge_tables(edges, p.shape[0]),
    )


def _edge_tables(edges: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Index tables that build R(p) for a fixed edge set with one gather, one subtraction and one scatter.

    Returns:
        gather (2, 2m): p[gather[0]] - p[gather[1]] stacks the edge vectors p_i - p_j over the reversed
        ones p_j - p_i (exactly their negation); scatter (6m,): where those land in the flattened (m, 3n) R,
        R[k, 3i:3i+3] = p_i - p_j and then R[k, 3j:3j+3] = -(p_i - p_j), as `rigidity_matrix` writes them.
    """
    e0, e1 = edges[:, 0], edges[:, 1]
    gather = np.array([np.concatenate([e0, e1]), np.concatenate([e1, e0])], dtype=np.intp)
    row0 = np.arange(edges.shape[0]) * (3 * n)
    node = np.concatenate([row0 + 3 * e0, row0 + 3 * e1])
    scatter = (node[:, None] + np.arange(3)).reshape(-1).astype(np.intp)
    return gather, scatter


def _reference_velocity(
    p: np.ndarray,
    edges: np.ndarray,
    d: np.ndarray,
    d_dot: np.ndarray,
    waypoint: np.ndarray,
    waypoint_vel: np.ndarray,
    leader: int,
    k_v: float,
    k_m: float,
    shape: np.ndarray | None,
    k_o: float,
    tables: tuple[np.ndarray, np.ndarray],
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]:
    """`reference_velocity` with the edge set's `_edge_tables` given (the law caches them per edge set)."""
    gather, scatter = tables
    m, n = edges.shape[0], p.shape[0]
    pp = p[gather]
    dd = pp[0] - pp[1]  # (2m, 3): p_i - p_j, then p_j - p_i
    # R(p) as `rigidity_matrix` builds it (the same numbers), from the edge vectors already at hand
    R = np.zeros(m * 3 * n)
    R[scatter] = dd.reshape(-1)
    R = R.reshape(m, 3 * n)
    diff = dd[:m]
    dist2 = (diff * diff).sum(axis=1)
    z = dist2 - d * d
    y, degenerate = solve_pseudo_inverse(R, d * d_dot - k_v * z)
    v_d = waypoint_vel + k_m * (waypoint - p[leader])
    v_f = y.reshape(p.shape) + v_d
    if shape is not None and k_o > 0.0:
        v_f += orientation_velocity(p, k_o * (p[leader] + shape - p))
    return v_f, z, R, np.sqrt(dist2), degenerate


def orientation_velocity(p: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The rigid rotation of the framework about its centroid that best fits the velocity field u.

    ω minimises Σ_i |ω × r_i - (u_i - ū)|² with r_i = p_i - p̄: ω = I⁻¹ Σ_i r_i × (u_i - ū), I the
    framework's unit-mass inertia tensor Σ_i (|r_i|² 1 - r_i r_iᵀ). The result ω × r_i is a trivial
    motion of the current framework (R(p) v = 0 exactly), so it turns the framework without fighting
    the distance term of eq. 47 and without moving it (translation stays with eq. 48).

    Args:
        p: (n, 3) node positions, m; not all on one line.
        u: (n, 3) velocity field to fit, m/s.

    Returns:
        (n, 3) velocities ω × r_i, m/s.
    """
    # the 3x3 solve by the adjugate in floats: np.linalg.solve and np.cross cost more than the algebra
    r = p - p.sum(axis=0) * (1.0 / p.shape[0])
    (a00, a01, a02), (_, a11, a12), (_, _, a22) = (r.T @ r).tolist()
    # Σ r_i × (u_i - ū) = Σ r_i × u_i since Σ r_i = 0: the antisymmetric part of rᵀ u
    (_, m01, m02), (m10, _, m12), (m20, m21, _) = (r.T @ u).tolist()
    bx, by, bz = m12 - m21, m20 - m02, m01 - m10
    tr = a00 + a11 + a22
    i00, i11, i22, i01, i02, i12 = tr - a00, tr - a11, tr - a22, -a01, -a02, -a12
    c00, c01, c02 = i11 * i22 - i12 * i12, i02 * i12 - i01 * i22, i01 * i12 - i02 * i11
    c11, c12, c22 = i00 * i22 - i02 * i02, i01 * i02 - i00 * i12, i00 * i11 - i01 * i01
    det = i00 * c00 + i01 * c01 + i02 * c02
    wx = (c00 * bx + c01 * by + c02 * bz) / det
    wy = (c01 * bx + c11 * by + c12 * bz) / det
    wz = (c02 * bx + c12 * by + c22 * bz) / det
    # ω × r_i as the row r_i times the matrix below
    return r @ np.array([[0.0, wz, -wy], [-wz, 0.0, wx], [wy, -wx, 0.0]])


class DirtyDerivative:
    """v̇ estimated as a backward difference through a first-order low-pass of time constant T.

    Discrete form of the washout s/(T s + 1): the state y follows the input with
    y ← y + α (x - y), α = 1 - exp(-dt/T), and the derivative is (x - y_prev)·α/dt
    (which tends to (x - y)/T for dt ≪ T). For a signal with bounded second
    derivative it lags the true derivative by about T. The first call (and the
    first after `reset`) returns zeros and seeds y with x, so a controller's start
    produces no spike.

    Args:
        tau_s: T, s.
    """

    def __init__(self, tau_s: float) -> None:
        if tau_s <= 0.0:
            raise ValueError(f"the filter time constant must be positive, got {tau_s}")
        self.tau_s = float(tau_s)
        self._y: np.ndarray | None = None
        self._dt, self._gain = 0.0, 0.0

    def reset(self) -> None:
        """Forget the filter state."""
        self._y = None

    def update(self, x: np.ndarray, dt: float) -> np.ndarray:
        """Feed the sample x (any shape) taken dt seconds after the previous one; return dx/dt."""
        if self._y is None or dt <= 0.0:
            self._y = np.array(x, dtype=float)
            return np.zeros_like(self._y)
        if dt != self._dt:
            self._dt, self._gain = dt, -np.expm1(-dt / self.tau_s)
        alpha = self._gain
        delta = x - self._y
        self._y = self._y + alpha * delta
        return delta * (alpha / dt)


def lyapunov(
    z: np.ndarray,
    v_tilde: np.ndarray,
    M: np.ndarray,
    phi_tilde: np.ndarray,
    w_tilde: np.ndarray,
    gains: PaperGains,
) -> float:
    """W_total of eq. 43: ¼ zᵀz + ½ ṽᵀ M ṽ + ½ ϕ̃ᵀ Λ⁻¹ ϕ̃ + ½ tr(W̃ᵀ S W̃).

    The ¼ comes from W_ij = ¼ β_ij² (eq. 36-37) with β = z.

    Args:
        z: (m,) z, m².
        v_tilde: (k, 3) ṽ of the nodes in the sum, m/s.
        M: (k, 3, 3) their hand-point inertias, kg.
        phi_tilde: (k, 12) ϕ - ϕ̂.
        w_tilde: (k, L, 3) W - Ŵ.
        gains: Λ = lam·I, S = s·I.

    Returns:
        W_total (units mixed, as in the paper).
    """
    return float(
        0.25 * z @ z
        + 0.5 * np.einsum("ki,kij,kj->", v_tilde, M, v_tilde)
        + 0.5 * np.sum(phi_tilde**2) / gains.lam
        + 0.5 * gains.s * np.sum(w_tilde**2)
    )


@dataclass(slots=True)
class LawOutput:
    """One tick of `AdaptiveNNLaw` (k = number of actuated nodes, n = all nodes, m = edges used).

    Attributes:
        tau_bar: (k, 3) clipped actuator inputs (surge N, pitch N·m, yaw N·m).
        tau_hand: (k, 3) hand-point force that tau_bar realises, N.
        tau_law: (k, 3) the unclipped τ of eq. 46, N.
        v_f: (n, 3) fictitious velocity (eq. 47), m/s.
        v_f_dot: (n, 3) its estimated derivative, m/s².
        v_tilde: (n, 3) ṽ = v - v_f (eq. 39), m/s.
        z: (m,) z, m².
        edge_error: (m,) e_ij = |p_i - p_j| - d_ij, m.
        edge_mask: (m_in,) which of the reference's edges were used.
        disturbance: (k, 3) the NN's estimate τ̂_w = Ŵᵀψ(Vᵀχ), N.
        saturated: (k,) whether the vehicle's command was clipped or pitch-guarded.
        degenerate: whether R Rᵀ was near singular this tick.
    """

    tau_bar: np.ndarray
    tau_hand: np.ndarray
    tau_law: np.ndarray
    v_f: np.ndarray
    v_f_dot: np.ndarray
    v_tilde: np.ndarray
    z: np.ndarray
    edge_error: np.ndarray
    edge_mask: np.ndarray
    disturbance: np.ndarray
    saturated: np.ndarray
    degenerate: bool


class AdaptiveNNLaw:
    """Theorem 1 (eq. 46-50) over n nodes, of which those in `actuated` have thrusters.

    Per tick, for node positions p and velocities v (n, 3):

        v_f = R⁺(p)(-k_v z + dv) + 1_n ⊗ (v_v + k_m e_v)     (eq. 47, 48)
        ṽ   = v - v_f                                          (eq. 39)
        τ_i = -k_a ṽ_i + Y_i ϕ̂_i - (Rᵀz)_i - Ŵ_iᵀ ψ(V_iᵀ χ_i)   (eq. 46)
        ϕ̂̇_i = -Λ Y_iᵀ ṽ_i                                     (eq. 49)
        Ŵ̇_i = S⁻¹ (ψ_i ṽ_iᵀ - k_c |ṽ_i| Ŵ_i)                   (eq. 50)

    with Y_i = Y(p_i, ṗ_i, v_f,i, v̇_f,i) (eq. 9) and τ̄_i = A_iᵀ τ_i. The rows of τ,
    ϕ̂ and Ŵ exist only for actuated nodes; unactuated nodes (the payload) still
    enter R, z, v_f and e_v through their measured p and v. ϕ̂ and Ŵ are
    integrated by explicit Euler with the tick's dt. The norm in eq. 50 is each
    vehicle's own |ṽ_i| (a decentralised choice; the leakage argument of eq. 51-54
    holds term by term).

    Choices the paper leaves open, made here:
      - v̇_f: `DirtyDerivative` with time constant `vf_filter_tau_s` on the stacked
        v_f (a filtered backward difference, lag ≈ T); reset when the edge set changes.
      - NN inputs (method.md §4), a = 9, χ_i = (1, (p_i - p_leader)/ℓ_p, ṗ_i/ℓ_v, ṽ_i/ℓ_v)
        with ℓ_p = `nn_length_scale_m` (2 m, the formation's size) and
        ℓ_v = `nn_speed_scale_mps` (1 m/s). Positions are taken relative to the
        payload node so that χ stays O(1) however far (50 m+) the formation travels,
        and the cable's pull depends on exactly that relative geometry. V_i is
        drawn U[-1, 1] from the seed, so each preactivation is O(1) and the
        sigmoids work in their graded range. Hidden nodes L = 3n - 6 (9 for n = 5).
      - Cos floor: J uses |cθ| ≥ `cos_floor` (default cos(design.max_pitch_rad)),
        see `hand_jacobians`.
      - Pitch guard: once |θ| exceeds `design.max_pitch_rad - pitch_margin_rad`, the
        pitch torque is replaced by whichever of the law's command and the restoring
        PD τ̄_2 = -k_p (θ - θ_guard sign θ) - k_d θ̇ pitches the vehicle back towards
        level (min for nose up, max for nose down): the law may pitch it back harder than the
        PD, never less. The margin defaults to 0 (guard at the limit): a 10° margin guarded
        so often in the idealised test that (with frozen adaptation) one seed took > 5 s.
      - Saturation: τ̄ is clipped to the design limits componentwise; a vehicle whose
        command was clipped or pitch-guarded has its ϕ̂ and Ŵ frozen for that tick
        (`freeze_when_saturated`), since eq. 49-50 would otherwise integrate a ṽ the
        actuators cannot reduce (windup). `phi_leak` adds an optional σ-modification
        -phi_leak·ϕ̂ to eq. 49 (0 as in the paper), and `phi_deadzone_mps` an optional
        dead zone: while a vehicle's |ṽ_i| is below it, its ϕ̂ is held (eq. 49 and the σ term
        both off), so that the small ṽ left by the cable and fluid forces the NN does not capture
        no longer moves ϕ̂ (0 as in the paper).
      - Disabled vehicles (`enabled` false) get zero command, no adaptation, and
        every edge touching them is dropped from the graph for the tick; the
        remaining rows of a full-row-rank R stay independent, so R Rᵀ stays regular.

    Args:
        n_nodes: n.
        actuated: (n,) bool, nodes with thrusters.
        design: the design model (L, limits, pitch limit); not the true plant.
        gains: eq. 46-50 gains.
        use_nn: include the NN term and eq. 50 (off: Ŵ stays 0).
        adapt: run eq. 49 (off: ϕ̂ stays at gains.phi_hat0).
        leader: the node e_v refers to (payload), default n - 1.
        nn_hidden: L, default 3n - 6.
        vf_filter_tau_s: T of the v̇_f filter, s.
        cos_floor: floor on |cos θ| in J; default cos(design.max_pitch_rad).
        pitch_margin_rad: the guard starts this far inside design.max_pitch_rad, rad.
        pitch_kp, pitch_kd: restoring PD gains, N·m/rad and N·m·s/rad.
        freeze_when_saturated: freeze adaptation of saturated vehicles.
        phi_leak: σ-modification gain on ϕ̂, 1/s.
        phi_deadzone_mps: |ṽ_i| below which vehicle i's ϕ̂ is held, m/s.
        nn_length_scale_m, nn_speed_scale_mps: the NN input scales.
        seed: seeds V.
        compiled: run the tick through `_law_jit`'s kernels wherever they apply (nodes 0..k-1
            actuated, all enabled, a non-degenerate framework), with the same numbers; False: always
            the vectorised numpy code below, the reference.
    """

    def __init__(
        self,
        n_nodes: int,
        actuated: np.ndarray,
        design: VehicleDesign,
        gains: PaperGains = PaperGains(),
        *,
        use_nn: bool = True,
        adapt: bool = True,
        leader: int | None = None,
        nn_hidden: int | None = None,
        vf_filter_tau_s: float = 0.02,
        cos_floor: float | None = None,
        pitch_margin_rad: float = 0.0,
        pitch_kp: float = 8.0,
        pitch_kd: float = 4.0,
        freeze_when_saturated: bool = True,
        phi_leak: float = 0.0,
        phi_deadzone_mps: float = 0.0,
        nn_length_scale_m: float = 2.0,
        nn_speed_scale_mps: float = 1.0,
        seed: int = 0,
        compiled: bool = True,
    ) -> None:
        self.n = int(n_nodes)
        actuated = np.asarray(actuated, dtype=bool).reshape(self.n)
        self.act = np.flatnonzero(actuated)
        k = self.act.shape[0]
        # a slice indexes without a copy when the actuated nodes are contiguous (the usual case)
        contiguous = k > 0 and bool(np.all(np.diff(self.act) == 1))
        self._rows: slice | np.ndarray = (
            slice(int(self.act[0]), int(self.act[-1]) + 1) if contiguous else self.act
        )
        self.design = design
        self.gains = gains
        self.use_nn = bool(use_nn)
        self.adapt = bool(adapt)
        self.leader = self.n - 1 if leader is None else int(leader)
        self.nn_hidden = 3 * self.n - 6 if nn_hidden is None else int(nn_hidden)
        self.nn_inputs = 9
        self.cos_floor = float(np.cos(design.max_pitch_rad)) if cos_floor is None else float(cos_floor)
        self.pitch_guard = float(design.max_pitch_rad - pitch_margin_rad)
        self.pitch_kp = float(pitch_kp)
        self.pitch_kd = float(pitch_kd)
        self.freeze_when_saturated = bool(freeze_when_saturated)
        self.phi_leak = float(phi_leak)
        self.phi_deadzone = float(phi_deadzone_mps)
        self.inv_lp = 1.0 / float(nn_length_scale_m)
        self.inv_lv = 1.0 / float(nn_speed_scale_mps)
        self.L = float(design.hand_offset_m)
        self.limits = design.limits
        self._neg_limits = -np.asarray(design.limits, dtype=float)
        self._limits_arr = np.asarray(design.limits, dtype=float)
        self._prm: np.ndarray | None = None  # `_kernel_params`, once
        self.vf_dot = DirtyDerivative(vf_filter_tau_s)
        # the compiled kernels cover nodes 0..k-1 actuated, all enabled (the usual tick)
        self.compiled = bool(compiled) and k > 0 and bool(np.array_equal(self.act, np.arange(k)))
        if self.compiled:
            warm_up()
        self.reset(seed)

    def reset(self, seed: int) -> None:
        """ϕ̂ ← phi_hat0, Ŵ ← w_hat0, V redrawn from `seed`, v̇_f filter cleared."""
        k = self.act.shape[0]
        g = self.gains
        self.phi_hat = np.full((k, 12), g.phi_hat0)
        self.w_hat = np.full((k, self.nn_hidden, 3), g.w_hat0 if self.use_nn else 0.0)
        rng = np.random.default_rng(seed)
        self.V = rng.uniform(-1.0, 1.0, size=(k, self.nn_inputs + 1, self.nn_hidden))
        self.vf_dot.reset()
        self._edge_key: bytes | None = None
        self._all_edges = np.ones(0, dtype=bool)
        self._tables: tuple[np.ndarray, np.ndarray] = _edge_tables(np.zeros((0, 2), dtype=int), self.n)
        self._chi = np.empty((k, self.nn_inputs + 1))  # NN input buffer; column 0 is the bias input
        self._chi[:, 0] = 1.0
        self._chi_v = self._chi[:, 4:10].reshape(k, 2, 3)  # a view: columns 4-9 as (ṗ, ṽ)

    def _step_compiled(
        self,
        p: np.ndarray,
        v: np.ndarray,
        theta: np.ndarray,
        phi: np.ndarray,
        eta: np.ndarray,
        waypoint: np.ndarray,
        waypoint_vel: np.ndarray,
        edges: np.ndarray,
        d: np.ndarray,
        d_dot: np.ndarray,
        dt: float,
        shape: np.ndarray | None,
        edge_mask: np.ndarray,
    ) -> LawOutput | None:
        """`step` through `_law_jit.tick_kernel` (the same equations); None where it declines."""
        g = self.gains
        n, m, k = self.n, edges.shape[0], self.act.shape[0]
        p = np.ascontiguousarray(p, dtype=float)
        v = np.ascontiguousarray(v, dtype=float)
        v_f, v_f_dot = np.empty((n, 3)), np.empty((n, 3))
        z, dist = np.empty(m), np.empty(m)
        R = np.empty((m, 3 * n))
        use_o = shape is not None and g.k_o > 0.0
        prm = self._prm
        if prm is None:
            prm = self._prm = self._kernel_params()
        # the v̇_f filter's state, as `DirtyDerivative.update` keeps it
        vfd = self.vf_dot
        y = vfd._y
        seed = y is None or dt <= 0.0
        if y is None or seed:
            y = np.empty((n, 3))
        else:
            if dt != vfd._dt:
                vfd._dt, vfd._gain = dt, -np.expm1(-dt / vfd.tau_s)
        tau_bar, tau_hand, tau_law, dist_hat = (np.empty((k, 3)) for _ in range(4))
        saturated = np.empty(k, dtype=np.bool_)
        ok = tick_kernel(
            p,
            v,
            edges,
            d,
            d_dot,
            np.ascontiguousarray(waypoint, dtype=float),
            np.ascontiguousarray(waypoint_vel, dtype=float),
            self.leader,
            g.k_v,
            g.k_m,
            np.ascontiguousarray(shape, dtype=float) if use_o else p,
            g.k_o if use_o else 0.0,
            np.ascontiguousarray(theta, dtype=float),
            np.ascontiguousarray(phi, dtype=float),
            np.ascontiguousarray(eta, dtype=float),
            prm,
            self._limits_arr,
            self.V,
            self.phi_hat,
            self.w_hat,
            float(dt),
            y,
            float(vfd._gain),
            seed,
            v_f,
            z,
            R,
            dist,
            v_f_dot,
            tau_bar,
            tau_hand,
            tau_law,
            dist_hat,
            saturated,
        )
        if not ok:
            return None  # near-degenerate framework: the numpy path decides it by the eigenvalues
        if seed:
            vfd._y = y
        return LawOutput(
            tau_bar=tau_bar,
            tau_hand=tau_hand,
            tau_law=tau_law,
            v_f=v_f,
            v_f_dot=v_f_dot,
            v_tilde=v - v_f,
            z=z,
            edge_error=dist - d,
            edge_mask=edge_mask,
            disturbance=dist_hat,
            saturated=saturated,
            degenerate=False,
        )

    def _kernel_params(self) -> np.ndarray:
        """`law_kernel`'s prm from the law's settings (fixed at construction; built on first use)."""
        g = self.gains
        return np.array(
            [
                self.L,
                self.cos_floor,
                g.k_a,
                g.lam,
                self.phi_leak,
                self.phi_deadzone,
                g.k_c,
                g.s,
                self.pitch_guard,
                self.pitch_kp,
                self.pitch_kd,
                self.inv_lp,
                self.inv_lv,
                float(self.use_nn),
                float(self.adapt),
                float(self.freeze_when_saturated),
            ]
        )

    def step(
        self,
        p: np.ndarray,
        v: np.ndarray,
        theta: np.ndarray,
        phi: np.ndarray,
        eta: np.ndarray,
        waypoint: np.ndarray,
        waypoint_vel: np.ndarray,
        edges: np.ndarray,
        d: np.ndarray,
        d_dot: np.ndarray,
        dt: float,
        enabled: np.ndarray | None = None,
        shape: np.ndarray | None = None,
    ) -> LawOutput:
        """One control tick.

        Args:
            p, v: (n, 3) node positions (m) and velocities (m/s); hand points for vehicles.
            theta, phi: (k,) pitch and heading of the actuated nodes, rad.
            eta: (k, 3) their η = (v, θ̇, φ̇).
            waypoint, waypoint_vel: (3,) p_v (m), v_v (m/s).
            edges: (m, 2) node pairs; d, d_dot: (m,) lengths (m) and rates (m/s).
            dt: tick length, s (integrates ϕ̂, Ŵ and the v̇_f filter).
            enabled: (k,) bool for the actuated nodes, or None for all.
            shape: (n, 3) desired node positions relative to the leader, m (used when gains.k_o > 0).

        Returns:
            The tick's `LawOutput`.
        """
        g = self.gains
        act = self.act
        rows = self._rows
        k = act.shape[0]
        L = self.L
        edges = np.asarray(edges, dtype=int)
        d = np.asarray(d, dtype=float)
        d_dot = np.asarray(d_dot, dtype=float)
        edge_mask = self._all_edges if self._all_edges.shape[0] == edges.shape[0] else None
        if edge_mask is None:
            edge_mask = self._all_edges = np.ones(edges.shape[0], dtype=bool)
        if enabled is not None and np.count_nonzero(enabled) < enabled.size:
            node_ok = np.ones(self.n, dtype=bool)
            node_ok[act[~enabled]] = False
            edge_mask = node_ok[edges[:, 0]] & node_ok[edges[:, 1]]
            edges, d, d_dot = edges[edge_mask], d[edge_mask], d_dot[edge_mask]
        else:
            enabled = None  # all enabled: the same law as no mask, without the masking work
        key = edge_mask.tobytes() + edges.tobytes()
        if key != self._edge_key:
            # a changed graph makes v_f jump: a derivative across the jump is meaningless
            self.vf_dot.reset()
            self._edge_key = key
            self._tables = _edge_tables(edges, self.n)

        if self.compiled and enabled is None:
            out = self._step_compiled(
                p, v, theta, phi, eta, waypoint, waypoint_vel, edges, d, d_dot, dt, shape, edge_mask
            )
            if out is not None:
                return out

        # eq. 47-48, 39
        v_f, z, R, dist, degenerate = _reference_velocity(
            p, edges, d, d_dot, waypoint, waypoint_vel, self.leader, g.k_v, g.k_m, shape, g.k_o, self._tables
        )
        v_f_dot = self.vf_dot.update(v_f, dt)
        # (μ̇, μ, ṗ, ṽ) = (v̇_f, v_f, v, v - v_f) stacked: one product with [J; J̇] gives all of eq. 9's
        # a = J μ̇ + J̇ μ and b = J ṗ, and J ṽ for eq. 49
        T = np.empty((4, self.n, 3))
        T[0], T[1], T[2] = v_f_dot, v_f, v
        v_tilde = np.subtract(v, v_f, out=T[3])
        vt = v_tilde[rows]
        vt_row = vt[:, None, :]  # (k, 1, 3)

        # eq. 5-9 for the actuated nodes
        F, JJ, ct = _frames(theta, phi, eta[:, 1], eta[:, 2], L, self.cos_floor)
        J = JJ[:, 0:3]
        P = JJ @ T[:, rows].transpose(1, 2, 0)  # (k, 6, 4)
        a = P[:, 0:3, 0] + P[:, 3:6, 1]
        b = P[:, 0:3, 2]
        # Y ϕ̂ (eq. 9, with Y as `regressor` lays it out) = Jᵀ (a ⊙ ϕ̂_1:3 + D̂ b), D̂ = ϕ̂_4:12 as 3 × 3
        ph = self.phi_hat
        h = (ph[:, 3:12].reshape(k, 3, 3) @ b[:, :, None])[:, :, 0]
        h += a * ph[:, 0:3]

        # eq. 46, τ = -k_a ṽ + Y ϕ̂ - Rᵀz - τ̂_w, with the NN's τ̂_w = Ŵᵀ ψ(Vᵀχ) (method.md §4)
        tau = (h[:, None, :] @ J)[:, 0, :]
        tau -= g.k_a * vt
        tau -= (z @ R).reshape(self.n, 3)[rows]
        if self.use_nn:
            chi = self._chi  # column 0 holds the bias input 1
            np.subtract(p[rows], p[self.leader], out=chi[:, 1:4])
            chi[:, 1:4] *= self.inv_lp
            self._chi_v[...] = T[2:4, rows].transpose(1, 0, 2)  # chi[:, 4:10] = (ṗ, ṽ)
            if self.inv_lv != 1.0:
                chi[:, 4:10] *= self.inv_lv
            # clipped: the sigmoid is flat beyond ±50 anyway, and exp must not overflow on a diverging state
            # (np.minimum/np.maximum: np.clip's Python wrapper costs several µs at this size)
            x = np.maximum(chi[:, None, :] @ self.V, -50.0)  # (k, 1, L) preactivations Vᵀχ
            np.minimum(x, 50.0, out=x)
            np.negative(x, out=x)
            np.exp(x, out=x)
            x += 1.0
            psi = np.divide(1.0, x, out=x)
            tau_w_hat = (psi @ self.w_hat)[:, 0, :]
            tau -= tau_w_hat
        else:
            psi = None
            tau_w_hat = np.zeros((k, 3))

        # τ̄ = Aᵀτ = (e1·τ, L e2·τ, L cθ e3·τ) (after eq. 8; as controllers.tau_bar_from_hand_force, from
        # the frame already at hand), then the pitch guard and the actuator limits. The true cθ is used
        # here, so τ̄ realises τ exactly on the true vehicle; only the model inside Y is floored.
        tb = (F @ tau[:, :, None])[:, :, 0]
        tb[:, 1] *= L
        tb[:, 2] *= L * ct
        guard = np.abs(theta) > self.pitch_guard
        n_guard = np.count_nonzero(guard)
        if n_guard:
            restore = (
                -self.pitch_kp * (theta - np.copysign(self.pitch_guard, theta)) - self.pitch_kd * eta[:, 1]
            )
            pitch = np.where(theta > 0.0, np.minimum(tb[:, 1], restore), np.maximum(tb[:, 1], restore))
            tb[:, 1] = np.where(guard, pitch, tb[:, 1])
        clipped = np.minimum(np.maximum(tb, self._neg_limits), self.limits)  # as np.clip, cheaper
        ne = clipped != tb
        saturated = guard | ne[:, 0] | ne[:, 1] | ne[:, 2]
        if enabled is not None:
            clipped[~enabled] = 0.0
        # the hand force the clipped τ̄ realises: τ = Jᵀτ̄ (eq. 8)
        tau_hand = (clipped[:, None, :] @ J)[:, 0, :]

        # eq. 49-50, explicit Euler; frozen where saturated or disabled. With nothing frozen the step is the
        # scalar dt (dt·1 = dt exactly), else dt·learn per vehicle.
        learn = ~saturated if self.freeze_when_saturated and np.count_nonzero(saturated) else None
        if enabled is not None:
            learn = enabled if learn is None else learn & enabled
        step = dt if learn is None else (dt * learn)[:, None]
        if self.adapt:
            # ṽᵀY (eq. 9's layout) = (u ⊙ a, u ⊗ b) with u = J ṽ
            u = P[:, 0:3, 3]
            phi_dot = np.empty((k, 12))
            np.multiply(u, a, out=phi_dot[:, 0:3])
            phi_dot[:, 3:12] = (u[:, :, None] * b[:, None, :]).reshape(k, 9)
            phi_dot *= -g.lam
            if self.phi_leak:
                phi_dot -= self.phi_leak * self.phi_hat
            phi_dot *= step
            if self.phi_deadzone:
                phi_dot *= ((vt * vt).sum(axis=1) > self.phi_deadzone**2)[:, None]
            self.phi_hat += phi_dot
        if psi is not None:
            # Ŵ̇ = (ψ ṽᵀ - k_c |ṽ| Ŵ) / s; |ṽ| as the (k, 1, 1) ṽᵀṽ
            leak = np.sqrt(vt_row @ vt_row.transpose(0, 2, 1))
            leak *= g.k_c
            w_dot = psi.transpose(0, 2, 1) * vt_row
            w_dot -= leak * self.w_hat
            if g.s != 1.0:
                w_dot /= g.s
            if learn is None:
                w_dot *= dt
            else:
                w_dot *= (dt * learn)[:, None, None]
            self.w_hat += w_dot

        return LawOutput(
            tau_bar=clipped,
            tau_hand=tau_hand,
            tau_law=tau,
            v_f=v_f,
            v_f_dot=v_f_dot,
            v_tilde=v_tilde,
            z=z,
            edge_error=dist - d,
            edge_mask=edge_mask,
            disturbance=tau_w_hat,
            saturated=saturated,
            degenerate=degenerate,
        )


class AdaptiveNNController:
    """The paper's controller (Theorem 1, eq. 46-50) for four UUVs and an unactuated payload node.

    The law is written for n = 5 nodes (nodes 0..3 the UUVs' hand points, node 4
    the payload reference point, the leader). The payload has no thruster, so
    `AdaptiveNNLaw` runs with actuated = (1, 1, 1, 1, 0): the payload's measured
    position and velocity enter R, z, v_f and e_v = p_v - p_payload, but its row
    of eq. 46 is never formed and it has no ϕ̂ or Ŵ. Its ṽ is not driven by any
    actuator; the UUVs move the payload only through the cables, and the
    cables' pull on each UUV is part of that UUV's τ_w, which its NN (method.md
    §4) learns. With the payload unactuated, eq. 51-54's proof does not hold for
    the payload's term; the law is applied as the paper applies it, to the UUVs.

    A vehicle with `ref.active` false gets τ̄ = 0, does not adapt, and the edges
    touching it are dropped (see `AdaptiveNNLaw`). Orientation keeping (gains.k_o,
    see `reference_velocity`) runs only while `ref.tethered` is all true.

    Args:
        design: the vehicles' design model (default `VehicleDesign()`, the paper's values).
        gains: eq. 46-50 gains.
        use_nn, adapt: ablation switches (see `AdaptiveNNLaw`).
        **law_kwargs: further `AdaptiveNNLaw` keyword arguments.
    """

    def __init__(
        self,
        design: VehicleDesign | None = None,
        gains: PaperGains = PaperGains(),
        *,
        use_nn: bool = True,
        adapt: bool = True,
        **law_kwargs: object,
    ) -> None:
        design = VehicleDesign() if design is None else design
        self.design = design
        actuated = np.arange(N_VEHICLES + 1) != PAYLOAD_NODE
        self.law = AdaptiveNNLaw(
            N_VEHICLES + 1,
            actuated,
            design,
            gains,
            use_nn=use_nn,
            adapt=adapt,
            leader=PAYLOAD_NODE,
            **law_kwargs,  # type: ignore[arg-type]
        )
        self._p = np.empty((N_VEHICLES + 1, 3))
        self._v = np.empty((N_VEHICLES + 1, 3))
        self.last: LawOutput | None = None

    def reset(self, seed: int) -> None:
        """Reset ϕ̂, Ŵ and the v̇_f filter; `seed` redraws the NN's V."""
        self.law.reset(seed)
        self.last = None

    def __call__(self, meas: Measurement, ref: Reference, dt: float) -> Command:
        """One control tick of `dt` seconds; see `AdaptiveNNLaw.step`."""
        p, v = self._p, self._v
        p[:N_VEHICLES] = meas.hand_pos
        p[PAYLOAD_NODE] = meas.payload_pos
        v[:N_VEHICLES] = meas.hand_vel
        v[PAYLOAD_NODE] = meas.payload_vel
        # the shared all-vehicles default (read-only) needs no test
        active = None if ref.active is ALL_VEHICLES else np.asarray(ref.active, dtype=bool)
        tethered = ref.tethered is ALL_VEHICLES or bool(ref.tethered.all())
        out = self.law.step(
            p,
            v,
            meas.theta,
            meas.phi,
            meas.eta,
            ref.waypoint,
            ref.waypoint_vel,
            ref.edges,
            ref.d,
            ref.d_dot,
            dt,
            None if active is None or active.all() else active,
            # orientation keeping assumes four cables share the load: with one gone, where the payload
            # hangs along that cable's diagonal is set by its drag, and the framework must tilt to keep
            # the payload's distances (a level one lets the lost cable's edge open by 0.2 m, measured)
            ref.shape if tethered else None,
        )
        self.last = out
        w = self.law.w_hat
        return Command(
            tau_bar=out.tau_bar,
            tau_hand=out.tau_hand,
            phi_hat=self.law.phi_hat.copy(),
            w_hat_norm=np.sqrt(np.einsum("kij,kij->k", w, w)),
            disturbance_estimate=out.disturbance,
        )
