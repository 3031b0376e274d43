"""The control side's compiled kernels against their plain-numpy oracle (uuvtransport.reference.control)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from uuvtransport.config.schema import load_scenario
from uuvtransport.control.adaptive_nn import AdaptiveNNLaw, PaperGains
from uuvtransport.control.interface import VehicleDesign
from uuvtransport.kernels.law import LawBuffers, LawGains, LawInput, LawMemory, tick_kernel
from uuvtransport.kernels.measure import Kinematics, vehicle_kinematics
from uuvtransport.kernels.metrics import FrameBuffers, FrameInput, log_frame, tick_figures
from uuvtransport.reference import control as ref

DESIGN = VehicleDesign()
SHAPE = np.array([[1.0, 1.0, 2.0], [-1.0, 1.0, 2.0], [-1.0, -1.0, 2.0], [1.0, -1.0, 2.0], [0.0, 0.0, 0.0]])
EDGES = np.array([[0, 1], [1, 2], [2, 3], [3, 0], [0, 2], [0, 4], [1, 4], [2, 4], [3, 4]], dtype=np.int64)
D = np.linalg.norm(SHAPE[EDGES[:, 0]] - SHAPE[EDGES[:, 1]], axis=1)
LAW_FIELDS = (
    "v_f",
    "v_f_dot",
    "v_tilde",
    "z",
    "edge_error",
    "R",
    "tau_bar",
    "tau_hand",
    "tau_law",
    "disturbance",
)


def _gains(
    use_nn: bool = True,
    adapt: bool = True,
    k_o: float = 0.0,
    act: tuple[int, ...] = (0, 1, 2, 3),
    roll_compensation: float = 0.0,
) -> LawGains:
    """The kernel's settings as `AdaptiveNNLaw` builds them, over the actuated nodes `act`."""
    actuated = np.isin(np.arange(5), act)
    law = AdaptiveNNLaw(
        5, actuated, DESIGN, PaperGains(k_a=22.0, k_v=2.0, k_c=0.3, k_o=k_o, s=1.5), use_nn=use_nn,
        adapt=adapt, phi_leak=0.3, phi_deadzone_mps=0.2, leader=4 if 4 not in act else 0,
        roll_compensation=roll_compensation,
    )  # fmt: skip
    return law.kernel_gains


def _tick(
    rng: np.random.Generator, g: LawGains, p: np.ndarray, enabled: np.ndarray, edges: np.ndarray = EDGES
) -> tuple[LawInput, LawMemory]:
    """A random tick for the kernel: pitch-guarded and saturating vehicles included."""
    k, n, hidden = g.act.shape[0], p.shape[0], 9
    keep = np.isin(edges, g.act[~enabled]).any(axis=1)
    edges = np.ascontiguousarray(edges[~keep])
    d = np.linalg.norm(SHAPE[edges[:, 0]] - SHAPE[edges[:, 1]], axis=1)
    inp = LawInput(
        p=p, v=rng.normal(0.0, 0.5, (n, 3)), theta=rng.uniform(-1.3, 1.3, k),
        phi=rng.uniform(-np.pi, np.pi, k), eta=rng.normal(0.0, 1.0, (k, 3)),
        roll=rng.uniform(-np.pi, np.pi, k), enabled=enabled, edges=edges,
        d=d, d_dot=rng.normal(0.0, 0.05, len(d)), waypoint=rng.normal(0.0, 1.0, 3),
        waypoint_vel=rng.normal(0.0, 0.5, 3),
        shape=SHAPE - SHAPE[4] if rng.uniform() < 0.7 else np.zeros((0, 3)),
        dt=float(rng.choice([0.025, 0.05])),
        vf_gain=float(rng.uniform(0.5, 1.0)), vf_seed=bool(rng.uniform() < 0.2),
    )  # fmt: skip
    mem = LawMemory(
        phi_hat=rng.normal(0.0, 2.0, (k, 12)), w_hat=rng.normal(0.0, 1.0, (k, hidden, 3)),
        V=rng.uniform(-1.0, 1.0, (k, 10, hidden)), vf_y=rng.normal(0.0, 0.5, (n, 3)),
    )  # fmt: skip
    return inp, mem


