"""Tests of the formation graph, rigidity, taut-cable shapes and the scaler (method.md §2, §6)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uuvtransport.guidance.formation import (
    EDGES,
    DegenerateFrameworkError,
    FormationGeometry,
    FormationScaler,
    check_rigidity,
    edge_lengths,
    formation_edges,
    is_infinitesimally_rigid,
    nominal_shape,
    rigidity_matrix,
    rigidity_rank,
    shape_at_scale,
)
from uuvtransport.guidance.iff import IFFPlanner, Obstacle

VARIANTS = [("single", 0.0), ("double", 0.5)]


def geometry(variant: str, h: float) -> FormationGeometry:
    return FormationGeometry(
        side_m=2.0, cable_length_m=2.5, variant=variant, hook_half_spacing_m=h, min_scale=0.4
    )


def test_edges_are_minimally_rigid_count() -> None:
    e = formation_edges()
    assert e.shape == (9, 2) and e.dtype.kind == "i"
    assert len({tuple(sorted(x)) for x in e.tolist()}) == 9 == 3 * 5 - 6
    assert sorted(tuple(x) for x in e[5:].tolist()) == [(0, 4), (1, 4), (2, 4), (3, 4)]
    e[0, 0] = 3  # a copy: the module constant is untouched
    assert EDGES[0, 0] == 0


def test_square_is_counter_clockwise_from_above() -> None:
    p = nominal_shape(2.0, 2.5)
    xy = p[:4, :2]
    area = 0.5 * sum(xy[i, 0] * xy[(i + 1) % 4, 1] - xy[(i + 1) % 4, 0] * xy[i, 1] for i in range(4))
    assert area > 0  # positive signed area: counter-clockwise
    np.testing.assert_allclose(p[4], 0.0)
    assert np.all(p[:4, 2] > 0) and np.ptp(p[:4, 2]) == 0.0  # horizontal, above the payload


@pytest.mark.parametrize(("variant", "h"), VARIANTS)
def test_nominal_shape_rigid_and_taut(variant: str, h: float) -> None:
    g = geometry(variant, h)
    p = nominal_shape(2.0, 2.5, variant, h)
    np.testing.assert_allclose(p, g.shape(1.0))
    assert rigidity_rank(p, EDGES) == 9
    assert is_infinitesimally_rigid(p, EDGES)
    assert check_rigidity(p, EDGES) > 0.1
    np.testing.assert_allclose(g.cable_lengths(1.0), 2.5, atol=1e-12)
    np.testing.assert_allclose(edge_lengths(p), g.lengths(1.0), atol=1e-12)


def test_double_variant_assignment_and_hooks() -> None:
    g = geometry("double", 0.5)
    np.testing.assert_array_equal(g.hook_of_vehicle, [0, 0, 1, 1])
    p = g.shape(1.0)
    hooks = g.hooks()
    assert np.all(p[[0, 1], 0] > 0) and np.all(p[[2, 3], 0] < 0)  # each pair on its hook's side
    np.testing.assert_allclose(hooks.mean(axis=0), 0.0)  # the payload node is the hooks' midpoint
    with pytest.raises(ValueError):
        FormationGeometry(2.0, 2.5, "single", 0.5)
    with pytest.raises(ValueError, match="too short"):
        FormationGeometry(4.0, 2.0, "single")


def test_rank_loss_for_coplanar_nodes() -> None:
    p = nominal_shape(2.0, 2.5)
    p[:, 2] = 0.0  # all five nodes in one plane
    assert rigidity_rank(p, EDGES) < 9
    assert not is_infinitesimally_rigid(p, EDGES)
    with pytest.raises(DegenerateFrameworkError, match="coplanar"):
        check_rigidity(p, EDGES)


@pytest.mark.parametrize(("variant", "h"), VARIANTS)
def test_lemma_1_translations_are_in_the_kernel(variant: str, h: float) -> None:
    p = geometry(variant, h).shape(0.8) + np.array([3.0, -1.0, 7.0])
    R = rigidity_matrix(p, EDGES)
    assert R.shape == (9, 15)
    rng = np.random.default_rng(0)
    for mu in rng.normal(size=(5, 3)):
        np.testing.assert_allclose(R @ np.kron(np.ones(5), mu), 0.0, atol=1e-12)


@settings(max_examples=30, deadline=None, derandomize=True, database=None)
@given(st.floats(0.4, 1.0), st.sampled_from(VARIANTS))
def test_scaling_keeps_rigid_and_cables_taut(s: float, vh: tuple[str, float]) -> None:
    g = geometry(*vh)
    p = g.shape(s)
    assert rigidity_rank(p, EDGES) == 9
    np.testing.assert_allclose(g.cable_lengths(s), 2.5, atol=1e-12)
    np.testing.assert_allclose(edge_lengths(p), g.lengths(s), atol=1e-12)
    np.testing.assert_allclose(p[:4, :2], s * g.shape(1.0)[:4, :2], atol=1e-12)  # the square scales by s
    assert g.height(s) >= g.height(1.0) - 1e-12 or vh[0] == "double"  # one hook: the payload hangs lower
    # ∂d/∂s matches a finite difference.
    e = 1e-6
    fd = (g.lengths(min(1.0, s + e)) - g.lengths(s - e)) / (min(1.0, s + e) - (s - e))
    np.testing.assert_allclose(g.dlengths_ds(s), fd, atol=1e-6)
    np.testing.assert_allclose(shape_at_scale(s, 2.0, 2.5, vh[0], vh[1]), p)


def test_single_hook_payload_drops_as_square_shrinks() -> None:
    g = geometry("single", 0.0)
    hs = [g.height(s) for s in (1.0, 0.8, 0.6, 0.4)]
    assert all(b > a for a, b in zip(hs, hs[1:], strict=False))
    np.testing.assert_allclose(g.dlengths_ds(0.7)[5:], 0.0)  # all cables meet at the node: d = L


# --------------------------------------------------------------------------- the scaler


def passage(gap_half_m: float) -> list[Obstacle]:
    """Two tall vertical cylinders at x = 20 leaving a gap of 2·gap_half_m about y = 0."""
    R = 3.0
    return [
        Obstacle(n, (20.0, sgn * (R + gap_half_m), 0.0), (R, R, 30.0), (1.0, 1.0, 4.0), rho0=0.5, sigma0=0.05)
        for n, sgn in (("left", 1.0), ("right", -1.0))
    ]


def hand_point_clearance(obs: list[Obstacle], payload: np.ndarray, shape: np.ndarray) -> float:
    """Smallest horizontal distance from a hand point to a cylinder's surface, m (radius 3 m)."""
    hands = payload[None, :] + shape[:4]
    d = [np.linalg.norm(hands[:, :2] - np.asarray(o.center)[None, :2], axis=1) - o.size[0] for o in obs]
    return float(np.min(d))


