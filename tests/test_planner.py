"""Tests of the IFF planner (method.md §5): Γ, the flow, guarded steps, refusals, moving obstacles."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uuvtransport.guidance.iff import (
    Circular,
    IFFPlanner,
    Linear,
    Obstacle,
    ObstacleField,
    PiecewiseLinear,
    PlanningError,
    Static,
    wait_factor,
)
from uuvtransport.kernels import geometry as kgeo
from uuvtransport.reference import geometry as rgeo
from uuvtransport.reference import guidance as rguid

GOAL = np.array([50.0, 50.0, 30.0])

# Smoothness: turning per metre of path, measured on chords of 0.25 m (see `turning_deg_per_m`).
# Measured: paper setup 17 deg/m (ρ0 = σ0 = 1) and 55 deg/m (ρ0 = σ0 = 0.1); random fields up to
# ~200 deg/m (small reactivities turn late and sharply next to a surface). Bounds with headroom:
MAX_TURN_PAPER_DEG_PER_M = {1.0: 30.0, 0.1: 90.0}
MAX_TURN_DEG_PER_M = 300.0


SHAPES = {
    "sphere": (1.0, 1.0, 1.0),
    "cylinder": (1.0, 1.0, 2.0),
    "cone": (1.0, 1.0, 0.75),
    "box": (2.0, 2.0, 2.0),
}


def oracle_weights(pl: IFFPlanner, p: np.ndarray, t: float = 0.0) -> np.ndarray:
    """The normalised weights ω_k (eq. 18) at p (3,) m, (K,): the readable oracle on the planner's field."""
    f = pl.field
    if not len(f):
        return np.zeros(0)
    return rguid.weights(np.asarray(p, dtype=float), f.centers(t), f.size, f.expo)


def oracle_modulation_matrix(pl: IFFPlanner, p: np.ndarray, t: float = 0.0) -> np.ndarray:
    """H̄ = Σ ω_k H_k (eq. 19, 24) at p (3,) m, time t s, (3, 3): the oracle on the planner's field."""
    f, p = pl.field, np.asarray(p, dtype=float)
    if not len(f):
        return np.eye(3)
    c = f.centers(t)
    hk = rguid.modulation_matrices(p, c, f.size, f.expo, f.rho0, f.sigma0, pl.goal, pl.reactivity_floor)
    return np.einsum("k,kij->ij", rguid.weights(p, c, f.size, f.expo), hk)


def paper_obstacles(rho0: float = 1.0, sigma0: float = 1.0) -> list[Obstacle]:
    """A sphere, a cylinder, a cone-like and a box-like obstacle on the line (0,0,0) -> (50,50,30)."""
    return [
        Obstacle("sphere", (10.0, 10.0, 6.0), (4.0, 4.0, 4.0), SHAPES["sphere"], rho0, sigma0),
        Obstacle("cylinder", (20.0, 20.0, 12.0), (3.0, 3.0, 6.0), SHAPES["cylinder"], rho0, sigma0),
        Obstacle("cone", (30.0, 30.0, 18.0), (4.0, 4.0, 5.0), SHAPES["cone"], rho0, sigma0),
        Obstacle("box", (40.0, 40.0, 24.0), (3.0, 3.0, 3.0), SHAPES["box"], rho0, sigma0),
    ]


def min_gamma(planner: IFFPlanner, times: np.ndarray, points: np.ndarray) -> float:
    """Smallest Γ of any inflated obstacle over a path (obstacles at each point's time)."""
    return min(float(o.gamma(p, t)) for o in planner.obstacles for t, p in zip(times, points, strict=True))