def _run_kernel(g: LawGains, inp: LawInput, mem: LawMemory) -> tuple[LawBuffers, LawMemory]:
    """tick_kernel on copies of the memory; returns its buffers and the memory after the tick."""
    n, k, m = inp.p.shape[0], g.act.shape[0], inp.edges.shape[0]
    after = LawMemory(*(a.copy() for a in mem))
    out = LawBuffers(
        *(np.full(s, np.nan) for s in [(n, 3)] * 3 + [(m,), (m,), (m, 3 * n)] + [(k, 3)] * 4),
        saturated=np.zeros(k, dtype=bool), degenerate=np.zeros(1, dtype=bool),
    )  # fmt: skip
    tick_kernel(g, inp, after, out)
    return out, after


def _assert_same(out: LawBuffers, after: LawMemory, want: dict, msg: str = "") -> None:
    for f in LAW_FIELDS:
        x, y = getattr(out, f), want[f]
        np.testing.assert_allclose(
            x, y, rtol=1e-9, atol=1e-9 * (1.0 + np.abs(y).max(initial=0.0)), err_msg=f + msg
        )
    np.testing.assert_array_equal(out.saturated, want["saturated"], err_msg=msg)
    assert bool(out.degenerate[0]) == want["degenerate"], msg
    for f in ("phi_hat", "w_hat", "vf_y"):
        y = want[f]
        np.testing.assert_allclose(
            getattr(after, f), y, rtol=1e-9, atol=1e-9 * (1.0 + np.abs(y).max()), err_msg=f + msg
        )


@pytest.mark.parametrize("roll_compensation", [0.0, 1.0])
@pytest.mark.parametrize("k_o", [0.0, 1.0])
@pytest.mark.parametrize("use_nn, adapt", [(True, True), (False, True), (True, False)])
def test_law_kernel_gives_the_reference_laws_numbers(
    k_o: float, use_nn: bool, adapt: bool, roll_compensation: float
) -> None:
    """tick_kernel against reference.control.law_tick on 300 random ticks: pitch-guarded and saturated
    vehicles, a disabled vehicle on a third of them, seeded and running filters, two tick lengths."""
    g = _gains(use_nn, adapt, k_o, roll_compensation=roll_compensation)
    rng = np.random.default_rng(11)
    n_guarded = n_saturated = n_disabled = 0
    for i in range(300):
        enabled = np.ones(4, dtype=bool)
        if i % 3 == 0:
            enabled[rng.integers(4)] = False
        inp, mem = _tick(rng, g, SHAPE + rng.normal(0.0, 0.2, (5, 3)), enabled)
        out, after = _run_kernel(g, inp, mem)
        want = ref.law_tick(g, inp, mem)
        _assert_same(out, after, want, f" (tick {i})")
        n_guarded += int((np.abs(inp.theta) > g.pitch_guard).sum())
        n_saturated += int(want["saturated"].sum())
        n_disabled += int((~enabled).sum())
        assert (out.tau_bar[~enabled] == 0.0).all()
        if adapt:  # a disabled vehicle does not adapt
            np.testing.assert_array_equal(after.phi_hat[~enabled], mem.phi_hat[~enabled])
    assert n_guarded > 50 and n_saturated > n_guarded and n_disabled == 100


def test_law_kernel_with_actuated_nodes_out_of_order() -> None:
    """Actuated nodes other than 0..k-1 (the leader node 0 unactuated) give the reference's numbers."""
    g = _gains(act=(1, 2, 3, 4))
    rng = np.random.default_rng(12)
    for i in range(50):
        inp, mem = _tick(
            rng, g, SHAPE + rng.normal(0.0, 0.2, (5, 3)), np.array([True, i % 2 == 0, True, True])
        )
        out, after = _run_kernel(g, inp, mem)
        _assert_same(out, after, ref.law_tick(g, inp, mem), f" (tick {i})")


@pytest.mark.parametrize("case", ["coplanar", "coincident", "no_edges"])
def test_law_kernel_on_a_singular_framework_gives_the_reference_laws_numbers(case: str) -> None:
    """R Rᵀ singular: all nodes coplanar (the Cholesky factor's pivots tiny, the certificate fails),
    two nodes coincident (a zero row of R, the factorisation fails) and no edges left (every vehicle
    disabled): flagged degenerate (or not, with no edges) and solved as the reference solves it."""
    g = _gains()
    rng = np.random.default_rng(13)
    for _ in range(20):
        p = SHAPE + rng.normal(0.0, 0.2, (5, 3))
        enabled = np.ones(4, dtype=bool)
        if case == "coplanar":
            p[:, 2] = 0.7
        elif case == "coincident":
            p[1] = p[0]
        else:
            enabled[:] = False
        inp, mem = _tick(rng, g, p, enabled)
        out, after = _run_kernel(g, inp, mem)
        want = ref.law_tick(g, inp, mem)
        assert want["degenerate"] == (case != "no_edges")
        # the damped solve is ill-conditioned (1/rcond): rounding differs by more than 1e-9 there
        for f in ("v_f", "tau_law", "tau_bar"):
            y = want[f]
            np.testing.assert_allclose(
                getattr(out, f), y, rtol=1e-6, atol=1e-6 * (1.0 + np.abs(y).max()), err_msg=f
            )
        assert bool(out.degenerate[0]) == want["degenerate"]
        assert np.isfinite(out.tau_bar).all() and np.isfinite(after.phi_hat).all()