@pytest.mark.parametrize(("variant", "h"), VARIANTS)
def test_scaler_shrinks_through_a_narrow_passage_and_recovers(variant: str, h: float) -> None:
    g = FormationGeometry(2.0, 2.5, variant, h, min_scale=0.5)
    r1, margin, s_min, dt = g.horizontal_radius(1.0), 0.2, 0.5, 0.04
    # Wider than the shrunk formation needs (r1·s_min + margin), narrower than the full square's
    # half-side plus the margin (so the full-size formation would not keep the margin).
    gap_half = 0.5 * ((r1 * s_min + margin) + (0.5 * g.side_m + margin))
    obs = passage(gap_half)
    pl = IFFPlanner((40.0, 0.0, 0.0), obs, formation_radius_m=r1, min_scale=s_min, margin_m=margin)
    path = pl.plan((0.0, 0.0, 0.0), dt=dt)
    assert path.status == "reached_goal", path.reason
    assert np.max(np.abs(path.points[:, 1])) < 0.5  # through the gap, not around
    sc = FormationScaler(g, obs, margin_m=margin, s_min=s_min, max_rate_per_s=0.1, max_accel_per_s2=0.1)
    states = [
        sc.update(p, v, t, dt) for t, p, v in zip(path.times, path.points, path.velocities, strict=True)
    ]
    s = np.array([x.s for x in states])
    sd = np.array([x.s_dot for x in states])
    x = path.points[:, 0]
    in_gap = np.abs(x - 20.0) < 3.0
    assert np.all(s[in_gap] < 1.0) and s.min() >= s_min - 1e-12
    assert s[0] == 1.0 and s[-1] == pytest.approx(1.0, abs=1e-3)  # back to full size once past
    # Continuous: bounded change per tick in s and ṡ.
    assert np.max(np.abs(np.diff(s))) <= 0.1 * dt + 1e-12
    assert np.max(np.abs(np.diff(sd))) <= 0.1 * dt + 1e-9
    # Consistent outputs.
    for st_ in states[:: max(1, len(states) // 20)]:
        np.testing.assert_allclose(st_.d, g.lengths(st_.s))
        np.testing.assert_allclose(st_.d_dot, g.dlengths_ds(st_.s) * st_.s_dot)
        np.testing.assert_allclose(edge_lengths(st_.shape), st_.d, atol=1e-12)
    # The hand points keep the margin (less the ray sampling step) all the way through.
    clear = min(hand_point_clearance(obs, p, st_.shape) for p, st_ in zip(path.points, states, strict=True))
    assert clear >= margin - sc.ray_step_m
    full = min(hand_point_clearance(obs, p, g.shape(1.0)) for p in path.points)
    assert full < margin  # ... which the full-size formation would not have kept


def test_scaler_stays_at_full_size_in_open_water_and_for_a_wide_gap() -> None:
    g = FormationGeometry(2.0, 2.5, "single", min_scale=0.5)
    for obs in ([], passage(5.0)):
        sc = FormationScaler(g, obs, margin_m=0.2, s_min=0.5)
        for k in range(600):
            st_ = sc.update(np.array([0.04 * k, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]), 0.04 * k, 0.04)
            assert st_.s == 1.0 and st_.s_dot == 0.0


def test_free_width_kernel_matches_the_oracle() -> None:
    """kernels.scale (through `free_half_width`) against reference.guidance.free_half_width: waypoints in
    and around narrow passages, beside, inside and above obstacles of unequal exponents, moving
    obstacles, vertical travel (the x/y rays), and open water."""
    from uuvtransport.guidance.iff import Circular, Linear
    from uuvtransport.reference.guidance import free_half_width

    g = FormationGeometry(2.0, 2.5, "single", min_scale=0.5)
    obs = [
        *passage(1.2),
        Obstacle("ell", (5.0, 1.0, 0.0), (1.0, 2.0, 1.5), (1.0, 2.0, 3.0)),
        Obstacle("lin", (30.0, 2.0, 0.0), (1.0, 1.0, 1.0), motion=Linear((0.0, -0.2, 0.0))),
        Obstacle("circ", (10.0, -3.0, 0.5), (0.8, 0.8, 2.0), motion=Circular((10.0, -2.0, 0.5), 0.3)),
    ]
    sc = FormationScaler(g, obs, margin_m=0.2, s_min=0.5)
    f = sc.field
    rng = np.random.default_rng(6)
    widths = []
    for i in range(200):
        p = rng.uniform([-5.0, -4.0, -2.0], [45.0, 4.0, 2.0])
        v = rng.normal(size=3) * rng.choice([0.3, 0.5, 1.0])
        if i % 10 == 0:
            v = np.array([0.0, 0.0, rng.choice([-0.5, 0.5])])  # vertical: rays along ±x and ±y
        t = rng.uniform(0.0, 30.0)
        w = sc.free_half_width(p, v, t)
        # the oracle's lookahead, as the scaler's docstring states it
        h = v / np.linalg.norm(v)
        ell = np.linspace(-sc.r1, np.linalg.norm(v) * sc._t_shrink + sc.r1, sc.n_lookahead)
        lat = np.array([-h[1], h[0], 0.0])
        if np.linalg.norm(lat) > 1e-3:
            dirs = np.array([lat, -lat]) / np.linalg.norm(lat)
        else:
            dirs = np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0], [0, -1.0, 0]])
        ref = free_half_width(
            p + ell[:, None] * h, ell, dirs, sc._ray_t, sc._w_cap, f.centers(t), f.size, f.expo
        )
        cap = sc._w_cap
        assert min(w, cap) == pytest.approx(min(ref, cap), abs=1e-12), (p, v, t, w, ref)
        widths.append(w)
    widths = np.array(widths)
    assert np.isinf(widths).any() and (widths < sc._w_cap).sum() > 30  # open water and tight spots


def test_scaler_rejects_bad_limits() -> None:
    g = FormationGeometry(2.0, 2.5, "single", min_scale=0.5)
    with pytest.raises(ValueError):
        FormationScaler(g, [], s_min=0.3)
    with pytest.raises(ValueError):
        FormationScaler(g, [], max_rate_per_s=0.0)
    assert math.isinf(FormationScaler(g, []).free_half_width(np.zeros(3), np.zeros(3), 0.0))
