"""Tests of the adaptive NN formation law: its equations (reference.control) and the law
(control.adaptive_nn, which runs them compiled) on the paper's idealised plant."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uuvtransport.control.adaptive_nn import AdaptiveNNController, AdaptiveNNLaw, PaperGains
from uuvtransport.control.interface import (
    Controller,
    Measurement,
    Reference,
    VehicleDesign,
    tau_bar_from_hand_force,
)
from uuvtransport.control.plant import IdealisedPlant
from uuvtransport.reference.control import (
    DirtyDerivative,
    design_phi,
    hand_dynamics,
    hand_jacobians,
    hand_matrix,
    lyapunov,
    orientation_velocity,
    reference_velocity,
    regressor,
    rigidity_matrix,
    solve_pseudo_inverse,
)

DESIGN = VehicleDesign()
# the paper's formation: a square of side 2 m, the payload node 2 m below its centre
SHAPE = np.array([[1.0, 1.0, 2.0], [-1.0, 1.0, 2.0], [-1.0, -1.0, 2.0], [1.0, -1.0, 2.0], [0.0, 0.0, 0.0]])
EDGES = np.array([[0, 1], [1, 2], [2, 3], [3, 0], [0, 2], [0, 4], [1, 4], [2, 4], [3, 4]])
D = np.linalg.norm(SHAPE[EDGES[:, 0]] - SHAPE[EDGES[:, 1]], axis=1)
GOAL = np.array([50.0, 50.0, 30.0])
WAYPOINT_VEL = 0.45 * GOAL / np.linalg.norm(GOAL)

angles = st.floats(-1.4, 1.4)
headings = st.floats(-np.pi, np.pi)
small = st.floats(-3.0, 3.0)


def _random_states(rng: np.random.Generator, k: int) -> tuple[np.ndarray, ...]:
    theta = rng.uniform(-1.4, 1.4, k)
    phi = rng.uniform(-np.pi, np.pi, k)
    eta = rng.normal(0.0, 1.0, (k, 3))
    return theta, phi, eta


@settings(max_examples=200, deadline=None)
@given(
    theta=angles,
    phi=headings,
    v=small,
    wt=small,
    wp=small,
    mu=st.tuples(small, small, small),
    mu_dot=st.tuples(small, small, small),
)
def test_regressor_reproduces_hand_point_dynamics(theta, phi, v, wt, wp, mu, mu_dot) -> None:
    """Y ϕ == M μ̇ + C μ + D ṗ (eq. 7-9) for the design's true ϕ."""
    th, ph, eta = np.array([theta]), np.array([phi]), np.array([[v, wt, wp]])
    J, Jd = hand_jacobians(th, ph, eta[:, 1], eta[:, 2], DESIGN.hand_offset_m)
    p_dot = (hand_matrix(th, ph, DESIGN.hand_offset_m) @ eta[:, :, None])[:, :, 0]
    mu_a, mu_dot_a = np.array([mu]), np.array([mu_dot])
    Y = regressor(J, Jd, p_dot, mu_a, mu_dot_a)
    M, C, Dm = hand_dynamics(th, ph, eta, DESIGN)
    rhs = (M @ mu_dot_a[:, :, None] + C @ mu_a[:, :, None] + Dm @ p_dot[:, :, None])[:, :, 0]
    np.testing.assert_allclose(Y @ design_phi(DESIGN), rhs, rtol=1e-9, atol=1e-9)


def test_regressor_many_states_with_full_damping() -> None:
    """The identity holds vectorised and with a full (non-diagonal) D̄."""
    rng = np.random.default_rng(3)
    design = VehicleDesign(damping=tuple(tuple(r) for r in rng.normal(0.0, 1.0, (3, 3))))
    theta, phi, eta = _random_states(rng, 500)
    J, Jd = hand_jacobians(theta, phi, eta[:, 1], eta[:, 2], design.hand_offset_m)
    p_dot = (hand_matrix(theta, phi, design.hand_offset_m) @ eta[:, :, None])[:, :, 0]
    mu, mu_dot = rng.normal(size=(500, 3)), rng.normal(size=(500, 3))
    M, C, Dm = hand_dynamics(theta, phi, eta, design)
    rhs = (M @ mu_dot[:, :, None] + C @ mu[:, :, None] + Dm @ p_dot[:, :, None])[:, :, 0]
    np.testing.assert_allclose(regressor(J, Jd, p_dot, mu, mu_dot) @ design_phi(design), rhs, atol=1e-9)


