"""The navigation filter (issue 25, "Evidence: the filter"): consistent with its own covariance, and its
compiled kernels equal to their plain equations.

Consistency: many independent runs of the whole navigation (sensors with their noise, biases, rates
and latencies, the rewinding for late samples, the INS filter) along a known trajectory, batched as
independent "vehicles"; at each checked time the average NEES ε = δxᵀP⁻¹δx over the M runs must lie in
the two-sided 95 % band of χ²(15·M)/M (Bar-Shalom, Li & Kirubarajan 2001, §5.4.2). Why it is independent:
the trajectories are closed forms (a straight line; a turn with a rolling oscillation), the errors are
taken against them and the IMU's own true biases, and the band is scipy's χ² quantile; nothing of the
filter's own bookkeeping enters but its covariance, which is what is tested.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.stats import chi2

from uuvtransport.config.schema import load_scenario
from uuvtransport.kernels import nav
from uuvtransport.reference import navigation as ref
from uuvtransport.sensing.navigation import (
    InsFilter,
    InsState,
    TrackFilter,
    ins_error,
    ins_initial_covariance,
)
from uuvtransport.sensing.pipeline import FilterNavigation
from uuvtransport.sensing.state import Truth

M = 50  # independent runs


def _rz(psi: np.ndarray) -> np.ndarray:
    c, s = np.cos(psi), np.sin(psi)
    out = np.zeros(np.shape(psi) + (3, 3))
    out[..., 0, 0], out[..., 0, 1], out[..., 1, 0], out[..., 1, 1], out[..., 2, 2] = c, -s, s, c, 1.0
    return out


def _rx(phi: np.ndarray) -> np.ndarray:
    c, s = np.cos(phi), np.sin(phi)
    out = np.zeros(np.shape(phi) + (3, 3))
    out[..., 0, 0], out[..., 1, 1], out[..., 1, 2], out[..., 2, 1], out[..., 2, 2] = 1.0, c, -s, s, c
    return out


def _straight(t: np.ndarray):
    """A straight run at 0.5 m/s on heading 0.6 rad, level, 10 m below the start (positions m, R)."""
    psi = 0.6
    v = 0.5 * np.array([math.cos(psi), math.sin(psi), 0.0])
    p = np.array([0.0, 0.0, -10.0]) + np.multiply.outer(t, v)
    return (
        p,
        np.broadcast_to(v, p.shape).copy(),
        np.broadcast_to(_rz(np.float64(psi)), t.shape + (3, 3)).copy(),
    )


def _turning(t: np.ndarray):
    """A 0.05 rad/s turn of 10 m radius at 0.5 m/s, rolling ±0.2 rad at 0.5 Hz about the body's x axis."""
    w, rad = 0.05, 10.0
    psi = w * t
    p = np.stack([rad * np.sin(psi), rad * (1 - np.cos(psi)), np.full_like(t, -10.0)], -1)
    v = np.stack([rad * w * np.cos(psi), rad * w * np.sin(psi), np.zeros_like(t)], -1)
    r = _rz(psi) @ _rx(0.2 * np.sin(2 * math.pi * 0.5 * t))
    return p, v, r


def _truths(path, dt: float, substeps: int, ticks: int, n: int):
    for k in range(ticks + 1):
        ts = k * dt - dt + np.arange(substeps + 1) * dt / substeps
        p, v, r = path(ts)
        tile = lambda a: np.broadcast_to(a, (n,) + a.shape).copy()  # noqa: E731
        yield Truth(
            t=k * dt, position=tile(p[-1]), velocity=tile(v[-1]), rotation=tile(r[-1]),
            angular_velocity=np.zeros((n, 3)), payload_position=np.zeros(3), payload_velocity=np.zeros(3),
            tension=np.zeros(n),
            rotation_path=None if k == 0 else np.broadcast_to(r[:, None], (substeps + 1, n, 3, 3)).copy(),
            velocity_path=None if k == 0 else np.broadcast_to(v[:, None], (substeps + 1, n, 3)).copy(),
        )  # fmt: skip