def test_law_step_matches_the_reference_along_a_sequence() -> None:
    """`AdaptiveNNLaw.step` (the bookkeeping around the kernel: the v̇_f filter's seeding and gain, the
    edges dropped with a disabled vehicle, the filter reset on a change of graph) against the reference
    law with its own `DirtyDerivative`, over 200 ticks."""
    law = AdaptiveNNLaw(
        5, np.array([1, 1, 1, 1, 0], dtype=bool), DESIGN, PaperGains(k_o=0.5), seed=4, roll_compensation=0.8
    )
    g = law.kernel_gains
    mem = LawMemory(law.phi_hat.copy(), law.w_hat.copy(), law.V.copy(), np.zeros((5, 3)))
    filt = ref.DirtyDerivative(law.vf_tau_s)
    rng = np.random.default_rng(14)
    graph = None
    for i in range(200):
        enabled = np.array([True, not 80 <= i < 120, True, True])
        dt = 0.025 if 50 <= i < 70 else 0.05
        p = SHAPE + rng.normal(0.0, 0.2, (5, 3))
        v = rng.normal(0.0, 0.5, (5, 3))
        theta, phi, eta, roll = (
            rng.uniform(-1.0, 1.0, 4),
            rng.uniform(-np.pi, np.pi, 4),
            rng.normal(0.0, 0.5, (4, 3)),
            rng.uniform(-1.0, 1.0, 4),
        )
        wp, wv, d_dot = rng.normal(0.0, 1.0, 3), rng.normal(0.0, 0.5, 3), rng.normal(0.0, 0.05, 9)
        out = law.step(p, v, theta, phi, eta, wp, wv, EDGES, D, d_dot, dt, enabled, SHAPE - SHAPE[4], roll)
        used = ~np.isin(EDGES, np.flatnonzero(~enabled)).any(axis=1)
        np.testing.assert_array_equal(out.edge_mask, used)
        if graph is not None and (graph != used).any():
            filt.reset()
        graph = used
        v_f = ref.reference_velocity(
            p, EDGES[used], D[used], d_dot[used], wp, wv, 4, g.k_v, g.k_m, SHAPE - SHAPE[4], g.k_o
        )[0]
        seed = filt.y is None
        v_f_dot = filt.update(v_f, dt)
        inp = LawInput(
            p, v, theta, phi, eta, roll, enabled, np.ascontiguousarray(EDGES[used]), D[used], d_dot[used],
            wp, wv, SHAPE - SHAPE[4], dt, 0.0 if seed else 1.0 - np.exp(-dt / law.vf_tau_s), seed,
        )  # fmt: skip
        want = ref.law_tick(g, inp, mem)
        np.testing.assert_allclose(want["v_f_dot"], v_f_dot, rtol=1e-9, atol=1e-9)
        for f in (
            "tau_bar",
            "tau_hand",
            "tau_law",
            "v_f",
            "v_f_dot",
            "v_tilde",
            "z",
            "edge_error",
            "disturbance",
        ):
            y = want[f]
            np.testing.assert_allclose(
                getattr(out, f), y, rtol=1e-8, atol=1e-8 * (1.0 + np.abs(y).max()), err_msg=f
            )
        mem = LawMemory(want["phi_hat"], want["w_hat"], mem.V, want["vf_y"])
        np.testing.assert_allclose(law.phi_hat, mem.phi_hat, rtol=1e-8, atol=1e-10)
        np.testing.assert_allclose(law.w_hat, mem.w_hat, rtol=1e-8, atol=1e-10)


def _random_rotations(rng: np.random.Generator, k: int) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(k, 3, 3)))
    q *= np.sign(np.diagonal(r, axis1=1, axis2=2))[:, None, :]
    q[np.linalg.det(q) < 0, :, 2] *= -1.0  # proper rotations
    return q