def test_j_inverts_a_and_tau_bar_round_trip() -> None:
    """J = A⁻¹ (eq. 5-6) and τ̄ = Aᵀτ ⇔ Jᵀτ̄ = τ (eq. 8)."""
    rng = np.random.default_rng(0)
    theta, phi, eta = _random_states(rng, 300)
    J, _ = hand_jacobians(theta, phi, eta[:, 1], eta[:, 2], DESIGN.hand_offset_m)
    A = hand_matrix(theta, phi, DESIGN.hand_offset_m)
    np.testing.assert_allclose(J @ A, np.broadcast_to(np.eye(3), J.shape), atol=1e-12)
    tau = rng.normal(0.0, 10.0, (300, 3))
    tau_bar = tau_bar_from_hand_force(tau, theta, phi, DESIGN.hand_offset_m)
    np.testing.assert_allclose(tau_bar, (A.transpose(0, 2, 1) @ tau[:, :, None])[:, :, 0], atol=1e-12)
    np.testing.assert_allclose((J.transpose(0, 2, 1) @ tau_bar[:, :, None])[:, :, 0], tau, atol=1e-9)


def test_jdot_matches_finite_differences() -> None:
    """Analytic J̇ vs central differences along θ̇, φ̇, with and without the cos floor."""
    rng = np.random.default_rng(1)
    theta, phi, eta = _random_states(rng, 300)
    td, pd = eta[:, 1], eta[:, 2]
    h = 1e-6
    for floor in (0.0, 0.3):
        _, Jd = hand_jacobians(theta, phi, td, pd, 0.5, floor)
        Jp, _ = hand_jacobians(theta + h * td, phi + h * pd, td, pd, 0.5, floor)
        Jm, _ = hand_jacobians(theta - h * td, phi - h * pd, td, pd, 0.5, floor)
        away = np.abs(np.abs(np.cos(theta)) - floor) > 1e-3  # the floored J has a kink on the floor
        np.testing.assert_allclose(((Jp - Jm) / (2 * h))[away], Jd[away], atol=1e-6)


def test_cos_floor_keeps_j_finite_at_90_degrees() -> None:
    theta = np.array([np.pi / 2, -np.pi / 2, np.pi / 2 - 1e-12])
    J, Jd = hand_jacobians(theta, np.zeros(3), np.ones(3), np.ones(3), 0.5, 0.5)
    assert np.isfinite(J).all() and np.isfinite(Jd).all()
    assert np.abs(J).max() <= 1.0 / (0.5 * 0.5) + 1e-12


def test_rigidity_annihilates_translation() -> None:
    """Lemma 1: R (1_n ⊗ μ) = 0."""
    rng = np.random.default_rng(2)
    for _ in range(20):
        p = SHAPE + rng.normal(0.0, 0.5, SHAPE.shape)
        mu = rng.normal(size=3)
        np.testing.assert_allclose(rigidity_matrix(p, EDGES) @ np.tile(mu, 5), 0.0, atol=1e-12)


def test_pseudo_inverse_solves_and_flags_degenerate_frameworks() -> None:
    rng = np.random.default_rng(4)
    R = rigidity_matrix(SHAPE + rng.normal(0.0, 0.1, SHAPE.shape), EDGES)
    x = rng.normal(size=9)
    y, degenerate = solve_pseudo_inverse(R, x)
    assert not degenerate
    np.testing.assert_allclose(R @ y, x, atol=1e-10)
    np.testing.assert_allclose(y, np.linalg.pinv(R) @ x, atol=1e-10)
    flat = SHAPE.copy()
    flat[:, 2] = 0.0  # all five nodes coplanar: R Rᵀ loses rank
    y, degenerate = solve_pseudo_inverse(rigidity_matrix(flat, EDGES), x)
    assert degenerate and np.isfinite(y).all()