@pytest.mark.parametrize("path", [_straight, _turning], ids=["straight", "turning"])
def test_filter_error_is_consistent_with_its_covariance(path):
    sc = load_scenario("single_lift", {"navigation.kind": "filter"})
    dt = 1.0 / sc.sim.control_rate_hz
    nav_ = FilterNavigation(sc, n=M)
    ticks = int(60.0 / dt)
    anees, errs = [], []
    for k, truth in enumerate(_truths(path, dt, sc.substeps, ticks, M)):
        if k == 0:
            nav_.reset(truth, np.random.default_rng(7))
        else:
            nav_(truth)
        if k % 10 == 0:
            f = nav_.filter
            b = nav_.imu.bias
            e = ins_error(f.state, truth.position, truth.velocity, truth.rotation, b[:, 3:], b[:, :3])
            anees.append(float(np.einsum("ni,nij,nj->n", e, np.linalg.inv(f.state.cov), e).mean()))
            errs.append(np.linalg.norm(e[:, :3], axis=1).mean())
    lo, hi = chi2.ppf([0.025, 0.975], 15 * M) / M
    inside = np.mean([(lo <= a <= hi) for a in anees])
    # 95 % expected; neighbouring checks are correlated, so allow a margin (measured: 93 % straight, 88 %
    # turning, mean 14.6 and 14.4)
    assert inside >= 0.8, (inside, np.round(anees, 1))
    assert 0.9 * 15 <= np.mean(anees) <= 1.1 * 15, np.mean(anees)
    # and it navigates: from 0.2 m per axis at the start to well under it
    assert errs[-1] < 0.15, errs[-1]


def test_a_late_sample_is_used_as_a_timely_one_would_have_been():
    """Rewinding: a fix applied at its own step 30 steps late leaves the same state as if it came at once."""
    sc = load_scenario("single_lift", {"navigation.kind": "filter"})
    n, m = 2, 7
    P0 = ins_initial_covariance(n, 0.2, 0.02, 0.01, 0.03, sc.sensors.imu)
    x0 = InsState(np.zeros((n, 3)), np.zeros((n, 3)), np.broadcast_to(np.eye(3), (n, 3, 3)).copy(),
                  np.zeros((n, 3)), np.zeros((n, 3)), P0)  # fmt: skip
    rng = np.random.default_rng(3)
    u = rng.normal(scale=0.01, size=(40, m, n, 6))
    u[..., 5] += 9.81
    fix = ("usbl", np.array([[0.3, -0.2, 0.1], [1.0, 0.0, 0.0]]), np.array([True, False]), np.full(n, 0.5))
    a = InsFilter(sc.sensors.imu, n, m, 64)
    b = InsFilter(sc.sensors.imu, n, m, 64)
    a.reset(x0)
    b.reset(x0)
    for s in range(40):
        if s == 5:
            a.add(5, fix)
        a.advance(u[s])
        b.advance(u[s])
    b.add(5, fix)
    b.settle()
    for name in ("p", "v", "r", "ba", "bg", "cov"):
        assert np.allclose(getattr(a.state, name), getattr(b.state, name), rtol=1e-12, atol=1e-14), name
    # a sample older than the filter keeps is dropped, counted
    assert not b.add(b.k - 64, fix) and b.dropped == 1


def _random_state(rng, n):
    p, v = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    r = ref.exp_so3(rng.normal(size=(n, 3)))
    ba, bg = rng.normal(scale=0.01, size=(n, 3)), rng.normal(scale=0.01, size=(n, 3))
    A = rng.normal(size=(n, 15, 15))
    return p, v, r, ba, bg, A @ np.swapaxes(A, 1, 2) + np.eye(15)


