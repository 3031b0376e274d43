"""The paper's rigidity-graph adaptive backstepping law with an NN disturbance estimator (method.md §1-§4).

The equations run in one place, the compiled `kernels.law.tick_kernel`; this module holds the law's
settings and state and calls it. `uuvtransport.reference.control` writes the same equations plainly
(the oracle the tests hold the kernel to).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from uuvtransport.config.schema import CONTROLLER_KIND_DEFAULTS
from uuvtransport.control.interface import (
    ALL_VEHICLES,
    N_VEHICLES,
    PAYLOAD_NODE,
    Command,
    Measurement,
    Reference,
    VehicleDesign,
)
from uuvtransport.kernels import bind
from uuvtransport.kernels.law import LawArgs, LawBuffers, LawGains, LawInput, LawMemory, tick_kernel

_PAPER = CONTROLLER_KIND_DEFAULTS["paper"]

__all__ = [
    "PHI_COORDINATES",
    "phi_gain_diagonal",
    "PaperGains",
    "LawOutput",
    "AdaptiveNNLaw",
    "AdaptiveNNController",
]

# `LawInput.shape` when the orientation term is off. Left writeable (the kernel never writes it): numba
# types a read-only array differently, and a second type would compile the kernel a second time mid-run.
_NO_SHAPE = np.zeros((0, 3))


PHI_COORDINATES = ("paper", "unscaled")
# ϕ_j enters the regressor through L^-e_j (J's rows 2 and 3 carry 1/L), method.md §1
_PHI_L_EXPONENTS = np.array([0.0, 2.0, 2.0, 0.0, 1.0, 1.0, 1.0, 2.0, 2.0, 1.0, 2.0, 2.0])


def phi_gain_diagonal(lam: float, L: float, coordinates: str) -> np.ndarray:
    """Λ's diagonal (12,) on ϕ = (m, I1, I2, D̄11, ..., D̄33) for eq. 49 run in `coordinates` (method.md §3).

    'paper': Λ = lam·I on the paper's ϕ' = (m, I1/L², I2/L², D̄11, D̄12/L, D̄13/L, D̄21/L, D̄22/L², D̄23/L²,
    D̄31/L, D̄32/L², D̄33/L²), i.e. lam·L^(2 e_j) on ϕ (lam/16 and lam/4 for L = 0.5 m). 'unscaled':
    Λ = lam·I on ϕ itself. `reference.control.phi_gain_diagonal` writes the same.
    """
    if coordinates == "unscaled":
        return np.full(12, float(lam))
    if coordinates == "paper":
        return float(lam) * float(L) ** (2.0 * _PHI_L_EXPONENTS)
    raise ValueError(f"expected coordinates in {PHI_COORDINATES}, got {coordinates!r}")


@dataclass(frozen=True)
class PaperGains:
    """The gains of Theorem 1 (eq. 46-50), defaults from the paper's Sec. 5.

    Attributes:
        k_a: velocity-error gain k_a, N·s/m (eq. 46).
        k_v: distance-error gain k_v, 1/s per m² of z (eq. 47).
        k_m: waypoint gain k_m, 1/s (eq. 48).
        k_c: NN weight leakage k_c, s/m (eq. 50).
        lam: Λ = lam·I, the parameter adaptation gain (eq. 49), in `coordinates`.
        s: S = s·I, the NN weight metric (eq. 50).
        phi_hat0: initial value of every entry of ϕ̂.
        w_hat0: initial value of every entry of Ŵ.
        k_o: orientation gain, 1/s: a trivial-motion addition to eq. 47, 0 in the paper
            (`reference.control.reference_velocity`).
        coordinates: the ϕ that Λ = lam·I acts on: 'paper' (the paper's L-scaled ϕ', its eq. 9) or
            'unscaled' (ϕ in SI units, as `reference.control.design_phi`); see `phi_gain_diagonal`.
    """

    # the paper's Sec. 5 gains are written once, as the `paper` kind's defaults (config.schema)
    k_a: float = _PAPER["k_a"]
    k_v: float = _PAPER["k_v"]
    k_m: float = _PAPER["k_m"]
    k_c: float = _PAPER["k_c"]
    lam: float = _PAPER["adapt_gain"]
    s: float = 1.0
    phi_hat0: float = 0.0
    w_hat0: float = 0.0
    k_o: float = _PAPER["k_o"]
    coordinates: str = _PAPER["adapt_coordinates"]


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
        ϕ̂̇_i = -Λ Y_iᵀ ṽ_i                                     (eq. 49, Λ diagonal: `phi_gain_diagonal`)
        Ŵ̇_i = S⁻¹ (ψ_i ṽ_iᵀ - k_c |ṽ_i| Ŵ_i)                   (eq. 50)

    with Y_i = Y(p_i, ṗ_i, v_f,i, v̇_f,i) (eq. 9) and τ̄_i = A_iᵀ τ_i. The rows of τ,
    ϕ̂ and Ŵ exist only for actuated nodes; unactuated nodes (the payload) still
    enter R, z, v_f and e_v through their measured p and v. ϕ̂ and Ŵ are
    integrated by explicit Euler with the tick's dt. The norm in eq. 50 is each
    vehicle's own |ṽ_i| (a decentralised choice; the leakage argument of eq. 51-54
    holds term by term).

    Choices the paper leaves open, made here:
      - v̇_f: a filtered derivative (`reference.control.DirtyDerivative`) with time constant
        `vf_filter_tau_s` on the stacked
        v_f (a filtered backward difference, lag ≈ T); reset when the edge set changes.
      - NN inputs (method.md §4), a = 9, χ_i = (1, (p_i - p_leader)/ℓ_p, ṗ_i/ℓ_v, ṽ_i/ℓ_v)
        with ℓ_p = `nn_length_scale_m` (2 m, the formation's size) and
        ℓ_v = `nn_speed_scale_mps` (1 m/s). Positions are taken relative to the
        payload node so that χ stays O(1) however far (50 m+) the formation travels,
        and the cable's pull depends on exactly that relative geometry. V_i is
        drawn U[-1, 1] from the seed, so each preactivation is O(1) and the
        sigmoids work in their graded range. Hidden nodes L = 3n - 6 (9 for n = 5).
      - Cos floor: J uses |cθ| ≥ `cos_floor` (default cos(design.max_pitch_rad)),
        see `reference.control.hand_jacobians`.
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
      - Roll compensation (`roll_compensation`, an addition; 0 as in the paper, whose model has no
        roll): the model's pitch torque acts about -e3 and its yaw torque about e2, but the body's
        actuators act about its -y and z axes, which the roll r turns about e1. With it, τ̄'s
        (pitch, yaw) is turned by roll_compensation·r before the limits, so that the actuators
        realise the model's torques on a rolled hull; `tau_hand` is taken back in the model's axes.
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
        roll_compensation: the share of each vehicle's measured roll by which τ̄'s pitch and yaw
            torques are turned onto the body's actuators (0: the paper's, the body's axes; 1: all of it).
        phi_leak: σ-modification gain on ϕ̂, 1/s.
        phi_deadzone_mps: |ṽ_i| below which vehicle i's ϕ̂ is held, m/s.
        nn_length_scale_m, nn_speed_scale_mps: the NN input scales.
        seed: seeds V.

    The tick itself is `kernels.law.tick_kernel` (compiled; `uuvtransport.reference.control` has the
    same equations written plainly, and tests hold the two together); this class keeps the law's
    state and settings and does the bookkeeping around it (the edge set, the v̇_f filter's seeding).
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
        roll_compensation: float = 0.0,
        phi_leak: float = 0.0,
        phi_deadzone_mps: float = 0.0,
        nn_length_scale_m: float = 2.0,
        nn_speed_scale_mps: float = 1.0,
        seed: int = 0,
    ) -> None:
        self.n = int(n_nodes)
        actuated = np.asarray(actuated, dtype=bool).reshape(self.n)
        self.act = np.flatnonzero(actuated).astype(np.int64)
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
        self.roll_compensation = float(roll_compensation)
        self.phi_leak = float(phi_leak)
        self.phi_deadzone = float(phi_deadzone_mps)
        self.inv_lp = 1.0 / float(nn_length_scale_m)
        self.inv_lv = 1.0 / float(nn_speed_scale_mps)
        self.L = float(design.hand_offset_m)
        self.limits = design.limits
        self.vf_tau_s = float(vf_filter_tau_s)
        if self.vf_tau_s <= 0.0:
            raise ValueError(f"the filter time constant must be positive, got {vf_filter_tau_s}")
        self._tick_entry: Any = None  # `tick_kernel` bound to this law's argument types, at the first tick
        self.kernel_gains = LawGains(
            L=self.L,
            cos_floor=self.cos_floor,
            k_a=float(gains.k_a),
            k_v=float(gains.k_v),
            k_m=float(gains.k_m),
            k_o=float(gains.k_o),
            k_c=float(gains.k_c),
            lam=phi_gain_diagonal(gains.lam, self.L, gains.coordinates),
            s=float(gains.s),
            phi_leak=self.phi_leak,
            phi_deadzone=self.phi_deadzone,
            pitch_guard=self.pitch_guard,
            pitch_kp=self.pitch_kp,
            pitch_kd=self.pitch_kd,
            inv_lp=self.inv_lp,
            inv_lv=self.inv_lv,
            rcond=1e-8,
            use_nn=self.use_nn,
            adapt=self.adapt,
            freeze_when_saturated=self.freeze_when_saturated,
            roll_comp=self.roll_compensation,
            limits=np.ascontiguousarray(design.limits, dtype=float),
            act=self.act,
            leader=self.leader,
        )
        self._all_on = np.ones(self.act.shape[0], dtype=bool)
        self._no_roll = np.zeros(self.act.shape[0])
        self.reset(seed)

    def reset(self, seed: int) -> None:
        """ϕ̂ ← phi_hat0, Ŵ ← w_hat0, V redrawn from `seed`, v̇_f filter cleared."""
        k = self.act.shape[0]
        g = self.gains
        self.phi_hat = np.full((k, 12), g.phi_hat0)
        self.w_hat = np.full((k, self.nn_hidden, 3), g.w_hat0 if self.use_nn else 0.0)
        rng = np.random.default_rng(seed)
        self.V = rng.uniform(-1.0, 1.0, size=(k, self.nn_inputs + 1, self.nn_hidden))
        self.reset_filter()
        self._edge_key: bytes | None = None
        self._all_edges = np.ones(0, dtype=bool)

    def reset_filter(self) -> None:
        """Forget the v̇_f filter's state: its next sample seeds it (v̇_f = 0 on that tick)."""
        self._vf_y: np.ndarray | None = None
        self._vf_dt, self._vf_gain = 0.0, 0.0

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
        roll: np.ndarray | None = None,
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
            roll: (k,) the actuated nodes' roll about e1, rad (used when roll_compensation ≠ 0;
                None: 0).

        Returns:
            The tick's `LawOutput`.
        """
        n, k = self.n, self.act.shape[0]
        edges = np.asarray(edges, dtype=np.int64)
        d = np.asarray(d, dtype=float)
        d_dot = np.asarray(d_dot, dtype=float)
        edge_mask = self._all_edges if self._all_edges.shape[0] == edges.shape[0] else None
        if edge_mask is None:
            edge_mask = self._all_edges = np.ones(edges.shape[0], dtype=bool)
        if enabled is not None and np.count_nonzero(enabled) < enabled.size:
            enabled = np.ascontiguousarray(enabled, dtype=bool)
            # every edge touching a disabled vehicle leaves the graph for the tick
            node_ok = np.ones(n, dtype=bool)
            node_ok[self.act[~enabled]] = False
            edge_mask = node_ok[edges[:, 0]] & node_ok[edges[:, 1]]
            edges, d, d_dot = edges[edge_mask], d[edge_mask], d_dot[edge_mask]
        else:
            enabled = self._all_on
        key = edge_mask.tobytes() + edges.tobytes()
        if key != self._edge_key:
            # a changed graph makes v_f jump: a derivative across the jump is meaningless
            self.reset_filter()
            self._edge_key = key
        # the v̇_f filter: seeded by its first sample, its gain 1 - exp(-dt/T) kept while dt is
        y = self._vf_y
        seed = y is None or dt <= 0.0
        if y is None or seed:
            y = np.empty((n, 3))
        elif dt != self._vf_dt:
            self._vf_dt, self._vf_gain = dt, -np.expm1(-dt / self.vf_tau_s)
        m = edges.shape[0]
        inp = LawInput(
            p=np.ascontiguousarray(p, dtype=float),
            v=np.ascontiguousarray(v, dtype=float),
            theta=np.ascontiguousarray(theta, dtype=float),
            phi=np.ascontiguousarray(phi, dtype=float),
            eta=np.ascontiguousarray(eta, dtype=float),
            roll=self._no_roll if roll is None else np.ascontiguousarray(roll, dtype=float),
            enabled=enabled,
            edges=np.ascontiguousarray(edges),
            d=np.ascontiguousarray(d),
            d_dot=np.ascontiguousarray(d_dot),
            waypoint=np.ascontiguousarray(waypoint, dtype=float),
            waypoint_vel=np.ascontiguousarray(waypoint_vel, dtype=float),
            shape=_NO_SHAPE if shape is None else np.ascontiguousarray(shape, dtype=float),
            dt=float(dt),
            vf_gain=float(self._vf_gain),
            vf_seed=seed,
        )
        out = LawBuffers(
            v_f=np.empty((n, 3)),
            v_f_dot=np.empty((n, 3)),
            v_tilde=np.empty((n, 3)),
            z=np.empty(m),
            edge_error=np.empty(m),
            R=np.empty((m, 3 * n)),
            tau_bar=np.empty((k, 3)),
            tau_hand=np.empty((k, 3)),
            tau_law=np.empty((k, 3)),
            disturbance=np.empty((k, 3)),
            saturated=np.empty(k, dtype=np.bool_),
            degenerate=np.empty(1, dtype=np.bool_),
        )
        mem = LawMemory(self.phi_hat, self.w_hat, self.V, y)
        if self._tick_entry is None:
            # the kernel's entry point for exactly these argument types, which this method always
            # builds the same way (no per-call typing of the four NamedTuples: ~8 µs a tick)
            self._tick_entry = bind(tick_kernel, self.kernel_gains, inp, mem, out)
        self._tick_entry(self.kernel_gains, inp, mem, out)
        if seed:
            self._vf_y = y
        return LawOutput(
            tau_bar=out.tau_bar,
            tau_hand=out.tau_hand,
            tau_law=out.tau_law,
            v_f=out.v_f,
            v_f_dot=out.v_f_dot,
            v_tilde=out.v_tilde,
            z=out.z,
            edge_error=out.edge_error,
            edge_mask=edge_mask,
            disturbance=out.disturbance,
            saturated=out.saturated,
            degenerate=bool(out.degenerate[0]),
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
    see `reference.control.reference_velocity`) runs only while `ref.tethered` is all true.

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

    def compiled(self, edges: np.ndarray, dt: float) -> tuple[LawArgs, float]:
        """The law's arrays for the compiled tick (`kernels.law.controller_tick`) over ticks of `dt` s
        with the fixed edge set `edges` and every vehicle enabled, and the v̇_f filter's gain; call after
        `reset`. The law's own bookkeeping is set as its first such tick leaves it, so that calling
        the controller itself afterwards goes on from where the compiled ticks left off."""
        law = self.law
        n, k = law.n, law.act.shape[0]
        y = np.empty((n, 3))
        m = len(edges)
        args = LawArgs(
            gains=law.kernel_gains,
            memory=LawMemory(law.phi_hat, law.w_hat, law.V, y),
            buffers=LawBuffers(
                np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty(m), np.empty(m),
                np.empty((m, 3 * n)), np.empty((k, 3)), np.empty((k, 3)), np.empty((k, 3)), np.empty((k, 3)),
                np.empty(k, dtype=np.bool_), np.empty(1, dtype=np.bool_),
            ),
            p=self._p,
            v=self._v,
            enabled=np.ones(k, dtype=np.bool_),
            no_shape=_NO_SHAPE,
        )  # fmt: skip
        gain = float(-np.expm1(-dt / law.vf_tau_s))  # AdaptiveNNLaw.step's, for this dt
        law._vf_y, law._vf_dt, law._vf_gain = y, dt, gain
        edges64 = np.asarray(edges, dtype=np.int64)
        law._all_edges = np.ones(m, dtype=bool)
        law._edge_key = law._all_edges.tobytes() + np.ascontiguousarray(edges64).tobytes()
        self.last = None
        return args, gain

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
            meas.roll,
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