def test_reference_velocity_is_waypoint_velocity_at_the_desired_shape() -> None:
    """With z = 0 and ḋ = 0, eq. 47-48 give v_f = v_v + k_m e_v for every node."""
    p = SHAPE + np.array([3.0, -2.0, 1.0])
    wp = p[4] + np.array([0.2, 0.0, 0.0])
    v_f, z, _, dist, _ = reference_velocity(p, EDGES, D, np.zeros(9), wp, WAYPOINT_VEL, 4, 1.0, 0.5)
    np.testing.assert_allclose(z, 0.0, atol=1e-12)
    np.testing.assert_allclose(dist, D)
    np.testing.assert_allclose(v_f, np.broadcast_to(WAYPOINT_VEL + 0.5 * (wp - p[4]), (5, 3)), atol=1e-12)


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    k = axis / np.linalg.norm(axis)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * K @ K


def test_orientation_term_is_a_trivial_motion_that_turns_the_framework_back() -> None:
    """The k_o addition: R(p) v_o = 0 for any framework, and for a tilted copy of the desired shape
    it is the rotation back: ω along -axis, |ω| ≈ k_o × angle for small angles."""
    rng = np.random.default_rng(6)
    for _ in range(20):
        p = SHAPE + rng.normal(0.0, 0.3, SHAPE.shape)
        u = rng.normal(0.0, 1.0, SHAPE.shape)
        v = orientation_velocity(p, u)
        np.testing.assert_allclose(rigidity_matrix(p, EDGES) @ v.reshape(-1), 0.0, atol=1e-10)
        np.testing.assert_allclose(v.mean(axis=0), 0.0, atol=1e-12)  # no translation
    axis, angle, k_o = np.array([1.0, -1.0, 0.0]) / np.sqrt(2.0), 0.05, 0.7
    tilted = (SHAPE - SHAPE.mean(axis=0)) @ _rotation(axis, angle).T + np.array([4.0, 5.0, 6.0])
    at_rest = reference_velocity(tilted, EDGES, D, np.zeros(9), tilted[4], WAYPOINT_VEL, 4, 1.0, 0.5)[0]
    v_f, z, *_ = reference_velocity(
        tilted, EDGES, D, np.zeros(9), tilted[4], WAYPOINT_VEL, 4, 1.0, 0.5, SHAPE - SHAPE[4], k_o
    )
    np.testing.assert_allclose(z, 0.0, atol=1e-12)
    r = tilted - tilted.mean(axis=0)
    omega = np.linalg.lstsq(
        np.concatenate([np.array([[0.0, q[2], -q[1]], [-q[2], 0.0, q[0]], [q[1], -q[0], 0.0]]) for q in r]),
        (v_f - at_rest).reshape(-1),
        rcond=None,
    )[0]
    np.testing.assert_allclose(omega / (k_o * angle), -axis, atol=0.01)
    # the desired orientation itself gets nothing from the term
    untilted = SHAPE + np.array([4.0, 5.0, 6.0])
    a = reference_velocity(untilted, EDGES, D, np.zeros(9), untilted[4], WAYPOINT_VEL, 4, 1.0, 0.5)[0]
    b = reference_velocity(
        untilted, EDGES, D, np.zeros(9), untilted[4], WAYPOINT_VEL, 4, 1.0, 0.5, SHAPE - SHAPE[4], k_o
    )[0]
    np.testing.assert_allclose(a, b, atol=1e-12)


def test_dirty_derivative_tracks_analytic_derivatives() -> None:
    """The v̇_f filter: exact on ramps, lag ≈ T on a sinusoid, and on v_f along a smooth trajectory."""
    f = DirtyDerivative(0.02)
    dt = 1e-3
    for i in range(1000):  # the start-up transient decays as exp(-t/T)
        out = f.update(np.array([2.0 * i * dt, -i * dt]), dt)
    np.testing.assert_allclose(out, [2.0, -1.0], atol=1e-9)

    f.reset()
    w = 2.0
    errs = []
    for i in range(3000):
        t = i * dt
        out = f.update(np.array([np.sin(w * t)]), dt)
        if t > 0.5:
            errs.append(out[0] - w * np.cos(w * t))
    # the first-order filter's error is about T·|ẍ| = 0.02·4 = 0.08 at most
    assert np.abs(errs).max() < 0.1

    # v_f of eq. 47 along a smooth trajectory of the nodes; the reference derivative is a central
    # difference with a 1e-6 s step, i.e. the analytic derivative to ~1e-8
    rng = np.random.default_rng(5)
    amp, freq = rng.uniform(-0.4, 0.4, (5, 3)), rng.uniform(0.5, 1.5, (5, 3))

    def v_f_at(t: float) -> np.ndarray:
        p = SHAPE + amp * np.sin(freq * t) + WAYPOINT_VEL * t
        return reference_velocity(p, EDGES, D, np.zeros(9), WAYPOINT_VEL * t, WAYPOINT_VEL, 4, 1.0, 0.5)[0]

    f = DirtyDerivative(0.02)
    worst, scale = 0.0, 0.0
    for i in range(2001):
        t = i * dt
        est = f.update(v_f_at(t), dt)
        if t > 0.3:
            exact = (v_f_at(t + 1e-6) - v_f_at(t - 1e-6)) / 2e-6
            worst = max(worst, float(np.abs(est - exact).max()))
            scale = max(scale, float(np.abs(exact).max()))
    assert worst < 0.05 * scale