def test_vehicle_kinematics_kernel_gives_the_reference_numbers() -> None:
    """vehicle_kinematics against reference.control.vehicle_kinematics on random poses and velocities,
    read by ids from arrays laid out as MuJoCo's (xmat (nbody, 9), qvel (nv,))."""
    rng = np.random.default_rng(21)
    k, nbody = 40, 50
    bodies = rng.choice(nbody, k, replace=False).astype(np.int64)
    dofs = (6 * np.arange(k) + 3).astype(np.int64)
    rot = _random_rotations(rng, nbody)
    rot[bodies[:3], :, 0] = [
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
        [1e-12, 0.0, 1.0],
    ]  # pointing straight up/down
    rot = np.array([np.linalg.qr(r)[0] * np.sign(np.diag(np.linalg.qr(r)[1])) for r in rot])
    rot[np.linalg.det(rot) < 0, :, 2] *= -1.0  # proper rotations again
    qvel = rng.normal(0.0, 1.0, 6 * k + 3)
    out = Kinematics(np.empty((k, 3)), np.empty(k), np.empty(k), np.empty((k, 3)), np.empty(k))
    vehicle_kinematics(rot.reshape(nbody, 9), qvel, bodies, dofs, 0.5, out)
    qv = qvel[dofs[:, None] + np.arange(6)]
    for got, want, name in zip(
        out, ref.vehicle_kinematics(rot[bodies], qv, 0.5), Kinematics._fields, strict=True
    ):
        rows = slice(3, None) if name in ("eta", "roll") else slice(None)  # θ̇, φ̇, roll: ill-posed straight up
        if name == "roll":  # the kernel's atan2(R₃₂, R₃₃) against the frame's angle from e3 to y_b (±π alike)
            got, want = np.exp(1j * got), np.exp(1j * want)
        np.testing.assert_allclose(got[rows], want[rows], rtol=1e-10, atol=1e-10, err_msg=name)
    assert np.isfinite(out.eta).all()


