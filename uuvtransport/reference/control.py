"""The control side's equations written plainly (method.md §1-§4): the oracle for the compiled kernels.

Plain numpy, slow and readable, one function per equation; nothing in production calls these. The
kernels (`kernels.law`, `kernels.measure`, `kernels.metrics`) are the one production implementation,
and tests hold each of them to the functions here on random inputs. Arguments that carry the law's
settings (`g`, `inp`, `mem` of `law_tick`, `design`, `gains`) are read by attribute, so the kernels'
NamedTuples and the package's dataclasses serve without this module importing them.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from uuvtransport.reference.geometry import rigidity_matrix

__all__ = [
    "design_phi",
    "PHI_L_EXPONENTS",
    "phi_gain_diagonal",
    "frame",
    "hand_matrix",
    "hand_jacobians",
    "hand_dynamics",
    "regressor",
    "solve_pseudo_inverse",
    "reference_velocity",
    "orientation_velocity",
    "DirtyDerivative",
    "nn_inputs",
    "nn_estimate",
    "nn_weight_rate",
    "lyapunov",
    "law_tick",
    "vehicle_kinematics",
    "swing_deg",
    "tick_figures",
    "cable_figures",
]


def design_phi(design: Any) -> np.ndarray:
    """The true parameter vector ϕ of eq. 9 for a design (a `control.interface.VehicleDesign`).

    Returns:
        (12,) (m, I1, I2, D̄11, D̄12, D̄13, D̄21, D̄22, D̄23, D̄31, D̄32, D̄33), SI units.
    """
    d = np.asarray(design.damping, dtype=float).reshape(9)
    return np.concatenate([[design.mass_kg, design.inertia_pitch_kgm2, design.inertia_yaw_kgm2], d])


# ϕ_j enters Y through L^-PHI_L_EXPONENTS[j] (J's rows 2 and 3 carry 1/L): the paper's parameter vector
# (m, I1/L², I2/L², D̄11, D̄12/L, D̄13/L, D̄21/L, D̄22/L², ...) is ϕ_j / L^PHI_L_EXPONENTS[j] (method.md §1)
PHI_L_EXPONENTS = np.array([0, 2, 2, 0, 1, 1, 1, 2, 2, 1, 2, 2])


def phi_gain_diagonal(lam: float, L: float, coordinates: str) -> np.ndarray:
    """The diagonal (12,) of the Λ that eq. 49 applies to this module's ϕ (method.md §1, §3).

    'unscaled': Λ = lam·I on ϕ = (m, I1, I2, D̄11, ...). 'paper': Λ = lam·I on the paper's L-scaled
    ϕ' = P ϕ, P = diag(L^-e) with e = `PHI_L_EXPONENTS`, whose regressor is Y' = Y P⁻¹; adapting ϕ' by
    ϕ̂̇' = -lam Y'ᵀṽ is adapting ϕ by ϕ̂̇ = -lam P⁻² Yᵀṽ, a diagonal gain lam·L^(2e) (for L = 0.5:
    lam/16 on I1, I2, D̄22, D̄23, D̄32, D̄33 and lam/4 on D̄12, D̄13, D̄21, D̄31).
    """
    if coordinates == "unscaled":
        return np.full(12, float(lam))
    if coordinates == "paper":
        return float(lam) * float(L) ** (2.0 * PHI_L_EXPONENTS)
    raise ValueError(f"expected coordinates 'paper' or 'unscaled', got {coordinates!r}")


def frame(theta: np.ndarray, phi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The orthonormal e1, e2, e3 of method.md §1, each (k, 3), for pitch θ and heading φ (k,) rad."""
    ct, st, cp, sp = np.cos(theta), np.sin(theta), np.cos(phi), np.sin(phi)
    e1 = np.stack([ct * cp, ct * sp, st], axis=-1)
    e2 = np.stack([-st * cp, -st * sp, ct], axis=-1)
    e3 = np.stack([-sp, cp, np.zeros_like(sp)], axis=-1)
    return e1, e2, e3


def hand_matrix(theta: np.ndarray, phi: np.ndarray, L: float) -> np.ndarray:
    """A = [e1 | L e2 | L cθ e3] of eq. 4, with ṗ = A η: (k, 3, 3) for θ, φ (k,) rad and L m."""
    e1, e2, e3 = frame(theta, phi)
    return np.stack([e1, L * e2, L * np.cos(theta)[:, None] * e3], axis=-1)