def _idealised_run(
    seed: int, use_nn: bool = True, adapt: bool = True, duration: float = 6.0, design: VehicleDesign = DESIGN
) -> dict[str, np.ndarray | float | None]:
    """The paper's Sec. 5 case on the idealised plant with all five nodes actuated (as in the paper).

    The paper's law and gains (`PaperGains()`: Λ = 10 I on the paper's L-scaled ϕ, no σ, no k_o),
    from θ(0) = 0, ϕ̂(0) = 0 and Ŵ(0) = 0. Plant at 1 ms (RK4), control every 1 ms. Returns the
    settling time (first time after which every |e_ij| stays below 0.1 m), the eq. 43 Lyapunov
    function per tick and more.
    """
    rng = np.random.default_rng(seed)
    p0 = SHAPE + rng.uniform(-0.5, 0.5, (5, 3))
    plant = IdealisedPlant(design, p0, np.zeros(5), rng.uniform(-np.pi, np.pi, 5))
    law = AdaptiveNNLaw(5, np.ones(5, dtype=bool), design, use_nn=use_nn, adapt=adapt, seed=seed)
    phi_true = design_phi(design)
    dt = 1e-3
    lyap, track, errs, sat, phis = [], [], [], [], []
    settle: float | None = None
    max_bar = 0.0
    for i in range(int(round(duration / dt))):
        t = i * dt
        out = law.step(
            plant.hand_pos,
            plant.hand_vel,
            plant.theta,
            plant.phi,
            plant.eta,
            WAYPOINT_VEL * t,
            WAYPOINT_VEL,
            EDGES,
            D,
            np.zeros(9),
            dt,
        )
        M, _, _ = hand_dynamics(plant.theta, plant.phi, plant.eta, design, law.cos_floor)
        # eq. 43 with the true ϕ (known here) and W = 0 (no disturbance), so W̃ = -Ŵ
        lyap.append(lyapunov(out.z, out.v_tilde, M, phi_true - law.phi_hat, -law.w_hat, law.kernel_gains))
        track.append(0.25 * out.z @ out.z + 0.5 * np.einsum("ki,kij,kj->", out.v_tilde, M, out.v_tilde))
        e = float(np.abs(out.edge_error).max())
        errs.append(e)
        sat.append(out.saturated.copy())
        phis.append(law.phi_hat.copy())
        if e >= 0.1:
            settle = None
        elif settle is None:
            settle = t
        max_bar = max(max_bar, float((np.abs(out.tau_bar) / design.limits).max()))
        plant.step(out.tau_bar, dt)
    return {
        "settle": settle,
        "lyap": np.array(lyap),
        "track": np.array(track),
        "err": np.array(errs),
        "max_bar": max_bar,
        "phi_hat": law.phi_hat.copy(),
        "phi_hat_t": np.array(phis),
        "w_hat": law.w_hat.copy(),
        "sat": np.array(sat),
    }


@pytest.fixture(scope="module")
def paper_runs():
    """`paper_runs(seed, use_nn)`: the 10 s idealised run, made once per module and key."""
    return functools.cache(lambda seed, nn: _idealised_run(seed, use_nn=nn, duration=10.0))


# seed 0 in the default suite, one representative with and without the NN; seeds 1 and 2 (each 10 s
# of the law at 1 kHz, ~3 s of CPU a run) with the slow runs
SEEDS = [0, pytest.param(1, marks=pytest.mark.slow), pytest.param(2, marks=pytest.mark.slow)]


