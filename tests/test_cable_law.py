"""The cables' physical law: T = max(0, EA·ε + C·ε̇) in MuJoCo's actuator, its stretch, its snatch."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from uuvtransport import fleet
from uuvtransport.config.schema import ScenarioError, load_scenario, parse_scenario, trimmed_masses
from uuvtransport.model import names
from uuvtransport.model.scene import add_cable, build_scene
from uuvtransport.paths import resource_path
from uuvtransport.reference.cable import snatch_peak, tension
from uuvtransport.sim.build import initial_state
from uuvtransport.validation import cases as validate


def _two_bodies(cable, gap_m: float, masses=(10.0, 30.0)) -> mujoco.MjModel:
    spec = mujoco.MjSpec()
    spec.option.gravity = [0.0, 0.0, 0.0]
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    for name, m, x in zip("ab", masses, (0.0, gap_m), strict=True):
        body = spec.worldbody.add_body(name=name, pos=[x, 0.0, 0.0], mass=m, inertia=[0.1] * 3)
        body.add_freejoint()
        body.add_site(name=name)
    add_cable(spec, "cable", "tension", ("a", "b"), cable)
    return spec.compile()


def test_fleet_constants_match_the_models():
    sc = load_scenario("single_lift")
    model = build_scene(sc, initial_state(sc, np.random.default_rng(0))).model
    hull = model.body(names.vehicle_body(0)).id
    pay = model.body(names.PAYLOAD_BODY).id
    # the model files' dry masses; the scene ballasts each body to displace exactly its buoyancy
    for file, body, dry in (
        (names.VEHICLE_FILE, "uuv", fleet.VEHICLE_MASS_KG),
        (names.PAYLOAD_FILES["single"], "payload", fleet.PAYLOAD_MASS_KG),
    ):
        assert mujoco.MjSpec.from_file(str(resource_path("models", file))).body(body).mass == dry
    m_v, m_p = trimmed_masses(sc)
    assert model.body_subtreemass[hull] == pytest.approx(m_v, rel=1e-12)
    assert model.body_subtreemass[pay] == pytest.approx(m_p, rel=1e-12)
    assert tuple(model.geom_size[model.geom(names.PAYLOAD_GEOM).id]) == pytest.approx(
        fleet.PAYLOAD_SEMI_AXES_M
    )
    kid = model.body(names.PAYLOAD_BUOYANCY_BODY).id
    assert model.body_pos[kid][2] == fleet.PAYLOAD_BUOYANCY_HEIGHT_M
    fin = model.geom(names.vehicle_prefix(0) + "fin_vertical").id
    assert model.geom_pos[fin][0] + model.geom_size[fin][0] == pytest.approx(fleet.FIN_X_FRONT_M)
    assert model.geom_pos[fin][0] - model.geom_size[fin][0] == pytest.approx(fleet.FIN_X_BACK_M)
    assert model.geom_size[fin][2] == pytest.approx(fleet.FIN_TIP_RADIUS_M)
    assert tuple(model.body_inertia[hull]) == pytest.approx(fleet.VEHICLE_INERTIA_KGM2)
    assert tuple(model.body_inertia[pay]) == pytest.approx(fleet.PAYLOAD_INERTIA_KGM2)
    assert model.site(names.hook_site(names.HOOKS["single"][0])).pos[2] == fleet.PAYLOAD_HOOK_HEIGHT_M
    assert tuple(model.geom_size[model.geom(names.vehicle_geom(0)).id]) == pytest.approx(
        (fleet.HULL_HALF_LENGTH_M, fleet.HULL_RADIUS_M, fleet.HULL_RADIUS_M)
    )


@pytest.mark.parametrize(
    "stretch, rate", [(0.002, 0.0), (0.002, 0.3), (0.002, -0.5), (-0.01, 0.0), (-0.01, 2.0)]
)
def test_actuator_force_is_the_cable_law(stretch, rate):
    cable = load_scenario("single_lift").cable
    model = _two_bodies(cable, cable.length_m + stretch)
    data = mujoco.MjData(model)
    data.qvel[6] = rate  # body b moves away along the cable
    mujoco.mj_forward(model, data)
    exp = tension(
        cable.length_m + stretch, rate, cable.axial_stiffness_n, cable.axial_damping_ns, cable.length_m
    )
    assert data.sensordata[0] == pytest.approx(exp, rel=1e-9, abs=1e-9)
    if stretch < 0 and rate * cable.axial_damping_ns < -stretch * cable.axial_stiffness_n:
        assert data.sensordata[0] == 0.0


def test_a_slack_cable_does_not_damp_even_with_a_stiff_dashpot():
    """MuJoCo leaves a clamped actuator out of implicitfast's damping: a slack cable costs nothing."""
    # the stiffest dashpot the loader allows, 17× the default
    cable = dataclasses.replace(load_scenario("single_lift").cable, axial_damping_ns=2500.0)
    model = _two_bodies(cable, cable.length_m - 0.5)
    data = mujoco.MjData(model)
    data.qvel[6] = 0.2  # parting, 0.5 m of slack: C·ε̇ stays below EA·|ε| (see add_cable)
    for _ in range(140):
        mujoco.mj_step(model, data)
    assert data.qvel[6] == pytest.approx(0.2, rel=1e-12)
    assert data.qvel[0] == 0.0


