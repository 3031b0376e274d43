"""Cables with mass (`cable.segments` > 0): the lumped line's build, mass and buoyancy, its drag, added mass
and tension against closed forms, its validation cases, slack and broken lines, and the scenario checks."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from uuvtransport import Simulation
from uuvtransport.config.schema import CableConfig, ScenarioError, load_scenario
from uuvtransport.model import names
from uuvtransport.model.scene import add_segmented_cable, build_scene, cable_laws, place_cable
from uuvtransport.reference.cable import catenary, morison, string_frequency
from uuvtransport.sim import cable_line
from uuvtransport.sim.build import initial_state
from uuvtransport.validation import cable_cases
from uuvtransport.validation.setups import water_spec as _water_spec

N = 4
LINE = CableConfig(segments=10, mass_per_m_kg=0.1, breaks_on_overload=False)  # a wire-cored 4 mm line
OFF = {"cdn": 0.0, "cdt": 0.0, "can": 0.0, "cat": 0.0}


@pytest.fixture(scope="module")
def sc():
    return load_scenario("single_lift", overrides={"cable.segments": N, "duration_s": 3.0})


@pytest.fixture(scope="module")
def scene(sc):
    return build_scene(sc, initial_state(sc, np.random.default_rng(sc.seed)))


def _line(sc, dt, span, cab=LINE, coef=None, gravity=True, drive=""):
    """A line from site b (+span/2) to site a (−span/2; the sensor reads the tension there), each on the
    world or, where `drive` names it ("a", "b", "ab"), on a 1e6 kg driver body on three slide joints
    (dofs 0-2) whose velocity the test sets. Returns (model, data, step)."""
    spec = _water_spec(sc, dt)
    if not gravity:
        spec.option.gravity = [0.0, 0.0, 0.0]
    driver = None
    if drive:
        driver = spec.worldbody.add_body(name="drv", mass=1e6, inertia=[1e6] * 3, gravcomp=1.0)
        for axis in np.eye(3):
            driver.add_joint(type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axis.tolist())
    for site, x in (("a", -span / 2), ("b", span / 2)):
        (driver if site in drive else spec.worldbody).add_site(name=site, pos=[x, 0.0, 0.0])
    add_segmented_cable(spec, "c", "t", "b", "a", cab, sc.water.density_kg_m3)
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    place_cable(m, d, "c", cab.segments, cab.length_m)
    mujoco.mj_forward(m, d)
    terms = cable_line.LineTerms(m, ["c"], cab, sc.water.density_kg_m3, coef=coef)
    return m, d, cable_line.stepper(m, d, [terms])


def test_scene_compiles_and_runs(sc, scene):
    m = scene.model
    assert m.nv == 30 + names.N_VEHICLES * (N + 1) * 3
    assert scene.cable_segments.shape == (names.N_VEHICLES, N)
    assert (scene.cable_segments[:, -1] == scene.cable_actuators).all()
    sim = Simulation(sc)
    r = sim.run(1)
    assert r.summary.status != "diverged"
    assert np.isfinite(sim.data.qpos).all() and not sim.data.warning.number.any()
    # the lines hold the payload: the four hook tensions carry about its net weight
    assert 5.0 < sim.data.sensordata[sim.scene.cable_sensors].sum() < 60.0


def test_line_mass_and_buoyancy_match_the_config(sc, scene):
    m, cab = scene.model, sc.cable
    for i in range(names.N_VEHICLES):
        ids = [m.body(names.cable_node(names.cable_tendon(i), k)).id for k in range(N + 1)]
        mass = m.body_mass[ids]
        assert mass.sum() == pytest.approx(cab.mass_per_m_kg * cab.length_m, rel=1e-12)
        assert mass[0] == pytest.approx(mass[1] / 2) and mass[-1] == pytest.approx(mass[1] / 2)
        lift = float((m.body_gravcomp[ids] * mass).sum())  # kg of weight cancelled: the displaced water
        assert lift == pytest.approx(sc.water.density_kg_m3 * math.pi * cab.diameter_m**2 / 4 * cab.length_m)
        assert not any(m.geom_bodyid[g] in ids for g in range(m.ngeom))  # nothing to collide with


def test_kernel_drag_is_morisons():
    """The kernel's node drag against `reference.cable.morison` (the formula as MoorDyn documents it:
    Cd on d·ℓ, CdAx on π d ℓ), for random velocities and tangents: the same equation written plainly."""
    rng = np.random.default_rng(3)
    x = np.cumsum(rng.normal(size=(6, 3)), axis=0)
    w = rng.normal(size=(6, 3))
    coef = np.array([1.2, 0.05, 1.0, 0.1])
    geom = np.array([0.004, 0.3])
    drag, gb, am = np.zeros((6, 3)), np.zeros((6, 3, 3)), np.zeros((6, 3, 3))
    cable_line._nodes(0.01, 1000.0, np.zeros(3), coef, geom, x, w, drag, gb, am)
    for k in range(6):
        q = x[min(k + 1, 5)] - x[max(k - 1, 0)]
        q /= np.linalg.norm(q)
        length = 0.3 * (0.5 if k in (0, 5) else 1.0)
        assert drag[k] == pytest.approx(morison(w[k], q, 0.004, length, 1000.0, 1.2, 0.05), rel=1e-12)
        # the drag's derivative (finite differences) and the added mass ρ V (C_an P + C_at q qᵀ)
        eps = 1e-7
        for j in range(3):
            dw = w.copy()
            dw[k, j] += eps
            d2 = np.zeros((6, 3))
            cable_line._nodes(
                0.01, 1000.0, np.zeros(3), coef, geom, x, dw, d2, np.zeros_like(gb), np.zeros_like(am)
            )
            assert -(d2[k] - drag[k]) / eps == pytest.approx(gb[k][:, j], rel=1e-5, abs=1e-9)
        vol = math.pi * 0.004**2 / 4 * length
        p = np.eye(3) - np.outer(q, q)
        assert am[k] == pytest.approx(1000.0 * vol * (1.0 * p + 0.1 * np.outer(q, q)), rel=1e-12)


@pytest.mark.parametrize("added_mass", [True, False])
def test_taut_line_rings_at_the_string_frequency(sc, added_mass):
    """A taut line (0.8 % strain, no gravity, no drag) plucked into its first mode rings at the lumped
    string's ω = 2(c/ℓ)·sin(π/2n), c = √(T/μ_n), μ_n = μ + C_an·ρπd²/4 (`reference.cable.string_frequency`:
    the closed form of n equal masses on a taut string): the tension, the node masses and the added mass
    together. Without the added mass (C_an = 0) the period must miss by its 6 %."""
    dt = sc.sim.timestep_s / 8
    n, L = LINE.segments, LINE.length_m
    m, d, step = _line(sc, dt, 1.008 * L, coef={**OFF, "can": 1.0 if added_mass else 0.0}, gravity=False)
    for k in range(1, n):
        jnt = m.joint(names.cable_node_joints("c", k)[1])  # y: the offset from node k − 1
        d.qpos[jnt.qposadr[0]] = 1e-3 * (math.sin(math.pi * k / n) - math.sin(math.pi * (k - 1) / n))
    mujoco.mj_forward(m, d)
    mid = m.body(names.cable_node("c", n // 2)).id
    ys, tension = [], []
    for _ in range(int(0.5 / dt)):
        step()
        ys.append(d.xpos[mid, 1])
        tension.append(d.sensordata[0])
    ys = np.array(ys)
    up = np.nonzero((ys[:-1] < 0.0) & (ys[1:] >= 0.0))[0]
    period = float(np.mean(np.diff(up + ys[up] / (ys[up] - ys[up + 1])))) * dt
    mu_n = LINE.mass_per_m_kg + sc.water.density_kg_m3 * math.pi * LINE.diameter_m**2 / 4
    expected = 2 * math.pi / string_frequency(float(np.mean(tension)), mu_n, L, n)
    if added_mass:
        assert period == pytest.approx(expected, rel=0.01)
    else:
        assert abs(period / expected - 1.0) > 0.04


def test_line_towed_broadside_feels_morisons_drag(sc):
    """A taut line towed across its axis at 0.4 m/s by a body holding both ends, no gravity: at steady
    state the pins carry the whole drag, ½ρ·C_dn·d·L·v² (Morison's, the closed form; ~2 mm of bow leaves
    the line normal to the flow)."""
    dt, v = sc.sim.timestep_s, 0.4
    m, d, step = _line(sc, dt, 1.008 * LINE.length_m, gravity=False, drive="ab")
    for _ in range(int(2.0 / dt)):
        d.qvel[:3] = [0.0, v, 0.0]
        step()
    pins = d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
    force = abs(float(d.efc_force[pins].reshape(-1, 3)[:, 1].sum()))
    expected = 0.5 * sc.water.density_kg_m3 * 1.2 * LINE.diameter_m * LINE.length_m * v * v
    assert force == pytest.approx(expected, rel=0.01)


def test_sudden_pull_peaks_at_the_kelvin_voigt_tension_and_converges(sc):
    """A hanging line pulled along its span at 0.5 m/s for 0.3 s (42 shipped steps) to 0.8 % strain: over
    the pull's last step the tension is the cable law EA·ε + C·ε̇ with ε̇ = v/L and ε the strain at that
    step's θ-point, where the sensor reads (230 N at the pull's very end; the line's 0.25 kg adds a few N
    of inertia), at dt, dt/2 and dt/4."""
    L, v, strain, pull = LINE.length_m, 0.5, 0.008, 0.3
    start = (1.0 + strain) * L - v * pull
    peaks = []
    for dt in (sc.sim.timestep_s, sc.sim.timestep_s / 2, sc.sim.timestep_s / 4):
        m, d, step = _line(sc, dt, start, drive="b")
        for _ in range(int(3.0 / dt)):
            d.qvel[:3] = 0.0
            step()
        x0, peak = d.qpos[0], 0.0
        for k in range(int(round((pull + 0.1) / dt))):
            d.qvel[:3] = [(x0 + v * min((k + 1) * dt, pull) - d.qpos[0]) / dt, 0.0, 0.0]
            step()
            peak = max(peak, float(d.sensordata[0]))
        peaks.append(peak)
    for dt, peak in zip((1, 2, 4), peaks, strict=True):
        h = sc.sim.timestep_s / dt
        at = pull - (1.0 - cable_line.THETA) * h  # the last step's θ-point
        law = LINE.axial_stiffness_n * (strain - v * (pull - at) / L) + LINE.axial_damping_ns * v / L
        assert peak == pytest.approx(law, rel=0.03), (dt, peaks)


def test_fast_cases_pass(sc):
    rows = cable_cases.cases(sc, sc.sim.timestep_s, fast=True)
    assert {r.case for r in rows} == {"catenary_sag", "cable_massless_limit"}
    assert all(r.passed for r in rows), rows


def test_catenary_formula():
    a, sag, t = catenary(2.5, 2.0, 1.0)
    assert 2 * a * math.sinh(1.0 / a) == pytest.approx(2.5, rel=1e-12)
    assert sag == pytest.approx(a * (math.cosh(1.0 / a) - 1.0)) and t == pytest.approx(a * math.cosh(1.0 / a))


def test_slack_line_carries_nothing(sc):
    """A neutrally buoyant line hanging between anchors 0.6 L apart: no tension at the hook, ever (its
    damping does not pull a slack line: the law's clamp is on the whole tension)."""
    neutral = sc.water.density_kg_m3 * math.pi * LINE.diameter_m**2 / 4
    cab = dataclasses.replace(LINE, segments=8, mass_per_m_kg=neutral)
    m, d, step = _line(sc, sc.sim.timestep_s, 0.6 * cab.length_m, cab=cab)
    for _ in range(140):
        step()
        assert d.sensordata[0] < 1e-9  # a slack line's segments sit at their rest length, to rounding
    assert np.isfinite(d.qpos).all()


def test_cable_laws_of_massless_cables_are_the_cable_bias():
    """The massless cables' law as the Simulation writes it: cable_bias of the rest lengths, a broken one
    zero (the bytes of a massless run rest on this)."""
    cab = CableConfig()
    rest = np.array([2.5, 2.4, 2.6, 2.5])
    laws = cable_laws(cab, rest, np.array([False, True, False, False]))
    assert laws.shape == (4, 1, 3)
    expected = np.stack(
        [np.full(4, -cab.axial_stiffness_n), -cab.axial_stiffness_n / rest, -cab.axial_damping_ns / rest], -1
    )
    expected[1] = 0.0
    assert (laws[:, 0] == expected).all()


def test_broken_segmented_cable_carries_nothing():
    ev = [{"type": "cable_break", "time_s": 1.0, "vehicle": 2}]
    sc = load_scenario("single_lift", overrides={"cable.segments": N, "duration_s": 2.0, "events": ev})
    sim = Simulation(sc)
    r = sim.run(1)
    assert r.summary.cable_breaks == [{"cable": 2, "time_s": pytest.approx(1.0), "cause": "event"}]
    assert sim.data.sensordata[sim.scene.cable_sensors[1]] == 0.0
    assert (sim.model.actuator_biasprm[sim.scene.cable_actuators[1], :6] == 0).all()
    # the broken line still hangs from its vehicle by its other segments
    assert (sim.model.actuator_biasprm[sim.scene.cable_segments[1, :-1], 3] != 0).all()
    assert sim.data.sensordata[sim.scene.cable_sensors[[0, 2, 3]]].sum() > 5.0  # the others hold the payload


def test_segments_are_checked():
    def refused(key, **ov):
        with pytest.raises(ScenarioError, match=key):
            load_scenario("single_lift", overrides=ov)

    refused("cable.segments", **{"cable.segments": 1})
    refused("cable.segments", **{"cable.segments": 100, "cable.diameter_m": 0.03})
    # a node lighter than MuJoCo takes is refused by name, not by MuJoCo's compiler
    refused("cable.mass_per_m_kg", **{"cable.segments": 20, "cable.mass_per_m_kg": 1e-300})
    # an undamped line's own axial mode (1.9e3 rad/s) is not resolved at the shipped step: the step that is
    with pytest.raises(ScenarioError, match=r"sim.timestep_s: expected at most 0.000528 s"):
        load_scenario("single_lift", overrides={"cable.segments": 20, "cable.axial_damping_ns": 0.0})
    # a transverse mode at tension_threshold_n too fast for the step
    refused("sim.timestep_s", **{"cable.segments": 20, "cable.tension_threshold_n": 1e4})
    # 100 segments of the shipped line at the shipped step (the implicit step diverges past ~25): the step
    # and the segment count that would do
    with pytest.raises(
        ScenarioError, match=r"sim.timestep_s: expected at most 0.000698 s .* at most 22 segments"
    ):
        load_scenario("single_lift", overrides={"cable.segments": 100})


def test_schema_takes_the_lines_added_mass():
    from uuvtransport.config import schema

    assert schema.LINE_ADDED_MASS_COEF == cable_line.MORISON["can"]


def test_documented_extremes_run():
    """What validation accepts runs: the most segments it takes at the shipped step (22), with a peak
    tension near those of 4 to 20 segments (measured 38 N against 28.3-28.4 N for 4-20 and 32 N for the
    massless tendon over the first 2 s of the retuned paper_tuned, whose k_a = 50 answers the random
    start offsets harder than the former 22 did: 18-20 N then), and a line as thin as 1e-300 m (no drag,
    no buoyancy: a sinking line that whips; 28 N, 44 N before the retune), without diverging."""
    for ov, most in (
        ({"cable.segments": 22}, 45.0),
        ({"cable.segments": 8, "cable.diameter_m": 1e-300}, 80.0),
    ):
        sc = load_scenario("single_lift", overrides={**ov, "duration_s": 2.0})
        r = Simulation(sc).run(1)
        assert r.summary.status != "diverged", ov
        assert r.summary.max_cable_tension_n < most, (ov, r.summary.max_cable_tension_n)