@pytest.mark.parametrize("use_nn", [True, False])
@pytest.mark.parametrize("seed", SEEDS)
def test_idealised_plant_converges(paper_runs, seed: int, use_nn: bool) -> None:
    """Every |e_ij| below 0.1 m within 7 s and staying there (paper Fig. 9a: about 4 s).

    Measured 2.0-5.8 s with the NN and 2.2-6.4 s without on these seeds; over 20 seeds (the slow
    `test_idealised_plant_settling_over_seeds`) the NN's median is 3.5 s and its worst 6.3 s.
    """
    run = paper_runs(seed, use_nn)
    assert run["settle"] is not None and run["settle"] < 7.0, run["settle"]
    assert run["err"][-1] < 0.05


@pytest.mark.slow
def test_idealised_plant_settling_over_seeds() -> None:
    """The paper's law (paper coordinates, gains of Sec. 5) at a 1 kHz control rate on 20 seeds
    (initial hand points U[-0.5, 0.5]³ about the shape, random headings, θ(0) = 0): the median
    settling time (every |e_ij| < 0.1 m from then on) is under 4 s and the worst under 7 s
    (measured 3.5 s and 6.3 s; 5 of the 20 take over 5 s). The rate it needs: the same at 200 and
    100 Hz (control held between ticks, plant at 1 ms); at 50 Hz 4 of the 20 never settle within
    10 s, at 20 Hz none does."""
    settle = [_idealised_run(seed, duration=10.0)["settle"] for seed in range(20)]
    assert all(s is not None for s in settle), settle
    assert float(np.median(settle)) < 4.0, settle
    assert max(settle) < 7.0, settle


@pytest.mark.parametrize("use_nn", [True, False])
@pytest.mark.parametrize("seed", SEEDS)
def test_idealised_plant_lyapunov_decreases(paper_runs, seed: int, use_nn: bool) -> None:
    """W_total of eq. 43 falls over the run.

    The proof (eq. 51-54) covers neither the filtered v̇_f nor the pitch guard and
    saturation: on 0.25 s window averages W_total must be non-increasing (to 0.2 % of
    its start) wherever no vehicle was saturated in the window, and rise by at most 5 %
    of its start anywhere. It ends lower, and its tracking part ¼zᵀz + ½ṽᵀMṽ ends below
    5 % of its start. ϕ̃ need not vanish (no persistent excitation), so the total settles
    at its ½ϕ̃ᵀΛ⁻¹ϕ̃ floor rather than at zero.
    """
    run = paper_runs(seed, use_nn)
    lyap, track, sat = run["lyap"], run["track"], run["sat"]
    assert np.isfinite(lyap).all()
    n = lyap.size // 250 * 250
    windows = lyap[:n].reshape(-1, 250).mean(axis=1)
    free = ~sat[:n].reshape(-1, 250, sat.shape[1]).any(axis=(1, 2))
    rise = np.diff(windows)
    assert (rise[free[1:] & free[:-1]] <= 0.002 * lyap[0]).all()
    assert (rise <= 0.05 * lyap[0]).all(), rise.max()
    assert lyap[-1] < 0.8 * lyap[0]
    assert track[-1] < 0.05 * track[0]


@pytest.mark.parametrize("use_nn", [True, False])
@pytest.mark.parametrize("seed", SEEDS)
def test_idealised_plant_phi_hat_slows(paper_runs, seed: int, use_nn: bool) -> None:
    """ϕ̂'s rate falls as ṽ goes: over the 10 s run its last second's is under a fifth of its first's
    (measured 2-10 %)."""
    ph = paper_runs(seed, use_nn)["phi_hat_t"]  # (T, 5, 12), 1 ms apart
    rate = np.abs(np.diff(ph, axis=0)).sum(axis=(1, 2))
    assert np.isfinite(ph).all()
    assert rate[-1000:].mean() < 0.2 * rate[:1000].mean()


@pytest.mark.slow  # a 30 s run; the default suite's `test_idealised_plant_phi_hat_slows` shows the trend
def test_idealised_plant_phi_hat_settles() -> None:
    """ϕ̂ settles to constants (paper Fig. 9b), not to the true ϕ (no persistent excitation).

    Seed 2, the slowest of the three: over 30 s the last second's rate is under 1 % of the first's
    (measured 0.2 %) and the last 5 s move no entry by 2 % of the largest |ϕ̂| (measured 0.4 %).
    """
    ph = _idealised_run(2, duration=30.0)["phi_hat_t"]
    rate = np.abs(np.diff(ph, axis=0)).sum(axis=(1, 2))
    assert rate[-1000:].mean() < 0.01 * rate[:1000].mean()
    assert np.abs(ph[-1] - ph[-5000]).max() < 0.02 * np.abs(ph).max()