def test_static_stretch_is_tension_over_spring_rate():
    sc = load_scenario("single_lift")
    rows = validate._static_equilibrium(sc, sc.sim.timestep_s)
    assert all(r.passed for r in rows)
    cable = sc.cable
    model = _two_bodies(cable, cable.length_m)
    model.opt.gravity = [0.0, 0.0, 0.0]
    data = mujoco.MjData(model)
    data.xfrc_applied[2, 0] = 50.0  # pull b away with 50 N, hold a
    data.xfrc_applied[1, 0] = -50.0
    for _ in range(4000):
        mujoco.mj_step(model, data)
    assert data.sensordata[0] == pytest.approx(50.0, rel=1e-3)
    assert data.ten_length[0] - cable.length_m == pytest.approx(
        50.0 * cable.length_m / cable.axial_stiffness_n, rel=1e-3
    )


def test_snatch_peak_follows_the_cable_and_converges_with_the_step():
    sc = load_scenario("single_lift")
    dt = sc.sim.timestep_s
    errors = [validate._snatch(sc, h)[0].rel_error for h in (dt, dt / 2, dt / 4)]
    assert errors[0] < 0.05 and errors[2] < errors[1] < errors[0]  # first order: the stiffness is explicit
    stiff = dataclasses.replace(sc, cable=dataclasses.replace(sc.cable, axial_stiffness_n=1e4))
    rows = [validate._snatch(s, dt / 4)[0] for s in (sc, stiff)]
    assert all(r.passed for r in rows)
    m = trimmed_masses(sc)
    assert rows[0].simulated / rows[1].simulated == pytest.approx(
        snatch_peak(*m, 2.5e4, 150, 2.5, 1.0) / snatch_peak(*m, 1e4, 150, 2.5, 1.0), rel=0.02
    )


def test_a_stiff_cable_needs_a_shorter_timestep():
    with pytest.raises(ScenarioError) as err:
        parse_scenario({"cable": {"axial_stiffness_n": 4e5}}, "dyneema.toml")
    assert err.value.key == "sim.timestep_s"
    assert "axial_stiffness_n = 400000 N" in str(err.value)
    ok = parse_scenario({"cable": {"axial_stiffness_n": 4e5}, "sim": {"timestep_s": 1 / 560}}, "dyneema.toml")
    assert ok.cable.axial_stiffness_n == 4e5


def test_the_removed_solver_constant_and_a_too_slow_dashpot_are_refused_by_name():
    with pytest.raises(ScenarioError) as err:
        parse_scenario({"sim": {"cable_timeconst_s": 0.02}}, "old.toml")
    assert err.value.key == "sim.cable_timeconst_s" and "cable.axial_stiffness_n" in str(err.value)
    with pytest.raises(ScenarioError) as err:
        parse_scenario({"cable": {"axial_damping_ns": 1e4}}, "slow.toml")
    assert err.value.key == "cable.axial_damping_ns" and "2500 N·s" in str(err.value)
    assert parse_scenario({"cable": {"axial_damping_ns": 2500.0}}, "ok.toml").cable.axial_damping_ns == 2500.0