def test_tick_figures_kernel_gives_the_reference_figures() -> None:
    """tick_figures against reference.control.tick_figures on random ticks (slack and taut cables, the
    payload above and below the hands, saturated commands, fewer edges)."""
    rng = np.random.default_rng(3)
    limits = np.array([40.0, 15.0, 10.0])
    for i in range(200):
        hand = rng.normal(0.0, 2.0, (4, 3))
        payload = hand.mean(axis=0) + (np.zeros(3) if i == 0 else rng.normal(0.0, 2.0, 3))
        edges = EDGES if i % 4 else EDGES[[0, 1, 5, 8]]
        d, tension = rng.uniform(1.0, 3.0, len(edges)), np.maximum(rng.normal(3.0, 4.0, 4), 0.0)
        tau_bar = rng.uniform(-50.0, 50.0, (4, 3))
        taut = np.zeros(4, dtype=bool)
        got = tick_figures(hand, payload, edges, d, tension, 1e-6, tau_bar, limits, taut)
        want = ref.tick_figures(hand, payload, edges, d, tension, 1e-6, tau_bar, limits)
        np.testing.assert_allclose(got, want[:5], rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(taut, want[5])


def test_log_frame_kernel_gives_the_reference_values() -> None:
    """log_frame against the reference: edge lengths, taut flags, the true disturbance, the cable
    colours (taut, slack and broken) and the payload's swing. (The poses, roll and cable ends it once
    read from MuJoCo come from the world's readout: tests/test_tick.py.)"""
    rng = np.random.default_rng(5)
    for _ in range(50):
        tension = np.maximum(rng.normal(3.0, 4.0, 4), 0.0)
        tow, hook = rng.normal(size=(4, 3)), rng.normal(size=(4, 3))
        inp = FrameInput(
            rng.normal(size=(4, 3)), rng.normal(size=3), EDGES, tension, tow, hook, rng.normal(size=(4, 3)),
            rng.uniform(size=4) < 0.3, 1e-6, 5.0,
        )  # fmt: skip
        out = FrameBuffers(np.empty(9), np.empty(4, dtype=bool), np.empty((4, 3)), np.empty((4, 4)))
        swing = log_frame(inp, out)
        taut, dist_true, rgba = ref.cable_figures(tension, tow, hook, inp.force, inp.broken, 1e-6, 5.0)
        p = np.vstack([inp.hand, inp.payload])
        want = {
            "actual": np.linalg.norm(p[EDGES[:, 0]] - p[EDGES[:, 1]], axis=1), "taut": taut,
            "dist_true": dist_true, "rgba": rgba,
        }  # fmt: skip
        for f, y in want.items():
            x = getattr(out, f)[: len(y)]
            np.testing.assert_allclose(x.astype(float), y.astype(float), rtol=1e-12, atol=1e-12, err_msg=f)
        assert swing == pytest.approx(ref.swing_deg(inp.hand, inp.payload), rel=1e-12, abs=1e-12)


_SUMMARY = (
    "import json, numba; from uuvtransport.config.schema import load_scenario; "
    "from uuvtransport.kernels.law import tick_kernel; from uuvtransport.sim.loop import run; "
    "assert numba.config.DISABLE_JIT and not hasattr(tick_kernel, 'signatures'); "
    "print(json.dumps(run(load_scenario('single_lift'), None, duration=2.0, progress=False).summary))"
)


def test_kernels_run_as_plain_python_with_the_same_closed_loop() -> None:
    """NUMBA_DISABLE_JIT=1 (the way to step through the kernels in a debugger) runs 2 s of single_lift
    as plain Python and gives the jitted run's summary to 1e-9."""
    from uuvtransport.sim.loop import run

    jit = run(load_scenario("single_lift"), None, duration=2.0, progress=False).summary
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    proc = subprocess.run(
        [sys.executable, "-c", _SUMMARY], env=env, capture_output=True, text=True, timeout=600
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    plain = json.loads(proc.stdout.strip().splitlines()[-1])
    numbers = 0
    for key, x in jit.items():
        if key in ("wall_time_s", "realtime_factor"):
            continue
        y = plain[key]
        if isinstance(x, float):
            assert y == pytest.approx(x, rel=1e-9, abs=1e-12), key
            numbers += 1
        elif not isinstance(x, list):
            assert y == x, key
    assert numbers >= 8 and jit["sim_time_s"] > 1.99


def test_roll_compensation_realises_the_models_torques_on_a_rolled_hull() -> None:
    """With roll compensation the body's actuators (pitch about -y_b, yaw about z_b, as models/uuv.xml's
    gears) apply, as a world-frame torque vector, the model's pitch torque about -e3 and yaw torque about
    e2 that the law commands without it; without it a rolled hull applies them about the wrong axes.
    Independent of the rotation in the kernel: the body axes come from a rotation matrix built from
    (θ, φ, r) and the torques are compared as world vectors."""
    rng = np.random.default_rng(5)
    g0, g1 = _gains(roll_compensation=0.0), _gains(roll_compensation=1.0)
    checked = 0
    for _ in range(100):
        inp, mem = _tick(rng, g0, SHAPE + rng.normal(0.0, 0.05, (5, 3)), np.ones(4, dtype=bool))
        inp = inp._replace(v=0.05 * inp.v, theta=0.6 * inp.theta, eta=0.1 * inp.eta)
        mem = mem._replace(phi_hat=0.1 * mem.phi_hat, w_hat=0.1 * mem.w_hat)
        plain, _ = _run_kernel(g0, inp, mem)
        turned, _ = _run_kernel(g1, inp, mem)
        for i in range(4):
            if plain.saturated[i] or turned.saturated[i]:
                continue
            th, ph, r = inp.theta[i], inp.phi[i], inp.roll[i]
            e1 = np.array([np.cos(th) * np.cos(ph), np.cos(th) * np.sin(ph), np.sin(th)])
            e3 = np.array([-np.sin(ph), np.cos(ph), 0.0])
            e2 = np.cross(e1, e3)  # (-sθ cφ, -sθ sφ, cθ): the body's z axis when unrolled
            assert np.allclose(e2, [-np.sin(th) * np.cos(ph), -np.sin(th) * np.sin(ph), np.cos(th)])
            yb = np.cos(r) * e3 + np.sin(r) * e2  # the body's y and z axes, rolled by r about e1
            zb = np.cross(e1, yb)
            model = -plain.tau_bar[i, 1] * e3 + plain.tau_bar[i, 2] * e2
            applied = -turned.tau_bar[i, 1] * yb + turned.tau_bar[i, 2] * zb
            np.testing.assert_allclose(applied, model, atol=1e-9)
            np.testing.assert_allclose(turned.tau_hand[i], plain.tau_hand[i], atol=1e-9)
            if abs(r) > 0.3 and np.hypot(*plain.tau_bar[i, 1:]) > 0.1:
                uncompensated = -plain.tau_bar[i, 1] * yb + plain.tau_bar[i, 2] * zb
                assert np.linalg.norm(uncompensated - model) > 0.1 * np.linalg.norm(model)
            checked += 1
    assert checked > 100