@pytest.mark.parametrize("use_nn,adapt", [(False, True), (True, False), (False, False)])
def test_ablations_run_and_stay_finite(use_nn: bool, adapt: bool) -> None:
    run = _idealised_run(0, use_nn=use_nn, adapt=adapt, duration=3.0)
    assert np.isfinite(run["err"]).all() and np.isfinite(run["lyap"]).all()
    if not adapt:
        assert (run["phi_hat"] == 0.0).all()
    if not use_nn:
        assert (run["w_hat"] == 0.0).all()
    assert run["max_bar"] <= 1.0 + 1e-12


def _reference(active: np.ndarray | None = None) -> Reference:
    kw = {} if active is None else {"active": active}
    return Reference(
        waypoint=np.zeros(3),
        waypoint_vel=WAYPOINT_VEL,
        edges=EDGES,
        d=D,
        d_dot=np.zeros(9),
        shape=SHAPE - SHAPE[4],
        **kw,
    )


def _measurement(
    rng: np.random.Generator, theta: np.ndarray | None = None, offset: float = 0.5
) -> Measurement:
    th = rng.uniform(-0.5, 0.5, 5) if theta is None else np.concatenate([theta, [0.0]])
    plant = IdealisedPlant(
        DESIGN,
        SHAPE + rng.uniform(-offset, offset, (5, 3)),
        th,
        rng.uniform(-np.pi, np.pi, 5),
        rng.normal(0.0, 1.0, (5, 3)),
    )
    return plant.measurement()


def test_controller_conforms_and_returns_the_logged_fields() -> None:
    ctrl = AdaptiveNNController()
    assert isinstance(ctrl, Controller)
    ctrl.reset(0)
    cmd = ctrl(_measurement(np.random.default_rng(0)), _reference(), 1e-3)
    assert cmd.tau_bar.shape == (4, 3) and cmd.tau_hand.shape == (4, 3)
    assert cmd.phi_hat.shape == (4, 12) and cmd.w_hat_norm.shape == (4,)
    assert cmd.disturbance_estimate.shape == (4, 3)
    assert np.isfinite(cmd.tau_bar).all()


def test_saturation_respected_and_tau_hand_consistent() -> None:
    rng = np.random.default_rng(7)
    ctrl = AdaptiveNNController()
    ctrl.reset(1)
    for _ in range(50):
        meas = _measurement(rng, offset=5.0)  # large errors: the law asks for more than the actuators give
        cmd = ctrl(meas, _reference(), 1e-3)
        assert (np.abs(cmd.tau_bar) <= DESIGN.limits + 1e-12).all()
        np.testing.assert_allclose(
            tau_bar_from_hand_force(cmd.tau_hand, meas.theta, meas.phi, DESIGN.hand_offset_m),
            cmd.tau_bar,
            atol=1e-9,
        )
    assert ctrl.last is not None and ctrl.last.saturated.any()


def test_adaptation_frozen_while_saturated() -> None:
    rng = np.random.default_rng(8)
    ctrl = AdaptiveNNController()
    ctrl.reset(0)
    meas = _measurement(rng, offset=5.0)
    cmd = ctrl(meas, _reference(), 1e-3)
    sat = ctrl.last.saturated
    assert sat.any()
    np.testing.assert_array_equal(cmd.phi_hat[sat], 0.0)
    assert (cmd.w_hat_norm[sat] == 0.0).all()