def hand_jacobians(
    theta: np.ndarray,
    phi: np.ndarray,
    theta_dot: np.ndarray,
    phi_dot: np.ndarray,
    L: float,
    cos_floor: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """J = A⁻¹ (eq. 5, 6) and its time derivative J̇, with a floor on |cos θ|.

    J's rows are e1ᵀ, e2ᵀ/L and e3ᵀ/(L c̃θ) with c̃θ = sign(cθ)·max(|cθ|, cos_floor): exact inside
    |cθ| ≥ cos_floor, and beyond it the third row is held at the floor (the law under-models the yaw
    channel of a steeply pitched vehicle instead of dividing by ~0). J̇ uses ė1 = θ̇ e2 + φ̇ cθ e3,
    ė2 = -θ̇ e1 - φ̇ sθ e3, ė3 = -φ̇ (cφ, sφ, 0) and d(1/c̃θ)/dt = sθ θ̇ / cθ² (0 on the floor).

    Args:
        theta, phi: (k,) pitch and heading, rad; theta_dot, phi_dot: (k,) their rates, rad/s.
        L: hand offset, m; cos_floor: the floor on |cos θ| (0 disables it).

    Returns:
        J, J̇: each (k, 3, 3).
    """
    e1, e2, e3 = frame(theta, phi)
    ct, st = np.cos(theta), np.sin(theta)
    inside = np.abs(ct) >= cos_floor
    c = np.where(inside, ct, np.copysign(cos_floor, ct))
    td, pd = theta_dot[:, None], phi_dot[:, None]
    de1 = td * e2 + pd * ct[:, None] * e3
    de2 = -td * e1 - pd * st[:, None] * e3
    de3 = -pd * np.stack([np.cos(phi), np.sin(phi), np.zeros_like(phi)], axis=-1)
    d_inv_c = np.where(inside, st * theta_dot / (ct * ct), 0.0)  # d(1/c̃θ)/dt
    J = np.stack([e1, e2 / L, e3 / (L * c[:, None])], axis=1)
    Jd = np.stack([de1, de2 / L, de3 / (L * c[:, None]) + e3 * (d_inv_c / L)[:, None]], axis=1)
    return J, Jd


def hand_dynamics(
    theta: np.ndarray, phi: np.ndarray, eta: np.ndarray, design: Any, cos_floor: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The hand-point Euler-Lagrange matrices M = JᵀM̄J, C = JᵀM̄J̇, D = JᵀD̄J (eq. 7, 8).

    Args:
        theta, phi: (k,) rad; eta: (k, 3) η = (v, θ̇, φ̇); design: M̄ = diag(m, I1, I2), D̄ and L from it;
        cos_floor: see `hand_jacobians`.

    Returns:
        M (kg), C (kg/s), D (kg/s): each (k, 3, 3).
    """
    J, Jd = hand_jacobians(theta, phi, eta[:, 1], eta[:, 2], design.hand_offset_m, cos_floor)
    m_bar = np.diag([design.mass_kg, design.inertia_pitch_kgm2, design.inertia_yaw_kgm2])
    d_bar = np.asarray(design.damping, dtype=float)
    Jt = J.transpose(0, 2, 1)
    return Jt @ m_bar @ J, Jt @ m_bar @ Jd, Jt @ d_bar @ J


def regressor(
    J: np.ndarray, Jd: np.ndarray, p_dot: np.ndarray, mu: np.ndarray, mu_dot: np.ndarray
) -> np.ndarray:
    """The regressor Y(p, ṗ, μ, μ̇) of eq. 9, Y ϕ = M μ̇ + C μ + D ṗ (method.md §1).

    With a = J μ̇ + J̇ μ, b = J ṗ and j_r the r-th row of J:
    Y = [a1 j1, a2 j2, a3 j3, b1 j1, b2 j1, b3 j1, b1 j2, ..., b3 j3].

    Args:
        J, Jd: (k, 3, 3) from `hand_jacobians`; p_dot, mu (m/s), mu_dot (m/s²): (k, 3).

    Returns:
        (k, 3, 12) Y.
    """
    k = J.shape[0]
    Y = np.empty((k, 3, 12))
    for i in range(k):
        a = J[i] @ mu_dot[i] + Jd[i] @ mu[i]
        b = J[i] @ p_dot[i]
        for r in range(3):
            Y[i, :, r] = a[r] * J[i, r]
            for c in range(3):
                Y[i, :, 3 + 3 * r + c] = b[c] * J[i, r]
    return Y


def solve_pseudo_inverse(R: np.ndarray, x: np.ndarray, rcond: float = 1e-8) -> tuple[np.ndarray, bool]:
    """R⁺ x = Rᵀ (R Rᵀ)⁻¹ x by a linear solve (method.md §2, eq. 47), guarded against degeneracy.

    R Rᵀ loses rank when the framework degenerates (all nodes coplanar or collinear, coincident
    nodes). It is degenerate when its smallest eigenvalue is at most `rcond` times its largest; then
    rcond·max(λ_max, 1)·I is added before the solve (damped least squares), which bounds |R⁺x|.

    Args:
        R: (m, 3n) rigidity matrix, m; x: (m,) right-hand side, m²/s; rcond: relative threshold.

    Returns:
        (3n,) R⁺x (m/s), and whether R Rᵀ was degenerate.
    """
    if R.shape[0] == 0:
        return np.zeros(R.shape[1]), False
    G = R @ R.T
    lam = np.linalg.eigvalsh(G)
    degenerate = bool(lam[0] <= rcond * max(lam[-1], 1e-300))
    if degenerate:
        G = G + rcond * max(lam[-1], 1.0) * np.eye(G.shape[0])
    return R.T @ np.linalg.solve(G, x), degenerate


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
    rcond: float = 1e-8,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]:
    """The fictitious hand velocity v_f of eq. 47-48 for all nodes, plus the orientation term.

    z_ij = |p_i - p_j|² - d_ij², dv_ij = d_ij ḋ_ij,
    v_d = 1_n ⊗ (v_v + k_m (p_v - p_leader))            (eq. 48)
    v_f = R⁺(p) (-k_v z + dv) + v_d                      (eq. 47)

    Orientation (an addition; k_o = 0 is the paper's law): distances fix the shape, not the
    orientation, and a rotation of the whole framework is a trivial motion eq. 47-48 never corrects.
    With k_o > 0 and a shape, every node also gets the rigid rotation (`orientation_velocity`) that
    best fits k_o (p_leader + p*_i - p_i): it turns the framework back towards its desired attitude
    without fighting the distance term and without moving it.

    Args:
        p: (n, 3) node positions, m; edges: (m, 2) int node pairs; d, d_dot: (m,) m and m/s.
        waypoint, waypoint_vel: (3,) p_v (m), v_v (m/s); leader: the leader (payload) node.
        k_v, k_m, k_o: gains; shape: (n, 3) desired positions relative to the leader, m, or None.

    Returns:
        v_f (n, 3) m/s, z (m,) m², R (m, 3n) m, the edge lengths (m,) m, whether R Rᵀ was degenerate.
    """
    R = rigidity_matrix(p, edges)
    diff = p[edges[:, 0]] - p[edges[:, 1]]
    dist = np.linalg.norm(diff, axis=1)
    z = dist**2 - d**2
    y, degenerate = solve_pseudo_inverse(R, d * d_dot - k_v * z, rcond)
    v_d = waypoint_vel + k_m * (waypoint - p[leader])
    v_f = y.reshape(p.shape) + v_d
    if shape is not None and k_o > 0.0:
        v_f = v_f + orientation_velocity(p, k_o * (p[leader] + shape - p))
    return v_f, z, R, dist, degenerate


def orientation_velocity(p: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The rigid rotation of the framework about its centroid that best fits the velocity field u.

    ω minimises Σ_i |ω × r_i - (u_i - ū)|² with r_i = p_i - p̄: I ω = Σ_i r_i × u_i, I the unit-mass
    inertia tensor Σ_i (|r_i|² 1 - r_i r_iᵀ). ω × r_i is a trivial motion (R(p) v = 0).

    Args:
        p: (n, 3) node positions, m, not all on one line; u: (n, 3) velocity field, m/s.

    Returns:
        (n, 3) ω × r_i, m/s.
    """
    r = p - p.mean(axis=0)
    inertia = sum(np.dot(ri, ri) * np.eye(3) - np.outer(ri, ri) for ri in r)
    omega = np.linalg.solve(inertia, np.cross(r, u).sum(axis=0))
    return np.cross(omega, r)


class DirtyDerivative:
    """v̇ as a backward difference through a first-order low-pass of time constant T (the law's v̇_f).

    The washout s/(T s + 1) discretised: y ← y + α (x - y), α = 1 - exp(-dt/T), and the derivative
    (x - y_prev)·α/dt. The first call (and the first after `reset`) returns zeros and seeds y with x.

    Args:
        tau_s: T, s.
    """

    def __init__(self, tau_s: float) -> None:
        self.tau_s = float(tau_s)
        self.y: np.ndarray | None = None

    def reset(self) -> None:
        """Forget the filter state."""
        self.y = None

    def update(self, x: np.ndarray, dt: float) -> np.ndarray:
        """Feed the sample x taken dt seconds after the previous one; return dx/dt."""
        if self.y is None or dt <= 0.0:
            self.y = np.array(x, dtype=float)
            return np.zeros_like(self.y)
        alpha = 1.0 - math.exp(-dt / self.tau_s)
        delta = x - self.y
        self.y = self.y + alpha * delta
        return delta * alpha / dt


def nn_inputs(
    p_i: np.ndarray,
    p_leader: np.ndarray,
    v_i: np.ndarray,
    v_tilde_i: np.ndarray,
    inv_lp: float,
    inv_lv: float,
) -> np.ndarray:
    """χ = (1, (p_i - p_leader)/ℓ_p, ṗ_i/ℓ_v, ṽ_i/ℓ_v) (10,), the NN inputs chosen for method.md §4."""
    return np.concatenate([[1.0], (p_i - p_leader) * inv_lp, v_i * inv_lv, v_tilde_i * inv_lv])


def nn_estimate(chi: np.ndarray, V: np.ndarray, W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """τ̂_w = Ŵᵀ ψ(Vᵀχ) of method.md §4, ψ(x) = 1/(1 + e⁻ˣ), for χ (10,), V (10, L), Ŵ (L, 3).

    The preactivations are clipped to ±50 (the sigmoid is flat there, and exp must not overflow).

    Returns:
        ψ (L,) and τ̂_w (3,) N.
    """
    psi = 1.0 / (1.0 + np.exp(-np.clip(V.T @ chi, -50.0, 50.0)))
    return psi, W.T @ psi


def nn_weight_rate(psi: np.ndarray, v_tilde: np.ndarray, W: np.ndarray, k_c: float, s: float) -> np.ndarray:
    """Ŵ̇ = S⁻¹ (ψ ṽᵀ - k_c |ṽ| Ŵ) of eq. 50 with S = s·I: (L, 3), for ψ (L,), ṽ (3,), Ŵ (L, 3)."""
    return (np.outer(psi, v_tilde) - k_c * np.linalg.norm(v_tilde) * W) / s


def lyapunov(
    z: np.ndarray, v_tilde: np.ndarray, M: np.ndarray, phi_tilde: np.ndarray, w_tilde: np.ndarray, gains: Any
) -> float:
    """W_total of eq. 43: ¼ zᵀz + ½ ṽᵀ M ṽ + ½ ϕ̃ᵀ Λ⁻¹ ϕ̃ + ½ tr(W̃ᵀ S W̃), S = gains.s·I.

    Args:
        z: (m,) m²; v_tilde: (k, 3) m/s; M: (k, 3, 3) kg; phi_tilde: (k, 12) ϕ - ϕ̂; w_tilde: (k, L, 3).
        gains: `lam` (Λ's diagonal (12,), or a scalar for lam·I) and `s`.
    """
    return float(
        0.25 * z @ z
        + 0.5 * np.einsum("ki,kij,kj->", v_tilde, M, v_tilde)
        + 0.5 * float(np.sum(phi_tilde**2 / np.asarray(gains.lam)))
        + 0.5 * gains.s * np.sum(w_tilde**2)
    )


def law_tick(g: Any, inp: Any, mem: Any) -> dict[str, Any]:
    """One tick of Theorem 1 (eq. 46-50) with the choices of `control.adaptive_nn.AdaptiveNNLaw`.

    Args:
        g, inp, mem: the law's settings, the tick's inputs and its memory, with the fields of
            `kernels.law.LawGains`, `LawInput` and `LawMemory` (not changed here).

    Returns:
        The fields of `kernels.law.LawBuffers` (degenerate as a bool) and the memory after the tick:
        phi_hat (k, 12), w_hat (k, L, 3), vf_y (n, 3).
    """
    act, leader = np.asarray(g.act), g.leader
    shape = inp.shape if inp.shape.shape[0] == inp.p.shape[0] else None
    v_f, z, R, dist, degenerate = reference_velocity(
        inp.p, inp.edges, inp.d, inp.d_dot, inp.waypoint, inp.waypoint_vel, leader, g.k_v, g.k_m,
        shape, g.k_o, g.rcond,
    )  # fmt: skip
    if inp.vf_seed:
        vf_y, v_f_dot = v_f.copy(), np.zeros_like(v_f)
    else:
        v_f_dot = (v_f - mem.vf_y) * inp.vf_gain / inp.dt
        vf_y = mem.vf_y + inp.vf_gain * (v_f - mem.vf_y)
    v_tilde = inp.v - v_f  # eq. 39
    theta, phi, eta = inp.theta, inp.phi, inp.eta
    J, Jd = hand_jacobians(theta, phi, eta[:, 1], eta[:, 2], g.L, g.cos_floor)
    Y = regressor(J, Jd, inp.v[act], v_f[act], v_f_dot[act])  # eq. 9 at μ = v_f
    A = hand_matrix(theta, phi, g.L)  # with the true cθ: τ̄ realises τ exactly
    rz = (R.T @ z).reshape(-1, 3)[act]
    phi_hat, w_hat = mem.phi_hat.copy(), mem.w_hat.copy()
    k = act.shape[0]
    tau_law, tau_bar, tau_hand, dist_hat = (np.zeros((k, 3)) for _ in range(4))
    saturated = np.zeros(k, dtype=bool)
    for i in range(k):
        vt = v_tilde[act[i]]
        tau = -g.k_a * vt + Y[i] @ mem.phi_hat[i] - rz[i]  # eq. 46 without the NN term
        if g.use_nn:
            chi = nn_inputs(inp.p[act[i]], inp.p[leader], inp.v[act[i]], vt, g.inv_lp, g.inv_lv)
            psi, dist_hat[i] = nn_estimate(chi, mem.V[i], mem.w_hat[i])
            tau = tau - dist_hat[i]
        tau_law[i] = tau
        tb = A[i].T @ tau  # τ̄ = Aᵀτ (method.md §1)
        guard = abs(theta[i]) > g.pitch_guard
        if guard:  # the law may pitch the vehicle back harder than the restoring PD, never less
            restore = (
                -g.pitch_kp * (theta[i] - math.copysign(g.pitch_guard, theta[i])) - g.pitch_kd * eta[i, 1]
            )
            tb[1] = min(tb[1], restore) if theta[i] > 0.0 else max(tb[1], restore)
        # roll compensation (method.md §3): the model's pitch torque acts about -e3 and its yaw torque
        # about e2; the body's -y and z actuators are those axes turned by the roll r about e1
        turn = np.eye(3)
        if g.roll_comp != 0.0:
            r = g.roll_comp * inp.roll[i]
            turn[1:, 1:] = [[math.cos(r), -math.sin(r)], [math.sin(r), math.cos(r)]]
        tb = turn @ tb
        clipped = np.clip(tb, -g.limits, g.limits)
        saturated[i] = guard or bool((clipped != tb).any())
        tau_bar[i] = clipped if inp.enabled[i] else 0.0
        tau_hand[i] = J[i].T @ (turn.T @ tau_bar[i])  # eq. 8, in the model's axes
        frozen = (g.freeze_when_saturated and saturated[i]) or not inp.enabled[i]
        step = 0.0 if frozen else inp.dt
        if g.adapt and not (g.phi_deadzone > 0.0 and np.linalg.norm(vt) <= g.phi_deadzone):
            phi_hat[i] += step * (
                -g.lam * (Y[i].T @ vt) - g.phi_leak * mem.phi_hat[i]
            )  # eq. 49, Λ = diag(g.lam)
        if g.use_nn:
            w_hat[i] += step * nn_weight_rate(psi, vt, mem.w_hat[i], g.k_c, g.s)  # eq. 50
    return {
        "v_f": v_f,
        "v_f_dot": v_f_dot,
        "v_tilde": v_tilde,
        "z": z,
        "edge_error": dist - inp.d,
        "R": R,
        "tau_bar": tau_bar,
        "tau_hand": tau_hand,
        "tau_law": tau_law,
        "disturbance": dist_hat,
        "saturated": saturated,
        "degenerate": degenerate,
        "phi_hat": phi_hat,
        "w_hat": w_hat,
        "vf_y": vf_y,
    }


def vehicle_kinematics(
    rot: np.ndarray, qvel: np.ndarray, L: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """What `sim.Measurer` reads per vehicle: hand velocity, θ, φ, η (method.md §1, eq. 1a, 3) and roll.

    Args:
        rot: (k, 3, 3) body-to-world rotations (columns: the body's x, y, z axes in the world).
        qvel: (k, 6) free-joint velocities: linear in the world frame (m/s), angular in the body frame.
        L: hand offset, m.

    Returns:
        hand velocity (k, 3) m/s (v + L ė1, with ė1 = ω × e1), θ (k,) and φ (k,) rad from e1, and
        η (k, 3) = (surge e1·v m/s, θ̇ rad/s, φ̇ rad/s), and the roll r (k,) rad: the angle about e1
        from the roll-free frame's e3 to the body's y axis, y_b = cos r·e3 + sin r·e2 (method.md §1).
    """
    v = qvel[:, :3]
    omega = np.einsum("kij,kj->ki", rot, qvel[:, 3:])  # angular velocity in the world frame
    e1 = rot[:, :, 0]
    de1 = np.cross(omega, e1)
    theta = np.arcsin(np.clip(e1[:, 2], -1.0, 1.0))
    phi = np.arctan2(e1[:, 1], e1[:, 0])
    c2 = np.maximum(e1[:, 0] ** 2 + e1[:, 1] ** 2, 1e-18)  # cos²θ
    theta_dot = de1[:, 2] / np.sqrt(c2)  # d(sin θ)/dt = cθ θ̇
    phi_dot = (e1[:, 0] * de1[:, 1] - e1[:, 1] * de1[:, 0]) / c2  # d(atan2(y, x))/dt
    eta = np.stack([(e1 * v).sum(axis=1), theta_dot, phi_dot], axis=1)
    _, e2, e3 = frame(theta, phi)
    yb = rot[:, :, 1]
    roll = np.arctan2((yb * e2).sum(axis=1), (yb * e3).sum(axis=1))
    return v + L * de1, theta, phi, eta, roll


def swing_deg(hand: np.ndarray, payload: np.ndarray) -> float:
    """The angle between the vertical (down) and the line from the hand points' centroid (k, 3) to the
    payload node (3,), deg; 0 when they coincide."""
    x = payload - hand.mean(axis=0)
    n = float(np.linalg.norm(x))
    return math.degrees(math.acos(np.clip(-x[2] / n, -1.0, 1.0))) if n > 1e-9 else 0.0


def tick_figures(
    hand: np.ndarray,
    payload: np.ndarray,
    edges: np.ndarray,
    d: np.ndarray,
    tension: np.ndarray,
    slack_n: float,
    tau_bar: np.ndarray,
    limits: np.ndarray,
) -> tuple[float, float, float, float, float, np.ndarray]:
    """One tick's figures for the run's summary (`sim.live.update_metrics`).

    Args:
        hand: (4, 3) hand points, m; payload: (3,) the payload node (node 4 of `edges`), m.
        edges: (m, 2); d: (m,) desired lengths, m; tension: (4,) N; slack_n: the taut threshold, N.
        tau_bar: (4, 3) commands; limits: (3,) their limits.

    Returns:
        (max |e_ij| m, Σ e_ij² m², max tension N, Σ (τ̄/limit)², swing deg, taut (4,) bool).
    """
    p = np.vstack([hand, payload[None]])
    e = np.linalg.norm(p[edges[:, 0]] - p[edges[:, 1]], axis=1) - d
    effort = float(((tau_bar / limits) ** 2).sum())
    taut = tension > slack_n
    return float(np.abs(e).max()), float(e @ e), float(tension.max()), effort, swing_deg(hand, payload), taut


def cable_figures(
    tension: np.ndarray,
    tow: np.ndarray,
    hook: np.ndarray,
    force: np.ndarray,
    broken: np.ndarray,
    slack_n: float,
    tension_scale: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """What a log tick shows of the cables (`sim.recorder.Recorder.tick`).

    Args:
        tension: (4,) N; tow, hook: (4, 3) the cable ends, m; force: (4, 3) the random force, N;
        broken: (4,) bool; slack_n: the taut threshold, N; tension_scale: the tension shown red, N.

    Returns:
        taut (4,) bool; the true disturbance on each vehicle (4, 3) N, its cable's pull (tension along
        the cable towards the hook) plus the random force; the colours (4, 4) RGBA: blue to red with
        tension, grey when slack, faint red when broken.
    """
    taut = tension > slack_n
    u = hook - tow
    u = u / np.maximum(np.linalg.norm(u, axis=1), 1e-9)[:, None]
    x = np.minimum(tension / tension_scale, 1.0)
    rgba = np.stack([x, np.full(4, 0.2), 1.0 - x, np.ones(4)], axis=1)
    rgba[~taut] = (0.6, 0.6, 0.6, 0.6)
    rgba[broken] = (1.0, 0.0, 0.0, 0.3)
    return taut, tension[:, None] * u + force, rgba