def turning_deg_per_m(points: np.ndarray, chord_m: float = 0.25) -> float:
    """Largest turning of the path per metre, deg/m: the path resampled every `chord_m` of arc length,
    the angle between successive chords divided by the chord (a curvature measure that tiny steps at a
    near-stagnation point cannot inflate)."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] < 3 * chord_m:
        return 0.0
    q = np.stack([np.interp(np.arange(0.0, s[-1], chord_m), s, points[:, i]) for i in range(3)], axis=1)
    d = np.diff(q, axis=0)
    u = d / np.linalg.norm(d, axis=1)[:, None]
    ang = np.degrees(np.arccos(np.clip((u[1:] * u[:-1]).sum(axis=1), -1.0, 1.0)))
    return float(ang.max() / chord_m)


# --------------------------------------------------------------------------- Γ and geometry


@pytest.mark.parametrize(
    "expo",
    [(1.0, 1.0, 1.0), (1.0, 1.0, 3.0), (1.0, 1.0, 0.4), (1.0, 1.0, 0.75), (2.0, 3.0, 2.5)],
    ids=["sphere", "cylinder", "cone-like", "cone-like-smooth", "box-like"],
)
def test_gamma_classifies_inside_surface_outside(expo: tuple[float, float, float]) -> None:
    ob = Obstacle("o", (1.0, -2.0, 3.0), (2.0, 3.0, 1.5), expo)
    rng = np.random.default_rng(0)
    dirs = rng.normal(size=(200, 3))
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    c = np.asarray(ob.center)
    # Points on the surface along each ray from the centre, then just inside and outside.
    lam = 1.0 - ob.surface_distance(c + dirs, 0.0)  # |dirs| = 1, so λ* = 1 - distance
    surf = c + dirs * lam[:, None]
    np.testing.assert_allclose(ob.gamma(surf), 1.0, atol=1e-9)
    assert np.all(ob.gamma(c + dirs * (0.97 * lam)[:, None]) < 1.0)
    assert np.all(ob.gamma(c + dirs * (1.03 * lam)[:, None]) > 1.0)
    # 0 at the centre, but for the kernel's floor on |r| before its log (1e-150: keeps |r|^(2e-1)
    # finite), which leaves 3·1e-150^(2e) there
    assert 0.0 <= float(ob.gamma(c)) <= 3.0 * 1e-150 ** (2.0 * min(expo)) * (1 + 1e-9)
    # The axis extremes lie on the surface: Γ(c ± a e_x) = 1.
    for i in range(3):
        e = np.zeros(3)
        e[i] = ob.size[i]
        assert math.isclose(float(ob.gamma(c + e)), 1.0) and math.isclose(float(ob.gamma(c - e)), 1.0)


def test_surface_distance_exact_for_spheres_and_signed() -> None:
    ob = Obstacle("s", (0.0, 0.0, 0.0), (2.0, 2.0, 2.0))
    p = np.array([[5.0, 0.0, 0.0], [0.0, 3.0, 4.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    np.testing.assert_allclose(ob.surface_distance(p), [3.0, 3.0, -1.0, 0.0], atol=1e-12)


def test_surface_distance_is_the_centre_ray_measure_for_a_box() -> None:
    ob = Obstacle("b", (0.0, 0.0, 0.0), (1.0, 2.0, 3.0), (3.0, 2.0, 4.0))
    p = np.array([[4.0, 0.0, 0.0], [0.0, 0.0, -5.0], [2.0, 2.0, 2.0]])
    d = ob.surface_distance(p)
    np.testing.assert_allclose(d[:2], [3.0, 2.0], atol=1e-12)  # along the axes the measure is exact
    # The ray point at the returned distance lies on the surface.
    u = p[2] / np.linalg.norm(p[2])
    np.testing.assert_allclose(ob.gamma(p[2] - d[2] * u), 1.0, atol=1e-9)


def random_obstacles(rng: np.random.Generator, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """k random centres (k, 3) m, semi-axes (k, 3) m and exponents (k, 3): equal and unequal, < and > 1."""
    c = rng.uniform(-5.0, 5.0, (k, 3))
    size = rng.uniform(0.5, 4.0, (k, 3))
    expo = rng.choice([0.4, 0.75, 1.0, 1.5, 2.0, 3.0], (k, 3))
    expo[::3] = expo[::3, :1]  # every third obstacle with equal exponents (a sphere or ellipsoid, a box)
    return c, size, expo


def test_geometry_kernels_match_the_oracle() -> None:
    """kernels.geometry (Γ, ∇Γ, centre-ray distance) against reference.geometry on random obstacles and
    points (near the centres, the surfaces and far out)."""
    rng = np.random.default_rng(11)
    c, size, expo = random_obstacles(rng, 24)
    inv, w = 1.0 / size, 2.0 * expo
    pts = np.concatenate(
        [rng.uniform(-12.0, 12.0, (300, 3)), c[rng.integers(24, size=60)] + rng.normal(0, 0.3, (60, 3))]
    )
    gam = kgeo.field_gamma(pts, c, inv, w, 1e-150)
    dist = kgeo.field_surface_distance(pts, c, inv, w, 1e-150, 12)
    ar, lar, grad = np.empty(3), np.empty(3), np.empty(3)
    n_hot = 0
    for k in range(len(c)):
        rel = pts - c[k]
        np.testing.assert_allclose(gam[:, k], rgeo.gamma(rel, size[k], expo[k]), rtol=1e-12)
        lam = rgeo.ray_lambda(rel, size[k], expo[k])
        np.testing.assert_allclose(
            dist[:, k], np.linalg.norm(rel, axis=1) * (1.0 - lam), rtol=1e-9, atol=1e-9
        )
        equal = bool(np.all(expo[k] == expo[k, 0]))
        out = np.empty((len(pts), 6))  # Γ, |rel|², ∇Γ, the hot path's λ*
        for m, p in enumerate(pts):
            g, s2, relsq = kgeo.gamma_grad(p, c[k], inv[k], w[k], 1e-150, ar, lar, grad)
            # the hot path's ray distance: one Newton step (exact for equal exponents), two otherwise
            out[m, :5] = g, relsq, *grad
            out[m, 5] = math.exp(kgeo.ray_log_lambda(g, s2, lar, w[k], 1 if equal else 2))
        np.testing.assert_array_equal(out[:, 0], gam[:, k])  # field_gamma and gamma_grad agree exactly
        np.testing.assert_allclose(out[:, 1], (rel * rel).sum(axis=1), rtol=1e-15)
        np.testing.assert_allclose(out[:, 2:5], rgeo.gradient(rel, size[k], expo[k]), rtol=1e-12, atol=1e-300)
        if equal:
            np.testing.assert_allclose(out[:, 5], lam, rtol=1e-12)
        else:
            near = (lam > 0.8) & (lam < 1.25)  # near the surface, where eq. 22-23 feel it (measured < 1.6e-3)
            n_hot += int(near.sum())
            np.testing.assert_allclose(out[near, 5], lam[near], rtol=5e-3)
    assert n_hot > 20


def test_gradient_matches_finite_differences() -> None:
    ob = Obstacle("b", (1.0, 2.0, 3.0), (1.0, 2.0, 1.5), (2.0, 1.5, 0.8))
    p = np.array([2.1, 0.7, 3.9])
    h = 1e-6
    fd = [(float(ob.gamma(p + h * e)) - float(ob.gamma(p - h * e))) / (2 * h) for e in np.eye(3)]
    np.testing.assert_allclose(ob.gradient(p), fd, rtol=1e-6)


def test_inflated_grows_sizes() -> None:
    ob = Obstacle("s", (0.0, 0.0, 0.0), (2.0, 3.0, 4.0)).inflated(0.5)
    assert ob.size == (2.5, 3.5, 4.5) and ob.name == "s"


def test_surface_mesh_lies_on_the_surface() -> None:
    for expo in SHAPES.values():
        ob = Obstacle("o", (1.0, 2.0, 3.0), (1.0, 2.0, 3.0), expo)
        x, y, z = ob.surface_mesh(0.0, n=12)
        assert x.shape == (12, 24)
        g = ob.gamma(np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1))
        np.testing.assert_allclose(g, 1.0, atol=1e-9)


def test_scene_mesh_lies_on_the_kernels_surface() -> None:
    """The scene's (and the plots' and replay's) obstacle mesh (`kernels.surface`): its vertices lie on
    Γ = 1 as the compiled kernels compute it (another implementation of eq. 12 than the mesh's
    vectorised bisection), and its faces close the surface (each edge in two faces)."""
    from uuvtransport.model.scene import superquadric_mesh

    rng = np.random.default_rng(4)
    c, size, expo = random_obstacles(rng, 6)
    for k in range(len(c)):
        verts, faces = superquadric_mesh(size[k], expo[k], 10, 20)
        g = kgeo.field_gamma(verts + c[k], c[k : k + 1], 1.0 / size[k : k + 1], 2.0 * expo[k : k + 1], 1e-150)
        np.testing.assert_allclose(g[:, 0], 1.0, atol=1e-9)
        edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
        _, count = np.unique(edges, axis=0, return_counts=True)
        assert np.all(count == 2) and faces.max() == len(verts) - 1


# --------------------------------------------------------------------------- motions


def test_motions_positions_and_velocities() -> None:
    c = np.array([35.0, 36.0, 35.0])
    circ = Circular((30.0, 36.0, 35.0), 0.1)
    for t in (0.0, 3.0, 17.0):
        # The paper's 5.4: velocity (-0.5 sin 0.1t, 0.5 cos 0.1t, 0).
        np.testing.assert_allclose(
            circ.velocity(c, t), [-0.5 * math.sin(0.1 * t), 0.5 * math.cos(0.1 * t), 0.0]
        )
        np.testing.assert_allclose(
            circ.position(c, t), [30 + 5 * math.cos(0.1 * t), 36 + 5 * math.sin(0.1 * t), 35.0]
        )
        h = 1e-5
        fd = (circ.position(c, t + h) - circ.position(c, t - h)) / (2 * h)
        np.testing.assert_allclose(circ.velocity(c, t), fd, atol=1e-8)
    lin = Linear((0.5, 0.0, -0.1))
    np.testing.assert_allclose(lin.position(c, 2.0), c + [1.0, 0.0, -0.2])
    pw = PiecewiseLinear((0.0, 2.0, 4.0), ((0, 0, 0), (2, 0, 0), (2, 2, 0)))
    np.testing.assert_allclose(pw.position(c, 1.0), [1, 0, 0])
    np.testing.assert_allclose(pw.position(c, 9.0), [2, 2, 0])  # holds the last point
    np.testing.assert_allclose(pw.velocity(c, 3.0), [0, 1, 0])
    np.testing.assert_allclose(pw.velocity(c, 9.0), [0, 0, 0])
    np.testing.assert_allclose(Static().velocity(c, 1.0), 0.0)
    ob = Obstacle("m", (0, 0, 0), (1, 1, 1), motion=pw)
    np.testing.assert_allclose(ob.position(3.0), [2, 1, 0])
    with pytest.raises(ValueError, match="piecewise"):
        Obstacle("bad", (1, 0, 0), (1, 1, 1), motion=pw)
    others = [
        Obstacle("c", tuple(c), (1, 1, 1), motion=circ),
        Obstacle("l", (0, 0, 0), (1, 1, 1), motion=lin),
    ]
    f = ObstacleField([ob, *others])
    np.testing.assert_allclose(f.centers(3.0)[1], circ.position(c, 3.0))
    np.testing.assert_allclose(f.velocities(3.0)[2], [0.5, 0.0, -0.1])


# --------------------------------------------------------------------------- the flow


def test_no_inward_normal_flow_at_the_surface() -> None:
    obs = paper_obstacles()
    pl = IFFPlanner(GOAL, obs)
    rng = np.random.default_rng(1)
    for ob in pl.obstacles:
        c = np.asarray(ob.center)
        for _ in range(40):
            d = rng.normal(size=3)
            d /= np.linalg.norm(d)
            lam = 1.0 - float(ob.surface_distance(c + d))
            p = c + lam * d
            n = ob.gradient(p)
            ub = pl.flow(p)
            assert np.all(np.isfinite(ub))
            assert float(n @ ub) / np.linalg.norm(n) >= -1e-9


def test_no_inward_relative_flow_at_a_moving_surface() -> None:
    ob = Obstacle("m", (20.0, 20.0, 10.0), (3.0, 3.0, 3.0), motion=Linear((-0.5, -0.4, -0.2)))
    pl = IFFPlanner(GOAL, [ob])
    t = 4.0
    c = ob.position(t)
    rng = np.random.default_rng(2)
    for _ in range(40):
        d = rng.normal(size=3)
        p = c + 3.0 * d / np.linalg.norm(d)
        n = ob.gradient(p, t)
        rel = pl.flow(p, t) - ob.velocity(t)
        assert float(n @ rel) / np.linalg.norm(n) >= -1e-9


def test_weights_sum_to_one_and_favour_the_nearest() -> None:
    pl = IFFPlanner(GOAL, paper_obstacles())
    rng = np.random.default_rng(3)
    for p in rng.uniform(-5, 55, size=(50, 3)):
        w = oracle_weights(pl, p)
        assert math.isclose(float(w.sum()), 1.0) and np.all(w >= 0)
    p = np.array([10.0, 10.0, 10.5])  # just above the sphere
    assert int(np.argmax(oracle_weights(pl, p))) == 0
    assert oracle_weights(IFFPlanner(GOAL, paper_obstacles()[:1]), p).tolist() == [1.0]


def test_modulation_matrix_reproduces_flow() -> None:
    pl = IFFPlanner(GOAL, paper_obstacles())
    p = np.array([12.0, 5.0, 3.0])
    np.testing.assert_allclose(oracle_modulation_matrix(pl, p) @ pl.sink(p), pl.flow(p), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(pl.sink(p)), pl.speed)


def test_flow_tends_to_the_sink_far_from_obstacles() -> None:
    # Eq. 19 decays only like Γ^(-1/ρ) (a power of the distance), so the check is a monotone decay.
    p = np.array([10.0, 10.0, 10.0])
    dev = []
    for far in (20.0, 100.0, 1000.0, 1e5):
        pl = IFFPlanner(GOAL, [Obstacle("far", (-far, -far, -far), (1.0, 1.0, 1.0))])
        dev.append(float(np.linalg.norm(pl.flow(p) - pl.sink(p))))
    assert all(b < a for a, b in zip(dev, dev[1:], strict=False)) and dev[-1] < 1e-3


def test_flow_never_nan_inside_or_at_centres() -> None:
    pl = IFFPlanner(GOAL, paper_obstacles())
    for ob in pl.obstacles:
        c = np.asarray(ob.center)
        for p in (c, c + 0.1, c + np.array([0, 0, 0.5 * ob.size[2]])):
            assert np.all(np.isfinite(pl.flow(p)))
    assert np.all(np.isfinite(pl.flow(GOAL)))


def oracle_flow(pl: IFFPlanner, p: np.ndarray, t: float) -> np.ndarray:
    """reference.guidance's ū (eq. 24, 26-27) for the planner's (inflated) obstacles at time t."""
    f = pl.field
    return rguid.modulated_flow(
        p, f.centers(t), f.size, f.expo, f.rho0, f.sigma0, f.lam, f.velocities(t), pl.goal, pl.speed,
        pl.arrival_radius_m, pl.reactivity_floor,
    )  # fmt: skip


def mixed_planner(equal_exponents: bool) -> IFFPlanner:
    """Paper obstacles (or only those with equal exponents), a linear and a circling one."""
    moving = [
        Obstacle("lin", (30.0, 5.0, 3.0), (2.0, 2.0, 2.0), motion=Linear((0.0, 0.3, 0.2)), lam=2.0),
        Obstacle("circ", (35.0, 36.0, 35.0), (2.0, 2.0, 2.0), motion=Circular((30.0, 36.0, 35.0), 0.1)),
    ]
    obs = [*paper_obstacles(0.5, 0.2), *moving, Obstacle("ell", (5, 30, 8), (2, 3, 1), (1, 2, 3))]
    if equal_exponents:
        obs = [o for o in obs if len(set(o.exponents)) == 1]
    return IFFPlanner(GOAL, obs, arrival_radius_m=2.0, margin_m=0.3)


@pytest.mark.parametrize("equal", [True, False], ids=["equal-exponents", "mixed"])
def test_flow_kernel_matches_the_oracle(equal: bool) -> None:
    """kernels.flow.flow_kernel (through `IFFPlanner.flow`) against reference.guidance: random points and
    times (moving obstacles), points straight above each centre (the vertical-normal fallback tangent),
    at centres and on surfaces. With equal exponents the hot path's ray distance is exact; otherwise
    it is two Newton steps, which moves ū by < 1e-5 m/s."""
    pl = mixed_planner(equal)
    rng = np.random.default_rng(3)
    points = [(rng.uniform([-5, -5, -5], [55, 55, 35]), rng.uniform(0, 200)) for _ in range(150)]
    for ob in pl.obstacles:
        c, h = np.asarray(ob.center), ob.size[2]
        points += [(c + np.array([0.0, 0.0, z * h]), 0.0) for z in (0.0, 0.5, 1.0, 1.5, 3.0)]
        d = rng.normal(size=(10, 3))
        points += [
            (c + r * float(rgeo.ray_lambda(r, np.array(ob.size), np.array(ob.exponents))), 0.0) for r in d
        ]
    for p, t in points:
        np.testing.assert_allclose(
            pl.flow(p, t), oracle_flow(pl, p, t), rtol=0, atol=1e-12 if equal else 1e-5
        )


def test_modulation_matrix_and_weights_reproduce_the_kernels_flow_with_moving_obstacles() -> None:
    pl = mixed_planner(True)
    f = pl.field
    rng = np.random.default_rng(5)
    for _ in range(50):
        p, t = rng.uniform([-5, -5, -5], [55, 55, 35]), rng.uniform(0, 100)
        v_obs = rguid.obstacle_velocity(p, f.centers(t), f.size, f.expo, f.lam, f.velocities(t))
        ub = oracle_modulation_matrix(pl, p, t) @ (pl.sink(p) - v_obs) + v_obs  # eq. 26
        np.testing.assert_allclose(ub, pl.flow(p, t), atol=1e-12)
        assert math.isclose(float(oracle_weights(pl, p, t).sum()), 1.0)


def test_step_kernel_is_the_waiting_flow_step_away_from_surfaces() -> None:
    """Where no obstacle is within the guard's shell the step is p + w(lag) ū dt, ū from the oracle,
    and it lands on the goal instead of passing it."""
    pl = mixed_planner(True)
    rng = np.random.default_rng(8)
    dt, n = 0.05, 0
    for _ in range(400):
        p, t = rng.uniform([-5, -5, -5], [55, 55, 35]), rng.uniform(0, 100)
        if float(pl.field.surface_distance(p[None], t).min()) < 2.0 * pl.guard_shell_m:
            continue
        lag = float(rng.choice([0.0, 0.5, 3.0]))
        q, v = pl.step(p, t, dt, lag_m=lag)
        np.testing.assert_allclose(v, wait_factor(lag, pl.lag_ref_m) * oracle_flow(pl, p, t), atol=1e-9)
        np.testing.assert_allclose(q, p + v * dt, atol=1e-12)
        n += 1
    assert n > 300
    open_water = IFFPlanner(GOAL, [])
    q, _ = open_water.step(GOAL + np.array([0.0, 0.0, 0.06]), 0.0, 1.0)  # 1 m at 1 m/s would pass it
    np.testing.assert_allclose(q, GOAL, atol=1e-12)


def test_guarded_steps_near_surfaces_never_end_inside() -> None:
    """Points just outside and on each surface, with steps long enough to cut in: guard (1) and (2)
    keep every step outside (Γ ≥ 1 at t + dt), with moving obstacles too."""
    pl = mixed_planner(False)
    f = pl.field
    rng = np.random.default_rng(9)
    n_moved = n_projected = 0
    for _ in range(600):
        t = rng.uniform(0, 100)
        k = int(rng.integers(len(pl.obstacles)))
        rel = rng.normal(size=3)
        lam = float(rgeo.ray_lambda(rel, f.size[k], f.expo[k]))
        p = f.centers(t)[k] + rel * lam * rng.uniform(1.0, 1.01)
        dt = float(rng.choice([0.05, 0.5, 2.0]))
        q, v = pl.step(p, t, dt)
        assert np.all(np.isfinite(q)) and np.all(np.isfinite(v))
        assert float(f.gamma(q[None], t + dt).min()) >= 1.0
        n_moved += bool(np.any(v))
        n_projected += bool(float(f.gamma((p + pl.flow(p, t) * dt)[None], t + dt).min()) < 1.0)
    assert n_moved > 500 and n_projected > 20


# --------------------------------------------------------------------------- whole paths


@pytest.mark.parametrize("reactivity", [1.0, 0.1])
def test_paper_setup_reaches_goal_outside_and_smooth(reactivity: float) -> None:
    pl = IFFPlanner(GOAL, paper_obstacles(reactivity, reactivity))
    path = pl.plan((0.0, 0.0, 0.0), dt=0.05)
    assert path.status == "reached_goal", path.reason
    assert np.linalg.norm(path.points[-1] - GOAL) <= pl.goal_tolerance_m
    assert min_gamma(pl, path.times, path.points) >= 1.0
    assert turning_deg_per_m(path.points) <= MAX_TURN_PAPER_DEG_PER_M[reactivity]
    assert np.all(np.isfinite(path.points)) and np.all(np.isfinite(path.velocities))
    np.testing.assert_allclose(path.velocities[-1], 0.0)
    # The path bends: it is longer than the straight line and leaves it.
    length = float(np.linalg.norm(np.diff(path.points, axis=0), axis=1).sum())
    assert length > 1.01 * np.linalg.norm(GOAL)


def test_small_reactivity_stays_outside_with_inflation() -> None:
    pl = IFFPlanner(GOAL, paper_obstacles(0.1, 0.1), formation_radius_m=1.4, min_scale=0.5, margin_m=0.3)
    path = pl.plan((0.0, 0.0, 0.0), dt=0.05)
    assert path.status == "reached_goal", path.reason
    assert min_gamma(pl, path.times, path.points) >= 1.0
    # The real (not inflated) obstacles are kept at least the inflation away.
    for ob in pl.raw_obstacles:
        assert float(np.min(ob.surface_distance(path.points))) >= pl.inflation_m - 1e-6


@st.composite
def obstacle_fields(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, list[Obstacle]]:
    start = np.array(draw(st.tuples(*[st.floats(-2, 2)] * 3)))
    goal = np.array(draw(st.tuples(st.floats(25, 35), st.floats(25, 35), st.floats(5, 15))))
    k = draw(st.integers(1, 6))
    obs: list[Obstacle] = []
    for i in range(k):
        f = draw(st.floats(0.15, 0.85))
        c = start + f * (goal - start) + np.array(draw(st.tuples(*[st.floats(-4, 4)] * 3)))
        size = draw(st.tuples(*[st.floats(1.0, 4.0)] * 3))
        shape = draw(st.sampled_from(list(SHAPES.values())))
        r0 = draw(st.sampled_from([0.1, 0.5, 1.0, 2.0]))
        ob = Obstacle(f"o{i}", tuple(c), size, shape, rho0=r0, sigma0=r0)
        # Keep start and goal well outside, and obstacles apart (bounding spheres).
        if ob.inflated(1.0).gamma(start) <= 1.0 or ob.inflated(1.0).gamma(goal) <= 1.0:
            continue
        if any(
            np.linalg.norm(c - np.asarray(o.center)) < np.linalg.norm(size) + np.linalg.norm(o.size)
            for o in obs
        ):
            continue
        obs.append(ob)
    return start, goal, obs


@settings(
    max_examples=20,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(obstacle_fields())
def test_random_fields_never_enter_and_end_with_a_reason(
    case: tuple[np.ndarray, np.ndarray, list[Obstacle]],
) -> None:
    start, goal, obs = case
    pl = IFFPlanner(goal, obs)
    path = pl.plan(start, dt=0.05)
    assert path.status in ("reached_goal", "refused"), path.reason
    assert path.reason
    if obs:
        assert min_gamma(pl, path.times, path.points) >= 1.0
    assert np.all(np.isfinite(path.points))
    if path.status == "reached_goal":
        assert turning_deg_per_m(path.points) <= MAX_TURN_DEG_PER_M


def test_moving_obstacle_on_collision_course_is_avoided() -> None:
    # An obstacle crossing the straight line (0,0,0) -> (40,0,0): it would sit on the line at x = 20 when
    # the waypoint gets there (t = 20 s at 1 m/s).
    ob = Obstacle("crossing", (20.0, -10.0, 0.0), (2.0, 2.0, 2.0), motion=Linear((0.0, 0.5, 0.0)), lam=2.0)
    margin = 0.5
    pl = IFFPlanner((40.0, 0.0, 0.0), [ob], margin_m=margin)
    path = pl.plan((0.0, 0.0, 0.0), dt=0.05)
    assert path.status == "reached_goal", path.reason
    clear = [float(ob.surface_distance(p, t)) for t, p in zip(path.times, path.points, strict=True)]
    assert min(clear) > margin - 1e-6
    # Without the obstacle's motion taken into account the straight line would have hit it.
    straight = [float(ob.surface_distance(np.array([t, 0.0, 0.0]), t)) for t in path.times]
    assert min(straight) < 0.0


def test_circling_obstacle_paper_5_4_is_avoided() -> None:
    ob = Obstacle("circling", (35.0, 36.0, 35.0), (3.0, 3.0, 3.0), motion=Circular((30.0, 36.0, 35.0), 0.1))
    lin = Obstacle("linear", (30.0, 5.0, 3.0), (2.0, 2.0, 2.0), motion=Linear((-0.3, 0.6, 0.4)))
    pl = IFFPlanner(GOAL, [ob, lin, *paper_obstacles()[:2]], margin_m=0.3)
    path = pl.plan((0.0, 0.0, 0.0), dt=0.05)
    assert path.status == "reached_goal", path.reason
    assert min_gamma(pl, path.times, path.points) >= 1.0


# --------------------------------------------------------------------------- the online step


def test_step_waits_for_a_lagging_formation_and_stops_at_the_goal() -> None:
    pl = IFFPlanner((10.0, 0.0, 0.0), [], lag_ref_m=1.0)
    p = np.zeros(3)
    _, v0 = pl.step(p, 0.0, 0.1, lag_m=0.0)
    _, v1 = pl.step(p, 0.0, 0.1, lag_m=1.0)
    _, v3 = pl.step(p, 0.0, 0.1, lag_m=3.0)
    assert math.isclose(np.linalg.norm(v0), 1.0)
    assert math.isclose(np.linalg.norm(v1), 0.5)  # halved at lag = lag_ref
    assert math.isclose(np.linalg.norm(v3), 0.1)
    assert wait_factor(0.0, 1.0) == 1.0 and wait_factor(5.0, math.inf) == 1.0
    # Smooth in the lag: no jumps.
    lags = np.linspace(0, 5, 501)
    assert np.max(np.abs(np.diff([wait_factor(x, 1.0) for x in lags]))) < 0.01
    # Approaches without passing the goal, and stops (v_v = 0) within the tolerance.
    q, t, xs = np.array([9.43, 0.0, 0.0]), 0.0, []
    for _ in range(20):
        q, v = pl.step(q, t, 0.1)
        xs.append(q[0])
        t += 0.1
    assert max(xs) <= 10.0 + 1e-12
    assert np.linalg.norm(q - pl.goal) <= pl.goal_tolerance_m
    np.testing.assert_allclose(v, 0.0)


def test_step_guard_projects_out_even_with_tiny_reactivity() -> None:
    # A huge step straight at a sphere with vanishing reactivity: the guard must keep it outside.
    ob = Obstacle("s", (5.0, 0.0, 0.0), (2.0, 2.0, 2.0), rho0=0.01, sigma0=0.01)
    pl = IFFPlanner((20.0, 0.0, 0.0), [ob], guard_shell_m=0.01)
    p = np.array([2.95, 0.0, 0.0])
    for dt in (0.1, 1.0, 3.0):
        q, v = pl.step(p, 0.0, dt)
        assert float(ob.gamma(q)) >= 1.0
        assert np.all(np.isfinite(v))


# --------------------------------------------------------------------------- degenerate cases


def test_vertical_normal_does_not_stall() -> None:
    # Goal straight below a sphere, start straight above: ∇Γ is vertical along the whole way, t_k = 0.
    ob = Obstacle("s", (0.0, 0.0, 0.0), (3.0, 3.0, 3.0))
    pl = IFFPlanner((0.0, 0.0, -10.0), [ob])
    p = np.array([0.0, 0.0, 3.5])
    ub = pl.flow(p)
    assert np.all(np.isfinite(ub)) and np.linalg.norm(ub[:2]) > 1e-3  # a horizontal push
    np.testing.assert_allclose(pl.flow(p), ub)  # deterministic
    path = pl.plan((0.0, 0.0, 10.0), dt=0.05)
    assert path.status == "reached_goal", path.reason
    assert min_gamma(pl, path.times, path.points) >= 1.0
    assert np.all(np.isfinite(path.points))


def test_goal_exactly_behind_a_symmetric_obstacle() -> None:
    ob = Obstacle("s", (10.0, 0.0, 0.0), (3.0, 3.0, 3.0))
    pl = IFFPlanner((20.0, 0.0, 0.0), [ob])
    a = pl.plan((0.0, 0.0, 0.0), dt=0.05)
    b = pl.plan((0.0, 0.0, 0.0), dt=0.05)
    assert a.status == "reached_goal", a.reason
    np.testing.assert_array_equal(a.points, b.points)  # deterministic symmetry breaking
    assert min_gamma(pl, a.times, a.points) >= 1.0
    assert np.max(np.abs(a.points[:, 1])) > 1.0  # it went round, not through


def test_start_inside_is_refused_naming_the_obstacle() -> None:
    pl = IFFPlanner(GOAL, paper_obstacles(), margin_m=0.5)
    with pytest.raises(PlanningError, match="'sphere'"):
        pl.plan((10.0, 10.0, 10.3), raise_on_refusal=True)  # inside the inflated sphere only
    path = pl.plan((10.0, 10.0, 6.0))
    assert path.status == "refused" and "start" in path.reason and "'sphere'" in path.reason
    with pytest.raises(PlanningError, match="start"):
        pl.check_start(np.array([20.0, 20.0, 12.0]))


def test_goal_inside_is_refused() -> None:
    with pytest.raises(PlanningError, match="goal .* inside obstacle 'box'"):
        IFFPlanner((40.0, 40.0, 24.0), paper_obstacles())
    mover = Obstacle("mover", (0.0, 0.0, 0.0), (1.0, 1.0, 1.0), motion=Linear((1.0, 0.0, 0.0)))
    pl = IFFPlanner((10.0, 0.0, 0.0), [mover])
    path = pl.plan((0.0, 5.0, 0.0), t0=10.0)
    assert path.status == "refused" and "goal" in path.reason and "'mover'" in path.reason


def test_invalid_inputs() -> None:
    with pytest.raises(ValueError):
        Obstacle("bad", (0, 0, 0), (1.0, -1.0, 1.0))
    with pytest.raises(ValueError):
        Obstacle("bad", (0, 0, 0), (1.0, 1.0, 1.0), (1.0, 0.0, 1.0))
    with pytest.raises(ValueError):
        IFFPlanner(GOAL, [], speed_m_s=0.0)
    assert issubclass(PlanningError, ValueError)


def test_stall_is_refused_with_a_reason() -> None:
    # Two touching (overlapping) spheres forming a cup facing the start: a local minimum of the flow.
    obs = [Obstacle(f"w{i}", (10.0, y, 0.0), (2.0, 2.0, 2.0), sigma0=1e-3) for i, y in enumerate((-1.5, 1.5))]
    pl = IFFPlanner((20.0, 0.0, 0.0), obs)
    path = pl.plan((0.0, 0.0, 0.0), dt=0.1, max_time_s=200.0, stall_window_s=10.0)
    assert path.status == "refused" and "stalled" in path.reason and "'w" in path.reason
    assert min_gamma(pl, path.times, path.points) >= 1.0


def test_draw_plan_writes_a_png(tmp_path) -> None:  # noqa: ANN001
    from uuvtransport.guidance.formation import FormationGeometry
    from uuvtransport.viz.plan_figure import draw_plan

    obs = [
        *paper_obstacles()[:2],
        Obstacle("m", (20.0, 0.0, 5.0), (2.0, 2.0, 2.0), motion=Linear((0.0, 0.5, 0.0))),
    ]
    pl = IFFPlanner((25.0, 25.0, 15.0), obs)
    path = pl.plan((0.0, 0.0, 0.0), dt=0.1)
    g = FormationGeometry(2.0, 2.5, "double", 0.5)
    shapes = np.repeat(g.shape(1.0)[None], len(path.times), axis=0)
    out = draw_plan(path, obs, tmp_path / "plan.png", scales=np.ones(len(path.times)), shapes=shapes)
    assert out.exists() and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