def test_propagation_kernel_equals_its_equations():
    """kernels.nav.ins_propagate against reference.navigation.ins_propagate (numpy, written plainly)."""
    rng = np.random.default_rng(0)
    for n, m in ((1, 1), (3, 7), (4, 2)):
        state = _random_state(rng, n)
        u = rng.normal(size=(m, n, 6)) * np.array([3, 3, 3, 1, 1, 1])  # fast turns: up to ~0.1 rad a sample
        u[..., 5] += 9.81
        q = np.diag(rng.random(15))
        got = [x.copy() for x in state]
        nav.ins_propagate(*got, u, 1 / 140, q)
        want = ref.ins_propagate(*state, u, 1 / 140, q)
        for g, w in zip((got[0], got[1], got[2], got[5]), want, strict=True):
            assert np.allclose(g, w, rtol=1e-12, atol=1e-12)


def test_update_kernel_equals_its_equations():
    rng = np.random.default_rng(1)
    n = 4
    kinds = np.array([nav.KIND_DVL, nav.KIND_USBL, nav.KIND_DEPTH, nav.KIND_HEADING], dtype=np.int64)
    for _ in range(3):
        state = _random_state(rng, n)
        z = rng.normal(size=(4, n, 3))
        z[3, :, 0] = rng.uniform(-4, 4, n)  # headings past ±π: the innovation wraps
        valid = rng.random((4, n)) > 0.3
        std = rng.random((4, n)) + 0.1
        got = [x.copy() for x in state]
        nav.ins_update(*got, kinds, z, valid, std)
        for g, w in zip(got, ref.ins_update(*state, kinds, z, valid, std), strict=True):
            assert np.allclose(g, w, rtol=1e-10, atol=1e-12)


def test_exp_and_log_are_inverse_and_rodrigues():
    rng = np.random.default_rng(2)
    w = rng.normal(size=(50, 3))
    w[:5] *= 1e-7  # the series branch
    r = np.empty((50, 3, 3))
    nav.exp_so3(w, r)
    assert np.allclose(r, ref.exp_so3(w), atol=1e-14)
    assert np.allclose(np.swapaxes(r, 1, 2) @ r, np.eye(3), atol=1e-13)
    back = np.empty((50, 3))
    nav.log_so3(r, back)
    small = np.linalg.norm(w, axis=1) < np.pi
    assert np.allclose(back[small], w[small], atol=1e-9)


def test_payload_track_follows_a_constant_velocity_point_within_its_covariance():
    """The CV track on noisy fixes of a point moving at constant velocity: its error over 60 s of 1 Hz
    fixes stays consistent (mean position NEES near 3, the χ²(3) mean, over 100 runs)."""
    dt, runs = 0.05, 100
    rng = np.random.default_rng(4)
    v = np.array([0.3, 0.2, 0.1])
    nees = []
    for _ in range(runs):
        tr = TrackFilter(dt, 0.05, 40)
        tr.reset(rng.normal(scale=0.2, size=3), v + rng.normal(scale=0.02, size=3), 0.2, 0.02)
        for k in range(1, 1201):
            tr.advance(None)
            if k % 20 == 0:
                tr.add(k, (v * k * dt + rng.normal(scale=0.5, size=3), 0.5))
                tr.settle()
        e = v * 1200 * dt - tr.position
        nees.append(e @ np.linalg.solve(tr.state.cov[:3, :3], e))
    # the model's white acceleration is more than the truth's (none): the track is conservative
    assert 1.0 < np.mean(nees) < 3.6, np.mean(nees)


def test_noise_scale_scales_every_device_and_the_filter():
    sc = load_scenario("single_lift", {"navigation.kind": "filter", "sensors.noise_scale": 2.0})
    from uuvtransport.sensing.sensors import Imu

    imu = Imu(sc.sensors.imu, 1, np.random.default_rng(0), sc.sensors.noise_scale)
    assert imu.gyro_std == pytest.approx(2.0 * sc.sensors.imu.gyro_noise_density * math.sqrt(140.0))
    f1 = InsFilter(dataclasses.replace(sc.sensors.imu), 1, 7, 8, 1.0)
    f2 = InsFilter(sc.sensors.imu, 1, 7, 8, 2.0)
    assert np.allclose(f2._q, 4.0 * f1._q)