def test_parameter_dead_zone_holds_phi_hat_only_for_small_velocity_errors() -> None:
    """phi_deadzone_mps: a vehicle whose |ṽ| is below it keeps ϕ̂ (no eq. 49, no σ term); above it ϕ̂ moves."""
    meas = _measurement(np.random.default_rng(10))
    probe = AdaptiveNNController(phi_leak=0.1, freeze_when_saturated=False)
    probe.reset(0)
    probe(meas, _reference(), 1e-3)
    speed = np.linalg.norm(probe.last.v_tilde[:4], axis=1)
    cut = float(np.median(speed))
    ctrl = AdaptiveNNController(phi_leak=0.1, phi_deadzone_mps=cut, freeze_when_saturated=False)
    ctrl.reset(0)
    ctrl.law.phi_hat[:] = 0.5  # a non-zero ϕ̂, so that a running σ term would show too
    cmd = ctrl(meas, _reference(), 1e-3)
    np.testing.assert_allclose(ctrl.last.v_tilde, probe.last.v_tilde)
    held = speed <= cut
    assert held.any() and (~held).any()
    np.testing.assert_array_equal(cmd.phi_hat[held], 0.5)
    assert (np.abs(cmd.phi_hat[~held] - 0.5) > 0.0).any(axis=1).all()


def test_no_nan_near_vertical_and_pitch_guard_pushes_back() -> None:
    rng = np.random.default_rng(9)
    ctrl = AdaptiveNNController()
    ctrl.reset(0)
    for th in (np.pi / 2 - 1e-9, -np.pi / 2 + 1e-9, 1.2, -1.2, np.pi / 2 + 0.1):
        theta = np.full(4, th)
        for _ in range(20):
            meas = _measurement(rng, theta=theta)
            eta = meas.eta.copy()
            eta[:, 1] = 0.0  # not already pitching back: then the guard's PD is purely restoring
            meas = dataclasses.replace(meas, eta=eta)
            cmd = ctrl(meas, _reference(), 1e-3)
            assert np.isfinite(cmd.tau_bar).all() and np.isfinite(cmd.tau_hand).all()
            assert np.isfinite(cmd.phi_hat).all() and np.isfinite(cmd.disturbance_estimate).all()
            # beyond the pitch limit the pitch torque pushes back towards level
            if abs(th) > DESIGN.max_pitch_rad:
                assert (np.sign(th) * cmd.tau_bar[:, 1] <= 1e-12).all()


def test_inactive_vehicle_gets_zero_command_and_its_edges_dropped() -> None:
    rng = np.random.default_rng(10)
    ctrl = AdaptiveNNController()
    ctrl.reset(0)
    active = np.array([True, True, False, True])
    for _ in range(5):
        cmd = ctrl(_measurement(rng), _reference(active), 1e-3)
        np.testing.assert_array_equal(cmd.tau_bar[2], 0.0)
        np.testing.assert_array_equal(cmd.phi_hat[2], 0.0)
        assert np.abs(cmd.tau_bar[active]).max() > 0.0
    out = ctrl.last
    assert not out.degenerate
    kept = EDGES[out.edge_mask]
    # the 4 edges touching vehicle 2 are gone; the 5 left are independent (R Rᵀ regular)
    assert not (kept == 2).any() and kept.shape[0] == 5


def test_degenerate_framework_is_flagged_and_commanded_finitely() -> None:
    """All nodes coplanar (R Rᵀ singular): the law flags it and still commands finite, damped inputs; a
    disabled vehicle on top gets zero command and its edges leave the graph."""
    law = AdaptiveNNLaw(5, np.array([1, 1, 1, 1, 0], dtype=bool), DESIGN, seed=0)
    flat = SHAPE.copy()
    flat[:, 2] = 0.0
    args = (np.zeros((5, 3)), np.zeros(4), np.zeros(4), np.zeros((4, 3)), np.zeros(3), WAYPOINT_VEL, EDGES)
    out = law.step(flat, *args, D, np.zeros(9), 0.05)
    assert out.degenerate and np.isfinite(out.tau_bar).all() and np.isfinite(out.v_f).all()
    out = law.step(flat, *args, D, np.zeros(9), 0.05, np.array([True, False, True, True]))
    assert out.degenerate and not out.edge_mask.all() and (out.tau_bar[1] == 0.0).all()
    out = law.step(SHAPE, *args, D, np.zeros(9), 0.05)
    assert not out.degenerate and out.edge_mask.all()


def test_reset_is_deterministic() -> None:
    rng = np.random.default_rng(11)
    meas = [_measurement(rng) for _ in range(10)]
    outs = []
    for _ in range(2):
        ctrl = AdaptiveNNController(gains=PaperGains())
        ctrl.reset(3)
        outs.append(np.array([ctrl(m, _reference(), 1e-3).tau_bar for m in meas]))
    np.testing.assert_array_equal(outs[0], outs[1])
